// The gate's worker threads (framework/src/batch_pool.hpp): items of uneven cost are each
// computed once, whatever the thread count, also over thousands of short batches in a row (no
// late thread claims past a batch's end); run_parts hands parts to a thread that has no items left
// (part 0 waits for part 1 here, so this is checked without any timing) and runs each part of
// several items once; the parts' exceptions reach the caller; and the exact Nyquist analysis,
// whose loops split into parts inside a batch, gives the same report, bit for bit, inside a batch
// as outside one (also where the point cap binds and the parts give way to one sweep), as do a
// verification and its pictures run on several threads. A gate given its caller's pool
// (Tracker::use_pool) runs its batches there, with its own results, and counts that pool's CPU.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <thread>

#include <receptune/design.hpp>
#include <receptune/loop_grid.hpp>
#include <receptune/nyquist.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/problem.hpp>
#include <receptune/report_pictures.hpp>
#include <receptune/verification.hpp>

#include "batch_pool.hpp"
#include "test_support.hpp"

namespace receptune {
namespace {

using testing_support::ctrl;

TEST(BatchPool, UnevenItemsAreEachComputedOnceForAnyThreadCount) {
  // Item i costs (i * 7919) % 13 * 40 us: long and short ones interleaved, claimed dynamically.
  for (const int workers : {1, 2, 3}) {
    BatchPool pool(workers);
    for (int round = 0; round < 3; ++round) {
      std::vector<std::atomic<int>> seen(97);
      std::vector<double> value(97, 0.0);
      pool.run(97, [&](int, std::size_t i) {
        std::this_thread::sleep_for(std::chrono::microseconds((i * 7919) % 13 * 40));
        ++seen[i];
        value[i] = 1.0 / (1.0 + static_cast<double>(i));
      });
      for (std::size_t i = 0; i < 97; ++i) {
        EXPECT_EQ(seen[i].load(), 1) << workers << " workers, item " << i;
        EXPECT_EQ(value[i], 1.0 / (1.0 + static_cast<double>(i)));
      }
    }
  }
}

TEST(BatchPool, ManyShortBatchesInARowEachItemOnceAndNoneLate) {
  // A thread that wakes late for a batch (or never gets an item of it) must not claim past its
  // end or run its task after run() returned: 3000 batches of 2..5 items, each item checked.
  for (const int workers : {2, 3}) {
    BatchPool pool(workers);
    std::atomic<int> open{-1}, late{0};
    for (int b = 0; b < 3000; ++b) {
      const std::size_t n = 2 + static_cast<std::size_t>(b % 4);
      std::vector<std::atomic<int>> seen(n);
      open = b;
      pool.run(n, [&, b](int, std::size_t i) {
        if (open.load() != b) ++late;
        ++seen[i];
      });
      open = -1;
      for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(seen[i].load(), 1) << workers << " workers, batch " << b << ", item " << i;
    }
    EXPECT_EQ(late.load(), 0);
  }
}

TEST(BatchPool, RunPartsGivesPartsToAThreadWithoutItems) {
  for (const int workers : {2, 3}) {
    BatchPool pool(workers);
    std::atomic<bool> part1_started{false};
    std::thread::id part0_thread, part1_thread;
    bool shared = false, waited = false;
    pool.run(2, [&](int, std::size_t i) {
      if (i != 0) return;  // item 1: nothing, so its thread is soon without items
      shared = parts_may_share();
      run_parts(2, [&](std::size_t k) {
        if (k == 1) {
          part1_thread = std::this_thread::get_id();
          part1_started = true;
          return;
        }
        part0_thread = std::this_thread::get_id();
        // Blocks until another thread has started part 1 (10 s: a safety net only).
        const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
        while (!part1_started && std::chrono::steady_clock::now() < end) std::this_thread::yield();
        waited = part1_started;
      });
    });
    EXPECT_TRUE(shared) << workers;
    EXPECT_TRUE(waited) << "part 1 was started while part 0 still ran";
    EXPECT_NE(part0_thread, part1_thread);
  }
  // Outside a batch, or with one thread, the parts run in turn on the caller.
  BatchPool one(1);
  std::vector<std::size_t> order;
  std::vector<std::thread::id> ids;
  one.run(2, [&](int, std::size_t) {
    EXPECT_FALSE(parts_may_share());
    run_parts(3, [&](std::size_t k) {
      order.push_back(k);
      ids.push_back(std::this_thread::get_id());
    });
  });
  EXPECT_EQ(order, (std::vector<std::size_t>{0, 1, 2, 0, 1, 2}));
  for (const auto& id : ids) EXPECT_EQ(id, std::this_thread::get_id());
  EXPECT_FALSE(parts_may_share());
}

TEST(BatchPool, PartsOfUnevenCostFromSeveralItemsAreEachRunOnce) {
  // Every item splits into 23 parts of uneven cost (0..240 us), some items at the same time on
  // different threads: each part of each item runs exactly once, for any thread count.
  for (const int workers : {1, 2, 3}) {
    BatchPool pool(workers);
    constexpr std::size_t items = 9, parts = 23;
    std::vector<std::atomic<int>> seen(items * parts);
    pool.run(items, [&](int, std::size_t i) {
      run_parts(parts, [&](std::size_t k) {
        std::this_thread::sleep_for(std::chrono::microseconds((i * 31 + k * 7919) % 7 * 40));
        ++seen[i * parts + k];
      });
    });
    for (std::size_t j = 0; j < items * parts; ++j) EXPECT_EQ(seen[j].load(), 1) << workers << " workers, " << j;
  }
}

TEST(BatchPool, RunPartsPassesTheExceptionOfAPartOn) {
  BatchPool pool(2);
  std::vector<std::string> caught(9);
  std::vector<int> part1_ran(9, 0);
  pool.run(9, [&](int, std::size_t i) {
    try {
      run_parts(2, [&](std::size_t k) {
        if (k == 1) ++part1_ran[i];
        // i % 3 == 0: part 0 throws; 1: part 1 throws; 2: neither (i >= 6: both throw).
        if ((k == 0 && (i % 3 == 0 || i >= 6)) || (k == 1 && (i % 3 == 1 || i >= 6)))
          throw std::runtime_error("part " + std::to_string(k) + " of " + std::to_string(i));
      });
    } catch (const std::exception& e) {
      caught[i] = e.what();
    }
  });
  for (std::size_t i = 0; i < 9; ++i) {
    const std::string p0 = "part 0 of " + std::to_string(i), p1 = "part 1 of " + std::to_string(i);
    if (i >= 6) {
      EXPECT_TRUE(caught[i] == p0 || caught[i] == p1) << caught[i];  // whichever threw first
      continue;
    }
    EXPECT_EQ(caught[i], i % 3 == 0 ? p0 : i % 3 == 1 ? p1 : "") << i;
    EXPECT_LE(part1_ran[i], 1);
    if (i % 3 != 0) EXPECT_EQ(part1_ran[i], 1);
  }
}

void expect_same_report(const NyquistReport& a, const NyquistReport& b, const std::string& what) {
  EXPECT_EQ(a.stable, b.stable) << what;
  EXPECT_EQ(a.encirclements_ccw, b.encirclements_ccw) << what;
  EXPECT_EQ(a.winding_residual, b.winding_residual) << what;
  EXPECT_EQ(a.min_distance, b.min_distance) << what;
  EXPECT_EQ(a.w_min_distance, b.w_min_distance) << what;
  EXPECT_EQ(a.gain_margins_db, b.gain_margins_db) << what;
  EXPECT_EQ(a.gain_margin_frequencies, b.gain_margin_frequencies) << what;
  EXPECT_EQ(a.phase_margins_deg, b.phase_margins_deg) << what;
  EXPECT_EQ(a.phase_margin_frequencies, b.phase_margin_frequencies) << what;
  EXPECT_EQ(a.grid_points, b.grid_points) << what;
  EXPECT_EQ(a.warnings, b.warnings) << what;
  EXPECT_EQ(a.reason, b.reason) << what;
  EXPECT_EQ(a.w, b.w) << what;
  EXPECT_EQ(a.curve, b.curve) << what;
}

/// f = |x - 0.3|^2 on [-1, 1]^3 (feasible when x0 <= 0.5), 100 us of sleep per point so that
/// every thread of a batch takes part; clones record the threads they ran on.
class Sleeper : public testing_support::BoxObjective {
 public:
  explicit Sleeper(std::shared_ptr<std::atomic<int>> clone_points)
      : BoxObjective(3, -1.0, 1.0, 1), clone_points_(std::move(clone_points)) {}
  void fitness(const Eigen::VectorXd& x, Fitness& out) override {
    ++work_.assessments;
    if (clone_) ++*clone_points_;
    std::this_thread::sleep_for(std::chrono::microseconds(100));
    out.f = (x.array() - 0.3).square().sum();
    out.c_ineq = Eigen::VectorXd::Constant(1, x[0] - 0.5);
  }
  ThreadSafety thread_safety() const override { return ThreadSafety::clone; }
  std::unique_ptr<Objective> clone() const override {
    auto c = std::make_unique<Sleeper>(clone_points_);
    c->clone_ = true;
    return c;
  }
  WorkCount work() const override { return work_; }

 private:
  std::shared_ptr<std::atomic<int>> clone_points_;
  bool clone_ = false;
  WorkCount work_;
};

TEST(BatchPool, AGateOnTheRunsPoolGivesItsOwnResultsAndCountsThatPoolsCpu) {
  std::vector<Eigen::VectorXd> X;
  for (int i = 0; i < 64; ++i) X.push_back(Eigen::Vector3d(std::sin(i), std::cos(3.0 * i), std::sin(7.0 * i)));
  auto run = [&](BatchPool* pool, double& pool_cpu, int& on_clones) {
    auto clone_points = std::make_shared<std::atomic<int>>(0);
    Sleeper objective(clone_points);
    RunOptions ro;
    ro.threads = 2;
    Tracker gate(objective, ro);
    if (pool) gate.use_pool(*pool);
    const double before = pool ? pool->cpu_seconds() : 0.0;  // not before use_pool's own reading
    std::vector<Evaluation> e;
    for (int round = 0; round < 4; ++round) gate.evaluate_batch(X, e);
    pool_cpu = pool ? pool->cpu_seconds() - before : 0.0;
    on_clones = clone_points->load();
    return gate.result("end");
  };
  double unused = 0.0;
  int own_clone_points = 0, shared_clone_points = 0;
  const OptimizationResult own = run(nullptr, unused, own_clone_points);
  BatchPool pool(2);
  double pool_cpu = 0.0;
  const OptimizationResult shared = run(&pool, pool_cpu, shared_clone_points);
  EXPECT_EQ(shared.history, own.history);
  EXPECT_EQ(shared.best, own.best);
  EXPECT_EQ(shared.evaluations, 256);
  EXPECT_EQ(shared.cost.assessments, 256);
  EXPECT_GT(shared_clone_points, 0) << "the pool's thread computed points";
  EXPECT_GT(pool_cpu, 0.0);
  // cost() was read after pool_cpu: the pool's CPU time during the gate is in the record.
  EXPECT_GE(shared.cost.cpu_seconds, pool_cpu);
  // The pool still serves its owner after the gate has ended.
  std::vector<std::atomic<int>> seen(10);
  pool.run(10, [&](int, std::size_t i) { ++seen[i]; });
  for (const auto& s : seen) EXPECT_EQ(s.load(), 1);
}

TEST(BatchPool, ExactNyquistInsideABatchIsTheOneOutside) {
  struct Case {
    std::string problem, controller;
    int max_points;    // 0: the default
    bool binds = false;  // the cap binds for every gain of the case
  };
  // The point cap binds with max_points 3000 (where the seed grid is too small to be split) and
  // 11000 (where at t = 0.7 the parts need 11053 samples together: they give way to one sweep).
  const std::vector<Case> cases = {{"two_dof_colocated_tau5", "PID", 0},
                                   {"two_dof_colocated_tau5", "PID", 3000, true},
                                   {"two_dof_colocated_tau5", "PID", 11000},
                                   {"unstable_two_dof_tau05", "PIDA", 0},
                                   {"three_dof_tau07", "RD", 0},
                                   {"mass_spring_1dof_measured", "PID", 0}};
  for (const Case& c : cases) {
    const Problem p = load_problem(c.problem);
    const Loop loop(p.plant, ctrl(c.controller), p.delay);
    Eigen::VectorXd lower, upper;
    DesignSpec spec;
    search_box(p, loop, spec, lower, upper);
    NyquistOptions o;
    o.keep_curve = true;
    if (c.max_points > 0) o.max_points = c.max_points;
    for (const double t : {0.3, 0.5, 0.7}) {
      const Eigen::VectorXd gains = lower + t * (upper - lower);
      const NyquistReport alone = analyze_nyquist(loop, gains, o);
      if (c.binds) EXPECT_GE(alone.grid_points, c.max_points) << "the cap binds in this case";
      for (const int workers : {2, 3}) {
        BatchPool pool(workers);
        std::vector<NyquistReport> r(3);
        pool.run(3, [&](int, std::size_t i) { r[i] = analyze_nyquist(loop, gains, o); });
        for (const NyquistReport& ri : r)
          expect_same_report(alone, ri, c.problem + " " + c.controller + " t=" + std::to_string(t));
      }
    }
  }
}

TEST(BatchPool, VerificationAndPicturesOnThreadsAreTheOnesOnOne) {
  // A design's verification runs its pieces (exact analysis, roots, time domain) and the
  // analyses' parts on the run's threads, its pictures one per thread: the same figures, notes
  // and SVG documents as on one thread (a matrix plant with all pieces, an unstable loop, and a
  // measured plant without roots or simulation).
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"two_dof_colocated_tau5", "PID"}, {"unstable_two_dof_tau05", "PIDA"}, {"mass_spring_1dof_measured", "PID"}};
  for (const auto& [name, structure] : cases) {
    const Problem p = load_problem(name);
    const Loop loop(p.plant, ctrl(structure), p.delay);
    Eigen::VectorXd lower, upper;
    DesignSpec spec;
    search_box(p, loop, spec, lower, upper);
    for (const double t : {0.2, 0.5}) {
      const Eigen::VectorXd gains = lower + t * (upper - lower);
      const std::string what = name + " t=" + std::to_string(t);
      VerificationOptions vo;
      vo.nyquist.keep_curve = true;
      const Verification alone = verify(p, loop, gains, vo);
      BatchPool pool(3);
      Verification shared;
      pool.run_one([&] { shared = verify(p, loop, gains, vo); });
      expect_same_report(alone.nyquist, shared.nyquist, what);
      EXPECT_EQ(alone.notes, shared.notes) << what;
      EXPECT_EQ(alone.closed_loop.mt, shared.closed_loop.mt) << what;
      EXPECT_EQ(alone.closed_loop.noise_gain, shared.closed_loop.noise_gain) << what;
      EXPECT_EQ(alone.closed_loop.crossover, shared.closed_loop.crossover) << what;
      EXPECT_EQ(alone.filtered_ms, shared.filtered_ms) << what;
      ASSERT_EQ(alone.roots.has_value(), shared.roots.has_value()) << what;
      if (alone.roots) EXPECT_EQ(alone.roots->dominant, shared.roots->dominant) << what;
      ASSERT_EQ(alone.indices.has_value(), shared.indices.has_value()) << what;
      if (alone.indices) EXPECT_EQ(alone.indices->iae, shared.indices->iae) << what;
      if (alone.load) EXPECT_EQ(alone.load->iae, shared.load->iae) << what;
      PictureOptions one, three;
      three.threads = 3;
      const std::vector<Picture> a = verification_pictures(p, loop, gains, alone, one);
      const std::vector<Picture> b = verification_pictures(p, loop, gains, alone, three);
      ASSERT_EQ(a.size(), b.size()) << what;
      EXPECT_GE(a.size(), 3u) << what;
      for (std::size_t k = 0; k < a.size(); ++k) {
        EXPECT_EQ(a[k].file, b[k].file) << what;
        EXPECT_TRUE(a[k].svg == b[k].svg) << what << " " << a[k].file;
      }
    }
  }
}

// The search grid's samples are computed as parts inside a pool (loop_grid.cpp): the same
// frequencies, regressor rows and assessments as a grid built on one thread, for structures linear
// in their gains (regressor) and not (PIDF: L evaluated per point), with and without axis poles.
TEST(BatchPool, SearchGridBuiltOnThreadsIsTheOneBuiltAlone) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"two_dof_colocated_tau5", "PID"}, {"mass_spring_1dof", "RD"}, {"unstable_two_dof_tau05", "PIDA"},
      {"chain_10", "PID"}, {"mass_spring_1dof", "PIDF"}, {"mass_spring_1dof_measured", "PID"}};
  for (const auto& [name, structure] : cases) {
    const Problem p = load_problem(name);
    auto loop = std::make_shared<Loop>(p.plant, ctrl(structure), p.delay);
    LoopGridOptions go;
    search_box(p, *loop, DesignSpec{}, go.lower, go.upper);
    const LoopGrid alone(loop, go);
    std::unique_ptr<LoopGrid> shared;
    BatchPool pool(3);
    pool.run_one([&] { shared = std::make_unique<LoopGrid>(loop, go); });
    const std::string what = name + " " + structure;
    EXPECT_GT(alone.size(), 100) << what;
    ASSERT_EQ(alone.frequencies(), shared->frequencies()) << what;
    EXPECT_TRUE(alone.regressor() == shared->regressor()) << what;
    auto wa = alone.make_workspace(), wb = shared->make_workspace();
    for (const double t : {0.1, 0.4, 0.7}) {
      const Eigen::VectorXd gains = go.lower + t * (go.upper - go.lower);
      GridAssessment a, b;
      alone.assess(gains, wa, a);
      shared->assess(gains, wb, b);
      EXPECT_EQ(a.stable, b.stable) << what;
      EXPECT_EQ(a.min_distance, b.min_distance) << what;
      EXPECT_EQ(a.encirclements_ccw, b.encirclements_ccw) << what;
    }
  }
}

// A stiff plant whose refinement never smooths the curve (the hostile verdict tests' case): the
// refinement's cap binds, so the parts built on threads must give way to the capped sweep, with the
// grid built alone, and stop early rather than refine every interval to its depth limit.
TEST(BatchPool, SearchGridWhoseCapBindsOnThreadsIsTheOneBuiltAlone) {
  const Problem p = parse_problem(
      "delay = 0.1\n[plant]\ntype = \"matrices\"\nM = [[1e-12]]\nC = [[1e-14]]\nK = [[1e12]]\nb = [1.0]\nl = [1.0]\n",
      "stiff.toml");
  auto loop = std::make_shared<Loop>(p.plant, ctrl("RE"), p.delay);
  LoopGridOptions go;
  go.lower = Eigen::Vector2d(-10, -10);
  go.upper = Eigen::Vector2d(10, 10);
  const LoopGrid alone(loop, go);
  EXPECT_LE(alone.size(), 4 * go.max_points + 64);  // the refinement's own cap (loop_grid.cpp)
  EXPECT_GT(alone.size(), 3 * go.max_points) << "the cap binds in this case";
  std::unique_ptr<LoopGrid> shared;
  BatchPool pool(2);
  pool.run_one([&] { shared = std::make_unique<LoopGrid>(loop, go); });
  ASSERT_EQ(alone.frequencies(), shared->frequencies());
  EXPECT_TRUE(alone.regressor() == shared->regressor());
}

}  // namespace
}  // namespace receptune
