#pragma once
// The open loop of a plant, a controller structure and a delay: L(s; theta) (method.md section 2).
// It is what the Nyquist analysis, the root finder and the optimizers all look at.
#include <memory>

#include <receptune/controller.hpp>
#include <receptune/plant.hpp>

namespace receptune {

class Loop {
 public:
  /// Throws Error when the controller needs what the plant does not provide (RE/RD on scalar
  /// measured data), or the delay is negative / not finite.
  Loop(std::shared_ptr<const Plant> plant, std::shared_ptr<const Controller> controller, double delay);

  const Plant& plant() const { return *plant_; }
  const Controller& controller() const { return *controller_; }
  std::shared_ptr<const Plant> plant_ptr() const { return plant_; }
  std::shared_ptr<const Controller> controller_ptr() const { return controller_; }
  double delay() const { return tau_; }
  int gains() const { return p_; }
  std::vector<std::string> parameter_names() const { return controller_->parameter_names(plant_->dofs()); }

  /// Throws Error if theta has the wrong size, is not finite, or the controller rejects it.
  void check_gains(const Eigen::VectorXd& theta) const;

  /// C(s; theta) of the controller, checked: 1 x 1 for output feedback, 1 x n for state feedback
  /// (a plugin returning another size is refused with an Error naming it, never indexed blindly).
  Eigen::RowVectorXcd controller_transfer(cplx s, const Eigen::VectorXd& theta) const;
  /// The exact loop gain at complex s (off the axis only for plants that allow it).
  cplx L(cplx s, const Eigen::VectorXd& theta) const;
  /// The loop without the delay factor: L(s) e^{s tau}. Its magnitude on the axis equals |L|.
  cplx L_undelayed(cplx s, const Eigen::VectorXd& theta) const;
  /// phi(s) with L(s; theta) = phi(s)^T theta. Requires controller().linear_in_gains().
  Eigen::VectorXcd regressor(cplx s) const;
  /// Number of poles of L at s = 0 and their origin (plant rigid-body poles + controller integrators).
  int poles_at_origin(const Eigen::VectorXd& theta) const;
  /// Frequencies w > 0 of poles of L on the imaginary axis (undamped plant modes).
  std::vector<double> axis_poles_positive() const;
  /// |L(j inf)| (neutral structures), nullopt when L vanishes at infinity.
  std::optional<double> high_frequency_gain(const Eigen::VectorXd& theta) const;

 private:
  std::shared_ptr<const Plant> plant_;
  std::shared_ptr<const Controller> controller_;
  double tau_;
  int p_;
};

}  // namespace receptune
