// The search is not fooled by what its grid misses, and says what it is doing: progress reported
// by the gate, the smooth model's band-top constraint (docs/method.md section 8,
// docs/problem-format.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include <receptune/design.hpp>
#include <receptune/formulation.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/registry.hpp>

#include "test_support.hpp"

using namespace receptune;
using receptune::testing_support::ctrl;
using receptune::testing_support::vec;
using receptune::testing_support::CliRun;
using receptune::testing_support::run_shell;

namespace {

// f = |x|^2 on [-1, 1]^2, feasible everywhere; `delay_ms` per call makes a run last.
class SlowBowl : public Objective {
 public:
  explicit SlowBowl(int delay_ms) : delay_ms_(delay_ms) {}
  int dimension() const override { return 2; }
  void bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    lower = Eigen::VectorXd::Constant(2, -1.0);
    upper = Eigen::VectorXd::Constant(2, 1.0);
  }
  void fitness(const Eigen::VectorXd& x, Fitness& out) override {
    if (delay_ms_ > 0) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms_));
    out.f = x.squaredNorm();
  }

 private:
  int delay_ms_;
};

}  // namespace

// ---- progress comes from the gate ----

// 300 evaluations of 2 ms each (>= 0.6 s): reports at most every 0.25 s plus the final one, with
// growing counts, an ETA that is never negative once something was evaluated, and a last report
// at the budget with ETA 0 and the gate's best.
TEST(Progress, TheGateReportsAtMostFourTimesASecondAndOnceAtTheEnd) {
  SlowBowl bowl(2);
  RunOptions ro;
  ro.budget = 300;
  std::vector<Progress> seen;
  ro.progress = [&](const Progress& p) { seen.push_back(p); };
  Tracker gate(bowl, ro);
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 300; ++i) gate.evaluate(vec({0.5 - i / 600.0, 0.25}));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_FALSE(seen.empty());
  // One report per full 0.25 s at most, plus the final one.
  EXPECT_LE(static_cast<double>(seen.size()), wall / 0.25 + 1.0);
  for (size_t i = 1; i < seen.size(); ++i) EXPECT_GT(seen[i].evaluations, seen[i - 1].evaluations);
  for (const Progress& p : seen) {
    EXPECT_GE(p.eta_s, 0.0);
    EXPECT_EQ(p.budget, 300);
    EXPECT_TRUE(p.best_feasible);
  }
  const Progress& last = seen.back();
  EXPECT_TRUE(last.final);
  EXPECT_EQ(last.evaluations, 300);
  EXPECT_DOUBLE_EQ(last.eta_s, 0.0);
  EXPECT_DOUBLE_EQ(last.best_f, gate.best_evaluation().f);
  const std::string line = progress_line(last);
  EXPECT_NE(line.find("evaluations 300/300 (100 %)"), std::string::npos) << line;
  EXPECT_NE(line.find("best feasible f"), std::string::npos) << line;
  EXPECT_NE(line.find("ETA 0.0 s"), std::string::npos) << line;
}

// The ETA is the remaining evaluations at the mean rate (or the time limit's remainder).
TEST(Progress, EtaIsTheRemainingWorkAtTheMeanRate) {
  Progress p;
  p.evaluations = 250;
  p.budget = 1000;
  p.elapsed_s = 2.0;
  p.eta_s = 6.0;
  EXPECT_NE(progress_line(p).find("no feasible point yet"), std::string::npos);
  SlowBowl bowl(4);
  RunOptions ro;
  ro.budget = 1000000;
  ro.time_limit_s = 0.6;
  std::vector<Progress> seen;
  ro.progress = [&](const Progress& q) { seen.push_back(q); };
  Tracker gate(bowl, ro);
  while (!gate.done()) gate.evaluate(vec({0.1, 0.1}));
  ASSERT_FALSE(seen.empty());
  // A million evaluations of 4 ms would take an hour: the time limit bounds the ETA.
  for (const Progress& q : seen) EXPECT_LE(q.eta_s, std::max(0.0, 0.6 - q.elapsed_s) + 1e-9);
  EXPECT_TRUE(seen.back().final);
}

// design prints the gate's progress as one rewritten line on a terminal's stderr (script(1)
// gives the command a pseudo-terminal), and nothing when stderr is not a terminal or with --quiet.
TEST(Progress, DesignPrintsOneRewrittenLineOnATerminalOnly) {
  const std::string design = std::string(RECEPTUNE_BINARY) +
                             " design mass_spring_1dof --controller PID --optimizer de --budget 600 --no-plots --out " +
                             ::testing::TempDir() + "/progress_" + std::to_string(::getpid());
  if (std::system("command -v script > /dev/null 2>&1") != 0) GTEST_SKIP() << "script(1) is not installed";
  const CliRun tty = run_shell("script -qec '" + design + " > /dev/null' /dev/null");
  EXPECT_EQ(tty.code, 0) << tty.out;
  EXPECT_NE(tty.out.find("\r  search: evaluations 600/600 (100 %)"), std::string::npos) << tty.out;
  EXPECT_NE(tty.out.find("ETA"), std::string::npos) << tty.out;
  EXPECT_NE(tty.out.find("\x1b[K"), std::string::npos);  // the line is erased, not scrolled
  const CliRun quiet = run_shell("script -qec '" + design + " --quiet > /dev/null' /dev/null");
  EXPECT_EQ(quiet.out.find("search: evaluations"), std::string::npos) << quiet.out;
  const CliRun pipe = run_shell(design + " 2>&1 >/dev/null");
  EXPECT_EQ(pipe.out.find("search: evaluations"), std::string::npos) << pipe.out;
}

// ---- the smooth model carries the measured band-top rule ----

namespace {

// H(jw) = 1/(5 - w^2 + 0.01 jw) sampled on [0.01, 0.998] rad/s: the data stop below the resonance,
// where |H| = 0.2498 (as in test_search_rules.cpp).
Problem band_problem() {
  const std::string dir = ::testing::TempDir() + "/search_guard_band_" + std::to_string(::getpid());
  std::system(("mkdir -p '" + dir + "'").c_str());
  std::ofstream csv(dir + "/h.csv");
  csv.precision(17);
  csv << "w,re,im\n";
  for (int i = 0; i < 400; ++i) {
    const double w = 0.01 * std::pow(0.998466 / 0.01, i / 399.0);
    const cplx h = 1.0 / cplx(5.0 - w * w, 0.01 * w);
    csv << w << "," << h.real() << "," << h.imag() << "\n";
  }
  csv.close();
  return parse_problem("delay = 0.1\nms = 1.66\n[plant]\ntype = \"measured\"\nfrf = \"h.csv\"\nrhp_poles = 0\nl = [1.0]\n",
                       "band.toml", dir);
}

}  // namespace

// The last smooth constraint is (|L_top| - 0.1 (1 - ms_safety)) / 0.1 with its exact gradient:
// at kp = 2, ki = kd = 0, |L_top| = 2 |H(j 0.998)| = 0.4996 (the integral and derivative terms
// are in quadrature with kp, so the gradient along kp is |H| / 0.1 and zero along ki and kd).
TEST(SmoothModel, CarriesTheBandTopRuleWithItsGradient) {
  const Problem p = band_problem();
  auto loop = std::make_shared<Loop>(p.plant, ctrl("PID"), p.delay);
  FormulationOptions fo;
  fo.ms = p.ms;
  fo.objective = PerformanceIndex::Tangency;
  DesignObjective obj(loop, fo, vec({0.0, 0.0, 0.0}), vec({10.0, 15.0, 10.0}));
  EXPECT_EQ(obj.constraint_count(), 2);  // Ms, band top
  EXPECT_EQ(obj.model_inequality_count(), 2);
  const Eigen::VectorXd x = vec({2.0, 0.0, 0.0});
  double f = 0.0;
  Eigen::VectorXd g, c;
  Eigen::MatrixXd J;
  obj.evaluate_constrained(x, f, &g, c, &J);
  const double w = p.plant->max_frequency();
  const double H = std::abs(p.plant->output_receptance(cplx(0.0, w)));
  EXPECT_NEAR(H, 0.2498, 1e-4);
  // Interpolation of the data at their last point is exact: 1e-12 relative.
  EXPECT_NEAR(c[1], (2.0 * H - 0.1 * (1.0 - fo.ms_safety)) / 0.1, 1e-9);
  EXPECT_NEAR(J(1, 0), H / 0.1, 1e-6);
  // The integral and derivative parts are in quadrature with kp at kp-only gains: zero slope.
  EXPECT_NEAR(J(1, 1), 0.0, 1e-9);
  EXPECT_NEAR(J(1, 2), 0.0, 1e-9);
  // Central differences of the constraint agree (the test_support helper's tolerances).
  for (Eigen::Index k = 0; k < 3; ++k) {
    const auto cd = receptune::testing_support::central_difference(obj, vec({2.0, 0.5, 0.3}), k);
    obj.evaluate_constrained(vec({2.0, 0.5, 0.3}), f, &g, c, &J);
    EXPECT_NEAR(J(1, k), cd.constraints[1], 1e-5 * std::max(1.0, std::abs(cd.constraints[1])));
  }
}

// ---- the 4-storey shear building (docs/problems.md) ----

// The bundled frame is the one its description gives: modes 4.898 and 13.32 rad/s with 2 %
// damping (Rayleigh on modes 1 and 2; C is written to 6 digits, so zeta to ~1e-6), 2.55 % and
// 2.97 % on modes 3 and 4, and the static gain 1/k_1 = 5e-4 m/N from floor 1 to floor 4.
TEST(Building, ProblemIsTheDescribedFrame) {
  const Problem p = load_problem("shear_building_4storey");
  EXPECT_EQ(p.plant->dofs(), 4);
  EXPECT_DOUBLE_EQ(p.delay, 0.02);
  EXPECT_DOUBLE_EQ(p.ms, 1.7);
  EXPECT_EQ(p.plant->poles().rhp_count, 0);
  std::vector<std::pair<double, double>> modes;  // (w_n, zeta) of the upper-half-plane poles
  for (const cplx& z : p.plant->poles().all)
    if (z.imag() > 0) modes.push_back({std::abs(z), -z.real() / std::abs(z)});
  std::sort(modes.begin(), modes.end());
  ASSERT_EQ(modes.size(), 4u);
  const double w[4] = {4.89765652, 13.32184404, 19.91965722, 24.42844015};  // generalized eigenproblem of (K, M)
  const double zeta[4] = {0.02, 0.02, 0.025461846, 0.029747617};
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(modes[static_cast<size_t>(i)].first, w[i], 1e-4 * w[i]);
    EXPECT_NEAR(modes[static_cast<size_t>(i)].second, zeta[i], 2e-6);
  }
  EXPECT_NEAR(p.plant->output_receptance(cplx(0.0, 0.0)).real(), 5e-4, 1e-12);
}

// A fast representative of the building's done-when (the full matrix, de/pso/ga x seeds 1-5 at
// the default budget, is measured by hand: docs/problems.md): PID, F5 IAE, de seed 1 at 3000
// evaluations gives a design the exact analysis verifies, Ms <= 1.7.
TEST(Building, PidF5IaeDesignIsVerified) {
  const Problem p = load_problem("shear_building_4storey");
  auto loop = std::make_shared<Loop>(p.plant, ctrl("PID"), p.delay);
  DesignSpec d;
  d.optimizer = "de";
  d.formulation.ms = p.ms;
  d.formulation.simulation = simulation_options_for(p, default_scenario(loop->controller()));
  d.run.budget = 3000;
  d.run.seed = 1;
  const DesignOutcome out = run_design(p, loop, d);
  EXPECT_TRUE(out.success) << out.failure;
  EXPECT_TRUE(out.verification.nyquist.stable);
  EXPECT_LE(out.verification.nyquist.ms, 1.7 * (1.0 + 1e-6));
}

// ---- the gate's exact re-check and pool ----

namespace {

// f = x0 on [0, 1] with one inequality, as a coarse grid sees a design problem: fitness() (the fast
// approximation) finds every point feasible and gives x0 - bias; confirm() (the exact one) gives
// x0 and finds x0 < edge infeasible by edge - x0.
class Approximate : public Objective {
 public:
  Approximate(double bias, double edge) : bias_(bias), edge_(edge) {}
  int dimension() const override { return 1; }
  void bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    lower = Eigen::VectorXd::Zero(1);
    upper = Eigen::VectorXd::Ones(1);
  }
  int inequality_count() const override { return 1; }
  void fitness(const Eigen::VectorXd& x, Fitness& out) override {
    out.f = x[0] - bias_;
    out.c_ineq = Eigen::VectorXd::Constant(1, -1.0);
  }
  bool can_confirm() const override { return true; }
  void confirm(const Eigen::VectorXd& x, Fitness& out) override {
    ++confirmed;
    out.f = x[0];
    out.c_ineq = Eigen::VectorXd::Constant(1, edge_ - x[0]);
  }
  int confirmed = 0;

 private:
  double bias_, edge_;
};

}  // namespace

// Only feasible points that would become the best are re-checked; a refused one is recorded with
// its exact values (infeasible, not the best) and the optimizer gets those back; the pool holds
// the accepted feasible bests, best first; re-checks are counted in the cost, not the budget.
TEST(ExactRecheck, TheGateRechecksWouldBeBestsAndKeepsAPool) {
  Approximate obj(0.0, 0.25);  // the grid misses the exact infeasibility of x0 < 0.25
  RunOptions ro;
  ro.budget = 10;
  Tracker gate(obj, ro);
  EXPECT_TRUE(gate.evaluate(vec({0.9})).feasible());   // first best: checked, accepted
  EXPECT_TRUE(gate.evaluate(vec({0.5})).feasible());   // better: checked, accepted
  EXPECT_FALSE(gate.evaluate(vec({0.1})).feasible());  // better on the grid: checked, refused
  EXPECT_TRUE(gate.evaluate(vec({0.7})).feasible());   // not better than 0.5: not checked
  EXPECT_TRUE(gate.evaluate(vec({0.3})).feasible());   // better: checked, accepted
  EXPECT_EQ(obj.confirmed, 4);
  EXPECT_DOUBLE_EQ(gate.best()[0], 0.3);
  const OptimizationResult r = gate.result("done");
  EXPECT_EQ(r.evaluations, 5);
  EXPECT_EQ(r.cost.exact_checks, 4);
  EXPECT_EQ(r.cost.exact_rejections, 1);
  ASSERT_EQ(r.pool.size(), 3u);
  EXPECT_DOUBLE_EQ(r.pool[0][0], 0.3);
  EXPECT_DOUBLE_EQ(r.pool[1][0], 0.5);
  EXPECT_DOUBLE_EQ(r.pool[2][0], 0.9);
  EXPECT_NE(full_report(r).find("4 exact re-checks (1 rejected)"), std::string::npos) << full_report(r);
  // The pool keeps the last pool_size feasible bests.
  Approximate small(0.0, 0.25);
  ro.pool_size = 2;
  Tracker g2(small, ro);
  for (double x : {0.9, 0.8, 0.7, 0.6}) g2.evaluate(vec({x}));
  const OptimizationResult r2 = g2.result("done");
  ASSERT_EQ(r2.pool.size(), 2u);
  EXPECT_DOUBLE_EQ(r2.pool[0][0], 0.6);
  EXPECT_DOUBLE_EQ(r2.pool[1][0], 0.7);
}

// A copy of a point the re-check refused gets the refused values back without a new re-check
// (they depend on the point only); the memo holds the last 8 refused points, so a copy of one
// refused 8 refusals ago is re-checked again (bounded memory).
TEST(ExactRecheck, ACopyOfARefusedPointIsNotRecheckedAgain) {
  Approximate obj(0.0, 0.25);  // exact: x0 < 0.25 infeasible by 0.25 - x0
  RunOptions ro;
  ro.budget = 100;
  Tracker gate(obj, ro);
  EXPECT_TRUE(gate.evaluate(vec({0.5})).feasible());
  const Evaluation refused = gate.evaluate(vec({0.1}));
  EXPECT_FALSE(refused.feasible());
  EXPECT_DOUBLE_EQ(refused.violation, 0.15);
  EXPECT_EQ(obj.confirmed, 2);
  std::vector<Evaluation> e;
  gate.evaluate_batch({vec({0.1}), vec({0.1})}, e);  // copies: the exact values, no re-check
  EXPECT_EQ(obj.confirmed, 2);
  EXPECT_EQ(e[0].violation, refused.violation);
  EXPECT_EQ(e[1].violation, refused.violation);
  EXPECT_EQ(gate.batch_fitness(1).c_ineq[0], 0.25 - 0.1) << "the batch's recorded values are the exact ones";
  EXPECT_DOUBLE_EQ(gate.best()[0], 0.5);
  for (int k = 1; k <= 8; ++k) gate.evaluate(vec({0.1 + 0.01 * k}));  // 8 more refusals
  EXPECT_EQ(obj.confirmed, 10);
  gate.evaluate(vec({0.1}));  // out of the memo: re-checked again
  EXPECT_EQ(obj.confirmed, 11);
  // A ring: 0.18 took 0.1's entry, and 0.1 again took the next oldest's, 0.11's.
  gate.evaluate(vec({0.1 + 0.01 * 8}));
  EXPECT_EQ(obj.confirmed, 11) << "the newest refusals stay in the memo";
  gate.evaluate(vec({0.1 + 0.01 * 1}));
  EXPECT_EQ(obj.confirmed, 12) << "the oldest refusal left the memo";
  const OptimizationResult r = gate.result("done");
  EXPECT_EQ(r.evaluations, 15);
  EXPECT_EQ(r.cost.exact_checks, 12);
  EXPECT_EQ(r.cost.exact_rejections, 11);
}

// Like with like: a point is re-checked (and may become the best) only when its fast values beat
// both the best's exact values and the best's own fast values. A copy of the best (fast 0.49
// against the best's exact 0.5) and a point better only by the fast values' error (0.504: fast
// 0.494 < 0.5 exact, but > 0.485, the fast value of the best 0.495) get no re-check, are not the
// best and come back with their fast values; a real improvement (0.48) is re-checked.
TEST(ExactRecheck, TheFastValuesErrorAtTheBestIsNoImprovement) {
  Approximate obj(0.01, -1.0);  // always feasible; the fast values 0.01 below the exact ones
  RunOptions ro;
  ro.budget = 10;
  Tracker gate(obj, ro);
  EXPECT_DOUBLE_EQ(gate.evaluate(vec({0.5})).f, 0.5);  // first best: re-checked
  EXPECT_DOUBLE_EQ(gate.evaluate(vec({0.5})).f, 0.49);  // its copy: fast 0.49 is not below 0.49
  EXPECT_EQ(obj.confirmed, 1);
  EXPECT_DOUBLE_EQ(gate.evaluate(vec({0.495})).f, 0.495);  // fast 0.485 < 0.49: re-checked, best
  EXPECT_EQ(obj.confirmed, 2);
  EXPECT_DOUBLE_EQ(gate.evaluate(vec({0.504})).f, 0.504 - 0.01);  // fast 0.494 >= 0.485: no re-check
  EXPECT_EQ(obj.confirmed, 2);
  EXPECT_DOUBLE_EQ(gate.best()[0], 0.495);
  EXPECT_DOUBLE_EQ(gate.best_evaluation().f, 0.495);
  EXPECT_DOUBLE_EQ(gate.evaluate(vec({0.48})).f, 0.48);  // fast 0.47: re-checked, the best
  EXPECT_EQ(obj.confirmed, 3);
  const OptimizationResult r = gate.result("done");
  EXPECT_EQ(r.cost.exact_checks, 3);
  EXPECT_EQ(r.history.size(), 3u);
  EXPECT_DOUBLE_EQ(r.best[0], 0.48);
}

// The search's margins are the grid's; the exact re-check judges the constraints themselves
// (docs/method.md sections 5 and 8). two_dof_colocated_tau5 PID F3's reference design lies on
// the upper edge of F3's band, h = tangency_tol to ~1e-9 relatively (its min|1+L| = 1/Ms + 3.16e-3):
// the grid keeps h <= tangency_tol (1 - ms_safety), so it refuses the design by
// tangency_tol ms_safety = 2e-9 in c_1 (up to the grid's error there, ~1e-10 in h), while the
// re-check accepts it; F5 (the reference of F5-IAE, its Ms constraint inactive) differs by the
// margin (1/Ms) ms_safety = 1e-4 between the grid's c_1 and the re-check's, up to the grid's
// error in min|1+L| (~1e-8 there).
TEST(ExactRecheck, MarginsAreTheGridsAndTheRecheckJudgesTheConstraint) {
  const Problem p = load_problem("two_dof_colocated_tau5");
  auto loop = std::make_shared<Loop>(p.plant, ctrl("PID"), p.delay);
  const Eigen::VectorXd lo = vec({0.0, 0.0, 0.0}), hi = vec({3.0, 2.0, 3.0});  // the file's PID box
  auto reference = [&](const std::string& kind) -> Eigen::VectorXd {
    for (const ReferenceValue& r : p.references)
      if (r.controller == "PID" && r.formulation == kind)
        return Eigen::Map<const Eigen::VectorXd>(r.gains.data(), static_cast<Eigen::Index>(r.gains.size()));
    ADD_FAILURE() << "no PID " << kind << " reference";
    return vec({0.5, 0.2, 0.4});
  };
  FormulationOptions fo;
  fo.ms = p.ms;
  fo.kind = FormulationKind::F3;
  DesignObjective f3(loop, fo, lo, hi);
  Fitness grid, exact;
  const Eigen::VectorXd x3 = reference("F3");
  f3.fitness(x3, grid);
  f3.confirm(x3, exact);
  ASSERT_EQ(grid.c_ineq.size(), 2);
  ASSERT_EQ(exact.c_ineq.size(), 2);
  EXPECT_EQ(grid.c_ineq[0], 0.0);  // stable for both
  EXPECT_EQ(exact.c_ineq[0], 0.0);
  EXPECT_LE(exact.c_ineq[1], 0.0) << "the re-check accepts the reference";
  EXPECT_NEAR(exact.c_ineq[1], 0.0, 1e-13) << "on the band's edge";
  EXPECT_GT(grid.c_ineq[1], 0.0) << "the grid keeps its margin";
  EXPECT_NEAR(grid.c_ineq[1] - exact.c_ineq[1], fo.tangency_tol * fo.ms_safety, 1e-10);
  fo.kind = FormulationKind::F5;
  DesignObjective f5(loop, fo, lo, hi);
  const Eigen::VectorXd x5 = reference("F5");
  f5.fitness(x5, grid);
  f5.confirm(x5, exact);
  EXPECT_LT(exact.c_ineq[1], 0.0);
  EXPECT_NEAR(grid.c_ineq[1] - exact.c_ineq[1], fo.ms_safety / fo.ms, 1e-7);
}

// ---- default search boxes from the plant's scale ----

// Every published design of the bundled problems lies inside its structure's default box (so a
// problem file without [bounds] can still find the papers' designs), and the boxes follow the
// rule: mass_spring_1dof (k = 5 N/m, lowest mode sqrt(5) rad/s < 1/tau = 10): PID kp in +-50,
// ki in +-10 k w_ref = +-111.8, kd in +-22.36; RD's acceleration gain inside the neutral limit 0.9.
TEST(DefaultBox, PublishedDesignsLieInsideTheDefaultBoxes) {
  int checked = 0;
  for (const char* name : {"mass_spring_1dof", "mass_spring_1dof_measured", "three_dof_tau07", "two_dof_colocated_tau5",
                           "two_dof_noncolocated_tau5", "two_dof_tau05", "two_dof_tau5", "unstable_two_dof_tau05"}) {
    Problem p = load_problem(name);
    p.bounds.clear();  // the default boxes, not the file's
    for (const PublishedDesign& d : p.published) {
      SCOPED_TRACE(std::string(name) + " " + d.controller + " " + d.label);
      const Loop loop(p.plant, ctrl(d.controller), p.delay);
      Eigen::VectorXd lo, hi;
      search_box(p, loop, DesignSpec{}, lo, hi);
      const Eigen::VectorXd g = Eigen::Map<const Eigen::VectorXd>(d.gains.data(), static_cast<Eigen::Index>(d.gains.size()));
      for (Eigen::Index k = 0; k < g.size(); ++k) {
        EXPECT_GT(g[k], lo[k]) << loop.parameter_names()[static_cast<size_t>(k)];
        EXPECT_LT(g[k], hi[k]) << loop.parameter_names()[static_cast<size_t>(k)];
      }
      ++checked;
    }
  }
  EXPECT_GE(checked, 20);
  Problem p = load_problem("mass_spring_1dof");
  p.bounds.clear();
  Eigen::VectorXd lo, hi;
  search_box(p, Loop(p.plant, ctrl("PID"), p.delay), DesignSpec{}, lo, hi);
  EXPECT_NEAR(hi[0], 50.0, 1e-9);
  EXPECT_NEAR(hi[1], 50.0 * std::sqrt(5.0), 1e-9);  // |pole|^2 = 5, the product of the roots
  EXPECT_NEAR(hi[2], 50.0 / std::sqrt(5.0), 1e-6);
  EXPECT_DOUBLE_EQ(lo[0], -hi[0]);
  search_box(p, Loop(p.plant, ctrl("RD"), p.delay), DesignSpec{}, lo, hi);
  EXPECT_NEAR(hi[0], 0.9, 1e-12);  // |f M^-1 b| < 1 for every f in the box
}

// A problem's own [bounds] win over the default box (the papers' reference results use them).
TEST(DefaultBox, ProblemBoundsWin) {
  const Problem p = load_problem("two_dof_tau05");
  Eigen::VectorXd lo, hi;
  search_box(p, Loop(p.plant, ctrl("PID"), p.delay), DesignSpec{}, lo, hi);
  EXPECT_EQ(lo, vec({-5.0, 0.0, 0.0}));
  EXPECT_EQ(hi, vec({10.0, 5.0, 10.0}));
}

// The building's default PID box is scaled to its 2000 N/m storeys, w_ref = lowest mode 4.898:
// kp in +-10 / 5e-4 = +-20000.
TEST(DefaultBox, BuildingBoxFollowsItsStiffness) {
  const Problem p = load_problem("shear_building_4storey");
  Eigen::VectorXd lo, hi;
  search_box(p, Loop(p.plant, ctrl("PID"), p.delay), DesignSpec{}, lo, hi);
  EXPECT_NEAR(hi[0], 20000.0, 1e-6);
  EXPECT_NEAR(hi[1], 20000.0 * 4.8977, 20000.0 * 1e-3);  // |pole| = w_n of mode 1 (test above)
  EXPECT_NEAR(hi[2], 20000.0 / 4.8977, 20000.0 / 4.8977 * 1e-3);
}

// Gains on the box are named, with a warning, in the text and result.json.
TEST(DefaultBox, GainsAtBoundsAreReported) {
  const auto at = gains_at_bounds(vec({10.0, 3.0, -2.0}), vec({0.0, 0.0, -2.0}), vec({10.0, 5.0, 4.0}), {"kp", "ki", "kd"});
  ASSERT_EQ(at.size(), 2u);
  EXPECT_EQ(at[0].name, "kp");
  EXPECT_TRUE(at[0].upper);
  EXPECT_EQ(at[1].name, "kd");
  EXPECT_FALSE(at[1].upper);
  const std::string text = gains_at_bounds_text(at, "PID");
  EXPECT_NE(text.find("kp = 10 (upper), kd = -2 (lower)"), std::string::npos) << text;
  EXPECT_NE(text.find("may be limiting"), std::string::npos) << text;
  EXPECT_TRUE(gains_at_bounds_text({}, "PID").empty());
}
