// `design` end to end in-process: every optimizer plugin gives a verified design on an
// RE/RD and a PID reference problem with a fixed seed; the same seed gives the same gains; the
// smooth-form gradients match finite differences; an unreachable Ms target is reported as failed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <sys/wait.h>

#include <receptune/design.hpp>
#include <receptune/registry.hpp>

#include "test_support.hpp"

using namespace receptune;

namespace {

struct Case0 {
  Problem problem;
  std::shared_ptr<Loop> loop;
};

Case0 setup(const std::string& problem, const std::string& controller) {
  Case0 s;
  s.problem = load_problem(problem);
  s.loop = std::make_shared<Loop>(s.problem.plant,
                                  std::shared_ptr<const Controller>(controller_registry().create(controller)),
                                  s.problem.delay);
  return s;
}

DesignSpec spec_for(const Case0& s, FormulationKind kind, PerformanceIndex J, const std::string& optimizer,
                    std::vector<std::pair<std::string, std::string>> options, long budget, std::uint64_t seed) {
  DesignSpec d;
  d.optimizer = optimizer;
  d.optimizer_options = std::move(options);
  d.formulation.kind = kind;
  d.formulation.objective = J;
  d.formulation.ms = s.problem.ms;
  d.formulation.simulation = simulation_options_for(s.problem, default_scenario(s.loop->controller()));
  d.run.budget = budget;
  d.run.seed = seed;
  return d;
}

struct OptimizerCase {
  std::string name;
  std::vector<std::pair<std::string, std::string>> options;
};

std::vector<OptimizerCase> all_optimizers() {
  std::vector<OptimizerCase> v = {
      {"ga", {}},
      {"pso", {}},
      {"de", {}},
      {"de", {{"variant", "jde"}}},
      {"nlopt", {{"algorithm", "GN_ISRES"}}},
      {"nlopt", {{"algorithm", "GN_ESCH"}}},
      {"nlopt", {{"algorithm", "GN_CRS2_LM"}}},
      {"nlopt", {{"algorithm", "GN_DIRECT_L"}}},
      {"nlopt", {{"algorithm", "G_MLSL_LDS"}}},
      {"nlopt", {{"algorithm", "LN_COBYLA"}}},
      {"nlopt", {{"algorithm", "LN_BOBYQA"}}},
      {"nlopt", {{"algorithm", "LD_SLSQP"}}},
      {"ipopt", {}},
  };
  if (optimizer_registry().contains("pagmo"))
    for (const char* a : {"sga", "pso", "de", "sade", "cmaes"}) v.push_back({"pagmo", {{"algorithm", a}}});
  return v;
}

std::string label(const OptimizerCase& c) {
  std::string s = c.name;
  for (const auto& [k, v] : c.options) s += " " + k + "=" + v;
  return s;
}

}  // namespace

// Tangency (F1) on the 1-DOF RE problem: cheap (no simulation), checks the state-feedback path.
TEST(Design, EveryOptimizerVerifiesAStateFeedbackDesign) {
  Case0 s = setup("mass_spring_1dof", "RE");
  for (const auto& oc : all_optimizers()) {
    DesignSpec d = spec_for(s, FormulationKind::F1, PerformanceIndex::Tangency, oc.name, oc.options, 4000, 1);
    DesignOutcome out = run_design(s.problem, s.loop, d);
    EXPECT_TRUE(out.success) << label(oc) << ": " << out.failure;
    EXPECT_LE(out.evaluations, 4000) << label(oc);
    // The verified Ms is the exact one, on a fresh grid: F1 puts the curve on the circle.
    EXPECT_NEAR(out.verification.nyquist.ms, 1.66, 0.05) << label(oc);
  }
}

// F5-IAE on the colocated PID problem: the product's main path (simulation in the loop).
TEST(Design, EveryOptimizerVerifiesAPidDesign) {
  Case0 s = setup("two_dof_colocated_tau5", "PID");
  for (const auto& oc : all_optimizers()) {
    DesignSpec d = spec_for(s, FormulationKind::F5, PerformanceIndex::IAE, oc.name, oc.options, 2500, 1);
    DesignOutcome out = run_design(s.problem, s.loop, d);
    EXPECT_TRUE(out.success) << label(oc) << ": " << out.failure;
    ASSERT_TRUE(out.verification.indices.has_value());
    EXPECT_LE(out.verification.nyquist.ms, 2.0 * (1 + 1e-6)) << label(oc);
    // The verified IAE matches what the search believed (same simulator, same gains).
    EXPECT_NEAR(out.verification.indices->iae, out.search_belief.objective, 1e-9 * out.search_belief.objective)
        << label(oc);
  }
}

TEST(Design, SameSeedSameGains) {
  Case0 s = setup("two_dof_colocated_tau5", "PID");
  for (const auto& oc : all_optimizers()) {
    DesignSpec d = spec_for(s, FormulationKind::F3, PerformanceIndex::IAE, oc.name, oc.options, 1500, 7);
    DesignOutcome a = run_design(s.problem, s.loop, d), b = run_design(s.problem, s.loop, d);
    ASSERT_EQ(a.gains.size(), b.gains.size());
    EXPECT_EQ(a.gains, b.gains) << label(oc);
    EXPECT_EQ(a.evaluations, b.evaluations) << label(oc);
  }
}

// --threads on a real problem (DesignObjective clones: one grid and simulator workspace per
// thread): the same design, history and cost counts on 1 and 2 threads, for every optimizer.
TEST(Design, TwoThreadsGiveTheSameDesignAsOne) {
  Case0 s = setup("two_dof_colocated_tau5", "PID");
  for (const auto& oc : all_optimizers()) {
    DesignSpec d = spec_for(s, FormulationKind::F5, PerformanceIndex::IAE, oc.name, oc.options, 400, 3);
    d.run.threads = 1;
    const DesignOutcome a = run_design(s.problem, s.loop, d);
    d.run.threads = 2;
    const DesignOutcome b = run_design(s.problem, s.loop, d);
    EXPECT_EQ(a.gains, b.gains) << label(oc);
    EXPECT_EQ(a.search.history, b.search.history) << label(oc);
    EXPECT_EQ(a.search.cost.evaluations, b.search.cost.evaluations) << label(oc);
    EXPECT_EQ(a.search.cost.assessments, b.search.cost.assessments) << label(oc);
    EXPECT_EQ(a.search.cost.simulations, b.search.cost.simulations) << label(oc);
    EXPECT_LE(b.search.cost.evaluations, 400) << label(oc);
  }
}

TEST(Design, RdDesignOnThreeDof) {
  Case0 s = setup("three_dof_tau07", "RD");
  DesignSpec d = spec_for(s, FormulationKind::F5, PerformanceIndex::Tangency, "de", {{"variant", "jde"}}, 6000, 3);
  DesignOutcome out = run_design(s.problem, s.loop, d);
  EXPECT_TRUE(out.success) << out.failure;
  ASSERT_TRUE(out.verification.nyquist.high_frequency_gain.has_value());
  EXPECT_LT(*out.verification.nyquist.high_frequency_gain, 1.0 - 1.0 / s.problem.ms);
}

// The smooth form's exact gradients (through the regressor) against central differences.
TEST(Design, SmoothGradientsMatchFiniteDifferences) {
  struct Case {
    const char* problem;
    const char* controller;
    FormulationKind kind;
    PerformanceIndex J;
  };
  for (const Case& c : {Case{"two_dof_colocated_tau5", "PID", FormulationKind::F5, PerformanceIndex::Tangency},
                        Case{"mass_spring_1dof", "RE", FormulationKind::F1, PerformanceIndex::Tangency},
                        Case{"three_dof_tau07", "RD", FormulationKind::F5, PerformanceIndex::Tangency},
                        Case{"two_dof_tau05", "PIDA", FormulationKind::F5, PerformanceIndex::Tangency}}) {
    Case0 s = setup(c.problem, c.controller);
    DesignSpec d = spec_for(s, c.kind, c.J, "ipopt", {}, 100, 1);
    Eigen::VectorXd lo, hi;
    search_box(s.problem, *s.loop, d, lo, hi);
    DesignObjective obj(s.loop, d.formulation, lo, hi);
    RunOptions ro;
    ro.budget = 1000;
    Tracker gate(obj, ro);
    auto pts = detuned_population(gate, 0.5 * (lo + hi), 4, 1000);
    ASSERT_FALSE(pts.empty()) << c.problem;
    for (const auto& x : pts) {
      double f;
      Eigen::VectorXd g, cons;
      Eigen::MatrixXd jac;
      obj.evaluate_constrained(x, f, &g, cons, &jac);
      for (int k = 0; k < x.size(); ++k) {
        // The soft-min is smooth at the difference step's scale (test_support.hpp).
        const testing_support::CentralDifference fd = testing_support::central_difference(obj, x, k);
        EXPECT_NEAR(g[k], fd.value, 1e-5 * std::max(1.0, std::abs(g[k]))) << c.problem << " k=" << k;
        for (int i = 0; i < cons.size(); ++i)
          EXPECT_NEAR(jac(i, k), fd.constraints[i], 1e-5 * std::max(1.0, std::abs(jac(i, k))))
              << c.problem << " constraint " << i << " k=" << k;
      }
    }
  }
}

// An Ms target no PID can reach on this plant: the CLI says so and exits 1, within its budget.
TEST(Design, UnreachableMsTargetIsReportedAsInfeasible) {
  const std::string out = ::testing::TempDir() + "/receptune_infeasible";
  const std::string cmd = std::string(RECEPTUNE_BINARY) +
                          " design unstable_two_dof_tau05 --controller PID --optimizer de --ms 1.02 --budget 1500"
                          " --no-plots --json --out " + out + " > " + out + ".json 2> " + out + ".err";
  const int rc = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 1);
  std::ifstream err(out + ".err");
  std::stringstream ss;
  ss << err.rdbuf();
  EXPECT_NE(ss.str().find("no feasible design"), std::string::npos) << ss.str();
  std::ifstream js(out + ".json");
  std::stringstream sj;
  sj << js.rdbuf();
  EXPECT_NE(sj.str().find("\"success\": false"), std::string::npos);
  EXPECT_NE(sj.str().find("\"evaluations\": 1500"), std::string::npos);
}

// The detuned seeding counts against the budget and takes at most a quarter of it, so a small
// budget is never overrun (164 seeding assessments used to be spent whatever the budget).
TEST(Design, SeedingNeverOverrunsTheBudget) {
  const Case0 s = setup("two_dof_tau05", "PID");
  for (long budget : {1L, 4L, 50L, 100L, 1000L}) {
    const DesignSpec d = spec_for(s, FormulationKind::F5, PerformanceIndex::IAE, "de", {}, budget, 1);
    const DesignOutcome out = run_design(s.problem, s.loop, d);
    EXPECT_LE(out.evaluations, budget) << budget;
    EXPECT_LE(out.seeding_evaluations, budget / 4) << budget;
  }
}

// The load-step figures of a verified design are those `analyze` prints for the same gains: the
// design's (regulation, 5 s) horizon is not applied to the load scenario (it used to be).
TEST(Design, VerifiedLoadFiguresMatchAnalyze) {
  const Case0 s = setup("mass_spring_1dof", "RE");
  const DesignSpec d = spec_for(s, FormulationKind::F5, PerformanceIndex::IAE, "de", {}, 100, 1);
  ASSERT_DOUBLE_EQ(d.formulation.simulation.horizon, 5.0);
  const Eigen::VectorXd theta = (Eigen::VectorXd(2) << -2.6097, -5.9599).finished();
  const Verification designed = verify_design(s.problem, *s.loop, d, theta);
  const Verification analyzed = verify(s.problem, *s.loop, theta, VerificationOptions{});
  ASSERT_TRUE(designed.load && analyzed.load && designed.indices);
  EXPECT_DOUBLE_EQ(designed.indices->horizon, 5.0);
  EXPECT_DOUBLE_EQ(designed.load->horizon, analyzed.load->horizon);
  EXPECT_DOUBLE_EQ(designed.load->iae, analyzed.load->iae);
  EXPECT_DOUBLE_EQ(designed.load->itae, analyzed.load->itae);
}

// F2's defining equality is checked on the verified figures: the leftmost real-axis crossing
// -10^(-GM/20) must be at -1 + 1/Ms within (difference)^2 <= tangency_tol (1e-5), as F3's h.
TEST(Design, F2RequiresTheLeftmostCrossingOnTheCircle) {
  FormulationOptions f;
  f.kind = FormulationKind::F2;
  f.ms = 2.0;  // crossing at -0.5, i.e. GM = 20 log10(2) = 6.0206 dB
  Verification v;
  v.nyquist.stable = true;
  v.nyquist.gain_margins_db = {20.0 * std::log10(2.0)};
  EXPECT_EQ(check_constraints(v, f), "");
  v.nyquist.gain_margins_db = {20.0 * std::log10(1.0 / 0.498)};  // offset 0.002: 4e-6 <= 1e-5
  EXPECT_EQ(check_constraints(v, f), "");
  v.nyquist.gain_margins_db = {20.0 * std::log10(1.0 / 0.49)};   // offset 0.01: 1e-4 > 1e-5
  EXPECT_NE(check_constraints(v, f).find("not at -1 + 1/Ms"), std::string::npos);
  v.nyquist.gain_margins_db = {};
  EXPECT_NE(check_constraints(v, f).find("does not cross"), std::string::npos);
  f.kind = FormulationKind::F1;  // F1 has no equality: only no crossing left of the circle
  v.nyquist.gain_margins_db = {20.0 * std::log10(1.0 / 0.3)};
  EXPECT_EQ(check_constraints(v, f), "");
}

namespace {
// Hostile set-ups end in one clear line before any search: an --initial point outside the search
// box, and a population no machine can hold (range-checked instead of std::bad_alloc).
TEST(Design, InitialOutsideTheBoxAndHugePopulationsAreOneLineErrors) {
  const std::string err = ::testing::TempDir() + "/receptune_initial_err.txt";
  const std::string base = std::string(RECEPTUNE_BINARY) + " design mass_spring_1dof --controller RE --no-plots --out " +
                           ::testing::TempDir() + "/receptune_initial";
  for (const std::string& args : {std::string(" --initial 100,100"), std::string(" --option population=1000000000")}) {
    const int status = std::system((base + args + " >/dev/null 2>" + err).c_str());
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_NE(WEXITSTATUS(status), 0) << args;
    std::ifstream f(err);
    std::string line, rest;
    std::getline(f, line);
    EXPECT_FALSE(std::getline(f, rest)) << "more than one line: " << rest;
    EXPECT_NE(line.find(args.find("initial") != std::string::npos ? "outside the search box" : "population"),
              std::string::npos)
        << line;
  }
}
}  // namespace

// set_skip_infeasible_simulation: on 200 points of the box (F5-IAE, and F3 with its tangency band),
// every fitness, violation, verdict and the IAE of every point the constraints accept equal those
// of the objective that simulates everything, bit for bit; the refused stable points are not
// simulated and report their penalised fitness as objective. run_design turns it on for the
// fitness-ranking optimizers only (ga: fewer simulations than stable candidates evaluated).
TEST(Design, RefusedCandidatesAreNotSimulatedForFitnessRankingOptimizers) {
  Case0 s = setup("two_dof_colocated_tau5", "PID");
  for (FormulationKind kind : {FormulationKind::F5, FormulationKind::F3}) {
    DesignSpec d = spec_for(s, kind, PerformanceIndex::IAE, "ga", {}, 100, 1);
    Eigen::VectorXd lo, hi;
    search_box(s.problem, *s.loop, d, lo, hi);
    // Points around a design of this formulation: +-30 % (mostly refused) and +-0.3 % (mostly met).
    const Eigen::VectorXd centre = run_design(s.problem, s.loop, spec_for(s, kind, PerformanceIndex::IAE, "de", {}, 1500, 1)).gains;
    DesignObjective full(s.loop, d.formulation, lo, hi), lazy(s.loop, d.formulation, lo, hi);
    lazy.set_skip_infeasible_simulation(true);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    int refused = 0, accepted = 0;
    for (int i = 0; i < 200; ++i) {
      const double spread = i % 2 ? 0.3 : 0.003;
      Eigen::VectorXd x(lo.size());
      for (int k = 0; k < x.size(); ++k) x[k] = std::clamp(centre[k] * (1.0 + spread * u(rng)), lo[k], hi[k]);
      const DesignEvaluation a = full.evaluate(x), b = lazy.evaluate(x);
      ASSERT_EQ(a.stable, b.stable);
      EXPECT_EQ(a.fitness, b.fitness) << i;
      EXPECT_EQ(a.violation, b.violation) << i;
      EXPECT_EQ(a.min_distance, b.min_distance) << i;
      if (a.stable && a.violation > 0.0) {
        ++refused;
        EXPECT_EQ(b.objective, b.fitness) << i;
      } else {
        accepted += a.stable;
        EXPECT_EQ(a.objective, b.objective) << i;
      }
    }
    // Both kinds of point occur in the box (else the comparison above proves little).
    EXPECT_GT(refused, 10) << to_string(kind);
    EXPECT_GT(accepted, 10) << to_string(kind);
    EXPECT_EQ(full.work().simulations - lazy.work().simulations, refused) << to_string(kind);
  }
  // The optimizers' declarations and run_design's use of them.
  EXPECT_FALSE(optimizer_registry().create("ga")->uses_infeasible_objective());
  EXPECT_FALSE(optimizer_registry().create("de")->uses_infeasible_objective());
  EXPECT_FALSE(optimizer_registry().create("pso")->uses_infeasible_objective());
  EXPECT_TRUE(optimizer_registry().create("nlopt")->uses_infeasible_objective());
  EXPECT_TRUE(optimizer_registry().create("ipopt")->uses_infeasible_objective());
  // The same GA declaring that it reads refused candidates' objective: the same search (no exact
  // tie in violation on this problem), every stable candidate simulated.
  struct SimulatingGa : Optimizer {
    std::unique_ptr<Optimizer> ga = optimizer_registry().create("ga");
    std::string name() const override { return "ga"; }
    std::string description() const override { return ga->description(); }
    void set_option(const std::string& k, const std::string& v) override { ga->set_option(k, v); }
    std::map<std::string, std::string> options() const override { return ga->options(); }
    OptimizationResult minimize(Tracker& t) override { return ga->minimize(t); }
  };
  optimizer_registry().add("test-simulating-ga", "GA that reads every objective",
                           [] { return std::make_unique<SimulatingGa>(); });
  const DesignSpec lazy_spec = spec_for(s, FormulationKind::F5, PerformanceIndex::IAE, "ga", {}, 600, 1);
  DesignSpec full_spec = lazy_spec;
  full_spec.optimizer = "test-simulating-ga";
  const DesignOutcome lazy = run_design(s.problem, s.loop, lazy_spec), full = run_design(s.problem, s.loop, full_spec);
  optimizer_registry().remove("test-simulating-ga");
  EXPECT_EQ(lazy.gains, full.gains);
  ASSERT_TRUE(lazy.verification.indices && full.verification.indices);
  EXPECT_EQ(lazy.verification.indices->iae, full.verification.indices->iae);
  EXPECT_EQ(lazy.search.cost.evaluations, full.search.cost.evaluations);
  EXPECT_LT(lazy.search.cost.simulations, full.search.cost.simulations);
}

// chain_200, PID, F5: the box centre is stable but misses Ms, and the ray from it to zero gain
// leaves the stable set and enters it again (integral action on 200 lightly damped modes), so
// detuning to the first stable point seeds only unstable points (the default GA then never found
// a feasible design); detuning until feasible (run_design's choice for F5) seeds feasible ones.
TEST(Design, F5DetuningShrinksUntilFeasible) {
  Case0 s = setup("chain_200", "PID");
  const DesignSpec d = spec_for(s, FormulationKind::F5, PerformanceIndex::IAE, "ga", {}, 1000, 1);
  Eigen::VectorXd lo, hi;
  search_box(s.problem, *s.loop, d, lo, hi);
  DesignObjective obj(s.loop, d.formulation, lo, hi);
  obj.set_skip_infeasible_simulation(true);
  RunOptions ro;
  ro.budget = 2000;
  const Eigen::VectorXd theta0 = 0.5 * (lo + hi);
  Tracker gate(obj, ro);
  const auto stable = [&](const Eigen::VectorXd& x) {
    gate.evaluate(x);
    return gate.last_fitness().c_ineq[0] <= 0.0;
  };
  ASSERT_TRUE(stable(theta0));
  ASSERT_FALSE(gate.evaluate(theta0).feasible());
  // count 4: the first two points are the ray's alpha * anchor, the others from the box sample.
  Tracker first_stable(obj, ro), first_feasible(obj, ro);
  const auto old_seeds = detuned_population(first_stable, theta0, 4, 1000, 1, 0.7, false);
  const auto new_seeds = detuned_population(first_feasible, theta0, 4, 1000, 1, 0.7, true);
  ASSERT_GE(old_seeds.size(), 2u);
  ASSERT_GE(new_seeds.size(), 2u);
  for (int k = 0; k < 2; ++k) {
    EXPECT_FALSE(stable(old_seeds[k])) << k;
    EXPECT_TRUE(gate.evaluate(new_seeds[k]).feasible()) << k;
    // The same direction, scaled further towards zero gain.
    EXPECT_LT(new_seeds[k].norm(), old_seeds[k].norm()) << k;
  }
}

// Ipopt's progress rule (docs/optimizers.md): on mass_spring_1dof RD F2 several starts crawl along
// a kink of the sampled min|1+L| for all of max_iter's 500 iterations; the rule ends such a start
// after 50 iterations that gained less than 1 %, so the run costs fewer evaluations and still
// verifies (F2's tangency to its tolerance, which is what success checks). Five starts each (the
// same start points: seeded), so that both runs end within the budget and report their starts'
// outcomes (a run cut by the budget reports the gate's reason instead).
TEST(Design, IpoptEndsStartsThatStopProgressing) {
  const Case0 s = setup("mass_spring_1dof", "RD");
  const DesignOutcome on = run_design(
      s.problem, s.loop, spec_for(s, FormulationKind::F2, PerformanceIndex::Tangency, "ipopt", {{"restarts", "4"}}, 20000, 1));
  const DesignOutcome off = run_design(
      s.problem, s.loop,
      spec_for(s, FormulationKind::F2, PerformanceIndex::Tangency, "ipopt", {{"restarts", "4"}, {"stall_iterations", "0"}},
               20000, 1));
  EXPECT_NE(off.search.stop_reason.find("maximum iterations"), std::string::npos) << off.search.stop_reason;
  EXPECT_NE(on.search.stop_reason.find("no progress in 50 iterations"), std::string::npos) << on.search.stop_reason;
  EXPECT_EQ(on.search.stop_reason.find("maximum iterations"), std::string::npos) << on.search.stop_reason;
  EXPECT_NE(on.search.stop_reason.find("5 starts"), std::string::npos) << on.search.stop_reason;
  EXPECT_NE(off.search.stop_reason.find("5 starts"), std::string::npos) << off.search.stop_reason;
  EXPECT_LT(on.evaluations, off.evaluations);
  EXPECT_TRUE(on.success) << on.failure;
  EXPECT_TRUE(off.success) << off.failure;
}

// FormulationOptions::search_step_accuracy (docs/method.md section 6): the search simulates a
// chain's PID at one step per delay, and every reported index is the verification's at the
// documented step. search_belief is the search's own value, within the search step's error of the
// verified one; with 0 the search uses the documented step and its belief is the verified value.
TEST(Design, SearchStepIsCoarserAndTheReportedIndicesAreTheDocumentedSteps) {
  const Case0 s = setup("chain_50", "PID");
  DesignSpec coarse = spec_for(s, FormulationKind::F5, PerformanceIndex::IAE, "ga", {}, 800, 1), fine = coarse;
  fine.formulation.search_step_accuracy = 0.0;
  const DesignOutcome a = run_design(s.problem, s.loop, coarse), b = run_design(s.problem, s.loop, fine);
  ASSERT_TRUE(a.success) << a.failure;
  ASSERT_TRUE(b.success) << b.failure;
  ASSERT_TRUE(a.verification.indices && b.verification.indices);
  SimulationOptions documented = simulation_options_for(s.problem, Scenario::Tracking), one = documented;
  one.steps_per_delay = 1;  // h w_max = 0.9995 on chain_50: the step search_step_accuracy 1 gives
  EXPECT_EQ(a.verification.indices->iae, Simulator(*s.loop, documented).simulate(a.gains).indices.iae);
  EXPECT_EQ(a.search_belief.objective, Simulator(*s.loop, one).simulate(a.gains).indices.iae);
  // 1e-5: docs/method.md's measured bound for the chains' PID at this step (IAE at most 8.8e-6 on
  // stable loops).
  EXPECT_LT(std::abs(a.search_belief.objective - a.verification.indices->iae), 1e-5 * a.verification.indices->iae);
  EXPECT_EQ(b.search_belief.objective, b.verification.indices->iae);
  // Not with max_effort: the search's peak |u| must be the documented step's.
  DesignSpec effort = coarse;
  effort.formulation.max_effort = 1e3;
  effort.run.budget = 60;
  const DesignOutcome c = run_design(s.problem, s.loop, effort);
  ASSERT_TRUE(c.verification.indices);
  EXPECT_EQ(c.search_belief.objective, Simulator(*s.loop, documented).simulate(c.gains).indices.iae);
  FormulationOptions bad;
  bad.search_step_accuracy = -1.0;
  EXPECT_THROW(bad.validate(), Error);
}
