#pragma once
// Space-filling samples of the box, for optimizers and the framework (part of the installed
// optimizer SDK, receptune/sdk.hpp): Halton points (optionally with a Cranley-Patterson shift,
// so that a seed gives another sample of the same quality) and Latin hypercube samples.
#include <cmath>
#include <cstddef>
#include <numeric>
#include <vector>

#include <Eigen/Dense>
#include <receptune/sdk/random.hpp>

namespace receptune::sdk {

/// Element `index` (>= 1) of the van der Corput sequence in `base`: the k-th coordinate of a
/// Halton point uses the k-th prime. Deterministic, low-discrepancy coverage of [0, 1).
inline double van_der_corput(long index, int base) {
  double f = 1.0, r = 0.0;
  for (long n = index; n > 0; n /= base) {
    f /= base;
    r += f * static_cast<double>(n % base);
  }
  return r;
}

/// The first 20 primes: Halton bases for up to 20 coordinates (cycled beyond).
inline int halton_base(int coordinate) {
  static const int primes[] = {2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71};
  return primes[coordinate % 20];
}

/// Halton point `index` (>= 1) in [lower, upper]; `shift` (empty, or one value in [0, 1) per
/// coordinate) is added modulo 1 before scaling (a Cranley-Patterson rotation).
inline Eigen::VectorXd halton_point(long index, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                                    const Eigen::VectorXd& shift = Eigen::VectorXd()) {
  Eigen::VectorXd x(lower.size());
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    double u = van_der_corput(index, halton_base(static_cast<int>(k)));
    if (shift.size() == x.size()) {
      u += shift[k];
      u -= std::floor(u);  // (u + shift) mod 1
    }
    x[k] = lower[k] + u * (upper[k] - lower[k]);
  }
  return x;
}

/// `count` points of a Latin hypercube sample of [lower, upper] (McKay, Beckman & Conover 1979):
/// in every coordinate each of the `count` equal slices holds exactly one point, at a uniform
/// position inside it; the slices are paired across coordinates by random permutations.
inline std::vector<Eigen::VectorXd> latin_hypercube(int count, const Eigen::VectorXd& lower,
                                                    const Eigen::VectorXd& upper, Random& random) {
  std::vector<Eigen::VectorXd> points(static_cast<std::size_t>(std::max(0, count)), Eigen::VectorXd(lower.size()));
  std::vector<int> slice(points.size());
  for (Eigen::Index k = 0; k < lower.size(); ++k) {
    std::iota(slice.begin(), slice.end(), 0);
    for (std::size_t i = slice.size(); i > 1; --i) std::swap(slice[i - 1], slice[random.index(i)]);  // Fisher-Yates
    for (std::size_t i = 0; i < points.size(); ++i) {
      const double u = (slice[i] + random.uniform()) / static_cast<double>(points.size());
      points[i][k] = lower[k] + u * (upper[k] - lower[k]);
    }
  }
  return points;
}

}  // namespace receptune::sdk
