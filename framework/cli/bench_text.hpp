#pragma once
// Small text helpers of `receptune bench` (suite parsing, records, summaries).
#include <string>

namespace receptune::cli {

/// Newlines replaced by spaces: every Error message is one line.
std::string one_line(std::string s);
/// Shortest decimal text that reads back as exactly x (so option values survive a round trip).
std::string exact_number_text(double x);
/// x with `digits` significant digits for tables; "n/a" for NaN, "inf" for infinity.
std::string table_number(double x, int digits = 6);
/// Seconds as "12.3 s", "4m05s" or "2h03m".
std::string duration_text(double seconds);

}  // namespace receptune::cli
