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
  // w = Cc (sI - A)^-1 and w' = -Cc (sI - A)^-2, applied to each mode's Bz parts below.
  Eigen::RowVectorXcd wc, wcp;
  if (nc > 0) {
    const MatC Si = (s * MatC::Identity(nc, nc) - law_.A.cast<cplx>()).partialPivLu().inverse();
    wc = law_.C.cast<cplx>() * Si;
    wcp = -(wc * Si);
    if (!wc.allFinite() || !wcp.allFinite()) return 0.0;
  }
  // The mode nearest to s (smallest |den|): its term is kept out of the sums.
  int k = 0;
  double best = std::numeric_limits<double>::infinity();
  for (int j = 0; j < n; ++j) {
    const double a = std::norm((s + f_.damping[j]) * s + f_.omega2[j]);
    if (a < best) best = a, k = j;
  }
  const double *bx = bx_.data(), *bv = bv_.data(), *ba = ba_.data();
  cplx g = 0.0, gp = 0.0, logd = 0.0, ck = 0.0, ckp = 0.0;
  for (int j = 0; j < n; ++j) {
    cplx c1 = dv_[j], c2 = da_[j], c0 = dx_[j], p0 = 0.0, p1 = 0.0, p2 = 0.0;
    for (int c = 0; c < nc; ++c) {
      const size_t o = static_cast<size_t>(j) * static_cast<size_t>(nc) + static_cast<size_t>(c);
      c0 += wc[c] * bx[o], c1 += wc[c] * bv[o], c2 += wc[c] * ba[o];
      p0 += wcp[c] * bx[o], p1 += wcp[c] * bv[o], p2 += wcp[c] * ba[o];
    }
    const cplx c = c0 + s * (c1 + s * c2);
    const cplx cp = c1 + 2.0 * s * c2 + p0 + s * (p1 + s * p2);
    if (j == k) {
      ck = c * f_.input[j];
      ckp = cp * f_.input[j];
      continue;
    }
    const cplx den = (s + f_.damping[j]) * s + f_.omega2[j], dd = 2.0 * s + f_.damping[j];
    const cplx inv = std::conj(den) * (1.0 / std::norm(den));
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

double ModalNewton::mode_peak(int k) const {
  // |c_k(j w_k) beta_k| / |den_k(j w_k)| = |c_k beta_k| / (d_k w_k): mode k's term of g at its own frequency.
  const int nc = static_cast<int>(law_.A.rows());
  const double w = std::sqrt(std::max(0.0, f_.omega2[k]));
  const cplx s(0.0, w);
  cplx c = dx_[k] + s * (dv_[k] + s * da_[k]);
  if (nc > 0) {
    const Eigen::RowVectorXcd wc =
        law_.C.cast<cplx>() * (s * Eigen::MatrixXcd::Identity(nc, nc) - law_.A.cast<cplx>()).partialPivLu().inverse();
    const Eigen::VectorXcd bk = bx_.col(k).cast<cplx>() + s * (bv_.col(k).cast<cplx>() + s * ba_.col(k).cast<cplx>());
    c += (wc * bk)(0);
  }
  const double v = std::abs(c * f_.input[k]) / std::max(std::abs(f_.damping[k]) * w, 1e-300);
  return std::isfinite(v) ? v : std::numeric_limits<double>::max();
}

}  // namespace receptune
