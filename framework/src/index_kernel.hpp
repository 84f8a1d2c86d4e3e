#pragma once
// The time-domain index kernel (docs/method.md section 6), shared by the exact linear simulation
// (simulation.cpp) and the saturated one (saturated_simulation.cpp): e over each step is the cubic
// Hermite interpolant of (e, e') at the step's ends, and IAE, ISE, ITAE, ITSE integrate that cubic
// exactly (|e| split at its real roots); the extremes of e and of the control |v| are the cubic's
// (interior extrema included). Internal header.
#include <algorithm>
#include <cmath>
#include <limits>

#include <receptune/simulation.hpp>

namespace receptune::detail {

/// p(s) = a + b s + c s^2 + d s^3 on s in [0, 1] (one step, t = t_k + h s).
struct Cubic {
  double a, b, c, d;
  double operator()(double s) const { return a + s * (b + s * (c + s * d)); }
  double slope(double s) const { return b + s * (2.0 * c + 3.0 * d * s); }
  /// Antiderivatives of p and of s p, vanishing at 0.
  // (multiplications by constant reciprocals: divisions dominate the per-step cost otherwise)
  double P1(double s) const { return s * (a + s * (b * 0.5 + s * (c * (1.0 / 3) + s * d * 0.25))); }
  double P2(double s) const { return s * s * (a * 0.5 + s * (b * (1.0 / 3) + s * (c * 0.25 + s * d * 0.2))); }
};

/// The cubic through (p0, dp0) at s = 0 and (p1, dp1) at s = 1, slopes per unit of time (step h).
inline Cubic hermite(double p0, double dp0, double p1, double dp1, double h) {
  const double m0 = h * dp0, m1 = h * dp1;
  return {p0, m0, -3.0 * p0 - 2.0 * m0 + 3.0 * p1 - m1, 2.0 * p0 + m0 - 2.0 * p1 + m1};
}

/// Interior critical points of p in (lo, hi), ascending. Returns how many (0..2).
int critical_points(const Cubic& p, double lo, double hi, double out[2]);

/// Root of p in [lo, hi] where p is monotone and plo = p(lo), phi = p(hi) have opposite signs
/// (safeguarded Newton from the secant point: bisection whenever Newton leaves the bracket).
double bracketed_root(const Cubic& p, double lo, double hi, double plo, double phi);

/// A diverged run's indices (docs/method.md section 6): every index is the penalty
/// divergence_penalty (1 + max(0, T - t_stop)), not settled, stopped at t_stop.
inline void mark_diverged(TimeIndices& ix, double divergence_penalty, double T, double t_stop) {
  const double pen = divergence_penalty * (1.0 + std::max(0.0, T - t_stop));
  ix.iae = ix.ise = ix.itae = ix.itse = pen;
  ix.overshoot = ix.settling_time = ix.peak_control = ix.peak_output = ix.peak_y = pen;
  ix.final_value = ix.steady_state_error = pen;
  ix.settled = false;
  ix.diverged = true;
  ix.stop_time = t_stop;
}

/// The end-of-run indices that follow from the final error eT, the extremes emin, emax of the
/// error e = r - y over the run, its first value e_first and the peak |v| (docs/method.md
/// section 6): final value, steady-state error, peaks, and the overshoot beyond the side the
/// response moved to first (or, when it did not move at first, the side of its larger excursion).
inline void set_end_indices(TimeIndices& ix, double emin, double emax, double vmax, double eT, double e_first,
                            double r, double y_target, double T) {
  ix.final_value = r - eT;
  ix.steady_state_error = y_target - ix.final_value;
  ix.peak_control = vmax;
  ix.stop_time = T;
  // Deviation dev = y - y_target = -e.
  const double devmax = -emin, devmin = -emax;
  ix.peak_output = std::max(std::abs(devmax), std::abs(devmin));
  ix.peak_y = std::max(std::abs(y_target + devmax), std::abs(y_target + devmin));
  const double dev0 = -e_first;
  double sigma, norm;
  if (std::abs(dev0) > 1e-12 * std::max(1.0, ix.peak_output)) {
    sigma = dev0 > 0 ? 1.0 : -1.0;
    norm = std::abs(dev0);
  } else {
    sigma = std::abs(devmax) >= std::abs(devmin) ? 1.0 : -1.0;
    norm = ix.peak_output;
  }
  const double beyond = sigma > 0 ? -devmin : devmax;  // excursion on the opposite side
  ix.overshoot = norm > 0 ? 100.0 * std::max(0.0, beyond) / norm : 0.0;
}

/// The settling time (docs/method.md section 6): the last time |e| exceeds `band`, scanning the
/// steps last, last - 1, ... of `trace` (e, e' at both ends of each step, as Accumulator::add_steps;
/// the last step covers the fraction se_last of its length). Sets ix.settling_time and ix.settled:
/// T and not settled when |e| is still outside the band at T, 0 when it never leaves it.
void set_settling_time(TimeIndices& ix, const double* trace, long last, double h, double se_last, double band,
                       double T);

/// Running integrals and extremes of e (and peak |v|) over a run; only those of `figures`
/// (SimulationFigures bits: the integrals, Extremes, ControlPeak; the others stay at their start
/// values), each formed the same way whatever else is asked.
struct Accumulator {
  double iae = 0, ise = 0, itae = 0, itse = 0;
  double emax = -std::numeric_limits<double>::infinity();
  double emin = std::numeric_limits<double>::infinity();
  double vmax = 0;  // max |v|
  unsigned figures = SimulationFigures::All;

  /// What a run asking for `figures` accumulates: the settling band of a regulation or load run is
  /// relative to the peak |y|, so its settling time needs the extremes.
  static unsigned needs(unsigned figures, bool tracking) {
    const bool band_from_peak = !tracking && (figures & SimulationFigures::Settling);
    return figures | (band_from_peak ? SimulationFigures::Extremes : 0u);
  }

  /// Steps per call of add_steps (the simulation loop's chunk).
  static constexpr int kMaxSteps = 64;

  /// The running value of one integral index (non-decreasing over the run).
  double value(IndexCutoff::Index index) const {
    switch (index) {
      case IndexCutoff::Index::ISE: return ise;
      case IndexCutoff::Index::ITAE: return itae;
      case IndexCutoff::Index::ITSE: return itse;
      default: return iae;
    }
  }

  /// Adds `count` (<= kMaxSteps) consecutive steps k0, k0 + 1, ... of length h. `e`: 4 numbers per
  /// step, e and e' at its start and at its end (one-sided values: a jump between steps is kept);
  /// `v`: the same for the control v (null: the control peak is not tracked). Every step is a full
  /// step except the last one, which covers the fraction `se_last` in (0, 1] of its length.
  /// The sums are formed in a fixed order (four partial sums by step mod 4), so the result does not
  /// depend on the vector width.
  void add_steps(const double* e, const double* v, long k0, int count, double h, double se_last);

 private:
  template <unsigned F>
  void add_steps_of(const double* e, const double* v, long k0, int count, double h, double se_last);
};

/// The request bit of an integral index.
inline unsigned figure_of(IndexCutoff::Index index) {
  switch (index) {
    case IndexCutoff::Index::ISE: return SimulationFigures::ISE;
    case IndexCutoff::Index::ITAE: return SimulationFigures::ITAE;
    case IndexCutoff::Index::ITSE: return SimulationFigures::ITSE;
    default: return SimulationFigures::IAE;
  }
}

/// The integrals of `figures` from the accumulator into ix (the others NaN).
void set_integrals(TimeIndices& ix, const Accumulator& acc, unsigned figures);

/// The indices of a completed run (not diverged, not cut off) from its accumulator and its trace
/// (4 numbers per step, as Accumulator::add_steps; steps 0 .. last, the last one covering the
/// fraction se_last): the integrals, the end values, the extremes and the overshoot
/// (set_end_indices), the settling time (set_settling_time; band relative to |r| when tracking, to
/// the peak |y - y_target| otherwise), each only when `figures` asks for it: the others NaN.
void set_run_indices(TimeIndices& ix, const Accumulator& acc, const double* trace, long last, double h,
                     double se_last, double e_first, double r, double y_target, double T, double settling_band,
                     bool tracking, unsigned figures);

}  // namespace receptune::detail
