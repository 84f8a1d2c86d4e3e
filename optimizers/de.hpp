#pragma once
// "de": differential evolution (NLopt ships none, so this one is ours).
//
// variant = rand1bin (Storn & Price 1997, DE/rand/1/bin): for every target x_i a mutant
//   v = x_r1 + F (x_r2 - x_r3) with r1, r2, r3 distinct and != i, then binomial crossover: each
//   component from v with probability CR (and component j_rand always), else from x_i.
// variant = jde (Brest, Greiner, Boskovic, Mernik & Zumer, IEEE TEC 2006, "Self-adapting control
//   parameters in differential evolution"): the same scheme, but every individual carries its own
//   F_i, CR_i (initially F, CR); before building its trial, with probability tau1
//   F_i' = F_lower + U(0,1) F_upper (so F in [0.1, 1.0) by default), with probability tau2
//   CR_i' = U(0,1); the trial uses F_i', CR_i', which survive only when the trial does.
// Box repair of a trial component outside [lower, upper]:
//   repair = bounce (default): between the base vector and the violated bound,
//     u = x_r1 + U(0,1) (bound - x_r1) (Price, Storn & Lampinen 2005, "bounce-back");
//   repair = midpoint: u = (x_i + bound) / 2 (Zhang & Sanderson's JADE).
// Selection: the trial replaces its target when it is not worse under Deb's feasibility rules
//   (sdk::deb_better); generational (the whole generation's trials are built from the old one).
// Population: `population` = 0 (default) means 10 * dimension clipped to [20, 100]. One
// evaluation per trial, population per generation (plus population for generation 0).
// Stops: budget / time limit (Tracker::done()); and, by default when the run's stop rules are on
// (RunOptions::stop_rules; the bench turns them off unless a suite asks), (a) no improvement of
// the best (feasible value, or violation while infeasible) by more than stall_tol (1 + |best|)
// in stall_generations = 30 generations (sdk::StallCounter; status stalled), (b) population
// collapse: every coordinate's range over the population <= collapse_tol = 1e-9 of the box
// width (status converged). An explicit stall_generations / collapse_tol (0: off) applies
// whatever the stop rules.
#include <receptune/sdk.hpp>

namespace receptune {

struct DeOptions {
  std::string variant = "rand1bin";  ///< rand1bin | jde
  long population = 0;               ///< 0: 10 * dimension clipped to [20, 100]
  double F = 0.5;                    ///< differential weight (rand1bin; jde's initial F_i)
  double CR = 0.9;                   ///< crossover rate (rand1bin; jde's initial CR_i)
  std::string repair = "bounce";     ///< bounce | midpoint
  double tau1 = 0.1;                 ///< jde: probability of resampling F_i
  double tau2 = 0.1;                 ///< jde: probability of resampling CR_i
  double F_lower = 0.1;              ///< jde: F_i' = F_lower + U(0,1) * F_upper
  double F_upper = 0.9;
  long stall_generations = -1;  ///< stall stop; -1: sdk::kDefaultStallGenerations when stop rules are on; 0: off
  double stall_tol = 1e-9;      ///< relative improvement that counts for the stall stop
  double collapse_tol = -1.0;   ///< collapse stop; -1: sdk::kDefaultCollapseTol when stop rules are on; 0: off

  /// Binds every field to its key and accepted range.
  void describe(sdk::OptionTable& table);
  /// Population actually used for a problem of this dimension.
  int population_for(int dimension) const;
  /// Cross-field checks: jDE's F range F_lower + F_upper within (0, 2]; throws Error.
  void validate() const;
};

class DifferentialEvolution : public sdk::TabledOptimizer<DeOptions> {
 public:
  std::string name() const override { return "de"; }
  void validate(const Objective&) const override { options_.validate(); }
  std::string description() const override;
  /// Ranks by fitness and better() only (optimizer.hpp).
  bool uses_infeasible_objective() const override { return false; }
  OptimizationResult minimize(Tracker& tracker) override;
};

}  // namespace receptune
