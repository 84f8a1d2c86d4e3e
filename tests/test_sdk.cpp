// The optimizer SDK's samplers and helpers (receptune/sdk.hpp), against their definitions:
// Halton = van der Corput in prime bases (exact binary/ternary fractions), a Latin hypercube puts
// exactly one point in each of the `count` slices of every coordinate, bounce-back stays between
// the base and the crossed bound, the restart loop stops at its limit and on no progress.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include <receptune/sdk.hpp>

namespace receptune {
namespace {

TEST(Sdk, HaltonPointsAreVanDerCorputInPrimeBases) {
  const Eigen::VectorXd lo = Eigen::Vector2d(0.0, 0.0), hi = Eigen::Vector2d(1.0, 1.0);
  // Index 1, 2, 3: base 2 gives 1/2, 1/4, 3/4 (exact); base 3 gives 1/3, 2/3, 1/9 (to 1e-15: the
  // rounding of a few divisions).
  const double x2[] = {0.5, 0.25, 0.75}, x3[] = {1.0 / 3, 2.0 / 3, 1.0 / 9};
  for (int i = 1; i <= 3; ++i) {
    const Eigen::VectorXd p = sdk::halton_point(i, lo, hi);
    EXPECT_EQ(p[0], x2[i - 1]);
    EXPECT_NEAR(p[1], x3[i - 1], 1e-15);
  }
  // A shift of 0.75 moves 0.5 to 0.25 (mod 1), scaled into [-2, 2].
  const Eigen::VectorXd q = sdk::halton_point(1, Eigen::Vector2d(-2, -2), Eigen::Vector2d(2, 2), Eigen::Vector2d(0.75, 0.0));
  EXPECT_EQ(q[0], -2.0 + 0.25 * 4.0);
}

TEST(Sdk, LatinHypercubeHasOnePointPerSliceInEveryCoordinate) {
  sdk::Random random(3);
  const Eigen::VectorXd lo = Eigen::Vector3d(-1, 0, 10), hi = Eigen::Vector3d(1, 5, 20);
  const int count = 17;
  const std::vector<Eigen::VectorXd> pts = sdk::latin_hypercube(count, lo, hi, random);
  ASSERT_EQ(pts.size(), static_cast<std::size_t>(count));
  for (int k = 0; k < 3; ++k) {
    std::set<int> slices;
    for (const Eigen::VectorXd& p : pts) {
      const double u = (p[k] - lo[k]) / (hi[k] - lo[k]);
      ASSERT_TRUE(u >= 0.0 && u < 1.0);
      slices.insert(static_cast<int>(u * count));
    }
    EXPECT_EQ(slices.size(), static_cast<std::size_t>(count)) << "coordinate " << k;
  }
  sdk::Random again(3);
  EXPECT_EQ(sdk::latin_hypercube(count, lo, hi, again)[5], pts[5]) << "deterministic under a seed";
}

TEST(Sdk, BounceBackStaysBetweenTheBaseAndTheBound) {
  sdk::Random random(1);
  for (int i = 0; i < 100; ++i) {
    const double v = sdk::bounce_back(3.5, 0.2, -1.0, 1.0, random);
    EXPECT_TRUE(v >= 0.2 && v <= 1.0);
    const double w = sdk::bounce_back(-7.0, 0.2, -1.0, 1.0, random);
    EXPECT_TRUE(w >= -1.0 && w <= 0.2);
  }
  EXPECT_EQ(sdk::bounce_back(0.3, 0.2, -1.0, 1.0, random), 0.3);
}

class Line : public Objective {
 public:
  int dimension() const override { return 1; }
  void bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    lower = Eigen::VectorXd::Constant(1, 0.0);
    upper = Eigen::VectorXd::Constant(1, 1.0);
  }
  void fitness(const Eigen::VectorXd& x, Fitness& out) override { out.f = x[0]; }
};

TEST(Sdk, RestartLoopStopsAtItsLimitAndWithoutProgress) {
  Line line;
  RunOptions ro;
  ro.budget = 100;
  Tracker gate(line, ro);
  sdk::StartPoints starts(gate, 1, "test");
  sdk::Restarts three(2);
  const RunStatus s = three.run(gate, [&](long) {
    gate.evaluate(starts.next());
    return sdk::StartOutcome{"ok", RunStatus::converged, false};
  });
  EXPECT_EQ(s, RunStatus::converged);
  EXPECT_EQ(three.starts(), 3);
  EXPECT_EQ(three.summary(), "3 starts (ok 3)");
  sdk::Restarts idle(-1);
  idle.run(gate, [&](long) { return sdk::StartOutcome{"nothing", RunStatus::finished, false}; });
  EXPECT_EQ(idle.starts(), 1) << "a start that evaluates nothing ends the loop";
  sdk::Restarts forever(-1);
  EXPECT_EQ(forever.run(gate, [&](long) {
    gate.evaluate(starts.next());
    return sdk::StartOutcome{"ok", RunStatus::converged, false};
  }), RunStatus::budget_exhausted);
  EXPECT_EQ(gate.evaluations(), 100);
}

TEST(Sdk, RestartLoopStopsAfterStartsWithoutABetterPoint) {
  // Starts at 0.5, 0.4, 0.45, 0.6, 0.7, 0.3, ... on f = x: the third start on does not beat 0.4,
  // so with stall_starts = 3 the loop ends after the fifth start, as stalled.
  Line line;
  RunOptions ro;
  ro.budget = 100;
  Tracker gate(line, ro);
  const std::vector<double> xs = {0.5, 0.4, 0.45, 0.6, 0.7, 0.3};
  sdk::Restarts restarts(-1, 3);
  const RunStatus s = restarts.run(gate, [&](long k) {
    gate.evaluate(Eigen::VectorXd::Constant(1, xs[static_cast<std::size_t>(k)]));
    return sdk::StartOutcome{"ok", RunStatus::converged, false};
  });
  EXPECT_EQ(s, RunStatus::stalled);
  EXPECT_EQ(restarts.starts(), 5);
  EXPECT_EQ(restarts.last(), "ok; no better point in the last 3 starts");
  EXPECT_EQ(gate.best_evaluation().f, 0.4);
}

TEST(Sdk, AStartFromASeedWithoutABetterPointEndsTheSeededStarts) {
  // Seeds 0.2, 0.21, 0.22, 0.23 (one cluster), evaluated by the "seeding" first; each start
  // evaluates its point and a neighbour 0.01 lower. Start 1 (from 0.2) improves to 0.19; start 2
  // (from 0.21) does not: the seeds 0.22 and 0.23 are skipped and start 3 draws from the box.
  Line line;
  RunOptions ro;
  ro.budget = 100;
  ro.initial_population = {Eigen::VectorXd::Constant(1, 0.2), Eigen::VectorXd::Constant(1, 0.21),
                           Eigen::VectorXd::Constant(1, 0.22), Eigen::VectorXd::Constant(1, 0.23)};
  Tracker gate(line, ro);
  for (const Eigen::VectorXd& x : ro.initial_population) gate.evaluate(x);
  sdk::StartPoints starts(gate, 1, "test");
  sdk::Restarts restarts(-1, 3);
  restarts.use_start_points(starts);
  std::vector<double> begun;
  restarts.run(gate, [&](long) {
    const Eigen::VectorXd x = starts.next();
    begun.push_back(x[0]);
    gate.evaluate(x);
    gate.evaluate(Eigen::VectorXd::Constant(1, std::max(0.0, x[0] - 0.01)));
    return sdk::StartOutcome{"ok", RunStatus::converged, false};
  });
  ASSERT_GE(begun.size(), 3u);
  EXPECT_EQ(begun[0], 0.2);
  EXPECT_EQ(begun[1], 0.21);
  EXPECT_TRUE(begun[2] != 0.22 && begun[2] != 0.23) << begun[2];
  EXPECT_FALSE(starts.next_is_seed());
  // Without the binding every seed is a start.
  Tracker gate2(line, ro);
  for (const Eigen::VectorXd& x : ro.initial_population) gate2.evaluate(x);
  sdk::StartPoints starts2(gate2, 1, "test");
  sdk::Restarts plain(3);
  std::vector<double> begun2;
  plain.run(gate2, [&](long) {
    const Eigen::VectorXd x = starts2.next();
    begun2.push_back(x[0]);
    gate2.evaluate(x);
    return sdk::StartOutcome{"ok", RunStatus::converged, false};
  });
  EXPECT_EQ(begun2, (std::vector<double>{0.2, 0.21, 0.22, 0.23}));
}

TEST(Sdk, EvaluationStallFiresAfterItsWindowWithoutImprovement) {
  Line line;
  RunOptions ro;
  ro.budget = 100;
  Tracker gate(line, ro);
  sdk::EvaluationStall stall(4, 1e-9);
  gate.evaluate(Eigen::VectorXd::Constant(1, 0.5));
  EXPECT_FALSE(stall.check(gate));  // the reference: 0.5 at evaluation 1
  for (int k = 0; k < 3; ++k) {
    gate.evaluate(Eigen::VectorXd::Constant(1, 0.9));
    EXPECT_FALSE(stall.check(gate)) << k;
  }
  gate.evaluate(Eigen::VectorXd::Constant(1, 0.5 - 1e-12));  // below the tolerance: no improvement
  EXPECT_TRUE(stall.check(gate));
  EXPECT_EQ(stall.reason(), "no improvement in the last 4 evaluations");
  sdk::EvaluationStall off(0, 1e-9);
  EXPECT_FALSE(off.check(gate));
}

// f = x on [0, 1] with a goal: any f <= 0.01 meets it (as F1/F2's h <= tangency_tol).
class LineWithTarget : public Line {
 public:
  double target_value() const override { return 0.01; }
};

TEST(Sdk, GainsBelowTheProblemsTargetAreNoProgressForEveryStopRule) {
  // improves(): reaching the target is progress whatever its size; once the best is at or below
  // it nothing is, not even a halving; above it the relative rule is unchanged; infeasible
  // points are ranked by their violation whatever the target.
  auto feasible = [](double f) { return Evaluation{f, 0.0, f}; };
  const double t = 0.01;
  EXPECT_TRUE(sdk::improves(feasible(0.01), feasible(0.0100001), 1e-3, t)) << "reaching the target";
  EXPECT_FALSE(sdk::improves(feasible(0.0100001), feasible(0.0100002), 1e-3, t)) << "above it: relative rule";
  EXPECT_FALSE(sdk::improves(feasible(0.001), feasible(0.005), 1e-9, t));
  EXPECT_TRUE(sdk::improves(feasible(0.001), feasible(0.005), 1e-9)) << "no target: a gain";
  EXPECT_TRUE(sdk::improves(Evaluation{0.5, 0.1, 1e6}, Evaluation{0.5, 0.2, 1e6}, 1e-9, t));

  LineWithTarget line;
  RunOptions ro;
  ro.budget = 100;
  // Restarts: starts at 0.3, 0.008, 0.004, 0.002, 0.001, ... each halving the best below the
  // target: with stall_starts = 3 the loop ends after start 5 (starts 3..5 are not progress).
  {
    Tracker gate(line, ro);
    const std::vector<double> xs = {0.3, 0.008, 0.004, 0.002, 0.001, 0.0005, 0.00025};
    sdk::Restarts restarts(-1, 3);
    EXPECT_EQ(restarts.run(gate, [&](long k) {
      gate.evaluate(Eigen::VectorXd::Constant(1, xs[static_cast<std::size_t>(k)]));
      return sdk::StartOutcome{"ok", RunStatus::converged, false};
    }), RunStatus::stalled);
    EXPECT_EQ(restarts.starts(), 5);
    EXPECT_EQ(gate.best_evaluation().f, 0.001) << "the best is still the lowest f";
  }
  // EvaluationStall: the same halvings, one evaluation each, window 3.
  {
    Tracker gate(line, ro);
    sdk::EvaluationStall stall(3, 1e-9);
    const double xs[] = {0.3, 0.008, 0.004, 0.002, 0.001};
    for (int k = 0; k < 5; ++k) {
      gate.evaluate(Eigen::VectorXd::Constant(1, xs[k]));
      EXPECT_EQ(stall.check(gate), k == 4) << k;
    }
  }
  // StallCounter: generations whose best halves below the target; 2 generations.
  {
    Tracker gate(line, ro);
    sdk::StallCounter stall(gate, 2, 1e-9);
    EXPECT_FALSE(stall.update(feasible(0.3)));
    EXPECT_FALSE(stall.update(feasible(0.008)));
    EXPECT_FALSE(stall.update(feasible(0.004)));
    EXPECT_TRUE(stall.update(feasible(0.002)));
    Line plain;
    Tracker gate2(plain, ro);
    sdk::StallCounter counts(gate2, 2, 1e-9);
    for (double f : {0.3, 0.008, 0.004, 0.002}) EXPECT_FALSE(counts.update(feasible(f))) << "no target: gains";
  }
}

// A target that is NaN or +inf would end (or never end) every stop rule's count quietly: refused.
class LineWithBadTarget : public Line {
 public:
  explicit LineWithBadTarget(double t) : t_(t) {}
  double target_value() const override { return t_; }

 private:
  double t_;
};

TEST(Sdk, TheGateRefusesATargetThatIsNaNOrPlusInfinity) {
  RunOptions ro;
  for (double t : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    LineWithBadTarget line(t);
    try {
      Tracker gate(line, ro);
      FAIL() << t;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("target value is"), std::string::npos) << e.what();
    }
  }
  LineWithBadTarget none(-std::numeric_limits<double>::infinity()), finite(-1e300);
  EXPECT_NO_THROW(Tracker(none, ro));
  EXPECT_NO_THROW(Tracker(finite, ro));
}

TEST(Sdk, RuleSettingsAndSpread) {
  Line line;
  RunOptions ro;
  Tracker on(line, ro);
  ro.stop_rules = false;
  Tracker off(line, ro);
  EXPECT_EQ(sdk::rule_setting(on, -1L, 30L), 30);
  EXPECT_EQ(sdk::rule_setting(off, -1L, 30L), 0);
  EXPECT_EQ(sdk::rule_setting(off, 7L, 30L), 7) << "an explicit setting applies whatever the stop rules";
  EXPECT_DOUBLE_EQ(sdk::population_spread(on, {Eigen::VectorXd::Constant(1, 0.2), Eigen::VectorXd::Constant(1, 0.7)}), 0.5);
}

TEST(Sdk, OptionTableNamesTheKeyAndTheValue) {
  long population = 10;
  sdk::OptionTable t("mine");
  t.integer("population", population, [](long v) { return v >= 2; }, "an integer >= 2");
  t.set("population", "12");
  EXPECT_EQ(population, 12);
  try {
    t.set("population", "1");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "mine: option 'population' = '1' is invalid: expected an integer >= 2");
  }
  EXPECT_THROW(t.set("popsize", "3"), Error);
}

}  // namespace
}  // namespace receptune
