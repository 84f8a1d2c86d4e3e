// Exact Nyquist analysis (method.md section 3) against published figures and closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include <receptune/loop_grid.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/nyquist.hpp>
#include <receptune/registry.hpp>
#include <receptune/roots.hpp>
#include <receptune/problem.hpp>

#include "test_support.hpp"

using namespace receptune;
using testing_support::ctrl;
using testing_support::vec;

namespace {

std::shared_ptr<const Plant> plant(Eigen::MatrixXd M, Eigen::MatrixXd C, Eigen::MatrixXd K, Eigen::VectorXd b,
                                   Eigen::VectorXd l) {
  return std::make_shared<MatrixPlant>(MatrixPlantData{M, C, K, b, l});
}

std::shared_ptr<const Plant> mass_spring() {
  return plant(Eigen::MatrixXd::Constant(1, 1, 1.0), Eigen::MatrixXd::Constant(1, 1, 0.01),
               Eigen::MatrixXd::Constant(1, 1, 5.0), Eigen::VectorXd::Ones(1), Eigen::VectorXd::Ones(1));
}

std::shared_ptr<const Plant> two_dof(double c12, Eigen::Vector2d b, Eigen::Vector2d l) {
  Eigen::Matrix2d M = Eigen::Matrix2d::Identity(), C, K;
  C << 1, c12, c12, 1;
  K << 3, -2, -2, 3;
  return plant(M, C, K, b, l);
}

std::shared_ptr<const Plant> unstable_two_dof() {
  Eigen::Matrix2d M, C, K;
  M << 10, 0, 0, 11;
  C << 4, 1, 1, 5;
  K << 8, 4, -4, 9;
  return plant(M, C, K, Eigen::Vector2d(-1, 1), Eigen::Vector2d(1, 0));
}

Eigen::VectorXd v(std::initializer_list<double> x) {
  Eigen::VectorXd r(static_cast<Eigen::Index>(x.size()));
  Eigen::Index i = 0;
  for (double d : x) r[i++] = d;
  return r;
}

}  // namespace

// problems.md, mass_spring_1dof: the four published RE/RD designs and their gain margins. The
// papers print one decimal, hence 0.1 dB (plus rounding of their 4-digit gains, checked below).
struct PublishedMargin {
  const char* controller;
  double f, g, gm_db;
};

class MassSpringPublished : public ::testing::TestWithParam<PublishedMargin> {};

TEST_P(MassSpringPublished, ReproducesGainMarginAndMs) {
  const auto& d = GetParam();
  Loop loop(mass_spring(), ctrl(d.controller), 0.1);
  NyquistReport r = analyze_nyquist(loop, v({d.f, d.g}));
  ASSERT_TRUE(r.stable) << r.reason;
  EXPECT_EQ(r.rhp_poles, 0);
  EXPECT_EQ(r.encirclements_ccw, 0);
  ASSERT_FALSE(r.gain_margins_db.empty());
  EXPECT_NEAR(r.gain_margins_db.front(), d.gm_db, 0.1);
  // "All four have achieved Ms close to 1.66" (problems.md): within 0.02.
  EXPECT_NEAR(r.ms, 1.66, 0.02);
}

INSTANTIATE_TEST_SUITE_P(Papers, MassSpringPublished,
                         ::testing::Values(PublishedMargin{"RE", -2.6097, -5.9599, 14.3},
                                           PublishedMargin{"RE", -4.4300, -6.1675, 10.2},
                                           PublishedMargin{"RD", -0.0057, 0.0015, 44.7},
                                           PublishedMargin{"RD", -0.3656, -4.1493, 8.0}),
                         [](const ::testing::TestParamInfo<PublishedMargin>& i) {
                           return std::string(i.param.controller) + "_F" + std::to_string(i.index % 2 + 1);
                         });

TEST(Nyquist, UnstablePlantNeedsTwoCounterClockwiseEncirclements) {
  auto p = unstable_two_dof();
  EXPECT_EQ(p->poles().rhp_count, 2);
  // problems.md: two poles at about 0.0039 +- 0.90j.
  EXPECT_NEAR(p->poles().all.front().real(), 0.0039, 5e-4);
  EXPECT_NEAR(std::abs(p->poles().all.front().imag()), 0.90, 0.01);
  Loop loop(p, ctrl("PID"), 0.5);
  for (auto g : {v({-4.4787, -3.3738, -11.1194}), v({-2.1975, -4.3664, -10.8658})}) {
    NyquistReport r = analyze_nyquist(loop, g);
    EXPECT_TRUE(r.stable) << r.reason;
    EXPECT_EQ(r.encirclements_ccw, 2);
    EXPECT_LT(r.winding_residual, 1e-6);
  }
  NyquistReport zero = analyze_nyquist(loop, v({0, 0, 0}));
  EXPECT_FALSE(zero.stable);
  EXPECT_EQ(zero.encirclements_ccw, 0);
  EXPECT_EQ(zero.closed_loop_rhp, 2);
}

TEST(Nyquist, UndampedModeIndentationMatchesPerturbedPlant) {
  // two_dof_colocated_tau5: C [1 1]^T = 0, so the mode at w = 1 is undamped (poles at +-j).
  auto exact = two_dof(-1.0, {1, 0}, {1, 0});
  auto perturbed = two_dof(-0.9999, {1, 0}, {1, 0});
  ASSERT_EQ(exact->poles().imaginary_axis.size(), 1u);
  EXPECT_NEAR(exact->poles().imaginary_axis[0], 1.0, 1e-9);
  for (auto g : {v({0.5710, 0.2829, 0.4713}), v({0.5193, 0.2424, 0.1804})}) {
    NyquistReport a = analyze_nyquist(Loop(exact, ctrl("PID"), 5.0), g);
    NyquistReport b = analyze_nyquist(Loop(perturbed, ctrl("PID"), 5.0), g);
    EXPECT_EQ(a.stable, b.stable);
    EXPECT_TRUE(a.stable) << a.reason;
    EXPECT_EQ(a.encirclements_ccw, b.encirclements_ccw);
    EXPECT_NEAR(a.ms, b.ms, 1e-3);
  }
}

TEST(Nyquist, VerdictAndMsIndependentOfGridAndIndentation) {
  struct Case {
    std::shared_ptr<const Plant> p;
    const char* c;
    double tau;
    Eigen::VectorXd g;
  };
  std::vector<Case> cases = {
      {mass_spring(), "RE", 0.1, v({-2.6097, -5.9599})},
      {mass_spring(), "RD", 0.1, v({-0.3656, -4.1493})},
      {two_dof(-1.0, {1, 0}, {1, 0}), "PID", 5.0, v({0.5710, 0.2829, 0.4713})},
      {unstable_two_dof(), "PID", 0.5, v({-4.4787, -3.3738, -11.1194})},
  };
  for (const auto& cs : cases) {
    Loop loop(cs.p, ctrl(cs.c), cs.tau);
    NyquistOptions coarse, fine;
    fine.density = 4.0;
    fine.max_angle_deg = 1.0;
    fine.indentation_radius = 1e-9;
    NyquistReport a = analyze_nyquist(loop, cs.g, coarse), b = analyze_nyquist(loop, cs.g, fine);
    EXPECT_EQ(a.stable, b.stable) << cs.c;
    EXPECT_EQ(a.encirclements_ccw, b.encirclements_ccw) << cs.c;
    // The refined minimum is a 1-D local optimum: it agrees to 1e-6 relative (method.md).
    EXPECT_NEAR(a.ms / b.ms, 1.0, 1e-6) << cs.c;
    EXPECT_GT(b.grid_points, a.grid_points);
  }
}

TEST(Nyquist, AnalyticIndentationEqualsExplicitArc) {
  auto p = two_dof(-1.0, {1, 0}, {1, 0});
  Loop loop(p, ctrl("PID"), 5.0);
  for (auto g : {v({0.5710, 0.2829, 0.4713}), v({3.0, 2.0, 1.0}), v({0.5, 0.0, 0.2})}) {
    LoopFunction f = make_loop_function(loop, g);
    NyquistReport a = analyze_nyquist(f);
    f.off_axis = false;
    NyquistReport b = analyze_nyquist(f);
    EXPECT_EQ(a.encirclements_ccw, b.encirclements_ccw);
    EXPECT_EQ(a.stable, b.stable);
  }
}

// A loop that is stable (0.5 / (s + 1), no delay) but whose L is NaN on a band, as bad data or an
// unreported axis pole would make it: the verdict is "unstable" with the reason, never a winding
// number rounded from NaN.
TEST(Nyquist, NonFiniteLoopValueIsNeverAVerdict) {
  LoopFunction f;
  f.L = [](cplx s) {
    const double w = s.imag();
    return (w > 2.0 && w < 3.0) ? cplx(std::nan(""), 0.0) : 0.5 / (s + 1.0);
  };
  f.hint_frequencies = {1.0};
  f.hint_bandwidths = {1.0};
  const NyquistReport r = analyze_nyquist(f);
  EXPECT_FALSE(r.stable);
  EXPECT_NE(r.reason.find("not finite"), std::string::npos) << r.reason;
  // The same loop without the NaN band is stable (the guard is what decides above).
  f.L = [](cplx s) { return 0.5 / (s + 1.0); };
  EXPECT_TRUE(analyze_nyquist(f).stable);
}

// A structure written k1 + k2/s with k2 = 0 is 0 * inf = NaN at s = 0, where the sweep starts
// (no integrator): L is continuous there, so the analysis takes the limit. An integrator that
// the loop does not report is not continuous there and is never silently called stable.
TEST(Nyquist, ZeroIntegralGainIsTheLimitAtTheOrigin) {
  LoopFunction f;
  f.L = [](cplx s) { return (0.5 + 0.0 / s) / (s + 1.0); };
  f.hint_frequencies = {1.0};
  f.hint_bandwidths = {1.0};
  const NyquistReport r = analyze_nyquist(f);
  EXPECT_TRUE(r.stable) << r.reason;
  LoopFunction plain = f;
  plain.L = [](cplx s) { return 0.5 / (s + 1.0); };
  EXPECT_NEAR(r.ms, analyze_nyquist(plain).ms, 1e-9);
  LoopFunction g = f;
  g.L = [](cplx s) { return 0.5 / (s * (s + 1.0)); };  // integrator, poles_at_origin left at 0
  EXPECT_FALSE(analyze_nyquist(g).stable);
}

// The PD case of the PID plugin on a reference problem: Nyquist and the closed-loop roots agree
// that it is stable, with the figures of a vanishing ki.
TEST(Nyquist, PidWithZeroKiAgreesWithRoots) {
  const Problem pr = load_problem("two_dof_tau05");
  const Loop loop(pr.plant, ctrl("PID"), pr.delay);
  const NyquistReport r0 = analyze_nyquist(loop, vec({0.4941, 0.0, 1.3324}));
  const NyquistReport r1 = analyze_nyquist(loop, vec({0.4941, 1e-12, 1.3324}));
  EXPECT_TRUE(r0.stable) << r0.reason;
  EXPECT_NEAR(r0.ms, r1.ms, 1e-9);
  EXPECT_LT(closed_loop_roots(loop, vec({0.4941, 0.0, 1.3324})).spectral_abscissa, 0.0);
}

// First-order lag with delay under P control: L(s) = k e^{-s tau} / (T s + 1). Closed forms:
// phase crossover atan(w T) + w tau = pi, GM = -20 log10(k / sqrt(1 + (w T)^2));
// gain crossover w_c = sqrt(k^2 - 1) / T, PM = pi - atan(w_c T) - w_c tau; stable iff GM > 0.
TEST(Nyquist, FirstOrderLagWithDelayClosedForm) {
  const double T = 2.0, tau = 0.5;
  for (double k : {0.5, 2.0, 4.0, 8.0}) {
    LoopFunction f;
    f.L = [=](cplx s) { return k * std::exp(-s * tau) / (T * s + 1.0); };
    f.delay = tau;
    f.hint_frequencies = {1.0 / T};
    f.hint_bandwidths = {1.0 / T};
    NyquistReport r = analyze_nyquist(f);
    // Solve atan(wT) + w tau = pi by bisection for the closed form.
    double lo = 0, hi = M_PI / tau;
    for (int i = 0; i < 200; ++i) {
      double m = 0.5 * (lo + hi);
      (std::atan(m * T) + m * tau < M_PI ? lo : hi) = m;
    }
    const double w180 = 0.5 * (lo + hi);
    const double gm = -20 * std::log10(k / std::sqrt(1 + w180 * w180 * T * T));
    ASSERT_FALSE(r.gain_margins_db.empty());
    EXPECT_NEAR(r.gain_margins_db.front(), gm, 1e-8) << k;
    EXPECT_NEAR(r.gain_margin_frequencies[std::min_element(r.gain_margins_db.begin(), r.gain_margins_db.end()) -
                                          r.gain_margins_db.begin()],
                w180, 1e-6);
    EXPECT_EQ(r.stable, gm > 0) << k;
    EXPECT_EQ(r.encirclements_ccw, gm > 0 ? 0 : -2) << k;
    if (k > 1) {
      const double wc = std::sqrt(k * k - 1) / T;
      double pm = 180.0 - (std::atan(wc * T) + wc * tau) * 180 / M_PI;
      pm = std::fmod(pm + 540.0, 360.0) - 180.0;
      ASSERT_EQ(r.phase_margins_deg.size(), 1u);
      EXPECT_NEAR(r.phase_margins_deg[0], pm, 1e-6);
    } else {
      EXPECT_TRUE(r.phase_margins_deg.empty());
    }
    // Ms against an independent brute-force scan (1e6 points up to w = 50, |L| < 0.1 beyond).
    double dmin = 1e300;
    for (int i = 0; i <= 1000000; ++i) {
      double w = 50.0 * i / 1e6;
      dmin = std::min(dmin, std::abs(1.0 + f.L(cplx(0, w))));
    }
    EXPECT_LE(r.min_distance, dmin + 1e-12);
    EXPECT_NEAR(r.min_distance, dmin, 1e-7);
  }
}

TEST(Nyquist, NeutralHighFrequencyGainDecidesStability) {
  // RD with |f^T M^-1 b| >= 1 is not strongly stable whatever the rest of the curve does.
  Loop loop(mass_spring(), ctrl("RD"), 0.1);
  NyquistReport r = analyze_nyquist(loop, v({-1.2, -0.5}));
  ASSERT_TRUE(r.high_frequency_gain.has_value());
  EXPECT_NEAR(*r.high_frequency_gain, 1.2, 1e-12);
  EXPECT_FALSE(r.stable);
  // |L(j inf)| = 0.3656 < 1 - 1/Ms is needed for Ms: the tail's bound 1 - c is honoured.
  NyquistReport ok = analyze_nyquist(loop, v({-0.3656, -4.1493}));
  EXPECT_LE(ok.min_distance, 1.0 - 0.3656 + 1e-9);
}

TEST(Nyquist, IntegratorAtOriginIsIndented) {
  // PID on the stable mass-spring: the integrator pole at s = 0 must not break the count.
  Loop loop(mass_spring(), ctrl("PID"), 0.1);
  NyquistReport small = analyze_nyquist(loop, v({0.5, 0.2, 0.1}));
  EXPECT_TRUE(small.stable) << small.reason;
  EXPECT_EQ(small.encirclements_ccw, 0);
  EXPECT_LT(small.winding_residual, 1e-6);
  NyquistReport big = analyze_nyquist(loop, v({50.0, 20.0, 5.0}));
  EXPECT_FALSE(big.stable);
}

// The precomputed-regressor fast path agrees with the exact analysis on random candidates.
TEST(LoopGrid, AgreesWithExactAnalysis) {
  struct Case {
    std::shared_ptr<const Plant> p;
    const char* c;
    double tau;
    Eigen::VectorXd lo, hi;
  };
  std::vector<Case> cases = {
      {mass_spring(), "RE", 0.1, v({-8, -8}), v({2, 2})},
      {mass_spring(), "RD", 0.1, v({-0.9, -8}), v({0.9, 2})},
      {two_dof(-1.0, {1, 0}, {1, 0}), "PID", 5.0, v({0, 0, 0}), v({1.5, 1, 1.5})},
      {unstable_two_dof(), "PID", 0.5, v({-8, -8, -15}), v({0, 0, 0})},
      {mass_spring(), "PIDA", 0.1, v({-2, -2, -2, -0.9}), v({5, 5, 5, 0.9})},
  };
  std::mt19937_64 rng(7);
  for (const auto& cs : cases) {
    auto loop = std::make_shared<Loop>(cs.p, ctrl(cs.c), cs.tau);
    LoopGridOptions go;
    go.lower = cs.lo;
    go.upper = cs.hi;
    LoopGrid grid(loop, go);
    auto ws = grid.make_workspace();
    int compared = 0;
    for (int t = 0; t < 60; ++t) {
      Eigen::VectorXd g(cs.lo.size());
      for (Eigen::Index k = 0; k < g.size(); ++k)
        g[k] = cs.lo[k] + (cs.hi[k] - cs.lo[k]) * std::uniform_real_distribution<double>(0, 1)(rng);
      NyquistReport exact = analyze_nyquist(*loop, g);
      if (exact.min_distance < 1e-3) continue;  // a grazing curve: only the exact analysis decides
      GridAssessment a;
      grid.assess(g, ws, a);
      ++compared;
      EXPECT_EQ(a.stable, exact.stable) << cs.c << " " << g.transpose();
      EXPECT_EQ(a.encirclements_ccw, exact.encirclements_ccw) << cs.c << " " << g.transpose();
      EXPECT_GE(a.min_distance, exact.min_distance - 1e-4 * exact.min_distance);
      // Parabolic refinement on the grid: within 0.2% of the refined exact minimum (h^3 error at
      // 5-degree steps), i.e. well inside the F3 tangency tolerance sqrt(1e-5) = 3e-3.
      EXPECT_NEAR(a.min_distance, exact.min_distance, 2e-3 * std::max(exact.min_distance, 0.05)) << cs.c;
    }
    EXPECT_GT(compared, 40);
  }
}

// Neutral structure without a delay: L tends to the constant c = L(j inf) (no rotation), so the
// |L(j inf)| < 1 rule of delayed neutral loops does not apply; only 1 + c = 0 is degenerate.
// RD on the mass-spring, u = f x'' + g x': the closed loop is (1 - f) s^2 + (0.01 - g) s + 5.
TEST(Nyquist, NeutralWithoutDelayUsesTheConstantLimit) {
  const Loop loop(mass_spring(), ctrl("RD"), 0.0);
  for (const Eigen::VectorXd& g : {vec({-5.0, -1.0}), vec({-1.5, 0.0}), vec({-2.0, 0.0})}) {
    const NyquistReport r = analyze_nyquist(loop, g);
    EXPECT_TRUE(r.stable) << g.transpose() << ": " << r.reason;
    EXPECT_LT(closed_loop_roots(loop, g).spectral_abscissa, 0.0) << g.transpose();
    // Independent dense scan of min |1 + L| (plus the limit |1 + c|, c = -f).
    double dmin = std::abs(1.0 - g[0]);
    for (int i = 1; i <= 200000; ++i) dmin = std::min(dmin, std::abs(1.0 + loop.L(cplx(0.0, 1e-3 * i), g)));
    EXPECT_NEAR(r.min_distance, dmin, 1e-4) << g.transpose();
  }
  // f = 1: 1 + L(j inf) = 0, the s^2 coefficient vanishes.
  EXPECT_FALSE(analyze_nyquist(loop, vec({1.0, -1.0})).stable);
}

// Delayed neutral loop with |L(j inf)| = 1.5 > 1: unstable, and the reported min |1 + L| is the
// true one (dense scan; the rotating tail comes within |1.5 - 1| = 0.5), not a made-up 0.
TEST(Nyquist, NeutralTailAboveOneReportsTheTrueDistance) {
  const Loop loop(mass_spring(), ctrl("RD"), 0.1);
  const Eigen::VectorXd g = vec({-1.5, 0.0});
  const NyquistReport r = analyze_nyquist(loop, g);
  EXPECT_FALSE(r.stable);
  EXPECT_EQ(r.reason.find("passes through -1"), std::string::npos) << r.reason;
  double dmin = 0.5;
  for (int i = 1; i <= 200000; ++i) dmin = std::min(dmin, std::abs(1.0 + loop.L(cplx(0.0, 1e-4 * i), g)));
  EXPECT_NEAR(r.min_distance, dmin, 1e-4);
}

// Loops that do not roll off within the band the delay lets us resolve (a singular M under state
// feedback, absurd gains) end quickly and are never certified stable.
TEST(Nyquist, LoopThatNeverRollsOffIsNotCertified) {
  const auto singular = plant(Eigen::MatrixXd::Zero(1, 1), Eigen::MatrixXd::Constant(1, 1, 1.0),
                              Eigen::MatrixXd::Constant(1, 1, 5.0), Eigen::VectorXd::Ones(1), Eigen::VectorXd::Ones(1));
  const NyquistReport r = analyze_nyquist(Loop(singular, ctrl("RE"), 0.1), vec({1.0, 1.0}));
  EXPECT_FALSE(r.stable);
  EXPECT_NE(r.reason.find("not determined"), std::string::npos) << r.reason;
  for (double k : {1e6, 1e300}) {
    const NyquistReport h = analyze_nyquist(Loop(mass_spring(), ctrl("PID"), 0.1), vec({k, k, k}));
    EXPECT_FALSE(h.stable) << k;
  }
}

// A (plugin) controller whose transfer() has the wrong size is refused with an Error naming it,
// never indexed out of bounds (state feedback needs 1 x n, output feedback 1 x 1).
namespace {
class WrongSizeController final : public Controller {
 public:
  explicit WrongSizeController(Feedback f, int size) : f_(f), size_(size) {}
  std::string name() const override { return "WRONG"; }
  std::string description() const override { return "test"; }
  Feedback feedback() const override { return f_; }
  std::vector<std::string> parameter_names(int) const override { return {"k"}; }
  Eigen::RowVectorXcd transfer(cplx, const Eigen::VectorXd& t, int) const override {
    return Eigen::RowVectorXcd::Constant(size_, cplx(t[0], 0.0));
  }
  ControllerStateSpace time_law(const Plant&, const Eigen::VectorXd&, const SetpointWeights&) const override {
    throw Error("no time law");
  }

 private:
  Feedback f_;
  int size_;
};
}  // namespace

TEST(Nyquist, ControllerTransferOfTheWrongSizeIsAnError) {
  for (auto [f, size] : {std::pair{Feedback::Output, 0}, std::pair{Feedback::Output, 3}, std::pair{Feedback::State, 2}}) {
    const Loop loop(mass_spring(), std::make_shared<WrongSizeController>(f, size), 0.1);
    try {
      analyze_nyquist(loop, vec({0.5}));
      ADD_FAILURE() << "no error for size " << size;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("controller WRONG: transfer() returned"), std::string::npos) << e.what();
    }
    // The scalar C(s) the exact analysis and the search grid read (the default goes through
    // transfer()) is checked the same way.
    if (f == Feedback::Output) {
      try {
        loop.controller().output_transfer(cplx(0.0, 1.0), vec({0.5}), 1);
        ADD_FAILURE() << "no error from output_transfer for size " << size;
      } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("controller WRONG: transfer() returned"), std::string::npos) << e.what();
      }
    }
  }
}
