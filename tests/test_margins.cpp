// Delay margin and margins by frequency (margins.hpp, docs/method.md section 3).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include <receptune/margins.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/nyquist.hpp>
#include <receptune/problem.hpp>

#include "test_support.hpp"

using namespace receptune;
using testing_support::ctrl;

namespace {
constexpr double kPi = 3.14159265358979323846;

// L(s) = k e^{-s tau} / s: crossover wc = k, PM = pi/2 - k tau, so DM = pi/(2k) - tau exactly.
TEST(DelayMargin, IntegratorWithDelayClosedForm) {
  const double k = 2.0, tau = 0.3;
  LoopFunction f;
  f.L = [=](cplx s) { return k * std::exp(-s * tau) / s; };
  f.poles_at_origin = 1;
  f.delay = tau;
  const NyquistReport r = analyze_nyquist(f);
  ASSERT_TRUE(r.stable);
  const DelayMargin dm = delay_margin(r);
  // The crossover is found by a bracketing solver to ~1e-14 relative: 1e-10 is generous.
  EXPECT_NEAR(dm.frequency, k, 1e-10);
  EXPECT_NEAR(dm.margin, kPi / (2 * k) - tau, 1e-10);
}

// |L| < 1 everywhere: no crossover, no delay brings the curve to -1.
TEST(DelayMargin, InfiniteWithoutCrossover) {
  LoopFunction f;
  f.L = [](cplx s) { return 0.5 * std::exp(-s) / (1.0 + s); };
  f.delay = 1.0;
  const NyquistReport r = analyze_nyquist(f);
  ASSERT_TRUE(r.stable);
  ASSERT_TRUE(r.phase_margins_deg.empty());
  const DelayMargin dm = delay_margin(r);
  EXPECT_TRUE(std::isinf(dm.margin));
  EXPECT_TRUE(std::isnan(dm.frequency));
}

// A negative phase margin (phase lead needed) maps to 360 - |PM|: the delay that turns the point
// once more onto -1.
TEST(DelayMargin, NegativePhaseMarginWrapsAround) {
  NyquistReport r;
  r.phase_margins_deg = {-30.0, 60.0};
  r.phase_margin_frequencies = {1.0, 0.1};
  const DelayMargin dm = delay_margin(r);
  EXPECT_NEAR(dm.margin, 330.0 * kPi / 180.0, 1e-12);  // 5.76 s at w = 1 beats 10.5 s at w = 0.1
  EXPECT_DOUBLE_EQ(dm.frequency, 1.0);
  const auto m = margins_by_frequency(r);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_DOUBLE_EQ(m[0].frequency, 0.1);
  EXPECT_NEAR(m[0].ratio, 60.0 * kPi / 180.0 / 0.1, 1e-12);
}

// Every stable published design of the bundled matrix problems: with the delay tau + DM the loop
// has a pole on the axis, so the exact verdict flips within +-1e-6 s of it.
TEST(DelayMargin, BundledDesignsSitOnTheBoundaryAtTauPlusDM) {
  int checked = 0;
  for (const char* name : {"mass_spring_1dof", "three_dof_tau07", "two_dof_colocated_tau5", "two_dof_noncolocated_tau5",
                           "unstable_two_dof_tau05", "two_dof_tau5", "two_dof_tau05"}) {
    const Problem p = load_problem(name);
    for (const PublishedDesign& d : p.published) {
      auto c = ctrl(d.controller);
      const Eigen::VectorXd theta = Eigen::Map<const Eigen::VectorXd>(d.gains.data(), d.gains.size());
      const NyquistReport r = analyze_nyquist(Loop(p.plant, c, p.delay), theta);
      if (!r.stable) continue;
      const DelayMargin dm = delay_margin(r);
      ASSERT_TRUE(std::isfinite(dm.margin)) << name << " " << d.label;
      ASSERT_GT(dm.margin, 1e-5) << name << " " << d.label;
      const bool below = analyze_nyquist(Loop(p.plant, c, p.delay + dm.margin - 1e-6), theta).stable;
      const bool above = analyze_nyquist(Loop(p.plant, c, p.delay + dm.margin + 1e-6), theta).stable;
      EXPECT_TRUE(below) << name << " " << d.controller << " " << d.label << " DM " << dm.margin;
      EXPECT_FALSE(above) << name << " " << d.controller << " " << d.label << " DM " << dm.margin;
      ++checked;
    }
  }
  EXPECT_GE(checked, 12);  // the reference problems hold 20 published designs, most of them stable
}

}  // namespace
