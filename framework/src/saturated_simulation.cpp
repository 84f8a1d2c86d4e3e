// Actuator saturation with anti-windup: the nonlinear simulation path (saturation.hpp,
// docs/method.md section 6). The linear kernel of simulation.cpp is exact for a linear loop; a
// saturated loop is not linear, so it gets this separate, simpler scheme:
//   - the same augmented loop X' = F X + G w + E r, v = H X + J w + Dr r (simulation.hpp, augment());
//   - the actuator w(t) = sat(v(t - tau)) + d(t); before the first control arrives (t < tau) w = d;
//   - the anti-windup correction added to the integrator rows of X' (saturation.hpp);
//   - classical fourth-order Runge-Kutta with the step h = tau / m (m >= 2 whole steps per delay,
//     h |lambda_max(F)| <= 0.05, h <= T/20000), the delayed command at the stage times read from the stored grid
//     values of v (the half-step value from the quadratic through the three grid values that start
//     at the stage's delayed interval, so no interpolation reaches back across t = 0, where v jumps);
//   - the indices by the linear kernel's own index kernel (index_kernel.hpp): e over each step the
//     cubic Hermite interpolant of (e, e') at the grid points (e' = -l x', exact from the state),
//     integrated exactly, |e| split at its roots (fourth order, like the scheme).
// Where the saturation switches, the right-hand side has a kink: the scheme is then second order
// locally; far from the limits (or with very large limits) it is fourth order, and it matches the
// exact linear simulator (tests/test_saturation.cpp).
#include "saturated_simulation.hpp"

#include "index_kernel.hpp"
#include "number_text.hpp"

#include <algorithm>
#include <cmath>

#include <receptune/error.hpp>

namespace receptune {

namespace {

struct AntiWindupLaw {
  AntiWindup mode = AntiWindup::None;
  std::vector<int> integrators;  ///< controller states with a zero row of A
  Eigen::VectorXd k;             ///< back-calculation direction Cc_I^T / |Cc_I|^2 (over all nc states)
  double Tt = 1.0;
};

AntiWindupLaw anti_windup_law(const MatrixPlantData& p, const ControllerStateSpace& law, double tau,
                              const Saturation& s) {
  AntiWindupLaw a;
  a.mode = s.anti_windup;
  const Eigen::Index nc = law.A.rows();
  a.k = Eigen::VectorXd::Zero(nc);
  double norm2 = 0.0;
  for (Eigen::Index j = 0; j < nc; ++j)
    if (law.A.row(j).isZero(0.0) && law.C[j] != 0.0) {
      a.integrators.push_back(static_cast<int>(j));
      norm2 += law.C[j] * law.C[j];
    }
  for (int j : a.integrators) a.k[j] = norm2 > 0 ? law.C[j] / norm2 : 0.0;
  // Default Tt: a PID-like law (one integrator state): ki = Cc, kp = Dr, kd from the velocity part
  // of Dz along the sensor row.
  double Tt = tau > 0 ? tau : 1.0;
  if (nc == 1 && a.integrators.size() == 1) {
    const int n = static_cast<int>(p.M.rows());
    const double ki = law.C[0], kp = law.Dr;
    const double ll = p.l.squaredNorm();
    const double kd = ll > 0 ? -law.Dz.segment(n, n).dot(p.l) / ll : 0.0;
    if (kd != 0.0) Tt = std::sqrt(std::abs(kd / ki));
    else if (kp != 0.0) Tt = std::abs(kp / ki);
  }
  a.Tt = s.tracking_time > 0 ? s.tracking_time : Tt;
  return a;
}

}  // namespace

SimulationResult simulate_saturated(const MatrixPlantData& plant, const ControllerStateSpace& law, double tau,
                                    const SimulationOptions& o, const Eigen::RowVectorXd& out_row) {
  const Saturation& sat = o.saturation;
  sat.validate();
  // A lagged law (ControllerStateSpace::lag) as its plain form: its lag state p~ = v - (Dr1/lag) r
  // is the last controller state; the anti-windup acts on the integrators of the lagged law.
  const AugmentedLoop al = augment(plant, law);
  const int n = al.n, nc = al.nc, N = 2 * n + nc;
  const bool lagged = law.lag > 0.0 && nc > law.A.rows();
  if (tau == 0.0 && al.J != 0.0)
    throw Error("saturation: a structure that feeds back x'' (neutral) needs a delay > 0 to be simulated saturated");
  AntiWindupLaw aw = anti_windup_law(plant, law, tau, sat);
  aw.k.conservativeResize(nc);
  if (lagged) aw.k[nc - 1] = 0.0;
  const double T = o.horizon;
  const bool tracking = o.scenario == Scenario::Tracking;
  const double r = tracking ? o.reference : 0.0;
  const double dist = o.scenario == Scenario::Load ? o.disturbance : 0.0;
  const double y_target = tracking ? r : 0.0;

  // Step.
  const double omega = N > 0 ? al.F.eigenvalues().cwiseAbs().maxCoeff() : 0.0;
  double hmax = o.max_step > 0 ? o.max_step : T / 20000.0;
  if (omega > 0) hmax = std::min(hmax, 0.05 / omega);
  if (lagged) hmax = std::min(hmax, 0.05 * law.lag);  // (its pole -1/lag, whatever the eigensolver says)
  int m = 0;
  double h = hmax;
  // (bounded before any integer conversion: a fast mode or lag asks for astronomically many steps)
  if (!(std::max(T, tau) / hmax <= 2e7)) {
    std::string why;
    if (lagged && std::max(T, tau) / (0.05 * law.lag) > 2e7)
      why = " (the law's output lag, e.g. a PIDF filter Tf, of " + detail::short_number(law.lag) +
            " s needs h <= 0.05 Tf on the saturated path: docs/method.md section 6)";
    throw Error("saturated simulation: " + detail::short_number(std::ceil(std::max(T, tau) / hmax)) +
                " steps needed" + why + "; shorten the horizon");
  }
  if (tau > 0) {
    m = std::max(2, static_cast<int>(std::ceil(tau / hmax - 1e-9)));
    if (o.steps_per_delay > 0) m = std::max(2, o.steps_per_delay);
    h = tau / m;
  }
  const double nsteps = std::ceil(T / h - 1e-9);
  if (nsteps > 2e7)
    throw Error("saturated simulation: " + detail::short_number(nsteps) + " steps needed; shorten the horizon");
  const long steps = std::max(1L, static_cast<long>(nsteps));

  SimulationResult res;
  res.step = h;
  res.steps_per_delay = m;
  res.steps = steps;
  TimeIndices& ix = res.indices;
  TimeSeries* ts = nullptr;
  if (o.record) {
    res.series.emplace();
    ts = &*res.series;
  }

  Eigen::VectorXd X = Eigen::VectorXd::Zero(N);
  if (o.scenario == Scenario::Regulation) {
    if (o.x0.size()) X.head(n) = o.x0;
    if (o.v0.size()) X.segment(n, n) = o.v0;
  }
  // A lagged law starts in equilibrium with the initial state: v(0-) = s(0-), so p~(0) = s(0-).
  if (lagged) X[N - 1] = law.C.dot(X.segment(2 * n, law.A.rows())) + law.Dz.head(2 * n).dot(X.head(2 * n));
  Eigen::FullPivLU<Eigen::MatrixXd> klu(plant.K);
  double compliance = klu.isInvertible() ? klu.solve(plant.b).cwiseAbs().maxCoeff() : 1.0;
  if (!std::isfinite(compliance)) compliance = 1.0;
  const double x0max = X.head(2 * n).size() ? X.head(2 * n).cwiseAbs().maxCoeff() : 0.0;
  const double bound = o.divergence_factor * std::max(1.0, x0max) * std::max(1.0, compliance) *
                       std::max({1.0, std::abs(r), std::abs(dist), std::isfinite(sat.hi) ? std::abs(sat.hi) : 1.0,
                                 std::isfinite(sat.lo) ? std::abs(sat.lo) : 1.0});

  // Velocities are displacements times a frequency: their bound scales with the fastest mode.
  const double velocity_scale = std::max(1.0, omega);
  std::vector<double> vh(static_cast<std::size_t>(steps) + 1, 0.0);
  // The actuator at t_k + c h (c in {0, 1/2, 1}); `right`: the right limit at a grid point.
  auto actuator = [&](long k, double c, const Eigen::VectorXd& Xs) -> double {
    if (tau == 0.0) return sat(al.H.dot(Xs) + al.Dr * r) + dist;
    const long j = k - m;  // delayed interval [t_j, t_{j+1}]
    double vd;
    if (c == 0.0) {
      if (j < 0) return dist;
      vd = vh[static_cast<std::size_t>(j)];
    } else if (c == 1.0) {
      if (j + 1 <= 0) return dist;  // v(0-) = 0: nothing sent before t = 0
      vd = vh[static_cast<std::size_t>(j + 1)];
    } else {
      if (j < 0) return dist;
      vd = (3.0 * vh[static_cast<std::size_t>(j)] + 6.0 * vh[static_cast<std::size_t>(j + 1)] -
            vh[static_cast<std::size_t>(j + 2)]) / 8.0;
    }
    return sat(vd) + dist;
  };
  Eigen::VectorXd k1(N), k2(N), k3(N), k4(N), Xs(N);
  auto rhs = [&](const Eigen::VectorXd& Xv, double w, Eigen::VectorXd& out) {
    out.noalias() = al.F * Xv;
    out += al.G * w + al.E * r;
    if (aw.integrators.empty() || aw.mode == AntiWindup::None) return;
    const double v = al.H.dot(Xv) + al.J * w + al.Dr * r;
    const double excess = v - sat(v);
    if (excess == 0.0) return;
    if (aw.mode == AntiWindup::BackCalculation) {
      out.tail(nc) -= aw.k * (excess / aw.Tt);
    } else {
      for (int j : aw.integrators)
        if (law.C[j] * out[2 * n + j] * excess > 0) out[2 * n + j] = 0.0;  // would wind further
    }
  };

  auto record = [&](double t, double y, double v, double w) {
    if (!ts) return;
    ts->t.push_back(t);
    ts->r.push_back(tracking ? r : 0.0);
    ts->y.push_back(y);
    ts->e.push_back((tracking ? r : 0.0) - y);
    ts->u.push_back(v);
    ts->w.push_back(w);
    ts->x.push_back(X.head(n));
    ts->xdot.push_back(X.segment(n, n));
  };

  std::vector<double> ys(static_cast<std::size_t>(steps) + 1), dys(static_cast<std::size_t>(steps) + 1);
  double w0 = actuator(0, 0.0, X);
  vh[0] = al.H.dot(X) + al.J * w0 + al.Dr * r;
  ys[0] = out_row.dot(X.head(n));
  dys[0] = out_row.dot(X.segment(n, n));
  double peak_u = std::abs(w0 - dist);
  record(0.0, ys[0], vh[0], w0);
  bool diverged = false;
  double t_stop = T;
  long last = steps;
  for (long k = 0; k < steps; ++k) {
    const double wa = actuator(k, 0.0, X), wm = actuator(k, 0.5, X), wb_hint = actuator(k, 1.0, X);
    rhs(X, wa, k1);
    Xs = X + 0.5 * h * k1;
    rhs(Xs, tau == 0.0 ? actuator(k, 0.5, Xs) : wm, k2);
    Xs = X + 0.5 * h * k2;
    rhs(Xs, tau == 0.0 ? actuator(k, 0.5, Xs) : wm, k3);
    Xs = X + h * k3;
    rhs(Xs, tau == 0.0 ? actuator(k, 1.0, Xs) : wb_hint, k4);
    X += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    const double wk = actuator(k + 1, 0.0, X);  // right limit at t_{k+1}
    const std::size_t i = static_cast<std::size_t>(k + 1);
    vh[i] = al.H.dot(X) + al.J * wk + al.Dr * r;
    ys[i] = out_row.dot(X.head(n));
    dys[i] = out_row.dot(X.segment(n, n));
    peak_u = std::max(peak_u, std::abs(wk - dist));
    if (!std::isfinite(vh[i]) || !X.allFinite() || X.head(n).cwiseAbs().maxCoeff() > bound ||
        X.segment(n, n).cwiseAbs().maxCoeff() > bound * velocity_scale || std::abs(vh[i]) > bound) {
      diverged = true;
      t_stop = (k + 1) * h;
      last = k + 1;
      break;
    }
    if (ts && ((k + 1) % std::max(1, o.record_every) == 0 || k + 1 == steps)) record((k + 1) * h, ys[i], vh[i], wk);
  }
  if (diverged) {
    const double pen = o.divergence_penalty * (1.0 + std::max(0.0, T - t_stop));
    ix.iae = ix.ise = ix.itae = ix.itse = pen;
    ix.overshoot = ix.settling_time = ix.peak_control = ix.peak_output = pen;
    ix.final_value = ix.steady_state_error = pen;
    ix.settled = false;
    ix.diverged = true;
    ix.stop_time = t_stop;
    return res;
  }
  // ---- indices: the index kernel over the steps, from (e, e') = (y_target - y, -y') on the grid ----
  const double Tend = steps * h;
  detail::Accumulator acc;
  double trace[4 * detail::Accumulator::kMaxSteps];
  for (long k0 = 0; k0 < last; k0 += detail::Accumulator::kMaxSteps) {
    const int count = static_cast<int>(std::min<long>(detail::Accumulator::kMaxSteps, last - k0));
    for (int j = 0; j < count; ++j) {
      const std::size_t a = static_cast<std::size_t>(k0 + j);
      trace[4 * j] = y_target - ys[a];
      trace[4 * j + 1] = -dys[a];
      trace[4 * j + 2] = y_target - ys[a + 1];
      trace[4 * j + 3] = -dys[a + 1];
    }
    acc.add_steps(trace, nullptr, k0, count, h, 1.0);
  }
  double peak_y = 0;
  for (long k = 0; k <= last; ++k) peak_y = std::max(peak_y, std::abs(y_target - ys[static_cast<std::size_t>(k)]));
  ix.iae = acc.iae;
  ix.ise = acc.ise;
  ix.itae = acc.itae;
  ix.itse = acc.itse;
  ix.peak_control = peak_u;
  ix.peak_output = peak_y;
  ix.final_value = ys[static_cast<std::size_t>(last)];
  ix.steady_state_error = y_target - ix.final_value;
  ix.stop_time = Tend;
  // Overshoot (simulation.hpp's definitions, on the grid values).
  const double y0 = ys[0];
  if (tracking) {
    const double dir = r - y0 >= 0 ? 1.0 : -1.0, ref = std::abs(r - y0);
    double over = 0.0;
    for (long k = 0; k <= last; ++k) over = std::max(over, dir * (ys[static_cast<std::size_t>(k)] - r));
    ix.overshoot = ref > 0 ? 100.0 * over / ref : 0.0;
  } else {
    long k0 = 0;
    while (k0 <= last && ys[static_cast<std::size_t>(k0)] == 0.0) ++k0;
    if (k0 <= last) {
      const double sgn = ys[static_cast<std::size_t>(k0)] > 0 ? 1.0 : -1.0;
      double first = std::abs(y0), opp = 0.0;
      bool crossed = false;
      for (long k = k0; k <= last; ++k) {
        const double y = sgn * ys[static_cast<std::size_t>(k)];
        if (y < 0) crossed = true;
        if (!crossed && y0 == 0.0) first = std::max(first, y);
        if (crossed) opp = std::max(opp, -y);
      }
      ix.overshoot = first > 0 ? 100.0 * opp / first : 0.0;
    }
  }
  // 2 % settling time: after the last sample outside the band.
  const double scale = tracking ? std::abs(r) : peak_y;
  const double band = o.settling_band * scale;
  long out_last = -1;
  for (long k = 0; k <= last; ++k)
    if (std::abs(ys[static_cast<std::size_t>(k)] - y_target) > band) out_last = k;
  ix.settled = out_last < last;
  ix.settling_time = out_last < 0 ? 0.0 : std::min(Tend, (out_last + 1) * h);
  if (!ix.settled) ix.settling_time = Tend;
  return res;
}

}  // namespace receptune
