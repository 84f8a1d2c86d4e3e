#pragma once
// Exact Nyquist analysis of 1 + L(s) = 0 with the delay kept exact (method.md section 3):
// winding number of 1 + L over the full contour (conjugate symmetry, right indentations around
// every pole on the imaginary axis, closing arc), adaptive frequency grid, the stability verdict
// Z = P - N_ccw = 0 plus the neutral condition |L(j inf)| < 1, the achieved Ms with refined
// minimum distance to -1, every gain margin and phase margin.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <receptune/loop.hpp>

namespace receptune {

struct NyquistOptions {
  /// Successive grid points of 1 + L (and of L where |L| > 1e-2) differ by less than this angle.
  double max_angle_deg = 5.0;
  /// ... and by less than this relative change of magnitude.
  double max_relative_step = 0.05;
  /// Indentation radius around an axis pole at j w0: eps = indentation_radius * max(1, w0).
  double indentation_radius = 1e-7;
  /// For strictly proper loops the grid ends where |L| stays below this for good.
  double tail_level = 1e-3;
  /// Hard cap on the number of grid points on the positive axis (a warning says when it binds).
  int max_points = 400000;
  /// Extra multiplier on the initial density (tests use it to show grid independence).
  double density = 1.0;
  /// Keep the grid and curve in the report (plots); off for speed.
  bool keep_curve = true;
};

/// Measured data give a verdict only where the loop has rolled off at the top of the band,
/// |L(j w_top)| <= kCertifiableTopGain (non-neutral loops); the design search applies the same
/// rule to every candidate (formulation.hpp).
inline constexpr double kCertifiableTopGain = 0.1;

struct NyquistReport {
  bool stable = false;
  /// False when measured data cannot decide: the band stops where |L| > 0.1 (the curve beyond it
  /// is unknown). `stable` is then false too and `reason` says why ("not certified").
  bool certified = true;
  int rhp_poles = 0;          ///< P
  int encirclements_ccw = 0;  ///< counter-clockwise encirclements of -1 (= P - Z)
  int closed_loop_rhp = 0;    ///< Z = P - encirclements_ccw (when the neutral condition holds)
  double min_distance = 0.0;  ///< min_w |1 + L(jw)|
  double ms = 0.0;            ///< 1 / min_distance
  double w_min_distance = 0.0;
  /// -20 log10 |L(jw180)| at every crossing of the negative real axis, ascending (the first is
  /// the gain margin). Neutral loops cross infinitely often; the sampled band is reported.
  std::vector<double> gain_margins_db;
  std::vector<double> gain_margin_frequencies;
  /// At every unit-circle crossing, 180 + arg L(jw_c) wrapped to (-180, 180]: the phase lag
  /// (positive) or lead (negative) that would move that point onto -1. Delayed loops cross the
  /// unit circle several times; each crossing is reported, in order of frequency.
  std::vector<double> phase_margins_deg;
  std::vector<double> phase_margin_frequencies;
  std::optional<double> high_frequency_gain;  ///< |L(j inf)|, neutral structures only
  double winding_residual = 0.0;  ///< distance of the total winding (in turns) from an integer
  /// False when the winding number could not be determined (non-finite samples, unresolved
  /// winding, |L| >= 1 beyond the resolved band, measured data stopping before the roll-off):
  /// encirclements_ccw and closed_loop_rhp then mean nothing and are not to be printed.
  bool winding_determined = true;
  /// What the verdict rests on, when it is not the whole axis: for measured data,
  /// measured_band_scope(); empty for matrix plants (exact everywhere).
  std::string verdict_scope;
  int grid_points = 0;
  std::string reason;             ///< why unstable, in words
  std::vector<std::string> warnings;
  std::vector<double> w;          ///< positive-axis grid (when keep_curve)
  std::vector<cplx> curve;        ///< L(jw) on it
  /// The indentations as the winding count uses them: at w = 0 (poles of L at the origin) and at
  /// every +j w0 (undamped modes; -j w0 is the mirror image), L just before and just after the
  /// small half-circle to the right of the pole, and the change of arg(1 + L) along it (radians,
  /// about -order pi: L runs along a large clockwise arc).
  struct Indentation {
    double w = 0.0;
    cplx before, after;
    double turn = 0.0;
  };
  std::vector<Indentation> indentations;
};

/// The loop as the analysis sees it: a function plus what is known about its poles.
struct LoopFunction {
  std::function<cplx(cplx)> L;                      ///< exact L(s)
  std::function<double(double)> magnitude;          ///< |L(jw)| (delay-free evaluation; optional)
  bool off_axis = true;                             ///< L may be evaluated off the axis
  int poles_at_origin = 0;
  std::vector<double> axis_poles;                   ///< w > 0 of poles on the axis
  std::vector<double> hint_frequencies;             ///< where features are (lightly damped modes)
  std::vector<double> hint_bandwidths;              ///< their half-widths
  int rhp_poles = 0;                                ///< P
  std::optional<double> high_frequency_gain;        ///< |L(j inf)| when it does not vanish
  bool neutral = false;
  double delay = 0.0;
  double band_lo = 0.0, band_hi = std::numeric_limits<double>::infinity();  ///< where L is known
};

NyquistReport analyze_nyquist(const LoopFunction& loop, const NyquistOptions& options = {});
/// Convenience: the loop of a plant/controller/delay at gains theta.
LoopFunction make_loop_function(const Loop& loop, const Eigen::VectorXd& theta);
NyquistReport analyze_nyquist(const Loop& loop, const Eigen::VectorXd& theta,
                              const NyquistOptions& options = {});

/// The one wording of a measured plant's verdict scope: "within the measured band [a, b] rad/s,
/// assuming |L| stays below X beyond it", X = 1 - min|1 + L| (what keeps the winding and the
/// achieved Ms valid outside the data).
std::string measured_band_scope(double band_lo, double band_hi, double min_distance);

/// Winding (radians) of 1 + L across an indentation around an axis pole, from the values just
/// before (z0) and after (z1) it and the local pole order k: the principal continuation nearest
/// -k*pi (the exact limit as the radius goes to zero). Shared by the exact analysis (for data that
/// cannot be evaluated off the axis) and the fast grid assessment.
double indentation_winding(cplx z0, cplx z1, int order);
/// Local pole order from |L| at distances eps and 2 eps from the pole (rounded log2 ratio).
int local_pole_order(double mag_eps, double mag_2eps);

}  // namespace receptune
