#pragma once
// A design problem as read from a TOML file under benchmarks/problems/: the plant (matrices or a
// measured FRF file), the delay, the robustness target Ms, the default time-domain scenarios and
// the published designs. See docs/problem-format.md for the format.
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <receptune/controller.hpp>
#include <receptune/plant.hpp>

namespace receptune {

/// A design reported by a paper, kept as a reproduction input.
struct PublishedDesign {
  std::string controller;   ///< registry name, e.g. "RE"
  std::string label;        ///< e.g. "F1", "F3", "tangency"
  std::vector<double> gains;
  std::optional<double> gain_margin_db;  ///< published check value, when given
};

/// Search box for one controller structure.
struct GainBounds {
  std::vector<double> lower, upper;
};

struct Problem {
  std::string name;
  std::string description;
  std::string source_path;  ///< file it was read from
  std::shared_ptr<const Plant> plant;
  double delay = 0.0;
  double ms = 2.0;          ///< robustness target
  /// Regulation scenario (RE/RD): initial displacement and velocity.
  Eigen::VectorXd x0, v0;
  double regulation_horizon = 100.0;
  double tracking_horizon = 100.0;
  std::vector<PublishedDesign> published;
  std::map<std::string, GainBounds> bounds;  ///< keyed by upper-case controller name
  /// Free-form [design] options (formulation, objective, optimizer options...) for later stages.
  std::map<std::string, std::string> design_options;
};

/// Reads and validates a problem file. `name_or_path` is a path, or the name of a bundled
/// problem (looked up in RECEPTUNE_PROBLEM_PATH, then the source tree's benchmarks/problems).
/// Throws Error with one line naming the file and the defect.
Problem load_problem(const std::string& name_or_path);
/// What `receptune problems` lists: the file read and checked like load_problem, except that a
/// matrix or chain plant is not built (no poles, no factorization: a chain of 5000 masses lists
/// in milliseconds).
struct ProblemSummary {
  std::string name, description, source_path;
  int dofs = 0;
  double delay = 0.0, ms = 2.0;
};
ProblemSummary summarize_problem(const std::string& name_or_path);
/// Parses problem text (for tests); `origin` names it in messages.
Problem parse_problem(const std::string& toml_text, const std::string& origin,
                      const std::string& base_dir = ".");
/// Where bundled problems are looked up by name, first match wins: the folders of
/// RECEPTUNE_PROBLEM_PATH (colon-separated), the installed copy (<prefix>/share/receptune/problems,
/// located from the library itself), then the source tree the library was built from.
std::vector<std::string> problem_search_path();
/// Where a bundled problem of that name would be, or "" when none.
std::string find_bundled_problem(const std::string& name);
/// Names of the bundled problems.
std::vector<std::string> bundled_problem_names();

}  // namespace receptune
