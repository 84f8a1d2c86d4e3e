#pragma once
// A controller structure (method.md section 2) is a plugin: it names its gains, gives its transfer
// C(s; theta) from the measured signal to the control, and its time-domain law. The framework forms
// the loop gain from it:
//     L(s) = -C(s; theta) H(s) b e^{-s tau}        (state feedback:  C is a 1 x n row)
//     L(s) = -C(s; theta) l H(s) b e^{-s tau}      (output feedback: C is 1 x 1)
// so that the closed loop is 1 + L(s) = 0. With this sign, RE is C = (s f + g)^T and PID is
// C = -(kp + ki/s + kd s): u = -q(s) y, i.e. q(s) acting on e = r - y.
// Linearity in the gains is a fast path (Loop::regressor), not an assumption: a structure that
// is not linear (e.g. a derivative filter constant) returns linear_in_gains() == false.
#include <Eigen/Dense>
#include <complex>
#include <optional>
#include <string>
#include <vector>

#include <receptune/plant.hpp>
#include <receptune/plant_scale.hpp>

namespace receptune {

enum class Feedback { State, Output };
enum class DerivativeOn { Measurement, Error };

/// Setpoint weights of the PID family, MATLAB pid2's b and c (docs/method.md section 2):
///     u = kp (b r - y) + ki/s (r - y) + kd s (c r - y)  [+ ka s^2 (c r - y)]
/// (PIDF: kd s/(1 + Tf s) on c r - y). They change how the reference enters, never the loop
/// L(s): stability, Ms and margins do not depend on them. `--derivative-on measurement|error` is
/// c = 0 | 1 with b = 1. Structures without a reference input (RE, RD) ignore them.
struct SetpointWeights {
  double b = 1.0;  ///< weight of r in the proportional term
  double c = 0.0;  ///< weight of r in the derivative (and acceleration) terms
  static SetpointWeights derivative_on(DerivativeOn on) { return {1.0, on == DerivativeOn::Error ? 1.0 : 0.0}; }
  bool operator==(const SetpointWeights& o) const { return b == o.b && c == o.c; }
};

/// The controller's time-domain law as an LTI system, used by the simulator:
///     xc' = A xc + Bz z + Br r,    v = C xc + Dz z + Dr r + Dr1 r' + Dr2 r''
/// with z = [x; x'; x''] (3n) measured at time t, and the plant force b v(t - tau) (the delay sits
/// between measurement and actuation). Dr1/Dr2 are nonzero only for an ideal derivative/acceleration
/// that sees the reference (setpoint weight c != 0): a reference step then gives impulses
/// (Dr1 delta, Dr2 delta').
/// A law may end in a first-order lag (`lag` > 0, e.g. PIDF's derivative filter Tf, written with a
/// common denominator): the output above is then s, and the control is
///     v = s / (1 + lag d/dt),      i.e.  lag v' = -v + s,
/// with no state or entry of size 1/lag in the law itself. The simulator realises the lag exactly
/// at the actuator (it commutes with the delay), so a lag far below the step tends to the lag-free
/// law instead of amplifying rounding (docs/method.md section 6); lag_as_state() gives the same law
/// as a plain LTI law for the code that needs one (the roots). A lagged law reads no x'' (Dz's
/// acceleration block is zero) and has Dr2 = 0.
struct ControllerStateSpace {
  Eigen::MatrixXd A;      ///< nc x nc
  Eigen::MatrixXd Bz;     ///< nc x 3n
  Eigen::VectorXd Br;     ///< nc
  Eigen::RowVectorXd C;   ///< 1 x nc
  Eigen::RowVectorXd Dz;  ///< 1 x 3n
  double Dr = 0.0;
  double Dr1 = 0.0;
  double Dr2 = 0.0;
  double lag = 0.0;  ///< >= 0: the output lag (0: none; see above)
  /// True when Dz has nonzero acceleration entries: the closed loop is a neutral delay system.
  bool uses_acceleration() const;
};

/// A lagged law (lag > 0) as a plain LTI law with one more state, exactly: p~ = v - (Dr1/lag) r,
///     p~' = (C xc + Dz z + (Dr - Dr1/lag) r - p~) / lag,     v = p~ + (Dr1/lag) r.
/// Its entries are of size 1/lag (the conditioning the lagged form avoids; the reference terms only
/// matter for a reference step). A law without a lag, or with a lag below the smallest normal double
/// (2^-1022 s; from 2^-1024 s down its pole is beyond every double), is returned without it: the
/// lag-free limit, as the simulators take it (docs/method.md section 6).
ControllerStateSpace lag_as_state(const ControllerStateSpace& law);

/// A PID-family law in parallel form, q(s) = kp + ki/s + kd s/(1 + Tf s) + ka s^2 (Tf = 0: the
/// ideal derivative), u = q(s) e. What `receptune export` writes out (export.hpp).
struct PidForm {
  double kp = 0.0, ki = 0.0, kd = 0.0, ka = 0.0, tf = 0.0;
};

class Controller {
 public:
  virtual ~Controller() = default;

  /// Registry name, e.g. "PID".
  virtual std::string name() const = 0;
  virtual std::string description() const = 0;
  virtual Feedback feedback() const = 0;
  /// Gain names in the order the user types them (RE: f1..fn, g1..gn; PID: kp, ki, kd).
  virtual std::vector<std::string> parameter_names(int dofs) const = 0;
  int parameter_count(int dofs) const { return static_cast<int>(parameter_names(dofs).size()); }

  /// C(s; theta): 1 x n (State) or 1 x 1 (Output).
  virtual Eigen::RowVectorXcd transfer(cplx s, const Eigen::VectorXd& theta, int dofs) const = 0;
  /// transfer() with its size checked: 1 x n (State) or 1 x 1 (Output); another size (a plugin's
  /// mistake) is refused with an Error naming the controller, never indexed blindly.
  Eigen::RowVectorXcd checked_transfer(cplx s, const Eigen::VectorXd& theta, int dofs) const;
  /// C(s; theta) of an output-feedback structure as a scalar: the exact analysis (Loop::L) and the
  /// search grid of a structure that is not linear in its gains call it at every frequency
  /// (loop_grid.hpp). The default goes through checked_transfer() (a heap-allocated row per call);
  /// an override that does not allocate must give the same value bit for bit.
  virtual cplx output_transfer(cplx s, const Eigen::VectorXd& theta, int dofs) const;
  /// output_transfer(j w[i]) for i = 0..n-1 at once, as re[i] + j im[i] (w[i] >= 0): the search
  /// grid of a structure that is not linear in its gains calls it once per assessment. The default
  /// calls output_transfer point by point; an override (a loop the compiler vectorises) must give
  /// the same values bit for bit.
  virtual void output_transfer_on_axis(const double* w, int n, const Eigen::VectorXd& theta, int dofs, double* re,
                                       double* im) const;
  /// When true, C is linear in theta, so L(s; theta) = phi(s)^T theta with phi_k = L(s; e_k).
  virtual bool linear_in_gains() const { return true; }
  /// Order of the pole of C(s) at s = 0 (1 for an integrator), for the theta at hand.
  virtual int integrators(const Eigen::VectorXd& theta) const { (void)theta; return 0; }
  /// True when L(jw) does not vanish as w -> inf for general gains (RD, PIDA): a neutral closed loop.
  virtual bool neutral() const { return false; }
  /// |L(j inf)| for neutral structures (method.md section 2), nullopt if it cannot be known
  /// for this plant (e.g. measured data without M).
  virtual std::optional<double> high_frequency_gain(const Plant& plant, const Eigen::VectorXd& theta) const {
    (void)plant; (void)theta;
    return std::nullopt;
  }
  /// The time-domain law (see ControllerStateSpace) with the reference entering through the
  /// setpoint weights. Needs the sensor row for output feedback.
  virtual ControllerStateSpace time_law(const Plant& plant, const Eigen::VectorXd& theta,
                                        const SetpointWeights& weights) const = 0;
  /// Fixed search box (default +-10 on every gain); default_box() falls back to it.
  virtual void default_bounds(int dofs, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const;
  /// Search box when the problem file gives none, from the plant's scale (plant_scale.hpp,
  /// docs/problem-format.md "Default search boxes"). Default: default_bounds(dofs).
  virtual void default_box(const PlantScale& scale, int dofs, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const {
    (void)scale;
    default_bounds(dofs, lower, upper);
  }
  /// default_box's rule in words (`receptune plugins`).
  virtual std::string default_box_rule() const { return "+-10 on every gain (a fixed box, not scaled to the plant)"; }
  /// Throws Error if theta is not admissible for this structure (size is checked by the framework).
  virtual void validate(const Eigen::VectorXd& theta) const { (void)theta; }
  /// Options written after the name, `--controller NAME:OPTIONS` (e.g. "PIDF:N=10"), applied once
  /// right after the registry creates the structure. name() should then return "NAME:OPTIONS" so
  /// that result files and bench records re-create the same structure. Default: no options (Error).
  virtual void configure(const std::string& options);
  /// The gains as a PidForm for PID-family structures (PID, PIDA, PIDF), nullopt otherwise.
  virtual std::optional<PidForm> pid_form(const Eigen::VectorXd& theta) const { (void)theta; return std::nullopt; }
  /// Key of the problem file's [bounds.KEY] table for this structure (default: name()).
  virtual std::string bounds_name() const { return name(); }
};

}  // namespace receptune
