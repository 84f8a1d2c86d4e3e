#include "modal_roots.hpp"

#include <cmath>
#include <limits>

namespace receptune {

ModalNewton::ModalNewton(const ModalForm& modes, const ControllerStateSpace& law, double tau)
    : f_(modes), law_(law), tau_(tau) {
  const int n = modes.size();
  dx_ = modes.phi.transpose() * law.Dz.head(n).transpose();
  dv_ = modes.phi.transpose() * law.Dz.segment(n, n).transpose();
  da_ = modes.phi.transpose() * law.Dz.tail(n).transpose();
  bx_ = law.Bz.leftCols(n) * modes.phi;
  bv_ = law.Bz.middleCols(n, n) * modes.phi;
  ba_ = law.Bz.rightCols(n) * modes.phi;
  if (law.A.rows() > 0) mu_ = law.A.eigenvalues();
}

cplx ModalNewton::step(cplx s) const {
  using MatC = Eigen::MatrixXcd;
  const int n = f_.size(), nc = static_cast<int>(law_.A.rows());
  // Cc (sI - A)^-1 and its derivative -Cc (sI - A)^-2 applied to the modal Bz parts.
  Eigen::VectorXcd P = Eigen::VectorXcd::Zero(n), Q = P, R = P, Pp = P, Qp = P, Rp = P;
  if (nc > 0) {
    const MatC Si = (s * MatC::Identity(nc, nc) - law_.A.cast<cplx>()).partialPivLu().inverse();
    const Eigen::RowVectorXcd wc = law_.C.transpose().cast<cplx>() * Si, wcp = -(wc * Si);
    if (!wc.allFinite() || !wcp.allFinite()) return 0.0;
    P = (wc * bx_).transpose(), Q = (wc * bv_).transpose(), R = (wc * ba_).transpose();
    Pp = (wcp * bx_).transpose(), Qp = (wcp * bv_).transpose(), Rp = (wcp * ba_).transpose();
  }
  // The mode nearest to s (smallest |den|): its term is kept out of the sums.
  int k = 0;
  double best = std::numeric_limits<double>::infinity();
  for (int j = 0; j < n; ++j) {
    const double a = std::abs((s + f_.damping[j]) * s + f_.omega2[j]);
    if (a < best) best = a, k = j;
  }
  cplx g = 0.0, gp = 0.0, logd = 0.0, ck = 0.0, ckp = 0.0;
  for (int j = 0; j < n; ++j) {
    const cplx c1 = dv_[j] + Q[j], c2 = da_[j] + R[j];
    const cplx c = dx_[j] + P[j] + s * (c1 + s * c2);
    const cplx cp = c1 + 2.0 * s * c2 + Pp[j] + s * (Qp[j] + s * Rp[j]);
    if (j == k) {
      ck = c * f_.input[j];
      ckp = cp * f_.input[j];
      continue;
    }
    const cplx den = (s + f_.damping[j]) * s + f_.omega2[j], dd = 2.0 * s + f_.damping[j];
    const cplx inv = 1.0 / den;
    const cplx t = c * f_.input[j] * inv;
    g += t;
    gp += (cp * f_.input[j] - t * dd) * inv;
    logd += dd * inv;
  }
  const cplx den = (s + f_.damping[k]) * s + f_.omega2[k], dd = 2.0 * s + f_.damping[k];
  const cplx e = std::exp(-s * tau_);
  const cplx inner = ck + den * g;
  const cplx h = den - e * inner;
  const cplx hp = dd + tau_ * e * inner - e * (ckp + dd * g + den * gp);
  cplx ld = hp / h + logd;
  for (Eigen::Index i = 0; i < mu_.size(); ++i) ld += 1.0 / (s - mu_[i]);
  if (!std::isfinite(ld.real()) || !std::isfinite(ld.imag()) || ld == cplx(0.0)) return 0.0;
  return 1.0 / ld;
}

}  // namespace receptune
