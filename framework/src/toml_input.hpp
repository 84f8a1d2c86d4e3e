#pragma once
// Internal (not installed; shared by the problem reader and the CLI's suite reader): the TOML
// steps every input file goes through, with the same one-line messages.
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include <receptune/error.hpp>

#include "number_text.hpp"

namespace receptune::detail {

/// The whole text of the input file `path` (`what`: "problem file", "suite file"), refused with
/// one line when it is a folder, not a regular file (a FIFO would block the read forever, a device
/// never ends) or larger than `max_bytes` -- before anything is read.
inline std::string read_input_file(const std::string& path, const std::string& what, std::uintmax_t max_bytes) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw Error("cannot open " + what + " '" + path + "' (no such file)");
  if (fs::is_directory(st)) throw Error(what + " '" + path + "' is a folder, not a file");
  if (!fs::is_regular_file(st)) throw Error(what + " '" + path + "' is not a regular file (FIFO, device or socket)");
  if (const std::uintmax_t bytes = fs::file_size(path, ec); !ec && bytes > max_bytes)
    throw Error(what + " '" + path + "' has " + std::to_string(bytes) + " bytes, more than the limit of " +
                std::to_string(max_bytes));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot open " + what + " '" + path + "'");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

/// The document in `text`; a syntax error becomes Error("origin:line:column: TOML syntax error: ...").
inline toml::table parse_toml(const std::string& text, const std::string& origin) {
  try {
    return toml::parse(text, origin);
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    throw Error(one_line(origin + ":" + std::to_string(where.line) + ":" + std::to_string(where.column) +
                         ": TOML syntax error: " + std::string(e.description())));
  }
}

/// Empty when every key of `t` is in `allowed`, else "unknown key 'k' (allowed: a, b, ...)": a
/// misspelt key is an error, never silently ignored.
inline std::string unknown_key(const toml::table& t, const std::vector<std::string>& allowed) {
  for (auto&& [key, node] : t) {
    (void)node;
    const std::string k(key.str());
    if (std::find(allowed.begin(), allowed.end(), k) != allowed.end()) continue;
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    return "unknown key '" + k + "' (allowed: " + list + ")";
  }
  return {};
}

}  // namespace receptune::detail
