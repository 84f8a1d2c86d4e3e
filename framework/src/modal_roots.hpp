#pragma once
// Internal: the Newton correction D / D' of the closed-loop characteristic function for a plant
// known by its modes (the chain), used by the roots (roots.cpp) for large modal plants.
//
// D(s) = det M det(sI - F) f(s), f = 1 - e^{-s tau} g(s), det(sI - F) = prod_k den_k(s) det(sI - A),
// den_k = s^2 + d_k s + w_k^2, and in modal coordinates the open loop is
//     g(s) = sum_k c_k(s) beta_k / den_k(s),   c_k(s) = Dz_k(s) + Cc (sI - A)^-1 Bz_k(s),
// Dz_k(s) = (Dz_x + s Dz_v + s^2 Dz_a) phi_k (and Bz_k the same). Then
//     D'/D = h'/h + sum_{j != k} den_j'/den_j + sum_c 1/(s - mu_c),   h = den_k f,
// with k the mode nearest to s: h = den_k - e^{-s tau} (c_k beta_k + den_k g_{j != k}) is formed
// without the cancellation of f'/f + den_k'/den_k near the pole of mode k (a Newton start on an
// open-loop pole would otherwise stall there as if it were a root). O(n nc) per step.
#include <Eigen/Dense>

#include <receptune/controller.hpp>

#include "modal_form.hpp"

namespace receptune {

class ModalNewton {
 public:
  ModalNewton(const ModalForm& modes, const ControllerStateSpace& law, double tau);
  /// D(s) / D'(s), or 0 when it cannot be formed (s on a controller pole, non-finite values).
  cplx step(cplx s) const;
  /// The peak of mode k's term of g near its frequency (ranks the modes for the reduced loop).
  double mode_peak(int k) const;

 private:
  const ModalForm& f_;
  ControllerStateSpace law_;
  double tau_;
  Eigen::VectorXd dx_, dv_, da_;  // Dz parts on each mode
  Eigen::MatrixXd bx_, bv_, ba_;  // Bz parts (nc x n)
  Eigen::VectorXcd mu_;           // controller poles
};

}  // namespace receptune
