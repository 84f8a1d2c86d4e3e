#include "ga.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <receptune/error.hpp>
#include <receptune/registry.hpp>

namespace receptune {


// ================================================================ GA

void GaOptions::describe(sdk::OptionTable& t) {
  GaOptions& o = *this;
  const auto unit = [](double v) { return v >= 0.0 && v <= 1.0; };
  t.integer("population", o.population, [](long v) { return v >= 2 && v <= sdk::kMaxPopulation; },
            "an integer in [2, 1000000]");
  t.integer("elite_count", o.elite_count, [](long v) { return v >= 0 && v <= sdk::kMaxPopulation; },
            "an integer in [0, 1000000]");
  t.choice("selection", o.selection, {"tournament", "rank"});
  t.integer("tournament_size", o.tournament_size, [](long v) { return v >= 1 && v <= sdk::kMaxPopulation; },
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
  t.integer("variance_window", o.variance_window, [](long v) { return v >= 2 && v <= sdk::kMaxPopulation; },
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
  sdk::Random random(tracker.options().seed);
  const int n = static_cast<int>(o.population);
  const int elites = static_cast<int>(o.elite_count);
  const int dim = tracker.dimension();
  const Eigen::VectorXd width = tracker.upper() - tracker.lower();
  const bool feasible_stop = o.feasible_stop == "on";

  std::vector<Eigen::VectorXd> x;
  std::vector<Evaluation> e;
  if (!sdk::evaluate_initial(tracker, random, n, "ga", x, e))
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
                              sdk::format_number(o.variance_tol) + " after " +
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
