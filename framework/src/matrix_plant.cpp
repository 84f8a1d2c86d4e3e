#include <receptune/matrix_plant.hpp>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "first_order_form.hpp"
#include "modal_form.hpp"
#include "small_solve.hpp"
#include "number_text.hpp"
#include "tridiagonal.hpp"

#include <receptune/error.hpp>

namespace receptune {

namespace {

void require_finite(const Eigen::MatrixXd& A, const char* name) {
  if (!A.allFinite()) throw Error(std::string("plant matrix ") + name + " contains NaN or infinite entries");
}

std::string dims(const Eigen::MatrixXd& A) {
  return std::to_string(A.rows()) + "x" + std::to_string(A.cols());
}

// Entries far from 1 in magnitude make M s^2 + C s + K overflow or lose every digit at the
// frequencies the analysis visits (up to kMaxPlantFrequency): refused, with the remedy.
void check_scale(const MatrixPlantData& d) {
  constexpr double kLargest = 1e100, kSmallest = 1e-100;
  auto check = [&](const Eigen::MatrixXd& A, const char* name) {
    for (Eigen::Index j = 0; j < A.cols(); ++j)
      for (Eigen::Index i = 0; i < A.rows(); ++i) {
        const double a = std::abs(A(i, j));
        if (a > kLargest || (a > 0 && a < kSmallest))
          throw Error(std::string("plant ") + name + " has an entry " + detail::short_number(A(i, j)) +
                      " outside 1e-100..1e100 in magnitude: the analysis would overflow or lose every digit; "
                      "rescale the units");
      }
  };
  check(d.M, "matrix M");
  check(d.C, "matrix C");
  check(d.K, "matrix K");
  check(d.b, "actuator b");
  check(d.l, "sensor l");
}

// det(M s^2 + C s + K) vanishing for every s (M = C = K = 0, or a common null vector) leaves no
// receptance at all: refused instead of analysed as an infinite loop gain.
void check_regular_pencil(const MatrixPlantData& d, double gamma) {
  const Eigen::Index n = d.M.rows();
  if (n > 400) return;  // large models: too costly to test densely here; a singular pencil shows as non-finite H
  int singular = 0;
  for (cplx mu : {cplx(0.37, 0.81), cplx(-0.52, 1.37)}) {
    const cplx s = gamma * mu;
    Eigen::MatrixXcd Q = (d.M.cast<cplx>() * s + d.C.cast<cplx>()) * s + d.K.cast<cplx>();
    const double norm = std::max({d.M.norm() * std::abs(s * s), d.C.norm() * std::abs(s), d.K.norm()});
    Eigen::FullPivLU<Eigen::MatrixXcd> lu(Q);
    lu.setThreshold(1e-13);
    if (norm == 0.0 || lu.rank() < n) ++singular;
  }
  if (singular == 2)
    throw Error("M s^2 + C s + K is singular at every s (e.g. M = C = K = 0): the plant has no receptance");
}

bool is_tridiagonal(const Eigen::MatrixXd& A, bool diagonal_only) {
  const Eigen::Index n = A.rows();
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Index off = i > j ? i - j : j - i;
      if (off > (diagonal_only ? 0 : 1) && A(i, j) != 0.0) return false;
      if (off == 1 && A(i, j) != A(j, i)) return false;
    }
  return true;
}

}  // namespace

// M diagonal positive, K and C symmetric tridiagonal with C = alpha K + beta M (Rayleigh damping,
// the chain) or all three diagonal (decoupled modes): the poles follow from the eigenvalues of a
// symmetric tridiagonal matrix, O(n^2) instead of the O(n^3) QZ of the 2n companion pencil.
std::optional<TridiagonalForm> tridiagonal_proportional(const MatrixPlantData& d) {
  const Eigen::Index n = d.M.rows();
  if (n < 2 || !(d.M.diagonal().array() > 0).all()) return std::nullopt;
  if (!is_tridiagonal(d.M, true) || !is_tridiagonal(d.K, false) || !is_tridiagonal(d.C, false)) return std::nullopt;
  TridiagonalForm t;
  t.m = d.M.diagonal();
  t.c = d.C.diagonal();
  t.k = d.K.diagonal();
  t.c_off = d.C.diagonal(1);
  t.k_off = d.K.diagonal(1);
  const bool decoupled = t.k_off.isZero(0.0) && t.c_off.isZero(0.0);
  if (decoupled) {
    t.decoupled = true;
    return t;
  }
  // alpha from the off-diagonals, beta from the diagonal; both must hold to rounding everywhere.
  Eigen::Index j = 0;
  t.k_off.cwiseAbs().maxCoeff(&j);
  if (t.k_off[j] == 0.0) return std::nullopt;
  t.alpha = t.c_off[j] / t.k_off[j];
  t.beta = (t.c[0] - t.alpha * t.k[0]) / t.m[0];
  const double tol = 1e-12 * (d.C.cwiseAbs().maxCoeff() + 1e-300);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (std::abs(t.c[i] - t.alpha * t.k[i] - t.beta * t.m[i]) > tol) return std::nullopt;
    if (i + 1 < n && std::abs(t.c_off[i] - t.alpha * t.k_off[i]) > tol) return std::nullopt;
  }
  return t;
}

// (M s^2 + C s + K) x = b for tridiagonal M, C, K: Gaussian elimination with partial pivoting
// between adjacent rows (LAPACK zgtsv), O(n).
Eigen::VectorXcd tridiagonal_solve(const TridiagonalForm& t, cplx s, const Eigen::VectorXcd& b) {
  const Eigen::Index n = t.m.size();
  Eigen::VectorXcd d(n), dl(n), du(n), x = b;
  for (Eigen::Index i = 0; i < n; ++i) d[i] = (t.m[i] * s + t.c[i]) * s + t.k[i];
  for (Eigen::Index i = 0; i + 1 < n; ++i) dl[i] = du[i] = t.c_off[i] * s + t.k_off[i];
  auto cabs1 = [](cplx z) { return std::abs(z.real()) + std::abs(z.imag()); };
  for (Eigen::Index k = 0; k + 1 < n; ++k) {
    if (dl[k] == cplx(0.0)) continue;
    if (cabs1(d[k]) >= cabs1(dl[k])) {
      const cplx f = dl[k] / d[k];
      d[k + 1] -= f * du[k];
      x[k + 1] -= f * x[k];
      dl[k] = 0.0;  // from here on dl holds the second superdiagonal
    } else {
      const cplx f = d[k] / dl[k];
      d[k] = dl[k];
      const cplx temp = d[k + 1];
      d[k + 1] = du[k] - f * temp;
      if (k + 2 < n) {
        dl[k] = du[k + 1];
        du[k + 1] = -f * dl[k];
      } else {
        dl[k] = 0.0;
      }
      du[k] = temp;
      const cplx xt = x[k];
      x[k] = x[k + 1];
      x[k + 1] = xt - f * x[k + 1];
    }
  }
  x[n - 1] /= d[n - 1];
  if (n > 1) x[n - 2] = (x[n - 2] - du[n - 2] * x[n - 1]) / d[n - 2];
  for (Eigen::Index i = n - 3; i >= 0; --i) x[i] = (x[i] - du[i] * x[i + 1] - dl[i] * x[i + 2]) / d[i];
  return x;
}


FrequencyScaling quadratic_scaling(const Eigen::MatrixXd& M, const Eigen::MatrixXd& C, const Eigen::MatrixXd& K) {
  // Fan, Lin & Van Dooren (2004): s = gamma mu with gamma = sqrt(|K| / |M|) makes the scaled
  // coefficients gamma^2 delta M, gamma delta C, delta K of comparable norm, so that the pencil's
  // finite eigenvalues are recovered to relative accuracy at any frequency scale (a 1e12 rad/s
  // mode of M = 1e-12, K = 1e12 would otherwise pass for an infinite eigenvalue).
  const double m = M.norm(), c = C.norm(), k = K.norm();
  FrequencyScaling f;
  if (m > 0 && k > 0) f.gamma = std::sqrt(k / m);
  else if (m > 0 && c > 0) f.gamma = c / m;
  else if (c > 0 && k > 0) f.gamma = k / c;
  const double den = k + c * f.gamma + m * f.gamma * f.gamma;
  f.delta = den > 0 ? 3.0 / den : 1.0;
  return f;
}

std::vector<cplx> quadratic_eigenvalues(const Eigen::MatrixXd& M, const Eigen::MatrixXd& C,
                                        const Eigen::MatrixXd& K) {
  // Companion pencil (first companion form) of the scaled problem:
  //   [0 I; -Ks -Cs] v = mu [I 0; 0 Ms] v,  s = gamma mu.
  // QZ handles singular M (infinite eigenvalues have beta = 0 and are dropped).
  const Eigen::Index n = M.rows();
  const FrequencyScaling sc = quadratic_scaling(M, C, K);
  const double g = sc.gamma, d = sc.delta;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * n, 2 * n), B = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  A.topRightCorner(n, n).setIdentity();
  A.bottomLeftCorner(n, n) = -d * K;
  A.bottomRightCorner(n, n) = -(d * g) * C;
  B.topLeftCorner(n, n).setIdentity();
  B.bottomRightCorner(n, n) = (d * g * g) * M;
  Eigen::GeneralizedEigenSolver<Eigen::MatrixXd> ges;
  ges.compute(A, B, false);
  if (ges.info() != Eigen::Success) throw Error("quadratic eigenvalue problem did not converge");
  std::vector<cplx> out;
  const double scale = std::max({1.0, A.cwiseAbs().maxCoeff(), B.cwiseAbs().maxCoeff()});
  for (Eigen::Index i = 0; i < 2 * n; ++i) {
    cplx a = ges.alphas()[i];
    double b = ges.betas()[i];
    if (std::abs(b) <= 1e-13 * scale * std::max(1.0, std::abs(a)) ) continue;  // infinite eigenvalue
    cplx s = g * (a / b);
    if (std::isfinite(s.real()) && std::isfinite(s.imag())) out.push_back(s);
  }
  std::sort(out.begin(), out.end(), [](cplx x, cplx y) {
    return x.real() != y.real() ? x.real() > y.real() : x.imag() > y.imag();
  });
  return out;
}

OpenLoopPoles classify_poles(const std::vector<cplx>& poles, double axis_tol, double frequency_unit) {
  OpenLoopPoles p;
  p.all = poles;
  // Poles within axis_tol * max(unit, |p|) of the axis are ON the axis (undamped / rigid-body
  // modes): they are not counted in P and get an indentation of the Nyquist contour. Multiple
  // roots split by O(sqrt(eps)) under rounding, hence a tolerance well above machine epsilon.
  std::vector<std::pair<double, int>> axis;  // w >= 0, multiplicity
  for (const cplx& s : poles) {
    const double tol = axis_tol * std::max(frequency_unit, std::abs(s));
    if (std::abs(s.real()) <= tol) {
      if (s.imag() < -tol) continue;  // the conjugate is counted on the positive side
      const double w = std::abs(s.imag()) <= tol ? 0.0 : s.imag();
      bool merged = false;
      for (auto& [w0, k] : axis)
        if (std::abs(w0 - w) <= 10 * tol) {
          ++k;
          merged = true;
        }
      if (!merged) axis.emplace_back(w, 1);
    } else if (s.real() > 0) {
      ++p.rhp_count;
    }
    if (s.imag() > tol) {
      p.mode_frequencies.push_back(s.imag());
      p.mode_bandwidths.push_back(std::abs(s.real()));
    }
  }
  std::sort(axis.begin(), axis.end());
  for (auto& [w, k] : axis) {
    p.imaginary_axis.push_back(w);
    // A rigid-body pole at 0 of a real plant shows up once per root; at w > 0 each conjugate
    // pair was counted once above.
    p.imaginary_axis_order.push_back(k);
  }
  return p;
}

MatrixPlant::MatrixPlant(MatrixPlantData data) : d_(std::make_shared<const MatrixPlantData>(std::move(data))) {
  const Eigen::Index n = d_->M.rows();
  if (n < 1) throw Error("plant matrix M is empty");
  if (d_->M.cols() != n) throw Error("plant matrix M is " + dims(d_->M) + ", expected square");
  if (d_->C.rows() != n || d_->C.cols() != n)
    throw Error("plant matrix C is " + dims(d_->C) + ", expected " + dims(d_->M));
  if (d_->K.rows() != n || d_->K.cols() != n)
    throw Error("plant matrix K is " + dims(d_->K) + ", expected " + dims(d_->M));
  if (d_->b.size() != n)
    throw Error("actuator b has " + std::to_string(d_->b.size()) + " entries, expected " + std::to_string(n));
  if (d_->l.size() != n)
    throw Error("sensor l has " + std::to_string(d_->l.size()) + " entries, expected " + std::to_string(n));
  require_finite(d_->M, "M");
  require_finite(d_->C, "C");
  require_finite(d_->K, "K");
  require_finite(d_->b, "b");
  require_finite(d_->l, "l");
  if (d_->b.isZero()) throw Error("actuator b is zero: the controller cannot act on the plant");
  if (d_->l.isZero()) throw Error("sensor l is zero: there is no measurement to feed back");
  check_scale(*d_);
  const FrequencyScaling sc = quadratic_scaling(d_->M, d_->C, d_->K);
  check_regular_pencil(*d_, sc.gamma);
  frequency_unit_ = std::min(1.0, sc.gamma);

  tridiagonal_ = tridiagonal_proportional(*d_);
  // The chain and other tridiagonal structures: the poles mode by mode (symmetric tridiagonal
  // eigenproblem, O(n^2)) instead of the O(n^3) QZ of the 2n companion pencil.
  if (tridiagonal_) modes_ = tridiagonal_modes(*d_, *tridiagonal_);
  poles_ = classify_poles(modes_ ? modes_->poles() : quadratic_eigenvalues(d_->M, d_->C, d_->K), 1e-7, frequency_unit_);
  for (const cplx& p : poles_.all)
    if (std::abs(p) > kMaxPlantFrequency)
      throw Error("open-loop pole at |s| = " + detail::short_number(std::abs(p)) + " rad/s is beyond " +
                  detail::short_number(kMaxPlantFrequency) +
                  " rad/s, where the analysis no longer resolves the loop: rescale the units of M, C, K");
  if (tridiagonal_) {
    // The chain and other tridiagonal structures: H(s) b by a banded solve, O(n) per frequency.
    minv_b_ = d_->b.cwiseQuotient(d_->M.diagonal());
    // l H(s) b by the modal sum, O(n) per frequency and vectorised, kept only if it reproduces
    // the banded solve to 1e-10 at the modes (40 of them, spread) and between them, as the dense
    // plants' modal expansion below.
    double worst = 0.0;
    const int nm = modes_->size();
    for (int k = 0; k < nm; k += std::max(1, nm / 40))
      for (double shift : {0.0, 0.5}) {
        const cplx s(0.0, std::sqrt(std::max(0.0, modes_->omega2[k])) * (1.0 + shift * 1e-2) + shift);
        const cplx ref = d_->l.cast<cplx>().dot(tridiagonal_solve(*tridiagonal_, s, d_->b.cast<cplx>()));
        worst = std::max(worst, std::abs(modes_->output_receptance(s) - ref) / std::max(std::abs(ref), 1e-300));
      }
    use_modes_ = worst <= 1e-10;
    return;
  }

  Eigen::FullPivLU<Eigen::MatrixXd> lu(d_->M);
  if (!lu.isInvertible()) return;
  minv_b_ = lu.solve(d_->b);
  if (n <= 6) return;
  // Frequency responses of large plants: reduce the first-order form once to Hessenberg form, so
  // that each (s I - A)^-1 B costs O(n^2) instead of O(n^3) (Laub 1981).
  Eigen::MatrixXd A;
  Eigen::VectorXd B;
  // Balanced by the geometric mean of the plant's lowest and highest |pole| (first_order_form.hpp).
  double radius = 0.0, lowest = std::numeric_limits<double>::infinity();
  for (const cplx& p : poles_.all) {
    radius = std::max(radius, std::abs(p));
    if (std::abs(p) > 0.0) lowest = std::min(lowest, std::abs(p));
  }
  const double omega0 = std::isfinite(lowest) && radius > 0.0 ? std::sqrt(lowest * radius) : 1.0;
  first_order_realisation(d_->M, d_->C, d_->K, d_->b, omega0, A, B);
  hessenberg_ = hessenberg_form(A, B, radius);
  // Faster still, when the modes are well conditioned: the modal expansion, O(n) per evaluation
  // of l H b, kept only if it reproduces the Hessenberg solve everywhere the analysis looks.
  dense_modes_ = dense_modes(A, B, d_->l);
  if (dense_modes_ && expansion_error(*dense_modes_) > 1e-10) dense_modes_.reset();
}

// The largest relative error of the modal expansion against the solve (l H b, and H b in the
// max norm) at the modes (40 of them, spread), just beside them, and on every decade from 1e-4 of
// the lowest mode to 1e15 above the spectral radius: beyond the top of the analysis' magnitude
// scan (1e9 x the highest feature) and the neutral limit it evaluates (1e6 x the band's top).
double MatrixPlant::expansion_error(const DenseModes& modes) const {
  std::vector<cplx> pts{cplx(0.0)};
  const Eigen::Index m = modes.lambda.size();
  double lowest = frequency_unit_;
  for (Eigen::Index i = 0; i < m; i += std::max<Eigen::Index>(1, m / 40))
    for (double shift : {0.0, 0.5}) pts.push_back(cplx(0.0, std::abs(modes.lambda[i].imag()) * (1.0 + shift * 1e-2) + shift));
  for (Eigen::Index i = 0; i < m; ++i)
    if (std::abs(modes.lambda[i]) > 0) lowest = std::min(lowest, std::abs(modes.lambda[i]));
  for (double w = 1e-4 * lowest; w <= 1e15 * std::max(1.0, modes.radius); w *= 10.0) pts.push_back(cplx(0.0, w));
  double worst = 0.0;
  for (const cplx& s : pts) {
    const Eigen::VectorXcd ref = solve_column(s);
    const cplx ref_out = d_->l.cast<cplx>().dot(ref);
    if (!ref.allFinite() || ref_out == cplx(0.0)) continue;  // at a pole (s = 0 of a rigid body)
    worst = std::max(worst, std::abs(modes.output(s) - ref_out) / std::abs(ref_out));
    worst = std::max(worst, (modes.column(s) - ref).cwiseAbs().maxCoeff() / ref.cwiseAbs().maxCoeff());
  }
  return worst;
}

Eigen::VectorXcd MatrixPlant::solve_column(cplx s) const {
  if (hessenberg_) return hessenberg_->column(s);
  const Eigen::Index n = dofs();
  if (n <= kSmallDofs) {
    SmallVector x;
    small_solve(d_->M, d_->C, d_->K, d_->b, s, x);
    return x;
  }
  Eigen::MatrixXcd D = d_->M.cast<cplx>() * (s * s) + d_->C.cast<cplx>() * s + d_->K.cast<cplx>();
  return D.partialPivLu().solve(d_->b.cast<cplx>());
}

Eigen::VectorXcd MatrixPlant::receptance_column(cplx s) const {
  if (tridiagonal_) return tridiagonal_solve(*tridiagonal_, s, d_->b.cast<cplx>());
  if (dense_modes_) return dense_modes_->column(s);
  return solve_column(s);
}

cplx MatrixPlant::output_receptance(cplx s) const {
  if (use_modes_) return modes_->output_receptance(s);
  if (dense_modes_) return dense_modes_->output(s);
  if (!tridiagonal_ && !hessenberg_ && dofs() <= kSmallDofs) {
    SmallVector x;
    small_solve(d_->M, d_->C, d_->K, d_->b, s, x);
    return d_->l.cast<cplx>().dot(x);
  }
  return d_->l.cast<cplx>().dot(receptance_column(s));  // dot conjugates the first argument; l is real
}

const char* MatrixPlant::receptance_method() const {
  if (use_modes_) return "chain modes";
  if (tridiagonal_) return "banded";
  if (dense_modes_) return "modal";
  return hessenberg_ ? "hessenberg" : "lu";
}

std::string MatrixPlant::describe() const {
  std::ostringstream os;
  os << dofs() << "-DOF matrix plant, " << poles_.all.size() << " finite open-loop poles, P = "
     << poles_.rhp_count;
  if (!poles_.imaginary_axis.empty()) {
    os << ", poles on the imaginary axis at w =";
    for (double w : poles_.imaginary_axis) os << " " << w;
  }
  return os.str();
}

}  // namespace receptune
