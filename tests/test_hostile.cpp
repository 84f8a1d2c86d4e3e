// Hostile inputs: each test rebuilds one reproduction input of a wrong verdict, a hang, unbounded
// memory, a silent acceptance or a misleading message, and asserts the fixed behaviour.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>

#include <receptune/closed_loop_gains.hpp>
#include <receptune/error.hpp>
#include <receptune/loop.hpp>
#include <receptune/loop_grid.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/measured_plant.hpp>
#include <receptune/nyquist.hpp>
#include <receptune/output_paths.hpp>
#include <receptune/plugin_loader.hpp>
#include <receptune/problem.hpp>
#include <receptune/roots.hpp>
#include <receptune/simulation.hpp>
#include <receptune/verification.hpp>

#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace receptune;
using receptune::testing_support::ctrl;
using receptune::testing_support::vec;

namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

fs::path temp_dir(const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / ("receptune_hostile_" + tag + "_" + std::to_string(getpid()));
  fs::create_directories(d);
  return d;
}

std::string one_dof(const std::string& M, const std::string& C, const std::string& K, const std::string& delay,
                    const std::string& l = "1.0") {
  return "delay = " + delay + "\n[plant]\ntype = \"matrices\"\nM = [[" + M + "]]\nC = [[" + C + "]]\nK = [[" + K +
         "]]\nb = [1.0]\nl = [" + l + "]\n";
}

}  // namespace

// M = 1e-12, C = 1e-14, K = 1e12: a mode at 1e12 rad/s. The unscaled companion pencil took it for
// an infinite eigenvalue and the analysis said STABLE while a closed-loop root sits at
// ~20 + 1e12 j (|L| > 1 over 2e11..6e12 rad/s with tau = 0.1: no verdict can be resolved there).
TEST(HostileVerdicts, ModeAtTeraRadPerSecondIsSeenByPolesNyquistAndRoots) {
  const Problem p = parse_problem(one_dof("1e-12", "1e-14", "1e12", "0.1"), "stiff.toml");
  const auto& poles = p.plant->poles().all;
  ASSERT_EQ(poles.size(), 2u);
  // Exact poles: -C/(2M) +- j sqrt(K/M - (C/2M)^2) = -0.005 +- 1e12 j; the scaled QZ gives |s| to
  // a few ulps of 1e12 (relative 1e-12 allows for the balancing).
  EXPECT_NEAR(std::abs(poles[0]), 1e12, 1e0);
  const Loop loop(p.plant, ctrl("RE"), p.delay);
  const Eigen::VectorXd g = vec({-2.6097, -5.9599});
  const NyquistReport r = analyze_nyquist(loop, g);
  EXPECT_FALSE(r.stable);
  EXPECT_FALSE(r.winding_determined);
  EXPECT_EQ(r.reason.find("Z ="), std::string::npos) << r.reason;
  const RootReport rr = closed_loop_roots(loop, g);
  EXPECT_FALSE(rr.stable);
  // Newton from the open-loop mode finds the unstable root next to it (|D/D'| residual tiny).
  ASSERT_FALSE(rr.roots.empty());
  EXPECT_GT(rr.roots[0].real(), 0.0);
  EXPECT_NEAR(rr.roots[0].imag(), 1e12, 1e3);
}

// The slow mirror image (M = 1e12, K = 1e-12: a mode at 1e-12 rad/s) keeps its mode: the axis
// tolerance is relative to the plant's own frequency unit, not to 1 rad/s.
TEST(HostileVerdicts, ModeAtPicoRadPerSecondIsAModeNotARigidBody) {
  const Problem p = parse_problem(one_dof("1e12", "1e-2", "1e-12", "0"), "slow.toml");
  const OpenLoopPoles& op = p.plant->poles();
  ASSERT_EQ(op.all.size(), 2u);
  EXPECT_NEAR(std::abs(op.all[0]), 1e-12, 1e-22);  // |s| = sqrt(K/M), to 1e-10 relative
  EXPECT_TRUE(op.imaginary_axis.empty());
  ASSERT_EQ(op.mode_frequencies.size(), 1u);
}

// The search's grid (LoopGrid, the filter every optimizer sees) judges as the exact analysis: above
// the delay-resolved band a loop whose |L| reaches 1 is not stable (the 1e12 rad/s mode with tau =
// 0.1 once asked the grid for 2.5e11 delay seeds: a hang), and a plant whose features all lie at
// 1e-12 rad/s is indented and resolved at its own scale. On random gain vectors the grid may be
// more cautious than the analysis, never less: it must not believe what the verification refuses.
TEST(HostileVerdicts, SearchGridRefusesWhatTheAnalysisRefuses) {
  struct Case {
    std::string M, C, K, delay, controller;
    Eigen::VectorXd lower, upper;
    int vectors;  // the stiff plant's exact analyses take 400000 points each: few of them
  };
  const std::vector<Case> cases = {
      {"1e-12", "1e-14", "1e12", "0.1", "RE", vec({-10, -10}), vec({10, 10}), 4},
      {"1e12", "1e-2", "1e-12", "1e11", "RE", vec({-0.03, -3e-12}), vec({0.03, 3e-12}), 40},
      {"1e12", "1e-2", "1e-12", "1e11", "PID", vec({-3e-12, -3e-24, -3}), vec({3e-12, 3e-24, 3}), 40}};
  std::mt19937_64 rng(5);
  for (const Case& c : cases) {
    const Problem p = parse_problem(one_dof(c.M, c.C, c.K, c.delay), "grid.toml");
    auto loop = std::make_shared<Loop>(p.plant, ctrl(c.controller), p.delay);
    LoopGridOptions go;
    go.lower = c.lower;
    go.upper = c.upper;
    const LoopGrid grid(loop, go);
    EXPECT_LE(grid.size(), 4 * go.max_points + 64);  // the refinement's own cap (loop_grid.cpp)
    auto ws = grid.make_workspace();
    int stable_exact = 0, stable_grid = 0;
    for (int t = 0; t < c.vectors; ++t) {
      Eigen::VectorXd g(c.lower.size());
      for (Eigen::Index k = 0; k < g.size(); ++k)
        g[k] = std::uniform_real_distribution<double>(c.lower[k], c.upper[k])(rng);
      GridAssessment a;
      grid.assess(g, ws, a);
      const NyquistReport r = analyze_nyquist(*loop, g);
      stable_exact += r.stable;
      stable_grid += a.stable;
      if (a.stable) EXPECT_TRUE(r.stable) << c.M << " " << c.controller << " " << g.transpose() << ": " << r.reason;
    }
    std::cout << c.M << " " << c.controller << ": stable by the exact analysis " << stable_exact << "/" << c.vectors
              << ", by the grid " << stable_grid << "\n";
  }
  // The gains on the stiff plant: above the resolved band |L| reaches 1 (the mode).
  const Problem p = parse_problem(one_dof("1e-12", "1e-14", "1e12", "0.1"), "stiff.toml");
  auto loop = std::make_shared<Loop>(p.plant, ctrl("RE"), p.delay);
  LoopGridOptions go;
  go.lower = vec({-10, -10});
  go.upper = vec({10, 10});
  const LoopGrid grid(loop, go);
  auto ws = grid.make_workspace();
  GridAssessment a;
  grid.assess(vec({-2.6097, -5.9599}), ws, a);
  EXPECT_FALSE(a.stable);
  EXPECT_GE(a.unresolved_gain, 1.0);
}

// The scan that bounds |L| beyond the resolved band starts below the slowest feature: with
// delay 1e300 nothing can be resolved, and no root count (once "Z = -26576") is printed.
TEST(HostileVerdicts, UndeterminedWindingPrintsNoRootCount) {
  const Problem p = parse_problem(one_dof("1.0", "0.01", "5.0", "1e300"), "delay.toml");
  const Loop loop(p.plant, ctrl("RE"), p.delay);
  const NyquistReport r = analyze_nyquist(loop, vec({-2.6097, -5.9599}));
  EXPECT_FALSE(r.stable);
  EXPECT_FALSE(r.winding_determined);
  EXPECT_EQ(r.reason.find("Z ="), std::string::npos) << r.reason;
}

TEST(HostileVerdicts, MeaninglessScalesAndEmptyPlantsAreRefused) {
  EXPECT_NE(error_of([] { parse_problem(one_dof("1.0", "0.01", "1e308", "0.1"), "big.toml"); })
                .find("outside 1e-100..1e100"),
            std::string::npos);
  // 1e40 passes the entry check but puts the mode at 1e20 rad/s, beyond kMaxPlantFrequency.
  EXPECT_NE(error_of([] { parse_problem(one_dof("1.0", "0.01", "1e40", "0.1"), "fast.toml"); }).find("beyond 1e+13"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_problem(one_dof("0.0", "0.0", "0.0", "0.1"), "zero.toml"); })
                .find("singular at every s"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_problem(one_dof("1.0", "0.01", "5.0", "0.1", "0.0"), "l0.toml"); })
                .find("sensor l is zero"),
            std::string::npos);
}

// A measured FRF on 0.01..10 rad/s of M = 1, C = 0.3, K = 900 (a mode at 30 rad/s, beyond the
// band): PID 20, 5, 0.5 is stable on the data and unstable on the matrices (abscissa +0.146).
// The verdict must say what it rests on.
TEST(HostileVerdicts, MeasuredVerdictNamesItsBandAndAssumption) {
  const fs::path d = temp_dir("frf30");
  {
    std::ofstream f(d / "frf30.csv");
    f.precision(17);
    f << "w,re,im\n";
    for (int i = 0; i < 2000; ++i) {
      const double w = std::pow(10.0, -2.0 + 3.0 * i / 1999.0);
      const cplx h = 1.0 / cplx(900.0 - w * w, 0.3 * w);
      f << w << "," << h.real() << "," << h.imag() << "\n";
    }
  }
  const Problem meas = parse_problem("delay = 0.1\n[plant]\ntype = \"measured\"\nfrf = \"frf30.csv\"\nrhp_poles = 0\n",
                                     "meas30.toml", d.string());
  const Eigen::VectorXd g = vec({20.0, 5.0, 0.5});
  const NyquistReport r = analyze_nyquist(Loop(meas.plant, ctrl("PID"), 0.1), g);
  ASSERT_TRUE(r.stable) << r.reason;
  EXPECT_EQ(r.verdict_scope, measured_band_scope(0.01, 10.0, r.min_distance));
  EXPECT_NE(r.verdict_scope.find("within the measured band [0.01, 10] rad/s, assuming |L| stays below"),
            std::string::npos)
      << r.verdict_scope;
  const Problem mat = parse_problem(one_dof("1.0", "0.3", "900.0", "0.1"), "mat30.toml");
  const Loop ml(mat.plant, ctrl("PID"), 0.1);
  EXPECT_FALSE(analyze_nyquist(ml, g).stable);
  EXPECT_TRUE(analyze_nyquist(ml, g).verdict_scope.empty());  // matrices: exact everywhere
  EXPECT_NEAR(closed_loop_roots(ml, g).spectral_abscissa, 0.146389, 1e-5);  // Newton-polished, 1e-12
  fs::remove_all(d);
}

// Chains (tridiagonal, Rayleigh damping) take the banded path: the poles and H(s) b must agree
// with the dense QZ and the dense LU solve.
TEST(HostileMemory, TridiagonalChainAgreesWithDenseSolution) {
  const Problem p = parse_problem(
      "delay = 0.05\n[plant]\ntype = \"chain\"\nn = 20\nmass = 1.0\nstiffness = 100.0\nalpha = 0.001\nbeta = 0.01\n",
      "chain.toml");
  const auto* mp = dynamic_cast<const MatrixPlant*>(p.plant.get());
  ASSERT_NE(mp, nullptr);
  const auto& d = mp->data();
  std::vector<cplx> dense = quadratic_eigenvalues(d.M, d.C, d.K);
  const std::vector<cplx>& fast = mp->poles().all;
  ASSERT_EQ(dense.size(), fast.size());
  auto key = [](cplx a, cplx b) { return a.imag() != b.imag() ? a.imag() < b.imag() : a.real() < b.real(); };
  std::vector<cplx> f2 = fast;
  std::sort(dense.begin(), dense.end(), key);
  std::sort(f2.begin(), f2.end(), key);
  // Both are backward stable on a matrix of norm ~400: 1e-9 absolute on |s| <= 20.
  for (size_t i = 0; i < dense.size(); ++i) EXPECT_NEAR(std::abs(dense[i] - f2[i]), 0.0, 1e-9) << i;
  for (double w : {0.3, 7.0, 19.9}) {
    const cplx s(0.0, w);
    const Eigen::VectorXcd ref =
        ((d.M.cast<cplx>() * s + d.C.cast<cplx>()) * s + d.K.cast<cplx>()).partialPivLu().solve(d.b.cast<cplx>());
    EXPECT_LE((mp->receptance_column(s) - ref).norm(), 1e-10 * ref.norm()) << w;  // both pivoted solves
  }
}

// The chain's closed-loop roots are polished by Newton on the factorised determinant with banded
// solves (O(n) per step); the same plant with its DOFs shuffled is no longer tridiagonal and takes
// the dense (n + nc + 1)-square LU. Both must find the same roots (the shuffle changes nothing
// but the order of the equations): every reported root of one within 1e-8 relative of one of the
// other (Newton converges to ~1e-13 relative; 1e-8 leaves room for ill-conditioned clusters).
TEST(HostileMemory, ChainRootsByBandedNewtonAgreeWithTheDenseNewton) {
  const Problem p = load_problem("chain_20");
  const auto* mp = dynamic_cast<const MatrixPlant*>(p.plant.get());
  ASSERT_NE(mp, nullptr);
  Eigen::PermutationMatrix<Eigen::Dynamic> P;
  const auto shuffled = testing_support::shuffled_plant(*mp, 3, P);
  for (const char* c : {"PID", "PIDA"}) {
    const Eigen::VectorXd g = std::string(c) == "PID" ? vec({1.0, 0.1, 1.0}) : vec({1.0, 0.1, 1.0, 0.3});
    const RootReport banded = closed_loop_roots(Loop(p.plant, ctrl(c), p.delay), g);
    const RootReport dense = closed_loop_roots(Loop(shuffled, ctrl(c), p.delay), g);
    EXPECT_EQ(banded.stable, dense.stable) << c;
    ASSERT_EQ(banded.roots.size(), dense.roots.size()) << c;
    for (const cplx& r : banded.roots) {
      double nearest = std::numeric_limits<double>::infinity();
      for (const cplx& t : dense.roots) nearest = std::min(nearest, std::abs(r - t));
      EXPECT_LE(nearest, 1e-8 * std::max(1.0, std::abs(r))) << c << " root " << r;
    }
    EXPECT_NEAR(banded.spectral_abscissa, dense.spectral_abscissa, 1e-8) << c;
  }
}

TEST(HostileMemory, SimulationSizesAreBoundedBeforeAllocating) {
  const Problem base = load_problem("mass_spring_1dof");
  for (double tau : {1e7, 5e7}) {
    const Loop loop(base.plant, ctrl("RE"), tau);
    SimulationOptions o = simulation_options_for(base, Scenario::Regulation);
    const std::string e = error_of([&] { Simulator s(loop, o); });
    EXPECT_NE(e.find("more than the limit of 20000000"), std::string::npos) << e;
  }
  const Loop loop(base.plant, ctrl("RE"), base.delay);
  SimulationOptions o = simulation_options_for(base, Scenario::Regulation);
  o.horizon = 1e300;
  const std::string e = error_of([&] { Simulator s(loop, o); });
  EXPECT_NE(e.find("the horizon 1e+300 s needs"), std::string::npos) << e;
  EXPECT_EQ(e.find("-9223372036854775808"), std::string::npos) << e;
}

TEST(HostileFiles, NonRegularFilesAreRefusedBeforeOpening) {
  const fs::path d = temp_dir("fifo");
  const fs::path fifo = d / "x.so";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(error_of([&] { load_plugin(fifo.string()); }).find("is not a regular file"), std::string::npos);
  const fs::path csv_fifo = d / "frf.csv";
  ASSERT_EQ(mkfifo(csv_fifo.c_str(), 0600), 0);
  EXPECT_NE(error_of([&] { MeasuredPlant::read_csv(csv_fifo.string()); }).find("is not a regular file"),
            std::string::npos);
  fs::create_directories(d / "folder.csv");
  EXPECT_NE(error_of([&] { MeasuredPlant::read_csv((d / "folder.csv").string()); }).find("is a folder"),
            std::string::npos);
  // A dangling symlink in a plugin folder is named as such (not "cannot list folder").
  const fs::path plugdir = d / "plugins";
  fs::create_directories(plugdir);
  fs::create_symlink(d / "missing.so", plugdir / "gone.so");
  setenv("RECEPTUNE_PLUGIN_PATH", plugdir.c_str(), 1);
  const std::string e = error_of([] { load_plugins_from_environment(); });
  unsetenv("RECEPTUNE_PLUGIN_PATH");
  EXPECT_NE(e.find("gone.so' is a dangling symbolic link"), std::string::npos) << e;
  fs::remove_all(d);
}

TEST(HostileSilentAcceptance, UnknownStructureNamesAreRefused) {
  const std::string plant = one_dof("1.0", "0.01", "5.0", "0.1");
  EXPECT_NE(error_of([&] { parse_problem(plant + "[bounds.FOO]\nlower = [0]\nupper = [1]\n", "t.toml"); })
                .find("[bounds.FOO] controller 'FOO' is not a registered structure"),
            std::string::npos);
  EXPECT_NE(error_of([&] { parse_problem(plant + "[[published]]\ncontroller = \"XYZ\"\ngains = [1]\n", "t.toml"); })
                .find("controller 'XYZ' is not a registered structure"),
            std::string::npos);
}

TEST(HostileSilentAcceptance, NamesUsedInPathsArePlain) {
  const std::string plant = one_dof("1.0", "0.01", "5.0", "0.1");
  EXPECT_NE(error_of([&] { parse_problem("name = \"../../../x\"\n" + plant, "t.toml"); }).find("must be a plain name"),
            std::string::npos);
  EXPECT_EQ(parse_problem("name = \"beam-2.v1\"\n" + plant, "t.toml").name, "beam-2.v1");
  EXPECT_EQ(path_safe_name("../../../x"), "_._.._.._x");
  EXPECT_EQ(path_safe_name(""), "unnamed");
  EXPECT_TRUE(is_path_safe_name(path_safe_name("a/b\\c\n..")));
}

TEST(HostileMessages, NoiseFigureWithoutCrossoverSaysSo) {
  // A tiny PID on the 1-DOF plant: |L| < 1 everywhere (asserted), so the filter frequency is the
  // |L| peak, and the note must not call it a gain crossover.
  const Problem p = load_problem("mass_spring_1dof");
  const Loop loop(p.plant, ctrl("PID"), p.delay);
  const Eigen::VectorXd g = vec({0.001, 0.0, 0.0001});  // no integrator: |L(0)| = kp / K
  const NyquistReport r = analyze_nyquist(loop, g);
  ASSERT_TRUE(r.phase_margins_deg.empty());
  const ExactClosedLoopGains cg = exact_closed_loop_gains(loop, g, r, 10.0);
  EXPECT_NE(cg.noise_assumption.find("no gain crossover"), std::string::npos) << cg.noise_assumption;
  EXPECT_EQ(cg.noise_assumption.find("wc = gain crossover"), std::string::npos) << cg.noise_assumption;
}

TEST(HostileMemory, ListingProblemsDoesNotBuildPlants) {
  const fs::path d = temp_dir("list");
  // A chain of 5000 masses: building it means 5000 x 5000 matrices; the summary only reads n.
  std::ofstream(d / "big_chain.toml")
      << "delay = 0.05\n[plant]\ntype = \"chain\"\nn = 5000\nmass = 1.0\nstiffness = 100.0\nalpha = 0\nbeta = 0.01\n";
  const ProblemSummary s = summarize_problem((d / "big_chain.toml").string());
  EXPECT_EQ(s.dofs, 5000);
  EXPECT_EQ(s.delay, 0.05);
  fs::remove_all(d);
}
