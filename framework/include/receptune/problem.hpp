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

/// A best-known value of one design cell (`[[reference]]`, docs/problem-format.md): the fixed
/// target the bench measures precision against (docs/bench.md "Targets"). Which cell it belongs
/// to: controller, formulation, objective, Ms and, for time-domain values, scenario,
/// derivative_on and horizon; `value` is the exact analysis' figure of `gains` (the bench
/// re-verifies it at start-up), `provenance` says how it was found.
struct ReferenceValue {
  std::string controller;     ///< upper-case registry name
  std::string formulation;    ///< "F1".."F5"
  std::string objective;      ///< iae|ise|itae|itse|tangency; "" for F1/F2 (their value is h)
  std::string scenario;       ///< tracking|regulation|load; "" = the structure's default
  std::string derivative_on;  ///< measurement|error; "" = the default (measurement)
  std::optional<double> horizon;  ///< "" = the problem's horizon of the scenario
  std::optional<double> tangency_tol, alpha;  ///< "" = the formulation defaults (1e-5, 0.5)
  double ms = 2.0;
  double value = 0.0;
  std::vector<double> gains;
  std::string provenance;
  int index = 0;              ///< 1-based position in the file, for messages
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
  std::vector<ReferenceValue> references;  ///< [[reference]] entries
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
