// Practical design criteria: the load scenario, Mt, the noise gain, the closed-loop
// damping floor and the effort bound, each checked against an independent computation or an
// analytic fact, and each shown both inactive (a loose bound leaves the design alone) and active
// (a tight bound changes it and the verified design meets it).
//
// The test plant is a single lightly damped mode, m = 1, c = 0.01, k = 5 (zeta = 0.00224 at
// 2.236 rad/s, as mass_spring_1dof) with a delay of 1 s, and a PID with the derivative on the
// error. Then the setpoint response is y/r = T = L/(1+L), and the setpoint-IAE optimum is the
// textbook pole-zero cancellation: the PID zeros kd s^2 + kp s + ki sit on the plant poles
// (kp/kd = c/m = 0.01, ki/kd = k/m = 5), L becomes kd e^{-s} / s, and the mode stays in the closed
// loop untouched (damping 0.00224) - invisible from r, ringing for minutes after a load step.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>
#include <receptune/closed_loop_gains.hpp>
#include <receptune/design.hpp>
#include <receptune/registry.hpp>
#include <receptune/roots.hpp>

#include "test_support.hpp"

using namespace receptune;

namespace {

const char* kModeProblem = R"toml(
description = "one lightly damped mode with a 1 s delay (test plant)"
delay = 1.0
ms = 1.66
tracking_horizon = 60.0
[plant]
type = "matrices"
M = [[1.0]]
C = [[0.01]]
K = [[5.0]]
b = [1.0]
l = [1.0]
[bounds.PID]
lower = [-3.0, 0.0, 0.0]
upper = [5.0, 5.0, 5.0]
)toml";

struct Rig {
  Problem problem;
  std::shared_ptr<Loop> loop;
};

Rig make(const Problem& p, const std::string& controller) {
  Rig s;
  s.problem = p;
  s.loop = std::make_shared<Loop>(p.plant, std::shared_ptr<const Controller>(controller_registry().create(controller)),
                                  p.delay);
  return s;
}

Rig mode_plant() { return make(parse_problem(kModeProblem, "mode-plant"), "PID"); }

DesignSpec setpoint_spec(const Rig& s, DerivativeOn d, long budget = 3000) {
  DesignSpec spec;
  spec.optimizer = "de";
  spec.formulation.kind = FormulationKind::F5;
  spec.formulation.objective = PerformanceIndex::IAE;
  spec.formulation.ms = s.problem.ms;
  spec.formulation.simulation = simulation_options_for(s.problem, Scenario::Tracking);
  spec.formulation.simulation.setpoint = SetpointWeights::derivative_on(d);
  spec.run.budget = budget;
  spec.run.seed = 1;
  return spec;
}

double rel(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

// ---- brute force, independent of closed_loop_gains.cpp: a dense log grid, then a dense uniform
// sweep around the best sample.
template <class G>
double brute_sup(G&& g, double w_lo, double w_hi, long n, double* arg = nullptr) {
  double best = -1.0, wb = w_lo;
  const double r = std::log(w_hi / w_lo) / static_cast<double>(n - 1);
  for (long i = 0; i < n; ++i) {
    const double w = w_lo * std::exp(r * static_cast<double>(i));
    const double v = g(w);
    if (v > best) {
      best = v;
      wb = w;
    }
  }
  const double a = wb * std::exp(-2 * r), b = wb * std::exp(2 * r);
  for (int i = 0; i <= 20000; ++i) {
    const double w = a + (b - a) * i / 20000.0;
    const double v = g(w);
    if (v > best) {
      best = v;
      wb = w;
    }
  }
  if (arg) *arg = wb;
  return best;
}

// Highest w with |L(jw)| = 1, by a log scan from the top and bisection.
double brute_crossover(const Loop& loop, const Eigen::VectorXd& th, double w_lo, double w_hi) {
  auto m = [&](double w) { return std::abs(loop.L(cplx(0.0, w), th)) - 1.0; };
  const int n = 200000;
  const double r = std::log(w_hi / w_lo) / (n - 1);
  for (int i = n - 2; i >= 0; --i) {
    double a = w_lo * std::exp(r * i), b = w_lo * std::exp(r * (i + 1));
    if ((m(a) >= 0) != (m(b) >= 0)) {
      for (int k = 0; k < 200; ++k) {
        const double c = 0.5 * (a + b);
        ((m(c) >= 0) == (m(a) >= 0) ? a : b) = c;
      }
      return 0.5 * (a + b);
    }
  }
  return NAN;
}

}  // namespace

// The load scenario against an analytic fact: with integral action and r = 0, a unit load step at
// the plant input ends with y = 0 and the integral state at -1/ki, so int_0^inf y dt = 1/ki
// (the integrated error IE of Astrom-Hagglund). Also: the verification reports its indices.
TEST(PracticalCriteria, LoadScenarioIntegratedErrorIsOneOverKi) {
  Rig s = make(load_problem("two_dof_tau05"), "PID");
  const Eigen::Vector3d th(1.7283, 1.0606, 1.9955);  // the thesis' design 2
  SimulationOptions so = simulation_options_for(s.problem, Scenario::Load);
  so.record = true;
  so.horizon = 200.0;
  Simulator sim(*s.loop, so);
  const SimulationResult r = sim.simulate(th);
  ASSERT_TRUE(r.series.has_value());
  const TimeSeries& ts = *r.series;
  double ie = 0.0;
  for (size_t i = 0; i + 1 < ts.t.size(); ++i) ie += 0.5 * (ts.y[i] + ts.y[i + 1]) * (ts.t[i + 1] - ts.t[i]);
  // Trapezoid with h = tau/m: O(h^2) ~ 1e-5; the tail beyond 200 s is far below that.
  EXPECT_NEAR(ie, 1.0 / th[1], 1e-4);
  EXPECT_NEAR(ts.y.back(), 0.0, 1e-6);
  // Same numbers through verify(): the load keys of analyze --json.
  const Verification v = verify(s.problem, *s.loop, th, {});
  ASSERT_TRUE(v.load.has_value());
  VerificationOptions vo;
  vo.horizon = 200.0;
  vo.scenario = "load";
  const Verification v2 = verify(s.problem, *s.loop, th, vo);
  EXPECT_NEAR(v2.load->iae, v2.indices->iae, 1e-12);
  EXPECT_GE(v2.load->iae, ie - 1e-9);  // IAE >= |IE|
  EXPECT_NEAR(v2.load->peak, r.indices.peak_output, 1e-12);
}

// Mt and the noise gain of the exact verification against a brute-force dense grid, on the
// reference problem two_dof_tau05 (PID, thesis design 2) and the test plant; and the search-grid
// figures of the formulation against the same numbers.
TEST(PracticalCriteria, MtAndNoiseGainMatchABruteForceGrid) {
  struct Case {
    Rig s;
    Eigen::VectorXd th;
  };
  std::vector<Case> cases;
  cases.push_back({make(load_problem("two_dof_tau05"), "PID"), Eigen::Vector3d(1.7283, 1.0606, 1.9955)});
  cases.push_back({mode_plant(), Eigen::Vector3d(-0.334, 1.856, 0.125)});
  for (auto& c : cases) {
    const Loop& loop = *c.s.loop;
    const Eigen::VectorXd& th = c.th;
    const Verification v = verify(c.s.problem, loop, th, {});
    ASSERT_TRUE(v.nyquist.stable);
    auto T = [&](double w) {
      const cplx L = loop.L(cplx(0.0, w), th);
      return std::abs(L / (1.0 + L));
    };
    double w_mt;
    const double mt = brute_sup(T, 1e-3, 1e3, 1000000, &w_mt);
    EXPECT_LT(rel(v.closed_loop.mt, mt), 1e-7) << c.s.problem.name << " Mt " << v.closed_loop.mt << " vs " << mt;
    EXPECT_LT(rel(v.closed_loop.w_mt, w_mt), 1e-3);
    // Noise gain with the documented filter: kd s / (1 + s Tf), Tf = 1 / (10 wc).
    const double wc = brute_crossover(loop, th, 1e-3, 1e3);
    EXPECT_LT(rel(v.closed_loop.crossover, wc), 1e-9);
    const double tf = 1.0 / (10.0 * wc);
    auto KS = [&](double w) {
      const cplx s(0.0, w);
      const cplx q = th[0] + th[1] / s + th[2] * s / (1.0 + s * tf);
      return std::abs(q / (1.0 + loop.L(s, th)));
    };
    const double ng = brute_sup(KS, 1e-3, 1e7, 1000000);
    EXPECT_LT(rel(v.closed_loop.noise_gain, ng), 1e-6) << c.s.problem.name << " noise " << v.closed_loop.noise_gain
                                                        << " vs " << ng;
    // The filtered PID's high-frequency gain bounds it from below: |kp + kd / Tf|.
    EXPECT_GE(v.closed_loop.noise_gain, std::abs(th[0] + th[2] / tf) * (1 - 1e-9));

    // Search grid (cubic refinement on the LoopGrid samples): within 1e-3 of the exact values.
    FormulationOptions fo;
    fo.ms = 2.0;  // keep the Ms constraint out of the way: the figures are computed for stable points
    fo.kind = FormulationKind::F5;
    fo.objective = PerformanceIndex::Tangency;
    fo.mt = 10.0;
    fo.noise_gain = 1e6;
    Eigen::VectorXd lo, hi;
    search_box(c.s.problem, loop, DesignSpec{}, lo, hi);
    DesignObjective obj(c.s.loop, fo, lo, hi);
    const DesignEvaluation e = obj.evaluate(th);
    ASSERT_TRUE(e.stable);
    ASSERT_TRUE(obj.last_figures().mt && obj.last_figures().noise_gain);
    EXPECT_LT(rel(*obj.last_figures().mt, mt), 1e-3) << c.s.problem.name;
    EXPECT_LT(rel(*obj.last_figures().noise_gain, ng), 5e-3) << c.s.problem.name;
    // ... and on the safe side (the search bounds what it cannot resolve).
    EXPECT_GE(*obj.last_figures().noise_gain, ng * (1 - 1e-3)) << c.s.problem.name;
    std::printf("%s: search-grid Mt %.6g noise %.6g; exact Mt %.6g noise %.6g\n", c.s.problem.name.c_str(),
                *obj.last_figures().mt, *obj.last_figures().noise_gain, mt, ng);
  }
}

// State feedback reads x and x' directly (sensors): K is the constant gain vector, so the noise
// gain is exactly |theta| * Ms; and Mt of the RE design against the brute force.
TEST(PracticalCriteria, StateFeedbackNoiseGainIsGainNormTimesMs) {
  Rig s = make(load_problem("mass_spring_1dof"), "RE");
  const Eigen::Vector2d th(-2.6097, -5.9599);  // published RE F1
  const Verification v = verify(s.problem, *s.loop, th, {});
  ASSERT_TRUE(v.nyquist.stable);
  EXPECT_LT(rel(v.closed_loop.noise_gain, th.norm() * v.nyquist.ms), 1e-9);
  auto T = [&](double w) {
    const cplx L = s.loop->L(cplx(0.0, w), th);
    return std::abs(L / (1.0 + L));
  };
  EXPECT_LT(rel(v.closed_loop.mt, brute_sup(T, 1e-3, 1e3, 1000000)), 1e-7);
}

// The setpoint-IAE optimum cancels the mode; a damping floor of 0.05 removes the cancellation,
// and a floor below the mode's own damping changes nothing.
TEST(PracticalCriteria, DampingFloorRemovesTheModeCancellation) {
  Rig s = mode_plant();
  const double zeta_mode = 0.01 / (2.0 * std::sqrt(5.0));  // 0.002236
  DesignSpec free = setpoint_spec(s, DerivativeOn::Error);
  const DesignOutcome a = run_design(s.problem, s.loop, free);
  ASSERT_TRUE(a.success) << a.failure;
  ASSERT_TRUE(a.verification.roots.has_value());
  // Cancellation: the controller zeros on the plant poles, the open-loop mode left in the loop.
  EXPECT_NEAR(a.gains[0] / a.gains[2], 0.01, 2e-3);
  EXPECT_NEAR(a.gains[1] / a.gains[2], 5.0, 0.05);
  EXPECT_NEAR(a.verification.roots->min_damping, zeta_mode, 2e-4);
  EXPECT_LT(a.verification.roots->min_damping, 0.05);

  DesignSpec floor = free;
  floor.formulation.min_damping = 0.05;
  floor.run.budget = 4000;
  const DesignOutcome b = run_design(s.problem, s.loop, floor);
  ASSERT_TRUE(b.success) << b.failure;
  EXPECT_GE(b.verification.roots->min_damping, 0.05);
  EXPECT_LT(b.verification.roots->min_damping, 0.06);  // active: the optimum sits on the floor
  // Price and benefit: a worse setpoint IAE, a much better load response (no ringing mode).
  EXPECT_GT(b.verification.indices->iae, a.verification.indices->iae);
  ASSERT_TRUE(a.verification.load && b.verification.load);
  EXPECT_LT(b.verification.load->iae, 0.5 * a.verification.load->iae);

  // Inactive: a floor below the mode's own damping is met by the cancelling optimum itself.
  DesignSpec loose = free;
  loose.formulation.min_damping = 0.001;
  const DesignOutcome c = run_design(s.problem, s.loop, loose);
  ASSERT_TRUE(c.success) << c.failure;
  EXPECT_LT(rel(c.verification.indices->iae, a.verification.indices->iae), 1e-6);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(c.gains[k], a.gains[k], 1e-3 * std::max(1.0, std::abs(a.gains[k])));
  // check_constraints fails a design below its floor.
  FormulationOptions strict = floor.formulation;
  EXPECT_NE(check_constraints(a.verification, strict).find("damping"), std::string::npos);
}

// Mt, noise gain and effort, each inactive (loose bound: same design) and active (tight bound:
// a different design that meets it, with the figure on the bound). Mt and effort on the test plant
// (derivative on the measurement); the noise gain on two_dof_tau05, where the filtered derivative
// dominates it (on the test plant it is the DC value 1/|P(0)| = k = 5 of any integrating design,
// since q S -> 1/P(0) as w -> 0).
TEST(PracticalCriteria, EachConstraintInactiveWhenLooseActiveWhenTight) {
  struct Which {
    const char* name;
    std::optional<double> FormulationOptions::*field;
    Rig rig;
  };
  Rig mode = mode_plant();
  Rig two = make(load_problem("two_dof_tau05"), "PID");
  const Which all[] = {{"mt", &FormulationOptions::mt, mode},
                       {"max_effort", &FormulationOptions::max_effort, mode},
                       {"noise_gain", &FormulationOptions::noise_gain, two}};
  auto figure = [](const Verification& v, const std::string& n) {
    if (n == "mt") return v.closed_loop.mt;
    if (n == "noise_gain") return v.closed_loop.noise_gain;
    return v.indices->peak_u;
  };
  for (const Which& w : all) {
    const Rig& s = w.rig;
    DesignSpec base = setpoint_spec(s, DerivativeOn::Measurement);
    const DesignOutcome a = run_design(s.problem, s.loop, base);
    ASSERT_TRUE(a.success) << a.failure;
    const double v0 = figure(a.verification, w.name), J0 = a.verification.indices->iae;
    // Tight bounds that leave a feasible set: Mt >= T(0) = 1 with the integrator; the tracking
    // effort >= the static force k r = 5 of the test plant; the noise gain >= the filtered PID's
    // high-frequency gain, which shrinks with kd.
    const double bound = w.name == std::string("mt")           ? 1.0 + 0.2 * (v0 - 1.0)
                         : w.name == std::string("max_effort") ? 5.0 + 0.3 * (v0 - 5.0)
                                                               : 0.8 * v0;
    DesignSpec loose = base;
    loose.formulation.*(w.field) = 3.0 * v0;
    const DesignOutcome l = run_design(s.problem, s.loop, loose);
    ASSERT_TRUE(l.success) << w.name << ": " << l.failure;
    EXPECT_LT(rel(l.verification.indices->iae, J0), 1e-5) << w.name;
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(l.gains[k], a.gains[k], 2e-3 * std::max(1.0, std::abs(a.gains[k]))) << w.name << " k=" << k;

    DesignSpec tight = base;
    tight.formulation.*(w.field) = bound;
    tight.run.budget = 4000;
    const DesignOutcome t = run_design(s.problem, s.loop, tight);
    ASSERT_TRUE(t.success) << w.name << ": " << t.failure;
    const double f = figure(t.verification, w.name);
    EXPECT_LE(f, bound * (1 + 1e-6)) << w.name;
    EXPECT_GT(f, 0.98 * bound) << w.name << ": the bound should be active at the optimum";
    EXPECT_GT(t.verification.indices->iae, J0 * (1 + 1e-4)) << w.name << ": a binding bound costs IAE";
    std::printf("%-10s unconstrained %.6g, bound %.6g -> %.6g; IAE %.6g -> %.6g; gains %.4f %.4f %.4f\n", w.name, v0,
                bound, f, J0, t.verification.indices->iae, t.gains[0], t.gains[1], t.gains[2]);
    // The unconstrained design fails the tight bound in check_constraints; the constrained one passes.
    const FormulationOptions& fo = tight.formulation;
    EXPECT_FALSE(check_constraints(a.verification, fo).empty()) << w.name;
    EXPECT_TRUE(check_constraints(t.verification, fo).empty()) << w.name;
  }
}

// The smooth form's new constraint rows against central differences (exact gradient for Mt,
// forward differences inside for the others, hence the looser tolerances).
TEST(PracticalCriteria, SmoothConstraintGradientsMatchFiniteDifferences) {
  Rig s = mode_plant();
  FormulationOptions fo;
  fo.kind = FormulationKind::F5;
  fo.objective = PerformanceIndex::IAE;
  fo.ms = s.problem.ms;
  fo.simulation = simulation_options_for(s.problem, Scenario::Tracking);
  fo.mt = 1.3;
  fo.noise_gain = 5.0;
  fo.max_effort = 3.0;
  fo.min_damping = 0.05;
  Eigen::VectorXd lo, hi;
  search_box(s.problem, *s.loop, DesignSpec{}, lo, hi);
  DesignObjective obj(s.loop, fo, lo, hi);
  ASSERT_EQ(obj.constraint_count(), 5);
  const std::vector<Eigen::Vector3d> pts = {{-0.334, 1.856, 0.125}, {-0.19, 2.19, 0.297}, {-0.1, 1.5, 0.2}};
  const double tol[5] = {1e-5, 1e-5, 1e-4, 1e-3, 1e-4};  // Ms, Mt, noise, effort, damping
  for (const auto& x : pts) {
    ASSERT_TRUE(obj.assess(x).stable);
    double f;
    Eigen::VectorXd g, c;
    Eigen::MatrixXd jac;
    obj.evaluate_constrained(x, f, &g, c, &jac);
    ASSERT_EQ(c.size(), 5);
    for (int k = 0; k < 3; ++k) {
      const testing_support::CentralDifference fd = testing_support::central_difference(obj, Eigen::VectorXd(x), k);
      for (int i = 0; i < 5; ++i)
        EXPECT_NEAR(jac(i, k), fd.constraints[i], tol[i] * std::max(1.0, std::abs(jac(i, k))))
            << "constraint " << i << " k=" << k << " at " << x.transpose();
    }
    // The smooth Mt (soft-max of the samples) is close to the refined sampled one.
    obj.evaluate(x);
    ASSERT_TRUE(obj.last_figures().mt);
    const double smooth_mt = (c[1] + 1.0) * fo.mt.value() / (1 + fo.ms_safety);
    EXPECT_NEAR(smooth_mt, *obj.last_figures().mt, 0.03 * *obj.last_figures().mt);
  }
}

// analyze --json carries the new keys, with the verified values.
TEST(PracticalCriteria, AnalyzeJsonHasTheNewKeys) {
  const std::string out = ::testing::TempDir() + "/receptune_practical.json";
  const std::string cmd = std::string(RECEPTUNE_BINARY) +
                          " analyze two_dof_tau05 --controller PID --gains 1.7283,1.0606,1.9955 --json > " + out;
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream f(out);
  const nlohmann::json j = nlohmann::json::parse(f);
  for (const char* k : {"mt", "min_damping_ratio", "noise_gain", "load_iae", "load_ise", "load_itae", "load_itse",
                        "load_peak", "noise_gain_assumption", "gain_crossover_frequency"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_GT(j["mt"].get<double>(), 1.0);
  EXPECT_GT(j["load_iae"].get<double>(), 1.0 / 1.0606 - 1e-6);  // IAE >= IE = 1/ki
  double zmin = 1.0;
  for (double z : j["damping_ratios"].get<std::vector<double>>()) zmin = std::min(zmin, z);
  EXPECT_DOUBLE_EQ(j["min_damping_ratio"].get<double>(), zmin);
}
