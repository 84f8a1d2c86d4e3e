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

#include <receptune/bench/exports.hpp>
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

/// "chain_2" < "chain_10": digit runs compare as numbers; a strict weak order on distinct names.
bool natural_less(const std::string& a, const std::string& b) {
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
struct NaturalLess {
  bool operator()(const std::string& a, const std::string& b) const { return natural_less(a, b); }
  bool operator()(const std::tuple<std::string, std::string, std::string>& a,
                  const std::tuple<std::string, std::string, std::string>& b) const {
    if (std::get<0>(a) != std::get<0>(b)) return natural_less(std::get<0>(a), std::get<0>(b));
    if (std::get<1>(a) != std::get<1>(b)) return natural_less(std::get<1>(a), std::get<1>(b));
    return natural_less(std::get<2>(a), std::get<2>(b));
  }
};

struct Row {
  std::string optimizer;
  std::vector<const nlohmann::json*> runs;
};

struct Group {
  std::string problem, controller, formulation;
  std::map<std::string, Row, NaturalLess> rows;  // by optimizer label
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
      const Verification v = verify_design(problem, *loop, spec, theta);
      nlohmann::json j = verification_json(v);
      j["formulation"] = to_string(spec.formulation.kind);
      j["objective"] = to_string(spec.formulation.objective);
      j["alpha"] = spec.formulation.alpha;
      pv.value = record_value(j);
      pv.ms = v.nyquist.ms;
      pv.why = check_constraints(v, spec.formulation);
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
std::vector<std::pair<double, double>> median_curve(const std::vector<const nlohmann::json*>& runs) {
  std::vector<History> hs;
  std::set<double> xs;
  double last = 0;
  for (const auto* r : runs) {
    hs.push_back(history_of(*r));
    for (const auto& p : hs.back().points) xs.insert(p.first);
    last = std::max(last, number_field(*r, "evaluations"));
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
template <class Rows>
std::map<std::string, std::pair<long, long>> pairwise_section(const Rows& rows, std::ostringstream& body) {
  std::map<std::string, std::pair<long, long>> out;
  std::vector<std::string> names;
  std::vector<std::vector<double>> finals;
  std::vector<double> pooled;
  const nlohmann::json* example = nullptr;
  for (const auto& [o, row] : rows) {
    names.push_back(row.optimizer);
    std::vector<double> v;
    for (const auto* r : row.runs) {
      const double x = r->value("success", false) ? record_value(*r) : kInf;
      v.push_back(std::isnan(x) ? kInf : x);  // failures ranked worst
      if (!example) example = r;
    }
    pooled.insert(pooled.end(), v.begin(), v.end());
    finals.push_back(std::move(v));
    out[row.optimizer] = {0, 0};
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

std::vector<std::string> write_summary(const std::vector<nlohmann::json>& records, const std::string& dir_name) {
  const fs::path dir(dir_name);
  // Deduplicate by key and order by key, so the summary does not depend on the finishing order.
  std::map<std::string, const nlohmann::json*> by_key;
  for (const auto& r : records) {
    const std::string k = record_key(r);
    if (!k.empty()) by_key.emplace(k, &r);
  }
  std::map<std::tuple<std::string, std::string, std::string>, Group, NaturalLess> groups;
  std::set<std::string> suites;
  long budget = 0;
  double time_limit = 0;
  for (const auto& [k, r] : by_key) {
    (void)k;
    Group& g = groups[{string_field(*r, "problem"), string_field(*r, "controller"), string_field(*r, "formulation_label")}];
    g.problem = string_field(*r, "problem");
    g.controller = string_field(*r, "controller");
    g.formulation = string_field(*r, "formulation_label");
    Row& row = g.rows[string_field(*r, "optimizer_label")];
    row.optimizer = string_field(*r, "optimizer_label");
    row.runs.push_back(r);
    suites.insert(string_field(*r, "suite"));
    if (r->contains("design_text")) {
      const auto& v = (*r)["design_text"]["values"];
      auto text_number = [&](const char* k) {
        return v.contains(k) && v[k].is_string() ? std::strtod(v[k].get<std::string>().c_str(), nullptr) : 0.0;
      };
      budget = std::max(budget, static_cast<long>(text_number("budget")));
      time_limit = std::max(time_limit, text_number("time_limit"));
    }
  }

  std::ostringstream md, body, csv;
  // Per optimizer over every cell: runs, successes, runs that reached the 1% target, pairwise
  // comparisons won and lost (significant after Holm, pairwise_section).
  struct Overall {
    long runs = 0, successes = 0, reached = 0, wins = 0, losses = 0;
  };
  std::map<std::string, Overall, NaturalLess> overall;
  std::string suite_names;
  for (const auto& s : suites) suite_names += (suite_names.empty() ? "" : ", ") + s;
  md << "# Bench summary: " << suite_names << "\n\n"
     << by_key.size() << " runs in " << groups.size() << " (problem, controller, formulation) cells; budget per run: ";
  if (budget > 0 && budget < 1000000000000L) md << budget << " evaluations";
  if (time_limit > 0) md << (budget > 0 && budget < 1000000000000L ? " and " : "") << time_limit << " s wall time";
  md << ". Rebuilt from runs.jsonl alone by `receptune bench --summarize DIR`.\n\n"
     << "How to read it:\n"
     << "- **success**: the winner, re-checked by the exact analysis (Nyquist on a fresh grid, roots, "
        "simulation), is stable and meets the formulation's constraints; [lo, hi] is the Wilson 95% interval of "
        "the success rate.\n"
     << "- **pairwise**: per cell, a two-sided Mann-Whitney U test of every pair of optimizers on the verified "
        "final values, failed runs ranked worst (tied with each other), values within the tie tolerance counted "
        "equal; p-values Holm-corrected over the cell's pairs; A12 = P(a run of A beats one of B) + P(tie)/2. "
        "\"A better\" only where the Holm-corrected p < 0.05.\n"
     << "- **best / median / worst**: the verified value of the successful runs (defined per cell below; "
        "h = (min|1+L| - 1/Ms)^2 from the verified minimum distance and the Ms target).\n"
     << "- **to 1%**: evaluations (and estimated wall time) until the search's best-so-far penalised fitness "
        "comes within max(1% of |f*|, 1e-8) of f*, the best feasible value any optimizer's search reached on the "
        "cell (column `target`); median over seeds with unreached runs counted as infinite, `(k/n)` = runs that "
        "reached it. Time = search time x evaluations-to-target / evaluations.\n"
     << "- **published**: the problem file's published gains for the controller, verified the same way; the best "
        "one meeting the constraints is quoted.\n\n";

  csv << "problem,controller,formulation,optimizer,runs,successes,success_rate,success_ci_low,success_ci_high,"
         "value_definition,best,median,worst,"
         "target,reached_target,median_evals_to_target,median_time_to_target_s,median_evaluations,"
         "median_wall_time_s,published_label,published_value,published_feasible\n";

  std::vector<std::string> files;
  // Convergence lines per problem.
  struct Line {
    std::string controller, formulation, optimizer;
    std::vector<std::pair<double, double>> curve;
  };
  std::map<std::string, std::vector<Line>, NaturalLess> lines;
  std::map<std::string, std::set<std::pair<std::string, std::string>>> pairs_of_problem;

  for (auto& [key, g] : groups) {
    (void)key;
    const nlohmann::json& example = *g.rows.begin()->second.runs.front();
    const std::string objective = string_field(example, "objective");
    const std::string definition = value_definition(g.formulation, objective);
    std::string note;
    const std::vector<PublishedValue> pub = published_values(example, note);
    const PublishedValue* best_pub = best_published(pub);

    // f*: best feasible search value on the cell, over every optimizer.
    double fstar = kInf;
    for (const auto& [o, row] : g.rows) {
      (void)o;
      for (const auto* r : row.runs)
        for (const auto& p : history_of(*r).points)
          if (p.second < kFeasibleBelow) fstar = std::min(fstar, p.second);
    }
    const double target = std::isfinite(fstar) ? fstar + std::max(0.01 * std::fabs(fstar), 1e-8) : kNaN;

    body << "## " << g.problem << " / " << g.controller << " / " << g.formulation << "\n\n"
       << "Value: " << definition << ". Target f* = " << table_number(fstar) << ".\n";
    if (!note.empty()) body << "\n" << note << "\n";
    if (!pub.empty()) {
      body << "\nPublished designs (verified here):\n";
      for (const auto& p : pub)
        body << "- " << p.label << " " << gains_text(p.gains) << ": value " << table_number(p.value) << ", achieved Ms "
           << table_number(p.ms, 5) << (p.feasible ? ", meets the constraints" : ", does NOT meet them: " + p.why)
           << "\n";
    }
    body << "\n| optimizer | success [Wilson 95%] | best | median | worst | evals to 1% | time to 1% | median evals | median time |\n"
       << "|---|---|---|---|---|---|---|---|---|\n";

    for (const auto& [o, row] : g.rows) {
      (void)o;
      std::vector<double> values, evals, walls, evals_to, times_to;
      long successes = 0, reached = 0;
      for (const auto* r : row.runs) {
        const bool ok = r->value("success", false);
        if (ok) {
          ++successes;
          const double v = record_value(*r);
          if (!std::isnan(v)) values.push_back(v);
        }
        const double e = number_field(*r, "evaluations");
        const double w = number_field(*r, "wall_time_s");
        if (std::isfinite(e)) evals.push_back(e);
        if (std::isfinite(w)) walls.push_back(w);
        double to = kInf;
        if (std::isfinite(target))
          for (const auto& p : history_of(*r).points)
            if (p.second <= target) {
              to = p.first;
              break;
            }
        evals_to.push_back(to);
        const double sw = number_field(*r, "search_wall_time_s");
        times_to.push_back(std::isfinite(to) && std::isfinite(sw) && e > 0 ? sw * to / e : kInf);
        if (std::isfinite(to)) ++reached;
      }
      std::sort(values.begin(), values.end());
      const size_t n = row.runs.size();
      const double best = values.empty() ? kNaN : values.front();
      const double worst = values.empty() ? kNaN : values.back();
      const double med = median(values);
      const double med_to = median(evals_to), med_time_to = median(times_to);
      const std::string reach = "(" + std::to_string(reached) + "/" + std::to_string(n) + ")";
      const Interval ci = wilson_interval(successes, static_cast<long>(n));
      Overall& ov = overall[row.optimizer];
      ov.runs += static_cast<long>(n);
      ov.successes += successes;
      ov.reached += reached;
      body << "| " << row.optimizer << " | " << successes << "/" << n << " [" << table_number(100 * ci.lo, 3) << "%, "
           << table_number(100 * ci.hi, 3) << "%] | " << table_number(best) << " | "
         << table_number(med) << " | " << table_number(worst) << " | "
         << (std::isfinite(med_to) ? table_number(med_to) : std::string("not reached")) << " " << reach << " | "
         << (std::isfinite(med_time_to) ? duration_text(med_time_to) : std::string("-")) << " | "
         << table_number(median(evals)) << " | " << duration_text(median(walls)) << " |\n";
      csv << csv_field(g.problem) << "," << csv_field(g.controller) << "," << csv_field(g.formulation) << ","
          << csv_field(row.optimizer) << "," << n << "," << successes << ","
          << table_number(n ? static_cast<double>(successes) / static_cast<double>(n) : kNaN, 6) << ","
          << table_number(ci.lo, 6) << "," << table_number(ci.hi, 6) << ","
          << csv_field(definition) << "," << table_number(best, 10) << "," << table_number(med, 10) << ","
          << table_number(worst, 10) << "," << table_number(fstar, 10) << "," << reached << ","
          << table_number(med_to, 10) << "," << table_number(med_time_to, 6) << "," << table_number(median(evals), 10)
          << "," << table_number(median(walls), 6) << "," << csv_field(best_pub ? best_pub->label : "") << ","
          << (best_pub ? table_number(best_pub->value, 10) : "") << ","
          << (best_pub ? (best_pub->feasible ? "true" : "false") : "") << "\n";
      lines[g.problem].push_back({g.controller, g.formulation, row.optimizer, median_curve(row.runs)});
      pairs_of_problem[g.problem].insert({g.controller, g.formulation});
    }
    if (best_pub)
      body << "| *published " << best_pub->label << "* | " << (best_pub->feasible ? "meets" : "fails") << " | "
         << table_number(best_pub->value) << " | | | | | | |\n";
    body << "\n";
    for (const auto& [name, won] : pairwise_section(g.rows, body)) {
      overall[name].wins += won.first;
      overall[name].losses += won.second;
    }
  }

  md << "## Overall\n\n"
     << "| optimizer | runs | success | reached 1% of f* | significantly better / worse (pairs, Holm) |\n"
        "|---|---|---|---|---|\n";
  for (const auto& [name, ov] : overall) {
    const Interval ci = wilson_interval(ov.successes, ov.runs);
    md << "| " << name << " | " << ov.runs << " | " << ov.successes << " ("
       << table_number(100.0 * ov.successes / std::max(1L, ov.runs), 3) << "% [" << table_number(100 * ci.lo, 3) << "%, "
       << table_number(100 * ci.hi, 3) << "%]) | " << ov.reached << " | " << ov.wins << " / " << ov.losses << " |\n";
  }
  md << "\n" << body.str();

  std::ostringstream pictures;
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
    pictures << "- " << name << "\n";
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
  if (!pictures.str().empty())
    md << "Convergence pictures (median best-so-far search fitness against evaluations, where the median run "
          "is feasible):\n"
       << pictures.str();

  write_text(dir / "summary.md", md.str());
  write_text(dir / "summary.csv", csv.str());
  files.insert(files.begin(), {(dir / "summary.md").string(), (dir / "summary.csv").string()});
  files.push_back(write_improvements_csv(records, dir.string()));
  return files;
}

}  // namespace receptune::bench
