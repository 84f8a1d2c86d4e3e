// Time-domain simulation (method.md section 6): closed forms, step refinement on the reference
// problems, steady state, divergence penalty.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <vector>

#include <receptune/error.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/registry.hpp>
#include <receptune/roots.hpp>
#include <receptune/simulation.hpp>

#include "test_support.hpp"

using namespace receptune;
using testing_support::ctrl;
using testing_support::vec;

namespace {

Eigen::MatrixXd mat(int n, std::initializer_list<double> rows) {
  Eigen::MatrixXd A(n, n);
  auto it = rows.begin();
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) A(i, j) = *it++;
  return A;
}

MatrixPlant scalar_plant(double m, double c, double k) {
  return MatrixPlant({Eigen::MatrixXd::Constant(1, 1, m), Eigen::MatrixXd::Constant(1, 1, c),
                      Eigen::MatrixXd::Constant(1, 1, k), Eigen::VectorXd::Ones(1), Eigen::VectorXd::Ones(1)});
}

// ---------------------------------------------------------------------------------------------
// Closed forms by the method of steps, in Laplace form. For the double integrator x'' = w(t)
// (M = 1, C = K = 0, b = l = 1) every response of a delayed PID/PIDA/RE loop is a finite sum of
// terms  c * e^{-a s} s^p  with p <= -1, i.e.  c (t - a)^{-p-1} / (-p-1)!  for t > a.
// Laurent polynomials in s are stored as {lowest power, coefficients}.
struct Laurent {
  int low = 0;
  std::vector<double> c;
  double at(int p) const { return (p < low || p >= low + static_cast<int>(c.size())) ? 0.0 : c[p - low]; }
};
Laurent mul(const Laurent& a, const Laurent& b) {
  Laurent r;
  r.low = a.low + b.low;
  r.c.assign(a.c.size() + b.c.size() - 1, 0.0);
  for (size_t i = 0; i < a.c.size(); ++i)
    for (size_t j = 0; j < b.c.size(); ++j) r.c[i + j] += a.c[i] * b.c[j];
  return r;
}
Laurent power(const Laurent& a, int k) {
  Laurent r{0, {1.0}};
  for (int i = 0; i < k; ++i) r = mul(r, a);
  return r;
}
Laurent shift(Laurent a, int p) {
  a.low += p;
  return a;
}
Laurent scale(Laurent a, double f) {
  for (double& x : a.c) x *= f;
  return a;
}

struct DelayedTerm {
  double delay;
  Laurent poly;
};
double inverse_laplace(const std::vector<DelayedTerm>& terms, double t) {
  double x = 0.0;
  for (const auto& term : terms) {
    // Right-continuous (the simulator records the value after a jump at t = j tau); the grid
    // times k h carry rounding, hence the tolerance.
    double u = t - term.delay;
    if (u < -1e-9) continue;
    u = std::max(u, 0.0);
    for (size_t i = 0; i < term.poly.c.size(); ++i) {
      const int p = term.poly.low + static_cast<int>(i);
      EXPECT_LE(p, -1) << "closed form with an impulse";
      const int k = -p - 1;
      double f = 1.0;
      for (int j = 1; j <= k; ++j) f *= u / j;
      x += term.poly.c[i] * f;
    }
  }
  return x;
}

// Tracking, unit step, q(s) = kp + ki/s + kd s + ka s^2 on a double integrator:
//   s^2 X = e^{-s tau} (n_r(s) / s - q(s) X),  n_r = kp + ki/s (measurement) or q (error)
//   X = sum_j (-1)^j e^{-(j+1) s tau} n_r q^j / s^{2j+3}.
std::vector<DelayedTerm> pid_double_integrator(double kp, double ki, double kd, double ka, bool on_error,
                                               double tau, double T) {
  Laurent q{-1, {ki, kp, kd, ka}};
  Laurent nr = on_error ? q : Laurent{-1, {ki, kp}};
  std::vector<DelayedTerm> terms;
  for (int j = 0; (j + 1) * tau < T; ++j)
    terms.push_back({(j + 1) * tau, shift(scale(mul(nr, power(q, j)), j % 2 ? -1.0 : 1.0), -(2 * j + 3))});
  return terms;
}

// Regulation, RE u = f x' + g x on a double integrator from x(0) = x0, x'(0) = v0, zero history:
//   X (s^2 - (f s + g) e^{-s tau}) = s x0 + v0 - f x0 e^{-s tau}
//   X = sum_j e^{-j s tau} (fs + g)^j (s x0 + v0 - f x0 e^{-s tau}) / s^{2j+2}.
std::vector<DelayedTerm> re_double_integrator(double f, double g, double x0, double v0, double tau, double T) {
  Laurent fg{0, {g, f}};
  std::vector<DelayedTerm> terms;
  for (int j = 0; j * tau < T; ++j) {
    Laurent pj = power(fg, j);
    terms.push_back({j * tau, shift(mul(pj, Laurent{0, {v0, x0}}), -(2 * j + 2))});
    terms.push_back({(j + 1) * tau, shift(scale(pj, -f * x0), -(2 * j + 2))});
  }
  return terms;
}

// Composite Simpson on [a, b] (n even) — the closed forms are polynomials between multiples of
// tau, so integrating piece by piece is exact up to the |.| kinks.
double simpson(const std::function<double(double)>& f, double a, double b, int n) {
  const double h = (b - a) / n;
  double s = f(a) + f(b);
  for (int i = 1; i < n; ++i) s += f(a + i * h) * (i % 2 ? 4.0 : 2.0);
  return s * h / 3.0;
}

double max_series_error(const TimeSeries& ts, const std::vector<DelayedTerm>& terms, double* ymax = nullptr) {
  double err = 0.0, m = 0.0;
  for (size_t i = 0; i < ts.t.size(); ++i) {
    const double exact = inverse_laplace(terms, ts.t[i]);
    err = std::max(err, std::abs(ts.y[i] - exact));
    m = std::max(m, std::abs(exact));
  }
  if (ymax) *ymax = m;
  return err;
}

MatrixPlant double_integrator() { return scalar_plant(1.0, 0.0, 0.0); }

}  // namespace

// ---- analytic cases -------------------------------------------------------------------------

struct PidCase {
  const char* name;
  double kp, ki, kd, ka;
  bool on_error;
};
class DoubleIntegratorPid : public ::testing::TestWithParam<PidCase> {};

// y(t), IAE and ISE of the delayed double integrator against the closed form, to 1e-6 (relative
// to the response scale). Covers: integrator state, derivative on measurement and on the error
// (reference impulse kd delta(t - tau)), acceleration feedback (neutral: x'' on both sides,
// J = -ka), and acceleration on the error (delta' => jumps of x, a geometric chain of impulses).
TEST_P(DoubleIntegratorPid, MatchesMethodOfSteps) {
  const PidCase c = GetParam();
  const double tau = 1.0, T = 6.0;
  SimulationOptions o;
  o.scenario = Scenario::Tracking;
  o.horizon = T;
  o.setpoint = SetpointWeights::derivative_on(c.on_error ? DerivativeOn::Error : DerivativeOn::Measurement);
  o.record = true;
  Simulator sim(double_integrator(), ctrl(c.ka != 0.0 ? "PIDA" : "PID"), tau, o);
  Eigen::VectorXd theta = c.ka != 0.0 ? vec({c.kp, c.ki, c.kd, c.ka}) : vec({c.kp, c.ki, c.kd});
  SimulationResult res = sim.simulate(theta);
  ASSERT_FALSE(res.indices.diverged);
  ASSERT_TRUE(res.series);
  const auto terms = pid_double_integrator(c.kp, c.ki, c.kd, c.ka, c.on_error, tau, T);
  double ymax = 0;
  const double err = max_series_error(*res.series, terms, &ymax);
  EXPECT_LT(err, 1e-6 * std::max(1.0, ymax)) << c.name;
  EXPECT_NEAR(res.series->t.back(), T, 1e-12);
  // Indices: polynomial pieces between the jumps at multiples of tau.
  auto e = [&](double t) { return 1.0 - inverse_laplace(terms, t); };
  double ise = 0, iae = 0, itae = 0;
  for (int j = 0; j < static_cast<int>(T / tau + 0.5); ++j) {
    const double a = j * tau + 1e-13, b = (j + 1) * tau - 1e-13;
    ise += simpson([&](double t) { return e(t) * e(t); }, a, b, 20000);
    iae += simpson([&](double t) { return std::abs(e(t)); }, a, b, 20000);
    itae += simpson([&](double t) { return t * std::abs(e(t)); }, a, b, 20000);
  }
  EXPECT_NEAR(res.indices.ise, ise, 1e-6 * ise) << c.name;
  EXPECT_NEAR(res.indices.iae, iae, 1e-6 * iae) << c.name;
  EXPECT_NEAR(res.indices.itae, itae, 1e-6 * itae) << c.name;
  EXPECT_NEAR(res.indices.final_value, inverse_laplace(terms, T), 1e-6 * std::max(1.0, ymax));
  EXPECT_EQ(res.indices.impulsive_control, c.on_error && (c.kd != 0 || c.ka != 0));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, DoubleIntegratorPid,
    ::testing::Values(PidCase{"P", 0.3, 0.0, 0.0, 0.0, false}, PidCase{"PID_measurement", 0.3, 0.05, 0.4, 0.0, false},
                      PidCase{"PID_error", 0.3, 0.05, 0.4, 0.0, true},
                      PidCase{"PIDA_measurement", 0.3, 0.05, 0.4, 0.2, false},
                      PidCase{"PIDA_error", 0.3, 0.05, 0.4, -0.3, true}),
    [](const ::testing::TestParamInfo<PidCase>& i) { return std::string(i.param.name); });

// RE regulation from an initial condition, zero control history (u = 0 for t < tau).
TEST(SimulationAnalytic, StateFeedbackRegulationDoubleIntegrator) {
  const double tau = 0.8, T = 5.0, f = -0.4, g = -0.25, x0 = 0.3, v0 = -0.1;
  SimulationOptions o;
  o.scenario = Scenario::Regulation;
  o.horizon = T;
  o.x0 = vec({x0});
  o.v0 = vec({v0});
  o.record = true;
  Simulator sim(double_integrator(), ctrl("RE"), tau, o);
  SimulationResult res = sim.simulate(vec({f, g}));
  double ymax = 0;
  const double err = max_series_error(*res.series, re_double_integrator(f, g, x0, v0, tau, T), &ymax);
  EXPECT_LT(err, 1e-6 * ymax);
}

// The 1-DOF undamped oscillator x'' + w^2 x = g x(t - tau) from x(0) = x0: on [0, tau] free,
// x = x0 cos(wt); on [tau, 2 tau] resonant forcing, x = x0 cos(wt) + g x0 (t - tau) sin(w (t - tau)) / (2w).
TEST(SimulationAnalytic, UndampedOscillatorFirstTwoIntervals) {
  const double w = 2.0, tau = 0.7, g = -0.6, x0 = 0.5;
  SimulationOptions o;
  o.scenario = Scenario::Regulation;
  o.horizon = 2 * tau;
  o.x0 = vec({x0});
  o.record = true;
  Simulator sim(scalar_plant(1.0, 0.0, w * w), ctrl("RE"), tau, o);
  SimulationResult res = sim.simulate(vec({0.0, g}));
  const TimeSeries& ts = *res.series;
  double err = 0;
  for (size_t i = 0; i < ts.t.size(); ++i) {
    const double t = ts.t[i];
    double x = x0 * std::cos(w * t);
    if (t > tau) x += g * x0 * (t - tau) * std::sin(w * (t - tau)) / (2 * w);
    err = std::max(err, std::abs(ts.y[i] - x));
  }
  EXPECT_LT(err, 1e-6 * x0);
}

// tau = 0: the closed loop x'' + kd x' + kp x = kp (derivative on the measurement) in closed form.
TEST(SimulationAnalytic, NoDelayPdMatchesClosedForm) {
  const double kp = 4.0, kd = 1.2, T = 10.0;
  SimulationOptions o;
  o.horizon = T;
  o.record = true;
  Simulator sim(double_integrator(), ctrl("PID"), 0.0, o);
  SimulationResult res = sim.simulate(vec({kp, 0.0, kd}));
  EXPECT_EQ(res.steps_per_delay, 0);
  // y = 1 - e^{-a t} (cos(bt) + a/b sin(bt)), a = kd/2, b = sqrt(kp - a^2)
  const double a = kd / 2, b = std::sqrt(kp - a * a);
  double err = 0;
  for (size_t i = 0; i < res.series->t.size(); ++i) {
    const double t = res.series->t[i];
    err = std::max(err, std::abs(res.series->y[i] - (1 - std::exp(-a * t) * (std::cos(b * t) + a / b * std::sin(b * t)))));
  }
  EXPECT_LT(err, 1e-9);
  // Overshoot of the second-order step: exp(-pi zeta / sqrt(1 - zeta^2)), zeta = kd / (2 sqrt(kp)).
  const double zeta = kd / (2 * std::sqrt(kp));
  EXPECT_NEAR(res.indices.overshoot, 100 * std::exp(-M_PI * zeta / std::sqrt(1 - zeta * zeta)), 1e-6);
  // 2% settling: the last time |e| = 0.02 is a root of the closed form; check |e| there.
  const double ts = res.indices.settling_time;
  EXPECT_TRUE(res.indices.settled);
  EXPECT_NEAR(std::abs(std::exp(-a * ts) * (std::cos(b * ts) + a / b * std::sin(b * ts))), 0.02, 1e-7);
  // ... and the envelope bound e^{-a t} sqrt(1 + a^2/b^2) <= 0.02 holds from a little later on.
  EXPECT_LT(ts, std::log(std::sqrt(1 + a * a / (b * b)) / 0.02) / a + 1e-9);
  EXPECT_NEAR(res.indices.peak_control, kp, 1e-12);  // v(0+) = kp (r - 0): the largest |v|
}

// ---- the reference problems: accuracy under step refinement -----------------------------------

struct RefCase {
  const char* name;
  const char* controller;
  std::vector<double> gains;
};

static MatrixPlantData ref_plant(const std::string& problem, double* tau, Eigen::VectorXd* x0) {
  MatrixPlantData d;
  const Eigen::MatrixXd I2 = Eigen::MatrixXd::Identity(2, 2);
  if (problem == "mass_spring_1dof") {
    d = {Eigen::MatrixXd::Constant(1, 1, 1.0), Eigen::MatrixXd::Constant(1, 1, 0.01),
         Eigen::MatrixXd::Constant(1, 1, 5.0), vec({1}), vec({1})};
    *tau = 0.1;
    *x0 = vec({0.3});
  } else if (problem == "three_dof_tau07") {
    d = {10 * Eigen::MatrixXd::Identity(3, 3), Eigen::Vector3d(5, 2.5, 0.5).asDiagonal(),
         mat(3, {1500, -500, 0, -500, 600, -100, 0, -100, 100}), vec({1, 0, 0}), vec({1, 0, 0})};
    *tau = 0.7;
    *x0 = vec({1, 0, 0});
  } else if (problem == "unstable_two_dof_tau05") {
    d = {mat(2, {10, 0, 0, 11}), mat(2, {4, 1, 1, 5}), mat(2, {8, 4, -4, 9}), vec({-1, 1}), vec({1, 0})};
    *tau = 0.5;
  } else {
    const double c12 = problem == "two_dof_tau05" ? -0.9 : problem == "two_dof_tau5" ? -0.9999 : -1.0;
    const bool b2 = problem == "two_dof_tau05" || problem == "two_dof_tau5";
    d = {I2, mat(2, {1, c12, c12, 1}), mat(2, {3, -2, -2, 3}), b2 ? vec({0, 1}) : vec({1, 0}),
         (b2 || problem == "two_dof_noncolocated_tau5") ? vec({0, 1}) : vec({1, 0})};
    *tau = problem == "two_dof_tau05" || problem == "unstable_two_dof_tau05" ? 0.5 : 5.0;
  }
  return d;
}

struct Refined {
  std::string problem, controller;
  std::vector<double> gains;
};

// problems.md published designs, each in its default scenario over 100 s (regulation from the
// problem's x0 for RE/RD, unit step for PID): halving the step changes IAE (and ISE, ITAE) by
// less than 1e-4 relative. (The scheme is O(h^4): halving should change them by far less.)
TEST(SimulationRefinement, HalvingTheStepChangesIaeBelow1e4OnReferenceProblems) {
  const std::vector<Refined> cases = {
      {"mass_spring_1dof", "RE", {-2.6097, -5.9599}},  {"mass_spring_1dof", "RE", {-4.4300, -6.1675}},
      {"mass_spring_1dof", "RD", {-0.0057, 0.0015}},   {"mass_spring_1dof", "RD", {-0.3656, -4.1493}},
      {"mass_spring_1dof", "PID", {1.4160, 1.5225, 0.8718}},
      {"three_dof_tau07", "RE", {0.0147, 6.9622, 6.432, 3.0064, -3.9902, 8.8771}},
      {"three_dof_tau07", "RD", {0.9339, 1.9985, 0.7368, 1.1439, 1.1929, -1.0453}},
      {"two_dof_colocated_tau5", "PID", {0.5710, 0.2829, 0.4713}},
      {"two_dof_colocated_tau5", "PID", {0.5193, 0.2424, 0.1804}},
      {"two_dof_noncolocated_tau5", "PID", {0.5878, 0.3866, 0.5382}},
      {"unstable_two_dof_tau05", "PID", {-4.4787, -3.3738, -11.1194}},
      {"unstable_two_dof_tau05", "PID", {-2.1975, -4.3664, -10.8658}},
      {"two_dof_tau5", "PID", {0.5146, 0.2539, 0.4016}},
      {"two_dof_tau05", "PID", {1.7283, 1.0606, 1.9955}},
      {"two_dof_tau05", "PID", {0.4372, 0.7548, 1.8163}},
  };
  for (const auto& c : cases) {
    double tau;
    Eigen::VectorXd x0;
    MatrixPlant plant(ref_plant(c.problem, &tau, &x0));
    auto controller = ctrl(c.controller);
    SimulationOptions o;
    o.scenario = default_scenario(*controller);
    o.horizon = 100.0;
    o.x0 = x0;
    Simulator coarse(plant, controller, tau, o);
    o.steps_per_delay = 2 * coarse.steps_per_delay();
    Simulator fine(plant, controller, tau, o);
    Eigen::VectorXd theta = Eigen::Map<const Eigen::VectorXd>(c.gains.data(), static_cast<Eigen::Index>(c.gains.size()));
    const TimeIndices a = coarse.simulate(theta).indices, b = fine.simulate(theta).indices;
    SCOPED_TRACE(c.problem + " " + c.controller + " h = " + std::to_string(coarse.step()));
    ASSERT_FALSE(a.diverged);
    EXPECT_LT(std::abs(a.iae - b.iae), 1e-4 * b.iae);
    EXPECT_LT(std::abs(a.ise - b.ise), 1e-4 * b.ise);
    EXPECT_LT(std::abs(a.itae - b.itae), 1e-4 * b.itae);
    EXPECT_LT(std::abs(a.settling_time - b.settling_time), 1e-3 * std::max(1.0, b.settling_time));
    EXPECT_LT(std::abs(a.overshoot - b.overshoot), 1e-3 * std::max(1.0, b.overshoot));
  }
}

// Integral action: a stable PID loop has no steady-state error, for the step reference and for a
// step load disturbance; the Sherman-Morrison static gain says so exactly, here we check
// the simulated y(T) after the transients (decay rate from the dominant root).
TEST(SimulationSteadyState, StablePidHasNoSteadyStateError) {
  double tau;
  Eigen::VectorXd x0;
  MatrixPlant plant(ref_plant("two_dof_tau05", &tau, &x0));
  auto pid = ctrl("PID");
  const Eigen::VectorXd theta = vec({1.7283, 1.0606, 1.9955});
  Loop loop(std::make_shared<MatrixPlant>(plant), pid, tau);
  const RootReport roots = closed_loop_roots(loop, theta);
  ASSERT_LT(roots.spectral_abscissa, 0.0);
  // Horizon long enough for the slowest mode to decay to 1e-9 of its amplitude.
  const double T = std::min(2000.0, 21.0 / -roots.spectral_abscissa);
  for (Scenario sc : {Scenario::Tracking, Scenario::Load}) {
    SimulationOptions o;
    o.scenario = sc;
    o.horizon = T;
    Simulator sim(plant, pid, tau, o);
    const TimeIndices ix = sim.simulate(theta).indices;
    ASSERT_FALSE(ix.diverged);
    EXPECT_LT(std::abs(ix.steady_state_error), 1e-6) << to_string(sc) << " T = " << T;
    EXPECT_TRUE(ix.settled);
  }
  // Without integral action the load disturbance leaves the static offset
  // y = l (K + kp b l)^-1 b d  (static loop: K x = b (d - kp l x)).
  SimulationOptions o;
  o.scenario = Scenario::Load;
  o.horizon = T;
  Simulator sim(plant, pid, tau, o);
  const TimeIndices ix = sim.simulate(vec({1.7283, 0.0, 1.9955})).indices;
  const MatrixPlantData& d = plant.data();
  const double y_static = d.l.dot((d.K + 1.7283 * d.b * d.l.transpose()).lu().solve(d.b));
  EXPECT_NEAR(ix.final_value, y_static, 1e-6);
}

// problems.md: the RD F1 design of mass_spring_1dof is very weakly damped, decaying over minutes.
// The decay rate measured on the simulated peaks equals the real part of the dominant root.
TEST(SimulationDecay, RdF1DecaysOverMinutesAtTheDominantRootRate) {
  const double tau = 0.1;
  MatrixPlant plant = scalar_plant(1.0, 0.01, 5.0);
  const Eigen::VectorXd theta = vec({-0.0057, 0.0015});
  SimulationOptions o;
  o.scenario = Scenario::Regulation;
  o.horizon = 600.0;
  o.x0 = vec({0.3});
  o.record = true;
  Simulator sim(plant, ctrl("RD"), tau, o);
  const SimulationResult res = sim.simulate(theta);
  const TimeSeries& ts = *res.series;
  // Peaks of y: where x' changes sign from + to -, refined by the cubic through (x, x').
  std::vector<std::pair<double, double>> peaks;
  for (size_t i = 1; i < ts.t.size(); ++i) {
    const double d0 = ts.xdot[i - 1][0], d1 = ts.xdot[i][0];
    if (d0 > 0 && d1 <= 0) {
      const double s = d0 / (d0 - d1), h = ts.t[i] - ts.t[i - 1];
      peaks.push_back({ts.t[i - 1] + s * h, ts.y[i - 1] + d0 * s * h / 2});  // O(h^2) amplitude
    }
  }
  ASSERT_GT(peaks.size(), 100u);
  // Decay rate from peaks one minute and nine minutes in (the fast modes are long gone by then).
  auto near = [&](double t) {
    size_t best = 0;
    for (size_t i = 0; i < peaks.size(); ++i)
      if (std::abs(peaks[i].first - t) < std::abs(peaks[best].first - t)) best = i;
    return peaks[best];
  };
  const auto p1 = near(60.0), p2 = near(540.0);
  const double sigma_sim = std::log(p2.second / p1.second) / (p2.first - p1.first);
  Loop loop(std::make_shared<MatrixPlant>(plant), ctrl("RD"), tau);
  const RootReport roots = closed_loop_roots(loop, theta);
  ASSERT_FALSE(roots.roots.empty());
  const double sigma = roots.roots[0].real();
  const double time_constant = -1.0 / sigma;
  EXPECT_GT(time_constant, 60.0);   // minutes, not seconds
  EXPECT_LT(time_constant, 3600.0);
  EXPECT_NEAR(sigma_sim, sigma, 1e-3 * std::abs(sigma));
  EXPECT_NEAR(peaks.back().first - peaks[peaks.size() - 2].first, 2 * M_PI / roots.roots[0].imag(), 1e-3);
}

// An unstable closed loop is stopped early and every index is the documented finite penalty
// 1e6 (1 + T - t_stop), larger the earlier it blew up.
TEST(SimulationDivergence, UnstableDesignGetsFinitePenaltyFast) {
  MatrixPlant plant = scalar_plant(1.0, 0.01, 5.0);
  SimulationOptions o;
  o.horizon = 100.0;
  Simulator sim(plant, ctrl("PID"), 0.1, o);
  auto t0 = std::chrono::steady_clock::now();
  const SimulationResult bad = sim.simulate(vec({30.0, 5.0, 0.0}));   // far beyond the gain margin
  const SimulationResult worse = sim.simulate(vec({300.0, 5.0, 0.0}));
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  (void)secs;  // not asserted (no timing asserts): reported by the benchmark instead
  const TimeIndices& a = bad.indices;
  ASSERT_TRUE(a.diverged);
  EXPECT_LT(a.stop_time, 100.0);
  EXPECT_LT(bad.steps, 100.0 / bad.step);  // stopped early
  EXPECT_DOUBLE_EQ(a.iae, 1e6 * (1 + 100.0 - a.stop_time));
  for (double v : {a.iae, a.ise, a.itae, a.itse, a.overshoot, a.settling_time, a.peak_control, a.final_value})
    EXPECT_TRUE(std::isfinite(v) && v >= 1e6);
  EXPECT_TRUE(worse.indices.diverged);
  EXPECT_LT(worse.indices.stop_time, a.stop_time);
  EXPECT_GT(worse.indices.iae, a.iae);
  // A neutral loop with |J| = |f M^-1 b| > 1 (RD, f = -1.5) diverges through its chain of roots.
  SimulationOptions r;
  r.scenario = Scenario::Regulation;
  r.x0 = vec({0.3});
  Simulator rd(plant, ctrl("RD"), 0.1, r);
  const TimeIndices n = rd.simulate(vec({-1.5, 0.0})).indices;
  EXPECT_TRUE(n.diverged);
  EXPECT_LT(n.stop_time, 10.0);
}

// One Simulator, many gain vectors: results do not depend on what was simulated before
// (buffers are reset), and they equal a fresh Simulator's.
TEST(SimulationReuse, ResultsIndependentOfHistory) {
  double tau;
  Eigen::VectorXd x0;
  MatrixPlant plant(ref_plant("two_dof_colocated_tau5", &tau, &x0));
  SimulationOptions o;
  Simulator a(plant, ctrl("PID"), tau, o);
  const double first = a.simulate(vec({0.5710, 0.2829, 0.4713})).indices.iae;
  a.simulate(vec({5.0, 1.0, 1.0}));  // unstable in between
  a.simulate(vec({0.1, 0.0, 0.0}));
  EXPECT_EQ(a.simulate(vec({0.5710, 0.2829, 0.4713})).indices.iae, first);
  Simulator b(plant, ctrl("PID"), tau, o);
  EXPECT_EQ(b.simulate(vec({0.5710, 0.2829, 0.4713})).indices.iae, first);
}

// The regulated output can be any linear combination of the displacements; the scenario data
// must fit the plant.
TEST(SimulationOptionsCheck, OutputRowAndBadInput) {
  double tau;
  Eigen::VectorXd x0;
  MatrixPlant plant(ref_plant("three_dof_tau07", &tau, &x0));
  SimulationOptions o;
  o.scenario = Scenario::Regulation;
  o.x0 = x0;
  o.record = true;
  const Eigen::VectorXd theta = vec({0.0147, 6.9622, 6.432, 3.0064, -3.9902, 8.8771});
  Simulator s1(plant, ctrl("RE"), tau, o);
  const SimulationResult r1 = s1.simulate(theta);
  o.output_row = vec({0, 0, 1});
  Simulator s3(plant, ctrl("RE"), tau, o);
  const SimulationResult r3 = s3.simulate(theta);
  for (size_t i = 0; i < r3.series->t.size(); i += 97) EXPECT_DOUBLE_EQ(r3.series->y[i], r1.series->x[i][2]);
  SimulationOptions bad = o;
  bad.x0 = vec({1, 0});
  EXPECT_THROW(Simulator(plant, ctrl("RE"), tau, bad), Error);
  bad = o;
  bad.horizon = -1;
  EXPECT_THROW(Simulator(plant, ctrl("RE"), tau, bad), Error);
  bad = o;
  bad.horizon = std::nan("");
  EXPECT_THROW(Simulator(plant, ctrl("RE"), tau, bad), Error);
  EXPECT_THROW(Simulator(plant, ctrl("RE"), -0.1, o), Error);
  MatrixPlant singular({Eigen::MatrixXd::Zero(1, 1), Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Ones(1, 1),
                        vec({1}), vec({1})});
  EXPECT_THROW(Simulator(singular, ctrl("RE"), 0.1, SimulationOptions{}), Error);
  EXPECT_THROW(scenario_from_string("step"), Error);
  EXPECT_EQ(default_scenario(*ctrl("PIDA")), Scenario::Tracking);
  EXPECT_EQ(default_scenario(*ctrl("RD")), Scenario::Regulation);
}
