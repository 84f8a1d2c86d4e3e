#pragma once
// "ga": the genetic algorithm of the PID/IAE paper and its thesis (method.md section 5, F3/F4),
// written, like every built-in optimizer, on the installed optimizer SDK (receptune/sdk.hpp:
// portable random numbers, option table, starting points, batches).
//
// The GA, generation by generation:
//   generation 0: the framework's detuned seeds (RunOptions::initial_population, method.md
//     section 5) followed by points drawn uniformly in the box, `population` in all;
//   generation g >= 1: the `elite_count` best individuals survive unchanged (not re-evaluated:
//     the objective is deterministic), the other population - elite_count are children: two
//     parents by tournament (or linear-rank) selection, BLX-alpha (or whole-arithmetic) crossover
//     with probability crossover_rate (else a copy of the first parent), then gaussian mutation
//     of each gene with probability mutation_rate, sigma_j = mutation_scale * (upper_j - lower_j)
//     * mutation_decay^g (independent of the budget: the F3 run is 20 generations whatever
//     the budget), clipped into the box.
//   So generation g has used population + g * (population - elite_count) evaluations.
//
// Ranking: the gate's one rule (optimizer.hpp: feasible first, then lower violation, then lower
//   f). For F3 (formulation.hpp: c = [instability, h - eps]) this is the papers' lexicographic
//   order: stable before unstable, then h with every h <= eps equal, then the IAE.
//
// Stopping rules, checked after every generation (the first that holds ends the run):
//   (a) option feasible_stop = on (the F3 GA's rule, off by default): the best is feasible and
//       at least min_generations generations ran;
//   (b) the sample variance (n - 1) of the best's fitness over the last variance_window
//       generations (generation 0 included) is below variance_tol (the thesis' rule), the best
//       is feasible and at least min_generations generations ran (a population stagnating
//       among infeasible candidates has not converged to a design);
//   (c) the evaluation budget or the time limit (the gate refuses past them; a generation may
//       be cut short).
// The returned design is the gate's best, as for every optimizer.
#include <string>

#include <receptune/sdk.hpp>

namespace receptune {


/// The GA's hyperparameters, defaults as the papers' GA (population 100, >= 20 generations,
/// h <= 1e-5, variance of the last 10 bests < 1e-7); elite_count 5 and crossover_rate 0.8 are
/// MATLAB ga's defaults (5 % elites, crossover fraction 0.8), which the thesis used.
struct GaOptions {
  long population = 100;
  long elite_count = 5;
  std::string selection = "tournament";  ///< tournament | rank (linear ranking)
  long tournament_size = 2;
  double rank_pressure = 1.8;            ///< linear ranking: expected copies of the best, in [1, 2]
  std::string crossover = "blx";         ///< blx (BLX-alpha) | arithmetic (whole arithmetic)
  double crossover_rate = 0.8;
  double blx_alpha = 0.5;
  double mutation_rate = 0.2;            ///< per-gene probability of a gaussian mutation
  double mutation_scale = 0.1;           ///< initial sigma as a fraction of the box width
  double mutation_decay = 0.97;          ///< sigma is multiplied by this every generation
  std::string feasible_stop = "off";     ///< on | off: stop (a)
  long min_generations = 20;             ///< stop (a)
  long variance_window = 10;             ///< stop (b): generations in the window (>= 2)
  double variance_tol = 1e-7;            ///< stop (b); 0 disables it

  /// Binds every field to its key and accepted range.
  void describe(sdk::OptionTable& table);
  /// Cross-field checks (elite_count < population, tournament_size <= population); throws Error.
  void validate() const;
};

class GeneticAlgorithm : public sdk::TabledOptimizer<GaOptions> {
 public:
  std::string name() const override { return "ga"; }
  std::string description() const override;
  /// Ranks by fitness and better() only (optimizer.hpp).
  bool uses_infeasible_objective() const override { return false; }
  void validate(const Objective&) const override { options_.validate(); }
  OptimizationResult minimize(Tracker& tracker) override;
};

}  // namespace receptune
