// The modal path of the exact delayed simulation (modal_simulation.hpp; the scheme is
// simulation.cpp's, see there). In modal coordinates x = Phi q the plant state is n independent
// pairs (q_k, q_k'), q_k'' + d_k q_k' + w_k^2 q_k = beta_k w, and the controller sees
//     z = [x; x'; x''] = [Phi q; Phi q'; Phi (beta w - D q' - W^2 q)],
// so   xc' = A xc + Uq q + Uv q' + gc w + Br r,   v = Cc xc + hu q + hv q' + J w + Dr r
// with Uq = Pz_x - Pz_a W^2, Uv = Pz_v - Pz_a D, gc = Pz_a beta (Pz = Bz blkdiag(Phi)) and hu, hv
// the same for Dz. e^{Fh} of this block-triangular F is e^{A_k h} on each mode, e^{A h} on the
// controller, and the controller's response to each mode's state, all from one (2 + nc + 4)-square
// Van Loan exponential per mode (the 4: the input monomials 1, s, s^2, s^3 over the step) plus one
// (nc + 5)-square for the controller's own inputs.
//
// A step of all modes is one pass over them in groups of four (modal_step: 30 vector operations
// per group with a PID's one controller state, the state update fused with every sum the step
// needs; the state is kept shifted by its response to the step's end input, so the update reads two
// inputs, not four: see Coefficient). The divergence test costs a few scalar operations per step
// (an energy-norm recursion, Discretisation::energy_bound), the modal sums only when that bound
// comes near the limit. The indices, the control peak and the settling time come from the dense
// path's kernel (index_kernel.hpp), chunk by chunk, so both paths integrate the same cubics the
// same way.
#include "balance.hpp"
#include "modal_simulation.hpp"

#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>

#include <receptune/error.hpp>

#include "index_kernel.hpp"
#include "modal_form.hpp"
#include "output_lag.hpp"
#include "number_text.hpp"
#include "vector4.hpp"

namespace receptune {

struct ModalSimulation::Discretisation {
  Eigen::MatrixXd A, Bz;  // the key: the law's (A, Bz, Br)
  Eigen::VectorXd Br;
  Eigen::VectorXd e00, e01, e10, e11;  // e^{A_k h}
  Eigen::MatrixXd gq, gv;              // n x 4: q, q' responses to (w0, h w0', w1, h w1')
  Eigen::MatrixXd psi_q, psi_v;        // nc x n: xc(h) gets psi_q q + psi_v q'
  Eigen::MatrixXd eA;                  // e^{A h}
  Eigen::MatrixXd gam_c;               // nc x 5: xc responses to (w0, h w0', w1, h w1', r)
  Eigen::MatrixXd Uq, Uv;              // nc x n
  Eigen::VectorXd gc;                  // nc
  // The divergence pre-test (ModalSimulation::run): in the energy norm e_k = |(w_k q_k, q_k')| of
  // each mode, a step gives e <- rho_k e + sum_c g_kc |u_c| (rho_k, g_kc: the norms of its e^{A_k h}
  // and input columns in that norm), so sum amp_k e_k / w_k and sum amp_k e_k, upper bounds of
  // sum amp |q| and sum amp |q'|, follow one scalar recursion each: U <- rho U + sum_c a_c |u_c|.
  bool energy_bound = false;  // every mode has w_k > 0 (a rigid-body mode has no such norm)
  double rho = 1.0;           // max_k rho_k
  double ax[4] = {}, av[4] = {};  // sum_k amp_k g_kc / w_k and sum_k amp_k g_kc
};

namespace {

// The Hermite basis (w0, h w0', w1, h w1') from the responses R_j to the monomials s^j.
void hermite_basis(const Eigen::Ref<const Eigen::MatrixXd>& R, Eigen::Ref<Eigen::MatrixXd> out) {
  out.col(0) = R.col(0) - 3.0 * R.col(2) + 2.0 * R.col(3);
  out.col(1) = R.col(1) - 2.0 * R.col(2) + R.col(3);
  out.col(2) = 3.0 * R.col(2) - 2.0 * R.col(3);
  out.col(3) = R.col(3) - R.col(2);
}

}  // namespace

bool ModalSimulation::applies(const MatrixPlant& plant, double tau, const SimulationOptions& o) {
  // Up to kDenseSimulationDofs the dense simulator is kept: its step also follows the control
  // law's own modes (a fast PIDF filter), which this path's plant-only step does not.
  return plant.dofs() > kDenseSimulationDofs && plant.modes() && tau > 0 && std::isfinite(tau) &&
         !o.saturation.active();
}

std::shared_ptr<ModalSimulation> ModalSimulation::make(const MatrixPlant& plant, double tau, const SimulationOptions& o) {
  if (!applies(plant, tau, o)) return nullptr;
  auto s = std::shared_ptr<ModalSimulation>(new ModalSimulation());
  s->modes_ = plant.modes();
  const ModalForm& f = *s->modes_;
  const MatrixPlantData& d = plant.data();
  s->mass_ = d.M.diagonal();
  s->tau_ = tau;
  s->opt_ = o;
  // The step rule and limits of simulation.cpp (h |lambda_max| <= step_accuracy, at most 2e7 steps).
  double omega = 0.0;
  for (const cplx& p : plant.poles().all) omega = std::max(omega, std::abs(p));
  double hmax = o.max_step > 0 ? o.max_step : o.horizon / 400.0;
  if (omega > 0) hmax = std::min(hmax, o.step_accuracy / omega);
  s->velocity_scale_ = std::max(1.0, omega);
  constexpr double kMaxSteps = 2e7;
  const double m = o.steps_per_delay > 0 ? o.steps_per_delay : std::ceil(tau / hmax - 1e-9);
  if (!(m <= kMaxSteps))
    throw Error("simulation: the delay tau = " + detail::short_number(tau) + " s needs " + detail::short_number(m) +
                " steps of input history (step " + detail::short_number(hmax) + " s), more than the limit of " +
                detail::short_number(kMaxSteps) + "; shorten the delay or the horizon, or set max_step");
  s->m_ = std::max(static_cast<int>(m), 1);
  s->h_ = tau / s->m_;
  const double nsteps = std::ceil(o.horizon / s->h_ - 1e-9);
  if (!(nsteps <= kMaxSteps))
    throw Error("simulation: the horizon " + detail::short_number(o.horizon) + " s needs " +
                detail::short_number(nsteps) + " steps of " + detail::short_number(s->h_) +
                " s, more than the limit of " + detail::short_number(kMaxSteps) +
                "; shorten the horizon or increase the step (steps_per_delay/max_step)");
  s->steps_ = std::max(1L, static_cast<long>(nsteps));
  // Static compliance ||K^-1 b|| = ||Phi W^-2 beta|| (no rigid-body mode), the divergence scale.
  if ((f.omega2.array() > 0).all()) {
    const double c = (f.phi * f.input.cwiseQuotient(f.omega2)).cwiseAbs().maxCoeff();
    if (std::isfinite(c)) s->compliance_ = c;
  }
  s->row_ = o.output_row.size() ? o.output_row : d.l;
  s->out_ = f.phi.transpose() * s->row_;
  s->amp_ = f.phi.cwiseAbs().colwise().maxCoeff().transpose();
  return s;
}

std::shared_ptr<const ModalSimulation::Discretisation> ModalSimulation::discretisation(const ControllerStateSpace& law) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (cache_ && cache_->A.rows() == law.A.rows() && cache_->A == law.A && cache_->Bz == law.Bz && cache_->Br == law.Br)
    return cache_;
  const ModalForm& f = *modes_;
  const int n = f.size(), nc = static_cast<int>(law.A.rows());
  const double h = h_;
  auto D = std::make_shared<Discretisation>();
  D->A = law.A;
  D->Bz = law.Bz;
  D->Br = law.Br;
  const Eigen::MatrixXd Px = law.Bz.leftCols(n) * f.phi, Pv = law.Bz.middleCols(n, n) * f.phi,
                        Pa = law.Bz.rightCols(n) * f.phi;
  D->Uq = Px - Pa * f.omega2.asDiagonal();
  D->Uv = Pv - Pa * f.damping.asDiagonal();
  D->gc = Pa * f.input;
  D->e00.resize(n), D->e01.resize(n), D->e10.resize(n), D->e11.resize(n);
  D->gq.resize(n, 4), D->gv.resize(n, 4);
  D->psi_q.resize(nc, n), D->psi_v.resize(nc, n);
  Eigen::MatrixXd xi_mono = Eigen::MatrixXd::Zero(nc, 4);  // controller responses to the monomials through the modes
  const int sz = 2 + nc + 4, w0 = 2 + nc;
  Eigen::MatrixXd big(sz, sz), R(2, 4), B(2, 4);
  const double fact[4] = {1.0, 1.0, 2.0, 6.0};
  for (int k = 0; k < n; ++k) {
    big.setZero();
    big(0, 1) = h;
    big(1, 0) = -f.omega2[k] * h;
    big(1, 1) = -f.damping[k] * h;
    big(1, w0) = f.input[k] * h;
    if (nc > 0) {
      big.block(2, 0, nc, 1) = D->Uq.col(k) * h;
      big.block(2, 1, nc, 1) = D->Uv.col(k) * h;
      big.block(2, 2, nc, nc) = law.A * h;
    }
    for (int j = 0; j < 3; ++j) big(w0 + j, w0 + j + 1) = 1.0;
    const Eigen::MatrixXd ex = detail::balanced_exp(big, w0);
    D->e00[k] = ex(0, 0), D->e01[k] = ex(0, 1), D->e10[k] = ex(1, 0), D->e11[k] = ex(1, 1);
    for (int j = 0; j < 4; ++j) R.col(j) = ex.block(0, w0 + j, 2, 1) * fact[j];
    hermite_basis(R, B);
    D->gq.row(k) = B.row(0);
    D->gv.row(k) = B.row(1);
    if (nc > 0) {
      D->psi_q.col(k) = ex.block(2, 0, nc, 1);
      D->psi_v.col(k) = ex.block(2, 1, nc, 1);
      for (int j = 0; j < 4; ++j) xi_mono.col(j) += ex.block(2, w0 + j, nc, 1) * fact[j];
    }
  }
  D->gam_c = Eigen::MatrixXd::Zero(nc, 5);
  D->eA = Eigen::MatrixXd::Identity(nc, nc);
  if (nc > 0) {
    Eigen::MatrixXd bc = Eigen::MatrixXd::Zero(nc + 5, nc + 5);
    bc.topLeftCorner(nc, nc) = law.A * h;
    bc.block(0, nc, nc, 1) = D->gc * h;
    bc.block(0, nc + 4, nc, 1) = law.Br * h;
    for (int j = 0; j < 3; ++j) bc(nc + j, nc + j + 1) = 1.0;
    const Eigen::MatrixXd ex = detail::balanced_exp(bc, nc);
    D->eA = ex.topLeftCorner(nc, nc);
    Eigen::MatrixXd mono(nc, 4);
    for (int j = 0; j < 4; ++j) mono.col(j) = ex.block(0, nc + j, nc, 1) * fact[j] + xi_mono.col(j);
    hermite_basis(mono, D->gam_c.leftCols(4));
    D->gam_c.col(4) = ex.block(0, nc + 4, nc, 1);
  }
  if (!D->gq.allFinite() || !D->gv.allFinite() || !D->gam_c.allFinite() || !D->psi_q.allFinite())
    throw Error("simulation: the modal discretisation has non-finite entries (step too large for the plant's scale)");
  energy_bounds(*D);
  cache_ = D;
  return cache_;
}

void ModalSimulation::energy_bounds(Discretisation& D) const {
  const ModalForm& f = *modes_;
  D.energy_bound = (f.omega2.array() > 0.0).all() && f.omega2.allFinite();
  if (!D.energy_bound) return;
  // Norms rounded up: 1e-12 relative covers the rounding of these few operations.
  constexpr double up = 1.0 + 1e-12;
  for (int k = 0; k < f.size(); ++k) {
    const double w = std::sqrt(f.omega2[k]);
    // W E W^-1 with W = diag(w, 1); its spectral norm from the 2 x 2 Gram matrix.
    const double a = D.e00[k], b = D.e01[k] * w, c = D.e10[k] / w, d = D.e11[k];
    const double p = a * a + c * c, q = b * b + d * d, x = a * b + c * d;
    const double top = 0.5 * (p + q) + std::sqrt(0.25 * (p - q) * (p - q) + x * x);
    D.rho = std::max(D.rho, std::sqrt(top) * up);
    for (int col = 0; col < 4; ++col) {
      const double g = std::hypot(w * D.gq(k, col), D.gv(k, col)) * up;
      D.ax[col] += amp_[k] * g / w * up;
      D.av[col] += amp_[k] * g * up;
    }
  }
  if (!std::isfinite(D.rho) || !std::isfinite(D.ax[0] + D.ax[1] + D.ax[2] + D.ax[3] + D.av[0] + D.av[1] + D.av[2] + D.av[3]))
    D.energy_bound = false;
}

namespace {

using detail::hermite;
using detail::hsum;
using detail::V4;
using detail::V4i;
// The packed arrays' element: a V4 that may sit at any 8-byte boundary (std::vector does not
// promise 32-byte storage everywhere), read and written with unaligned moves.
typedef double V4u __attribute__((vector_size(32), aligned(8)));

/// The modes in groups of four (one lane each; the last group padded with zero modes, which stay
/// zero): every per-mode coefficient of a step as one V4 per group, in this order, then for each
/// controller state j the rows psi_q(j, .) and psi_v(j, .) (kPsi + 2 j, kPsi + 2 j + 1).
///
/// The state kept is not the mode's s = (q, q') but z = s - Gb u1, u1 = (w1, h w1') the end data of
/// the step just taken (Gb: the response to it, Gamma_k's last two columns; Ga: the first two). A
/// step s <- E s + Ga u0 + Gb u1 (E = e^{A_k h}) is then z <- E z + C u0 + Dj (u1_prev - u0) with
/// C = E Gb + Ga, Dj = E Gb: two inputs instead of four, and the jump term only where the input
/// jumps at the grid point (u0 != u1 of the step before, at t = j tau). Every linear function of s
/// is the same of z plus a scalar term in u1 (ModalSimulation::run).
enum Coefficient {
  kE00, kE01, kE10, kE11,  // E
  kC0, kC1, kC2, kC3,      // C: row q (w0, h w0'), row q'
  kD0, kD1, kD2, kD3,      // Dj, the same layout
  kB0, kB1, kB2, kB3,      // Gb, the same layout (s = z + Gb u1)
  kHu, kHv, kR1q, kR1v, kOut, kAmp, kPsi
};

/// One step of every mode, z <- E z + C u0 (+ Dj d when Jump; u: w0, h w0', d0, d1), with the sums
/// over the new z of the output rows (o[0..3]; OutputFeedback: not o[0], the caller forms it from
/// o[2] and o[3]) and the controller's coupling psi_q z + psi_v z' of the OLD z (xacc, nc entries). NC: nc when 0, 1 or 2 (folded into the one pass), -1 for any
/// other nc (its own pass first). Q: the state, two V4 per group (z, then z'). Every sum is four
/// lane sums (vector4.hpp): the same bits in both clones.
/// Lag (a lagged law's lag below the step, ModalLag): the state also jumps by jb J1 + jk J2 at the
/// step's start (u[4], u[5]), applied through its response E J1, E J2 (the four coefficients after
/// the psi rows); the caller adds the jump's part of the outputs and of the coupling.
template <int NC, bool Jump, bool OutputFeedback, bool Lag = false>
RECEPTUNE_KERNEL_CLONES void modal_step(const V4u* __restrict pack, int groups, int stride, int nc, const double* u,
                                        V4u* __restrict Q, double* o, double* xacc) {
  const double u0 = u[0], u1 = u[1], d0 = u[2], d1 = u[3];
  [[maybe_unused]] const double jb = Lag ? u[4] : 0.0, jk = Lag ? u[5] : 0.0;
  [[maybe_unused]] const int kl = kPsi + 2 * (NC >= 0 ? NC : nc);
  if constexpr (NC < 0) {
    for (int j = 0; j < nc; ++j) {
      V4 x{};
      for (int g = 0; g < groups; ++g) {
        const V4u* c = pack + static_cast<std::ptrdiff_t>(g) * stride;
        x += c[kPsi + 2 * j] * Q[2 * g] + c[kPsi + 2 * j + 1] * Q[2 * g + 1];
      }
      xacc[j] = hsum(x);
    }
  }
  V4 o0{}, o1{}, o2{}, o3{}, x0{}, x1{};
  for (int g = 0; g < groups; ++g) {
    const V4u* c = pack + static_cast<std::ptrdiff_t>(g) * stride;
    const V4 a = Q[2 * g], b = Q[2 * g + 1];
    if constexpr (NC >= 1) x0 += c[kPsi] * a + c[kPsi + 1] * b;
    if constexpr (NC == 2) x1 += c[kPsi + 2] * a + c[kPsi + 3] * b;
    V4 na = c[kE00] * a + c[kE01] * b + c[kC0] * u0 + c[kC1] * u1;
    V4 nb = c[kE10] * a + c[kE11] * b + c[kC2] * u0 + c[kC3] * u1;
    if constexpr (Jump) {
      na += c[kD0] * d0 + c[kD1] * d1;
      nb += c[kD2] * d0 + c[kD3] * d1;
    }
    if constexpr (Lag) {
      na += c[kl] * jb + c[kl + 1] * jk;
      nb += c[kl + 2] * jb + c[kl + 3] * jk;
    }
    Q[2 * g] = na;
    Q[2 * g + 1] = nb;
    if constexpr (!OutputFeedback) o0 += c[kHu] * na + c[kHv] * nb;
    o1 += c[kR1q] * na + c[kR1v] * nb;
    o2 += c[kOut] * na;
    o3 += c[kOut] * nb;
  }
  o[0] = hsum(o0), o[1] = hsum(o1), o[2] = hsum(o2), o[3] = hsum(o3);
  if constexpr (NC >= 1) xacc[0] = hsum(x0);
  if constexpr (NC == 2) xacc[1] = hsum(x1);
}

template <bool Jump, bool F, bool Lag = false>
void modal_step_of(int nc, const V4u* pack, int groups, int stride, const double* u, V4u* Q, double* o,
                   double* xacc) {
  switch (nc) {
    case 0: return modal_step<0, Jump, F, Lag>(pack, groups, stride, nc, u, Q, o, xacc);
    case 1: return modal_step<1, Jump, F, Lag>(pack, groups, stride, nc, u, Q, o, xacc);
    case 2: return modal_step<2, Jump, F, Lag>(pack, groups, stride, nc, u, Q, o, xacc);
    default: return modal_step<-1, Jump, F, Lag>(pack, groups, stride, nc, u, Q, o, xacc);
  }
}

/// The divergence bounds sum amp |q| and sum amp |q'| of the state s = z + Gb u1 (bx, bv; four
/// lane sums).
void amplitude_sums(const V4u* __restrict pack, int groups, int stride, const V4u* __restrict Q, const double* u1,
                    double& bx, double& bv) {
  const V4i abs_bits = ~(V4i{} + (1LL << 63));  // |x|: the sign bit cleared
  V4 sx{}, sv{};
  for (int g = 0; g < groups; ++g) {
    const V4u* c = pack + static_cast<std::ptrdiff_t>(g) * stride;
    const V4 a = Q[2 * g] + c[kB0] * u1[0] + c[kB1] * u1[1], b = Q[2 * g + 1] + c[kB2] * u1[0] + c[kB3] * u1[1];
    sx += c[kAmp] * reinterpret_cast<V4>(reinterpret_cast<V4i>(a) & abs_bits);
    sv += c[kAmp] * reinterpret_cast<V4>(reinterpret_cast<V4i>(b) & abs_bits);
  }
  bx = hsum(sx), bv = hsum(sv);
}

/// `count` zero V4u on a 32-byte boundary (whole cache-line halves for the kernel's moves).
struct PackedArray {
  std::vector<double> raw;
  V4u* data;
  explicit PackedArray(std::size_t count) : raw(4 * count + 3, 0.0) {
    const auto misalign = reinterpret_cast<std::uintptr_t>(raw.data()) % 32;
    data = reinterpret_cast<V4u*>(raw.data() + (misalign ? (32 - misalign) / 8 : 0));
  }
};

/// Lane i % 4 of group i / 4 (the packed layout of modal_step).
inline double& lane(V4u* v, int i, int per_group, int slot) {
  return reinterpret_cast<double*>(v + static_cast<std::ptrdiff_t>(i / 4) * per_group + slot)[i % 4];
}

/// Phi^T a^T, bit for bit the dense product, without it when a has at most one nonzero entry a_j
/// (a sensor on one DOF, e.g. the chain's end mass; or no feedback of that kind): every sum of the
/// product is then the one term phi_jk a_j among exact zeros (+ 0.0: the dense sum's +0 when that
/// term is a zero). A run's rows were three 200 x 200 products on chain_200.
Eigen::VectorXd modal_coordinates(const Eigen::MatrixXd& phi, const Eigen::Ref<const Eigen::RowVectorXd>& a) {
  Eigen::Index j = -1;
  for (Eigen::Index i = 0; i < a.size(); ++i)
    if (a[i] != 0.0) {
      if (j >= 0) return phi.transpose() * a.transpose();
      j = i;
    }
  if (j < 0) return Eigen::VectorXd::Zero(phi.cols());
  return (phi.row(j).transpose() * a[j]).array() + 0.0;
}

/// The gain-dependent rows of a law in modal coordinates: v = Cc xc + hu q + hv q' + J w + Dr r,
/// its derivative v' = r1c xc + r1q q + r1v q' + HG w + HE r + J w', and the state jumps of an
/// impulse in w (q' gets beta, q gets beta and q' -d beta for a delta', xc gets gc and fgc).
struct LawRows {
  Eigen::VectorXd hu, hv, r1q, r1v, fgv, fgc;
  Eigen::RowVectorXd Cc, r1c;
  double J = 0.0, Dr = 0.0, HG = 0.0, HE = 0.0;
  /// Output feedback (PID): the law reads x and x' only through the output, Dz = [cx row, cv row, 0]
  /// (to 1e-15 relative): then v's modal part is cx y + cv y' (hu = cx out, hv = cv out).
  bool output_feedback = false;
  double cx = 0.0, cv = 0.0;
  LawRows(const ModalForm& f, const ModalSimulation::Discretisation& D, const ControllerStateSpace& law,
          const Eigen::VectorXd& row) {
    const int n = f.size(), nc = static_cast<int>(law.A.rows());
    output_feedback = law.Dz.tail(n).isZero(0.0) && multiple_of(law.Dz.head(n).transpose(), row, cx) &&
                      multiple_of(law.Dz.segment(n, n).transpose(), row, cv);
    const Eigen::VectorXd dx = modal_coordinates(f.phi, law.Dz.head(n)), dv = modal_coordinates(f.phi, law.Dz.segment(n, n)),
                          da = modal_coordinates(f.phi, law.Dz.tail(n));
    hu = dx - da.cwiseProduct(f.omega2);
    hv = dv - da.cwiseProduct(f.damping);
    J = da.dot(f.input);
    Dr = law.Dr;
    Cc = law.C.transpose();
    r1q = (nc > 0 ? Eigen::VectorXd((Cc * D.Uq).transpose()) : Eigen::VectorXd::Zero(n)) - hv.cwiseProduct(f.omega2);
    r1v = (nc > 0 ? Eigen::VectorXd((Cc * D.Uv).transpose()) : Eigen::VectorXd::Zero(n)) + hu -
          hv.cwiseProduct(f.damping);
    r1c = nc > 0 ? Eigen::RowVectorXd(Cc * law.A) : Eigen::RowVectorXd();
    HG = hv.dot(f.input) + (nc > 0 ? Cc.dot(D.gc) : 0.0);
    HE = nc > 0 ? Cc.dot(law.Br) : 0.0;
    fgv = -f.damping.cwiseProduct(f.input);
    fgc = nc > 0 ? Eigen::VectorXd(D.Uv * f.input + law.A * D.gc) : Eigen::VectorXd();
  }
  /// a = c row to 1e-15 relative (c from the largest entry of row); false when row is zero.
  static bool multiple_of(const Eigen::VectorXd& a, const Eigen::VectorXd& row, double& c) {
    Eigen::Index i = 0;
    const double top = row.cwiseAbs().maxCoeff(&i);
    if (!(top > 0.0)) return false;
    c = a[i] / row[i];
    return ((a - c * row).cwiseAbs().array() <= 1e-15 * (c * row).cwiseAbs().array()).all();
  }
};

/// sum_i (a_i Gb_i(q, .) + b_i Gb_i(q', .)): the term in u1 = (w1, h w1') of the row (a, b) evaluated
/// on s = z + Gb u1 (the coefficients of w1 and of h w1').
void gb_term(const ModalSimulation::Discretisation& D, const Eigen::Ref<const Eigen::VectorXd>& a,
             const Eigen::Ref<const Eigen::VectorXd>& b, double out[2]) {
  out[0] = a.dot(D.gq.col(2)) + b.dot(D.gv.col(2));
  out[1] = a.dot(D.gq.col(3)) + b.dot(D.gv.col(3));
}

/// The modes of one run: the step's coefficients and the state z in modal_step's packed layout
/// (Coefficient), u1p (the end data of the last step: the true state is s = z + Gb u1p), and the
/// terms in u1 of the outputs and of the controller coupling.
class ModalState {
 public:
  /// lag (J1, J2 in modal coordinates, ModalLag) when the law's lag is solved over each step.
  ModalState(const ModalSimulation::Discretisation& D, const LawRows& L, const Eigen::VectorXd& out,
             const Eigen::VectorXd& amp, int n, int nc, const Eigen::MatrixXd* lag = nullptr)
      : n_(n), nc_(nc), groups_((n + 3) / 4), stride_(kPsi + 2 * nc + (lag ? 4 : 0)), lag_(lag != nullptr),
        output_feedback_(L.output_feedback),
        cx_(L.cx), cv_(L.cv),
        packed_(static_cast<std::size_t>(groups_) * stride_), state_(2 * static_cast<std::size_t>(groups_)) {
    for (int i = 0; i < n; ++i) {
      const double e00 = D.e00[i], e01 = D.e01[i], e10 = D.e10[i], e11 = D.e11[i];
      const double b[4] = {D.gq(i, 2), D.gq(i, 3), D.gv(i, 2), D.gv(i, 3)};
      const double ga[4] = {D.gq(i, 0), D.gq(i, 1), D.gv(i, 0), D.gv(i, 1)};
      const double dj[4] = {e00 * b[0] + e01 * b[2], e00 * b[1] + e01 * b[3], e10 * b[0] + e11 * b[2],
                            e10 * b[1] + e11 * b[3]};
      const double values[kPsi] = {e00,   e01,   e10,   e11,   dj[0] + ga[0], dj[1] + ga[1], dj[2] + ga[2],
                                   dj[3] + ga[3], dj[0], dj[1], dj[2], dj[3], b[0], b[1], b[2], b[3],
                                   L.hu[i], L.hv[i], L.r1q[i], L.r1v[i], out[i], amp[i]};
      for (int cc = 0; cc < kPsi; ++cc) coefficient(i, cc) = values[cc];
      for (int j = 0; j < nc; ++j) {
        coefficient(i, kPsi + 2 * j) = D.psi_q(j, i);
        coefficient(i, kPsi + 2 * j + 1) = D.psi_v(j, i);
      }
      if (lag) {  // E J1, E J2 of mode i (columns of *lag: J1 q, J1 q', J2 q, J2 q')
        const Eigen::MatrixXd& J = *lag;
        const int kl = kPsi + 2 * nc;
        coefficient(i, kl) = e00 * J(i, 0) + e01 * J(i, 1);
        coefficient(i, kl + 1) = e00 * J(i, 2) + e01 * J(i, 3);
        coefficient(i, kl + 2) = e10 * J(i, 0) + e11 * J(i, 1);
        coefficient(i, kl + 3) = e10 * J(i, 2) + e11 * J(i, 3);
      }
    }
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
    gb_term(D, L.hu, L.hv, beta_[0]);
    gb_term(D, L.r1q, L.r1v, beta_[1]);
    gb_term(D, out, zero, beta_[2]);
    gb_term(D, zero, out, beta_[3]);
    beta_psi_.resize(nc, 2);
    for (int j = 0; j < nc; ++j) {
      double t[2];
      gb_term(D, D.psi_q.row(j).transpose(), D.psi_v.row(j).transpose(), t);
      beta_psi_(j, 0) = t[0], beta_psi_(j, 1) = t[1];
    }
  }
  /// z and z' of mode i (the true state when no step has been taken, or after adding a jump).
  double& z(int i) { return lane(state_.data, i, 2, 0); }
  double& zd(int i) { return lane(state_.data, i, 2, 1); }
  /// The true state q, q' of mode i.
  double q(int i) { return z(i) + (coefficient(i, kB0) * u1p_[0] + coefficient(i, kB1) * u1p_[1]); }
  double qd(int i) { return zd(i) + (coefficient(i, kB2) * u1p_[0] + coefficient(i, kB3) * u1p_[1]); }
  void unpack(Eigen::VectorXd& q_out, Eigen::VectorXd& qd_out) {
    q_out.resize(n_), qd_out.resize(n_);
    for (int i = 0; i < n_; ++i) q_out[i] = q(i), qd_out[i] = qd(i);
  }
  /// One step of every mode, u = (w0, h w0', w1, h w1'): o[0..3] the modal parts of the outputs of
  /// the new state, xacc the coupling psi_q q + psi_v q' of the old one.
  /// lag_jump: (jb, jk) of a lag solved over each step (ModalLag), applied before the step.
  void step(const double* u, double* o, double* xacc, const double* lag_jump = nullptr) {
    const double ku[6] = {u[0], u[1], u1p_[0] - u[0], u1p_[1] - u[1], lag_jump ? lag_jump[0] : 0.0,
                          lag_jump ? lag_jump[1] : 0.0};
    const bool jump = ku[2] != 0.0 || ku[3] != 0.0;  // the input jumps at this grid point
    const V4u* p = packed_.data;
    if (lag_) {
      if (jump && output_feedback_) modal_step_of<true, true, true>(nc_, p, groups_, stride_, ku, state_.data, o, xacc);
      else if (jump) modal_step_of<true, false, true>(nc_, p, groups_, stride_, ku, state_.data, o, xacc);
      else if (output_feedback_) modal_step_of<false, true, true>(nc_, p, groups_, stride_, ku, state_.data, o, xacc);
      else modal_step_of<false, false, true>(nc_, p, groups_, stride_, ku, state_.data, o, xacc);
    } else if (jump && output_feedback_) modal_step_of<true, true>(nc_, p, groups_, stride_, ku, state_.data, o, xacc);
    else if (jump) modal_step_of<true, false>(nc_, p, groups_, stride_, ku, state_.data, o, xacc);
    else if (output_feedback_) modal_step_of<false, true>(nc_, p, groups_, stride_, ku, state_.data, o, xacc);
    else modal_step_of<false, false>(nc_, p, groups_, stride_, ku, state_.data, o, xacc);
    for (int j = 0; j < nc_; ++j) xacc[j] += beta_psi_(j, 0) * u1p_[0] + beta_psi_(j, 1) * u1p_[1];
    u1p_[0] = u[2], u1p_[1] = u[3];
    for (int c = 0; c < 4; ++c) o[c] += beta_[c][0] * u1p_[0] + beta_[c][1] * u1p_[1];
    if (output_feedback_) o[0] = cx_ * o[2] + cv_ * o[3];  // (hu, hv) = (cx out, cv out)
  }
  /// sum amp |q| and sum amp |q'| of the true state.
  void amplitudes(double& bx, double& bv) const {
    amplitude_sums(packed_.data, groups_, stride_, state_.data, u1p_, bx, bv);
  }

 private:
  double& coefficient(int i, int slot) { return lane(packed_.data, i, stride_, slot); }
  int n_, nc_, groups_, stride_;
  bool lag_;
  bool output_feedback_;
  double cx_, cv_;
  PackedArray packed_, state_;
  double beta_[4][2];
  Eigen::MatrixXd beta_psi_;
  double u1p_[2] = {0.0, 0.0};
};

/// The divergence test of every step (simulation.hpp: max |x| > bound or max |x'| > bound * vs, or v
/// not finite), cheap: an energy-norm recursion (Discretisation::energy_bound) of upper bounds of
/// sum amp |q| and sum amp |q'| (a few flops a step), the modal sums themselves only when those
/// come near the bounds, x = Phi q only when the sums exceed them: the verdict of the exact test.
class DivergenceTest {
 public:
  DivergenceTest(const ModalSimulation::Discretisation& D, const ModalForm& f, const Eigen::VectorXd& amp,
                 double bound, double velocity_bound)
      : D_(D), f_(f), amp_(amp), bound_(bound), vbound_(velocity_bound),
        // below these the sums (rounding below 1e-9 relative) cannot exceed the bounds
        pre_x_(bound * (1.0 - 1e-9)), pre_v_(velocity_bound * (1.0 - 1e-9)) {}
  /// Exact bounds from the state (at the start, after an impulse, after every exact test).
  void restart(ModalState& s) {
    if (!D_.energy_bound) return;
    ux_ = uv_ = 0.0;
    for (int i = 0; i < f_.size(); ++i) {
      const double w = std::sqrt(f_.omega2[i]), wq = w * s.q(i), qd = s.qd(i), e = std::sqrt(wq * wq + qd * qd);
      ux_ += amp_[i] * e / w;
      uv_ += amp_[i] * e;
    }
    constexpr double up = 1.0 + 1e-12;  // the rounding of these sums
    ux_ *= up, uv_ *= up;
  }
  /// After a step with input u (w0, h w0', w1, h w1') to the state s, v_e the new control.
  bool diverged(const double* u, double v_e, ModalState& s) {
    if (!std::isfinite(v_e)) return true;  // a NaN or an infinity in the state reaches v
    if (D_.energy_bound) {
      const double au[4] = {std::abs(u[0]), std::abs(u[1]), std::abs(u[2]), std::abs(u[3])};
      ux_ = D_.rho * ux_ + ((D_.ax[0] * au[0] + D_.ax[1] * au[1]) + (D_.ax[2] * au[2] + D_.ax[3] * au[3]));
      uv_ = D_.rho * uv_ + ((D_.av[0] * au[0] + D_.av[1] * au[1]) + (D_.av[2] * au[2] + D_.av[3] * au[3]));
      if (ux_ <= pre_x_ && uv_ <= pre_v_) return false;
    }
    double bx, bv;
    s.amplitudes(bx, bv);
    if (!std::isfinite(bx + bv)) return true;
    if (bx > bound_ || bv > vbound_) {
      Eigen::VectorXd q, qd;
      s.unpack(q, qd);
      if (!((f_.phi * q).cwiseAbs().maxCoeff() <= bound_ && (f_.phi * qd).cwiseAbs().maxCoeff() <= vbound_))
        return true;
    }
    restart(s);
    return false;
  }
  /// A jump of the state whose bounds (in the sums' norms) are dx and dv: the triangle inequality.
  void jump(double dx, double dv) {
    ux_ += dx;
    uv_ += dv;
  }

 private:
  const ModalSimulation::Discretisation& D_;
  const ModalForm& f_;
  const Eigen::VectorXd& amp_;
  double bound_, vbound_, pre_x_, pre_v_, ux_ = 0.0, uv_ = 0.0;
};

}  // namespace

/// A lagged law's lag below the step on the modal path (output_lag.hpp, simulation.cpp's LoopState):
/// J1 = lag (I + lag F)^-1 G and J2 = (I + lag F)^-1 J1 in modal coordinates (per mode the 2 x 2
/// [[1, lag], [-lag w^2, 1 - lag d]], then the controller's (I + lag A)), the rows of s and y on
/// them, and their bounds in the divergence test's norms.
struct ModalLag {
  detail::LagLoop lg;               // the step's constants, the layer's rows (HJ1, HJ2, e1, e2); run() runs a copy
  Eigen::VectorXd j1q, j1v, j1c, j2q, j2v, j2c;
  Eigen::MatrixXd J;                // n x 4: j1q, j1v, j2q, j2v (ModalState's coefficients)
  double o1[4] = {}, o2[4] = {};    // the jumps' parts of the outputs (s, s', y, y')
  Eigen::VectorXd psi1, psi2;       // and of the controller's coupling psi_q q + psi_v q'
  double n1x = 0, n1v = 0, n2x = 0, n2v = 0;
  ModalLag(const ModalForm& f, const ModalSimulation::Discretisation& D, const LawRows& L, const Eigen::VectorXd& out,
           const Eigen::VectorXd& amp, double lag, double h, int nc)
      : lg{detail::LagStep(lag, h)} {
    const int n = f.size();
    auto solve = [&](const Eigen::VectorXd& rq, const Eigen::VectorXd& rv, const Eigen::VectorXd& rc,
                     Eigen::VectorXd& a, Eigen::VectorXd& b, Eigen::VectorXd& c) {
      a.resize(n), b.resize(n);
      for (int k = 0; k < n; ++k) {
        const double det = (1.0 - lag * f.damping[k]) + lag * lag * f.omega2[k];
        a[k] = ((1.0 - lag * f.damping[k]) * rq[k] - lag * rv[k]) / det;
        b[k] = (rv[k] + lag * f.omega2[k] * rq[k]) / det;
      }
      c = Eigen::VectorXd::Zero(nc);
      if (nc > 0)
        c = (Eigen::MatrixXd::Identity(nc, nc) + lag * D.A).partialPivLu().solve(
            Eigen::VectorXd(rc - lag * (D.Uq * a + D.Uv * b)));
    };
    solve(Eigen::VectorXd::Zero(n), lag * f.input, lag * D.gc, j1q, j1v, j1c);
    solve(j1q, j1v, j1c, j2q, j2v, j2c);
    const double HJ1 = L.hu.dot(j1q) + L.hv.dot(j1v) + (nc > 0 ? L.Cc.dot(j1c) : 0.0);
    const double HJ2 = L.hu.dot(j2q) + L.hv.dot(j2v) + (nc > 0 ? L.Cc.dot(j2c) : 0.0);
    const double lJ1 = out.dot(j1q), lJ2 = out.dot(j2q);
    lg.HJ1 = HJ1, lg.HJ2 = HJ2;
    detail::set_layer_trace(lg, lJ1, lJ2, h);
    J.resize(n, 4);
    J << j1q, j1v, j2q, j2v;
    const double c1 = nc > 0 ? L.r1c.dot(j1c) : 0.0, c2 = nc > 0 ? L.r1c.dot(j2c) : 0.0;
    const double a1[4] = {HJ1, L.r1q.dot(j1q) + L.r1v.dot(j1v) + c1, lJ1, out.dot(j1v)};
    const double a2[4] = {HJ2, L.r1q.dot(j2q) + L.r1v.dot(j2v) + c2, lJ2, out.dot(j2v)};
    for (int i = 0; i < 4; ++i) o1[i] = a1[i], o2[i] = a2[i];
    psi1 = nc > 0 ? Eigen::VectorXd(D.psi_q * j1q + D.psi_v * j1v) : Eigen::VectorXd();
    psi2 = nc > 0 ? Eigen::VectorXd(D.psi_q * j2q + D.psi_v * j2v) : Eigen::VectorXd();
    if (!D.energy_bound) return;
    constexpr double up = 1.0 + 1e-12;
    for (int k = 0; k < n; ++k) {
      const double w = std::sqrt(f.omega2[k]);
      const double e1 = std::hypot(w * j1q[k], j1v[k]) * up, e2 = std::hypot(w * j2q[k], j2v[k]) * up;
      n1x += amp[k] * e1 / w * up, n1v += amp[k] * e1 * up;
      n2x += amp[k] * e2 / w * up, n2v += amp[k] * e2 * up;
    }
  }
};

SimulationResult ModalSimulation::run(const ControllerStateSpace& law, const IndexCutoff* cutoff, unsigned figures) {
  // The cut-off as simulation.cpp's: tested after every chunk of steps, only a proof below the
  // divergence penalty.
  if (cutoff && !(cutoff->bound < opt_.divergence_penalty)) cutoff = nullptr;
  const std::shared_ptr<const Discretisation> Dp = discretisation(law);
  const Discretisation& D = *Dp;
  const ModalForm& f = *modes_;
  const int n = f.size(), nc = static_cast<int>(law.A.rows());
  const double h = h_, T = opt_.horizon;
  const bool tracking = opt_.scenario == Scenario::Tracking;
  const double r = tracking ? opt_.reference : 0.0;
  const double dist = opt_.scenario == Scenario::Load ? opt_.disturbance : 0.0;
  const LawRows L(f, D, law, row_);
  // A lag (below 8 steps: the Simulator passes no other) solved over each step (ModalLag).
  const bool lagged = law.lag > 0.0;
  std::optional<ModalLag> lag;
  if (lagged) lag.emplace(f, D, L, out_, amp_, law.lag, h, nc);
  ModalState S(D, L, out_, amp_, n, nc, lag ? &lag->J : nullptr);

  SimulationResult res;
  res.step = h;
  res.steps_per_delay = m_;
  TimeIndices& ix = res.indices;
  // A lag turns the reference impulse into the pulse Dr1 r / lag e^{-t/lag} of its own state u.
  const double imp1 = tracking && !lagged ? law.Dr1 * r : 0.0, imp2 = tracking ? law.Dr2 * r : 0.0;
  ix.impulsive_control = imp1 != 0.0 || imp2 != 0.0;
  TimeSeries* ts = nullptr;
  if (opt_.record) ts = &res.series.emplace();

  Eigen::VectorXd q, qd, xc = Eigen::VectorXd::Zero(nc);
  double x0max = 0.0;
  if (opt_.scenario == Scenario::Regulation) {
    Eigen::VectorXd q0 = Eigen::VectorXd::Zero(n), qd0 = Eigen::VectorXd::Zero(n);
    if (opt_.x0.size()) q0 = f.phi.transpose() * mass_.cwiseProduct(opt_.x0), x0max = opt_.x0.cwiseAbs().maxCoeff();
    if (opt_.v0.size()) qd0 = f.phi.transpose() * mass_.cwiseProduct(opt_.v0), x0max = std::max(x0max, opt_.v0.cwiseAbs().maxCoeff());
    for (int i = 0; i < n; ++i) S.z(i) = q0[i], S.zd(i) = qd0[i];
  }
  const double scale = std::max(1.0, x0max) * std::max(1.0, compliance_) * std::max({1.0, std::abs(r), std::abs(dist)});
  const double bound = opt_.divergence_factor * scale;
  const double y_target = tracking ? r : 0.0;
  DivergenceTest divergence(D, f, amp_, bound, bound * velocity_scale_);
  // Outputs at the current state: H X, (H F) X, y, y'.
  double o[4];
  auto outputs = [&]() {
    o[0] = o[1] = o[2] = o[3] = 0.0;
    for (int i = 0; i < n; ++i) {
      const double a = S.q(i), b = S.qd(i);
      o[0] += L.hu[i] * a + L.hv[i] * b;
      o[1] += L.r1q[i] * a + L.r1v[i] * b;
      o[2] += out_[i] * a;
      o[3] += out_[i] * b;
    }
    if (nc > 0) o[0] += L.Cc.dot(xc), o[1] += L.r1c.dot(xc);
  };
  const bool states = ts && opt_.record_states;  // x = Phi q and x' = Phi q' of every sample
  auto record = [&](double t, double y, double u, double w) {
    ts->t.push_back(t);
    ts->r.push_back(r);
    ts->y.push_back(y);
    ts->e.push_back(r - y);
    ts->u.push_back(u);
    ts->w.push_back(w);
    if (!states) return;
    ts->x.push_back(f.phi * q);
    ts->xdot.push_back(f.phi * qd);
  };
  outputs();
  divergence.restart(S);
  const double e_first = r - o[2];
  std::vector<double> beta, kappa;  // per slot: the lag's layer amplitudes (zero history)
  double jump[2] = {0.0, 0.0};
  detail::LagLoop lg;  // the lag's constants and running values (a local: the loop's stores leave it alone)
  if (lagged) {
    beta.assign(static_cast<std::size_t>(m_), 0.0);
    kappa.assign(beta.size(), 0.0);
    lg = lag->lg;
    // In equilibrium with the initial state, and the reference's pulse: v(0+) = s(0-) + Dr1 r / lag.
    lg.u = o[0] + (tracking ? detail::lag_pulse(law.Dr1, law.lag, r) : 0.0);
  }
  double vimp1 = imp1, vimp2 = imp2;
  if (ts && (vimp1 != 0.0 || vimp2 != 0.0)) ts->impulses.push_back({0.0, vimp1, vimp2});
  constexpr int kChunk = detail::Accumulator::kMaxSteps;
  std::vector<double> ring(4 * static_cast<size_t>(m_), 0.0), trace(4 * static_cast<size_t>(steps_));
  double vchunk[4 * kChunk];  // v, v' at both ends of the chunk's steps (the control peak)
  detail::Accumulator acc;
  acc.figures = detail::Accumulator::needs(figures, tracking);
  Eigen::VectorXd xacc = Eigen::VectorXd::Zero(nc);
  double v_s = 0, dv_s = 0, v_e = 0, dv_e = 0, w0 = 0, dw0 = 0, w1 = 0, dw1 = 0;
  Eigen::VectorXd q_last, qd_last;
  const long last = steps_ - 1;
  const double se_last = std::min(1.0, (T - last * h) / h);  // the last step may end past T
  long slot = 0;
  for (long k0 = 0; k0 <= last; k0 += kChunk) {
    const int count = static_cast<int>(std::min<long>(kChunk, steps_ - k0));
    for (int j = 0; j < count; ++j, slot = (slot + 1 == m_ ? 0 : slot + 1)) {
      const long k = k0 + j;
      const double tk = k * h;
      double* rs = ring.data() + 4 * slot;
      if (slot == 0 && k > 0 && (vimp1 != 0.0 || vimp2 != 0.0)) {
        // w carries the impulse v had one delay ago: exact state jump, new impulse of v.
        for (int i = 0; i < n; ++i) {
          S.zd(i) += f.input[i] * vimp1 + L.fgv[i] * vimp2;
          S.z(i) += f.input[i] * vimp2;
        }
        if (nc > 0) xc += D.gc * vimp1 + L.fgc * vimp2;
        outputs();
        divergence.restart(S);
        const double c1 = vimp1, c2 = vimp2;
        vimp1 = L.HG * c2 + L.J * c1;
        vimp2 = L.J * c2;
        if (std::abs(vimp1) < 1e-300 && std::abs(vimp2) < 1e-300) vimp1 = vimp2 = 0.0;
        if (ts && (vimp1 != 0.0 || vimp2 != 0.0)) ts->impulses.push_back({tk, vimp1, vimp2});
      }
      double b_lag = 0.0, k_lag = 0.0;
      if (lag) {
        // The layer of this step's lag output: the smooth state's jump by its change (ModalLag).
        b_lag = beta[static_cast<std::size_t>(slot)];
        k_lag = kappa[static_cast<std::size_t>(slot)];
        double jb, jk;
        detail::layer_jump(lg, b_lag, k_lag, jb, jk);
        jump[0] = jb, jump[1] = jk;  // (the modes' part inside the step: ModalState::step)
        if (nc > 0) xc += jb * lag->j1c + jk * lag->j2c;
        for (int c = 0; c < 4; ++c) o[c] += jb * lag->o1[c] + jk * lag->o2[c];
        divergence.jump(std::abs(jb) * lag->n1x + std::abs(jk) * lag->n2x, std::abs(jb) * lag->n1v + std::abs(jk) * lag->n2v);
      }
      w0 = rs[0] + dist, dw0 = rs[1], w1 = rs[2] + dist, dw1 = rs[3];
      v_s = o[0] + L.J * w0 + L.Dr * r;
      dv_s = o[1] + L.HG * w0 + L.HE * r + L.J * dw0;
      const double y_s = o[2], dy_s = o[3];
      if (states && (k % opt_.record_every == 0 || k == last)) {
        S.unpack(q, qd);
        if (lag) q += jump[0] * lag->j1q + jump[1] * lag->j2q, qd += jump[0] * lag->j1v + jump[1] * lag->j2v;
      }
      if (ts && k % opt_.record_every == 0) record(tk, y_s, lag ? lg.u : v_s, w0 + b_lag);
      if (states && k == last) q_last = q, qd_last = qd;
      const double u[5] = {w0, h * dw0, w1, h * dw1, r};
      S.step(u, o, xacc.data(), lag ? jump : nullptr);
      if (lag && nc > 0) xacc += jump[0] * lag->psi1 + jump[1] * lag->psi2;
      if (nc > 0) {
        // xc <- e^{Ah} xc + (the modes' coupling) + the inputs' responses.
        for (int i = 0; i < nc; ++i) {
          double x = xacc[i];
          for (int l = 0; l < nc; ++l) x += D.eA(i, l) * xc[l];
          for (int l = 0; l < 5; ++l) x += D.gam_c(i, l) * u[l];
          xacc[i] = x;
        }
        xc.swap(xacc);
        o[0] += L.Cc.dot(xc);
        o[1] += L.r1c.dot(xc);
      }
      v_e = o[0] + L.J * w1 + L.Dr * r;
      dv_e = o[1] + L.HG * w1 + L.HE * r + L.J * dw1;
      rs[0] = v_s, rs[1] = dv_s, rs[2] = v_e, rs[3] = dv_e;
      double* tr = trace.data() + 4 * k;
      tr[0] = r - y_s, tr[1] = -dy_s, tr[2] = r - o[2], tr[3] = -o[3];
      const double s_end = v_e;
      if (lag) {
        // The lag's response to this step's s (and to the layer's part of s), into the ring for the
        // actuator m steps later; the control is the lag's state. e's layer: its integral (the trace).
        double cv[4];
        detail::lag_output(lg, rs, h, b_lag, k_lag, rs, cv, beta[static_cast<std::size_t>(slot)],
                           kappa[static_cast<std::size_t>(slot)]);
        v_s = cv[0], dv_s = cv[1], v_e = cv[2], dv_e = cv[3];
        tr[1] += detail::layer_trace_slope(lg, b_lag, k_lag);
        w0 += b_lag;
        w1 += detail::layer_input_end(lg.step, b_lag, k_lag);
      }
      double* vc = vchunk + 4 * j;
      vc[0] = v_s, vc[1] = dv_s, vc[2] = v_e, vc[3] = dv_e;
      if (!std::isfinite(v_e) || divergence.diverged(u, s_end, S)) {
        res.steps = k + 1;
        detail::mark_diverged(ix, opt_.divergence_penalty, T, std::min(T, tk + h));
        return res;
      }
    }
    acc.add_steps(trace.data() + 4 * k0, vchunk, k0, count, h, k0 + count == steps_ ? se_last : 1.0);
    if (cutoff && k0 + count < steps_ && acc.value(cutoff->index) > cutoff->bound) {
      res.cut_off = true;
      res.steps = k0 + count;
      detail::set_integrals(ix, acc, figures);
      ix.stop_time = (k0 + count) * h;
      return res;
    }
  }
  res.steps = steps_;
  detail::set_run_indices(ix, acc, trace.data(), last, h, se_last, e_first, r, y_target, T, opt_.settling_band,
                          tracking, figures);
  if (ts && (ts->t.empty() || ts->t.back() < T)) {
    const double* trl = trace.data() + 4 * last;
    const double eT = hermite(trl[0], trl[1], trl[2], trl[3], h)(se_last);
    const double wT = hermite(w0, dw0, w1, dw1, h)(se_last);
    if (states) {
      // Last sample at T: cubic Hermite interpolation of q (with q') and q' (with q'') over the last step.
      S.unpack(q, qd);
      Eigen::VectorXd qT(n), qdT(n);
      for (int i = 0; i < n; ++i) {
        const double a0 = f.input[i] * w0 - f.damping[i] * qd_last[i] - f.omega2[i] * q_last[i];
        const double a1 = f.input[i] * w1 - f.damping[i] * qd[i] - f.omega2[i] * q[i];
        qT[i] = hermite(q_last[i], qd_last[i], q[i], qd[i], h)(se_last);
        qdT[i] = hermite(qd_last[i], a0, qd[i], a1, h)(se_last);
      }
      q = qT, qd = qdT;
    }
    record(T, r - eT, hermite(v_s, dv_s, v_e, dv_e, h)(se_last), wT);
  }
  return res;
}

}  // namespace receptune
