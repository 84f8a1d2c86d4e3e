#pragma once
// `receptune bench` suites: a TOML file listing cells - problem x controller x
// formulation x optimizer (with its options) x seeds - and ONE budget shared by every run, so
// that every optimizer gets the same number of evaluations and/or the same wall time.
//
//   name = "quick"                       # optional, default: the file's stem
//   description = "..."                  # optional
//   seeds = [1, 2]                       # default seeds of every [[cells]] entry
//   restarts = "none"                    # optional restart policy of every optimizer (see Suite)
//   threads = 1                          # optional threads per run (batch evaluations; see Suite)
//   stop_rules = "off"                   # optional: "on" lets the optimizers' default stops end runs (see Suite)
//   [budget]
//   evaluations = 1000                   # per run, seeding included (DesignSpec::run.budget)
//   time_limit_s = 0                     # per run, 0 = none; a wall-time budget makes results machine-dependent
//   idle_limit_s = 300                   # optional hang watchdog of every run (RunOptions::idle_limit_s; 0 = off)
//   [optimizers]                         # named variants; any other name is a registry name, default options
//   nlopt-isres = { optimizer = "nlopt", options = { algorithm = "GN_ISRES" } }
//   [[cells]]
//   problems = ["two_dof_colocated_tau5"]            # or problem = "..." (bundled name or path)
//   controllers = ["PID", "PIDA"]                    # or controller = "..."
//   formulations = ["F3", "F5-IAE"]                  # "F1".."F5", optionally "-OBJECTIVE" (F3..F5)
//   optimizers = ["ga", "pso", "nlopt-isres"]        # or optimizer = "..."
//   seeds = [1, 2, 3]                                # overrides the top-level seeds
//   options = { horizon = 50.0 }                     # design options: ms, alpha, tangency_tol,
//                                                    # scenario, horizon, derivative_on, detuned_seeds
// Each [[cells]] entry expands into the cartesian product of its lists. A cell's id is
// "problem/controller/formulation/optimizer" and must be unique in the suite.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <receptune/bench/design_text.hpp>

namespace receptune::bench {

/// An optimizer as the suite names it: a label, the registry name and its options (in order).
struct BenchOptimizer {
  std::string label;
  std::string name;
  std::vector<std::pair<std::string, std::string>> options;
};

struct BenchCell {
  std::string id;           ///< problem/controller/formulation/optimizer-label
  std::string problem;      ///< as loaded: bundled name or path (relative paths resolved against the suite)
  std::string problem_name; ///< the name used in the id (the bundled name, or the file's stem)
  std::string controller;
  std::string formulation;  ///< canonical label: "F3", "F5-IAE", ...
  BenchOptimizer optimizer;
  DesignText options;       ///< the cell's own design options (formulation, objective, optimizer, budget included)
  std::vector<std::uint64_t> seeds;
};

struct BenchBudget {
  long evaluations = 0;      ///< 0 = not given (wall time only)
  double time_limit_s = 0.0;  ///< 0 = none
  double idle_limit_s = 300.0;  ///< the hang watchdog (RunOptions::idle_limit_s); 0 = off
};

struct Suite {
  std::string name, description, path;
  BenchBudget budget;
  /// Restart policy of every optimizer, recorded in each record (and its config hash): "none" =
  /// one optimizer run per (cell, seed) within the budget; "until-budget" = an optimizer run that
  /// ends by its own rule is followed by a fresh one with a fresh seed until the budget or time
  /// limit is spent (DesignSpec::restarts).
  std::string restarts = "none";
  /// Threads of each run's batch evaluations (top-level key `threads`, default 1: `bench --jobs J`
  /// runs J runs side by side, one thread each). Results do not depend on it.
  int threads = 1;
  /// The optimizers' default stopping rules (RunOptions::stop_rules; top-level key `stop_rules`):
  /// "off" (default: the budget is the only stop, fixed-budget comparisons; not recorded in the
  /// config, as before the key existed) or "on" (recorded).
  std::string stop_rules = "off";
  std::vector<BenchCell> cells;
};

/// One run: a cell and a seed. Its key (cell id + seed) identifies it in runs.jsonl.
struct BenchRun {
  size_t cell = 0;
  std::uint64_t seed = 0;
};
std::string run_key(const std::string& cell_id, std::uint64_t seed);

/// Reads and checks the structure of a suite; throws Error "<file>: <where>: <defect>".
Suite load_suite(const std::string& path);
Suite parse_suite(const std::string& toml_text, const std::string& origin, const std::string& base_dir);

/// Checks everything a run would need before any run starts: every problem loads, every
/// controller exists and fits its plant, every design option is valid, every optimizer exists
/// and accepts its options (by constructing it and calling set_option), search boxes are sane,
/// time-domain objectives have a plant that can be simulated. Throws Error naming the cell.
void validate_suite(const Suite& suite);

/// Every run of the suite, cell by cell, seeds in the order given.
std::vector<BenchRun> expand_runs(const Suite& suite);

/// The suite's evaluation budget as the design option text ("budget" of DesignText).
std::string budget_text(const Suite& suite);

/// The complete design options of one run: the problem's [design] table, then the cell's
/// options, the shared budget and the seed (later wins). Exactly what `receptune design` would
/// use with the same options on the command line.
DesignText run_design_text(const Problem& problem, const Suite& suite, const BenchCell& cell, std::uint64_t seed);

}  // namespace receptune::bench
