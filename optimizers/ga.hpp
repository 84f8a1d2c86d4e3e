#pragma once
// "ga": the genetic algorithm of the PID/IAE paper and its thesis (method.md section 5, F3/F4),
// plus the small pieces every population-based optimizer here shares (namespace evo: portable
// random numbers, Deb's feasibility rules, the option table, the initial population). pso.hpp and
// de.hpp include this header for those.
//
// The GA, generation by generation:
//   generation 0: the framework's detuned seeds (RunOptions::initial_population, method.md
//     section 5) followed by points drawn uniformly in the box, `population` in all;
//   generation g >= 1: the `elite_count` best individuals survive unchanged (not re-evaluated:
//     the objective is deterministic), the other population - elite_count are children: two
//     parents by tournament (or linear-rank) selection, BLX-alpha (or whole-arithmetic) crossover
//     with probability crossover_rate (else a copy of the first parent), then gaussian mutation
//     of each gene with probability mutation_rate, sigma_j = mutation_scale * (upper_j - lower_j)
//     * mutation_decay^g (independent of the budget: the F3 run is 20 generations whatever
//     the budget), clipped into the box.
//   So generation g has used population + g * (population - elite_count) evaluations.
//
// Ranking (option `ranking`):
//   auto (default): lexicographic when Objective::tangency_constrained() (F3), else feasibility;
//   lexicographic (the papers' F3 GA): stable before unstable, then by the tangency h
//     with every h <= h_tol counting as equal (F3 asks h <= eps, not h minimal), then by the
//     objective (IAE), then by fitness;
//   fitness: by Evaluation::fitness alone (the thesis' weighted F4 with its penalties);
//   feasibility: Deb's rules (feasible before infeasible; among feasible lower fitness; among
//     infeasible lower violation). This is the right choice for F4/F5, where the constraints
//     (stability, the Ms circle) are explicit and the fitness is the performance index.
//
// Stopping rules, checked after every generation (the first that holds ends the run):
//   (a) ranking = lexicographic only: the best is stable with h <= h_tol and at least
//       min_generations generations ran (the F3 GA's rule);
//   (b) the sample variance (n - 1) of the best's fitness over the last variance_window
//       generations (generation 0 included) is below variance_tol (the thesis' rule), the best
//       is stable and at least min_generations generations ran (our additions: a population
//       stagnating among unstable candidates has not converged to a design, and the F3 run
//       must not end before its 20 generations on a stagnation of the penalised fitness);
//   (c) the evaluation budget or the time limit (Tracker::done(); checked before every
//       evaluation, so the budget is never exceeded and a generation may be cut short).
//
// The returned design is the Tracker's best (feasible first, then fitness), as for every
// optimizer. In lexicographic mode the formulation should make the two agree among feasible
// points, e.g. F3: violation = max(0, h - eps) (+ instability), fitness = IAE + penalties.
// Note that the 20-generation F3 stop is crude: on the F3-like toy of the tests the IAE-like
// objective at the stop is 1e-4 .. 1 above the constrained optimum (seeds 1..10), while 200
// generations reach 1e-4 on every seed; raise min_generations when the IAE matters.
#include <cstdint>
#include <functional>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <receptune/optimizer.hpp>

namespace receptune {
namespace evo {

/// Portable random numbers: std::mt19937_64 is fully specified by the standard, its
/// distributions are not (libstdc++ and libc++ differ), so uniform/normal/index are ours and a
/// seed gives the same stream on every platform.
class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1), 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  /// Standard normal (Box-Muller; the second value of each pair is kept for the next call).
  double normal();
  /// Uniform integer in [0, n), unbiased (rejection of the incomplete top range). n >= 1.
  std::size_t index(std::size_t n);
  bool chance(double p) { return uniform() < p; }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

/// Deb's feasibility rules (Deb 2000), the ranking used by pso and de and by ga in
/// `ranking = feasibility`: feasible before infeasible; among feasible, lower fitness; among
/// infeasible, stable before unstable (so that a formulation need not fold the Nyquist verdict
/// into `violation`), then lower violation, then lower fitness.
bool deb_better(const Evaluation& a, const Evaluation& b);

/// Hyperparameters as text: each optimizer lists its fields once (key, reference, check) and gets
/// set_option() and options() from the table. Messages name the optimizer, the key and the value.
class OptionTable {
 public:
  explicit OptionTable(std::string optimizer) : optimizer_(std::move(optimizer)) {}
  /// `rule` describes the accepted range in the error message, e.g. "an integer >= 2".
  void integer(const std::string& key, long& value, std::function<bool(long)> ok,
               const std::string& rule);
  void real(const std::string& key, double& value, std::function<bool(double)> ok,
            const std::string& rule);
  void choice(const std::string& key, std::string& value, std::vector<std::string> choices);
  void set(const std::string& key, const std::string& text) const;
  std::map<std::string, std::string> values() const;

 private:
  template <class T>
  void number(const std::string& key, T& value, std::function<bool(T)> ok,
              const std::string& rule);
  struct Entry {
    std::string key;
    std::function<void(const std::string&)> set;
    std::function<std::string()> get;
  };
  [[noreturn]] void bad_value(const std::string& key, const std::string& text,
                              const std::string& rule) const;
  std::string optimizer_;
  std::vector<Entry> entries_;
};

/// tracker.evaluate(x) with any non-finite field replaced by the worst value (DBL_MAX), so that a
/// formulation breaking the finite-Evaluation contract ranks last instead of corrupting a sort.
Evaluation evaluate(Tracker& tracker, const Eigen::VectorXd& x);

/// An optimizer whose hyperparameters live in an `Options` struct with a member
/// `void describe(OptionTable&)` listing every field: set_option() and options() come from it.
template <class Options>
class TabledOptimizer : public Optimizer {
 public:
  void set_option(const std::string& key, const std::string& value) override {
    OptionTable table(name());
    options_.describe(table);
    table.set(key, value);
  }
  std::map<std::string, std::string> options() const override {
    Options copy = options_;  // describe() binds references; the listing only reads them
    OptionTable table(name());
    copy.describe(table);
    return table.values();
  }
  const Options& settings() const { return options_; }

 protected:
  Options options_;
};

/// Throws Error unless the tracker's box is finite with lower <= upper and dimension >= 1.
void check_box(const Tracker& tracker, const std::string& optimizer);

/// `count` starting points: the RunOptions::initial_population points first (clipped into the
/// box; extra ones beyond `count` are ignored), then uniform draws in the box. Throws Error for a
/// seed of the wrong dimension.
std::vector<Eigen::VectorXd> initial_points(const Tracker& tracker, Random& random, int count,
                                            const std::string& optimizer);

/// Shortest faithful text of a number ("%.15g"), for option listings and messages.
std::string format_number(double v);

/// Fills x with initial_points() and e with their evaluations; false when the tracker ran out
/// first (the caller then returns tracker.result(exhausted_reason(tracker))).
bool evaluate_initial(Tracker& tracker, Random& random, int count, const std::string& optimizer,
                      std::vector<Eigen::VectorXd>& x, std::vector<Evaluation>& e);

/// Index of the best of `e` under Deb's rules (the first of equals).
int best_index(const std::vector<Evaluation>& e);

/// "evaluation budget exhausted" or "time limit reached", whichever made tracker.done() true.
std::string exhausted_reason(const Tracker& tracker);

/// Optional stop of pso/de: no improvement of the best (Deb's rules, by more than
/// tol * (1 + |value|) in fitness, or in violation while infeasible) in `generations` successive
/// generations. generations = 0 disables it.
class StallCounter {
 public:
  StallCounter(long generations, double tol) : generations_(generations), tol_(tol) {}
  /// Feed the best of the generation just finished; true when the run should stop.
  bool update(const Evaluation& best);
  /// The stop reason, "no improvement in N generations".
  std::string reason() const;

 private:
  long generations_;
  double tol_;
  bool has_reference_ = false;
  Evaluation reference_;
  long stalled_ = 0;
};

}  // namespace evo

/// The GA's hyperparameters, defaults as the papers' GA (population 100, >= 20 generations,
/// h <= 1e-5, variance of the last 10 bests < 1e-7); elite_count 5 and crossover_rate 0.8 are
/// MATLAB ga's defaults (5 % elites, crossover fraction 0.8), which the thesis used.
struct GaOptions {
  long population = 100;
  long elite_count = 5;
  std::string selection = "tournament";  ///< tournament | rank (linear ranking)
  long tournament_size = 2;
  double rank_pressure = 1.8;            ///< linear ranking: expected copies of the best, in [1, 2]
  std::string crossover = "blx";         ///< blx (BLX-alpha) | arithmetic (whole arithmetic)
  double crossover_rate = 0.8;
  double blx_alpha = 0.5;
  double mutation_rate = 0.2;            ///< per-gene probability of a gaussian mutation
  double mutation_scale = 0.1;           ///< initial sigma as a fraction of the box width
  double mutation_decay = 0.97;          ///< sigma is multiplied by this every generation
  /// auto (default: lexicographic when the objective is tangency-constrained, i.e. F3, else
  /// feasibility) | lexicographic | fitness | feasibility
  std::string ranking = "auto";
  double h_tol = 1e-5;                   ///< stop (a) and the lexicographic tangency threshold
  long min_generations = 20;             ///< stop (a)
  long variance_window = 10;             ///< stop (b): generations in the window (>= 2)
  double variance_tol = 1e-7;            ///< stop (b); 0 disables it

  /// Binds every field to its key and accepted range.
  void describe(evo::OptionTable& table);
  /// Cross-field checks (elite_count < population, tournament_size <= population); throws Error.
  void validate() const;
};

class GeneticAlgorithm : public evo::TabledOptimizer<GaOptions> {
 public:
  std::string name() const override { return "ga"; }
  std::string description() const override;
  OptimizationResult minimize(Tracker& tracker) override;
};

}  // namespace receptune
