#pragma once
// Search strategies are plugins behind the Optimizer interface (pagmo style: every
// hyperparameter and the seed set before the run; Ceres style: options validated before the
// first evaluation, a typed status, a brief and a full report).
//
// Fairness is built in: an optimizer never calls the Objective (objective.hpp) itself but goes
// through the Tracker, the one gate every evaluation passes:
//   - it COUNTS every point at which the objective or the constraints are computed: evaluate()
//     and each point of evaluate_batch() count 1, evaluate_model() counts 1 plus, when the
//     model's gradient is not analytic, 1 per forward-difference perturbation (dimension() more);
//     evaluate_batch() computes the points of a batch on RunOptions::threads threads (one
//     objective per thread: the problem's clone(), or the problem itself when it is shared) and
//     then commits them to the count, the best-so-far and the history IN INDEX ORDER on the
//     calling thread, so a run is bit-identical for any number of threads. A batch that does
//     not fit the remaining budget is cut to its first remaining() points (the same ones for
//     every thread count), which are computed and committed, then the call throws StopRequest;
//     the time limit is checked once, before the batch. If point i of a batch fails, points
//     0..i-1 are committed and the fault is thrown (work another thread did on later points is
//     discarded, never counted, and never exceeds the budget);
//   - it REFUSES past the budget or the time limit: the call throws StopRequest (deliberately
//     not a std::exception, so a plugin's catch (std::exception&) does not swallow it), which
//     run_optimizer() turns into a clean end of the run. An optimizer may also poll done() and
//     return on its own;
//   - it WATCHES the optimizer (run_optimizer): an optimizer that holds control without calling
//     the gate for RunOptions::idle_limit_s, or a run that has not ended idle_grace_s() after its
//     time limit (a hung optimizer or objective), ends the process with one error line and exit
//     code 2: no thread can be stopped safely from outside, and a hang is never an answer;
//   - it DISTRUSTS the optimizer: a point of the wrong size or with a NaN / inf coordinate ends
//     the run with status optimizer_failed; coordinates outside the box are clipped into it
//     (the clipped point is the one evaluated and recorded);
//   - it records the feasibility of every point, the best-so-far by ONE rule (better():
//     feasible first, then lower total violation, then lower f) and the history of improvements;
//   - it RE-CHECKS, when the objective offers it (Objective::confirm), every feasible point that
//     may become the best, exactly, and ranks the point by the exact values (counted in
//     Cost::exact_checks; the optimizer gets the exact values back). A point may become the best
//     when its fast values beat the best's recorded (exact) values and, once the best is
//     feasible, also the fast values of the best point itself: like is compared with like, so
//     the fast figures' own error at the best (a copy of the best, re-evaluated, or a point
//     better than the best only by that error) is no improvement and costs no re-check; a point
//     that is not re-checked never becomes a feasible best. The last feasible bests form a pool
//     (OptimizationResult::pool) from which run_design returns the best one the verification
//     accepts. With more than one thread and a cloneable objective, a worker re-checks a batch
//     point at once when it is feasible and may become the best at the start of the batch (a
//     superset of the points the commit will re-check), so the re-checks
//     run in parallel; the commit in index order uses exactly the re-checks a one-thread run
//     makes and discards the others (their work is not counted: the cost record is the same
//     for any thread count; their CPU time is in cpu_seconds). The exact values of the last
//     kRejectedMemo points the re-check refused are kept: a copy of one of them (a population
//     that keeps re-evaluating a point its fast values overrate: pagmo's sga on
//     mass_spring_1dof RD F2 seed 2 did 1126 re-checks of one point) gets those values back
//     without a new re-check, as the exact values depend on the point only (Objective::confirm);
//     it is recorded as any rejected point and not counted as a re-check;
//   - evaluate_model() computes the point and its forward-difference perturbations as one
//     batch on the threads, committed in index order like evaluate_batch();
//   - evaluate_scan() is a point-by-point scan that stops at a point the caller recognises
//     (a ray's first stable point, a sample's n-th stable one): its next points are computed as
//     one batch on the threads, committed in index order up to the stopping point, and the
//     points beyond it are discarded (their work not counted: the cost record is the scan's).
// The design's result is always the gate's best, never what the optimizer says it found.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <receptune/error.hpp>
#include <receptune/objective.hpp>

namespace receptune {

/// What the gate makes of one point (domain-free).
///   violation = sum_i max(0, c_ineq_i - tol) + sum_j max(0, |c_eq_j| - tol), 0 when feasible;
///   fitness   = f when feasible, else Objective::penalised_fitness(f, violation) (default
///               kPenalty (1 + violation)): one scalar for optimizers that cannot take
///               constraints (meaningful when feasible |f| < kPenalty, as for every formulation here).
/// A point whose f or c is not finite (or whose objective threw) is "not computable": f,
/// violation and fitness are all DBL_MAX (finite, ranked last).
struct Evaluation {
  double f = std::numeric_limits<double>::max();
  double violation = std::numeric_limits<double>::max();
  double fitness = std::numeric_limits<double>::max();
  bool feasible() const { return violation <= 0.0; }
};
constexpr double kPenalty = 1e6;

/// The one ranking rule of the project: feasible before infeasible; among infeasible, lower
/// violation; then lower f. Strict (irreflexive): equal points are not better than each other.
bool better(const Evaluation& a, const Evaluation& b);

/// Why a run ended.
enum class RunStatus {
  budget_exhausted,  ///< the evaluation budget is used up
  time_limit,        ///< the wall-time limit was reached
  converged,         ///< the optimizer's own convergence test (local tolerances, ...)
  stalled,           ///< no progress by the optimizer's stagnation / collapse rule
  finished,          ///< the optimizer ended for another reason of its own (see the message)
  optimizer_failed,  ///< the optimizer threw, returned an error status or misbehaved
  objective_failed,  ///< the objective threw or returned arrays of the wrong size
};
std::string to_string(RunStatus s);

/// Every cost a run caused (result.json / design --json / bench records: object `cost`).
struct Cost {
  long evaluations = 0;           ///< what the budget counts (points, perturbations included)
  long assessments = 0;           ///< Nyquist grid assessments (Objective::work())
  long simulations = 0;           ///< time-domain simulations (Objective::work())
  long gradient_evaluations = 0;  ///< model gradients asked for (analytic or by differences)
  /// Exact re-checks (Objective::confirm) of feasible points that would have become the best,
  /// and how many of them the exact values found infeasible (the fast values and the exact
  /// ones disagreed). Not part of `evaluations` (the point was already counted).
  long exact_checks = 0;
  long exact_rejections = 0;
  double cpu_seconds = 0.0;       ///< CPU time of the run's threads (not wall)
  double wall_seconds = 0.0;
};

/// What the gate reports while a run goes on (RunOptions::progress).
struct Progress {
  long evaluations = 0;
  long budget = 0;
  double elapsed_s = 0.0;
  /// Seconds still to go: the remaining evaluations at the mean rate so far, or the time limit's
  /// remainder when that is sooner; negative when not known yet (nothing evaluated).
  double eta_s = -1.0;
  double best_fitness = 0.0;    ///< the gate's best (penalised when infeasible)
  bool best_feasible = false;
  double best_f = 0.0;          ///< its objective value (the best feasible value when best_feasible)
  double best_violation = 0.0;  ///< its total violation (0 when feasible)
  bool final = false;           ///< the last report of the run (budget or time limit reached)
};
/// One line for a terminal: "evaluations N/B (p %), best feasible f F, elapsed E s, ETA T s".
std::string progress_line(const Progress& p);

struct RunOptions {
  long budget = 20000;            ///< evaluations, as the gate counts them (seeding included)
  double time_limit_s = 0.0;      ///< 0: no limit
  std::uint64_t seed = 1;
  /// Threads for batch evaluations (>= 1; 1: the calling thread only). More threads change the
  /// wall time only, never a result. An objective with ThreadSafety::none always gets one.
  int threads = 1;
  std::vector<Eigen::VectorXd> initial_population;  ///< optional starting points (inside the box)
  /// Called by the gate at most every progress_interval_s (and once when the budget or the
  /// time limit is reached), from the thread that records evaluations.
  std::function<void(const Progress&)> progress;
  double progress_interval_s = 0.25;
  int pool_size = 8;              ///< feasible bests kept (OptimizationResult::pool)
  /// The optimizers' default stopping rules besides the budget (each optimizer's header and
  /// docs/optimizers.md: no improvement of the best in a number of generations, population
  /// collapse, no better point from several local starts). false: those default rules are off
  /// and the budget and the time limit are the only stops (the bench's default: fixed-budget
  /// comparisons); a rule an option sets explicitly still applies.
  bool stop_rules = true;
  /// Seconds an optimizer may hold control without calling the gate (before its first call,
  /// between two calls, after its last one) before run_optimizer takes it as hung and ends the
  /// process (one error line, exit code 2). 0: not watched. Time inside an evaluation does not
  /// count here; with a time limit, a run still going idle_grace_s(time_limit_s) after it is
  /// taken as hung as well.
  double idle_limit_s = 300.0;
};

/// The time a run may overrun its time limit (the evaluations in progress finish, the optimizer
/// returns) before the watchdog takes it as hung: max(30 s, 25 % of the limit).
double idle_grace_s(double time_limit_s);

struct OptimizationResult {
  Eigen::VectorXd best;            ///< the gate's best point (empty when nothing was evaluated)
  Evaluation best_evaluation;
  Fitness best_fitness;            ///< the exact values at `best`
  long evaluations = 0;
  long feasible_points = 0;        ///< evaluated points that were feasible
  double wall_time_s = 0.0;
  /// (evaluations, best fitness so far) at every improvement.
  std::vector<std::pair<long, double>> history;
  /// The gate's last feasible bests, best first (at most RunOptions::pool_size): the candidates
  /// run_design verifies in turn when the best one fails the exact verification.
  std::vector<Eigen::VectorXd> pool;
  RunStatus status = RunStatus::finished;
  std::string stop_reason;         ///< the status in words
  Cost cost;
};

/// Thrown by the gate when the budget or the time limit refuses an evaluation.
struct StopRequest {
  RunStatus status;
};
/// The optimizer broke the contract (a point of the wrong size, NaN coordinates, ...).
class OptimizerFault : public Error {
 public:
  using Error::Error;
};
/// The objective threw or returned inconsistent arrays.
class ObjectiveFault : public Error {
 public:
  using Error::Error;
};

class BatchPool;

class Tracker {
 public:
  /// Throws Error for a box that does not match the dimension or is not finite with lower < upper,
  /// or for threads < 1.
  Tracker(Objective& objective, const RunOptions& options);
  ~Tracker();
  Tracker(const Tracker&) = delete;
  Tracker& operator=(const Tracker&) = delete;
  /// Threads evaluate_batch() uses (RunOptions::threads, 1 when the objective is not thread-safe).
  int threads() const { return threads_; }
  int dimension() const { return dimension_; }
  const Eigen::VectorXd& lower() const { return lower_; }
  const Eigen::VectorXd& upper() const { return upper_; }
  /// The problem's capabilities (counts, model, thread safety): read-only, never evaluate through it.
  const Objective& problem() const { return objective_; }

  /// Counted exact evaluation of one point.
  Evaluation evaluate(const Eigen::VectorXd& x);
  /// Counted exact evaluation of many points, computed on threads() threads and committed in
  /// index order (the header comment: the first remaining() points when the budget cuts the
  /// batch, then StopRequest). out[i] belongs to X[i].
  void evaluate_batch(const std::vector<Eigen::VectorXd>& X, std::vector<Evaluation>& out);
  /// The same for X[first], ..., X[first + count - 1], into out[first], ... (out is resized to
  /// X.size() when smaller): a generation's new part without copying it.
  void evaluate_batch(const std::vector<Eigen::VectorXd>& X, std::size_t first, std::size_t count,
                      std::vector<Evaluation>& out);
  /// The scan X[0], X[1], ... evaluated point by point until stop(i), called once point i is
  /// committed (out[i] and last_fitness() are its), returns true: on more than one thread the
  /// points are computed ahead as one batch (a worker re-checks ahead only the first point that
  /// may need it), and those after the stopping point are discarded, their work not counted; on
  /// one thread each is computed when the scan reaches it. Returns the number of points
  /// committed. The budget cuts the scan as it cuts a batch (the first remaining() points, then
  /// StopRequest unless stop() ended the scan within them); a failure of a point the scan
  /// reaches throws ObjectiveFault. stop() must not evaluate through the gate.
  std::size_t evaluate_scan(const std::vector<Eigen::VectorXd>& X, std::vector<Evaluation>& out,
                            const std::function<bool(std::size_t)>& stop);
  /// Runs the gate's batches and re-checks on `pool` instead of threads of its own (run_design:
  /// the run's threads, so no thread starts or ends mid-run); ignored unless it has threads()
  /// workers. The pool must outlive the gate; its threads' CPU time from this call on counts in
  /// cost().
  void use_pool(BatchPool& pool);
  /// Counted evaluation of the smooth model (Objective::model) at x: `smooth` gets the model's
  /// values; with `derivatives`, also its derivatives (analytic, or forward differences that the
  /// gate computes and counts). The exact fitness at x is recorded as by evaluate().
  /// Refuses (StopRequest) unless the whole request (1, or 1 + dimension()) fits the budget.
  Evaluation evaluate_model(const Eigen::VectorXd& x, Fitness& smooth, ModelDerivatives* derivatives);
  int model_inequality_count() const { return objective_.has_model() ? objective_.model_inequality_count() : objective_.inequality_count(); }
  int model_equality_count() const { return objective_.has_model() ? objective_.model_equality_count() : objective_.equality_count(); }
  /// Evaluations one model gradient costs beyond its point (0 analytic, else dimension()).
  long gradient_cost() const { return objective_.has_analytic_gradient() ? 0 : dimension_; }
  /// The exact values of the last point evaluated (domain callers, e.g. seeding, read them).
  const Fitness& last_fitness() const { return last_fitness_; }
  /// The values the gate recorded for point `first + i` of the last evaluate_batch() call (the
  /// exact re-check's when there was one), for i below the number of points it committed (the
  /// Python module hands them to Python optimizers).
  const Fitness& batch_fitness(std::size_t i) const { return batch_fx_[i]; }
  /// Re-checks computed ahead on a worker and then not needed (threads > 1 only; their work is
  /// in no count, only in the CPU time).
  long discarded_checks() const { return discarded_checks_; }

  /// Requests the gate refused (StopRequest). An optimizer that keeps asking after more than
  /// kMaxRefusals refusals ignores the stop: from then on every request throws OptimizerFault,
  /// and run_optimizer ends the run as optimizer_failed.
  long refusals() const { return refusals_; }
  static constexpr long kMaxRefusals = 100;
  /// True once the budget or the time limit is used up: the optimizer should return promptly.
  bool done() const;
  long evaluations() const { return evaluations_; }
  /// What the watchdog of run_optimizer reads from another thread: whether a gate call
  /// (evaluate, evaluate_batch, evaluate_model) is in progress, and a count that changes at every
  /// call's entry and exit (wrapping; only a change means anything). The gate reads no clock for
  /// it: the watchdog times the idle periods itself (run_watchdog.cpp).
  bool in_gate() const { return (gate_activity_.load(std::memory_order_acquire) & kGateDepthMask) != 0; }
  std::uint32_t gate_calls() const {
    return static_cast<std::uint32_t>(gate_activity_.load(std::memory_order_acquire) >> 32);
  }
  long remaining() const { return options_.budget - evaluations_; }
  double elapsed() const;
  const RunOptions& options() const { return options_; }
  /// Replaces the seed the optimizer reads (run_design: a restart's fresh seed).
  void set_seed(std::uint64_t seed) { options_.seed = seed; }
  /// Replaces the starting points handed to the optimizer (run_design: the detuned seeds).
  void set_initial_population(std::vector<Eigen::VectorXd> points) { options_.initial_population = std::move(points); }
  const Eigen::VectorXd& best() const { return best_x_; }
  const Evaluation& best_evaluation() const { return best_; }
  bool has_best() const { return has_best_; }
  /// The result so far (the gate's best, history and cost) with a status and its message.
  OptimizationResult result(const std::string& stop_reason, RunStatus status = RunStatus::finished) const;
  /// "evaluation budget exhausted" / "time limit reached" result, whichever made done() true.
  OptimizationResult exhausted() const;
  /// Clip x into the box (NaN coordinates become the box centre).
  Eigen::VectorXd clip(const Eigen::VectorXd& x) const;
  /// The same into y (no allocation when y has the size already).
  void clip_into(const Eigen::VectorXd& x, Eigen::VectorXd& y) const;
  Cost cost() const;

 private:
  void check_point(const Eigen::VectorXd& x) const;
  void refuse_if_done(long needed) const;
  Evaluation judge(const Fitness& fx) const;
  Evaluation exact(const Eigen::VectorXd& y);
  /// Computes one point's fitness on `objective`; "" or the failure in words (never throws).
  std::string compute(Objective& objective, const Eigen::VectorXd& y, Fitness& fx) const;
  static constexpr std::size_t kNoIndex = static_cast<std::size_t>(-1);
  /// Checks sizes, judges (re-checking when needed) and records point `index` of the batch
  /// (kNoIndex: not a batch point); `recorded` gets the values recorded. Throws ObjectiveFault
  /// for inconsistent arrays.
  Evaluation commit_recorded(const Eigen::VectorXd& y, const Fitness& fx, std::size_t index, const Fitness*& recorded);
  /// Counts and records a point: fx its recorded values, e their judgement, fast the judgement of
  /// its fast values (e itself unless `rechecked`).
  void record(const Eigen::VectorXd& x, const Fitness& fx, const Evaluation& e, const Evaluation& fast, bool rechecked);
  Objective& worker_objective(int worker);
  void report_progress() const;
  Evaluation judge_and_confirm(const Eigen::VectorXd& y, const Fitness& fx, const Fitness*& recorded, std::size_t index,
                               Evaluation& fast);
  /// objective.confirm(y) into out (starting from fx); "" or the failure in words (never throws).
  std::string run_confirm(Objective& objective, const Eigen::VectorXd& y, const Fitness& fx, Fitness& out) const;
  void reserve_batch(std::size_t k);
  /// The gate's threads (the pool of use_pool(), else one of its own, made at the first use).
  BatchPool& worker_pool();
  void compute_batch(std::size_t k, const std::function<std::string(Objective&, std::size_t)>& point,
                     bool scan = false);
  void commit_point(std::size_t i, Evaluation& out);
  template <typename Commit>
  void commit_batch(std::size_t k, Commit&& commit_point);
  void discard_ahead(std::size_t index);
  /// An exact re-check computed ahead by a worker for a batch point (compute_batch).
  struct Ahead {
    enum State { none, done, used } state = none;
    Evaluation fast;  ///< the point's judgement before the re-check
    Fitness fx;
    std::string error;
    WorkCount work;  ///< what it cost (not counted when it is discarded)
  };
  Objective& objective_;
  RunOptions options_;
  int dimension_ = 0;
  int m_ineq_ = 0, m_eq_ = 0;
  double tol_ = 0.0;
  Eigen::VectorXd lower_, upper_;
  long evaluations_ = 0;
  long feasible_points_ = 0;
  long gradients_ = 0;
  mutable long refusals_ = 0;
  long exact_checks_ = 0, exact_rejections_ = 0;
  /// Points the exact re-check refused, with its values (a ring of kRejectedMemo entries).
  static constexpr std::size_t kRejectedMemo = 8;
  std::vector<std::pair<Eigen::VectorXd, Fitness>> rejected_;
  /// The memo's entry for y, or null.
  const Fitness* rejected_values(const Eigen::VectorXd& y) const;
  std::vector<Eigen::VectorXd> best_pool_;  ///< feasible bests, oldest first
  Fitness confirmed_;                       ///< values of the last exact re-check
  bool has_best_ = false;
  Eigen::VectorXd best_x_;
  Evaluation best_;
  Evaluation best_fast_;                    ///< the best point judged by its fast values (before its re-check)
  Fitness best_fitness_, last_fitness_;
  Fitness scratch_;                             ///< evaluate()'s values (reused: no allocation)
  std::vector<std::pair<long, double>> history_;
  int threads_ = 1;
  BatchPool* pool_ = nullptr;                   ///< worker_pool(): own_pool_ or the one of use_pool()
  std::unique_ptr<BatchPool> own_pool_;         ///< created at the first batch of >= 2 points or re-check on >= 2 threads
  double pool_cpu0_ = 0.0;                      ///< the pool's threads' CPU seconds when the gate took it
  std::vector<std::unique_ptr<Objective>> clones_;  ///< workers 1.. (ThreadSafety::clone)
  std::vector<WorkCount> clone_work0_;          ///< their work() when cloned
  std::vector<Eigen::VectorXd> batch_x_;        ///< clipped points of the batch
  std::vector<Fitness> batch_fx_;               ///< their values
  std::vector<std::string> batch_error_;        ///< their failures ("" when computed)
  std::vector<Fitness> batch_model_;            ///< model values of evaluate_model's batch
  std::vector<Ahead> batch_ahead_;              ///< re-checks computed ahead, by batch point
  std::vector<WorkCount> batch_work_;           ///< what each point of a scan's batch cost (evaluate_scan)
  std::unique_ptr<std::atomic<bool>[]> batch_judged_;  ///< Ahead::fast is set, by batch point
  std::size_t judged_capacity_ = 0;
  WorkCount discarded_;                         ///< work of re-checks computed ahead and not needed
  long discarded_checks_ = 0;
  std::atomic<std::size_t> batch_first_error_{0};
  WorkCount work0_;
  double cpu0_ = 0.0;
  std::chrono::steady_clock::time_point start_;
  mutable std::chrono::steady_clock::time_point last_progress_;
  friend class GateScope;
  /// Low 32 bits: gate calls in progress (nested calls count each); high 32 bits: entries plus
  /// exits so far. One atomic add per entry and per exit (GateScope).
  static constexpr std::uint64_t kGateDepthMask = 0xffffffffu;
  std::atomic<std::uint64_t> gate_activity_{0};
};

class Optimizer {
 public:
  virtual ~Optimizer() = default;
  virtual std::string name() const = 0;
  virtual std::string description() const = 0;
  /// Sets a hyperparameter from text (problem file / CLI "key=value"); throws Error for an unknown
  /// key or a bad value, naming both.
  virtual void set_option(const std::string& key, const std::string& value) = 0;
  /// Every hyperparameter with its current value (for reports and bench records).
  virtual std::map<std::string, std::string> options() const = 0;
  /// Every check of the options, cross-field ones included, against this problem (its dimension,
  /// constraints, model); throws Error naming the defect. run_design calls it before the first
  /// evaluation (seeding included), so a bad set-up never costs a search.
  virtual void validate(const Objective& problem) const { (void)problem; }
  /// Runs the search through the gate. Must be deterministic for a given seed. It may return
  /// once done() or let the gate's StopRequest end it.
  virtual OptimizationResult minimize(Tracker& tracker) = 0;
  /// Capabilities (safe defaults): uses model gradients / explicit constraints.
  virtual bool uses_gradients() const { return false; }
  virtual bool uses_constraints() const { return false; }
  /// False only for an optimizer that ranks points by Evaluation::fitness and better() alone
  /// (feasible first, then lower violation, then lower f): the objective f of a point that
  /// violates a constraint then matters only to break an exact tie in violation, and an objective
  /// may report its penalised fitness there instead of computing f (run_design: no simulation of
  /// a time-domain objective where the frequency-domain constraints already refuse a candidate).
  virtual bool uses_infeasible_objective() const { return true; }
};

/// Runs optimizer.minimize(tracker) and makes its end clean whatever happens: a StopRequest
/// becomes budget_exhausted / time_limit, an ObjectiveFault objective_failed, any other
/// exception (of any type), a contract violation (OptimizerFault: a point of the wrong size or
/// not finite, the stop ignored) or a returned best point that is of the wrong size or outside
/// the box optimizer_failed, the failure named in the message. The result is always the gate's:
/// best point, evaluations, history, cost. Only a receptune Error thrown before the first
/// evaluation (a set-up error of the optimizer's own checks) propagates.
OptimizationResult run_optimizer(Optimizer& optimizer, Tracker& tracker);

/// One line: status, evaluations, best f and feasibility (Ceres' BriefReport).
std::string brief_report(const OptimizationResult& r);
/// Several lines: status and message, best point and its exact values, the cost record
/// (Ceres' FullReport).
std::string full_report(const OptimizationResult& r);

}  // namespace receptune
