#include <receptune/optimizer.hpp>

#include <cmath>

namespace receptune {

bool better(const Evaluation& a, const Evaluation& b) {
  // A non-finite fitness ranks last (a broken evaluation must never stay "best").
  if (!std::isfinite(b.fitness) && std::isfinite(a.fitness)) return true;
  if (!std::isfinite(a.fitness)) return false;
  if (a.feasible() != b.feasible()) return a.feasible();
  return a.fitness < b.fitness;
}

Tracker::Tracker(Objective& objective, const RunOptions& options)
    : objective_(objective), options_(options) {
  objective_.bounds(lower_, upper_);
  start_ = std::chrono::steady_clock::now();
  last_progress_ = start_;
}

double Tracker::elapsed() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

bool Tracker::done() const {
  if (evaluations_ >= options_.budget) return true;
  if (options_.time_limit_s > 0.0 && elapsed() >= options_.time_limit_s) return true;
  return false;
}

Eigen::VectorXd Tracker::clip(const Eigen::VectorXd& x) const {
  Eigen::VectorXd y = x;
  for (Eigen::Index i = 0; i < y.size(); ++i) {
    if (!std::isfinite(y[i])) y[i] = 0.5 * (lower_[i] + upper_[i]);
    y[i] = std::min(std::max(y[i], lower_[i]), upper_[i]);
  }
  return y;
}

void Tracker::record(const Eigen::VectorXd& x, const Evaluation& e) {
  ++evaluations_;
  if (!has_best_ || better(e, best_)) {
    has_best_ = true;
    best_ = e;
    best_x_ = x;
    history_.emplace_back(evaluations_, e.fitness);
  }
  if (options_.progress) {
    auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - last_progress_).count() > 0.1 || evaluations_ == options_.budget) {
      last_progress_ = now;
      options_.progress(Progress{evaluations_, options_.budget, elapsed(), best_.fitness, best_.feasible()});
    }
  }
}

Evaluation Tracker::evaluate(const Eigen::VectorXd& x) {
  Eigen::VectorXd y = clip(x);
  Evaluation e = objective_.evaluate(y);
  record(y, e);
  return e;
}

void Tracker::evaluate_constrained(const Eigen::VectorXd& x, double& f, Eigen::VectorXd* grad_f,
                                   Eigen::VectorXd& c, Eigen::MatrixXd* jac) {
  Eigen::VectorXd y = clip(x);
  objective_.evaluate_constrained(y, f, grad_f, c, jac);
  record(y, objective_.last_evaluation());
}

OptimizationResult Tracker::result(const std::string& stop_reason) const {
  OptimizationResult r;
  r.best = best_x_;
  r.best_evaluation = best_;
  r.evaluations = evaluations_;
  r.wall_time_s = elapsed();
  r.history = history_;
  r.stop_reason = stop_reason;
  return r;
}

}  // namespace receptune
