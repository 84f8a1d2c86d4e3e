// The gate's worker threads (framework/src/batch_pool.hpp): items of uneven cost are each
// computed once, whatever the thread count; run_both hands its second part to a thread that has
// no items left (the first part waits for it here, so this is checked without any timing); the
// parts' exceptions reach the caller; and the exact Nyquist analysis, whose sampling splits in
// two halves inside a batch, gives the same report, bit for bit, inside a batch as outside one
// (also where the point cap binds and the halves give way to one sweep).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

#include <receptune/design.hpp>
#include <receptune/nyquist.hpp>
#include <receptune/problem.hpp>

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

TEST(BatchPool, RunBothGivesItsSecondPartToAThreadWithoutItems) {
  for (const int workers : {2, 3}) {
    BatchPool pool(workers);
    std::atomic<bool> second_started{false};
    std::thread::id first_thread, second_thread;
    bool shared = false, waited = false;
    pool.run(2, [&](int, std::size_t i) {
      if (i != 0) return;  // item 1: nothing, so its thread is soon without items
      shared = run_both_may_share();
      run_both(
          [&] {
            first_thread = std::this_thread::get_id();
            // Blocks until another thread has started the second part (10 s: a safety net only).
            const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
            while (!second_started && std::chrono::steady_clock::now() < end) std::this_thread::yield();
            waited = second_started;
          },
          [&] {
            second_thread = std::this_thread::get_id();
            second_started = true;
          });
    });
    EXPECT_TRUE(shared) << workers;
    EXPECT_TRUE(waited) << "the second part was started while the first still ran";
    EXPECT_NE(first_thread, second_thread);
  }
  // Outside a batch, or with one thread, the parts run in turn on the caller.
  BatchPool one(1);
  std::vector<std::thread::id> ids;
  one.run(2, [&](int, std::size_t) {
    EXPECT_FALSE(run_both_may_share());
    run_both([&] { ids.push_back(std::this_thread::get_id()); }, [&] { ids.push_back(std::this_thread::get_id()); });
  });
  ASSERT_EQ(ids.size(), 4u);
  for (const auto& id : ids) EXPECT_EQ(id, std::this_thread::get_id());
  EXPECT_FALSE(run_both_may_share());
}

TEST(BatchPool, RunBothPassesTheExceptionOfEitherPartOn) {
  BatchPool pool(2);
  std::vector<std::string> caught(6);
  std::vector<int> second_ran(6, 0);
  pool.run(6, [&](int, std::size_t i) {
    try {
      run_both(
          [&] {
            if (i % 3 == 0) throw std::runtime_error("first " + std::to_string(i));
          },
          [&] {
            ++second_ran[i];
            if (i % 3 != 2) throw std::runtime_error("second " + std::to_string(i));
          });
    } catch (const std::exception& e) {
      caught[i] = e.what();
    }
  });
  for (std::size_t i = 0; i < 6; ++i) {
    // i % 3 == 0: first throws (its exception wins); 1: second throws; 2: neither.
    const std::string expected = i % 3 == 0 ? "first " + std::to_string(i) : i % 3 == 1 ? "second " + std::to_string(i) : "";
    EXPECT_EQ(caught[i], expected) << i;
    EXPECT_LE(second_ran[i], 1);
    if (i % 3 != 0) EXPECT_EQ(second_ran[i], 1);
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

TEST(BatchPool, ExactNyquistInsideABatchIsTheOneOutside) {
  struct Case {
    std::string problem, controller;
    int max_points;    // 0: the default
    bool binds = false;  // the cap binds for every gain of the case
  };
  // The point cap binds with max_points 3000 (where the seed grid is too small to be split) and
  // 11000 (where at t = 0.7 the two halves need 11053 samples: they give way to one sweep).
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

}  // namespace
}  // namespace receptune
