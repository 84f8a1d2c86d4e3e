#pragma once
// Internal: a law's output lag below the step (ControllerStateSpace::lag; docs/method.md section 6,
// "A law with an output lag"), shared by the dense and the modal simulation paths. Over a step of
// length h with t = sigma / h and eps = lag / h, the lag  lag p' = -p + c  driven by a cubic c has
// the cubic particular solution
//     P = c - eps c. + eps^2 c.. - eps^3 c...    (dots: d/dt)
// and p = P + (p0 - P(0)) e^{-t/eps} exactly; an input term kappa e^{-sigma/lag} adds its response
// kappa (sigma/lag) e^{-sigma/lag}. A loop X' = F X + G p + ... driven by P + (beta + kappa
// sigma/lag) e^{-sigma/lag} is X_s - (beta J1 + kappa (J2 + J1 sigma/lag)) e^{-sigma/lag} with
// J1 = lag (I + lag F)^-1 G, J2 = (I + lag F)^-1 J1, where X_s, the smooth part, is driven by P
// alone (verify: (F + I/lag) J1 = G, (F + I/lag) J2 = J1 / lag).
#include <cmath>

namespace receptune::detail {

/// The per-step constants of a lag below the step.
struct LagStep {
  double eps = 0;    ///< lag / h
  double decay = 0;  ///< e^{-h/lag}
  double hl = 0;     ///< h / lag
  double rho = 0;    ///< (h/lag) e^{-h/lag}: (sigma/lag) e^{-sigma/lag} at the step's end
  double I1 = 0;     ///< int_0^h e^{-sigma/lag} = lag (1 - e^{-h/lag})
  double I2 = 0;     ///< int_0^h (sigma/lag) e^{-sigma/lag} = I1 - h e^{-h/lag}
  LagStep() = default;
  LagStep(double lag, double h)
      : eps(lag / h), decay(std::exp(-h / lag)), hl(h / lag), rho(decay * (h / lag)),
        I1(lag * -std::expm1(-h / lag)), I2(I1 - h * decay) {}
};

/// P's Hermite data [P(0), P'(0), P(h), P'(h)] (per second) from the cubic's [c0, c0', c1, c1'];
/// every term is at most eps^k times the cubic's own (eps < 1 where it is used: no cancellation,
/// nothing of size 1/lag).
inline void lag_response(const double* c, double h, double eps, double* p) {
  const double w0 = c[0], m0 = h * c[1], w1 = c[2], m1 = h * c[3];
  const double a2 = 3.0 * (w1 - w0) - 2.0 * m0 - m1, a3 = 2.0 * (w0 - w1) + m0 + m1;
  const double c2 = 2.0 * a2, c3 = 6.0 * a3, c2e = c2 + c3;  // c.. at 0 and at 1, c...
  const double n0 = m0 - eps * (c2 - eps * c3), n1 = m1 - eps * (c2e - eps * c3);
  const double ih = 1.0 / h;
  p[0] = w0 - eps * n0;
  p[1] = n0 * ih;
  p[2] = w1 - eps * n1;
  p[3] = n1 * ih;
}

/// Dr1 r / lag, the control's jump at a reference step (the lag's response to Dr1 r delta), with
/// the division's remainder: exact to rounding where Dr1 / lag is a normal number.
inline double lag_pulse(double Dr1, double lag, double r) {
  const double q = Dr1 / lag, rem = std::fma(-q, lag, Dr1);
  return (q + rem / lag) * r;
}

}  // namespace receptune::detail
