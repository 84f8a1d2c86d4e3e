#include "modal_form.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numeric>

#include <receptune/error.hpp>

// LAPACK's dstemr (eigenpairs of a symmetric tridiagonal matrix by multiple relatively robust
// representations, Dhillon & Parlett, O(n^2) for all of them), linked into libreceptune
// (framework/CMakeLists.txt).
extern "C" void dstemr_(const char* jobz, const char* range, const int* n, double* d, double* e, const double* vl,
                        const double* vu, const int* il, const int* iu, int* m, double* w, double* z,
                        const int* ldz, const int* nzc, int* isuppz, int* tryrac, double* work, const int* lwork,
                        int* iwork, const int* liwork, int* info);

#ifdef RECEPTUNE_LAPACK_STATIC
// LAPACK's error handler for the static routines (hidden: the shared LAPACK of another library
// keeps its own). The reference xerbla prints and stops through the Fortran run-time; its only
// caller here sets info < 0 before the call and returns after it, and symmetric_tridiagonal_eigen
// reports a non-zero info as an error, so nothing is lost by returning.
extern "C" __attribute__((visibility("hidden"))) void xerbla_(const char*, const int*, std::size_t) {}
#endif

namespace receptune {

namespace {

// The two roots of mu^2 + c mu + k = 0, without cancellation.
void monic_quadratic_roots(double c, double k, std::vector<cplx>& out) {
  const double disc = c * c - 4.0 * k;
  if (disc < 0) {
    const double im = 0.5 * std::sqrt(-disc);
    out.push_back(cplx(-0.5 * c, im));
    out.push_back(cplx(-0.5 * c, -im));
    return;
  }
  const double q = -0.5 * (c + (c >= 0 ? 1.0 : -1.0) * std::sqrt(disc));
  out.push_back(q);
  out.push_back(q != 0.0 ? k / q : 0.0);
}

// Eigenpairs of the symmetric tridiagonal matrix (diag, sub): eigenvalues ascending in w, unit
// eigenvectors in the columns of z.
void symmetric_tridiagonal_eigen(const Eigen::VectorXd& diag, const Eigen::VectorXd& sub, Eigen::VectorXd& w,
                                 Eigen::MatrixXd& z) {
  const int n = static_cast<int>(diag.size());
  Eigen::VectorXd d = diag, e = Eigen::VectorXd::Zero(n);
  e.head(n - 1) = sub;
  w.resize(n);
  z.resize(n, n);
  std::vector<int> isuppz(2 * static_cast<size_t>(n));
  int m = 0, info = 0, tryrac = 1, lwork = -1, liwork = -1, iwork_query = 0;
  const int ldz = n, nzc = n, il = 0, iu = 0;
  const double vl = 0.0, vu = 0.0;
  double work_query = 0.0;
  dstemr_("V", "A", &n, d.data(), e.data(), &vl, &vu, &il, &iu, &m, w.data(), z.data(), &ldz, &nzc,
          isuppz.data(), &tryrac, &work_query, &lwork, &iwork_query, &liwork, &info);
  if (info != 0) throw Error("modal decomposition: LAPACK dstemr workspace query failed (info " + std::to_string(info) + ")");
  lwork = static_cast<int>(work_query);
  liwork = iwork_query;
  std::vector<double> work(static_cast<size_t>(std::max(lwork, 1)));
  std::vector<int> iwork(static_cast<size_t>(std::max(liwork, 1)));
  dstemr_("V", "A", &n, d.data(), e.data(), &vl, &vu, &il, &iu, &m, w.data(), z.data(), &ldz, &nzc,
          isuppz.data(), &tryrac, work.data(), &lwork, iwork.data(), &liwork, &info);
  if (info != 0 || m != n)
    throw Error("modal decomposition: the tridiagonal eigenvalue problem did not converge (LAPACK dstemr info " +
                std::to_string(info) + ")");
}

}  // namespace

std::vector<cplx> ModalForm::poles() const {
  std::vector<cplx> out;
  out.reserve(2 * static_cast<size_t>(size()));
  for (int k = 0; k < size(); ++k) monic_quadratic_roots(damping[k], omega2[k], out);
  std::sort(out.begin(), out.end(), [](cplx x, cplx y) {
    return x.real() != y.real() ? x.real() > y.real() : x.imag() > y.imag();
  });
  return out;
}

cplx ModalForm::output_receptance(cplx s) const {
  // r_k / (s^2 + d_k s + w_k^2) = r_k conj(den) / |den|^2, in real arithmetic (vectorised).
  const double sr = s.real(), si = s.imag(), re0 = sr * sr - si * si, im0 = 2.0 * sr * si;
  const double* w2 = omega2.data();
  const double* dk = damping.data();
  const double* bi = input.data();
  const double* co = output.data();
  double acc_re = 0.0, acc_im = 0.0;
  const int n = size();
#pragma omp simd reduction(+ : acc_re, acc_im)
  for (int k = 0; k < n; ++k) {
    const double dr = re0 + dk[k] * sr + w2[k], di = im0 + dk[k] * si;
    const double f = co[k] * bi[k] / (dr * dr + di * di);
    acc_re += f * dr;
    acc_im -= f * di;
  }
  return {acc_re, acc_im};
}

std::shared_ptr<const ModalForm> tridiagonal_modes(const MatrixPlantData& d, const TridiagonalForm& t) {
  const Eigen::Index n = t.m.size();
  auto f = std::make_shared<ModalForm>();
  const Eigen::VectorXd sm = t.m.cwiseSqrt();
  if (t.decoupled) {
    // Every DOF is its own mode: phi_k = e_i / sqrt(m_i), ascending omega^2.
    Eigen::VectorXd w2 = t.k.cwiseQuotient(t.m);
    std::vector<Eigen::Index> order(static_cast<size_t>(n));
    std::iota(order.begin(), order.end(), Eigen::Index(0));
    std::stable_sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) { return w2[a] < w2[b]; });
    f->omega2.resize(n);
    f->damping.resize(n);
    f->phi = Eigen::MatrixXd::Zero(n, n);
    for (Eigen::Index k = 0; k < n; ++k) {
      const Eigen::Index i = order[static_cast<size_t>(k)];
      f->omega2[k] = w2[i];
      f->damping[k] = t.c[i] / t.m[i];
      f->phi(i, k) = 1.0 / sm[i];
    }
  } else {
    // M^-1/2 K M^-1/2 u = omega^2 u, phi = M^-1/2 u; C = alpha K + beta M gives d = alpha w^2 + beta.
    const Eigen::VectorXd diag = t.k.cwiseQuotient(t.m);
    Eigen::VectorXd sub(n - 1);
    for (Eigen::Index i = 0; i + 1 < n; ++i) sub[i] = t.k_off[i] / (sm[i] * sm[i + 1]);
    symmetric_tridiagonal_eigen(diag, sub, f->omega2, f->phi);
    f->damping = (t.alpha * f->omega2.array() + t.beta).matrix();
    f->phi.array().colwise() /= sm.array();
  }
  f->input = f->phi.transpose() * d.b;
  f->output = f->phi.transpose() * d.l;
  if (!f->phi.allFinite() || !f->omega2.allFinite())
    throw Error("modal decomposition: non-finite mode shapes (the plant's scale is beyond double precision)");
  return f;
}

}  // namespace receptune
