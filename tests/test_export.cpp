// Export of a designed controller (export.hpp): tf, ss, zpk and discrete forms against
// hand-derived values, the sampled loop's figures, and the CLI.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>
#include <unistd.h>

#include <receptune/export.hpp>
#include <receptune/margins.hpp>
#include <receptune/nyquist.hpp>
#include <receptune/problem.hpp>

#include "test_support.hpp"

using namespace receptune;
using testing_support::ctrl;
using testing_support::vec;

namespace {

// Coefficients are sums of a few products of O(1..1e3) numbers: 1e-12 relative is round-off.
void expect_poly(const std::vector<double>& got, const std::vector<double>& want, const char* what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (std::size_t i = 0; i < got.size(); ++i)
    EXPECT_NEAR(got[i], want[i], 1e-12 * std::max(1.0, std::abs(want[i]))) << what << " [" << i << "]";
}

cplx eval_tf(const TransferFunction& t, cplx z) {
  cplx n = 0, d = 0;
  for (double c : t.num) n = n * z + c;
  for (double c : t.den) d = d * z + c;
  return n / d;
}

struct PidCase {
  Problem p = load_problem("mass_spring_1dof");
  double kp = 1.4160, ki = 1.5225, kd = 0.8718, Tf = 0.05, T = 0.01;
  Loop loop{p.plant, ctrl("PID"), p.delay};
  ControllerExport x(DiscretisationMethod m) const {
    ExportOptions o;
    o.ts = T;
    o.method = m;
    o.filter_time_constant = Tf;
    return export_controller(loop, vec({kp, ki, kd}), o);
  }
};

TEST(Export, PidTransferFunctionStateSpaceAndTustinByHand) {
  PidCase c;
  const ControllerExport x = c.x(DiscretisationMethod::Tustin);
  const double kp = c.kp, ki = c.ki, kd = c.kd, Tf = c.Tf, T = c.T;
  // As designed: q(s) = (kd s^2 + kp s + ki) / s.
  expect_poly(x.ideal.num, {kd, kp, ki}, "ideal num");
  expect_poly(x.ideal.den, {1.0, 0.0}, "ideal den");
  // Filtered: kp + ki/s + kd s/(Tf s + 1) = ((kp Tf + kd) s^2 + (kp + ki Tf) s + ki) / (Tf s^2 + s).
  expect_poly(x.filtered.num, {kp * Tf + kd, kp + ki * Tf, ki}, "filtered num");
  expect_poly(x.filtered.den, {Tf, 1.0, 0.0}, "filtered den");
  // Controllable canonical form of the monic s^2 + s/Tf: A = [-1/Tf 0; 1 0], B = [1; 0],
  // C = [b1 - a1 b0, b2 - a2 b0], D = b0 with b = num/Tf, a1 = 1/Tf, a2 = 0.
  const double b0 = (kp * Tf + kd) / Tf, b1 = (kp + ki * Tf) / Tf, b2 = ki / Tf;
  EXPECT_NEAR(x.ss.A(0, 0), -1.0 / Tf, 1e-12);
  EXPECT_EQ(x.ss.A(0, 1), 0.0);
  EXPECT_FALSE(std::signbit(x.ss.A(0, 1)));  // printed as 0, not -0
  EXPECT_EQ(x.ss.A(1, 0), 1.0);
  EXPECT_EQ(x.ss.A(1, 1), 0.0);
  EXPECT_EQ(x.ss.B(0, 0), 1.0);
  EXPECT_EQ(x.ss.B(1, 0), 0.0);
  EXPECT_NEAR(x.ss.C(0, 0), b1 - b0 / Tf, 1e-10);
  EXPECT_NEAR(x.ss.C(0, 1), b2, 1e-12);
  EXPECT_NEAR(x.ss.D(0, 0), kp + kd / Tf, 1e-12);
  // Tustin term by term: kp + (ki T/2)(z+1)/(z-1) + 2 kd (z-1)/(alpha z + beta), alpha = 2Tf + T,
  // beta = T - 2Tf, over the common denominator (z - 1)(alpha z + beta), made monic.
  const double al = 2 * Tf + T, be = T - 2 * Tf, h = ki * T / 2;
  const std::vector<double> den{1.0, (be - al) / al, -be / al};
  const std::vector<double> num{(kp * al + h * al + 2 * kd) / al, (kp * (be - al) + h * (al + be) - 4 * kd) / al,
                                (-kp * be + h * be + 2 * kd) / al};
  expect_poly(x.discrete.den, den, "tustin den");
  expect_poly(x.discrete.num, num, "tustin num");
  // The difference equation carries the same numbers.
  EXPECT_NE(x.difference_equation.find("u[k-1]"), std::string::npos) << x.difference_equation;
  EXPECT_NE(x.difference_equation.find("e[k-2]"), std::string::npos) << x.difference_equation;
  // The state-space Tustin form has the same transfer function.
  const TransferFunction viass = ss_to_tf(x.discrete_ss);
  for (double w : {0.1, 3.0, 100.0}) {
    const cplx z = std::exp(cplx(0.0, w * T));
    EXPECT_NEAR(std::abs(eval_tf(viass, z) - eval_tf(x.discrete, z)), 0.0, 1e-9 * std::abs(eval_tf(x.discrete, z)));
  }
  // MATLAB / python-control lines.
  ASSERT_FALSE(x.matlab.empty());
  EXPECT_NE(x.matlab[0].find("C = tf([0.8718, 1.416, 1.5225], [1, 0])"), std::string::npos) << x.matlab[0];
  EXPECT_NE(x.matlab[1].find("pid(1.416, 1.5225, 0.8718, 0.05)"), std::string::npos) << x.matlab[1];
  EXPECT_NE(x.python[1].find("control.tf([0.8718, 1.416, 1.5225], [1, 0])"), std::string::npos) << x.python[1];
}

// ZOH of the filtered PID by hand: kp + ki T/(z - 1) + (kd/Tf)(z - 1)/(z - p), p = e^{-T/Tf}.
TEST(Export, PidZeroOrderHoldByHand) {
  PidCase c;
  const ControllerExport x = c.x(DiscretisationMethod::Zoh);
  const double p = std::exp(-c.T / c.Tf);
  for (double w : {0.05, 1.0, 30.0, 250.0}) {
    const cplx z = std::exp(cplx(0.0, w * c.T));
    const cplx want = c.kp + c.ki * c.T / (z - 1.0) + (c.kd / c.Tf) * (z - 1.0) / (z - p);
    EXPECT_NEAR(std::abs(eval_tf(x.discrete, z) - want), 0.0, 1e-9 * std::abs(want)) << w;
  }
  EXPECT_NEAR(x.discrete.den.back(), p, 1e-12);  // (z - 1)(z - p): constant term p
}

// FOH of an integrator 1/s: the triangle hold gives T/2 (z + 1)/(z - 1) (the trapezoid rule).
TEST(Export, FirstOrderHoldOfAnIntegratorIsTheTrapezoid) {
  StateSpaceForm s;
  s.A = Eigen::MatrixXd::Zero(1, 1);
  s.B = Eigen::MatrixXd::Ones(1, 1);
  s.C = Eigen::MatrixXd::Ones(1, 1);
  s.D = Eigen::MatrixXd::Zero(1, 1);
  const double T = 0.2;
  const TransferFunction d = ss_to_tf(hold_discretisation(s, T, DiscretisationMethod::Foh));
  expect_poly(d.num, {T / 2, T / 2}, "foh num");
  expect_poly(d.den, {1.0, -1.0}, "foh den");
}

// The sampled loop is the implemented loop with the extra delay Ts/2: every crossover keeps its
// frequency and loses w Ts/2 of phase, so its delay margin is the implemented one minus Ts/2.
TEST(Export, SampledLoopLosesHalfAPeriodOfDelayMargin) {
  PidCase c;
  const ControllerExport x = c.x(DiscretisationMethod::Tustin);
  ASSERT_TRUE(x.stable_sampled);
  EXPECT_NEAR(x.delay_margin_sampled, x.delay_margin_continuous - c.T / 2, 1e-9);
  EXPECT_GT(x.ms_sampled, x.ms_continuous);  // less phase, closer to -1 on this plant
}

TEST(Export, StateFeedbackIsAStaticGainRow) {
  const Problem p = load_problem("mass_spring_1dof");
  const Loop loop(p.plant, ctrl("RE"), p.delay);
  ExportOptions o;
  o.ts = 0.001;
  const ControllerExport x = export_controller(loop, vec({-2.6097, -5.9599}), o);
  EXPECT_FALSE(x.output_feedback);
  ASSERT_EQ(x.ss.D.cols(), 2);
  EXPECT_EQ(x.ss.D(0, 0), -5.9599);  // g on x first, then f on x'
  EXPECT_EQ(x.ss.D(0, 1), -2.6097);
  EXPECT_EQ(x.ss.A.rows(), 0);
  EXPECT_NE(x.law.find("u(t) = f^T x'(t) + g^T x(t)"), std::string::npos);
  EXPECT_NE(x.state_order.find("inputs [x1, x'1]"), std::string::npos) << x.state_order;  // one DOF: no "x1..x1"
  // No filter, so the implemented loop is the designed one: the verified Ms and delay margin.
  const NyquistReport r = analyze_nyquist(loop, vec({-2.6097, -5.9599}));
  EXPECT_NEAR(x.ms_continuous, r.ms, 1e-9 * r.ms);
  EXPECT_NEAR(x.delay_margin_continuous, delay_margin(r).margin, 1e-9);
  EXPECT_NEAR(x.delay_margin_sampled, delay_margin(r).margin - 0.0005, 1e-9);
  EXPECT_NE(x.matlab[0].find("K = [-5.9599, -2.6097]"), std::string::npos) << x.matlab[0];
}

TEST(Export, RefusesWhatItCannotExport) {
  const Problem p = load_problem("mass_spring_1dof");
  const Loop loop(p.plant, ctrl("PID"), p.delay);
  ExportOptions o;
  o.filter_time_constant = -1.0;
  EXPECT_THROW(export_controller(loop, vec({1, 1, 1}), o), Error);
  EXPECT_THROW(discretisation_from_string("euler"), Error);
  TransferFunction improper{{1.0, 0.0}, {1.0}};
  EXPECT_THROW(tustin(improper, 0.1), Error);
  EXPECT_THROW(tf_to_ss(improper), Error);
}

std::string run(const std::string& args, int& code) {
  const std::string out = ::testing::TempDir() + "/export_" + std::to_string(::getpid()) + ".out";
  const int rc = std::system(("timeout 120 " + std::string(RECEPTUNE_BINARY) + " " + args + " > " + out + " 2>&1").c_str());
  code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  std::ifstream f(out);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(Export, CommandLine) {
  const std::string file = ::testing::TempDir() + "/export_result_" + std::to_string(::getpid()) + ".json";
  {
    std::ofstream f(file);
    f << R"({"problem": "mass_spring_1dof", "controller": "PID", "gains": [1.4160, 1.5225, 0.8718], "noise_filter": 10})";
  }
  int code = 0;
  const std::string js = run("export " + file + " --format discrete --ts 0.01 --json", code);
  ASSERT_EQ(code, 0) << js;
  const auto j = nlohmann::json::parse(js);
  EXPECT_EQ(j.at("method"), "tustin");
  EXPECT_TRUE(j.at("sampled_stable").get<bool>());
  EXPECT_GT(j.at("filter_time_constant").get<double>(), 0.0);
  EXPECT_EQ(j.at("discrete_tf").at("den").size(), 3u);
  EXPECT_TRUE(j.at("warnings").empty()) << j.at("warnings");
  // Ts far above 0.1/wc: a warning.
  const std::string slow = run("export " + file + " --format discrete --ts 0.5", code);
  ASSERT_EQ(code, 0) << slow;
  EXPECT_NE(slow.find("> 0.1/wc"), std::string::npos) << slow;
  // zpk as MATLAB prints it: the integrator's pole as s, complex zeros as (s - (a+bj)).
  const std::string zpk = run("export " + file + " --format zpk", code);
  ASSERT_EQ(code, 0) << zpk;
  EXPECT_NE(zpk.find("C(s) = 0.8718 (s - (-0.812113+"), std::string::npos) << zpk;
  EXPECT_NE(zpk.find(" / s   (as designed)"), std::string::npos) << zpk;
  EXPECT_NE(run("export " + file + " --format discrete", code).find("needs --ts"), std::string::npos);
  EXPECT_NE(code, 0);
  EXPECT_NE(run("export " + file + " --format bode", code).find("--format must be"), std::string::npos);
  EXPECT_NE(code, 0);
  EXPECT_NE(run("export /nonexistent/result.json", code).find("cannot read"), std::string::npos);
  EXPECT_NE(code, 0);
}

}  // namespace
