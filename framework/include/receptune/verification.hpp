#pragma once
// The exact check of a gain vector, whatever produced it (a user, a paper, an optimizer): the
// Nyquist verdict on a fresh adaptive grid (method.md section 3), Mt and the noise gain refined on
// the exact L (closed_loop_gains.hpp), and - where the plant has matrices - the closed-loop roots
// (with the smallest damping ratio among them), the time-domain indices of the chosen scenario and
// those of the load scenario (unit step disturbance at the plant input). Every figure
// receptune prints comes from here, never from an optimizer's belief.
#include <optional>
#include <string>

#include <receptune/closed_loop_gains.hpp>
#include <receptune/loop.hpp>
#include <receptune/nyquist.hpp>
#include <receptune/problem.hpp>
#include <receptune/saturation.hpp>

namespace receptune {

struct VerificationOptions {
  NyquistOptions nyquist;
  SetpointWeights setpoint;  ///< PID family: how r enters (b, c); never changes the loop
  /// Overrides the problem's horizon for `scenario` (the load indices reported beside it keep the
  /// problem's load horizon unless `scenario` is load: one design, one set of load figures).
  std::optional<double> horizon;
  std::string scenario;             ///< "" = the structure's default (tracking for output feedback)
  bool time_domain = true;          ///< simulate and compute roots when the plant allows it
  double noise_filter = 10.0;       ///< N of the PID derivative filter assumed by the noise gain
  /// Actuator saturation and anti-windup of the time-domain indices (scenario and load).
  Saturation saturation;
};

struct Verification {
  NyquistReport nyquist;
  double ms_target = 0.0;
  bool ms_met = false;              ///< achieved Ms <= target (1e-9 relative slack)
  // Time domain (empty when not computed):
  struct Indices {
    std::string scenario;
    double horizon = 0, iae = 0, ise = 0, itae = 0, itse = 0, overshoot = 0, settling_time = 0, peak_u = 0;
    bool settled = false;     ///< false: still outside the 2 % band at T (settling_time is then T)
    bool diverged = false;    ///< true also for a loop the exact analysis finds unstable (penalties)
    /// The setpoint weights (b, c) the indices were simulated with; unset for state feedback
    /// (RE/RD have no reference input).
    std::optional<SetpointWeights> setpoint;
  };
  std::optional<Indices> indices;
  /// The load scenario (r = 0, unit step at the plant input), whatever the chosen scenario is.
  struct LoadIndices {
    double horizon = 0;
    double iae = 0, ise = 0, itae = 0, itse = 0;
    double peak = 0;          ///< peak |y|
    double peak_u = 0;        ///< peak |u|
    double settling_time = 0; ///< 2 % of the peak |y|
    bool settled = false;
    bool diverged = false;
  };
  std::optional<LoadIndices> load;
  /// Mt, noise gain, gain crossover (exact; always computed).
  ExactClosedLoopGains closed_loop;
  /// PID with an ideal derivative: the exact Ms and verdict of the loop with the derivative filter
  /// the noise gain assumes (PIDF with Tf = closed_loop.filter_time_constant), i.e. as implemented.
  /// Unset for other structures (PIDF and RE/RD are implemented as designed; PIDA: not computed).
  std::optional<double> filtered_ms;
  std::optional<bool> filtered_stable;
  struct Roots {
    std::vector<cplx> dominant;       ///< rightmost first, one of each conjugate pair
    std::vector<double> damping;
    double spectral_abscissa = 0;
    std::optional<double> essential_abscissa;  ///< neutral structures
    bool stable = false;
    /// Smallest damping ratio among `dominant` (the reported rightmost roots).
    double min_damping = 1.0;
  };
  std::optional<Roots> roots;
  std::vector<std::string> notes;
};

Verification verify(const Problem& problem, const Loop& loop, const Eigen::VectorXd& theta,
                    const VerificationOptions& options = {});

}  // namespace receptune
