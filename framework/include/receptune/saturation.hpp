#pragma once
// Actuator saturation with anti-windup (docs/method.md section 6). The actuator delivers
//     w(t) = sat(v(t - tau)) + d(t),   sat(v) = min(max(v, lo), hi),
// and the controller, which knows the saturation model, corrects its integrator states at time t:
//   none:               xc' = A xc + Bz z + Br r                       (plain windup)
//   clamping:           the integrator states stop (xc_j' = 0) while v(t) is outside [lo, hi] and
//                       their update would drive v further out (conditional integration)
//   back-calculation:   xc' = A xc + Bz z + Br r + k (sat(v) - v) / Tt,  k = Cc_I^T / |Cc_I|^2
//                       on the integrator states I (rows of A that are zero): for a PID
//                       (xc = int e, v = ki xc + ...) this is xc' = e + (sat(v) - v) / (ki Tt).
//                       Tt defaults to sqrt(Ti Td) = sqrt(|kd / ki|), or Ti = |kp / ki| without
//                       derivative (Astrom-Hagglund), for laws with one integrator; else to tau.
// Impulses of the control (derivative on the error) cannot pass a bounded actuator and are dropped.
// The saturated loop is nonlinear: it is simulated by its own code path (saturated_simulation.cpp),
// a fixed-step fourth-order Runge-Kutta scheme on the same augmented loop as the linear simulator.
#include <limits>
#include <optional>
#include <string>

namespace receptune {

enum class AntiWindup { None, Clamping, BackCalculation };

struct Saturation {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  AntiWindup anti_windup = AntiWindup::None;
  double tracking_time = 0.0;  ///< Tt of back-calculation (s); 0: the default above
  bool active() const { return lo > -std::numeric_limits<double>::infinity() || hi < std::numeric_limits<double>::infinity(); }
  double operator()(double v) const { return v < lo ? lo : (v > hi ? hi : v); }
  /// Throws Error for lo >= hi, NaN or a negative Tt.
  void validate() const;
};

/// "U" (symmetric, U > 0) or "lo,hi" (lo < hi). Throws Error otherwise.
void parse_saturation_limits(const std::string& text, Saturation& s);
/// "none" | "clamping" | "back-calculation" | "back-calculation:Tt". Throws Error otherwise.
void parse_anti_windup(const std::string& text, Saturation& s);
std::string to_string(AntiWindup a);
/// Both texts together (CLI --saturation/--anti-windup, [design] keys saturation/anti_windup);
/// no limits: inactive, and an anti-windup without limits is an error.
Saturation saturation_from_text(const std::optional<std::string>& limits, const std::optional<std::string>& anti_windup);

}  // namespace receptune
