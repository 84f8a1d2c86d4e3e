#pragma once
// "pso": particle swarm optimisation with Clerc & Kennedy's constriction coefficient (IEEE TEC
// 2002, "The particle swarm - explosion, stability, and convergence"; type 1'' constriction):
//
//   v <- chi * (v + c1 r1 .* (p_i - x) + c2 r2 .* (g_i - x)),   x <- x + v,
//   chi = 2 / |2 - phi - sqrt(phi^2 - 4 phi)|, phi = c1 + c2 = 4.1  ->  chi = 0.7298,
//
// r1, r2 uniform in [0, 1) per component; p_i the particle's personal best, g_i the best of its
// neighbourhood: the whole swarm (topology = gbest) or the ring i-k..i+k (topology = lbest,
// k = neighbours), which keeps diversity longer on multimodal landscapes. Velocities are clamped
// to vmax_fraction * (upper - lower) per component (Eberhart & Shi 2000 recommend Vmax = Xmax
// with constriction; 0 disables clamping). A particle leaving the box is put back on the bound
// and that velocity component is zeroed ("absorbing walls"). Initial velocities (U(lower, upper)
// - x) / 2 as in SPSO 2007. Personal and neighbourhood bests follow Deb's feasibility rules
// (sdk::deb_better), a new position replacing the personal best when it is not worse.
// The swarm moves synchronously: all particles move, then all are evaluated, then the bests are
// updated; every position evaluated counts one evaluation, swarm_size per iteration.
// Stops: budget / time limit (Tracker::done()); and, by default when the run's stop rules are on
// (RunOptions::stop_rules; the bench turns them off unless a suite asks), (a) no improvement of
// the swarm's best (feasible value, or violation while infeasible) by more than stall_tol
// (1 + |best|) in stall_generations = 30 iterations (status stalled), (b) swarm collapse: every
// coordinate's range over the personal bests <= collapse_tol = 1e-9 of the box width (status
// converged). An explicit stall_generations / collapse_tol (0: off) applies whatever the stop
// rules.
#include <receptune/sdk.hpp>

namespace receptune {

struct PsoOptions {
  long swarm_size = 40;
  std::string topology = "gbest";  ///< gbest | lbest (ring)
  long neighbours = 1;             ///< lbest: particles on each side in the ring
  double chi = 0.7298;             ///< constriction coefficient (Clerc-Kennedy, phi = 4.1)
  double c1 = 2.05;                ///< cognitive acceleration
  double c2 = 2.05;                ///< social acceleration
  double vmax_fraction = 0.5;      ///< velocity clamp as a fraction of the box width; 0: none
  long stall_generations = -1;  ///< stall stop; -1: sdk::kDefaultStallGenerations when stop rules are on; 0: off
  double stall_tol = 1e-9;      ///< relative improvement that counts for the stall stop
  double collapse_tol = -1.0;   ///< collapse stop; -1: sdk::kDefaultCollapseTol when stop rules are on; 0: off

  /// Binds every field to its key and accepted range.
  void describe(sdk::OptionTable& table);
  /// Cross-field checks (ring neighbourhood fits in the swarm); throws Error.
  void validate() const;
};

class ParticleSwarm : public sdk::TabledOptimizer<PsoOptions> {
 public:
  std::string name() const override { return "pso"; }
  std::string description() const override;
  /// Ranks by fitness and better() only (optimizer.hpp).
  bool uses_infeasible_objective() const override { return false; }
  void validate(const Objective&) const override { options_.validate(); }
  OptimizationResult minimize(Tracker& tracker) override;
};

}  // namespace receptune
