// Closed-loop roots of the delayed loop: spectral discretisation + Newton (see roots.hpp).
//
// Discretisation. The DDE is X' = F X + G w(t), w(t) = v(t - tau), v = H X + J w (simulation.hpp,
// AugmentedLoop). Its state at time t is X(t) and the history phi(theta) = v(t + theta),
// theta in [-tau, 0]. The infinitesimal generator acts as
//     (X, phi) -> (F X + G phi(-tau), phi'),   domain: phi(0) = H X + J phi(-tau)
// (its eigenfunctions are phi = e^{lambda theta} v^, which gives exactly D(lambda) = 0). Collocating
// phi at the Chebyshev points theta_j = tau (cos(j pi / P) - 1) / 2, j = 0..P (theta_0 = 0,
// theta_P = -tau), with phi_0 eliminated through the boundary condition, gives the (N + P)-square
// matrix
//     [ F              G e_P^T                          ]
//     [ D_{:,0} H      D_{1:P,1:P} + D_{:,0} J e_P^T     ]
// (D: Chebyshev differentiation on [-tau, 0]; Breda, Maset & Vermiglio 2005 in this rank-one form).
// Its eigenvalues converge spectrally to the roots with |lambda| tau small against P; they are
// only starting points: every one is polished by Newton on the exact D(s).
#include <receptune/roots.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>

#include <receptune/error.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/simulation.hpp>

#include "balance.hpp"
#include "modal_form.hpp"
#include "modal_roots.hpp"
#include "number_text.hpp"
#include "tridiagonal.hpp"

namespace receptune {

namespace {

using MatC = Eigen::MatrixXcd;

/// Chebyshev differentiation matrix on the points x_j = cos(j pi / P), j = 0..P (Trefethen 2000).
Eigen::MatrixXd chebyshev_differentiation(int P) {
  Eigen::VectorXd x(P + 1), c(P + 1);
  for (int j = 0; j <= P; ++j) {
    x[j] = std::cos(M_PI * j / P);
    c[j] = ((j == 0 || j == P) ? 2.0 : 1.0) * (j % 2 ? -1.0 : 1.0);
  }
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(P + 1, P + 1);
  for (int i = 0; i <= P; ++i)
    for (int j = 0; j <= P; ++j)
      if (i != j) D(i, j) = (c[i] / c[j]) / (x[i] - x[j]);
  for (int i = 0; i <= P; ++i) D(i, i) = -D.row(i).sum();  // negative sum trick
  return D;
}

/// Builds the characteristic matrix T(s) (n + nc + 1 square) and dT/ds.
struct CharacteristicMatrix {
  const MatrixPlantData& p;
  const ControllerStateSpace& law;
  double tau;
  int n, nc;
  /// Set for the chain (tridiagonal M, C, K): Q(s) = M s^2 + C s + K is solved in O(n), and the
  /// Newton correction uses the factorised determinant (factored_newton_step).
  std::optional<TridiagonalForm> tri = std::nullopt;
  const Eigen::VectorXcd* open_loop = nullptr;  ///< eig F: the plant's and the controller's poles
  double unit = 1.0;
  /// Set for large modal plants: the Newton correction mode by mode (modal_roots.hpp).
  const ModalNewton* modal_newton = nullptr;

  Eigen::VectorXcd solve_q(cplx s, const Eigen::VectorXcd& rhs) const {
    if (tri) return tridiagonal_solve(*tri, s, rhs);
    const MatC Q = (p.M.cast<cplx>() * s + p.C.cast<cplx>()) * s + p.K.cast<cplx>();
    return Q.partialPivLu().solve(rhs);
  }

  /// g(s) = v / w of the open loop and g'(s), from x = Q^-1 b and x' = -Q^-1 Q' x.
  std::pair<cplx, cplx> loop_transfer_and_derivative(cplx s) const {
    const Eigen::VectorXcd x = solve_q(s, p.b.cast<cplx>());
    Eigen::VectorXcd qx(n);  // Q'(s) x = (2 s M + C) x, tridiagonal for the chain
    for (int i = 0; i < n; ++i) {
      qx[i] = (2.0 * s * tri->m[i] + tri->c[i]) * x[i];
      if (i > 0) qx[i] += tri->c_off[i - 1] * x[i - 1];
      if (i + 1 < n) qx[i] += tri->c_off[i] * x[i + 1];
    }
    const Eigen::VectorXcd xp = -solve_q(s, qx);
    Eigen::VectorXcd z(3 * n), zp(3 * n);
    z << x, s * x, s * s * x;
    zp << xp, x + s * xp, 2.0 * s * x + s * s * xp;
    const Eigen::RowVectorXcd Dz = law.Dz.cast<cplx>();
    cplx g = Dz * z, gp = Dz * zp;
    if (nc > 0) {
      // xc = S^-1 Bz z, S = sI - A (S' = I): xc' = S^-1 (Bz z' - xc).
      const Eigen::PartialPivLU<MatC> S((s * MatC::Identity(nc, nc) - law.A.cast<cplx>()).eval());
      const Eigen::VectorXcd xc = S.solve(law.Bz.cast<cplx>() * z);
      const Eigen::VectorXcd xcp = S.solve(law.Bz.cast<cplx>() * zp - xc);
      g += (law.C.cast<cplx>() * xc)(0);
      gp += (law.C.cast<cplx>() * xcp)(0);
    }
    return {g, gp};
  }

  /// The Newton correction D / D' of newton_step from det T = det M det(sI - F) f(s),
  /// f = 1 - e^{-s tau} g(s) (Schur complement on the last row of T): D'/D is the sum of
  /// 1 / (s - nu) over the open-loop poles nu plus f'/f. Two banded solves instead of a dense
  /// (n + nc + 1)-square LU with n + nc + 1 right-hand sides: O(n + poles) per step, not O(n^3).
  cplx factored_newton_step(cplx s) const {
    for (Eigen::Index i = 0; i < open_loop->size(); ++i)
      if (s == (*open_loop)[i]) s += 1e-12 * std::max(unit, std::abs(s));  // Newton started on a pole
    const auto [g, gp] = loop_transfer_and_derivative(s);
    const cplx ed = std::exp(-s * tau);
    const cplx f = 1.0 - ed * g, fp = tau * ed * g - ed * gp;
    cplx ld = fp / f;
    for (Eigen::Index i = 0; i < open_loop->size(); ++i) ld += 1.0 / (s - (*open_loop)[i]);
    if (!std::isfinite(ld.real()) || !std::isfinite(ld.imag()) || ld == cplx(0.0)) return 0.0;
    return 1.0 / ld;
  }

  void build(cplx s, MatC& T, MatC* dT) const {
    const int m = n + nc + 1;
    T.setZero(m, m);
    const cplx ed = std::exp(-s * tau);
    T.topLeftCorner(n, n) = (p.M.cast<cplx>() * s + p.C.cast<cplx>()) * s + p.K.cast<cplx>();
    T.block(0, m - 1, n, 1) = -p.b.cast<cplx>();
    const auto Dx = law.Dz.segment(0, n), Dv = law.Dz.segment(n, n), Da = law.Dz.segment(2 * n, n);
    Eigen::RowVectorXcd DzZ = Dx.cast<cplx>() + s * Dv.cast<cplx>() + s * s * Da.cast<cplx>();
    T.block(m - 1, 0, 1, n) = -ed * DzZ;
    T(m - 1, m - 1) = 1.0;
    if (nc > 0) {
      const auto Bx = law.Bz.leftCols(n), Bv = law.Bz.middleCols(n, n), Ba = law.Bz.rightCols(n);
      T.block(n, 0, nc, n) = -(Bx.cast<cplx>() + s * Bv.cast<cplx>() + s * s * Ba.cast<cplx>());
      T.block(n, n, nc, nc) = s * MatC::Identity(nc, nc) - law.A.cast<cplx>();
      T.block(m - 1, n, 1, nc) = -ed * law.C.cast<cplx>();
    }
    if (!dT) return;
    dT->setZero(m, m);
    dT->topLeftCorner(n, n) = 2.0 * s * p.M.cast<cplx>() + p.C.cast<cplx>();
    Eigen::RowVectorXcd dDzZ = Dv.cast<cplx>() + 2.0 * s * Da.cast<cplx>();
    dT->block(m - 1, 0, 1, n) = tau * ed * DzZ - ed * dDzZ;
    if (nc > 0) {
      const auto Bv = law.Bz.middleCols(n, n), Ba = law.Bz.rightCols(n);
      dT->block(n, 0, nc, n) = -(Bv.cast<cplx>() + 2.0 * s * Ba.cast<cplx>());
      dT->block(n, n, nc, nc) = MatC::Identity(nc, nc);
      dT->block(m - 1, n, 1, nc) = tau * ed * law.C.cast<cplx>();
    }
  }

  /// Newton correction D / D' at s (0 when T(s) is exactly singular).
  cplx newton_step(cplx s, MatC& T, MatC& dT) const {
    if (modal_newton) return modal_newton->step(s);
    if (tri) return factored_newton_step(s);
    build(s, T, &dT);
    Eigen::PartialPivLU<MatC> lu(T);
    const MatC X = lu.solve(dT);
    const cplx tr = X.trace();
    if (!std::isfinite(tr.real()) || !std::isfinite(tr.imag()) || tr == cplx(0.0)) return 0.0;
    return 1.0 / tr;
  }

  /// v / w of the open loop at s: T(s) = (Dz Z + Cc (sI - A)^-1 Bz Z) Q^-1 b = -L(s) e^{s tau}.
  cplx loop_transfer(cplx s) const {
    Eigen::VectorXcd x = solve_q(s, p.b.cast<cplx>());
    Eigen::VectorXcd z(3 * n);
    z << x, s * x, s * s * x;
    cplx v = law.Dz.cast<cplx>().dot(z);
    if (nc > 0) {
      MatC S = s * MatC::Identity(nc, nc) - law.A.cast<cplx>();
      Eigen::VectorXcd xc = S.partialPivLu().solve(law.Bz.cast<cplx>() * z);
      v += (law.C.cast<cplx>() * xc)(0);
    }
    return v;
  }
};

bool finite(cplx z) { return std::isfinite(z.real()) && std::isfinite(z.imag()); }

}  // namespace

CharacteristicValue characteristic_function(const MatrixPlantData& plant, const ControllerStateSpace& lagged_law,
                                            double delay, cplx s) {
  const int n = static_cast<int>(plant.M.rows());
  check_time_law(lagged_law, n);
  const ControllerStateSpace law = lag_as_state(lagged_law);  // (a plain law: its own copy)
  CharacteristicMatrix cm{plant, law, delay, n, static_cast<int>(law.A.rows())};
  MatC T, dT;
  cm.build(s, T, &dT);
  Eigen::PartialPivLU<MatC> lu(T);
  CharacteristicValue out;
  out.value = lu.determinant();
  out.log_derivative = lu.solve(dT).trace();
  return out;
}

namespace {

/// Above this many DOFs a tridiagonal (modal) plant gets its starting points from a reduced
/// modal model and its open-loop poles instead of the dense (2n + nc + P) discretisation.
constexpr int kDenseStartDofs = 40;
/// Modes kept in the reduced model (those whose term of the loop peaks highest): at most
/// kDenseStartDofs, so that the reduced loop takes the dense path.
constexpr int kReducedModes = kDenseStartDofs;

/// Starting points for a large modal plant (the chain). The closed-loop roots are (a) the ones
/// the loop moves far from the open loop, where |T(jw)| is not small, and (b) those next to each
/// open-loop pole. (a): the roots of the reduced loop on the kReducedModes modes whose own term of
/// the loop peaks highest (|c_k beta_k| / (d_k w_k); dense discretisation, small), (b): every
/// open-loop pole; Newton on the exact characteristic function then polishes all of them.
Eigen::VectorXcd modal_starting_points(const MatrixPlantData& plant, const ControllerStateSpace& law, double tau,
                                       const ModalForm& modes, const CharacteristicMatrix& cm,
                                       const RootOptions& options) {
  const int n = modes.size();
  std::vector<std::pair<double, int>> rank;
  for (int k = 0; k < n; ++k) rank.push_back({-cm.modal_newton->mode_peak(k), k});
  const int m = std::min(n, kReducedModes);
  std::partial_sort(rank.begin(), rank.begin() + m, rank.end());
  Eigen::MatrixXd phi(plant.M.rows(), m);
  MatrixPlantData red;
  red.M = Eigen::MatrixXd::Identity(m, m);
  red.C = Eigen::MatrixXd::Zero(m, m);
  red.K = Eigen::MatrixXd::Zero(m, m);
  red.b.resize(m);
  red.l.resize(m);
  for (int j = 0; j < m; ++j) {
    const int k = rank[j].second;
    phi.col(j) = modes.phi.col(k);
    red.C(j, j) = modes.damping[k];
    red.K(j, j) = modes.omega2[k];
    red.b[j] = modes.input[k];
    red.l[j] = modes.output[k];
  }
  // The law on modal coordinates: z = [x; x'; x''] = blkdiag(Phi_S) [q; q'; q''].
  const int N = static_cast<int>(plant.M.rows());
  ControllerStateSpace rl = law;
  rl.Dz.resize(3 * m);
  rl.Bz.resize(law.Bz.rows(), 3 * m);
  for (int part = 0; part < 3; ++part) {
    rl.Dz.segment(part * m, m) = law.Dz.segment(part * N, N) * phi;
    if (law.Bz.rows() > 0) rl.Bz.middleCols(part * m, m) = law.Bz.middleCols(part * N, N) * phi;
  }
  std::vector<cplx> starts;
  try {
    RootOptions ro = options;
    ro.max_roots = std::numeric_limits<int>::max();
    const RootReport r = closed_loop_roots(red, rl, tau, ro);
    starts = r.roots;
  } catch (const Error&) {
    // No reduced root converged: the open-loop poles remain as starting points.
  }
  // (the controller's own poles are in the reduced loop, whose roots near them are among `starts`)
  const std::vector<cplx> plant_poles = modes.poles();
  Eigen::VectorXcd approx(static_cast<Eigen::Index>(starts.size() + plant_poles.size()));
  for (size_t i = 0; i < starts.size(); ++i) approx[static_cast<Eigen::Index>(i)] = starts[i];
  for (size_t i = 0; i < plant_poles.size(); ++i) approx[static_cast<Eigen::Index>(starts.size() + i)] = plant_poles[i];
  return approx;
}

}  // namespace

RootReport closed_loop_roots(const Loop& loop, const Eigen::VectorXd& theta, const RootOptions& options) {
  auto* mp = dynamic_cast<const MatrixPlant*>(&loop.plant());
  if (!mp) throw Error("closed-loop roots need a matrix plant (M, C, K), not measured data");
  loop.check_gains(theta);
  // The characteristic equation does not depend on where the derivative acts (reference path only).
  return closed_loop_roots(mp->data(), loop.controller().time_law(*mp, theta, SetpointWeights{}),
                           loop.delay(), options, mp->modes().get());
}

RootReport closed_loop_roots(const MatrixPlantData& plant, const ControllerStateSpace& law, double tau,
                             const RootOptions& options) {
  return closed_loop_roots(plant, law, tau, options, nullptr);
}

RootReport closed_loop_roots(const MatrixPlantData& plant, const ControllerStateSpace& lagged_law, double tau,
                             const RootOptions& options, const ModalForm* modes) {
  // A lagged law (ControllerStateSpace::lag) as its plain form: the same characteristic equation.
  const ControllerStateSpace law = lag_as_state(lagged_law);
  if (!std::isfinite(tau) || tau < 0) throw Error("closed-loop roots: the delay must be a finite number >= 0");
  if (options.max_roots < 1) throw Error("closed-loop roots: max_roots must be >= 1");
  if (options.collocation_points < 0) throw Error("closed-loop roots: collocation_points must be >= 0");
  const int n = static_cast<int>(plant.M.rows());
  check_time_law(law, n);
  const int nc = static_cast<int>(law.A.rows());
  CharacteristicMatrix cm{plant, law, tau, n, nc};
  cm.tri = tridiagonal_proportional(plant);
  // Large modal plants (the chain): nothing of size 2n is formed densely (no M^-1, no eig F).
  std::shared_ptr<const ModalForm> own_modes;
  const bool modal = cm.tri && n > kDenseStartDofs;
  if (modal && !modes) {
    own_modes = tridiagonal_modes(plant, *cm.tri);
    modes = own_modes.get();
  }
  std::optional<AugmentedLoop> al;
  if (!modal) al = augment(plant, law);  // validates the law, needs invertible M
  std::optional<ModalNewton> modal_newton;
  if (modal) {
    modal_newton.emplace(*modes, law, tau);
    cm.modal_newton = &*modal_newton;
  }
  const int N = 2 * n + nc;
  RootReport rep;
  // J = Dz_acc M^-1 b, the neutral coefficient (M is diagonal for the modal path).
  const double J = al ? al->J : law.Dz.segment(2 * n, n).dot(plant.b.cwiseQuotient(plant.M.diagonal()));
  rep.high_frequency_gain = std::abs(J);
  if (tau > 0 && J != 0.0) rep.essential_abscissa = std::log(std::abs(J)) / tau;

  // ---- approximate roots ----
  Eigen::VectorXcd approx;
  Eigen::VectorXcd open_loop;
  if (modal) {
    // eig F = the plant's poles and the controller's (F is block triangular).
    const std::vector<cplx> pp = modes->poles();
    const Eigen::VectorXcd pc = nc > 0 ? Eigen::VectorXcd(law.A.eigenvalues()) : Eigen::VectorXcd();
    open_loop.resize(static_cast<Eigen::Index>(pp.size()) + nc);
    for (size_t i = 0; i < pp.size(); ++i) open_loop[static_cast<Eigen::Index>(i)] = pp[i];
    open_loop.tail(nc) = pc;
  } else if (N > 0) {
    open_loop = detail::balanced(al->F).eigenvalues();
  }
  const double omega_F = N > 0 ? open_loop.cwiseAbs().maxCoeff() : 0.0;
  // Frequency unit of the loop (1 rad/s, or its largest scale when everything is slower): the
  // tolerances below written relative to max(unit, |s|) are then relative at any scale.
  const double fastest = std::max(omega_F, tau > 0 ? 1.0 / tau : 0.0);
  const double unit = fastest > 0 ? std::min(1.0, fastest) : 1.0;
  cm.open_loop = &open_loop;
  cm.unit = unit;
  double omega_lo = tau > 0 ? 1.0 / tau : omega_F;
  for (Eigen::Index i = 0; i < open_loop.size(); ++i)
    if (std::abs(open_loop[i]) > 1e-9 * std::max(unit, omega_F)) omega_lo = std::min(omega_lo, std::abs(open_loop[i]));
  if (tau == 0.0) {
    if (std::abs(1.0 - J) < 1e-12)
      throw Error("closed-loop roots: improper closed loop without delay (1 - J = 0, J = high-frequency gain)");
    rep.resolved_frequency = std::numeric_limits<double>::max();
    if (modal) {
      approx = modal_starting_points(plant, law, tau, *modes, cm, options);
    } else {
      const Eigen::MatrixXd Fcl = al->F + al->G * al->H / (1.0 - al->J);
      if (!Fcl.allFinite())
        throw Error("closed-loop roots: the closed-loop matrix has non-finite entries (gains beyond double precision's range)");
      approx = detail::balanced(Fcl).eigenvalues();
    }
  } else {
    // Frequency range holding the roots of interest: a root s satisfies e^{s tau} = T(s), so
    // Re s >= sigma needs |T(s)| >= e^{sigma tau}. Scan |T(jw)| and take the largest w where it
    // exceeds a threshold well below 1 (roots with Re s >~ -1.4 / tau), plus the plant modes.
    const double absJ = std::abs(J);
    const double thr = absJ < 0.25 ? 0.25 : (absJ < 1.0 ? 0.5 * (1.0 + absJ) : 2.0);
    double omega = std::max(omega_F, 4.0 / tau);
    const double w_ref = std::max(omega_F, 1.0 / tau);
    // Scan every scale of the loop: three decades below its slowest mode (or 1/tau) to three above
    // its fastest, 40 points per decade, plus each open-loop mode itself (a lightly damped peak).
    std::vector<double> ws;
    const double w_from = std::min(omega_lo, w_ref) * 1e-3, w_to = w_ref * 1e3;
    // (a scale beyond double precision, e.g. a time constant near the smallest double, would make
    // the scan endless: refused, not allocated until memory runs out)
    if (!(w_from > 0.0) || !std::isfinite(w_to))
      throw Error("closed-loop roots: the loop's frequency scales (up to " + detail::short_number(w_ref) +
                  " rad/s) are beyond double precision's range");
    for (double w = w_from; w <= w_to * 1.0000001; w *= std::pow(10.0, 1.0 / 40.0)) ws.push_back(w);
    // (each visit is a dense solve: only the 64 most lightly damped modes, the ones whose peak
    // the log grid can step over)
    std::vector<std::pair<double, double>> light;  // (damping ratio, frequency)
    for (Eigen::Index i = 0; i < open_loop.size(); ++i)
      if (open_loop[i].imag() > 0) light.push_back({-open_loop[i].real() / std::abs(open_loop[i]), open_loop[i].imag()});
    std::sort(light.begin(), light.end());
    for (size_t i = 0; i < light.size() && i < 64; ++i) ws.push_back(light[i].second);
    double omega_loop = 0.0;  // highest frequency where |T(jw)| is not small
    for (double w : ws) {
      const cplx t = cm.loop_transfer(cplx(0.0, w));
      if (!finite(t) || std::abs(t) >= thr) omega_loop = std::max(omega_loop, w);
    }
    omega = std::max(omega, omega_loop);
    int P = options.collocation_points;
    constexpr int kMaxCollocation = 400;
    const double wanted = std::ceil(0.75 * omega * tau) + 24;
    if (P == 0) P = static_cast<int>(std::clamp(wanted, 24.0, static_cast<double>(kMaxCollocation)));
    rep.collocation_points = P;
    // What the discretisation resolves (not what was wanted): roots with |Im s| beyond it may
    // exist unseen, and the report says so.
    rep.resolved_frequency = std::max(4.0 / tau, (P - 24) / (0.75 * tau));
    // (A fast, well-damped open-loop pole, e.g. a derivative filter at -1e6, asks for many points
    // but holds no root near the axis: only the loop's own |T| >= thr band counts here.)
    if (rep.resolved_frequency < omega_loop) rep.unresolved_frequency = omega_loop;
    if (modal) {
      approx = modal_starting_points(plant, law, tau, *modes, cm, options);
    } else {
      Eigen::MatrixXd D = chebyshev_differentiation(P) * (2.0 / tau);
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(N + P, N + P);
      A.topLeftCorner(N, N) = al->F;
      A.block(0, N + P - 1, N, 1) = al->G;
      A.block(N, 0, P, N) = D.block(1, 0, P, 1) * al->H;
      A.block(N, N, P, P) = D.block(1, 1, P, P);
      A.block(N, N + P - 1, P, 1) += D.block(1, 0, P, 1) * al->J;
      // Gains near the double range overflow the generator (inf entries): the QR iteration would
      // then spin without converging for minutes. No root can be computed for such a loop.
      if (!A.allFinite())
        throw Error("closed-loop roots: the discretised loop has non-finite entries (gains beyond double precision's range)");
      Eigen::EigenSolver<Eigen::MatrixXd> es(detail::balanced(A), false);
      if (es.info() != Eigen::Success) throw Error("closed-loop roots: the eigenvalue solver did not converge");
      approx = es.eigenvalues();
      if (rep.unresolved_frequency) {
        // Beyond the resolved band, Newton also starts from every open-loop mode: a closed-loop root
        // next to a fast lightly damped mode is found there even when the discretisation cannot see it.
        const Eigen::Index k = approx.size();
        approx.conservativeResize(k + open_loop.size());
        approx.tail(open_loop.size()) = open_loop;
      }
    }
  }

  // ---- Newton polish on the exact characteristic function ----
  std::vector<cplx> found;
  std::vector<double> resid;
  MatC T, dT;
  const double reach = tau > 0 ? 2.0 * std::max(rep.resolved_frequency, omega_F) + 10.0 / tau
                               : std::numeric_limits<double>::max();
  for (Eigen::Index i = 0; i < approx.size(); ++i) {
    cplx s = approx[i];
    if (s.imag() < -1e-9 * std::max(unit, std::abs(s))) continue;  // conjugate of another
    if (std::abs(s) > reach || !finite(s)) continue;
    double last = std::numeric_limits<double>::infinity();
    bool ok = false;
    for (int it = 0; it < options.max_newton_iterations; ++it) {
      const cplx step = cm.newton_step(s, T, dT);
      if (!finite(step)) break;
      s -= step;
      const double rel = std::abs(step) / std::max(unit, std::abs(s));
      if (!finite(s) || std::abs(s) > 4.0 * reach) break;
      if (rel <= 4e-16 || (rel < 1e-9 && rel >= last)) {  // converged, or stagnating at round-off
        last = std::min(last, rel);
        ok = true;
        break;
      }
      last = rel;
      if (it == options.max_newton_iterations - 1) ok = rel < 1e-7;  // slow (multiple root)
    }
    if (!ok) {
      ++rep.discarded;
      continue;
    }
    if (std::abs(s.imag()) <= 1e-10 * std::max(unit, std::abs(s))) s = cplx(s.real(), 0.0);
    if (s.imag() < 0) s = std::conj(s);
    bool dup = false;
    for (const cplx& f : found) dup = dup || std::abs(f - s) <= 1e-7 * std::max(unit, std::abs(s));
    if (dup) continue;
    found.push_back(s);
    resid.push_back(last);
  }

  // ---- controller modes the loop does not see (non-minimal realisation) are not roots of Delta ----
  if (nc > 0) {
    Eigen::EigenSolver<Eigen::MatrixXd> ea(law.A, true);
    const MatC V = ea.eigenvectors();
    const MatC W = V.inverse();  // rows: left eigenvectors
    const double cn = law.C.norm(), bn = law.Bz.norm();
    for (int k = 0; k < nc; ++k) {
      const cplx mu = ea.eigenvalues()[k];
      const double obs = std::abs((law.C.cast<cplx>() * V.col(k))(0));
      const double ctr = (W.row(k) * law.Bz.cast<cplx>()).norm();
      const bool hidden = obs <= 1e-12 * (cn + 1e-300) * V.col(k).norm() || obs == 0.0 ||
                          ctr <= 1e-12 * (bn + 1e-300) * W.row(k).norm() || ctr == 0.0;
      if (!hidden) continue;
      for (size_t j = 0; j < found.size();) {
        if (std::abs(found[j] - mu) <= 1e-6 * std::max(1.0, std::abs(mu)) ||
            std::abs(found[j] - std::conj(mu)) <= 1e-6 * std::max(1.0, std::abs(mu))) {
          found.erase(found.begin() + static_cast<long>(j));
          resid.erase(resid.begin() + static_cast<long>(j));
          ++rep.discarded;
        } else {
          ++j;
        }
      }
    }
  }
  if (found.empty() && !rep.essential_abscissa)
    throw Error("closed-loop roots: no root converged (the discretisation may need more collocation points)");

  std::vector<size_t> order(found.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return found[a].real() != found[b].real() ? found[a].real() > found[b].real() : found[a].imag() < found[b].imag();
  });
  for (size_t i = 0; i < order.size() && static_cast<int>(rep.roots.size()) < options.max_roots; ++i) {
    const cplx s = found[order[i]];
    rep.roots.push_back(s);
    rep.damping.push_back(std::abs(s) > 0 ? -s.real() / std::abs(s) : 0.0);
    rep.max_relative_residual = std::max(rep.max_relative_residual, resid[order[i]]);
  }
  rep.spectral_abscissa = rep.roots.empty() ? -std::numeric_limits<double>::max() : rep.roots[0].real();
  if (rep.essential_abscissa) rep.spectral_abscissa = std::max(rep.spectral_abscissa, *rep.essential_abscissa);
  // An incomplete search cannot certify stability (unseen roots may lie right of the axis).
  rep.stable = rep.spectral_abscissa < 0.0 && !rep.unresolved_frequency;
  return rep;
}

}  // namespace receptune
