#include "de.hpp"

#include <algorithm>
#include <cmath>

#include <receptune/error.hpp>
#include <receptune/registry.hpp>

namespace receptune {

void DeOptions::describe(sdk::OptionTable& t) {
  DeOptions& o = *this;
  const auto unit = [](double v) { return v >= 0.0 && v <= 1.0; };
  t.choice("variant", o.variant, {"rand1bin", "jde"});
  t.integer("population", o.population, [](long v) { return v == 0 || (v >= 4 && v <= sdk::kMaxPopulation); },
            "0 (10 * dimension in [20, 100]) or an integer in [4, 1000000]");
  t.real("F", o.F, [](double v) { return v > 0.0 && v <= 2.0; }, "a number in (0, 2]");
  t.real("CR", o.CR, unit, "a number in [0, 1]");
  t.choice("repair", o.repair, {"bounce", "midpoint"});
  t.real("tau1", o.tau1, unit, "a number in [0, 1]");
  t.real("tau2", o.tau2, unit, "a number in [0, 1]");
  t.real("F_lower", o.F_lower, [](double v) { return v > 0.0 && v <= 2.0; },
         "a number in (0, 2]");
  t.real("F_upper", o.F_upper, [](double v) { return v >= 0.0 && v <= 2.0; },
         "a number in [0, 2]");
  t.integer("stall_generations", o.stall_generations, [](long v) { return v >= -1; },
            "an integer >= 0 (0 disables the stall stop), or -1 (the default rule)");
  t.real("stall_tol", o.stall_tol, [](double v) { return v >= 0.0; }, "a number >= 0");
  t.real("collapse_tol", o.collapse_tol, [](double v) { return v >= 0.0 || v == -1.0; },
         "a number >= 0 (0 disables the collapse stop), or -1 (the default rule)");
}

void DeOptions::validate() const {
  if (variant == "jde" && F_lower + F_upper > 2.0)
    throw Error("de: options 'F_lower' = " + sdk::format_number(F_lower) + " and 'F_upper' = " +
                sdk::format_number(F_upper) + " give jDE factors up to " + sdk::format_number(F_lower + F_upper) +
                "; F_lower + F_upper must be <= 2 (the range of F)");
}

int DeOptions::population_for(int dimension) const {
  if (population > 0) return static_cast<int>(population);
  return std::min(100, std::max(20, 10 * dimension));
}

namespace {
const char* const kDescription =
    "differential evolution DE/rand/1/bin (F 0.5, CR 0.9) or self-adaptive jDE, "
    "bounce-back repair, Deb's feasibility rules";
}  // namespace

std::string DifferentialEvolution::description() const { return kDescription; }

OptimizationResult DifferentialEvolution::minimize(Tracker& tracker) {
  const DeOptions& o = options_;
  o.validate();
  sdk::Random random(tracker.options().seed);
  const int dim = tracker.dimension();
  const int n = o.population_for(dim);
  const Eigen::VectorXd& lower = tracker.lower();
  const Eigen::VectorXd& upper = tracker.upper();
  const bool jde = o.variant == "jde";
  const bool bounce = o.repair == "bounce";

  std::vector<Eigen::VectorXd> x;
  std::vector<Evaluation> e;
  if (!sdk::evaluate_initial(tracker, random, n, "de", x, e))
    return tracker.exhausted();
  std::vector<double> F(n, o.F), CR(n, o.CR);  // per individual (constant for rand1bin)

  std::vector<Eigen::VectorXd> trial(n, Eigen::VectorXd(dim));
  std::vector<double> trial_F(n), trial_CR(n);
  std::vector<Evaluation> te(n);
  sdk::StallCounter stall(tracker, sdk::rule_setting(tracker, o.stall_generations, sdk::kDefaultStallGenerations), o.stall_tol);
  const double collapse = sdk::rule_setting(tracker, o.collapse_tol, sdk::kDefaultCollapseTol);
  for (;;) {
    if (stall.update(e[sdk::best_index(e)])) return tracker.result(stall.reason(), RunStatus::stalled);
    if (collapse > 0.0 && sdk::population_spread(tracker, x) <= collapse)
      return tracker.result("population collapsed (spread <= " + sdk::format_number(collapse) + " of the box)",
                            RunStatus::converged);

    // Build every trial from the current generation.
    for (int i = 0; i < n; ++i) {
      int r1, r2, r3;
      do r1 = static_cast<int>(random.index(n)); while (r1 == i);
      do r2 = static_cast<int>(random.index(n)); while (r2 == i || r2 == r1);
      do r3 = static_cast<int>(random.index(n)); while (r3 == i || r3 == r1 || r3 == r2);
      double f = F[i], cr = CR[i];
      if (jde) {
        if (random.chance(o.tau1)) f = o.F_lower + random.uniform() * o.F_upper;
        if (random.chance(o.tau2)) cr = random.uniform();
      }
      trial_F[i] = f;
      trial_CR[i] = cr;
      const int j_rand = static_cast<int>(random.index(dim));
      Eigen::VectorXd& u = trial[i];
      for (int j = 0; j < dim; ++j) {
        if (j != j_rand && !random.chance(cr)) {
          u[j] = x[i][j];
          continue;
        }
        double value = x[r1][j] + f * (x[r2][j] - x[r3][j]);
        if (bounce) {
          value = sdk::bounce_back(value, x[r1][j], lower[j], upper[j], random);
        } else if (value < lower[j] || value > upper[j]) {
          value = 0.5 * (x[i][j] + (value < lower[j] ? lower[j] : upper[j]));  // midpoint to the bound
        }
        u[j] = value;
      }
    }
    // Evaluate and select.
    if (tracker.done()) return tracker.exhausted();
    tracker.evaluate_batch(trial, te);  // the trials as one batch
    for (int i = 0; i < n; ++i) {
      if (!better(e[i], te[i])) {
        std::swap(x[i], trial[i]);
        e[i] = te[i];
        F[i] = trial_F[i];
        CR[i] = trial_CR[i];
      }
    }
  }
}

RECEPTUNE_REGISTER_OPTIMIZER(DifferentialEvolution, "de", kDescription);

}  // namespace receptune
