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
#include <limits>

namespace receptune::detail {

/// Whether a lag is one (docs/method.md section 6): from the smallest normal double (2^-1022 s) on.
/// Below it a lag's pole 1/lag may be beyond every double (from 2^-1024 s down it is): the law is
/// its lag-free limit, in the simulators and in lag_as_state() alike.
inline bool lag_resolvable(double lag) { return lag >= std::numeric_limits<double>::min(); }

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

/// A lag below the step inside a loop X' = F X + G p + ... (docs/method.md section 6): its step's
/// constants, the rows of the layer's vectors J1, J2 (header), and the recursion's running values.
/// The three recursions (simulation.cpp's fixed and dynamic sizes, modal_simulation.cpp) take every
/// scalar of the lag's step from the functions below.
struct LagLoop {
  LagStep step;
  double HJ1 = 0, HJ2 = 0;  ///< s = H X on J1, J2: the layer's part of s (the next step's lag input)
  double e1 = 0, e2 = 0;    ///< the layer's part of e per unit b, k (set_layer_trace)
  double u = 0;             ///< the lag's state at the step being written (the control at its time)
  double la = 0, lk = 0;    ///< the layer's J1 and J2 amplitudes at the last step's end / e^{-h/lag}
};

/// The smooth state's jump jb J1 + jk J2 at the start of a step whose layer amplitudes are (b, k):
/// the change of the layer's J1 and J2 parts since the last step's end. Carries (b, k) to the step's
/// end.
inline void layer_jump(LagLoop& g, double b, double k, double& jb, double& jk) {
  jb = b - g.la * g.step.decay;
  jk = k - g.lk * g.step.decay;
  g.la = b + k * g.step.hl;
  g.lk = k;
}

/// The layer's part of the plant's input at the step's end (at its start: b).
inline double layer_input_end(const LagStep& s, double b, double k) { return (b + k * s.hl) * s.decay; }

/// The layer's part of e = r - y is O(b lag^2): its exact integral over the step,
/// b lJ1 I1 + k (lJ2 I1 + lJ1 I2) (lJ1, lJ2: y = l x on J1, J2's x rows), is given to the trace
/// through e's start slope, times 12/h^2 (the cubic's integral then matches): e1 and e2 per unit b, k.
inline void set_layer_trace(LagLoop& g, double lJ1, double lJ2, double h) {
  const double ih2 = 12.0 / (h * h);
  g.e1 = lJ1 * g.step.I1 * ih2;
  g.e2 = (lJ2 * g.step.I1 + lJ1 * g.step.I2) * ih2;
}

/// The layer's term in e's start slope (set_layer_trace).
inline double layer_trace_slope(const LagLoop& g, double b, double k) { return b * g.e1 + k * g.e2; }

/// One step of the lag's own recursion. From s's Hermite data c over the step (per second) and the
/// step's layer (b, k): P's data into p (the actuator's input, one delay later), the next layer
/// (beta, kappa: the lag's response to its state's mismatch and to the layer's part of s) and the
/// control's data [u(0), P'(0), u(h), P'(h)] into v; u moves to the step's end. (p may be c.)
inline void lag_output(LagLoop& g, const double* c, double h, double b, double k, double* p, double* v, double& beta,
                       double& kappa) {
  lag_response(c, h, g.step.eps, p);
  const double c0 = -(b * g.HJ1 + k * g.HJ2);  // the layer's part of s
  const double bu = g.u - p[0], u1 = p[2] + bu * g.step.decay + c0 * g.step.rho;
  v[0] = g.u;
  v[1] = p[1];
  v[2] = u1;
  v[3] = p[3];
  g.u = u1;
  beta = bu;
  kappa = c0;
}

/// Dr1 r / lag, the control's jump at a reference step (the lag's response to Dr1 r delta), with
/// the division's remainder: exact to rounding where Dr1 / lag is a normal number.
inline double lag_pulse(double Dr1, double lag, double r) {
  const double q = Dr1 / lag, rem = std::fma(-q, lag, Dr1);
  return (q + rem / lag) * r;
}

}  // namespace receptune::detail
