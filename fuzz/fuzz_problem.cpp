// libFuzzer target: the problem-file loader (TOML parsing, every [plant] type, [[published]],
// [bounds.*], [design]). Any input must end in a Problem or in receptune::Error: a crash, a
// sanitizer report, an uncaught exception of another type, a hang (-timeout) or a large
// allocation (-rss_limit_mb / -malloc_limit_mb) is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include <receptune/error.hpp>
#include <receptune/problem.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    // A measured plant's frf path is resolved against a folder that does not exist: the CSV
    // reader is fuzzed on its own (fuzz_frf_csv.cpp).
    receptune::parse_problem(text, "fuzz.toml", "/nonexistent-receptune-fuzz");
  } catch (const receptune::Error&) {
  }
  return 0;
}
