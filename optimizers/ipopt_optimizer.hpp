#pragma once
// "ipopt": the interior-point solver Ipopt (Waechter & Biegler, Math. Prog. 106, 2006; Debian's
// coinor-libipopt 3.11 with MUMPS) on the smooth form of a formulation:
//
//   minimise f(x)  subject to  c_i(x) <= 0 (Ipopt's g(x) in [-inf, -constraint_margin]),
//                              lower <= x <= upper (the Tracker's box),
//
// with f, c and their first derivatives from the problem's smooth model through the gate
// (Tracker::evaluate_model: analytic when the problem has them, else forward differences that
// the gate counts), and a limited-memory (L-BFGS) Hessian of the Lagrangian, so no
// second derivatives are needed (method.md section 5: F5 with the Ms circle sampled on the grid,
// |1 + L(jw_i)|^2 >= 1/Ms^2, is smooth in the gains because L is linear in them).
//
// Multi-start: from every RunOptions::initial_population point (the framework's detuned or
// metaheuristic seeds), then from uniform random points of the box drawn from the seed, while the
// budget lasts and `restarts` allows, and (default stop rule, RunOptions::stop_rules) until
// stall_starts = 5 successive starts found no better point (status stalled; with that rule, the
// first seeded start that finds no better point ends the seeded starts). Each start ends by
// Ipopt's own convergence test (tol, max_iter) or (default stop rule) the progress rule: a start
// whose feasible iterates lowered the objective by less than 1 % of its value over the last
// stall_iterations = 50 iterations ends (a crawl along a kink of the sampled min|1+L|: on
// mass_spring_1dof RD F2 a third of the starts used all 500 iterations for a few per cent).
// One IpoptApplication per thread serves every
// quiet run of that thread (options set again per run); within a run the later starts reuse the
// first start's algorithm objects and MUMPS instance (ReOptimizeTNLP: same NLP structure, new
// start point, cold multipliers: a start from another point has no multipliers to warm-start
// from). The Tracker keeps the best point
// seen over all starts (feasible first), so an Ipopt run that ends at a local or infeasible point
// costs budget but cannot spoil the result.
// Evaluation counting: Ipopt asks for f, grad f, g and the Jacobian in separate calls; the last
// point is cached, so each distinct point costs one Tracker evaluation.
// Budget: when Tracker::done() the eval_* callbacks return false and intermediate_callback stops
// Ipopt at the next iteration (User_Requested_Stop), so the budget is never exceeded.
// Linear algebra: Ipopt solves each Newton system with MUMPS, whose every call costs a fixed
// ~40 us here (MUMPS 5.5 sizes its whole structure for a "save" at the end of each call) against
// microseconds of arithmetic for a KKT system of a few gains; the defaults therefore minimise the
// calls: the L-BFGS update enters the augmented system as extra rows (limited_memory_aug_solver
// extended: one solve per right-hand side instead of one per update column and factorisation)
// and no refinement step is forced (min_refinement_steps 0: Ipopt still refines when the
// residual asks for it). Same steps up to rounding. The adaptive barrier parameter comes from
// LOQO's rule (mu_oracle loqo) instead of Ipopt's quality function, which costs an extra solve
// and ~8 evaluations of the quality function per iteration, each timed by Ipopt 3.11 with four
// getrusage system calls (that rule changes the iterates: docs/optimizers.md has the figures).
// Options (defaults in IpoptOptions): tol, max_iter (per start), restarts, mu_strategy
// (monotone | adaptive), mu_oracle, limited_memory_max_history, limited_memory_aug_solver,
// min_refinement_steps, print_level (0..12, 0 = quiet; the banner is always suppressed),
// constraint_margin, derivative_test (none | first-order: Ipopt's finite-difference check of the
// gradients at the first start; the number of errors it reports is appended to the stop reason,
// and derivative_test_tol sets its relative tolerance).
// Threads: Ipopt 3.11 with the sequential MUMPS is not safe to run in parallel, so every Ipopt run
// in the process holds one mutex (other optimizers still run in parallel in `receptune bench`).
// Deterministic for a seed: Ipopt and MUMPS are deterministic, the start points are seeded.
#include <string>

#include <receptune/sdk.hpp>

namespace receptune {

/// Default window of the progress rule (IpoptOptions::stall_iterations).
constexpr long kDefaultStallIterations = 50;

struct IpoptOptions {
  double tol = 1e-8;                  ///< Ipopt's relative convergence tolerance
  long max_iter = 500;                ///< iterations per start
  long restarts = -1;                 ///< extra starts; -1: while the budget lasts
  /// Stop after this many successive starts without a better point (status stalled); -1: 5
  /// (sdk::kDefaultStallStarts) when the run's stop rules are on, else off; 0: off.
  long stall_starts = -1;
  /// End a start whose feasible iterates lowered the objective by less than 1 % of its value
  /// over this many iterations; -1: kDefaultStallIterations when the run's stop rules are on,
  /// else off; 0: off.
  long stall_iterations = -1;
  /// monotone | adaptive; adaptive (with the quality-function oracle) used 6-8 % fewer
  /// evaluations than Ipopt's default monotone on two_dof_tau05 (PID F5), mass_spring_1dof and
  /// three_dof_tau07 (RE F1), 5 starts each; with loqo, monotone lost up to 0.34 % in the verified
  /// values of the papers' ipopt cells (docs/optimizers.md).
  std::string mu_strategy = "adaptive";
  /// Ipopt's oracle for the barrier parameter of the adaptive strategy: loqo (LOQO's centrality
  /// rule, from the current complementarity alone) | probing (Mehrotra's, one extra solve) |
  /// quality-function (Ipopt's default: one extra solve and a golden-section search per
  /// iteration); the same verified quality on the papers' cells, docs/optimizers.md.
  std::string mu_oracle = "loqo";
  /// Pairs (s, y) kept by the L-BFGS Hessian (Ipopt's default 6).
  long limited_memory_max_history = 6;
  /// How Ipopt solves the Newton system with the L-BFGS Hessian: extended (the low-rank update
  /// as extra rows of the augmented system, one sparse solve per right-hand side) |
  /// sherman-morrison (Ipopt's default: one sparse solve per column of the update at every
  /// factorisation, then per right-hand side); the same step up to rounding (docs/optimizers.md).
  std::string limited_memory_aug_solver = "extended";
  /// Iterative-refinement steps Ipopt always takes on a Newton step (Ipopt's default 1); more
  /// follow whenever the residual is above Ipopt's residual_ratio_max.
  long min_refinement_steps = 0;
  long print_level = 0;               ///< Ipopt's console output, 0..12
  double constraint_margin = 0.0;     ///< asks c_i(x) <= -margin (a feasibility cushion)
  std::string derivative_test = "none";  ///< none | first-order
  double derivative_test_tol = 1e-4;  ///< relative error that the checker reports

  /// Binds every field to its key and accepted range (set_option() and options() use it).
  void describe(sdk::OptionTable& table);
};

class IpoptOptimizer : public sdk::TabledOptimizer<IpoptOptions> {
 public:
  std::string name() const override { return "ipopt"; }
  std::string description() const override;
  void validate(const Objective& problem) const override;
  OptimizationResult minimize(Tracker& tracker) override;
  bool uses_gradients() const override { return true; }
  bool uses_constraints() const override { return true; }

  /// Errors reported by Ipopt's derivative checker in the last run (-1: the checker did not run).
  int derivative_errors() const { return derivative_errors_; }

 private:
  int derivative_errors_ = -1;
};

}  // namespace receptune
