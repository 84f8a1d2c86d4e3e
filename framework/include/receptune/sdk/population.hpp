#pragma once
// Populations through the gate, for optimizers (part of the installed optimizer SDK,
// receptune/sdk.hpp): the starting points (the design's seeds first, then uniform draws), their
// evaluation as one batch (threads: Tracker::evaluate_batch), the best of a population by the
// project's one ranking rule (better(), optimizer.hpp), and a stall counter for optional
// "no improvement in N generations" stops.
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

/// Optional stop: no improvement of the best (better(), by more than tol * (1 + |value|) in
/// fitness, or in violation while infeasible) in `generations` successive generations.
/// generations = 0 disables it.
class StallCounter {
 public:
  StallCounter(long generations, double tol) : generations_(generations), tol_(tol) {}
  /// Feed the best of the generation just finished; true when the run should stop.
  bool update(const Evaluation& best);
  /// The stop reason, "no improvement in N generations".
  std::string reason() const;

 private:
  long generations_;
  double tol_;
  bool has_reference_ = false;
  Evaluation reference_;
  long stalled_ = 0;
};

}  // namespace receptune::sdk
