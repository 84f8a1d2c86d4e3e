// Example controller plugin "PIDF_example": PID with a first-order filter on the derivative,
//     C(s) = -(kp + ki/s + kd s / (1 + Tf s)),   gains theta = [kp, ki, kd, Tf],  Tf > 0,
// so that L(s) = (kp + ki/s + kd s/(1 + Tf s)) l H(s) b e^{-s tau} (sign convention of
// controller.hpp). C is not linear in Tf: linear_in_gains() is false. As Tf -> 0 it is the PID.
// receptune has the same structure built in as "PIDF" (controllers/pidf.cpp, with the N option);
// this example keeps its own name so both can be loaded together.
#include <cmath>
#include <sstream>

#include <receptune/plugin.hpp>

namespace {

using namespace receptune;

class Pidf final : public Controller {
 public:
  std::string name() const override { return "PIDF_example"; }
  std::string description() const override { return "PID with a first-order derivative filter (kp, ki, kd, Tf)"; }
  Feedback feedback() const override { return Feedback::Output; }
  std::vector<std::string> parameter_names(int) const override { return {"kp", "ki", "kd", "Tf"}; }
  bool linear_in_gains() const override { return false; }
  int integrators(const Eigen::VectorXd& t) const override { return t[1] != 0.0 ? 1 : 0; }

  Eigen::RowVectorXcd transfer(cplx s, const Eigen::VectorXd& t, int) const override {
    Eigen::RowVectorXcd c(1);
    c(0) = -(t[0] + t[1] / s + t[2] * s / (1.0 + t[3] * s));
    return c;
  }

  // Two controller states: xi = int e and the filter state w, with Tf w' = -w + y_d, where
  // y_d = c r - y (setpoint weights b, c: c = 0 on the measurement, 1 on the error). Then
  //     kd s/(1 + Tf s) y_d = (kd/Tf) (y_d - w),
  // so the control needs no derivative of any signal and a reference step gives no impulse.
  ControllerStateSpace time_law(const Plant& plant, const Eigen::VectorXd& t, const SetpointWeights& sw) const override {
    auto l = plant.sensor();
    if (!l) throw Error("PIDF_example: the time-domain law needs the sensor row l (a matrix plant)");
    const int n = plant.dofs();
    const double kp = t[0], ki = t[1], kd = t[2], Tf = t[3];
    const double r_in_filter = sw.c;  // setpoint weight c: y_d = c r - y
    ControllerStateSpace ss;
    ss.A = Eigen::MatrixXd::Zero(2, 2);
    ss.A(1, 1) = -1.0 / Tf;
    ss.Bz = Eigen::MatrixXd::Zero(2, 3 * n);
    ss.Bz.block(0, 0, 1, n) = -l->transpose();       // xi' = r - l x
    ss.Bz.block(1, 0, 1, n) = -l->transpose() / Tf;  // w' = (y_d - w) / Tf
    ss.Br = Eigen::Vector2d(1.0, r_in_filter / Tf);
    ss.C = Eigen::RowVector2d(ki, -kd / Tf);
    ss.Dz = Eigen::RowVectorXd::Zero(3 * n);
    ss.Dz.segment(0, n) = -(kp + kd / Tf) * l->transpose();
    ss.Dr = sw.b * kp + r_in_filter * kd / Tf;  // kp (b r - y) + (kd/Tf) c r
    return ss;
  }

  void default_bounds(int, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    lower = Eigen::Vector4d(-10.0, -10.0, -10.0, 0.01);  // the PID's box, and Tf in [0.01, 10] s
    upper = Eigen::Vector4d(10.0, 10.0, 10.0, 10.0);
  }

  void validate(const Eigen::VectorXd& t) const override {
    if (t[3] > 0.0 && std::isfinite(t[3])) return;
    std::ostringstream os;
    os << "PIDF_example: the filter time constant Tf must be > 0 (got " << t[3] << ")";
    throw Error(os.str());
  }
};

}  // namespace

RECEPTUNE_PLUGIN(registrar) {
  registrar.add_controller<Pidf>("PIDF_example", "PID with a first-order derivative filter (kp, ki, kd, Tf)");
}
