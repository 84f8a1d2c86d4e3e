// `receptune bench`: every optimizer on the same problems, formulations and budget.
// A suite (bench_suite.hpp) is validated completely before the first run starts; runs then go
// to N worker threads (and, built with MPI, to K ranks), each building its own problem, loop and
// objective, so a run's record depends on its cell and seed only. Records are appended to
// DIR/runs.jsonl as they finish; DIR/summary.{md,csv} and the convergence pictures are rebuilt
// from that file (bench_summary.hpp).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <deque>
#include <exception>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <set>
#include <thread>

#include "bench_mpi.hpp"
#include "bench_run.hpp"
#include "bench_suite.hpp"
#include "bench_summary.hpp"
#include "bench_text.hpp"
#include "cli.hpp"

namespace receptune::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

/// Runs done / total, elapsed and an estimate: a redrawn bar on a terminal, one line per run
/// otherwise. Called from worker threads (records) and the main thread (ticks).
class ProgressReport {
 public:
  ProgressReport(size_t total, size_t already, bool terminal, bool quiet)
      : total_(total), done_(already), terminal_(terminal), quiet_(quiet), start_(Clock::now()) {}

  void record(const nlohmann::json& r) {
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
  void tick() {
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
  size_t this_session() const { return this_session_; }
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
  size_t total_, done_, this_session_ = 0;
  bool terminal_, quiet_;
  Clock::time_point start_;
};

int summarize_cmd(const std::string& dir) {
  const std::string path = (fs::path(dir) / "runs.jsonl").string();
  if (!fs::exists(path)) throw Error("no '" + path + "' to summarize");
  const RecordFile rf = read_records(path);
  if (rf.records.empty()) throw Error("'" + path + "' holds no complete records");
  if (rf.truncated_tail) std::cerr << "bench: ignoring the truncated last line of " << path << "\n";
  for (const auto& f : write_summary(rf.records, dir)) std::cout << "written: " << f << "\n";
  return 0;
}

/// Rank 0: the runs still to do, after checking what DIR/runs.jsonl already holds.
std::vector<long> pending_runs(const Suite& suite, const std::vector<BenchRun>& runs, const RecordFile& existing) {
  std::set<std::string> done;
  const std::string want = budget_text(suite);
  for (const auto& r : existing.records) {
    done.insert(record_key(r));
    // A resumed bench must not mix budgets.
    if (r.contains("design_text") && r["design_text"].contains("values")) {
      const auto& v = r["design_text"]["values"];
      if (v.value("budget", want) != want)
        throw Error("runs.jsonl was written with a budget of " + v.value("budget", std::string("?")) +
                    " evaluations, this suite gives " + want + "; use another --out");
    }
  }
  // Every recorded run must be one of this suite's (a suite may grow, e.g. more seeds, but a
  // different suite's records would end up in this summary).
  std::set<std::string> planned;
  for (const auto& run : runs) planned.insert(run_key(suite.cells[run.cell].id, run.seed));
  for (const std::string& k : done)
    if (!planned.count(k))
      throw Error("runs.jsonl holds the run '" + k + "', which this suite does not have (another suite's bench?); "
                  "use another --out");
  std::vector<long> todo;
  for (size_t i = 0; i < runs.size(); ++i)
    if (!done.count(run_key(suite.cells[runs[i].cell].id, runs[i].seed))) todo.push_back(static_cast<long>(i));
  return todo;
}

int bench_cmd(const std::vector<std::string>& argv) {
  Args a = parse_args(argv, {"jobs", "out", "summarize"}, {"resume", "quiet"});
  if (auto dir = a.get("summarize")) {
    if (!a.positional.empty()) throw Error("--summarize DIR takes no SUITE (it reads DIR/runs.jsonl alone)");
    return summarize_cmd(*dir);
  }
  if (a.positional.empty()) throw Error("missing SUITE (a suite file, e.g. benchmarks/suites/quick.toml)");
  if (a.positional.size() > 1) throw Error("unexpected argument '" + a.positional[1] + "'");

  MpiSession mpi;
  const bool root = mpi.rank() == 0;
  long jobs = 1;
  if (auto j = a.integer("jobs")) {
    if (*j < 1 || *j > 1024) throw Error("--jobs must be between 1 and 1024");
    jobs = *j;
  } else if (!mpi.active()) {
    jobs = std::max(1u, std::thread::hardware_concurrency());
  }

  // Everything is checked before any run starts; under MPI every rank checks (same input).
  Suite suite;
  std::string error;
  try {
    suite = load_suite(a.positional[0]);
    validate_suite(suite);
  } catch (const Error& e) {
    error = e.what();
  }
  if (!mpi.all_ok(error.empty())) {
    if (root) throw Error(error.empty() ? "the suite failed to validate on another MPI rank" : error);
    return 2;
  }
  const std::vector<BenchRun> runs = expand_runs(suite);
  const fs::path dir(a.get_or("out", "bench-" + suite.name));
  const std::string jsonl = (dir / "runs.jsonl").string();

  // Rank 0 decides what is left to do and tells the others.
  std::vector<long> todo;
  RecordFile existing;
  bool abort = false;
  if (root) {
    try {
      if (fs::exists(jsonl) && !a.has("resume"))
        throw Error("'" + jsonl + "' exists: use --resume to continue that bench, or another --out");
      existing = read_records(jsonl);
      todo = pending_runs(suite, runs, existing);
      std::error_code ec;
      fs::create_directories(dir, ec);
      if (ec) throw Error("cannot create output folder '" + dir.string() + "': " + ec.message());
    } catch (const Error&) {
      abort = true;
      mpi.broadcast(todo, abort);
      throw;
    }
  }
  mpi.broadcast(todo, abort);
  if (abort) return 2;

  std::vector<long> mine;
  for (size_t i = static_cast<size_t>(mpi.rank()); i < todo.size(); i += static_cast<size_t>(mpi.size()))
    mine.push_back(todo[i]);

  std::unique_ptr<RecordWriter> writer;
  std::unique_ptr<ProgressReport> progress;
  if (root) {
    if (existing.truncated_tail) std::cerr << "bench: dropping the truncated last line of " << jsonl << "\n";
    writer = std::make_unique<RecordWriter>(jsonl, existing.valid_bytes);
    progress = std::make_unique<ProgressReport>(runs.size(), runs.size() - todo.size(), stderr_is_terminal(),
                                                a.has("quiet"));
    std::cerr << "bench: suite " << suite.name << ", " << runs.size() << " runs (" << suite.cells.size() << " cells), "
              << todo.size() << " to do" << (todo.size() < runs.size() ? " (the rest already in runs.jsonl)" : "")
              << ", " << jobs << " thread(s)" << (mpi.active() ? " x " + std::to_string(mpi.size()) + " MPI ranks" : "")
              << " -> " << jsonl << "\n";
  }

  // Finished records: written by rank 0's workers directly, queued for sending on other ranks.
  std::mutex queue_mutex;
  std::deque<std::string> outbox;
  std::atomic<size_t> next{0};
  std::atomic<size_t> workers_left{0};
  std::atomic<bool> stop{false};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto deliver = [&](const nlohmann::json& rec) {
    const std::string line = rec.dump();
    if (root) {
      writer->write(line);
      progress->record(rec);
    } else {
      std::lock_guard<std::mutex> lock(queue_mutex);
      outbox.push_back(line);
    }
  };
  auto worker = [&] {
    try {
      for (size_t i = next++; i < mine.size() && !stop; i = next++) {
        const BenchRun& run = runs[static_cast<size_t>(mine[i])];
        deliver(execute_run(suite, suite.cells[run.cell], run.seed));
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure) failure = std::current_exception();
      stop = true;
    }
    --workers_left;
  };
  const size_t nthreads = std::min<size_t>(static_cast<size_t>(jobs), std::max<size_t>(1, mine.size()));
  std::vector<std::thread> threads;
  workers_left = nthreads;
  for (size_t t = 0; t < nthreads; ++t) threads.emplace_back(worker);

  // The main thread: MPI traffic and the progress bar.
  int ranks_running = mpi.size() - 1;
  bool sent_done = false;
  auto last_tick = Clock::now();
  for (;;) {
    bool busy = false;
    if (mpi.active() && root) {
      std::string msg;
      for (MpiSession::Message m; (m = mpi.poll(msg)) != MpiSession::Message::None;) {
        busy = true;
        if (m == MpiSession::Message::Done) {
          --ranks_running;
        } else {
          try {
            const nlohmann::json rec = nlohmann::json::parse(msg);
            writer->write(msg);
            progress->record(rec);
          } catch (const std::exception& e) {
            std::cerr << "receptune: error: " << e.what() << "\n";
            mpi.abort(2);
          }
        }
      }
    } else if (mpi.active()) {
      std::deque<std::string> send;
      {
        std::lock_guard<std::mutex> lock(queue_mutex);
        send.swap(outbox);
      }
      for (const auto& line : send) mpi.send_record(line);
      if (workers_left == 0 && send.empty() && !sent_done) {
        std::lock_guard<std::mutex> lock(queue_mutex);
        if (outbox.empty()) {
          mpi.send_done();
          sent_done = true;
        }
      }
    }
    const bool local_done = workers_left == 0;
    if (local_done && (!mpi.active() || (root ? ranks_running == 0 : sent_done))) break;
    if (root && Clock::now() - last_tick > std::chrono::milliseconds(500)) {
      progress->tick();
      last_tick = Clock::now();
    }
    if (!busy) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  for (auto& t : threads) t.join();
  if (failure) {
    if (mpi.active()) {
      try {
        std::rethrow_exception(failure);
      } catch (const std::exception& e) {
        std::cerr << "receptune: error: " << e.what() << "\n";
      }
      mpi.abort(2);
    }
    std::rethrow_exception(failure);
  }
  if (!root) return 0;
  progress->finish();
  writer.reset();

  const RecordFile all = read_records(jsonl);
  std::cerr << "bench: " << progress->this_session() << " runs in " << duration_text(progress->elapsed()) << "; "
            << all.records.size() << " records in " << jsonl << "\n";
  for (const auto& f : write_summary(all.records, dir.string())) std::cout << "written: " << f << "\n";
  return 0;
}

std::string bench_help() {
  return std::string(
             "usage: receptune bench SUITE [--jobs N] [--out DIR] [--resume] [--quiet]\n"
             "       receptune bench --summarize DIR\n\n"
             "Runs every cell x seed of SUITE (a TOML file, e.g. benchmarks/suites/quick.toml; format in\n"
             "framework/cli/bench_suite.hpp) with the suite's shared budget. The whole suite is validated\n"
             "first (problems, controllers, formulations, optimizers and their options, seeds); nothing runs\n"
             "if anything is wrong. Runs go to N threads (default: all cores; 1 per rank under MPI); each\n"
             "finished run is appended at once as one JSON line to DIR/runs.jsonl (DIR defaults to\n"
             "bench-SUITENAME). --resume continues a bench that was stopped: runs already recorded are\n"
             "skipped and a truncated last line is dropped. Built with MPI, `mpirun -np K receptune bench\n"
             "SUITE` spreads the runs over K ranks; rank 0 writes the same runs.jsonl.\n"
             "At the end, and with --summarize DIR from runs.jsonl alone: DIR/summary.md, DIR/summary.csv\n"
             "(success rate, best/median/worst verified value, evaluations and time to reach 1% of the best,\n"
             "published designs) and DIR/convergence-PROBLEM.svg.\n") +
         (mpi_available() ? "This build: with MPI.\n" : "This build: without MPI.\n");
}

}  // namespace

RECEPTUNE_CLI_COMMAND(bench_cmd_entry, "bench", "compare optimizers on a suite of problems under one budget",
                      bench_help(), bench_cmd);

}  // namespace receptune::cli
