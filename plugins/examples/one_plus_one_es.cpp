// Example optimizer plugin "one_plus_one_es": the (1+1)-evolution strategy with Rechenberg's 1/5th
// success rule, in its per-step form (Auger & Hansen, "Tutorial on evolution strategies"):
//     y = x + sigma (upper - lower) .* N(0, I), clipped into the box; y replaces x unless worse;
//     sigma *= exp(1/d) when y is better, sigma *= exp(-1/(4d)) otherwise,  d = sqrt(n + 1),
// so sigma stays constant when one step in five succeeds. The parent is the best of the
// starting points: the design's seeds, else a Latin hypercube sample of n + 1 points, evaluated
// as one batch. Every point goes through the Tracker (it counts, enforces the budget and keeps
// the best); the seed fixes the whole run.
//
// Written only against the installed optimizer SDK (receptune/sdk.hpp, docs/plugins.md): its
// option table, portable random numbers, box helpers, Latin hypercube sampling and batches.
#include <cmath>

#include <receptune/plugin.hpp>
#include <receptune/sdk.hpp>

namespace {

using namespace receptune;

const char* const kDescription = "(1+1)-ES with the 1/5th success rule (options sigma0, sigma_min)";

struct EsOptions {
  double sigma0 = 0.1;      ///< initial step, as a fraction of the box width per coordinate
  double sigma_min = 1e-9;  ///< stop when the step has collapsed below this
  void describe(sdk::OptionTable& t) {
    const auto positive = [](double v) { return v > 0.0; };
    t.real("sigma0", sigma0, positive, "a number > 0");
    t.real("sigma_min", sigma_min, positive, "a number > 0");
  }
};

class OnePlusOneEs final : public sdk::TabledOptimizer<EsOptions> {
 public:
  std::string name() const override { return "one_plus_one_es"; }
  std::string description() const override { return kDescription; }
  void validate(const Objective&) const override {
    if (options_.sigma_min >= options_.sigma0)
      throw Error("one_plus_one_es: option 'sigma_min' = " + sdk::format_number(options_.sigma_min) +
                  " must be smaller than 'sigma0' = " + sdk::format_number(options_.sigma0));
  }

  OptimizationResult minimize(Tracker& tracker) override {
    const EsOptions& o = options_;
    const Eigen::VectorXd& lo = tracker.lower();
    const Eigen::VectorXd& hi = tracker.upper();
    const int n = tracker.dimension();
    sdk::Random rng(tracker.options().seed);  // portable: same stream on every platform

    // Parent: the best of the starting points, evaluated as one batch (threads).
    std::vector<Eigen::VectorXd> starts = sdk::initial_points(
        tracker, rng, static_cast<int>(tracker.options().initial_population.size()), name());
    if (starts.empty()) starts = sdk::latin_hypercube(n + 1, lo, hi, rng);
    std::vector<Evaluation> e;
    if (tracker.done()) return tracker.exhausted();
    tracker.evaluate_batch(starts, e);
    const int first = sdk::best_index(e);
    Eigen::VectorXd x = starts[first];
    Evaluation ex = e[first];

    const double d = std::sqrt(n + 1.0);
    double sigma = o.sigma0;
    Eigen::VectorXd y(n);
    while (!tracker.done()) {
      if (sigma < o.sigma_min) return tracker.result("step size below sigma_min", RunStatus::converged);
      for (int i = 0; i < n; ++i) y[i] = x[i] + sigma * (hi[i] - lo[i]) * rng.normal();
      sdk::clip_into_box(y, lo, hi);
      const Evaluation ey = tracker.evaluate(y);
      sigma *= std::exp(better(ey, ex) ? 1.0 / d : -0.25 / d);
      if (!better(ex, ey)) x = y, ex = ey;  // accept ties: lets the search drift across plateaus
    }
    return tracker.exhausted();
  }
};

}  // namespace

RECEPTUNE_PLUGIN(registrar) { registrar.add_optimizer<OnePlusOneEs>("one_plus_one_es", kDescription); }
