#pragma once
// The exact delayed simulation of simulation.cpp, mode by mode, for plants known by their modes
// (MatrixPlant::modes(): the chain). Internal header (used by Simulator).
//
// The scheme is simulation.cpp's (step h = tau / m, cubic Hermite input over each step, exact
// propagation by matrix exponentials, indices integrated exactly on the cubic of e), written in
// the modal coordinates x = Phi q: the augmented matrix F is then block triangular with one 2 x 2
// block per mode and the controller's rows, so e^{Fh} is n exponentials of size 2 + nc + 4 (Van
// Loan, once per controller law (A, Bz, Br)) and a step costs O(n nc) instead of O((2n + nc)^2).
#include <memory>
#include <mutex>

#include <receptune/simulation.hpp>

namespace receptune {

class ModalSimulation {
 public:
  /// Plants with at most this many DOFs keep the dense simulator (the limit of the dense root
  /// start points too, roots.cpp).
  static constexpr int kDenseSimulationDofs = 40;
  /// The modal path for (plant, tau, options), or null when it does not apply: the plant has at
  /// most kDenseSimulationDofs DOFs or no modes, tau = 0 (the instantaneous closed loop couples every mode), or a saturation is active.
  /// Throws Error with simulation.cpp's messages when the step counts exceed their limits.
  static std::shared_ptr<ModalSimulation> make(const MatrixPlant& plant, double tau, const SimulationOptions& o);
  /// Whether make() gives the modal path (cheap; the options are validated by the Simulator).
  static bool applies(const MatrixPlant& plant, double tau, const SimulationOptions& o);

  /// One run (thread-safe: the discretisation is cached under a lock, the run's buffers are its own).
  /// `figures`: the SimulationFigures bits the run must produce (the cut-off's index among them).
  SimulationResult run(const ControllerStateSpace& law, const IndexCutoff* cutoff, unsigned figures);
  double step() const { return h_; }
  int steps_per_delay() const { return m_; }

  struct Discretisation;

 private:
  std::shared_ptr<const Discretisation> discretisation(const ControllerStateSpace& law);
  /// The divergence pre-test's constants of a discretisation (Discretisation::energy_bound).
  void energy_bounds(Discretisation& D) const;

  std::shared_ptr<const ModalForm> modes_;
  Eigen::VectorXd mass_;  ///< diagonal of M (modal coordinates of x0, v0)
  double tau_ = 0.0, h_ = 0.0, compliance_ = 1.0;
  double velocity_scale_ = 1.0;  // the divergence bound on |x'| is bound * velocity_scale_ (fastest mode)
  int m_ = 0;
  long steps_ = 0;
  SimulationOptions opt_;
  Eigen::VectorXd row_;  ///< the output row (y = row . x)
  Eigen::VectorXd out_;  ///< Phi^T (output row)
  Eigen::VectorXd amp_;  ///< max_i |Phi_ik|: |x|_inf <= sum_k amp_k |q_k|
  std::mutex mutex_;
  std::shared_ptr<const Discretisation> cache_;
};

}  // namespace receptune
