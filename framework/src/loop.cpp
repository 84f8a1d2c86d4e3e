#include <receptune/loop.hpp>

#include <cmath>

#include <receptune/error.hpp>

#include "complex_exp.hpp"
#include "number_text.hpp"

namespace receptune {

Loop::Loop(std::shared_ptr<const Plant> plant, std::shared_ptr<const Controller> controller, double delay)
    : plant_(std::move(plant)), controller_(std::move(controller)), tau_(delay) {
  if (!plant_) throw Error("loop without a plant");
  if (!controller_) throw Error("loop without a controller");
  if (!std::isfinite(delay)) throw Error("delay is not a finite number");
  if (delay < 0) throw Error("delay must be >= 0 (got " + detail::exact_number(delay) + ")");
  if (controller_->feedback() == Feedback::State && !plant_->has_state_column())
    throw Error("controller " + controller_->name() +
                " feeds back the full state and needs H(jw) b per DOF; this plant only gives l H(jw) b");
  p_ = controller_->parameter_count(plant_->dofs());
}

void Loop::check_gains(const Eigen::VectorXd& theta) const {
  if (theta.size() != p_) {
    std::string names;
    for (const auto& n : parameter_names()) names += (names.empty() ? "" : ",") + n;
    throw Error("controller " + controller_->name() + " takes " + std::to_string(p_) + " gains (" + names +
                "), got " + std::to_string(theta.size()));
  }
  if (!theta.allFinite()) throw Error("gains must be finite numbers");
  controller_->validate(theta);
}

Eigen::RowVectorXcd Loop::controller_transfer(cplx s, const Eigen::VectorXd& theta) const {
  return controller_->checked_transfer(s, theta, plant_->dofs());
}

cplx Loop::L_undelayed(cplx s, const Eigen::VectorXd& theta) const {
  if (controller_->feedback() == Feedback::State) return -(controller_transfer(s, theta) * plant_->receptance_column(s))(0);
  return -controller_->output_transfer(s, theta, plant_->dofs()) * plant_->output_receptance(s);
}

cplx Loop::L(cplx s, const Eigen::VectorXd& theta) const {
  return L_undelayed(s, theta) * detail::complex_exp(-s * tau_);
}

Eigen::VectorXcd Loop::regressor(cplx s) const {
  if (!controller_->linear_in_gains())
    throw Error("controller " + controller_->name() + " is not linear in its gains: no regressor");
  Eigen::VectorXcd phi(p_);
  const cplx delay = detail::complex_exp(-s * tau_);
  Eigen::VectorXd e = Eigen::VectorXd::Zero(p_);
  if (controller_->feedback() == Feedback::State) {
    Eigen::VectorXcd hb = plant_->receptance_column(s);
    for (int k = 0; k < p_; ++k) {
      e.setZero();
      e[k] = 1.0;
      phi[k] = -(controller_transfer(s, e) * hb)(0) * delay;
    }
  } else {
    const cplx h = plant_->output_receptance(s);
    for (int k = 0; k < p_; ++k) {
      e.setZero();
      e[k] = 1.0;
      phi[k] = -controller_transfer(s, e)(0) * h * delay;
    }
  }
  return phi;
}

int Loop::poles_at_origin(const Eigen::VectorXd& theta) const {
  int k = controller_->integrators(theta);
  const auto& p = plant_->poles();
  for (size_t i = 0; i < p.imaginary_axis.size(); ++i)
    if (p.imaginary_axis[i] == 0.0) k += p.imaginary_axis_order[i];
  return k;
}

std::vector<double> Loop::axis_poles_positive() const {
  std::vector<double> w;
  for (double x : plant_->poles().imaginary_axis)
    if (x > 0.0) w.push_back(x);
  return w;
}

std::optional<double> Loop::high_frequency_gain(const Eigen::VectorXd& theta) const {
  if (!controller_->neutral()) return std::nullopt;
  return controller_->high_frequency_gain(*plant_, theta);
}

}  // namespace receptune
