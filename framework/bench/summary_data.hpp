#pragma once
// Internal to the bench library: the runs of a summary grouped by cell, with their targets, as
// the summary tables (summary.cpp), the pictures (figures.cpp) and the IOHprofiler export
// (exports.cpp) read them. Built once by write_summary.
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include <receptune/bench/references.hpp>

namespace receptune::bench::detail {

/// "chain_2" < "chain_10": digit runs compare as numbers; a strict weak order on distinct names.
bool natural_less(const std::string& a, const std::string& b);
struct NaturalLess {
  bool operator()(const std::string& a, const std::string& b) const { return natural_less(a, b); }
};

struct RunData {
  const nlohmann::json* record = nullptr;
  std::uint64_t seed = 0;
  bool success = false;
  double evaluations = 0;  ///< what the run used in all (seeding included)
  std::vector<double> to;  ///< evaluations to each of the cell's target levels (+inf: not reached)
  std::vector<std::pair<double, double>> history;  ///< (evaluations, best-so-far search value)
  size_t dimension = 0;    ///< number of gains
};

struct CellData {
  std::string problem, controller, formulation;  ///< the (problem, controller, formulation) cell
  std::string objective;
  Targets targets;
  std::map<std::string, std::vector<RunData>, NaturalLess> runs;  ///< by optimizer label
  std::string name() const { return problem + "/" + controller + "/" + formulation; }
};

/// The Dolan-More performance profile's target: the delta of the cell's targets used (1e-3, or
/// the cell's coarsest when it has none that fine).
size_t profile_target(const Targets& t);

/// ecdf.svg (+ ecdf.csv), profiles.svg, fixed-budget-<cell>.svg in `dir`; appends the files
/// written to `files` and a line per picture to `list`.
void write_figures(const std::vector<CellData>& cells, const std::string& dir, std::vector<std::string>& files,
                   std::string& list);

/// DIR/iohprofiler/: IOHprofiler's documented .info meta-data and two-column .dat raw-data files
/// (docs/bench.md "Exports").
/// Returns the files written.
std::vector<std::string> write_iohprofiler(const std::vector<CellData>& cells, const std::string& suite,
                                           const std::string& dir);

}  // namespace receptune::bench::detail
