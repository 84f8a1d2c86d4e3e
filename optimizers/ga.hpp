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
// Ranking: the gate's one rule (optimizer.hpp: feasible first, then lower violation, then lower
//   f). For F3 (formulation.hpp: c = [instability, h - eps]) this is the papers' lexicographic
//   order: stable before unstable, then h with every h <= eps equal, then the IAE.
//
// Stopping rules, checked after every generation (the first that holds ends the run):
//   (a) option feasible_stop = on (the F3 GA's rule, off by default): the best is feasible and
//       at least min_generations generations ran;
//   (b) the sample variance (n - 1) of the best's fitness over the last variance_window
//       generations (generation 0 included) is below variance_tol (the thesis' rule), the best
//       is feasible and at least min_generations generations ran (a population stagnating
//       among infeasible candidates has not converged to a design);
//   (c) the evaluation budget or the time limit (the gate refuses past them; a generation may
//       be cut short).
// The returned design is the gate's best, as for every optimizer.
#include <cstdint>
#include <functional>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <receptune/optimizer.hpp>
#include <receptune/sdk/random.hpp>

namespace receptune {
namespace evo {

/// Portable random numbers (the SDK's, receptune/sdk/random.hpp).
using Random = sdk::Random;

/// Upper bound of every size option (populations, swarms, windows): a bigger one is refused
/// with a one-line error instead of an allocation failure.
constexpr long kMaxPopulation = 1000000;

/// The project's one ranking rule (optimizer.hpp: feasible, violation, f), under its old name.
inline bool deb_better(const Evaluation& a, const Evaluation& b) { return better(a, b); }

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

/// tracker.evaluate(x) (the gate guarantees finite fields; kept for the optimizers' call sites).
inline Evaluation evaluate(Tracker& tracker, const Eigen::VectorXd& x) { return tracker.evaluate(x); }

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

/// `count` starting points: the RunOptions::initial_population points first (clipped into the
/// box; extra ones beyond `count` are ignored), then uniform draws in the box. Throws Error for a
/// seed of the wrong dimension.
std::vector<Eigen::VectorXd> initial_points(const Tracker& tracker, Random& random, int count,
                                            const std::string& optimizer);

/// Shortest faithful text of a number ("%.15g"), for option listings and messages.
std::string format_number(double v);

/// Fills x with initial_points() and e with their evaluations; false when the tracker ran out
/// first (the caller then returns tracker.exhausted()).
bool evaluate_initial(Tracker& tracker, Random& random, int count, const std::string& optimizer,
                      std::vector<Eigen::VectorXd>& x, std::vector<Evaluation>& e);

/// Index of the best of `e` under Deb's rules (the first of equals).
int best_index(const std::vector<Evaluation>& e);

/// "evaluation budget exhausted" or "time limit reached", whichever made tracker.done() true.
inline std::string exhausted_reason(const Tracker& tracker) {
  return tracker.evaluations() >= tracker.options().budget ? "evaluation budget exhausted" : "time limit reached";
}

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
  std::string feasible_stop = "off";     ///< on | off: stop (a)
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
  void validate(const Objective&) const override { options_.validate(); }
  OptimizationResult minimize(Tracker& tracker) override;
};

}  // namespace receptune
