#pragma once
// The search box, for optimizers (part of the installed optimizer SDK, receptune/sdk.hpp):
// uniform points, clipping and the bounce-back repair of a coordinate that left the box. The
// gate (Tracker) also clips what it is given, but an optimizer that keeps its own copy of a point
// (a population, a velocity) should keep it inside the box itself, with these.
#include <algorithm>

#include <Eigen/Dense>
#include <receptune/sdk/random.hpp>

namespace receptune::sdk {

/// A point drawn uniformly in [lower, upper] (one uniform() per coordinate, in order).
inline Eigen::VectorXd random_point(Random& random, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) {
  Eigen::VectorXd x(lower.size());
  for (Eigen::Index j = 0; j < x.size(); ++j) x[j] = random.uniform(lower[j], upper[j]);
  return x;
}

/// x with every coordinate clamped into [lower_j, upper_j].
inline void clip_into_box(Eigen::VectorXd& x, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) {
  for (Eigen::Index j = 0; j < x.size(); ++j) x[j] = std::min(std::max(x[j], lower[j]), upper[j]);
}

/// Bounce-back repair (Price, Storn & Lampinen, "Differential Evolution", 2005): a coordinate
/// `value` that left [lower, upper] is replaced by a uniform point between `base` (inside the
/// box) and the bound it crossed; inside values are returned unchanged (no draw).
inline double bounce_back(double value, double base, double lower, double upper, Random& random) {
  if (value >= lower && value <= upper) return value;
  const double bound = value < lower ? lower : upper;
  return base + random.uniform() * (bound - base);
}

}  // namespace receptune::sdk
