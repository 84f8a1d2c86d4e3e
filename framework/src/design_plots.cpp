// The design and benchmark pictures (see design_plots.hpp). Only choices of content and window
// live here; drawing, ticks and clipping are svg_plot's.
#include <receptune/design_plots.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <receptune/error.hpp>
#include <receptune/margins.hpp>
#include <receptune/svg_plot.hpp>

namespace receptune {

namespace {

using svg::LineStyle;
using svg::MarkerShape;
using svg::MarkerStyle;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

std::string fmt(const char* format, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, x);
  return buf;
}

/// L at frequency w by linear interpolation on the analysis grid (the grid keeps successive
/// points within a few degrees, so this is accurate to the drawing); nullopt outside the grid.
std::optional<cplx> curve_at(const NyquistReport& r, double w) {
  if (r.w.size() < 2 || r.w.size() != r.curve.size() || !std::isfinite(w) || w < r.w.front() || w > r.w.back())
    return std::nullopt;
  const auto it = std::lower_bound(r.w.begin(), r.w.end(), w);
  const std::size_t i = static_cast<std::size_t>(it - r.w.begin());
  if (i == 0) return r.curve.front();
  const double w0 = r.w[i - 1], w1 = r.w[i];
  const double t = w1 > w0 ? (w - w0) / (w1 - w0) : 0.0;
  return r.curve[i - 1] + t * (r.curve[i] - r.curve[i - 1]);
}

/// A line to draw later (after the lines it marks).
struct Mark {
  std::vector<double> x, y;
  LineStyle style;
};

/// A chevron at `at` pointing along `dir`, `size` long (data units; the Nyquist panels have an
/// equal aspect, so it looks the same in every direction), added to `marks`.
void add_arrow(std::vector<Mark>& marks, cplx at, cplx dir, double size, const LineStyle& style) {
  if (!(std::abs(dir) > 0.0) || !std::isfinite(std::abs(dir))) return;
  const cplx back = -dir / std::abs(dir) * size;
  const cplx a = at + back * std::exp(cplx(0.0, 0.45)), b = at + back * std::exp(cplx(0.0, -0.45));
  marks.push_back({{a.real(), at.real(), b.real()}, {a.imag(), at.imag(), b.imag()}, style});
}

/// The same chevron drawn at once.
void add_arrow(svg::Plot& p, cplx at, cplx dir, double size, const LineStyle& style) {
  std::vector<Mark> one;
  add_arrow(one, at, dir, size, style);
  for (Mark& m : one) p.add_line(std::move(m.x), std::move(m.y), m.style);
}

/// The length of each segment of the polyline (x, y) inside the window [x0, x1] x [y0, y1] (0: not
/// inside).
std::vector<double> visible_lengths(const std::vector<double>& x, const std::vector<double>& y, double x0, double x1,
                                    double y0, double y1) {
  auto inside = [&](std::size_t i) { return std::isfinite(x[i]) && x[i] >= x0 && x[i] <= x1 && y[i] >= y0 && y[i] <= y1; };
  std::vector<double> length(x.empty() ? 0 : x.size() - 1, 0.0);
  for (std::size_t i = 0; i + 1 < x.size(); ++i)
    if (inside(i) && inside(i + 1)) {
      const double dx = x[i + 1] - x[i], dy = y[i + 1] - y[i];  // inside a finite window: no overflow
      length[i] = std::sqrt(dx * dx + dy * dy);
    }
  return length;
}

/// Direction arrows (increasing w) on the polyline (x, y) where it is inside the window: at 1/6,
/// 1/2 and 5/6 of its visible length (`length`: visible_lengths of the polyline and window).
/// `reverse`: w increases towards lower indices (the mirror branch w < 0, drawn from the
/// positive-w samples). The arrows are added to `marks`.
void add_direction_arrows(std::vector<Mark>& marks, const std::vector<double>& x, const std::vector<double>& y,
                          const std::vector<double>& length, bool reverse, double x0, double x1, double y0, double y1,
                          const LineStyle& style) {
  auto inside = [&](std::size_t i) { return std::isfinite(x[i]) && x[i] >= x0 && x[i] <= x1 && y[i] >= y0 && y[i] <= y1; };
  double total = 0.0;
  for (double l : length) total += l;  // 0 for the segments not inside
  if (!(total > 0.0)) return;
  const double size = 0.03 * std::max(x1 - x0, y1 - y0);
  int k = 0;
  const double targets[3] = {total / 6.0, total / 2.0, 5.0 * total / 6.0};
  double run = 0.0;
  for (std::size_t i = 0; i + 1 < x.size() && k < 3; ++i) {
    if (!(inside(i) && inside(i + 1))) continue;
    const double seg = length[i];
    while (k < 3 && run + seg >= targets[k]) {
      const double t = seg > 0 ? (targets[k] - run) / seg : 0.0;
      const cplx at(x[i] + t * (x[i + 1] - x[i]), y[i] + t * (y[i + 1] - y[i]));
      const cplx d(x[i + 1] - x[i], y[i + 1] - y[i]);
      add_arrow(marks, at, reverse ? -d : d, size, style);
      ++k;
    }
    run += seg;
  }
}

/// How many of the curve's points (x, y) a panel needs when a line of half width `half_width`
/// pixels is drawn at `scale` pixels per unit: all, unless the curve ends spiralling into the
/// origin (a delay: L(jw) turns ever faster as |L| -> 0) inside the radius R = half_width - 0.1 px.
/// Then it ends with its first full turn inside R: that turn, all within R < half_width of the
/// origin, is narrower than its own stroke, so its stroke paints the whole disc it encloses and a
/// band of half_width outside it; every later point lies inside the turn (closer to the origin
/// than any of its points), so its stroke is inside what the turn painted and adds nothing visible.
/// (The mirror branch w < 0 has the same |L|: its tail, inside the same disc, is drawn over by the
/// positive branch's, which is drawn after it and wider.)
std::size_t visible_count(const std::vector<double>& x, const std::vector<double>& y, double half_width, double scale) {
  const std::size_t n = x.size();
  const double R = (half_width - 2.0 * svg::kLineTolerancePx) / scale;
  if (!(R > 0.0) || n < 4) return n;
  std::size_t first = n;  // the tail inside R
  // (The points drawn are within 100 times the view's reach: squares do not overflow.)
  auto radius = [&](std::size_t i) { return std::sqrt(x[i] * x[i] + y[i] * y[i]); };
  while (first > 0 && std::isfinite(x[first - 1]) && std::isfinite(y[first - 1]) && radius(first - 1) <= R) --first;
  const std::size_t m = n - first;
  if (m < 4) return n;
  // Along the tail (k = 0 .. m-1 for the points first + k): the angle turned about the origin,
  // one way in steps well below a half turn (the grid's points are a few degrees apart), the
  // distance of each segment k -> k+1 to the origin and the largest radius from k on.
  std::vector<double> angle(m, 0.0), dist(m - 1), beyond(m + 1, 0.0);
  for (std::size_t k = 0; k + 1 < m; ++k) {
    const double ax = x[first + k], ay = y[first + k], bx = x[first + k + 1], by = y[first + k + 1];
    const double step = std::atan2(ax * by - ay * bx, ax * bx + ay * by);
    if (!(std::fabs(step) < 0.5 * kPi) || (k > 0 && (step > 0.0) != (angle[k] > 0.0))) return n;
    angle[k + 1] = angle[k] + step;
    const double dx = bx - ax, dy = by - ay, d2 = dx * dx + dy * dy;
    const double t = d2 > 0.0 ? std::clamp(-(ax * dx + ay * dy) / d2, 0.0, 1.0) : 0.0;
    const double cx = ax + t * dx, cy = ay + t * dy;
    dist[k] = std::sqrt(cx * cx + cy * cy);
  }
  for (std::size_t k = m; k-- > 0;) beyond[k] = std::max(beyond[k + 1], radius(first + k));
  // The first e such that every point after it is closer to the origin than some full turn s .. e'
  // (e' <= e, s the latest start of a full turn ending at e') comes: it is enclosed by that turn.
  // A turn's closest approach is a sliding minimum (a queue of increasing dist).
  std::vector<std::size_t> queue;
  std::size_t head = 0, s = 0;
  double enclosed = 0.0;  // the largest closest approach of the full turns so far
  for (std::size_t e = 1; e < m; ++e) {
    while (queue.size() > head && dist[queue.back()] >= dist[e - 1]) queue.pop_back();
    queue.push_back(e - 1);
    while (s + 1 < e && std::fabs(angle[e] - angle[s + 1]) >= 2.0 * kPi) ++s;
    while (queue[head] < s) ++head;
    if (std::fabs(angle[e] - angle[s]) >= 2.0 * kPi) enclosed = std::max(enclosed, dist[queue[head]]);
    if (beyond[e + 1] < enclosed) return first + e + 1;
  }
  return n;
}

/// The closing arcs of the indentations (NyquistReport::indentations): L runs to infinity at a
/// pole on the axis and comes back along a large arc turning by `turn` (clockwise); drawn at
/// radius `radius` from arg L(before) through the turn, with an arrow at its middle, and mirrored
/// for the poles at -j w0 (the origin's arc joins the two branches itself).
void add_indentation_arcs(svg::Plot& p, const NyquistReport& r, double radius, const LineStyle& style,
                          const LineStyle& mirror_style) {
  bool labelled = false;
  for (const NyquistReport::Indentation& ind : r.indentations) {
    if (!std::isfinite(ind.turn) || !(std::abs(ind.before) > 0.0)) continue;
    const double a0 = std::arg(ind.before);
    std::vector<double> x, y, ym;
    const int n = 96;
    for (int i = 0; i <= n; ++i) {
      const cplx z = radius * std::exp(cplx(0.0, a0 + ind.turn * i / n));
      x.push_back(z.real());
      y.push_back(z.imag());
      ym.push_back(-z.imag());
    }
    const std::string label = labelled ? "" : "indentation arcs (|L| → ∞, drawn at |L| = " + fmt("%.3g", radius) + ")";
    labelled = true;
    p.add_line(x, y, style, label);
    const cplx mid = radius * std::exp(cplx(0.0, a0 + 0.5 * ind.turn));
    const cplx along = cplx(0.0, ind.turn < 0 ? -1.0 : 1.0) * mid;  // tangent in the direction of the turn
    const double size = 0.08 * radius;
    add_arrow(p, mid, along, size, style);
    if (ind.w > 0.0) {  // the pole at -j w0: the mirror image, run in the opposite sense of w
      p.add_line(x, ym, mirror_style);
      add_arrow(p, std::conj(mid), -std::conj(along), size, mirror_style);
    }
  }
}

/// Indices of the curve to draw: every point when short, else about `target` points evenly spaced
/// in log w, always keeping the first and last point.
std::vector<std::size_t> thinned_indices(const std::vector<double>& w, std::size_t target) {
  std::vector<std::size_t> idx;
  const std::size_t n = w.size();
  if (n <= target) {
    for (std::size_t i = 0; i < n; ++i) idx.push_back(i);
    return idx;
  }
  const double lo = std::log(std::max(w.front(), 1e-300)), hi = std::log(std::max(w.back(), 1e-300));
  const double step = (hi - lo) / static_cast<double>(target);
  double next = lo;
  for (std::size_t i = 0; i < n; ++i) {
    const double lw = std::log(std::max(w[i], 1e-300));
    if (i == 0 || i + 1 == n || lw >= next) {
      idx.push_back(i);
      next = lw + step;
    }
  }
  return idx;
}

void check_curve(const NyquistReport& r, const char* what) {
  if (r.w.size() != r.curve.size()) throw Error(std::string(what) + ": the report's grid and curve differ in length");
  if (r.w.empty()) throw Error(std::string(what) + ": the report has no curve (analyse with keep_curve)");
}

/// The analysis grid without w = 0 (a log axis cannot show it).
std::size_t first_positive(const NyquistReport& r) {
  std::size_t i = 0;
  while (i < r.w.size() && !(r.w[i] > 0.0)) ++i;
  return i;
}

double db(double x) { return 20.0 * std::log10(x); }

/// Frequency window of the Bode and sensitivity pictures: from a decade and a half below the first
/// feature (gain crossover, phase crossover, closest approach to -1) to a few times the frequency
/// where |L| has fallen below -40 dB for good (the delay's phase spin beyond it says nothing new).
std::pair<double, double> frequency_window(const NyquistReport& r) {
  const std::size_t i0 = first_positive(r);
  const double w_first = r.w[std::min(i0, r.w.size() - 1)], w_last = r.w.back();
  double f_lo = std::numeric_limits<double>::infinity(), f_hi = 0.0;
  auto feature = [&](double w) {
    if (std::isfinite(w) && w > 0) f_lo = std::min(f_lo, w), f_hi = std::max(f_hi, w);
  };
  for (double w : r.phase_margin_frequencies) feature(w);
  if (!r.gain_margin_frequencies.empty()) feature(r.gain_margin_frequencies.front());
  feature(r.w_min_distance);
  double loud = 0.0;  // last frequency with |L| >= 0.01
  for (std::size_t i = i0; i < r.w.size(); ++i)
    if (std::abs(r.curve[i]) >= 0.01) loud = r.w[i];
  const double lo = std::isfinite(f_lo) ? std::max(w_first, 0.03 * f_lo) : w_first;
  double hi = std::max(3.0 * loud, 3.0 * f_hi);
  if (!(hi > lo) || hi > w_last) hi = w_last;
  return {lo, hi};
}

}  // namespace

std::string bode_svg(const NyquistReport& r, const std::string& title) {
  check_curve(r, "bode plot");
  // Continuous phase on the full grid (successive points differ by a few degrees, nyquist.cpp),
  // started in (-360, 0]; the jump over an indentation (undamped mode) is the pole's -180 degrees.
  const std::size_t n = r.w.size(), i0 = first_positive(r);
  std::vector<double> phase(n, kNaN);
  double prev = kNaN;
  for (std::size_t i = i0; i < n; ++i) {
    const double a = std::arg(r.curve[i]) * 180.0 / kPi;
    if (!std::isfinite(a)) continue;
    if (!std::isfinite(prev)) {
      phase[i] = a > 0 ? a - 360.0 : a;
    } else {
      phase[i] = prev + std::remainder(a - prev, 360.0);
    }
    prev = phase[i];
  }
  const auto [wlo, whi] = frequency_window(r);
  std::vector<double> w, mag, ph;
  for (std::size_t i : thinned_indices(r.w, 4000)) {
    if (i < i0 || r.w[i] < wlo || r.w[i] > whi) continue;
    w.push_back(r.w[i]);
    mag.push_back(db(std::abs(r.curve[i])));
    ph.push_back(phase[i]);
  }
  // Phase of each crossover read from the continuous phase at the nearest grid point.
  auto phase_at = [&](double wq) {
    const auto it = std::lower_bound(r.w.begin(), r.w.end(), wq);
    std::size_t i = static_cast<std::size_t>(it - r.w.begin());
    if (i >= n) i = n - 1;
    if (i > i0 && std::fabs(r.w[i - 1] - wq) < std::fabs(r.w[i] - wq)) --i;
    const double a = std::arg(curve_at(r, wq).value_or(r.curve[i])) * 180.0 / kPi;
    // the continuous branch nearest to the grid's
    return std::isfinite(phase[i]) ? phase[i] + std::remainder(a - phase[i], 360.0) : a;
  };

  svg::Figure fig(2, 1, 860, 330);
  fig.set_title(title);
  std::string sub = r.stable ? "stable" : "UNSTABLE";
  if (!r.phase_margins_deg.empty())
    sub += ", gain crossover ω = " + fmt("%.4g", r.phase_margin_frequencies.front()) + " rad/s (PM " +
           fmt("%.3g", r.phase_margins_deg.front()) + "°)";
  if (!r.gain_margins_db.empty()) sub += ", GM = " + fmt("%.3g", r.gain_margins_db.front()) + " dB";
  // The crossover that limits the extra delay is often not the first one (margins.hpp).
  if (const DelayMargin dm = delay_margin(r); r.stable && std::isfinite(dm.margin))
    sub += ", delay margin " + fmt("%.4g", dm.margin) + " s (crossover ω = " + fmt("%.4g", dm.frequency) + " rad/s)";
  fig.set_subtitle(sub);
  svg::Plot& top = fig.panel(0, 0);
  svg::Plot& bottom = fig.panel(1, 0);
  for (svg::Plot* p : {&top, &bottom}) {
    p->set_log_x(true);
    p->set_x_range(w.front(), w.back());
  }
  top.set_y_label("|L(jω)| [dB]");
  bottom.set_y_label("arg L(jω) [deg]");
  bottom.set_x_label("ω [rad/s]");
  // Magnitude window: the region from -60 dB to the largest finite resonance, clipped at +/-120 dB
  // (an integrator or an undamped mode runs off to infinity).
  double mlo = 0.0, mhi = 0.0;
  for (double m : mag)
    if (std::isfinite(m)) mlo = std::min(mlo, std::max(m, -120.0)), mhi = std::max(mhi, std::min(m, 120.0));
  top.set_y_range(std::max(mlo, -80.0) - 5.0, mhi + 5.0);
  top.add_hline(0.0, LineStyle{"#888888", 1.0, "3 3", 1.0}, "0 dB");
  top.add_line(w, mag, LineStyle{"#1f77b4", 1.7, "", 1.0}, "|L|");
  bottom.add_line(w, ph, LineStyle{"#1f77b4", 1.7, "", 1.0}, "arg L");
  // Phase window: down to the phase a little beyond the last crossover marked (a long delay spins
  // the phase by thousands of degrees where |L| is already negligible).
  double f_hi = 0.0;
  for (std::size_t k = 0; k < r.phase_margin_frequencies.size() && k < 12; ++k) f_hi = std::max(f_hi, r.phase_margin_frequencies[k]);
  for (std::size_t k = 0; k < r.gain_margin_frequencies.size() && k < 6; ++k) f_hi = std::max(f_hi, r.gain_margin_frequencies[k]);
  double plo = std::numeric_limits<double>::infinity(), phi = -plo;
  for (std::size_t i = 0; i < ph.size(); ++i)
    if (std::isfinite(ph[i]) && (f_hi <= 0.0 || w[i] <= 1.5 * f_hi)) plo = std::min(plo, ph[i]), phi = std::max(phi, ph[i]);
  // Room above the top crossover for its "PM" label whatever the span (a long delay spins the
  // phase by thousands of degrees).
  if (plo < phi) bottom.set_y_range(plo - 60.0, phi + std::max(60.0, 0.08 * (phi - plo)));
  // -180 degrees and its 360-degree repeats, the highest few (where the crossovers that matter are).
  const double k_top = std::floor((phi + 180.0) / 360.0);
  for (double k = k_top; k >= std::ceil((plo + 180.0) / 360.0) && k > k_top - 4; --k)
    bottom.add_hline(-180.0 + 360.0 * k, LineStyle{"#888888", 1.0, "3 3", 1.0}, k == k_top ? "-180° (mod 360°)" : "");
  const LineStyle gc{"#2ca02c", 1.2, "5 3", 1.0};
  for (std::size_t k = 0; k < r.phase_margin_frequencies.size() && k < 12; ++k) {
    const double wc = r.phase_margin_frequencies[k];
    const std::string label = k == 0 ? "gain crossover (PM)" : "";
    top.add_vline(wc, gc, label);
    bottom.add_vline(wc, gc);
    top.add_markers({wc}, {0.0}, MarkerStyle{MarkerShape::circle, "#2ca02c", 8.0, 2.0, true});
    bottom.add_markers({wc}, {phase_at(wc)}, MarkerStyle{MarkerShape::circle, "#2ca02c", 8.0, 2.0, true});
    bottom.add_text(wc, phase_at(wc), "PM " + fmt("%.3g", r.phase_margins_deg[k]) + "°", "#2ca02c", svg::TextAnchor::start, 5, -6, 10);
  }
  for (std::size_t k = 0; k < r.gain_margin_frequencies.size() && k < 6; ++k) {
    const double w180 = r.gain_margin_frequencies[k];
    if (!(w180 > wlo) || w180 > whi) continue;
    const double m = -r.gain_margins_db[k];
    top.add_markers({w180}, {m}, MarkerStyle{MarkerShape::square, "#d62728", 8.0, 2.0, false},
                    k == 0 ? "phase crossover (GM)" : "");
    if (k < 1) top.add_text(w180, m, "GM " + fmt("%.3g", r.gain_margins_db[k]) + " dB", "#d62728", svg::TextAnchor::start, 6, 12, 10);
    bottom.add_markers({w180}, {phase_at(w180)}, MarkerStyle{MarkerShape::square, "#d62728", 8.0, 2.0, false});
  }
  return fig.svg();
}

std::string sensitivity_svg(const NyquistReport& r, double ms_target, double mt, const std::string& title) {
  check_curve(r, "sensitivity plot");
  const std::size_t i0 = first_positive(r);
  const auto [wlo, whi] = frequency_window(r);
  std::vector<double> w, S, T;
  for (std::size_t i : thinned_indices(r.w, 4000)) {
    if (i < i0 || r.w[i] < wlo || r.w[i] > whi) continue;
    const cplx L = r.curve[i];
    w.push_back(r.w[i]);
    S.push_back(db(1.0 / std::abs(1.0 + L)));
    T.push_back(db(std::abs(L / (1.0 + L))));
  }
  svg::Plot p;
  p.set_title(title);
  p.set_log_x(true);
  p.set_x_range(w.front(), w.back());
  p.set_x_label("ω [rad/s]");
  p.set_y_label("magnitude [dB]");
  double hi = 0.0;
  for (double v : S)
    if (std::isfinite(v)) hi = std::max(hi, std::min(v, 60.0));
  for (double v : T)
    if (std::isfinite(v)) hi = std::max(hi, std::min(v, 60.0));
  if (std::isfinite(r.ms)) hi = std::max(hi, std::min(db(r.ms), 60.0));
  p.set_y_range(-60.0, hi + 6.0);
  p.add_line(w, S, LineStyle{"#1f77b4", 1.7, "", 1.0}, "|S| = |1/(1+L)|");
  p.add_line(w, T, LineStyle{"#ff7f0e", 1.7, "", 1.0}, "|T| = |L/(1+L)|");
  if (std::isfinite(r.ms) && r.ms > 0)
    p.add_hline(db(r.ms), LineStyle{"#1f77b4", 1.1, "6 3", 1.0}, "achieved Ms = " + fmt("%.4g", r.ms) + " (" + fmt("%.3g", db(r.ms)) + " dB)");
  if (std::isfinite(ms_target) && ms_target > 1.0)
    p.add_hline(db(ms_target), LineStyle{"#d62728", 1.1, "2 3", 1.0}, "target Ms = " + fmt("%.4g", ms_target));
  if (std::isfinite(mt) && mt > 0)
    p.add_hline(db(mt), LineStyle{"#ff7f0e", 1.1, "6 3", 1.0}, "Mt = " + fmt("%.4g", mt) + " (" + fmt("%.3g", db(mt)) + " dB)");
  p.set_legend(svg::LegendPlace::bottom_right);
  return svg::to_svg(p, 860, 480);
}

std::string nyquist_svg(const NyquistReport& r, double ms_target, const std::string& title) {
  if (r.w.size() != r.curve.size())
    throw Error("nyquist plot: the report's grid and curve differ in length");
  if (r.w.empty()) throw Error("nyquist plot: the report has no curve (analyse with keep_curve)");
  double ms = ms_target;
  if (!(std::isfinite(ms) && ms > 1.0)) ms = std::isfinite(r.ms) && r.ms > 1.0 ? r.ms : 2.0;
  const double rc = 1.0 / ms;

  // Window of the global view. Points of the curve farther than `far` are the branches that run
  // off to infinity (integrator as w -> 0, undamped modes): they are dropped, which also keeps a
  // straight chord from being drawn across a pole (the grid jumps over each indentation).
  // The view holds every finite resonance loop - local maxima of |L| up to 1e3 - and at least
  // |L| <= 4, which shows the unit circle, the Ms circle and how the curve approaches them.
  const std::size_t n = r.w.size();
  std::vector<double> mag(n);  // |L|, once per point
  for (std::size_t i = 0; i < n; ++i) mag[i] = std::abs(r.curve[i]);
  double cap = 4.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double m = mag[i];
    if (!std::isfinite(m) || m > 1e3) continue;
    const bool peak = (i == 0 || m >= mag[i - 1]) && (i + 1 == n || m >= mag[i + 1]);
    if (peak) cap = std::max(cap, 1.05 * m);
  }
  const double far = 100.0 * cap;
  std::vector<double> x(n), y(n), ym(n);
  double xlo = -1.0 - rc - 0.1, xhi = 1.1, yhi = 1.1;  // unit circle, -1 and the Ms circle
  for (std::size_t i = 0; i < n; ++i) {
    const cplx L = r.curve[i];
    const double m = mag[i];
    if (!std::isfinite(m) || m > far) {
      x[i] = y[i] = ym[i] = kNaN;
      continue;
    }
    x[i] = L.real();
    y[i] = L.imag();
    ym[i] = -L.imag();
    if (m <= cap) {
      xlo = std::min(xlo, x[i]);
      xhi = std::max(xhi, x[i]);
      yhi = std::max(yhi, std::fabs(y[i]));
    }
  }
  const double pad = 0.05 * std::max(xhi - xlo, 2.0 * yhi);

  const std::optional<cplx> closest = curve_at(r, r.w_min_distance);
  const LineStyle curve{"#1f77b4", 1.8, "", 1.0};
  const LineStyle mirror{"#1f77b4", 1.3, "6 4", 0.45};
  const LineStyle ms_style{"#d62728", 1.6, "", 1.0};
  const LineStyle unit{"#888888", 1.0, "3 3", 1.0};
  const LineStyle axis{"#b0b0b0", 1.0, "", 1.0};
  const MarkerStyle minus_one{MarkerShape::plus, "#000000", 12.0, 2.0, false};
  const MarkerStyle touch{MarkerShape::circle, "#2ca02c", 8.0, 2.0, true};
  const std::string ms_label = "Ms circle (Ms = " + fmt("%.3g", ms) + ")";

  svg::Figure fig(1, 2, 540, 520);
  // A measured plant's verdict holds within its band only: the title says so.
  fig.set_title(r.verdict_scope.empty() ? title : title + " (stable " + r.verdict_scope + ")");
  std::string sub = r.stable ? "stable" : !r.certified ? "not certified (measured band too short)" : "UNSTABLE";
  sub += ": P = " + std::to_string(r.rhp_poles) + ", ccw encirclements = " +
         (r.winding_determined ? std::to_string(r.encirclements_ccw) : std::string("not determined"));
  if (std::isfinite(r.ms)) sub += ", achieved Ms = " + fmt("%.4g", r.ms);
  if (!r.gain_margins_db.empty()) sub += ", GM = " + fmt("%.3g", r.gain_margins_db.front()) + " dB";
  fig.set_subtitle(sub);

  for (int k = 0; k < 2; ++k) {
    svg::Plot& p = fig.panel(0, k);
    const bool zoom = k == 1;
    p.set_title(zoom ? "near -1" : "Nyquist plot of L(s), arrows: increasing ω");
    p.set_x_label("Re L(jω)");
    p.set_y_label("Im L(jω)");
    p.set_equal_aspect(true);
    if (zoom) {
      const double h = 2.5 * rc;
      p.set_x_range(-1.0 - h, -1.0 + h);
      p.set_y_range(-h, h);
    } else {
      p.set_x_range(xlo - pad, xhi + pad);
      p.set_y_range(-yhi - pad, yhi + pad);
    }
    p.add_hline(0.0, axis);
    p.add_vline(0.0, axis);
    p.add_circle(0.0, 0.0, 1.0, unit, "none", 0.0, zoom ? "" : "unit circle");
    p.add_circle(-1.0, 0.0, rc, ms_style, "#d62728", 0.08, ms_label);
    {
      double x0 = xlo - pad, x1 = xhi + pad, y0 = -yhi - pad, y1 = yhi + pad;
      if (zoom) {
        x0 = -1.0 - 2.5 * rc;
        x1 = -1.0 + 2.5 * rc;
        y0 = -2.5 * rc;
        y1 = 2.5 * rc;
      }
      // The arrows are placed on the whole curve and drawn over it.
      std::vector<Mark> arrows;
      const std::vector<double> length = visible_lengths(x, y, x0, x1, y0, y1);
      add_direction_arrows(arrows, x, y, length, false, x0, x1, y0, y1, curve);
      // The mirror image (ym = -y) in a window symmetric about the real axis: the same segments
      // are visible, of the same lengths.
      add_direction_arrows(arrows, x, ym, y0 == -y1 ? length : visible_lengths(x, ym, x0, x1, y0, y1), true, x0, x1,
                           y0, y1, mirror);
      const svg::PanelGeometry g = fig.geometry(0, k);
      const std::size_t keep = visible_count(x, y, 0.5 * curve.width, g.width / (g.x_max - g.x_min));
      std::vector<double> xm(x.begin(), x.begin() + keep);
      if (zoom) {  // the last panel: the curve's arrays are handed over
        for (std::vector<double>* v : {&x, &y, &ym}) v->resize(keep);
        p.add_line(std::move(xm), std::move(ym), mirror);
        p.add_line(std::move(x), std::move(y), curve);
      } else {
        p.add_line(std::move(xm), std::vector<double>(ym.begin(), ym.begin() + keep), mirror, "ω < 0");
        p.add_line(std::vector<double>(x.begin(), x.begin() + keep), std::vector<double>(y.begin(), y.begin() + keep),
                   curve, "L(jω), ω > 0");
      }
      for (Mark& m : arrows) p.add_line(std::move(m.x), std::move(m.y), m.style);
      // The arcs at infinity, inside the global view (between the unit circle and the frame).
      const double room = std::min({std::abs(x0), x1, y1});
      if (!zoom) add_indentation_arcs(p, r, std::max(1.15, 0.85 * room), LineStyle{"#9467bd", 1.4, "5 3", 1.0},
                                      LineStyle{"#9467bd", 1.1, "5 3", 0.45});
    }
    p.add_markers({-1.0}, {0.0}, minus_one, "-1");
    if (closest) {
      const LineStyle link{"#2ca02c", 1.2, "2 2", 1.0};
      p.add_line({-1.0, closest->real()}, {0.0, closest->imag()}, link);
      p.add_markers({closest->real()}, {closest->imag()}, touch,
                    zoom ? "closest: |1+L| = " + fmt("%.4g", r.min_distance) + " at ω = " + fmt("%.4g", r.w_min_distance)
                         : "");
    }
  }
  return fig.svg();
}

std::string response_svg(const std::vector<double>& t, const std::vector<std::vector<double>>& outputs,
                         const std::vector<std::string>& output_labels, const std::vector<double>& u,
                         const std::vector<double>* reference, const std::string& title) {
  if (outputs.size() != output_labels.size()) throw Error("response plot: one label per output is needed");
  for (const auto& y : outputs)
    if (y.size() != t.size()) throw Error("response plot: every output needs one value per time point");
  if (u.size() != t.size()) throw Error("response plot: the control effort needs one value per time point");
  if (reference && reference->size() != t.size())
    throw Error("response plot: the reference needs one value per time point");

  svg::Figure fig(2, 1, 860, 330);
  fig.set_title(title);
  svg::Plot& top = fig.panel(0, 0);
  top.set_y_label("y [units of x]");
  if (reference) top.add_line(t, *reference, LineStyle{"#000000", 1.2, "6 4", 0.8}, "reference");
  for (std::size_t i = 0; i < outputs.size(); ++i)
    top.add_line(t, outputs[i], LineStyle{svg::palette(i), 1.7, "", 1.0}, output_labels[i]);
  svg::Plot& bottom = fig.panel(1, 0);
  bottom.set_x_label("t [s]");
  bottom.set_y_label("u [units of the force b u]");
  bottom.add_line(t, u, LineStyle{"#9467bd", 1.5, "", 1.0}, "u(t)");
  // Same time axis on both panels, so that features line up.
  double t0 = std::numeric_limits<double>::infinity(), t1 = -t0;
  for (double v : t)
    if (std::isfinite(v)) t0 = std::min(t0, v), t1 = std::max(t1, v);
  if (t1 > t0) {
    top.set_x_range(t0, t1);
    bottom.set_x_range(t0, t1);
  }
  return fig.svg();
}

namespace {

/// One root map: closed-loop roots 'x' (both of each pair), open-loop poles 'o', damping rays, the
/// imaginary axis and the essential abscissa, in the window [x0, x1] x [-Y, Y].
void fill_root_map(svg::Plot& p, const std::vector<std::complex<double>>& roots, std::optional<double> ess,
                   const std::vector<std::complex<double>>& open_loop, double x0, double x1, double Y) {
  p.set_x_label("Re s [rad/s]");
  p.set_y_label("Im s [rad/s]");
  p.set_x_range(x0, x1);
  p.set_y_range(-Y, Y);
  // Damping-ratio rays s = r (-zeta + j sqrt(1 - zeta^2)), drawn long and clipped.
  const LineStyle guide{"#aaaaaa", 1.0, "4 3", 1.0};
  const double R = 10.0 * std::max(Y, std::max(std::fabs(x0), std::fabs(x1)));
  bool first = true;
  for (double z : {0.05, 0.1, 0.3}) {
    const double c = -z * R, d = std::sqrt(1.0 - z * z) * R;
    p.add_line({0.0, c}, {0.0, d}, guide, first ? "damping ratio 0.05, 0.1, 0.3" : "");
    p.add_line({0.0, c}, {0.0, -d}, guide);
    first = false;
    // Label each ray just inside where it leaves the window: through the top or the left side.
    const double slope = std::sqrt(1.0 - z * z) / z;  // Im / |Re| along the ray
    const std::string label = "ζ = " + fmt("%g", z);
    if (-0.93 * Y / slope > x0) p.add_text(-0.93 * Y / slope, 0.93 * Y, label, "#777777", svg::TextAnchor::end, -3, 0, 10);
    else if (x0 < 0.0 && -x0 * slope < Y) p.add_text(x0, -x0 * slope, label, "#777777", svg::TextAnchor::start, 4, -4, 10);
  }
  p.add_hline(0.0, LineStyle{"#b0b0b0", 1.0, "", 1.0});
  p.add_vline(0.0, LineStyle{"#333333", 2.0, "", 1.0}, "imaginary axis");
  if (ess && std::isfinite(*ess))
    p.add_vline(*ess, LineStyle{"#ff7f0e", 1.6, "7 4", 1.0}, "essential spectrum, Re s = " + fmt("%.4g", *ess) + " rad/s");
  auto both = [](const std::vector<std::complex<double>>& z, std::vector<double>& re, std::vector<double>& im) {
    for (const auto& s : z) {
      if (!std::isfinite(s.real()) || !std::isfinite(s.imag())) continue;
      re.push_back(s.real());
      im.push_back(s.imag());
      if (s.imag() != 0.0) {
        re.push_back(s.real());
        im.push_back(-s.imag());
      }
    }
  };
  std::vector<double> ore, oim, re, im;
  both(open_loop, ore, oim);
  both(roots, re, im);
  if (!ore.empty()) p.add_markers(ore, oim, MarkerStyle{MarkerShape::circle, "#1f77b4", 9.0, 1.6, false}, "open-loop poles");
  p.add_markers(re, im, MarkerStyle{MarkerShape::cross, "#d62728", 10.0, 2.0, false}, "closed-loop roots");
}

/// Window holding the points (and the imaginary axis), with a margin; never degenerate.
void window_of(const std::vector<std::complex<double>>& pts, std::optional<double> ess, double& x0, double& x1,
               double& Y) {
  double xlo = 0.0, xhi = 0.0, ymax = 0.0;
  for (const auto& s : pts) {
    if (!std::isfinite(s.real()) || !std::isfinite(s.imag())) continue;
    xlo = std::min(xlo, s.real());
    xhi = std::max(xhi, s.real());
    ymax = std::max(ymax, std::fabs(s.imag()));
  }
  if (ess && std::isfinite(*ess)) xlo = std::min(xlo, *ess), xhi = std::max(xhi, *ess);
  const double span = std::max({xhi - xlo, 0.05 * ymax, 1e-3});
  x0 = xlo - 0.12 * span;
  x1 = xhi + 0.12 * span;
  Y = ymax > 0.0 ? 1.12 * ymax : std::max(1.0, 0.5 * (x1 - x0));
}

}  // namespace

std::string poles_svg(const std::vector<std::complex<double>>& roots, std::optional<double> essential_abscissa,
                      const std::string& title, const std::vector<std::complex<double>>& open_loop) {
  double x0, x1, Y;
  std::vector<std::complex<double>> all = roots;
  all.insert(all.end(), open_loop.begin(), open_loop.end());
  window_of(all, essential_abscissa, x0, x1, Y);
  if (open_loop.empty()) {
    svg::Plot p;
    p.set_title(title);
    fill_root_map(p, roots, essential_abscissa, open_loop, x0, x1, Y);
    return svg::to_svg(p, 760, 560);
  }
  // Second panel: the structural modes, i.e. the band |Im s| <= 1.3 max |Im| of the open-loop
  // poles, with every root and pole inside that band (a fast controller root or a far delay root
  // would otherwise squeeze the modes onto the origin).
  double wmax = 0.0;
  for (const auto& s : open_loop)
    if (std::isfinite(s.imag())) wmax = std::max(wmax, std::fabs(s.imag()));
  if (wmax == 0.0)
    for (const auto& s : open_loop)
      if (std::isfinite(s.real())) wmax = std::max(wmax, std::fabs(s.real()));
  std::vector<std::complex<double>> near;
  for (const auto& s : all)
    if (std::fabs(s.imag()) <= 1.3 * wmax && std::fabs(s.real()) <= 3.0 * std::max(wmax, 1e-9)) near.push_back(s);
  double zx0, zx1, zY;
  window_of(near, std::nullopt, zx0, zx1, zY);
  zY = std::max(zY, 1.3 * wmax);
  svg::Figure fig(1, 2, 560, 540);
  fig.set_title(title);
  fig.set_subtitle("x: closed-loop roots, o: open-loop poles");
  svg::Plot& a = fig.panel(0, 0);
  a.set_title("all reported roots");
  fill_root_map(a, roots, essential_abscissa, open_loop, x0, x1, Y);
  svg::Plot& b = fig.panel(0, 1);
  b.set_title("structural modes (|Im s| <= " + fmt("%.3g", 1.3 * wmax) + " rad/s)");
  const bool ess_in = essential_abscissa && *essential_abscissa >= zx0 && *essential_abscissa <= zx1;
  fill_root_map(b, roots, ess_in ? essential_abscissa : std::nullopt, open_loop, zx0, zx1, zY);
  return fig.svg();
}

std::string convergence_svg(const std::string& title, const std::vector<std::string>& labels,
                            const std::vector<std::vector<std::pair<double, double>>>& series) {
  if (labels.size() != series.size()) throw Error("convergence plot: one label per series is needed");
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  bool positive = true;
  for (const auto& s : series)
    for (const auto& [e, b] : s) {
      if (!std::isfinite(e) || !std::isfinite(b)) continue;
      positive = positive && b > 0.0;
      lo = std::min(lo, b);
      hi = std::max(hi, b);
    }
  const bool log_y = positive && lo <= hi && hi > 100.0 * lo;

  svg::Plot p;
  p.set_title(title);
  p.set_x_label("evaluations");
  p.set_y_label(log_y ? "best objective so far (log scale)" : "best objective so far");
  p.set_log_y(log_y);
  for (std::size_t i = 0; i < series.size(); ++i) {
    // Best-so-far is a staircase: it keeps its value until the next improvement.
    const std::string dash = i < 10 ? "" : (i < 20 ? "6 3" : "2 2");
    p.add_steps(series[i], LineStyle{svg::palette(i), 1.8, dash, 1.0}, labels[i]);
  }
  return svg::to_svg(p, 820, 520);
}

}  // namespace receptune
