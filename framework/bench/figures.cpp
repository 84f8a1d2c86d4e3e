// The bench's pictures beyond the convergence lines (docs/bench.md "Pictures"): runtime ECDFs,
// Dolan-More performance and More-Wild data profiles, fixed-budget quantile bands; built on
// svg_plot.hpp like every other picture of receptune.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include <receptune/bench/statistics.hpp>
#include <receptune/bench/text.hpp>
#include <receptune/error.hpp>
#include <receptune/svg_plot.hpp>

#include "summary_data.hpp"

namespace receptune::bench::detail {

namespace fs = std::filesystem;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kFeasibleBelow = 1e6;  // formulation.hpp: infeasible points score >= 1e6

svg::LineStyle series_style(size_t i, double width = 1.8, const std::string& dash = "", double opacity = 1.0) {
  return svg::LineStyle{svg::palette(i % 10), width, i < 10 ? dash : (dash.empty() ? "6 3" : dash), opacity};
}

void write_file(const fs::path& p, const std::string& text, std::vector<std::string>& files) {
  std::ofstream f(p, std::ios::binary);
  if (!f || !(f << text)) throw Error("cannot write '" + p.string() + "'");
  files.push_back(p.string());
}

/// An evaluation count as an integer when it is one.
std::string count_text(double x) {
  return x == std::floor(x) && std::fabs(x) < 1e15 ? std::to_string(static_cast<long long>(x)) : exact_number_text(x);
}

/// An empirical distribution function as steps: fraction of `total` values <= x, from x = 1 to
/// x_end (non-finite values never count).
std::vector<std::pair<double, double>> ecdf_points(std::vector<double> values, size_t total, double x_end) {
  std::sort(values.begin(), values.end());
  std::vector<std::pair<double, double>> pts{{1.0, 0.0}};
  if (total == 0) return pts;
  size_t k = 0;
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) break;
    k = i + 1;
    if (i + 1 < values.size() && values[i + 1] == values[i]) continue;
    pts.push_back({std::max(1.0, values[i]), static_cast<double>(k) / static_cast<double>(total)});
  }
  const double last = pts.back().first;
  pts.push_back({std::max(x_end, last), static_cast<double>(k) / static_cast<double>(total)});
  return pts;
}

/// Quantile q of sorted values, linear between order statistics; +inf where it touches +inf.
double quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return kInf;
  const double pos = q * static_cast<double>(sorted.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const double frac = pos - static_cast<double>(lo);
  if (frac == 0.0 || lo + 1 >= sorted.size()) return sorted[lo];
  if (!std::isfinite(sorted[lo + 1])) return kInf;
  return sorted[lo] + frac * (sorted[lo + 1] - sorted[lo]);
}

/// Best-so-far search value after e evaluations (+inf before the first entry).
double best_at(const std::vector<std::pair<double, double>>& h, double e) {
  double v = kInf;
  for (const auto& [x, f] : h) {
    if (x > e) break;
    v = f;
  }
  return v;
}

double max_evaluations(const std::vector<CellData>& cells) {
  double m = 1;
  for (const CellData& c : cells)
    for (const auto& [o, runs] : c.runs) {
      (void)o;
      for (const RunData& r : runs) m = std::max(m, r.evaluations);
    }
  return m;
}

// A panel whose y axis is a fraction (ECDFs and profiles): log x, y in [0, 1].
void fraction_panel(svg::Plot& p, const std::string& title, const std::string& x_label, const std::string& y_label,
                    svg::LegendPlace legend) {
  p.set_title(title);
  p.set_x_label(x_label);
  p.set_y_label(y_label);
  p.set_log_x(true);
  p.set_y_range(0.0, 1.0);
  p.set_legend(legend);
}

void ecdf_panel(svg::Plot& p, const std::string& title, const std::map<std::string, std::vector<double>, NaturalLess>& to,
                const std::map<std::string, size_t, NaturalLess>& total, double x_end, const std::string& scope,
                std::ostringstream& csv) {
  fraction_panel(p, title, "evaluations (log scale)", "fraction of (run, target) pairs", svg::LegendPlace::top_left);
  size_t i = 0;
  for (const auto& [name, values] : to) {
    const auto pts = ecdf_points(values, total.at(name), x_end);
    p.add_steps(pts, series_style(i++), name);
    for (const auto& [x, y] : pts)
      csv << csv_field(scope) << "," << csv_field(name) << "," << count_text(x) << "," << exact_number_text(y) << "\n";
  }
}

void write_ecdf(const std::vector<CellData>& cells, const fs::path& dir, std::vector<std::string>& files,
                std::string& list) {
  const double x_end = max_evaluations(cells);
  const int cols = static_cast<int>(std::min<size_t>(3, cells.size() + 1));
  const int rows = static_cast<int>((cells.size() + 1 + static_cast<size_t>(cols) - 1) / static_cast<size_t>(cols));
  svg::Figure fig(rows, cols, 480, 340);
  fig.set_title("Runtime ECDF: (run, target) pairs reached against evaluations");
  fig.set_subtitle("targets reference + delta, delta = 1e-1 .. 1e-6 (h-type: absolute, down to the tangency "
                   "tolerance); only runs whose winner passed verification reach a target");
  std::ostringstream csv;
  csv << "scope,optimizer,evaluations,fraction\n";
  std::map<std::string, std::vector<double>, NaturalLess> all;
  std::map<std::string, size_t, NaturalLess> all_total;
  for (const CellData& c : cells)
    for (const auto& [name, runs] : c.runs)
      for (const RunData& r : runs) {
        all[name].insert(all[name].end(), r.to.begin(), r.to.end());
        all_total[name] += r.to.size();
      }
  ecdf_panel(fig.panel(0, 0), "all " + std::to_string(cells.size()) + " cells", all, all_total, x_end, "all", csv);
  for (size_t k = 0; k < cells.size(); ++k) {
    std::map<std::string, std::vector<double>, NaturalLess> to;
    std::map<std::string, size_t, NaturalLess> total;
    for (const auto& [name, runs] : cells[k].runs)
      for (const RunData& r : runs) {
        to[name].insert(to[name].end(), r.to.begin(), r.to.end());
        total[name] += r.to.size();
      }
    const int at = static_cast<int>(k + 1);
    ecdf_panel(fig.panel(at / cols, at % cols), cells[k].name(), to, total, x_end, cells[k].name(), csv);
  }
  write_file(dir / "ecdf.svg", fig.svg(), files);
  write_file(dir / "ecdf.csv", csv.str(), files);
  list += "- ecdf.svg (data: ecdf.csv): runtime ECDF over (run, target) pairs, pooled over the cells and per cell\n";
}

void write_profiles(const std::vector<CellData>& cells, const fs::path& dir, std::vector<std::string>& files,
                    std::string& list) {
  svg::Figure fig(1, 2, 560, 380);
  fig.set_title("Performance profile (Dolan-More) and data profile (More-Wild)");
  fig.set_subtitle("target of each cell: delta = 1e-3 (or the finest the cell has); only verified runs reach it");
  // Performance: per cell, the ERT of each optimizer over the best ERT of the cell.
  std::map<std::string, std::vector<double>, NaturalLess> ratios, kappas;
  std::map<std::string, size_t, NaturalLess> n_cells, n_runs;
  double max_ratio = 2, max_kappa = 1;
  for (const CellData& c : cells) {
    if (c.targets.deltas.empty()) continue;
    const size_t k = profile_target(c.targets);
    std::map<std::string, double> ert;
    double best = kInf;
    for (const auto& [name, runs] : c.runs) {
      std::vector<double> to, ev;
      for (const RunData& r : runs) {
        to.push_back(r.to[k]);
        ev.push_back(r.evaluations);
        const double kappa = r.to[k] / static_cast<double>(r.dimension + 1);
        kappas[name].push_back(kappa);
        if (std::isfinite(kappa)) max_kappa = std::max(max_kappa, kappa);
        ++n_runs[name];
      }
      ert[name] = expected_running_time(to, ev);
      best = std::min(best, ert[name]);
    }
    for (const auto& [name, e] : ert) {
      const double r = std::isfinite(e) ? e / best : kInf;
      ratios[name].push_back(r);
      if (std::isfinite(r)) max_ratio = std::max(max_ratio, r);
      ++n_cells[name];
    }
  }
  svg::Plot& perf = fig.panel(0, 0);
  fraction_panel(perf, "performance profile over " + std::to_string(cells.size()) + " cells",
                 "alpha: ERT / best ERT of the cell (log scale)", "fraction of cells with ratio <= alpha",
                 svg::LegendPlace::bottom_right);
  svg::Plot& data = fig.panel(0, 1);
  fraction_panel(data, "data profile over the runs", "kappa: evaluations / (n + 1), n = number of gains (log scale)",
                 "fraction of runs at the target by kappa", svg::LegendPlace::top_left);
  size_t i = 0;
  for (const auto& [name, r] : ratios) perf.add_steps(ecdf_points(r, n_cells[name], 2 * max_ratio), series_style(i++), name);
  i = 0;
  for (const auto& [name, k] : kappas) data.add_steps(ecdf_points(k, n_runs[name], 2 * max_kappa), series_style(i++), name);
  write_file(dir / "profiles.svg", fig.svg(), files);
  list += "- profiles.svg: Dolan-More performance profile (ERT ratios per cell) and More-Wild data profile (runs "
          "against evaluations / (n + 1))\n";
}

/// Precision of a search value against the cell's reference, as its targets measure it: f - ref
/// (h-type) or (f - ref) / |ref|; infeasible values are +inf; at or below the reference it is
/// clipped to `floor` (so the log axis keeps it).
double precision(const Targets& t, double f, double floor) {
  if (!(f < kFeasibleBelow)) return kInf;
  if (!std::isfinite(t.reference)) return f;
  const double d = t.h_type_value || t.reference == 0 ? f - t.reference : (f - t.reference) / std::fabs(t.reference);
  return std::max(d, floor);
}

void write_fixed_budget(const CellData& c, const fs::path& dir, std::vector<std::string>& files, std::string& list) {
  double x_end = 1;
  for (const auto& [o, runs] : c.runs) {
    (void)o;
    for (const RunData& r : runs) x_end = std::max(x_end, r.evaluations);
  }
  std::vector<double> grid;
  for (int k = 0; k <= 120; ++k) grid.push_back(std::pow(x_end, k / 120.0));
  const Targets& t = c.targets;
  const double floor = 1e-3 * (t.deltas.empty() ? 1e-6 : t.deltas.back());
  const bool relative_to_reference = std::isfinite(t.reference);
  svg::Figure fig(1, 1, 820, 520);
  fig.set_title("Fixed budget: " + c.name());
  fig.set_subtitle(std::string(relative_to_reference ? (t.h_type_value ? "f - reference" : "(f - reference) / |reference|")
                                                    : "f") +
                   " of the best-so-far search value f" + (t.fixed ? "" : " (reference: best of this bench)") +
                   "; median solid, 25-75% dashed, 10-90% dotted; seeding included");
  svg::Plot& p = fig.panel(0, 0);
  p.set_x_label("evaluations (log scale)");
  p.set_y_label(relative_to_reference ? "precision (log scale)" : "best-so-far search value (log scale)");
  p.set_log_x(true);
  p.set_log_y(true);
  size_t i = 0;
  for (const auto& [name, runs] : c.runs) {
    std::vector<double> q[5];
    for (double x : grid) {
      std::vector<double> v;
      for (const RunData& r : runs) v.push_back(precision(t, best_at(r.history, x), floor));
      std::sort(v.begin(), v.end());
      const double qs[5] = {0.1, 0.25, 0.5, 0.75, 0.9};
      for (int j = 0; j < 5; ++j) {
        const double y = quantile(v, qs[j]);
        q[j].push_back(std::isfinite(y) ? y : std::numeric_limits<double>::quiet_NaN());  // not drawn
      }
    }
    p.add_line(grid, q[2], series_style(i, 2.0), name);
    p.add_line(grid, q[1], series_style(i, 1.3, "6 3", 0.8));
    p.add_line(grid, q[3], series_style(i, 1.3, "6 3", 0.8));
    p.add_line(grid, q[0], series_style(i, 1.0, "2 3", 0.6));
    p.add_line(grid, q[4], series_style(i, 1.0, "2 3", 0.6));
    ++i;
  }
  const std::string name =
      "fixed-budget-" + safe_file_part(c.problem) + "-" + safe_file_part(c.controller) + "-" + safe_file_part(c.formulation) + ".svg";
  write_file(dir / name, fig.svg(), files);
  list += "- " + name + ": quantile bands of the best-so-far precision against evaluations\n";
}

}  // namespace

size_t profile_target(const Targets& t) {
  for (size_t k = 0; k < t.deltas.size(); ++k)
    if (std::fabs(t.deltas[k] - 1e-3) <= 1e-15) return k;
  return t.deltas.empty() ? 0 : t.deltas.size() - 1;
}

void write_figures(const std::vector<CellData>& cells, const std::string& dir, std::vector<std::string>& files,
                   std::string& list) {
  if (cells.empty()) return;
  write_ecdf(cells, dir, files, list);
  write_profiles(cells, dir, files, list);
  for (const CellData& c : cells) write_fixed_budget(c, dir, files, list);
}

}  // namespace receptune::bench::detail
