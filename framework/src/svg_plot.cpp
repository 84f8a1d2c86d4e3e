// SVG plotting (see svg_plot.hpp for what is guaranteed). Layout, in one panel cell:
//   title | plot area with grid, data (clipped), frame, ticks | x label below, y label at left.
// Geometry is computed in "axis space" (the value, or log10 of it on a log axis) and then in
// normalised coordinates u, v in [0, 1] over the plot area; clipping happens there, so even 1e300
// never becomes a pixel coordinate.
#include <receptune/svg_plot.hpp>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string_view>
#include <utility>

#include <receptune/error.hpp>

#include "batch_pool.hpp"

namespace receptune::svg {

namespace {

constexpr double kFont = 12.0;        // tick labels, legend
constexpr double kCharWidth = 0.58;   // average advance of a sans-serif glyph, in font sizes
constexpr double kOccupancyStepPx = 0.35;  // the legend's occupancy samples a line in steps of this (pixels)
constexpr double kHugePx = 2.0e4;     // beyond this a circle is drawn as a clipped polygon

/// Appends x with 2 decimals to `out` (no temporary string: a path appends thousands of them).
void append_num(std::string& out, double x) {
  char buf[352];  // the longest finite double in fixed notation with 2 decimals, and more
  if (std::fabs(x) < 5e-3) x = 0.0;  // no "-0.00"
  // The same characters as printf("%.2f") (std::to_chars is specified so), without printf's
  // arbitrary-precision path: it was a sixth of a whole `design` process's CPU time.
  const std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, x, std::chars_format::fixed, 2);
  out.append(buf, r.ptr);
}

std::string num(double x) {
  std::string s;
  append_num(s, x);
  return s;
}

/// Width of a text in pixels, estimated from its code points (no font metrics in SVG).
double text_width(const std::string& s, double font_size) {
  std::size_t points = 0;
  for (unsigned char c : s)
    if ((c & 0xC0) != 0x80) ++points;
  return static_cast<double>(points) * font_size * kCharWidth;
}

std::string anchor_name(TextAnchor a) {
  switch (a) {
    case TextAnchor::middle: return "middle";
    case TextAnchor::end: return "end";
    default: return "start";
  }
}

std::string stroke_attributes(const LineStyle& s) {
  std::string a = " stroke=\"" + escape_xml(s.color) + "\" stroke-width=\"" + num(s.width) + "\"";
  if (!s.dash.empty()) a += " stroke-dasharray=\"" + escape_xml(s.dash) + "\"";
  if (s.opacity < 1.0) a += " stroke-opacity=\"" + num(s.opacity) + "\"";
  return a;
}

/// An unfilled path with path data d (none when d is empty), appended piece by piece: the path
/// data, the bulk of a picture, is copied once.
void append_line_path(std::string& s, const LineStyle& style, const char* attributes, const std::string& d) {
  if (d.empty()) return;
  s += "<path fill=\"none\"";
  s += stroke_attributes(style);
  s += attributes;
  s += " d=\"";
  s += d;
  s += "\"/>\n";
}

/// Liang-Barsky: clip the segment p0-p1 to the unit square; false when nothing is left.
bool clip_segment(double& u0, double& v0, double& u1, double& v1) {
  double t0 = 0.0, t1 = 1.0;
  const double du = u1 - u0, dv = v1 - v0;
  const std::array<double, 4> p{-du, du, -dv, dv};
  const std::array<double, 4> q{u0, 1.0 - u0, v0, 1.0 - v0};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0.0) {
      if (q[i] < 0.0) return false;
      continue;
    }
    const double t = q[i] / p[i];
    if (p[i] < 0.0) {
      if (t > t1) return false;
      t0 = std::max(t0, t);
    } else {
      if (t < t0) return false;
      t1 = std::min(t1, t);
    }
  }
  const double a = u0, b = v0;
  u0 = a + t0 * du;
  v0 = b + t0 * dv;
  u1 = a + t1 * du;
  v1 = b + t1 * dv;
  return true;
}

/// Sutherland-Hodgman: clip a polygon (normalised coordinates) to the unit square.
std::vector<std::pair<double, double>> clip_polygon(std::vector<std::pair<double, double>> poly) {
  for (int edge = 0; edge < 4 && !poly.empty(); ++edge) {
    const int axis = edge / 2;               // 0: u, 1: v
    const double bound = (edge % 2 == 0) ? 0.0 : 1.0;
    auto coord = [axis](const std::pair<double, double>& p) { return axis == 0 ? p.first : p.second; };
    auto inside = [&](const std::pair<double, double>& p) {
      return edge % 2 == 0 ? coord(p) >= bound : coord(p) <= bound;
    };
    std::vector<std::pair<double, double>> out;
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const auto& a = poly[i];
      const auto& b = poly[(i + 1) % poly.size()];
      const bool ia = inside(a), ib = inside(b);
      if (ia) out.push_back(a);
      if (ia != ib) {
        const double t = (bound - coord(a)) / (coord(b) - coord(a));
        out.emplace_back(a.first + t * (b.first - a.first), a.second + t * (b.second - a.second));
      }
    }
    poly.swap(out);
  }
  return poly;
}

/// Floor/ceil that do not move a value sitting on an integer up to rounding (log10(1000) = 2.99..).
double floor_tol(double x) { return std::floor(x + 1e-9 * std::max(1.0, std::fabs(x))); }
double ceil_tol(double x) { return std::ceil(x - 1e-9 * std::max(1.0, std::fabs(x))); }

std::string tidy_exponent(std::string s) {
  // "2e+05" -> "2e5", "1e-05" -> "1e-5"
  const auto e = s.find('e');
  if (e == std::string::npos) return s;
  std::string mant = s.substr(0, e), ex = s.substr(e + 1);
  bool neg = false;
  if (!ex.empty() && (ex[0] == '+' || ex[0] == '-')) {
    neg = ex[0] == '-';
    ex.erase(0, 1);
  }
  while (ex.size() > 1 && ex[0] == '0') ex.erase(0, 1);
  return mant + "e" + (neg ? "-" : "") + ex;
}

struct AxisFrame {
  double a0 = 0, a1 = 1;  // range in axis space
  bool log = false;
  std::vector<double> ticks;        // axis space
  std::vector<std::string> labels;  // SVG text content (escaped / with tspans)
  std::vector<double> minor;        // axis space
};

double to_axis(double value, bool log) {
  if (!log) return value;
  return value > 0.0 ? std::log10(value) : std::numeric_limits<double>::quiet_NaN();
}

/// Automatic range in axis space: the data extent widened to ticks.
void auto_range(double lo, double hi, bool log, int target, double& a0, double& a1) {
  if (!(lo <= hi)) {  // no data
    a0 = 0.0;
    a1 = 1.0;
    return;
  }
  if (log) {
    a0 = floor_tol(lo);
    a1 = ceil_tol(hi);
    if (a1 <= a0) {
      a0 -= 1.0;
      a1 += 1.0;
    }
    return;
  }
  if (hi - lo <= 1e-12 * std::max(std::fabs(lo), std::fabs(hi))) {
    const double pad = lo == 0.0 ? 1.0 : 0.1 * std::fabs(lo);
    lo -= pad;
    hi += pad;
  }
  // Widen to multiples of the step; the widened range may call for a larger step: repeat until
  // both ends sit on ticks of the final step (steps only grow, so this ends quickly).
  a0 = lo;
  a1 = hi;
  for (int it = 0; it < 4; ++it) {
    const double step = nice_step(a1 - a0, target);
    const double n0 = floor_tol(lo / step), n1 = ceil_tol(hi / step);
    a0 = n0 * step;
    a1 = n1 * step;
    if (nice_step(a1 - a0, target) == step) break;
  }
}

void make_ticks(AxisFrame& ax, int target) {
  ax.ticks.clear();
  ax.labels.clear();
  ax.minor.clear();
  if (!ax.log) {
    ax.ticks = nice_ticks(ax.a0, ax.a1, target);
    ax.labels = tick_labels(ax.ticks, nice_step(ax.a1 - ax.a0, target));
    return;
  }
  const double k0 = ceil_tol(ax.a0), k1 = floor_tol(ax.a1);
  const int decades = static_cast<int>(k1 - k0) + 1;
  if (decades >= 3) {
    const int stride = std::max(1, static_cast<int>(std::ceil(decades / static_cast<double>(target))));
    for (double k = k0; k <= k1 + 0.5; k += stride) ax.ticks.push_back(k);
    if (stride == 1 && ax.a1 - ax.a0 <= 8.5)
      for (double k = std::floor(ax.a0); k <= ax.a1; k += 1.0)
        for (int m = 2; m <= 9; ++m) {
          const double a = k + std::log10(static_cast<double>(m));
          if (a >= ax.a0 && a <= ax.a1) ax.minor.push_back(a);
        }
    for (double k : ax.ticks) {
      const int e = static_cast<int>(std::lround(k));
      if (e >= -3 && e <= 4) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%g", std::pow(10.0, e));
        ax.labels.emplace_back(buf);
      } else {
        ax.labels.push_back("10<tspan dy=\"-0.45em\" font-size=\"75%\">" + std::to_string(e) + "</tspan>");
      }
    }
    return;
  }
  // Few decades: 1, 2, 5 times each power of ten, labelled as plain numbers.
  std::vector<double> values;
  for (double k = std::floor(ax.a0) - 1; k <= ax.a1 + 1; k += 1.0)
    for (double m : {1.0, 2.0, 5.0}) {
      const double a = k + std::log10(m);
      if (a >= ax.a0 - 1e-9 && a <= ax.a1 + 1e-9) values.push_back(std::pow(10.0, k) * m);
    }
  if (values.size() < 2) {  // less than a factor of 2.5: linear nice ticks of the values
    const double v0 = std::pow(10.0, ax.a0), v1 = std::pow(10.0, ax.a1);
    values = nice_ticks(v0, v1, target);
  }
  for (double v : values) ax.ticks.push_back(std::log10(v));
  // Labels: %g with as many digits as the closest pair of values needs.
  for (double v : values) {
    std::string best;
    for (int p = 1; p <= 15; ++p) {
      char buf[40];
      std::snprintf(buf, sizeof buf, "%.*g", p, v);
      best = buf;
      if (std::fabs(std::strtod(buf, nullptr) - v) <= 1e-9 * std::fabs(v)) break;
    }
    ax.labels.push_back(tidy_exponent(best));
  }
  for (double k = std::floor(ax.a0); k <= ax.a1; k += 1.0)
    for (int m : {3, 4, 6, 7, 8, 9}) {
      const double a = k + std::log10(static_cast<double>(m));
      if (a >= ax.a0 && a <= ax.a1) ax.minor.push_back(a);
    }
}

/// The legend's placement: the drawn points (sampled along lines, markers weighted) that fall in
/// each of its candidate boxes (top right, top left, bottom right, bottom left), counted as they
/// are drawn.
struct CornerCounts {
  std::array<std::array<double, 4>, 4> box{};  // x0, x1, y0, y1 of each candidate
  std::array<std::size_t, 4> count{};
  void add(double x, double y, std::size_t weight = 1) {
    for (std::size_t c = 0; c < 4; ++c)
      if (x >= box[c][0] && x <= box[c][1] && y >= box[c][2] && y <= box[c][3]) count[c] += weight;
  }
};

/// Collects a path "M x y L x y ..." from clipped segments, written at the picture's resolution
/// (kLineTolerancePx, svg_plot.hpp): a point is left out when the segment from the last point
/// written to a later one passes within the tolerance of every point in between. Streaming, one
/// pass: the directions from the last point written whose segments pass close enough to each
/// point so far form a cone (a point at distance d allows directions within asin(tol / d) of its
/// own), narrowed at every point; the next point is taken as the segment's new end when its
/// direction is inside the cone and it is at least as far as every point in between (a curve
/// that turns back is not cut short), else the previous point is written and starts the next
/// segment. The first and last point of every subpath - where the line enters or leaves the plot
/// area, or is broken by a non-finite point - are always written.
class PathBuilder {
 public:
  /// occupancy, when given, counts points along the drawn path (every few pixels), for the
  /// legend placement.
  PathBuilder(double left, double top, double w, double h, CornerCounts* occupancy = nullptr)
      : left_(left), top_(top), w_(w), h_(h), occ_(occupancy) {}

  /// Add the segment (u0,v0)-(u1,v1) (normalised, already clipped).
  // Distances are compared squared (no hypot per point: pixel coordinates are far from overflow).
  void segment(double u0, double v0, double u1, double v1) {
    const double x0 = left_ + u0 * w_, y0 = top_ + (1.0 - v0) * h_;
    const double x1 = left_ + u1 * w_, y1 = top_ + (1.0 - v1) * h_;
    if (!open_ || squared(x0 - end_x_, y0 - end_y_) > 1e-12) {
      finish();
      start(x0, y0);
      last_x_ = x0;
      last_y_ = y0;
      open_ = true;
      note(x0, y0, x0, y0);
    }
    end_x_ = x1;
    end_y_ = y1;
    line_to(x1, y1);
    // The legend's occupancy follows the path in steps of at least kOccupancyStepPx, whatever is
    // left out of the written path.
    if (squared(x1 - last_x_, y1 - last_y_) >= kOccupancyStepPx * kOccupancyStepPx) {
      note(last_x_, last_y_, x1, y1);
      last_x_ = x1;
      last_y_ = y1;
    }
  }
  void break_line() { finish(); }
  std::string take() {
    finish();
    return std::move(d_);
  }

 private:
  static double squared(double dx, double dy) { return dx * dx + dy * dy; }
  // A line-to whose text repeats the point before (closer than the 2 decimals) is left out.
  void point(char command, double x, double y) {
    const std::size_t at = d_.size();
    d_ += command;
    append_num(d_, x);
    d_ += ' ';
    append_num(d_, y);
    const std::string_view text(d_.data() + at + 1, d_.size() - at - 1);
    if (command == 'L' && text == last_text_) d_.resize(at);
    else last_text_.assign(text);
  }
  void start(double x, double y) {
    point('M', x, y);
    ax_ = x;
    ay_ = y;
    pending_ = false;
    restart_cone();
  }
  void restart_cone() {
    cone_ = false;
    empty_ = false;
    reach2_ = 0.0;
  }
  // (x, y) is the latest point of the open subpath: the pending end of the segment from the last
  // point written (ax_, ay_), or, when the pending end is not good enough, after it.
  void line_to(double x, double y) {
    if (pending_) {
      const double pdx = px_ - ax_, pdy = py_ - ay_;
      narrow(pdx, pdy, squared(pdx, pdy));  // the pending end becomes a point in between
      const double dx = x - ax_, dy = y - ay_;
      // Points in between within the tolerance of the last written are within it of any segment
      // from there: only the others (those that narrowed the cone) constrain the new end.
      if (cone_ && !(squared(dx, dy) >= reach2_ && inside(dx, dy))) {
        point('L', px_, py_);
        ax_ = px_;
        ay_ = py_;
        restart_cone();
      }
    } else if (x == ax_ && y == ay_) {
      return;  // nothing drawn yet from the subpath's first point
    }
    px_ = x;
    py_ = y;
    pending_ = true;
  }
  // Directions (dx, dy) from the last point written are kept as the tangent of their angle to the
  // cone's reference direction e (that of the first point that narrowed it): each point's cone is
  // within 90 degrees of its own direction, so a direction more than 90 degrees from e is outside.
  bool inside(double dx, double dy) const {
    if (empty_) return false;
    const double c = ex_ * dx + ey_ * dy, s = ex_ * dy - ey_ * dx;
    return c > 0.0 && s >= lo_ * c && s <= hi_ * c;
  }
  void narrow(double dx, double dy, double d2) {
    constexpr double tol2 = kLineTolerancePx * kLineTolerancePx;
    if (d2 <= tol2 || empty_) return;
    reach2_ = std::max(reach2_, d2);
    const double t = kLineTolerancePx / std::sqrt(d2 - tol2);  // tan of the allowed deviation
    if (!cone_) {
      const double d = std::sqrt(d2);
      ex_ = dx / d;
      ey_ = dy / d;
      lo_ = -t;
      hi_ = t;
      cone_ = true;
      return;
    }
    const double c = ex_ * dx + ey_ * dy, s = ex_ * dy - ey_ * dx;
    if (!(c > 0.0)) {
      empty_ = true;  // (a cone within 90 degrees of e could still meet it: writing more is safe)
      return;
    }
    const double f = s / c;  // tan of the point's angle to e; tan(a +/- b) with a bound at 90 degrees
    const double up = 1.0 - f * t, down = 1.0 + f * t;
    if (up > 0.0) hi_ = std::min(hi_, (f + t) / up);
    if (down > 0.0) lo_ = std::max(lo_, (f - t) / down);
    if (lo_ > hi_) empty_ = true;
  }
  void finish() {
    if (open_) {
      if (end_x_ != last_x_ || end_y_ != last_y_) note(last_x_, last_y_, end_x_, end_y_);
      if (pending_) point('L', px_, py_);
      pending_ = false;
    }
    open_ = false;
  }
  void note(double xa, double ya, double xb, double yb) {
    if (!occ_) return;
    const double dx = xb - xa, dy = yb - ya;  // pixels: no overflow
    const int n = 1 + static_cast<int>(std::sqrt(dx * dx + dy * dy) / 8.0);
    for (int k = 1; k <= n; ++k) occ_->add(xa + (xb - xa) * k / n, ya + (yb - ya) * k / n);
  }
  double left_, top_, w_, h_;
  CornerCounts* occ_;
  std::string d_, last_text_;
  bool open_ = false;
  double last_x_ = 0, last_y_ = 0, end_x_ = 0, end_y_ = 0;  // occupancy: last step noted, subpath's end
  // The written path: last point written, the pending end, the cone (reference e, tangent bounds).
  double ax_ = 0, ay_ = 0, px_ = 0, py_ = 0;
  bool pending_ = false, cone_ = false, empty_ = false;
  double ex_ = 1, ey_ = 0, lo_ = 0, hi_ = 0, reach2_ = 0;
};

std::string marker_shape_svg(const MarkerStyle& m, double x, double y) {
  const double s = 0.5 * m.size;
  switch (m.shape) {
    case MarkerShape::cross:
      return "M" + num(x - s) + " " + num(y - s) + "L" + num(x + s) + " " + num(y + s) + "M" + num(x - s) + " " +
             num(y + s) + "L" + num(x + s) + " " + num(y - s);
    case MarkerShape::plus:
      return "M" + num(x - s) + " " + num(y) + "L" + num(x + s) + " " + num(y) + "M" + num(x) + " " + num(y - s) +
             "L" + num(x) + " " + num(y + s);
    default: return {};
  }
}

std::string marker_element(const MarkerStyle& m, double x, double y) {
  const std::string color = escape_xml(m.color);
  const std::string fill = m.filled || m.shape == MarkerShape::dot ? color : "none";
  const double s = 0.5 * m.size;
  switch (m.shape) {
    case MarkerShape::circle:
    case MarkerShape::dot:
      return "<circle cx=\"" + num(x) + "\" cy=\"" + num(y) + "\" r=\"" +
             num(m.shape == MarkerShape::dot ? 0.6 * s : s) + "\" fill=\"" + fill + "\"/>";
    case MarkerShape::square:
      return "<rect x=\"" + num(x - s) + "\" y=\"" + num(y - s) + "\" width=\"" + num(2 * s) + "\" height=\"" +
             num(2 * s) + "\" fill=\"" + fill + "\"/>";
    default: return "<path d=\"" + marker_shape_svg(m, x, y) + "\"/>";
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Free helpers

const std::string& palette(std::size_t i) {
  static const std::array<std::string, 10> colors{"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                                  "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
  return colors[i % colors.size()];
}

double nice_step(double range, int target) {
  if (!(range > 0.0) || !std::isfinite(range)) return 1.0;
  const double raw = range / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double r = raw / mag;  // in [1, 10)
  // Nearest of 1, 2, 5, 10 on a log scale (thresholds at the geometric means), so the number of
  // ticks stays within about a factor 1.6 of target either way.
  const double m = r < 1.4142135 ? 1.0 : r < 3.1622777 ? 2.0 : r < 7.0710678 ? 5.0 : 10.0;
  return m * mag;
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> t;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return t;
  const double step = nice_step(hi - lo, target);
  const double tol = 1e-9 * (hi - lo);
  const double n0 = std::ceil((lo - tol) / step), n1 = std::floor((hi + tol) / step);
  for (double n = n0; n <= n1 && t.size() < 1000; n += 1.0) {
    double v = n * step;
    if (std::fabs(v) < 1e-9 * step) v = 0.0;
    t.push_back(v);
  }
  return t;
}

std::vector<std::string> tick_labels(const std::vector<double>& ticks, double step) {
  std::vector<std::string> out(ticks.size());
  double top = 0.0;
  for (double t : ticks) top = std::max(top, std::fabs(t));
  if (step > 0.0 && step >= 1e-4 && top < 1e5) {
    // Plain decimals: as many as the step has (steps are 1, 2 or 5 times a power of ten).
    const int decimals = std::max(0, static_cast<int>(ceil_tol(-std::log10(step))));
    for (std::size_t i = 0; i < ticks.size(); ++i) {
      char buf[40];
      std::snprintf(buf, sizeof buf, "%.*f", decimals, std::fabs(ticks[i]) < 1e-9 * step ? 0.0 : ticks[i]);
      out[i] = buf;
    }
    return out;
  }
  for (int p = 1; p <= 17; ++p) {
    bool ok = true;
    for (std::size_t i = 0; i < ticks.size(); ++i) {
      char buf[40];
      std::snprintf(buf, sizeof buf, "%.*g", p, ticks[i]);
      out[i] = buf;
      if (std::fabs(std::strtod(buf, nullptr) - ticks[i]) > 1e-6 * step) ok = false;
    }
    for (std::size_t i = 1; ok && i < ticks.size(); ++i) ok = out[i] != out[i - 1];
    if (ok) break;
  }
  for (auto& s : out) s = tidy_exponent(s);
  return out;
}

std::string escape_xml(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default:
        // Control characters other than tab/newline are not allowed in XML 1.0.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n') out += ' ';
        else out += c;
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Plot

struct Plot::Frame {
  double left = 0, top = 0, w = 1, h = 1;
  AxisFrame x, y;
  double u(double value) const { return (to_axis(value, x.log) - x.a0) / (x.a1 - x.a0); }
  double v(double value) const { return (to_axis(value, y.log) - y.a0) / (y.a1 - y.a0); }
  double px(double uu) const { return left + uu * w; }
  double py(double vv) const { return top + (1.0 - vv) * h; }
};

struct Plot::Occupancy : CornerCounts {};

namespace {
void check_range(double lo, double hi, bool log, const char* axis) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo))
    throw Error(std::string("plot: ") + axis + " range must be finite with low < high");
  if (log && !(lo > 0.0)) throw Error(std::string("plot: ") + axis + " range of a log axis must be positive");
}
}  // namespace

void Plot::set_x_range(double lo, double hi) {
  check_range(lo, hi, false, "x");
  x_.lo = lo;
  x_.hi = hi;
}

void Plot::set_y_range(double lo, double hi) {
  check_range(lo, hi, false, "y");
  y_.lo = lo;
  y_.hi = hi;
}

void Plot::add_line(std::vector<double> x, std::vector<double> y, const LineStyle& style, std::string label) {
  if (x.size() != y.size()) throw Error("plot: a line needs as many x as y values");
  Item it;
  it.kind = Kind::line;
  it.x = std::move(x);
  it.y = std::move(y);
  it.line = style;
  it.label = std::move(label);
  items_.push_back(std::move(it));
}

void Plot::add_steps(const std::vector<std::pair<double, double>>& points, const LineStyle& style, std::string label) {
  std::vector<double> x, y;
  for (std::size_t k = 0; k < points.size(); ++k) {
    if (k > 0) {
      x.push_back(points[k].first);
      y.push_back(points[k - 1].second);
    }
    x.push_back(points[k].first);
    y.push_back(points[k].second);
  }
  add_line(std::move(x), std::move(y), style, std::move(label));
}

void Plot::add_markers(const std::vector<double>& x, const std::vector<double>& y, const MarkerStyle& style,
                       std::string label) {
  if (x.size() != y.size()) throw Error("plot: markers need as many x as y values");
  Item it;
  it.kind = Kind::markers;
  it.x = x;
  it.y = y;
  it.marker = style;
  it.label = std::move(label);
  items_.push_back(std::move(it));
}

void Plot::add_circle(double cx, double cy, double r, const LineStyle& stroke, std::string fill,
                      double fill_opacity, std::string label) {
  if (!std::isfinite(cx) || !std::isfinite(cy) || !std::isfinite(r) || !(r > 0.0))
    throw Error("plot: a circle needs a finite centre and a finite positive radius");
  Item it;
  it.kind = Kind::circle;
  it.x = {cx, r};
  it.y = {cy};
  it.line = stroke;
  it.fill = std::move(fill);
  it.fill_opacity = fill_opacity;
  it.label = std::move(label);
  items_.push_back(std::move(it));
}

void Plot::add_hline(double y, const LineStyle& style, std::string label) {
  Item it;
  it.kind = Kind::hline;
  it.y = {y};
  it.line = style;
  it.label = std::move(label);
  items_.push_back(std::move(it));
}

void Plot::add_vline(double x, const LineStyle& style, std::string label) {
  Item it;
  it.kind = Kind::vline;
  it.x = {x};
  it.line = style;
  it.label = std::move(label);
  items_.push_back(std::move(it));
}

void Plot::add_text(double x, double y, std::string text, const std::string& color, TextAnchor anchor, double dx,
                    double dy, double font_size) {
  Item it;
  it.kind = Kind::text;
  it.x = {x};
  it.y = {y};
  it.label = std::move(text);
  it.marker.color = color;
  it.anchor = anchor;
  it.dx = dx;
  it.dy = dy;
  it.font_size = font_size;
  items_.push_back(std::move(it));
}

void Plot::data_extent(bool along_x, double& lo, double& hi) const {
  const bool log = along_x ? x_.log : y_.log;
  lo = std::numeric_limits<double>::infinity();
  hi = -lo;
  auto take = [&](double value) {
    const double a = to_axis(value, log);
    if (!std::isfinite(a)) return;
    lo = std::min(lo, a);
    hi = std::max(hi, a);
  };
  for (const auto& it : items_) {
    switch (it.kind) {
      case Kind::line:
      case Kind::markers: {
        const auto& vals = along_x ? it.x : it.y;
        const auto& other = along_x ? it.y : it.x;
        const bool other_log = along_x ? y_.log : x_.log;
        for (std::size_t i = 0; i < vals.size(); ++i)
          if (std::isfinite(to_axis(other[i], other_log))) take(vals[i]);
        break;
      }
      case Kind::circle: {
        const double c = along_x ? it.x[0] : it.y[0], r = it.x[1];
        take(c - r);
        take(c + r);
        break;
      }
      case Kind::hline:
        if (!along_x) take(it.y[0]);
        break;
      case Kind::vline:
        if (along_x) take(it.x[0]);
        break;
      case Kind::text: break;
    }
  }
}

Plot::Frame Plot::frame(double x0, double y0, double width, double height) const {
  Frame f;
  f.x.log = x_.log;
  f.y.log = y_.log;
  const bool equal = equal_aspect_ && !x_.log && !y_.log;
  const double title_h = title_.empty() ? 12.0 : 30.0;
  const double bottom = 26.0 + (x_.label.empty() ? 0.0 : 20.0);
  const double right = 18.0;
  double label_w = 5.0 * kFont * kCharWidth;  // first guess of the widest y tick label

  for (int pass = 0; pass < 3; ++pass) {
    const double left = 14.0 + (y_.label.empty() ? 0.0 : 20.0) + label_w;
    f.left = x0 + left;
    f.top = y0 + title_h;
    f.w = std::max(20.0, width - left - right);
    f.h = std::max(20.0, height - title_h - bottom);
    const int tx = std::max(3, static_cast<int>(f.w / 85.0));
    const int ty = std::max(3, static_cast<int>(f.h / 55.0));

    double lo, hi;
    if (x_.lo) {
      f.x.a0 = to_axis(*x_.lo, x_.log);
      f.x.a1 = to_axis(*x_.hi, x_.log);
    } else {
      data_extent(true, lo, hi);
      auto_range(lo, hi, x_.log, tx, f.x.a0, f.x.a1);
    }
    if (y_.lo) {
      f.y.a0 = to_axis(*y_.lo, y_.log);
      f.y.a1 = to_axis(*y_.hi, y_.log);
    } else {
      data_extent(false, lo, hi);
      auto_range(lo, hi, y_.log, ty, f.y.a0, f.y.a1);
    }
    if (!(f.x.a1 > f.x.a0)) f.x.a0 = 0, f.x.a1 = 1;  // a log range set on a linear plot, etc.
    if (!(f.y.a1 > f.y.a0)) f.y.a0 = 0, f.y.a1 = 1;
    if (equal) {
      // One data unit = s pixels on both axes: widen the axis that would be more stretched.
      const double sx = f.w / (f.x.a1 - f.x.a0), sy = f.h / (f.y.a1 - f.y.a0);
      if (sx > sy) {
        const double c = 0.5 * (f.x.a0 + f.x.a1), half = 0.5 * f.w / sy;
        f.x.a0 = c - half;
        f.x.a1 = c + half;
      } else {
        const double c = 0.5 * (f.y.a0 + f.y.a1), half = 0.5 * f.h / sx;
        f.y.a0 = c - half;
        f.y.a1 = c + half;
      }
    }
    make_ticks(f.x, tx);
    make_ticks(f.y, ty);
    double need = 0.0;
    for (std::size_t i = 0; i < f.y.labels.size(); ++i) {
      // A superscripted label "10<tspan..>e</tspan>" is about 2 + 0.75 * digits characters wide.
      const std::string& s = f.y.labels[i];
      const auto tag = s.find('<');
      need = std::max(need, tag == std::string::npos
                                ? text_width(s, kFont)
                                : text_width("10", kFont) + 0.75 * text_width(std::to_string(std::lround(f.y.ticks[i])), kFont));
    }
    if (need <= label_w + 0.5 && pass > 0) break;
    label_w = std::max(need, 2.0 * kFont * kCharWidth);
  }
  return f;
}

PanelGeometry Plot::layout(double x0, double y0, double width, double height) const {
  const Frame f = frame(x0, y0, width, height);
  PanelGeometry g;
  g.left = f.left;
  g.top = f.top;
  g.width = f.w;
  g.height = f.h;
  g.log_x = f.x.log;
  g.log_y = f.y.log;
  auto value = [](double a, bool log) { return log ? std::pow(10.0, a) : a; };
  g.x_min = value(f.x.a0, f.x.log);
  g.x_max = value(f.x.a1, f.x.log);
  g.y_min = value(f.y.a0, f.y.log);
  g.y_max = value(f.y.a1, f.y.log);
  for (double t : f.x.ticks) g.x_ticks.push_back(value(t, f.x.log));
  for (double t : f.y.ticks) g.y_ticks.push_back(value(t, f.y.log));
  return g;
}

// One item's SVG elements, appended to s, and the pixel points it covers, counted in occ (if any).
void Plot::render_item(const Item& it, const Frame& f, std::string& s, Occupancy* occ) {
  switch (it.kind) {
    case Kind::line: {
      PathBuilder pb(f.left, f.top, f.w, f.h, occ);
      bool have_prev = false;
      double pu = 0, pv = 0;
      for (std::size_t i = 0; i < it.x.size(); ++i) {
        const double uu = f.u(it.x[i]), vv = f.v(it.y[i]);
        if (!std::isfinite(uu) || !std::isfinite(vv)) {
          pb.break_line();
          have_prev = false;
          continue;
        }
        if (have_prev) {
          // Both ends beyond one side of the area: nothing to clip (clip_segment says the same).
          const bool away = (pu < 0.0 && uu < 0.0) || (pu > 1.0 && uu > 1.0) || (pv < 0.0 && vv < 0.0) || (pv > 1.0 && vv > 1.0);
          double a = pu, b = pv, c = uu, d = vv;
          if (!away && clip_segment(a, b, c, d)) pb.segment(a, b, c, d);
          else pb.break_line();
        }
        pu = uu;
        pv = vv;
        have_prev = true;
      }
      append_line_path(s, it.line, " stroke-linejoin=\"round\" stroke-linecap=\"round\"", pb.take());
      break;
    }
    case Kind::markers: {
      const auto& m = it.marker;
      std::string body;
      for (std::size_t i = 0; i < it.x.size(); ++i) {
        const double uu = f.u(it.x[i]), vv = f.v(it.y[i]);
        if (!(uu >= 0.0 && uu <= 1.0 && vv >= 0.0 && vv <= 1.0)) continue;
        body += marker_element(m, f.px(uu), f.py(vv));
        // A marker is a datum, not a stretch of line: hiding it costs as much as 40 line points.
        if (occ) occ->add(f.px(uu), f.py(vv), 40);
      }
      if (!body.empty())
        s += "<g stroke=\"" + escape_xml(m.color) + "\" stroke-width=\"" + num(m.width) + "\" fill=\"none\">" + body +
             "</g>\n";
      break;
    }
    case Kind::circle: {
      const double cx = it.x[0], r = it.x[1], cy = it.y[0];
      const std::string fill_attr = it.fill == "none" ? std::string(" fill=\"none\"")
                                                      : " fill=\"" + escape_xml(it.fill) + "\" fill-opacity=\"" +
                                                            num(it.fill_opacity) + "\"";
      if (!f.x.log && !f.y.log) {
        const double pcx = f.px(f.u(cx)), pcy = f.py(f.v(cy));
        const double rx = r * f.w / (f.x.a1 - f.x.a0), ry = r * f.h / (f.y.a1 - f.y.a0);
        // Entirely outside the area: nothing to draw.
        if (pcx + rx < f.left || pcx - rx > f.left + f.w || pcy + ry < f.top || pcy - ry > f.top + f.h) break;
        const double reach = kHugePx + f.w + f.h;
        if (std::fabs(pcx - f.left) < reach && std::fabs(pcy - f.top) < reach && rx < reach && ry < reach) {
          if (std::fabs(rx - ry) <= 1e-6 * rx)
            s += "<circle cx=\"" + num(pcx) + "\" cy=\"" + num(pcy) + "\" r=\"" + num(rx) + "\"";
          else
            s += "<ellipse cx=\"" + num(pcx) + "\" cy=\"" + num(pcy) + "\" rx=\"" + num(rx) + "\" ry=\"" + num(ry) +
                 "\"";
          s += fill_attr + stroke_attributes(it.line) + "/>\n";
          for (int k = 0; occ && k < 64; ++k)
            occ->add(pcx + rx * std::cos(0.09817477 * k), pcy + ry * std::sin(0.09817477 * k));
          break;
        }
      }
      // Huge or on a log axis: a polygon of 720 sides, clipped to the area.
      std::vector<std::pair<double, double>> poly;
      for (int k = 0; k < 720; ++k) {
        const double t = 6.283185307179586 * k / 720.0;
        const double uu = f.u(cx + r * std::cos(t)), vv = f.v(cy + r * std::sin(t));
        if (std::isfinite(uu) && std::isfinite(vv)) poly.emplace_back(uu, vv);
      }
      std::string d;
      if (it.fill != "none") {
        const auto clipped = clip_polygon(poly);
        for (std::size_t k = 0; k < clipped.size(); ++k)
          d += (k == 0 ? "M" : "L") + num(f.px(clipped[k].first)) + " " + num(f.py(clipped[k].second));
        if (!d.empty()) s += "<path d=\"" + d + "Z\"" + fill_attr + " stroke=\"none\"/>\n";
      }
      PathBuilder pb(f.left, f.top, f.w, f.h, occ);
      for (std::size_t k = 0; k < poly.size(); ++k) {
        double a = poly[k].first, b = poly[k].second;
        double c = poly[(k + 1) % poly.size()].first, e = poly[(k + 1) % poly.size()].second;
        if (clip_segment(a, b, c, e)) pb.segment(a, b, c, e);
        else pb.break_line();
      }
      append_line_path(s, it.line, "", pb.take());
      break;
    }
    case Kind::hline: {
      const double vv = f.v(it.y[0]);
      if (vv >= 0.0 && vv <= 1.0) {
        s += "<path fill=\"none\"" + stroke_attributes(it.line) + " d=\"M" + num(f.left) + " " + num(f.py(vv)) + "H" +
             num(f.left + f.w) + "\"/>\n";
        for (double x = f.left; occ && x <= f.left + f.w; x += 8.0) occ->add(x, f.py(vv));
      }
      break;
    }
    case Kind::vline: {
      const double uu = f.u(it.x[0]);
      if (uu >= 0.0 && uu <= 1.0) {
        s += "<path fill=\"none\"" + stroke_attributes(it.line) + " d=\"M" + num(f.px(uu)) + " " + num(f.top) + "V" +
             num(f.top + f.h) + "\"/>\n";
        for (double y = f.top; occ && y <= f.top + f.h; y += 8.0) occ->add(f.px(uu), y);
      }
      break;
    }
    case Kind::text: {
      const double uu = f.u(it.x[0]), vv = f.v(it.y[0]);
      if (!(uu >= 0.0 && uu <= 1.0 && vv >= 0.0 && vv <= 1.0)) break;
      s += "<text x=\"" + num(f.px(uu) + it.dx) + "\" y=\"" + num(f.py(vv) + it.dy) + "\" fill=\"" +
           escape_xml(it.marker.color) + "\" font-size=\"" + num(it.font_size) + "\" text-anchor=\"" +
           anchor_name(it.anchor) + "\">" + escape_xml(it.label) + "</text>\n";
      break;
    }
  }
}

std::string Plot::render(double x0, double y0, double width, double height, const std::string& id) const {
  const Frame f = frame(x0, y0, width, height);
  const std::string clip = "clip-" + id;
  std::string s;
  s += "<g class=\"panel\" id=\"" + escape_xml(id) + "\">\n";
  s += "<defs><clipPath id=\"" + clip + "\"><rect x=\"" + num(f.left) + "\" y=\"" + num(f.top) + "\" width=\"" +
       num(f.w) + "\" height=\"" + num(f.h) + "\"/></clipPath></defs>\n";
  s += "<rect x=\"" + num(f.left) + "\" y=\"" + num(f.top) + "\" width=\"" + num(f.w) + "\" height=\"" + num(f.h) +
       "\" fill=\"white\"/>\n";

  // Grid.
  if (grid_) {
    std::string minor, major;
    auto vline = [&](std::string& d, double uu) {
      if (uu >= -1e-9 && uu <= 1 + 1e-9) d += "M" + num(f.px(uu)) + " " + num(f.top) + "V" + num(f.top + f.h);
    };
    auto hline = [&](std::string& d, double vv) {
      if (vv >= -1e-9 && vv <= 1 + 1e-9) d += "M" + num(f.left) + " " + num(f.py(vv)) + "H" + num(f.left + f.w);
    };
    for (double a : f.x.minor) vline(minor, (a - f.x.a0) / (f.x.a1 - f.x.a0));
    for (double a : f.y.minor) hline(minor, (a - f.y.a0) / (f.y.a1 - f.y.a0));
    for (double a : f.x.ticks) vline(major, (a - f.x.a0) / (f.x.a1 - f.x.a0));
    for (double a : f.y.ticks) hline(major, (a - f.y.a0) / (f.y.a1 - f.y.a0));
    if (!minor.empty()) s += "<path class=\"grid-minor\" d=\"" + minor + "\" stroke=\"#f0f0f0\" stroke-width=\"1\"/>\n";
    if (!major.empty()) s += "<path class=\"grid\" d=\"" + major + "\" stroke=\"#e2e2e2\" stroke-width=\"1\"/>\n";
  }

  // The legend's size and its candidate corners (known before the data are drawn).
  std::vector<const Item*> entries;
  for (const auto& it : items_)
    if (it.kind != Kind::text && !it.label.empty()) entries.push_back(&it);
  constexpr double row = 18.0, sample = 28.0, pad = 8.0;
  double tw = 0.0;
  for (const Item* e : entries) tw = std::max(tw, text_width(e->label, kFont));
  const double bw = pad + sample + 6.0 + tw + pad, bh = 6.0 + row * entries.size() + 4.0;
  auto corner = [&](LegendPlace p, double& bx, double& by) {
    const bool right_side = p == LegendPlace::top_right || p == LegendPlace::bottom_right;
    const bool top_side = p == LegendPlace::top_right || p == LegendPlace::top_left;
    bx = right_side ? f.left + f.w - 8.0 - bw : f.left + 8.0;
    by = top_side ? f.top + 8.0 : f.top + f.h - 8.0 - bh;
  };
  constexpr std::array<LegendPlace, 4> corners{LegendPlace::top_right, LegendPlace::top_left, LegendPlace::bottom_right,
                                               LegendPlace::bottom_left};
  const bool place_best = legend_ == LegendPlace::best && !entries.empty();

  // Data, in order, clipped: each item drawn as one part (on the threads of the BatchPool this
  // runs in, if any: a long curve need not wait for the others), joined in their order. For the
  // best legend place, each item counts the points it draws in each candidate corner.
  std::vector<std::string> drawn(items_.size());
  Occupancy empty;
  for (std::size_t c = 0; c < corners.size(); ++c) {
    double cx, cy;
    corner(corners[c], cx, cy);
    empty.box[c] = {cx - 4, cx + bw + 4, cy - 4, cy + bh + 4};
  }
  std::vector<Occupancy> covered(place_best ? items_.size() : 0, empty);
  run_parts(items_.size(),
            [&](std::size_t k) { render_item(items_[k], f, drawn[k], place_best ? &covered[k] : nullptr); });
  std::size_t bytes = s.size() + 4096;
  for (const std::string& d : drawn) bytes += d.size();
  s.reserve(bytes);
  s += "<g clip-path=\"url(#" + clip + ")\">\n";
  for (const std::string& d : drawn) s += d;
  s += "</g>\n";

  // Frame, ticks, tick labels.
  s += "<rect x=\"" + num(f.left) + "\" y=\"" + num(f.top) + "\" width=\"" + num(f.w) + "\" height=\"" + num(f.h) +
       "\" fill=\"none\" stroke=\"#444444\" stroke-width=\"1\"/>\n";
  std::string ticks, labels;
  for (std::size_t i = 0; i < f.x.ticks.size(); ++i) {
    const double uu = (f.x.ticks[i] - f.x.a0) / (f.x.a1 - f.x.a0);
    if (uu < -1e-9 || uu > 1 + 1e-9) continue;
    const double x = f.px(uu);
    ticks += "M" + num(x) + " " + num(f.top + f.h) + "v5";
    labels += "<text class=\"xtick\" x=\"" + num(x) + "\" y=\"" + num(f.top + f.h + 18) + "\" text-anchor=\"middle\">" +
              f.x.labels[i] + "</text>\n";
  }
  for (std::size_t i = 0; i < f.y.ticks.size(); ++i) {
    const double vv = (f.y.ticks[i] - f.y.a0) / (f.y.a1 - f.y.a0);
    if (vv < -1e-9 || vv > 1 + 1e-9) continue;
    const double y = f.py(vv);
    ticks += "M" + num(f.left) + " " + num(y) + "h-5";
    labels += "<text class=\"ytick\" x=\"" + num(f.left - 8) + "\" y=\"" + num(y) + "\" dy=\"0.35em\" text-anchor=\"end\">" +
              f.y.labels[i] + "</text>\n";
  }
  if (!ticks.empty()) s += "<path d=\"" + ticks + "\" stroke=\"#444444\" stroke-width=\"1\"/>\n";
  s += "<g fill=\"#222222\" font-size=\"" + num(kFont) + "\">\n" + labels + "</g>\n";

  // Axis labels and title.
  if (!x_.label.empty())
    s += "<text class=\"xlabel\" x=\"" + num(f.left + 0.5 * f.w) + "\" y=\"" + num(f.top + f.h + 38) +
         "\" text-anchor=\"middle\" font-size=\"13\" fill=\"#222222\">" + escape_xml(x_.label) + "</text>\n";
  if (!y_.label.empty()) {
    const double lx = x0 + 16, ly = f.top + 0.5 * f.h;
    s += "<text class=\"ylabel\" x=\"" + num(lx) + "\" y=\"" + num(ly) + "\" transform=\"rotate(-90 " + num(lx) + " " +
         num(ly) + ")\" text-anchor=\"middle\" font-size=\"13\" fill=\"#222222\">" + escape_xml(y_.label) +
         "</text>\n";
  }
  if (!title_.empty())
    s += "<text class=\"title\" x=\"" + num(f.left + 0.5 * f.w) + "\" y=\"" + num(f.top - 10) +
         "\" text-anchor=\"middle\" font-size=\"14\" font-weight=\"bold\" fill=\"#111111\">" + escape_xml(title_) +
         "</text>\n";

  // Legend.
  if (legend_ != LegendPlace::none && !entries.empty()) {
    LegendPlace place = legend_;
    if (place_best) {
      // The corner that hides the fewest drawn points (ties: the order of `corners`).
      std::size_t fewest = std::numeric_limits<std::size_t>::max();
      for (std::size_t c = 0; c < corners.size(); ++c) {
        std::size_t n = 0;
        for (const Occupancy& o : covered) n += o.count[c];
        if (n < fewest) {
          fewest = n;
          place = corners[c];
        }
      }
    }
    double bx, by;
    corner(place, bx, by);
    s += "<g class=\"legend\">\n<rect x=\"" + num(bx) + "\" y=\"" + num(by) + "\" width=\"" + num(bw) + "\" height=\"" +
         num(bh) + "\" fill=\"white\" fill-opacity=\"0.9\" stroke=\"#bbbbbb\" stroke-width=\"1\" rx=\"3\"/>\n";
    for (std::size_t i = 0; i < entries.size(); ++i) {
      const Item& e = *entries[i];
      const double cy = by + 6.0 + row * (static_cast<double>(i) + 0.5);
      const double sx0 = bx + pad, sx1 = sx0 + sample, sxm = 0.5 * (sx0 + sx1);
      if (e.kind == Kind::markers) {
        s += "<g stroke=\"" + escape_xml(e.marker.color) + "\" stroke-width=\"" + num(e.marker.width) +
             "\" fill=\"none\">" + marker_element(e.marker, sxm, cy) + "</g>\n";
      } else if (e.kind == Kind::circle) {
        s += "<circle cx=\"" + num(sxm) + "\" cy=\"" + num(cy) + "\" r=\"6\"" +
             (e.fill == "none" ? std::string(" fill=\"none\"")
                               : " fill=\"" + escape_xml(e.fill) + "\" fill-opacity=\"" + num(e.fill_opacity) + "\"") +
             stroke_attributes(e.line) + "/>\n";
      } else {
        s += "<path fill=\"none\"" + stroke_attributes(e.line) + " d=\"M" + num(sx0) + " " + num(cy) + "H" + num(sx1) +
             "\"/>\n";
      }
      s += "<text x=\"" + num(sx1 + 6.0) + "\" y=\"" + num(cy + 4.0) + "\" font-size=\"" + num(kFont) +
           "\" fill=\"#222222\">" + escape_xml(e.label) + "</text>\n";
    }
    s += "</g>\n";
  }
  s += "</g>\n";
  return s;
}

// ---------------------------------------------------------------------------------------------
// Figure

Figure::Figure(int rows, int cols, double panel_width, double panel_height)
    : rows_(rows), cols_(cols), panel_width_(panel_width), panel_height_(panel_height) {
  if (rows < 1 || cols < 1 || rows * cols > 64) throw Error("figure: between 1 and 64 panels");
  if (!(panel_width >= 100.0 && panel_width <= 1e4) || !(panel_height >= 80.0 && panel_height <= 1e4))
    throw Error("figure: panel size must be between 100 x 80 and 10000 x 10000 pixels");
  panels_.resize(static_cast<std::size_t>(rows * cols));
}

Plot& Figure::panel(int row, int col) {
  if (row < 0 || row >= rows_ || col < 0 || col >= cols_) throw Error("figure: no such panel");
  return panels_[static_cast<std::size_t>(row * cols_ + col)];
}

const Plot& Figure::panel(int row, int col) const { return const_cast<Figure*>(this)->panel(row, col); }

double Figure::header_height() const {
  return (title_.empty() ? 0.0 : 30.0) + (subtitle_.empty() ? 0.0 : 18.0) + (title_.empty() && subtitle_.empty() ? 0 : 4);
}

double Figure::height() const { return header_height() + rows_ * panel_height_; }

PanelGeometry Figure::geometry(int row, int col) const {
  return panel(row, col).layout(col * panel_width_, header_height() + row * panel_height_, panel_width_,
                                panel_height_);
}

std::string Figure::svg() const {
  const double W = width(), H = height();
  std::string s;
  s += "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"no\"?>\n";
  s += "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" + num(W) + "\" height=\"" + num(H) +
       "\" viewBox=\"0 0 " + num(W) + " " + num(H) + "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  s += "<rect x=\"0\" y=\"0\" width=\"" + num(W) + "\" height=\"" + num(H) + "\" fill=\"white\"/>\n";
  double y = 0.0;
  if (!title_.empty()) {
    s += "<text class=\"figure-title\" x=\"" + num(0.5 * W) + "\" y=\"22\" text-anchor=\"middle\" font-size=\"16\" "
         "font-weight=\"bold\" fill=\"#111111\">" + escape_xml(title_) + "</text>\n";
    y = 30.0;
  }
  if (!subtitle_.empty())
    s += "<text class=\"figure-subtitle\" x=\"" + num(0.5 * W) + "\" y=\"" + num(y + 14) +
         "\" text-anchor=\"middle\" font-size=\"12\" fill=\"#444444\">" + escape_xml(subtitle_) + "</text>\n";
  // Each panel is drawn as one part (on the threads of the BatchPool this runs in, if any: a
  // picture's two panels need not wait for one thread), and the panels joined in their order.
  std::vector<std::string> panels(static_cast<std::size_t>(rows_) * static_cast<std::size_t>(cols_));
  run_parts(panels.size(), [&](std::size_t k) {
    const int r = static_cast<int>(k) / cols_, c = static_cast<int>(k) % cols_;
    panels[k] = panel(r, c).render(c * panel_width_, header_height() + r * panel_height_, panel_width_, panel_height_,
                                   "p" + std::to_string(k));
  });
  std::size_t bytes = s.size() + 8;
  for (const std::string& p : panels) bytes += p.size();
  s.reserve(bytes);
  for (const std::string& p : panels) s += p;
  s += "</svg>\n";
  return s;
}

std::string to_svg(const Plot& plot, double width, double height) {
  Figure f(1, 1, width, height);
  f.panel(0, 0) = plot;
  return f.svg();
}

}  // namespace receptune::svg
