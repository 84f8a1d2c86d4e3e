// The gate's batches (optimizer.hpp, Tracker::evaluate_batch): computed on threads, committed in
// index order. Checked here at the gate itself, with an objective that records what it saw:
// the points really are spread over threads, the count / best / history do not depend on the
// thread count, a batch the budget cuts commits its first remaining() points (the same for any
// thread count), a failing point commits the ones before it, and the work of every clone is in
// the cost record.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include <receptune/optimizer.hpp>

#include "test_support.hpp"

namespace receptune {
namespace {

/// f = sum of squares on [-1, 1]^2; c = x0 - 0.5. Clones share the counters; optional failure at
/// one point (x0 == fail_x0) and an optional pause per point (to make the threads overlap).
class Recorder : public testing_support::BoxObjective {
 public:
  struct Shared {
    std::atomic<long> calls{0};
    std::mutex mutex;
    std::set<std::thread::id> threads;
  };
  explicit Recorder(std::shared_ptr<Shared> shared, double fail_x0 = 99.0, int pause_us = 0)
      : BoxObjective(2, -1.0, 1.0, 1), shared_(std::move(shared)), fail_x0_(fail_x0), pause_us_(pause_us) {}
  void fitness(const Eigen::VectorXd& x, Fitness& out) override {
    ++shared_->calls;
    ++work_.assessments;
    {
      std::lock_guard<std::mutex> lock(shared_->mutex);
      shared_->threads.insert(std::this_thread::get_id());
    }
    if (pause_us_ > 0) std::this_thread::sleep_for(std::chrono::microseconds(pause_us_));
    if (x[0] == fail_x0_) throw std::runtime_error("bad point");
    out.f = x.squaredNorm();
    out.c_ineq.resize(1);
    out.c_ineq[0] = x[0] - 0.5;
  }
  ThreadSafety thread_safety() const override { return ThreadSafety::clone; }
  std::unique_ptr<Objective> clone() const override {
    return std::make_unique<Recorder>(shared_, fail_x0_, pause_us_);
  }
  WorkCount work() const override { return work_; }

 private:
  std::shared_ptr<Shared> shared_;
  double fail_x0_;
  int pause_us_;
  WorkCount work_;
};

std::vector<Eigen::VectorXd> points(int count) {
  std::vector<Eigen::VectorXd> X;
  for (int i = 0; i < count; ++i) X.push_back(Eigen::Vector2d(-1.0 + 2.0 * i / count, 0.9 - 1.7 * i / count));
  return X;
}

struct Outcome {
  OptimizationResult result;
  long calls = 0;
  std::size_t threads_seen = 0;
  bool stopped = false;
  std::string fault;
};

Outcome run_batches(int threads, long budget, double fail_x0 = 99.0, int pause_us = 0) {
  auto shared = std::make_shared<Recorder::Shared>();
  Recorder objective(shared, fail_x0, pause_us);
  RunOptions ro;
  ro.budget = budget;
  ro.threads = threads;
  Tracker gate(objective, ro);
  Outcome o;
  std::vector<Evaluation> e;
  try {
    const std::vector<Eigen::VectorXd> X = points(40);
    gate.evaluate_batch(X, e);
    gate.evaluate_batch(X, 10, 20, e);
    gate.evaluate_batch(X, e);
  } catch (const StopRequest&) {
    o.stopped = true;
  } catch (const ObjectiveFault& f) {
    o.fault = f.what();
  }
  o.result = gate.result("end");
  o.calls = shared->calls.load();
  o.threads_seen = shared->threads.size();
  return o;
}

TEST(GateBatches, ComputedOnSeveralThreadsAndCommittedInOrder) {
  // 200 us per point so that both threads take part whatever the scheduling.
  const Outcome one = run_batches(1, 1000, 99.0, 200), two = run_batches(2, 1000, 99.0, 200);
  EXPECT_EQ(one.threads_seen, 1u);
  EXPECT_EQ(two.threads_seen, 2u) << "the second thread computed some points";
  EXPECT_FALSE(two.stopped);
  EXPECT_EQ(two.result.evaluations, 100);
  EXPECT_EQ(two.calls, 100);
  EXPECT_EQ(one.result.history, two.result.history);
  EXPECT_EQ(one.result.best, two.result.best);
  EXPECT_EQ(one.result.feasible_points, two.result.feasible_points);
  EXPECT_EQ(two.result.cost.assessments, 100) << "the clones' work is in the cost record";
}

TEST(GateBatches, BudgetInsideABatchCommitsItsFirstPointsForAnyThreadCount) {
  // 40 + 20 fit; the third batch is cut after 7 of its 40 points.
  for (const int threads : {1, 2, 3}) {
    const Outcome o = run_batches(threads, 67);
    EXPECT_TRUE(o.stopped) << threads;
    EXPECT_EQ(o.result.evaluations, 67);
    EXPECT_EQ(o.calls, 67) << "no point beyond the budget was computed";
    EXPECT_EQ(o.result.history, run_batches(1, 67).result.history);
  }
}

TEST(GateBatches, AFailingPointCommitsTheOnesBeforeIt) {
  const double fail = points(40)[25][0];  // point 25 of the first batch
  for (const int threads : {1, 2}) {
    const Outcome o = run_batches(threads, 1000, fail);
    EXPECT_NE(o.fault.find("bad point"), std::string::npos) << o.fault;
    EXPECT_EQ(o.result.evaluations, 25) << threads;
    EXPECT_LE(o.calls, 40) << "work on later points is discarded, never beyond the batch";
  }
}

/// f = |x|^2 on [-1, 1]^2, feasible when x0 <= 0.5 (c = x0 - 0.5); the exact re-check (confirm)
/// refuses points with x1 > 0.25 (its c is 1: the fast values under-resolved them) and counts
/// its own work, so both the re-checks computed ahead and the ones the commit computes itself
/// (after a refusal) occur. The fast f is 1e-3 below the exact one, so that re-evaluated copies
/// of the best exercise the like-with-like rule (optimizer.hpp, RE-CHECKS) on threads too.
class Rechecked : public testing_support::BoxObjective {
 public:
  Rechecked() : BoxObjective(2, -1.0, 1.0, 1) {}
  void fitness(const Eigen::VectorXd& x, Fitness& out) override {
    ++work_.assessments;
    std::this_thread::sleep_for(std::chrono::microseconds(50));  // make the threads overlap
    out.f = x.squaredNorm() - 1e-3;
    out.c_ineq.resize(1);
    out.c_ineq[0] = x[0] - 0.5;
  }
  bool can_confirm() const override { return true; }
  void confirm(const Eigen::VectorXd& x, Fitness& out) override {
    ++work_.exact_analyses;
    ++work_.simulations;  // stands for the re-check's own work in the cost record
    out.f = x.squaredNorm();
    out.c_ineq.resize(1);
    out.c_ineq[0] = x[1] > 0.25 ? 1.0 : x[0] - 0.5;
  }
  ThreadSafety thread_safety() const override { return ThreadSafety::clone; }
  std::unique_ptr<Objective> clone() const override { return std::make_unique<Rechecked>(*this); }
  WorkCount work() const override { return work_; }

 private:
  WorkCount work_;
};

TEST(GateBatches, ReChecksAheadOnThreadsGiveTheOneThreadRun) {
  // Points in a scrambled order (a multiplicative sequence), so the best changes often inside a
  // batch and some candidates are refused by the re-check.
  std::vector<Eigen::VectorXd> X;
  for (int i = 0; i < 60; ++i) {
    const double a = std::fmod(0.6180339887 * (i + 1), 1.0), b = std::fmod(0.7548776662 * (i + 1), 1.0);
    X.push_back(Eigen::Vector2d(2.0 * a - 1.0, 2.0 * b - 1.0));
  }
  auto run = [&](int threads, long& discarded) {
    Rechecked objective;
    RunOptions ro;
    ro.budget = 1000;
    ro.threads = threads;
    Tracker gate(objective, ro);
    std::vector<Evaluation> e;
    gate.evaluate_batch(X, e);
    gate.evaluate_batch(X, 5, 30, e);
    Fitness smooth;
    ModelDerivatives d;
    gate.evaluate_model(Eigen::Vector2d(0.05, -0.1), smooth, &d);  // 1 + 2 points, one batch
    discarded = gate.discarded_checks();
    OptimizationResult r = gate.result("end");
    r.pool.push_back(d.grad_f);  // the differences are part of what must agree
    return r;
  };
  long d1 = 0;
  const OptimizationResult one = run(1, d1);
  EXPECT_EQ(d1, 0) << "one thread computes no re-check ahead";
  EXPECT_GT(one.cost.exact_checks, 3);
  EXPECT_GT(one.cost.exact_rejections, 0) << "the refusal path is exercised";
  for (const int threads : {2, 3}) {
    long discarded = 0;
    const OptimizationResult r = run(threads, discarded);
    EXPECT_EQ(r.history, one.history) << threads;
    EXPECT_EQ(r.best, one.best);
    EXPECT_EQ(r.pool, one.pool);
    EXPECT_EQ(r.evaluations, 93);
    EXPECT_EQ(r.cost.exact_checks, one.cost.exact_checks);
    EXPECT_EQ(r.cost.exact_rejections, one.cost.exact_rejections);
    EXPECT_EQ(r.cost.assessments, one.cost.assessments);
    EXPECT_EQ(r.cost.simulations, one.cost.simulations)
        << "re-checks computed ahead and not needed (" << discarded << ") are not counted";
    EXPECT_EQ(r.cost.simulations, r.cost.exact_checks);
  }
}

// Tracker::evaluate_scan: a walk that stops at the 4th point the gate records as feasible. The
// scan's record (count, best, history, the cost's work and re-checks) must be the walk's made one
// point at a time with evaluate(), for any thread count: the points computed ahead beyond the
// stop, and their re-checks, are not counted.
std::vector<Eigen::VectorXd> scrambled(int count) {
  std::vector<Eigen::VectorXd> X;
  for (int i = 0; i < count; ++i) {
    const double a = std::fmod(0.6180339887 * (i + 1), 1.0), b = std::fmod(0.7548776662 * (i + 1), 1.0);
    X.push_back(Eigen::Vector2d(2.0 * a - 1.0, 2.0 * b - 1.0));
  }
  return X;
}

struct ScanRecord {
  OptimizationResult result;
  std::size_t reached = 0;
};

ScanRecord walk_or_scan(int threads, bool scan, std::size_t chunk) {
  Rechecked objective;
  RunOptions ro;
  ro.budget = 1000;
  ro.threads = threads;
  Tracker gate(objective, ro);
  const std::vector<Eigen::VectorXd> X = scrambled(60);
  int feasible = 0;
  const auto stop = [&](const Evaluation& e) { return e.feasible() && ++feasible == 4; };
  ScanRecord r;
  if (!scan) {
    while (r.reached < X.size())
      if (stop(gate.evaluate(X[r.reached++]))) break;
  } else {
    // In pieces of `chunk` points, as detuned_population walks its ray.
    std::vector<Evaluation> e;
    bool stopped = false;
    for (std::size_t first = 0; first < X.size() && !stopped; first += chunk) {
      const std::vector<Eigen::VectorXd> piece(X.begin() + static_cast<long>(first),
                                               X.begin() + static_cast<long>(std::min(X.size(), first + chunk)));
      r.reached += gate.evaluate_scan(piece, e, [&](std::size_t i) { return stopped = stop(e[i]); });
    }
  }
  r.result = gate.result("end");
  return r;
}

TEST(GateScans, AScanRecordsThePointByPointWalk) {
  const ScanRecord walk = walk_or_scan(1, false, 0);
  EXPECT_GT(walk.result.cost.exact_checks, 1);
  EXPECT_GT(walk.result.cost.exact_rejections, 0) << "a refused candidate: the scan goes on past it";
  EXPECT_LT(walk.reached, 40u) << "the walk stops well before the end";
  for (const int threads : {1, 2, 3})
    for (const std::size_t chunk : {std::size_t{4}, std::size_t{60}}) {
      const ScanRecord s = walk_or_scan(threads, true, chunk);
      EXPECT_EQ(s.reached, walk.reached) << threads << " " << chunk;
      EXPECT_EQ(s.result.evaluations, walk.result.evaluations);
      EXPECT_EQ(s.result.history, walk.result.history);
      EXPECT_EQ(s.result.best, walk.result.best);
      EXPECT_EQ(s.result.pool, walk.result.pool);
      EXPECT_EQ(s.result.cost.assessments, walk.result.cost.assessments) << "points beyond the stop not counted";
      EXPECT_EQ(s.result.cost.simulations, walk.result.cost.simulations) << "nor their re-checks";
      EXPECT_EQ(s.result.cost.exact_checks, walk.result.cost.exact_checks);
      EXPECT_EQ(s.result.cost.exact_rejections, walk.result.cost.exact_rejections);
    }
}

TEST(GateScans, FailuresAndTheBudgetAsAWalkMeetsThem) {
  const std::vector<Eigen::VectorXd> X = points(40);
  // A scan of X stopping at point `at`, on a gate with `budget` whose objective fails at point
  // `fail` (none: 40): whether it threw the budget's StopRequest or an ObjectiveFault, and what
  // the gate counted.
  struct Scan {
    std::size_t reached = 0;
    bool budget = false, fault = false;
    long evaluations = 0, assessments = 0, calls = 0;
  };
  const auto scan = [&](int threads, std::size_t at, std::size_t fail, long budget) {
    auto shared = std::make_shared<Recorder::Shared>();
    Recorder objective(shared, fail < X.size() ? X[fail][0] : 99.0);
    RunOptions ro;
    ro.threads = threads;
    ro.budget = budget;
    Tracker gate(objective, ro);
    std::vector<Evaluation> e;
    Scan s;
    try {
      s.reached = gate.evaluate_scan(X, e, [&](std::size_t i) { return i == at; });
    } catch (const StopRequest&) {
      s.budget = true;
    } catch (const ObjectiveFault&) {
      s.fault = true;
    }
    s.evaluations = gate.evaluations();
    s.assessments = gate.cost().assessments;
    s.calls = shared->calls.load();
    return s;
  };
  for (const int threads : {1, 2}) {
    // A point beyond the stop fails: the walk never reaches it, nor does the scan.
    const Scan beyond = scan(threads, 9, 30, 1000);
    EXPECT_FALSE(beyond.fault) << threads;
    EXPECT_EQ(beyond.reached, 10u);
    EXPECT_EQ(beyond.evaluations, 10);
    EXPECT_EQ(beyond.assessments, 10) << "the points computed beyond the stop are not counted";
    // A point before the stop fails: the ones before it are committed, then the fault.
    const Scan before = scan(threads, 9, 5, 1000);
    EXPECT_TRUE(before.fault) << threads;
    EXPECT_EQ(before.evaluations, 5);
    // The budget cuts the scan to its first remaining() points: StopRequest unless it stopped
    // within them.
    for (const std::size_t at : {std::size_t{6}, std::size_t{20}}) {
      const Scan cut = scan(threads, at, 40, 12);
      EXPECT_EQ(cut.budget, at >= 12) << threads << " " << at;
      EXPECT_EQ(cut.evaluations, at >= 12 ? 12 : static_cast<long>(at) + 1);
      if (at < 12) EXPECT_EQ(cut.reached, at + 1);
      EXPECT_LE(cut.calls, 12) << "no point beyond the budget was computed";
    }
  }
}

TEST(GateBatches, ThreadsOutOfRangeAreRefused) {
  auto shared = std::make_shared<Recorder::Shared>();
  Recorder objective(shared);
  RunOptions ro;
  ro.threads = 0;
  EXPECT_THROW(Tracker(objective, ro), Error);
}

}  // namespace
}  // namespace receptune
