#pragma once
// "nlopt": any NLopt algorithm by name (NLopt 2.7, Steven G. Johnson, "The NLopt
// nonlinear-optimization package"), behind the Tracker like every optimizer here.
//
// algorithm: an NLopt name without the NLOPT_ prefix, e.g. GN_ISRES (default), GN_ESCH,
//   GN_CRS2_LM, GN_DIRECT_L, GN_ORIG_DIRECT, G_MLSL_LDS, GN_AGS, LN_COBYLA, LN_BOBYQA, LN_SBPLX,
//   LN_NELDERMEAD, LD_SLSQP, LD_MMA, LD_CCSAQ, LD_LBFGS, AUGLAG, ...
// local_algorithm: the subsidiary solver of G_MLSL*, GN_MLSL*, GD_MLSL* and the AUGLAG family;
//   "auto" (default): LD_SLSQP when the objective has exact gradients, else LN_BOBYQA; except
//   that MLSL on a constrained formulation (which MLSL can only see penalised) gets LN_SBPLX,
//   which copes with the kink of the penalty (see auto_local in the .cpp for the measurements).
// constraints (how the formulation's c(x) <= 0 reaches NLopt):
//   native  - nlopt_add_inequality_mconstraint on evaluate_constrained() (ISRES, COBYLA, SLSQP,
//             MMA, CCSAQ, ORIG_DIRECT(_L), AGS, AUGLAG*). NLopt itself says which algorithms
//             accept constraints (it refuses the others), so no table is kept here.
//   penalty - algorithms without constraint support: derivative-free ones minimise the
//             formulation's penalised fitness (Tracker::evaluate(x).fitness); gradient-based ones
//             minimise f + penalty * sum max(0, c_i)^2 with its exact gradient (C1, so L-BFGS and
//             SLSQP behave). Its minimiser violates the active constraints by about
//             lambda / (2 penalty |grad c|^2), and the Tracker keeps the best FEASIBLE point, so
//             the result is the last feasible iterate before the crossing: a large penalty
//             (default 1e6) keeps that close; prefer a native or derivative-free method.
//   auto    - (default) native when NLopt accepts it, else penalty.
//   With no constraints in the formulation both are the same: f (gradient-based: with grad f from
//   evaluate_constrained) or the fitness (derivative-free).
// Gradient-based algorithms (LD_*, GD_*, or a gradient-based local_algorithm) get the model's
//   gradient from the gate (Tracker::evaluate_model): analytic when the problem has one, else
//   forward differences the gate counts (1 + dimension evaluations per gradient point).
// Starts: local algorithms (L*, and AUGLAG with a local solver) start from the first
//   RunOptions::initial_population point (else the box centre) and, while the budget lasts and
//   `restarts` allows, again from the next initial points, then from uniform random points of
//   the box (seeded). Global algorithms run once with the whole budget, from the same first point.
// Default stop rules (RunOptions::stop_rules, on for design, off in the bench unless a suite asks):
//   local algorithms stop after stall_starts = 5 successive starts that found no better point
//   (the first seeded start that finds none ends the seeded starts: sdk::Restarts);
//   global ones when the gate's best has not improved in stall_evaluations (30 generations of
//   the population) evaluations; both end with status stalled.
// Budget: the callbacks call nlopt_force_stop as soon as Tracker::done(), so the budget and the
//   time limit are never exceeded. NLopt asks for f and for c(x) in separate callbacks at the
//   same x, and some algorithms (DIRECT_L, ESCH) ask again for the point they just had: the last
//   point is cached, so each distinct point costs exactly one evaluation whichever callback comes
//   first. NLopt's own maxeval (which counts the repeats) is set to 10 x Tracker::remaining().
// Seeds and threads: the run calls nlopt_srand(seed) before each start. NLopt's generator lives in
//   thread-local storage in the usual builds (Debian's included), so runs in different threads do
//   not disturb each other; on the first run we check that at run time (a tiny probe with two
//   threads), and if the generator turns out to be process-global, every NLopt run is serialised
//   by one mutex so that a seed still gives the same result (at the price of no parallelism for
//   NLopt runs in `receptune bench`).
#include <map>
#include <string>

#include <receptune/sdk.hpp>

namespace receptune {

struct NloptOptions {
  std::string algorithm = "GN_ISRES";
  std::string local_algorithm = "auto";  ///< auto | any NLopt name
  std::string constraints = "auto";      ///< auto | native | penalty
  long restarts = -1;                    ///< extra starts of local algorithms; -1: while budget lasts
  /// Local algorithms: stop after this many successive starts without a better point (status
  /// stalled); -1: sdk::kDefaultStallStarts = 5 when the run's stop rules are on, else off; 0: off.
  long stall_starts = -1;
  /// Global algorithms: stop when the gate's best has not improved (relative 1e-9) in this many
  /// evaluations (status stalled); -1: 30 x the population (20 (n + 1), ISRES's default, when
  /// population = 0) when the run's stop rules are on, else off; 0: off.
  long stall_evaluations = -1;
  long population = 0;                   ///< ISRES/ESCH/CRS2/MLSL population; 0: NLopt's default
  // Stopping tolerances of local searches (L*, AUGLAG*, and MLSL's local solver); NLopt's global
  // methods stop on the budget only (an ftol / xtol stop ends CRS2 or DIRECT far too early).
  double xtol_rel = 1e-8;                ///< relative step tolerance (0 disables)
  double ftol_rel = 1e-12;               ///< relative objective tolerance (0 disables)
  double ftol_abs = 0.0;                 ///< absolute objective tolerance (0 disables)
  double constraint_tol = 0.0;           ///< NLopt's tolerance on c_i(x) <= 0 (native)
  double penalty = 1e6;                  ///< weight of the quadratic penalty (gradient, penalty)

  /// Binds every field to its key and accepted range (set_option() and options() use it).
  void describe(sdk::OptionTable& table);
};

class NloptOptimizer : public sdk::TabledOptimizer<NloptOptions> {
 public:
  std::string name() const override { return "nlopt"; }
  std::string description() const override;
  void set_option(const std::string& key, const std::string& value) override;
  std::map<std::string, std::string> options() const override;
  void validate(const Objective& problem) const override;
  OptimizationResult minimize(Tracker& tracker) override;
  bool uses_gradients() const override;
  bool uses_constraints() const override { return options_.constraints != "penalty"; }

  /// How the constraints of `objective` would be handled by the current algorithm: "native",
  /// "penalty" or "none" (the objective has no constraints). Throws Error as minimize() would
  /// (unknown algorithm, `constraints = native` on an algorithm that refuses constraints).
  std::string constraint_handling(const Objective& objective) const;

  /// True when NLopt's random generator is per thread (see the header comment); probed once.
  static bool rng_is_thread_local();
};

}  // namespace receptune
