// The first-order realisation of a dense plant: Hessenberg solve and modal expansion, each with
// its high-frequency form (first_order_form.hpp).
#include "first_order_form.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace receptune {

void first_order_realisation(const Eigen::MatrixXd& M, const Eigen::MatrixXd& C, const Eigen::MatrixXd& K,
                             const Eigen::VectorXd& b, double omega0, Eigen::MatrixXd& A, Eigen::VectorXd& B) {
  const Eigen::Index n = M.rows();
  Eigen::FullPivLU<Eigen::MatrixXd> lu(M);
  A = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  A.topRightCorner(n, n) = omega0 * Eigen::MatrixXd::Identity(n, n);
  A.bottomLeftCorner(n, n) = -lu.solve(K) / omega0;
  A.bottomRightCorner(n, n) = -lu.solve(C);
  B = Eigen::VectorXd::Zero(2 * n);
  B.tail(n) = lu.solve(b) / omega0;
}

std::shared_ptr<const HessenbergForm> hessenberg_form(const Eigen::MatrixXd& A, const Eigen::VectorXd& B,
                                                      double radius) {
  const Eigen::Index n = A.rows() / 2;
  auto f = std::make_shared<HessenbergForm>();
  Eigen::HessenbergDecomposition<Eigen::MatrixXd> hd(A);
  f->hs = hd.matrixH();
  const Eigen::MatrixXd Q = hd.matrixQ();
  f->q_top = Q.topRows(n);
  f->a2q = (A.topRows(n) * A) * Q;
  f->qtb = Q.transpose() * B;
  f->minv_b = A.topRows(n) * B;
  f->radius = radius;
  return f;
}

Eigen::VectorXcd HessenbergForm::column(cplx s) const {
  // Solve (s I - Hs) y = Q^T B by Gaussian elimination with pivoting between adjacent rows; then
  // (s I - A)^-1 B = Q y.
  const Eigen::Index m = hs.rows();
  Eigen::MatrixXcd T = -hs.cast<cplx>();
  T.diagonal().array() += s;
  Eigen::VectorXcd y = qtb.cast<cplx>();
  for (Eigen::Index k = 0; k + 1 < m; ++k) {
    if (std::abs(T(k + 1, k)) > std::abs(T(k, k))) {
      T.row(k).segment(k, m - k).swap(T.row(k + 1).segment(k, m - k));
      std::swap(y[k], y[k + 1]);
    }
    if (T(k + 1, k) != cplx(0.0)) {
      const cplx f = T(k + 1, k) / T(k, k);
      T.row(k + 1).segment(k, m - k) -= f * T.row(k).segment(k, m - k);
      y[k + 1] -= f * y[k];
    }
  }
  for (Eigen::Index k = m - 1; k >= 0; --k) {
    cplx acc = y[k];
    for (Eigen::Index j = k + 1; j < m; ++j) acc -= T(k, j) * y[j];
    y[k] = acc / T(k, k);
  }
  if (std::abs(s) > radius) return (minv_b.cast<cplx>() + a2q.cast<cplx>() * y) / (s * s);
  return q_top.cast<cplx>() * y;
}

std::shared_ptr<const DenseModes> dense_modes(const Eigen::MatrixXd& A, const Eigen::VectorXd& B,
                                              const Eigen::VectorXd& l) {
  const Eigen::Index n = A.rows() / 2;
  Eigen::EigenSolver<Eigen::MatrixXd> es(A);
  if (es.info() != Eigen::Success) return nullptr;
  auto f = std::make_shared<DenseModes>();
  const Eigen::MatrixXcd V = es.eigenvectors();
  f->lambda = es.eigenvalues();
  f->beta = Eigen::PartialPivLU<Eigen::MatrixXcd>(V).solve(B.cast<cplx>());
  if (!f->beta.allFinite()) return nullptr;
  const Eigen::ArrayXcd lambda2 = f->lambda.array().square();
  f->beta_hf = (f->beta.array() * lambda2).matrix();
  f->vx = V.topRows(n);
  f->residue = ((f->vx.transpose() * l.cast<cplx>()).array() * f->beta.array()).matrix();
  f->residue_hf = (f->residue.array() * lambda2).matrix();
  f->minv_b = A.topRows(n) * B;
  f->l_minv_b = l.dot(f->minv_b);
  f->radius = f->lambda.cwiseAbs().maxCoeff();
  return f;
}

Eigen::VectorXcd DenseModes::column(cplx s) const {
  if (std::abs(s) > radius)
    return (minv_b.cast<cplx>() + vx * (beta_hf.array() / (s - lambda.array())).matrix()) / (s * s);
  return vx * (beta.array() / (s - lambda.array())).matrix();
}

cplx DenseModes::output(cplx s) const {
  const bool high = std::abs(s) > radius;
  const Eigen::VectorXcd& r = high ? residue_hf : residue;
  cplx acc = 0.0;
  for (Eigen::Index k = 0; k < lambda.size(); ++k) acc += r[k] / (s - lambda[k]);
  return high ? (l_minv_b + acc) / (s * s) : acc;
}

}  // namespace receptune
