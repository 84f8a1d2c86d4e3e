#include <receptune/controller.hpp>

#include <receptune/error.hpp>

#include <cmath>

#include "output_lag.hpp"

namespace receptune {

bool ControllerStateSpace::uses_acceleration() const {
  const Eigen::Index n3 = Dz.size();
  if (n3 == 0) return false;
  const Eigen::Index n = n3 / 3;
  return !Dz.tail(n).isZero(0.0);
}

ControllerStateSpace lag_as_state(const ControllerStateSpace& law) {
  ControllerStateSpace p = law;
  p.lag = 0.0;
  if (!detail::lag_resolvable(law.lag)) return p;
  const double g = 1.0 / law.lag;
  const Eigen::Index nc = law.A.rows(), nz = law.Dz.size();
  p.A = Eigen::MatrixXd::Zero(nc + 1, nc + 1);
  p.A.topLeftCorner(nc, nc) = law.A;
  p.A.block(nc, 0, 1, nc) = g * law.C;
  p.A(nc, nc) = -g;
  p.Bz = Eigen::MatrixXd::Zero(nc + 1, nz);
  p.Bz.topRows(nc) = law.Bz;
  p.Bz.row(nc) = g * law.Dz;
  p.Br = Eigen::VectorXd::Zero(nc + 1);
  p.Br.head(nc) = law.Br;
  p.Br[nc] = g * (law.Dr - g * law.Dr1);
  p.C = Eigen::RowVectorXd::Zero(nc + 1);
  p.C[nc] = 1.0;
  p.Dz = Eigen::RowVectorXd::Zero(nz);
  p.Dr = g * law.Dr1;
  p.Dr1 = 0.0;
  return p;
}

void Controller::default_bounds(int dofs, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const {
  const int p = parameter_count(dofs);
  lower = Eigen::VectorXd::Constant(p, -10.0);
  upper = Eigen::VectorXd::Constant(p, 10.0);
}

Eigen::RowVectorXcd Controller::checked_transfer(cplx s, const Eigen::VectorXd& theta, int dofs) const {
  Eigen::RowVectorXcd c = transfer(s, theta, dofs);
  const Eigen::Index want = feedback() == Feedback::State ? dofs : 1;
  if (c.size() != want)
    throw Error("controller " + name() + ": transfer() returned " + std::to_string(c.size()) + " entries, expected " +
                std::to_string(want) +
                (want == 1 ? " (output feedback: C(s) is 1 x 1)" : " (state feedback: C(s) is 1 x n, n = DOFs)"));
  return c;
}

cplx Controller::output_transfer(cplx s, const Eigen::VectorXd& theta, int dofs) const {
  return checked_transfer(s, theta, dofs)(0);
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
