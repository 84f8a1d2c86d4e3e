#pragma once
// A plant given by its matrices. H(s) b is obtained by an LU solve of (M s^2 + C s + K) x = b,
// which is stable at any complex s (no explicit inverse, no modal truncation), and works for
// non-symmetric C, K and singular M; large plants use a Hessenberg solve or, where it reproduces
// the solve at every frequency, the modal expansion (framework/src/first_order_form.hpp). Poles come from the quadratic eigenvalue problem through
// a companion linearisation (generalised eigenproblem, so singular M is fine).
#include <memory>

#include <receptune/plant.hpp>

namespace receptune {

struct ModalForm;  // modes of a symmetric, modally damped plant (internal, framework/src/modal_form.hpp)
struct HessenbergForm;  // dense plants' fast paths (internal, framework/src/first_order_form.hpp)
struct DenseModes;

/// Highest open-loop pole magnitude accepted (rad/s): beyond it the delay rotation and the
/// magnitude scans of the analysis no longer resolve the loop in double precision.
inline constexpr double kMaxPlantFrequency = 1e13;

/// Tridiagonal M, C, K with diagonal M (the chain): poles from a symmetric tridiagonal
/// eigenproblem, H(s) b by a banded solve.
struct TridiagonalForm {
  Eigen::VectorXd m, c, k;   ///< diagonals
  Eigen::VectorXd c_off, k_off;  ///< first off-diagonals (symmetric)
  bool decoupled = false;    ///< all three diagonal
  double alpha = 0.0, beta = 0.0;  ///< C = alpha K + beta M (not decoupled)
};

/// s = gamma mu: the frequency unit that balances the quadratic pencil (Fan, Lin & Van Dooren).
struct FrequencyScaling {
  double gamma = 1.0, delta = 1.0;
};
FrequencyScaling quadratic_scaling(const Eigen::MatrixXd& M, const Eigen::MatrixXd& C, const Eigen::MatrixXd& K);

struct MatrixPlantData {
  Eigen::MatrixXd M, C, K;
  Eigen::VectorXd b;  ///< actuator column B (m = 1)
  Eigen::VectorXd l;  ///< sensor row (y = l x)
};

class MatrixPlant final : public Plant {
 public:
  /// Validates sizes and finiteness; throws Error with a one-line message otherwise.
  explicit MatrixPlant(MatrixPlantData data);

  int dofs() const override { return static_cast<int>(d_->M.rows()); }
  bool has_state_column() const override { return true; }
  Eigen::VectorXcd receptance_column(cplx s) const override;
  cplx output_receptance(cplx s) const override;
  bool evaluates_off_axis() const override { return true; }
  const OpenLoopPoles& poles() const override { return poles_; }
  std::optional<Eigen::VectorXd> inverse_mass_times_b() const override { return minv_b_; }
  std::optional<Eigen::VectorXd> sensor() const override { return d_->l; }
  std::optional<Eigen::VectorXd> actuator() const override { return d_->b; }
  std::string describe() const override;

  const MatrixPlantData& data() const { return *d_; }
  /// The modes when M, K are symmetric with modal damping and the structure is tridiagonal (the
  /// chain): then the roots and the time-domain simulation work mode by mode. Null otherwise.
  const std::shared_ptr<const ModalForm>& modes() const { return modes_; }
  /// min(1, the plant's balancing frequency): the unit below which tolerances become relative.
  double frequency_unit() const { return frequency_unit_; }
  /// How l H(s) b is evaluated: "chain modes", "banded" (tridiagonal structures), "modal" (dense
  /// modal expansion), "hessenberg" or "lu" (dense solves).
  const char* receptance_method() const;

 private:
  // Shared, immutable: copies of a plant (one per simulator, thread, loop) do not copy M, C, K.
  std::shared_ptr<const MatrixPlantData> d_;
  OpenLoopPoles poles_;
  std::optional<Eigen::VectorXd> minv_b_;
  double frequency_unit_ = 1.0;
  std::optional<TridiagonalForm> tridiagonal_;
  std::shared_ptr<const ModalForm> modes_;
  bool use_modes_ = false;  // l H b by the modal sum (checked against the banded solve)
  // Dense plants with invertible M: the Hessenberg form of the first-order realisation (n > 6),
  // and the modal expansion where it reproduces the solves (null when not used).
  std::shared_ptr<const HessenbergForm> hessenberg_;
  std::shared_ptr<const DenseModes> dense_modes_;
  Eigen::VectorXcd solve_column(cplx s) const;  // H(s) b without the modal expansion
  double expansion_error(const DenseModes& modes) const;
};

/// Roots of det(M s^2 + C s + K) (finite ones only), via the generalised eigenproblem of the
/// companion pencil. Exposed for tests and the roots module.
std::vector<cplx> quadratic_eigenvalues(const Eigen::MatrixXd& M, const Eigen::MatrixXd& C,
                                        const Eigen::MatrixXd& K);

/// Classifies poles into P, on-axis poles (with multiplicity) and lightly damped modes.
/// `axis_tol` is relative to max(frequency_unit, |p|).
OpenLoopPoles classify_poles(const std::vector<cplx>& poles, double axis_tol = 1e-9, double frequency_unit = 1.0);

}  // namespace receptune
