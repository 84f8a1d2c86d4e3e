#include <receptune/bench/runner.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <deque>
#include <exception>
#include <map>
#include <set>
#include <thread>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include <receptune/bench/mpi.hpp>
#include <receptune/bench/provenance.hpp>
#include <receptune/cpu_time.hpp>
#include <receptune/bench/references.hpp>
#include <receptune/bench/summary.hpp>
#include <receptune/bench/text.hpp>
#include <receptune/design.hpp>
#include <receptune/registry.hpp>

namespace receptune::bench {

const std::vector<std::string>& timing_fields() {
  static const std::vector<std::string> f = {"wall_time_s", "search_wall_time_s", "run_wall_time_s", "finished_at",
                                             "cpu_seconds", "wall_seconds", "host", "threads"};
  return f;
}

namespace {

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

nlohmann::json text_json(const DesignText& t) {
  nlohmann::json opts = nlohmann::json::array();
  for (const auto& [k, v] : t.optimizer_options) opts.push_back({k, v});
  return {{"values", t.values}, {"optimizer_options", opts}};
}

std::string file_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error("cannot read '" + path + "' to hash it");
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace

nlohmann::json cell_config(const Suite& suite, const BenchCell& cell, const Problem& problem, const Loop& loop) {
  DesignText text = run_design_text(problem, suite, cell, 0);
  text.values.erase("seed");
  const DesignSpec spec = make_design_spec(problem, loop, text);
  std::unique_ptr<Optimizer> opt = make_optimizer(spec);  // the options as the runs use them
  nlohmann::json c = nlohmann::json::object();
  c["problem"] = cell.problem_name;
  c["problem_sha256"] = sha256_hex(file_text(problem.source_path));
  c["cell"] = cell.id;
  c["controller"] = cell.controller;
  c["formulation"] = cell.formulation;
  c["optimizer"] = spec.optimizer;
  c["optimizer_options"] = opt->options();  // every option, defaults filled in
  c["design"] = text.values;                 // every design option (seeding, Ms, scenario, ...)
  c["design"].erase("threads");              // not a configuration: results are the same for any
  if (c["design"].value("stop_rules", "") == "off") c["design"].erase("stop_rules");  // the bench's default
  c["budget"] = text.values.at("budget");
  c["time_limit"] = text.values.at("time_limit");
  c["restarts"] = suite.restarts;
  return c;
}

nlohmann::json run_config(nlohmann::json cell_config, std::uint64_t seed) {
  cell_config["seed"] = seed;
  return cell_config;
}

nlohmann::json execute_run(const Suite& suite, const BenchCell& cell, std::uint64_t seed) {
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = thread_cpu_seconds();
  CpuAccount helpers;  // the CPU time of the run's worker threads (threads > 1, fitness batches)
  nlohmann::json j, config;
  DesignText text;
  try {
    const Problem problem = load_problem(cell.problem);
    std::shared_ptr<const Controller> controller(controller_registry().create(cell.controller));
    auto loop = std::make_shared<Loop>(problem.plant, controller, problem.delay);
    config = run_config(cell_config(suite, cell, problem, *loop), seed);
    text = run_design_text(problem, suite, cell, seed);
    const DesignSpec spec = make_design_spec(problem, *loop, text);
    DesignOutcome out;
    {
      ScopedCpuAccount scope(helpers);
      out = run_design(problem, loop, spec);
    }  // the gate and its worker threads are gone: their CPU time is in `helpers`
    j = design_json(problem, *loop, spec, out);
    j["search_wall_time_s"] = out.search.wall_time_s;
    j["alpha"] = spec.formulation.alpha;
    j["tangency_tol"] = spec.formulation.tangency_tol;
  } catch (const std::exception& e) {
    j = nlohmann::json::object();
    j["problem"] = cell.problem_name;
    j["controller"] = cell.controller;
    j["optimizer"] = cell.optimizer.name;
    j["seed"] = seed;
    j["success"] = false;
    j["error"] = one_line(e.what());
    j["failure"] = "error: " + one_line(e.what());
  }
  j["suite"] = suite.name;
  j["cell"] = cell.id;
  j["formulation_label"] = cell.formulation;
  j["optimizer_label"] = cell.optimizer.label;
  j["problem_ref"] = cell.problem;
  j["design_text"] = text_json(text);
  if (config.is_null()) config = {{"cell", cell.id}, {"seed", seed}, {"unavailable", j.value("error", "")}};
  j["config"] = config;
  j["config_hash"] = sha256_hex(config.dump());
  j["restarts"] = suite.restarts;
  j["receptune_version"] = receptune_version();
  j["git_commit"] = git_commit();
  j["host"] = host_name();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // CPU time of the run: this thread's and every worker thread's of its gate.
  j["cpu_seconds"] = thread_cpu_seconds() - cpu0 + helpers.seconds();
  j["wall_seconds"] = wall;
  j["run_wall_time_s"] = wall;
  j["finished_at"] = utc_now();
  return j;
}

std::vector<long> pending_runs(const Suite& suite, const std::vector<BenchRun>& runs, const RecordFile& existing) {
  // Every recorded run must be one of this suite's (a suite may grow, e.g. more seeds, but a
  // different suite's records would end up in this summary), made with the same configuration
  // and by the same receptune.
  std::map<std::string, const BenchRun*> planned;
  for (const auto& run : runs) planned[run_key(suite.cells[run.cell].id, run.seed)] = &run;
  std::map<size_t, nlohmann::json> cell_configs;  // by cell index, computed when first needed
  std::set<std::string> done;
  for (const auto& r : existing.records) {
    const std::string k = record_key(r);
    done.insert(k);
    auto p = planned.find(k);
    if (p == planned.end())
      throw Error("runs.jsonl holds the run '" + k + "', which this suite does not have (another suite's bench?); "
                  "use another --out");
    if (!r.contains("config") || !r.contains("config_hash"))
      throw Error("runs.jsonl: run " + k + " has no config (written by an older receptune); use another --out");
    if (r.value("git_commit", "") != git_commit() || r.value("receptune_version", "") != receptune_version())
      throw Error("runs.jsonl: run " + k + " was made by receptune " + r.value("receptune_version", "?") + " at commit " +
                  r.value("git_commit", "?") + ", this is " + receptune_version() + " at " + git_commit() +
                  "; use another --out");
    const size_t c = p->second->cell;
    auto it = cell_configs.find(c);
    if (it == cell_configs.end()) {
      const BenchCell& cell = suite.cells[c];
      const Problem problem = load_problem(cell.problem);
      std::shared_ptr<const Controller> ctrl(controller_registry().create(cell.controller));
      const Loop loop(problem.plant, ctrl, problem.delay);
      it = cell_configs.emplace(c, cell_config(suite, cell, problem, loop)).first;
    }
    const nlohmann::json want = run_config(it->second, p->second->seed);
    if (const std::string d = first_difference(r["config"], want, "config"); !d.empty())
      throw Error("runs.jsonl: run " + k + " was made with another configuration than this suite gives (" + d +
                  "); use another --out");
  }
  std::vector<long> todo;
  for (size_t i = 0; i < runs.size(); ++i)
    if (!done.count(run_key(suite.cells[runs[i].cell].id, runs[i].seed))) todo.push_back(static_cast<long>(i));
  return todo;
}

std::string default_out_dir(const Suite& suite) { return "bench-" + safe_file_part(suite.name); }

namespace {

using Clock = std::chrono::steady_clock;

/// Runs `mine` (indices into `runs`) on `jobs` threads; records go to `deliver`. The calling
/// thread meanwhile does the MPI traffic (rank 0 receives and writes, the others send) and ticks.
void run_pending(const Suite& suite, const std::vector<BenchRun>& runs, const std::vector<long>& mine, long jobs,
                 const MpiSession& mpi, RecordWriter* writer, BenchObserver& observer) {
  const bool root = mpi.rank() == 0;
  std::mutex queue_mutex, observer_mutex;
  std::deque<std::string> outbox;  // finished records waiting to be sent (ranks > 0)
  std::atomic<size_t> next{0};
  std::atomic<size_t> workers_left{0};
  std::atomic<bool> stop{false};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto record_done = [&](const std::string& line, const nlohmann::json& rec) {
    writer->write(line);
    std::lock_guard<std::mutex> lock(observer_mutex);
    try {
      observer.finished(rec);
    } catch (...) {
      // Stop before the lock is released: a worker waiting for it has written its record and must
      // see the stop before it starts another run (at most one run per worker after the failure).
      stop = true;
      throw;
    }
  };
  auto worker = [&] {
    try {
      for (size_t i = next++; i < mine.size() && !stop; i = next++) {
        const BenchRun& run = runs[static_cast<size_t>(mine[i])];
        nlohmann::json rec = execute_run(suite, suite.cells[run.cell], run.seed);
        rec["threads"] = jobs;
        if (root) {
          record_done(rec.dump(), rec);
        } else {
          std::lock_guard<std::mutex> lock(queue_mutex);
          outbox.push_back(rec.dump());
        }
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
            record_done(msg, nlohmann::json::parse(msg));
          } catch (const std::exception& e) {
            std::fprintf(stderr, "receptune: error: %s\n", one_line(e.what()).c_str());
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
      std::lock_guard<std::mutex> lock(observer_mutex);
      observer.tick();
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
        std::fprintf(stderr, "receptune: error: %s\n", one_line(e.what()).c_str());
      }
      mpi.abort(2);
    }
    std::rethrow_exception(failure);
  }
}

}  // namespace

BenchOutcome run_bench(const std::string& suite_path, const BenchOptions& options, BenchObserver& observer) {
  namespace fs = std::filesystem;
  const auto start = Clock::now();
  MpiSession mpi;
  const bool root = mpi.rank() == 0;
  BenchOutcome outcome;
  outcome.root = root;
  long jobs = options.jobs;
  if (jobs < 0 || jobs > 1024) throw Error("jobs must be between 1 and 1024");
  if (jobs == 0) jobs = mpi.active() ? 1 : std::max(1L, static_cast<long>(std::thread::hardware_concurrency()));

  // Everything is checked before any run starts; under MPI every rank checks (same input).
  Suite suite;
  std::string error;
  std::vector<std::string> references;
  try {
    suite = load_suite(suite_path);
    validate_suite(suite);
    references = check_suite_references(suite);  // a reference the analysis does not confirm: refused
  } catch (const Error& e) {
    error = e.what();
  }
  if (!mpi.all_ok(error.empty())) {
    if (root) throw Error(error.empty() ? "the suite failed to validate on another MPI rank" : error);
    outcome.failed_elsewhere = true;
    return outcome;
  }
  const std::vector<BenchRun> runs = expand_runs(suite);
  const fs::path dir(options.out_dir.empty() ? default_out_dir(suite) : options.out_dir);
  const std::string jsonl = (dir / "runs.jsonl").string();

  // Rank 0 takes the folder (the lock on runs.jsonl), decides what is left to do and tells the
  // others.
  std::vector<long> todo;
  std::unique_ptr<RecordWriter> writer;
  bool abort = false;
  if (root) {
    try {
      std::error_code ec;
      if (fs::exists(fs::symlink_status(jsonl, ec)) && !options.resume)
        throw Error("'" + jsonl + "' exists: use --resume to continue that bench, or another --out");
      fs::create_directories(dir, ec);
      if (ec) throw Error("cannot create output folder '" + dir.string() + "': " + ec.message());
      writer = std::make_unique<RecordWriter>(jsonl);
      todo = pending_runs(suite, runs, writer->existing());
    } catch (const Error&) {
      abort = true;
      mpi.broadcast(todo, abort);
      throw;
    }
  }
  mpi.broadcast(todo, abort);
  if (abort) {
    outcome.failed_elsewhere = true;
    return outcome;
  }
  if (root) {  // said once the folder is taken
    const long missing = std::count(references.begin(), references.end(), std::string());
    if (missing > 0)
      observer.note(std::to_string(missing) + " of " + std::to_string(references.size()) +
                    " suite cells have no [[reference]] value in their problem file; their targets use the best of this bench");
  }

  std::vector<long> mine;
  for (size_t i = static_cast<size_t>(mpi.rank()); i < todo.size(); i += static_cast<size_t>(mpi.size()))
    mine.push_back(todo[i]);
  if (root) {
    if (writer->existing().truncated_tail) observer.note("dropping the truncated last line of " + jsonl);
    writer->drop_truncated_tail();
    observer.planned({suite.name, jsonl, runs.size(), suite.cells.size(), todo.size(), jobs, mpi.size()});
  }
  run_pending(suite, runs, mine, jobs, mpi, writer.get(), observer);
  outcome.runs_this_session = mine.size();
  if (!root) return outcome;
  writer.reset();

  const RecordFile all = read_records(jsonl);
  outcome.runs_this_session = todo.size();
  outcome.records = all.records.size();
  outcome.wall_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  check_records_agree(all.records, std::vector<std::string>(all.records.size(), jsonl));
  outcome.files = write_summary(all.records, dir.string());
  return outcome;
}

std::vector<std::string> summarize_folders(const std::vector<std::string>& dirs, const std::string& out_dir,
                                           BenchObserver& observer) {
  namespace fs = std::filesystem;
  if (dirs.empty()) throw Error("no folder to summarize");
  std::vector<nlohmann::json> records;
  std::vector<std::string> origins;
  for (const std::string& d : dirs) {
    const std::string path = (fs::path(d) / "runs.jsonl").string();
    std::error_code ec;
    if (!fs::exists(fs::symlink_status(path, ec))) throw Error("no '" + path + "' to summarize");
    RecordFile rf = read_records(path);
    if (rf.records.empty()) throw Error("'" + path + "' holds no complete records");
    if (rf.truncated_tail) observer.note("ignoring the truncated last line of " + path);
    for (auto& r : rf.records) {
      records.push_back(std::move(r));
      origins.push_back(path);
    }
  }
  check_records_agree(records, origins);
  const std::string out = out_dir.empty() ? dirs.front() : out_dir;
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw Error("cannot create output folder '" + out + "': " + ec.message());
  return write_summary(records, out);
}

}  // namespace receptune::bench
