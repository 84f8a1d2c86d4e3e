// The modal path of the exact delayed simulation (modal_simulation.hpp; the scheme is
// simulation.cpp's, see there). In modal coordinates x = Phi q the plant state is n independent
// pairs (q_k, q_k'), q_k'' + d_k q_k' + w_k^2 q_k = beta_k w, and the controller sees
//     z = [x; x'; x''] = [Phi q; Phi q'; Phi (beta w - D q' - W^2 q)],
// so   xc' = A xc + Uq q + Uv q' + gc w + Br r,   v = Cc xc + hu q + hv q' + J w + Dr r
// with Uq = Pz_x - Pz_a W^2, Uv = Pz_v - Pz_a D, gc = Pz_a beta (Pz = Bz blkdiag(Phi)) and hu, hv
// the same for Dz. e^{Fh} of this block-triangular F is e^{A_k h} on each mode, e^{A h} on the
// controller, and the controller's response to each mode's state, all from one (2 + nc + 4)-square
// Van Loan exponential per mode (the 4: the input monomials 1, s, s^2, s^3 over the step) plus one
// (nc + 5)-square for the controller's own inputs.
#include "balance.hpp"
#include "modal_simulation.hpp"

#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>
#include <limits>

#include <receptune/error.hpp>

#include "index_kernel.hpp"
#include "modal_form.hpp"
#include "number_text.hpp"

namespace receptune {

struct ModalSimulation::Discretisation {
  Eigen::MatrixXd A, Bz;  // the key: the law's (A, Bz, Br)
  Eigen::VectorXd Br;
  Eigen::VectorXd e00, e01, e10, e11;  // e^{A_k h}
  Eigen::MatrixXd gq, gv;              // n x 4: q, q' responses to (w0, h w0', w1, h w1')
  Eigen::MatrixXd psi_q, psi_v;        // nc x n: xc(h) gets psi_q q + psi_v q'
  Eigen::MatrixXd eA;                  // e^{A h}
  Eigen::MatrixXd gam_c;               // nc x 5: xc responses to (w0, h w0', w1, h w1', r)
  Eigen::MatrixXd Uq, Uv;              // nc x n
  Eigen::VectorXd gc;                  // nc
};

namespace {

/// p(s) = a + b s + c s^2 + d s^3 on one step, s in [0, 1].
struct Cubic {
  double a, b, c, d;
  double operator()(double s) const { return a + s * (b + s * (c + s * d)); }
  double slope(double s) const { return b + s * (2.0 * c + 3.0 * d * s); }
  double P1(double s) const { return s * (a + s * (b / 2 + s * (c / 3 + s * d / 4))); }
  double P2(double s) const { return s * s * (a / 2 + s * (b / 3 + s * (c / 4 + s * d / 5))); }
};

Cubic hermite_cubic(double p0, double dp0, double p1, double dp1, double h) {
  const double m0 = h * dp0, m1 = h * dp1;
  return {p0, m0, -3.0 * p0 - 2.0 * m0 + 3.0 * p1 - m1, 2.0 * p0 + m0 - 2.0 * p1 + m1};
}

// Points in [0, se] where p can change monotonicity or sign: ends, critical points, roots on
// the monotone pieces (bisection, 100 halvings at most). Ascending, at most 7.
int breakpoints(const Cubic& p, double se, double out[8]) {
  double pts[4];
  int np = 0;
  pts[np++] = 0.0;
  const double A = 3.0 * p.d, B = 2.0 * p.c, C = p.b;
  double r[2];
  int k = 0;
  if (std::abs(A) > 1e-14 * (std::abs(A) + std::abs(B) + std::abs(C))) {
    const double disc = B * B - 4.0 * A * C;
    if (disc >= 0.0) {
      const double q = -0.5 * (B + std::copysign(std::sqrt(disc), B));
      r[k++] = q / A;
      if (q != 0.0) r[k++] = C / q;
    }
  } else if (B != 0.0) {
    r[k++] = -C / B;
  }
  std::sort(r, r + k);
  for (int i = 0; i < k; ++i)
    if (r[i] > 0.0 && r[i] < se) pts[np++] = r[i];
  pts[np++] = se;
  int m = 0;
  for (int i = 0; i + 1 < np; ++i) {
    out[m++] = pts[i];
    double lo = pts[i], hi = pts[i + 1];
    const double flo = p(lo);
    if ((flo < 0.0 && p(hi) > 0.0) || (flo > 0.0 && p(hi) < 0.0)) {
      for (int it = 0; it < 100 && hi - lo > 1e-16; ++it) {
        const double mid = 0.5 * (lo + hi);
        ((p(mid) < 0.0) == (flo < 0.0) ? lo : hi) = mid;
      }
      out[m++] = 0.5 * (lo + hi);
    }
  }
  out[m++] = se;
  return m;
}

struct Indices {
  double iae = 0, ise = 0, itae = 0, itse = 0, vmax = 0;
  double emax = -std::numeric_limits<double>::infinity(), emin = std::numeric_limits<double>::infinity();

  // Step [t0, t0 + h se] of e = p: |e| and t |e| piecewise between sign changes, e^2 exactly.
  void add(const Cubic& p, double t0, double h, double se) {
    double b[8];
    const int nb = breakpoints(p, se, b);
    double a1 = 0, a2 = 0;
    for (int i = 0; i < nb; ++i) {
      const double v = p(b[i]);
      emax = std::max(emax, v);
      emin = std::min(emin, v);
      if (i + 1 < nb) {
        const double sg = p(0.5 * (b[i] + b[i + 1])) >= 0.0 ? 1.0 : -1.0;
        a1 += sg * (p.P1(b[i + 1]) - p.P1(b[i]));
        a2 += sg * (p.P2(b[i + 1]) - p.P2(b[i]));
      }
    }
    iae += h * a1;
    itae += h * (t0 * a1 + h * a2);
    const double q[7] = {p.a * p.a, 2 * p.a * p.b, p.b * p.b + 2 * p.a * p.c, 2 * p.a * p.d + 2 * p.b * p.c,
                         p.c * p.c + 2 * p.b * p.d, 2 * p.c * p.d, p.d * p.d};
    double i0 = 0, i1 = 0, sp = se;
    for (int i = 0; i < 7; ++i, sp *= se) {
      i0 += q[i] * sp / (i + 1);
      i1 += q[i] * sp * se / (i + 2);
    }
    ise += h * i0;
    itse += h * (t0 * i0 + h * i1);
  }
  void add_control(const Cubic& c, double se) {
    double b[8];
    const int nb = breakpoints(c, se, b);
    for (int i = 0; i < nb; ++i) vmax = std::max(vmax, std::abs(c(b[i])));
  }
};

// The Hermite basis (w0, h w0', w1, h w1') from the responses R_j to the monomials s^j.
void hermite_basis(const Eigen::Ref<const Eigen::MatrixXd>& R, Eigen::Ref<Eigen::MatrixXd> out) {
  out.col(0) = R.col(0) - 3.0 * R.col(2) + 2.0 * R.col(3);
  out.col(1) = R.col(1) - 2.0 * R.col(2) + R.col(3);
  out.col(2) = 3.0 * R.col(2) - 2.0 * R.col(3);
  out.col(3) = R.col(3) - R.col(2);
}

}  // namespace

bool ModalSimulation::applies(const MatrixPlant& plant, double tau, const SimulationOptions& o) {
  // Up to kDenseSimulationDofs the dense simulator is kept: its step also follows the control
  // law's own modes (a fast PIDF filter), which this path's plant-only step does not.
  return plant.dofs() > kDenseSimulationDofs && plant.modes() && tau > 0 && std::isfinite(tau) &&
         !o.saturation.active();
}

std::shared_ptr<ModalSimulation> ModalSimulation::make(const MatrixPlant& plant, double tau, const SimulationOptions& o) {
  if (!applies(plant, tau, o)) return nullptr;
  auto s = std::shared_ptr<ModalSimulation>(new ModalSimulation());
  s->modes_ = plant.modes();
  const ModalForm& f = *s->modes_;
  const MatrixPlantData& d = plant.data();
  s->mass_ = d.M.diagonal();
  s->tau_ = tau;
  s->opt_ = o;
  // The step rule and limits of simulation.cpp (h |lambda_max| <= step_accuracy, at most 2e7 steps).
  double omega = 0.0;
  for (const cplx& p : plant.poles().all) omega = std::max(omega, std::abs(p));
  double hmax = o.max_step > 0 ? o.max_step : o.horizon / 400.0;
  if (omega > 0) hmax = std::min(hmax, o.step_accuracy / omega);
  s->velocity_scale_ = std::max(1.0, omega);
  constexpr double kMaxSteps = 2e7;
  const double m = o.steps_per_delay > 0 ? o.steps_per_delay : std::ceil(tau / hmax - 1e-9);
  if (!(m <= kMaxSteps))
    throw Error("simulation: the delay tau = " + detail::short_number(tau) + " s needs " + detail::short_number(m) +
                " steps of input history (step " + detail::short_number(hmax) + " s), more than the limit of " +
                detail::short_number(kMaxSteps) + "; shorten the delay or the horizon, or set max_step");
  s->m_ = std::max(static_cast<int>(m), 1);
  s->h_ = tau / s->m_;
  const double nsteps = std::ceil(o.horizon / s->h_ - 1e-9);
  if (!(nsteps <= kMaxSteps))
    throw Error("simulation: the horizon " + detail::short_number(o.horizon) + " s needs " +
                detail::short_number(nsteps) + " steps of " + detail::short_number(s->h_) +
                " s, more than the limit of " + detail::short_number(kMaxSteps) +
                "; shorten the horizon or increase the step (steps_per_delay/max_step)");
  s->steps_ = std::max(1L, static_cast<long>(nsteps));
  // Static compliance ||K^-1 b|| = ||Phi W^-2 beta|| (no rigid-body mode), the divergence scale.
  if ((f.omega2.array() > 0).all()) {
    const double c = (f.phi * f.input.cwiseQuotient(f.omega2)).cwiseAbs().maxCoeff();
    if (std::isfinite(c)) s->compliance_ = c;
  }
  s->out_ = f.phi.transpose() * (o.output_row.size() ? o.output_row : d.l);
  s->amp_ = f.phi.cwiseAbs().colwise().maxCoeff().transpose();
  return s;
}

std::shared_ptr<const ModalSimulation::Discretisation> ModalSimulation::discretisation(const ControllerStateSpace& law) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (cache_ && cache_->A.rows() == law.A.rows() && cache_->A == law.A && cache_->Bz == law.Bz && cache_->Br == law.Br)
    return cache_;
  const ModalForm& f = *modes_;
  const int n = f.size(), nc = static_cast<int>(law.A.rows());
  const double h = h_;
  auto D = std::make_shared<Discretisation>();
  D->A = law.A;
  D->Bz = law.Bz;
  D->Br = law.Br;
  const Eigen::MatrixXd Px = law.Bz.leftCols(n) * f.phi, Pv = law.Bz.middleCols(n, n) * f.phi,
                        Pa = law.Bz.rightCols(n) * f.phi;
  D->Uq = Px - Pa * f.omega2.asDiagonal();
  D->Uv = Pv - Pa * f.damping.asDiagonal();
  D->gc = Pa * f.input;
  D->e00.resize(n), D->e01.resize(n), D->e10.resize(n), D->e11.resize(n);
  D->gq.resize(n, 4), D->gv.resize(n, 4);
  D->psi_q.resize(nc, n), D->psi_v.resize(nc, n);
  Eigen::MatrixXd xi_mono = Eigen::MatrixXd::Zero(nc, 4);  // controller responses to the monomials through the modes
  const int sz = 2 + nc + 4, w0 = 2 + nc;
  Eigen::MatrixXd big(sz, sz), R(2, 4), B(2, 4);
  const double fact[4] = {1.0, 1.0, 2.0, 6.0};
  for (int k = 0; k < n; ++k) {
    big.setZero();
    big(0, 1) = h;
    big(1, 0) = -f.omega2[k] * h;
    big(1, 1) = -f.damping[k] * h;
    big(1, w0) = f.input[k] * h;
    if (nc > 0) {
      big.block(2, 0, nc, 1) = D->Uq.col(k) * h;
      big.block(2, 1, nc, 1) = D->Uv.col(k) * h;
      big.block(2, 2, nc, nc) = law.A * h;
    }
    for (int j = 0; j < 3; ++j) big(w0 + j, w0 + j + 1) = 1.0;
    const Eigen::MatrixXd ex = detail::balanced_exp(big, w0);
    D->e00[k] = ex(0, 0), D->e01[k] = ex(0, 1), D->e10[k] = ex(1, 0), D->e11[k] = ex(1, 1);
    for (int j = 0; j < 4; ++j) R.col(j) = ex.block(0, w0 + j, 2, 1) * fact[j];
    hermite_basis(R, B);
    D->gq.row(k) = B.row(0);
    D->gv.row(k) = B.row(1);
    if (nc > 0) {
      D->psi_q.col(k) = ex.block(2, 0, nc, 1);
      D->psi_v.col(k) = ex.block(2, 1, nc, 1);
      for (int j = 0; j < 4; ++j) xi_mono.col(j) += ex.block(2, w0 + j, nc, 1) * fact[j];
    }
  }
  D->gam_c = Eigen::MatrixXd::Zero(nc, 5);
  D->eA = Eigen::MatrixXd::Identity(nc, nc);
  if (nc > 0) {
    Eigen::MatrixXd bc = Eigen::MatrixXd::Zero(nc + 5, nc + 5);
    bc.topLeftCorner(nc, nc) = law.A * h;
    bc.block(0, nc, nc, 1) = D->gc * h;
    bc.block(0, nc + 4, nc, 1) = law.Br * h;
    for (int j = 0; j < 3; ++j) bc(nc + j, nc + j + 1) = 1.0;
    const Eigen::MatrixXd ex = detail::balanced_exp(bc, nc);
    D->eA = ex.topLeftCorner(nc, nc);
    Eigen::MatrixXd mono(nc, 4);
    for (int j = 0; j < 4; ++j) mono.col(j) = ex.block(0, nc + j, nc, 1) * fact[j] + xi_mono.col(j);
    hermite_basis(mono, D->gam_c.leftCols(4));
    D->gam_c.col(4) = ex.block(0, nc + 4, nc, 1);
  }
  if (!D->gq.allFinite() || !D->gv.allFinite() || !D->gam_c.allFinite() || !D->psi_q.allFinite())
    throw Error("simulation: the modal discretisation has non-finite entries (step too large for the plant's scale)");
  cache_ = D;
  return cache_;
}

namespace {

/// Rows of the outputs over the modes (q and q' parts): H X, (H F) X, y = y' row, and the bound.
struct StepRows {
  const double *hu, *hv, *r1q, *r1v, *out, *amp;
};

/// One step of every mode, q <- e^{A_k h} q + Gamma_k u, fused with the sums over the new state
/// of the output rows (o[0..3], modal parts), of the divergence bounds sum amp |q|, sum amp |q'|,
/// and (NC = 1, 2) of the controller's coupling psi_q q + psi_v q' of the OLD state into xacc.
template <int NC>
void modal_step(const ModalSimulation::Discretisation& D, const StepRows& R, int n, const double* u, double* Q,
                double* Qd, double o[4], double& bx, double& bv, double* xacc) {
  const double *e00 = D.e00.data(), *e01 = D.e01.data(), *e10 = D.e10.data(), *e11 = D.e11.data();
  const double *g0 = D.gq.col(0).data(), *g1 = D.gq.col(1).data(), *g2 = D.gq.col(2).data(), *g3 = D.gq.col(3).data();
  const double *k0 = D.gv.col(0).data(), *k1 = D.gv.col(1).data(), *k2 = D.gv.col(2).data(), *k3 = D.gv.col(3).data();
  const double *pq = D.psi_q.data(), *pv = D.psi_v.data();
  const double u0 = u[0], u1 = u[1], u2 = u[2], u3 = u[3];
  double o0 = 0, o1 = 0, o2 = 0, o3 = 0, sx = 0, sv = 0, x0 = 0, x1 = 0;
#pragma omp simd reduction(+ : o0, o1, o2, o3, sx, sv, x0, x1)
  for (int i = 0; i < n; ++i) {
    const double a = Q[i], b = Qd[i];
    if constexpr (NC >= 1) x0 += pq[NC * i] * a + pv[NC * i] * b;
    if constexpr (NC == 2) x1 += pq[2 * i + 1] * a + pv[2 * i + 1] * b;
    const double na = e00[i] * a + e01[i] * b + g0[i] * u0 + g1[i] * u1 + g2[i] * u2 + g3[i] * u3;
    const double nb = e10[i] * a + e11[i] * b + k0[i] * u0 + k1[i] * u1 + k2[i] * u2 + k3[i] * u3;
    Q[i] = na;
    Qd[i] = nb;
    o0 += R.hu[i] * na + R.hv[i] * nb;
    o1 += R.r1q[i] * na + R.r1v[i] * nb;
    o2 += R.out[i] * na;
    o3 += R.out[i] * nb;
    sx += R.amp[i] * std::abs(na);
    sv += R.amp[i] * std::abs(nb);
  }
  o[0] = o0, o[1] = o1, o[2] = o2, o[3] = o3;
  bx = sx, bv = sv;
  if constexpr (NC >= 1) xacc[0] = x0;
  if constexpr (NC == 2) xacc[1] = x1;
}

}  // namespace

SimulationResult ModalSimulation::run(const ControllerStateSpace& law, const IndexCutoff* cutoff) {
  // The cut-off as simulation.cpp's: tested every 64 steps, only a proof below the divergence penalty.
  if (cutoff && !(cutoff->bound < opt_.divergence_penalty)) cutoff = nullptr;
  const std::shared_ptr<const Discretisation> Dp = discretisation(law);
  const Discretisation& D = *Dp;
  const ModalForm& f = *modes_;
  const int n = f.size(), nc = static_cast<int>(law.A.rows());
  const double h = h_, T = opt_.horizon;
  const bool tracking = opt_.scenario == Scenario::Tracking;
  const double r = tracking ? opt_.reference : 0.0;
  const double dist = opt_.scenario == Scenario::Load ? opt_.disturbance : 0.0;
  // Gain-dependent rows: v = Cc xc + hu q + hv q' + J w + Dr r, its derivative rows (H F).
  const Eigen::VectorXd dx = f.phi.transpose() * law.Dz.head(n).transpose(),
                        dv = f.phi.transpose() * law.Dz.segment(n, n).transpose(),
                        da = f.phi.transpose() * law.Dz.tail(n).transpose();
  const Eigen::VectorXd hu = dx - da.cwiseProduct(f.omega2), hv = dv - da.cwiseProduct(f.damping);
  const double J = da.dot(f.input), Dr = law.Dr;
  const Eigen::RowVectorXd Cc = law.C.transpose();
  const Eigen::VectorXd r1q = (nc > 0 ? Eigen::VectorXd((Cc * D.Uq).transpose()) : Eigen::VectorXd::Zero(n)) -
                              hv.cwiseProduct(f.omega2);
  const Eigen::VectorXd r1v = (nc > 0 ? Eigen::VectorXd((Cc * D.Uv).transpose()) : Eigen::VectorXd::Zero(n)) + hu -
                              hv.cwiseProduct(f.damping);
  const Eigen::RowVectorXd r1c = nc > 0 ? Eigen::RowVectorXd(Cc * law.A) : Eigen::RowVectorXd();
  const double HG = hv.dot(f.input) + (nc > 0 ? Cc.dot(D.gc) : 0.0), HE = nc > 0 ? Cc.dot(law.Br) : 0.0;
  // G and F G (impulses) in modal coordinates: q gets (0, beta), (beta, -d beta).
  const Eigen::VectorXd fgv = -f.damping.cwiseProduct(f.input);
  const Eigen::VectorXd fgc = nc > 0 ? Eigen::VectorXd(D.Uv * f.input + law.A * D.gc) : Eigen::VectorXd();

  SimulationResult res;
  res.step = h;
  res.steps_per_delay = m_;
  TimeIndices& ix = res.indices;
  const double imp1 = tracking ? law.Dr1 * r : 0.0, imp2 = tracking ? law.Dr2 * r : 0.0;
  ix.impulsive_control = imp1 != 0.0 || imp2 != 0.0;
  TimeSeries* ts = nullptr;
  if (opt_.record) ts = &res.series.emplace();

  Eigen::VectorXd q = Eigen::VectorXd::Zero(n), qd = Eigen::VectorXd::Zero(n), xc = Eigen::VectorXd::Zero(nc);
  double x0max = 0.0;
  if (opt_.scenario == Scenario::Regulation) {
    if (opt_.x0.size()) q = f.phi.transpose() * mass_.cwiseProduct(opt_.x0), x0max = opt_.x0.cwiseAbs().maxCoeff();
    if (opt_.v0.size()) qd = f.phi.transpose() * mass_.cwiseProduct(opt_.v0), x0max = std::max(x0max, opt_.v0.cwiseAbs().maxCoeff());
  }
  const double scale = std::max(1.0, x0max) * std::max(1.0, compliance_) * std::max({1.0, std::abs(r), std::abs(dist)});
  const double bound = opt_.divergence_factor * scale;
  const double y_target = tracking ? r : 0.0;
  auto fail = [&](double t_stop) {
    detail::mark_diverged(ix, opt_.divergence_penalty, T, t_stop);
    return res;
  };
  // Outputs at the current state: H X, (H F) X, y, y'.
  double o[4];
  auto outputs = [&]() {
    o[0] = hu.dot(q) + hv.dot(qd) + (nc > 0 ? Cc.dot(xc) : 0.0);
    o[1] = r1q.dot(q) + r1v.dot(qd) + (nc > 0 ? r1c.dot(xc) : 0.0);
    o[2] = out_.dot(q);
    o[3] = out_.dot(qd);
  };
  auto record = [&](double t, double y, double u, double w) {
    ts->t.push_back(t);
    ts->r.push_back(r);
    ts->y.push_back(y);
    ts->e.push_back(r - y);
    ts->u.push_back(u);
    ts->w.push_back(w);
    ts->x.push_back(f.phi * q);
    ts->xdot.push_back(f.phi * qd);
  };
  outputs();
  const double e_first = r - o[2];
  double vimp1 = imp1, vimp2 = imp2;
  if (ts && (vimp1 != 0.0 || vimp2 != 0.0)) ts->impulses.push_back({0.0, vimp1, vimp2});
  std::vector<double> ring(4 * static_cast<size_t>(m_), 0.0), trace(4 * static_cast<size_t>(steps_));
  const StepRows rows{hu.data(), hv.data(), r1q.data(), r1v.data(), out_.data(), amp_.data()};
  Indices acc;
  Eigen::VectorXd xcn(nc), xacc = Eigen::VectorXd::Zero(nc);
  double v_s = 0, dv_s = 0, v_e = 0, dv_e = 0, w0 = 0, dw0 = 0, w1 = 0, dw1 = 0;
  Eigen::VectorXd q_last, qd_last;
  const long last = steps_ - 1;
  long k = 0;
  for (long slot = 0; k <= last; ++k, slot = (slot + 1 == m_ ? 0 : slot + 1)) {
    const double tk = k * h, se = k == last ? std::min(1.0, (T - tk) / h) : 1.0;
    double* rs = ring.data() + 4 * slot;
    if (slot == 0 && k > 0 && (vimp1 != 0.0 || vimp2 != 0.0)) {
      // w carries the impulse v had one delay ago: exact state jump, new impulse of v.
      qd += f.input * vimp1 + fgv * vimp2;
      q += f.input * vimp2;
      if (nc > 0) xc += D.gc * vimp1 + fgc * vimp2;
      outputs();
      const double c1 = vimp1, c2 = vimp2;
      vimp1 = HG * c2 + J * c1;
      vimp2 = J * c2;
      if (std::abs(vimp1) < 1e-300 && std::abs(vimp2) < 1e-300) vimp1 = vimp2 = 0.0;
      if (ts && (vimp1 != 0.0 || vimp2 != 0.0)) ts->impulses.push_back({tk, vimp1, vimp2});
    }
    w0 = rs[0] + dist, dw0 = rs[1], w1 = rs[2] + dist, dw1 = rs[3];
    v_s = o[0] + J * w0 + Dr * r;
    dv_s = o[1] + HG * w0 + HE * r + J * dw0;
    const double y_s = o[2], dy_s = o[3];
    if (ts && k % opt_.record_every == 0) record(tk, y_s, v_s, w0);
    if (ts && k == last) q_last = q, qd_last = qd;
    const double u[5] = {w0, h * dw0, w1, h * dw1, r};
    double bx = 0.0, bv = 0.0;
    if (nc > 2) xacc.noalias() = D.psi_q * q + D.psi_v * qd;  // (the kernel folds these in for nc <= 2)
    switch (nc) {
      case 0: modal_step<0>(D, rows, n, u, q.data(), qd.data(), o, bx, bv, xacc.data()); break;
      case 1: modal_step<1>(D, rows, n, u, q.data(), qd.data(), o, bx, bv, xacc.data()); break;
      case 2: modal_step<2>(D, rows, n, u, q.data(), qd.data(), o, bx, bv, xacc.data()); break;
      default: modal_step<-1>(D, rows, n, u, q.data(), qd.data(), o, bx, bv, xacc.data()); break;
    }
    if (nc > 0) {
      xcn = D.eA * xc + xacc;
      for (int j = 0; j < 5; ++j) xcn += D.gam_c.col(j) * u[j];
      xc = xcn;
      o[0] += Cc.dot(xc);
      o[1] += r1c.dot(xc);
    }
    v_e = o[0] + J * w1 + Dr * r;
    dv_e = o[1] + HG * w1 + HE * r + J * dw1;
    rs[0] = v_s, rs[1] = dv_s, rs[2] = v_e, rs[3] = dv_e;
    double* tr = trace.data() + 4 * k;
    tr[0] = r - y_s, tr[1] = -dy_s, tr[2] = r - o[2], tr[3] = -o[3];
    acc.add(hermite_cubic(tr[0], tr[1], tr[2], tr[3], h), tk, h, se);
    acc.add_control(hermite_cubic(v_s, dv_s, v_e, dv_e, h), se);
    // Divergence: max |x|, |x'| beyond the bound (the cheap modal bound first, exact if it fails).
    bool diverged = !std::isfinite(v_e) || !std::isfinite(bx + bv);
    if (!diverged && (bx > bound || bv > bound * velocity_scale_))
      diverged = !((f.phi * q).cwiseAbs().maxCoeff() <= bound &&
                   (f.phi * qd).cwiseAbs().maxCoeff() <= bound * velocity_scale_);
    if (diverged) {
      res.steps = k + 1;
      return fail(std::min(T, tk + h));
    }
    if (cutoff && k < last && k % 64 == 63) {
      const double v = cutoff->index == IndexCutoff::Index::ISE    ? acc.ise
                       : cutoff->index == IndexCutoff::Index::ITAE ? acc.itae
                       : cutoff->index == IndexCutoff::Index::ITSE ? acc.itse
                                                                   : acc.iae;
      if (v > cutoff->bound) {
        res.cut_off = true;
        res.steps = k + 1;
        ix.iae = acc.iae, ix.ise = acc.ise, ix.itae = acc.itae, ix.itse = acc.itse;
        ix.stop_time = (k + 1) * h;
        return res;
      }
    }
  }
  res.steps = steps_;
  ix.iae = acc.iae, ix.ise = acc.ise, ix.itae = acc.itae, ix.itse = acc.itse;
  const double tl = last * h, se_last = std::min(1.0, (T - tl) / h);
  const double* trl = trace.data() + 4 * last;
  const double eT = hermite_cubic(trl[0], trl[1], trl[2], trl[3], h)(se_last);
  detail::set_end_indices(ix, acc.emin, acc.emax, acc.vmax, eT, e_first, r, y_target, T);
  // Settling: the last time |e| leaves the band, from the last step backwards.
  const double band = opt_.settling_band * (tracking ? std::abs(r) : ix.peak_output);
  ix.settling_time = 0.0;
  ix.settled = true;
  for (long j = last; j >= 0; --j) {
    const double* tr = trace.data() + 4 * j;
    const double sej = j == last ? se_last : 1.0;
    const Cubic c = hermite_cubic(tr[0], tr[1], tr[2], tr[3], h);
    Cubic up = c, dn = c;
    up.a -= band;
    dn.a += band;
    double bu[8], bd[8];
    const int nu = breakpoints(up, sej, bu), nd = breakpoints(dn, sej, bd);
    double out = -1.0;  // last s in [0, sej] with |e| > band
    for (int i = 0; i < nu; ++i)
      if (i + 1 < nu && up(0.5 * (bu[i] + bu[i + 1])) > 0.0) out = std::max(out, bu[i + 1]);
    for (int i = 0; i < nd; ++i)
      if (i + 1 < nd && dn(0.5 * (bd[i] + bd[i + 1])) < 0.0) out = std::max(out, bd[i + 1]);
    if (out < 0.0) continue;
    if (j == last && std::abs(c(sej)) > band) {
      ix.settling_time = T;
      ix.settled = false;
    } else {
      ix.settling_time = std::min(T, j * h + out * h);
    }
    break;
  }
  if (ts && (ts->t.empty() || ts->t.back() < T)) {
    // Last sample at T: cubic Hermite interpolation of q (with q') and q' (with q'') over the last step.
    const double wT = hermite_cubic(w0, dw0, w1, dw1, h)(se_last);
    Eigen::VectorXd qT(n), qdT(n);
    for (int i = 0; i < n; ++i) {
      const double a0 = f.input[i] * w0 - f.damping[i] * qd_last[i] - f.omega2[i] * q_last[i];
      const double a1 = f.input[i] * w1 - f.damping[i] * qd[i] - f.omega2[i] * q[i];
      qT[i] = hermite_cubic(q_last[i], qd_last[i], q[i], qd[i], h)(se_last);
      qdT[i] = hermite_cubic(qd_last[i], a0, qd[i], a1, h)(se_last);
    }
    q = qT, qd = qdT;
    record(T, r - eT, hermite_cubic(v_s, dv_s, v_e, dv_e, h)(se_last), wT);
  }
  return res;
}

}  // namespace receptune
