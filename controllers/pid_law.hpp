#pragma once
// Shared law of the output-feedback structures of method.md section 2, acting on e = r - y,
// y = l x:
//     q(s) = kp + ki/s + kd s (+ ka s^2 for PIDA),   C(s) = -q(s),   L(s) = q(s) l H(s) b e^{-s tau}.
// PIDA makes the loop neutral: |L(j inf)| = |ka l M^-1 b|.
// Time-domain law (the simulator's ControllerStateSpace): one state xc = int e, the reference
// weighted by b in the proportional and c in the derivative/acceleration terms (SetpointWeights;
// c = 0, the default, puts them on the measurement -y); c != 0 makes a reference step add the
// impulses c kd delta (and c ka delta').
#include <cmath>
#include <string>
#include <vector>

#include <receptune/controller.hpp>
#include <receptune/error.hpp>

namespace receptune::controllers {

/// The PID family's plant-scaled box for kp, ki, kd (docs/problem-format.md, "Default search
/// boxes"): upper bounds 10 k, 10 k w_ref, 10 k / w_ref with k = 1/|l H(0) b|, w_ref = min(lowest
/// mode, 1/tau), so the loop gain at low frequency reaches 10 at the edge. Needs s.output_stiffness.
inline Eigen::Vector3d pid_box_upper(const PlantScale& s) {
  const double k = *s.output_stiffness, w = s.w_ref;
  return Eigen::Vector3d(kBoxDecade * k, kBoxDecade * k * w, kBoxDecade * k / w);
}
inline constexpr const char* kPidBoxRule = "kp in +-10 k, ki in +-10 k w_ref, kd in +-10 k / w_ref";
inline constexpr const char* kPidBoxScale = "; k = 1/|l H(0) b|, w_ref = min(lowest mode, 1/tau)";

template <bool Acceleration>
class PidLaw : public Controller {
 public:
  Feedback feedback() const override { return Feedback::Output; }
  std::vector<std::string> parameter_names(int) const override {
    if (Acceleration) return {"kp", "ki", "kd", "ka"};
    return {"kp", "ki", "kd"};
  }
  cplx output_transfer(cplx s, const Eigen::VectorXd& t, int) const override {
    // ki = 0: no integrator (integrators() says so, and the Nyquist sweep then starts at s = 0,
    // where ki/s would be 0 * inf = NaN).
    cplx q = t[0] + t[2] * s;
    if (t[1] != 0.0) q += t[1] / s;
    if (Acceleration) q += t[3] * s * s;
    return -q;
  }
  Eigen::RowVectorXcd transfer(cplx s, const Eigen::VectorXd& t, int dofs) const override {
    Eigen::RowVectorXcd c(1);
    c(0) = output_transfer(s, t, dofs);
    return c;
  }
  int integrators(const Eigen::VectorXd& theta) const override { return theta[1] != 0.0 ? 1 : 0; }
  bool neutral() const override { return Acceleration; }
  std::optional<PidForm> pid_form(const Eigen::VectorXd& t) const override {
    return PidForm{t[0], t[1], t[2], Acceleration ? t[3] : 0.0, 0.0};
  }
  std::optional<double> high_frequency_gain(const Plant& plant, const Eigen::VectorXd& theta) const override {
    if (!Acceleration) return std::nullopt;
    auto mb = plant.inverse_mass_times_b();
    auto l = plant.sensor();
    if (!mb || !l) return std::nullopt;
    return std::abs(theta[3] * l->dot(*mb));
  }
  ControllerStateSpace time_law(const Plant& plant, const Eigen::VectorXd& t, const SetpointWeights& w) const override {
    auto lopt = plant.sensor();
    if (!lopt) throw Error(name() + ": the time-domain law needs the sensor row l (a matrix plant)");
    const Eigen::VectorXd& l = *lopt;
    const int n = plant.dofs();
    const double ka = Acceleration ? t[3] : 0.0;
    ControllerStateSpace ss;
    ss.A = Eigen::MatrixXd::Zero(1, 1);
    ss.Bz = Eigen::MatrixXd::Zero(1, 3 * n);
    ss.Bz.block(0, 0, 1, n) = -l.transpose();  // xc' = e = r - l x
    ss.Br = Eigen::VectorXd::Ones(1);
    ss.C = Eigen::RowVectorXd::Constant(1, t[1]);
    ss.Dz = Eigen::RowVectorXd::Zero(3 * n);
    ss.Dz.segment(0, n) = -t[0] * l.transpose();
    ss.Dz.segment(n, n) = -t[2] * l.transpose();
    ss.Dz.segment(2 * n, n) = -ka * l.transpose();
    ss.Dr = w.b * t[0];  // kp (b r - y)
    ss.Dr1 = w.c * t[2];  // kd (c r' - y'): impulses at a reference step when c != 0
    ss.Dr2 = w.c * ka;
    return ss;
  }
  void default_bounds(int, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    const int p = Acceleration ? 4 : 3;
    lower = Eigen::VectorXd::Constant(p, -10.0);
    upper = Eigen::VectorXd::Constant(p, 10.0);
  }
  // kp, ki, kd over +-10 times k, k w_ref, k / w_ref with k = 1/|l H(0) b| (the loop gain at
  // low frequency reaches 10 at the edge); ka inside the neutral limit |ka l M^-1 b| < 1.
  void default_box(const PlantScale& s, int dofs, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    if (!s.output_stiffness) return default_bounds(dofs, lower, upper);
    const double k = *s.output_stiffness, w = s.w_ref;
    upper.resize(Acceleration ? 4 : 3);
    upper.head(3) = pid_box_upper(s);
    if (Acceleration) upper[3] = s.output_inverse_mass ? 0.9 / *s.output_inverse_mass : kBoxDecade * k / (w * w);
    lower = -upper;
  }
  std::string default_box_rule() const override {
    return std::string(kPidBoxRule) +
           (Acceleration ? ", ka in +-0.9 / |l M^-1 b| (the neutral limit; +-10 k / w_ref^2 when M is unknown)" : "") +
           kPidBoxScale;
  }
};

}  // namespace receptune::controllers
