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

/// Untrusted text (a CSV field, a command-line value) quoted for a one-line message: control
/// bytes as \xNN, and at most 60 characters of it ("... (N characters)" after a longer one), so
/// that a NUL or a 2 MB "number" cannot break or flood the message.
inline std::string quoted_excerpt(const std::string& text) {
  constexpr std::size_t kShown = 60;
  std::string out = "'";
  for (std::size_t k = 0; k < text.size() && k < kShown; ++k) {
    const unsigned char c = static_cast<unsigned char>(text[k]);
    if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  out += "'";
  if (text.size() > kShown) out += "... (" + std::to_string(text.size()) + " characters)";
  return out;
}

}  // namespace receptune::detail
