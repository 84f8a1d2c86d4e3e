#include <receptune/controller.hpp>

#include <receptune/error.hpp>

namespace receptune {

bool ControllerStateSpace::uses_acceleration() const {
  const Eigen::Index n3 = Dz.size();
  if (n3 == 0) return false;
  const Eigen::Index n = n3 / 3;
  return !Dz.tail(n).isZero(0.0);
}

void Controller::default_bounds(int dofs, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const {
  const int p = parameter_count(dofs);
  lower = Eigen::VectorXd::Constant(p, -10.0);
  upper = Eigen::VectorXd::Constant(p, 10.0);
}

void Controller::output_transfer_on_axis(const double* w, int n, const Eigen::VectorXd& theta, int dofs, double* re,
                                         double* im) const {
  for (int i = 0; i < n; ++i) {
    const cplx c = output_transfer(cplx(0.0, w[i]), theta, dofs);
    re[i] = c.real();
    im[i] = c.imag();
  }
}

void Controller::configure(const std::string& options) {
  throw Error("controller " + name() + " takes no options (got '" + name() + ":" + options + "')");
}

}  // namespace receptune
