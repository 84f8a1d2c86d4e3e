#include <receptune/matrix_plant.hpp>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <sstream>

#include <receptune/error.hpp>

namespace receptune {

namespace {

void require_finite(const Eigen::MatrixXd& A, const char* name) {
  if (!A.allFinite()) throw Error(std::string("plant matrix ") + name + " contains NaN or infinite entries");
}

std::string dims(const Eigen::MatrixXd& A) {
  return std::to_string(A.rows()) + "x" + std::to_string(A.cols());
}

}  // namespace

std::vector<cplx> quadratic_eigenvalues(const Eigen::MatrixXd& M, const Eigen::MatrixXd& C,
                                        const Eigen::MatrixXd& K) {
  // Companion pencil (first companion form):  [0 I; -K -C] v = s [I 0; 0 M] v.
  // QZ handles singular M (infinite eigenvalues have beta = 0 and are dropped).
  const Eigen::Index n = M.rows();
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * n, 2 * n), B = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  A.topRightCorner(n, n).setIdentity();
  A.bottomLeftCorner(n, n) = -K;
  A.bottomRightCorner(n, n) = -C;
  B.topLeftCorner(n, n).setIdentity();
  B.bottomRightCorner(n, n) = M;
  Eigen::GeneralizedEigenSolver<Eigen::MatrixXd> ges;
  ges.compute(A, B, false);
  if (ges.info() != Eigen::Success) throw Error("quadratic eigenvalue problem did not converge");
  std::vector<cplx> out;
  const double scale = std::max({1.0, A.cwiseAbs().maxCoeff(), B.cwiseAbs().maxCoeff()});
  for (Eigen::Index i = 0; i < 2 * n; ++i) {
    cplx a = ges.alphas()[i];
    double b = ges.betas()[i];
    if (std::abs(b) <= 1e-13 * scale * std::max(1.0, std::abs(a)) ) continue;  // infinite eigenvalue
    cplx s = a / b;
    if (std::isfinite(s.real()) && std::isfinite(s.imag())) out.push_back(s);
  }
  std::sort(out.begin(), out.end(), [](cplx x, cplx y) {
    return x.real() != y.real() ? x.real() > y.real() : x.imag() > y.imag();
  });
  return out;
}

OpenLoopPoles classify_poles(const std::vector<cplx>& poles, double axis_tol) {
  OpenLoopPoles p;
  p.all = poles;
  // Poles within axis_tol * max(1, |p|) of the axis are ON the axis (undamped / rigid-body
  // modes): they are not counted in P and get an indentation of the Nyquist contour. Multiple
  // roots split by O(sqrt(eps)) under rounding, hence a tolerance well above machine epsilon.
  std::vector<std::pair<double, int>> axis;  // w >= 0, multiplicity
  for (const cplx& s : poles) {
    const double tol = axis_tol * std::max(1.0, std::abs(s));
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

MatrixPlant::MatrixPlant(MatrixPlantData data) : d_(std::move(data)) {
  const Eigen::Index n = d_.M.rows();
  if (n < 1) throw Error("plant matrix M is empty");
  if (d_.M.cols() != n) throw Error("plant matrix M is " + dims(d_.M) + ", expected square");
  if (d_.C.rows() != n || d_.C.cols() != n)
    throw Error("plant matrix C is " + dims(d_.C) + ", expected " + dims(d_.M));
  if (d_.K.rows() != n || d_.K.cols() != n)
    throw Error("plant matrix K is " + dims(d_.K) + ", expected " + dims(d_.M));
  if (d_.b.size() != n)
    throw Error("actuator b has " + std::to_string(d_.b.size()) + " entries, expected " + std::to_string(n));
  if (d_.l.size() != n)
    throw Error("sensor l has " + std::to_string(d_.l.size()) + " entries, expected " + std::to_string(n));
  require_finite(d_.M, "M");
  require_finite(d_.C, "C");
  require_finite(d_.K, "K");
  require_finite(d_.b, "b");
  require_finite(d_.l, "l");
  if (d_.b.isZero()) throw Error("actuator b is zero: the controller cannot act on the plant");

  poles_ = classify_poles(quadratic_eigenvalues(d_.M, d_.C, d_.K), 1e-7);

  Eigen::FullPivLU<Eigen::MatrixXd> lu(d_.M);
  if (lu.isInvertible()) {
    minv_b_ = lu.solve(d_.b);
    // Frequency responses of large plants: reduce the first-order form once to Hessenberg
    // form, so that each (s I - A)^-1 B costs O(n^2) instead of O(n^3) (Laub 1981).
    if (n > 6) {
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * n, 2 * n);
      A.topRightCorner(n, n).setIdentity();
      A.bottomLeftCorner(n, n) = -lu.solve(d_.K);
      A.bottomRightCorner(n, n) = -lu.solve(d_.C);
      Eigen::VectorXd B = Eigen::VectorXd::Zero(2 * n);
      B.tail(n) = *minv_b_;
      Eigen::HessenbergDecomposition<Eigen::MatrixXd> hd(A);
      hess_ = hd.matrixH();
      Q_ = hd.matrixQ();
      qtb_ = Q_.transpose() * B;
      use_hessenberg_ = true;
      // Faster still, when the modes are well conditioned: the modal expansion
      // H(s) b = sum_k v_k beta_k / (s - lambda_k), O(n) per evaluation of l H b. It is only kept
      // if it reproduces the Hessenberg solve to 1e-10 at the modes and between them.
      Eigen::EigenSolver<Eigen::MatrixXd> es(A);
      if (es.info() == Eigen::Success) {
        const Eigen::MatrixXcd V = es.eigenvectors();
        Eigen::PartialPivLU<Eigen::MatrixXcd> vlu(V);
        modal_lambda_ = es.eigenvalues();
        modal_beta_ = vlu.solve(B.cast<cplx>());
        modal_vx_ = V.topRows(n);
        modal_out_ = modal_vx_.transpose() * d_.l.cast<cplx>();
        use_modal_ = modal_beta_.allFinite();
        double worst = 0.0;
        for (int i = 0; i < modal_lambda_.size() && use_modal_; i += std::max<int>(1, static_cast<int>(modal_lambda_.size()) / 40)) {
          for (double shift : {0.0, 0.5}) {
            const cplx s(0.0, std::abs(modal_lambda_[i].imag()) * (1.0 + shift * 1e-2) + shift);
            const cplx ref = d_.l.cast<cplx>().dot(hessenberg_column(s));
            use_modal_ = false;
            const cplx mod = output_receptance(s);
            use_modal_ = true;
            worst = std::max(worst, std::abs(mod - ref) / std::max(std::abs(ref), 1e-300));
          }
        }
        if (worst > 1e-10) use_modal_ = false;
      }
    }
  }
}

Eigen::VectorXcd MatrixPlant::receptance_column(cplx s) const {
  if (use_modal_) return modal_vx_ * (modal_beta_.array() / (s - modal_lambda_.array())).matrix();
  if (use_hessenberg_) return hessenberg_column(s);
  Eigen::MatrixXcd D = d_.M.cast<cplx>() * (s * s) + d_.C.cast<cplx>() * s + d_.K.cast<cplx>();
  return D.partialPivLu().solve(d_.b.cast<cplx>());
}

Eigen::VectorXcd MatrixPlant::hessenberg_column(cplx s) const {
  const Eigen::Index n = dofs();
  {
    // Solve (s I - H) y = Q^T B by Gaussian elimination with pivoting between adjacent rows,
    // then x = [I 0] Q y.
    const Eigen::Index m = 2 * n;
    Eigen::MatrixXcd T = -hess_.cast<cplx>();
    T.diagonal().array() += s;
    Eigen::VectorXcd y = qtb_.cast<cplx>();
    for (Eigen::Index k = 0; k + 1 < m; ++k) {
      if (std::abs(T(k + 1, k)) > std::abs(T(k, k))) {
        T.row(k).segment(k, m - k).swap(T.row(k + 1).segment(k, m - k));
        std::swap(y[k], y[k + 1]);
      }
      if (T(k + 1, k) != cplx(0.0)) {
        const cplx f = T(k + 1, k) / T(k, k);
        T.row(k + 1).segment(k, m - k) -= f * T.row(k).segment(k, m - k);
        y[k + 1] -= f * y[k];
      }
    }
    for (Eigen::Index k = m - 1; k >= 0; --k) {
      cplx acc = y[k];
      for (Eigen::Index j = k + 1; j < m; ++j) acc -= T(k, j) * y[j];
      y[k] = acc / T(k, k);
    }
    return Q_.topRows(n).cast<cplx>() * y;
  }
}

cplx MatrixPlant::output_receptance(cplx s) const {
  if (use_modal_) {
    cplx acc = 0.0;
    for (Eigen::Index k = 0; k < modal_lambda_.size(); ++k) acc += modal_out_[k] * modal_beta_[k] / (s - modal_lambda_[k]);
    return acc;
  }
  return d_.l.cast<cplx>().dot(receptance_column(s));  // dot conjugates the first argument; l is real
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
