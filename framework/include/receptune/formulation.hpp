#pragma once
// The design formulations F1..F5 of method.md section 5 as an Objective (objective.hpp) that any
// optimizer plugin can search. Every evaluation uses the precomputed regressor grid (LoopGrid)
// for the frequency-domain part and a reusable Simulator for the time-domain indices.
//
//   h(theta) = (min_w |1 + L(jw)| - 1/Ms)^2                       (tangency)
//   F1: objective h;         constraint: the real-axis rule (rule_crossing below): P = 0 every
//       crossing Re L >= -1 + 1/Ms; P > 0 every crossing outside the Ms disc, |Re L + 1| >= 1/Ms
//   F2: objective h + off^2, off = the rule's crossing's distance from the circle
//       (real_axis_offset); constraints: F1's and off^2 <= tangency_tol (kept to |off| <=
//       0.9 sqrt(tangency_tol) on the grid), which check_constraints verifies exactly
//   F3: objective J (IAE);   constraint: h <= tangency_tol (1e-5)
//   F4: objective alpha h + (1 - alpha) J
//   F5: objective J in {iae, ise, itae, itse, tangency}; constraint min|1 + L| >= 1/Ms
// All: stability (N = -P, plus |L(j inf)| < 1 for neutral structures) is a hard constraint.
// Measured plants (strictly proper structures): |L| <= 0.1 at the top of the band (else the
// verification gives no verdict) adds (|L_top| - 0.1) / 0.1 to the violation; a box in which no
// candidate meets it is refused by the constructor (exact for linear structures, 256 sampled
// points otherwise), before any evaluation. The smooth form carries it as its last constraint,
// (|L_top| - 0.1 (1 - ms_safety)) / 0.1 <= 0 (signed, exact gradient for linear structures).
//
// What optimizers see (objective.hpp, the problem view): fitness(x) = {f, c_ineq}, constraint
// tolerance 0 (the margins are inside c), c_ineq in this order:
//   c_0  instability: 0 when stable on the grid, else 1e4 (1 + |Z|) + 10 (min(1, winding
//        residual) + min(|L(j inf)|, 10)) >= 1e4, more than any stable point's other violations
//        can add up to, so that the one ranking rule (feasible, violation, f) puts every stable
//        candidate before every unstable one;
//   c_1  the formulation's constraint (<= 0 when met; absent for F4): F1 the real-axis rule's
//        violation (>= 0), F2 that plus the excess of |crossing offset| over 0.9 sqrt(tangency_tol)
//        (>= 0), F3 h - tangency_tol (1 - ms_safety), F5 (1/Ms)(1 + ms_safety) - min|1 + L|
//        (signed). These margins (ms_safety, F2's 90 %; for P > 0 the real-axis rule's) are the
//        search grid's: the exact re-check (confirm) judges its exact figures by the constraints
//        themselves (F2 sqrt(tangency_tol), F3 tangency_tol, F5 1/Ms), as the verification does;
//   c_2  the practical constraints' total relative excess (>= 0; present when any is set);
//   c_3  measured data, strictly proper loops: the band-top rule's excess (|L_top| - 0.1) / 0.1
//        (>= 0; present for such plants, docs/problem-format.md).
// f is the objective J (or h); for unstable candidates of time-domain objectives (J not
// simulated) the penalised fitness below. F3's "stable, h <= eps, then IAE" is therefore just
// constraints plus the objective under the gate's ranking rule (optimizer.hpp).
// The smooth model (model(), for gradient solvers) is evaluate_constrained below; its gradient
// is analytic only for frequency-domain objectives on a regressor grid without the noise-gain,
// effort and damping constraints (has_analytic_gradient()); otherwise the gate differentiates
// it and counts every perturbation.
//
// Penalised fitness (DesignEvaluation::fitness, diagnostics and tests), always finite:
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
// the tangency objective aims at), and for neutral structures c_2 = |L(j inf)| - (1 - 1/Ms); the
// practical constraints below, then (measured data, strictly proper loops) the band-top rule.
// Time-domain objectives get forward-difference gradients (p extra simulations; documented cost).
//
// Practical constraints, optional, usable with every formulation (meant for F5), each
// added to Evaluation::violation (relative to its bound) and, in the smooth form, as one more
// c_i <= 0 after the ones above, in this order:
//   mt           sup |L/(1+L)| <= mt      grid peak refined on the cubic of L (closed_loop_gains.hpp);
//                                         smooth: soft-max over the grid, exact gradient
//   noise_gain   sup |K S| <= noise_gain  (K and the PID filter assumption: closed_loop_gains.hpp);
//                                         smooth: soft-max of log|K S|, forward differences (p grid passes)
//   max_effort   peak |u| of the scenario <= max_effort; from the same simulation as J (a simulation
//                                         is added when J needs none); forward differences shared with J
//   min_damping  every reported closed-loop root (closed_loop_roots, the max_roots = 12 rightmost) has
//                damping ratio >= min_damping. Exact but expensive (a Chebyshev eigenproblem + Newton:
//                140-180 us on two_dof_tau05 / mass_spring_1dof PID, against 23-25 us for a grid
//                assessment, 2-6 us more for Mt, ~15 us for the noise gain), so the penalised form
//                computes it only for candidates that meet every other constraint; the smooth form
//                always (value + p forward differences). See docs/practical-criteria.md.
// The search bounds Mt and the noise gain with the same relative safety margin as Ms (ms_safety),
// so the exact verification on a denser grid still meets them.
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>

#include <receptune/closed_loop_gains.hpp>
#include <receptune/loop_grid.hpp>
#include <receptune/objective.hpp>
#include <receptune/optimizer.hpp>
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
  double tangency_tol = 1e-5;       ///< F3's eps on h; also F2's on the crossing's offset squared
  double alpha = 0.5;               ///< F4's weight
  /// F5 keeps min|1+L| >= (1/Ms)(1 + ms_safety) on the search grid, F3 h <= tangency_tol
  /// (1 - ms_safety), so that the exact analysis (re-check and verification) still meets the
  /// target where the grid errs a little (the re-check judges the target itself).
  double ms_safety = 2e-4;
  /// Sharpness of the smooth minimum (per unit distance): its conservative bias is at most
  /// ln(number of near-minimal samples) / rho, about 1e-3 at 2000.
  double softmin_rho = 2000.0;
  SimulationOptions simulation;     ///< scenario, horizon, derivative on measurement/error
  /// The search's simulations of a retarded law on the modal path take h omega_max <= this
  /// (SimulationOptions::retarded_step_accuracy; the PID without acceleration feedback on a
  /// chain: one step per delay), not step_accuracy; every figure the design reports comes from
  /// the verification at the documented step. 0: the documented step. Not applied when max_effort
  /// is set (the search then reads peak |u| from its runs). docs/method.md section 6.
  double search_step_accuracy = 1.0;
  // ---- optional practical constraints; unset = not imposed ----
  std::optional<double> mt;           ///< bound on sup_w |L/(1+L)| (> 0)
  std::optional<double> min_damping;  ///< floor on the damping ratio of the rightmost roots, in [0, 1)
  std::optional<double> max_effort;   ///< bound on the scenario's peak |u| (> 0)
  std::optional<double> noise_gain;   ///< bound on sup_w |K S| (> 0)
  double noise_filter = 10.0;         ///< N of the PID derivative filter the noise gain assumes (> 1)
  LoopGridOptions grid;             ///< thresholds; the box is filled in by the objective
  /// The exact re-check (DesignObjective::confirm) of every grid-feasible candidate that may
  /// become the gate's best; off only to measure what it costs and what it prevents.
  bool exact_recheck = true;
  /// Throws Error naming the defect (Ms <= 1, alpha outside [0,1], ...).
  void validate() const;
  /// Number of practical constraints set.
  int practical_count() const;
};

/// The practical figures of the last evaluation (unset: not computed for that candidate).
struct PracticalFigures {
  std::optional<double> mt, noise_gain, peak_u, min_damping;
};

/// One candidate's figures on the search grid (the formulation's own view; optimizers see the
/// domain-free Fitness of objective.hpp). Every field is finite.
struct DesignEvaluation {
  double fitness = std::numeric_limits<double>::max();  ///< penalised scalar, lower is better
  bool stable = false;        ///< Nyquist verdict on the search grid
  double instability = 0.0;   ///< c_0 above (0 when stable)
  double band_top = 0.0;      ///< measured data: (|L_top| - 0.1) / 0.1 when > 0 (last c, see band_top_violation)
  double constraint = 0.0;    ///< c_1 above, signed (0 for F4)
  double practical = 0.0;     ///< c_2 above (practical constraints' total excess)
  double min_distance = 0.0;  ///< min |1 + L| as the search judged it (grid, or exact re-check)
  double tangency = 0.0;      ///< h = (min|1+L| - 1/Ms)^2 (method.md section 5)
  double objective = 0.0;     ///< the formulation's objective J (IAE, ..., or h)
  double violation = 0.0;     ///< total constraint violation, 0 when every constraint holds
  bool feasible() const { return stable && violation <= 0.0; }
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
  // ---- the problem view (objective.hpp) ----
  int inequality_count() const override;
  /// F1/F2: tangency_tol / 100 (f is h, or h + offset^2 >= h). h <= tangency_tol is their Ms
  /// target met (ms_requirement, docs/method.md section 5): min|1 + L| within 3.2e-3 of 1/Ms; the
  /// stop rules ask for 100 times less, within 3.2e-4 of 1/Ms (0.06 % of Ms = 2), the precision
  /// the default designs reached before the target existed. -inf for F3..F5 (no such goal).
  double target_value() const override;
  void fitness(const Eigen::VectorXd& x, Fitness& out) override;
  ThreadSafety thread_safety() const override { return ThreadSafety::clone; }
  std::unique_ptr<Objective> clone() const override { return std::make_unique<DesignObjective>(*this); }
  bool has_model() const override { return true; }
  int model_inequality_count() const override { return constraint_count(); }
  bool has_analytic_gradient() const override;
  void model(const Eigen::VectorXd& x, Fitness& exact, Fitness& smooth, ModelDerivatives* derivatives) override;
  double finite_difference_step() const override { return needs_simulation() ? 1e-4 : 1e-6; }
  WorkCount work() const override { return work_; }
  /// The exact re-check (objective.hpp): the exact analysis's stability verdict, min |1 + L| and
  /// real-axis crossings in place of the grid's (the grid can under-resolve a sharp minimum of
  /// |1 + L| near a lightly damped closed-loop mode); everything else as fitness().
  bool can_confirm() const override { return o_.exact_recheck; }
  void confirm(const Eigen::VectorXd& x, Fitness& out) override;
  /// The Fitness of a DesignEvaluation (the layout above).
  void to_fitness(const DesignEvaluation& e, Fitness& out) const;

  // ---- the formulation's own view ----
  /// Penalised evaluation with every figure (the problem view's fitness() is built from it).
  DesignEvaluation evaluate(const Eigen::VectorXd& x);
  /// Number of constraints of the smooth form (evaluate_constrained).
  int constraint_count() const;
  /// Smooth objective f and constraints c (size constraint_count()), with derivatives when the
  /// pointers are non-null (grad_f: dimension(); jac: constraint_count() x dimension()); the
  /// time-domain parts by forward differences here (p extra simulations: the problem view's
  /// model() never asks for them, the gate differentiates and counts instead).
  void evaluate_constrained(const Eigen::VectorXd& x, double& f, Eigen::VectorXd* grad_f, Eigen::VectorXd& c,
                            Eigen::MatrixXd* jac);
  DesignEvaluation last_evaluation() const { return last_; }

  const FormulationOptions& options() const { return o_; }
  const LoopGrid& grid() const { return *grid_; }
  const Loop& loop() const { return *loop_; }
  /// Fast frequency-domain assessment only (seeding, tests).
  GridAssessment assess(const Eigen::VectorXd& x);
  /// True when the formulation needs a simulation per evaluation (J or max_effort).
  bool needs_simulation() const;
  /// Off by default. On (run_design, for an optimizer whose uses_infeasible_objective() is false):
  /// a stable candidate that the frequency-domain constraints already refuse is not simulated
  /// when only the objective J would need it (no max_effort); its objective is its penalised
  /// fitness, as for an unstable candidate. Its fitness and violation are the same either way.
  void set_skip_infeasible_simulation(bool on) { skip_infeasible_sim_ = on; }
  /// Figures of the practical constraints at the last evaluate() (tests, diagnostics).
  const PracticalFigures& last_figures() const { return figures_; }

 private:
  bool objective_is_time() const;
  /// `beside`: confirm()'s simulation of x, run beside its analysis (used where judged() simulates).
  DesignEvaluation judged(const Eigen::VectorXd& x, const GridAssessment& a, bool exact,
                          const TimeIndices* beside = nullptr);
  double pick_index(const TimeIndices& t) const;
  SimulationFigures time_request() const;
  double smooth_distance(const Eigen::VectorXd& x, Eigen::VectorXd* grad);
  double practical_violation(const Eigen::VectorXd& x, const GridAssessment& a, const TimeIndices* t,
                             double violation_so_far);
  double min_damping_at(const Eigen::VectorXd& x) const;
  double smooth_noise_at(const Eigen::VectorXd& x, LoopGrid::Workspace& ws);
  const Eigen::VectorXcd* tail_loop(const Eigen::VectorXd& x);
  void init_practical();
  void init_band_top();
  double band_top_violation(const Eigen::VectorXd& x) const;
  std::shared_ptr<const Loop> loop_;
  FormulationOptions o_;
  Eigen::VectorXd lower_, upper_;
  std::shared_ptr<const LoopGrid> grid_;
  LoopGrid::Workspace ws_;
  std::unique_ptr<Simulator> sim_;
  DesignEvaluation last_;
  WorkCount work_;
  // practical constraints
  std::unique_ptr<GridClosedLoopGains> cl_;
  std::unique_ptr<NoiseTransfer> noise_;
  LoopGrid::Workspace ws2_;         ///< L at perturbed points (noise-gain differences)
  Eigen::MatrixXcd tail_phi_;       ///< regressor beyond the grid's top (noise gain, linear loops)
  Eigen::VectorXcd tail_L_;         ///< L there (preallocated)
  TimeIndices last_time_;           ///< indices of the last simulated evaluate()
  bool last_time_valid_ = false;
  bool skip_infeasible_sim_ = false;  ///< set_skip_infeasible_simulation
  PracticalFigures figures_;
  // Measured data: |L| at the top of the band must be <= kCertifiableTopGain (docs/problem-format.md)
  double band_top_ = 0.0;           ///< 0: not a measured plant (or a neutral structure)
  Eigen::VectorXcd phi_top_;        ///< regressor there (linear structures)
};

/// min |a^T theta| over the box lower <= theta <= upper, exactly: the image of the box under
/// theta -> a^T theta is a zonotope in the complex plane, whose distance to 0 is computed from its
/// vertices.
double min_modulus_over_box(const Eigen::VectorXcd& a, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper);

/// F1/F2's real-axis rule (method.md section 5), for a plant with P = `rhp_poles` open-loop
/// right-half-plane poles. It concerns one crossing of the real axis, x = Re L where Im L = 0:
/// the leftmost when P = 0, the one nearest to -1 when P > 0 (rule_crossing picks it).
///   P = 0: every crossing right of the Ms disc,  x >= -1 + 1/Ms;
///   P > 0: every crossing outside the Ms disc, |x + 1| >= 1/Ms (the curve must cross left of -1
///          to encircle it P times; N = -P is the stability constraint);
///   F2 also: the crossing on the circle, x = -1 + 1/Ms (P = 0), |x + 1| = 1/Ms (P > 0).
double rule_crossing(double leftmost, double nearest_to_minus_one, int rhp_poles);
/// How far x breaks F1's rule (0 when met); `margin` widens the forbidden region relatively
/// (the search's safety, FormulationOptions::ms_safety; 0 for the verification).
double real_axis_violation(double x, double ms, int rhp_poles, double margin = 0.0);
/// F2's equality residual: x - (-1 + 1/Ms) (P = 0), |x + 1| - 1/Ms (P > 0); 1 when x is +inf
/// (no crossing).
double real_axis_offset(double x, double ms, int rhp_poles);
/// The exact check of F1/F2's rule on a verified curve (every crossing of the negative real axis
/// the analysis reports); "" when met, else the reason in words. F2's equality is met when
/// offset^2 <= tangency_tol (the tolerance F3 gives the tangency).
std::string real_axis_rule_failure(const NyquistReport& n, const FormulationOptions& f);

/// How a formulation treats the Ms target, judged on a verified curve (method.md section 5):
/// F5 constrains Ms <= target (1e-6 relative slack); F3 constrains the tangency h <= tangency_tol;
/// F1/F2 minimise h (tangency is their objective, not a constraint) and F4 weighs it. `met` is to
/// the formulation's tolerance: h <= tangency_tol for F1..F4. A design may succeed with
/// `met == false` only when `constraint == false`; `text` says which case it is, in words.
struct MsRequirement {
  bool constraint = false;
  bool met = false;
  std::string text;
};
MsRequirement ms_requirement(const NyquistReport& n, const FormulationOptions& f);

/// Initial population by detuning (method.md section 5): from theta0, shrink by `shrink` until
/// stable on the grid (at most 60 times) — with `until_feasible`, until the gate judges the point
/// feasible (F5: every constraint is an inequality that zero gain meets for an open-loop stable
/// plant), keeping the first stable point when no point of the 60 is feasible — then
/// alpha_k * theta for factors alpha_k in (0, 1];
/// completed by stable points of a low-discrepancy sample of the box (open-loop unstable plants,
/// where zero gain is not stabilising). With seed != 0 the factors are drawn from the seed
/// (stratified: alpha_k uniform in ((k-1)/m, k/m]) and the Halton sample is scrambled by a
/// seeded offset, so two seeds give two seed sets; seed 0 gives the fixed set alpha_k = k/m.
/// Every point is evaluated through the gate (it counts against the design's budget and joins
/// its best-so-far); at most `max_evaluations` are used. Returns at most `count` points.
std::vector<Eigen::VectorXd> detuned_population(Tracker& gate, const Eigen::VectorXd& theta0, int count,
                                                long max_evaluations, std::uint64_t seed = 0,
                                                double shrink = 0.7, bool until_feasible = false);

}  // namespace receptune
