// The gate (optimizer.hpp): counting, refusal, distrust, best-so-far, cost, reports.
#include <receptune/optimizer.hpp>

#include "batch_pool.hpp"
#include "run_watchdog.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <sstream>

namespace receptune {

namespace {

std::string number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.10g", v);
  return buffer;
}

// What `objective` has computed since its work() was `before`.
WorkCount work_since(const Objective& objective, const WorkCount& before) {
  const WorkCount now = objective.work();
  return {now.assessments - before.assessments, now.simulations - before.simulations,
          now.exact_analyses - before.exact_analyses};
}

// Adds the work w to `into` (the discarded work of re-checks ahead and of a scan's points).
void add_work(WorkCount& into, const WorkCount& w) {
  into.assessments += w.assessments;
  into.simulations += w.simulations;
  into.exact_analyses += w.exact_analyses;
}

}  // namespace

/// Marks a gate call in progress for the watchdog (Tracker::in_gate, gate_calls): one atomic add
/// at the entry (depth + 1, count + 1) and one at the exit (depth - 1, count + 1), no clock read
/// (on this project's 2-core VM a read costs ~24 ns, about a third of the gate's whole
/// per-evaluation cost: benchmarks/bench_gate.cpp). The watchdog times the idle periods itself.
class GateScope {
 public:
  static constexpr std::uint64_t kCount = std::uint64_t{1} << 32;
  explicit GateScope(Tracker& t) : t_(t) { t_.gate_activity_.fetch_add(kCount + 1, std::memory_order_acq_rel); }
  ~GateScope() { t_.gate_activity_.fetch_add(kCount - 1, std::memory_order_acq_rel); }
  GateScope(const GateScope&) = delete;
  GateScope& operator=(const GateScope&) = delete;

 private:
  Tracker& t_;
};

std::string to_string(RunStatus s) {
  switch (s) {
    case RunStatus::budget_exhausted: return "budget_exhausted";
    case RunStatus::time_limit: return "time_limit";
    case RunStatus::converged: return "converged";
    case RunStatus::stalled: return "stalled";
    case RunStatus::finished: return "finished";
    case RunStatus::optimizer_failed: return "optimizer_failed";
    case RunStatus::objective_failed: return "objective_failed";
  }
  return "finished";
}

bool better(const Evaluation& a, const Evaluation& b) {
  if (a.feasible() != b.feasible()) return a.feasible();
  if (!a.feasible() && a.violation != b.violation) return a.violation < b.violation;
  return a.f < b.f;
}

namespace {

// Whether a point whose fast values judge it `fast` is re-checked (when feasible) and can become
// the best (optimizer.hpp, "RE-CHECKS"): it must beat the best's recorded values and, when the
// best is feasible, also the fast values of that same point (best_fast), so that the fast
// figures' own error at the best (a copy of the best judged by its fast values, or a point no
// better than it by more than that error) is not taken for an improvement.
bool may_become_best(const Evaluation& fast, bool has_best, const Evaluation& best, const Evaluation& best_fast) {
  if (!has_best) return true;
  if (!better(fast, best)) return false;
  return !best.feasible() || better(fast, best_fast);
}

}  // namespace

Tracker::Tracker(Objective& objective, const RunOptions& options)
    : objective_(objective), options_(options) {
  dimension_ = objective_.dimension();
  objective_.bounds(lower_, upper_);
  if (dimension_ < 1 || lower_.size() != dimension_ || upper_.size() != dimension_)
    throw Error("the problem's box has " + std::to_string(lower_.size()) + "/" + std::to_string(upper_.size()) +
                " bounds for dimension " + std::to_string(dimension_));
  for (int i = 0; i < dimension_; ++i)
    if (!std::isfinite(lower_[i]) || !std::isfinite(upper_[i]) || !(lower_[i] <= upper_[i]))
      throw Error("bound " + std::to_string(i) + " of the problem's box is [" + number(lower_[i]) + ", " +
                  number(upper_[i]) + "]; a finite box with lower <= upper is required");
  m_ineq_ = objective_.inequality_count();
  m_eq_ = objective_.equality_count();
  tol_ = objective_.constraint_tolerance();
  if (m_ineq_ < 0 || m_eq_ < 0 || !(tol_ >= 0.0) || !std::isfinite(tol_))
    throw Error("the problem declares negative constraint counts or a bad constraint tolerance");
  // A finite number or -inf (none): NaN or +inf would make every feasible point meet the goal
  // (or none), silently ending or never ending the stop rules' counts.
  if (const double t = objective_.target_value(); std::isnan(t) || t == std::numeric_limits<double>::infinity())
    throw Error("the problem's target value is " + number(t) + "; a finite number or -inf (none) is required");
  if (options_.threads < 1 || options_.threads > 1024)
    throw Error("threads must be between 1 and 1024 (got " + std::to_string(options_.threads) + ")");
  threads_ = objective_.thread_safety() == ThreadSafety::none ? 1 : options_.threads;
  work0_ = objective_.work();
  cpu0_ = thread_cpu_seconds();
  start_ = std::chrono::steady_clock::now();
  last_progress_ = start_;
  if (!(options_.idle_limit_s >= 0.0) || !std::isfinite(options_.idle_limit_s))
    throw Error("idle limit must be a finite number of seconds >= 0 (0: off)");
}

Tracker::~Tracker() = default;

double Tracker::elapsed() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

bool Tracker::done() const {
  if (evaluations_ >= options_.budget) return true;
  if (options_.time_limit_s > 0.0 && elapsed() >= options_.time_limit_s) return true;
  return false;
}

void Tracker::refuse_if_done(long needed) const {
  const bool budget = evaluations_ + needed > options_.budget;
  const bool time = !budget && options_.time_limit_s > 0.0 && elapsed() >= options_.time_limit_s;
  if (!budget && !time) return;
  if (++refusals_ > kMaxRefusals)
    throw OptimizerFault("ignored the gate's stop: it asked for " + std::to_string(refusals_ - 1) +
                         " more evaluations after the " + (budget ? "budget" : "time limit") + " refused one");
  throw StopRequest{budget ? RunStatus::budget_exhausted : RunStatus::time_limit};
}

Eigen::VectorXd Tracker::clip(const Eigen::VectorXd& x) const {
  Eigen::VectorXd y;
  clip_into(x, y);
  return y;
}

void Tracker::clip_into(const Eigen::VectorXd& x, Eigen::VectorXd& y) const {
  y = x;
  for (Eigen::Index i = 0; i < y.size() && i < lower_.size(); ++i) {
    if (!std::isfinite(y[i])) y[i] = 0.5 * (lower_[i] + upper_[i]);
    y[i] = std::min(std::max(y[i], lower_[i]), upper_[i]);
  }
}

void Tracker::check_point(const Eigen::VectorXd& x) const {
  if (x.size() != dimension_)
    throw OptimizerFault("asked for a point with " + std::to_string(x.size()) + " coordinates; the problem has " +
                         std::to_string(dimension_));
  for (Eigen::Index i = 0; i < x.size(); ++i)
    if (!std::isfinite(x[i]))
      throw OptimizerFault("asked for a point whose coordinate " + std::to_string(i) + " is " + number(x[i]));
}

Evaluation Tracker::judge(const Fitness& fx) const {
  Evaluation e;
  if (!std::isfinite(fx.f) || !fx.c_ineq.allFinite() || !fx.c_eq.allFinite()) return e;  // not computable
  double v = 0.0;
  for (Eigen::Index i = 0; i < fx.c_ineq.size(); ++i) v += std::max(0.0, fx.c_ineq[i] - tol_);
  for (Eigen::Index i = 0; i < fx.c_eq.size(); ++i) v += std::max(0.0, std::abs(fx.c_eq[i]) - tol_);
  if (!std::isfinite(v)) return e;
  e.f = fx.f;
  e.violation = v;
  const double penalised = v <= 0.0 ? fx.f : objective_.penalised_fitness(fx.f, v);
  e.fitness = std::isfinite(penalised) ? penalised : std::numeric_limits<double>::max();
  return e;
}

void Tracker::record(const Eigen::VectorXd& x, const Fitness& fx, const Evaluation& e, const Evaluation& fast,
                     bool rechecked) {
  ++evaluations_;
  if (e.feasible()) ++feasible_points_;
  last_fitness_ = fx;
  // A re-checked point is ranked by its exact values against the best's (like with like); any
  // other point by its fast values under the re-check's own rule.
  if (rechecked ? !has_best_ || better(e, best_) : may_become_best(e, has_best_, best_, best_fast_)) {
    has_best_ = true;
    best_ = e;
    best_fast_ = fast;
    best_x_ = x;
    best_fitness_ = fx;
    history_.emplace_back(evaluations_, e.fitness);
    if (e.feasible() && options_.pool_size > 0) {
      if (static_cast<int>(best_pool_.size()) >= options_.pool_size) best_pool_.erase(best_pool_.begin());
      best_pool_.push_back(x);
    }
  }
  if (options_.progress) report_progress();
}

void Tracker::report_progress() const {
  const auto now = std::chrono::steady_clock::now();
  const bool last = done();
  if (!last && std::chrono::duration<double>(now - last_progress_).count() < options_.progress_interval_s) return;
  last_progress_ = now;
  Progress p;
  p.evaluations = evaluations_;
  p.budget = options_.budget;
  p.elapsed_s = elapsed();
  if (evaluations_ > 0) {
    p.eta_s = p.elapsed_s / static_cast<double>(evaluations_) * static_cast<double>(std::max(0L, remaining()));
    if (options_.time_limit_s > 0.0) p.eta_s = std::min(p.eta_s, std::max(0.0, options_.time_limit_s - p.elapsed_s));
  }
  p.best_fitness = best_.fitness;
  p.best_feasible = has_best_ && best_.feasible();
  p.best_f = best_.f;
  p.best_violation = best_.violation;
  p.final = last;
  options_.progress(p);
}

std::string progress_line(const Progress& p) {
  std::ostringstream os;
  os << "evaluations " << p.evaluations << "/" << p.budget;
  if (p.budget > 0) os << " (" << (100 * p.evaluations) / p.budget << " %)";
  char buf[64];
  if (p.best_feasible) {
    std::snprintf(buf, sizeof buf, "%.6g", p.best_f);
    os << ", best feasible f " << buf;
  } else if (p.evaluations > 0) {
    std::snprintf(buf, sizeof buf, "%.3g", p.best_violation);
    os << ", no feasible point yet (least violation " << buf << ")";
  }
  std::snprintf(buf, sizeof buf, "%.1f", p.elapsed_s);
  os << ", elapsed " << buf << " s";
  if (p.eta_s >= 0.0) {
    std::snprintf(buf, sizeof buf, "%.1f", p.eta_s);
    os << ", ETA " << buf << " s";
  }
  return os.str();
}

std::string Tracker::compute(Objective& objective, const Eigen::VectorXd& y, Fitness& fx) const {
  try {
    objective.fitness(y, fx);
  } catch (const std::exception& ex) {
    return std::string("the objective failed: ") + ex.what();
  } catch (...) {
    return "the objective threw a non-standard exception";
  }
  return {};
}

// Exact fitness of an in-box point, checked and recorded (the count includes it).
Evaluation Tracker::exact(const Eigen::VectorXd& y) {
  const std::string failure = compute(objective_, y, scratch_);
  if (!failure.empty()) throw ObjectiveFault(failure);
  const Fitness* recorded = nullptr;
  return commit_recorded(y, scratch_, kNoIndex, recorded);
}

std::string Tracker::run_confirm(Objective& objective, const Eigen::VectorXd& y, const Fitness& fx, Fitness& out) const {
  out = fx;
  try {
    objective.confirm(y, out);
  } catch (const std::exception& ex) {
    return std::string("the objective's exact re-check failed: ") + ex.what();
  } catch (...) {
    return "the objective's exact re-check threw a non-standard exception";
  }
  return {};
}

// A feasible point that may become the best (may_become_best) is re-checked exactly when the
// objective can; `recorded` is set to the values to record (fx, or the re-check's), `fast` to the
// judgement of fx. Point `index` of a batch uses the re-check computed ahead on a worker
// (compute_batch) when there is one.
Evaluation Tracker::judge_and_confirm(const Eigen::VectorXd& y, const Fitness& fx, const Fitness*& recorded,
                                      std::size_t index, Evaluation& fast) {
  recorded = &fx;
  const Evaluation e = judge(fx);
  fast = e;
  const bool ahead = index != kNoIndex && index < batch_ahead_.size() && batch_ahead_[index].state != Ahead::none;
  if (!e.feasible() || !objective_.can_confirm() || !may_become_best(e, has_best_, best_, best_fast_)) {
    if (ahead) discard_ahead(index);  // computed ahead, not needed: its work is not counted
    return e;
  }
  if (const Fitness* known = rejected_values(y)) {  // a copy of a refused point: its exact values
    if (ahead) discard_ahead(index);
    recorded = known;
    return judge(*known);
  }
  ++exact_checks_;
  const Fitness* exact_fx = &confirmed_;
  if (ahead) {
    Ahead& a = batch_ahead_[index];
    a.state = Ahead::used;
    if (!a.error.empty()) throw ObjectiveFault(a.error);
    exact_fx = &a.fx;
  } else if (threads_ > 1) {
    // On this thread, the gate's other threads taking parts of the re-check's analyses
    // (run_parts): a re-check at the commit or of a single point is no longer one thread's work.
    std::string failure;
    worker_pool().run_one([&] { failure = run_confirm(objective_, y, fx, confirmed_); });
    if (!failure.empty()) throw ObjectiveFault(failure);
  } else {
    const std::string failure = run_confirm(objective_, y, fx, confirmed_);
    if (!failure.empty()) throw ObjectiveFault(failure);
  }
  if (exact_fx->c_ineq.size() != m_ineq_ || exact_fx->c_eq.size() != m_eq_)
    throw ObjectiveFault("the objective's exact re-check returned arrays of the wrong size");
  const Evaluation exact = judge(*exact_fx);
  if (!exact.feasible()) {
    // One memo entry per rejection: the count gives the ring's next slot.
    const std::size_t slot = static_cast<std::size_t>(exact_rejections_++) % kRejectedMemo;
    if (slot == rejected_.size())
      rejected_.emplace_back(y, *exact_fx);
    else
      rejected_[slot] = {y, *exact_fx};
  }
  recorded = exact_fx;
  return exact;
}

const Fitness* Tracker::rejected_values(const Eigen::VectorXd& y) const {
  // The same point to the bit (-0.0 and +0.0 are two points: the exact values are only known to
  // depend on the point, objective.hpp).
  for (const auto& [x, fx] : rejected_)
    if (x.size() == y.size() && std::memcmp(x.data(), y.data(), sizeof(double) * static_cast<std::size_t>(y.size())) == 0)
      return &fx;
  return nullptr;
}

void Tracker::discard_ahead(std::size_t index) {
  Ahead& a = batch_ahead_[index];
  if (a.state != Ahead::done) return;
  a.state = Ahead::none;
  add_work(discarded_, a.work);
  ++discarded_checks_;
}

Evaluation Tracker::evaluate(const Eigen::VectorXd& x) {
  GateScope scope(*this);
  check_point(x);
  refuse_if_done(1);
  if (batch_x_.empty()) batch_x_.emplace_back();
  clip_into(x, batch_x_[0]);
  return exact(batch_x_[0]);
}

BatchPool& Tracker::worker_pool() {
  if (!pool_) {
    own_pool_ = std::make_unique<BatchPool>(threads_);
    pool_ = own_pool_.get();
  }
  return *pool_;
}

void Tracker::use_pool(BatchPool& pool) {
  if (pool_ || pool.workers() != threads_) return;
  pool_ = &pool;
  pool_cpu0_ = pool.cpu_seconds();
}

Objective& Tracker::worker_objective(int worker) {
  if (worker == 0 || objective_.thread_safety() == ThreadSafety::shared) return objective_;
  return *clones_[static_cast<std::size_t>(worker - 1)];
}

void Tracker::reserve_batch(std::size_t k) {
  if (batch_x_.size() < k) batch_x_.resize(k);
  if (batch_fx_.size() < k) batch_fx_.resize(k);
  if (batch_error_.size() < k) batch_error_.resize(k);
  if (batch_ahead_.size() < k) batch_ahead_.resize(k);
}

// Points 0..k-1 of batch_x_ computed by point(objective, i) (which fills batch_fx_[i] and returns
// "" or the failure) on the threads. With more than one thread, a worker that finds its point
// feasible and better than the gate's best at the start of the batch computes the exact re-check
// at once (on its own clone), so the re-checks, the longest part of a design's serial path, run
// in parallel too; the commit in index order then uses them or discards them (a discarded one's
// work is not counted, so the cost record is the same for any thread count). For a scan
// (evaluate_scan), only the first point that may need a re-check computes it ahead (the points
// after the scan's stop are discarded: a re-check there would be wasted on the batch's critical
// path), and each point's work is kept in batch_work_ (discarded with the point).
void Tracker::compute_batch(std::size_t k, const std::function<std::string(Objective&, std::size_t)>& point,
                            bool scan) {
  if (judged_capacity_ < k) {
    batch_judged_ = std::make_unique<std::atomic<bool>[]>(k);
    judged_capacity_ = k;
  }
  for (std::size_t i = 0; i < k; ++i) {
    batch_error_[i].clear();
    batch_ahead_[i].state = Ahead::none;
    batch_judged_[i].store(false, std::memory_order_relaxed);
    if (scan) batch_work_[i] = WorkCount{};
  }
  batch_first_error_.store(k);
  const bool parallel = threads_ > 1 && k > 1;
  const bool ahead = parallel && objective_.can_confirm() && objective_.thread_safety() == ThreadSafety::clone;
  const bool had_best = has_best_;
  const Evaluation start_best = best_, start_best_fast = best_fast_;
  const auto task = [&](int worker, std::size_t i) {
    if (i > batch_first_error_.load()) return;  // an earlier point failed: this one is discarded
    Objective& objective = worker_objective(worker);
    const WorkCount before = scan ? objective.work() : WorkCount{};
    batch_error_[i] = point(objective, i);
    if (scan) batch_work_[i] = work_since(objective, before);
    if (!batch_error_[i].empty()) {
      std::size_t seen = batch_first_error_.load();
      while (i < seen && !batch_first_error_.compare_exchange_weak(seen, i)) {
      }
      return;
    }
    const Fitness& fx = batch_fx_[i];
    if (!ahead || fx.c_ineq.size() != m_ineq_ || fx.c_eq.size() != m_eq_) return;
    Ahead& a = batch_ahead_[i];
    a.fast = judge(fx);
    batch_judged_[i].store(true, std::memory_order_release);
    const auto candidate = [&](const Evaluation& fast) {
      return fast.feasible() && may_become_best(fast, had_best, start_best, start_best_fast);
    };
    if (!candidate(a.fast)) return;
    if (rejected_values(batch_x_[i])) return;  // the commit takes the refused point's known values
    for (std::size_t j = 0; j < i; ++j) {
      const bool judged = batch_judged_[j].load(std::memory_order_acquire);
      // A scan: only when every earlier point is known to need none (the commit computes it
      // otherwise, should it be needed after all).
      if (scan && (!judged || candidate(batch_ahead_[j].fast))) return;
      // An earlier point of the batch already known to be better makes this re-check unlikely
      // to be needed (the commit computes it then, should it be after all).
      if (judged && batch_ahead_[j].fast.feasible() && better(batch_ahead_[j].fast, a.fast)) return;
    }
    const WorkCount w0 = objective.work();
    a.error = run_confirm(objective, batch_x_[i], fx, a.fx);
    a.work = work_since(objective, w0);
    a.state = Ahead::done;
  };
  if (parallel) {
    if (clones_.empty()) {
      if (objective_.thread_safety() == ThreadSafety::clone) {
        for (int w = 1; w < threads_; ++w) {
          std::unique_ptr<Objective> copy;
          try {
            copy = objective_.clone();
          } catch (...) {
          }
          if (!copy) throw ObjectiveFault("the objective declares ThreadSafety::clone but clone() failed");
          clone_work0_.push_back(copy->work());
          clones_.push_back(std::move(copy));
        }
      }
    }
    worker_pool().run(k, task);
  } else {
    for (std::size_t i = 0; i < k && i <= batch_first_error_.load(); ++i) task(0, i);
  }
}

// Commits points 0..k-1 in index order through commit_point(i); on a fault, the re-checks
// computed ahead for the points not committed are discarded before it propagates.
template <typename Commit>
void Tracker::commit_batch(std::size_t k, Commit&& commit_point) {
  std::size_t i = 0;
  try {
    for (; i < k; ++i) {
      if (!batch_error_[i].empty()) throw ObjectiveFault(batch_error_[i]);
      commit_point(i);
    }
  } catch (...) {
    for (; i < k; ++i) discard_ahead(i);
    throw;
  }
}

void Tracker::evaluate_batch(const std::vector<Eigen::VectorXd>& X, std::vector<Evaluation>& out) {
  evaluate_batch(X, 0, X.size(), out);
}

void Tracker::evaluate_batch(const std::vector<Eigen::VectorXd>& X, std::size_t first, std::size_t count,
                             std::vector<Evaluation>& out) {
  GateScope scope(*this);
  if (first > X.size() || count > X.size() - first)
    throw OptimizerFault("asked for points " + std::to_string(first) + ".." + std::to_string(first + count) +
                         " of a batch of " + std::to_string(X.size()));
  for (std::size_t i = first; i < first + count; ++i) check_point(X[i]);
  if (out.size() < X.size()) out.resize(X.size());
  if (count == 0) return;
  refuse_if_done(1);  // nothing left, or the time limit (checked once per batch)
  // The same points for every thread count: the first remaining() of the batch.
  const std::size_t k = std::min<std::size_t>(count, static_cast<std::size_t>(remaining()));
  reserve_batch(k);
  for (std::size_t i = 0; i < k; ++i) clip_into(X[first + i], batch_x_[i]);
  compute_batch(k, [this](Objective& objective, std::size_t i) { return compute(objective, batch_x_[i], batch_fx_[i]); });
  // Commit in index order on this thread: count, best-so-far and history as for any thread count.
  commit_batch(k, [&](std::size_t i) { commit_point(i, out[first + i]); });
  if (k < count) throw StopRequest{RunStatus::budget_exhausted};
}

void Tracker::commit_point(std::size_t i, Evaluation& out) {
  const Fitness* recorded = nullptr;
  out = commit_recorded(batch_x_[i], batch_fx_[i], i, recorded);
  if (recorded != &batch_fx_[i]) batch_fx_[i] = *recorded;  // batch_fitness(i): the recorded values
}

std::size_t Tracker::evaluate_scan(const std::vector<Eigen::VectorXd>& X, std::vector<Evaluation>& out,
                                   const std::function<bool(std::size_t)>& stop) {
  GateScope scope(*this);
  for (const Eigen::VectorXd& x : X) check_point(x);
  if (out.size() < X.size()) out.resize(X.size());
  if (X.empty()) return 0;
  refuse_if_done(1);
  const std::size_t k = std::min<std::size_t>(X.size(), static_cast<std::size_t>(remaining()));
  reserve_batch(k);
  for (std::size_t i = 0; i < k; ++i) clip_into(X[i], batch_x_[i]);
  // Per-point work is known only on objectives of their own (clones): a shared one scans in turn.
  const bool batched = threads_ > 1 && k > 1 && objective_.thread_safety() == ThreadSafety::clone;
  if (batched) {
    if (batch_work_.size() < k) batch_work_.resize(k);
    compute_batch(k, [this](Objective& objective, std::size_t i) { return compute(objective, batch_x_[i], batch_fx_[i]); },
                  true);
  }
  std::size_t reached = 0;  // points the scan has reached (committed, or failed there)
  bool stopped = false;
  // The points not reached are discarded: their work, and any re-check computed ahead for them.
  const auto discard_rest = [&] {
    if (!batched) return;
    for (std::size_t i = reached; i < k; ++i) {
      add_work(discarded_, batch_work_[i]);
      discard_ahead(i);
    }
  };
  try {
    while (!stopped && reached < k) {
      const std::size_t i = reached++;
      if (!batched) {
        batch_ahead_[i].state = Ahead::none;
        batch_error_[i] = compute(objective_, batch_x_[i], batch_fx_[i]);
      }
      if (!batch_error_[i].empty()) throw ObjectiveFault(batch_error_[i]);
      commit_point(i, out[i]);
      stopped = stop(i);
    }
  } catch (...) {
    discard_rest();
    throw;
  }
  discard_rest();
  if (!stopped && k < X.size()) throw StopRequest{RunStatus::budget_exhausted};
  return reached;
}

Evaluation Tracker::commit_recorded(const Eigen::VectorXd& y, const Fitness& fx, std::size_t index,
                                    const Fitness*& recorded) {
  if (fx.c_ineq.size() != m_ineq_ || fx.c_eq.size() != m_eq_)
    throw ObjectiveFault("the objective returned " + std::to_string(fx.c_ineq.size()) + " inequality and " +
                         std::to_string(fx.c_eq.size()) + " equality values; it declares " +
                         std::to_string(m_ineq_) + " and " + std::to_string(m_eq_));
  Evaluation fast;
  const Evaluation e = judge_and_confirm(y, fx, recorded, index, fast);
  record(y, *recorded, e, fast, recorded != &fx);
  return e;
}

Evaluation Tracker::evaluate_model(const Eigen::VectorXd& x, Fitness& smooth, ModelDerivatives* derivatives) {
  GateScope scope(*this);
  check_point(x);
  const bool analytic = objective_.has_analytic_gradient();
  const int n = dimension_;
  const bool differences = derivatives && !analytic;
  refuse_if_done(differences ? 1 + n : 1);
  const int mi = model_inequality_count(), me = model_equality_count();
  // Point 0 is x (clipped), points 1..n its forward-difference perturbations (backwards when
  // the step would leave the box): all 1 + n computed as one batch on the threads.
  const std::size_t k = differences ? static_cast<std::size_t>(1 + n) : 1;
  reserve_batch(k);
  if (batch_model_.size() < k) batch_model_.resize(k);
  clip_into(x, batch_x_[0]);
  const Eigen::VectorXd& y = batch_x_[0];
  const double step = objective_.finite_difference_step();
  std::vector<double> dz(k, 0.0);
  for (int j = 0; j < static_cast<int>(k) - 1; ++j) {
    const double h = step * std::max(1.0, std::abs(y[j]));
    batch_x_[static_cast<std::size_t>(j + 1)] = y;
    double& zj = batch_x_[static_cast<std::size_t>(j + 1)][j];
    zj = y[j] + h <= upper_[j] ? y[j] + h : y[j] - h;
    dz[static_cast<std::size_t>(j + 1)] = zj - y[j];
  }
  ModelDerivatives* analytic_d = analytic ? derivatives : nullptr;
  compute_batch(k, [&](Objective& objective, std::size_t i) -> std::string {
    try {
      objective.model(batch_x_[i], batch_fx_[i], batch_model_[i], i == 0 ? analytic_d : nullptr);
    } catch (const std::exception& ex) {
      return std::string("the objective's model failed: ") + ex.what();
    } catch (...) {
      return "the objective's model threw a non-standard exception";
    }
    const Fitness& model = batch_model_[i];
    if (batch_fx_[i].c_ineq.size() != m_ineq_ || batch_fx_[i].c_eq.size() != m_eq_ || model.c_ineq.size() != mi ||
        model.c_eq.size() != me)
      return "the objective's model returned arrays of the wrong size (" + std::to_string(model.c_ineq.size()) +
             " model inequalities for " + std::to_string(mi) + ")";
    return {};
  });
  Evaluation e;
  if (derivatives && differences) {
    derivatives->grad_f.resize(n);
    derivatives->jac_ineq.resize(mi, n);
    derivatives->jac_eq.resize(me, n);
  }
  commit_batch(k, [&](std::size_t i) {
    const Fitness* recorded = nullptr;
    const Evaluation ei = commit_recorded(batch_x_[i], batch_fx_[i], i, recorded);
    if (i == 0) {
      e = ei;
      smooth = batch_model_[0];
      return;
    }
    // Forward differences, every perturbation counted (refuse_if_done reserved them above).
    const Fitness& mk = batch_model_[i];
    const Eigen::Index col = static_cast<Eigen::Index>(i - 1);
    derivatives->grad_f[col] = (mk.f - smooth.f) / dz[i];
    if (mi > 0) derivatives->jac_ineq.col(col) = (mk.c_ineq - smooth.c_ineq) / dz[i];
    if (me > 0) derivatives->jac_eq.col(col) = (mk.c_eq - smooth.c_eq) / dz[i];
  });
  if (!derivatives) return e;
  ++gradients_;
  if (analytic) {
    const ModelDerivatives& d = *derivatives;
    if (d.grad_f.size() != n || d.jac_ineq.rows() != mi || d.jac_eq.rows() != me ||
        (mi > 0 && d.jac_ineq.cols() != n) || (me > 0 && d.jac_eq.cols() != n))
      throw ObjectiveFault("the objective's analytic derivatives have the wrong size");
  }
  return e;
}

Cost Tracker::cost() const {
  Cost c;
  c.evaluations = evaluations_;
  const WorkCount w = objective_.work();
  c.assessments = w.assessments - work0_.assessments - discarded_.assessments;
  c.simulations = w.simulations - work0_.simulations - discarded_.simulations;
  for (std::size_t i = 0; i < clones_.size(); ++i) {
    const WorkCount wc = clones_[i]->work();
    c.assessments += wc.assessments - clone_work0_[i].assessments;
    c.simulations += wc.simulations - clone_work0_[i].simulations;
  }
  c.gradient_evaluations = gradients_;
  c.exact_checks = exact_checks_;
  c.exact_rejections = exact_rejections_;
  c.cpu_seconds = std::max(0.0, thread_cpu_seconds() - cpu0_) + (pool_ ? pool_->cpu_seconds() - pool_cpu0_ : 0.0);
  c.wall_seconds = elapsed();
  return c;
}

OptimizationResult Tracker::result(const std::string& stop_reason, RunStatus status) const {
  OptimizationResult r;
  r.best = best_x_;
  r.best_evaluation = best_;
  r.best_fitness = best_fitness_;
  r.evaluations = evaluations_;
  r.feasible_points = feasible_points_;
  r.wall_time_s = elapsed();
  r.history = history_;
  r.pool.assign(best_pool_.rbegin(), best_pool_.rend());
  r.status = status;
  r.stop_reason = stop_reason;
  r.cost = cost();
  return r;
}

OptimizationResult Tracker::exhausted() const {
  return evaluations_ >= options_.budget ? result("evaluation budget exhausted", RunStatus::budget_exhausted)
                                         : result("time limit reached", RunStatus::time_limit);
}

OptimizationResult run_optimizer(Optimizer& optimizer, Tracker& tracker) {
  const std::string who = "optimizer " + optimizer.name();
  std::string failure;
  RunStatus failed = RunStatus::optimizer_failed;
  OptimizationResult r;
  try {
    const RunWatchdog watchdog(tracker, optimizer.name());
    r = optimizer.minimize(tracker);
    if (r.best.size() != tracker.dimension() && (tracker.has_best() || r.best.size() != 0)) {
      failure = who + " returned a best point with " + std::to_string(r.best.size()) + " coordinates (the problem has " +
                std::to_string(tracker.dimension()) + ")";
    } else if (r.best.size() == tracker.dimension() &&
               (!r.best.allFinite() || (r.best.array() < tracker.lower().array()).any() ||
                (r.best.array() > tracker.upper().array()).any())) {
      failure = who + " returned a best point outside the box";
    }
  } catch (const StopRequest& s) {
    r = s.status == RunStatus::time_limit ? tracker.result("time limit reached", RunStatus::time_limit)
                                          : tracker.result("evaluation budget exhausted", RunStatus::budget_exhausted);
  } catch (const ObjectiveFault& e) {
    failure = e.what();
    failed = RunStatus::objective_failed;
  } catch (const OptimizerFault& e) {
    failure = who + " " + e.what();
  } catch (const std::exception& e) {
    if (tracker.evaluations() == 0 && dynamic_cast<const Error*>(&e)) throw;  // a set-up error
    failure = who + " failed: " + e.what();
  } catch (...) {
    failure = who + " failed: it threw a non-standard exception";
  }
  if (failure.empty() && tracker.refusals() > Tracker::kMaxRefusals)  // it swallowed the gate's faults too
    failure = who + " ignored the gate's stop: " + std::to_string(tracker.refusals()) + " requests refused";
  if (!failure.empty()) return tracker.result(failure, failed);
  return tracker.result(r.stop_reason, r.status);
}

std::string brief_report(const OptimizationResult& r) {
  std::ostringstream os;
  os << to_string(r.status) << " after " << r.evaluations << " evaluations";
  if (r.best.size() > 0)
    os << "; best f " << number(r.best_evaluation.f) << (r.best_evaluation.feasible() ? " (feasible)" : " (infeasible, violation " + number(r.best_evaluation.violation) + ")");
  else
    os << "; no point evaluated";
  return os.str();
}

std::string full_report(const OptimizationResult& r) {
  std::ostringstream os;
  os << "status: " << to_string(r.status) << " (" << r.stop_reason << ")\n";
  os << "best point:";
  for (Eigen::Index i = 0; i < r.best.size(); ++i) os << " " << number(r.best[i]);
  os << "\n";
  os << "best f: " << number(r.best_evaluation.f) << ", violation " << number(r.best_evaluation.violation)
     << (r.best_evaluation.feasible() ? " (feasible)" : " (infeasible)") << "\n";
  if (r.best_fitness.c_ineq.size() > 0) {
    os << "c_ineq:";
    for (Eigen::Index i = 0; i < r.best_fitness.c_ineq.size(); ++i) os << " " << number(r.best_fitness.c_ineq[i]);
    os << "\n";
  }
  if (r.best_fitness.c_eq.size() > 0) {
    os << "c_eq:";
    for (Eigen::Index i = 0; i < r.best_fitness.c_eq.size(); ++i) os << " " << number(r.best_fitness.c_eq[i]);
    os << "\n";
  }
  os << "feasible points: " << r.feasible_points << " of " << r.evaluations << "; improvements: " << r.history.size()
     << "\n";
  const Cost& c = r.cost;
  os << "cost: " << c.evaluations << " evaluations, " << c.assessments << " assessments, " << c.simulations
     << " simulations, " << c.gradient_evaluations << " gradients, " << c.exact_checks << " exact re-checks ("
     << c.exact_rejections << " rejected), " << number(c.cpu_seconds) << " s CPU, "
     << number(c.wall_seconds) << " s wall\n";
  return os.str();
}

}  // namespace receptune
