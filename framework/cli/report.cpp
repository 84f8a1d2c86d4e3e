#include "report.hpp"

#include <cmath>
#include <algorithm>
#include <iomanip>
#include <sstream>

#include <receptune/margins.hpp>

namespace receptune::cli {

namespace {
std::string settling_text(bool settled, double t, double horizon) {
  std::ostringstream os;
  os.precision(6);
  if (settled) os << "settling (2%) " << t << " s";
  else os << "not settled within T = " << horizon << " s";
  return os.str();
}
}  // namespace
void print_verification(std::ostream& os, const Verification& v, const std::vector<std::string>& names,
                        const Eigen::VectorXd& gains, const std::string& ms_status) {
  const NyquistReport& n = v.nyquist;
  os << std::setprecision(6);
  os << "gains:";
  for (Eigen::Index i = 0; i < gains.size(); ++i) os << " " << names[static_cast<size_t>(i)] << "=" << gains[i];
  os << "\n";
  if (n.stable) os << "verdict:            STABLE";
  else if (!n.certified) os << "verdict:            not certified: " << n.reason;
  else os << "verdict:            UNSTABLE (" << n.reason << ")";
  if (n.stable && !n.verdict_scope.empty()) os << " " << n.verdict_scope;
  os << "\n";
  os << "open-loop RHP poles: P = " << n.rhp_poles << "; counter-clockwise encirclements of -1: ";
  if (n.winding_determined) os << n.encirclements_ccw << "\n";
  else os << "not determined\n";
  os << "achieved Ms:        ";
  if (std::isfinite(n.ms)) os << n.ms;
  else os << "unbounded";  // min |1 + L| = 0: the curve reaches -1
  os << " (target " << v.ms_target << ", ";
  if (ms_status.empty()) os << (v.ms_met ? "met" : "NOT met") << ", 1e-6 relative slack";
  else os << ms_status;
  os << "); min |1+L| = " << n.min_distance;
  if (std::isfinite(n.w_min_distance)) os << " at w = " << n.w_min_distance << " rad/s";
  os << "\n";
  // The gain margin (smallest) first, then every crossing of the negative real axis by frequency.
  os << "gain margin:       ";
  if (n.gain_margins_db.empty()) os << " none (no crossing of the negative real axis)";
  else os << " " << n.gain_margins_db.front() << " dB at w = " << n.gain_margin_frequencies.front() << " rad/s";
  os << "\n";
  if (!n.gain_margins_db.empty()) {
    std::vector<size_t> order(n.gain_margins_db.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(),
              [&](size_t a, size_t b) { return n.gain_margin_frequencies[a] < n.gain_margin_frequencies[b]; });
    os << "crossings (dB @ rad/s, by frequency):";
    for (size_t i = 0; i < order.size() && i < 8; ++i)
      os << " " << n.gain_margins_db[order[i]] << " @" << n.gain_margin_frequencies[order[i]];
    if (order.size() > 8) os << " ... (" << order.size() << " crossings)";
    os << "\n";
  }
  os << "phase margins (deg):";
  if (n.phase_margins_deg.empty()) os << " none (|L| never crosses 1)";
  for (size_t i = 0; i < n.phase_margins_deg.size() && i < 8; ++i)
    os << " " << n.phase_margins_deg[i] << " @" << n.phase_margin_frequencies[i];
  os << "\n";
  {
    const DelayMargin dm = delay_margin(n);
    os << "delay margin:       ";
    // Beyond the resolved band |L| may cross 1 again (winding not determined): no margin is known.
    if (!n.winding_determined) os << "not determined (|L| beyond the resolved band is not known to stay below 1)\n";
    else if (std::isfinite(dm.margin)) os << dm.margin << " s (extra input delay; crossover at w = " << dm.frequency << " rad/s)\n";
    else os << "infinite (|L| < 1 at every frequency: no gain crossover)\n";
    // The same margins as ratios, in order of frequency: a gain factor for each phase crossover
    // (10^(GM/20): the gain may grow by it, or must shrink below 1), the delay for each gain crossover.
    const std::vector<MarginPoint> m = margins_by_frequency(n);
    if (!m.empty()) {
      os << "margins by frequency:";
      for (std::size_t i = 0; i < m.size() && i < 8; ++i) {
        os << (i ? ";" : "") << " w = " << m[i].frequency << ": ";
        if (m[i].kind == MarginPoint::Kind::Gain) os << "gain x" << m[i].ratio;
        else os << "phase " << m[i].value << " deg = delay " << m[i].ratio << " s";
      }
      if (m.size() > 8) os << "; ... (" << m.size() << " in all)";
      os << "\n";
    }
  }
  if (n.high_frequency_gain) os << "|L(j inf)|:         " << *n.high_frequency_gain << " (neutral structure)\n";
  if (v.indices) {
    const auto& i = *v.indices;
    os << "time domain (" << i.scenario << ", T = " << i.horizon << " s";
    if (i.setpoint && !(*i.setpoint == SetpointWeights{}))
      os << ", setpoint weights b = " << i.setpoint->b << ", c = " << i.setpoint->c;
    os << "): ";
    if (i.diverged)
      os << "unstable or diverging closed loop: the indices are penalties, IAE " << i.iae << ", ISE " << i.ise
         << ", ITAE " << i.itae << ", ITSE " << i.itse << " (no overshoot, settling or peak |u| is meaningful)\n";
    else
      os << "IAE " << i.iae << ", ISE " << i.ise << ", ITAE " << i.itae << ", ITSE " << i.itse << ", overshoot "
         << i.overshoot << " %, " << settling_text(i.settled, i.settling_time, i.horizon) << ", peak |u| " << i.peak_u
         << "\n";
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
    if (v.filtered_ms)
      os << "with the filter:    kd s/(1 + Tf s), Tf = " << g.filter_time_constant << " s (as the noise gain assumes): "
         << (v.filtered_stable && *v.filtered_stable ? "stable, Ms " + std::to_string(*v.filtered_ms) : std::string("UNSTABLE"))
         << "\n";
  }
  if (v.load) {
    const auto& l = *v.load;
    os << "load step (d = 1 at the plant input, T = " << l.horizon << " s): ";
    if (l.diverged)
      os << "unstable or diverging closed loop: the indices are penalties, IAE " << l.iae << ", ISE " << l.ise
         << ", ITAE " << l.itae << ", ITSE " << l.itse << "\n";
    else
      os << "IAE " << l.iae << ", ISE " << l.ise << ", ITAE " << l.itae << ", ITSE " << l.itse << ", peak |y| " << l.peak
         << ", peak |u| " << l.peak_u << ", " << settling_text(l.settled, l.settling_time, l.horizon) << "\n";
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
