#pragma once
// Internal (not installed; shared by the problem reader and the CLI's suite reader): the TOML
// steps every input file goes through, with the same one-line messages.
#include <algorithm>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include <receptune/error.hpp>

#include "number_text.hpp"

namespace receptune::detail {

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
