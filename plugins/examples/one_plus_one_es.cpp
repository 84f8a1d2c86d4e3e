// Example optimizer plugin "one_plus_one_es": the (1+1)-evolution strategy with Rechenberg's 1/5th
// success rule, in its per-step form (Auger & Hansen, "Tutorial on evolution strategies"):
//     y = x + sigma (upper - lower) .* N(0, I), clipped into the box; y replaces x unless worse;
//     sigma *= exp(1/d) when y is better, sigma *= exp(-1/(4d)) otherwise,  d = sqrt(n + 1),
// so sigma stays constant when one step in five succeeds. Every point goes through the Tracker
// (it counts, enforces the budget and keeps the best); the seed fixes the whole run.
#include <algorithm>
#include <cmath>
#include <sstream>

#include <receptune/plugin.hpp>
#include <receptune/sdk/random.hpp>

namespace {

using namespace receptune;

const char* const kDescription = "(1+1)-ES with the 1/5th success rule (options sigma0, sigma_min)";

class OnePlusOneEs final : public Optimizer {
 public:
  std::string name() const override { return "one_plus_one_es"; }
  std::string description() const override { return kDescription; }

  void set_option(const std::string& key, const std::string& value) override {
    double* field = key == "sigma0" ? &sigma0_ : key == "sigma_min" ? &sigma_min_ : nullptr;
    if (!field) throw Error("one_plus_one_es: unknown option '" + key + "' (known: sigma0, sigma_min)");
    std::istringstream is(value);
    double v = 0.0;
    if (!(is >> v) || !(is >> std::ws).eof() || !(v > 0.0) || !std::isfinite(v))
      throw Error("one_plus_one_es: option '" + key + "' must be a number > 0 (got '" + value + "')");
    *field = v;
  }
  std::map<std::string, std::string> options() const override {
    return {{"sigma0", text(sigma0_)}, {"sigma_min", text(sigma_min_)}};
  }

  OptimizationResult minimize(Tracker& tracker) override {
    const Eigen::VectorXd& lo = tracker.lower();
    const Eigen::VectorXd& hi = tracker.upper();
    if (!lo.allFinite() || !hi.allFinite()) throw Error("one_plus_one_es: needs a finite search box");
    const int n = tracker.dimension();
    sdk::Random rng(tracker.options().seed);  // portable: same stream on every platform

    // Parent: the best of the starting points (the design's detuned seeds), else a random point.
    Eigen::VectorXd x;
    Evaluation ex;
    for (const Eigen::VectorXd& p : tracker.options().initial_population) {
      if (tracker.done()) return tracker.result("budget used up by the starting points");
      Eigen::VectorXd c = tracker.clip(p);
      const Evaluation e = tracker.evaluate(c);
      if (x.size() == 0 || better(e, ex)) x = c, ex = e;
    }
    if (x.size() == 0) {
      if (tracker.done()) return tracker.result("no budget");
      x.resize(n);
      for (int i = 0; i < n; ++i) x[i] = lo[i] + rng.uniform() * (hi[i] - lo[i]);
      ex = tracker.evaluate(x);
    }

    const double d = std::sqrt(n + 1.0);
    double sigma = sigma0_;
    Eigen::VectorXd y(n);
    while (!tracker.done()) {
      if (sigma < sigma_min_) return tracker.result("step size below sigma_min");
      for (int i = 0; i < n; ++i) y[i] = std::clamp(x[i] + sigma * (hi[i] - lo[i]) * rng.normal(), lo[i], hi[i]);
      const Evaluation ey = tracker.evaluate(y);
      sigma *= std::exp(better(ey, ex) ? 1.0 / d : -0.25 / d);
      if (!better(ex, ey)) x = y, ex = ey;  // accept ties: lets the search drift across plateaus
    }
    return tracker.result("budget or time limit reached");
  }

 private:
  static std::string text(double v) {
    std::ostringstream os;
    os << v;
    return os.str();
  }
  double sigma0_ = 0.1;      ///< initial step, as a fraction of the box width per coordinate
  double sigma_min_ = 1e-9;  ///< stop when the step has collapsed below this
};

}  // namespace

RECEPTUNE_PLUGIN(registrar) { registrar.add_optimizer<OnePlusOneEs>("one_plus_one_es", kDescription); }
