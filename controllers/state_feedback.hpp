#pragma once
// Shared law of the two state-feedback structures of method.md section 2, in the "positive"
// convention of the receptance literature:
//     u(t) = f^T x^(p+1)(t) + g^T x^(p)(t),   C(s) = (s^(p+1) f + s^p g)^T,
//     L(s) = -(s^(p+1) f + s^p g)^T H(s) b e^{-s tau}.
// p = 0 is RE (state feedback: f on x', g on x), p = 1 is RD (state-derivative feedback: f on
// x'', g on x'), which makes the closed loop neutral with |L(j inf)| = |f^T M^-1 b|.
#include <cmath>
#include <string>
#include <vector>

#include <receptune/controller.hpp>
#include <receptune/error.hpp>

namespace receptune::controllers {

template <int P>
class StateFeedback : public Controller {
 public:
  Feedback feedback() const override { return Feedback::State; }
  std::vector<std::string> parameter_names(int dofs) const override {
    std::vector<std::string> n;
    for (int i = 1; i <= dofs; ++i) n.push_back("f" + std::to_string(i));
    for (int i = 1; i <= dofs; ++i) n.push_back("g" + std::to_string(i));
    return n;
  }
  Eigen::RowVectorXcd transfer(cplx s, const Eigen::VectorXd& theta, int dofs) const override {
    const cplx sp = P == 0 ? cplx(1.0) : s;
    return (s * sp * theta.head(dofs).cast<cplx>() + sp * theta.tail(dofs).cast<cplx>()).transpose();
  }
  bool neutral() const override { return P == 1; }
  std::optional<double> high_frequency_gain(const Plant& plant, const Eigen::VectorXd& theta) const override {
    if (P == 0) return std::nullopt;
    auto mb = plant.inverse_mass_times_b();
    if (!mb) return std::nullopt;
    const int n = plant.dofs();
    return std::abs(theta.head(n).dot(*mb));
  }
  ControllerStateSpace time_law(const Plant& plant, const Eigen::VectorXd& theta, const SetpointWeights&) const override {
    const int n = plant.dofs();
    ControllerStateSpace ss;
    ss.A.resize(0, 0);
    ss.Bz.resize(0, 3 * n);
    ss.Br.resize(0);
    ss.C.resize(0);
    ss.Dz = Eigen::RowVectorXd::Zero(3 * n);
    ss.Dz.segment(P * n, n) = theta.tail(n).transpose();        // g on x^(P)
    ss.Dz.segment((P + 1) * n, n) = theta.head(n).transpose();  // f on x^(P+1)
    return ss;
  }
  void default_bounds(int dofs, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    lower = Eigen::VectorXd::Constant(2 * dofs, -10.0);
    upper = Eigen::VectorXd::Constant(2 * dofs, 10.0);
  }
  // g on x^(P) over +-10 k / w_ref^P, f on x^(P+1) over +-10 k / w_ref^(P+1), k = 1 / max_i
  // |(H(0) b)_i|; RD's f inside the neutral limit |f^T M^-1 b| < 1 (every f_i within
  // 0.9 / sum_i |(M^-1 b)_i|).
  void default_box(const PlantScale& s, int dofs, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    if (!s.state_stiffness) return default_bounds(dofs, lower, upper);
    const double k = *s.state_stiffness, w = s.w_ref;
    upper.resize(2 * dofs);
    const double f = P == 1 && s.state_inverse_mass ? 0.9 / *s.state_inverse_mass : kBoxDecade * k / std::pow(w, P + 1);
    upper.head(dofs).setConstant(f);
    upper.tail(dofs).setConstant(kBoxDecade * k / std::pow(w, P));
    lower = -upper;
  }
  std::string default_box_rule() const override {
    if (P == 0) return "g (on x) in +-10 k, f (on x') in +-10 k / w_ref; k = 1/max_i |(H(0) b)_i|, w_ref = min(lowest mode, 1/tau)";
    return "g (on x') in +-10 k / w_ref, f (on x'') in +-0.9 / sum_i |(M^-1 b)_i| (the neutral limit; +-10 k / w_ref^2 "
           "when M is unknown); k = 1/max_i |(H(0) b)_i|, w_ref = min(lowest mode, 1/tau)";
  }
};

}  // namespace receptune::controllers
