#pragma once
// Small one-dimensional kernels shared by the grid refinements (loop_grid.cpp: min |1 + L| between
// grid points; closed_loop_gains.cpp: peaks of |T| and |C S|) and the deterministic samplers of
// the box (formulation.cpp: detuning population; loop_grid.cpp: probes of non-linear structures).
// Internal to the framework: not installed.
#include <algorithm>
#include <cmath>
#include <complex>

namespace receptune::detail {

/// The cubic through (w[k], v[k]), k = 0..3, evaluated at x (Lagrange form). Used to interpolate
/// L(jw) between grid points without a plant evaluation: error O(h^4) on a smooth curve.
inline std::complex<double> cubic_through(const double* w, const std::complex<double>* v, double x) {
  std::complex<double> acc = 0.0;
  for (int k = 0; k < 4; ++k) {
    double c = 1.0;
    for (int m = 0; m < 4; ++m)
      if (m != k) c *= (x - w[m]) / (w[k] - w[m]);
    acc += c * v[k];
  }
  return acc;
}

/// Golden-section search for the minimum of f over [a, b] (f unimodal there). 40 steps shrink
/// the bracket by 0.618^40 ~ 4e-9 of its width. Returns min f.
template <class F>
double golden_section_min(F&& f, double a, double b) {
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double x1 = b - g * (b - a), x2 = a + g * (b - a), f1 = f(x1), f2 = f(x2);
  for (int it = 0; it < 40; ++it) {
    if (f1 < f2) {
      b = x2; x2 = x1; f2 = f1; x1 = b - g * (b - a); f1 = f(x1);
    } else {
      a = x1; x1 = x2; f1 = f2; x2 = a + g * (b - a); f2 = f(x2);
    }
  }
  return std::min(f1, f2);
}

}  // namespace receptune::detail
