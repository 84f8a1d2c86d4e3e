#pragma once
// Search strategies are plugins behind this interface (OR-Tools style: one abstract backend, each
// in its own file; pagmo style: every hyperparameter and the seed set before the run).
// Fair comparison is built in: an optimizer never calls the Objective directly but goes through
// the Tracker, which counts evaluations the same way for everybody, enforces the budget and the
// wall-time limit, and records the best-so-far history.
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <receptune/objective.hpp>

namespace receptune {

struct Progress {
  long evaluations = 0;
  long budget = 0;
  double elapsed_s = 0.0;
  double best_fitness = 0.0;
  bool best_feasible = false;
};

struct RunOptions {
  long budget = 20000;            ///< evaluations (every point evaluated counts one)
  double time_limit_s = 0.0;      ///< 0: no limit
  std::uint64_t seed = 1;
  std::vector<Eigen::VectorXd> initial_population;  ///< optional starting points (inside the box)
  std::function<void(const Progress&)> progress;    ///< called at most ~10 times a second
};

struct OptimizationResult {
  Eigen::VectorXd best;
  Evaluation best_evaluation;
  long evaluations = 0;
  double wall_time_s = 0.0;
  /// (evaluations, best fitness so far) at every improvement.
  std::vector<std::pair<long, double>> history;
  std::string stop_reason;
};

/// Ranking used for "best so far": feasible before infeasible, then lower fitness.
bool better(const Evaluation& a, const Evaluation& b);

class Tracker {
 public:
  Tracker(Objective& objective, const RunOptions& options);
  int dimension() const { return objective_.dimension(); }
  const Eigen::VectorXd& lower() const { return lower_; }
  const Eigen::VectorXd& upper() const { return upper_; }
  Objective& objective() { return objective_; }

  /// Counted penalised evaluation. Points outside the box are clipped into it first.
  Evaluation evaluate(const Eigen::VectorXd& x);
  /// Counted constrained evaluation (see Objective::evaluate_constrained).
  void evaluate_constrained(const Eigen::VectorXd& x, double& f, Eigen::VectorXd* grad_f,
                            Eigen::VectorXd& c, Eigen::MatrixXd* jac);
  /// True once the budget or the time limit is used up: the optimizer must return promptly.
  bool done() const;
  long evaluations() const { return evaluations_; }
  long remaining() const { return options_.budget - evaluations_; }
  double elapsed() const;
  const RunOptions& options() const { return options_; }
  const Eigen::VectorXd& best() const { return best_x_; }
  const Evaluation& best_evaluation() const { return best_; }
  bool has_best() const { return has_best_; }
  /// Builds the result (best, evaluations, history, wall time) with the optimizer's stop reason.
  OptimizationResult result(const std::string& stop_reason) const;
  /// Clip x into the box.
  Eigen::VectorXd clip(const Eigen::VectorXd& x) const;

 private:
  void record(const Eigen::VectorXd& x, const Evaluation& e);
  Objective& objective_;
  RunOptions options_;
  Eigen::VectorXd lower_, upper_;
  long evaluations_ = 0;
  bool has_best_ = false;
  Eigen::VectorXd best_x_;
  Evaluation best_;
  std::vector<std::pair<long, double>> history_;
  std::chrono::steady_clock::time_point start_;
  mutable std::chrono::steady_clock::time_point last_progress_;
};

class Optimizer {
 public:
  virtual ~Optimizer() = default;
  virtual std::string name() const = 0;
  virtual std::string description() const = 0;
  /// Sets a hyperparameter from text (problem file / CLI "key=value"); throws Error for an unknown
  /// key or a bad value, naming both.
  virtual void set_option(const std::string& key, const std::string& value) = 0;
  /// Every hyperparameter with its current value (for reports and bench records).
  virtual std::map<std::string, std::string> options() const = 0;
  /// Runs the search. Must return once tracker.done(); must be deterministic for a given seed.
  virtual OptimizationResult minimize(Tracker& tracker) = 0;
  /// Capabilities (safe defaults): uses exact gradients / explicit constraints when available.
  virtual bool uses_gradients() const { return false; }
  virtual bool uses_constraints() const { return false; }
};

}  // namespace receptune
