#pragma once
// Small one-dimensional kernels shared by the grid refinements (loop_grid.cpp: min |1 + L| between
// grid points; closed_loop_gains.cpp: peaks of |T| and |C S|) and the deterministic samplers of
// the box (formulation.cpp: detuning population; loop_grid.cpp: probes of non-linear structures).
// Internal to the framework: not installed.
#include <algorithm>
#include <boost/math/tools/minima.hpp>
#include <cmath>
#include <complex>
#include <limits>
#include <utility>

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

/// Brent's minimum of f(w) over the frequencies [a, b] (0 < a < b), searched in log w: Boost's
/// Brent stops at an absolute tolerance of ~1e-10 as well as a relative one, so in w itself it
/// stopped short for loops at 1e-9 rad/s and below (a minimum of |1 + L| 0.6 % off in w and the
/// achieved Ms wrong in the fourth digit at 1e-12 rad/s). A bracket from w <= 0 is searched in w.
/// Returns (w, f(w)).
template <class F>
std::pair<double, double> brent_min_frequency(F&& f, double a, double b) {
  constexpr int kBits = std::numeric_limits<double>::digits / 2 + 4;
  if (!(a > 0.0)) {  // a bracket from w = 0: linear in w
    const auto r = boost::math::tools::brent_find_minima(f, a, b, kBits);
    return {r.first, r.second};
  }
  auto g = [&](double x) { return f(std::exp(x)); };
  const auto r = boost::math::tools::brent_find_minima(g, std::log(a), std::log(b), kBits);
  return {std::exp(r.first), r.second};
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
