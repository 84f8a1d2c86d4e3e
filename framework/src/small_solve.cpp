// Partial-pivot LU of M s^2 + C s + K for up to 6 DOFs (small_solve.hpp).
//
// It performs the operations of Eigen 3.4's PartialPivLU (unblocked LU, then the two triangular
// solves of one panel) on the same values in the same order, written out for fixed storage:
//   - M s^2 + C s + K in std::complex arithmetic, as Eigen evaluates the (non-vectorised) cast;
//   - the LU's and the solves' products as Eigen's SSE complex packets form them, re = a.re b.re - a.im b.im and
//     im = a.re b.im + a.im b.re (no C99 infinity recovery);
//   - the LU's column scaling by Eigen's packet quotient, a conj(b) / (b.re^2 + b.im^2);
//   - the triangular solves' diagonal division by std::complex division, skipped for a zero
//     right-hand side entry, as Eigen does;
//   - the pivot: the first row of largest |.| (hypot) in the column. It is chosen from squared
//     moduli where the largest exceeds every other by a relative margin of 1e-9 (far above the
//     rounding of hypot and of the squares), and from hypot otherwise (near ties, extreme values).
// So the results equal D.partialPivLu().solve(b) to the bit, without its allocations and its l1
// norm of D (a condition estimate nothing here reads).
#include "small_solve.hpp"

#include <cmath>

namespace receptune {

namespace {

inline cplx mul(cplx a, cplx b) {
  return {a.real() * b.real() - a.imag() * b.imag(), a.real() * b.imag() + a.imag() * b.real()};
}

inline cplx packet_quotient(cplx a, cplx b) {
  const double den = b.real() * b.real() + b.imag() * b.imag();
  return {(a.real() * b.real() + a.imag() * b.imag()) / den, (a.imag() * b.real() - a.real() * b.imag()) / den};
}

// Row k..n-1 of column c where size(c[i]) is largest, the first of equals; `largest` its size.
template <class Size>
Eigen::Index first_largest(const cplx* c, Eigen::Index k, Eigen::Index n, Size size, double& largest) {
  Eigen::Index best = k;
  largest = size(c[k]);
  for (Eigen::Index i = k + 1; i < n; ++i) {
    const double v = size(c[i]);
    if (v > largest) {
      largest = v;
      best = i;
    }
  }
  return best;
}

// Row k..n-1 of column c with the largest modulus, the first of equals.
Eigen::Index pivot_row(const cplx* c, Eigen::Index k, Eigen::Index n) {
  constexpr double kMargin = 1e-9, kTiny = 1e-150, kHuge = 1e150;
  double best2 = 0.0;
  const Eigen::Index best = first_largest(c, k, n, [](cplx z) { return std::norm(z); }, best2);
  bool certain = best2 > kTiny && best2 < kHuge;
  for (Eigen::Index i = k; i < n && certain; ++i)
    if (i != best && !(std::norm(c[i]) < best2 * (1 - kMargin))) certain = false;
  if (certain) return best;
  double top = 0.0;
  return first_largest(c, k, n, [](cplx z) { return std::abs(z); }, top);
}

}  // namespace

void small_solve(const Eigen::MatrixXd& M, const Eigen::MatrixXd& C, const Eigen::MatrixXd& K,
                 const Eigen::VectorXd& b, cplx s, SmallVector& x) {
  const Eigen::Index n = M.rows();
  cplx D[kSmallDofs * kSmallDofs];  // column-major, leading dimension n
  const cplx s2 = s * s;
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i) {
      // As Eigen evaluates M.cast<cplx>() * (s * s) + C.cast<cplx>() * s + K.cast<cplx>(): the
      // cast is not vectorised, so coefficient by coefficient in std::complex arithmetic.
      D[i + j * n] = (cplx(M(i, j)) * s2 + cplx(C(i, j)) * s) + cplx(K(i, j));
    }
  int rows[kSmallDofs];
  for (Eigen::Index k = 0; k < n; ++k) {
    cplx* col = D + k * n;
    const Eigen::Index p = pivot_row(col, k, n);
    rows[k] = static_cast<int>(p);
    if (col[p] != cplx(0.0)) {
      if (p != k)
        for (Eigen::Index j = 0; j < n; ++j) std::swap(D[k + j * n], D[p + j * n]);
      for (Eigen::Index i = k + 1; i < n; ++i) col[i] = packet_quotient(col[i], col[k]);
    }
    for (Eigen::Index j = k + 1; j < n; ++j) {
      const cplx r = D[k + j * n];
      for (Eigen::Index i = k + 1; i < n; ++i) D[i + j * n] -= mul(r, col[i]);
    }
  }
  x.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) x[i] = cplx(b[i], 0.0);
  for (Eigen::Index k = 0; k < n; ++k)
    if (rows[k] != k) std::swap(x[k], x[rows[k]]);
  for (Eigen::Index i = 0; i < n; ++i)  // L (unit diagonal), forward
    if (x[i] != cplx(0.0))
      for (Eigen::Index j = i + 1; j < n; ++j) x[j] -= mul(x[i], D[j + i * n]);
  for (Eigen::Index i = n - 1; i >= 0; --i)  // U, backward
    if (x[i] != cplx(0.0)) {
      x[i] /= D[i + i * n];
      for (Eigen::Index j = 0; j < i; ++j) x[j] -= mul(x[i], D[j + i * n]);
    }
}

}  // namespace receptune
