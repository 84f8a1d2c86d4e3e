#pragma once
// The results of a bench, rebuilt from runs.jsonl alone: DIR/summary.md,
// DIR/summary.csv and DIR/convergence-<problem>.svg. Definitions (also printed in summary.md):
//
// - success: the record's `success` - the winner, re-checked by the exact analysis, is stable and
//   meets its formulation's constraints (design.hpp check_constraints).
// - value (verified, from the exact analysis, see record_value): with h = (min|1+L| - 1/Ms)^2,
//     F1, F2, F5-tangency: h;   F3, F5-J: the verified index J (IAE, ISE, ITAE, ITSE);
//     F4: alpha h + (1 - alpha) IAE.
//   best / median / worst are over the successful runs of a row.
// - time to 1%: each run's history holds the SEARCH's penalised fitness (on the search grid,
//   formulation.hpp) at every improvement. f* = the lowest feasible (< 1e6) history value of any
//   run of any optimizer on that (problem, controller, formulation); a run reaches the target at
//   its first history entry <= f* + max(0.01 |f*|, 1e-8) (the absolute floor matters for
//   tangency objectives whose best is ~0). Medians count a run that never reaches it as
//   infinite ("not reached" when more than half do not). Wall time to target is estimated as
//   search wall time x (evaluations to target / evaluations), i.e. assuming equal cost per
//   evaluation.
// - published: every published design of the problem file for that controller, verified with the
//   same scenario, horizon and Ms as the runs; the rows quote the best one that meets the
//   formulation's constraints (or the best one, marked infeasible, when none does).
// - convergence-<problem>.svg: median over seeds of the best-so-far history value against
//   evaluations, one line per optimizer (per controller/formulation/optimizer when the problem has
//   several), drawn where the median run is feasible; with several (controller, formulation)
//   pairs, also convergence-<problem>-<controller>-<formulation>.svg, one per pair.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace receptune::bench {

/// The verified value of a record as defined above; NaN when the record lacks the figures.
double record_value(const nlohmann::json& record);
/// The definition in words, for a formulation label's kind and objective.
std::string value_definition(const std::string& formulation, const std::string& objective);

/// Writes summary.md, summary.csv, the convergence pictures and improvements.csv (exports.hpp) into `dir`; returns the files
/// written. Duplicate records (same cell and seed) count once.
std::vector<std::string> write_summary(const std::vector<nlohmann::json>& records, const std::string& dir);

}  // namespace receptune::bench
