#pragma once
// Internal (not installed): e^z for the delay factor e^{-s tau} of the loop (method.md section 2).
// On the imaginary axis (Re z = 0, the Nyquist contour) e^z = cos(Im z) + j sin(Im z): computed
// with one sincos, which is what glibc's cexp computes there (it multiplies by e^{Re z} = 1
// exactly), so the value is the same bit for bit without the call's classification of both parts
// and its exp(0). Off the axis (indentations, roots) and for non-finite parts, std::exp itself.
#include <cmath>
#include <complex>
#include <limits>

namespace receptune::detail {

inline std::complex<double> complex_exp(std::complex<double> z) {
  const double y = z.imag();
  if (z.real() != 0.0 || !std::isfinite(y)) return std::exp(z);
  if (!(std::abs(y) > std::numeric_limits<double>::min())) return {1.0, y};  // as cexp: sin y = y, cos y = 1
  double sin_y = 0.0, cos_y = 0.0;
  ::sincos(y, &sin_y, &cos_y);
  return {cos_y, sin_y};
}

}  // namespace receptune::detail
