#pragma once
// Small text helpers of the bench library (suite parsing, records, summaries), also used by the
// `receptune` tool's messages.
#include <string>

namespace receptune::bench {

/// Newlines replaced by spaces: every Error message is one line.
std::string one_line(std::string s);
/// Shortest decimal text that reads back as exactly x (so option values survive a round trip).
std::string exact_number_text(double x);
/// A finite number from text ("1.5", " 2e-3 "); throws Error "<what>: '<text>' is not a number".
double parse_number(const std::string& text, const std::string& what);
/// ASCII case conversion (names, labels and keys are case-insensitive).
std::string lower(std::string s);
std::string upper(std::string s);
/// x with `digits` significant digits for tables; "n/a" for NaN, "inf" for infinity.
std::string table_number(double x, int digits = 6);
/// A CSV field: quoted (inner quotes doubled) when it holds a comma, quote or newline.
std::string csv_field(const std::string& s);
/// Seconds as "12.3 s", "4m05s" or "2h03m".
std::string duration_text(double seconds);
/// A name made safe as one part of a file name: every character other than [A-Za-z0-9._-] becomes
/// '_', and a part made of dots only ("." or "..") becomes underscores, so that no name from a
/// suite or problem file can leave the folder it is written in.
std::string safe_file_part(std::string s);

}  // namespace receptune::bench
