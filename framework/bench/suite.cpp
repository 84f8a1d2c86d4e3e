#include <receptune/bench/suite.hpp>

#include <receptune/plugin_loader.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "toml_input.hpp"  // framework/src: shared with the problem reader
#include <receptune/bench/text.hpp>
#include <receptune/error.hpp>
#include <receptune/design.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/registry.hpp>
#include <receptune/simulation.hpp>

namespace receptune::bench {

namespace fs = std::filesystem;

std::string run_key(const std::string& cell_id, std::uint64_t seed) { return cell_id + "#" + std::to_string(seed); }

namespace {

// A wall-time-only budget still needs an evaluation count for the Tracker: "practically none".
constexpr long kUnlimitedEvaluations = 1000000000000L;

class SuiteReader {
 public:
  explicit SuiteReader(std::string origin) : origin_(std::move(origin)) {}
  [[noreturn]] void fail(const std::string& where, const std::string& message) const {
    throw Error(one_line(origin_ + ": " + (where.empty() ? "" : where + ": ") + message));
  }

  void check_keys(const toml::table& t, const std::vector<std::string>& allowed, const std::string& where) const {
    if (const std::string bad = detail::unknown_key(t, allowed); !bad.empty()) fail(where, bad);
  }

  std::string string(const toml::node& n, const std::string& where, const std::string& what) const {
    const auto* s = n.as_string();
    if (!s) fail(where, what + " must be a string");
    if (s->get().empty()) fail(where, what + " must not be empty");
    return s->get();
  }

  /// `one` = "x" or `many` = ["x", "y"] (exactly one of them), as a list.
  std::vector<std::string> names(const toml::table& t, const char* one, const char* many, const std::string& where,
                                 bool required = true) const {
    const toml::node* a = t.get(one);
    const toml::node* b = t.get(many);
    if (a && b) fail(where, std::string("give either '") + one + "' or '" + many + "', not both");
    std::vector<std::string> out;
    if (a) out.push_back(string(*a, where, one));
    if (b) {
      const auto* arr = b->as_array();
      if (!arr) fail(where, std::string(many) + " must be an array of strings");
      for (size_t i = 0; i < arr->size(); ++i) out.push_back(string(*arr->get(i), where, std::string(many) + " entry"));
      if (out.empty()) fail(where, std::string(many) + " is empty");
    }
    if (out.empty() && required) fail(where, std::string("missing '") + one + "' (or '" + many + "')");
    std::set<std::string> seen;
    for (const auto& s : out)
      if (!seen.insert(s).second) fail(where, std::string(many) + " lists '" + s + "' twice");
    return out;
  }

  std::vector<std::uint64_t> seeds(const toml::node& n, const std::string& where) const {
    const auto* arr = n.as_array();
    if (!arr) fail(where, "seeds must be an array of non-negative integers, e.g. seeds = [1, 2, 3]");
    std::vector<std::uint64_t> out;
    std::set<std::uint64_t> seen;
    for (size_t i = 0; i < arr->size(); ++i) {
      const auto* v = arr->get(i)->as_integer();
      if (!v || v->get() < 0) fail(where, "seeds must be non-negative integers");
      const auto s = static_cast<std::uint64_t>(v->get());
      if (!seen.insert(s).second) fail(where, "seed " + std::to_string(s) + " is listed twice");
      out.push_back(s);
    }
    if (out.empty()) fail(where, "seeds is empty");
    return out;
  }

  /// A scalar option value as the text set_option / make_design_spec parse.
  std::string scalar(const toml::node& n, const std::string& where, const std::string& what) const {
    if (const auto* s = n.as_string()) return s->get();
    if (const auto* i = n.as_integer()) return std::to_string(i->get());
    if (const auto* f = n.as_floating_point()) {
      if (!std::isfinite(f->get())) fail(where, what + " is not finite");
      return exact_number_text(f->get());
    }
    if (const auto* b = n.as_boolean()) return b->get() ? "true" : "false";
    fail(where, what + " must be a string, number or boolean");
  }

 private:
  std::string origin_;
};

/// "F5-IAE" -> (options, canonical label). F1/F2 have a fixed objective (the tangency h).
std::string parse_formulation(const std::string& text, DesignText& options) {
  const auto dash = text.find('-');
  const std::string kind_text = text.substr(0, dash);
  const FormulationKind kind = formulation_from_string(kind_text);
  options.values["formulation"] = to_string(kind);
  std::string label = to_string(kind);
  if (dash != std::string::npos) {
    if (kind == FormulationKind::F1 || kind == FormulationKind::F2)
      throw Error("formulation '" + text + "': " + to_string(kind) +
                  " minimises the tangency measure h and takes no objective");
    const PerformanceIndex j = index_from_string(text.substr(dash + 1));
    options.values["objective"] = to_string(j);
    label += "-" + (j == PerformanceIndex::Tangency ? to_string(j) : upper(to_string(j)));
  }
  return label;
}

std::string problem_reference(const std::string& text, const std::string& base_dir) {
  const bool looks_like_path = text.find('/') != std::string::npos || fs::path(text).extension() == ".toml";
  if (!looks_like_path) return text;
  fs::path p(text);
  if (p.is_relative() && fs::exists(fs::path(base_dir) / p)) p = fs::path(base_dir) / p;
  return p.lexically_normal().string();
}

}  // namespace

Suite parse_suite(const std::string& toml_text, const std::string& origin, const std::string& base_dir) {
  const SuiteReader rd(origin);
  const toml::table root = detail::parse_toml(toml_text, origin);
  rd.check_keys(root, {"name", "description", "seeds", "restarts", "threads", "stop_rules", "budget", "optimizers", "cells", "plugins"},
                "");
  // Plugins named by the suite (paths relative to the suite file) are loaded before the cells
  // are checked, so their controllers and optimizers can be used in them.
  if (const toml::node* pl = root.get("plugins")) {
    const toml::array* arr = pl->as_array();
    if (!arr) rd.fail("plugins", "must be an array of plugin library paths");
    for (const toml::node& item : *arr) {
      const std::string path = rd.string(item, "plugins", "plugin path");
      try {
        load_plugin(path, base_dir);
      } catch (const Error& e) {
        rd.fail("plugins", e.what());
      }
    }
  }
  Suite s;
  s.path = origin;
  s.name = root.get("name") ? rd.string(*root.get("name"), "", "name") : fs::path(origin).stem().string();
  if (const toml::node* d = root.get("description")) s.description = rd.string(*d, "", "description");

  if (const toml::node* t = root.get("threads")) {
    const auto* i = t->as_integer();
    if (!i || i->get() < 1 || i->get() > 1024) rd.fail("", "threads must be an integer in [1, 1024] (threads per run)");
    s.threads = static_cast<int>(i->get());
  }
  if (const toml::node* r = root.get("stop_rules")) {
    s.stop_rules = rd.string(*r, "", "stop_rules");
    if (s.stop_rules != "on" && s.stop_rules != "off") rd.fail("", "stop_rules must be \"on\" or \"off\" (got \"" + s.stop_rules + "\")");
  }
  if (const toml::node* r = root.get("restarts")) {
    s.restarts = rd.string(*r, "", "restarts");
    if (s.restarts != "none" && s.restarts != "until-budget") rd.fail("", "restarts must be \"none\" or \"until-budget\" (got \"" + s.restarts + "\")");
  }

  // The one budget every run gets.
  const toml::table* budget = root.get("budget") ? root.get("budget")->as_table() : nullptr;
  if (!budget)
    rd.fail("", "missing [budget] table (evaluations = N and/or time_limit_s = SECONDS, shared by every run)");
  rd.check_keys(*budget, {"evaluations", "time_limit_s", "idle_limit_s"}, "[budget]");
  if (const toml::node* e = budget->get("evaluations")) {
    const auto* i = e->as_integer();
    if (!i || i->get() < 1) rd.fail("[budget]", "evaluations must be a positive integer");
    s.budget.evaluations = static_cast<long>(i->get());
  }
  auto seconds = [&](const char* key, double& target) {
    const toml::node* t = budget->get(key);
    if (!t) return;
    double x = 0;
    if (const auto* i = t->as_integer()) x = static_cast<double>(i->get());
    else if (const auto* f = t->as_floating_point()) x = f->get();
    else rd.fail("[budget]", std::string(key) + " must be a number of seconds");
    if (!(x >= 0) || !std::isfinite(x)) rd.fail("[budget]", std::string(key) + " must be a finite number >= 0");
    target = x;
  };
  seconds("time_limit_s", s.budget.time_limit_s);
  seconds("idle_limit_s", s.budget.idle_limit_s);  // the hang watchdog; 0: off
  if (s.budget.evaluations == 0 && s.budget.time_limit_s == 0)
    rd.fail("[budget]", "give evaluations = N and/or time_limit_s = SECONDS (> 0)");

  // Named optimizer variants.
  std::map<std::string, BenchOptimizer> variants;
  if (const toml::node* o = root.get("optimizers")) {
    const auto* t = o->as_table();
    if (!t) rd.fail("", "[optimizers] must be a table of named optimizer variants");
    for (auto&& [key, node] : *t) {
      const std::string label(key.str());
      const std::string where = "[optimizers." + label + "]";
      const auto* v = node.as_table();
      if (!v) rd.fail(where, "must be a table { optimizer = \"NAME\", options = { key = value } }");
      rd.check_keys(*v, {"optimizer", "options"}, where);
      BenchOptimizer b;
      b.label = label;
      b.name = v->get("optimizer") ? rd.string(*v->get("optimizer"), where, "optimizer") : label;
      // A label may re-option a registered optimizer under its own name, never rename another
      // one to it: the summary would call PSO results "ga".
      if (optimizer_registry().contains(label) && lower(b.name) != lower(label))
        rd.fail(where, "the label '" + label + "' is the name of a registered optimizer but runs '" + b.name +
                           "': choose another label");
      if (const toml::node* opts = v->get("options")) {
        const auto* ot = opts->as_table();
        if (!ot) rd.fail(where, "options must be a table of key = value");
        for (auto&& [ok, on] : *ot) {
          const std::string k(ok.str());
          b.options.push_back({k, rd.scalar(on, where, "option " + k)});
        }
      }
      variants[label] = b;
    }
  }

  std::vector<std::uint64_t> default_seeds;
  if (const toml::node* sd = root.get("seeds")) default_seeds = rd.seeds(*sd, "");

  const toml::array* cells = root.get("cells") ? root.get("cells")->as_array() : nullptr;
  if (!cells || cells->empty()) rd.fail("", "no cells (add [[cells]] entries)");
  std::set<std::string> ids;
  for (size_t e = 0; e < cells->size(); ++e) {
    const std::string where = "[[cells]] #" + std::to_string(e + 1);
    const auto* c = cells->get(e)->as_table();
    if (!c) rd.fail(where, "must be a table");
    rd.check_keys(*c,
                  {"problem", "problems", "controller", "controllers", "formulation", "formulations", "optimizer",
                   "optimizers", "seeds", "options"},
                  where);
    const auto problems = rd.names(*c, "problem", "problems", where);
    const auto controllers = rd.names(*c, "controller", "controllers", where);
    const auto formulations = rd.names(*c, "formulation", "formulations", where);
    const auto optimizers = rd.names(*c, "optimizer", "optimizers", where);
    std::vector<std::uint64_t> seeds = default_seeds;
    if (const toml::node* sd = c->get("seeds")) seeds = rd.seeds(*sd, where);
    if (seeds.empty()) rd.fail(where, "no seeds (give seeds = [...] in the cell or at the top of the suite)");

    DesignText extra;
    if (const toml::node* opts = c->get("options")) {
      const auto* ot = opts->as_table();
      if (!ot) rd.fail(where, "options must be a table of design options");
      for (auto&& [ok, on] : *ot) {
        std::string k(ok.str());
        static const std::set<std::string> kSetBySuite = {"optimizer", "formulation", "objective", "budget",
                                                          "time_limit", "seed", "seeds"};
        if (kSetBySuite.count(k))
          rd.fail(where, "options." + k + " is set by the suite (cell lists, [budget], seeds), not per cell" +
                             (k == "seeds" ? " (the size of the detuned population is options.detuned_seeds)" : ""));
        static const std::set<std::string> kAllowed = {"ms", "alpha", "tangency_tol", "scenario", "horizon",
                                                       "derivative_on", "setpoint_weights", "detuned_seeds", "seeding"};
        if (!kAllowed.count(k))
          rd.fail(where, "unknown design option '" + k +
                             "' (allowed: ms, alpha, tangency_tol, scenario, horizon, derivative_on, setpoint_weights, detuned_seeds, seeding)");
        extra.values[k == "detuned_seeds" ? "seeds" : k] = rd.scalar(on, where, "options." + k);
      }
    }

    for (const auto& prob : problems)
      for (const auto& ctrl : controllers)
        for (const auto& form : formulations)
          for (const auto& opt : optimizers) {
            BenchCell cell;
            cell.problem = problem_reference(prob, base_dir);
            cell.problem_name = fs::path(prob).stem().string();
            cell.controller = ctrl;
            cell.options = extra;
            try {
              cell.formulation = parse_formulation(form, cell.options);
            } catch (const Error& err) {
              rd.fail(where, err.what());
            }
            auto v = variants.find(opt);
            if (v != variants.end()) cell.optimizer = v->second;
            else cell.optimizer = BenchOptimizer{opt, opt, {}};
            cell.options.values["optimizer"] = cell.optimizer.name;
            for (const auto& [k, val] : cell.optimizer.options) cell.options.optimizer_options.push_back({"option." + k, val});
            cell.seeds = seeds;
            cell.id = cell.problem_name + "/" + ctrl + "/" + cell.formulation + "/" + cell.optimizer.label;
            if (!ids.insert(cell.id).second) rd.fail(where, "cell " + cell.id + " appears twice in the suite");
            s.cells.push_back(std::move(cell));
          }
  }
  return s;
}

Suite load_suite(const std::string& path) {
  constexpr std::uintmax_t kMaxSuiteBytes = 16u << 20;  // a suite is text of a few kB
  const std::string text = detail::read_input_file(path, "suite file", kMaxSuiteBytes);
  const fs::path p(path);
  return parse_suite(text, path, p.has_parent_path() ? p.parent_path().string() : ".");
}

std::string budget_text(const Suite& suite) {
  return std::to_string(suite.budget.evaluations > 0 ? suite.budget.evaluations : kUnlimitedEvaluations);
}

DesignText run_design_text(const Problem& problem, const Suite& suite, const BenchCell& cell, std::uint64_t seed) {
  DesignText t = design_text_from_problem(problem);
  merge(t, cell.options);
  t.values["budget"] = budget_text(suite);
  // Always set: a problem's own [design] time_limit must not leak into a bench run.
  t.values["time_limit"] = exact_number_text(suite.budget.time_limit_s);
  t.values["idle_limit"] = exact_number_text(suite.budget.idle_limit_s);
  t.values["seed"] = std::to_string(seed);
  t.values["threads"] = std::to_string(suite.threads);
  t.values["restarts"] = suite.restarts;
  t.values["stop_rules"] = suite.stop_rules;
  return t;
}

void validate_suite(const Suite& suite) {
  std::map<std::string, Problem> problems;
  for (const BenchCell& cell : suite.cells) {
    try {
      auto it = problems.find(cell.problem);
      if (it == problems.end()) it = problems.emplace(cell.problem, load_problem(cell.problem)).first;
      const Problem& p = it->second;
      std::shared_ptr<const Controller> ctrl(controller_registry().create(cell.controller));
      auto loop = std::make_shared<Loop>(p.plant, ctrl, p.delay);
      const DesignSpec spec = make_design_spec(p, *loop, run_design_text(p, suite, cell, cell.seeds.front()));
      make_optimizer(spec);  // unknown optimizer or option, restarts set twice: refused before any run
      Eigen::VectorXd lo, up;
      search_box(p, *loop, spec, lo, up);
      for (Eigen::Index k = 0; k < lo.size(); ++k)
        if (!(lo[k] < up[k]) || !std::isfinite(lo[k]) || !std::isfinite(up[k]))
          throw Error("search box: lower bound of " + loop->parameter_names()[static_cast<size_t>(k)] +
                      " must be finite and below the upper bound");
      const FormulationOptions& f = spec.formulation;
      const bool time_domain = f.kind == FormulationKind::F3 || f.kind == FormulationKind::F4 ||
                               (f.kind == FormulationKind::F5 && f.objective != PerformanceIndex::Tangency);
      if (time_domain) {
        if (!dynamic_cast<const MatrixPlant*>(&loop->plant()))
          throw Error("formulation " + cell.formulation + " needs a time-domain simulation, which measured FRF data "
                      "does not allow (use F1, F2 or F5-tangency)");
        Simulator check(*loop, f.simulation);  // throws for an unusable scenario (singular M, sizes)
      }
    } catch (const Error& e) {
      throw Error(one_line(suite.path + ": cell " + cell.id + ": " + e.what()));
    }
  }
}

std::vector<BenchRun> expand_runs(const Suite& suite) {
  std::vector<BenchRun> runs;
  for (size_t c = 0; c < suite.cells.size(); ++c)
    for (std::uint64_t s : suite.cells[c].seeds) runs.push_back({c, s});
  return runs;
}

}  // namespace receptune::bench
