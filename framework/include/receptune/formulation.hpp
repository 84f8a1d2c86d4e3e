#pragma once
// The design formulations F1..F5 of method.md section 5 as an Objective (objective.hpp) that any
// optimizer plugin can search. Every evaluation uses the precomputed regressor grid (LoopGrid)
// for the frequency-domain part and a reusable Simulator for the time-domain indices.
//
//   h(theta) = (min_w |1 + L(jw)| - 1/Ms)^2                       (tangency)
//   F1: objective h;         constraint: every real-axis crossing Re L >= -1 + 1/Ms
//   F2: objective h + (x_left - (-1 + 1/Ms))^2 (leftmost crossing on the circle); F1's constraint
//   F3: objective J (IAE);   constraint: h <= tangency_tol (1e-5)
//   F4: objective alpha h + (1 - alpha) J
//   F5: objective J in {iae, ise, itae, itse, tangency}; constraint min|1 + L| >= 1/Ms
// All: stability (N = -P, plus |L(j inf)| < 1 for neutral structures) is a hard constraint.
//
// Penalised fitness (Evaluation::fitness, for metaheuristics), always finite:
//   feasible:              the objective
//   stable, infeasible:    1e6 * (1 + violation)
//   unstable:              1e9 * (1 + |Z|) + 1e6 * (winding residual)   (Z = P - N_ccw)
// so that any feasible design beats any infeasible one, and any stable one any unstable one.
//
// Smooth form (evaluate_constrained, for NLopt/Ipopt): the minimum distance is replaced by the
// soft-min  d_s = -1/rho log sum_i exp(-rho (d_i - d_min)) + d_min <= d_min  (so the smooth
// constraint is conservative), with exact gradients through the regressor:
//   d_i = |1 + phi_i^T theta|,   grad d_i = Re(conj(1 + L_i) phi_i) / d_i.
// Constraints c(theta) <= 0: c_1 = 1/Ms - d_s (F5; for F1..F4 it keeps the curve outside the disc
// the tangency objective aims at), and for neutral structures c_2 = |L(j inf)| - (1 - 1/Ms).
// Time-domain objectives get forward-difference gradients (p extra simulations; documented cost).
#include <memory>
#include <optional>
#include <string>

#include <receptune/loop_grid.hpp>
#include <receptune/objective.hpp>
#include <receptune/problem.hpp>
#include <receptune/simulation.hpp>

namespace receptune {

enum class FormulationKind { F1, F2, F3, F4, F5 };
enum class PerformanceIndex { IAE, ISE, ITAE, ITSE, Tangency };

FormulationKind formulation_from_string(const std::string& s);  ///< "F1".."F5" (case-insensitive)
PerformanceIndex index_from_string(const std::string& s);      ///< iae|ise|itae|itse|tangency
std::string to_string(FormulationKind f);
std::string to_string(PerformanceIndex i);

struct FormulationOptions {
  FormulationKind kind = FormulationKind::F5;
  PerformanceIndex objective = PerformanceIndex::IAE;  ///< F5's J (F3/F4 use IAE unless changed)
  double ms = 2.0;                  ///< target Ms
  double tangency_tol = 1e-5;       ///< F3's eps
  double alpha = 0.5;               ///< F4's weight
  /// F5 keeps min|1+L| >= (1/Ms)(1 + ms_safety) on the search grid, so that the exact
  /// verification on a denser grid still meets the target.
  double ms_safety = 2e-4;
  double softmin_rho = 400.0;       ///< sharpness of the smooth minimum (per unit distance)
  SimulationOptions simulation;     ///< scenario, horizon, derivative on measurement/error
  LoopGridOptions grid;             ///< thresholds; the box is filled in by the objective
  /// Throws Error naming the defect (Ms <= 1, alpha outside [0,1], ...).
  void validate() const;
};

class DesignObjective final : public Objective {
 public:
  /// `lower`/`upper`: the search box. Throws Error for a non-linear controller (no regressor)
  /// or an inconsistent box.
  DesignObjective(std::shared_ptr<const Loop> loop, FormulationOptions options, Eigen::VectorXd lower,
                  Eigen::VectorXd upper);
  /// Shares the (immutable) grid with `other`; fresh work buffers. One objective per thread.
  DesignObjective(const DesignObjective& other);

  int dimension() const override { return static_cast<int>(lower_.size()); }
  void bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    lower = lower_;
    upper = upper_;
  }
  Evaluation evaluate(const Eigen::VectorXd& x) override;
  int constraint_count() const override;
  bool has_gradient() const override { return true; }
  void evaluate_constrained(const Eigen::VectorXd& x, double& f, Eigen::VectorXd* grad_f, Eigen::VectorXd& c,
                            Eigen::MatrixXd* jac) override;
  Evaluation last_evaluation() const override { return last_; }
  bool tangency_constrained() const override { return o_.kind == FormulationKind::F3; }

  const FormulationOptions& options() const { return o_; }
  const LoopGrid& grid() const { return *grid_; }
  const Loop& loop() const { return *loop_; }
  /// Fast frequency-domain assessment only (seeding, tests).
  GridAssessment assess(const Eigen::VectorXd& x);
  /// True when the formulation needs a simulation per evaluation.
  bool needs_simulation() const;

 private:
  double time_index(const Eigen::VectorXd& x);
  double smooth_distance(const Eigen::VectorXd& x, Eigen::VectorXd* grad);
  std::shared_ptr<const Loop> loop_;
  FormulationOptions o_;
  Eigen::VectorXd lower_, upper_;
  std::shared_ptr<const LoopGrid> grid_;
  LoopGrid::Workspace ws_;
  std::unique_ptr<Simulator> sim_;
  Evaluation last_;
};

/// Initial population by detuning (method.md section 5): from theta0, shrink by `shrink` until
/// stable on the grid (at most 60 times), then alpha_k * theta for alpha_k spread over (0, 1];
/// completed by stable points of a low-discrepancy sample of the box (open-loop unstable plants,
/// where zero gain is not stabilising). Returns at most `count` points; `evaluations` counts
/// the grid assessments used.
std::vector<Eigen::VectorXd> detuned_population(DesignObjective& objective, const Eigen::VectorXd& theta0,
                                                int count, long& evaluations, double shrink = 0.7);

}  // namespace receptune
