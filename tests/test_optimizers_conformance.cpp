// Conformance of every optimizer configuration with the gate's contract (optimizer.hpp). The
// configurations come from the registry (every registered optimizer with its defaults) and from
// the optimizer variants of benchmarks/suites/papers.toml, plus the example plugins of
// plugins/examples (built in the tree), so a new optimizer, example plugin or suite variant gets
// these tests without editing any list here. Small toys and budgets keep it fast.
// Checked for each: the budget is never exceeded (counted by the objective itself, independently
// of the gate), the same seed gives the same run, two seeds give two runs, no point outside the
// box reaches the objective, and an objective that throws (a std::exception or an int) or
// returns NaN ends the run cleanly with the best point kept.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <receptune/bench/suite.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/plugin_loader.hpp>
#include <receptune/registry.hpp>

#include "test_support.hpp"

namespace receptune {
namespace {

/// min |x - c|^2 s.t. x0 + x1 + x2 <= 1 on [-2, 2]^3, c = (0.9, 0.4, -0.3) (the constraint is
/// active at the optimum). Counts its own calls and the points outside the box; optional faults.
class CountingToy : public testing_support::BoxObjective {
 public:
  enum class Fault { none, throws_error, throws_int, nan_half };
  explicit CountingToy(Fault fault = Fault::none, long fault_at = 50)
      : BoxObjective(3, -2.0, 2.0, 1), fault_(fault), fault_at_(fault_at) {}
  /// Thread-safe for the --threads check: clones share atomic counters (fault-free only).
  static CountingToy threaded() {
    CountingToy t;
    t.shared_ = std::make_shared<Shared>();
    return t;
  }
  ThreadSafety thread_safety() const override { return shared_ ? ThreadSafety::clone : ThreadSafety::none; }
  std::unique_ptr<Objective> clone() const override {
    if (!shared_) return nullptr;
    auto copy = std::make_unique<CountingToy>();
    copy->shared_ = shared_;
    return copy;
  }
  long shared_calls() const { return shared_ ? shared_->calls.load() : calls; }
  void fitness(const Eigen::VectorXd& x, Fitness& out) override {
    if (shared_) {
      ++shared_->calls;
      if (!((x.array() >= -2.0) && (x.array() <= 2.0)).all()) ++shared_->outside;
      out.f = (x - Eigen::Vector3d(0.9, 0.4, -0.3)).squaredNorm();
      out.c_ineq.resize(1);
      out.c_ineq[0] = x.sum() - 1.0;
      return;
    }
    ++calls;
    for (Eigen::Index i = 0; i < x.size(); ++i)
      if (!(x[i] >= -2.0 && x[i] <= 2.0)) ++outside;
    if (calls >= fault_at_ && fault_ == Fault::throws_error) throw std::runtime_error("toy failure");
    if (calls >= fault_at_ && fault_ == Fault::throws_int) throw 42;
    out.f = (x - Eigen::Vector3d(0.9, 0.4, -0.3)).squaredNorm();
    out.c_ineq.resize(1);
    out.c_ineq[0] = x.sum() - 1.0;
    if (fault_ == Fault::nan_half && calls % 2 == 0) out.f = std::numeric_limits<double>::quiet_NaN();
  }
  long calls = 0;
  long outside = 0;
  long shared_outside() const { return shared_ ? shared_->outside.load() : outside; }

 private:
  struct Shared {
    std::atomic<long> calls{0}, outside{0};
  };
  Fault fault_;
  long fault_at_;
  std::shared_ptr<Shared> shared_;
};

struct Config {
  std::string label, name;
  std::vector<std::pair<std::string, std::string>> options;
};

/// The example plugins (plugins/examples, built in the tree) join the registry first, so that
/// they are checked like the built-ins.
void load_example_plugins() {
  static const bool loaded = [] {
    std::vector<std::string> files;
    for (const auto& f : std::filesystem::directory_iterator(RECEPTUNE_EXAMPLE_PLUGIN_DIR))
      if (f.path().extension() == ".so") files.push_back(f.path().string());
    std::sort(files.begin(), files.end());
    for (const std::string& f : files) load_plugin(f);
    return !files.empty();
  }();
  if (!loaded) throw Error("no example plugin in " RECEPTUNE_EXAMPLE_PLUGIN_DIR);
}

std::vector<Config> configurations() {
  load_example_plugins();
  std::vector<Config> out;
  std::set<std::string> seen;
  auto add = [&](Config c) {
    std::string key = c.name;
    for (const auto& [k, v] : c.options) key += " " + k + "=" + v;
    if (seen.insert(key).second) out.push_back(std::move(c));
  };
  for (const auto& e : optimizer_registry().entries()) add({e.name, e.name, {}});
  const bench::Suite papers = bench::load_suite(std::string(RECEPTUNE_SOURCE_DIR) + "/benchmarks/suites/papers.toml");
  for (const auto& cell : papers.cells) add({cell.optimizer.label, cell.optimizer.name, cell.optimizer.options});
  return out;
}

OptimizationResult solve(const Config& c, Objective& objective, long budget, std::uint64_t seed, int threads = 1) {
  std::unique_ptr<Optimizer> opt = optimizer_registry().create(c.name);
  for (const auto& [k, v] : c.options) opt->set_option(k, v);
  RunOptions ro;
  ro.budget = budget;
  ro.seed = seed;
  ro.threads = threads;
  opt->validate(objective);
  Tracker gate(objective, ro);
  return run_optimizer(*opt, gate);
}

bool in_box(const Eigen::VectorXd& x) { return x.size() == 3 && (x.array().abs() <= 2.0).all(); }

class Conformance : public ::testing::TestWithParam<Config> {};

TEST_P(Conformance, NeverExceedsTheBudgetCountedIndependently) {
  for (const long budget : {1L, 37L, 200L}) {
    CountingToy toy;
    const OptimizationResult r = solve(GetParam(), toy, budget, 1);
    EXPECT_LE(toy.calls, budget) << r.stop_reason;
    EXPECT_EQ(toy.calls, r.evaluations) << "the gate counted what the objective saw";
    EXPECT_EQ(r.cost.evaluations, r.evaluations);
    EXPECT_EQ(toy.outside, 0) << "a point outside the box reached the objective";
    if (r.evaluations > 0) EXPECT_TRUE(in_box(r.best));
    EXPECT_NE(r.status, RunStatus::optimizer_failed) << r.stop_reason;
  }
}

TEST_P(Conformance, SameSeedSameRunOtherSeedOtherRun) {
  CountingToy a, b, c;
  const OptimizationResult ra = solve(GetParam(), a, 300, 7);
  const OptimizationResult rb = solve(GetParam(), b, 300, 7);
  const OptimizationResult rc = solve(GetParam(), c, 300, 8);
  EXPECT_EQ(ra.best, rb.best);
  EXPECT_EQ(ra.history, rb.history);
  EXPECT_EQ(ra.evaluations, rb.evaluations);
  EXPECT_TRUE(ra.best != rc.best || ra.history != rc.history) << "seeds 7 and 8 gave the same run";
}

TEST_P(Conformance, SurvivesAThrowingObjectiveAndKeepsTheBest) {
  for (const CountingToy::Fault fault : {CountingToy::Fault::throws_error, CountingToy::Fault::throws_int}) {
    CountingToy toy(fault, 30);
    const OptimizationResult r = solve(GetParam(), toy, 300, 1);
    EXPECT_EQ(r.status, RunStatus::objective_failed) << r.stop_reason;
    EXPECT_EQ(r.evaluations, 29) << "every point before the failure was recorded, none after";
    EXPECT_TRUE(in_box(r.best)) << "the best point found before the failure is kept";
    EXPECT_TRUE(std::isfinite(r.best_evaluation.f));
  }
}

TEST_P(Conformance, SurvivesNanValues) {
  CountingToy toy(CountingToy::Fault::nan_half);
  const OptimizationResult r = solve(GetParam(), toy, 200, 1);
  EXPECT_LE(toy.calls, 200);
  EXPECT_NE(r.status, RunStatus::optimizer_failed) << r.stop_reason;
  ASSERT_TRUE(in_box(r.best));
  EXPECT_TRUE(std::isfinite(r.best_evaluation.f)) << "a NaN point never becomes the best";
}

// --threads: the same run, bit for bit, on 1 and 2 threads (batches committed in index order),
// including a budget that ends inside a generation; the objective saw exactly what was counted.
TEST_P(Conformance, ThreadsGiveBitIdenticalRuns) {
  for (const long budget : {37L, 300L}) {
    CountingToy one = CountingToy::threaded(), two = CountingToy::threaded();
    const OptimizationResult r1 = solve(GetParam(), one, budget, 5, 1);
    const OptimizationResult r2 = solve(GetParam(), two, budget, 5, 2);
    EXPECT_EQ(r1.best, r2.best);
    EXPECT_EQ(r1.history, r2.history);
    EXPECT_EQ(r1.evaluations, r2.evaluations);
    EXPECT_EQ(r1.feasible_points, r2.feasible_points);
    EXPECT_EQ(r1.status, r2.status) << r1.stop_reason << " / " << r2.stop_reason;
    EXPECT_EQ(r1.stop_reason, r2.stop_reason);
    EXPECT_EQ(two.shared_calls(), r2.evaluations) << "every point computed on a thread was counted";
    EXPECT_LE(r2.evaluations, budget);
    EXPECT_EQ(two.shared_outside(), 0);
  }
}

INSTANTIATE_TEST_SUITE_P(EveryOptimizer, Conformance, ::testing::ValuesIn(configurations()),
                         [](const ::testing::TestParamInfo<Config>& info) {
                           std::string s = info.param.label;
                           for (char& ch : s)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return s;
                         });

}  // namespace
}  // namespace receptune
