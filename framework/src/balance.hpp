#pragma once
// Internal: diagonal balancing of a real square matrix before its eigenvalues are computed
// (Parlett-Reinsch, as LAPACK's dgebal without permutations). Eigen's EigenSolver does not
// balance, and its eigenvalues have an error of about eps ||A||: for a loop whose entries span
// many decades (M = 1e30 with gains 1e30, or a mode at 1e-12 rad/s next to unit entries) the
// small eigenvalues were lost and the rightmost closed-loop roots missed. The similarity
// D^-1 A D with D a diagonal of powers of 2 is exact and leaves the eigenvalues unchanged.
// balanced_exp: e^A = D e^{D^-1 A D} D^-1 for the simulator's Van Loan exponentials (a stable
// loop 1e11 times faster than 1 rad/s, or with M = 1e-30, "diverged" or never moved without it).
#include <Eigen/Dense>
#include <cmath>
#include <unsupported/Eigen/MatrixFunctions>

namespace receptune::detail {

/// D^-1 A D; the diagonal of D in *scaling when given.
inline Eigen::MatrixXd balanced(Eigen::MatrixXd A, Eigen::VectorXd* scaling = nullptr) {
  const Eigen::Index n = A.rows();
  if (scaling) scaling->setOnes(n);
  constexpr double kRadix = 2.0, kRadix2 = kRadix * kRadix;
  if (!A.allFinite()) return A;
  bool converged = false;
  for (int sweep = 0; !converged && sweep < 100; ++sweep) {
    converged = true;
    for (Eigen::Index i = 0; i < n; ++i) {
      double c = 0.0, r = 0.0;  // off-diagonal norms of column and row i
      for (Eigen::Index j = 0; j < n; ++j)
        if (j != i) c += std::abs(A(j, i)), r += std::abs(A(i, j));
      if (!(c > 0.0) || !(r > 0.0)) continue;
      const double s = c + r;
      double f = 1.0;
      for (double g = r / kRadix; c < g && f < 1e150; c *= kRadix2) f *= kRadix;
      for (double g = r * kRadix; c >= g && f > 1e-150; c /= kRadix2) f /= kRadix;
      if ((c + r) / f < 0.95 * s) {
        converged = false;
        A.row(i) /= f;
        A.col(i) *= f;
        if (scaling) (*scaling)[i] *= f;
      }
    }
  }
  return A;
}

/// e^A of a Van Loan matrix A = [[F h, inputs], [0, chain]] whose first `states` rows and
/// columns are the state block: the states are balanced on F h alone (positions against
/// velocities: a mode at 1e11 rad/s gives F h entries h and omega^2 h twelve decades apart), and
/// all input columns share one factor that brings the largest to norm 1 (the chain of ones among
/// them stays ones). Eigen's scaling and squaring picks its squarings from the whole norm: an
/// input column of 1e30 (M = 1e-30) divided F h down to round-off before squaring it 100 times.
/// Balancing the whole matrix instead was measured less accurate on slow loops (1e-12 rad/s).
inline Eigen::MatrixXd balanced_exp(const Eigen::MatrixXd& A, Eigen::Index states) {
  const Eigen::Index n = A.rows();
  if (!A.allFinite() || states <= 0 || states > n) return A.exp();
  Eigen::VectorXd d = Eigen::VectorXd::Ones(n), ds;
  balanced(A.topLeftCorner(states, states), &ds);
  d.head(states) = ds;
  double widest = 0.0;
  for (Eigen::Index j = states; j < n; ++j)
    widest = std::max(widest, A.block(0, j, states, 1).cwiseQuotient(ds).cwiseAbs().sum());
  // A power of 2, so that the similarity stays exact.
  if (widest > 0.0 && std::isfinite(widest)) d.tail(n - states).setConstant(std::exp2(-std::round(std::log2(widest))));
  const Eigen::MatrixXd B = d.cwiseInverse().asDiagonal() * A * d.asDiagonal();
  const Eigen::MatrixXd E = B.exp();
  return d.asDiagonal() * E * d.cwiseInverse().asDiagonal();
}

}  // namespace receptune::detail
