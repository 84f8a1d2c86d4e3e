// SVG plotting (svg_plot.hpp) and the design pictures (design_plots.hpp). Everything is measured
// on the SVG text itself: pixel scales come from the positions of the tick labels the picture
// prints, so "a circle of radius 1/Ms" is checked against what a reader of the picture sees.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <regex>
#include <string>
#include <vector>

#include <receptune/design_plots.hpp>
#include <receptune/error.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/margins.hpp>
#include <receptune/nyquist.hpp>
#include <receptune/registry.hpp>
#include <receptune/svg_plot.hpp>

#include "test_support.hpp"

using namespace receptune;
using testing_support::ctrl;

namespace {
constexpr double kPiTest = 3.14159265358979323846;
}

namespace {

// ---- a minimal XML well-formedness check (tags balanced, attributes quoted, entities valid) ----
std::string xml_problem(const std::string& s) {
  std::vector<std::string> stack;
  std::size_t i = 0;
  bool root_seen = false;
  while (i < s.size()) {
    if (s[i] == '&') {
      const std::size_t semi = s.find(';', i);
      if (semi == std::string::npos) return "unterminated entity";
      const std::string e = s.substr(i, semi - i + 1);
      if (e != "&amp;" && e != "&lt;" && e != "&gt;" && e != "&quot;" && e != "&apos;") return "bad entity " + e;
      i = semi + 1;
      continue;
    }
    if (s[i] == '>') return "stray '>' in text at " + std::to_string(i);
    if (s[i] != '<') {
      if (stack.empty() && !std::isspace(static_cast<unsigned char>(s[i]))) return "text outside the root";
      ++i;
      continue;
    }
    if (s.compare(i, 5, "<?xml") == 0) {
      const std::size_t e = s.find("?>", i);
      if (e == std::string::npos || i != 0) return "bad XML declaration";
      i = e + 2;
      continue;
    }
    // A tag: find its end outside quotes.
    std::size_t j = i + 1;
    char quote = 0;
    for (; j < s.size(); ++j) {
      if (quote) {
        if (s[j] == quote) quote = 0;
        else if (s[j] == '<') return "'<' inside an attribute value";
      } else if (s[j] == '"' || s[j] == '\'') {
        quote = s[j];
      } else if (s[j] == '>') {
        break;
      } else if (s[j] == '<') {
        return "'<' inside a tag";
      }
    }
    if (j >= s.size()) return "unterminated tag";
    std::string tag = s.substr(i + 1, j - i - 1);
    if (!tag.empty() && tag[0] == '/') {
      const std::string name = tag.substr(1);
      if (stack.empty() || stack.back() != name) return "unbalanced </" + name + ">";
      stack.pop_back();
    } else {
      const bool self_closing = !tag.empty() && tag.back() == '/';
      const std::string name = tag.substr(0, tag.find_first_of(" \t\n/"));
      if (name.empty()) return "empty tag name";
      if (stack.empty()) {
        if (root_seen) return "two root elements";
        root_seen = true;
      }
      // Every attribute is name="value" (parsed by hand: std::regex recurses per character).
      std::string rest = tag.substr(name.size());
      if (self_closing) rest.pop_back();
      std::size_t k = 0;
      while (true) {
        while (k < rest.size() && std::isspace(static_cast<unsigned char>(rest[k]))) ++k;
        if (k == rest.size()) break;
        const std::size_t n0 = k;
        while (k < rest.size() && (std::isalnum(static_cast<unsigned char>(rest[k])) || rest[k] == '-' ||
                                   rest[k] == '_' || rest[k] == ':' || rest[k] == '.'))
          ++k;
        if (k == n0 || k + 1 >= rest.size() || rest[k] != '=' || rest[k + 1] != '"')
          return "malformed attributes in <" + name + ">";
        const std::size_t close = rest.find('"', k + 2);
        if (close == std::string::npos) return "unterminated attribute in <" + name + ">";
        k = close + 1;
        if (k < rest.size() && !std::isspace(static_cast<unsigned char>(rest[k])))
          return "attributes not separated in <" + name + ">";
      }
      if (!self_closing) stack.push_back(name);
    }
    i = j + 1;
  }
  if (!stack.empty()) return "unclosed <" + stack.back() + ">";
  if (!root_seen) return "no root element";
  return {};
}

/// Also ask xmllint when the machine has it (it does on the CI image; skipped quietly otherwise).
void expect_well_formed(const std::string& svg, const std::string& name) {
  EXPECT_EQ(xml_problem(svg), "") << name;
  if (std::system("command -v xmllint >/dev/null 2>&1") == 0) {
    const std::string path = ::testing::TempDir() + "receptune_" + name + ".svg";
    std::ofstream(path) << svg;
    EXPECT_EQ(std::system(("xmllint --noout '" + path + "'").c_str()), 0) << name;
    std::remove(path.c_str());
  }
  EXPECT_NE(svg.find("viewBox=\"0 0 "), std::string::npos);
  EXPECT_NE(svg.find("font-family=\"sans-serif\""), std::string::npos);
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

void expect_no_nan_inf(const std::string& svg, const std::string& name) {
  const std::string l = lower(svg);
  EXPECT_EQ(l.find("nan"), std::string::npos) << name;
  EXPECT_EQ(l.find("inf"), std::string::npos) << name;
}

struct ViewBox {
  double w = 0, h = 0;
};
ViewBox view_box(const std::string& svg) {
  std::smatch m;
  static const std::regex re(R"re(viewBox="0 0 ([0-9.]+) ([0-9.]+)")re");
  ViewBox v;
  if (std::regex_search(svg, m, re)) v = {std::stod(m[1]), std::stod(m[2])};
  return v;
}

/// The values of every attribute `name` (std::regex would recurse too deep on long paths).
std::vector<std::string> attribute_values(const std::string& svg, const std::string& name) {
  std::vector<std::string> out;
  const std::string key = " " + name + "=\"";
  for (std::size_t a = svg.find(key); a != std::string::npos; a = svg.find(key, a + 1)) {
    const std::size_t b = svg.find('"', a + key.size());
    if (b == std::string::npos) break;
    out.push_back(svg.substr(a + key.size(), b - a - key.size()));
  }
  return out;
}

/// The numbers in a text (path data, coordinates), in order.
std::vector<double> numbers_in(const std::string& v) {
  std::vector<double> out;
  const char* p = v.c_str();
  while (*p) {
    if (*p == '-' || *p == '.' || std::isdigit(static_cast<unsigned char>(*p))) {
      char* end = nullptr;
      out.push_back(std::strtod(p, &end));
      if (end == p) ++p;
      else p = end;
    } else {
      ++p;
    }
  }
  return out;
}

/// Every number in every geometric attribute and path.
std::vector<double> all_coordinates(const std::string& svg) {
  std::vector<double> out;
  for (const char* name : {"x", "y", "cx", "cy", "r", "rx", "ry", "width", "height", "d", "points"})
    for (const auto& v : attribute_values(svg, name))
      for (double x : numbers_in(v)) out.push_back(x);
  return out;
}

void expect_inside_view_box(const std::string& svg, const std::string& name) {
  const ViewBox vb = view_box(svg);
  ASSERT_GT(vb.w, 0) << name;
  const double lim = std::max(vb.w, vb.h);
  for (double c : all_coordinates(svg)) {
    ASSERT_TRUE(std::isfinite(c)) << name;
    ASSERT_GE(c, -10.0) << name;  // relative tick marks ("h-5") are the only negatives
    ASSERT_LE(c, lim) << name;
  }
}

/// The pixel scale of an axis measured from its tick labels: pixels per data unit.
struct TickScale {
  double px_per_unit = 0;
  double origin_px = 0;  // pixel position of data value 0
  int count = 0;
};
TickScale tick_scale(const std::string& svg, const std::string& cls) {
  // x ticks: <text class="xtick" x="X" y=".." ...>LABEL</text>; y ticks: <text class="ytick" x=".." y="Y" ...>
  const std::regex re(cls == "xtick" ? R"re(<text class="xtick" x="([-0-9.]+)"[^>]*>([^<]*)</text>)re"
                                     : R"re(<text class="ytick" x="[-0-9.]+" y="([-0-9.]+)"[^>]*>([^<]*)</text>)re");
  std::vector<std::pair<double, double>> pts;  // (value, pixel)
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), re); it != std::sregex_iterator(); ++it)
    pts.emplace_back(std::stod((*it)[2]), std::stod((*it)[1]));
  TickScale t;
  t.count = static_cast<int>(pts.size());
  if (pts.size() < 2) return t;
  const auto& a = pts.front();
  const auto& b = pts.back();
  t.px_per_unit = std::fabs((b.second - a.second) / (b.first - a.first));
  const double sign = cls == "xtick" ? 1.0 : -1.0;  // SVG y grows downwards
  t.origin_px = a.second - sign * t.px_per_unit * a.first;
  return t;
}

struct CircleEl {
  double cx, cy, r;
};
/// Circles drawn in the plot area (legend samples excluded).
std::vector<CircleEl> circles_with_stroke(std::string svg, const std::string& stroke) {
  for (std::size_t a = svg.find("<g class=\"legend\">"); a != std::string::npos; a = svg.find("<g class=\"legend\">")) {
    const std::size_t b = svg.find("</g>", a);
    svg.erase(a, b + 4 - a);
  }
  std::vector<CircleEl> out;
  const std::regex re("<circle cx=\"([-0-9.]+)\" cy=\"([-0-9.]+)\" r=\"([-0-9.]+)\"[^>]*stroke=\"" + stroke + "\"");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), re); it != std::sregex_iterator(); ++it)
    out.push_back({std::stod((*it)[1]), std::stod((*it)[2]), std::stod((*it)[3])});
  return out;
}

/// The text of panel k of a Figure (its <g class="panel" id="pk"> ... up to the next panel).
std::string panel_text(const std::string& svg, int k) {
  const std::size_t a = svg.find("<g class=\"panel\" id=\"p" + std::to_string(k) + "\">");
  if (a == std::string::npos) return {};
  const std::size_t b = svg.find("<g class=\"panel\" id=\"p" + std::to_string(k + 1) + "\">");
  return svg.substr(a, b == std::string::npos ? std::string::npos : b - a);
}

/// The d attribute of the first unfilled path with that stroke colour.
std::string path_data(const std::string& svg, const std::string& stroke) {
  const std::size_t a = svg.find("<path fill=\"none\" stroke=\"" + stroke + "\"");
  if (a == std::string::npos) return {};
  const std::size_t e = svg.find("/>", a);
  const auto d = attribute_values(svg.substr(a, e - a), "d");
  return d.empty() ? std::string() : d.front();
}

/// (x, y) pairs of a path made of absolute M/L commands only.
std::vector<std::pair<double, double>> path_points(const std::string& svg, const std::string& stroke) {
  const std::string d = path_data(svg, stroke);
  EXPECT_EQ(d.find_first_not_of("ML0123456789.- "), std::string::npos);
  const std::vector<double> n = numbers_in(d);
  std::vector<std::pair<double, double>> pts;
  for (std::size_t i = 0; i + 1 < n.size(); i += 2) pts.emplace_back(n[i], n[i + 1]);
  return pts;
}

bool is_nice_step(double step) {
  const double mag = std::pow(10.0, std::floor(std::log10(step) + 1e-9));
  const double m = step / mag;
  return std::fabs(m - 1) < 1e-9 || std::fabs(m - 2) < 1e-9 || std::fabs(m - 5) < 1e-9;
}

}  // namespace

// ------------------------------------------------------------------------------------------------

TEST(SvgTicks, NiceStepsCoverTheDataRange) {
  struct R {
    double lo, hi;
  };
  for (R r : {R{0.013, 0.97}, R{-3.7, 12.2}, R{1e5, 3.3e5}, R{-1e-6, 2e-6}, R{0.0, 100.0}, R{-2.6, 1.1},
              R{41.0, 41.5}, R{-350.0, -7.0}}) {
    svg::Plot p;
    p.add_line({r.lo, r.hi}, {r.lo, r.hi}, {});
    const svg::PanelGeometry g = p.layout(0, 0, 700, 450);
    for (const auto* ticks : {&g.x_ticks, &g.y_ticks}) {
      ASSERT_GE(ticks->size(), 3u) << r.lo << " " << r.hi;
      EXPECT_LE(ticks->size(), 13u) << r.lo << " " << r.hi;
      const double step = (*ticks)[1] - (*ticks)[0];
      EXPECT_TRUE(is_nice_step(step)) << step;
      for (std::size_t i = 0; i < ticks->size(); ++i) {
        // Multiples of the step, evenly spaced.
        EXPECT_NEAR((*ticks)[i] / step, std::round((*ticks)[i] / step), 1e-6);
        if (i > 0) EXPECT_NEAR((*ticks)[i] - (*ticks)[i - 1], step, 1e-9 * step);
      }
      // Automatic ranges are widened to ticks: the first and last ticks enclose the data.
      EXPECT_LE(ticks->front(), r.lo + 1e-12 * std::fabs(r.lo));
      EXPECT_GE(ticks->back(), r.hi - 1e-12 * std::fabs(r.hi));
      EXPECT_GT(ticks->front(), r.lo - step * (1 + 1e-9));  // ... and by less than one step
      EXPECT_LT(ticks->back(), r.hi + step * (1 + 1e-9));
    }
  }
}

TEST(SvgTicks, LabelsReadBackAsTheTicks) {
  for (double step : {1e-7, 2e-4, 0.05, 0.5, 2.0, 50.0, 2e5}) {
    std::vector<double> ticks;
    for (int k = -3; k <= 4; ++k) ticks.push_back(k * step);
    const auto labels = svg::tick_labels(ticks, step);
    ASSERT_EQ(labels.size(), ticks.size());
    for (std::size_t i = 0; i < ticks.size(); ++i) {
      EXPECT_NEAR(std::strtod(labels[i].c_str(), nullptr), ticks[i], 1e-9 * step) << labels[i];
      EXPECT_LE(labels[i].size(), 7u) << labels[i];  // "-0.0003", "2e5", "-1.5e-6": short
      if (i > 0) EXPECT_NE(labels[i], labels[i - 1]);
    }
  }
  EXPECT_EQ(svg::tick_labels({0.0, 0.2, 0.4}, 0.2)[1], "0.2");
  EXPECT_EQ(svg::tick_labels({-200.0, 0.0, 200.0}, 200.0)[0], "-200");
}

TEST(SvgTicks, LogAxisUsesDecades) {
  svg::Plot p;
  p.set_log_y(true);
  p.add_line({0, 1, 2}, {3e-5, 0.2, 40.0}, {});
  const auto g = p.layout(0, 0, 700, 450);
  EXPECT_DOUBLE_EQ(g.y_min, 1e-5);
  EXPECT_NEAR(g.y_max, 100.0, 1e-12);
  ASSERT_GE(g.y_ticks.size(), 3u);
  for (double t : g.y_ticks) EXPECT_NEAR(std::log10(t), std::round(std::log10(t)), 1e-12);
}

TEST(SvgPlot, EqualAspectDrawsTheMsCircleAsACircleOfRadiusOneOverMs) {
  const double ms = 1.66;
  svg::Plot p;
  p.set_equal_aspect(true);
  p.add_line({-3.0, 1.0}, {-1.0, 1.0}, {});
  p.add_circle(-1.0, 0.0, 1.0 / ms, {"#d62728", 1.5, "", 1.0});
  // A wide and a tall cell: in both the scales must come out equal.
  for (auto [w, h] : {std::pair<double, double>{900, 400}, {400, 800}}) {
    const std::string s = svg::to_svg(p, w, h);
    expect_well_formed(s, "equal_aspect");
    const TickScale sx = tick_scale(s, "xtick"), sy = tick_scale(s, "ytick");
    ASSERT_GE(sx.count, 3);
    ASSERT_GE(sy.count, 3);
    // Tick positions are printed to 0.01 px over >= 100 px: 2e-4 relative.
    EXPECT_NEAR(sx.px_per_unit / sy.px_per_unit, 1.0, 2e-4) << w << "x" << h;
    const auto c = circles_with_stroke(s, "#d62728");
    ASSERT_EQ(c.size(), 1u);
    EXPECT_NEAR(c[0].r, sx.px_per_unit / ms, 0.02 + 2e-4 * c[0].r);
    EXPECT_NEAR(c[0].cx, sx.origin_px - 1.0 * sx.px_per_unit, 0.05);
    EXPECT_NEAR(c[0].cy, sy.origin_px, 0.05);
  }
}

TEST(SvgPlot, HugeValuesAreClippedToThePlotArea) {
  svg::Plot p;
  p.set_x_range(-2, 2);
  p.set_y_range(-2, 2);
  const double nan = std::nan(""), inf = HUGE_VAL;
  // In, out to 1e30 along the diagonal, a NaN gap, infinities, back in.
  p.add_line({0.0, 1.0, 1e30, nan, -1e30, inf, -1.0, -1.5}, {0.0, 1.0, 1e30, 0.0, 5.0, 1.0, -1.0, -1.5},
             {"#123456", 1.0, "", 1.0});
  p.add_circle(0.0, 0.0, 1e20, {"#654321", 1.0, "", 1.0}, "#654321");  // covers everything
  p.add_markers({1e30, 0.5}, {0.0, 0.5}, {});
  const std::string s = svg::to_svg(p, 600, 500);
  expect_well_formed(s, "clipping");
  expect_no_nan_inf(s, "clipping");
  expect_inside_view_box(s, "clipping");
  const svg::PanelGeometry g = [&] {
    svg::Figure f(1, 1, 600, 500);
    f.panel(0, 0) = p;
    return f.geometry(0, 0);
  }();
  const auto pts = path_points(s, "#123456");
  ASSERT_GE(pts.size(), 2u);
  for (auto [x, y] : pts) {
    EXPECT_GE(x, g.left - 0.01);
    EXPECT_LE(x, g.left + g.width + 0.01);
    EXPECT_GE(y, g.top - 0.01);
    EXPECT_LE(y, g.top + g.height + 0.01);
  }
  // The segment towards (1e30, 1e30) is not dropped: it leaves through the corner (2, 2).
  bool corner = false;
  for (auto [x, y] : pts) corner = corner || (std::fabs(x - (g.left + g.width)) < 0.02 && std::fabs(y - g.top) < 0.02);
  EXPECT_TRUE(corner);
  // The segment (-1, -1) -> (-1.5, -1.5) after the gap is drawn too: the path has two pieces.
  const std::string d = path_data(s, "#123456");
  EXPECT_EQ(std::count(d.begin(), d.end(), 'M'), 2);
  // The huge circle became a polygon clipped to the area (no giant radius in the file).
  EXPECT_TRUE(circles_with_stroke(s, "#654321").empty());
}

namespace {

using Pt = std::pair<double, double>;

/// The subpaths of a path of absolute M/L commands, as pixel points.
std::vector<std::vector<Pt>> subpaths(const std::string& d) {
  std::vector<std::vector<Pt>> out;
  std::size_t i = 0;
  while (i < d.size()) {
    const char c = d[i++];
    if (c != 'M' && c != 'L') continue;
    char* end = nullptr;
    const double x = std::strtod(d.c_str() + i, &end);
    const double y = std::strtod(end, &end);
    i = static_cast<std::size_t>(end - d.c_str());
    if (c == 'M' || out.empty()) out.emplace_back();
    out.back().emplace_back(x, y);
  }
  return out;
}

double distance_to_segment(Pt p, Pt a, Pt b) {
  const double dx = b.first - a.first, dy = b.second - a.second, d2 = dx * dx + dy * dy;
  const double t = d2 > 0 ? std::clamp(((p.first - a.first) * dx + (p.second - a.second) * dy) / d2, 0.0, 1.0) : 0.0;
  return std::hypot(p.first - a.first - t * dx, p.second - a.second - t * dy);
}

/// Distance from p to the nearest segment of any of the polylines.
double distance_to(Pt p, const std::vector<std::vector<Pt>>& lines) {
  double best = HUGE_VAL;
  for (const auto& l : lines) {
    if (l.size() == 1) best = std::min(best, std::hypot(p.first - l[0].first, p.second - l[0].second));
    for (std::size_t i = 0; i + 1 < l.size(); ++i) best = std::min(best, distance_to_segment(p, l[i], l[i + 1]));
  }
  return best;
}

/// Liang-Barsky: the part of a-b inside [x0, x1] x [y0, y1] (false: none).
bool clip_to(Pt& a, Pt& b, double x0, double x1, double y0, double y1) {
  double t0 = 0, t1 = 1;
  const double dx = b.first - a.first, dy = b.second - a.second;
  const double p[4] = {-dx, dx, -dy, dy}, q[4] = {a.first - x0, x1 - a.first, a.second - y0, y1 - a.second};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return false;
      continue;
    }
    const double t = q[i] / p[i];
    if (p[i] < 0) t0 = std::max(t0, t);
    else t1 = std::min(t1, t);
  }
  if (t0 > t1) return false;
  const Pt a0 = a;
  a = {a0.first + t0 * dx, a0.second + t0 * dy};
  b = {a0.first + t1 * dx, a0.second + t1 * dy};
  return true;
}

}  // namespace

// A line is written at the picture's resolution (svg::kLineTolerancePx): far fewer points than its
// data, every point of the data's polyline (clipped to the plot area, computed here from the data
// and the panel's geometry) within the tolerance of the path written and the path within it of
// the polyline, the first and last point kept and every point where the line leaves or enters the
// plot area a subpath's end. Coordinates are written with 2 decimals: 0.0071 px more at most.
TEST(SvgPlot, LinesAreWrittenWithinTheToleranceOfTheirData) {
  // A shrinking Lissajous curve on 6000 points, starting outside the view and crossing its border
  // repeatedly, smooth but for a one-point spike (a turn far sharper than the points' spacing)
  // every 250 points.
  std::vector<double> x, y;
  const int n = 6000;
  for (int i = 0; i < n; ++i) {
    const double t = 30.0 * i / (n - 1), r = 1.6 * std::exp(-0.05 * t);
    x.push_back(r * std::cos(3.0 * t));
    y.push_back(r * std::sin(2.0 * t) + (i % 250 == 125 ? 0.02 : 0.0));
  }
  svg::Plot p;
  p.set_x_range(-1.2, 1.2);
  p.set_y_range(-1.0, 1.0);
  p.set_grid(false);
  p.set_legend(svg::LegendPlace::none);
  p.add_line(x, y, {"#123456", 1.5, "", 1.0});
  svg::Figure fig(1, 1, 700, 500);
  fig.panel(0, 0) = p;
  const std::string s = fig.svg();
  const svg::PanelGeometry g = fig.geometry(0, 0);
  auto pixel = [&](double vx, double vy) -> Pt {
    return {g.left + (vx - g.x_min) / (g.x_max - g.x_min) * g.width,
            g.top + (1.0 - (vy - g.y_min) / (g.y_max - g.y_min)) * g.height};
  };
  // The data's polyline clipped to the area, in pixels: one polyline per run inside.
  std::vector<std::vector<Pt>> data;
  std::vector<Pt> crossings;
  bool open = false;
  for (int i = 0; i + 1 < n; ++i) {
    Pt a = pixel(x[i], y[i]), b = pixel(x[i + 1], y[i + 1]);
    const Pt a0 = a, b0 = b;
    if (!clip_to(a, b, g.left, g.left + g.width, g.top, g.top + g.height)) {
      open = false;
      continue;
    }
    if (!open) data.push_back({a});
    open = true;
    data.back().push_back(b);
    if (a != a0) crossings.push_back(a);
    if (b != b0) {
      crossings.push_back(b);
      open = false;
    }
  }
  ASSERT_GE(crossings.size(), 6u);  // the spiral leaves and enters the area several times
  const auto written = subpaths(path_data(s, "#123456"));
  ASSERT_EQ(written.size(), data.size());
  std::size_t points = 0, drawn = 0;
  for (const auto& w : written) points += w.size();
  for (const auto& d : data) drawn += d.size();
  EXPECT_LT(points * 4, drawn) << points << " points written for " << drawn;
  const double tol = svg::kLineTolerancePx + 0.0072;
  // Data within the tolerance of the path: every data point and the middle of every segment.
  double worst = 0.0;
  for (const auto& d : data)
    for (std::size_t i = 0; i < d.size(); ++i) {
      worst = std::max(worst, distance_to(d[i], written));
      if (i + 1 < d.size())
        worst = std::max(worst, distance_to({0.5 * (d[i].first + d[i + 1].first), 0.5 * (d[i].second + d[i + 1].second)}, written));
    }
  EXPECT_LE(worst, tol);
  // The path within the tolerance of the data: its points (data points or crossings, so within
  // the rounding) and points along each of its segments.
  worst = 0.0;
  double worst_vertex = 0.0;
  for (const auto& w : written)
    for (std::size_t i = 0; i < w.size(); ++i) {
      worst_vertex = std::max(worst_vertex, distance_to(w[i], data));
      for (int k = 1; i + 1 < w.size() && k < 8; ++k)
        worst = std::max(worst, distance_to({w[i].first + k / 8.0 * (w[i + 1].first - w[i].first),
                                             w[i].second + k / 8.0 * (w[i + 1].second - w[i].second)},
                                            data));
    }
  EXPECT_LE(worst_vertex, 0.0072);
  EXPECT_LE(worst, tol);
  // The ends of every run inside are the ends of a subpath: the data's first and last point (or
  // where it enters and leaves the area), within the rounding.
  for (std::size_t k = 0; k < data.size(); ++k) {
    EXPECT_NEAR(written[k].front().first, data[k].front().first, 0.0051);
    EXPECT_NEAR(written[k].front().second, data[k].front().second, 0.0051);
    EXPECT_NEAR(written[k].back().first, data[k].back().first, 0.0051);
    EXPECT_NEAR(written[k].back().second, data[k].back().second, 0.0051);
  }
  for (const Pt& c : crossings) {
    double nearest = HUGE_VAL;
    for (const auto& w : written)
      for (const Pt& e : {w.front(), w.back()}) nearest = std::min(nearest, std::hypot(c.first - e.first, c.second - e.second));
    EXPECT_LE(nearest, 0.0072);
  }
}

TEST(SvgPlot, TextIsEscaped) {
  svg::Plot p;
  p.set_title("a < b & c > \"d\"");
  p.set_x_label("t<sub>");
  p.add_line({0, 1}, {0, 1}, {}, "k'p & <ki>");
  p.add_text(0.5, 0.5, "1 < 2");
  const std::string s = svg::to_svg(p);
  expect_well_formed(s, "escaping");
  EXPECT_NE(s.find("a &lt; b &amp; c &gt; &quot;d&quot;"), std::string::npos);
  EXPECT_NE(s.find("k&apos;p &amp; &lt;ki&gt;"), std::string::npos);
  EXPECT_EQ(s.find("<sub>"), std::string::npos);
}

TEST(SvgPlot, StackedAndSideBySidePanelsDoNotOverlap) {
  svg::Figure stacked(2, 1, 700, 300), side(1, 2, 500, 450);
  for (svg::Figure* f : {&stacked, &side}) {
    f->set_title("two panels");
    f->panel(0, 0).add_line({0, 1}, {0, 1}, {});
    (f == &stacked ? f->panel(1, 0) : f->panel(0, 1)).add_line({0, 10}, {5, -5}, {});
    const auto a = f->geometry(0, 0);
    const auto b = f == &stacked ? f->geometry(1, 0) : f->geometry(0, 1);
    if (f == &stacked) EXPECT_LT(a.top + a.height, b.top);
    else EXPECT_LT(a.left + a.width, b.left);
    for (const auto& g : {a, b}) {
      EXPECT_GE(g.left, 0);
      EXPECT_GE(g.top, 0);
      EXPECT_LE(g.left + g.width, f->width());
      EXPECT_LE(g.top + g.height, f->height());
    }
    const std::string s = f->svg();
    expect_well_formed(s, "panels");
    EXPECT_NE(panel_text(s, 1).find("clip-p1"), std::string::npos);
  }
  EXPECT_THROW(stacked.panel(2, 0), Error);
}

TEST(SvgPlot, BadInputThrows) {
  svg::Plot p;
  EXPECT_THROW(p.add_line({0, 1}, {0}, {}), Error);
  EXPECT_THROW(p.set_x_range(1, 1), Error);
  EXPECT_THROW(p.set_y_range(0, std::nan("")), Error);
  EXPECT_THROW(p.add_circle(0, 0, -1, {}), Error);
  EXPECT_THROW(svg::Figure(0, 1), Error);
}

// ---- design pictures on real analyses ----

// mass_spring_1dof with the published RE gains (problems.md): the red Ms circle in each panel has
// radius 1/Ms in that panel's own scale, measured from its tick labels.
TEST(DesignPlots, NyquistOfMassSpringRE) {
  auto plant = std::make_shared<MatrixPlant>(MatrixPlantData{
      Eigen::MatrixXd::Constant(1, 1, 1.0), Eigen::MatrixXd::Constant(1, 1, 0.01), Eigen::MatrixXd::Constant(1, 1, 5.0),
      Eigen::VectorXd::Ones(1), Eigen::VectorXd::Ones(1)});
  Loop loop(plant, ctrl("RE"), 0.1);
  Eigen::VectorXd theta(2);
  theta << -2.6097, -5.9599;
  const NyquistReport r = analyze_nyquist(loop, theta);
  ASSERT_TRUE(r.stable);
  const double ms = 1.66;
  const std::string s = nyquist_svg(r, ms, "mass_spring_1dof RE");
  expect_well_formed(s, "nyquist_re");
  expect_no_nan_inf(s, "nyquist_re");
  expect_inside_view_box(s, "nyquist_re");
  for (int k = 0; k < 2; ++k) {
    const std::string panel = panel_text(s, k);
    const TickScale sx = tick_scale(panel, "xtick"), sy = tick_scale(panel, "ytick");
    ASSERT_GE(sx.count, 2) << k;
    ASSERT_GE(sy.count, 2) << k;
    EXPECT_NEAR(sx.px_per_unit / sy.px_per_unit, 1.0, 5e-4) << k;
    const auto c = circles_with_stroke(panel, "#d62728");
    ASSERT_EQ(c.size(), 1u) << k;
    EXPECT_NEAR(c[0].r, sx.px_per_unit / ms, 0.02 + 5e-4 * c[0].r) << k;
    EXPECT_NEAR(c[0].cx, sx.origin_px - sx.px_per_unit, 0.1) << k;
  }
  // The resonance loop (|L| about 330 at w = sqrt(5)) is in the global view: its x ticks reach
  // within one tick step of the largest Re L of the curve.
  double re_max = 0;
  for (const auto& L : r.curve) re_max = std::max(re_max, L.real());
  EXPECT_GT(re_max, 250.0);
  const std::string p0 = panel_text(s, 0);
  const std::regex xt(R"re(<text class="xtick" x="[-0-9.]+"[^>]*>([^<]*)</text>)re");
  std::vector<double> labels;
  for (auto it = std::sregex_iterator(p0.begin(), p0.end(), xt); it != std::sregex_iterator(); ++it)
    labels.push_back(std::stod((*it)[1]));
  ASSERT_GE(labels.size(), 2u);
  EXPECT_GE(labels.back() + (labels[1] - labels[0]), re_max);
  // The closest point's annotation carries the analysis' own distance.
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", r.min_distance);
  EXPECT_NE(s.find(std::string("|1+L| = ") + buf), std::string::npos);
}

// two_dof_colocated_tau5 with the published PID gains: L is unbounded at w -> 0 (integrator) and
// at w = 1 (undamped mode). The picture must stay finite, inside its viewBox and small.
TEST(DesignPlots, NyquistOfPidWithPolesOnTheAxisIsClipped) {
  Eigen::Matrix2d M = Eigen::Matrix2d::Identity(), C, K;
  C << 1, -1, -1, 1;
  K << 3, -2, -2, 3;
  auto plant = std::make_shared<MatrixPlant>(MatrixPlantData{M, C, K, Eigen::Vector2d(1, 0), Eigen::Vector2d(1, 0)});
  Loop loop(plant, ctrl("PID"), 5.0);
  Eigen::VectorXd theta(3);
  theta << 0.5710, 0.2829, 0.4713;
  const NyquistReport r = analyze_nyquist(loop, theta);
  ASSERT_TRUE(r.stable);
  double big = 0;
  for (const auto& L : r.curve) big = std::max(big, std::abs(L));
  EXPECT_GT(big, 1e5);  // the data really do run off to infinity
  const std::string s = nyquist_svg(r, 2.0, "two_dof_colocated_tau5 PID");
  expect_well_formed(s, "nyquist_pid");
  expect_no_nan_inf(s, "nyquist_pid");
  expect_inside_view_box(s, "nyquist_pid");
  EXPECT_LT(s.size(), 1'000'000u) << "curve of " << r.w.size() << " points not thinned";
  // Global view: at most a few units around -1, not the 1e5 of the data.
  const TickScale sx = tick_scale(panel_text(s, 0), "xtick");
  ASSERT_GT(sx.px_per_unit, 0);
  EXPECT_GT(sx.px_per_unit, 400.0 / 20.0);  // the ~430 px wide panel spans less than 20 units
}

// The same loop: the analysis records both indentations as it counts them (origin: the
// integrator, a simple pole, so 1 + L turns by -pi along the half-circle; +j: the undamped mode,
// a simple pole, -pi again; at |L| ~ 1e7 the turn of 1 + L equals that of L to ~1e-7), and the
// picture draws their closing arcs and the direction arrows.
TEST(DesignPlots, NyquistDrawsIndentationArcsAndDirectionArrows) {
  Eigen::Matrix2d M = Eigen::Matrix2d::Identity(), C, K;
  C << 1, -1, -1, 1;
  K << 3, -2, -2, 3;
  auto plant = std::make_shared<MatrixPlant>(MatrixPlantData{M, C, K, Eigen::Vector2d(1, 0), Eigen::Vector2d(1, 0)});
  Loop loop(plant, ctrl("PID"), 5.0);
  const NyquistReport r = analyze_nyquist(loop, Eigen::Vector3d(0.5710, 0.2829, 0.4713));
  ASSERT_EQ(r.indentations.size(), 2u);
  EXPECT_EQ(r.indentations[0].w, 0.0);
  EXPECT_NEAR(r.indentations[0].turn, -kPiTest, 1e-4);
  EXPECT_NEAR(r.indentations[1].w, 1.0, 1e-12);
  EXPECT_NEAR(r.indentations[1].turn, -kPiTest, 1e-4);
  const std::string s = nyquist_svg(r, 2.0, "two_dof_colocated_tau5 PID");
  expect_well_formed(s, "nyquist_arcs");
  expect_no_nan_inf(s, "nyquist_arcs");
  EXPECT_NE(s.find("indentation arcs"), std::string::npos);
  EXPECT_NE(s.find("arrows: increasing"), std::string::npos);
  // No pole on the axis, no arc: mass_spring_1dof RE.
  auto ms = std::make_shared<MatrixPlant>(MatrixPlantData{
      Eigen::MatrixXd::Constant(1, 1, 1.0), Eigen::MatrixXd::Constant(1, 1, 0.01), Eigen::MatrixXd::Constant(1, 1, 5.0),
      Eigen::VectorXd::Ones(1), Eigen::VectorXd::Ones(1)});
  const NyquistReport re = analyze_nyquist(Loop(ms, ctrl("RE"), 0.1), Eigen::Vector2d(-2.6097, -5.9599));
  EXPECT_TRUE(re.indentations.empty());
  EXPECT_EQ(nyquist_svg(re, 1.66, "RE").find("indentation arcs"), std::string::npos);
}

// The same loop: with its 5 s delay L spirals into the origin as w grows. The picture ends the
// spiral once it is inside the curve's half width minus 0.1 px (0.8 px) and has made a full turn
// there that every later point stays inside (design_plots.cpp, visible_count): every data point in
// view is drawn (within the tolerance of the path written) or enclosed by such a turn of the path,
// and so inside the disc that turn's stroke (0.9 px wide on either side) paints.
TEST(DesignPlots, NyquistEndsTheDelaySpiralWithATurnInsideItsStroke) {
  Eigen::Matrix2d M = Eigen::Matrix2d::Identity(), C, K;
  C << 1, -1, -1, 1;
  K << 3, -2, -2, 3;
  auto plant = std::make_shared<MatrixPlant>(MatrixPlantData{M, C, K, Eigen::Vector2d(1, 0), Eigen::Vector2d(1, 0)});
  const NyquistReport r = analyze_nyquist(Loop(plant, ctrl("PID"), 5.0), Eigen::Vector3d(0.5710, 0.2829, 0.4713));
  const std::string s = nyquist_svg(r, 2.0, "two_dof_colocated_tau5 PID");
  // Pixel positions from the ticks: printed to 0.01 px over about 400 px, so within 0.02 px here.
  const double margin = 0.02;
  for (int k = 0; k < 2; ++k) {
    const std::string panel = panel_text(s, k);
    const TickScale sx = tick_scale(panel, "xtick"), sy = tick_scale(panel, "ytick");
    ASSERT_GE(sx.count, 3) << k;
    ASSERT_GE(sy.count, 3) << k;
    const std::size_t a = panel.find("<path fill=\"none\" stroke=\"#1f77b4\" stroke-width=\"1.80\"");
    ASSERT_NE(a, std::string::npos) << k;
    const auto written = subpaths(attribute_values(panel.substr(a, panel.find("/>", a) - a), "d").at(0));
    ASSERT_FALSE(written.empty()) << k;
    const Pt o{sx.origin_px, sy.origin_px};
    auto pixel = [&](cplx L) -> Pt { return {o.first + L.real() * sx.px_per_unit, o.second - L.imag() * sy.px_per_unit}; };
    auto radius = [&](Pt q) { return std::hypot(q.first - o.first, q.second - o.second); };
    // The data do end inside 0.8 px of the origin (the rule applies).
    ASSERT_LT(radius(pixel(r.curve.back())), 0.8) << k;
    // The full turns of the path's end inside 0.8 px: the largest closest approach among them.
    const auto& end = written.back();
    std::size_t first = end.size();
    while (first > 0 && radius(end[first - 1]) <= 0.8 + margin) --first;
    double enclosing = 0.0;
    for (std::size_t e = first + 1; e < end.size(); ++e) {
      double turned = 0.0, closest = HUGE_VAL;
      for (std::size_t i = e; i > first && std::fabs(turned) < 2.0 * kPiTest; --i) {
        const double ax = end[i - 1].first - o.first, ay = end[i - 1].second - o.second;
        const double bx = end[i].first - o.first, by = end[i].second - o.second;
        turned += std::atan2(ax * by - ay * bx, ax * bx + ay * by);
        closest = std::min(closest, distance_to_segment(o, end[i - 1], end[i]));
      }
      if (std::fabs(turned) >= 2.0 * kPiTest) enclosing = std::max(enclosing, closest);
    }
    EXPECT_GT(enclosing, 0.1) << k;  // a full turn is drawn, away from the origin itself
    // Every data point in view: drawn, or inside such a turn (within the tolerance the turn was
    // drawn with).
    const std::size_t c = panel.find("<clipPath");
    const std::vector<double> area = numbers_in(panel.substr(panel.find("<rect", c), 80));  // x, y, width, height
    ASSERT_GE(area.size(), 4u);
    std::size_t points = 0, hidden = 0;
    for (const auto& w : written) points += w.size();
    for (const cplx& L : r.curve) {
      const Pt q = pixel(L);
      if (!(q.first >= area[0] && q.first <= area[0] + area[2] && q.second >= area[1] && q.second <= area[1] + area[3]))
        continue;  // not in view
      if (distance_to(q, written) <= svg::kLineTolerancePx + 0.0072 + margin) continue;
      EXPECT_LT(radius(q), enclosing + svg::kLineTolerancePx + margin) << k;
      ++hidden;
    }
    EXPECT_GT(hidden, 100u) << k;  // most of the spiral's points are not written
    EXPECT_LT(points * 3, r.curve.size()) << k;
  }
}

TEST(DesignPlots, PolesDrawBothRootsOfEachPair) {
  const std::vector<std::complex<double>> roots{{-0.1, 2.0}, {-0.3, 0.0}, {-0.05, 5.0}};
  const std::string s = poles_svg(roots, -0.2, "roots");
  expect_well_formed(s, "poles");
  expect_no_nan_inf(s, "poles");
  // One cross per root and per conjugate: 2 + 1 + 2 markers.
  const std::regex cross("<g stroke=\"#d62728\"[^>]*>(.*?)</g>");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(s, m, cross));
  const std::string body = m[1];
  std::size_t n = 0;
  for (std::size_t pos = body.find("<path"); pos != std::string::npos; pos = body.find("<path", pos + 1)) ++n;
  EXPECT_EQ(n, 5u);
  EXPECT_NE(s.find("essential spectrum, Re s = -0.2 rad/s"), std::string::npos);
  // Axes in rad/s, as the Bode and sensitivity pictures; in both panels of the zoomed form.
  EXPECT_NE(s.find("Re s [rad/s]"), std::string::npos);
  EXPECT_NE(s.find("Im s [rad/s]"), std::string::npos);
  const std::string two = poles_svg(roots, -0.2, "roots", {{0.0, 1.0}, {-0.01, 3.0}});
  for (int panel : {0, 1}) {
    EXPECT_NE(panel_text(two, panel).find("Re s [rad/s]"), std::string::npos) << panel;
    EXPECT_NE(panel_text(two, panel).find("Im s [rad/s]"), std::string::npos) << panel;
  }
  EXPECT_NE(two.find("structural modes (|Im s| &lt;= 3.9 rad/s)"), std::string::npos);
}

TEST(DesignPlots, ResponseChecksSizesAndDrawsTwoPanels) {
  std::vector<double> t, y, u, ref;
  for (int i = 0; i <= 200; ++i) {
    t.push_back(0.5 * i);
    y.push_back(1.0 - std::exp(-0.05 * t.back()) * std::cos(t.back()));
    u.push_back(std::exp(-0.05 * t.back()));
    ref.push_back(1.0);
  }
  const std::string s = response_svg(t, {y}, {"y"}, u, &ref, "step");
  expect_well_formed(s, "response");
  expect_no_nan_inf(s, "response");
  EXPECT_FALSE(panel_text(s, 1).empty());
  EXPECT_NE(panel_text(s, 1).find("t [s]"), std::string::npos);
  // Both panels share the time axis: the same x tick labels at the same pixels.
  const TickScale a = tick_scale(panel_text(s, 0), "xtick"), b = tick_scale(panel_text(s, 1), "xtick");
  EXPECT_NEAR(a.px_per_unit, b.px_per_unit, 1e-6);
  EXPECT_NEAR(a.origin_px, b.origin_px, 1e-6);
  EXPECT_THROW(response_svg(t, {y}, {"y"}, std::vector<double>(3), nullptr, ""), Error);
  EXPECT_THROW(response_svg(t, {y}, {}, u, nullptr, ""), Error);
}

TEST(DesignPlots, ConvergenceUsesLogScaleOnlyBeyondTwoDecades) {
  std::vector<std::pair<double, double>> a, b;
  for (int e = 1; e <= 100; ++e) {
    a.push_back({e * 10.0, 1.0 / e / e});  // 1 .. 1e-4: four decades
    b.push_back({e * 10.0, 2.0 + 1.0 / e});
  }
  const std::string wide = convergence_svg("c", {"ga", "pso"}, {a, b});
  const std::string narrow = convergence_svg("c", {"pso"}, {b});
  expect_well_formed(wide, "convergence");
  EXPECT_NE(wide.find("log scale"), std::string::npos);
  EXPECT_EQ(narrow.find("log scale"), std::string::npos);
  EXPECT_NE(wide.find(">ga</text>"), std::string::npos);
  EXPECT_NE(wide.find(">pso</text>"), std::string::npos);
  EXPECT_THROW(convergence_svg("c", {"x"}, {}), Error);
}

// Bode and sensitivity pictures of the published PID of two_dof_colocated_tau5: the crossovers and
// the peaks they mark are the analysis' own numbers.
TEST(DesignPlots, BodeAndSensitivityCarryTheAnalysisFigures) {
  Eigen::Matrix2d M = Eigen::Matrix2d::Identity(), C, K;
  C << 1, -1, -1, 1;
  K << 3, -2, -2, 3;
  auto plant = std::make_shared<MatrixPlant>(MatrixPlantData{M, C, K, Eigen::Vector2d(1, 0), Eigen::Vector2d(1, 0)});
  Loop loop(plant, ctrl("PID"), 5.0);
  Eigen::VectorXd theta(3);
  theta << 0.5710, 0.2829, 0.4713;
  const NyquistReport r = analyze_nyquist(loop, theta);
  ASSERT_TRUE(r.stable);
  ASSERT_FALSE(r.phase_margins_deg.empty());
  const std::string b = bode_svg(r, "bode");
  expect_well_formed(b, "bode");
  expect_no_nan_inf(b, "bode");
  expect_inside_view_box(b, "bode");
  EXPECT_LT(b.size(), 400'000u) << "curve of " << r.w.size() << " points not thinned";
  char buf[64];
  std::snprintf(buf, sizeof buf, "gain crossover ω = %.4g rad/s", r.phase_margin_frequencies.front());
  EXPECT_NE(b.find(buf), std::string::npos);
  std::snprintf(buf, sizeof buf, "PM %.3g°", r.phase_margins_deg.front());
  EXPECT_NE(b.find(buf), std::string::npos);
  // The delay margin and the crossover attaining it (not the first one here: 0.953 s at 1.14 rad/s).
  const DelayMargin dm = delay_margin(r);
  std::snprintf(buf, sizeof buf, "delay margin %.4g s (crossover ω = %.4g rad/s)", dm.margin, dm.frequency);
  EXPECT_NE(b.find(buf), std::string::npos);
  EXPECT_GT(dm.frequency, r.phase_margin_frequencies.front());
  const std::string s = sensitivity_svg(r, 2.0, 1.5, "sens");
  expect_well_formed(s, "sens");
  expect_no_nan_inf(s, "sens");
  expect_inside_view_box(s, "sens");
  std::snprintf(buf, sizeof buf, "achieved Ms = %.4g", r.ms);
  EXPECT_NE(s.find(buf), std::string::npos);
  EXPECT_NE(s.find("Mt = 1.5"), std::string::npos);
  NyquistReport empty;
  EXPECT_THROW(bode_svg(empty, "x"), Error);
  EXPECT_THROW(sensitivity_svg(empty, 2.0, 1.0, "x"), Error);
}
