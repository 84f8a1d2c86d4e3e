// PIDF: PID with a first-order filter on the derivative (docs/method.md section 2), MATLAB's
// pid(Kp, Ki, Kd, Tf) and pidtune(G, 'PIDF'):
//     q(s) = kp + ki/s + kd s / (1 + Tf s),   C(s) = -q(s),   L(s) = q(s) l H(s) b e^{-s tau}.
// "PIDF" tunes Tf as a fourth gain (theta = [kp, ki, kd, Tf], Tf >= 0; Tf = 0 is the PID).
// "PIDF:N=10" fixes the filter through N as MATLAB's standard form pidstd(Kp, Ti, Td, N) does,
// Tf = Td / N = |kd / kp| / N (theta = [kp, ki, kd]); the modulus keeps the filter pole in the
// left half-plane when kd and kp have opposite signs, and kp = 0 makes Tf infinite, i.e. no
// derivative action. C is not linear in the gains either way: the search grid evaluates
// output_transfer() at every point on the cached plant part (loop_grid.hpp).
// Time-domain law: the PIDF written with a common denominator, a PID followed by a first-order lag,
//     kp (b r - y) + ki/s (r - y) + kd s/(1 + Tf s) (c r - y) = s_law / (1 + Tf s),
//     s_law = (kp + Tf ki)(b' r - y) + ki/s (r - y) + (kd + Tf kp) s (c' r - y)
// with (kp + Tf ki) b' = kp b + Tf ki and (kd + Tf kp) c' = Tf kp b + kd c: one state xi = int e
// and ControllerStateSpace::lag = Tf. No entry is of size 1/Tf, and Tf = 0 is the PID's law.
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

#include <receptune/controller.hpp>
#include <receptune/error.hpp>
#include <receptune/registry.hpp>

#include "pid_law.hpp"
#include "simd_clones.hpp"

namespace receptune::controllers {
namespace {

constexpr const char* kDescription =
    "output feedback PID with a derivative filter kd s/(1 + Tf s) on e = r - l x (gains kp, ki, kd, Tf; "
    "PIDF:N=<N> fixes Tf = |kd/kp|/N, gains kp, ki, kd)";

class PidfController final : public Controller {
 public:
  std::string name() const override { return n_ > 0 ? "PIDF:N=" + n_text_ : "PIDF"; }
  std::string description() const override { return kDescription; }
  Feedback feedback() const override { return Feedback::Output; }
  std::vector<std::string> parameter_names(int) const override {
    if (n_ > 0) return {"kp", "ki", "kd"};
    return {"kp", "ki", "kd", "Tf"};
  }
  bool linear_in_gains() const override { return false; }
  int integrators(const Eigen::VectorXd& t) const override { return t[1] != 0.0 ? 1 : 0; }
  std::optional<PidForm> pid_form(const Eigen::VectorXd& t) const override {
    const Terms k = terms(t);
    return PidForm{k.kp, k.ki, k.kd, 0.0, k.Tf};
  }
  std::string bounds_name() const override { return n_ > 0 ? "PID" : "PIDF"; }

  cplx output_transfer(cplx s, const Eigen::VectorXd& t, int) const override {
    const Terms k = terms(t);
    if (s.real() == 0.0 && s.imag() != 0.0) {  // s = jw, the search grid's case: real arithmetic
      double re, im;
      if (on_axis(k, s.imag(), re, im)) return {re, im};
      return on_axis_wide(k, s.imag());
    }
    cplx q = k.kp + k.kd * s / (1.0 + k.Tf * s);
    if (k.ki != 0.0) q += k.ki / s;  // ki = 0: no integrator (and no 0 * inf at s = 0)
    return -q;
  }
  // The search grid's call: one pass the compiler vectorises (w = 0 as output_transfer has it).
  void output_transfer_on_axis(const double* w, int n, const Eigen::VectorXd& t, int dofs, double* re,
                               double* im) const override {
    const Terms k = terms(t);
    const long long others = axis_values(k, w, n, re, im);
    for (int i = 0; others > 0 && i < n; ++i)  // w = 0 or outside the one-division range
      if (double a, b; !on_axis(k, w[i], a, b)) {
        const cplx c = output_transfer(cplx(0.0, w[i]), t, dofs);
        re[i] = c.real();
        im[i] = c.imag();
      }
  }
  Eigen::RowVectorXcd transfer(cplx s, const Eigen::VectorXd& t, int dofs) const override {
    Eigen::RowVectorXcd c(1);
    c(0) = output_transfer(s, t, dofs);
    return c;
  }

  ControllerStateSpace time_law(const Plant& plant, const Eigen::VectorXd& t, const SetpointWeights& w) const override {
    auto lopt = plant.sensor();
    if (!lopt) throw Error(name() + ": the time-domain law needs the sensor row l (a matrix plant)");
    const Eigen::VectorXd& l = *lopt;
    const int n = plant.dofs();
    const Terms k = terms(t);
    const bool filtered = k.kd != 0.0 && k.Tf > 0.0;  // (kd = 0: a PI, no filter)
    const double Tf = filtered ? k.Tf : 0.0;
    ControllerStateSpace ss;
    ss.A = Eigen::MatrixXd::Zero(1, 1);
    ss.Bz = Eigen::MatrixXd::Zero(1, 3 * n);
    ss.Br = Eigen::VectorXd::Ones(1);
    ss.C = Eigen::RowVectorXd::Constant(1, k.ki);
    ss.Dz = Eigen::RowVectorXd::Zero(3 * n);
    ss.Bz.block(0, 0, 1, n) = -l.transpose();  // xi' = r - l x
    ss.Dz.segment(0, n) = -(k.kp + Tf * k.ki) * l.transpose();
    ss.Dz.segment(n, n) = -(k.kd + Tf * k.kp) * l.transpose();
    ss.Dr = w.b * k.kp + Tf * k.ki;  // the proportional part of s_law on r, and its derivative part:
    ss.Dr1 = Tf * w.b * k.kp + w.c * k.kd;
    ss.lag = Tf;
    return ss;
  }

  void default_bounds(int, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    if (n_ > 0) {  // the PID's box
      lower = Eigen::Vector3d::Constant(-10.0);
      upper = Eigen::Vector3d::Constant(10.0);
      return;
    }
    lower = Eigen::Vector4d(-10.0, -10.0, -10.0, 0.0);  // the PID's box, and Tf in [0, 10] s
    upper = Eigen::Vector4d(10.0, 10.0, 10.0, 10.0);
  }
  // From the plant's scale: kp, ki, kd as the PID's box (pid_law.hpp), and Tf in [0, 1/w_ref], so
  // the filter's corner 1/Tf is never below the loop's frequency scale w_ref (a slower filter makes
  // kd s/(1 + Tf s) a constant kd/Tf across the band, which kp already covers).
  void default_box(const PlantScale& s, int dofs, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    if (!s.output_stiffness) return default_bounds(dofs, lower, upper);
    upper.resize(n_ > 0 ? 3 : 4);
    upper.head(3) = pid_box_upper(s);
    if (n_ <= 0) upper[3] = 1.0 / s.w_ref;
    lower = -upper;
    if (n_ <= 0) lower[3] = 0.0;
  }
  std::string default_box_rule() const override {
    return std::string(kPidBoxRule) + (n_ > 0 ? "" : ", Tf in [0, 1/w_ref]") + kPidBoxScale;
  }

  void validate(const Eigen::VectorXd& t) const override {
    if (n_ > 0 || (t[3] >= 0.0 && std::isfinite(t[3]))) return;
    std::ostringstream os;
    os << "PIDF: the filter time constant Tf must be >= 0 (got " << t[3] << ")";
    throw Error(os.str());
  }

  void configure(const std::string& options) override {
    const bool has_n = options.size() > 2 && (options[0] == 'N' || options[0] == 'n') && options[1] == '=';
    double v = 0.0;
    if (has_n) {
      const char* begin = options.c_str() + 2;
      char* end = nullptr;
      errno = 0;
      v = std::strtod(begin, &end);
      if (end == begin || *end != '\0' || errno == ERANGE) v = 0.0;
    }
    if (!(v > 0.0 && std::isfinite(v)))
      throw Error("PIDF takes the option N=<derivative filter ratio > 0> (Tf = |kd/kp|/N), got 'PIDF:" + options + "'");
    n_ = v;
    n_text_ = options.substr(2);
  }

 private:
  struct Terms {
    double kp, ki, kd, Tf;
  };
  // The gains as q(s) uses them: Tf from theta, or from N (kp = 0: no derivative action).
  Terms terms(const Eigen::VectorXd& t) const {
    if (n_ <= 0) return {t[0], t[1], t[2], t[3]};
    if (t[0] == 0.0) return {0.0, t[1], 0.0, 0.0};
    return {t[0], t[1], t[2], std::abs(t[2] / t[0]) / n_};
  }
  // C(jw) = -q(jw) in real arithmetic with one division (the search grid's cost per point):
  // kd jw/(1 + jw Tf) = kd (w wt + jw)/den and ki/(jw) = -j ki/w, with wt = w Tf, den = 1 + wt^2;
  // r = 1/(w den) gives both 1/den = w r and 1/w = den r (ki = 0: r = 1/den). Each is within
  // 2 ulp of the quotient, so C is within a few ulp of the quotient formula. False (re, im
  // unspecified) where r or its inverse would not be a normal number (w = 0, |w den| outside
  // [2^-1022, 2^1022], NaN): there on_axis_wide's quotients decide.
  RECEPTUNE_INLINE static bool on_axis(const Terms& k, double w, double& re, double& im) {
    const double wt = w * k.Tf, den = 1.0 + wt * wt;
    const double d = k.ki != 0.0 ? w * den : den, r = 1.0 / d;
    const double inv_den = k.ki != 0.0 ? w * r : r, inv_w = den * r;
    re = -(k.kp + k.kd * w * wt * inv_den);
    im = -(k.kd * w * inv_den - (k.ki != 0.0 ? k.ki * inv_w : 0.0));
    const double m = std::abs(d);  // r and 1/r normal (no scaling: a subnormal product is slow)
    return (w != 0.0) & (m >= std::numeric_limits<double>::min()) & (m <= 0x1p1022);
  }
  // on_axis for w[0..n-1] into re, im; returns the count of points outside its range (an integer
  // as wide as w: one loop the compiler vectorises, a sum it may reorder).
  RECEPTUNE_SIMD_CLONES static long long axis_values(const Terms k, const double* w, int n, double* re, double* im) {
    long long others = 0;
    for (int i = 0; i < n; ++i) {
      double a, b;
      others += on_axis(k, w[i], a, b) ? 0 : 1;
      re[i] = a;
      im[i] = b;
    }
    return others;
  }
  // The same with three divisions, for w != 0 outside on_axis' range.
  static cplx on_axis_wide(const Terms& k, double w) {
    const double wt = w * k.Tf, den = 1.0 + wt * wt;
    return -cplx(k.kp + k.kd * w * wt / den, k.kd * w / den - (k.ki != 0.0 ? k.ki / w : 0.0));
  }
  double n_ = 0.0;      ///< > 0: Tf fixed through N
  std::string n_text_;  ///< N as the user wrote it (the name re-creates the structure)
};

}  // namespace
RECEPTUNE_REGISTER_CONTROLLER(PidfController, "PIDF", kDescription);
}  // namespace receptune::controllers
