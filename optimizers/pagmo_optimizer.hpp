#pragma once
// "pagmo": the population-based algorithms of pagmo2 (Biscani & Izzo, JOSS 5(53) 2020; Debian's
// libpagmo-dev 2.18), as established baselines for our own ga / pso / de under the same budget
// and the same evaluation count. Registered only when built with pagmo
// (RECEPTUNE_HAVE_PAGMO).
//
// algorithm: sga | pso | pso_gen | de | sade | de1220 | cmaes | xnes | gaco (pagmo's defaults
//   except: cmaes/xnes force_bounds = true, so every sample lies in the box; the option keys
//   below). The formulation is seen as a single-objective box-constrained problem whose fitness
//   is the penalised Tracker::evaluate(x).fitness (pagmo's own constraint handling is not used).
// Budget: the initial population costs `population` evaluations (RunOptions::initial_population
//   first, then uniform points drawn by pagmo from the seed), then generations =
//   ceil((budget - population) / population), each generation costing `population` evaluations
//   for every algorithm here (so the last one is cut short when the budget is not a multiple). The Tracker is the truth: once Tracker::done() (budget or time limit),
//   the bridge's fitness() throws a private exception that ends evolve() at once, so neither the
//   budget nor the time limit is ever exceeded whatever pagmo's own count says.
// Default stop rule (RunOptions::stop_rules; off in the bench unless a suite asks): a run also
//   ends (status stalled) when the gate's best has not improved in stall_generations = 30
//   generations' worth of evaluations (checked by the bridge after every evaluation or batch),
//   for every algorithm, besides pagmo's own ftol / xtol of de, sade, de1220, cmaes and xnes.
// Restarts: an algorithm that stops by its own tolerances (de, sade, de1220, cmaes, xnes: ftol /
//   xtol) leaves budget unused; with `restarts` > 0 (or -1: while the budget lasts) it starts
//   again from a new random population (seed + restart). Default 0: pagmo's algorithm as it is.
// Threads and determinism: the initial population of every algorithm, and every generation of
//   gaco and pso_gen (pagmo's algorithms that take a batch evaluator: member_bfe), go to the
//   gate as one batch (Tracker::evaluate_batch: computed on RunOptions::threads threads,
//   committed in order, so the run is the same for any thread count). sga, pso, de, sade, de1220,
//   cmaes and xnes evaluate inside pagmo one point at a time (pagmo offers them no batch
//   evaluator), in the calling thread. The bridge declares thread_safety::none, so pagmo itself
//   never calls the gate concurrently (no TBB); the seed (folded to 32 bits) is given to both the
//   population and the algorithm, so a seed gives the same result.
#include <string>

#include <receptune/sdk.hpp>

namespace receptune {

struct PagmoOptions {
  std::string algorithm = "sade";
  long population = 40;
  long restarts = 0;        ///< extra runs after a convergence stop; -1: while budget lasts
  /// Stop a run when the gate's best has not improved (relative 1e-9) in this many generations'
  /// worth of evaluations (x population; status stalled); -1: 30 when the run's stop rules are
  /// on, else off; 0: off.
  long stall_generations = -1;
  double ftol = 1e-6;       ///< de, sade, de1220, cmaes, xnes stopping tolerance (pagmo's default)
  double xtol = 1e-6;       ///< idem
  long variant = 0;         ///< de (1..10), sade (1..18), pso / pso_gen (1..6); 0: pagmo's default
  double F = 0.8;           ///< de
  double CR = 0.9;          ///< de
  double cr = 0.9;          ///< sga crossover probability
  double m = 0.02;          ///< sga mutation probability
  double omega = 0.7298;    ///< pso / pso_gen inertia (variant 5: constriction factor)
  double sigma0 = 0.5;      ///< cmaes initial step (fraction of the box)

  /// Binds every field to its key and accepted range (set_option() and options() use it).
  void describe(sdk::OptionTable& table);
  /// Cross-field checks (variant against algorithm); throws Error.
  void validate() const;
};

class PagmoOptimizer : public sdk::TabledOptimizer<PagmoOptions> {
 public:
  std::string name() const override { return "pagmo"; }
  std::string description() const override;
  /// Sees the penalised fitness only (optimizer.hpp).
  bool uses_infeasible_objective() const override { return false; }
  void validate(const Objective&) const override { options_.validate(); }
  OptimizationResult minimize(Tracker& tracker) override;

};

}  // namespace receptune
