// Exact time-domain simulation of the delayed closed loop (method.md section 6).
//
// The scheme
// ----------
// Plant state p = [x; x'] (2n), controller state xc (nc), X = [p; xc] (N = 2n + nc). With the plant
// input w(t) = v(t - tau) + d(t), the acceleration is x'' = M^-1 (b w - C x' - K x), so the measured
// vector is z = Zp p + Zw w with Zp = [I 0; 0 I; -M^-1 K  -M^-1 C], Zw = [0; 0; M^-1 b]. Hence
//     X' = F X + G w + E r,      F = [Ap 0; Bz Zp  A],  G = [Bp; Bz Zw],  E = [0; Br]
//     v  = H X + J w + Dr r (+ Dr1 r' + Dr2 r'')   H = [Dz Zp  Cc],  J = Dz Zw.
// x'' therefore never appears on both sides at the same instant: it is a function of the state
// and of the DELAYED controller output, and v(t) = H X(t) + J v(t - tau) + ... is explicit.
// (J = f^T M^-1 b for RD, -ka l M^-1 b for PIDA: the neutral structures; |J| = |L(j inf)|.)
//
// The step is h = tau / m (m whole steps per delay), so every instant where a signal can be
// discontinuous (t = 0 and its echoes t = j tau) is a grid point, and inside a step w is smooth.
// Over step [t_k, t_k + h] the input w is replaced by its cubic Hermite interpolant built from
// v and v' at both ends of the step m steps earlier (one-sided values, so jumps are exact).
// v' is known exactly: v' = H X' + J w' with X' = F X + G w + E r. The ODE is then integrated
// exactly for that cubic input by one matrix exponential of an augmented matrix (Van Loan 1978):
//     exp([hF  hG 0 0 0 hE; 0 S; 0 0]) with S the nilpotent shift of the monomials s^j / j!
// gives e^{Fh} and the responses to w = s^j (j = 0..3) and to a constant r, from which the
// responses to the four Hermite basis functions follow. Local error O(h^5) (interpolation error
// of w is O(h^4), integrated over h), global error O(h^4). The exponentials depend only on F, G,
// E, i.e. on the plant and on (A, Bz, Br) of the controller law: for RE, RD, PID and PIDA those
// do not depend on the gains, so one discretisation serves every gain vector; the gains only
// enter H, J, Dr (scalar products per step).
//
// tau = 0: w = (H X + Dr r + d) / (1 - J), the closed loop X' = (F + G H / (1 - J)) X + const is
// a plain LTI system, propagated exactly by e^{Fcl h} (the step only sets the sampling of the
// indices).
//
// Impulses (tracking, derivative/acceleration on the error): v contains Dr1 r delta(t) +
// Dr2 r delta'(t). An input w = c1 delta + c2 delta' makes the state X = G c2 delta + Y with a
// jump of Y by G c1 + F G c2 (substitute and match the delta and delta' terms), and the output
// v = H X + J w then carries the impulse (H G c2 + J c1) delta + J c2 delta', which re-enters one
// delay later: a geometric chain, applied exactly as state jumps at t = j tau.
//
// Indices: e = r - y is the cubic Hermite interpolant of (e, e') at the ends of each step (exact
// grid values, O(h^4) inside, consistent with the scheme); IAE, ISE, ITAE, ITSE integrate that
// cubic exactly (|e| split at its real roots; index_kernel.cpp, shared with the saturated path),
// overshoot/peaks use its interior extrema, the settling time its last crossing of the band.
#include <receptune/simulation.hpp>

#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>
#include <limits>

#include <receptune/error.hpp>

#include "balance.hpp"
#include "index_kernel.hpp"
#include "modal_simulation.hpp"
#include "number_text.hpp"
#include "output_lag.hpp"
#include "saturated_simulation.hpp"
#include "vector4.hpp"

namespace receptune {

namespace {

// A lag below this many steps is solved over each step in closed form (LoopState::lag_input).
constexpr double kLagInputSteps = 8.0;

/// How a law's output lag is realised (docs/method.md section 6), on the dense and the modal path:
/// none; at the plant's input, solved over each step in closed form (below kLagInputSteps steps of
/// a delayed loop: LoopState::lag_input, ModalLag); or as states (augment_lagged, lag_as_state).
enum class LagForm { None, Input, State };
LagForm lag_form(double lag, double tau, double h) {
  if (!(lag > 0.0)) return LagForm::None;
  return tau > 0 && lag < kLagInputSteps * h ? LagForm::Input : LagForm::State;
}

/// Whether a double holds a lagged law's lag: its pole 1/lag (detail::lag_resolvable) and its
/// reference pulse Dr1 / lag. A law whose lag it does not hold is simulated as lag_free_limit(law).
bool lag_representable(const ControllerStateSpace& law) {
  return detail::lag_resolvable(law.lag) && std::isfinite(law.Dr1 / law.lag);
}

/// The lag-free law of a lag far below the step: the limit, with the lag's part of Dr1 (below every
/// normal double) dropped.
ControllerStateSpace lag_free_limit(const ControllerStateSpace& law) {
  ControllerStateSpace limit = law;
  limit.lag = 0.0;
  if (std::abs(limit.Dr1) < std::numeric_limits<double>::min()) limit.Dr1 = 0.0;
  return limit;
}

using detail::Accumulator;
using detail::Cubic;
using detail::hermite;
using detail::V4;
using detail::V4i;

void record_sample(TimeSeries& ts, int n, double t, double r, double y, double u, double w,
                   const Eigen::Ref<const Eigen::VectorXd>& X) {
  ts.t.push_back(t);
  ts.r.push_back(r);
  ts.y.push_back(y);
  ts.e.push_back(r - y);
  ts.u.push_back(u);
  ts.w.push_back(w);
  ts.x.push_back(X.head(n));
  ts.xdot.push_back(X.segment(n, n));
}

/// Everything the time loop reads and writes (see Simulator::run).
struct LoopState {
  // set-up
  long steps = 0;
  int m = 0, n = 0, N = 0;
  bool delayed = true;
  double h = 0, T = 0, J = 0, Dr = 0, r = 0, dist = 0, HG = 0, HE = 0, cv0 = 0, cdv0 = 0, bound = 0;
  // The constants of v and v' (tau > 0): Dr r and HE r (a lagged law: s and s', with HGd d in s').
  double vc0 = 0, vc1 = 0;
  // A lagged law (ControllerStateSpace::lag > 0, realised at the actuator; dist is then 0 here and
  // enters through the constant input): the lag, the rows of delta = s - v and of the actuator's
  // lag state p, the load d (lag_outputs).
  double lag = 0, load = 0;
  int i_delta = -1, i_lag = -1;
  // A lag below the step (lag_input, tau > 0; docs/method.md section 6, "A lag below the step"):
  // the plant loop is the lag-free one. Over a step the lag's output is P(t) + (beta + kappa
  // sigma/lag) e^{-sigma/lag}, P cubic (lag_response): the ring holds P's Hermite data, beta and kappa
  // the amplitudes. The state X carried is the loop's smooth part: the exact one is X minus the layer
  // (beta J1 + kappa (J2 + J1 sigma/lag)) e^{-sigma/lag}, with J1 = lag (I + lag F)^-1 G and
  // J2 = lag (I + lag F)^-2 G; at each step X jumps by the change of the layer's J1, J2 parts.
  // The layer's part of s, -(beta H J1 + kappa H J2) e^{-sigma/lag}, enters the lag (its response:
  // that amplitude times (sigma/lag) e^{-sigma/lag}, the next kappa); its kappa H J1 sigma/lag part,
  // O(lag kappa), is left out. u: the lag's state at the step being written (v at its own time).
  // The layer's part of e = r - y, l (beta J1 + kappa (J2 + J1 sigma/lag))_x e^{-sigma/lag}, is
  // O(beta lag^2): its exact integral over the step, beta lJ1 I1 + kappa (lJ2 I1 + lJ1 I2), is
  // given to the trace through e's start slope (+12/h^2 of it: the cubic's integral then matches).
  bool lag_input = false;
  detail::LagLoop lg;              // the step's constants, the layer's rows, u and the layer's amplitudes
  double* beta = nullptr;          // 1 per slot
  double* kappa = nullptr;         // 1 per slot
  const double* J1 = nullptr;      // N
  const double* J2 = nullptr;      // N
  const double* PJ1 = nullptr;     // N: e^{Fh} J1, e^{Fh} J2 (the jump through the step)
  const double* PJ2 = nullptr;
  double RJ1[4] = {}, RJ2[4] = {};  // the jumps' parts of [s, s', y, y']
  // The divergence bound on |x'|: bound times the fastest mode (a velocity is a displacement
  // times a frequency; a loop at 1e11 rad/s must not diverge by moving at its own speed).
  double velocity_bound = 0;
  // The discretisation as plain arrays (N states): X_{k+1} = Phi X_k + Gam u_k + g0 with
  // u_k = [w0, h w0', w1, h w1'] (tau > 0; tau = 0: Gam unused, g0 the closed loop's constant input).
  const double* Phi = nullptr;  // N x N, column-major
  const double* Gam = nullptr;  // N x 4, column-major
  const double* g0 = nullptr;   // N
  const double* Rv = nullptr;   // 2 x N, row-major: v = Rv0 X + ..., v' = Rv1 X + ... (H, H F)
  const double* out = nullptr;  // n: the output row l (y = l x, y' = l x')
  const double* G = nullptr;    // N: the state jump of a unit impulse delta in w
  const double* FG = nullptr;   // N: the state jump of a unit delta' in w
  double* ring = nullptr;       // 4 per slot: v, v' at the start and at the end of a step
  double* trace = nullptr;      // 4 per step: e, e' at the start and at the end
  TimeSeries* ts = nullptr;
  int record_every = 1;
  const IndexCutoff* cutoff = nullptr;  // optional early exit
  // state in/out
  Eigen::VectorXd X;
  double vimp1 = 0, vimp2 = 0;  // pending impulse of v (delta, delta') at the last multiple of tau
  double q[4] = {};             // Rv X, y and y' at the current grid point
  // results
  Accumulator acc;
  long k = 0;
  bool diverged = false, cut_off = false;
  double t_stop = 0;
  double v_s = 0, dv_s = 0, v_e = 0, dv_e = 0, w0 = 0, dw0 = 0, w1 = 0, dw1 = 0;
  Eigen::VectorXd X_last_start;
};

constexpr int kChunk = Accumulator::kMaxSteps;

/// One chunk's per-step data (index j = step k0 + j); e's Hermite data go straight to the trace.
struct Chunk {
  double* X = nullptr;  // kChunk + 1 columns of np doubles: the state at the start of step j (after an impulse's
                        // jump); column c: the end state of the chunk's last step
  int np = 0;           // column stride (the state size, padded to whole vectors for the fixed sizes)
  alignas(32) double v[4 * kChunk];  // v, v' at the start and at the end of each step
  alignas(32) double w[4 * kChunk];  // w, w' at the start and at the end (the delayed input)
  double y0[kChunk];                 // y at the start of each step (recorded runs)
  long long bad[kChunk];             // nonzero where the step's end state fails the divergence test
};

/// y = l x and y' = l x' of a state (l: the output row, n entries).
inline void output_of(const LoopState& L, const double* x, double& y, double& dy) {
  y = dy = 0.0;
  for (int i = 0; i < L.n; ++i) {
    y += L.out[i] * x[i];
    dy += L.out[i] * x[L.n + i];
  }
}

/// After the jump of an impulse at step k: v's new impulse (recorded in a time series).
__attribute__((noinline)) void next_impulse(LoopState& L, long k) {
  const double c1 = L.vimp1, c2 = L.vimp2;
  L.vimp1 = L.HG * c2 + L.J * c1;
  L.vimp2 = L.J * c2;
  if (std::abs(L.vimp1) < 1e-300 && std::abs(L.vimp2) < 1e-300) L.vimp1 = L.vimp2 = 0.0;
  if (L.ts && (L.vimp1 != 0.0 || L.vimp2 != 0.0)) L.ts->impulses.push_back({k * L.h, L.vimp1, L.vimp2});
}

// Four-double lanes (V4, vector4.hpp); eight for the wider variant of propagate_fixed.
using V8 = double __attribute__((vector_size(64)));
using V8i = long long __attribute__((vector_size(64)));
template <int W>
struct Vectors;  // W doubles and W integers of the same size
template <>
struct Vectors<4> {
  using D = V4;
  using I = V4i;
};
template <>
struct Vectors<8> {
  using D = V8;
  using I = V8i;
};

/// The recursion of steps k0 .. k0 + c - 1, the only sequential part of a run, on the state padded
/// to NV vectors of W rows (W = 4, or 8 for 5..8 states; kept in registers), each state entry also
/// spread over a whole vector (xc, xs), every per-step quantity in whole vectors:
///   w = [w0, w0', w1, w1'] = the ring slot of the step m steps earlier (+ the load), u = w [1 h 1 h];
///   X_{k+1} = g0 + Gam u + Phi X_k, column by column (the Phi sum split in two halves of the
///   columns: a shorter dependency chain from one step to the next);
///   s = [Rv0 X, Rv1 X, y, y'] = sum over the columns of X's entries times [Rv0; Rv1; l; l'];
///   [v_s, v_s', v_e, v_e'] = [s0, s1 at the start, s0, s1 at the end] + J w + HG [0, w0, 0, w1]
///   + [Dr r, HE r, Dr r, HE r]   (tau = 0: + [cv0, cdv0, cv0, cdv0]);
///   [e_s, e_s', e_e, e_e'] = [r, 0, r, 0] - [y, y' at the start, y, y' at the end]
/// into the ring (read again m steps later), the chunk and the trace, and the divergence test of
/// the end state (plant rows) into the chunk. The sums are formed in the same order as
/// propagate_dynamic's. x: the state (NS doubles, in and out). Returns the ring slot of step k0 + c.
// (an AVX2 clone under GCC: RECEPTUNE_KERNEL_CLONES, vector4.hpp)

template <int NS, bool Delayed, bool Lag = false>
RECEPTUNE_KERNEL_CLONES long propagate_fixed(LoopState& L, long k0, int c,
                                                                                  long slot, double* x, Chunk& C) {
  constexpr int W = 4;
  using VW = typename Vectors<W>::D;
  using VWi = typename Vectors<W>::I;
  constexpr int NV = (NS + W - 1) / W, NP = W * NV, half = NS / 2;
  static_assert(NP * sizeof(double) == sizeof(VW) * NV);
  const double h = L.h, J = L.J, HG = L.HG, r = L.r;
  VW P[NS][NV], Gm[4][NV], g0[NV], Gj[NV], FGj[NV], xv[NV], J1v[NV], J2v[NV], PJ1v[NV], PJ2v[NV];
  VWi plant[NV];  // all ones on the plant's rows (the divergence test), zero elsewhere
  VW bound[NV];   // the divergence bound of each row: displacements, velocities (velocity_bound)
  V4 Rc[NS];      // column cc of [Rv0; Rv1; l (y); l (y')]
  auto lane = [](const double* col, int i) { return i < NS ? col[i] : 0.0; };
  const int n = L.n;
  for (int v = 0; v < NV; ++v)
    for (int l = 0; l < W; ++l) {
      const int i = W * v + l;
      for (int cc = 0; cc < NS; ++cc) P[cc][v][l] = lane(L.Phi + cc * NS, i);
      for (int cc = 0; cc < 4; ++cc) Gm[cc][v][l] = Delayed ? lane(L.Gam + cc * NS, i) : 0.0;
      g0[v][l] = lane(L.g0, i);
      Gj[v][l] = lane(L.G, i);
      FGj[v][l] = lane(L.FG, i);
      J1v[v][l] = Lag ? lane(L.J1, i) : 0.0;
      J2v[v][l] = Lag ? lane(L.J2, i) : 0.0;
      PJ1v[v][l] = Lag ? lane(L.PJ1, i) : 0.0;
      PJ2v[v][l] = Lag ? lane(L.PJ2, i) : 0.0;
      plant[v][l] = i < 2 * n ? -1 : 0;
      bound[v][l] = i < n ? L.bound : L.velocity_bound;
      xv[v][l] = lane(x, i);
    }
  for (int cc = 0; cc < NS; ++cc)
    Rc[cc] = V4{L.Rv[cc], L.Rv[NS + cc], cc < n ? L.out[cc] : 0.0, cc >= n && cc < 2 * n ? L.out[cc - n] : 0.0};
  const V4 zero = {0, 0, 0, 0};
  const VWi abs_bits = ~(VWi{} + (1LL << 63));
  const V4 wscale = {1.0, h, 1.0, h}, wshift = {L.dist, 0.0, L.dist, 0.0};
  const V4 vconst = Delayed ? V4{L.vc0, L.vc1, L.vc0, L.vc1} : V4{L.cv0, L.cdv0, L.cv0, L.cdv0};
  const V4 rzero = {r, 0.0, r, 0.0};
  VW xc[NS];  // the state's entries, each in every lane of a W-vector ...
  V4 xs[NS];  // ... and of a 4-vector
  auto spread = [&] {
    for (int cc = 0; cc < NS; ++cc) {
      const double e = xv[cc / W][cc % W];
      xc[cc] = VW{} + e;
      xs[cc] = V4{} + e;
    }
  };
  auto outputs = [&] {
    V4 t = Rc[0] * xs[0];
    for (int cc = 1; cc < NS; ++cc) t += Rc[cc] * xs[cc];
    return t;
  };
  spread();
  double* __restrict tr = L.trace + 4 * k0;
  V4 s = {L.q[0], L.q[1], L.q[2], L.q[3]};
  V4 w = zero, vv = zero;
  VW xa[NV], xb[NV];
  // (Lag: LoopState's lag in a local: the stores to beta, kappa cannot alias it)
  [[maybe_unused]] detail::LagLoop lg = L.lg;
  [[maybe_unused]] const V4 lg_R1 = {L.RJ1[0], L.RJ1[1], L.RJ1[2], L.RJ1[3]}, lg_R2 = {L.RJ2[0], L.RJ2[1], L.RJ2[2], L.RJ2[3]};
  double* __restrict lg_beta = L.beta;
  double* __restrict lg_kappa = L.kappa;
  for (int j = 0; j < c; ++j) {
    [[maybe_unused]] double b_lag = 0.0, k_lag = 0.0, jb_lag = 0.0, jk_lag = 0.0;  // (Lag: this step's layer)
    if constexpr (Delayed) {
      if (slot == 0 && k0 + j > 0 && (L.vimp1 != 0.0 || L.vimp2 != 0.0)) {
        // The impulse of v one delay ago: the exact state jump X += G c1 + FG c2.
        for (int v = 0; v < NV; ++v) xv[v] += Gj[v] * L.vimp1 + FGj[v] * L.vimp2;
        spread();
        s = outputs();
        next_impulse(L, k0 + j);
      }
      if constexpr (Lag) {  // the layer of this step's lag output: the smooth state's jump (LoopState),
        b_lag = lg_beta[slot];  // applied through the step (PJ1, PJ2) and to the outputs at its start
        k_lag = lg_kappa[slot];
        detail::layer_jump(lg, b_lag, k_lag, jb_lag, jk_lag);
        s += lg_R1 * jb_lag + lg_R2 * jk_lag;
      }
      // The delayed controller output over this step: v on the step m steps earlier (zero history).
      __builtin_memcpy(&w, L.ring + 4 * slot, sizeof w);
      w += wshift;
      const V4 u = w * wscale;
      const VW u0 = VW{} + u[0], u1 = VW{} + u[1], u2 = VW{} + u[2], u3 = VW{} + u[3];
      for (int v = 0; v < NV; ++v) xa[v] = g0[v] + Gm[0][v] * u0 + Gm[1][v] * u1 + Gm[2][v] * u2 + Gm[3][v] * u3;
      if constexpr (Lag) {
        const VW jb = VW{} + jb_lag, jk = VW{} + jk_lag;
        for (int v = 0; v < NV; ++v) xa[v] += PJ1v[v] * jb + PJ2v[v] * jk;
      }
    } else {
      for (int v = 0; v < NV; ++v) xa[v] = g0[v];
    }
    VW* col = reinterpret_cast<VW*>(C.X) + static_cast<std::ptrdiff_t>(j) * NV;
    for (int v = 0; v < NV; ++v) col[v] = xv[v];
    if constexpr (Lag) {  // (the state at the step's start: with its jump)
      const VW jb = VW{} + jb_lag, jk = VW{} + jk_lag;
      for (int v = 0; v < NV; ++v) col[v] += J1v[v] * jb + J2v[v] * jk;
    }
    C.y0[j] = s[2];
    for (int v = 0; v < NV; ++v) xb[v] = P[half][v] * xc[half];
    for (int cc = 0; cc < half; ++cc)
      for (int v = 0; v < NV; ++v) xa[v] += P[cc][v] * xc[cc];
    for (int cc = half + 1; cc < NS; ++cc)
      for (int v = 0; v < NV; ++v) xb[v] += P[cc][v] * xc[cc];
    VWi out_of_bound = {};
    for (int v = 0; v < NV; ++v) {
      xv[v] = xa[v] + xb[v];
      const VW ax = reinterpret_cast<VW>(reinterpret_cast<VWi>(xv[v]) & abs_bits);
      out_of_bound |= ~(ax <= bound[v]) & plant[v];  // (a NaN compares false: out of bound)
    }
    spread();
    const V4 s1 = outputs();
    const V4 qq = RECEPTUNE_SHUFFLE(s, s1, 0, 1, 4, 5);
    V4 vc;  // the control's data (a lag below the step: the lag's, LagInput)
    if constexpr (Delayed) {
      vv = qq + J * w + HG * RECEPTUNE_SHUFFLE(w, zero, 4, 0, 4, 2) + vconst;
      vc = vv;
      if constexpr (Lag) {  // the lag's step: P into the ring, the lag's state as the control
        double pv[4] = {vv[0], vv[1], vv[2], vv[3]}, cv[4];
        detail::lag_output(lg, pv, h, b_lag, k_lag, pv, cv, lg_beta[slot], lg_kappa[slot]);
        vc = V4{cv[0], cv[1], cv[2], cv[3]};
        vv = V4{pv[0], pv[1], pv[2], pv[3]};
        w += V4{b_lag, 0.0, detail::layer_input_end(lg.step, b_lag, k_lag), 0.0};  // (the plant's input, recorded)
      }
      __builtin_memcpy(L.ring + 4 * slot, &vv, sizeof vv);  // this slot is read again m steps later
      slot = slot + 1 == L.m ? 0 : slot + 1;
    } else {
      vv = qq + vconst;
      w = vv + wshift;  // w = v + d (no delay)
      vc = vv;
    }
    V4 ee = rzero - RECEPTUNE_SHUFFLE(s, s1, 2, 3, 6, 7);
    if constexpr (Lag) ee[1] += detail::layer_trace_slope(lg, b_lag, k_lag);
    __builtin_memcpy(tr + 4 * j, &ee, sizeof ee);
    __builtin_memcpy(C.v + 4 * j, &vc, sizeof vc);
    __builtin_memcpy(C.w + 4 * j, &w, sizeof w);
    // Not finite v at the end: out of bound too (x - x = 0 iff x is finite).
    long long bad = (vc[2] - vc[2] == 0.0) ? 0 : 1;
    for (int l = 0; l < W; ++l) bad |= out_of_bound[l];
    C.bad[j] = bad;
    s = s1;
  }
  VW* col = reinterpret_cast<VW*>(C.X) + static_cast<std::ptrdiff_t>(c) * NV;
  for (int v = 0; v < NV; ++v) col[v] = xv[v];
  for (int i = 0; i < NS; ++i) x[i] = xv[i / W][i % W];
  for (int i = 0; i < 4; ++i) L.q[i] = s[i];
  if constexpr (Lag) L.lg = lg;
  return slot;
}

/// The same recursion for a state size known at run time (column stride N; scratch: 2 N doubles).
template <bool Delayed, bool Lag = false>
long propagate_dynamic(LoopState& L, long k0, int c, long slot, double* __restrict x, double* __restrict scratch,
                       Chunk& C) {
  const int N = L.N, half = N / 2, n = L.n;
  const double h = L.h, J = L.J, vc0 = L.vc0, vc1 = L.vc1, r = L.r, dist = L.dist, HG = L.HG;
  const double* __restrict Phi = L.Phi;
  const double* __restrict Gam = L.Gam;
  const double* __restrict g0 = L.g0;
  const double* __restrict Rv = L.Rv;
  double* __restrict xa = scratch;
  double* __restrict xb = scratch + N;
  double q0 = L.q[0], q1 = L.q[1], y = L.q[2], dy = L.q[3];
  for (int j = 0; j < c; ++j) {
    const long k = k0 + j;
    double w0, dw0, w1, dw1, v_s, dv_s, v_e, dv_e;
    [[maybe_unused]] double b_lag = 0.0, k_lag = 0.0;  // (Lag: this step's layer amplitudes)
    if constexpr (Delayed) {
      if constexpr (Lag) {  // the layer of this step's lag output: the smooth state's jump (LoopState)
        b_lag = L.beta[slot];
        k_lag = L.kappa[slot];
        double jb, jk;
        detail::layer_jump(L.lg, b_lag, k_lag, jb, jk);
        q0 = q1 = 0.0;
        for (int i = 0; i < N; ++i) {
          x[i] += L.J1[i] * jb + L.J2[i] * jk;
          q0 += Rv[i] * x[i];
          q1 += Rv[N + i] * x[i];
        }
        output_of(L, x, y, dy);
      }
      if (slot == 0 && k > 0 && (L.vimp1 != 0.0 || L.vimp2 != 0.0)) {
        q0 = q1 = 0.0;
        for (int i = 0; i < N; ++i) {
          x[i] += L.G[i] * L.vimp1 + L.FG[i] * L.vimp2;
          q0 += Rv[i] * x[i];
          q1 += Rv[N + i] * x[i];
        }
        output_of(L, x, y, dy);
        next_impulse(L, k);
      }
      const double* rs = L.ring + 4 * slot;
      w0 = rs[0] + dist;
      dw0 = rs[1];
      w1 = rs[2] + dist;
      dw1 = rs[3];
      const double u1 = dw0 * h, u3 = dw1 * h;
      for (int i = 0; i < N; ++i) xa[i] = g0[i] + Gam[i] * w0 + Gam[N + i] * u1 + Gam[2 * N + i] * w1 + Gam[3 * N + i] * u3;
      v_s = q0 + J * w0 + vc0;  // (the same order of sums as propagate_fixed)
      dv_s = q1 + J * dw0 + HG * w0 + vc1;
    } else {
      v_s = q0 + L.cv0;
      dv_s = q1 + L.cdv0;
      for (int i = 0; i < N; ++i) xa[i] = g0[i];
    }
    double* col = C.X + static_cast<std::ptrdiff_t>(j) * N;
    for (int i = 0; i < N; ++i) {
      col[i] = x[i];
      xb[i] = Phi[half * N + i] * x[half];
    }
    C.y0[j] = y;
    double* tr = L.trace + 4 * k;
    tr[0] = r - y;
    tr[1] = -dy;
    if constexpr (Lag) tr[1] += detail::layer_trace_slope(L.lg, b_lag, k_lag);
    for (int cc = 0; cc < half; ++cc)
      for (int i = 0; i < N; ++i) xa[i] += Phi[cc * N + i] * x[cc];
    for (int cc = half + 1; cc < N; ++cc)
      for (int i = 0; i < N; ++i) xb[i] += Phi[cc * N + i] * x[cc];
    q0 = q1 = 0.0;
    long long bad = 0;
    for (int i = 0; i < N; ++i) {
      x[i] = xa[i] + xb[i];
      q0 += Rv[i] * x[i];
      q1 += Rv[N + i] * x[i];
      if (i < 2 * n && !(std::abs(x[i]) <= (i < n ? L.bound : L.velocity_bound))) bad = 1;
    }
    output_of(L, x, y, dy);
    tr[2] = r - y;
    tr[3] = -dy;
    if constexpr (Delayed) {
      v_e = q0 + J * w1 + vc0;
      dv_e = q1 + J * dw1 + HG * w1 + vc1;
      double* rs = L.ring + 4 * slot;
      rs[0] = v_s;
      rs[1] = dv_s;
      rs[2] = v_e;
      rs[3] = dv_e;
      if constexpr (Lag) {  // the lag's step (as propagate_fixed's): P into the ring, the lag's state as the control
        double cv[4];
        detail::lag_output(L.lg, rs, h, b_lag, k_lag, rs, cv, L.beta[slot], L.kappa[slot]);
        v_s = cv[0];
        dv_s = cv[1];
        v_e = cv[2];
        dv_e = cv[3];
        w0 += b_lag;  // (the plant's input, recorded)
        w1 += detail::layer_input_end(L.lg.step, b_lag, k_lag);
      }
      slot = slot + 1 == L.m ? 0 : slot + 1;
    } else {
      v_e = q0 + L.cv0;
      dv_e = q1 + L.cdv0;
      w0 = v_s + dist;
      dw0 = dv_s;
      w1 = v_e + dist;
      dw1 = dv_e;
    }
    const double vj[4] = {v_s, dv_s, v_e, dv_e}, wj[4] = {w0, dw0, w1, dw1};
    for (int i = 0; i < 4; ++i) {
      C.v[4 * j + i] = vj[i];
      C.w[4 * j + i] = wj[i];
    }
    C.bad[j] = bad != 0 || !std::isfinite(v_e) ? 1 : 0;
  }
  double* col = C.X + static_cast<std::ptrdiff_t>(c) * N;
  for (int i = 0; i < N; ++i) col[i] = x[i];
  L.q[0] = q0;
  L.q[1] = q1;
  L.q[2] = y;
  L.q[3] = dy;
  return slot;
}

/// A lagged law's control and actuator data of a chunk's steps (LoopState::lag > 0). The kernels
/// wrote s, s' (the lag's input) into C.v and the delayed s, s' (tau = 0: s) into C.w; the control
/// is v = s - delta and the plant's input p + d, with the states delta (= s - v) and p at both ends
/// of each step. Their derivatives (s - v)/lag and (w_in - p)/lag are exact but, for a lag below
/// the step, say nothing about the step: the fast transient they carry dies within it. The slope
/// given to the cubics of v and w (the control peak, the recorded input) is therefore
///     (s - v) / max(lag, h) + s' max(0, 1 - lag/h):
/// the exact derivative for lag >= h, the transient's chord over the step plus the slow slope s'
/// for lag < h (the same at lag = h; s' for lag -> 0, the lag-free law's one-sided slope).
void lag_outputs(const LoopState& L, Chunk& C, int c) {
  const double span = 1.0 / std::max(L.lag, L.h), slow = std::max(0.0, 1.0 - L.lag / L.h);
  for (int j = 0; j < c; ++j) {
    const double* x0 = C.X + static_cast<std::ptrdiff_t>(j) * C.np;
    const double* x1 = x0 + C.np;
    double* v = C.v + 4 * j;
    double* w = C.w + 4 * j;
    const double d0 = x0[L.i_delta], d1 = x1[L.i_delta], p0 = x0[L.i_lag], p1 = x1[L.i_lag];
    v[1] = d0 * span + v[1] * slow;
    v[3] = d1 * span + v[3] * slow;
    v[0] -= d0;
    v[2] -= d1;
    w[1] = (w[0] - p0) * span + w[1] * slow;
    w[3] = (w[2] - p1) * span + w[3] * slow;
    w[0] = p0 + L.load;
    w[2] = p1 + L.load;
  }
}

/// The time loop, with the state size NS fixed at compile time for the common small loops or
/// Eigen::Dynamic; Delayed (tau > 0) is a template flag. The steps run in chunks of
/// Accumulator::kMaxSteps: propagate_*() runs the recursion (state, delayed input, v, the trace of
/// e, the divergence test), then the chunk's recorded samples are formed, the index kernel takes the
/// chunk at once (index_kernel.cpp), and the optional cut-off (LoopState::cutoff) is tested after
/// it. On return the run's state and results are in L (the only copy run() reads).
template <int NS, bool Delayed, bool Lag = false>
void time_loop(LoopState& L) {
  const int N = NS > 0 ? NS : L.N, n = L.n;
  const double h = L.h, r = L.r;
  Chunk C;
  constexpr int W = 4, NP = NS > 0 ? W * ((NS + W - 1) / W) : 1;  // propagate_fixed's columns
  C.np = NS > 0 ? NP : N;
  alignas(64) double xs_fixed[NS > 0 ? NP * (kChunk + 1) : 1];
  double x_fixed[NS > 0 ? NS : 1];
  // (dynamic size: chunk states, the state, scratch)
  std::vector<double> dyn(NS > 0 ? 0 : static_cast<std::size_t>(N) * (kChunk + 4));
  C.X = NS > 0 ? xs_fixed : dyn.data();
  double* x = NS > 0 ? x_fixed : dyn.data() + static_cast<std::size_t>(N) * (kChunk + 1);
  double* scratch = x + N;
  for (int i = 0; i < N; ++i) x[i] = L.X[i];
  const long steps = L.steps;
  long k = 0, slot = 0;
  int last_c = 0;
  while (k < steps) {
    const long k0 = k;
    const int c = static_cast<int>(std::min<long>(kChunk, steps - k0));
    if constexpr (NS > 0)
      slot = propagate_fixed<NS, Delayed, Lag>(L, k0, c, slot, x, C);
    else
      slot = propagate_dynamic<Delayed, Lag>(L, k0, c, slot, x, scratch, C);
    if (!Lag && L.lag > 0.0) lag_outputs(L, C, c);
    int done = c;  // the steps before the first diverged one
    for (int j = 0; j < c; ++j)
      if (C.bad[j] != 0) {
        done = j;
        break;
      }
    if (L.ts) {
      for (int j = 0; j < std::min(c, done + 1); ++j) {
        const long kj = k0 + j;
        const Eigen::Map<const Eigen::VectorXd> Xj(C.X + static_cast<std::ptrdiff_t>(j) * C.np, N);
        if (kj % L.record_every == 0) record_sample(*L.ts, n, kj * h, r, C.y0[j], C.v[4 * j], C.w[4 * j], Xj);
        if (kj == steps - 1) L.X_last_start = Xj;
      }
      if (done < c) {  // impulses found after the diverged step are not part of the run
        auto& imp = L.ts->impulses;
        const double t_div = (k0 + done) * h;
        while (!imp.empty() && imp.back().t > t_div) imp.pop_back();
      }
    }
    if (done < c) {
      L.diverged = true;
      k = k0 + done;
      L.t_stop = std::min(L.T, k * h + h);
      break;
    }
    k = k0 + c;
    last_c = c;
    // The last step may end past T: it counts over the fraction of it before T.
    const double se_last = k == steps ? std::min(1.0, (L.T - (steps - 1) * h) / h) : 1.0;
    L.acc.add_steps(L.trace + 4 * k0, C.v, k0, c, h, se_last);
    if (k < steps && L.cutoff && L.acc.value(L.cutoff->index) > L.cutoff->bound) {
      L.cut_off = true;
      break;
    }
  }
  L.k = k;
  L.X = Eigen::Map<const Eigen::VectorXd>(x, N);
  if (last_c > 0) {  // the last step's control and input data (the final sample at T of a recorded run)
    const double* vl = C.v + 4 * (last_c - 1);
    const double* wl = C.w + 4 * (last_c - 1);
    L.v_s = vl[0];
    L.dv_s = vl[1];
    L.v_e = vl[2];
    L.dv_e = vl[3];
    L.w0 = wl[0];
    L.dw0 = wl[1];
    L.w1 = wl[2];
    L.dw1 = wl[3];
  }
}

// Delayed loops get the fixed state sizes (recorded or not: the same arithmetic); undelayed loops
// are rare and use the dynamic-size loop.
template <int NS>
void time_loop_of_size(LoopState& L) {
  if (L.lag_input)
    time_loop<NS, true, true>(L);
  else if (L.delayed)
    time_loop<NS, true>(L);
  else
    time_loop<Eigen::Dynamic, false>(L);
}

Eigen::MatrixXd checked_inverse(const Eigen::MatrixXd& M) {
  Eigen::FullPivLU<Eigen::MatrixXd> lu(M);
  if (!lu.isInvertible())
    throw Error("time-domain simulation needs an invertible mass matrix M (explicit first-order form)");
  const double rc = 1.0 / (M.cwiseAbs().rowwise().sum().maxCoeff() *
                           lu.inverse().cwiseAbs().rowwise().sum().maxCoeff());
  if (!(rc > 1e-13)) throw Error("time-domain simulation: the mass matrix M is numerically singular");
  return lu.inverse();
}

AugmentedLoop augment_with_inverse(const MatrixPlantData& d, const Eigen::MatrixXd& Minv,
                                   const ControllerStateSpace& law) {
  const int n = static_cast<int>(d.M.rows());
  const int nc = static_cast<int>(law.A.rows());
  AugmentedLoop a;
  a.n = n;
  a.nc = nc;
  const int N = 2 * n + nc;
  // z = [x; x'; x''] = Zp p + Zw w  (x'' = M^-1 (b w - C x' - K x)).
  Eigen::MatrixXd Zp = Eigen::MatrixXd::Zero(3 * n, 2 * n);
  Zp.topLeftCorner(2 * n, 2 * n).setIdentity();
  Zp.bottomLeftCorner(n, n) = -Minv * d.K;
  Zp.bottomRightCorner(n, n) = -Minv * d.C;
  Eigen::VectorXd Zw = Eigen::VectorXd::Zero(3 * n);
  Zw.tail(n) = Minv * d.b;
  a.F = Eigen::MatrixXd::Zero(N, N);
  a.F.block(0, n, n, n).setIdentity();
  a.F.block(n, 0, n, 2 * n) = Zp.bottomRows(n);
  a.G = Eigen::VectorXd::Zero(N);
  a.G.segment(n, n) = Zw.tail(n);
  a.E = Eigen::VectorXd::Zero(N);
  a.H = Eigen::RowVectorXd::Zero(N);
  a.H.head(2 * n) = law.Dz * Zp;
  if (nc > 0) {
    a.F.bottomLeftCorner(nc, 2 * n) = law.Bz * Zp;
    a.F.bottomRightCorner(nc, nc) = law.A;
    a.G.tail(nc) = law.Bz * Zw;
    a.E.tail(nc) = law.Br;
    a.H.tail(nc) = law.C;
  }
  a.J = law.Dz.dot(Zw);
  a.Dr = law.Dr;
  return a;
}

/// A lagged law (ControllerStateSpace::lag > 0) with its lag realised at the actuator, where it
/// commutes with the delay: X = [x; x'; xc; delta; p], N = 2n + nc + 2. The plant's input is
/// p + d with lag p' = -p + w_in, and w_in(t) = s(t - tau) is the step's cubic input (s = H X + Dr r,
/// the law's output before the lag): X' = F X + G w_in + E r + Gd d, G = e_p / lag. The control
/// v = s - delta at the controller's own time comes from delta' = s' - delta / lag (delta: what the
/// lag still owes), for the indices only. No entry of F is of size 1/lag except the two poles
/// -1/lag; J = 0 (a lagged law reads no x'').
AugmentedLoop augment_lagged(const MatrixPlantData& d, const Eigen::MatrixXd& Minv, const ControllerStateSpace& law,
                             Eigen::VectorXd& Gd) {
  const int n = static_cast<int>(d.M.rows()), nc = static_cast<int>(law.A.rows());
  const int N = 2 * n + nc + 2, id = 2 * n + nc, ip = id + 1;
  const double g = 1.0 / law.lag;
  Eigen::MatrixXd Zp = Eigen::MatrixXd::Zero(3 * n, 2 * n);
  Zp.topLeftCorner(2 * n, 2 * n).setIdentity();
  Zp.bottomLeftCorner(n, n) = -Minv * d.K;
  Zp.bottomRightCorner(n, n) = -Minv * d.C;
  const Eigen::VectorXd mb = Minv * d.b;
  AugmentedLoop a;
  a.n = n;
  a.nc = nc + 2;
  a.F = Eigen::MatrixXd::Zero(N, N);
  a.F.block(0, n, n, n).setIdentity();
  a.F.block(n, 0, n, 2 * n) = Zp.bottomRows(n);
  a.F.block(n, ip, n, 1) = mb;  // the plant's force b p
  Gd = Eigen::VectorXd::Zero(N);
  Gd.segment(n, n) = mb;
  a.H = Eigen::RowVectorXd::Zero(N);
  a.H.head(2 * n) = law.Dz * Zp;  // (no x'' term: Dz's acceleration block is zero)
  a.E = Eigen::VectorXd::Zero(N);
  if (nc > 0) {
    const Eigen::VectorXd bzw = law.Bz.rightCols(n) * mb;  // the law's states reading x''
    a.F.block(2 * n, 0, nc, 2 * n) = law.Bz * Zp;
    a.F.block(2 * n, 2 * n, nc, nc) = law.A;
    a.F.block(2 * n, ip, nc, 1) = bzw;
    Gd.segment(2 * n, nc) = bzw;
    a.E.segment(2 * n, nc) = law.Br;
    a.H.segment(2 * n, nc) = law.C;
  }
  a.F.row(id) = a.H * a.F;  // delta' = s' - delta / lag with s' = H (F X + E r + Gd d)
  a.F(id, id) = -g;
  a.E[id] = a.H.dot(a.E);
  Gd[id] = a.H.dot(Gd);
  a.F(ip, ip) = -g;
  a.G = Eigen::VectorXd::Zero(N);
  a.G[ip] = g;
  a.J = 0.0;
  a.Dr = law.Dr;
  return a;
}

}  // namespace

void check_time_law(const ControllerStateSpace& law, int n) {
  const Eigen::Index nc = law.A.rows();
  if (law.A.cols() != nc || law.Bz.rows() != nc || law.Bz.cols() != 3 * n || law.Br.size() != nc ||
      law.C.size() != nc || law.Dz.size() != 3 * n)
    throw Error("controller time law has inconsistent sizes for a " + std::to_string(n) + "-DOF plant");
  if (!law.A.allFinite() || !law.Bz.allFinite() || !law.Br.allFinite() || !law.C.allFinite() ||
      !law.Dz.allFinite() || !std::isfinite(law.Dr) || !std::isfinite(law.Dr1) || !std::isfinite(law.Dr2))
    throw Error("controller time law has non-finite entries");
  if (!(law.lag >= 0.0) || !std::isfinite(law.lag))
    throw Error("controller time law: the output lag must be a finite number >= 0");
  if (law.lag > 0.0 && (law.uses_acceleration() || law.Dr2 != 0.0))
    throw Error("controller time law: a law with an output lag may not feed back x'' or r''");
}

AugmentedLoop augment(const MatrixPlantData& plant, const ControllerStateSpace& law) {
  check_time_law(law, static_cast<int>(plant.M.rows()));
  return augment_with_inverse(plant, checked_inverse(plant.M), law.lag > 0.0 ? lag_as_state(law) : law);
}

std::string to_string(Scenario s) {
  switch (s) {
    case Scenario::Tracking: return "tracking";
    case Scenario::Regulation: return "regulation";
    case Scenario::Load: return "load";
  }
  return "?";
}

Scenario scenario_from_string(const std::string& text) {
  if (text == "tracking") return Scenario::Tracking;
  if (text == "regulation") return Scenario::Regulation;
  if (text == "load") return Scenario::Load;
  throw Error("scenario must be 'tracking', 'regulation' or 'load' (got '" + text + "')");
}

Scenario default_scenario(const Controller& controller) {
  return controller.feedback() == Feedback::Output ? Scenario::Tracking : Scenario::Regulation;
}

void check_scenario(const Controller& controller, Scenario scenario) {
  if (scenario == Scenario::Tracking && controller.feedback() == Feedback::State)
    throw Error("scenario 'tracking' needs a reference input, and " + controller.name() +
                " (state feedback) has none: use 'regulation' (from the problem's x0) or 'load'");
}

SimulationOptions simulation_options_for(const Problem& problem, Scenario scenario) {
  SimulationOptions o;
  o.scenario = scenario;
  o.horizon = scenario == Scenario::Regulation ? problem.regulation_horizon : problem.tracking_horizon;
  o.x0 = problem.x0;
  o.v0 = problem.v0;
  return o;
}

Simulator::Simulator(const Loop& loop, SimulationOptions options)
    : Simulator(
          [&]() -> const MatrixPlant& {
            auto* mp = dynamic_cast<const MatrixPlant*>(&loop.plant());
            if (!mp) throw Error("time-domain simulation needs a matrix plant (M, C, K), not measured data");
            return *mp;
          }(),
          loop.controller_ptr(), loop.delay(), std::move(options)) {}

Simulator::Simulator(const MatrixPlant& plant, std::shared_ptr<const Controller> controller, double delay,
                     SimulationOptions options)
    : d_(ModalSimulation::applies(plant, delay, options) ? MatrixPlantData{} : plant.data()),
      controller_(std::move(controller)), tau_(delay), opt_(std::move(options)) {
  plant_holder_ = std::make_shared<MatrixPlant>(plant);
  plant_ = plant_holder_.get();
  n_ = plant.dofs();
  const int n = n_;
  if (!std::isfinite(tau_) || tau_ < 0) throw Error("simulation: the delay must be a finite number >= 0");
  if (!std::isfinite(opt_.horizon) || opt_.horizon <= 0)
    throw Error("simulation: the horizon must be a finite number > 0 (got " + detail::short_number(opt_.horizon) + ")");
  if (opt_.x0.size() != 0 && opt_.x0.size() != n)
    throw Error("simulation: x0 has " + std::to_string(opt_.x0.size()) + " entries, expected " + std::to_string(n));
  if (opt_.v0.size() != 0 && opt_.v0.size() != n)
    throw Error("simulation: v0 has " + std::to_string(opt_.v0.size()) + " entries, expected " + std::to_string(n));
  if (opt_.output_row.size() != 0 && opt_.output_row.size() != n)
    throw Error("simulation: the output row has " + std::to_string(opt_.output_row.size()) + " entries, expected " +
                std::to_string(n));
  if ((opt_.x0.size() && !opt_.x0.allFinite()) || (opt_.v0.size() && !opt_.v0.allFinite()) ||
      (opt_.output_row.size() && !opt_.output_row.allFinite()))
    throw Error("simulation: initial state and output row must be finite");
  if (!std::isfinite(opt_.reference) || !std::isfinite(opt_.disturbance))
    throw Error("simulation: reference and disturbance must be finite");
  if (opt_.steps_per_delay < 0) throw Error("simulation: steps_per_delay must be >= 0 (0 = automatic)");
  if (!(opt_.max_step >= 0) || !std::isfinite(opt_.max_step)) throw Error("simulation: max_step must be >= 0");
  if (!(opt_.step_accuracy > 0) || !std::isfinite(opt_.step_accuracy))
    throw Error("simulation: step_accuracy must be > 0");
  if (!(opt_.retarded_step_accuracy >= 0) || !std::isfinite(opt_.retarded_step_accuracy))
    throw Error("simulation: retarded_step_accuracy must be >= 0 (0: step_accuracy)");
  if (!(opt_.divergence_factor > 1) || !std::isfinite(opt_.divergence_factor))
    throw Error("simulation: divergence_factor must be > 1");
  if (!(opt_.divergence_penalty > 0) || !std::isfinite(opt_.divergence_penalty))
    throw Error("simulation: divergence_penalty must be > 0");
  if (!(opt_.settling_band > 0 && opt_.settling_band < 1)) throw Error("simulation: settling_band must be in (0, 1)");
  if (opt_.record_every < 1) throw Error("simulation: record_every must be >= 1");
  if (!controller_) throw Error("simulation without a controller");
  // Regulation from rest at zero scores every candidate 0: a problem without x0/v0 has no
  // regulation scenario (docs/problem-format.md).
  const bool at_rest = (opt_.x0.size() == 0 || opt_.x0.isZero(0.0)) && (opt_.v0.size() == 0 || opt_.v0.isZero(0.0));
  if (opt_.scenario == Scenario::Regulation && at_rest)
    throw Error("regulation from x0 = v0 = 0 scores every design 0: set x0 (or v0) in the problem file, or use "
                "the load scenario");

  if (ModalSimulation::applies(plant, tau_, opt_)) {
    modal_ = ModalSimulation::make(plant, tau_, opt_);
    h_ = modal_->step();
    m_ = modal_->steps_per_delay();
    if (opt_.retarded_step_accuracy > opt_.step_accuracy) {
      SimulationOptions coarse = opt_;
      coarse.step_accuracy = opt_.retarded_step_accuracy;
      auto r = ModalSimulation::make(plant, tau_, coarse);
      if (r->steps_per_delay() < m_) modal_retarded_ = std::move(r);
    }
    return;
  }
  Minv_ = checked_inverse(d_.M);
  Ap_ = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  Ap_.topRightCorner(n, n).setIdentity();
  Ap_.bottomLeftCorner(n, n) = -Minv_ * d_.K;
  Ap_.bottomRightCorner(n, n) = -Minv_ * d_.C;
  Bp_ = Eigen::VectorXd::Zero(2 * n);
  Bp_.tail(n) = Minv_ * d_.b;
  out_ = (opt_.output_row.size() ? opt_.output_row : d_.l).transpose();

  // The plant's fastest mode sets the first step; a law with faster modes of its own refines it
  // (simulate(law), step_frequency).
  omega_plant_ = Ap_.eigenvalues().cwiseAbs().maxCoeff();
  choose_step(omega_plant_);

  // Static compliance ||K^-1 b||: the displacement scale of a unit force (divergence bound).
  Eigen::FullPivLU<Eigen::MatrixXd> klu(d_.K);
  compliance_ = klu.isInvertible() ? klu.solve(d_.b).cwiseAbs().maxCoeff() : 1.0;
  if (!std::isfinite(compliance_)) compliance_ = 1.0;
}

// The step: h omega <= step_accuracy, omega the fastest mode of F (the Hermite interpolation error
// of the delayed input scales with (omega h)^4), h <= max_step (default T/400), h = tau/m.
void Simulator::choose_step(double omega) {
  omega_step_ = omega;
  double hmax = opt_.max_step > 0 ? opt_.max_step : opt_.horizon / 400.0;
  if (omega > 0) hmax = std::min(hmax, opt_.step_accuracy / omega);
  // Every size below comes from user numbers (delay, horizon, step options): bounded in floating
  // point before any integer conversion or allocation (4 doubles per step of the delay history
  // and of the output trace).
  constexpr double kMaxSteps = 2e7;  // 640 MB of trace; as many for the delay history
  if (tau_ > 0) {
    const double m = opt_.steps_per_delay > 0 ? opt_.steps_per_delay : std::ceil(tau_ / hmax - 1e-9);
    if (!(m <= kMaxSteps))
      throw Error("simulation: the delay tau = " + detail::short_number(tau_) + " s needs " + detail::short_number(m) +
                  " steps of input history (step " + detail::short_number(hmax) + " s), more than the limit of " +
                  detail::short_number(kMaxSteps) + "; shorten the delay or the horizon, or set max_step");
    m_ = std::max(static_cast<int>(m), 1);
    h_ = tau_ / m_;
  } else {
    m_ = 0;
    h_ = hmax;
  }
  const double nsteps = std::ceil(opt_.horizon / h_ - 1e-9);
  if (!(nsteps <= kMaxSteps))
    throw Error("simulation: the horizon " + detail::short_number(opt_.horizon) + " s needs " +
                detail::short_number(nsteps) + " steps of " + detail::short_number(h_) + " s, more than the limit of " +
                detail::short_number(kMaxSteps) + "; shorten the horizon or increase the step (steps_per_delay/max_step)");
  steps_ = std::max(1L, static_cast<long>(nsteps));

  ring_.assign(static_cast<size_t>(4 * std::max(m_, 1)), 0.0);
  ytrace_.assign(static_cast<size_t>(4 * steps_), 0.0);
}

// F is block triangular (the law reads the plant; the plant reads only the delayed w), so its
// eigenvalues are the plant's and those of the law's A. A controller mode faster than the plant's
// refines the step up to kMaxStepRefinement times the plant's step (docs/method.md section 6: a
// PIDF filter with Tf below that is a boundary layer the step does not resolve).
double Simulator::step_frequency(const ControllerStateSpace& law) const {
  if (opt_.steps_per_delay > 0 || (law.A.rows() == 0 && !(law.lag > 0.0))) return omega_plant_;
  // The plant's step as a frequency: h = step_accuracy / base.
  const double h_default = opt_.max_step > 0 ? opt_.max_step : opt_.horizon / 400.0;
  const double base = std::max(omega_plant_, opt_.step_accuracy / h_default);
  // (an output lag is a mode 1/lag of the law, as the filter state of its plain form)
  const double omega_law = std::max(law.A.rows() > 0 ? law.A.eigenvalues().cwiseAbs().maxCoeff() : 0.0,
                                    law.lag > 0.0 ? 1.0 / law.lag : 0.0);
  if (!(omega_law > base)) return omega_plant_;  // the plant's step resolves the law too
  return std::min(omega_law, kMaxStepRefinement * base);
}

void Simulator::build_discretisation(const ControllerStateSpace& law, double key_lag) {
  const LagForm form = lag_form(law.lag, tau_, h_);
  const bool lag_input = form == LagForm::Input;  // (LoopState::lag_input)
  const bool state_lag = form == LagForm::State;  // (augment_lagged)
  const AugmentedLoop al = state_lag ? augment_lagged(d_, Minv_, law, Gd_) : augment_with_inverse(d_, Minv_, law);
  const int N = 2 * n_ + al.nc;
  N_ = N;
  F_ = al.F;
  G_ = al.G;
  E_ = al.E;
  if (tau_ > 0) {
    // Van Loan: one exponential gives e^{Fh}, the responses R_j to w = s^j (j = 0..3, s = (t - t_k)/h)
    // and to a constant r (a lagged law: and to a constant load d, which bypasses the lag).
    const int inputs = state_lag ? 6 : 5;
    Eigen::MatrixXd big = Eigen::MatrixXd::Zero(N + inputs, N + inputs);
    big.topLeftCorner(N, N) = F_ * h_;
    big.block(0, N, N, 1) = G_ * h_;
    big(N, N + 1) = 1.0;
    big(N + 1, N + 2) = 1.0;
    big(N + 2, N + 3) = 1.0;
    big.block(0, N + 4, N, 1) = E_ * h_;
    if (state_lag) big.block(0, N + 5, N, 1) = Gd_ * h_;
    Eigen::MatrixXd ex = detail::balanced_exp(big, N);
    Phi_ = ex.topLeftCorner(N, N);
    Eigen::VectorXd R0 = ex.block(0, N, N, 1), R1 = ex.block(0, N + 1, N, 1), R2 = 2.0 * ex.block(0, N + 2, N, 1),
                    R3 = 6.0 * ex.block(0, N + 3, N, 1);
    Gam_.resize(N, inputs);
    Gam_.col(0) = R0 - 3.0 * R2 + 2.0 * R3;  // h00 = 1 - 3s^2 + 2s^3   (w0)
    Gam_.col(1) = R1 - 2.0 * R2 + R3;        // h10 = s - 2s^2 + s^3    (h w0')
    Gam_.col(2) = 3.0 * R2 - 2.0 * R3;       // h01 = 3s^2 - 2s^3       (w1)
    Gam_.col(3) = R3 - R2;                   // h11 = s^3 - s^2         (h w1')
    Gam_.col(4) = ex.block(0, N + 4, N, 1);  // constant r
    if (state_lag) Gam_.col(5) = ex.block(0, N + 5, N, 1);  // constant d
    if (lag_input) {
      // The response at the step's end to the plant input e^{-sigma/lag} (LagInput's decaying part):
      //     int_0^h e^{F (h - sigma)} G e^{-sigma/lag} dsigma = lag (I + lag F)^-1 (e^{Fh} - e^{-h/lag} I) G,
      // well conditioned for lag < h (|lag F| < h |F|, the step's accuracy bound).
      const double lag = law.lag;
      const Eigen::PartialPivLU<Eigen::MatrixXd> IlF(Eigen::MatrixXd::Identity(N, N) + lag * F_);
      J1_ = lag * IlF.solve(G_);
      J2_ = IlF.solve(J1_);
    }
  }
  cache_A_ = law.A;
  cache_Bz_ = law.Bz;
  cache_Br_ = law.Br;
  cache_lag_ = key_lag;
  cache_C_ = law.C;  // (a lagged law's delta row reads its output row: the gains)
  cache_Dz_ = law.Dz;
  have_disc_ = true;
}

SimulationResult Simulator::simulate(const Eigen::VectorXd& theta) {
  return simulate(controller_->time_law(*plant_, theta, opt_.setpoint));
}

SimulationResult Simulator::simulate(const Eigen::VectorXd& theta, const IndexCutoff& cutoff) {
  if (!(cutoff.bound >= 0.0)) throw Error("simulation: the cut-off bound must be a number >= 0");
  return simulate(controller_->time_law(*plant_, theta, opt_.setpoint), &cutoff);
}

SimulationResult Simulator::simulate(const Eigen::VectorXd& theta, const SimulationFigures& request) {
  return simulate(controller_->time_law(*plant_, theta, opt_.setpoint), nullptr, request);
}

SimulationFigures SimulationFigures::only(IndexCutoff::Index index, bool control_peak) {
  SimulationFigures q;
  q.figures = detail::figure_of(index) | (control_peak ? ControlPeak : 0u);
  return q;
}

SimulationResult Simulator::simulate(const ControllerStateSpace& law, const IndexCutoff* cutoff,
                                     const SimulationFigures& request) {
  check_time_law(law, n_);
  // (the saturated path computes every figure: a request is what a run must produce at least)
  // The dense and saturated paths record x, x' as they go (n <= 40 or a nonlinear loop: cheap); the
  // modal path forms them only with record_states.
  auto without_states = [&](SimulationResult res) {
    if (res.series && !opt_.record_states) res.series->x.clear(), res.series->xdot.clear();
    return res;
  };
  if (opt_.saturation.active()) return without_states(simulate_saturated(d_, law, tau_, opt_, out_));  // nonlinear path
  // A cut-off tests its index: the run accumulates it.
  const unsigned figures = request.figures | (cutoff ? detail::figure_of(cutoff->index) : 0u);
  if (modal_) return run_modal(law, cutoff, figures);

  // A lagged law (docs/method.md section 6), at the step its mode 1/lag refines: below the step its
  // lag is the actuator's input recursion (LoopState::lag_input), from the step on its states in X
  // (augment_lagged); without a delay, the closed loop's exponential. A lag whose reference pulse
  // Dr1 / lag or pole 1/lag a double cannot hold (below 2^-1022 s) is the lag-free law: the limit, with the
  // lag's part of Dr1 (below every normal double) dropped. Without a delay a lag below 2^-53 of the
  // step is the limit too (its effect is lag/h of the input's), and one between 2^-53 and 2^-20 of
  // the step is refused: the exponential of so stiff a loop loses lag/h of its accuracy. The limit
  // runs at the lag's step; the cache is keyed on the law's own lag (a lag-free law with the same
  // A, Bz, Br has the plant's step).
  ControllerStateSpace limit;
  const ControllerStateSpace* use = &law;
  if (law.lag > 0.0) {
    if (const double w = step_frequency(law); w != omega_step_) {
      choose_step(w);
      have_disc_ = false;
    }
    if (!lag_representable(law) || (tau_ == 0.0 && law.lag < h_ * 0x1p-53)) {
      limit = lag_free_limit(law);
      use = &limit;
    } else if (tau_ == 0.0 && law.lag < h_ * 0x1p-20) {
      throw Error("simulation without a delay: the law's output lag (a PIDF filter Tf) of " +
                  detail::short_number(law.lag) + " s is below 2^-20 of the step " + detail::short_number(h_) +
                  " s, where the undelayed loop's exponential loses accuracy (docs/method.md section 6)");
    }
  }
  // (every change of the step, choose_step, is followed by have_disc_ = false or a new discretisation)
  const bool state_lag = lag_form(use->lag, tau_, h_) == LagForm::State;  // (its delta row reads C, Dz)
  const bool lag_same = cache_lag_ == law.lag && (!state_lag || (cache_C_ == use->C && cache_Dz_ == use->Dz));
  const bool same = have_disc_ && cache_A_.rows() == use->A.rows() && cache_A_ == use->A && cache_Bz_ == use->Bz &&
                    cache_Br_ == use->Br && lag_same;
  if (!same) {
    if (!(law.lag > 0.0))  // (a lagged law's step, the limit's too, is chosen above)
      if (const double w = step_frequency(law); w != omega_step_) choose_step(w);
    build_discretisation(*use, law.lag);
  }
  return without_states(run(*use, cutoff, figures));
}

SimulationResult Simulator::run_modal(const ControllerStateSpace& law, const IndexCutoff* cutoff, unsigned figures) {
  // A retarded law (SimulationOptions::retarded_step_accuracy) at the coarser step: no
  // acceleration feedback, and the law's own modes within the bound (|A|_inf >= |eigenvalues|; an
  // output lag is the mode 1/lag).
  const bool retarded = modal_retarded_ && law.Dz.tail(n_).isZero(0.0) &&
                        (law.A.rows() == 0 || law.A.cwiseAbs().rowwise().sum().maxCoeff() * modal_retarded_->step() <=
                                                  opt_.retarded_step_accuracy) &&
                        (law.lag == 0.0 || modal_retarded_->step() <= opt_.retarded_step_accuracy * law.lag);
  ModalSimulation& path = retarded ? *modal_retarded_ : *modal_;
  if (!(law.lag > 0.0)) return path.run(law, cutoff, figures);
  // A lag below 8 steps: solved over each step in closed form (ModalLag, output_lag.hpp; its terms
  // are at most (lag/h)^3 of the cubic's); from 8 steps on the plant's step resolves it: its plain
  // form. A lag a double cannot hold (as the dense path): the lag-free law.
  if (!lag_representable(law)) return path.run(lag_free_limit(law), cutoff, figures);
  if (lag_form(law.lag, tau_, path.step()) == LagForm::State) return path.run(lag_as_state(law), cutoff, figures);
  return path.run(law, cutoff, figures);
}

SimulationResult Simulator::run(const ControllerStateSpace& law, const IndexCutoff* cutoff, unsigned figures) {
  const int n = n_, N = N_;
  const double h = h_, T = opt_.horizon;
  const bool tracking = opt_.scenario == Scenario::Tracking;
  const double r = tracking ? opt_.reference : 0.0;
  const double dist = opt_.scenario == Scenario::Load ? opt_.disturbance : 0.0;

  // Gain-dependent output maps (v = H X + J w + Dr r; a lagged law: s = H X + Dr r, augment_lagged).
  const LagForm form = lag_form(law.lag, tau_, h);
  const bool lagged = form != LagForm::None;
  const bool lag_input = form == LagForm::Input;  // a lag below the step: LoopState::lag_input
  const bool state_lag = form == LagForm::State;  // else the lag's states in X: augment_lagged
  Eigen::VectorXd Gd;
  const AugmentedLoop al = state_lag ? augment_lagged(d_, Minv_, law, Gd) : augment_with_inverse(d_, Minv_, law);
  const Eigen::RowVectorXd& H = al.H;
  const double J = al.J;
  const double Dr = law.Dr;
  const double imp1 = tracking ? law.Dr1 * r : 0.0, imp2 = tracking ? law.Dr2 * r : 0.0;

  SimulationResult res;
  res.step = h;
  res.steps_per_delay = m_;
  TimeIndices& ix = res.indices;
  ix.impulsive_control = !lagged && (imp1 != 0.0 || imp2 != 0.0);  // (a lag turns them into pulses)
  TimeSeries* ts = nullptr;
  if (opt_.record) {
    res.series.emplace();
    ts = &*res.series;
  }

  // Everything the time loop reads and writes, the run's state included (one copy: L.X).
  LoopState L;
  Eigen::VectorXd& X = L.X;
  X.setZero(N);
  if (opt_.scenario == Scenario::Regulation) {
    if (opt_.x0.size()) X.head(n) = opt_.x0;
    if (opt_.v0.size()) X.segment(n, n) = opt_.v0;
  }
  // A lagged law starts in equilibrium with the initial state (v(0-) = s(0-) = H X(0): no kick
  // from x0, as the lag-free law), and a reference step sends its term Dr1 r' through the lag:
  // v(0+) = s(0-) + Dr1 r / lag and delta(0+) = s(0+) - v(0+) = (Dr - Dr1 / lag) r.
  double v_start = 0.0;
  if (lagged) {
    const double pulse = tracking ? detail::lag_pulse(law.Dr1, law.lag, r) : 0.0;
    v_start = H.dot(X) + pulse;
    if (state_lag) X[N - 2] = tracking ? Dr * r - pulse : 0.0;
  }
  const double x0max = X.head(2 * n).size() ? X.head(2 * n).cwiseAbs().maxCoeff() : 0.0;
  const double scale = std::max(1.0, x0max) * std::max(1.0, compliance_) *
                       std::max({1.0, std::abs(r), std::abs(dist)});
  const double bound = opt_.divergence_factor * scale;
  const double y_target = tracking ? r : 0.0;
  const Eigen::VectorXd FG = F_ * G_;

  auto fail = [&](double t_stop) {
    detail::mark_diverged(ix, opt_.divergence_penalty, T, t_stop);
    return res;
  };

  // Rows evaluated on the state after each step: H X, (H F) X, y, y'.
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(4, N);
  R.row(2).head(n) = out_;
  R.row(3).segment(n, n) = out_;
  Eigen::MatrixXd Phi_cl, Gam_cl;  // tau = 0: the closed loop's own (gain-dependent) propagator
  const Eigen::MatrixXd& Phi = tau_ > 0 ? Phi_ : Phi_cl;
  const Eigen::MatrixXd& Gam = tau_ > 0 ? Gam_ : Gam_cl;
  if (tau_ > 0) {
    R.row(0) = H;
    R.row(1) = H * F_;
  } else {
    if (std::abs(1.0 - J) < 1e-12)
      return fail(0.0);  // improper closed loop (1 - J = 0): no solution; documented penalty
    const double g = 1.0 / (1.0 - J);
    const Eigen::MatrixXd Fcl = F_ + g * G_ * H;
    // (a lagged law: the load bypasses the lag, and the plant's input p + d is a state)
    const Eigen::VectorXd Ccl = state_lag ? Eigen::VectorXd(Dr * r * G_ + r * E_ + dist * Gd)
                                       : Eigen::VectorXd(g * (Dr * r + dist) * G_ + r * E_);  // constant input
    Eigen::MatrixXd big = Eigen::MatrixXd::Zero(N + 1, N + 1);
    big.topLeftCorner(N, N) = Fcl * h;
    big.topRightCorner(N, 1) = Ccl * h;
    const Eigen::MatrixXd ex = detail::balanced_exp(big, N);
    Phi_cl = ex.topLeftCorner(N, N);
    Gam_cl = Eigen::MatrixXd::Zero(N, 5);
    Gam_cl.col(0) = ex.topRightCorner(N, 1);
    R.row(0) = g * H;
    R.row(1) = g * (H * Fcl);
    L.cv0 = state_lag ? Dr * r : g * (Dr * r + dist) - dist;  // v = R0 X + cv0, v' = R1 X + cdv0 (lagged: s)
    L.cdv0 = g * H.dot(Ccl);
  }

  std::fill(ring_.begin(), ring_.end(), 0.0);  // zero control history: v(t) = 0 for t < 0
  // Impulses at t = 0 (reference through Dr1, Dr2).
  if (lagged) {
    // The actuator's lag state p takes v(0+) when the first control arrives: at t = tau, as the jump
    // G c1 of an impulse c1 = lag v(0+) of its input (which has no echo: J = 0, H G = 0); at once
    // without a delay.
    // (A lag below the step: the lag's own recursion starts at v(0+), LoopState::u.)
    if (lag_input) L.lg.u = v_start;
    else if (tau_ > 0) L.vimp1 = law.lag * v_start;
    else X[N - 1] = v_start;
  } else if (tau_ > 0) {
    L.vimp1 = imp1;
    L.vimp2 = imp2;
  } else if (imp1 != 0.0 || imp2 != 0.0) {
    // No delay: w = v + d carries the impulse itself: b = Dr2 r / (1 - J), a = (H G b + Dr1 r) / (1 - J).
    const double g = 1.0 / (1.0 - J);
    const double b2 = g * imp2, a1 = g * (H.dot(G_) * b2 + imp1);
    X += G_ * a1 + FG * b2;
    L.vimp1 = a1;
    L.vimp2 = b2;
  }
  if (ts && !lagged && (L.vimp1 != 0.0 || L.vimp2 != 0.0)) ts->impulses.push_back({0.0, L.vimp1, L.vimp2});

  L.steps = steps_;
  L.m = m_;
  L.n = n;
  L.delayed = tau_ > 0;
  L.h = h;
  L.T = T;
  L.J = J;
  L.Dr = Dr;
  L.r = r;
  L.dist = state_lag ? 0.0 : dist;  // (the shift of the cubic input: a lagged law's load bypasses the lag)
  L.HG = H.dot(G_);
  L.HE = H.dot(E_);
  L.vc0 = Dr * r;
  L.vc1 = state_lag ? L.HE * r + H.dot(Gd) * dist : L.HE * r;
  Eigen::VectorXd PJ1, PJ2;  // (a lag below the step: LoopState::PJ1, PJ2)
  if (lag_input) {
    L.lag_input = true;
    L.lg.step = detail::LagStep(law.lag, h);
    beta_.assign(static_cast<std::size_t>(std::max(m_, 1)), 0.0);  // (zero history: nothing decays)
    kappa_.assign(beta_.size(), 0.0);
    L.beta = beta_.data();
    L.kappa = kappa_.data();
    L.lg.HJ1 = H.dot(J1_);
    L.lg.HJ2 = H.dot(J2_);
    detail::set_layer_trace(L.lg, out_.dot(J1_.head(n)), out_.dot(J2_.head(n)), h);
    L.J1 = J1_.data();
    L.J2 = J2_.data();
    PJ1 = Phi_ * J1_;
    PJ2 = Phi_ * J2_;
    L.PJ1 = PJ1.data();
    L.PJ2 = PJ2.data();
    const Eigen::Vector4d r1 = R * J1_, r2 = R * J2_;  // (R: the rows [H; H F; y; y'])
    for (int i = 0; i < 4; ++i) L.RJ1[i] = r1[i], L.RJ2[i] = r2[i];
  }
  if (state_lag) {
    L.lag = law.lag;
    L.load = dist;
    L.i_delta = N - 2;
    L.i_lag = N - 1;
  }
  L.bound = bound;
  L.velocity_bound = bound * std::max(1.0, omega_plant_);
  L.N = N;
  // The discretisation as plain arrays (LoopState): the constant input's response, the v and y rows.
  const Eigen::VectorXd g0 = tau_ > 0 ? (state_lag ? Eigen::VectorXd(Gam.col(4) * r + Gam.col(5) * dist)
                                                 : Eigen::VectorXd(Gam.col(4) * r))
                                      : Eigen::VectorXd(Gam.col(0));
  const Eigen::Matrix<double, 2, Eigen::Dynamic, Eigen::RowMajor> Rv = R.topRows(2);
  L.Phi = Phi.data();
  L.Gam = Gam.data();
  L.g0 = g0.data();
  L.Rv = Rv.data();
  L.out = out_.data();
  L.G = G_.data();
  L.FG = FG.data();
  L.ring = ring_.data();
  L.trace = ytrace_.data();
  L.ts = ts;
  L.record_every = opt_.record_every;
  // A cut-off is only a proof when every value the run could still report exceeds the bound:
  // the index itself (non-decreasing) and the divergence penalty (>= divergence_penalty).
  L.cutoff = cutoff && cutoff->bound < opt_.divergence_penalty ? cutoff : nullptr;
  const Eigen::Vector4d q = R * X;
  for (int i = 0; i < 4; ++i) L.q[i] = q[i];
  L.t_stop = T;
  L.acc.figures = Accumulator::needs(figures, tracking);
  const double e_first = r - q[2];
  switch (N) {
    case 2: time_loop_of_size<2>(L); break;
    case 3: time_loop_of_size<3>(L); break;
    case 4: time_loop_of_size<4>(L); break;
    case 5: time_loop_of_size<5>(L); break;
    case 6: time_loop_of_size<6>(L); break;
    case 7: time_loop_of_size<7>(L); break;
    case 8: time_loop_of_size<8>(L); break;
    default: time_loop_of_size<Eigen::Dynamic>(L); break;
  }
  const Accumulator& acc = L.acc;
  const double* trace = ytrace_.data();
  res.steps = L.diverged ? L.k + 1 : L.cut_off ? L.k : steps_;
  if (L.diverged) return fail(L.t_stop);
  if (L.cut_off) {
    // Worse than the bound: the integrals so far (lower bounds of the run's), nothing else.
    res.cut_off = true;
    detail::set_integrals(ix, acc, figures);
    ix.stop_time = L.k * h;
    return res;
  }

  // Final values at T (the last step may end past T).
  const long last = steps_ - 1;
  const double tl = last * h;
  const double se_last = std::min(1.0, (T - tl) / h);
  detail::set_run_indices(ix, acc, trace, last, h, se_last, e_first, r, y_target, T, opt_.settling_band, tracking,
                          figures);
  if (ts) {
    const double* trl = trace + 4 * last;
    const double eT = hermite(trl[0], trl[1], trl[2], trl[3], h)(se_last);
    // Last sample exactly at T: cubic Hermite interpolation over the last step (x with x', x' with
    // x'' = M^-1 (b w - C x' - K x)), consistent with the scheme.
    const double se = se_last;
    const bool w_data = tau_ > 0 || state_lag;  // (C.w holds the plant's input)
    const double wT = w_data ? hermite(L.w0, L.dw0, L.w1, L.dw1, h)(se) : hermite(L.v_s, L.dv_s, L.v_e, L.dv_e, h)(se) + dist;
    const double w_end = w_data ? L.w1 : L.v_e + dist;
    auto acc_of = [&](const Eigen::VectorXd& XX, double w) -> Eigen::VectorXd {
      return Ap_.bottomRows(n) * XX.head(2 * n) + Bp_.tail(n) * w;
    };
    const Eigen::VectorXd a0 = acc_of(L.X_last_start, L.w0), a1 = acc_of(X, w_end);
    Eigen::VectorXd xT(n), vT(n);
    for (int i = 0; i < n; ++i) {
      xT[i] = hermite(L.X_last_start[i], L.X_last_start[n + i], X[i], X[n + i], h)(se);
      vT[i] = hermite(L.X_last_start[n + i], a0[i], X[n + i], a1[i], h)(se);
    }
    if (ts->t.empty() || ts->t.back() < T) {
      ts->t.push_back(T);
      ts->r.push_back(r);
      ts->y.push_back(r - eT);
      ts->e.push_back(eT);
      ts->u.push_back(hermite(L.v_s, L.dv_s, L.v_e, L.dv_e, h)(se));
      ts->w.push_back(wT);
      ts->x.push_back(xT);
      ts->xdot.push_back(vT);
    }
  }
  return res;
}

}  // namespace receptune
