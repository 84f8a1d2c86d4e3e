// Setpoint weights b, c of the PID family (docs/method.md section 2, MATLAB pid2): the loop and
// every frequency-domain figure are unchanged, the tracking response changes as the closed-form
// integrated error says, the time law realises C_r, and the CLI, design record and export carry
// them.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include <receptune/bench/requests.hpp>
#include <receptune/export.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/problem.hpp>
#include <receptune/simulation.hpp>
#include <receptune/verification.hpp>

#include "test_support.hpp"

using namespace receptune;
using testing_support::ctrl;
using testing_support::vec;

namespace {

// The receptune binary with args, its stdout and stderr together.
testing_support::CliRun cli(const std::string& args) {
  return testing_support::run_shell(std::string(RECEPTUNE_BINARY) + " " + args + " 2>&1");
}

}  // namespace

// b and c enter only the reference path: the Nyquist verdict, Ms, margins, roots and the load
// response (r = 0) are the same numbers, bit for bit; the tracking indices are not.
TEST(SetpointWeights, LoopFiguresDoNotDependOnThem) {
  const Problem p = load_problem("two_dof_colocated_tau5");
  struct Case {
    const char* controller;
    Eigen::VectorXd gains;
  };
  for (const Case& c : {Case{"PID", vec({0.5710, 0.2829, 0.4713})}, Case{"PIDA", vec({0.5710, 0.2829, 0.4713, 0.2})},
                        Case{"PIDF", vec({0.5710, 0.2829, 0.4713, 0.05})}}) {
    const Loop loop(p.plant, ctrl(c.controller), p.delay);
    VerificationOptions plain, weighted;
    weighted.setpoint = {0.4, 0.7};
    const Verification a = verify(p, loop, c.gains, plain), b = verify(p, loop, c.gains, weighted);
    EXPECT_EQ(a.nyquist.stable, b.nyquist.stable) << c.controller;
    EXPECT_EQ(a.nyquist.ms, b.nyquist.ms) << c.controller;
    EXPECT_EQ(a.nyquist.gain_margins_db, b.nyquist.gain_margins_db) << c.controller;
    EXPECT_EQ(a.nyquist.phase_margins_deg, b.nyquist.phase_margins_deg) << c.controller;
    ASSERT_TRUE(a.roots && b.roots);
    EXPECT_EQ(a.roots->spectral_abscissa, b.roots->spectral_abscissa) << c.controller;
    ASSERT_TRUE(a.indices && b.indices && a.load && b.load);
    EXPECT_EQ(a.load->iae, b.load->iae) << c.controller;
    EXPECT_GT(std::abs(a.indices->iae - b.indices->iae), 1e-3) << c.controller;
  }
}

// Closed form. With u = C_r r - C_y y, C_y = kp + ki/s + kd s, C_r = b kp + ki/s + c kd s and
// P(s) = l H(s) b e^{-s tau}, the error of a unit step is E = (1 + P (C_y - C_r)) / (1 + P C_y) / s,
// C_y - C_r = (1 - b) kp + (1 - c) kd s. Its integral over t >= 0 is E(s) s / s at s -> 0 (final
// value theorem on int e): with 1 + P C_y ~ P(0) ki / s,
//     IE = int_0^inf e dt = (1 + P(0) kp (1 - b)) / (P(0) ki),   independent of c and of tau.
// mass_spring_1dof: P(0) = l K^-1 b = 1/5. The trapezoid rule on the recorded e (step h = 0.05 s)
// has error ~ h^2/12 |e'(T) - e'(0)| < 1e-6 when e' is continuous, and e(100 s) ~ 1e-9 leaves no
// tail: 1e-5. With c != 0 the impulse c kd delta reaches the plant at t = tau and makes y' jump
// by c kd l M^-1 b = c kd there, where the rule loses its order: h^2/12 c kd = 1.8e-4 c more
// (measured 1.8e-4 for c = 1, 0.9e-4 for c = 0.5), so 1e-5 + 2.5e-4 c is asked.
TEST(SetpointWeights, IntegratedErrorHasTheClosedForm) {
  const Problem p = load_problem("mass_spring_1dof");
  const Loop loop(p.plant, ctrl("PID"), p.delay);
  const double kp = 1.4160, ki = 1.5225, kd = 0.8718, P0 = 0.2;
  for (double b : {1.0, 0.5, 0.0})
    for (double c : {0.0, 1.0, 0.5}) {
      SimulationOptions o = simulation_options_for(p, Scenario::Tracking);
      o.setpoint = {b, c};
      o.record = true;
      Simulator sim(loop, o);
      const SimulationResult r = sim.simulate(vec({kp, ki, kd}));
      ASSERT_TRUE(r.series);
      const auto& t = r.series->t;
      const auto& e = r.series->e;
      double ie = 0.0;
      for (std::size_t i = 1; i < t.size(); ++i) ie += 0.5 * (t[i] - t[i - 1]) * (e[i] + e[i - 1]);
      EXPECT_LT(std::abs(e.back()), 1e-6) << b << " " << c;
      EXPECT_NEAR(ie, (1.0 + P0 * kp * (1.0 - b)) / (P0 * ki), 1e-5 + 2.5e-4 * c) << "b = " << b << ", c = " << c;
    }
}

// The reference path of the time law is C_r(s) = b kp + ki/s + c kd s (+ c ka s^2), for PIDF
// c kd s/(1 + Tf s) (its law ends in the output lag 1/(1 + Tf s), ControllerStateSpace::lag); the
// feedback path stays -C_y(s) l.
TEST(SetpointWeights, TimeLawRealisesTheReferencePath) {
  const MatrixPlantData d = testing_support::two_dof_test_plant();
  const MatrixPlant plant(d);
  const SetpointWeights w{0.3, 0.6};
  struct Case {
    const char* name;
    Eigen::VectorXd t;
  };
  for (const Case& c : {Case{"PID", vec({0.57, 0.28, 0.47})}, Case{"PIDA", vec({0.57, 0.28, 0.47, 0.2})},
                        Case{"PIDF", vec({0.57, 0.28, 0.47, 0.37})}}) {
    const ControllerStateSpace ss = ctrl(c.name)->time_law(plant, c.t, w);
    const Eigen::Index nc = ss.A.rows();
    for (cplx s : {cplx(0.0, 0.7), cplx(0.3, 2.5)}) {
      const Eigen::MatrixXcd R = (s * Eigen::MatrixXcd::Identity(nc, nc) - ss.A.cast<cplx>()).inverse();
      const cplx from_r = ((ss.C.cast<cplx>() * R * ss.Br.cast<cplx>())(0) + ss.Dr + ss.Dr1 * s + ss.Dr2 * s * s) /
                          (1.0 + ss.lag * s);
      const bool pidf = std::string(c.name) == "PIDF", pida = std::string(c.name) == "PIDA";
      const cplx dterm = pidf ? c.t[2] * s / (1.0 + c.t[3] * s) : c.t[2] * s;
      const cplx want = w.b * c.t[0] + c.t[1] / s + w.c * dterm + (pida ? w.c * c.t[3] * s * s : 0.0);
      EXPECT_LT(std::abs(from_r - want), 1e-12 * std::abs(want)) << c.name;
    }
  }
}

TEST(SetpointWeights, RequestsParseAndRefuseContradictions) {
  using bench::setpoint_weights_from;
  EXPECT_EQ(setpoint_weights_from(std::nullopt, std::nullopt), (SetpointWeights{1.0, 0.0}));
  EXPECT_EQ(setpoint_weights_from(std::string("error"), std::nullopt), (SetpointWeights{1.0, 1.0}));
  EXPECT_EQ(setpoint_weights_from(std::nullopt, std::string("0.5,0.25")), (SetpointWeights{0.5, 0.25}));
  EXPECT_EQ(setpoint_weights_from(std::string("error"), std::string("0.5,1")), (SetpointWeights{0.5, 1.0}));
  EXPECT_EQ(setpoint_weights_from(std::string("measurement"), std::string("0.5,0")), (SetpointWeights{0.5, 0.0}));
  EXPECT_THROW(setpoint_weights_from(std::string("error"), std::string("1,0")), Error);
  EXPECT_THROW(setpoint_weights_from(std::string("measurement"), std::string("1,0.5")), Error);
  for (const char* bad : {"1", "1,", ",1", "a,b", "1,2,3", "nan,0", "1,inf", ""})
    EXPECT_THROW(setpoint_weights_from(std::nullopt, std::string(bad)), Error) << bad;
}

// 2-DOF export: C_r = b kp + ki/s + c kd s/(1 + Tf s) = ((b kp Tf + c kd) s^2 + (b kp + ki Tf) s + ki) / (Tf s^2 + s)
// next to C_y, and MATLAB's pid2 line.
TEST(SetpointWeights, ExportPrintsBothPaths) {
  const Problem p = load_problem("mass_spring_1dof");
  const double kp = 1.4160, ki = 1.5225, kd = 0.8718, Tf = 0.05, b = 0.6, c = 0.25;
  const Loop loop(p.plant, ctrl("PID"), p.delay);
  ExportOptions o;
  o.filter_time_constant = Tf;
  o.setpoint = {b, c};
  const ControllerExport x = export_controller(loop, vec({kp, ki, kd}), o);
  const std::vector<double> num{b * kp * Tf + c * kd, b * kp + ki * Tf, ki}, den{Tf, 1.0, 0.0};
  ASSERT_EQ(x.reference_filtered.num.size(), 3u);
  ASSERT_EQ(x.reference_filtered.den.size(), 3u);
  for (int i = 0; i < 3; ++i) {  // a few products of O(1) numbers: 1e-14 is round-off
    EXPECT_NEAR(x.reference_filtered.num[i], num[i], 1e-14);
    EXPECT_NEAR(x.reference_filtered.den[i], den[i], 1e-14);
  }
  // As designed (ideal derivative): (c kd s^2 + b kp s + ki) / s.
  ASSERT_EQ(x.reference_ideal.num.size(), 3u);
  EXPECT_NEAR(x.reference_ideal.num[0], c * kd, 1e-15);
  EXPECT_NEAR(x.reference_ideal.num[1], b * kp, 1e-15);
  EXPECT_NEAR(x.reference_ideal.num[2], ki, 1e-15);
  bool pid2 = false;
  for (const auto& l : x.matlab) pid2 = pid2 || l.find("pid2(1.416, 1.5225, 0.8718, 0.05, 0.6, 0.25)") != std::string::npos;
  EXPECT_TRUE(pid2);
}

TEST(SetpointWeights, CliDesignAnalyzeAndExport) {
  const std::string pid = " two_dof_colocated_tau5 --controller PID --gains 0.5710,0.2829,0.4713";
  testing_support::CliRun r = cli("analyze" + pid + " --derivative-on error --setpoint-weights 1,0");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("give one of them"), std::string::npos) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;  // one line
  r = cli("simulate" + pid + " --setpoint-weights 0.5");
  EXPECT_EQ(r.code, 2) << r.out;
  r = cli("simulate" + pid + " --setpoint-weights 0.5,0.5 --json");
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json s = nlohmann::json::parse(r.out);
  EXPECT_EQ(s["setpoint_weights"], nlohmann::json::array({0.5, 0.5}));
  EXPECT_TRUE(s["derivative_on"].is_null());
  const std::string dir = ::testing::TempDir() + "setpoint_design";
  r = cli("design two_dof_colocated_tau5 --controller PID --optimizer de --formulation F5 --objective iae --budget 600"
          " --seed 1 --setpoint-weights 0.5,0 --no-plots --out " + dir);
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream in(dir + "/result.json");
  const nlohmann::json d = nlohmann::json::parse(in);
  EXPECT_EQ(d["setpoint_weights"], nlohmann::json::array({0.5, 0.0}));
  EXPECT_EQ(d["derivative_on"], "measurement");
  r = cli("export " + dir + "/result.json --tf 0.1");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("setpoint weights b = 0.5, c = 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("C_r(s) = "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("pid2("), std::string::npos) << r.out;
}
