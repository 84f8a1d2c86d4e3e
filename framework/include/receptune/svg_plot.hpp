#pragma once
// A small, dependency-free 2-D plotting module that writes self-contained SVG 1.1. It
// knows nothing about control: Nyquist, time responses, root maps
// and convergence curves are built from it in design_plots.hpp.
//
// What it guarantees, because the data it is fed are hostile (a PID Nyquist curve goes to
// infinity as w -> 0, an unstable response grows to 1e30):
//   - every coordinate written is finite and inside the panel: lines are clipped geometrically
//     to the plot area (Liang-Barsky, in normalised axis coordinates, so no overflow), non-finite
//     points break a line, markers and texts outside the area are dropped;
//   - with equal_aspect one data unit is the same number of pixels on both axes (a circle is
//     drawn as a circle), obtained by widening the range of one axis, never by shrinking the area;
//   - ticks are 1-2-5 multiples of a power of ten (decades, plus 2 and 5 when few, on log axes)
//     and automatic ranges are widened to the nearest ticks, so the ticks cover the data;
//   - all text is XML-escaped; the output carries a viewBox and font-family sans-serif;
//   - lines are written at the picture's resolution: a line's points that add nothing visible are
//     left out, the path written staying within kLineTolerancePx of the polyline through the data
//     (clipped), with every point where the line enters or leaves the plot area or is broken.
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace receptune::svg {

/// How far (pixels, SVG user units) the written path of a line may pass from the polyline through
/// its data points (Hausdorff distance; the coordinates written with 2 decimals add at most
/// 0.0071). A twentieth of a pixel is invisible: the lines drawn are 1 to 2 px wide, so the
/// anti-aliased coverage of a pixel on a stroke's edge moves by at most 5 % of the colour step, and
/// a stroke's outline by a twentieth of its width. Dense data (a Nyquist curve on thousands of grid
/// points, a response on thousands of time steps) are thereby written with the few hundred points
/// the picture can show.
inline constexpr double kLineTolerancePx = 0.05;

/// Line appearance. dash is an SVG stroke-dasharray in pixels ("6 4"); empty means solid.
struct LineStyle {
  std::string color = "#1f77b4";
  double width = 1.6;
  std::string dash;
  double opacity = 1.0;
};

enum class MarkerShape { cross, plus, circle, square, dot };

struct MarkerStyle {
  MarkerShape shape = MarkerShape::cross;
  std::string color = "#d62728";
  double size = 9.0;  ///< pixels, full width
  double width = 1.8; ///< stroke width
  bool filled = false;
};

/// best: the corner of the plot area that covers the fewest drawn points.
enum class LegendPlace { best, top_right, top_left, bottom_right, bottom_left, none };
enum class TextAnchor { start, middle, end };

/// The ten colours of the usual categorical palette, for callers that draw several series.
const std::string& palette(std::size_t i);

/// Step of about range/target ticks, rounded to 1, 2 or 5 times a power of ten.
double nice_step(double range, int target);
/// The multiples of nice_step(hi - lo, target) inside [lo, hi] (with a 1e-9 relative tolerance).
std::vector<double> nice_ticks(double lo, double hi, int target);
/// Shortest %g text that tells the ticks apart and reads back as each tick (e.g. "0.25", "2e-5").
std::vector<std::string> tick_labels(const std::vector<double>& ticks, double step);
/// & < > " ' replaced by their entities.
std::string escape_xml(const std::string& text);

/// Where one panel landed in the picture: pixel rectangle of the plot area (SVG user units) and
/// the final axis ranges (after nice widening and the equal-aspect adjustment).
struct PanelGeometry {
  double left = 0, top = 0, width = 0, height = 0;
  double x_min = 0, x_max = 1, y_min = 0, y_max = 1;
  bool log_x = false, log_y = false;
  std::vector<double> x_ticks, y_ticks;
};

/// One set of axes with its series. Build it, then render it alone (to_svg) or in a Figure.
class Plot {
 public:
  void set_title(std::string title) { title_ = std::move(title); }
  void set_x_label(std::string label) { x_.label = std::move(label); }
  void set_y_label(std::string label) { y_.label = std::move(label); }
  /// Log axes ignore non-positive data. equal_aspect is ignored when an axis is logarithmic.
  void set_log_x(bool on) { x_.log = on; }
  void set_log_y(bool on) { y_.log = on; }
  void set_equal_aspect(bool on) { equal_aspect_ = on; }
  /// Fixed view window; data outside it are clipped. Without it the range fits all the data.
  void set_x_range(double lo, double hi);
  void set_y_range(double lo, double hi);
  void set_legend(LegendPlace place) { legend_ = place; }
  void set_grid(bool on) { grid_ = on; }

  /// A polyline through (x[i], y[i]); a non-finite point breaks it. Sizes must agree.
  void add_line(std::vector<double> x, std::vector<double> y, const LineStyle& style, std::string label = {});
  /// A staircase through (x, y) pairs in increasing x: each y holds until the next x (a
  /// best-so-far history, an empirical distribution function).
  void add_steps(const std::vector<std::pair<double, double>>& points, const LineStyle& style, std::string label = {});
  /// One marker at every finite (x[i], y[i]) inside the plot area.
  void add_markers(const std::vector<double>& x, const std::vector<double>& y, const MarkerStyle& style,
                   std::string label = {});
  /// A circle of radius r data units centred at (cx, cy). fill is an SVG colour or "none".
  /// Drawn as an SVG circle (an ellipse without equal aspect), or as a clipped polygon when it is
  /// huge compared with the view or an axis is logarithmic.
  void add_circle(double cx, double cy, double r, const LineStyle& stroke, std::string fill = "none",
                  double fill_opacity = 0.15, std::string label = {});
  /// Lines across the whole plot area (e.g. an axis to highlight, an asymptote).
  void add_hline(double y, const LineStyle& style, std::string label = {});
  void add_vline(double x, const LineStyle& style, std::string label = {});
  /// A text at a data position, offset by (dx, dy) pixels; dropped when outside the area.
  void add_text(double x, double y, std::string text, const std::string& color = "#333333",
                TextAnchor anchor = TextAnchor::start, double dx = 0, double dy = 0, double font_size = 11);

  /// Pixel layout and final ranges of this plot drawn in a width x height cell at (x0, y0).
  PanelGeometry layout(double x0, double y0, double width, double height) const;
  /// The SVG elements of this plot in that cell (no <svg> wrapper). id names its clip path.
  std::string render(double x0, double y0, double width, double height, const std::string& id) const;

 private:
  struct Axis {
    std::string label;
    bool log = false;
    std::optional<double> lo, hi;
  };
  enum class Kind { line, markers, circle, hline, vline, text };
  struct Item {
    Kind kind = Kind::line;
    std::vector<double> x, y;  // line/markers; circle: x = {cx, r}, y = {cy}; h/vline: one value
    LineStyle line;
    MarkerStyle marker;
    std::string fill = "none";
    double fill_opacity = 0.15;
    std::string label;   // legend entry (empty: none); for text items, the text
    TextAnchor anchor = TextAnchor::start;
    double dx = 0, dy = 0, font_size = 11;
  };
  struct Frame;      // computed layout, see svg_plot.cpp
  struct Occupancy;  // drawn points counted in the legend's candidate corners, see svg_plot.cpp

  Frame frame(double x0, double y0, double width, double height) const;
  void data_extent(bool along_x, double& lo, double& hi) const;
  static void render_item(const Item& it, const Frame& f, std::string& s, Occupancy* occ);

  std::string title_;
  Axis x_, y_;
  bool equal_aspect_ = false;
  bool grid_ = true;
  LegendPlace legend_ = LegendPlace::best;
  std::vector<Item> items_;
};

/// A picture of rows x cols panels (side by side or stacked), with an optional title and subtitle
/// line above them. Every cell has the same size.
class Figure {
 public:
  Figure(int rows, int cols, double panel_width = 640, double panel_height = 420);
  Plot& panel(int row, int col);
  const Plot& panel(int row, int col) const;
  void set_title(std::string title) { title_ = std::move(title); }
  void set_subtitle(std::string subtitle) { subtitle_ = std::move(subtitle); }
  double width() const { return cols_ * panel_width_; }
  double height() const;
  PanelGeometry geometry(int row, int col) const;
  /// The complete, self-contained SVG 1.1 document.
  std::string svg() const;

 private:
  double header_height() const;
  int rows_, cols_;
  double panel_width_, panel_height_;
  std::string title_, subtitle_;
  std::vector<Plot> panels_;
};

/// A single plot as a complete SVG document.
std::string to_svg(const Plot& plot, double width = 720, double height = 480);

}  // namespace receptune::svg
