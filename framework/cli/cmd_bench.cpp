// `receptune bench`: parses the command line and prints; the bench itself (suite, runs, records,
// summary) is the library's (framework/bench, receptune/bench/*.hpp).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <mutex>

#include <receptune/bench/mpi.hpp>
#include <receptune/bench/runner.hpp>
#include <receptune/bench/summary.hpp>
#include <receptune/bench/text.hpp>

#include "cli.hpp"

namespace receptune::cli {
namespace {

using bench::duration_text;
using bench::record_value;
using bench::table_number;

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

/// Runs done / total, elapsed and an estimate: a redrawn bar on a terminal, one line per run
/// otherwise. Called from worker threads (records) and the main thread (ticks).
class ProgressReport : public bench::BenchObserver {
 public:
  ProgressReport(bool terminal, bool quiet) : terminal_(terminal), quiet_(quiet), start_(Clock::now()) {}

  void planned(const Plan& p) override {
    total_ = p.runs;
    done_ = p.runs - p.todo;
    std::cerr << "bench: suite " << p.suite << ", " << p.runs << " runs (" << p.cells << " cells), " << p.todo
              << " to do" << (p.todo < p.runs ? " (the rest already in runs.jsonl)" : "") << ", " << p.jobs
              << " thread(s)" << (p.ranks > 1 ? " x " + std::to_string(p.ranks) + " MPI ranks" : "") << " -> "
              << p.records_path << "\n";
  }
  void note(const std::string& message) override { std::cerr << "bench: " << message << "\n"; }  // even if quiet
  void finished(const nlohmann::json& r) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ++done_;
    ++this_session_;
    if (quiet_) return;
    if (terminal_) {
      draw();
      return;
    }
    const double v = record_value(r);
    std::fprintf(stderr, "bench: [%zu/%zu] %s seed %s: %s%s%s; elapsed %s, ETA %s\n", done_, total_,
                 r.value("cell", std::string("?")).c_str(), r.contains("seed") ? r["seed"].dump().c_str() : "?",
                 r.value("success", false) ? "verified" : "failed", std::isnan(v) ? "" : ", value ",
                 std::isnan(v) ? "" : table_number(v).c_str(), duration_text(elapsed()).c_str(), eta().c_str());
  }
  void tick() override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (terminal_ && !quiet_) draw();
  }
  void finish() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (terminal_ && !quiet_) {
      draw();
      std::fprintf(stderr, "\n");
    }
  }
  double elapsed() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

 private:
  std::string eta() const {
    if (this_session_ == 0) return "?";
    return duration_text(elapsed() / static_cast<double>(this_session_) * static_cast<double>(total_ - done_));
  }
  void draw() const {
    const int width = 30;
    const int filled = total_ ? static_cast<int>(width * done_ / total_) : width;
    std::string bar(static_cast<size_t>(filled), '#');
    bar.resize(width, '.');
    std::fprintf(stderr, "\r[%s] %zu/%zu runs  elapsed %s  ETA %s   ", bar.c_str(), done_, total_,
                 duration_text(elapsed()).c_str(), eta().c_str());
    std::fflush(stderr);
  }
  std::mutex mutex_;
  size_t total_ = 0, done_ = 0, this_session_ = 0;
  bool terminal_, quiet_;
  Clock::time_point start_;
};

int bench_cmd(const std::vector<std::string>& argv) {
  Args a = parse_args(argv, {"jobs", "out", "summarize"}, {"resume", "quiet"});
  if (auto dir = a.get("summarize")) {
    // --summarize DIR1 [DIR2 ...]: the other folders come as positionals.
    std::vector<std::string> dirs = {*dir};
    for (const auto& p : a.positional) {
      if (fs::path(p).extension() == ".toml")
        throw Error("--summarize DIR ... takes folders, not a SUITE (it reads DIR/runs.jsonl alone)");
      dirs.push_back(p);
    }
    ProgressReport quiet(false, true);
    for (const auto& f : bench::summarize_folders(dirs, a.get_or("out", ""), quiet)) std::cout << "written: " << f << "\n";
    return 0;
  }
  if (a.positional.empty()) throw Error("missing SUITE (a suite file, e.g. benchmarks/suites/quick.toml)");
  if (a.positional.size() > 1) throw Error("unexpected argument '" + a.positional[1] + "'");
  bench::BenchOptions options;
  if (auto j = a.integer("jobs")) {
    if (*j < 1 || *j > 1024) throw Error("--jobs must be between 1 and 1024");
    options.jobs = *j;
  }
  options.out_dir = a.get_or("out", "");
  options.resume = a.has("resume");
  ProgressReport progress(stderr_is_terminal(), a.has("quiet"));
  const bench::BenchOutcome out = bench::run_bench(a.positional[0], options, progress);
  if (out.failed_elsewhere) return 2;
  if (!out.root) return 0;
  progress.finish();
  std::cerr << "bench: " << out.runs_this_session << " runs in " << duration_text(out.wall_seconds) << "; "
            << out.records << " records\n";
  for (const auto& f : out.files) std::cout << "written: " << f << "\n";
  return 0;
}

std::string bench_help() {
  return std::string(
             "usage: receptune bench SUITE [--jobs N] [--out DIR] [--resume] [--quiet]\n"
             "       receptune bench --summarize DIR [DIR2 ...] [--out DIR]\n\n"
             "Runs every cell x seed of SUITE (a TOML file, e.g. benchmarks/suites/quick.toml; format in\n"
             "receptune/bench/suite.hpp) with the suite's shared budget. The whole suite is validated\n"
             "first (problems, controllers, formulations, optimizers and their options, seeds); nothing runs\n"
             "if anything is wrong. Runs go to N threads (default: all cores; 1 per rank under MPI); each\n"
             "finished run is appended at once as one JSON line to DIR/runs.jsonl (DIR defaults to\n"
             "bench-SUITENAME). --resume continues a bench that was stopped: runs already recorded are\n"
             "skipped and a truncated last line is dropped. Built with MPI, `mpirun -np K receptune bench\n"
             "SUITE` spreads the runs over K ranks; rank 0 writes the same runs.jsonl.\n"
             "At the end, and with --summarize DIR from runs.jsonl alone: DIR/summary.md, DIR/summary.csv\n"
             "(success rate with its Wilson interval, verified values, ERT to precision targets relative to\n"
             "the problem files' [[reference]] values, pairwise tests, published designs), ecdf.svg,\n"
             "profiles.svg, fixed-budget-CELL.svg, convergence-PROBLEM.svg, improvements.csv and\n"
             "DIR/iohprofiler/ (IOHanalyzer's format). See docs/bench.md.\n") +
         "This build: " + bench::mpi_build_description() + ".\n";
}

}  // namespace

RECEPTUNE_CLI_COMMAND(bench_cmd_entry, "bench", "compare optimizers on a suite of problems under one budget",
                      bench_help(), bench_cmd);

}  // namespace receptune::cli
