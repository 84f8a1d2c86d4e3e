#include "ga.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numeric>

#include <receptune/error.hpp>
#include <receptune/registry.hpp>

namespace receptune {
namespace evo {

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
  while (static_cast<int>(points.size()) < count) {
    Eigen::VectorXd x(dim);
    for (int j = 0; j < dim; ++j) x[j] = random.uniform(tracker.lower()[j], tracker.upper()[j]);
    points.push_back(std::move(x));
  }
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
    if (deb_better(e[i], e[best])) best = i;
  return best;
}

std::string StallCounter::reason() const {
  return "no improvement in " + std::to_string(generations_) + " generations";
}

bool StallCounter::update(const Evaluation& best) {
  if (generations_ <= 0) return false;
  if (!has_reference_) {
    has_reference_ = true;
    reference_ = best;
    return false;
  }
  bool improved = false;
  if (best.feasible() != reference_.feasible()) {
    improved = deb_better(best, reference_);
  } else {
    const double now = best.feasible() ? best.fitness : best.violation;
    const double before = reference_.feasible() ? reference_.fitness : reference_.violation;
    improved = now < before - tol_ * (1.0 + std::abs(before));
  }
  if (improved) {
    reference_ = best;
    stalled_ = 0;
    return false;
  }
  return ++stalled_ >= generations_;
}

}  // namespace evo

// ================================================================ GA

void GaOptions::describe(evo::OptionTable& t) {
  GaOptions& o = *this;
  const auto unit = [](double v) { return v >= 0.0 && v <= 1.0; };
  t.integer("population", o.population, [](long v) { return v >= 2 && v <= evo::kMaxPopulation; },
            "an integer in [2, 1000000]");
  t.integer("elite_count", o.elite_count, [](long v) { return v >= 0 && v <= evo::kMaxPopulation; },
            "an integer in [0, 1000000]");
  t.choice("selection", o.selection, {"tournament", "rank"});
  t.integer("tournament_size", o.tournament_size, [](long v) { return v >= 1 && v <= evo::kMaxPopulation; },
            "an integer in [1, 1000000]");
  t.real("rank_pressure", o.rank_pressure, [](double v) { return v >= 1.0 && v <= 2.0; },
         "a number in [1, 2]");
  t.choice("crossover", o.crossover, {"blx", "arithmetic"});
  t.real("crossover_rate", o.crossover_rate, unit, "a number in [0, 1]");
  t.real("blx_alpha", o.blx_alpha, [](double v) { return v >= 0.0 && v <= 2.0; },
         "a number in [0, 2]");
  t.real("mutation_rate", o.mutation_rate, unit, "a number in [0, 1]");
  t.real("mutation_scale", o.mutation_scale, [](double v) { return v >= 0.0 && v <= 10.0; },
         "a number in [0, 10] (fraction of the box width)");
  t.real("mutation_decay", o.mutation_decay, [](double v) { return v > 0.0 && v <= 1.0; },
         "a number in (0, 1]");
  t.choice("feasible_stop", o.feasible_stop, {"off", "on"});
  t.integer("min_generations", o.min_generations, [](long v) { return v >= 0; },
            "an integer >= 0");
  t.integer("variance_window", o.variance_window, [](long v) { return v >= 2 && v <= evo::kMaxPopulation; },
            "an integer in [2, 1000000]");
  t.real("variance_tol", o.variance_tol, [](double v) { return v >= 0.0; },
         "a number >= 0 (0 disables the variance stop)");
}

namespace {

/// Sample variance (n - 1) of [first, last), n >= 2.
double sample_variance(std::vector<double>::const_iterator first,
                       std::vector<double>::const_iterator last) {
  const double n = static_cast<double>(last - first);
  const double mean = std::accumulate(first, last, 0.0) / n;
  double sum = 0.0;
  for (auto it = first; it != last; ++it) sum += (*it - mean) * (*it - mean);
  return sum / (n - 1.0);
}

}  // namespace

void GaOptions::validate() const {
  if (elite_count >= population)
    throw Error("ga: option 'elite_count' = " + std::to_string(elite_count) +
                " must be smaller than 'population' = " + std::to_string(population));
  if (selection == "tournament" && tournament_size > population)
    throw Error("ga: option 'tournament_size' = " + std::to_string(tournament_size) +
                " exceeds 'population' = " + std::to_string(population));
}

namespace {
const char* const kDescription =
    "genetic algorithm of the PID/IAE paper: elitism, BLX-alpha crossover, gaussian "
    "mutation, feasibility-first ranking, feasible / variance stops";
}  // namespace

std::string GeneticAlgorithm::description() const { return kDescription; }

OptimizationResult GeneticAlgorithm::minimize(Tracker& tracker) {
  const GaOptions& o = options_;
  o.validate();
  evo::Random random(tracker.options().seed);
  const int n = static_cast<int>(o.population);
  const int elites = static_cast<int>(o.elite_count);
  const int dim = tracker.dimension();
  const Eigen::VectorXd width = tracker.upper() - tracker.lower();
  const bool feasible_stop = o.feasible_stop == "on";

  std::vector<Eigen::VectorXd> x;
  std::vector<Evaluation> e;
  if (!evo::evaluate_initial(tracker, random, n, "ga", x, e))
    return tracker.exhausted();

  std::vector<Eigen::VectorXd> next_x(n, Eigen::VectorXd(dim));
  std::vector<Evaluation> next_e(n);
  std::vector<int> order(n);       // order[r] = individual of rank r (0 = best)
  std::vector<int> rank_of(n);     // inverse permutation
  std::vector<double> cumulative(n);  // linear-ranking selection probabilities, by rank
  for (int r = 0; r < n; ++r) {
    const double s = o.rank_pressure;
    const double p = (s - (2.0 * s - 2.0) * r / std::max(1, n - 1)) / n;
    cumulative[r] = (r ? cumulative[r - 1] : 0.0) + p;
  }
  std::vector<double> best_history;  // best's fitness per generation, for stop (b)
  double sigma_factor = o.mutation_scale;  // mutation sigma / box width, decays per generation

  const auto select = [&]() -> int {
    if (o.selection == "rank") {
      const double u = random.uniform() * cumulative.back();
      const int r = static_cast<int>(std::upper_bound(cumulative.begin(), cumulative.end(), u) -
                                     cumulative.begin());
      return order[std::min(r, n - 1)];
    }
    int winner = static_cast<int>(random.index(n));
    for (long k = 1; k < o.tournament_size; ++k) {
      const int challenger = static_cast<int>(random.index(n));
      if (rank_of[challenger] < rank_of[winner]) winner = challenger;
    }
    return winner;
  };

  for (long generation = 0;; ++generation) {
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return better(e[a], e[b]); });
    for (int r = 0; r < n; ++r) rank_of[order[r]] = r;

    // Stopping rules (a) and (b) on the best of this generation.
    const Evaluation& best = e[order[0]];
    if (feasible_stop && generation >= o.min_generations && best.feasible())
      return tracker.result("best is feasible after " + std::to_string(generation) + " generations",
                            RunStatus::converged);
    best_history.push_back(best.fitness);
    if (o.variance_tol > 0.0 && generation >= o.min_generations &&
        static_cast<long>(best_history.size()) >= o.variance_window && best.feasible()) {
      if (sample_variance(best_history.end() - o.variance_window, best_history.end()) <
          o.variance_tol)
        return tracker.result("variance of the best fitness over the last " +
                              std::to_string(o.variance_window) + " generations below " +
                              evo::format_number(o.variance_tol) + " after " +
                              std::to_string(generation) + " generations",
                              RunStatus::stalled);
    }

    // Next generation: elites, then children.
    for (int k = 0; k < elites; ++k) {
      next_x[k] = x[order[k]];
      next_e[k] = e[order[k]];
    }
    sigma_factor *= o.mutation_decay;
    for (int k = elites; k < n; ++k) {
      const Eigen::VectorXd& a = x[select()];
      Eigen::VectorXd& child = next_x[k];
      if (random.chance(o.crossover_rate)) {
        const Eigen::VectorXd& b = x[select()];
        if (o.crossover == "arithmetic") {
          const double lambda = random.uniform();
          child = lambda * a + (1.0 - lambda) * b;
        } else {
          for (int j = 0; j < dim; ++j) {
            const double lo = std::min(a[j], b[j]), hi = std::max(a[j], b[j]);
            const double spread = o.blx_alpha * (hi - lo);
            child[j] = random.uniform(lo - spread, hi + spread);
          }
        }
      } else {
        child = a;
      }
      for (int j = 0; j < dim; ++j) {
        if (random.chance(o.mutation_rate)) child[j] += sigma_factor * width[j] * random.normal();
        child[j] = std::min(std::max(child[j], tracker.lower()[j]), tracker.upper()[j]);
      }
    }
    // The children as one batch (evaluation draws no random numbers: the same run as one by one).
    if (tracker.done()) return tracker.exhausted();
    tracker.evaluate_batch(next_x, elites, n - elites, next_e);
    std::swap(x, next_x);
    std::swap(e, next_e);
  }
}

RECEPTUNE_REGISTER_OPTIMIZER(GeneticAlgorithm, "ga", kDescription);

}  // namespace receptune
