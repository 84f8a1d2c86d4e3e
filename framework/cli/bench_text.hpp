#pragma once
// Small text helpers of `receptune bench` (suite parsing, records, summaries).
#include <string>

#include "number_text.hpp"  // framework/src: shared with the framework's messages

namespace receptune::cli {

using detail::one_line;
/// Shortest decimal text that reads back as exactly x (so option values survive a round trip).
inline std::string exact_number_text(double x) { return detail::exact_number(x); }
/// ASCII case conversion (names, labels and keys are case-insensitive).
std::string lower(std::string s);
std::string upper(std::string s);
/// x with `digits` significant digits for tables; "n/a" for NaN, "inf" for infinity.
std::string table_number(double x, int digits = 6);
/// Seconds as "12.3 s", "4m05s" or "2h03m".
std::string duration_text(double seconds);

}  // namespace receptune::cli
