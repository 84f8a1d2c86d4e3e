#include "report.hpp"

#include <cmath>
#include <iomanip>

#include <receptune/margins.hpp>

namespace receptune::cli {

nlohmann::json number_or_null(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

nlohmann::json verification_json(const Verification& v) {
  const NyquistReport& n = v.nyquist;
  nlohmann::json j;
  j["stable"] = n.stable;
  j["open_loop_rhp_poles"] = n.rhp_poles;
  j["encirclements_ccw"] = n.encirclements_ccw;
  j["closed_loop_rhp_poles"] = n.closed_loop_rhp;
  j["ms"] = number_or_null(n.ms);
  j["ms_target"] = v.ms_target;
  j["ms_met"] = v.ms_met;
  j["min_distance"] = n.min_distance;
  j["w_min_distance"] = number_or_null(n.w_min_distance);
  j["gain_margins_db"] = n.gain_margins_db;
  j["gain_margin_frequencies"] = n.gain_margin_frequencies;
  j["phase_margins_deg"] = n.phase_margins_deg;
  j["phase_margin_frequencies"] = n.phase_margin_frequencies;
  // The extra input delay the loop tolerates (docs/method.md section 3); null when |L| < 1 at
  // every frequency (no gain crossover: the margin is infinite).
  const DelayMargin dm = delay_margin(n);
  j["delay_margin"] = number_or_null(dm.margin);
  j["delay_margin_frequency"] = number_or_null(dm.frequency);
  j["high_frequency_gain"] = n.high_frequency_gain ? nlohmann::json(*n.high_frequency_gain) : nlohmann::json(nullptr);
  j["grid_points"] = n.grid_points;
  j["winding_residual"] = n.winding_residual;
  j["reason"] = n.reason;
  j["warnings"] = n.warnings;
  // Closed-loop gains beyond Ms.
  const ExactClosedLoopGains& g = v.closed_loop;
  j["mt"] = number_or_null(g.mt);
  j["w_mt"] = number_or_null(g.w_mt);
  j["noise_gain"] = number_or_null(g.noise_gain);
  j["w_noise_gain"] = number_or_null(g.w_noise_gain);
  j["noise_gain_assumption"] = g.noise_assumption;
  j["noise_filter_time_constant"] = g.filter_time_constant;
  // Null when |L| never crosses 1 (no phase margin): g.crossover is then only where the PID
  // noise filter is placed (the frequency of the largest |L|, closed_loop_gains.hpp).
  j["gain_crossover_frequency"] = n.phase_margins_deg.empty() ? nlohmann::json(nullptr) : number_or_null(g.crossover);
  j["min_damping_ratio"] = v.roots ? number_or_null(v.roots->min_damping) : nlohmann::json(nullptr);
  // Keys whose figure was not computed (measured data: no simulation, no roots) are null, so that
  // every record has the same keys.
  for (const char* k : {"load_horizon", "load_iae", "load_ise", "load_itae", "load_itse", "load_peak", "load_peak_u",
                        "load_settling_time", "load_diverged", "scenario", "horizon", "iae", "ise", "itae", "itse",
                        "overshoot", "settling_time", "peak_u", "diverged", "dominant_poles", "damping_ratios",
                        "spectral_abscissa", "essential_spectrum_abscissa", "roots_stable"})
    j[k] = nullptr;
  if (v.load) {
    const auto& l = *v.load;
    j["load_horizon"] = l.horizon;
    j["load_iae"] = l.iae;
    j["load_ise"] = l.ise;
    j["load_itae"] = l.itae;
    j["load_itse"] = l.itse;
    j["load_peak"] = l.peak;
    j["load_peak_u"] = l.peak_u;
    j["load_settling_time"] = number_or_null(l.settling_time);
    j["load_diverged"] = l.diverged;
  }
  if (v.indices) {
    const auto& i = *v.indices;
    j["scenario"] = i.scenario;
    j["horizon"] = i.horizon;
    j["iae"] = i.iae;
    j["ise"] = i.ise;
    j["itae"] = i.itae;
    j["itse"] = i.itse;
    j["overshoot"] = i.overshoot;
    j["settling_time"] = number_or_null(i.settling_time);
    j["peak_u"] = i.peak_u;
    j["diverged"] = i.diverged;
  }
  if (v.roots) {
    nlohmann::json dp = nlohmann::json::array();
    for (const auto& p : v.roots->dominant) dp.push_back({p.real(), p.imag()});
    j["dominant_poles"] = dp;
    j["damping_ratios"] = v.roots->damping;
    j["spectral_abscissa"] = v.roots->spectral_abscissa;
    j["essential_spectrum_abscissa"] =
        v.roots->essential_abscissa ? number_or_null(*v.roots->essential_abscissa) : nlohmann::json(nullptr);
    j["roots_stable"] = v.roots->stable;
  }
  j["notes"] = v.notes;
  return j;
}

void print_verification(std::ostream& os, const Verification& v, const std::vector<std::string>& names,
                        const Eigen::VectorXd& gains) {
  const NyquistReport& n = v.nyquist;
  os << std::setprecision(6);
  os << "gains:";
  for (Eigen::Index i = 0; i < gains.size(); ++i) os << " " << names[static_cast<size_t>(i)] << "=" << gains[i];
  os << "\n";
  os << "verdict:            " << (n.stable ? "STABLE" : "UNSTABLE");
  if (!n.stable) os << " (" << n.reason << ")";
  os << "\n";
  os << "open-loop RHP poles: P = " << n.rhp_poles << "; counter-clockwise encirclements of -1: " << n.encirclements_ccw
     << "\n";
  os << "achieved Ms:        " << n.ms << " (target " << v.ms_target << ", " << (v.ms_met ? "met" : "NOT met")
     << "); min |1+L| = " << n.min_distance;
  if (std::isfinite(n.w_min_distance)) os << " at w = " << n.w_min_distance << " rad/s";
  os << "\n";
  os << "gain margins (dB): ";
  if (n.gain_margins_db.empty()) os << " none (no crossing of the negative real axis)";
  for (size_t i = 0; i < n.gain_margins_db.size() && i < 8; ++i)
    os << " " << n.gain_margins_db[i] << " @" << n.gain_margin_frequencies[i];
  if (n.gain_margins_db.size() > 8) os << " ... (" << n.gain_margins_db.size() << " crossings)";
  os << "\n";
  os << "phase margins (deg):";
  if (n.phase_margins_deg.empty()) os << " none (|L| never crosses 1)";
  for (size_t i = 0; i < n.phase_margins_deg.size() && i < 8; ++i)
    os << " " << n.phase_margins_deg[i] << " @" << n.phase_margin_frequencies[i];
  os << "\n";
  {
    const DelayMargin dm = delay_margin(n);
    os << "delay margin:       ";
    if (std::isfinite(dm.margin)) os << dm.margin << " s (extra input delay; crossover at w = " << dm.frequency << " rad/s)\n";
    else os << "inf (|L| < 1 at every frequency)\n";
  }
  if (n.high_frequency_gain) os << "|L(j inf)|:         " << *n.high_frequency_gain << " (neutral structure)\n";
  if (v.indices) {
    const auto& i = *v.indices;
    os << "time domain (" << i.scenario << ", T = " << i.horizon << " s): IAE " << i.iae << ", ISE " << i.ise
       << ", ITAE " << i.itae << ", ITSE " << i.itse << ", overshoot " << i.overshoot << ", settling "
       << i.settling_time << " s, peak |u| " << i.peak_u << (i.diverged ? " [DIVERGED: penalty values]" : "") << "\n";
  }
  {
    const ExactClosedLoopGains& g = v.closed_loop;
    os << "Mt:                 " << g.mt;
    if (std::isfinite(g.w_mt)) os << " at w = " << g.w_mt << " rad/s";
    os << "; noise gain " << g.noise_gain;
    if (std::isfinite(g.w_noise_gain)) os << " at w = " << g.w_noise_gain << " rad/s";
    else os << " (high-frequency limit)";
    if (n.phase_margins_deg.empty()) os << "; no gain crossover\n";
    else os << "; gain crossover " << g.crossover << " rad/s\n";
  }
  if (v.load) {
    const auto& l = *v.load;
    os << "load step (d = 1 at the plant input, T = " << l.horizon << " s): IAE " << l.iae << ", ISE " << l.ise << ", ITAE " << l.itae
       << ", ITSE " << l.itse << ", peak |y| " << l.peak << ", peak |u| " << l.peak_u
       << (l.diverged ? " [DIVERGED: penalty values]" : "") << "\n";
  }
  if (v.roots) {
    os << "min damping ratio:  " << v.roots->min_damping << " (over the " << v.roots->dominant.size()
       << " rightmost roots)\n";
    os << (v.roots->dominant.size() > 4 ? "rightmost roots (first 4):" : "rightmost roots:   ");
    for (size_t k = 0; k < v.roots->dominant.size() && k < 4; ++k)
      os << " " << v.roots->dominant[k].real() << (v.roots->dominant[k].imag() >= 0 ? "+" : "") << v.roots->dominant[k].imag()
         << "j (zeta " << v.roots->damping[k] << ")";
    os << "\nspectral abscissa:  " << v.roots->spectral_abscissa << "\n";
  }
  for (const auto& w : n.warnings) os << "warning: " << w << "\n";
  for (const auto& w : v.notes) os << "note: " << w << "\n";
}

}  // namespace receptune::cli
