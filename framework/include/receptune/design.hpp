#pragma once
// The product's main job (method.md section 8): problem -> search box -> precomputed grid ->
// formulation -> detuned seeds -> optimizer plugin -> exact verification of the winner.
// Used by `receptune design` and by every run of `receptune bench`.
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <receptune/formulation.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/problem.hpp>
#include <receptune/verification.hpp>

namespace receptune {

struct DesignSpec {
  std::string optimizer = "ga";
  std::vector<std::pair<std::string, std::string>> optimizer_options;  ///< applied in order
  FormulationOptions formulation;
  RunOptions run;                            ///< budget (seeding included), time limit, seed, progress
  std::optional<Eigen::VectorXd> initial;    ///< first gain vector for detuning (default: see design.cpp)
  Eigen::VectorXd lower, upper;              ///< search box; empty: the problem's, else the controller's default
  int seeds = 20;                            ///< size of the detuned initial population
  /// "detuned" (default: method.md section 5, factors drawn from the run's seed) or "none" (no
  /// seeding: pure optimizer comparisons, the optimizer starts from its own points).
  std::string seeding = "detuned";
  /// Restart policy, the same for every optimizer: "none" (one optimizer run) or "until-budget"
  /// (an optimizer run that ends by its own rule - converged, stalled, finished - while budget and
  /// time remain is followed by a fresh instance with a fresh seed, derive_seed(seed, 1000 + k),
  /// starting from its own initial points; the gate keeps counting, and its best over all runs is
  /// the winner). Under "until-budget" the optimizer's own restart rule is off: an optimizer
  /// option named `restarts` (NLopt's and Ipopt's local multi-starts, pagmo's restarts after a
  /// convergence stop) is set to 0, so each optimizer run is one start and only this policy draws
  /// the next one (make_optimizer); a spec that sets it to anything else is refused.
  std::string restarts = "none";
  VerificationOptions verification;
};

/// A candidate the search judged feasible and the exact verification did not accept.
struct Disagreement {
  Eigen::VectorXd gains;
  double search_min_distance = 0.0;  ///< min |1 + L| on the search grid (or its exact re-check)
  double verified_ms = 0.0;          ///< Ms the verification found (0 when not stable)
  std::string reason;                ///< check_constraints' reason
};

/// A returned gain that sits on the search box (the box may be what limits the design).
struct GainAtBound {
  int index = 0;
  std::string name;
  bool upper = false;  ///< on the upper bound (else the lower)
  double value = 0.0;
};

struct DesignOutcome {
  std::string optimizer;
  std::map<std::string, std::string> optimizer_options;  ///< every hyperparameter, as run
  Eigen::VectorXd gains;
  Eigen::VectorXd lower, upper;
  OptimizationResult search;  ///< the gate's record of seeding + search (status, cost, history)
  long seeding_evaluations = 0;
  int restarts = 0;           ///< optimizer runs after the first (DesignSpec::restarts)
  long evaluations = 0;       ///< seeding + search (= search.cost.evaluations <= budget)
  double wall_time_s = 0.0;   ///< seeding + search + verification
  DesignEvaluation search_belief;  ///< what the search grid says of the winner
  Verification verification;  ///< what the exact analysis says
  /// Candidates of the gate's pool (OptimizationResult::pool, best first) that the verification
  /// refused before one was accepted (or the pool ran out): the search and the verification
  /// disagreed on them. Empty when the gate's best was accepted.
  std::vector<Disagreement> disagreements;
  int pool_rank = 0;          ///< which pool entry `gains` is (0: the gate's best)
  int verifications = 0;      ///< exact verifications run (1 + one per disagreement tried)
  /// Every gain of `gains` on a bound of the box (to 1e-9 of its width), in gain order.
  std::vector<GainAtBound> gains_at_bounds;
  bool success = false;
  std::string failure;        ///< why not, in words
};

/// The search box: explicit spec > problem file [bounds.NAME] > controller default.
void search_box(const Problem& problem, const Loop& loop, const DesignSpec& spec, Eigen::VectorXd& lower,
                Eigen::VectorXd& upper);

/// The spec's optimizer with its options applied in order; under restarts = "until-budget" its
/// own `restarts` option, if it has one, is set to 0 (DesignSpec::restarts). Throws Error for an
/// unknown optimizer or option, and for an explicit `restarts` other than 0 under "until-budget"
/// (the run would restart twice).
std::unique_ptr<Optimizer> make_optimizer(const DesignSpec& spec);

/// Runs a design: one gate (optimizer.hpp) counts the seeding and the search against
/// spec.run.budget. Throws Error for bad set-ups (unknown optimizer/option, options that do not
/// fit the problem, bad box, an initial point outside the box), always before the first
/// evaluation; an infeasible result or a failed optimizer is NOT an exception: success = false
/// with the reason (search.status says which), and the best point found is still verified.
DesignOutcome run_design(const Problem& problem, std::shared_ptr<const Loop> loop, const DesignSpec& spec);

/// The exact verification of `theta` as run_design verifies its winner: the formulation's Ms
/// target, scenario, horizon, derivative action and noise filter (so that any other design, e.g.
/// a published one in a bench summary, is judged by the same rules).
Verification verify_design(const Problem& problem, const Loop& loop, const DesignSpec& spec,
                           const Eigen::VectorXd& theta);

/// The gains of `theta` that lie on the box [lower, upper] (to 1e-9 of the box's width).
std::vector<GainAtBound> gains_at_bounds(const Eigen::VectorXd& theta, const Eigen::VectorXd& lower,
                                         const Eigen::VectorXd& upper, const std::vector<std::string>& names);
/// One line naming them and warning that the box may be limiting ("" when none).
std::string gains_at_bounds_text(const std::vector<GainAtBound>& at, const std::string& structure);

/// What the search and the exact verification disagreed on, in words (one line each): the gate's
/// exact re-checks that refused candidates the grid found feasible, and the pool candidates the
/// verification refused before the returned one. Empty when they agreed.
std::vector<std::string> search_verification_notes(const DesignOutcome& out);

/// Checks a verified design against its formulation's constraints (method.md section 5); returns
/// "" when met, else the reason.
std::string check_constraints(const Verification& v, const FormulationOptions& f);

}  // namespace receptune
