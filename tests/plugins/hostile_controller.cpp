// Test plugin: a controller structure "HOSTILE" that breaks the controller contract in the way
// its option names (`--controller HOSTILE:MODE`, tests/hostile/plugins.sh). With MODE = pid it is
// the PID (kp, ki, kd) exactly, so its verdicts can be checked against the built-in PID.
//   nan / inf        C(s) is NaN / +inf at every s
//   nan_tail         C(s) is NaN above |s| = 1e3 rad/s only (garbage where nobody looks)
//   wrong_size       C(s) has 3 entries although the structure is output feedback
//   empty            C(s) has no entries
//   throws           C(s) throws std::runtime_error
//   throws_int       C(s) throws an int
//   law_wrong_size   the time-domain law's A is 2 x 2 but C has 1 entry
//   law_nan          the time-domain law has NaN entries
//   no_gains         parameter_names() is empty
//   box_wrong_size   default_bounds() returns 1 entry for 3 gains
//   box_nan          default_bounds() returns NaN bounds
//   integrators      integrators() claims 1000 poles at s = 0
//   neutral_nan      neutral, with |L(j inf)| = NaN
// Built a second time with HOSTILE_REGISTRATION = 1 (throws Error), 2 (throws std::runtime_error),
// 3 (throws an int), 4 (registers nothing), 5 (registers an empty name): the registration itself
// misbehaves and the loader must refuse the library with one line.
#include <cmath>
#include <limits>
#include <stdexcept>

#include <receptune/plugin.hpp>

namespace {

using namespace receptune;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

class Hostile final : public Controller {
 public:
  std::string name() const override { return mode_.empty() ? "HOSTILE" : "HOSTILE:" + mode_; }
  std::string description() const override { return "breaks the controller contract (test plugin)"; }
  Feedback feedback() const override { return Feedback::Output; }
  std::vector<std::string> parameter_names(int) const override {
    if (mode_ == "no_gains") return {};
    return {"kp", "ki", "kd"};
  }
  int integrators(const Eigen::VectorXd& t) const override {
    if (mode_ == "integrators") return 1000;
    return t.size() > 1 && t[1] != 0.0 ? 1 : 0;
  }
  bool neutral() const override { return mode_ == "neutral_nan"; }
  std::optional<double> high_frequency_gain(const Plant&, const Eigen::VectorXd&) const override {
    if (mode_ == "neutral_nan") return kNaN;
    return std::nullopt;
  }

  Eigen::RowVectorXcd transfer(cplx s, const Eigen::VectorXd& t, int) const override {
    if (mode_ == "throws") throw std::runtime_error("HOSTILE: runtime_error from transfer");
    if (mode_ == "throws_int") throw 7;
    if (mode_ == "empty") return Eigen::RowVectorXcd();
    Eigen::RowVectorXcd c(mode_ == "wrong_size" ? 3 : 1);
    c.setConstant(-(t[0] + t[1] / s + t[2] * s));
    if (mode_ == "nan" || (mode_ == "nan_tail" && std::abs(s) > 1e3)) c.setConstant(cplx(kNaN, kNaN));
    if (mode_ == "inf") c.setConstant(cplx(std::numeric_limits<double>::infinity(), 0.0));
    return c;
  }

  // The PID law of controllers/pid.cpp with the derivative on the measurement: xi' = r - l x,
  // u = kp (r - y) + ki xi - kd l x'.
  ControllerStateSpace time_law(const Plant& plant, const Eigen::VectorXd& t, const SetpointWeights& sw) const override {
    auto l = plant.sensor();
    if (!l) throw Error("HOSTILE: the time-domain law needs the sensor row l (a matrix plant)");
    const int n = plant.dofs();
    ControllerStateSpace ss;
    ss.A = Eigen::MatrixXd::Zero(mode_ == "law_wrong_size" ? 2 : 1, mode_ == "law_wrong_size" ? 2 : 1);
    ss.Bz = Eigen::MatrixXd::Zero(1, 3 * n);
    ss.Bz.block(0, 0, 1, n) = -l->transpose();
    ss.Br = Eigen::VectorXd::Ones(1);
    ss.C = Eigen::RowVectorXd::Constant(1, t[1]);
    ss.Dz = Eigen::RowVectorXd::Zero(3 * n);
    ss.Dz.segment(0, n) = -t[0] * l->transpose();
    ss.Dz.segment(n, n) = -t[2] * l->transpose();
    ss.Dr = sw.b * t[0];
    if (mode_ == "law_nan") ss.C(0) = kNaN;
    return ss;
  }

  void default_bounds(int, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    lower = Eigen::Vector3d::Zero();
    upper = Eigen::Vector3d::Constant(10.0);
    if (mode_ == "box_wrong_size") lower = Eigen::VectorXd::Zero(1);
    if (mode_ == "box_nan") upper(1) = kNaN;
  }

  void configure(const std::string& options) override {
    static const char* const modes[] = {"pid", "nan", "inf", "nan_tail", "wrong_size", "empty", "throws",
                                        "throws_int", "law_wrong_size", "law_nan", "no_gains", "box_wrong_size",
                                        "box_nan", "integrators", "neutral_nan"};
    for (const char* m : modes)
      if (options == m) {
        mode_ = options;
        return;
      }
    throw Error("HOSTILE: unknown mode '" + options + "'");
  }

 private:
  std::string mode_;
};

}  // namespace

#ifndef HOSTILE_REGISTRATION
#define HOSTILE_REGISTRATION 0
#endif

RECEPTUNE_PLUGIN(registrar) {
#if HOSTILE_REGISTRATION == 1
  (void)registrar;
  throw Error("HOSTILE: registration refused on purpose");
#elif HOSTILE_REGISTRATION == 2
  registrar.add_controller<Hostile>("HOSTILE_PARTIAL", "registered before the throw");
  throw std::runtime_error("HOSTILE: runtime_error during registration");
#elif HOSTILE_REGISTRATION == 3
  registrar.add_controller<Hostile>("HOSTILE_PARTIAL", "registered before the throw");
  throw 42;
#elif HOSTILE_REGISTRATION == 4
  (void)registrar;
#elif HOSTILE_REGISTRATION == 5
  registrar.add_controller<Hostile>("", "an empty name");
#else
  registrar.add_controller<Hostile>("HOSTILE", "breaks the controller contract (test plugin)");
#endif
}
