#pragma once
// The problem view an optimizer sees (pagmo's `problem`, stricter): a dimension, a finite box
// and fitness(x) -> {f, c_ineq <= 0, c_eq = 0}. Nothing control-specific appears here; the
// design formulations F1..F5 (formulation.hpp) implement it, tests and plugins use toy ones.
//
// Required: dimension(), bounds(), fitness(). Optional capabilities are queried explicitly and
// have safe defaults:
//   inequality_count() / equality_count()   sizes of c_ineq / c_eq (checked on every call);
//   penalised_fitness(f, v)                 the scalar of an infeasible point for optimizers that
//                                           take no constraints (default 1e6 (1 + v));
//   constraint_tolerance()                  a point is FEASIBLE when every c_ineq_i <= tol and
//                                           every |c_eq_j| <= tol (default 0: margins the
//                                           formulation needs are built into c itself);
//   target_value()                          a feasible f at or below it meets the problem's
//                                           own goal (default -inf: none); stop rules only;
//   batch_fitness(X)                        many points at once (default: one by one);
//   thread_safety() / clone()               whether fitness() may run on several threads;
//   has_model() / model()                   a smooth (C1) model of the same problem for
//                                           gradient solvers, with its own constraint layout;
//   has_analytic_gradient()                 true ONLY when model() returns exact derivatives
//                                           (never finite differences: the gate differentiates
//                                           when it is false, and counts every perturbation);
//   work()                                  cumulative cost counters (grid assessments,
//                                           simulations) for the cost record;
//   can_confirm() / confirm()               an exact re-check of a point fitness() only
//                                           approximates: the gate asks for it before it takes
//                                           a feasible point as its new best, and counts it.
// Optimizers never call an Objective directly: they go through the Tracker (optimizer.hpp),
// the one gate that counts, refuses past the budget and keeps the best.
#include <Eigen/Dense>
#include <limits>
#include <memory>
#include <vector>

namespace receptune {

/// Values at one point. f and every c must be finite for a computable point; the gate treats a
/// non-finite value as "not computable" (infeasible, ranked last), never as a number.
struct Fitness {
  double f = 0.0;
  Eigen::VectorXd c_ineq;  ///< c_i(x) <= tol when met (size inequality_count())
  Eigen::VectorXd c_eq;    ///< |c_j(x)| <= tol when met (size equality_count())
};

/// Derivatives of the smooth model (model()): grad_f (n), jac_ineq (m_ineq x n), jac_eq (m_eq x n).
struct ModelDerivatives {
  Eigen::VectorXd grad_f;
  Eigen::MatrixXd jac_ineq, jac_eq;
};

/// How fitness() may be called from threads (pagmo's thread_safety, plus cloning):
///   none    only from one thread at a time;
///   clone   clone() returns an independent copy (own work buffers): one copy per thread;
///   shared  fitness() may be called concurrently on the same object.
enum class ThreadSafety { none, clone, shared };

/// Cumulative work an objective has done (for the cost record; 0 where not applicable).
struct WorkCount {
  long assessments = 0;  ///< frequency-grid (Nyquist) assessments
  long simulations = 0;  ///< time-domain simulations
  long exact_analyses = 0;  ///< exact Nyquist analyses (re-checks, Objective::confirm)
};

class Objective {
 public:
  virtual ~Objective() = default;
  virtual int dimension() const = 0;
  virtual void bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const = 0;
  virtual int inequality_count() const { return 0; }
  virtual int equality_count() const { return 0; }
  virtual double constraint_tolerance() const { return 0.0; }
  /// A feasible f at or below this value meets the problem's own goal, which does not tell such
  /// values apart (the design formulations F1/F2: the tangency h <= tangency_tol / 100,
  /// DesignObjective::target_value); -inf (the default) when there is none; a finite number
  /// otherwise (NaN or +inf: the gate refuses the problem). The SDK's stop rules (sdk::improves)
  /// count reaching it as progress and a gain between two values at or below it as none, so a
  /// run that has met the goal is not kept going by gains the problem does not resolve. It
  /// changes no value and no ranking: the gate's best is still the lowest f.
  virtual double target_value() const { return -std::numeric_limits<double>::infinity(); }
  /// The one scalar for optimizers that cannot take constraints, given f and the total violation
  /// v (> 0) of an infeasible point. Default: kPenalty (1 + v) with kPenalty = 1e6 (any
  /// infeasible point above any feasible one with |f| < 1e6). A problem that knows its
  /// multipliers may offer an exact penalty, e.g. f + rho v.
  virtual double penalised_fitness(double f, double violation) const {
    (void)f;
    return 1e6 * (1.0 + violation);
  }
  /// Exact values at x (x has dimension() finite entries inside the box: the gate guarantees it).
  virtual void fitness(const Eigen::VectorXd& x, Fitness& out) = 0;
  /// Default: fitness() point by point. out is resized to X.size().
  virtual void batch_fitness(const std::vector<Eigen::VectorXd>& X, std::vector<Fitness>& out) {
    out.resize(X.size());
    for (std::size_t i = 0; i < X.size(); ++i) fitness(X[i], out[i]);
  }
  virtual ThreadSafety thread_safety() const { return ThreadSafety::none; }
  /// An independent copy for another thread (thread_safety() == clone); default none.
  virtual std::unique_ptr<Objective> clone() const { return nullptr; }

  // ---- optional smooth model for gradient solvers ----
  /// True when model() differs from fitness(); without it, the gate uses fitness() as the model.
  virtual bool has_model() const { return false; }
  virtual int model_inequality_count() const { return inequality_count(); }
  virtual int model_equality_count() const { return equality_count(); }
  virtual bool has_analytic_gradient() const { return false; }
  /// The model's values at x, and the exact fitness at the same x (the gate records the exact
  /// one: feasibility and the best-so-far never rest on the model). `derivatives` is non-null
  /// only when has_analytic_gradient(). Default: the exact fitness, no derivatives.
  virtual void model(const Eigen::VectorXd& x, Fitness& exact, Fitness& smooth, ModelDerivatives* derivatives) {
    fitness(x, exact);
    smooth = exact;
    (void)derivatives;
  }
  /// Relative forward-difference step the gate uses when it differentiates the model:
  /// h_k = step * max(1, |x_k|) (backwards when x_k + h_k leaves the box).
  virtual double finite_difference_step() const { return 1e-6; }
  virtual WorkCount work() const { return {}; }

  // ---- optional exact re-check ----
  /// True when fitness() approximates what an exact (more expensive) computation decides, and
  /// confirm() offers that computation.
  virtual bool can_confirm() const { return false; }
  /// The exact values at x, in the layout of fitness(); they must depend on x only. The gate
  /// uses it for a point fitness() found feasible that may become its best (optimizer.hpp), counts it
  /// (Cost::exact_checks) and ranks the point by these values instead. With threads and
  /// ThreadSafety::clone, it may call it on a clone from a worker thread, ahead of the commit,
  /// also for points that then turn out not to need it (optimizer.hpp).
  virtual void confirm(const Eigen::VectorXd& x, Fitness& out) { fitness(x, out); }
};

}  // namespace receptune
