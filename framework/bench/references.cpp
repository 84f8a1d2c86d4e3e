#include <receptune/bench/references.hpp>

#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

#include <receptune/bench/summary.hpp>
#include <receptune/bench/text.hpp>
#include <receptune/error.hpp>
#include <receptune/registry.hpp>

namespace receptune::bench {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// formulation.hpp: any infeasible point has penalised fitness >= 1e6.
constexpr double kFeasibleBelow = 1e6;
// A reference agrees with the analysis when within this (relative; for h-type values times the
// tangency tolerance, absolute): docs/bench.md "Reference values".
constexpr double kAgreement = 1e-6;

/// The objective a cell's value is made of (as record_value reads it): "" for h (F1, F2).
std::string value_objective(const FormulationOptions& f) {
  if (f.kind == FormulationKind::F1 || f.kind == FormulationKind::F2) return "";
  if (f.kind == FormulationKind::F4) return "iae";
  if (f.kind == FormulationKind::F3 && f.objective == PerformanceIndex::Tangency) return "iae";
  return to_string(f.objective);
}

bool same_number(double a, double b) { return std::fabs(a - b) <= 1e-12 * std::max(std::fabs(a), std::fabs(b)); }

/// The formulation options the entry describes, with the problem's defaults filled in.
FormulationOptions entry_options(const Problem& problem, const Loop& loop, const ReferenceValue& r) {
  DesignText t;
  t.values["formulation"] = r.formulation;
  if (!r.objective.empty()) t.values["objective"] = r.objective;
  if (!r.scenario.empty()) t.values["scenario"] = r.scenario;
  if (!r.derivative_on.empty()) t.values["derivative_on"] = r.derivative_on;
  if (r.horizon) t.values["horizon"] = exact_number_text(*r.horizon);
  if (r.tangency_tol) t.values["tangency_tol"] = exact_number_text(*r.tangency_tol);
  if (r.alpha) t.values["alpha"] = exact_number_text(*r.alpha);
  t.values["ms"] = exact_number_text(r.ms);
  return make_design_spec(problem, loop, t).formulation;
}

}  // namespace

bool h_type(const FormulationOptions& f) {
  return f.kind == FormulationKind::F1 || f.kind == FormulationKind::F2 ||
         (f.kind == FormulationKind::F5 && f.objective == PerformanceIndex::Tangency);
}

double verified_value(const Problem& problem, const Loop& loop, const DesignSpec& spec, const Eigen::VectorXd& theta,
                      std::string& why, double* achieved_ms) {
  const Verification v = verify_design(problem, loop, spec, theta);
  if (achieved_ms) *achieved_ms = v.nyquist.ms;
  nlohmann::json j = verification_json(v);
  j["formulation"] = to_string(spec.formulation.kind);
  j["objective"] = to_string(spec.formulation.objective);
  j["alpha"] = spec.formulation.alpha;
  why = check_constraints(v, spec.formulation);
  return record_value(j);
}

const ReferenceValue* find_reference(const Problem& problem, const Loop& loop, const DesignSpec& spec) {
  const FormulationOptions& f = spec.formulation;
  if (f.practical_count() > 0 || f.simulation.saturation.active()) return nullptr;
  const std::string controller = upper(loop.controller().name());
  for (const ReferenceValue& r : problem.references) {
    if (r.controller != controller || r.formulation != to_string(f.kind)) continue;
    FormulationOptions e;
    try {
      e = entry_options(problem, loop, r);
    } catch (const Error& err) {  // e.g. a scenario the structure does not have
      throw Error(reference_name(problem, r) + ": " + one_line(err.what()));
    }
    if (value_objective(e) != value_objective(f) || h_type(e) != h_type(f)) continue;
    if (!same_number(e.ms, f.ms) || !same_number(e.tangency_tol, f.tangency_tol)) continue;
    if (f.kind == FormulationKind::F4 && !same_number(e.alpha, f.alpha)) continue;
    if (!h_type(f) && (e.simulation.scenario != f.simulation.scenario ||
                       !(e.simulation.setpoint == f.simulation.setpoint) ||
                       !same_number(e.simulation.horizon, f.simulation.horizon)))
      continue;
    return &r;
  }
  return nullptr;
}

std::string reference_name(const Problem& problem, const ReferenceValue& r) {
  std::string file = problem.source_path;
  if (const auto slash = file.find_last_of('/'); slash != std::string::npos) file = file.substr(slash + 1);
  return file + " [[reference]] #" + std::to_string(r.index) + " (" + r.controller + " " + r.formulation +
         (r.objective.empty() ? "" : " " + r.objective) + ")";
}

double check_reference(const Problem& problem, const Loop& loop, const DesignSpec& spec, const ReferenceValue& r) {
  const Eigen::VectorXd theta =
      Eigen::Map<const Eigen::VectorXd>(r.gains.data(), static_cast<Eigen::Index>(r.gains.size()));
  if (theta.size() != static_cast<Eigen::Index>(loop.parameter_names().size()))
    throw Error(reference_name(problem, r) + ": gains has " + std::to_string(theta.size()) + " entries, the " +
                r.controller + " loop has " + std::to_string(loop.parameter_names().size()));
  std::string why;
  const double now = verified_value(problem, loop, spec, theta, why);
  if (!why.empty())
    throw Error(reference_name(problem, r) + ": its gains do not meet the cell's constraints (" + why + ")");
  const double tol = h_type(spec.formulation) ? kAgreement * spec.formulation.tangency_tol
                                              : kAgreement * std::fabs(r.value);
  if (!(std::fabs(now - r.value) <= tol))
    throw Error(reference_name(problem, r) + ": value = " + exact_number_text(r.value) +
                " but the exact analysis of its gains gives " + exact_number_text(now) + " (difference " +
                table_number(std::fabs(now - r.value), 3) + " > " + table_number(tol, 3) + ")");
  return now;
}

std::vector<std::string> check_suite_references(const Suite& suite) {
  std::vector<std::string> out;
  std::map<std::string, std::unique_ptr<Problem>> problems;
  for (const BenchCell& cell : suite.cells) {
    auto& p = problems[cell.problem];
    if (!p) p = std::make_unique<Problem>(load_problem(cell.problem));
    std::shared_ptr<const Controller> ctrl(controller_registry().create(cell.controller));
    const Loop loop(p->plant, ctrl, p->delay);
    const DesignSpec spec = make_design_spec(*p, loop, run_design_text(*p, suite, cell, 0));
    const ReferenceValue* r = find_reference(*p, loop, spec);
    if (r) check_reference(*p, loop, spec, *r);
    out.push_back(r ? reference_name(*p, *r) : "");
  }
  return out;
}

std::vector<double> target_deltas(bool h_type_value, double tangency_tol) {
  std::vector<double> d;
  for (double x : {1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6})
    if (!h_type_value || x >= tangency_tol * (1 - 1e-12)) d.push_back(x);
  return d;
}

Targets make_targets(double reference, bool h_type_value, double tangency_tol) {
  Targets t;
  t.reference = reference;
  t.h_type_value = h_type_value;
  t.deltas = target_deltas(h_type_value, tangency_tol);
  for (double d : t.deltas) t.levels.push_back(reference + (h_type_value ? d : d * std::fabs(reference)));
  return t;
}

std::vector<double> evaluations_to_targets(const nlohmann::json& record, const std::vector<double>& levels) {
  std::vector<double> out(levels.size(), kInf);
  if (!record.value("success", false)) return out;
  auto it = record.find("history");
  if (it == record.end() || !it->is_array()) return out;
  for (const auto& p : *it) {
    if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number()) continue;
    const double e = p[0].get<double>(), f = p[1].get<double>();
    if (!(f < kFeasibleBelow)) continue;
    for (size_t k = 0; k < levels.size(); ++k)
      if (!std::isfinite(out[k]) && f <= levels[k]) out[k] = e;
  }
  return out;
}

std::string reference_toml(const ReferenceValue& r) {
  std::ostringstream s;
  auto quoted = [](const std::string& x) {
    std::string q = "\"";
    for (char c : x) {
      if (c == '"' || c == '\\') q += '\\';
      q += c;
    }
    return q + "\"";
  };
  s << "[[reference]]\ncontroller = " << quoted(r.controller) << "\nformulation = " << quoted(r.formulation) << "\n";
  if (!r.objective.empty()) s << "objective = " << quoted(r.objective) << "\n";
  if (!r.scenario.empty()) s << "scenario = " << quoted(r.scenario) << "\n";
  if (!r.derivative_on.empty()) s << "derivative_on = " << quoted(r.derivative_on) << "\n";
  if (r.horizon) s << "horizon = " << exact_number_text(*r.horizon) << "\n";
  if (r.tangency_tol) s << "tangency_tol = " << exact_number_text(*r.tangency_tol) << "\n";
  if (r.alpha) s << "alpha = " << exact_number_text(*r.alpha) << "\n";
  s << "ms = " << exact_number_text(r.ms) << "\nvalue = " << exact_number_text(r.value) << "\ngains = [";
  for (size_t i = 0; i < r.gains.size(); ++i) s << (i ? ", " : "") << exact_number_text(r.gains[i]);
  s << "]\nprovenance = " << quoted(r.provenance) << "\n";
  return s.str();
}

}  // namespace receptune::bench
