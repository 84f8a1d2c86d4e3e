// Problem files (docs/problem-format.md): every bundled problem loads and holds the numbers of
// problems.md; every defect gets one line naming the file and the defect.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <unistd.h>

#include <receptune/error.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/measured_plant.hpp>
#include <receptune/problem.hpp>
#include <receptune/registry.hpp>

using namespace receptune;
namespace fs = std::filesystem;

namespace {

const std::vector<std::string> kReferenceProblems = {
    "mass_spring_1dof",        "three_dof_tau07", "two_dof_colocated_tau5", "two_dof_noncolocated_tau5",
    "unstable_two_dof_tau05",  "two_dof_tau5",    "two_dof_tau05",          "chain_2",
    "chain_5",                 "chain_10",        "chain_20",               "chain_50",
    "chain_100",               "chain_200",       "mass_spring_1dof_measured"};

const MatrixPlantData& matrices(const Problem& p) {
  const auto* mp = dynamic_cast<const MatrixPlant*>(p.plant.get());
  if (!mp) throw std::logic_error(p.name + " is not a matrix plant");
  return mp->data();
}

const PublishedDesign& published(const Problem& p, const std::string& controller, const std::string& label) {
  for (const PublishedDesign& d : p.published)
    if (d.controller == controller && d.label == label) return d;
  throw std::logic_error(p.name + " has no published " + controller + " " + label);
}

// Replaces one occurrence of `from` (which must be present: a typo in a test must not pass).
std::string edit(const std::string& text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  if (at == std::string::npos) throw std::logic_error("test edit: '" + from + "' not in the base text");
  return text.substr(0, at) + to + text.substr(at + from.size());
}

std::string error_of(const std::string& text, const std::string& base_dir = ".") {
  try {
    parse_problem(text, "bad.toml", base_dir);
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// Sets an environment variable for the lifetime of the object.
struct ScopedEnv {
  std::string name;
  std::optional<std::string> old;
  ScopedEnv(std::string n, const std::string& value) : name(std::move(n)) {
    if (const char* v = std::getenv(name.c_str())) old = v;
    setenv(name.c_str(), value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (old) setenv(name.c_str(), old->c_str(), 1);
    else unsetenv(name.c_str());
  }
};

fs::path temp_dir(const std::string& tag) {
  fs::path d = fs::temp_directory_path() / ("receptune_test_problem_" + tag + "_" + std::to_string(getpid()));
  fs::create_directories(d);
  return d;
}

void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

// A valid 2-DOF problem (two_dof_tau05 of problems.md); each error case edits one thing.
const std::string kBase = R"(delay = 0.5
ms = 1.6667
x0 = [1.0, 0.0]

[plant]
type = "matrices"
M = [[1.0, 0.0], [0.0, 1.0]]
C = [[1.0, -0.9], [-0.9, 1.0]]
K = [[3.0, -2.0], [-2.0, 3.0]]
b = [0.0, 1.0]
l = [0.0, 1.0]

[[published]]
controller = "PID"
label = "thesis-2"
gains = [1.7283, 1.0606, 1.9955]

[bounds.PID]
lower = [-5.0, 0.0, 0.0]
upper = [10.0, 5.0, 10.0]
)";

const std::string kMeasuredPlant = "[plant]\ntype = \"measured\"\nfrf = \"x.csv\"\n";
const std::string kChainPlant = "[plant]\ntype = \"chain\"\nn = 2\nmass = 1.0\nstiffness = 100.0\nalpha = 0.002\nbeta = 0.01\n";

std::string with_plant(const std::string& plant) {
  const auto from = kBase.find("[plant]"), to = kBase.find("[[published]]");
  return kBase.substr(0, from) + plant + "\n" + kBase.substr(to);
}

}  // namespace

TEST(BundledProblems, AllReferenceNamesAreBundled) {
  const std::vector<std::string> names = bundled_problem_names();
  const std::set<std::string> have(names.begin(), names.end());
  for (const std::string& n : kReferenceProblems) {
    EXPECT_TRUE(have.count(n)) << n;
    EXPECT_NE(find_bundled_problem(n), "") << n;
  }
  EXPECT_EQ(find_bundled_problem("no_such_problem"), "");
}

// Every bundled problem loads, its published gains have the structure's gain count, and each lies
// inside that structure's search box by at least 5% of the box width (so that a search can find
// it and a move past it in any direction stays inside). PIDA boxes contain the PID designs with ka = 0.
TEST(BundledProblems, EveryProblemLoadsAndContainsItsPublishedGains) {
  for (const std::string& name : bundled_problem_names()) {
    SCOPED_TRACE(name);
    const Problem p = load_problem(name);
    EXPECT_EQ(p.name, name);
    ASSERT_TRUE(p.plant);
    const int n = p.plant->dofs();
    EXPECT_GE(p.delay, 0.0);
    EXPECT_GT(p.ms, 1.0);
    if (p.x0.size() > 0) {
      EXPECT_EQ(p.x0.size(), n);
      EXPECT_EQ(p.v0.size(), n);
    }
    for (const auto& [controller, box] : p.bounds) {
      ASSERT_TRUE(controller_registry().contains(controller)) << controller;
      EXPECT_EQ(static_cast<int>(box.lower.size()), controller_registry().create(controller)->parameter_count(n));
    }
    for (const PublishedDesign& d : p.published) {
      SCOPED_TRACE(d.controller + " " + d.label);
      ASSERT_TRUE(controller_registry().contains(d.controller));
      EXPECT_EQ(static_cast<int>(d.gains.size()), controller_registry().create(d.controller)->parameter_count(n));
      std::vector<std::pair<std::string, std::vector<double>>> checks = {{d.controller, d.gains}};
      if (d.controller == "PID") {
        std::vector<double> pida = d.gains;
        pida.push_back(0.0);
        checks.push_back({"PIDA", pida});
      }
      for (const auto& [controller, gains] : checks) {
        ASSERT_TRUE(p.bounds.count(controller)) << "no [bounds." << controller << "]";
        const GainBounds& box = p.bounds.at(controller);
        ASSERT_EQ(box.lower.size(), gains.size());
        for (std::size_t i = 0; i < gains.size(); ++i) {
          const double margin = 0.05 * (box.upper[i] - box.lower[i]);
          EXPECT_GE(gains[i], box.lower[i] + margin) << controller << " gain " << i + 1;
          EXPECT_LE(gains[i], box.upper[i] - margin) << controller << " gain " << i + 1;
        }
      }
    }
  }
}

TEST(BundledProblems, MassSpringHoldsProblemsMdNumbers) {
  const Problem p = load_problem("mass_spring_1dof");
  const MatrixPlantData& d = matrices(p);
  EXPECT_EQ(d.M(0, 0), 1.0);
  EXPECT_EQ(d.C(0, 0), 0.01);
  EXPECT_EQ(d.K(0, 0), 5.0);
  EXPECT_EQ(d.b(0), 1.0);
  EXPECT_EQ(d.l(0), 1.0);
  EXPECT_EQ(p.delay, 0.1);
  EXPECT_EQ(p.ms, 1.66);
  EXPECT_EQ(p.x0(0), 0.3);
  EXPECT_EQ(p.v0(0), 0.0);
  EXPECT_EQ(p.regulation_horizon, 5.0);
  EXPECT_EQ(p.tracking_horizon, 100.0);
  ASSERT_EQ(p.published.size(), 7u);
  const PublishedDesign& re_f1 = published(p, "RE", "F1");
  EXPECT_EQ(re_f1.gains, (std::vector<double>{-2.6097, -5.9599}));
  EXPECT_EQ(re_f1.gain_margin_db, 14.3);
  EXPECT_EQ(published(p, "RE", "F2").gain_margin_db, 10.2);
  EXPECT_EQ(published(p, "RD", "F1").gains, (std::vector<double>{-0.0057, 0.0015}));
  EXPECT_EQ(published(p, "RD", "F1").gain_margin_db, 44.7);
  EXPECT_EQ(published(p, "RD", "F2").gains, (std::vector<double>{-0.3656, -4.1493}));
  EXPECT_EQ(published(p, "RD", "F2").gain_margin_db, 8.0);
  EXPECT_EQ(published(p, "PID", "thesis-3").gains, (std::vector<double>{2.9222, 5.4647, 3.6449}));
  EXPECT_FALSE(published(p, "PID", "thesis-3").gain_margin_db.has_value());
  // The mode of problems.md: sigma = c / 2 = 0.005, wd = sqrt(5 - sigma^2), zeta = sigma / sqrt(5).
  const OpenLoopPoles& poles = p.plant->poles();
  EXPECT_EQ(poles.rhp_count, 0);
  ASSERT_EQ(poles.all.size(), 2u);
  for (const cplx& s : poles.all) {
    EXPECT_NEAR(s.real(), -0.005, 1e-12);
    EXPECT_NEAR(std::abs(s.imag()), std::sqrt(5.0 - 0.005 * 0.005), 1e-12);
  }
  EXPECT_EQ(p.design_options.at("formulation"), "F5");
}

TEST(BundledProblems, ThreeDofHoldsProblemsMdNumbers) {
  const Problem p = load_problem("three_dof_tau07");
  const MatrixPlantData& d = matrices(p);
  Eigen::Matrix3d K;
  K << 1500, -500, 0, -500, 600, -100, 0, -100, 100;
  EXPECT_EQ(d.M, 10.0 * Eigen::Matrix3d::Identity());
  EXPECT_EQ(d.C, Eigen::Vector3d(5, 2.5, 0.5).asDiagonal().toDenseMatrix());
  EXPECT_EQ(d.K, K);
  EXPECT_EQ(d.b, Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(p.delay, 0.7);
  EXPECT_EQ(p.ms, 2.0);
  EXPECT_EQ(p.x0, Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(p.v0, Eigen::Vector3d::Zero());
  // Parameter order f1..f3, g1..g3.
  EXPECT_EQ(published(p, "RE", "F2").gains, (std::vector<double>{0.0147, 6.9622, 6.432, 3.0064, -3.9902, 8.8771}));
  EXPECT_EQ(published(p, "RD", "F2").gains, (std::vector<double>{0.9339, 1.9985, 0.7368, 1.1439, 1.1929, -1.0453}));
}

// Open-loop facts of problems.md as an independent check of the transcribed matrices.
TEST(BundledProblems, OpenLoopPolesMatchProblemsMd) {
  const Problem unstable = load_problem("unstable_two_dof_tau05");
  EXPECT_EQ(unstable.plant->poles().rhp_count, 2);
  int near_published = 0;
  for (const cplx& s : unstable.plant->poles().all)
    if (s.real() > 0) {
      // "about 0.0039 +- 0.90j": the printed digits.
      EXPECT_NEAR(s.real(), 0.0039, 5e-5);
      EXPECT_NEAR(std::abs(s.imag()), 0.90, 5e-3);
      ++near_published;
    }
  EXPECT_EQ(near_published, 2);
  EXPECT_EQ(matrices(unstable).K(1, 0), -4.0);  // the circulatory (non-symmetric) entry
  EXPECT_EQ(unstable.published.at(0).gains, (std::vector<double>{-4.4787, -3.3738, -11.1194}));

  // Exact singular C: the in-phase mode x1 = x2 has M s^2 + K = 0 with K [1, 1] = [1, 1], so s = +-j.
  const Problem colocated = load_problem("two_dof_colocated_tau5");
  EXPECT_EQ(colocated.plant->poles().rhp_count, 0);
  ASSERT_EQ(colocated.plant->poles().imaginary_axis.size(), 1u);
  EXPECT_NEAR(colocated.plant->poles().imaginary_axis[0], 1.0, 1e-9);
  EXPECT_EQ(matrices(colocated).l, Eigen::Vector2d(1, 0));
  EXPECT_EQ(matrices(load_problem("two_dof_noncolocated_tau5")).l, Eigen::Vector2d(0, 1));

  for (const char* name : {"two_dof_tau5", "two_dof_tau05", "two_dof_noncolocated_tau5", "three_dof_tau07"}) {
    const Problem p = load_problem(name);
    EXPECT_EQ(p.plant->poles().rhp_count, 0) << name;
  }
  EXPECT_TRUE(load_problem("two_dof_tau5").plant->poles().imaginary_axis.empty());
  EXPECT_EQ(matrices(load_problem("two_dof_tau5")).C(0, 1), -0.9999);
  EXPECT_EQ(matrices(load_problem("two_dof_tau05")).C(0, 1), -0.9);
}

// The thesis's perturbed variant of two_dof_colocated_tau5 is one edit away: no axis pole left.
TEST(ParseProblem, PerturbedColocatedVariant) {
  const Problem exact = load_problem("two_dof_colocated_tau5");
  std::ifstream in(exact.source_path);
  std::stringstream text;
  text << in.rdbuf();
  const std::string perturbed = edit(text.str(), "C = [[1.0, -1.0], [-1.0, 1.0]]", "C = [[1.0, -0.9999], [-0.9999, 1.0]]");
  const Problem p = parse_problem(perturbed, "perturbed.toml");
  EXPECT_EQ(p.name, "perturbed");
  EXPECT_TRUE(p.plant->poles().imaginary_axis.empty());
  EXPECT_EQ(p.plant->poles().rhp_count, 0);
  EXPECT_EQ(p.published.size(), exact.published.size());
}

// chain_n: K tridiagonal (2k, -k; k at the free end), whose undamped frequencies are known in
// closed form: w_r = 2 sqrt(k/m) sin((2r - 1) pi / (2 (2n + 1))), r = 1..n (fixed-free chain).
TEST(BundledProblems, ChainMatchesClosedForm) {
  for (int n : {2, 5, 10, 20, 50, 100, 200}) {
    SCOPED_TRACE(n);
    const Problem p = load_problem("chain_" + std::to_string(n));
    const MatrixPlantData& d = matrices(p);
    ASSERT_EQ(d.M.rows(), n);
    EXPECT_EQ(p.delay, 0.05);
    EXPECT_EQ(p.ms, 1.7);
    EXPECT_EQ(d.b, Eigen::VectorXd::Unit(n, n - 1));
    EXPECT_EQ(d.l, d.b);
    EXPECT_EQ(p.x0, d.b);  // default regulation: free end displaced by 1
    EXPECT_EQ(p.v0, Eigen::VectorXd::Zero(n));
    EXPECT_TRUE(d.C.isApprox(0.002 * d.K + 0.01 * d.M, 1e-15));
    if (n > 50) continue;  // the eigen-decomposition check below is enough on the small ones
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(d.K);  // M = I
    const double pi = std::acos(-1.0);
    for (int r = 1; r <= n; ++r) {
      const double w = 2.0 * 10.0 * std::sin((2 * r - 1) * pi / (2.0 * (2 * n + 1)));
      EXPECT_NEAR(std::sqrt(es.eigenvalues()(r - 1)), w, 1e-10 * 20.0) << "mode " << r;
    }
  }
}

TEST(BundledProblems, MeasuredExampleUsesItsCsvNextToTheFile) {
  const Problem p = load_problem("mass_spring_1dof_measured");
  const auto* mp = dynamic_cast<const MeasuredPlant*>(p.plant.get());
  ASSERT_NE(mp, nullptr);
  EXPECT_TRUE(mp->has_state_column());
  EXPECT_EQ(mp->poles().rhp_count, 0);
  EXPECT_EQ(mp->min_frequency(), 0.01);
  EXPECT_EQ(mp->max_frequency(), 100.0);
  // At a sample the data is exact to its 13 printed digits: H(j w) = 1 / (5 - w^2 + 0.01 j w).
  const double w = mp->frequencies()[1234];
  const cplx exact = 1.0 / cplx(5.0 - w * w, 0.01 * w);
  EXPECT_LT(std::abs(mp->output_receptance(cplx(0, w)) - exact) / std::abs(exact), 1e-11);
  EXPECT_EQ(p.published.size(), 7u);
  EXPECT_EQ(p.ms, 1.66);
}

TEST(LoadProblem, PathNameAndTomlSuffixAllWork) {
  const std::string path = find_bundled_problem("two_dof_tau05");
  ASSERT_NE(path, "");
  EXPECT_EQ(load_problem(path).name, "two_dof_tau05");
  EXPECT_EQ(load_problem(path).source_path, path);
  EXPECT_EQ(load_problem("two_dof_tau05.toml").name, "two_dof_tau05");
}

TEST(LoadProblem, ProblemPathEnvironmentComesFirst) {
  const fs::path dir = temp_dir("env");
  write(dir / "mass_spring_1dof.toml", edit(kBase, "delay = 0.5", "delay = 0.25"));
  write(dir / "my_own.toml", kBase);
  {
    ScopedEnv env("RECEPTUNE_PROBLEM_PATH", "/nonexistent_dir::" + dir.string());
    EXPECT_EQ(load_problem("mass_spring_1dof").delay, 0.25);
    EXPECT_EQ(load_problem("my_own").delay, 0.5);
    const std::vector<std::string> names = bundled_problem_names();
    EXPECT_TRUE(std::count(names.begin(), names.end(), "my_own"));
    EXPECT_EQ(std::count(names.begin(), names.end(), "mass_spring_1dof"), 1);
  }
  EXPECT_EQ(load_problem("mass_spring_1dof").delay, 0.1);
  fs::remove_all(dir);
}

TEST(LoadProblem, MissingFileNamesIt) {
  try {
    load_problem("no_such_problem");
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("cannot open problem file 'no_such_problem'", 0), 0u) << m;
    EXPECT_NE(m.find("mass_spring_1dof"), std::string::npos) << "should list the bundled names: " << m;
    EXPECT_EQ(m.find('\n'), std::string::npos);
  }
  try {
    load_problem("/nonexistent/dir/p.toml");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "cannot open problem file '/nonexistent/dir/p.toml'");
  }
}

TEST(ParseProblem, BaseTextIsValid) {
  const Problem p = parse_problem(kBase, "base.toml");
  EXPECT_EQ(p.name, "base");
  EXPECT_EQ(p.source_path, "base.toml");
  EXPECT_EQ(p.plant->dofs(), 2);
  EXPECT_EQ(p.v0, Eigen::Vector2d::Zero());  // defaults to zeros when x0 is given
  EXPECT_EQ(p.regulation_horizon, 100.0);   // documented defaults
  EXPECT_EQ(p.bounds.at("PID").upper, (std::vector<double>{10.0, 5.0, 10.0}));
  EXPECT_NO_THROW(parse_problem(with_plant(kChainPlant), "chain.toml"));
}

TEST(ParseProblem, DefaultsWhenOptionalKeysAreAbsent) {
  std::string text = edit(kBase, "x0 = [1.0, 0.0]\n", "");
  text = edit(text, "ms = 1.6667\n", "");
  text = edit(text, "l = [0.0, 1.0]\n", "");
  text = edit(text, "C = [[1.0, -0.9], [-0.9, 1.0]]\n", "");
  const Problem p = parse_problem(text, "defaults.toml");
  EXPECT_EQ(p.ms, 2.0);
  EXPECT_EQ(p.x0.size(), 0);  // no regulation scenario
  EXPECT_EQ(p.v0.size(), 0);
  EXPECT_EQ(matrices(p).l, matrices(p).b);  // colocated by default
  EXPECT_TRUE(matrices(p).C.isZero());      // undamped by default
}

TEST(ParseProblem, DesignOptionsAreKeptAsText) {
  const std::string text = kBase + R"(
[design]
formulation = "F5"
budget = 20000
alpha = 0.1
verbose = true
seeds = [1, 2, 3]
[design.ga]
population = 50
)";
  const Problem p = parse_problem(text, "design.toml");
  const std::map<std::string, std::string> expected = {{"formulation", "F5"}, {"budget", "20000"},
                                                       {"alpha", "0.1"},      {"verbose", "true"},
                                                       {"seeds", "1,2,3"},    {"ga.population", "50"}};
  EXPECT_EQ(p.design_options, expected);
}

TEST(ParseProblem, ScalarBoundsApplyToEveryGain) {
  const std::string text = with_plant(kChainPlant) + "[bounds.RE]\nlower = -3\nupper = 4.5\n";
  const Problem p = parse_problem(text, "scalar.toml");
  EXPECT_EQ(p.bounds.at("RE").lower, std::vector<double>(4, -3.0));
  EXPECT_EQ(p.bounds.at("RE").upper, std::vector<double>(4, 4.5));
}

TEST(ParseProblem, MeasuredFrfIsRelativeToTheProblemFolder) {
  const fs::path dir = temp_dir("measured");
  write(dir / "x.csv", "w,re,im\n1,0.5,-0.1\n2,0.25,-0.2\n");
  // Output data has one "DOF" (the scalar l H b), so a 2-DOF x0 would be refused: drop it.
  const std::string text =
      edit(with_plant(kMeasuredPlant + "rhp_poles = 1\nimaginary_axis_poles = [0]\n"), "x0 = [1.0, 0.0]\n", "");
  const Problem p = parse_problem(text, "m.toml", dir.string());
  EXPECT_EQ(p.plant->poles().rhp_count, 1);
  EXPECT_EQ(p.plant->poles().imaginary_axis, std::vector<double>{0.0});
  EXPECT_FALSE(p.plant->has_state_column());  // one column pair, no l: output data
  EXPECT_EQ(p.plant->output_receptance(cplx(0, 2)), cplx(0.25, -0.2));
  fs::remove_all(dir);
}

// Each defect: one line, starting with the file name, naming the defect.
struct BadCase {
  const char* name;
  std::string text;
  std::string message;
};

class ParseProblemErrors : public ::testing::TestWithParam<BadCase> {};

TEST_P(ParseProblemErrors, OneLineNamingFileAndDefect) {
  const std::string m = error_of(GetParam().text);
  EXPECT_EQ(m.rfind("bad.toml", 0), 0u) << m;
  EXPECT_NE(m.find(GetParam().message), std::string::npos) << "got: " << m;
  EXPECT_EQ(m.find('\n'), std::string::npos) << m;
}

const std::string kK = "K = [[3.0, -2.0], [-2.0, 3.0]]";
const std::string kBounds = "lower = [-5.0, 0.0, 0.0]\nupper = [10.0, 5.0, 10.0]";

INSTANTIATE_TEST_SUITE_P(
    Defects, ParseProblemErrors,
    ::testing::Values(
        BadCase{"K_wrong_size", edit(kBase, kK, "K = [[3.0, -2.0], [-2.0, 3.0], [0.0, 1.0]]"),
                "bad.toml: [plant] K is 3x2, expected 2x2"},
        BadCase{"K_ragged", edit(kBase, kK, "K = [[3.0, -2.0], [-2.0]]"), "[plant] K row 2 has 1 entries, expected 2"},
        BadCase{"M_not_square", edit(kBase, "M = [[1.0, 0.0], [0.0, 1.0]]", "M = [[1.0, 0.0]]"),
                "[plant] M is 1x2, expected square"},
        BadCase{"K_nan", edit(kBase, kK, "K = [[3.0, -2.0], [-2.0, nan]]"), "[plant] K row 2, column 2 = nan is not finite"},
        BadCase{"C_text", edit(kBase, "C = [[1.0, -0.9]", "C = [[1.0, \"x\"]"), "[plant] C row 1, column 2 is not a number"},
        BadCase{"M_missing", edit(kBase, "M = [[1.0, 0.0], [0.0, 1.0]]\n", ""), "[plant] missing M"},
        BadCase{"b_size", edit(kBase, "b = [0.0, 1.0]", "b = [0.0, 1.0, 0.0]"), "[plant] b has 3 entries, expected 2"},
        BadCase{"l_size", edit(kBase, "l = [0.0, 1.0]", "l = [1.0]"), "[plant] l has 1 entries, expected 2"},
        BadCase{"b_zero", edit(kBase, "b = [0.0, 1.0]", "b = [0.0, 0.0]"), "[plant] actuator b is zero"},
        BadCase{"plant_key_typo", edit(kBase, "b = [0.0, 1.0]", "B = [0.0, 1.0]"), "[plant] unknown key 'B'"},
        BadCase{"plant_type", edit(kBase, "type = \"matrices\"", "type = \"modal\""), "[plant] type = \"modal\" is unknown"},
        BadCase{"plant_missing", "delay = 1.0\nms = 2.0\n", "bad.toml: missing [plant] table"},
        BadCase{"delay_negative", edit(kBase, "delay = 0.5", "delay = -0.5"), "bad.toml: delay = -0.5 must be >= 0"},
        BadCase{"delay_infinite", edit(kBase, "delay = 0.5", "delay = inf"), "bad.toml: delay = inf is not finite"},
        BadCase{"delay_missing", edit(kBase, "delay = 0.5\n", ""), "bad.toml: missing delay"},
        BadCase{"ms_one", edit(kBase, "ms = 1.6667", "ms = 1.0"), "bad.toml: ms = 1 must be > 1"},
        BadCase{"ms_below_one", edit(kBase, "ms = 1.6667", "ms = 0.5"), "bad.toml: ms = 0.5 must be > 1"},
        BadCase{"top_key_typo", edit(kBase, "ms = 1.6667", "ms = 1.6667\ndealy = 3"), "bad.toml: unknown key 'dealy'"},
        BadCase{"x0_size", edit(kBase, "x0 = [1.0, 0.0]", "x0 = [1.0]"), "bad.toml: x0 has 1 entries, expected 2"},
        BadCase{"v0_size", edit(kBase, "x0 = [1.0, 0.0]", "x0 = [1.0, 0.0]\nv0 = [0, 0, 0]"),
                "bad.toml: v0 has 3 entries, expected 2"},
        BadCase{"horizon_zero", edit(kBase, "ms = 1.6667", "ms = 1.6667\nregulation_horizon = 0"),
                "bad.toml: regulation_horizon = 0 must be > 0"},
        BadCase{"published_gain_count", edit(kBase, "gains = [1.7283, 1.0606, 1.9955]", "gains = [1.7283, 1.0606]"),
                "[[published]] #1 (PID thesis-2): gains has 2 entries, expected 3 for PID on 2 DOF"},
        BadCase{"published_nan", edit(kBase, "gains = [1.7283, 1.0606, 1.9955]", "gains = [1.7283, nan, 1.9955]"),
                "[[published]] #1 (PID thesis-2): gains entry 2 = nan is not finite"},
        BadCase{"published_no_controller", edit(kBase, "controller = \"PID\"\n", ""),
                "[[published]] #1: missing controller"},
        BadCase{"published_margin_text", edit(kBase, "label = \"thesis-2\"", "label = \"thesis-2\"\ngain_margin_db = \"big\""),
                "gain_margin_db is not a number"},
        BadCase{"bounds_empty_interval", edit(kBase, kBounds, "lower = [-5.0, 0.0, 0.0]\nupper = [10.0, 0.0, 10.0]"),
                "[bounds.PID] entry 2: lower = 0 must be below upper = 0"},
        BadCase{"bounds_sizes_differ", edit(kBase, kBounds, "lower = [-5.0, 0.0, 0.0]\nupper = [10.0, 5.0]"),
                "[bounds.PID] lower has 3 entries but upper has 2"},
        BadCase{"bounds_gain_count", edit(kBase, kBounds, "lower = [-5.0, 0.0]\nupper = [10.0, 5.0]"),
                "[bounds.PID] has 2 entries, expected 3 for PID on 2 DOF"},
        BadCase{"bounds_infinite", edit(kBase, kBounds, "lower = [-5.0, 0.0, 0.0]\nupper = [10.0, inf, 10.0]"),
                "[bounds.PID] upper entry 2 = inf is not finite"},
        BadCase{"syntax", edit(kBase, "M = [[1.0, 0.0], [0.0, 1.0]]", "M = [[1.0, 0.0], [0.0, 1.0]"),
                "TOML syntax error"},
        BadCase{"measured_no_rhp_poles", with_plant(kMeasuredPlant), "[plant] missing rhp_poles"},
        BadCase{"measured_negative_rhp_poles", with_plant(kMeasuredPlant + "rhp_poles = -1\n"),
                "[plant] rhp_poles = -1 must be >= 0"},
        BadCase{"measured_fractional_rhp_poles", with_plant(kMeasuredPlant + "rhp_poles = 1.5\n"),
                "[plant] rhp_poles must be an integer"},
        BadCase{"measured_missing_csv", with_plant(kMeasuredPlant + "rhp_poles = 0\n"), "[plant] cannot open FRF file"},
        BadCase{"chain_zero_masses", with_plant(edit(kChainPlant, "n = 2", "n = 0")),
                "[plant] n = 0 must be between 1 and 5000"},
        BadCase{"chain_negative_mass", with_plant(edit(kChainPlant, "mass = 1.0", "mass = -1.0")),
                "[plant] mass = -1 must be > 0"},
        BadCase{"chain_missing_alpha", with_plant(edit(kChainPlant, "alpha = 0.002\n", "")), "[plant] missing alpha"}),
    [](const ::testing::TestParamInfo<BadCase>& info) { return std::string(info.param.name); });

TEST(ParseProblem, SyntaxErrorGivesLineAndColumn) {
  const std::string m = error_of(edit(kBase, "M = [[1.0, 0.0], [0.0, 1.0]]", "M = [[1.0, 0.0], [0.0, 1.0]"));
  // The unclosed array on line 7 is noticed at the next line's start at the latest.
  EXPECT_TRUE(m.rfind("bad.toml:7:", 0) == 0 || m.rfind("bad.toml:8:", 0) == 0) << m;
}
