// The search sees what the verification sees: F1/F2's real-axis rule for open-loop unstable
// plants (docs/method.md section 5), with designs verified on the two open-loop unstable
// reference problems.
#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <sys/wait.h>
#include <fstream>
#include <unistd.h>

#include <receptune/design.hpp>
#include <receptune/loop_grid.hpp>
#include <receptune/registry.hpp>
#include <receptune/verification.hpp>
#include <nlohmann/json.hpp>

#include "test_support.hpp"

using namespace receptune;
using receptune::testing_support::ctrl;
using receptune::testing_support::vec;
using receptune::testing_support::CliRun;
using receptune::testing_support::run_shell;

namespace {

struct Case {
  Problem problem;
  std::shared_ptr<Loop> loop;
};

Case setup(const std::string& problem, const std::string& controller) {
  Case s;
  s.problem = load_problem(problem);
  s.loop = std::make_shared<Loop>(s.problem.plant, ctrl(controller), s.problem.delay);
  return s;
}

DesignSpec spec_for(const Case& s, FormulationKind kind, const std::string& optimizer, long budget,
                    std::uint64_t seed) {
  DesignSpec d;
  d.optimizer = optimizer;
  d.formulation.kind = kind;
  d.formulation.ms = s.problem.ms;
  d.formulation.simulation = simulation_options_for(s.problem, default_scenario(s.loop->controller()));
  d.run.budget = budget;
  d.run.seed = seed;
  return d;
}

// Crossings of the negative real axis from the verified gain margins, x = -10^(-GM/20).
std::vector<double> crossings(const NyquistReport& n) {
  std::vector<double> xs;
  for (double db : n.gain_margins_db) xs.push_back(-std::pow(10.0, -db / 20.0));
  return xs;
}

}  // namespace

// The rule's arithmetic, Ms = 2 (disc of radius 0.5 around -1).
TEST(RealAxisRule, DiscForUnstablePlantsHalfPlaneOtherwise) {
  // P = 0: every crossing right of -0.5.
  EXPECT_DOUBLE_EQ(real_axis_violation(-0.4, 2.0, 0), 0.0);
  EXPECT_NEAR(real_axis_violation(-0.6, 2.0, 0), 0.1, 1e-15);
  EXPECT_NEAR(real_axis_violation(-1.6, 2.0, 0), 1.1, 1e-15);  // left of -1: forbidden when P = 0
  // P > 0: outside the disc |x + 1| >= 0.5, on either side of -1.
  EXPECT_DOUBLE_EQ(real_axis_violation(-0.4, 2.0, 1), 0.0);
  EXPECT_DOUBLE_EQ(real_axis_violation(-1.6, 2.0, 1), 0.0);
  EXPECT_NEAR(real_axis_violation(-1.4, 2.0, 1), 0.1, 1e-15);
  EXPECT_NEAR(real_axis_violation(-0.6, 2.0, 1), 0.1, 1e-15);
  EXPECT_DOUBLE_EQ(real_axis_violation(INFINITY, 2.0, 1), 0.0);  // no crossing
  // The safety margin widens the forbidden region relatively: radius 0.5 (1 + 0.01) = 0.505.
  EXPECT_NEAR(real_axis_violation(-1.5, 2.0, 1, 0.01), 0.005, 1e-12);
  // F2's offset: distance of the rule's crossing from the circle, signed for P = 0.
  EXPECT_NEAR(real_axis_offset(-0.45, 2.0, 0), 0.05, 1e-15);
  EXPECT_NEAR(real_axis_offset(-1.7, 2.0, 2), 0.2, 1e-15);
  EXPECT_NEAR(real_axis_offset(-0.45, 2.0, 2), 0.05, 1e-15);
  // Which crossing: the leftmost (P = 0), the one nearest to -1 (P > 0).
  EXPECT_EQ(rule_crossing(-3.0, -0.4, 0), -3.0);
  EXPECT_EQ(rule_crossing(-3.0, -0.4, 1), -0.4);
}

// F2 for P > 0: the equality on the crossing nearest to -1, to the stated tolerance
// (difference^2 <= tangency_tol = 1e-5).
TEST(RealAxisRule, F2EqualityOnTheCrossingNearestToMinusOne) {
  FormulationOptions f;
  f.kind = FormulationKind::F2;
  f.ms = 2.0;
  NyquistReport n;
  n.stable = true;
  n.rhp_poles = 1;
  auto db = [](double x) { return -20.0 * std::log10(-x); };
  n.gain_margins_db = {db(-8.0), db(-0.499)};  // ascending dB: leftmost first; offset 0.001
  EXPECT_EQ(real_axis_rule_failure(n, f), "");
  n.gain_margins_db = {db(-8.0), db(-0.49)};  // offset 0.01: 1e-4 > 1e-5
  EXPECT_NE(real_axis_rule_failure(n, f).find("nearest to -1"), std::string::npos);
  n.gain_margins_db = {db(-1.4), db(-0.3)};  // -1.4 is inside the disc
  EXPECT_NE(real_axis_rule_failure(n, f).find("inside the Ms disc"), std::string::npos);
  f.kind = FormulationKind::F1;
  n.gain_margins_db = {db(-8.0), db(-0.3)};
  EXPECT_EQ(real_axis_rule_failure(n, f), "");
  n.rhp_poles = 0;  // the same curve with P = 0 breaks the half-plane rule
  EXPECT_NE(real_axis_rule_failure(n, f).find("left of -1 + 1/Ms"), std::string::npos);
}

// The problem's own published F3 design (problems.md) crosses at -9.46 (left of -1, as P = 2
// requires) and at -0.367 (|x + 1| = 0.633 >= 1/1.6667 = 0.6): F1's rule for P > 0 accepts it.
TEST(RealAxisRule, PublishedUnstableDesignMeetsTheDiscRule) {
  Case s = setup("unstable_two_dof_tau05", "PID");
  const Verification v = verify(s.problem, *s.loop, vec({-4.4787, -3.3738, -11.1194}));
  ASSERT_TRUE(v.nyquist.stable);
  FormulationOptions f;
  f.kind = FormulationKind::F1;
  f.ms = s.problem.ms;
  EXPECT_EQ(real_axis_rule_failure(v.nyquist, f), "");
  ASSERT_FALSE(v.nyquist.gain_margins_db.empty());
  EXPECT_LT(crossings(v.nyquist).front(), -1.0 - 1.0 / f.ms);
}

// F1 and F2 give verified designs on both open-loop unstable problems; every crossing of the
// verified curve lies outside the Ms disc (slack 1e-4, the verification's) and one lies left of
// -1 - 1/Ms (the curve encircles -1 P times counter-clockwise).
TEST(RealAxisRule, F1AndF2DesignOpenLoopUnstablePlants) {
  for (const char* problem : {"unstable_1dof_tau015", "unstable_two_dof_tau05"}) {
    Case s = setup(problem, "PID");
    for (FormulationKind kind : {FormulationKind::F1, FormulationKind::F2}) {
      SCOPED_TRACE(std::string(problem) + " " + to_string(kind));
      const DesignOutcome out = run_design(s.problem, s.loop, spec_for(s, kind, "de", 4000, 1));
      ASSERT_TRUE(out.success) << out.failure;
      const NyquistReport& n = out.verification.nyquist;
      EXPECT_EQ(n.encirclements_ccw, n.rhp_poles);
      EXPECT_GT(n.rhp_poles, 0);
      const double r = 1.0 / s.problem.ms;
      bool left = false;
      for (double x : crossings(n)) {
        EXPECT_GE(std::abs(x + 1.0), r - 1e-4) << "crossing " << x;
        left = left || x < -1.0 - r;
      }
      EXPECT_TRUE(left);
    }
  }
}

// The bundled unstable 1-DOF problem: s^2 + 0.2 s - 4 = 0 gives s = -0.1 +- sqrt(4.01), one root in
// the right half-plane (P = 1).
TEST(RealAxisRule, UnstableOneDofProblemHasOneRightHalfPlanePole) {
  const Problem p = load_problem("unstable_1dof_tau015");
  EXPECT_EQ(p.plant->poles().rhp_count, 1);
  double largest = -1e9;
  for (const cplx& z : p.plant->poles().all) largest = std::max(largest, z.real());
  EXPECT_NEAR(largest, -0.1 + std::sqrt(4.01), 1e-9);  // eigenvalue solver, far below 1e-9
  EXPECT_DOUBLE_EQ(p.delay, 0.15);
}

// Measured data below their band: the grid extends the loop as the exact analysis does (plant held
// at the band edge, controller exact), so the search's stability verdict agrees with the
// verification also for a negative integral gain, whose integrator half-turn passes left of -1.
TEST(MeasuredSearch, GridVerdictAgreesWithTheExactAnalysisBelowTheBand) {
  Case s = setup("mass_spring_1dof_measured", "PID");
  LoopGridOptions go;
  go.lower = vec({-10.0, -10.0, -10.0});
  go.upper = vec({10.0, 10.0, 10.0});
  const LoopGrid grid(s.loop, go);
  LoopGrid::Workspace ws = grid.make_workspace();
  int disagree = 0, unstable = 0;
  for (const Eigen::VectorXd& theta : {vec({1.0, -1.0, 0.5}), vec({2.0, -0.5, 3.0}), vec({1.0, 1.0, 0.5}),
                                       vec({0.5, -2.0, 1.0}), vec({2.25, 10.8, 5.1})}) {
    GridAssessment a;
    grid.assess(theta, ws, a);
    const NyquistReport n = analyze_nyquist(*s.loop, theta);
    disagree += a.stable != n.stable || a.encirclements_ccw != n.encirclements_ccw;
    unstable += !n.stable;
  }
  EXPECT_EQ(disagree, 0);
  EXPECT_GT(unstable, 0);  // the sample does contain unstable loops
}

namespace {

// A measured problem from H(jw) = 1/(-w^2 + c jw + k) sampled on [0.01, w_top] (400 log-spaced
// points), with the given P, in a fresh temporary folder.
Case measured_case(double c, double k, double w_top, int rhp, const std::string& extra = "") {
  const std::string dir = ::testing::TempDir() + "/search_rules_" + std::to_string(::getpid()) + "_" +
                          std::to_string(static_cast<int>(1000 * w_top)) + "_" + std::to_string(rhp);
  std::system(("mkdir -p '" + dir + "'").c_str());
  std::ofstream csv(dir + "/h.csv");
  csv.precision(17);
  csv << "w,re,im\n";
  for (int i = 0; i < 400; ++i) {
    const double w = 0.01 * std::pow(w_top / 0.01, i / 399.0);
    const cplx h = 1.0 / cplx(k - w * w, c * w);
    csv << w << "," << h.real() << "," << h.imag() << "\n";
  }
  csv.close();
  Case s;
  s.problem = parse_problem("delay = 0.1\nms = 1.66\n[plant]\ntype = \"measured\"\nfrf = \"h.csv\"\nrhp_poles = " +
                                std::to_string(rhp) + "\nl = [1.0]\n" + extra,
                            "band.toml", dir);
  s.loop = std::make_shared<Loop>(s.problem.plant, ctrl("PID"), s.problem.delay);
  return s;
}

}  // namespace

// min |a^T theta| over a box: cases worked by hand, and never above a dense sample of the box.
TEST(MeasuredSearch, SmallestModulusOverABoxIsExact) {
  // a = (1, j), box [1, 2] x [-1, 1]: the image is the rectangle [1, 2] x [-1, 1], nearest point 1.
  Eigen::VectorXcd a(2);
  a << 1.0, cplx(0.0, 1.0);
  EXPECT_NEAR(min_modulus_over_box(a, vec({1.0, -1.0}), vec({2.0, 1.0})), 1.0, 1e-14);
  // a = (1, -1), box [0, 1]^2: theta = (t, t) reaches 0.
  a << 1.0, -1.0;
  EXPECT_NEAR(min_modulus_over_box(a, vec({0.0, 0.0}), vec({1.0, 1.0})), 0.0, 1e-14);
  // Collinear generators (a degenerate zonotope, a segment [2, 4] on the real axis).
  a << 1.0, 1.0;
  EXPECT_NEAR(min_modulus_over_box(a, vec({1.0, 1.0}), vec({2.0, 2.0})), 2.0, 1e-14);
  // Three generators in general position against a 41^3 sample: the exact minimum is at most the
  // sampled one and within its resolution (steps of 1/40 of each side move a^T theta by < 0.1).
  Eigen::VectorXcd b(3);
  b << cplx(1.0, 0.5), cplx(-0.3, 2.0), cplx(0.7, -1.1);
  const Eigen::VectorXd lo = vec({0.5, 0.2, -1.0}), hi = vec({2.0, 1.5, 1.0});
  double sampled = 1e300;
  for (int i = 0; i <= 40; ++i)
    for (int j = 0; j <= 40; ++j)
      for (int k = 0; k <= 40; ++k) {
        const Eigen::VectorXd t = lo + (hi - lo).cwiseProduct(vec({i / 40.0, j / 40.0, k / 40.0}));
        sampled = std::min(sampled, std::abs(cplx((b.transpose() * t.cast<cplx>())(0))));
      }
  const double exact = min_modulus_over_box(b, lo, hi);
  EXPECT_LE(exact, sampled + 1e-12);
  EXPECT_GT(exact, sampled - 0.1);
}

// Data that stop at 0.998 rad/s, below the resonance (|H| = 1/(5 - w^2) = 0.2498 there): with
// kp >= 1 in the box, |L| >= kp |H| >= 0.2498 > 0.1 at the band top for every candidate (the
// integral and derivative terms are in quadrature with kp), so design refuses before any
// evaluation and says why; with the default box (low gains allowed) it designs a certified loop.
TEST(MeasuredSearch, BandThatStopsTooEarlyIsRefusedBeforeTheSearch) {
  Case s = measured_case(0.01, 5.0, 0.998466, 0, "[bounds.PID]\nlower = [1.0, 0.0, 0.0]\nupper = [10.0, 15.0, 10.0]\n");
  DesignSpec d = spec_for(s, FormulationKind::F5, "de", 2000, 1);
  d.formulation.objective = PerformanceIndex::Tangency;
  try {
    run_design(s.problem, s.loop, d);
    ADD_FAILURE() << "design was not refused";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("no gain vector in the search box can be certified"), std::string::npos) << what;
    EXPECT_NE(what.find("0.2498"), std::string::npos) << what;
  }
  // analyze says "not certified" (not "unstable") for such a loop.
  const Verification v = verify(s.problem, *s.loop, vec({1.0, 0.0, 0.0}));
  EXPECT_FALSE(v.nyquist.certified);
  EXPECT_FALSE(v.nyquist.stable);
  // The problem's own box left to the default: the search keeps |L| <= 0.1 at the top.
  Case t = measured_case(0.01, 5.0, 0.998466, 0);
  DesignSpec dt = spec_for(t, FormulationKind::F5, "de", 3000, 1);
  dt.formulation.objective = PerformanceIndex::Tangency;
  const DesignOutcome out = run_design(t.problem, t.loop, dt);
  EXPECT_TRUE(out.success) << out.failure;
  EXPECT_TRUE(out.verification.nyquist.certified);
}

// Data of the unstable plant x'' + 0.2 x' - 4 x (one RHP pole) declared with P = 0: a stabilising
// PID encircles -1 once counter-clockwise, Z = P - N_ccw = -1 is impossible, and the error names P.
TEST(MeasuredSearch, PriorContradictedByTheDataNamesP) {
  Case s = measured_case(0.2, -4.0, 1000.0, 0);
  try {
    verify(s.problem, *s.loop, vec({7.42872, 1.60146, 3.58293}));
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("rhp_poles is likely wrong"), std::string::npos) << e.what();
  }
  Case ok = measured_case(0.2, -4.0, 1000.0, 1);
  EXPECT_TRUE(verify(ok.problem, *ok.loop, vec({7.42872, 1.60146, 3.58293})).nyquist.stable);
}

// ---- honest wording (the figures under their own names) ----

namespace {

CliRun run_cli(const std::string& args) {
  return run_shell(std::string(RECEPTUNE_BINARY) + " " + args + " 2>/dev/null");
}

}  // namespace

// F5 constrains Ms; F1/F2 minimise h and say so; F3 constrains h to its tolerance.
TEST(Wording, MsRequirementFollowsTheFormulation) {
  NyquistReport n;
  n.stable = true;
  n.min_distance = 0.57;  // 1/Ms = 0.6: h = 9e-4, Ms = 1.754
  n.ms = 1.0 / 0.57;
  FormulationOptions f;
  f.ms = 1.0 / 0.6;
  f.kind = FormulationKind::F2;
  MsRequirement r = ms_requirement(n, f);
  EXPECT_FALSE(r.constraint);
  EXPECT_FALSE(r.met);
  EXPECT_NE(r.text.find("not a constraint"), std::string::npos) << r.text;
  EXPECT_NE(r.text.find("(difference)^2 <= 1e-05"), std::string::npos) << r.text;
  f.kind = FormulationKind::F5;
  r = ms_requirement(n, f);
  EXPECT_TRUE(r.constraint);
  EXPECT_FALSE(r.met);
  // On the circle to sqrt(1e-5) = 3.2e-3: F3 met although Ms exceeds the target by 0.3 %.
  n.min_distance = 0.598;
  n.ms = 1.0 / 0.598;
  f.kind = FormulationKind::F3;
  r = ms_requirement(n, f);
  EXPECT_TRUE(r.constraint);
  EXPECT_TRUE(r.met);
  f.kind = FormulationKind::F5;
  EXPECT_FALSE(ms_requirement(n, f).met);
}

// simulate --json: max |e| is peak_error, max |y| is peak_y (a unit step from y(0) = 0: max y is
// 1 + overshoot/100, max |e| = 1 at t = 0); RE has no derivative action to name.
TEST(Wording, SimulateNamesEachPeakForWhatItIs) {
  const CliRun pid = run_cli("simulate two_dof_tau05 --controller PID --gains 1.7283,1.0606,1.9955 --json");
  ASSERT_EQ(pid.code, 0);
  const auto j = nlohmann::json::parse(pid.out);
  EXPECT_FALSE(j.contains("peak_output"));
  EXPECT_NEAR(j.at("peak_error").get<double>(), 1.0, 1e-9);
  const double os = j.at("overshoot").get<double>();
  ASSERT_GT(os, 0.0);
  EXPECT_NEAR(j.at("peak_y").get<double>(), 1.0 + os / 100.0, 1e-9);
  const CliRun re = run_cli("simulate mass_spring_1dof --controller RE --gains -2.6097,-5.9599 --json");
  ASSERT_EQ(re.code, 0);
  EXPECT_TRUE(nlohmann::json::parse(re.out).at("derivative_on").is_null());
  const CliRun text = run_cli("simulate mass_spring_1dof --controller RE --gains -2.6097,-5.9599");
  EXPECT_EQ(text.out.find("derivative"), std::string::npos) << text.out;
}

// A response still outside its 2 % band at T is "not settled" (settling_time null, settled
// false), never a settling time equal to the horizon; the crossings are listed by frequency.
TEST(Wording, NotSettledAndCrossingsByFrequency) {
  const CliRun r = run_cli("analyze two_dof_tau05 --controller PID --gains 1.7283,1.0606,1.9955 --horizon 2 --json");
  ASSERT_EQ(r.code, 0);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j.at("settled").get<bool>());
  EXPECT_TRUE(j.at("settling_time").is_null());
  // simulate --json of the same gains says the same (it gave the horizon, 2.0, before).
  const CliRun sim = run_cli("simulate two_dof_tau05 --controller PID --gains 1.7283,1.0606,1.9955 --horizon 2 --json");
  ASSERT_EQ(sim.code, 0);
  const auto js = nlohmann::json::parse(sim.out);
  EXPECT_FALSE(js.at("settled").get<bool>());
  EXPECT_TRUE(js.at("settling_time").is_null()) << js.at("settling_time");
  const CliRun t = run_cli("analyze unstable_two_dof_tau05 --controller PID --gains -4.4787,-3.3738,-11.1194");
  const auto at = t.out.find("crossings (dB @ rad/s, by frequency):");
  ASSERT_NE(at, std::string::npos) << t.out;
  std::istringstream line(t.out.substr(at + 37, t.out.find('\n', at) - at - 37));
  std::vector<double> w;
  for (std::string db, f; line >> db >> f && f[0] == '@';) w.push_back(std::stod(f.substr(1)));
  ASSERT_GE(w.size(), 3u);
  EXPECT_TRUE(std::is_sorted(w.begin(), w.end()));
  // The unstable RD loop: the indices are said to be penalties.
  const CliRun u = run_cli("analyze mass_spring_1dof --controller RD --gains -1,-4");
  EXPECT_NE(u.out.find("the indices are penalties"), std::string::npos) << u.out;
  EXPECT_EQ(u.out.find("overshoot 0"), std::string::npos) << u.out;
}
