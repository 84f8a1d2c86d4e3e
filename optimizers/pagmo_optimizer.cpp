#include "pagmo_optimizer.hpp"

#ifdef RECEPTUNE_HAVE_PAGMO

#include <pagmo/algorithm.hpp>
#include <pagmo/batch_evaluators/member_bfe.hpp>
#include <pagmo/bfe.hpp>
#include <pagmo/algorithms/cmaes.hpp>
#include <pagmo/algorithms/de.hpp>
#include <pagmo/algorithms/de1220.hpp>
#include <pagmo/algorithms/gaco.hpp>
#include <pagmo/algorithms/pso.hpp>
#include <pagmo/algorithms/pso_gen.hpp>
#include <pagmo/algorithms/sade.hpp>
#include <pagmo/algorithms/sga.hpp>
#include <pagmo/algorithms/xnes.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/threading.hpp>

#include <algorithm>
#include <climits>
#include <exception>

#include <receptune/error.hpp>
#include <receptune/registry.hpp>

namespace receptune {

namespace {

/// Thrown by the bridge once the Tracker is done; ends pagmo's evolve() at once.
/// The formulation as a pagmo user-defined problem: penalised fitness through the Tracker.
/// Thrown by the bridge when the stop rule on the gate's best holds; ends evolve() at once.
struct Stalled {};

struct TrackedProblem {
  Tracker* tracker = nullptr;  // pagmo copies the problem; all copies share the Tracker
  sdk::EvaluationStall* stall = nullptr;  // ... and the stop rule (null: none)

  void check_stall() const {
    if (stall && stall->check(*tracker)) throw Stalled{};
  }
  mutable std::vector<Eigen::VectorXd> points;   // batch buffers (reused)
  mutable std::vector<Evaluation> evaluations;

  pagmo::vector_double fitness(const pagmo::vector_double& x) const {
    const Eigen::Map<const Eigen::VectorXd> point(x.data(), static_cast<Eigen::Index>(x.size()));
    const double f = tracker->evaluate(point).fitness;
    check_stall();
    return {f};
  }
  /// A generation as one batch of the gate (its threads; committed in order, so any thread count
  /// gives the same run). pagmo calls it through member_bfe (gaco, pso_gen) and for the initial
  /// population.
  pagmo::vector_double batch_fitness(const pagmo::vector_double& dvs) const {
    const std::size_t n = static_cast<std::size_t>(tracker->dimension());
    const std::size_t count = dvs.size() / n;
    points.resize(count);
    for (std::size_t i = 0; i < count; ++i)
      points[i] = Eigen::Map<const Eigen::VectorXd>(dvs.data() + i * n, static_cast<Eigen::Index>(n));
    tracker->evaluate_batch(points, evaluations);
    pagmo::vector_double f(count);
    for (std::size_t i = 0; i < count; ++i) f[i] = evaluations[i].fitness;
    check_stall();
    return f;
  }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const {
    const Eigen::VectorXd& lo = tracker->lower();
    const Eigen::VectorXd& hi = tracker->upper();
    return {pagmo::vector_double(lo.data(), lo.data() + lo.size()),
            pagmo::vector_double(hi.data(), hi.data() + hi.size())};
  }
  // pagmo never evaluates in parallel itself (the gate's batches use its own threads): this
  // forbids pagmo's thread_bfe and islands from calling the gate concurrently.
  pagmo::thread_safety get_thread_safety() const { return pagmo::thread_safety::none; }
  std::string get_name() const { return "receptune formulation"; }
};

const std::vector<std::string> kAlgorithms = {"sga", "pso",    "pso_gen", "de",  "sade",
                                              "de1220", "cmaes", "xnes",  "gaco"};

/// pagmo's algorithm for a number of generations (its defaults, with our option values).
pagmo::algorithm make_algorithm(const PagmoOptions& o, unsigned gens, unsigned seed, int pop) {
  const std::string& a = o.algorithm;
  const auto variant = [&](unsigned fallback) {
    return o.variant > 0 ? static_cast<unsigned>(o.variant) : fallback;
  };
  if (a == "sga")
    return pagmo::algorithm(pagmo::sga(gens, o.cr, 1., o.m, 1., 2u, "exponential", "polynomial",
                                       "tournament", seed));
  if (a == "pso")
    return pagmo::algorithm(pagmo::pso(gens, o.omega, 2.05, 2.05, 0.5, variant(5u), 2u, 4u, false, seed));
  if (a == "pso_gen") {
    pagmo::pso_gen uda(gens, o.omega, 2.05, 2.05, 0.5, variant(5u), 2u, 4u, false, seed);
    uda.set_bfe(pagmo::bfe(pagmo::member_bfe{}));  // generations through the gate's batches
    return pagmo::algorithm(uda);
  }
  if (a == "de") return pagmo::algorithm(pagmo::de(gens, o.F, o.CR, variant(2u), o.ftol, o.xtol, seed));
  if (a == "sade")
    return pagmo::algorithm(pagmo::sade(gens, variant(2u), 1u, o.ftol, o.xtol, false, seed));
  if (a == "de1220")
    return pagmo::algorithm(pagmo::de1220(gens, pagmo::de1220_statics<void>::allowed_variants, 1u,
                                          o.ftol, o.xtol, false, seed));
  if (a == "cmaes")
    return pagmo::algorithm(pagmo::cmaes(gens, -1, -1, -1, -1, o.sigma0, o.ftol, o.xtol, false, true, seed));
  if (a == "xnes")
    return pagmo::algorithm(pagmo::xnes(gens, -1, -1, -1, -1, o.ftol, o.xtol, false, true, seed));
  // gaco: the kernel (solution archive) cannot exceed the population.
  pagmo::gaco uda(gens, static_cast<unsigned>(std::min(63, pop)), 1.0, 0., 0.01, 1u, 7u, 100000u, 100000u, 0.,
                  false, seed);
  uda.set_bfe(pagmo::bfe(pagmo::member_bfe{}));
  return pagmo::algorithm(uda);
}


}  // namespace

void PagmoOptions::validate() const {
  const PagmoOptions& o = *this;
  const std::string& a = o.algorithm;
  const long limit = a == "de" ? 10 : a == "sade" ? 18 : (a == "pso" || a == "pso_gen") ? 6 : 0;
  if (o.variant > limit)
    throw Error("pagmo: option 'variant' = '" + std::to_string(o.variant) + "' is invalid for " + a +
                (limit ? ": expected 1.." + std::to_string(limit) : ": it has no variants"));
}


void PagmoOptions::describe(sdk::OptionTable& t) {
  PagmoOptions& o = *this;
  const auto unit = [](double v) { return v >= 0.0 && v <= 1.0; };
  t.choice("algorithm", o.algorithm, kAlgorithms);
  t.integer("population", o.population, [](long v) { return v >= 8 && v <= 1000000; },
            "an integer in [8, 1000000] (every algorithm here accepts 8 or more)");
  t.integer("restarts", o.restarts, [](long v) { return v >= -1; },
            "an integer >= 0, or -1 (restart while the budget lasts)");
  t.integer("stall_generations", o.stall_generations, [](long v) { return v >= -1; },
            "an integer >= 0 (0 disables the stop), or -1 (the default rule)");
  t.real("ftol", o.ftol, [](double v) { return v >= 0.0; }, "a number >= 0");
  t.real("xtol", o.xtol, [](double v) { return v >= 0.0; }, "a number >= 0");
  t.integer("variant", o.variant, [](long v) { return v >= 0 && v <= 18; },
            "0 (pagmo's default) or a variant number: de 1..10, sade 1..18, pso 1..6");
  t.real("F", o.F, [](double v) { return v > 0.0 && v <= 2.0; }, "a number in (0, 2]");
  t.real("CR", o.CR, unit, "a number in [0, 1]");
  t.real("cr", o.cr, unit, "a number in [0, 1]");
  t.real("m", o.m, unit, "a number in [0, 1]");
  t.real("omega", o.omega, unit, "a number in [0, 1]");
  t.real("sigma0", o.sigma0, [](double v) { return v > 0.0 && v <= 1.0; }, "a number in (0, 1]");
}


std::string PagmoOptimizer::description() const {
  return "pagmo2 baselines (sga, pso, pso_gen, de, sade, de1220, cmaes, xnes, gaco) on the "
         "penalised fitness, same budget and evaluation count";
}

OptimizationResult PagmoOptimizer::minimize(Tracker& tracker) {
  const PagmoOptions& o = options_;
  o.validate();
  const int pop_size = static_cast<int>(o.population);
  const std::uint64_t seed = tracker.options().seed;
  const std::vector<Eigen::VectorXd>& seeds = tracker.options().initial_population;
  for (std::size_t k = 0; k < seeds.size(); ++k)
    if (seeds[k].size() != tracker.dimension() || !seeds[k].allFinite())
      throw Error("pagmo: initial population point " + std::to_string(k) + " has " +
                  std::to_string(seeds[k].size()) + " components or is not finite, the problem has " +
                  std::to_string(tracker.dimension()));

  // Default stop rule: no better point in stall_generations generations of the population.
  const long window = sdk::rule_setting(tracker, o.stall_generations, sdk::kDefaultStallGenerations) * pop_size;
  sdk::EvaluationStall stall(window, 1e-9);
  TrackedProblem bridge;
  bridge.tracker = &tracker;
  if (window > 0) bridge.stall = &stall;
  const pagmo::problem problem(bridge);
  sdk::Restarts restarts(o.restarts);
  RunStatus status = RunStatus::finished;
  bool cut = false;
  try {
    status = restarts.run(tracker, [&](long run) {
      // 32-bit seeds for pagmo, different for every restart.
      const std::uint64_t mixed = seed + 0x9E3779B97F4A7C15ULL * static_cast<std::uint64_t>(run);
      const unsigned run_seed = static_cast<unsigned>(mixed ^ (mixed >> 32));
      // The initial population: drawn as pagmo would, evaluated as one batch of the gate.
      pagmo::population population(problem, 0u, run_seed);
      pagmo::vector_double dvs;
      dvs.reserve(static_cast<std::size_t>(pop_size) * static_cast<std::size_t>(tracker.dimension()));
      for (int i = 0; i < pop_size; ++i) {
        if (run == 0 && i < static_cast<int>(seeds.size())) {
          const Eigen::VectorXd x = tracker.clip(seeds[i]);
          dvs.insert(dvs.end(), x.data(), x.data() + x.size());
        } else {
          const pagmo::vector_double x = population.random_decision_vector();
          dvs.insert(dvs.end(), x.begin(), x.end());
        }
      }
      const pagmo::vector_double f = bridge.batch_fitness(dvs);
      const auto dim = static_cast<std::size_t>(tracker.dimension());
      for (int i = 0; i < pop_size; ++i) {
        const auto at = dvs.begin() + static_cast<std::ptrdiff_t>(i * dim);
        population.push_back(pagmo::vector_double(at, at + static_cast<std::ptrdiff_t>(dim)), {f[static_cast<std::size_t>(i)]});
      }
      // Enough generations to use the whole budget; the Tracker cuts the last one short.
      const long generations = (tracker.remaining() + pop_size - 1) / pop_size;
      pagmo::algorithm algorithm =
          make_algorithm(o, static_cast<unsigned>(std::min<long>(generations, UINT_MAX)), run_seed, pop_size);
      stall = sdk::EvaluationStall(window, 1e-9);  // every start judged on its own
      try {
        algorithm.evolve(population);
      } catch (const std::invalid_argument& e) {
        throw Error("pagmo " + o.algorithm + ": " + e.what());
      } catch (const Stalled&) {
        return sdk::StartOutcome{stall.reason(), RunStatus::stalled, false};
      }
      return sdk::StartOutcome{"converged (pagmo's ftol / xtol)", RunStatus::converged, tracker.done()};
    });
  } catch (const StopRequest& stop) {  // from the gate, through pagmo
    status = stop.status;
    cut = true;
  }
  const std::string last = cut ? sdk::exhausted_reason(tracker) : restarts.last();
  return tracker.result("pagmo " + o.algorithm + ", " + restarts.summary() + ": " + last, status);
}

// Registered by lazy_optimizers.cpp; built into receptune_optimizer_module (optimizer_module.cpp).

}  // namespace receptune

#endif  // RECEPTUNE_HAVE_PAGMO
