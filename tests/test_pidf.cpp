// The built-in PIDF structure (docs/method.md section 2): its loop gain against a hand-derived
// value, the limit Tf -> 0 (the PID), the N option, the time law realising the transfer, the
// search grid's cached-plant-part path against the exact analysis, export coefficients, design in
// every formulation, and the CLI.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include <receptune/bench/design_text.hpp>
#include <receptune/design.hpp>
#include <receptune/export.hpp>
#include <receptune/loop_grid.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/nyquist.hpp>
#include <receptune/problem.hpp>
#include <receptune/roots.hpp>
#include <receptune/simulation.hpp>
#include <receptune/verification.hpp>

#include "test_support.hpp"

using namespace receptune;
using testing_support::ctrl;
using testing_support::vec;

namespace {

// The receptune binary with args, its stdout and stderr together.
testing_support::CliRun run(const std::string& args) {
  return testing_support::run_shell(std::string(RECEPTUNE_BINARY) + " " + args + " 2>&1");
}

}  // namespace

// mass_spring_1dof: m = 1, c = 0.01, k = 5, b = l = 1, tau = 0.1. At w = 2 rad/s, by hand,
//   H(2j) = 1/(k - m w^2 + j c w) = 1/(1 + 0.02 j),
//   q(2j) = kp + ki/(2j) + kd 2j/(1 + 2j Tf),
//   L(2j) = q(2j) H(2j) e^{-0.2 j}.
// With kp = 1.2, ki = 0.8, kd = 0.5, Tf = 0.25: 2j Tf = 0.5j, kd 2j/(1 + 0.5j) = j/(1 + 0.5j)
// = (0.5 + j)/1.25 = 0.4 + 0.8j, ki/(2j) = -0.4j, so q = 1.6 + 0.4j exactly.
TEST(Pidf, LoopGainAtOneFrequencyByHand) {
  const Problem p = load_problem("mass_spring_1dof");
  const Loop loop(p.plant, ctrl("PIDF"), p.delay);
  const cplx L = loop.L(cplx(0.0, 2.0), vec({1.2, 0.8, 0.5, 0.25}));
  const cplx want = cplx(1.6, 0.4) / cplx(1.0, 0.02) * std::exp(cplx(0.0, -0.2));
  EXPECT_LT(std::abs(L - want), 1e-14);  // a handful of complex operations on O(1) numbers
  EXPECT_FALSE(loop.controller().linear_in_gains());
  EXPECT_EQ(loop.parameter_names(), (std::vector<std::string>{"kp", "ki", "kd", "Tf"}));
}

// Tf = 0 is the PID exactly; Tf = 1e-6 moves L by kd Tf w^2 |lHb| / |1 + Tf jw|. On
// two_dof_colocated_tau5 (F3 gains, kd = 0.4713) the minimum distance sits at w ~ 0.56 rad/s,
// where |lHb| < 2: |dL| < 0.4713 * 1e-6 * 0.32 * 2 ~ 3e-7, so Ms (~2.04) moves by < Ms^2 |dL|
// ~ 1.3e-6 (1e-5 asked). In the time domain the filter's 1e-6 s boundary layer after every echo
// t = j tau is far below the simulation step (h = 0.089 s, set by the plant's modes, docs/method.md
// section 6): the cubic input of that step carries v' = 0 instead of -kd y'', an error of order
// kd |y''| h^2 ~ 2e-3 per echo before the loop damps it; measured 1.0e-4 in IAE, 1e-3 asked.
TEST(Pidf, VanishingFilterIsThePid) {
  const Problem p = load_problem("two_dof_colocated_tau5");
  const auto pid = std::make_shared<Loop>(p.plant, ctrl("PID"), p.delay);
  const auto pidf = std::make_shared<Loop>(p.plant, ctrl("PIDF"), p.delay);
  const Eigen::VectorXd g = vec({0.5710, 0.2829, 0.4713});
  const Verification a = verify(p, *pid, g, {});
  const Verification b0 = verify(p, *pidf, vec({0.5710, 0.2829, 0.4713, 0.0}), {});
  const Verification b = verify(p, *pidf, vec({0.5710, 0.2829, 0.4713, 1e-6}), {});
  ASSERT_TRUE(a.nyquist.stable);
  ASSERT_TRUE(a.indices && b0.indices && b.indices);
  EXPECT_EQ(b0.nyquist.stable, a.nyquist.stable);
  EXPECT_NEAR(b0.nyquist.ms, a.nyquist.ms, 1e-12 * a.nyquist.ms);  // the same q(s), the same law
  EXPECT_NEAR(b0.indices->iae, a.indices->iae, 1e-12 * a.indices->iae);
  EXPECT_EQ(b.nyquist.stable, a.nyquist.stable);
  EXPECT_EQ(b.nyquist.encirclements_ccw, a.nyquist.encirclements_ccw);
  EXPECT_NEAR(b.nyquist.ms, a.nyquist.ms, 1e-5);
  EXPECT_NEAR(b.indices->iae, a.indices->iae, 1e-3);
  // A real filter changes the loop: Tf = 0.5 s is slower than the crossover (~0.7 rad/s).
  const Verification slow = verify(p, *pidf, vec({0.5710, 0.2829, 0.4713, 0.5}), {});
  EXPECT_GT(std::abs(slow.nyquist.ms - a.nyquist.ms), 0.1);
}

// PIDF:N=10 is PIDF with Tf = |kd/kp|/10: the same loop, point by point, and kp = 0 drops the
// derivative (Tf infinite).
TEST(Pidf, FilterFixedThroughN) {
  const Problem p = load_problem("two_dof_colocated_tau5");
  const auto n10 = ctrl("pidf:N=10");
  EXPECT_EQ(n10->name(), "PIDF:N=10");
  EXPECT_EQ(n10->parameter_count(2), 3);
  EXPECT_EQ(n10->bounds_name(), "PID");
  const Loop a(p.plant, n10, p.delay), b(p.plant, ctrl("PIDF"), p.delay), pid(p.plant, ctrl("PID"), p.delay);
  for (double w : {0.01, 0.3, 1.7, 40.0}) {
    const cplx s(0.0, w);
    EXPECT_EQ(a.L(s, vec({0.6, 0.3, -0.45})), b.L(s, vec({0.6, 0.3, -0.45, 0.075})));
    EXPECT_EQ(a.L(s, vec({0.0, 0.3, 0.45})), pid.L(s, vec({0.0, 0.3, 0.0})));
  }
  for (const char* bad : {"PIDF:N=0", "PIDF:N=-3", "PIDF:N=abc", "PIDF:M=3", "PIDF:N=1e999", "PID:N=10"})
    EXPECT_THROW(ctrl(bad), Error) << bad;
}

// The search grid's pass (output_transfer_on_axis, one division per point, an AVX2 clone) gives
// output_transfer(jw)'s bits at every point (the plugin contract, controller.hpp): the grid of a
// problem, w = 0, the subnormal and the huge frequencies that leave the one-division range
// (|w (1 + w^2 Tf^2)| outside [2^-1022, 2^1022]), for ki = 0, Tf = 0 and PIDF:N=10 with
// kp = 0. And C(jw) is the quotient formula's to round-off: each part within 8 eps of the sum of
// its terms' moduli (r = 1/(w den) and the products taken from it: 3 roundings of 2^-53, then a
// sum of two or three terms; a long double reference).
TEST(Pidf, OnAxisPassIsOutputTransferBitForBit) {
  const Problem p = load_problem("two_dof_colocated_tau5");
  const auto loop = std::make_shared<Loop>(p.plant, ctrl("PIDF"), p.delay);
  LoopGridOptions o;
  loop->controller().default_bounds(p.plant->dofs(), o.lower, o.upper);
  std::vector<double> w = LoopGrid(loop, o).frequencies();
  for (double x : {0.0, 1e-310, 4e-308, 1e-200, 1e100, 1e120, 1e160, 1e300, 1.7e308})
    for (int k = 0; k < 7; ++k) w.insert(w.begin() + static_cast<long>((w.size() * (2 * k + 1)) / 14), x);
  const int n = static_cast<int>(w.size());
  const auto same = [](double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; };
  const auto pidf = ctrl("PIDF"), n10 = ctrl("PIDF:N=10");
  struct Case {
    std::shared_ptr<const Controller> c;
    Eigen::VectorXd theta;
  };
  for (const Case& cs : {Case{pidf, vec({0.57, 0.28, 0.47, 0.05})}, Case{pidf, vec({-1.5, 0.0, 2.0, 3.0})},
                         Case{pidf, vec({0.57, -0.28, 0.47, 0.0})}, Case{pidf, vec({2.0, 7.0, -9.0, 10.0})},
                         Case{n10, vec({0.6, 0.3, -0.45})}, Case{n10, vec({0.0, 0.3, 0.45})}}) {
    std::vector<double> re(w.size()), im(w.size());
    cs.c->output_transfer_on_axis(w.data(), n, cs.theta, 2, re.data(), im.data());
    const PidForm f = *cs.c->pid_form(cs.theta);
    int checked = 0;
    for (int i = 0; i < n; ++i) {
      const cplx c = cs.c->output_transfer(cplx(0.0, w[i]), cs.theta, 2);
      ASSERT_TRUE(same(re[i], c.real()) && same(im[i], c.imag())) << cs.theta.transpose() << " w = " << w[i];
      if (!(w[i] >= 1e-300 && w[i] <= 1e150)) continue;  // no reference: the pole, subnormal or overflowing quotients
      const long double x = w[i], wt = x * f.tf, den = 1.0L + wt * wt;
      const long double d_re = f.kd * x * wt / den, d_im = f.kd * x / den, i_im = f.ki != 0.0 ? f.ki / x : 0.0L;
      const long double eps = std::numeric_limits<double>::epsilon();
      EXPECT_LE(std::fabs(static_cast<long double>(re[i]) + f.kp + d_re), 8 * eps * (std::fabs(f.kp) + std::fabs(d_re)))
          << cs.theta.transpose() << " w = " << w[i];
      EXPECT_LE(std::fabs(static_cast<long double>(im[i]) + d_im - i_im), 8 * eps * (std::fabs(d_im) + std::fabs(i_im)))
          << cs.theta.transpose() << " w = " << w[i];
      ++checked;
    }
    EXPECT_GT(checked, 1000);
  }
}

// u = ([Cc (sI - A)^-1 Bz + Dz] z + [Cc (sI - A)^-1 Br + Dr + Dr1 s] r) / (1 + lag s) with
// z = [x; s x; s^2 x] must be -C(s) l x + (kp + ki/s + c kd s/(1 + Tf s)) r, c = 1 for the
// derivative on the error: one state (int e) and the output lag Tf (docs/method.md section 2).
TEST(Pidf, TimeLawRealisesTheTransfer) {
  const MatrixPlantData d = testing_support::two_dof_test_plant();
  const MatrixPlant plant(d);
  const auto c = ctrl("PIDF");
  for (const Eigen::VectorXd& theta : {vec({0.571, 0.2829, 0.4713, 0.37}), vec({0.571, 0.2829, 0.4713, 0.0})})
    for (DerivativeOn on : {DerivativeOn::Measurement, DerivativeOn::Error}) {
      const ControllerStateSpace ss = c->time_law(plant, theta, SetpointWeights::derivative_on(on));
      const Eigen::Index nc = ss.A.rows();
      EXPECT_EQ(nc, 1);
      EXPECT_EQ(ss.lag, theta[3]);
      for (cplx s : {cplx(0.0, 0.7), cplx(0.3, 2.5), cplx(-0.2, 0.05)}) {
        const Eigen::MatrixXcd R = (s * Eigen::MatrixXcd::Identity(nc, nc) - ss.A.cast<cplx>()).inverse();
        const Eigen::RowVectorXcd g = ss.C.cast<cplx>() * R * ss.Bz.cast<cplx>() + ss.Dz.cast<cplx>();
        const cplx lag = 1.0 + ss.lag * s;
        const Eigen::RowVectorXcd from_x = (g.segment(0, 2) + s * g.segment(2, 2) + s * s * g.segment(4, 2)) / lag;
        const cplx from_r = ((ss.C.cast<cplx>() * R * ss.Br.cast<cplx>())(0) + ss.Dr + ss.Dr1 * s) / lag;
        const cplx dterm = theta[2] * s / (1.0 + theta[3] * s);
        const cplx q = theta[0] + theta[1] / s + dterm;
        EXPECT_LT((from_x + q * d.l.transpose().cast<cplx>()).norm(), 1e-12 * std::abs(q));
        const cplx want_r = theta[0] + theta[1] / s + (on == DerivativeOn::Error ? dterm : 0.0);
        EXPECT_LT(std::abs(from_r - want_r), 1e-12 * std::abs(q));
      }
    }
}

// The search grid evaluates PIDF as -C(jw) times the cached plant part: the same verdict as the
// exact analysis on a stable and an open-loop unstable plant, and the same minimum distance to
// the grid's resolution (5 degree / 5 % steps, cubic refinement: 1e-3 relative is generous).
TEST(Pidf, SearchGridAgreesWithTheExactAnalysis) {
  for (const char* name : {"two_dof_colocated_tau5", "unstable_two_dof_tau05", "mass_spring_1dof"}) {
    const Problem p = load_problem(name);
    const auto loop = std::make_shared<Loop>(p.plant, ctrl("PIDF"), p.delay);
    LoopGridOptions o;
    loop->controller().default_bounds(p.plant->dofs(), o.lower, o.upper);
    const LoopGrid grid(loop, o);
    EXPECT_FALSE(grid.linear());
    LoopGrid::Workspace ws = grid.make_workspace();
    int stable = 0;
    for (int i = 0; i < 60; ++i) {
      // A deterministic spread over the box, Tf from 0 to 10 s on a log-like scale.
      const double u = (i * 0.618034) - std::floor(i * 0.618034), v = (i * 0.754878) - std::floor(i * 0.754878);
      const double t = (i * 0.569840) - std::floor(i * 0.569840);
      const double sign = p.plant->poles().rhp_count > 0 ? -1.0 : 1.0;
      const Eigen::VectorXd theta = vec({sign * (0.2 + 4 * u), sign * 2 * v, sign * 3 * t, (i % 4) * 0.1 * u});
      GridAssessment ga;
      grid.assess(theta, ws, ga);
      NyquistOptions no;
      const NyquistReport r = analyze_nyquist(*loop, theta, no);
      EXPECT_EQ(ga.stable, r.stable) << name << " " << theta.transpose();
      if (r.stable) {
        ++stable;
        EXPECT_NEAR(ga.min_distance, r.min_distance, 1e-3 * r.min_distance) << name << " " << theta.transpose();
      }
    }
    EXPECT_GT(stable, 0) << name;  // the comparison saw stable loops
  }
}

// PIDF's own filter is exported as designed: q(s) = ((kp Tf + kd) s^2 + (kp + ki Tf) s + ki) /
// (Tf s^2 + s), poles 0 and -1/Tf, no extra filter, and its Tustin form equals the PID's filtered
// with the same Tf.
TEST(Pidf, ExportKeepsItsFilter) {
  const Problem p = load_problem("mass_spring_1dof");
  const double kp = 1.4160, ki = 1.5225, kd = 0.8718, Tf = 0.05, T = 0.01;
  const Loop pidf(p.plant, ctrl("PIDF"), p.delay), pid(p.plant, ctrl("PID"), p.delay);
  ExportOptions o;
  o.ts = T;
  const ControllerExport x = export_controller(pidf, vec({kp, ki, kd, Tf}), o);
  o.filter_time_constant = Tf;
  const ControllerExport y = export_controller(pid, vec({kp, ki, kd}), o);
  const std::vector<double> num{kp * Tf + kd, kp + ki * Tf, ki}, den{Tf, 1.0, 0.0};
  ASSERT_EQ(x.ideal.num.size(), 3u);
  ASSERT_EQ(x.ideal.den.size(), 3u);
  for (int i = 0; i < 3; ++i) {  // a few products of O(1) numbers: 1e-14 is round-off
    EXPECT_NEAR(x.ideal.num[i], num[i], 1e-14);
    EXPECT_NEAR(x.ideal.den[i], den[i], 1e-14);
    EXPECT_NEAR(x.filtered.num[i], num[i], 1e-14);
  }
  EXPECT_EQ(x.filter_time_constant, Tf);
  ASSERT_EQ(x.poles.size(), 2u);
  EXPECT_NEAR(std::min(x.poles[0].real(), x.poles[1].real()), -1.0 / Tf, 1e-12 / Tf);
  EXPECT_NEAR(std::max(x.poles[0].real(), x.poles[1].real()), 0.0, 1e-12);
  ASSERT_EQ(x.discrete.num.size(), y.discrete.num.size());
  for (std::size_t i = 0; i < y.discrete.num.size(); ++i) {
    EXPECT_NEAR(x.discrete.num[i], y.discrete.num[i], 1e-12 * std::max(1.0, std::abs(y.discrete.num[i])));
    EXPECT_NEAR(x.discrete.den[i], y.discrete.den[i], 1e-12);
  }
  // The implemented loop is the designed loop: the same Ms.
  EXPECT_NEAR(x.ms_continuous, x.ms_design, 1e-9 * x.ms_design);
  EXPECT_NE(x.matlab[1].find("pid(1.416, 1.5225, 0.8718, 0.05)"), std::string::npos) << x.matlab[1];
}

// PIDF designs in every formulation and the winner is the exact analysis' figure. The search box
// is the problem's PID box with Tf in [0, 1/w_ref] = [0, 5] s: at this small budget F3's tangency
// is not always reached in the plant-scaled default box, a decade wider each way (the default
// budget reaches it: `design two_dof_colocated_tau5 --controller PIDF --formulation F3`).
TEST(Pidf, DesignsInEveryFormulation) {
  Problem p = load_problem("two_dof_colocated_tau5");
  p.bounds["PIDF"] = GainBounds{{0.0, 0.0, 0.0, 0.0}, {3.0, 2.0, 3.0, 5.0}};
  const auto loop = std::make_shared<Loop>(p.plant, ctrl("PIDF"), p.delay);
  for (const char* f : {"F1", "F2", "F3", "F4", "F5"}) {
    bench::DesignText text;
    text.values = {{"formulation", f}, {"optimizer", "de"}, {"budget", "1200"}, {"seed", "2"}};
    const DesignSpec spec = bench::make_design_spec(p, *loop, text);
    const DesignOutcome r = run_design(p, loop, spec);
    EXPECT_EQ(r.gains.size(), 4) << f;
    EXPECT_TRUE(r.success) << f << ": " << r.failure;
    EXPECT_TRUE(r.verification.nyquist.stable) << f;
    EXPECT_GE(r.gains[3], 0.0) << f;
    const Verification again = verify_design(p, *loop, spec, r.gains);
    EXPECT_DOUBLE_EQ(again.nyquist.ms, r.verification.nyquist.ms) << f;
  }
}

// The simulation step follows the controller's own mode too (docs/method.md section 6): the
// filter pole -1/Tf refines the plant's step (h omega <= 0.2) down to 1/16 of it. On
// two_dof_colocated_tau5 (tau = 5 s; the plant alone gives 56 steps per delay, h = 0.0893 s) with
// the published F3 gains, the IAE at the chosen step against a converged run (7168 steps per
// delay; successive refinements there differ by < 2e-9 relative). With the plant's step alone the
// errors were 1.6e-6 (Tf = 0.05 s), 5.7e-6 (0.01 s) and 1.4e-5 (1e-6 s), against 9e-9 for the PID
// at that step. Now: Tf = 0.05 s is resolved (h = 0.01 s), measured 2.6e-10, limit 1e-8 (the PID's
// own error); Tf = 0.01 and 1e-6 s are beyond the refinement limit (h = 0.0056 s): 2.2e-10 and
// 4.7e-8 (the second-order boundary layer after each echo), limit 1e-6 (the doc's accuracy figure
// for the reference problems). The PID keeps the plant's step.
TEST(Pidf, SimulationStepResolvesTheFilter) {
  const Problem p = load_problem("two_dof_colocated_tau5");
  const auto plant = std::dynamic_pointer_cast<const MatrixPlant>(p.plant);
  ASSERT_TRUE(plant);
  SimulationOptions o;
  o.horizon = p.tracking_horizon;
  Simulator pid(*plant, ctrl("PID"), p.delay, o);
  const SimulationResult rp = pid.simulate(vec({0.571, 0.2829, 0.4713}));
  EXPECT_EQ(rp.steps_per_delay, 56);
  const double h_plant = rp.step;
  for (const double Tf : {0.05, 0.01, 1e-6}) {
    SCOPED_TRACE(Tf);
    const Eigen::VectorXd theta = vec({0.571, 0.2829, 0.4713, Tf});
    Simulator sim(*plant, ctrl("PIDF"), p.delay, o);
    const SimulationResult r = sim.simulate(theta);
    SimulationOptions fine = o;
    fine.steps_per_delay = 7168;
    const SimulationResult c = Simulator(*plant, ctrl("PIDF"), p.delay, fine).simulate(theta);
    const double err = std::abs(r.indices.iae - c.indices.iae) / c.indices.iae;
    const bool resolved = 1.0 / Tf <= 16.0 * 0.2 / h_plant;  // Tf = 0.05 s only
    if (resolved) {
      EXPECT_LE(r.step / Tf, 0.2 * (1.0 + 1e-12));  // h |eigenvalue| <= step_accuracy
      EXPECT_LT(err, 1e-8);
    } else {
      EXPECT_NEAR(r.step, h_plant / 16.0, 0.02 * h_plant / 16.0);  // the refinement limit (whole steps per delay)
      EXPECT_LT(err, 1e-6);
    }
  }
  // The same simulator goes back to the plant's step for a PID-like law (Tf = 0).
  Simulator sim(*plant, ctrl("PIDF"), p.delay, o);
  sim.simulate(vec({0.571, 0.2829, 0.4713, 1e-3}));
  EXPECT_EQ(sim.simulate(vec({0.571, 0.2829, 0.4713, 0.0})).steps_per_delay, 56);
}

// PIDF's default box follows the plant's scale as the PID's does (docs/problem-format.md,
// "Default search boxes"): kp, ki, kd exactly the PID's box, Tf in [0, 1/w_ref]; PIDF:N=10 is the
// PID's box. mass_spring_1dof: k = 5 N/m, w_ref = sqrt(5) rad/s (its mode, below 1/tau = 10);
// shear_building_4storey: 2000 N/m storeys, w_ref = 4.8977 rad/s (DefaultBox tests). The
// boxes are computed, so 1e-12 relative is round-off.
TEST(Pidf, DefaultBoxFollowsThePlantScale) {
  double tf_top[2] = {0.0, 0.0};
  int i = 0;
  for (const char* name : {"mass_spring_1dof", "shear_building_4storey"}) {
    SCOPED_TRACE(name);
    Problem p = load_problem(name);
    p.bounds.clear();
    Eigen::VectorXd plo, phi, lo, hi, nlo, nhi;
    search_box(p, Loop(p.plant, ctrl("PID"), p.delay), DesignSpec{}, plo, phi);
    search_box(p, Loop(p.plant, ctrl("PIDF"), p.delay), DesignSpec{}, lo, hi);
    search_box(p, Loop(p.plant, ctrl("PIDF:N=10"), p.delay), DesignSpec{}, nlo, nhi);
    ASSERT_EQ(hi.size(), 4);
    EXPECT_EQ(lo.head(3), plo);
    EXPECT_EQ(hi.head(3), phi);
    EXPECT_EQ(nlo, plo);
    EXPECT_EQ(nhi, phi);
    EXPECT_EQ(lo[3], 0.0);
    const double w_ref = phi[1] / phi[0];  // ki's bound over kp's: w_ref
    EXPECT_NEAR(hi[3], 1.0 / w_ref, 1e-12 / w_ref);
    tf_top[i++] = hi[3];
  }
  EXPECT_NEAR(tf_top[0], 1.0 / std::sqrt(5.0), 1e-9);
  EXPECT_NEAR(tf_top[1], 1.0 / 4.8977, 1e-3 / 4.8977);
}

TEST(Pidf, Cli) {
  testing_support::CliRun r = run("plugins");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("PIDF"), std::string::npos) << r.out;
  r = run("analyze two_dof_colocated_tau5 --controller PIDF --gains 0.571,0.2829,0.4713,-0.1");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("Tf must be >= 0"), std::string::npos) << r.out;
  r = run("analyze two_dof_colocated_tau5 --controller PIDF:N=0 --gains 0.571,0.2829,0.4713");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("N=<derivative filter ratio > 0>"), std::string::npos) << r.out;
  r = run("analyze two_dof_colocated_tau5 --controller PIDF:N=10 --gains 0.571,0.2829,0.4713 --json");
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["controller"], "PIDF:N=10");
  EXPECT_TRUE(j["stable"].get<bool>());
}

namespace {

// PIDF's law in the classic two-state realisation (the filter state w, Tf w' = -w + y_d, the
// control (kd/Tf)(y_d - w) + ...; earlier versions' time law): a plain LTI law, simulated by the
// lag-free scheme. Well conditioned where the step resolves the filter (h <= Tf / 4 below), so it
// is an independent reference for the lagged law there.
ControllerStateSpace classic_pidf(const MatrixPlant& plant, double kp, double ki, double kd, double Tf, double c) {
  const Eigen::VectorXd l = *plant.sensor();
  const int n = plant.dofs();
  ControllerStateSpace ss;
  ss.A = Eigen::MatrixXd::Zero(2, 2);
  ss.A(1, 1) = -1.0 / Tf;
  ss.Bz = Eigen::MatrixXd::Zero(2, 3 * n);
  ss.Bz.block(0, 0, 1, n) = -l.transpose();
  ss.Bz.block(1, 0, 1, n) = -l.transpose() / Tf;
  ss.Br = Eigen::Vector2d(1.0, c / Tf);
  ss.C = Eigen::RowVector2d(ki, -kd / Tf);
  ss.Dz = Eigen::RowVectorXd::Zero(3 * n);
  ss.Dz.segment(0, n) = -(kp + kd / Tf) * l.transpose();
  ss.Dr = kp + c * kd / Tf;
  return ss;
}

struct MassSpring {
  Problem p = load_problem("mass_spring_1dof");
  std::shared_ptr<const MatrixPlant> plant = std::dynamic_pointer_cast<const MatrixPlant>(p.plant);
  SimulationOptions options(DerivativeOn on, int steps_per_delay = 0) const {
    SimulationOptions o;
    o.horizon = p.tracking_horizon;
    o.setpoint = SetpointWeights::derivative_on(on);
    o.steps_per_delay = steps_per_delay;
    return o;
  }
};

}  // namespace

// The limit Tf -> 0 (docs/method.md section 6, "A law with an output lag"): with the lag solved
// over each step in closed form, PIDF at Tf far below the step is the PID at the same step, for
// the derivative on the measurement and on the error (whose reference pulse kd/Tf e^{-t/Tf} tends
// to the PID's impulse). The exact loops differ by O(Tf): the control by kd Tf s^2/(1 + Tf s) y_d,
// at most kd Tf |y''| (|y''| <= |u|/m + k|y|/m <= 5 + 5 here) and, for the error, the pulse's
// first moment kd Tf; through a loop whose output moves at most ~1 per unit input over T = 100 s,
// |dIAE| <= T (kd 10 Tf + kd Tf) ~ 330 Tf; 1e3 Tf asked. Both runs are different sums of the same
// size (T/h = 18000 steps of O(1) terms): 1e-11 relative for their rounding. Earlier versions'
// realisation gave 26.17 at Tf = 1e-11 and "diverged" at 1e-12 (the measurement) and 62.7 at 1e-8
// (the error). A subnormal Tf (no finite 1/Tf) is the PID's law itself.
TEST(Pidf, FilterFarBelowTheStepTendsToThePid) {
  const MassSpring m;
  ASSERT_TRUE(m.plant);
  for (DerivativeOn on : {DerivativeOn::Measurement, DerivativeOn::Error}) {
    SCOPED_TRACE(on == DerivativeOn::Error ? "error" : "measurement");
    Simulator pidf(*m.plant, ctrl("PIDF"), m.p.delay, m.options(on));
    const SimulationResult first = pidf.simulate(vec({0.5, 0.2, 0.3, 1e-9}));
    const int steps = first.steps_per_delay;
    EXPECT_EQ(steps, 18);  // the plant's step refined 16 times (0.2 / sqrt(5): 2 steps per delay), whole steps
    const SimulationResult pid =
        Simulator(*m.plant, ctrl("PID"), m.p.delay, m.options(on, steps)).simulate(vec({0.5, 0.2, 0.3}));
    ASSERT_FALSE(pid.indices.diverged);
    for (double Tf : {1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14, 1e-20, 1e-300, 5e-324}) {
      SCOPED_TRACE(Tf);
      const SimulationResult r = pidf.simulate(vec({0.5, 0.2, 0.3, Tf}));
      EXPECT_EQ(r.steps_per_delay, steps);
      EXPECT_FALSE(r.indices.diverged);
      EXPECT_NEAR(r.indices.iae, pid.indices.iae, 1e3 * Tf + 1e-11 * pid.indices.iae);
      EXPECT_NEAR(r.indices.ise, pid.indices.ise, 1e3 * Tf + 1e-11 * pid.indices.ise);
      EXPECT_NEAR(r.indices.itae, pid.indices.itae, 1e5 * Tf + 1e-11 * pid.indices.itae);  // (t <= T = 100)
      if (on == DerivativeOn::Error && Tf >= std::numeric_limits<double>::min()) {
        // The control's peak is the pulse's start, v(0+) = kp + kd / Tf (r = 1), not an impulse.
        EXPECT_FALSE(r.indices.impulsive_control);
        EXPECT_NEAR(r.indices.peak_control, 0.5 + 0.3 / Tf, 1e-12 * (0.5 + 0.3 / Tf));
      } else {
        EXPECT_NEAR(r.indices.peak_control, pid.indices.peak_control, 1e-9 * pid.indices.peak_control);
      }
    }
  }
}

// Where the step resolves the filter the lagged law is the classic realisation's result: Tf from
// twice the step down to a tenth of it (h = 0.1/18 s), against the classic law at 400 steps per
// delay (h = 2.5e-4 s <= Tf / 4 for Tf >= 1e-3; its own error there is the documented fourth-order
// one, < 1e-10 relative, measured). The lagged law at its default step: below the step its lag is
// solved in closed form, so the derivative on the error (the pulse kd/Tf e^{-t/Tf}) is no longer
// the cubic's boundary layer (earlier: 172.1 instead of 24.35 at Tf = 1e-4); measured <= 5.5e-10
// relative, 1e-8 asked (the documented accuracy of a resolved filter). Tf = 1e-4 against the
// classic law at 4000 steps per delay (h = Tf / 4).
TEST(Pidf, FilterNearTheStepAgreesWithTheClassicRealisation) {
  const MassSpring m;
  ASSERT_TRUE(m.plant);
  for (DerivativeOn on : {DerivativeOn::Measurement, DerivativeOn::Error}) {
    SCOPED_TRACE(on == DerivativeOn::Error ? "error" : "measurement");
    const double c = on == DerivativeOn::Error ? 1.0 : 0.0;
    for (double Tf : {1e-2, 6e-3, 5e-3, 2e-3, 1e-3, 1e-4}) {
      SCOPED_TRACE(Tf);
      const SimulationResult r =
          Simulator(*m.plant, ctrl("PIDF"), m.p.delay, m.options(on)).simulate(vec({0.5, 0.2, 0.3, Tf}));
      Simulator classic(*m.plant, ctrl("PIDF"), m.p.delay, m.options(on, Tf >= 1e-3 ? 400 : 4000));
      const SimulationResult ref = classic.simulate(classic_pidf(*m.plant, 0.5, 0.2, 0.3, Tf, c));
      EXPECT_NEAR(r.indices.iae, ref.indices.iae, 1e-8 * ref.indices.iae);
      EXPECT_NEAR(r.indices.ise, ref.indices.ise, 1e-8 * ref.indices.ise);
    }
  }
}

// The chains above 40 DOFs take the modal path, whose step is the plant's (h = 0.01 s on chain_50):
// a lag below 8 steps is solved over each step in closed form there too (docs/method.md section
// 6). The limit Tf -> 0 is the PID at the same step (tolerance as the test above: the loop's
// output moves ~1 per unit input, T = 100 s, kd = 0.318); near the step it agrees with a run at
// 40 steps per delay (h = 1.25e-3 s, where Tf >= 8 h is its plain form). Measured <= 1.5e-8 with
// the derivative on the error (the layer's part of s left out, O(lag) of its own size) and 6e-12
// on the measurement; 1e-7 asked (the documented step accuracy is 5e-6). Earlier versions gave
// 1662.2 instead of 50.03 at Tf = 1e-4 on the error and "diverged" at 1e-12 on the measurement.
TEST(Pidf, ChainFilterBelowTheStepOnTheModalPath) {
  const Problem p = load_problem("chain_50");
  const auto plant = std::dynamic_pointer_cast<const MatrixPlant>(p.plant);
  ASSERT_TRUE(plant);
  for (DerivativeOn on : {DerivativeOn::Measurement, DerivativeOn::Error}) {
    SCOPED_TRACE(on == DerivativeOn::Error ? "error" : "measurement");
    SimulationOptions o;
    o.horizon = p.tracking_horizon;
    o.setpoint = SetpointWeights::derivative_on(on);
    const SimulationResult pid = Simulator(*plant, ctrl("PID"), p.delay, o).simulate(vec({0.0989, 0.0308, 0.318}));
    Simulator pidf(*plant, ctrl("PIDF"), p.delay, o);
    for (double Tf : {1e-9, 1e-12, 1e-14, 5e-324}) {
      SCOPED_TRACE(Tf);
      const SimulationResult r = pidf.simulate(vec({0.0989, 0.0308, 0.318, Tf}));
      EXPECT_EQ(r.step, pid.step);
      EXPECT_FALSE(r.indices.diverged);
      EXPECT_NEAR(r.indices.iae, pid.indices.iae, 1e3 * Tf + 1e-11 * pid.indices.iae);
      EXPECT_NEAR(r.indices.ise, pid.indices.ise, 1e3 * Tf + 1e-11 * pid.indices.ise);
    }
    SimulationOptions fine = o;
    fine.steps_per_delay = 40;
    for (double Tf : {1e-1, 3e-2, 1e-2, 1e-4}) {
      SCOPED_TRACE(Tf);
      const Eigen::VectorXd theta = vec({0.0989, 0.0308, 0.318, Tf});
      const SimulationResult r = pidf.simulate(theta);
      const SimulationResult ref = Simulator(*plant, ctrl("PIDF"), p.delay, fine).simulate(theta);
      EXPECT_NEAR(r.indices.iae, ref.indices.iae, 1e-7 * ref.indices.iae);
    }
  }
}

// The saturated path integrates the lag's plain form by Runge-Kutta (h <= 0.05 Tf): a lag that
// needs more than its step limit is one clear error naming it, never the "diverged" penalty that
// Tf = 1e-12 gave (an int overflow of the step count); a lag below every normal double is the PID.
TEST(Pidf, SaturatedFastFilterIsAClearError) {
  const MassSpring m;
  ASSERT_TRUE(m.plant);
  SimulationOptions o = m.options(DerivativeOn::Measurement);
  o.saturation.lo = -3.0;
  o.saturation.hi = 3.0;
  for (double Tf : {1e-6, 1e-12}) {
    SCOPED_TRACE(Tf);
    Simulator sim(*m.plant, ctrl("PIDF"), m.p.delay, o);
    try {
      sim.simulate(vec({0.5, 0.2, 0.3, Tf}));
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("output lag"), std::string::npos) << e.what();
    }
  }
  const SimulationResult pid = Simulator(*m.plant, ctrl("PID"), m.p.delay, o).simulate(vec({0.5, 0.2, 0.3}));
  const SimulationResult sub = Simulator(*m.plant, ctrl("PIDF"), m.p.delay, o).simulate(vec({0.5, 0.2, 0.3, 5e-324}));
  EXPECT_NEAR(sub.indices.iae, pid.indices.iae, 1e-12 * pid.indices.iae);
}

// A subnormal Tf inside the box [0, 1/w_ref] is a valid start: the design runs and is verified
// (earlier: exit 2, "controller time law has non-finite entries").
TEST(Pidf, SubnormalFilterIsAValidStart) {
  const std::string dir = ::testing::TempDir() + "/receptune_pidf_subnormal";
  const testing_support::CliRun r =
      run("design mass_spring_1dof --controller PIDF --optimizer de --initial 0.3,0.05,0.5,5e-324 --budget 60 "
          "--seed 1 --no-plots --out " + dir);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("RESULT: verified design"), std::string::npos) << r.out;
}

// The roots take the lag as one more state (lag_as_state: p~' = (s - p~)/Tf): at Tf = 1e-14 and
// 1e-20 the dominant root is the PID's (-0.0365513 on mass_spring_1dof), as it must be to O(Tf)
// (the far root -1/Tf leaves the others unchanged to first order). The earlier two-state law lost
// that root at 1e-14 (spectral abscissa -77.7) and called the loop unstable at 1e-20 (15.97).
TEST(Pidf, RootsAtAVanishingFilterAreThePids) {
  const Problem p = load_problem("mass_spring_1dof");
  const Loop pid(p.plant, ctrl("PID"), p.delay), pidf(p.plant, ctrl("PIDF"), p.delay);
  const RootReport ref = closed_loop_roots(pid, vec({0.5, 0.2, 0.3}));
  ASSERT_TRUE(ref.stable);
  for (double Tf : {1e-9, 1e-14, 1e-20, 5e-324}) {
    SCOPED_TRACE(Tf);
    const RootReport r = closed_loop_roots(pidf, vec({0.5, 0.2, 0.3, Tf}));
    EXPECT_TRUE(r.stable);
    // 1 + L moves by kd Tf s^2 |l H b| ~ 0.3 Tf 1.3e-3 / 5 ~ 1e-4 Tf at s = -0.0366 (|H(s)| ~ 1/k),
    // the root by that over |dL/ds| = O(1): < 1e-13 for Tf <= 1e-9. 1e-9 relative asked (the root
    // finder's own accuracy).
    EXPECT_NEAR(r.spectral_abscissa, ref.spectral_abscissa, 1e-9 * std::abs(ref.spectral_abscissa));
  }
}

// A lag below the smallest normal double (2^-1022 s) is the lag-free law everywhere (docs/method.md
// section 6): in the simulators and in lag_as_state(), so in the roots. Between 2^-1024 and
// 2^-1022 s the pole 1/lag is still a finite double (about 2^1023), and the plain form's state
// carried entries of that size: no root finder could take it. From 2^-1022 s on the lag is a lag
// (one more state). The roots at the edge are the PID's to the root finder's accuracy (1e-9
// relative, as RootsAtAVanishingFilterAreThePids).
TEST(Pidf, LagBelowTheSmallestNormalIsTheLimitEverywhere) {
  const Problem p = load_problem("mass_spring_1dof");
  const Loop pid(p.plant, ctrl("PID"), p.delay), pidf(p.plant, ctrl("PIDF"), p.delay);
  const RootReport ref = closed_loop_roots(pid, vec({0.5, 0.2, 0.3}));
  ASSERT_TRUE(ref.stable);
  constexpr double kMin = std::numeric_limits<double>::min();
  auto law = [&](double Tf) { return pidf.controller().time_law(*p.plant, vec({0.5, 0.2, 0.3, Tf}), SetpointWeights{}); };
  for (double Tf : {0x1p-1023, std::nextafter(kMin, 0.0), std::nextafter(0x1p-1024, 1.0)}) {
    SCOPED_TRACE(Tf);
    const ControllerStateSpace lagged = law(Tf);
    ASSERT_GT(lagged.lag, 0.0);
    ASSERT_TRUE(std::isfinite(1.0 / lagged.lag));  // (the pole a double still holds)
    const ControllerStateSpace plain = lag_as_state(lagged);
    EXPECT_EQ(plain.lag, 0.0);
    EXPECT_EQ(plain.A.rows(), lagged.A.rows());  // the limit: no state of size 1/lag
    const RootReport r = closed_loop_roots(pidf, vec({0.5, 0.2, 0.3, Tf}));
    EXPECT_TRUE(r.stable);
    EXPECT_NEAR(r.spectral_abscissa, ref.spectral_abscissa, 1e-9 * std::abs(ref.spectral_abscissa));
  }
  const ControllerStateSpace normal = law(kMin);
  EXPECT_EQ(lag_as_state(normal).A.rows(), normal.A.rows() + 1);  // a lag: one more state
}

// The discretisation cache is keyed on the law's own lag: a law whose lag no double holds is
// simulated as its lag-free limit at the lag's (refined) step; a lag-free law with the same A, Bz, Br
// simulated next by the same simulator runs at its own step, as from a fresh simulator.
TEST(Pidf, LimitThenLagFreeLawAtItsOwnStep) {
  const MassSpring m;
  ASSERT_TRUE(m.plant);
  const Eigen::VectorXd lag_free = vec({0.5, 0.2, 0.3, 0.0});
  const SimulationResult fresh =
      Simulator(*m.plant, ctrl("PIDF"), m.p.delay, m.options(DerivativeOn::Measurement)).simulate(lag_free);
  Simulator sim(*m.plant, ctrl("PIDF"), m.p.delay, m.options(DerivativeOn::Measurement));
  const SimulationResult limit = sim.simulate(vec({0.5, 0.2, 0.3, 5e-324}));
  EXPECT_GT(limit.steps_per_delay, fresh.steps_per_delay);  // (the limit at the lag's step)
  const SimulationResult after = sim.simulate(lag_free);
  EXPECT_EQ(after.steps_per_delay, fresh.steps_per_delay);
  EXPECT_EQ(after.indices.iae, fresh.indices.iae);  // the same run: the same bits
  EXPECT_EQ(after.indices.ise, fresh.indices.ise);
}
