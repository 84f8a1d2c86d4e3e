#include <receptune/bench/text.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cerrno>

#include <receptune/error.hpp>

#include "number_text.hpp"  // framework/src: shared with the framework's messages

namespace receptune::bench {

std::string one_line(std::string s) { return detail::one_line(std::move(s)); }

std::string exact_number_text(double x) { return detail::exact_number(x); }

double parse_number(const std::string& text, const std::string& what) {
  errno = 0;
  char* end = nullptr;
  const char* b = text.c_str();
  while (*b == ' ') ++b;
  double x = std::strtod(b, &end);
  while (end && *end == ' ') ++end;
  if (end == b || *end != '\0') throw Error(what + ": " + detail::quoted_excerpt(text) + " is not a number");
  if (!std::isfinite(x)) throw Error(what + ": " + detail::quoted_excerpt(text) + " is not a finite number");
  return x;
}

std::string safe_file_part(std::string s) {
  for (auto& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') c = '_';
  if (s.empty() || s.find_first_not_of('.') == std::string::npos) s = std::string(std::max<size_t>(s.size(), 1), '_');
  return s;
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string upper(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string table_number(double x, int digits) {
  if (std::isnan(x)) return "n/a";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, x);
  return buf;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string duration_text(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  char buf[40];
  if (seconds < 10) std::snprintf(buf, sizeof buf, "%.2f s", seconds);
  else if (seconds < 60) std::snprintf(buf, sizeof buf, "%.1f s", seconds);
  else if (seconds < 3600) {
    const long s = std::lround(seconds);
    std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
  } else {
    const long m = std::lround(seconds / 60);
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", m / 60, m % 60);
  }
  return buf;
}

}  // namespace receptune::bench
