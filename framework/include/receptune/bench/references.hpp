#pragma once
// Fixed reference values and precision targets (docs/bench.md "Targets").
//
// A problem file's [[reference]] entries (problem.hpp ReferenceValue) hold the best-known value of
// a design cell. A cell takes the entry whose controller, formulation, objective, Ms, tangency
// tolerance (h-type values and F3), alpha (F4) and - for time-domain values - scenario,
// derivative_on and horizon are the cell's; a cell with practical constraints or saturation has
// none. Before a bench runs and when a summary is written, each entry a cell uses is verified
// again by the exact analysis with the cell's rules; a value that differs by more than 1e-6
// relative (for h-type values: more than 1e-6 x the tangency tolerance absolute), or gains that
// do not meet the cell's constraints, are refused naming the entry.
//
// Targets: reference + delta x |reference| for delta in {1e-1, ..., 1e-6} (relative); for h-type
// values (F1, F2, F5-tangency) reference + delta absolute for the deltas >= the tangency tolerance
// (values below it are ties). A run reaches a target at its first search-history entry that is
// feasible (< 1e6, formulation.hpp) and <= the target, and only when its winner passed
// verification (`success`).
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <receptune/bench/design_text.hpp>
#include <receptune/bench/suite.hpp>
#include <receptune/design.hpp>
#include <receptune/loop.hpp>
#include <receptune/problem.hpp>

namespace receptune::bench {

/// The verified value of `theta` under the cell's rules (summary.hpp record_value) and, in
/// `why`, "" when it meets the cell's constraints, else the reason; the achieved Ms in
/// `achieved_ms` when given.
double verified_value(const Problem& problem, const Loop& loop, const DesignSpec& spec, const Eigen::VectorXd& theta,
                      std::string& why, double* achieved_ms = nullptr);

/// True for F1, F2 and F5-tangency: the value is h, near 0 at the optimum.
bool h_type(const FormulationOptions& f);

/// The [[reference]] entry of `problem` for the cell (controller + spec), or nullptr.
const ReferenceValue* find_reference(const Problem& problem, const Loop& loop, const DesignSpec& spec);

/// One line naming the entry: "two_dof_tau05.toml [[reference]] #2 (PID F3 iae)".
std::string reference_name(const Problem& problem, const ReferenceValue& r);

/// Verifies the entry with the cell's rules; throws Error naming it when its value differs from
/// what the exact analysis gives now (see above) or its gains miss the cell's constraints.
/// Returns the value the analysis gives now.
double check_reference(const Problem& problem, const Loop& loop, const DesignSpec& spec, const ReferenceValue& r);

/// Every reference a suite's cells use, verified (check_reference) before any run; throws Error.
/// Returns, per cell of the suite, the name of its reference or "" when it has none.
std::vector<std::string> check_suite_references(const Suite& suite);

/// The deltas of the targets: {1e-1, ..., 1e-6}; for h-type values those >= tolerance.
std::vector<double> target_deltas(bool h_type_value, double tangency_tol);

struct Targets {
  double reference = 0;       ///< the value the targets are relative to
  bool fixed = false;         ///< a [[reference]] entry (else the best-of-bench rule)
  std::string source;         ///< which entry, or the rule's label
  std::string provenance;     ///< the entry's provenance text
  bool h_type_value = false;
  std::vector<double> deltas, levels;  ///< levels[k] = the value to reach for deltas[k]
};
Targets make_targets(double reference, bool h_type_value, double tangency_tol);

/// Evaluations at which a record reached each level (+inf: not reached), per the rule above.
std::vector<double> evaluations_to_targets(const nlohmann::json& record, const std::vector<double>& levels);

/// The reference text of an entry to paste into a problem file (docs/problem-format.md).
std::string reference_toml(const ReferenceValue& r);

}  // namespace receptune::bench
