// The time-domain index kernel's optional cut-off (simulation.hpp, IndexCutoff): a run that
// completes is bit-identical to one without it, a run cut off has provably exceeded the bound.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <receptune/error.hpp>
#include <receptune/problem.hpp>
#include <receptune/saturation.hpp>
#include <receptune/simulation.hpp>

#include "index_kernel.hpp"  // framework/src: the kernel itself
#include "test_support.hpp"

using namespace receptune;
using testing_support::ctrl;

namespace {

Eigen::VectorXd published(const Problem& p, const std::string& controller) {
  for (const auto& d : p.published)
    if (d.controller == controller)
      return Eigen::Map<const Eigen::VectorXd>(d.gains.data(), static_cast<Eigen::Index>(d.gains.size()));
  return {};
}

}  // namespace

TEST(SimulationKernel, CutOffNeverChangesACompletedRunAndStopsAProvablyWorseOne) {
  using Index = IndexCutoff::Index;
  for (const char* name : {"two_dof_colocated_tau5", "unstable_two_dof_tau05", "mass_spring_1dof"}) {
    const Problem problem = load_problem(name);
    const std::string c = std::string(name) == "mass_spring_1dof" ? "RD" : "PID";
    Loop loop(problem.plant, ctrl(c), problem.delay);
    Simulator sim(loop, simulation_options_for(problem, default_scenario(loop.controller())));
    const Eigen::VectorXd g = published(problem, c);
    ASSERT_GT(g.size(), 0) << name;
    const SimulationResult full = sim.simulate(g);
    ASSERT_FALSE(full.indices.diverged) << name;
    for (Index index : {Index::IAE, Index::ISE, Index::ITAE, Index::ITSE}) {
      const auto value = [&](const TimeIndices& t) {
        return index == Index::IAE ? t.iae : index == Index::ISE ? t.ise : index == Index::ITAE ? t.itae : t.itse;
      };
      const double J = value(full.indices);
      ASSERT_GT(J, 0.0);
      // Above the final value: the run completes, every reported figure bit for bit the same.
      const SimulationResult kept = sim.simulate(g, IndexCutoff{index, 1.01 * J});
      EXPECT_FALSE(kept.cut_off);
      EXPECT_EQ(kept.steps, full.steps);
      EXPECT_EQ(kept.indices.iae, full.indices.iae);
      EXPECT_EQ(kept.indices.ise, full.indices.ise);
      EXPECT_EQ(kept.indices.itae, full.indices.itae);
      EXPECT_EQ(kept.indices.itse, full.indices.itse);
      EXPECT_EQ(kept.indices.overshoot, full.indices.overshoot);
      EXPECT_EQ(kept.indices.settling_time, full.indices.settling_time);
      EXPECT_EQ(kept.indices.peak_control, full.indices.peak_control);
      // Below it: stopped early, with a partial value that exceeds the bound and cannot exceed
      // the full run's (the index never decreases).
      const SimulationResult cut = sim.simulate(g, IndexCutoff{index, 0.5 * J});
      EXPECT_TRUE(cut.cut_off) << name;
      EXPECT_LT(cut.steps, full.steps);
      EXPECT_GT(value(cut.indices), 0.5 * J);
      EXPECT_LE(value(cut.indices), J * (1 + 1e-12));
      EXPECT_LT(cut.indices.stop_time, sim.options().horizon);
    }
    // A bound at the divergence penalty proves nothing (a diverging run reports the penalty).
    EXPECT_FALSE(sim.simulate(g, IndexCutoff{Index::IAE, sim.options().divergence_penalty}).cut_off);
    EXPECT_THROW(sim.simulate(g, IndexCutoff{Index::IAE, std::nan("")}), Error);
  }
}

// The index kernel (index_kernel.cpp) against an independent oracle, on Hermite data built to hit
// every kind of step: regular (monotone, one sign), sign changes, interior extrema, a jump between
// steps, and a partial last step. The oracle splits each step of the cubic at the sign changes of
// e found by dense sampling and bisection, and integrates each piece with 4-point Gauss-Legendre
// (exact for polynomials up to degree 7: s e^2 is degree 7), so it shares no formula with the
// kernel. Tolerance 1e-12 relative to the sum of the magnitudes of the steps' contributions: both
// sides are exact up to rounding (a few ulps per step over 130 steps; roots by bisection to 1e-15).
namespace {

/// Hermite data of e and v for `count` steps of length h (kernel tests): a lightly damped
/// oscillation (mostly regular steps) with random kicks and a jump at k = 40.
void kernel_test_data(int count, double h, std::vector<double>& e, std::vector<double>& v) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  e.assign(4 * count, 0.0);
  v.assign(4 * count, 0.0);
  double ek = 0.8, dk = -2.0;
  for (int k = 0; k < count; ++k) {
    const double t1 = (k + 1) * h;
    const double e1 = std::exp(-0.05 * t1) * std::cos(2.3 * t1) + 0.05 * uni(rng);
    const double d1 = -2.3 * std::exp(-0.05 * t1) * std::sin(2.3 * t1) + 0.5 * uni(rng);
    if (k == 40) ek += 0.3;
    e[4 * k] = ek;
    e[4 * k + 1] = dk;
    e[4 * k + 2] = e1;
    e[4 * k + 3] = d1;
    for (int i = 0; i < 4; ++i) v[4 * k + i] = 3.0 * uni(rng);
    ek = e1;
    dk = d1;
  }
}

/// The kernel over the data in chunks, accumulating `figures` (SimulationFigures bits).
detail::Accumulator accumulate(const std::vector<double>& e, const std::vector<double>& v, double h, double se_last,
                               unsigned figures) {
  using detail::Accumulator;
  Accumulator acc;
  acc.figures = figures;
  const int count = static_cast<int>(e.size() / 4);
  for (int k0 = 0; k0 < count; k0 += Accumulator::kMaxSteps) {
    const int n = std::min(Accumulator::kMaxSteps, count - k0);
    acc.add_steps(e.data() + 4 * k0, v.data() + 4 * k0, k0, n, h, k0 + n == count ? se_last : 1.0);
  }
  return acc;
}

}  // namespace

TEST(SimulationKernel, IndexKernelMatchesAnIndependentQuadrature) {
  using detail::Cubic;
  using detail::hermite;
  const double h = 0.07, se_last = 0.37;
  const int count = 130;
  std::vector<double> e, v;
  kernel_test_data(count, h, e, v);
  const detail::Accumulator acc = accumulate(e, v, h, se_last, SimulationFigures::All);
  // Oracle.
  const double gx[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563, 0.8611363115940526};
  const double gw[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461, 0.3478548451374538};
  double iae = 0, ise = 0, itae = 0, itse = 0, scale = 0, emax = -1e300, emin = 1e300, vmax = 0;
  for (int k = 0; k < count; ++k) {
    const Cubic p = hermite(e[4 * k], e[4 * k + 1], e[4 * k + 2], e[4 * k + 3], h);
    const Cubic c = hermite(v[4 * k], v[4 * k + 1], v[4 * k + 2], v[4 * k + 3], h);
    const double se = k + 1 == count ? se_last : 1.0, t0 = k * h;
    std::vector<double> cuts{0.0};
    constexpr int kSamples = 2000;
    for (int i = 0; i < kSamples; ++i) {
      double lo = se * i / kSamples, hi = se * (i + 1) / kSamples;
      emax = std::max(emax, p(hi));
      emin = std::min(emin, p(hi));
      vmax = std::max(vmax, std::abs(c(hi)));
      if ((p(lo) < 0) == (p(hi) < 0)) continue;
      for (int it = 0; it < 200 && hi - lo > 1e-16; ++it) {
        const double mid = 0.5 * (lo + hi);
        ((p(mid) < 0) == (p(lo) < 0) ? lo : hi) = mid;
      }
      cuts.push_back(0.5 * (lo + hi));
    }
    emax = std::max(emax, p(0.0));
    emin = std::min(emin, p(0.0));
    vmax = std::max(vmax, std::abs(c(0.0)));
    cuts.push_back(se);
    for (std::size_t i = 0; i + 1 < cuts.size(); ++i) {
      const double a = cuts[i], b = cuts[i + 1];
      for (int g = 0; g < 4; ++g) {
        const double s = 0.5 * (a + b) + 0.5 * (b - a) * gx[g], w = 0.5 * (b - a) * gw[g] * h;
        const double t = t0 + h * s, pv = p(s);
        iae += w * std::abs(pv);
        itae += w * t * std::abs(pv);
        ise += w * pv * pv;
        itse += w * t * pv * pv;
        scale += w * (1.0 + t) * (std::abs(pv) + pv * pv);
      }
    }
  }
  EXPECT_NEAR(acc.iae, iae, 1e-12 * scale);
  EXPECT_NEAR(acc.itae, itae, 1e-12 * scale);
  EXPECT_NEAR(acc.ise, ise, 1e-12 * scale);
  EXPECT_NEAR(acc.itse, itse, 1e-12 * scale);
  // Extremes: the kernel's are exact (end values and interior critical points), the oracle's are
  // samples 1/2000 of a step apart, so at most (1/2000)^2 |p''| / 8 below them.
  EXPECT_GE(acc.emax, emax - 1e-15);
  EXPECT_LE(acc.emax, emax + 1e-5);
  EXPECT_LE(acc.emin, emin + 1e-15);
  EXPECT_GE(acc.emin, emin - 1e-5);
  EXPECT_GE(acc.vmax, vmax - 1e-15);
  EXPECT_LE(acc.vmax, vmax + 1e-4);
}

// A request (SimulationFigures) computes the figures it asks for bit for bit as a full run, in
// the kernel (every variant of Accumulator::add_steps against the full one) and in both
// simulators (dense: the 2-DOF PID, regulation with RD; modal: chain_50), and leaves the others
// NaN. Exact equality: the variants perform the same operations on each requested value.
TEST(SimulationKernel, RequestComputesItsFiguresBitForBitAndNothingElse) {
  using Q = SimulationFigures;
  std::vector<double> e, v;
  kernel_test_data(130, 0.07, e, v);
  const detail::Accumulator full = accumulate(e, v, 0.07, 0.37, Q::All);
  for (unsigned f : std::vector<unsigned>{Q::IAE, Q::ISE, Q::ITAE, Q::ITSE, Q::IAE | Q::ControlPeak,
                                          Q::ITSE | Q::ControlPeak, Q::Extremes, Q::IAE | Q::ISE}) {
    const detail::Accumulator a = accumulate(e, v, 0.07, 0.37, f);
    if (f & Q::IAE) EXPECT_EQ(a.iae, full.iae) << f;
    if (f & Q::ISE) EXPECT_EQ(a.ise, full.ise) << f;
    if (f & Q::ITAE) EXPECT_EQ(a.itae, full.itae) << f;
    if (f & Q::ITSE) EXPECT_EQ(a.itse, full.itse) << f;
    if (f & Q::ControlPeak) EXPECT_EQ(a.vmax, full.vmax) << f;
    if (f & Q::Extremes) EXPECT_EQ(a.emax, full.emax) << f;
    if (f & Q::Extremes) EXPECT_EQ(a.emin, full.emin) << f;
  }
  struct Case {
    const char* problem;
    const char* controller;
    std::vector<double> gains;  // empty: the published design
    double horizon;             // 0: the problem's
  };
  const Case cases[] = {{"two_dof_colocated_tau5", "PID", {}, 0.0},
                        {"unstable_two_dof_tau05", "PID", {}, 0.0},
                        {"mass_spring_1dof", "RD", {}, 0.0},
                        {"chain_50", "PID", {5.0, 1.0, 2.0}, 20.0}};
  for (const Case& c : cases) {
    const Problem problem = load_problem(c.problem);
    Loop loop(problem.plant, ctrl(c.controller), problem.delay);
    SimulationOptions o = simulation_options_for(problem, default_scenario(loop.controller()));
    if (c.horizon > 0) o.horizon = c.horizon;
    Simulator sim(loop, o);
    const Eigen::VectorXd g = c.gains.empty() ? published(problem, c.controller)
                                              : Eigen::Map<const Eigen::VectorXd>(c.gains.data(), 3);
    ASSERT_GT(g.size(), 0) << c.problem;
    const SimulationResult all = sim.simulate(g);
    ASSERT_FALSE(all.indices.diverged) << c.problem;
    for (unsigned f : std::vector<unsigned>{Q::IAE, Q::ISE, Q::ITAE, Q::ITSE, Q::IAE | Q::ControlPeak, Q::Settling,
                                            Q::Extremes}) {
      Q request;
      request.figures = f;
      const SimulationResult r = sim.simulate(g, request);
      const TimeIndices &a = all.indices, &b = r.indices;
      auto same_or_nan = [&](unsigned figure, double x, double y, const char* what) {
        if (f & figure) EXPECT_EQ(y, x) << c.problem << " " << what << " request " << f;
        else EXPECT_TRUE(std::isnan(y)) << c.problem << " " << what << " request " << f;
      };
      same_or_nan(Q::IAE, a.iae, b.iae, "iae");
      same_or_nan(Q::ISE, a.ise, b.ise, "ise");
      same_or_nan(Q::ITAE, a.itae, b.itae, "itae");
      same_or_nan(Q::ITSE, a.itse, b.itse, "itse");
      same_or_nan(Q::Extremes, a.overshoot, b.overshoot, "overshoot");
      same_or_nan(Q::Extremes, a.peak_output, b.peak_output, "peak_output");
      same_or_nan(Q::Extremes, a.peak_y, b.peak_y, "peak_y");
      same_or_nan(Q::ControlPeak, a.peak_control, b.peak_control, "peak_control");
      same_or_nan(Q::Settling, a.settling_time, b.settling_time, "settling_time");
      if (f & Q::Settling) EXPECT_EQ(b.settled, a.settled) << c.problem;
      EXPECT_EQ(b.final_value, a.final_value) << c.problem;
      EXPECT_EQ(b.steady_state_error, a.steady_state_error) << c.problem;
      EXPECT_EQ(b.stop_time, a.stop_time) << c.problem;
      EXPECT_EQ(r.steps, all.steps) << c.problem;
    }
  }
}

// SimulationOptions::retarded_step_accuracy (docs/method.md section 6): on the modal path a law
// without acceleration feedback and without a mode of its own faster than the coarse step takes
// the coarser step; every other law, every dense plant and an explicit steps_per_delay keep the
// documented step, bit for bit.
TEST(SimulationKernel, RetardedLawsTakeTheCoarserStepOnTheModalPathOnly) {
  const Problem chain = load_problem("chain_50");  // modes up to 19.9 rad/s, tau = 0.05 s
  const SimulationOptions base = simulation_options_for(chain, Scenario::Tracking);
  SimulationOptions coarse_o = base, one_o = base;
  coarse_o.retarded_step_accuracy = 1.0;
  one_o.steps_per_delay = 1;
  auto run = [](const Problem& p, const char* controller, const SimulationOptions& o, const Eigen::VectorXd& g) {
    Loop loop(p.plant, ctrl(controller), p.delay);
    return Simulator(loop, o).simulate(g);
  };
  const Eigen::Vector3d pid(5.0, 0.05, 2.0);
  const SimulationResult fine = run(chain, "PID", base, pid), coarse = run(chain, "PID", coarse_o, pid),
                         one = run(chain, "PID", one_o, pid);
  ASSERT_FALSE(fine.indices.diverged);
  EXPECT_EQ(fine.steps_per_delay, 5);    // h w_max <= 0.2
  EXPECT_EQ(coarse.steps_per_delay, 1);  // h w_max = 0.9995 <= 1
  EXPECT_EQ(coarse.steps, 2000);
  // The coarse run is the run with one step per delay (the same discretisation).
  EXPECT_EQ(coarse.indices.iae, one.indices.iae);
  EXPECT_EQ(coarse.indices.itae, one.indices.itae);
  EXPECT_EQ(coarse.indices.peak_control, one.indices.peak_control);
  // Its error: O(h^4) of the cubic input; docs/method.md measured at most 8.8e-6 relative on the
  // chains' PID (random stable gains over the box, against 20 steps per delay).
  EXPECT_LT(std::abs(coarse.indices.iae - fine.indices.iae), 1e-5 * fine.indices.iae);
  EXPECT_NE(coarse.indices.iae, fine.indices.iae);
  // Acceleration feedback (PIDA, ka != 0: a neutral loop, w echoes its own jumps): the documented step.
  const Eigen::Vector4d pida(5.0, 0.05, 2.0, 0.3);
  const SimulationResult a_fine = run(chain, "PIDA", base, pida), a_coarse = run(chain, "PIDA", coarse_o, pida);
  EXPECT_EQ(a_coarse.steps_per_delay, 5);
  EXPECT_EQ(a_coarse.indices.iae, a_fine.indices.iae);
  // PIDF: a filter faster than the coarse step resolves (|A|_inf h = h / Tf > 1) keeps the
  // documented step; a slow one takes the coarse step.
  const Eigen::Vector4d fast(5.0, 0.05, 2.0, 0.01), slow(5.0, 0.05, 2.0, 0.5);
  EXPECT_EQ(run(chain, "PIDF", coarse_o, fast).indices.iae, run(chain, "PIDF", base, fast).indices.iae);
  EXPECT_EQ(run(chain, "PIDF", coarse_o, fast).steps_per_delay, 5);
  EXPECT_EQ(run(chain, "PIDF", coarse_o, slow).steps_per_delay, 1);
  // An explicit steps_per_delay wins.
  SimulationOptions three = coarse_o;
  three.steps_per_delay = 3;
  EXPECT_EQ(run(chain, "PID", three, pid).steps_per_delay, 3);
  // The dense path (up to 40 DOFs) ignores it.
  const Problem two = load_problem("two_dof_colocated_tau5");
  SimulationOptions two_o = simulation_options_for(two, Scenario::Tracking), two_c = two_o;
  two_c.retarded_step_accuracy = 1.0;
  const Eigen::VectorXd g2 = published(two, "PID");
  ASSERT_EQ(g2.size(), 3);
  const SimulationResult d_fine = run(two, "PID", two_o, g2), d_coarse = run(two, "PID", two_c, g2);
  EXPECT_EQ(d_coarse.steps_per_delay, d_fine.steps_per_delay);
  EXPECT_EQ(d_coarse.indices.iae, d_fine.indices.iae);
  // Bad values: one clear error.
  for (double bad : {-1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    SimulationOptions o = base;
    o.retarded_step_accuracy = bad;
    Loop loop(chain.plant, ctrl("PID"), chain.delay);
    EXPECT_THROW(Simulator(loop, o), Error) << bad;
  }
}

// SimulationOptions::record_states = false (the response pictures): x and xdot stay empty, every
// other series, the impulses and the indices are those of a run that records the states, bit for
// bit, on the modal, the dense and the saturated paths.
TEST(SimulationKernel, RecordWithoutStatesKeepsEveryOtherSeries) {
  struct Case {
    const char* problem;
    std::vector<double> gains;
    bool saturated;
    bool derivative_on_error;
  };
  const Case cases[] = {{"chain_50", {5.0, 0.05, 2.0}, false, false},
                        {"chain_50", {5.0, 0.05, 2.0}, false, true},
                        {"two_dof_colocated_tau5", {}, false, true},
                        {"two_dof_colocated_tau5", {}, true, false}};
  for (const Case& c : cases) {
    const Problem problem = load_problem(c.problem);
    Loop loop(problem.plant, ctrl("PID"), problem.delay);
    SimulationOptions with = simulation_options_for(problem, Scenario::Tracking);
    with.record = true;
    with.record_every = 3;
    if (c.saturated) with.saturation = saturation_from_text(std::string("0.5"), std::nullopt);
    if (c.derivative_on_error) with.setpoint.c = 1.0;
    SimulationOptions without = with;
    without.record_states = false;
    const Eigen::VectorXd g = c.gains.empty() ? published(problem, "PID")
                                              : Eigen::Map<const Eigen::VectorXd>(c.gains.data(), 3);
    ASSERT_EQ(g.size(), 3) << c.problem;
    const SimulationResult a = Simulator(loop, with).simulate(g), b = Simulator(loop, without).simulate(g);
    ASSERT_TRUE(a.series && b.series) << c.problem;
    const TimeSeries &sa = *a.series, &sb = *b.series;
    EXPECT_EQ(sa.x.size(), sa.t.size()) << c.problem;
    EXPECT_EQ(sa.xdot.size(), sa.t.size()) << c.problem;
    EXPECT_TRUE(sb.x.empty() && sb.xdot.empty()) << c.problem;
    EXPECT_GT(sb.t.size(), 100u) << c.problem;
    EXPECT_EQ(sb.t, sa.t) << c.problem;
    EXPECT_EQ(sb.r, sa.r) << c.problem;
    EXPECT_EQ(sb.y, sa.y) << c.problem;
    EXPECT_EQ(sb.e, sa.e) << c.problem;
    EXPECT_EQ(sb.u, sa.u) << c.problem;
    EXPECT_EQ(sb.w, sa.w) << c.problem;
    ASSERT_EQ(sb.impulses.size(), sa.impulses.size()) << c.problem;
    for (size_t i = 0; i < sa.impulses.size(); ++i) {
      EXPECT_EQ(sb.impulses[i].t, sa.impulses[i].t) << c.problem;
      EXPECT_EQ(sb.impulses[i].delta, sa.impulses[i].delta) << c.problem;
      EXPECT_EQ(sb.impulses[i].delta_prime, sa.impulses[i].delta_prime) << c.problem;
    }
    EXPECT_EQ(b.indices.iae, a.indices.iae) << c.problem;
    EXPECT_EQ(b.indices.settling_time, a.indices.settling_time) << c.problem;
    EXPECT_EQ(b.indices.peak_control, a.indices.peak_control) << c.problem;
    if (c.derivative_on_error && !c.saturated) EXPECT_FALSE(sa.impulses.empty()) << c.problem;
  }
}
