#pragma once
// The plant's own scale, from which the default search boxes are drawn (docs/problem-format.md,
// "Default search boxes"): the static stiffness the actuator sees, the lowest mode frequency and
// the delay. A problem file's [bounds.NAME] always wins over a default box.
#include <optional>
#include <string>

#include <receptune/plant.hpp>

namespace receptune {

struct PlantScale {
  /// 1 / |l H(0) b|: the static stiffness between actuator and sensor (output feedback); at
  /// w_ref instead when H(0) is not finite or vanishes (rigid body, axis poles, measured data
  /// that start above 0). Unset when the plant has no scalar output receptance.
  std::optional<double> output_stiffness;
  /// 1 / max_i |(H(0) b)_i|: the stiffness of the DOF the actuator moves most (state feedback);
  /// same fallback. Unset when H(s) b is not known (measured SISO data).
  std::optional<double> state_stiffness;
  double first_mode = 0.0;  ///< lowest mode frequency (rad/s): |pole| of the slowest open-loop pole, or the data's resonance peak
  double delay = 0.0;       ///< tau (s)
  /// min(first_mode, 1/tau): the frequency scale of a loop limited by its lowest mode or its delay.
  double w_ref = 1.0;
  /// |l M^-1 b| and sum_i |(M^-1 b)_i|: the neutral structures' high-frequency gains per unit
  /// acceleration gain (PIDA's ka, RD's f); unset when M is not known or singular.
  std::optional<double> output_inverse_mass, state_inverse_mass;
  /// One line with the numbers, for `receptune plugins --problem`.
  std::string describe() const;
};

/// The scale of `plant` closed with a delay `delay`. Never throws for a valid plant: missing
/// figures stay unset and a frequency scale of 1 rad/s is used when none can be found.
PlantScale plant_scale(const Plant& plant, double delay);

/// The factor of the default boxes: each gain ranges over +-kBoxDecade times its scale.
inline constexpr double kBoxDecade = 10.0;

}  // namespace receptune
