#include <receptune/bench/summary.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <tuple>

#include "summary_data.hpp"

#include <receptune/bench/exports.hpp>
#include <receptune/bench/references.hpp>
#include <receptune/bench/records.hpp>
#include <receptune/bench/statistics.hpp>
#include <receptune/bench/text.hpp>
#include <receptune/bench/design_text.hpp>
#include <receptune/design.hpp>
#include <receptune/design_plots.hpp>
#include <receptune/registry.hpp>
#include <receptune/simulation.hpp>

namespace receptune::bench {

namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
// formulation.hpp: any infeasible point has penalised fitness >= 1e6.
constexpr double kFeasibleBelow = 1e6;

double number_field(const nlohmann::json& r, const char* key) {
  auto it = r.find(key);
  return it != r.end() && it->is_number() ? it->get<double>() : kNaN;
}
std::string string_field(const nlohmann::json& r, const char* key) {
  auto it = r.find(key);
  return it != r.end() && it->is_string() ? it->get<std::string>() : "";
}

/// Median with +inf allowed (a run that never got there); NaN for no values.
double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct History {
  std::vector<std::pair<double, double>> points;  // (evaluations, best-so-far fitness)
  double at(double e) const {                      // best so far after e evaluations
    double v = kInf;
    for (const auto& [x, f] : points) {
      if (x > e) break;
      v = f;
    }
    return v;
  }
};

History history_of(const nlohmann::json& r) {
  History h;
  auto it = r.find("history");
  if (it == r.end() || !it->is_array()) return h;
  for (const auto& p : *it)
    if (p.is_array() && p.size() == 2 && p[0].is_number() && p[1].is_number())
      h.points.push_back({p[0].get<double>(), p[1].get<double>()});
  return h;
}

using detail::CellData;
using detail::NaturalLess;
using detail::RunData;

struct NaturalLess3 {
  bool operator()(const std::tuple<std::string, std::string, std::string>& a,
                  const std::tuple<std::string, std::string, std::string>& b) const {
    if (std::get<0>(a) != std::get<0>(b)) return detail::natural_less(std::get<0>(a), std::get<0>(b));
    if (std::get<1>(a) != std::get<1>(b)) return detail::natural_less(std::get<1>(a), std::get<1>(b));
    return detail::natural_less(std::get<2>(a), std::get<2>(b));
  }
};

struct PublishedValue {
  std::string label;
  std::vector<double> gains;
  double value = kNaN, ms = kNaN;
  bool feasible = false;
  std::string why;
};

DesignText text_from_record(const nlohmann::json& r) {
  DesignText t;
  const auto& dt = r.at("design_text");
  for (const auto& [k, v] : dt.at("values").items()) t.values[k] = v.get<std::string>();
  for (const auto& kv : dt.at("optimizer_options")) t.optimizer_options.push_back({kv.at(0), kv.at(1)});
  return t;
}

/// The problem file's published designs for the group's controller, verified like the runs.
std::vector<PublishedValue> published_values(const nlohmann::json& example, std::string& note) {
  std::vector<PublishedValue> out;
  try {
    if (!example.contains("design_text") || example["design_text"]["values"].empty()) return out;
    const Problem problem = load_problem(string_field(example, "problem_ref"));
    const std::string ctrl_name = string_field(example, "controller");
    std::vector<const PublishedDesign*> mine;
    for (const auto& d : problem.published)
      if (lower(d.controller) == lower(ctrl_name)) mine.push_back(&d);
    if (mine.empty()) return out;
    std::shared_ptr<const Controller> ctrl(controller_registry().create(ctrl_name));
    auto loop = std::make_shared<Loop>(problem.plant, ctrl, problem.delay);
    const DesignSpec spec = make_design_spec(problem, *loop, text_from_record(example));
    for (const PublishedDesign* d : mine) {
      PublishedValue pv;
      pv.label = d->label;
      pv.gains = d->gains;
      const Eigen::VectorXd theta =
          Eigen::Map<const Eigen::VectorXd>(d->gains.data(), static_cast<Eigen::Index>(d->gains.size()));
      pv.value = verified_value(problem, *loop, spec, theta, pv.why, &pv.ms);
      pv.feasible = pv.why.empty();
      out.push_back(pv);
    }
  } catch (const std::exception& e) {
    note = "published designs not evaluated: " + one_line(e.what());
    out.clear();
  }
  return out;
}

const PublishedValue* best_published(const std::vector<PublishedValue>& pub) {
  const PublishedValue* best = nullptr;
  for (const auto& p : pub) {
    if (std::isnan(p.value)) continue;
    if (!best || (p.feasible && !best->feasible) || (p.feasible == best->feasible && p.value < best->value)) best = &p;
  }
  return best;
}

/// Median best-so-far over runs on a thinned grid of evaluation counts; feasible part only.
std::vector<std::pair<double, double>> median_curve(const std::vector<RunData>& runs) {
  std::vector<History> hs;
  std::set<double> xs;
  double last = 0;
  for (const RunData& r : runs) {
    hs.push_back(History{r.history});
    for (const auto& p : r.history) xs.insert(p.first);
    last = std::max(last, r.evaluations);
  }
  if (std::isfinite(last) && last > 0) xs.insert(last);
  std::vector<double> grid(xs.begin(), xs.end());
  if (grid.size() > 400) {  // keep ~400 points, log-spaced in the index
    std::vector<double> thin;
    for (int k = 0; k < 400; ++k) {
      const size_t i = static_cast<size_t>(std::floor(std::pow(static_cast<double>(grid.size() - 1), k / 399.0)));
      if (thin.empty() || grid[i] != thin.back()) thin.push_back(grid[i]);
    }
    if (thin.back() != grid.back()) thin.push_back(grid.back());
    grid = thin;
  }
  std::vector<std::pair<double, double>> out;
  for (double x : grid) {
    std::vector<double> v;
    for (const auto& h : hs) v.push_back(h.at(x));
    const double m = median(v);
    if (std::isfinite(m) && m < kFeasibleBelow) out.push_back({x, m});
  }
  return out;
}


void write_text(const fs::path& p, const std::string& text) {
  std::ofstream f(p);
  if (!f || !(f << text)) throw Error("cannot write '" + p.string() + "'");
}

std::string gains_text(const std::vector<double>& g) {
  std::string s = "(";
  for (size_t i = 0; i < g.size(); ++i) s += (i ? ", " : "") + table_number(g[i], 5);
  return s + ")";
}


/// The tie tolerance of a cell's values: the formulation's tangency tolerance for h-type values
/// (F1, F2, F5-tangency), else 1e-6 relative to the smallest finite magnitude (at least 1e-300).
double tie_tolerance(const nlohmann::json& example, const std::vector<double>& values) {
  const std::string form = string_field(example, "formulation"), obj = string_field(example, "objective");
  const bool h_type = form == "F1" || form == "F2" || (form == "F5" && obj == "tangency");
  const double tol = number_field(example, "tangency_tol");
  if (h_type && std::isfinite(tol) && tol > 0) return tol;
  double scale = kInf;
  for (double v : values)
    if (std::isfinite(v)) scale = std::min(scale, std::fabs(v));
  return std::isfinite(scale) ? std::max(1e-6 * scale, 1e-300) : 0.0;
}

/// Appends the pairwise test table of one cell to `body`; returns per optimizer the pairs it won
/// and lost (significant after Holm).
std::map<std::string, std::pair<long, long>> pairwise_section(const CellData& cell, std::ostringstream& body) {
  std::map<std::string, std::pair<long, long>> out;
  std::vector<std::string> names;
  std::vector<std::vector<double>> finals;
  std::vector<double> pooled;
  const nlohmann::json* example = nullptr;
  for (const auto& [name, runs] : cell.runs) {
    names.push_back(name);
    std::vector<double> v;
    for (const RunData& run : runs) {
      const double x = run.success ? record_value(*run.record) : kInf;
      v.push_back(std::isnan(x) ? kInf : x);  // failures ranked worst
      if (!example) example = run.record;
    }
    pooled.insert(pooled.end(), v.begin(), v.end());
    finals.push_back(std::move(v));
    out[name] = {0, 0};
  }
  if (names.size() < 2 || !example) return out;
  const double tol = tie_tolerance(*example, pooled);
  for (auto& v : finals) v = tie_within(v, pooled, tol);
  struct Pair {
    size_t a, b;
    MannWhitney test;
    double a12;
  };
  std::vector<Pair> pairs;
  std::vector<double> p;
  for (size_t a = 0; a < names.size(); ++a)
    for (size_t b = a + 1; b < names.size(); ++b) {
      pairs.push_back({a, b, mann_whitney_u(finals[a], finals[b]), vargha_delaney_a12(finals[a], finals[b])});
      p.push_back(pairs.back().test.p);
    }
  const std::vector<double> adj = holm_adjust(p);
  body << "Pairwise (Mann-Whitney U on verified final values, failures worst, ties within "
       << table_number(tol, 3) << "; Holm over " << pairs.size() << " pairs):\n\n"
       << "| A | B | U | p | p (Holm) | A12 | verdict |\n|---|---|---|---|---|---|---|\n";
  for (size_t i = 0; i < pairs.size(); ++i) {
    const Pair& q = pairs[i];
    std::string verdict = "no significant difference";
    if (adj[i] < 0.05 && q.a12 != 0.5) {
      const bool a_wins = q.a12 > 0.5;
      verdict = (a_wins ? names[q.a] : names[q.b]) + " better";
      ++(a_wins ? out[names[q.a]].first : out[names[q.b]].first);
      ++(a_wins ? out[names[q.b]].second : out[names[q.a]].second);
    }
    body << "| " << names[q.a] << " | " << names[q.b] << " | " << table_number(q.test.u) << " | "
         << table_number(q.test.p, 3) << (q.test.exact ? " (exact)" : "") << " | " << table_number(adj[i], 3) << " | "
         << table_number(q.a12, 3) << " | " << verdict << " |\n";
  }
  body << "\n";
  return out;
}

}  // namespace

/// "chain_2" < "chain_10": digit runs compare as numbers; a strict weak order on distinct names.
bool detail::natural_less(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      size_t i2 = i, j2 = j;
      while (i2 < a.size() && std::isdigit(static_cast<unsigned char>(a[i2]))) ++i2;
      while (j2 < b.size() && std::isdigit(static_cast<unsigned char>(b[j2]))) ++j2;
      const std::string x = a.substr(i, i2 - i), y = b.substr(j, j2 - j);
      const std::string xs = x.substr(std::min(x.find_first_not_of('0'), x.size()));
      const std::string ys = y.substr(std::min(y.find_first_not_of('0'), y.size()));
      if (xs.size() != ys.size()) return xs.size() < ys.size();
      if (xs != ys) return xs < ys;
      i = i2;
      j = j2;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  if (a.size() - i != b.size() - j) return a.size() - i < b.size() - j;
  return a < b;  // equal as numbers ("5" and "05"): still distinct names
}

double record_value(const nlohmann::json& r) {
  const std::string form = string_field(r, "formulation");
  std::string obj = string_field(r, "objective");
  const double d = number_field(r, "min_distance"), ms = number_field(r, "ms_target");
  const double h = std::isfinite(d) && ms > 1 ? (d - 1.0 / ms) * (d - 1.0 / ms) : kNaN;
  if (form == "F1" || form == "F2" || (form == "F5" && obj == "tangency")) return h;
  if (form == "F3" && obj == "tangency") obj = "iae";  // as DesignObjective does
  const double J = number_field(r, form == "F4" ? "iae" : obj.c_str());
  if (form == "F3" || form == "F5") return J;
  if (form == "F4") {
    const double a = std::isfinite(number_field(r, "alpha")) ? number_field(r, "alpha") : 0.5;
    return a * h + (1 - a) * J;
  }
  return kNaN;
}

std::string value_definition(const std::string& formulation, const std::string& objective) {
  const std::string kind = formulation.substr(0, 2);
  const char* h = "h = (min|1+L| - 1/Ms)^2";
  if (kind == "F1" || kind == "F2" || (kind == "F5" && objective == "tangency")) return std::string("verified ") + h;
  if (kind == "F4") return std::string("verified alpha h + (1 - alpha) IAE, ") + h;
  std::string J = objective == "tangency" || objective.empty() ? "iae" : objective;
  J = upper(J);
  return "verified " + J + " of the simulated response";
}

namespace {

const char* const kDeltaNames[] = {"1e-1", "1e-2", "1e-3", "1e-4", "1e-5", "1e-6"};
const double kDeltas[] = {1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6};

std::string delta_name(double d) {
  for (size_t k = 0; k < 6; ++k)
    if (std::fabs(d - kDeltas[k]) <= 1e-12 * kDeltas[k]) return kDeltaNames[k];
  return table_number(d, 3);
}

/// The records (one per key) grouped into (problem, controller, formulation) cells.
std::vector<CellData> group_cells(const std::map<std::string, const nlohmann::json*>& by_key) {
  std::map<std::tuple<std::string, std::string, std::string>, CellData, NaturalLess3> m;
  for (const auto& [k, r] : by_key) {
    (void)k;
    CellData& c = m[{string_field(*r, "problem"), string_field(*r, "controller"), string_field(*r, "formulation_label")}];
    c.problem = string_field(*r, "problem");
    c.controller = string_field(*r, "controller");
    c.formulation = string_field(*r, "formulation_label");
    if (c.objective.empty()) c.objective = string_field(*r, "objective");
    RunData run;
    run.record = r;
    run.seed = r->contains("seed") && (*r)["seed"].is_number_unsigned() ? (*r)["seed"].get<std::uint64_t>() : 0;
    run.success = r->value("success", false);
    const double e = number_field(*r, "evaluations");
    run.evaluations = std::isfinite(e) ? e : 0.0;
    run.history = history_of(*r).points;
    if (auto g = r->find("gains"); g != r->end() && g->is_array()) run.dimension = g->size();
    c.runs[string_field(*r, "optimizer_label")].push_back(std::move(run));
  }
  std::vector<CellData> out;
  for (auto& [k, c] : m) {
    (void)k;
    out.push_back(std::move(c));
  }
  return out;
}

/// The targets of a cell: its [[reference]] entry, verified again now (a mismatch is an Error),
/// or else the best-of-bench rule, labelled as such. Fills every run's evaluations to target.
void set_targets(CellData& cell, std::string& note) {
  const nlohmann::json& example = *cell.runs.begin()->second.front().record;
  double tol = number_field(example, "tangency_tol");
  if (!(tol > 0)) tol = FormulationOptions{}.tangency_tol;
  const std::string kind = cell.formulation.substr(0, 2);
  const bool h = kind == "F1" || kind == "F2" || (kind == "F5" && cell.objective == "tangency");
  std::unique_ptr<Problem> problem;
  std::shared_ptr<Loop> loop;
  DesignSpec spec;
  try {
    if (!example.contains("design_text") || example["design_text"]["values"].empty())
      throw Error("the records do not say how they were designed");
    problem = std::make_unique<Problem>(load_problem(string_field(example, "problem_ref")));
    std::shared_ptr<const Controller> ctrl(controller_registry().create(cell.controller));
    loop = std::make_shared<Loop>(problem->plant, ctrl, problem->delay);
    spec = make_design_spec(*problem, *loop, text_from_record(example));
  } catch (const std::exception& e) {
    note = "reference values not looked up: " + one_line(e.what());
    problem.reset();
  }
  const ReferenceValue* r = problem ? find_reference(*problem, *loop, spec) : nullptr;
  if (r) {
    check_reference(*problem, *loop, spec, *r);  // refuses a value the analysis does not give
    cell.targets = make_targets(r->value, h, tol);
    cell.targets.fixed = true;
    cell.targets.source = reference_name(*problem, *r);
    cell.targets.provenance = r->provenance;
  } else {
    double best = kInf;
    for (const auto& [o, runs] : cell.runs) {
      (void)o;
      for (const RunData& run : runs)
        for (const auto& p : run.history)
          if (p.second < kFeasibleBelow) best = std::min(best, p.second);
    }
    cell.targets = make_targets(std::isfinite(best) ? best : kNaN, h, tol);
    cell.targets.source = "best of this bench";
  }
  for (auto& [o, runs] : cell.runs) {
    (void)o;
    for (RunData& run : runs) run.to = evaluations_to_targets(*run.record, cell.targets.levels);
  }
}

struct Overall {
  long runs = 0, successes = 0, pairs = 0, reached = 0, wins = 0, losses = 0;
};

/// The ERT table of a cell (and its CSV columns, per optimizer, in `ert_csv`).
void ert_section(const CellData& cell, std::ostringstream& body, std::map<std::string, std::string>& ert_csv,
                 std::map<std::string, Overall, NaturalLess>& overall) {
  const Targets& t = cell.targets;
  body << "ERT (COCO's expected running time: evaluations of all runs, seeding included, over the runs that reached "
          "the target; [10%, 90%] of 1000 bootstrap resamples; k/n runs reached it) to the targets "
       << (t.h_type_value ? "reference + delta (absolute; h-type value, down to the tangency tolerance)"
                          : "reference + delta |reference| (relative)")
       << ":\n\n| optimizer |";
  for (double d : t.deltas) body << " delta " << delta_name(d) << " |";
  body << "\n|---|";
  for (size_t k = 0; k < t.deltas.size(); ++k) body << "---|";
  body << "\n";
  for (const auto& [name, runs] : cell.runs) {
    body << "| " << name << " |";
    std::string csv;
    for (size_t j = 0; j < 6; ++j) {
      size_t k = t.deltas.size();
      for (size_t i = 0; i < t.deltas.size(); ++i)
        if (delta_name(t.deltas[i]) == kDeltaNames[j]) k = i;
      if (k == t.deltas.size()) {
        csv += ",,,,";
        continue;
      }
      std::vector<double> to, evals;
      long reached = 0;
      for (const RunData& run : runs) {
        to.push_back(run.to[k]);
        evals.push_back(run.evaluations);
        reached += std::isfinite(run.to[k]) ? 1 : 0;
      }
      const double ert = expected_running_time(to, evals);
      const Interval ci = bootstrap_ert(to, evals);
      overall[name].pairs += static_cast<long>(runs.size());
      overall[name].reached += reached;
      body << " " << (std::isfinite(ert) ? table_number(ert, 4) + " [" + table_number(ci.lo, 3) + ", " +
                                               table_number(ci.hi, 3) + "]"
                                         : std::string("-"))
           << " " << reached << "/" << runs.size() << " |";
      csv += "," + std::to_string(reached) + "," + table_number(ert, 10) + "," + table_number(ci.lo, 10) + "," +
             table_number(ci.hi, 10);
    }
    body << "\n";
    ert_csv[name] = csv;
  }
  body << "\n";
}

/// The section of one cell: value, reference, published designs, success and values, ERT,
/// pairwise tests; its summary.csv rows.
void cell_section(CellData& cell, std::ostringstream& body, std::ostringstream& csv,
                  std::map<std::string, Overall, NaturalLess>& overall) {
  const nlohmann::json& example = *cell.runs.begin()->second.front().record;
  const std::string definition = value_definition(cell.formulation, cell.objective);
  std::string note, ref_note;
  const std::vector<PublishedValue> pub = published_values(example, note);
  const PublishedValue* best_pub = best_published(pub);
  set_targets(cell, ref_note);
  const Targets& t = cell.targets;
  body << "## " << cell.problem << " / " << cell.controller << " / " << cell.formulation << "\n\nValue: " << definition << ".\n\n";
  if (t.fixed)
    body << "Reference value " << table_number(t.reference, 10) << " from " << t.source
         << ", re-verified by the exact analysis for this bench. Provenance: " << t.provenance << "\n";
  else
    body << "**No reference value for this cell** (no matching [[reference]] entry in the problem file): targets are "
            "relative to the best of this bench, the lowest feasible search value any run reached ("
         << table_number(t.reference, 10) << "); this moves when optimizers are added.\n";
  if (!ref_note.empty()) body << "\n" << ref_note << "\n";
  if (!note.empty()) body << "\n" << note << "\n";
  if (!pub.empty()) {
    body << "\nPublished designs (verified here):\n";
    for (const auto& p : pub)
      body << "- " << p.label << " " << gains_text(p.gains) << ": value " << table_number(p.value) << ", achieved Ms "
           << table_number(p.ms, 5) << (p.feasible ? ", meets the constraints" : ", does NOT meet them: " + p.why)
           << "\n";
  }
  body << "\n| optimizer | success [Wilson 95%] | best | median | worst | median evals | median time |\n"
       << "|---|---|---|---|---|---|---|\n";
  std::map<std::string, std::string> ert_csv;
  std::ostringstream ert_body;
  ert_section(cell, ert_body, ert_csv, overall);
  for (const auto& [name, runs] : cell.runs) {
    std::vector<double> values, evals, walls;
    long successes = 0;
    for (const RunData& run : runs) {
      if (run.success) {
        ++successes;
        const double v = record_value(*run.record);
        if (!std::isnan(v)) values.push_back(v);
      }
      evals.push_back(run.evaluations);
      const double w = number_field(*run.record, "wall_time_s");
      if (std::isfinite(w)) walls.push_back(w);
    }
    std::sort(values.begin(), values.end());
    const size_t n = runs.size();
    const double best = values.empty() ? kNaN : values.front();
    const double worst = values.empty() ? kNaN : values.back();
    const double med = median(values);
    const Interval ci = wilson_interval(successes, static_cast<long>(n));
    Overall& ov = overall[name];
    ov.runs += static_cast<long>(n);
    ov.successes += successes;
    body << "| " << name << " | " << successes << "/" << n << " [" << table_number(100 * ci.lo, 3) << "%, "
         << table_number(100 * ci.hi, 3) << "%] | " << table_number(best) << " | " << table_number(med) << " | "
         << table_number(worst) << " | " << table_number(median(evals)) << " | " << duration_text(median(walls))
         << " |\n";
    csv << csv_field(cell.problem) << "," << csv_field(cell.controller) << "," << csv_field(cell.formulation) << ","
        << csv_field(name) << "," << n << "," << successes << ","
        << table_number(n ? static_cast<double>(successes) / static_cast<double>(n) : kNaN, 6) << ","
        << table_number(ci.lo, 6) << "," << table_number(ci.hi, 6) << "," << csv_field(definition) << ","
        << table_number(best, 10) << "," << table_number(med, 10) << "," << table_number(worst, 10) << ","
        << table_number(t.reference, 10) << "," << csv_field(t.fixed ? t.source : "best of this bench")
        << ert_csv[name] << "," << table_number(median(evals), 10) << "," << table_number(median(walls), 6) << ","
        << csv_field(best_pub ? best_pub->label : "") << "," << (best_pub ? table_number(best_pub->value, 10) : "")
        << "," << (best_pub ? (best_pub->feasible ? "true" : "false") : "") << "\n";
  }
  if (best_pub)
    body << "| *published " << best_pub->label << "* | " << (best_pub->feasible ? "meets" : "fails") << " | "
         << table_number(best_pub->value) << " | | | | |\n";
  body << "\n" << ert_body.str();
  for (const auto& [name, won] : pairwise_section(cell, body)) {
    overall[name].wins += won.first;
    overall[name].losses += won.second;
  }
}

const char* const kHowToRead =
    "How to read it:\n"
    "- **success**: the winner, re-checked by the exact analysis (Nyquist on a fresh grid, roots, simulation), is "
    "stable and meets the formulation's constraints; [lo, hi] is the Wilson 95% interval of the success rate.\n"
    "- **value** (best / median / worst of the successful runs): the verified figure of the winner, defined per "
    "cell below; h = (min|1+L| - 1/Ms)^2 from the verified minimum distance and the Ms target.\n"
    "- **targets**: reference + delta |reference| for delta = 1e-1 .. 1e-6 (relative); for h-type values "
    "reference + delta absolute, down to the tangency tolerance. The reference is the problem file's [[reference]] "
    "entry for the cell, verified again for this summary; a cell without one says so and uses the best of this "
    "bench. A run reaches a target at its first feasible search value <= the target, and only if its winner passed "
    "verification.\n"
    "- **ERT**: evaluations of all runs (to the target for the runs that reached it, all of them for the others) "
    "over the number of runs that reached it; [10%, 90%] from 1000 bootstrap resamples of the runs.\n"
    "- **pairwise**: per cell, a two-sided Mann-Whitney U test of every pair of optimizers on the verified final "
    "values, failed runs ranked worst (tied with each other), values within the tie tolerance counted equal; "
    "p-values Holm-corrected over the cell's pairs; A12 = P(a run of A beats one of B) + P(tie)/2. \"A better\" only "
    "where the Holm-corrected p < 0.05.\n"
    "- **published**: the problem file's published gains for the controller, verified the same way; the best one "
    "meeting the constraints is quoted.\n\n";

/// convergence-<problem>.svg (and per (controller, formulation) when a problem has several):
/// median best-so-far search value against evaluations, where the median run is feasible.
void write_convergence(const std::vector<CellData>& cells, const fs::path& dir, std::vector<std::string>& files,
                       std::string& pictures) {
  struct Line {
    std::string controller, formulation, optimizer;
    std::vector<std::pair<double, double>> curve;
  };
  std::map<std::string, std::vector<Line>, NaturalLess> lines;
  std::map<std::string, std::set<std::pair<std::string, std::string>>> pairs_of_problem;
  for (const CellData& c : cells)
    for (const auto& [name, runs] : c.runs) {
      lines[c.problem].push_back({c.controller, c.formulation, name, median_curve(runs)});
      pairs_of_problem[c.problem].insert({c.controller, c.formulation});
    }
  auto svg = [&](const std::string& name, const std::string& title, const std::vector<const Line*>& ls, bool full_label) {
    std::vector<std::string> labels;
    std::vector<std::vector<std::pair<double, double>>> series;
    for (const Line* l : ls)
      if (!l->curve.empty()) {
        labels.push_back(full_label ? l->controller + " " + l->formulation + " " + l->optimizer : l->optimizer);
        series.push_back(l->curve);
      }
    if (series.empty()) return;
    write_text(dir / name, convergence_svg(title, labels, series));
    files.push_back((dir / name).string());
    pictures += "- " + name + ": median best-so-far search value against evaluations, where the median run is "
                "feasible\n";
  };
  for (const auto& [problem, ls] : lines) {
    const bool several = pairs_of_problem[problem].size() > 1;
    std::vector<const Line*> all;
    for (const auto& l : ls) all.push_back(&l);
    svg("convergence-" + safe_file_part(problem) + ".svg",
        "Median best-so-far (search fitness) vs evaluations: " + problem, all, several);
    if (several)
      for (const auto& [c, f] : pairs_of_problem[problem]) {
        std::vector<const Line*> sub;
        for (const auto& l : ls)
          if (l.controller == c && l.formulation == f) sub.push_back(&l);
        svg("convergence-" + safe_file_part(problem) + "-" + safe_file_part(c) + "-" + safe_file_part(f) + ".svg",
            "Median best-so-far vs evaluations: " + problem + " / " + c + " / " + f, sub, false);
      }
  }
}

}  // namespace

std::vector<std::string> write_summary(const std::vector<nlohmann::json>& records, const std::string& dir_name) {
  const fs::path dir(dir_name);
  // Deduplicate by key and order by key, so the summary does not depend on the finishing order.
  std::map<std::string, const nlohmann::json*> by_key;
  std::set<std::string> suites;
  long budget = 0;
  double time_limit = 0;
  for (const auto& r : records) {
    const std::string k = record_key(r);
    if (k.empty() || !by_key.emplace(k, &r).second) continue;
    suites.insert(string_field(r, "suite"));
    if (r.contains("design_text")) {
      const auto& v = r["design_text"]["values"];
      auto text_number = [&](const char* key) {
        return v.contains(key) && v[key].is_string() ? std::strtod(v[key].get<std::string>().c_str(), nullptr) : 0.0;
      };
      budget = std::max(budget, static_cast<long>(text_number("budget")));
      time_limit = std::max(time_limit, text_number("time_limit"));
    }
  }
  std::vector<CellData> cells = group_cells(by_key);
  std::string suite_names;
  for (const auto& s : suites) suite_names += (suite_names.empty() ? "" : ", ") + s;

  std::ostringstream md, body, csv;
  md << "# Bench summary: " << suite_names << "\n\n"
     << by_key.size() << " runs in " << cells.size() << " (problem, controller, formulation) cells; budget per run: ";
  if (budget > 0 && budget < 1000000000000L) md << budget << " evaluations";
  if (time_limit > 0) md << (budget > 0 && budget < 1000000000000L ? " and " : "") << time_limit << " s wall time";
  md << ". Rebuilt from runs.jsonl alone by `receptune bench --summarize DIR`.\n\n" << kHowToRead;
  csv << "problem,controller,formulation,optimizer,runs,successes,success_rate,success_ci_low,success_ci_high,"
         "value_definition,best,median,worst,reference,reference_source";
  for (const char* d : kDeltaNames)
    csv << ",reached_" << d << ",ert_" << d << ",ert_p10_" << d << ",ert_p90_" << d;
  csv << ",median_evaluations,median_wall_time_s,published_label,published_value,published_feasible\n";

  std::map<std::string, Overall, NaturalLess> overall;
  long without_reference = 0;
  for (CellData& cell : cells) {
    cell_section(cell, body, csv, overall);
    without_reference += cell.targets.fixed ? 0 : 1;
  }
  md << "## Overall\n\n";
  if (without_reference > 0)
    md << "**" << without_reference << " of " << cells.size()
       << " cells have no reference value**: their targets use the best of this bench (said in each cell).\n\n";
  md << "| optimizer | runs | success [Wilson 95%] | (run, target) pairs reached | significantly better / worse "
        "(pairs, Holm) |\n|---|---|---|---|---|\n";
  for (const auto& [name, ov] : overall) {
    const Interval ci = wilson_interval(ov.successes, ov.runs);
    md << "| " << name << " | " << ov.runs << " | " << ov.successes << " ("
       << table_number(100.0 * ov.successes / std::max(1L, ov.runs), 3) << "% [" << table_number(100 * ci.lo, 3)
       << "%, " << table_number(100 * ci.hi, 3) << "%]) | " << ov.reached << " / " << ov.pairs << " | " << ov.wins
       << " / " << ov.losses << " |\n";
  }
  md << "\n" << body.str();

  std::vector<std::string> files;
  std::string pictures;
  write_convergence(cells, dir, files, pictures);
  detail::write_figures(cells, dir.string(), files, pictures);
  if (!pictures.empty()) md << "Pictures:\n" << pictures;
  const std::vector<std::string> ioh = detail::write_iohprofiler(cells, suite_names, dir.string());
  if (!ioh.empty()) md << "\nIOHprofiler data (load the folder `iohprofiler` in IOHanalyzer): " << ioh.size() << " files.\n";

  write_text(dir / "summary.md", md.str());
  write_text(dir / "summary.csv", csv.str());
  files.insert(files.begin(), {(dir / "summary.md").string(), (dir / "summary.csv").string()});
  files.push_back(write_improvements_csv(records, dir.string()));
  files.insert(files.end(), ioh.begin(), ioh.end());
  return files;
}

}  // namespace receptune::bench
