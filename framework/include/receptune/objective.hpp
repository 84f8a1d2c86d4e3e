#pragma once
// What an optimizer sees of a design problem (pagmo-style: only dimension(), bounds() and
// evaluate() are required; the rest are optional capabilities with safe defaults, queried with
// has_*()). The design formulations F1..F5 (formulation.hpp) implement it; tests use toy ones.
#include <Eigen/Dense>
#include <limits>

namespace receptune {

/// One candidate's evaluation. Every field is finite (unstable or failed candidates get large,
/// documented penalties, never NaN or inf).
struct Evaluation {
  double fitness = std::numeric_limits<double>::max();  ///< penalised scalar, lower is better
  bool stable = false;        ///< Nyquist verdict on the search grid
  double tangency = 0.0;      ///< h = (min|1+L| - 1/Ms)^2 (method.md section 5)
  double objective = 0.0;     ///< the formulation's objective J (IAE, ..., or h)
  double violation = 0.0;     ///< total constraint violation, 0 when every constraint holds
  bool feasible() const { return stable && violation <= 0.0; }
};

class Objective {
 public:
  virtual ~Objective() = default;
  virtual int dimension() const = 0;
  virtual void bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const = 0;
  /// Penalised evaluation (metaheuristics rank on `fitness`, the GA lexicographically).
  virtual Evaluation evaluate(const Eigen::VectorXd& x) = 0;

  // ---- optional: explicit constraints for constrained solvers (NLopt, Ipopt) ----
  /// Number of inequality constraints c_i(x) <= 0 (0: none).
  virtual int constraint_count() const { return 0; }
  virtual bool has_constraints() const { return constraint_count() > 0; }
  /// True when evaluate_constrained() can return exact gradients.
  virtual bool has_gradient() const { return false; }
  /// Smooth objective f and constraints c (size constraint_count()); gradients when the pointers
  /// are non-null and has_gradient() (grad_f: dimension(); jac: constraint_count() x dimension()).
  /// Default: f = evaluate(x).fitness, no constraints.
  virtual void evaluate_constrained(const Eigen::VectorXd& x, double& f, Eigen::VectorXd* grad_f,
                                    Eigen::VectorXd& c, Eigen::MatrixXd* jac) {
    f = evaluate(x).fitness;
    c.resize(0);
    if (grad_f) grad_f->setZero(x.size());
    if (jac) jac->resize(0, x.size());
  }
  /// True for formulations whose constraint is the tangency h <= tol (F3): the papers' GA ranks
  /// those lexicographically (stable, h <= tol, objective); others are ranked by feasibility.
  virtual bool tangency_constrained() const { return false; }
  /// The full Evaluation of the last point given to evaluate_constrained (for best-so-far tracking).
  virtual Evaluation last_evaluation() const { return Evaluation{}; }
};

}  // namespace receptune
