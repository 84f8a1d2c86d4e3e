#pragma once
// The restart loop of local and converging optimizers (part of the installed optimizer SDK,
// receptune/sdk.hpp): start points (the design's seeds first, then uniform draws from the run's
// seed) and a loop that starts the solver again while the budget lasts and the restart limit
// allows, with a summary of how the starts ended ("12 starts (XTOL_REACHED 9, FTOL_REACHED 3)").
//
//   sdk::StartPoints starts(tracker, tracker.options().seed, "mysolver");
//   sdk::Restarts restarts(o.restarts);                    // -1: while the budget lasts
//   const RunStatus status = restarts.run(tracker, [&](long k) {
//     const Eigen::VectorXd x0 = starts.next();
//     ... solve from x0 through the tracker ...
//     return sdk::StartOutcome{"XTOL_REACHED", RunStatus::converged, false};
//   });
//   return tracker.result(name + ", " + restarts.summary() + ": " + restarts.last(), status);
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <receptune/optimizer.hpp>
#include <receptune/sdk/random.hpp>

namespace receptune::sdk {

/// Start points of a multi-start run: the initial population (checked, clipped), then uniform
/// draws in the box from `seed`.
class StartPoints {
 public:
  StartPoints(const Tracker& tracker, std::uint64_t seed, const std::string& optimizer);
  Eigen::VectorXd next();
  long used() const { return used_; }
  /// True when next() would return a point of the initial population.
  bool next_is_seed() const { return used_ < static_cast<long>(seeds_.size()); }
  /// The initial population's points not used yet are skipped: next() draws from the box.
  void drop_seeds() {
    if (next_is_seed()) seeds_.resize(static_cast<std::size_t>(used_));
  }

 private:
  const Tracker& tracker_;
  std::vector<Eigen::VectorXd> seeds_;
  Random random_;
  long used_ = 0;
};

/// How one start ended: its outcome in words, the status it would give the run, and whether the
/// gate cut it (budget or time limit; then it is not counted among the outcomes).
struct StartOutcome {
  std::string text;
  RunStatus status = RunStatus::finished;
  bool cut = false;
};

/// Default of the multi-start stall rule (the stall_starts option of nlopt, ipopt and pagmo).
constexpr long kDefaultStallStarts = 5;

class Restarts {
 public:
  /// restarts >= 0: at most 1 + restarts starts; -1: while the budget lasts. stall_starts > 0:
  /// also stop (status stalled) after that many successive starts that did not improve the
  /// gate's best (sdk::improves with stall_tol and the problem's target); 0: no such stop.
  explicit Restarts(long restarts, long stall_starts = 0, double stall_tol = 1e-9)
      : restarts_(restarts), stall_starts_(stall_starts), stall_tol_(stall_tol) {}
  /// Calls start(k) for k = 0, 1, ... until the tracker is done, the limit is reached, or a
  /// start evaluates nothing (no progress). Returns the status of the run: that of the last
  /// start, or the gate's when it was done before one. A StopRequest from the gate inside a
  /// start ends the loop (and the run) as it should: it propagates.
  RunStatus run(Tracker& tracker, const std::function<StartOutcome(long)>& start);
  /// With the stall rule on: a start from a point of the initial population (the design's seeds,
  /// often clustered around one guess) that does not improve the best ends the seeded starts
  /// (points.drop_seeds()), so the successive starts the stall rule counts are not all from one
  /// cluster; the start callback must take its point from `points`.
  void use_start_points(StartPoints& points) { points_ = &points; }
  long starts() const { return starts_; }
  /// "1 start" or "12 starts (XTOL_REACHED 9, FTOL_REACHED 2)".
  std::string summary() const;
  /// How the last start ended ("not started" before any).
  const std::string& last() const { return last_; }

 private:
  long restarts_;
  long stall_starts_;
  double stall_tol_;
  long stalled_ = 0;
  long starts_ = 0;
  StartPoints* points_ = nullptr;
  std::string last_ = "not started";
  std::map<std::string, long> outcomes_;
};

}  // namespace receptune::sdk
