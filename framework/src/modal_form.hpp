#pragma once
// Internal (not installed; shared by the matrix plant, the closed-loop roots and the modal
// simulation): the undamped modes of a plant with symmetric M > 0 and K whose damping is
// diagonal in the modes (the chain: M diagonal, K tridiagonal, C = alpha K + beta M).
// With x = Phi q, Phi^T M Phi = I, Phi^T K Phi = diag(omega^2), Phi^T C Phi = diag(d), every mode
// is an independent oscillator  q_k'' + d_k q_k' + omega_k^2 q_k = phi_k^T b w  (docs/method.md
// section 1), so H(s) = Phi diag(1 / (s^2 + d_k s + omega_k^2)) Phi^T.
#include <memory>
#include <vector>

#include <Eigen/Dense>

#include <receptune/matrix_plant.hpp>

namespace receptune {

struct ModalForm {
  Eigen::VectorXd omega2;   ///< omega_k^2, ascending
  Eigen::VectorXd damping;  ///< d_k (modal damping coefficient, 2 zeta_k omega_k)
  Eigen::MatrixXd phi;      ///< mass-normalised mode shapes (columns)
  Eigen::VectorXd input;    ///< Phi^T b
  Eigen::VectorXd output;   ///< Phi^T l^T (y = l x = sum_k output_k q_k)

  int size() const { return static_cast<int>(omega2.size()); }
  /// The 2n finite poles, roots of s^2 + d_k s + omega_k^2, sorted as the plant's poles.
  std::vector<cplx> poles() const;
  /// l H(s) b = sum_k output_k input_k / (s^2 + d_k s + omega_k^2), O(n).
  cplx output_receptance(cplx s) const;
};

/// The modes of the tridiagonal form (not decoupled, or decoupled): eigenpairs of the symmetric
/// tridiagonal M^-1/2 K M^-1/2 by LAPACK's MRRR (dstemr), O(n^2) for all of them. Throws Error when
/// the eigensolver fails.
std::shared_ptr<const ModalForm> tridiagonal_modes(const MatrixPlantData& d, const TridiagonalForm& t);

}  // namespace receptune
