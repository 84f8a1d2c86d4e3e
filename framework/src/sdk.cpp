// The optimizer SDK's compiled parts (receptune/sdk/options.hpp, population.hpp, restart.hpp).
#include <receptune/sdk/options.hpp>
#include <receptune/sdk/population.hpp>
#include <receptune/sdk/restart.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <receptune/error.hpp>
#include <receptune/sdk/box.hpp>

namespace receptune::sdk {

// ---------------------------------------------------------------- OptionTable

std::string format_number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.15g", v);
  return buffer;
}

namespace {

bool parse(const std::string& text, double& out) {
  if (text.empty()) return false;
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && std::isfinite(out);
}

bool parse(const std::string& text, long& out) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtol(text.c_str(), &end, 10);
  return end == text.c_str() + text.size() && errno == 0;
}

std::string text_of(double v) { return format_number(v); }
std::string text_of(long v) { return std::to_string(v); }

}  // namespace

void OptionTable::bad_value(const std::string& key, const std::string& text,
                            const std::string& rule) const {
  throw Error(optimizer_ + ": option '" + key + "' = '" + text + "' is invalid: expected " + rule);
}

template <class T>
void OptionTable::number(const std::string& key, T& value, std::function<bool(T)> ok,
                         const std::string& rule) {
  entries_.push_back({key,
                      [this, key, &value, ok, rule](const std::string& text) {
                        T v{};
                        if (!parse(text, v) || !ok(v)) bad_value(key, text, rule);
                        value = v;
                      },
                      [&value]() { return text_of(value); }});
}

void OptionTable::integer(const std::string& key, long& value, std::function<bool(long)> ok,
                          const std::string& rule) {
  number(key, value, std::move(ok), rule);
}

void OptionTable::real(const std::string& key, double& value, std::function<bool(double)> ok,
                       const std::string& rule) {
  number(key, value, std::move(ok), rule);
}

void OptionTable::choice(const std::string& key, std::string& value,
                         std::vector<std::string> choices) {
  std::string rule = "one of";
  for (std::size_t i = 0; i < choices.size(); ++i) rule += (i ? " | " : " ") + choices[i];
  entries_.push_back({key,
                      [this, key, &value, choices, rule](const std::string& text) {
                        if (std::find(choices.begin(), choices.end(), text) == choices.end())
                          bad_value(key, text, rule);
                        value = text;
                      },
                      [&value]() { return value; }});
}

void OptionTable::set(const std::string& key, const std::string& text) const {
  for (const Entry& entry : entries_) {
    if (entry.key == key) {
      entry.set(text);
      return;
    }
  }
  std::string known;
  for (const Entry& entry : entries_) known += (known.empty() ? "" : ", ") + entry.key;
  throw Error(optimizer_ + ": unknown option '" + key + "' (= '" + text + "'); known options: " +
              known);
}

std::map<std::string, std::string> OptionTable::values() const {
  std::map<std::string, std::string> out;
  for (const Entry& entry : entries_) out[entry.key] = entry.get();
  return out;
}

// ---------------------------------------------------------------- population helpers

std::vector<Eigen::VectorXd> initial_points(const Tracker& tracker, Random& random, int count,
                                            const std::string& optimizer) {
  const auto& seeds = tracker.options().initial_population;
  const int dim = tracker.dimension();
  std::vector<Eigen::VectorXd> points;
  points.reserve(count);
  for (std::size_t k = 0; k < seeds.size() && static_cast<int>(points.size()) < count; ++k) {
    if (seeds[k].size() != dim)
      throw Error(optimizer + ": initial population point " + std::to_string(k) + " has " +
                  std::to_string(seeds[k].size()) + " components, the problem has " +
                  std::to_string(dim));
    if (!seeds[k].allFinite())
      throw Error(optimizer + ": initial population point " + std::to_string(k) + " is not finite");
    points.push_back(tracker.clip(seeds[k]));
  }
  while (static_cast<int>(points.size()) < count) points.push_back(random_point(random, tracker.lower(), tracker.upper()));
  return points;
}

bool evaluate_initial(Tracker& tracker, Random& random, int count, const std::string& optimizer,
                      std::vector<Eigen::VectorXd>& x, std::vector<Evaluation>& e) {
  x = initial_points(tracker, random, count, optimizer);
  e.assign(count, Evaluation{});
  if (tracker.done()) return false;
  tracker.evaluate_batch(x, e);  // one batch (threads); StopRequest when the budget cuts it
  return true;
}

int best_index(const std::vector<Evaluation>& e) {
  int best = 0;
  for (int i = 1; i < static_cast<int>(e.size()); ++i)
    if (better(e[i], e[best])) best = i;
  return best;
}

std::string StallCounter::reason() const {
  return "no improvement in " + std::to_string(generations_) + " generations";
}

bool improves(const Evaluation& now, const Evaluation& before, double tol, double target) {
  if (now.feasible() != before.feasible()) return better(now, before);
  if (now.feasible() && before.fitness <= target) return false;  // the goal was already met
  if (now.feasible() && now.fitness <= target) return true;      // ... and is met now
  const double a = now.feasible() ? now.fitness : now.violation;
  const double b = before.feasible() ? before.fitness : before.violation;
  return a < b - tol * (1.0 + std::abs(b));
}

double population_spread(const Tracker& tracker, const std::vector<Eigen::VectorXd>& x) {
  double spread = 0.0;
  if (x.empty()) return spread;
  for (int j = 0; j < tracker.dimension(); ++j) {
    const double width = tracker.upper()[j] - tracker.lower()[j];
    if (!(width > 0.0)) continue;
    double lo = x[0][j], hi = x[0][j];
    for (const Eigen::VectorXd& p : x) {
      lo = std::min(lo, p[j]);
      hi = std::max(hi, p[j]);
    }
    spread = std::max(spread, (hi - lo) / width);
  }
  return spread;
}

bool EvaluationStall::check(const Tracker& tracker) {
  if (window_ <= 0 || !tracker.has_best()) return false;
  if (!has_reference_ || improves(tracker.best_evaluation(), reference_, tol_, tracker.problem().target_value())) {
    has_reference_ = true;
    reference_ = tracker.best_evaluation();
    since_ = tracker.evaluations();
    return false;
  }
  return tracker.evaluations() - since_ >= window_;
}

std::string EvaluationStall::reason() const {
  return "no improvement in the last " + std::to_string(window_) + " evaluations";
}

bool StallCounter::update(const Evaluation& best) {
  if (generations_ <= 0) return false;
  if (!has_reference_) {
    has_reference_ = true;
    reference_ = best;
    return false;
  }
  const bool improved = improves(best, reference_, tol_, target_);
  if (improved) {
    reference_ = best;
    stalled_ = 0;
    return false;
  }
  return ++stalled_ >= generations_;
}

// ---------------------------------------------------------------- restarts

StartPoints::StartPoints(const Tracker& tracker, std::uint64_t seed, const std::string& optimizer)
    : tracker_(tracker), random_(seed) {
  const int seeds = static_cast<int>(tracker.options().initial_population.size());
  seeds_ = initial_points(tracker, random_, seeds, optimizer);  // checked and clipped
}

Eigen::VectorXd StartPoints::next() {
  const long k = used_++;
  if (k < static_cast<long>(seeds_.size())) return seeds_[k];
  return random_point(random_, tracker_.lower(), tracker_.upper());
}

RunStatus Restarts::run(Tracker& tracker, const std::function<StartOutcome(long)>& start) {
  RunStatus status = RunStatus::finished;
  for (;;) {
    if (tracker.done()) {
      last_ = exhausted_reason(tracker);
      return tracker.exhausted().status;
    }
    if (starts_ > 0 && restarts_ >= 0 && starts_ > restarts_) return status;
    const long before = tracker.evaluations();
    const bool had_best = tracker.has_best();
    const Evaluation best_before = tracker.best_evaluation();
    const bool from_seed = points_ && points_->next_is_seed();
    const StartOutcome outcome = start(starts_++);
    last_ = outcome.cut ? exhausted_reason(tracker) : outcome.text;
    status = outcome.cut ? tracker.exhausted().status : outcome.status;
    if (!outcome.cut) ++outcomes_[outcome.text];
    if (tracker.evaluations() == before) return status;  // a start that evaluates nothing: no progress
    if (stall_starts_ > 0 && !outcome.cut) {
      const bool improved = tracker.has_best() &&
                            (!had_best || improves(tracker.best_evaluation(), best_before, stall_tol_,
                                                   tracker.problem().target_value()));
      stalled_ = improved ? 0 : stalled_ + 1;
      if (!improved && from_seed) points_->drop_seeds();
      if (stalled_ >= stall_starts_) {
        last_ = outcome.text + "; no better point in the last " + std::to_string(stall_starts_) + " starts";
        return RunStatus::stalled;
      }
    }
  }
}

std::string Restarts::summary() const {
  std::string text = std::to_string(starts_) + (starts_ == 1 ? " start" : " starts");
  if (starts_ < 2 || outcomes_.empty()) return text;
  std::string list;
  for (const auto& [outcome, count] : outcomes_) list += (list.empty() ? "" : ", ") + outcome + " " + std::to_string(count);
  return text + " (" + list + ")";
}

}  // namespace receptune::sdk
