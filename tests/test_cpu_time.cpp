// CPU time of a run that uses several threads (receptune/cpu_time.hpp): the gate's worker threads
// add their CPU time to the account of the thread that created them, so a bench record's
// cpu_seconds counts every thread of the run. Checked with an objective that burns a known amount
// of its own thread's CPU time per point (thread CPU clocks, not wall timing): the account holds
// at least what the worker threads burnt, and a bench record with `threads = 2` at least what its
// search's cost record (caller + live workers) says.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <receptune/bench/runner.hpp>
#include <receptune/bench/suite.hpp>
#include <receptune/cpu_time.hpp>
#include <receptune/optimizer.hpp>

namespace fs = std::filesystem;

namespace receptune {
namespace {

constexpr double kBurn = 2e-3;  // CPU seconds burnt per point

/// f = |x|^2 on [-1, 1]^2; each point burns kBurn of its thread's CPU time, booked per thread.
/// With `pair`, the first point waits (up to 10 s) until a second point has started, so that with
/// two threads the worker thread surely computes some points whatever the scheduling.
class Burner : public Objective {
 public:
  struct Shared {
    std::atomic<long> started{0};
    std::mutex mutex;
    std::map<std::thread::id, double> burnt;
  };
  Burner(std::shared_ptr<Shared> s, bool pair) : shared_(std::move(s)), pair_(pair) {}
  int dimension() const override { return 2; }
  void bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    lower = Eigen::VectorXd::Constant(2, -1.0);
    upper = Eigen::VectorXd::Constant(2, 1.0);
  }
  void fitness(const Eigen::VectorXd& x, Fitness& out) override {
    if (++shared_->started == 1 && pair_) {
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      while (shared_->started < 2 && std::chrono::steady_clock::now() < until) std::this_thread::yield();
    }
    const double t0 = thread_cpu_seconds();
    double t = t0;
    volatile double sink = 0.0;
    while ((t = thread_cpu_seconds()) - t0 < kBurn) sink = sink + 1.0;
    {
      std::lock_guard<std::mutex> lock(shared_->mutex);
      shared_->burnt[std::this_thread::get_id()] += t - t0;
    }
    out.f = x.squaredNorm();
  }
  ThreadSafety thread_safety() const override { return ThreadSafety::clone; }
  std::unique_ptr<Objective> clone() const override { return std::make_unique<Burner>(shared_, pair_); }

 private:
  std::shared_ptr<Shared> shared_;
  bool pair_;
};

struct Burnt {
  double caller = 0.0, others = 0.0, cost_cpu = 0.0;
};

Burnt run_batches(int threads) {
  auto shared = std::make_shared<Burner::Shared>();
  Burner objective(shared, threads > 1);
  RunOptions ro;
  ro.budget = 1000;
  ro.threads = threads;
  Burnt b;
  {
    Tracker gate(objective, ro);
    std::vector<Eigen::VectorXd> X;
    for (int i = 0; i < 40; ++i) X.push_back(Eigen::Vector2d(-1.0 + 0.05 * i, 0.5));
    std::vector<Evaluation> e;
    gate.evaluate_batch(X, e);
    gate.evaluate_batch(X, e);
    b.cost_cpu = gate.result("end").cost.cpu_seconds;
  }  // the gate's pool is gone: its workers have booked their CPU time
  for (const auto& [id, s] : shared->burnt) (id == std::this_thread::get_id() ? b.caller : b.others) += s;
  return b;
}

TEST(CpuAccount, HoldsTheCpuTimeOfTheGateWorkerThreads) {
  CpuAccount account;
  Burnt b;
  {
    ScopedCpuAccount scope(account);
    b = run_batches(2);
  }
  ASSERT_GT(b.others, 0.0) << "the worker thread computed some points";
  // The worker's whole life is booked: at least what it burnt in the objective, and not much more
  // (waiting for batches costs next to nothing; 0.5 s is far above any scheduler overhead).
  EXPECT_GE(account.seconds(), b.others);
  EXPECT_LE(account.seconds(), b.others + 0.5);
  // The gate's own cost record (caller + live workers) holds both threads' burning too.
  EXPECT_GE(b.cost_cpu, b.caller + b.others - 1e-3);
}

TEST(CpuAccount, OnlyTheInstallingThreadsPoolsBookAndScopesNest) {
  CpuAccount outer, inner;
  EXPECT_EQ(current_cpu_account(), nullptr);
  {
    ScopedCpuAccount a(outer);
    {
      ScopedCpuAccount b(inner);
      EXPECT_EQ(current_cpu_account(), &inner);
      run_batches(2);
    }
    EXPECT_EQ(current_cpu_account(), &outer);
    // A pool created on another thread (no account installed there) books nothing here.
    std::thread([] { run_batches(2); }).join();
  }
  EXPECT_EQ(current_cpu_account(), nullptr);
  EXPECT_GT(inner.seconds(), 0.0);
  EXPECT_EQ(outer.seconds(), 0.0);
  // One thread: no pool, nothing to book.
  CpuAccount single;
  {
    ScopedCpuAccount s(single);
    run_batches(1);
  }
  EXPECT_EQ(single.seconds(), 0.0);
}

// A bench run with threads = 2 (de's generations as batches on the gate's two threads): the
// record's cpu_seconds holds the worker thread's CPU time, so it is at least the search's own cost
// record (caller + worker while the search ran; the record adds loading and verification).
TEST(CpuAccount, BenchRecordCountsEveryThreadOfTheRun) {
  const fs::path dir = fs::temp_directory_path() / ("receptune-test-cpu-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path suite_path = dir / "threads.toml";
  std::ofstream(suite_path) << "name = \"threads\"\nseeds = [1]\nthreads = 2\n[budget]\nevaluations = 800\n"
                            << "[[cells]]\nproblem = \"" << RECEPTUNE_SOURCE_DIR
                            << "/benchmarks/problems/two_dof_colocated_tau5.toml\"\ncontroller = \"PID\"\n"
                            << "formulation = \"F5-IAE\"\noptimizers = [\"de\"]\n";
  const bench::Suite suite = bench::load_suite(suite_path.string());
  bench::validate_suite(suite);
  ASSERT_EQ(suite.cells.size(), 1u);
  const nlohmann::json r = bench::execute_run(suite, suite.cells[0], 1);
  fs::remove_all(dir);
  ASSERT_TRUE(r.contains("cost")) << r.dump();
  const double record = r.at("cpu_seconds"), search = r.at("cost").at("cpu_seconds");
  EXPECT_GT(search, 0.0);
  EXPECT_GE(record, search - 1e-3) << "1 ms: the clocks' granularity";
}

}  // namespace
}  // namespace receptune
