#pragma once
// Internal (the matrix plant's fast receptance paths for dense plants with invertible M): the
// first-order realisation z' = A z + B u of M x'' + C x' + K x = b u, z = (x, x' / omega0),
//     A = [0  omega0 I; -M^-1 K / omega0  -M^-1 C],  B = (0, M^-1 b / omega0),
//     H(s) b = [I 0] (s I - A)^-1 B
// (docs/method.md section 1), evaluated by a Hessenberg solve or by the modal expansion.
//
// Balance. omega0 is the plant's frequency scale (the geometric mean of its lowest and highest
// |pole|): with it both off-diagonal blocks are of the size of the modes' frequencies. With omega0 = 1 (z = (x, x')) they differ by
// the square of the frequency scale, and the Hessenberg reduction and eigenvectors of a plant
// whose modes lie near 1e6 rad/s lose about eps 1e12 relative (1e-4; near 1e8 rad/s every digit):
// the same loop in other time units gave another verdict.
//
// High frequencies. The top half of B is zero, so any evaluation that sums terms of size
// |B| / |s| (the modal residues, the velocity part of the Hessenberg solve) cancels down to a
// result of size |M^-1 b| / |s|^2: its relative error grows like eps |s| / (lowest mode), about
// 1e-4 at 1e11 rad/s on a 10-DOF plant whose modes lie between 0.5 and 20 rad/s. Above the spectral
// radius R of A both forms use instead the exact identity
//     (s I - A)^-1 = I / s + A / s^2 + A^2 (s I - A)^-1 / s^2,
//     H(s) b = (M^-1 b + [I 0] A^2 (s I - A)^-1 B) / s^2,    M^-1 b = [I 0] A B,
// whose second term is at most about R / |s| of the first (no cancellation left).
#include <memory>

#include <Eigen/Dense>

#include <receptune/plant.hpp>

namespace receptune {

/// (s I - A)^-1 B through the Hessenberg form A = Q Hs Q^T (Laub 1981): O(n^2) per frequency.
struct HessenbergForm {
  Eigen::MatrixXd hs;      ///< Q^T A Q, upper Hessenberg
  Eigen::MatrixXd q_top;   ///< [I 0] Q
  Eigen::MatrixXd a2q;     ///< [I 0] A^2 Q
  Eigen::VectorXd qtb;     ///< Q^T B
  Eigen::VectorXd minv_b;  ///< M^-1 b
  double radius = 0.0;     ///< above it (|s| > radius) the high-frequency form
  /// H(s) b.
  Eigen::VectorXcd column(cplx s) const;
};

/// The modal expansion H(s) b = sum_k v_k beta_k / (s - lambda_k) (v_k the top half of A's
/// eigenvectors, beta = V^-1 B): O(n) per evaluation of l H(s) b, accurate only when V is well
/// conditioned (the plant checks it against a solve before using it).
struct DenseModes {
  Eigen::VectorXcd lambda;      ///< eigenvalues of A
  Eigen::VectorXcd beta;        ///< V^-1 B
  Eigen::VectorXcd beta_hf;     ///< beta_k lambda_k^2
  Eigen::MatrixXcd vx;          ///< [I 0] V
  Eigen::VectorXcd residue;     ///< (V^T [I 0]^T l)_k beta_k: the residues of l H(s) b
  Eigen::VectorXcd residue_hf;  ///< residue_k lambda_k^2
  Eigen::VectorXd minv_b;       ///< M^-1 b
  double l_minv_b = 0.0;        ///< l M^-1 b
  double radius = 0.0;          ///< max |lambda_k|: above it the high-frequency form
  /// H(s) b.
  Eigen::VectorXcd column(cplx s) const;
  /// l H(s) b.
  cplx output(cplx s) const;
};

/// A = [0 omega0 I; -M^-1 K / omega0  -M^-1 C] and B = (0, M^-1 b / omega0) from an LU of the
/// invertible M; omega0 > 0 the plant's frequency scale (any value is exact; the scale balances).
void first_order_realisation(const Eigen::MatrixXd& M, const Eigen::MatrixXd& C, const Eigen::MatrixXd& K,
                             const Eigen::VectorXd& b, double omega0, Eigen::MatrixXd& A, Eigen::VectorXd& B);

/// The Hessenberg form of (A, B); radius: the spectral radius of A (the plant's largest |pole|).
std::shared_ptr<const HessenbergForm> hessenberg_form(const Eigen::MatrixXd& A, const Eigen::VectorXd& B, double radius);

/// The modal expansion of (A, B) with sensor l; null when the eigensolver fails or V^-1 B is not
/// finite (defective A).
std::shared_ptr<const DenseModes> dense_modes(const Eigen::MatrixXd& A, const Eigen::VectorXd& B,
                                              const Eigen::VectorXd& l);

}  // namespace receptune
