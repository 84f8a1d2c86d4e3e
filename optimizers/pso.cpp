#include "pso.hpp"

#include <algorithm>
#include <cmath>

#include <receptune/error.hpp>
#include <receptune/registry.hpp>

namespace receptune {

void PsoOptions::describe(sdk::OptionTable& t) {
  PsoOptions& o = *this;
  const auto positive = [](double v) { return v > 0.0; };
  t.integer("swarm_size", o.swarm_size, [](long v) { return v >= 2 && v <= sdk::kMaxPopulation; },
            "an integer in [2, 1000000]");
  t.choice("topology", o.topology, {"gbest", "lbest"});
  t.integer("neighbours", o.neighbours, [](long v) { return v >= 1 && v <= sdk::kMaxPopulation; },
            "an integer in [1, 1000000]");
  t.real("chi", o.chi, [](double v) { return v > 0.0 && v <= 1.0; }, "a number in (0, 1]");
  t.real("c1", o.c1, positive, "a number > 0");
  t.real("c2", o.c2, positive, "a number > 0");
  t.real("vmax_fraction", o.vmax_fraction, [](double v) { return v >= 0.0; },
         "a number >= 0 (0 disables clamping)");
  t.integer("stall_generations", o.stall_generations, [](long v) { return v >= -1; },
            "an integer >= 0 (0 disables the stall stop), or -1 (the default rule)");
  t.real("stall_tol", o.stall_tol, [](double v) { return v >= 0.0; }, "a number >= 0");
  t.real("collapse_tol", o.collapse_tol, [](double v) { return v >= 0.0 || v == -1.0; },
         "a number >= 0 (0 disables the collapse stop), or -1 (the default rule)");
}

void PsoOptions::validate() const {
  if (topology == "lbest" && 2 * neighbours + 1 > swarm_size)
    throw Error("pso: option 'neighbours' = " + std::to_string(neighbours) +
                " makes a ring neighbourhood larger than 'swarm_size' = " +
                std::to_string(swarm_size));
}

namespace {
const char* const kDescription =
    "particle swarm, Clerc-Kennedy constriction (chi 0.7298, c1 = c2 = 2.05), gbest or "
    "lbest ring, Deb's feasibility rules";
}  // namespace

std::string ParticleSwarm::description() const { return kDescription; }

OptimizationResult ParticleSwarm::minimize(Tracker& tracker) {
  const PsoOptions& o = options_;
  o.validate();
  sdk::Random random(tracker.options().seed);
  const int n = static_cast<int>(o.swarm_size);
  const int dim = tracker.dimension();
  const Eigen::VectorXd& lower = tracker.lower();
  const Eigen::VectorXd& upper = tracker.upper();
  const Eigen::VectorXd vmax = o.vmax_fraction * (upper - lower);

  std::vector<Eigen::VectorXd> x;  // positions
  std::vector<Evaluation> pe;      // evaluations of the personal bests
  if (!sdk::evaluate_initial(tracker, random, n, "pso", x, pe))
    return tracker.exhausted();
  std::vector<Eigen::VectorXd> p = x;  // personal bests
  std::vector<Eigen::VectorXd> v(n, Eigen::VectorXd(dim));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < dim; ++j) v[i][j] = 0.5 * (random.uniform(lower[j], upper[j]) - x[i][j]);

  std::vector<Evaluation> xe(n);  // evaluations of the current positions
  std::vector<int> guide(n);  // index of the neighbourhood best of each particle
  sdk::StallCounter stall(tracker, sdk::rule_setting(tracker, o.stall_generations, sdk::kDefaultStallGenerations), o.stall_tol);
  const double collapse = sdk::rule_setting(tracker, o.collapse_tol, sdk::kDefaultCollapseTol);
  for (;;) {
    // Neighbourhood bests from the personal bests (gbest: one for everybody).
    const int global = sdk::best_index(pe);
    if (stall.update(pe[global])) return tracker.result(stall.reason(), RunStatus::stalled);
    if (collapse > 0.0 && sdk::population_spread(tracker, p) <= collapse)
      return tracker.result("swarm collapsed (personal bests within " + sdk::format_number(collapse) + " of the box)",
                            RunStatus::converged);
    for (int i = 0; i < n; ++i) {
      if (o.topology == "gbest") {
        guide[i] = global;
        continue;
      }
      int best = i;
      for (long k = -o.neighbours; k <= o.neighbours; ++k) {
        const int m = static_cast<int>(((i + k) % n + n) % n);
        if (better(pe[m], pe[best])) best = m;
      }
      guide[i] = best;
    }

    // Move every particle, then evaluate.
    for (int i = 0; i < n; ++i) {
      const Eigen::VectorXd& g = p[guide[i]];
      for (int j = 0; j < dim; ++j) {
        double vj = o.chi * (v[i][j] + o.c1 * random.uniform() * (p[i][j] - x[i][j]) +
                             o.c2 * random.uniform() * (g[j] - x[i][j]));
        if (o.vmax_fraction > 0.0) vj = std::min(std::max(vj, -vmax[j]), vmax[j]);
        double xj = x[i][j] + vj;
        if (xj < lower[j] || xj > upper[j]) {
          xj = std::min(std::max(xj, lower[j]), upper[j]);
          vj = 0.0;
        }
        v[i][j] = vj;
        x[i][j] = xj;
      }
    }
    if (tracker.done()) return tracker.exhausted();
    tracker.evaluate_batch(x, xe);  // the swarm as one batch
    for (int i = 0; i < n; ++i) {
      const Evaluation& e = xe[i];
      if (!better(pe[i], e)) {
        pe[i] = e;
        p[i] = x[i];
      }
    }
  }
}

RECEPTUNE_REGISTER_OPTIMIZER(ParticleSwarm, "pso", kDescription);

}  // namespace receptune
