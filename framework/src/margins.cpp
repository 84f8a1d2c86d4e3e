// Margins from the exact Nyquist report (docs/method.md section 3). See margins.hpp.
#include <receptune/margins.hpp>

#include <algorithm>
#include <cmath>

namespace receptune {

namespace {
constexpr double kPi = 3.14159265358979323846;

/// The extra delay that brings the crossover point at frequency w onto -1 (phase margin in degrees).
double delay_for(double pm_deg, double w) {
  double lag = std::fmod(pm_deg, 360.0);
  if (lag < 0) lag += 360.0;
  return lag * kPi / 180.0 / w;
}
}  // namespace

DelayMargin delay_margin(const NyquistReport& report) {
  DelayMargin dm;
  const size_t n = std::min(report.phase_margins_deg.size(), report.phase_margin_frequencies.size());
  for (size_t i = 0; i < n; ++i) {
    const double w = report.phase_margin_frequencies[i];
    if (!(w > 0) || !std::isfinite(w)) continue;
    const double d = delay_for(report.phase_margins_deg[i], w);
    if (d < dm.margin) {
      dm.margin = d;
      dm.frequency = w;
    }
  }
  return dm;
}

std::vector<MarginPoint> margins_by_frequency(const NyquistReport& report) {
  std::vector<MarginPoint> out;
  for (size_t i = 0; i < report.gain_margins_db.size() && i < report.gain_margin_frequencies.size(); ++i)
    out.push_back({MarginPoint::Kind::Gain, report.gain_margin_frequencies[i], report.gain_margins_db[i],
                   std::pow(10.0, report.gain_margins_db[i] / 20.0)});
  for (size_t i = 0; i < report.phase_margins_deg.size() && i < report.phase_margin_frequencies.size(); ++i) {
    const double w = report.phase_margin_frequencies[i];
    out.push_back({MarginPoint::Kind::Phase, w, report.phase_margins_deg[i],
                   w > 0 ? delay_for(report.phase_margins_deg[i], w) : std::numeric_limits<double>::infinity()});
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const MarginPoint& a, const MarginPoint& b) { return a.frequency < b.frequency; });
  return out;
}

}  // namespace receptune
