#pragma once
// `receptune reference SUITE --out DIR`: best-known values of a suite's design cells, to paste into
// the problem files as [[reference]] entries (references.hpp, docs/bench.md "Reference values and
// targets").
//
// For every design cell of the suite (problem x controller x formulation x design options; the
// optimizer left out) the reference search runs each chosen optimizer variant of the suite for
// each seed with a long budget (seeding included, as a bench run), verifies every winner with the
// exact analysis, adds the problem file's published designs for the controller, and polishes each
// of the best `polish_starts` verified designs (distinct runs) with a chain of local NLopt searches
// (LN_COBYLA by default, derivative-free with the formulation's constraints; each round from the
// last round's best, without NLopt's own random restarts). The best verified value that meets the
// cell's constraints becomes the entry; its provenance says how many polished starts agree with
// it to 1e-6 (relative; absolute for h-type values) - the evidence that the value is converged; the entry is checked as the bench will check it (find_reference,
// check_reference) before it is written. Writes DIR/references.toml (entries grouped by problem
// file, ready to paste) and DIR/references.md (per cell: where the best came from, every
// candidate's value).
#include <cstdint>
#include <string>
#include <vector>

#include <receptune/bench/runner.hpp>

namespace receptune::bench {

struct ReferenceOptions {
  std::string out_dir;                       ///< required
  long budget = 20000;                       ///< evaluations per optimizer run (seeding included)
  std::vector<std::uint64_t> seeds = {1, 2};
  /// Optimizer labels of the suite (its [optimizers] variants or registry names); empty: every
  /// optimizer the suite gives the cell.
  std::vector<std::string> optimizers;
  long polish_budget = 3000;                 ///< evaluations of one local polish round (0: none)
  long polish_starts = 4;                    ///< polish the best `polish_starts` candidates (distinct runs)
  long polish_rounds = 3;                    ///< polish rounds per start (each from the last's best)
  std::string polish_algorithm = "LN_COBYLA";
  long jobs = 1;                             ///< worker threads
  bool only_missing = false;                 ///< only the cells no [[reference]] entry matches yet
};

struct ReferenceOutcome {
  size_t cells = 0, found = 0, runs = 0;
  std::vector<std::string> files;
};

/// Runs the reference search (above). Throws Error with one line for a bad suite or options.
/// Progress goes to observer.note (one line per finished cell).
ReferenceOutcome compute_references(const std::string& suite_path, const ReferenceOptions& options,
                                    BenchObserver& observer);

}  // namespace receptune::bench
