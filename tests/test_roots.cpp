// Closed-loop roots (method.md section 7): closed forms, independent eigenvalue problems, and the
// agreement of the root verdict with the exact Nyquist verdict over random gain vectors.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include <receptune/error.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/nyquist.hpp>
#include <receptune/problem.hpp>
#include <receptune/registry.hpp>
#include <receptune/roots.hpp>

#include "test_support.hpp"

using namespace receptune;
using testing_support::ctrl;
using testing_support::vec;

namespace {

std::shared_ptr<const MatrixPlant> two_dof(double c12, Eigen::Vector2d b, Eigen::Vector2d l) {
  Eigen::Matrix2d C, K;
  C << 1, c12, c12, 1;
  K << 3, -2, -2, 3;
  return std::make_shared<MatrixPlant>(MatrixPlantData{Eigen::Matrix2d::Identity(), C, K, b, l});
}

/// Distance from z to the nearest element of a set.
double nearest(cplx z, const std::vector<cplx>& set) {
  double d = std::numeric_limits<double>::infinity();
  for (const cplx& s : set) d = std::min({d, std::abs(s - z), std::abs(std::conj(s) - z)});
  return d;
}

/// Branch k of the Lambert W function (w e^w = z), Halley's iteration from the asymptotic guess.
cplx lambert_w(cplx z, int k) {
  const cplx L1 = std::log(z) + cplx(0, 2 * M_PI * k);
  cplx w = k == 0 ? cplx(0.0, 1.0) : L1 - std::log(L1);
  for (int it = 0; it < 100; ++it) {
    const cplx ew = std::exp(w), f = w * ew - z;
    const cplx dw = f / (ew * (w + 1.0) - (w + 2.0) * f / (2.0 * w + 2.0));
    w -= dw;
    if (std::abs(dw) < 1e-16 * std::abs(w)) break;
  }
  return w;
}

}  // namespace

// x'' = -a x'(t - tau) is the scalar DDE y' = -a y(t - tau) for y = x' (RE with f = -a on a free
// mass), times the rigid-body root s = 0: Delta = s (s + a e^{-s tau}). Its roots are
// s = W_k(-a tau) / tau (Lambert W), all branches k.
TEST(RootsAnalytic, ScalarDdeMatchesLambertW) {
  const double a = 1.3, tau = 0.8;
  auto plant = std::make_shared<MatrixPlant>(
      MatrixPlantData{Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Zero(1, 1), Eigen::MatrixXd::Zero(1, 1), vec({1}), vec({1})});
  Loop loop(plant, ctrl("RE"), tau);
  RootOptions o;
  o.max_roots = 8;
  o.collocation_points = 80;  // the automatic choice resolves |Im s| up to ~4 a only; we want 7 branches
  const RootReport r = closed_loop_roots(loop, vec({-a, 0.0}), o);
  std::vector<cplx> expected = {0.0};
  for (int k = 0; k < 7; ++k) expected.push_back(lambert_w(cplx(-a * tau, 0.0), k) / tau);
  ASSERT_EQ(r.roots.size(), 8u);
  // the principal branch is the rightmost pair (a tau = 1.04 < pi / 2: stable), then s = 0, ...
  EXPECT_NEAR(r.roots[0].real(), 0.0, 1e-12);
  for (size_t i = 1; i < r.roots.size(); ++i) {
    EXPECT_LT(nearest(r.roots[i], expected), 1e-10 * std::max(1.0, std::abs(r.roots[i]))) << r.roots[i];
    EXPECT_GT(r.roots[i].imag(), 0.0);
  }
  EXPECT_LT(nearest(expected[1], r.roots), 1e-10);
  EXPECT_FALSE(r.stable);  // s = 0 is a root: the position drifts
  EXPECT_FALSE(r.essential_abscissa);
}

// Without delay the roots are the eigenvalues of the closed-loop matrix, built here by hand:
// state [x; x'; xi] with u = kp (r - l x) + ki xi - kd l x', xi' = -l x.
TEST(RootsAnalytic, NoDelayPidEqualsClosedLoopEigenvalues) {
  auto plant = two_dof(-1.0, {1, 0}, {0, 1});
  const double kp = 0.7, ki = 0.3, kd = 0.5;
  const auto& d = plant->data();
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(5, 5);
  const Eigen::Matrix2d Mi = d.M.inverse();
  A.block(0, 2, 2, 2).setIdentity();
  A.block(2, 0, 2, 2) = -Mi * (d.K + kp * d.b * d.l.transpose());
  A.block(2, 2, 2, 2) = -Mi * (d.C + kd * d.b * d.l.transpose());
  A.block(2, 4, 2, 1) = Mi * d.b * ki;
  A.block(4, 0, 1, 2) = -d.l.transpose();
  const Eigen::VectorXcd ev = A.eigenvalues();
  Loop loop(plant, ctrl("PID"), 0.0);
  const RootReport r = closed_loop_roots(loop, vec({kp, ki, kd}));
  std::vector<cplx> ours = r.roots;
  int upper = 0;
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    EXPECT_LT(nearest(ev[i], ours), 1e-10 * std::max(1.0, std::abs(ev[i])));
    upper += ev[i].imag() >= 0;
  }
  EXPECT_EQ(static_cast<int>(r.roots.size()), upper);
  EXPECT_NEAR(r.spectral_abscissa, ev.real().maxCoeff(), 1e-10);
}

// RE without delay: the quadratic eigenvalue problem of (M, C - b f^T, K - b g^T), solved by the
// plant's own companion-pencil code (independent of the roots module).
TEST(RootsAnalytic, NoDelayStateFeedbackEqualsQuadraticEigenvalues) {
  Eigen::Matrix3d K;
  K << 1500, -500, 0, -500, 600, -100, 0, -100, 100;
  MatrixPlantData d{10 * Eigen::Matrix3d::Identity(), Eigen::Vector3d(5, 2.5, 0.5).asDiagonal(), K, vec({1, 0, 0}),
                    vec({1, 0, 0})};
  const Eigen::Vector3d f(0.0147, 6.9622, 6.432), g(3.0064, -3.9902, 8.8771);
  const std::vector<cplx> qev =
      quadratic_eigenvalues(d.M, d.C - d.b * f.transpose(), d.K - d.b * g.transpose());
  Loop loop(std::make_shared<MatrixPlant>(d), ctrl("RE"), 0.0);
  Eigen::VectorXd theta(6);
  theta << f, g;
  const RootReport r = closed_loop_roots(loop, theta);
  ASSERT_EQ(qev.size(), 6u);
  for (const cplx& s : qev) EXPECT_LT(nearest(s, r.roots), 1e-10 * std::abs(s));
}

// The integrator: with ki != 0 the PID pole at s = 0 cancels in Delta; with ki = 0 the
// integrator state is invisible to the loop and must not be reported either: PID(kp, 0, kd)
// has exactly the roots of the equivalent state feedback u = -kp l x - kd l x'.
TEST(RootsIntegrator, NoSpuriousRootAtTheOrigin) {
  auto plant = two_dof(-1.0, {1, 0}, {1, 0});  // colocated, undamped mode at 1 rad/s
  const double tau = 5.0, kp = 0.5710, kd = 0.4713;
  Loop pid(plant, ctrl("PID"), tau), re(plant, ctrl("RE"), tau);
  RootOptions o;
  o.max_roots = 10;
  const RootReport a = closed_loop_roots(pid, vec({kp, 0.0, kd}), o);
  const RootReport b = closed_loop_roots(re, vec({-kd, 0.0, -kp, 0.0}), o);
  ASSERT_EQ(a.roots.size(), b.roots.size());
  for (size_t i = 0; i < a.roots.size(); ++i) EXPECT_LT(std::abs(a.roots[i] - b.roots[i]), 1e-10) << i;
  EXPECT_GE(a.discarded, 1);  // the hidden integrator mode
  const RootReport c = closed_loop_roots(pid, vec({kp, 0.2829, kd}), o);
  for (const cplx& s : c.roots) EXPECT_GT(std::abs(s), 1e-3);
  // Every reported root solves 1 + L(s) = 0 (they are not plant poles here).
  for (const cplx& s : c.roots) {
    const cplx L = pid.L(s, vec({kp, 0.2829, kd}));
    EXPECT_LT(std::abs(1.0 + L), 1e-9 * (1.0 + std::abs(L))) << s;
  }
}

// An undamped plant mode the actuator cannot reach stays a closed-loop root at +-j (b = [1, -1]
// excites only the anti-symmetric mode; the symmetric one at 1 rad/s is undamped since C [1, 1] = 0).
TEST(RootsUndamped, UncontrollableUndampedModeStaysOnTheAxis) {
  auto plant = two_dof(-1.0, {1, -1}, {1, -1});
  Loop loop(plant, ctrl("PID"), 0.5);
  const RootReport r = closed_loop_roots(loop, vec({0.5, 0.2, 0.3}));
  EXPECT_LT(nearest(cplx(0, 1), r.roots), 1e-10);
  EXPECT_NEAR(r.spectral_abscissa, 0.0, 1e-10);
  EXPECT_FALSE(r.stable);
}

// Neutral structures: the root chain accumulates at ln|J| / tau with |J| = |L(j inf)|, the same
// number the loop reports; |J| >= 1 is unstable whatever the finite roots do.
TEST(RootsNeutral, EssentialAbscissaFromTheHighFrequencyGain) {
  auto plant = std::make_shared<MatrixPlant>(MatrixPlantData{Eigen::MatrixXd::Ones(1, 1),
                                                             Eigen::MatrixXd::Constant(1, 1, 0.01),
                                                             Eigen::MatrixXd::Constant(1, 1, 5.0), vec({1}), vec({1})});
  Loop loop(plant, ctrl("RD"), 0.1);
  const Eigen::VectorXd f2 = vec({-0.3656, -4.1493});
  RootOptions o;
  o.max_roots = 60;
  o.collocation_points = 120;  // resolve the chain up to |Im s| tau ~ 120
  const RootReport r = closed_loop_roots(loop, f2, o);
  ASSERT_TRUE(r.essential_abscissa);
  EXPECT_NEAR(*r.essential_abscissa, std::log(0.3656) / 0.1, 1e-12);
  EXPECT_NEAR(r.high_frequency_gain, *loop.high_frequency_gain(f2), 1e-12);
  EXPECT_TRUE(r.stable);
  // The chain: roots with |Im| tau >> 1 approach Re = ln|J| / tau (within O(1 / |s|)).
  int chain = 0;
  for (const cplx& s : r.roots)
    if (s.imag() * 0.1 > 20.0) {
      ++chain;
      EXPECT_NEAR(s.real(), *r.essential_abscissa, 10.0 / s.imag() * 10.0) << s;
    }
  EXPECT_GT(chain, 3);
  const RootReport u = closed_loop_roots(loop, vec({-1.2, -4.1493}));
  EXPECT_FALSE(u.stable);
  EXPECT_GT(u.spectral_abscissa, 0.0);
  EXPECT_NEAR(u.spectral_abscissa, std::max(u.roots[0].real(), std::log(1.2) / 0.1), 1e-12);
}

// The published designs are stable by both verdicts, and every reported root is a root of the
// exact characteristic function to machine precision.
TEST(RootsPublished, PublishedDesignsAreStableRootsAreExact) {
  for (const std::string name : {"mass_spring_1dof", "three_dof_tau07", "two_dof_colocated_tau5",
                                 "two_dof_noncolocated_tau5", "unstable_two_dof_tau05", "two_dof_tau5", "two_dof_tau05"}) {
    const Problem p = load_problem(name);
    for (const auto& d : p.published) {
      Loop loop(p.plant, ctrl(d.controller), p.delay);
      const Eigen::VectorXd theta = Eigen::Map<const Eigen::VectorXd>(d.gains.data(), static_cast<Eigen::Index>(d.gains.size()));
      const RootReport r = closed_loop_roots(loop, theta);
      SCOPED_TRACE(name + " " + d.controller + " " + d.label);
      EXPECT_TRUE(r.stable);
      EXPECT_LT(r.max_relative_residual, 1e-12);
      for (size_t i = 0; i < r.roots.size(); ++i) {
        const cplx L = loop.L(r.roots[i], theta);
        EXPECT_LT(std::abs(1.0 + L), 1e-8 * (1.0 + std::abs(L))) << r.roots[i];
        EXPECT_NEAR(r.damping[i], -r.roots[i].real() / std::abs(r.roots[i]), 1e-15);
        if (i > 0) EXPECT_GE(r.roots[i - 1].real(), r.roots[i].real());
      }
    }
  }
}

// Plants above 40 DOFs known by their modes take the modal root path (modal_roots.cpp), whose
// controller term C (sI - A)^-1 must hold for any number of controller states: PID and PIDA have
// one, PIDF two (the filtered derivative). Every root reported for chain_50 is a zero of 1 + L
// (relative residual 1e-8, as for the published designs above: Newton converges quadratically,
// so a root is either exact to rounding or far off), and PIDF with Tf = 1e-6 has the PID's
// dominant root within 1e-5 (L moves by O(w Tf) ~ 1e-6 near the crossover at w ~ 0.3).
TEST(RootsModal, ChainRootsAreZerosOfOnePlusLForEveryControllerStateCount) {
  const Problem p = load_problem("chain_50");
  const std::vector<std::pair<std::string, std::vector<double>>> cases = {
      {"PID", {0.0989, 0.0308, 0.318}}, {"PIDF", {0.0989, 0.0308, 0.318, 1e-6}}, {"PIDF", {0.0989, 0.0308, 0.318, 0.5}},
      {"PIDA", {0.0989, 0.0308, 0.318, 0.01}}};
  std::vector<cplx> dominant;
  for (const auto& [name, g] : cases) {
    Loop loop(p.plant, ctrl(name), p.delay);
    const Eigen::VectorXd theta = Eigen::Map<const Eigen::VectorXd>(g.data(), static_cast<Eigen::Index>(g.size()));
    const RootReport r = closed_loop_roots(loop, theta);
    SCOPED_TRACE(name + " Tf/ka " + std::to_string(g.back()));
    ASSERT_FALSE(r.roots.empty());
    for (const cplx& s : r.roots) {
      const cplx L = loop.L(s, theta);
      EXPECT_LT(std::abs(1.0 + L), 1e-8 * (1.0 + std::abs(L))) << s;
    }
    dominant.push_back(r.roots.front());
  }
  EXPECT_LT(std::abs(dominant[1] - dominant[0]), 1e-5 * std::abs(dominant[0])) << dominant[1] << " vs " << dominant[0];
}

// The root verdict (spectral abscissa < 0) and the exact Nyquist verdict agree on >= 1000 random
// gain vectors per reference problem: half drawn in the problem's search box, half in a +-60% box
// around a published design (mostly stable there). Vectors within 1e-6 of the stability boundary
// (|spectral abscissa| < 1e-6, min |1 + L| < 1e-6, or |J| within 1e-6 of 1) are skipped. The
// Nyquist options are coarser than the defaults but still exact for the winding number: the
// angle step stays far below pi and the strictly proper tail beyond |L| < 0.05 cannot encircle -1.
struct AgreementCase {
  const char* problem;
  std::vector<std::pair<const char*, int>> structures;  // controller, samples
};
class RootsNyquistAgreement : public ::testing::TestWithParam<AgreementCase> {};

TEST_P(RootsNyquistAgreement, NoDisagreement) {
  const AgreementCase c = GetParam();
  const Problem p = load_problem(c.problem);
  NyquistOptions no;
  no.keep_curve = false;
  no.max_angle_deg = 20.0;
  no.max_relative_step = 0.3;
  no.density = 0.5;
  no.tail_level = 0.05;
  std::mt19937_64 rng(20240611);
  int total = 0, stable = 0, unstable = 0, skipped = 0;
  for (const auto& [cname, samples] : c.structures) {
    const std::string name = cname;
    auto controller = ctrl(name);
    Loop loop(p.plant, controller, p.delay);
    const GainBounds& box = p.bounds.at(name);
    const PublishedDesign* pub = nullptr;
    for (const auto& d : p.published)
      if (d.controller == name) pub = &d;
    for (int i = 0; i < samples; ++i) {
      Eigen::VectorXd th(static_cast<Eigen::Index>(box.lower.size()));
      for (Eigen::Index j = 0; j < th.size(); ++j) {
        double lo = box.lower[j], hi = box.upper[j];
        if (pub && i % 2 == 1 && j < static_cast<Eigen::Index>(pub->gains.size())) {
          const double g = pub->gains[j];
          lo = g - 0.6 * std::abs(g);
          hi = g + 0.6 * std::abs(g);
        }
        th[j] = std::uniform_real_distribution<double>(lo, hi)(rng);
      }
      const RootReport r = closed_loop_roots(loop, th);
      const NyquistReport n = analyze_nyquist(loop, th, no);
      ++total;
      if (std::abs(r.spectral_abscissa) < 1e-6 || n.min_distance < 1e-6 || std::abs(r.high_frequency_gain - 1.0) < 1e-6) {
        ++skipped;
        continue;
      }
      (n.stable ? stable : unstable)++;
      EXPECT_EQ(n.stable, r.stable) << c.problem << " " << name << " gains " << th.transpose()
                                     << ": spectral abscissa " << r.spectral_abscissa << ", rightmost root "
                                     << (r.roots.empty() ? cplx() : r.roots[0]) << ", Nyquist: " << n.reason;
    }
  }
  EXPECT_GE(total, 1000);
  EXPECT_LT(skipped, total / 20);
  // Both verdicts are well represented, or the test would prove little.
  EXPECT_GE(stable, 100);
  EXPECT_GE(unstable, 100);
  std::printf("%s: %d vectors, %d stable, %d unstable, %d skipped\n", c.problem, total, stable, unstable, skipped);
}

INSTANTIATE_TEST_SUITE_P(
    ReferenceProblems, RootsNyquistAgreement,
    ::testing::Values(AgreementCase{"mass_spring_1dof", {{"RE", 300}, {"RD", 300}, {"PID", 250}, {"PIDA", 150}}},
                      AgreementCase{"three_dof_tau07", {{"RE", 500}, {"RD", 500}}},
                      AgreementCase{"two_dof_colocated_tau5", {{"PID", 1000}}},
                      AgreementCase{"two_dof_noncolocated_tau5", {{"PID", 1000}}},
                      AgreementCase{"unstable_two_dof_tau05", {{"PID", 800}, {"PIDA", 200}}},
                      AgreementCase{"two_dof_tau5", {{"PID", 1000}}},
                      AgreementCase{"two_dof_tau05", {{"PID", 800}, {"PIDA", 200}}}),
    [](const ::testing::TestParamInfo<AgreementCase>& i) { return std::string(i.param.problem); });

TEST(RootsInput, BadInputThrows) {
  MatrixPlantData d{Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Ones(1, 1), vec({1}), vec({1})};
  ControllerStateSpace law = ctrl("RE")->time_law(MatrixPlant(d), vec({0.1, 0.2}), SetpointWeights{});
  EXPECT_THROW(closed_loop_roots(d, law, -1.0), Error);
  EXPECT_THROW(closed_loop_roots(d, law, std::nan("")), Error);
  ControllerStateSpace bad = law;
  bad.Dz.resize(2);
  EXPECT_THROW(closed_loop_roots(d, bad, 0.1), Error);
  MatrixPlantData singular = d;
  singular.M.setZero();
  EXPECT_THROW(closed_loop_roots(singular, law, 0.1), Error);
}
