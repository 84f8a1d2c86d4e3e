// MeasuredPlant: CSV reading, validation, interpolation accuracy against exact receptances,
// out-of-band refusal, grid hints (measured_plant.hpp, method.md section 1).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <unistd.h>

#include <receptune/error.hpp>
#include <receptune/measured_plant.hpp>

using namespace receptune;
namespace fs = std::filesystem;

namespace {

const double kPi = std::acos(-1.0);
const std::string kCsv = std::string(RECEPTUNE_SOURCE_DIR) + "/benchmarks/problems/mass_spring_1dof_frf.csv";

// Exact receptance of a 1-DOF plant m s^2 + c s + k on the axis.
cplx one_dof(double w, double m = 1.0, double c = 0.01, double k = 5.0) { return 1.0 / cplx(k - m * w * w, c * w); }

// Data matrix [w, re, im] of f on the given frequencies.
template <class F>
Eigen::MatrixXd sample(const std::vector<double>& w, F f) {
  Eigen::MatrixXd d(static_cast<Eigen::Index>(w.size()), 3);
  for (std::size_t i = 0; i < w.size(); ++i) {
    const cplx h = f(w[i]);
    d.row(static_cast<Eigen::Index>(i)) << w[i], h.real(), h.imag();
  }
  return d;
}

std::vector<double> linspace(double a, double b, int n) {
  std::vector<double> w(n);
  for (int i = 0; i < n; ++i) w[i] = a + (b - a) * i / (n - 1);
  return w;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

struct TempCsv {
  fs::path path;
  explicit TempCsv(const std::string& text) {
    static int counter = 0;
    path = fs::temp_directory_path() /
           ("receptune_test_frf_" + std::to_string(getpid()) + "_" + std::to_string(counter++) + ".csv");
    std::ofstream(path) << text;
  }
  ~TempCsv() { fs::remove(path); }
};

// Max relative error of the plant against `exact` at the points t = 1/4, 1/2, 3/4 of every interval
// whose points satisfy `keep`.
template <class F, class K>
double max_relative_error(const MeasuredPlant& p, F exact, K keep) {
  const std::vector<double>& w = p.frequencies();
  double worst = 0.0;
  for (std::size_t k = 0; k + 1 < w.size(); ++k)
    for (double t : {0.25, 0.5, 0.75}) {
      const double x = w[k] + t * (w[k + 1] - w[k]);
      if (!keep(x)) continue;
      const cplx e = exact(x);
      worst = std::max(worst, std::abs(p.output_receptance(cplx(0, x)) - e) / std::abs(e));
    }
  return worst;
}

}  // namespace

TEST(MeasuredCsv, HeaderCommentsBlankLinesAndBlankSeparators) {
  TempCsv f("# a comment\n\nw, re, im   # header\n1.0, 0.5, -0.25\n  # another\n2.0 0.125 -0.5\n3e0,1,2\n");
  const Eigen::MatrixXd d = MeasuredPlant::read_csv(f.path.string());
  Eigen::MatrixXd expected(3, 3);
  expected << 1.0, 0.5, -0.25, 2.0, 0.125, -0.5, 3.0, 1.0, 2.0;
  EXPECT_EQ(d, expected);
}

struct BadCsv {
  const char* name;
  const char* text;
  const char* message;
};
class MeasuredCsvErrors : public ::testing::TestWithParam<BadCsv> {};

TEST_P(MeasuredCsvErrors, NamesFileLineAndDefect) {
  TempCsv f(GetParam().text);
  const std::string m = error_of([&] { MeasuredPlant::read_csv(f.path.string()); });
  EXPECT_EQ(m.rfind(f.path.string() + ": ", 0), 0u) << m;
  EXPECT_NE(m.find(GetParam().message), std::string::npos) << "got: " << m;
  EXPECT_EQ(m.find('\n'), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(
    Defects, MeasuredCsvErrors,
    ::testing::Values(BadCsv{"not_a_number", "w,re,im\n1,2,3\n2,3,4\n3,abc,5\n", "line 4: 'abc' is not a number"},
                      BadCsv{"two_headers", "w,re,im\nfreq,a,b\n1,2,3\n", "line 2: 'freq' is not a number"},
                      BadCsv{"ragged", "1,2,3\n2,3,4,5,6\n", "line 2: 5 columns, expected 3 as on line 1"},
                      BadCsv{"even_columns", "1,2\n2,3\n", "line 1: 2 columns, expected 1 + 2k"},
                      BadCsv{"empty_field", "1,2,3\n2,,4\n", "line 2: '' is not a number"},
                      BadCsv{"nan", "1,2,3\n2,nan,4\n", "line 2: 'nan' is not a finite number"},
                      BadCsv{"no_rows", "# nothing\nw,re,im\n", "no data rows"}),
    [](const ::testing::TestParamInfo<BadCsv>& info) { return std::string(info.param.name); });

TEST(MeasuredCsv, MissingFile) {
  EXPECT_EQ(error_of([] { MeasuredPlant::read_csv("/nonexistent/x.csv"); }),
            "cannot open FRF file '/nonexistent/x.csv'");
}

TEST(MeasuredPlantValidation, EachDefectIsNamed) {
  auto make = [](Eigen::MatrixXd d, int p = 0, std::vector<double> axis = {},
                 std::optional<Eigen::VectorXd> l = std::nullopt) {
    return [=] { MeasuredPlant(d, p, axis, "x.csv", l); };
  };
  Eigen::MatrixXd ok(3, 3);
  ok << 1, 1, 0, 2, 0.5, -0.1, 3, 0.2, -0.2;
  EXPECT_EQ(error_of(make(ok)), "(no error)");

  Eigen::MatrixXd d = ok;
  d(2, 0) = 2.0;
  EXPECT_EQ(error_of(make(d)), "x.csv: frequencies must be strictly increasing: sample 3 has w = 2 after 2");
  d = ok;
  d(0, 0) = 0.0;
  EXPECT_EQ(error_of(make(d)), "x.csv: frequencies must be positive, first is w = 0");
  d = ok;
  d(1, 1) = d(1, 2) = 0.0;
  EXPECT_NE(error_of(make(d)).find("x.csv: sample 2 (w = 2) of column pair 1 has |H| = 0"), std::string::npos);
  d = ok;
  d(1, 2) = std::nan("");
  EXPECT_EQ(error_of(make(d)), "x.csv: sample 2, column 3 is not finite");
  EXPECT_NE(error_of(make(ok.topRows(1))).find("at least 2 frequency samples"), std::string::npos);
  EXPECT_NE(error_of(make(ok.leftCols(2))).find("2 columns, expected 1 + 2k"), std::string::npos);
  EXPECT_NE(error_of(make(ok, -1)).find("right-half-plane poles must be >= 0"), std::string::npos);
  EXPECT_NE(error_of(make(ok, 0, {1.0, 1.0})).find("listed twice"), std::string::npos);
  EXPECT_NE(error_of(make(ok, 0, {-1.0})).find("must be finite and >= 0"), std::string::npos);
  EXPECT_NE(error_of(make(ok, 0, {}, Eigen::VectorXd::Ones(2))).find("sensor row l has 2 entries"), std::string::npos);
}

// Linear interpolation of log|H| and unwrapped phase is exact when both are linear in w, e.g. a
// delay with an exponential magnitude, however many turns the phase makes between samples (as
// long as each step is below pi: here w tau steps by 0.6 rad, 9.5 turns in all).
TEST(MeasuredPlantInterpolation, ExactForExponentialMagnitudeAndDelay) {
  const double tau = 3.0, a = -0.2;
  auto f = [&](double w) { return std::exp(a * w) * std::exp(cplx(0, -w * tau)); };
  const MeasuredPlant p(sample(linspace(0.1, 20.0, 100), f), 0, {}, "delay");
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0.1, 20.0);
  for (int i = 0; i < 1000; ++i) {
    const double w = u(rng);
    EXPECT_LT(std::abs(p.output_receptance(cplx(0, w)) - f(w)), 1e-13) << w;
  }
}

TEST(MeasuredPlantInterpolation, ReproducesSamplesAndIsConjugateSymmetric) {
  const std::vector<double> w = linspace(0.5, 5.0, 50);
  const MeasuredPlant p(sample(w, [](double x) { return one_dof(x, 1, 0.5, 5); }), 0, {}, "d");
  for (double x : w) EXPECT_LT(std::abs(p.output_receptance(cplx(0, x)) - one_dof(x, 1, 0.5, 5)), 1e-15);
  const cplx h = p.output_receptance(cplx(0, 1.2345));
  EXPECT_EQ(p.output_receptance(cplx(0, -1.2345)), std::conj(h));
}

// Against the exact receptance of mass_spring_1dof between the samples of the bundled file.
// The linear-interpolation error of f is at most h^2/8 max|f''| on each interval, for f = log|H|
// and arg H; the relative error of H is about the sum. The file (make_mass_spring_frf.py) has
// 3000 log-spaced points (h/w = 0.0031) and 1000 phase-uniform points through the resonance
// (d theta = 0.0031):
//  - within a few half-widths of the peak, h = sigma d theta / cos^2 theta and f'' ~ cos^2 theta / sigma^2
//    give ~ d theta^2 / 8 = 1.2e-6, growing to ~2e-5 at 4 sigma;
//  - farther than 1 rad/s from the peak f'' <= 1/d^2 + 2/w^2, so h^2 f''/8 <= 1.3e-5 (hence 2e-5);
//  - in between (0.05..0.2 rad/s from the peak) neither set is dense: h ~ 0.004..0.008 against
//    f'' ~ 1/d^2, so up to ~5e-4. Hence 1e-3 overall.
TEST(MeasuredPlantInterpolation, BundledFileMatchesExactReceptance) {
  const MeasuredPlant p(MeasuredPlant::read_csv(kCsv), 0, {}, "mass_spring_1dof_frf.csv");
  ASSERT_EQ(p.frequencies().size(), 4000u);
  const double wd = std::sqrt(5.0 - 0.005 * 0.005);
  auto exact = [](double w) { return one_dof(w); };
  EXPECT_LT(max_relative_error(p, exact, [&](double w) { return std::abs(w - wd) < 0.02; }), 3e-5);
  EXPECT_LT(max_relative_error(p, exact, [&](double w) { return std::abs(w - wd) > 1.0; }), 2e-5);
  EXPECT_LT(max_relative_error(p, exact, [](double) { return true; }), 1e-3);
  // At the resonance itself (|H| = 1/(c wd) ~ 44.7) the error stays a few 1e-6.
  EXPECT_LT(std::abs(p.output_receptance(cplx(0, wd)) - one_dof(wd)) / std::abs(one_dof(wd)), 1e-5);
}

// The method is second order: halving the spacing divides the error by 4 (within 10%) on a
// smooth FRF sampled in the asymptotic regime (a well damped mode, zeta = 0.11, h << its width).
TEST(MeasuredPlantInterpolation, SecondOrderConvergence) {
  auto exact = [](double w) { return one_dof(w, 1, 0.5, 5); };
  auto error_with = [&](int n) {
    const MeasuredPlant p(sample(linspace(0.5, 5.0, n), exact), 0, {}, "d");
    return max_relative_error(p, exact, [](double) { return true; });
  };
  const double e1 = error_with(401), e2 = error_with(801);
  EXPECT_GT(e1 / e2, 3.6);
  EXPECT_LT(e1 / e2, 4.4);
}

TEST(MeasuredPlantBand, OutsideTheMeasuredBandThrows) {
  const MeasuredPlant p(MeasuredPlant::read_csv(kCsv), 0, {}, "mass_spring_1dof_frf.csv");
  EXPECT_EQ(p.min_frequency(), 0.01);
  EXPECT_EQ(p.max_frequency(), 100.0);
  EXPECT_EQ(error_of([&] { p.output_receptance(cplx(0, 0.005)); }),
            "frequency w=0.005 outside the measured band [0.01, 100] of mass_spring_1dof_frf.csv");
  EXPECT_NE(error_of([&] { p.output_receptance(cplx(0, -150.0)); }).find("frequency w=150 outside the measured band"),
            std::string::npos);
  EXPECT_NE(error_of([&] { p.output_receptance(0.0); }).find("outside the measured band"), std::string::npos);
  EXPECT_NE(error_of([&] { p.output_receptance(cplx(0.1, 1.0)); }).find("known only on the imaginary axis"),
            std::string::npos);
  EXPECT_EQ(error_of([&] { p.output_receptance(cplx(0, 100.0)); }), "(no error)");
}

// Resonance peaks as grid hints: the bundled file's single mode at wd with half-power half-width
// sigma = c / 2 = 0.005 (|H|^2 halves at (wn^2 - w^2)^2 = (c w)^2, i.e. w = wn +- sigma to O(sigma^2)).
// The peak of |H| sits at sqrt(wn^2 - 2 sigma^2), 6e-6 below wd; the parabola through the three
// samples around it (spacing ~1.6e-5) finds it to well under 1e-4 = sigma / 50.
TEST(MeasuredPlantPoles, ResonancePeaksFromData) {
  const MeasuredPlant p(MeasuredPlant::read_csv(kCsv), 2, {0.0}, "frf");
  const OpenLoopPoles& poles = p.poles();
  EXPECT_EQ(poles.rhp_count, 2);  // as supplied: data cannot reveal P
  EXPECT_EQ(poles.imaginary_axis, std::vector<double>{0.0});
  EXPECT_EQ(poles.imaginary_axis_order, std::vector<int>{1});
  EXPECT_TRUE(poles.all.empty());
  ASSERT_EQ(poles.mode_frequencies.size(), 1u);
  EXPECT_NEAR(poles.mode_frequencies[0], std::sqrt(5.0 - 0.005 * 0.005), 1e-4);
  ASSERT_EQ(poles.mode_bandwidths.size(), 1u);
  EXPECT_NEAR(poles.mode_bandwidths[0], 0.005, 0.01 * 0.005);

  // Two well separated modes (2 and 5 rad/s, zeta 0.01) give two hints; a monotone FRF none.
  auto two_modes = [](double w) { return one_dof(w, 1, 0.04, 4) + one_dof(w, 1, 0.1, 25); };
  const MeasuredPlant q(sample(linspace(0.5, 8.0, 3000), two_modes), 0, {}, "two");
  ASSERT_EQ(q.poles().mode_frequencies.size(), 2u);
  EXPECT_NEAR(q.poles().mode_frequencies[0], 2.0, 0.01);
  EXPECT_NEAR(q.poles().mode_frequencies[1], 5.0, 0.01);
  const MeasuredPlant r(sample(linspace(0.5, 8.0, 100), [](double w) { return 1.0 / cplx(1.0, w); }), 0, {}, "lag");
  EXPECT_TRUE(r.poles().mode_frequencies.empty());
}

TEST(MeasuredPlantColumns, OutputDataStateDataAndSensor) {
  const std::vector<double> w = linspace(1.0, 3.0, 5);
  Eigen::MatrixXd two(5, 5);
  for (int i = 0; i < 5; ++i) two.row(i) << w[i], 1.0, -w[i], 2.0, 0.5;

  const MeasuredPlant output(two.leftCols(3), 0, {}, "out");
  EXPECT_FALSE(output.has_state_column());
  EXPECT_EQ(output.dofs(), 1);
  EXPECT_NE(error_of([&] { output.receptance_column(cplx(0, 2.0)); }).find("holds only the output l H b"),
            std::string::npos);
  EXPECT_FALSE(output.sensor().has_value());

  const MeasuredPlant state(two, 0, {}, "state");
  EXPECT_TRUE(state.has_state_column());
  EXPECT_EQ(state.dofs(), 2);
  EXPECT_EQ(state.columns(), 2);
  EXPECT_NE(error_of([&] { state.output_receptance(cplx(0, 2.0)); }).find("no sensor row l"), std::string::npos);
  const Eigen::VectorXcd col = state.receptance_column(cplx(0, 2.0));
  EXPECT_LT(std::abs(col(0) - cplx(1.0, -2.0)), 1e-14);
  EXPECT_LT(std::abs(col(1) - cplx(2.0, 0.5)), 1e-14);
  EXPECT_LT((state.receptance_column(cplx(0, -2.0)) - col.conjugate()).norm(), 1e-15);

  const MeasuredPlant sensed(two, 0, {}, "sensed", Eigen::Vector2d(1.0, -2.0));
  EXPECT_LT(std::abs(sensed.output_receptance(cplx(0, 2.0)) - (col(0) - 2.0 * col(1))), 1e-14);
  EXPECT_EQ(*sensed.sensor(), Eigen::Vector2d(1.0, -2.0));

  const MeasuredPlant one_dof_state(two.leftCols(3), 0, {}, "s1", Eigen::VectorXd::Ones(1));
  EXPECT_TRUE(one_dof_state.has_state_column());

  const std::string text = sensed.describe();
  EXPECT_NE(text.find("5 samples on [1, 3] rad/s"), std::string::npos) << text;
  EXPECT_NE(text.find("P = 0"), std::string::npos) << text;
}
