#pragma once
// Running a bench suite: every (cell, seed) run of a suite, on N worker threads and, built with
// MPI, K ranks; each finished run is appended at once to DIR/runs.jsonl (records.hpp), and the
// summary is rebuilt from that file (summary.hpp).
//
// A record is design_json (design_text.hpp: the same keys as `receptune design`'s result.json)
// plus:  suite, cell (the cell id), formulation_label ("F5-IAE"), optimizer_label, problem_ref
// (what was loaded), design_text (every design option the run used, so --summarize can rebuild
// the spec), alpha and tangency_tol (F4/F3 parameters), the provenance (config, config_hash,
// restarts, receptune_version, git_commit, host, threads, cpu_seconds, wall_seconds:
// provenance.hpp) and the timing fields below. A run that
// throws (a set-up the up-front validation could not foresee) is recorded too, with
// success = false and "error", so that it is counted and not retried forever by --resume.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <receptune/bench/records.hpp>
#include <receptune/loop.hpp>
#include <receptune/problem.hpp>
#include <receptune/bench/suite.hpp>

namespace receptune::bench {

/// Fields of a record that depend on the machine's speed; everything else is a function of the
/// suite and the seed (with an evaluation budget) and identical for any --jobs or rank count.
const std::vector<std::string>& timing_fields();

/// The configuration of a cell's runs (provenance.hpp): everything that determines a run but the
/// seed; run_config adds the seed. Loads nothing: `problem` and `loop` are the cell's.
nlohmann::json cell_config(const Suite& suite, const BenchCell& cell, const Problem& problem, const Loop& loop);
nlohmann::json run_config(nlohmann::json cell_config, std::uint64_t seed);

/// Runs one (cell, seed) with its own problem, controller, loop and objective; thread-safe.
nlohmann::json execute_run(const Suite& suite, const BenchCell& cell, std::uint64_t seed);

/// The runs of `runs` that `existing` does not hold yet (indices into `runs`); throws Error (one
/// line naming the first difference) when a record is not one of the suite's runs, was made
/// with another configuration (config, provenance.hpp) or by another receptune version or commit.
std::vector<long> pending_runs(const Suite& suite, const std::vector<BenchRun>& runs, const RecordFile& existing);

/// The default output folder of a suite: "bench-" + the suite's name made safe for a path.
std::string default_out_dir(const Suite& suite);

struct BenchOptions {
  std::string out_dir;  ///< "" = default_out_dir(suite)
  bool resume = false;  ///< continue a bench whose runs.jsonl exists
  long jobs = 0;        ///< worker threads per rank; 0 = all cores (1 under MPI)
};

/// What run_bench tells as it goes; the tool prints it (a progress bar), other callers may log.
/// finished() is called from worker threads, one at a time; the others from the calling thread.
class BenchObserver {
 public:
  virtual ~BenchObserver() = default;
  struct Plan {
    std::string suite, records_path;
    size_t runs = 0, cells = 0, todo = 0;
    long jobs = 1;
    int ranks = 1;
  };
  virtual void planned(const Plan&) {}
  virtual void finished(const nlohmann::json& /*record*/) {}
  virtual void tick() {}  ///< about twice a second while runs go on
  virtual void note(const std::string& /*message*/) {}
};

struct BenchOutcome {
  bool root = true;              ///< false on MPI ranks > 0 (they write nothing)
  bool failed_elsewhere = false; ///< another rank failed before the runs (this one did nothing)
  size_t runs_this_session = 0, records = 0;
  double wall_seconds = 0;
  std::vector<std::string> files;  ///< the summary's files (root only)
};

/// Loads and validates the suite (nothing runs if anything is wrong), runs what DIR/runs.jsonl
/// does not hold yet and writes the summary. Throws Error with one line.
BenchOutcome run_bench(const std::string& suite_path, const BenchOptions& options, BenchObserver& observer);

/// `--summarize DIR1 DIR2 ...`: the records of every folder's runs.jsonl (MPI ranks, pieces of
/// one bench run on several machines), checked to agree (check_records_agree: one configuration,
/// no run twice), summarised into `out_dir` ("" = the first folder). Returns the files written.
std::vector<std::string> summarize_folders(const std::vector<std::string>& dirs, const std::string& out_dir,
                                           BenchObserver& observer);

}  // namespace receptune::bench
