#pragma once
// What `receptune analyze`, `simulate`, `design` and `plugins` take and return, checked and built
// once for the CLI and the Python module (docs/python.md): the same messages for the same bad
// values, and the same JSON records (`analyze --json`, `simulate --json`, `plugins --json`).
#include <optional>
#include <string>

#include <nlohmann/json.hpp>
#include <receptune/bench/design_text.hpp>
#include <receptune/saturation.hpp>
#include <receptune/simulation.hpp>
#include <receptune/verification.hpp>

namespace receptune::bench {

/// "measurement" or "error"; throws Error otherwise.
DerivativeOn derivative_on_from_string(const std::string& text);
/// The setpoint weights from `--derivative-on` (c in {0, 1}, b = 1) and/or `--setpoint-weights b,c`
/// (two finite numbers); both given with different c is an Error, as is a malformed value.
SetpointWeights setpoint_weights_from(const std::optional<std::string>& derivative_on,
                                      const std::optional<std::string>& weights);
/// JSON of the weights: derivative_on ("measurement" for c = 0, "error" for c = 1, null otherwise)
/// and setpoint_weights [b, c], into `j` (both null for structures without a reference input).
void put_setpoint_weights(nlohmann::json& j, const Controller& controller, const SetpointWeights& w);
/// Sets problem.ms from the request (Error unless > 1); nothing when ms is empty.
void apply_ms_target(Problem& problem, std::optional<double> ms);

/// What the user asks `analyze` for (CLI options / Python keywords).
struct AnalysisRequest {
  std::optional<std::string> derivative_on;     ///< "measurement" | "error"
  std::optional<std::string> setpoint_weights;  ///< "b,c"
  std::optional<double> horizon;       ///< > 0
  std::string scenario;                ///< "" = the structure's default
  std::optional<double> noise_filter;  ///< > 1
  std::optional<std::string> saturation, anti_windup;  ///< as --saturation / --anti-windup
};
/// Checks the request with the CLI's messages.
VerificationOptions verification_options(const AnalysisRequest& request);
/// `analyze --json`: verification_json plus problem, controller, parameter_names, gains.
nlohmann::json analysis_json(const Problem& problem, const Loop& loop, const Eigen::VectorXd& gains,
                             const Verification& v);

/// What the user asks `simulate` for.
struct SimulationRequest {
  std::string scenario;                  ///< "" = the structure's default
  std::optional<std::string> derivative_on;     ///< "measurement" | "error"
  std::optional<std::string> setpoint_weights;  ///< "b,c"
  std::optional<double> horizon;         ///< > 0
  std::optional<long> steps_per_delay;   ///< 1..1e6
  std::optional<Eigen::VectorXd> output_row;
  bool record = false;                   ///< keep the time series
  std::optional<long> record_every;      ///< 1..1e9
  std::optional<std::string> saturation, anti_windup;  ///< as --saturation / --anti-windup
};
/// Checks the request with the CLI's messages.
SimulationOptions simulation_options(const Problem& problem, const Controller& controller,
                                     const SimulationRequest& request);
/// `simulate --json` without the CLI's "csv" key: scenario, horizon, step, every index, and the
/// reference impulses when the series was recorded.
nlohmann::json simulation_json(const Problem& problem, const Loop& loop, const Eigen::VectorXd& gains,
                               const SimulationOptions& options, const SimulationResult& result);

/// What `design` runs: the problem's [design] table overridden by the user's options (CLI flags
/// or Python keywords). Options the chosen formulation would ignore (an objective for F1/F2, alpha
/// outside F4) are an Error, as they are in a bench suite.
DesignSpec design_spec_with_overrides(const Problem& problem, const Loop& loop, const DesignText& overrides);

/// `plugins --json`: every registered controller (name, description, origin, feedback, gains for
/// a 2-DOF plant, whether their count follows the DOFs, linear_in_gains, neutral), every optimizer
/// (name, description, origin, uses_gradients, uses_constraints, options with their defaults) and
/// the plugin libraries loaded; every controller also with its default_box_rule. With a problem:
/// its plant_scale (plant_scale.hpp) and, per controller, the search box a design would use
/// (`search_box`: lower, upper, origin "problem file" or "default") or why it does not apply.
nlohmann::json plugins_json(const Problem* problem = nullptr);

}  // namespace receptune::bench
