#pragma once
// One exception type for every user-facing failure: bad files, bad matrices, bad options.
// The CLI prints what() on one line and exits non-zero; it never lets anything else escape.
#include <stdexcept>
#include <string>

namespace receptune {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace receptune
