#pragma once
// One run of a bench suite and the runs.jsonl file its records go to.
//
// A record is design_json (design_setup.hpp: the same keys as `receptune design`'s result.json)
// plus:  suite, cell (the cell id), formulation_label ("F5-IAE"), optimizer_label, problem_ref
// (what was loaded), design_text (every design option the run used, so --summarize can rebuild
// the spec), alpha and tangency_tol (F4/F3 parameters), and the timing fields below. A run that
// throws (a set-up the up-front validation could not foresee) is recorded too, with
// success = false and "error", so that it is counted and not retried forever by --resume.
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench_suite.hpp"

namespace receptune::cli {

/// Fields of a record that depend on the machine's speed; everything else is a function of the
/// suite and the seed (with an evaluation budget) and identical for any --jobs or rank count.
const std::vector<std::string>& timing_fields();

/// Runs one (cell, seed) with its own problem, controller, loop and objective; thread-safe.
nlohmann::json execute_run(const Suite& suite, const BenchCell& cell, std::uint64_t seed);

/// Key of a record in runs.jsonl (cell id + seed), "" when the record has neither.
std::string record_key(const nlohmann::json& record);

struct RecordFile {
  std::vector<nlohmann::json> records;
  std::uintmax_t valid_bytes = 0;  ///< length of the prefix made of complete, parsable lines
  bool truncated_tail = false;     ///< the last line was cut (a bench killed while writing)
};
/// Reads runs.jsonl. A last line that is cut off or does not parse is dropped (truncated_tail);
/// any other bad line is an Error naming its line number. A missing file gives no records.
RecordFile read_records(const std::string& path);

/// Appends records to runs.jsonl, one line each, flushed at once; safe from several threads.
class RecordWriter {
 public:
  /// Opens `path` for appending after cutting it to `keep_bytes` (drops a truncated tail).
  RecordWriter(const std::string& path, std::uintmax_t keep_bytes);
  ~RecordWriter();
  RecordWriter(const RecordWriter&) = delete;
  RecordWriter& operator=(const RecordWriter&) = delete;
  void write(const std::string& json_line);

 private:
  std::mutex mutex_;
  std::FILE* file_ = nullptr;
  std::string path_;
};

}  // namespace receptune::cli
