#include <receptune/plant_scale.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace receptune {

namespace {

// 1 / |g| when finite and positive, else unset.
std::optional<double> inverse(double g) {
  if (!std::isfinite(g) || !(g > 0.0)) return std::nullopt;
  const double k = 1.0 / g;
  if (!std::isfinite(k)) return std::nullopt;
  return k;
}

double max_abs(const Eigen::VectorXcd& v) {
  double m = 0.0;
  for (Eigen::Index i = 0; i < v.size(); ++i) m = std::max(m, std::abs(v[i]));
  return v.size() > 0 && v.allFinite() ? m : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

PlantScale plant_scale(const Plant& plant, double delay) {
  PlantScale s;
  s.delay = delay;
  // Lowest mode: the slowest open-loop pole (matrix plants), else the data's resonance peak.
  const OpenLoopPoles& poles = plant.poles();
  double w1 = std::numeric_limits<double>::infinity();
  for (const cplx& p : poles.all)
    if (std::abs(p) > 1e-9) w1 = std::min(w1, std::abs(p));
  if (!std::isfinite(w1) && std::isfinite(plant.max_frequency())) {
    // Measured data: the frequency of the largest |l H b| on 200 log-spaced points of the band.
    const double lo = std::max(plant.min_frequency(), 1e-6), hi = plant.max_frequency();
    double peak = -1.0;
    for (int i = 0; i < 200; ++i) {
      const double w = lo * std::pow(hi / lo, i / 199.0);
      double g = 0.0;
      try {
        g = std::abs(plant.output_receptance(cplx(0.0, w)));
      } catch (...) {
        continue;
      }
      if (g > peak) peak = g, w1 = w;
    }
  }
  s.first_mode = std::isfinite(w1) ? w1 : 1.0;
  s.w_ref = delay > 0.0 ? std::min(s.first_mode, 1.0 / delay) : s.first_mode;
  // Static gains; where H(0) is not usable (rigid body, data above 0), at w_ref.
  // Where the static gain is read: s = 0 for matrix plants, the data's lowest frequency for
  // measured ones (quasi-static), w_ref when a pole sits on the axis (rigid body: H(0) infinite).
  double w0 = plant.evaluates_off_axis() ? 0.0 : plant.min_frequency();
  if (!poles.imaginary_axis.empty()) w0 = std::clamp(s.w_ref, plant.min_frequency(), plant.max_frequency());
  auto at = [&](double w, auto&& gain) -> std::optional<double> {
    try {
      return inverse(gain(cplx(0.0, w)));
    } catch (...) {
      return std::nullopt;
    }
  };
  auto output = [&](cplx z) { return std::abs(plant.output_receptance(z)); };
  auto state = [&](cplx z) { return max_abs(plant.receptance_column(z)); };
  // A gain that vanishes there (a zero at s = 0): at w_ref instead.
  const double w1b = std::clamp(s.w_ref, plant.min_frequency(), plant.max_frequency());
  s.output_stiffness = at(w0, output);
  if (!s.output_stiffness) s.output_stiffness = at(w1b, output);
  if (plant.has_state_column()) {
    s.state_stiffness = at(w0, state);
    if (!s.state_stiffness) s.state_stiffness = at(w1b, state);
  }
  auto positive = [](double v) -> std::optional<double> {
    if (std::isfinite(v) && v > 0.0) return v;
    return std::nullopt;
  };
  if (auto mb = plant.inverse_mass_times_b()) {
    if (auto l = plant.sensor()) s.output_inverse_mass = positive(std::abs(l->dot(*mb)));
    s.state_inverse_mass = positive(mb->cwiseAbs().sum());
  }
  return s;
}

std::string PlantScale::describe() const {
  std::ostringstream os;
  os.precision(4);
  os << "lowest mode " << first_mode << " rad/s, delay " << delay << " s, w_ref = " << w_ref << " rad/s";
  if (output_stiffness) os << ", output stiffness 1/|l H b| = " << *output_stiffness;
  if (state_stiffness) os << ", state stiffness 1/max|H b| = " << *state_stiffness;
  if (output_inverse_mass) os << ", |l M^-1 b| = " << *output_inverse_mass;
  if (state_inverse_mass) os << ", sum|M^-1 b| = " << *state_inverse_mass;
  return os.str();
}

}  // namespace receptune
