#pragma once
// Shared by `receptune design` and the bench: DesignSpec from the problem's [design] table and
// options given as text, and the JSON record of a verified analysis and of a finished design (the
// keys of result.json, `analyze --json` and every bench record, the same by construction).
#include <map>
#include <string>

#include <nlohmann/json.hpp>
#include <receptune/design.hpp>
#include <receptune/verification.hpp>

namespace receptune::bench {

/// Options a design takes, as text (from the problem's [design] table, a suite cell or the CLI).
/// Keys: optimizer, formulation, objective, ms, alpha, tangency_tol, scenario, horizon,
/// derivative_on, budget, time_limit, seed, seeds, the practical constraints mt, min_damping,
/// max_effort, noise_gain (a number, or "none") and noise_filter (N of the PID filter the noise
/// gain assumes), and "<optimizer>.<key>" / "option.<key>" for optimizer hyperparameters.
/// Unknown keys are an Error.
struct DesignText {
  std::map<std::string, std::string> values;
  std::vector<std::pair<std::string, std::string>> optimizer_options;
};

/// Merges `over` into `base` (later wins).
void merge(DesignText& base, const DesignText& over);
/// From the problem's [design] table.
DesignText design_text_from_problem(const Problem& problem);
/// Builds the spec; throws Error on bad values (names the key).
DesignSpec make_design_spec(const Problem& problem, const Loop& loop, const DesignText& text);

/// A verified analysis as JSON (the keys of `analyze --json`).
nlohmann::json verification_json(const Verification& v);
/// JSON number or null for non-finite values (JSON has no inf).
nlohmann::json number_or_null(double x);

/// The record of a design: analyze's keys plus gains, parameter_names, optimizer, options,
/// evaluations, wall_time_s, history, success, failure.
nlohmann::json design_json(const Problem& problem, const Loop& loop, const DesignSpec& spec,
                           const DesignOutcome& out);

}  // namespace receptune::bench
