#pragma once
// Internal (not installed; shared by the framework and its CLI): text for one-line error
// messages and option strings.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace receptune::detail {

/// Shortest %g text that reads back as exactly x (at most 17 significant digits).
inline std::string exact_number(double x) {
  char buf[32];
  for (int digits = 1; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, x);
    if (std::strtod(buf, nullptr) == x) break;
  }
  return buf;
}

/// x with 8 significant digits: enough to recognise a value in a message.
inline std::string short_number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.8g", x);
  return buf;
}

/// Newlines replaced by spaces: every Error message is one line.
inline std::string one_line(std::string s) {
  std::replace(s.begin(), s.end(), '\n', ' ');
  std::replace(s.begin(), s.end(), '\r', ' ');
  return s;
}

}  // namespace receptune::detail
