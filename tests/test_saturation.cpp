// Actuator saturation with anti-windup (saturation.hpp, saturated_simulation.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include <receptune/matrix_plant.hpp>
#include <receptune/problem.hpp>
#include <receptune/saturation.hpp>
#include <receptune/simulation.hpp>

#include "test_support.hpp"

using namespace receptune;
using testing_support::ctrl;
using testing_support::vec;

namespace {

const MatrixPlant& matrix(const Problem& p) { return dynamic_cast<const MatrixPlant&>(*p.plant); }

SimulationResult run(const Problem& p, const char* structure, const Eigen::VectorXd& theta, Scenario sc,
                     const Saturation* s, bool record = false) {
  SimulationOptions o = simulation_options_for(p, sc);
  if (s) o.saturation = *s;
  o.record = record;
  Simulator sim(matrix(p), ctrl(structure), p.delay, o);
  return sim.simulate(theta);
}

Saturation limits(double U, AntiWindup a = AntiWindup::None, double Tt = 0.0) {
  Saturation s;
  s.lo = -U;
  s.hi = U;
  s.anti_windup = a;
  s.tracking_time = Tt;
  return s;
}

// Limits far beyond any control the loop asks for: the saturated path (RK4 on the same augmented
// loop, trapezoid indices) reproduces the exact linear simulator. Its own error is O(h^2) on the
// indices with h <= T/20000 and h |lambda| <= 0.05: a few 1e-6 relative; 1e-4 leaves room.
TEST(Saturation, LargeLimitsGiveTheUnsaturatedLoop) {
  struct Case {
    const char* problem;
    const char* structure;
    Eigen::VectorXd theta;
    Scenario sc;
  };
  const std::vector<Case> cases = {
      {"two_dof_tau05", "PID", vec({1.7283, 1.0606, 1.9955}), Scenario::Tracking},
      {"two_dof_tau05", "PID", vec({1.7283, 1.0606, 1.9955}), Scenario::Load},
      {"mass_spring_1dof", "RE", vec({-2.6097, -5.9599}), Scenario::Regulation},
      {"mass_spring_1dof", "RD", vec({-0.3656, -4.1493}), Scenario::Regulation},
  };
  for (const Case& c : cases) {
    const Problem p = load_problem(c.problem);
    for (AntiWindup a : {AntiWindup::None, AntiWindup::Clamping, AntiWindup::BackCalculation}) {
      const Saturation big = limits(1e6, a);
      const TimeIndices lin = run(p, c.structure, c.theta, c.sc, nullptr).indices;
      const TimeIndices sat = run(p, c.structure, c.theta, c.sc, &big).indices;
      ASSERT_FALSE(sat.diverged) << c.problem << " " << c.structure;
      EXPECT_NEAR(sat.iae, lin.iae, 1e-4 * lin.iae) << c.problem << " " << c.structure << " " << to_string(a);
      EXPECT_NEAR(sat.ise, lin.ise, 1e-4 * lin.ise) << c.problem << " " << c.structure;
      EXPECT_NEAR(sat.itae, lin.itae, 1e-4 * lin.itae) << c.problem << " " << c.structure;
      // Peaks are read on the grid here and from the cubic between grid points there; RD's control
      // jumps at t = j tau (neutral loop), where only the right limit is a grid value: 2e-3.
      EXPECT_NEAR(sat.peak_control, lin.peak_control, 2e-3 * lin.peak_control) << c.problem << " " << c.structure;
      EXPECT_NEAR(sat.final_value, lin.final_value, 1e-5 * (1.0 + std::abs(lin.final_value))) << c.problem;
    }
  }
}

// A hand-derived clamped case: mass_spring_1dof (x'' + 0.01 x' + 5 x = u(t - 0.1)), PI kp = 10,
// ki = 5, unit setpoint step, |u| <= 1. The command 10 e + 5 int e starts at 10 and, since
// x <= 0.4 (twice the static 0.2 under the full force), stays above 6: the actuator delivers 1 from
// t = tau on, so x(t) = (1/5)(1 - e^{-sigma t'} (cos wd t' + sigma/wd sin wd t')), t' = t - tau,
// sigma = 0.005, wd = sqrt(5 - sigma^2). Clamping freezes the integrator (e > 0 would wind it),
// so u(t) = 10 (1 - x(t)) exactly; without anti-windup the same x but u = 10 e + 5 int e.
TEST(Saturation, ClampedCaseByHand) {
  const Problem p = load_problem("mass_spring_1dof");
  const Eigen::VectorXd theta = vec({10.0, 5.0, 0.0});
  const double tau = 0.1, sg = 0.005, wd = std::sqrt(5.0 - sg * sg);
  auto x_exact = [&](double t) {
    if (t <= tau) return 0.0;
    const double s = t - tau;
    return 0.2 * (1.0 - std::exp(-sg * s) * (std::cos(wd * s) + sg / wd * std::sin(wd * s)));
  };
  const Saturation clamp = limits(1.0, AntiWindup::Clamping);
  const SimulationResult r = run(p, "PID", theta, Scenario::Tracking, &clamp, true);
  ASSERT_TRUE(r.series);
  const TimeSeries& s = *r.series;
  double worst_x = 0, worst_u = 0, worst_w = 0;
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    worst_x = std::max(worst_x, std::abs(s.y[i] - x_exact(s.t[i])));
    worst_u = std::max(worst_u, std::abs(s.u[i] - 10.0 * (1.0 - s.y[i])));
    if (s.t[i] >= tau + 1e-9) worst_w = std::max(worst_w, std::abs(s.w[i] - 1.0));
  }
  // RK4 with h ~ 5e-3 on a smooth response: ~1e-10; 1e-7 is loose.
  EXPECT_LT(worst_x, 1e-7);
  EXPECT_LT(worst_u, 1e-9);  // the integrator stays exactly 0
  EXPECT_EQ(worst_w, 0.0);   // the actuator sits at its limit
  EXPECT_NEAR(r.indices.peak_control, 1.0, 1e-12);
  // Without anti-windup the plant sees the same force, the integrator winds up: int e grows.
  const Saturation none = limits(1.0, AntiWindup::None);
  const SimulationResult q = run(p, "PID", theta, Scenario::Tracking, &none, true);
  EXPECT_NEAR(q.indices.iae, r.indices.iae, 1e-9 * r.indices.iae);
  const TimeSeries& sn = *q.series;
  const std::size_t last = sn.t.size() - 1;
  EXPECT_GT(sn.u[last], 10.0 * (1.0 - sn.y[last]) + 5.0 * 0.6 * (sn.t[last] - 1.0));  // 5 int e with e > 0.6
  // IAE = int (1 - x) over [0, 100] = 100 - int x, with int x by Simpson on 2e5 intervals.
  double ix = 0.0;
  const int K = 200000;
  const double hh = 100.0 / K;
  for (int i = 0; i <= K; ++i) ix += (i == 0 || i == K ? 1.0 : (i % 2 ? 4.0 : 2.0)) * x_exact(i * hh);
  ix *= hh / 3.0;
  EXPECT_NEAR(r.indices.iae, 100.0 - ix, 1e-6 * (100.0 - ix));
}

// Where the actuator saturates, back-calculation recovers faster than plain windup:
// two_dof_tau05, the thesis PID 2, unit setpoint step. The static gain l K^-1 b is 0.6, so holding
// y = 1 takes u = 1.667; the unsaturated loop peaks at 2.26; |u| <= 1.75 saturates the rise.
// Measured: IAE 2.035 unsaturated; 2.478 without anti-windup (overshoot 12.8 %), 2.254 with
// clamping (2.3 %), 2.194 with back-calculation (5.3 %, Tt = sqrt(kd/ki) = 1.37 s).
TEST(Saturation, BackCalculationBeatsWindup) {
  const Problem p = load_problem("two_dof_tau05");
  const Eigen::VectorXd theta = vec({1.7283, 1.0606, 1.9955});
  const TimeIndices lin = run(p, "PID", theta, Scenario::Tracking, nullptr).indices;
  ASSERT_GT(lin.peak_control, 2.0);
  const Saturation none = limits(1.75, AntiWindup::None), back = limits(1.75, AntiWindup::BackCalculation),
                   clamp = limits(1.75, AntiWindup::Clamping);
  const TimeIndices a = run(p, "PID", theta, Scenario::Tracking, &none).indices;
  const TimeIndices b = run(p, "PID", theta, Scenario::Tracking, &back).indices;
  const TimeIndices c = run(p, "PID", theta, Scenario::Tracking, &clamp).indices;
  ASSERT_FALSE(a.diverged || b.diverged || c.diverged);
  EXPECT_NEAR(a.peak_control, 1.75, 1e-12);  // the actuator hits its limit
  EXPECT_GT(a.iae, 1.15 * lin.iae);          // saturation costs performance ...
  EXPECT_LT(b.iae, 0.92 * a.iae);            // ... back-calculation wins back more than half of it
  EXPECT_LT(c.iae, 0.95 * a.iae);            // clamping too
  EXPECT_LT(b.overshoot, 0.5 * a.overshoot); // windup overshoots
  EXPECT_LT(c.overshoot, 0.5 * a.overshoot);
  // A long tracking time constant is weaker than the default, a very short one close to clamping.
  const Saturation slow = limits(1.75, AntiWindup::BackCalculation, 100.0);
  EXPECT_GT(run(p, "PID", theta, Scenario::Tracking, &slow).indices.iae, b.iae);
}

TEST(Saturation, BadOptionsAreRefused) {
  Saturation s;
  EXPECT_THROW(parse_saturation_limits("0", s), Error);
  EXPECT_THROW(parse_saturation_limits("-1", s), Error);
  EXPECT_THROW(parse_saturation_limits("2,1", s), Error);
  EXPECT_THROW(parse_saturation_limits("x", s), Error);
  parse_saturation_limits("-0.5,2", s);
  EXPECT_EQ(s.lo, -0.5);
  EXPECT_EQ(s.hi, 2.0);
  EXPECT_THROW(parse_anti_windup("windup", s), Error);
  EXPECT_THROW(parse_anti_windup("back-calculation:-1", s), Error);
  EXPECT_THROW(parse_anti_windup("back-calculationx", s), Error);
  parse_anti_windup("back-calculation:0.3", s);
  EXPECT_EQ(s.anti_windup, AntiWindup::BackCalculation);
  EXPECT_EQ(s.tracking_time, 0.3);
}

}  // namespace
