#pragma once
// Exports of a bench folder for other tools (docs/bench.md "Exports").
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace receptune::bench {

/// DIR/improvements.csv, long format, one row per improvement of the search's best-so-far
/// penalised fitness in every run: cell, problem, controller, formulation, optimizer, seed,
/// evaluation (seeding included), best_f (the search's value, formulation.hpp), feasible (best_f
/// below the 1e6 penalty floor of infeasible points), verified (the run's winner passed
/// verification). Records are taken in key order; duplicates (same cell and seed) once.
/// Returns the path written.
std::string write_improvements_csv(const std::vector<nlohmann::json>& records, const std::string& dir);

}  // namespace receptune::bench
