#pragma once
// Populations through the gate, for optimizers (part of the installed optimizer SDK,
// receptune/sdk.hpp): the starting points (the design's seeds first, then uniform draws), their
// evaluation as one batch (threads: Tracker::evaluate_batch), the best of a population by the
// project's one ranking rule (better(), optimizer.hpp), and a stall counter for optional
// "no improvement in N generations" stops.
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <receptune/optimizer.hpp>
#include <receptune/sdk/random.hpp>

namespace receptune::sdk {

/// `count` starting points: the RunOptions::initial_population points first (clipped into the
/// box; extra ones beyond `count` are ignored), then uniform draws in the box (random_point).
/// Throws Error naming `optimizer` for a seed of the wrong dimension or with non-finite entries.
std::vector<Eigen::VectorXd> initial_points(const Tracker& tracker, Random& random, int count,
                                            const std::string& optimizer);

/// Fills x with initial_points() and e with their evaluations, as one batch; false when the
/// tracker was done before (the caller then returns tracker.exhausted()). A budget that ends
/// inside the batch ends the run through the gate's StopRequest.
bool evaluate_initial(Tracker& tracker, Random& random, int count, const std::string& optimizer,
                      std::vector<Eigen::VectorXd>& x, std::vector<Evaluation>& e);

/// Index of the best of `e` under better() (the first of equals).
int best_index(const std::vector<Evaluation>& e);

/// "evaluation budget exhausted" or "time limit reached", whichever made tracker.done() true.
inline std::string exhausted_reason(const Tracker& tracker) {
  return tracker.evaluations() >= tracker.options().budget ? "evaluation budget exhausted" : "time limit reached";
}

/// A default stopping rule's setting: `option` when the user set it (>= 0), else `fallback` when
/// the run's stop rules are on (RunOptions::stop_rules), else 0 (off).
template <typename T>
T rule_setting(const Tracker& tracker, T option, T fallback) {
  return option >= 0 ? option : (tracker.options().stop_rules ? fallback : T{0});
}
/// The default stall window (generations) and relative tolerance of the built-in optimizers.
constexpr long kDefaultStallGenerations = 30;
constexpr double kDefaultCollapseTol = 1e-9;

/// The largest coordinate range of the points relative to the box width (0 when every point is
/// the same; box coordinates of zero width are ignored).
double population_spread(const Tracker& tracker, const std::vector<Eigen::VectorXd>& x);

/// True when `now` is an improvement on `before`: feasible after infeasible, or (both feasible)
/// f lower by more than tol (1 + |f_before|), or (both infeasible) the violation lower by more
/// than tol (1 + violation_before). With the problem's target (Objective::target_value()), both
/// feasible: f reaching the target from above is an improvement, and nothing is once f_before is
/// at or below it.
bool improves(const Evaluation& now, const Evaluation& before, double tol,
              double target = -std::numeric_limits<double>::infinity());

/// Stop rule on the gate's best: true once it has not improved (improves(), tol, the problem's
/// target) within the last `window` evaluations (window 0: never). For optimizers whose generations the SDK does not see
/// (pagmo's algorithms, NLopt's global methods): call check() after evaluations.
class EvaluationStall {
 public:
  EvaluationStall(long window, double tol) : window_(window), tol_(tol) {}
  bool check(const Tracker& tracker);
  long window() const { return window_; }
  /// "no improvement in the last N evaluations"
  std::string reason() const;

 private:
  long window_;
  double tol_;
  bool has_reference_ = false;
  Evaluation reference_;
  long since_ = 0;
};

/// Optional stop: no improvement of the best (improves() with the tracker's problem's target:
/// by more than tol * (1 + |value|) in fitness, or in violation while infeasible) in
/// `generations` successive generations. generations = 0 disables it.
class StallCounter {
 public:
  StallCounter(const Tracker& tracker, long generations, double tol)
      : generations_(generations), tol_(tol), target_(tracker.problem().target_value()) {}
  /// Feed the best of the generation just finished; true when the run should stop.
  bool update(const Evaluation& best);
  /// The stop reason, "no improvement in N generations".
  std::string reason() const;

 private:
  long generations_;
  double tol_;
  double target_;
  bool has_reference_ = false;
  Evaluation reference_;
  long stalled_ = 0;
};

}  // namespace receptune::sdk
