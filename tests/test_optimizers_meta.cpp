// The metaheuristics (ga, pso, de) on toy objectives with known optima: convergence within a
// budget, determinism, budget / time limits, options, and the GA's two stopping rules
// (method.md section 5), whose firing generation is predicted from the evaluation count:
// generation g of the GA has used population + g * (population - elite_count) evaluations.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <numeric>
#include <thread>

#include <receptune/error.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/registry.hpp>

#include "de.hpp"
#include "ga.hpp"
#include "pso.hpp"

namespace receptune {
namespace {

// ------------------------------------------------------------------ toy objectives

/// A toy's figures in the old terms of the tests: J, a "stability" verdict, the tangency h and a
/// violation; the problem view (objective.hpp) gets c_ineq = [instability (1e4 when "unstable",
/// more than any violation here), violation], so the gate's one ranking rule (feasible,
/// violation, f) orders them as Deb's rules with stability first.
struct ToyValue {
  double objective = 0.0;
  bool stable = true;
  double tangency = 1.0;
  double violation = 0.0;
  bool feasible() const { return stable && violation <= 0.0; }
};

/// Counts calls and remembers the points, so tests can check what the optimizer really asked;
/// records the first call that was feasible, and the first that was feasible with objective <=
/// target (the evaluations an optimizer needed to reach a tolerance).
class ToyObjective : public Objective {
 public:
  ToyObjective(Eigen::VectorXd lower, Eigen::VectorXd upper)
      : lower_(std::move(lower)), upper_(std::move(upper)) {}
  int dimension() const override { return static_cast<int>(lower_.size()); }
  void bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    lower = lower_;
    upper = upper_;
  }
  int inequality_count() const override { return 2; }
  void fitness(const Eigen::VectorXd& x, Fitness& out) override {
    ++calls;
    if (keep_points) points.push_back(x);
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      if (x[i] < lower_[i] || x[i] > upper_[i]) ++outside_box;
    }
    const ToyValue e = value(x);
    if (e.feasible() && first_feasible_call == 0) first_feasible_call = calls;
    if (e.feasible() && e.objective <= target && first_reaching_call == 0)
      first_reaching_call = calls;
    out.f = e.objective;
    out.c_ineq.resize(2);
    out.c_ineq << (e.stable ? 0.0 : 1e4), e.violation;
    out.c_eq.resize(0);
  }
  virtual ToyValue value(const Eigen::VectorXd& x) = 0;

  long calls = 0;
  long outside_box = 0;
  long first_feasible_call = 0;  ///< 1-based index of the first feasible evaluation (0: none)
  double target = -std::numeric_limits<double>::infinity();
  long first_reaching_call = 0;  ///< first feasible evaluation with objective <= target (0: none)
  bool keep_points = false;
  std::vector<Eigen::VectorXd> points;

 private:
  Eigen::VectorXd lower_, upper_;
};

/// An unconstrained index J: stable, away from the circle (h = 1), no violation.
ToyValue unconstrained(double f) {
  ToyValue e;
  e.objective = f;
  return e;
}

/// ||x - c||^2 in [-5, 5]^5, optimum 0 at c (inside the box).
class Sphere : public ToyObjective {
 public:
  Sphere()
      : ToyObjective(Eigen::VectorXd::Constant(5, -5.0), Eigen::VectorXd::Constant(5, 5.0)),
        centre((Eigen::VectorXd(5) << 1.0, -2.0, 0.5, 3.0, -1.0).finished()) {}
  ToyValue value(const Eigen::VectorXd& x) override {
    return unconstrained((x - centre).squaredNorm());
  }
  Eigen::VectorXd centre;
};

/// Rastrigin shifted to s in [-5.12, 5.12]^4: 10 d + sum(z^2 - 10 cos(2 pi z)), z = x - s;
/// global minimum 0 at s, local minima near every integer offset (f ~ 1 per unit offset).
class ShiftedRastrigin : public ToyObjective {
 public:
  ShiftedRastrigin()
      : ToyObjective(Eigen::VectorXd::Constant(4, -5.12), Eigen::VectorXd::Constant(4, 5.12)),
        shift((Eigen::VectorXd(4) << 1.3, -0.7, 2.1, -2.4).finished()) {}
  ToyValue value(const Eigen::VectorXd& x) override {
    double f = 10.0 * x.size();
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      const double z = x[i] - shift[i];
      f += z * z - 10.0 * std::cos(2.0 * M_PI * z);
    }
    return unconstrained(f);
  }
  Eigen::VectorXd shift;
};

/// min (x0 - 2)^2 + (x1 - 1)^2 subject to ||x|| <= 1 in [-3, 3]^2 (violation = ||x|| - 1
/// outside the unit disc). Optimum: the projection (2, 1)/sqrt(5), f* = (sqrt(5) - 1)^2.
class DiscConstrained : public ToyObjective {
 public:
  DiscConstrained()
      : ToyObjective(Eigen::VectorXd::Constant(2, -3.0), Eigen::VectorXd::Constant(2, 3.0)) {}
  ToyValue value(const Eigen::VectorXd& x) override {
    ToyValue e = unconstrained(std::pow(x[0] - 2.0, 2) + std::pow(x[1] - 1.0, 2));
    e.violation = std::max(0.0, x.norm() - 1.0);
    return e;
  }
  static double optimum() { return std::pow(std::sqrt(5.0) - 1.0, 2); }
  static Eigen::VectorXd argmin() { return Eigen::Vector2d(2.0, 1.0) / std::sqrt(5.0); }
};

/// An F3-like toy (method.md section 5) in [-2, 2]^2: "stable" iff x0 <= 1.5; the tangency
/// h = (||x - c|| - r)^2 vanishes on the circle of centre c = (0.5, 0.5), radius r = 0.6; the
/// "IAE" is J = ||x - q||^2 with q = (2, -1) (unstable, off the circle). Feasible (stable,
/// h <= eps) is the annulus r +- sqrt(eps); the constrained optimum is its outer point towards q,
/// J* = (||q - c|| - r - sqrt(eps))^2, stable since its x0 = 0.93. Fitness as a penalised F3.
class TangencyToy : public ToyObjective {
 public:
  static constexpr double default_eps = 1e-5;
  double eps = default_eps;  ///< the F3 threshold on h (the GA's h_tol must match)
  TangencyToy()
      : ToyObjective(Eigen::VectorXd::Constant(2, -2.0), Eigen::VectorXd::Constant(2, 2.0)) {}
  ToyValue value(const Eigen::VectorXd& x) override {
    const Eigen::Vector2d c(0.5, 0.5), q(2.0, -1.0);
    ToyValue e;
    e.stable = x[0] <= 1.5;
    e.tangency = std::pow((x - c).norm() - 0.6, 2);
    e.objective = (x - q).squaredNorm();
    e.violation = std::max(0.0, e.tangency - eps);
    return e;
  }
  static double optimum() {
    return std::pow(std::sqrt(2.0 * 1.5 * 1.5) - 0.6 - std::sqrt(default_eps), 2);
  }
};

/// Flat: every point stable with the same fitness, off the circle (so only the variance stop can
/// end a GA run).
class Flat : public ToyObjective {
 public:
  Flat() : ToyObjective(Eigen::VectorXd::Constant(3, -1.0), Eigen::VectorXd::Constant(3, 1.0)) {}
  ToyValue value(const Eigen::VectorXd&) override { return unconstrained(1.0); }
};

/// The sphere, made slow (about 1 ms per evaluation) for the time-limit test.
class SlowSphere : public Sphere {
 public:
  ToyValue value(const Eigen::VectorXd& x) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return Sphere::value(x);
  }
};

// ------------------------------------------------------------------ helpers

std::unique_ptr<Optimizer> make(const std::string& name,
                                const std::vector<std::pair<std::string, std::string>>& opts = {}) {
  auto optimizer = optimizer_registry().create(name);
  for (const auto& [key, value] : opts) optimizer->set_option(key, value);
  return optimizer;
}

/// With the default stopping rules off unless `stop_rules` (RunOptions::stop_rules): most tests
/// here are about what an optimizer does within a budget.
OptimizationResult run(Optimizer& optimizer, Objective& objective, long budget,
                       std::uint64_t seed = 1, double time_limit = 0.0,
                       std::vector<Eigen::VectorXd> initial = {}, bool stop_rules = false) {
  RunOptions options;
  options.stop_rules = stop_rules;
  options.budget = budget;
  options.seed = seed;
  options.time_limit_s = time_limit;
  options.initial_population = std::move(initial);
  Tracker tracker(objective, options);
  return run_optimizer(optimizer, tracker);
}

/// Best-so-far fitness after `evaluations` evaluations, from the history.
double best_after(const OptimizationResult& r, long evaluations) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& [count, fitness] : r.history)
    if (count <= evaluations) best = fitness;
  return best;
}

double sample_variance(const std::vector<double>& v) {
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  double s = 0.0;
  for (double x : v) s += (x - mean) * (x - mean);
  return s / (v.size() - 1.0);
}

const std::vector<std::string> kOptimizers = {"ga", "pso", "de"};

/// Per optimizer, options that make the budget the only stop on the unconstrained toys (the GA's
/// variance stop is disabled).
std::vector<std::pair<std::string, std::string>> plain(const std::string& name) {
  if (name == "ga") return {{"variance_tol", "0"}};
  return {};
}

// ------------------------------------------------------------------ convergence

struct Case {
  std::string optimizer;
  std::vector<std::pair<std::string, std::string>> options;
  double tolerance;   ///< on J - J*, at a feasible point
  int min_successes;  ///< of the 10 seeds 1..10
};

/// Runs seeds 1..10 with `budget`; a seed succeeds when a feasible point with J <= J* + tolerance
/// was evaluated within the budget. Prints the figures (successes, median evaluations to reach).
template <class Toy>
void expect_converges(double optimum, long budget, const Case& c, const std::string& what) {
  int successes = 0;
  std::vector<long> reached;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    Toy toy;
    toy.target = optimum + c.tolerance;
    auto optimizer = make(c.optimizer, c.options);
    const OptimizationResult r = run(*optimizer, toy, budget, seed);
    EXPECT_LE(r.evaluations, budget);
    EXPECT_EQ(toy.outside_box, 0) << "points outside the box reached the objective";
    if (toy.first_reaching_call > 0) {
      ++successes;
      reached.push_back(toy.first_reaching_call);
      EXPECT_TRUE(r.best_evaluation.feasible()) << what << " " << c.optimizer;
      EXPECT_LE(r.best_evaluation.f, optimum + c.tolerance) << what << " " << c.optimizer;
    }
  }
  std::sort(reached.begin(), reached.end());
  std::cout << "[figure] " << what << " " << c.optimizer;
  for (const auto& [k, v] : c.options) std::cout << " " << k << "=" << v;
  std::cout << ": J - J* <= " << c.tolerance << " in " << successes << "/10 seeds within "
            << budget << " evaluations, median "
            << (reached.empty() ? -1 : reached[reached.size() / 2]) << " evaluations\n";
  EXPECT_GE(successes, c.min_successes) << what << " " << c.optimizer;
}

// The minimum success counts are the measured ones for seeds 1..10 (the runs are deterministic)
// rounded down by one where not all seeds succeed, to allow for last-bit differences of cos/log
// on another libm; the tolerances say what each method can be expected to reach.

TEST(MetaheuristicsConverge, SphereOptimumInsideTheBox) {
  // J = ||x - c||^2 <= 1e-8: every gain within 1e-4 of the optimum (GA: 1e-6, within 1e-3).
  for (const Case& c : {Case{"ga", plain("ga"), 1e-6, 10}, Case{"pso", {}, 1e-8, 10},
                        Case{"pso", {{"topology", "lbest"}}, 1e-8, 10}, Case{"de", {}, 1e-8, 10},
                        Case{"de", {{"variant", "jde"}}, 1e-8, 10}})
    expect_converges<Sphere>(0.0, 20000, c, "sphere-5d");
}

TEST(MetaheuristicsConverge, ShiftedRastrigin) {
  // J <= 1e-4 is only reachable in the global basin (the local minima have J >= 0.99).
  for (const Case& c : {Case{"ga", plain("ga"), 1e-4, 5}, Case{"pso", {}, 1e-4, 7},
                        Case{"pso", {{"topology", "lbest"}}, 1e-4, 10}, Case{"de", {}, 1e-4, 10},
                        Case{"de", {{"variant", "jde"}}, 1e-4, 10}})
    expect_converges<ShiftedRastrigin>(0.0, 40000, c, "rastrigin-4d");
}

TEST(MetaheuristicsConverge, ConstrainedDiscWithDebRules) {
  for (const Case& c :
       {Case{"ga", {{"variance_tol", "0"}}, 1e-4, 10},
        Case{"pso", {}, 1e-6, 7}, Case{"pso", {{"topology", "lbest"}}, 1e-6, 5},
        Case{"de", {}, 1e-6, 8}, Case{"de", {{"repair", "midpoint"}}, 1e-6, 10},
        Case{"de", {{"variant", "jde"}}, 1e-6, 10}})
    expect_converges<DiscConstrained>(DiscConstrained::optimum(), 20000, c, "disc-constrained");
  auto de = make("de", {{"variant", "jde"}});
  DiscConstrained toy;
  const OptimizationResult r = run(*de, toy, 20000, 3);
  EXPECT_LT((r.best - DiscConstrained::argmin()).norm(), 1e-3);
  EXPECT_LE(r.best.norm(), 1.0);
}

TEST(MetaheuristicsConverge, ThinFeasibleAnnulusOfTheF3Toy) {
  // The F3-like toy: feasible only within sqrt(1e-5) of a circle, the shape of every F3 design
  // (curve tangent to the Ms circle). Every optimizer ranks by the gate's one rule (run long: no
  // early stop), which on these constraints is the papers' lexicographic order.
  for (const Case& c :
       {Case{"ga", {{"min_generations", "200"}, {"variance_tol", "0"}}, 1e-4, 10},
        Case{"pso", {}, 1e-4, 10}, Case{"de", {}, 1e-4, 2},
        Case{"de", {{"variant", "jde"}}, 1e-4, 8}})
    expect_converges<TangencyToy>(TangencyToy::optimum(), 20000, c, "f3-annulus");
}

// ------------------------------------------------------------------ the GA's rules

long ga_evaluations(long generations, long population = 100, long elites = 5) {
  return population + generations * (population - elites);
}

long ga_generation_of(long call, long population = 100, long elites = 5) {
  if (call <= population) return 0;
  return (call - population + (population - elites) - 1) / (population - elites);
}

TEST(GeneticAlgorithm, TangencyStopAfterTwentyGenerations) {
  // The F3 GA's stop (feasible_stop = on): the run ends at the first generation >= 20 whose best
  // is feasible (stable with h <= 1e-5), i.e. at max(20, generation of the first feasible evaluation).
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    TangencyToy toy;
    auto ga = make("ga", {{"feasible_stop", "on"}});
    const OptimizationResult r = run(*ga, toy, 100000, seed);
    ASSERT_GT(toy.first_feasible_call, 0);
    const long expected = std::max(20L, ga_generation_of(toy.first_feasible_call));
    EXPECT_EQ(r.evaluations, ga_evaluations(expected)) << r.stop_reason;
    EXPECT_NE(r.stop_reason.find("best is feasible"), std::string::npos) << r.stop_reason;
    EXPECT_EQ(r.status, RunStatus::converged);
    EXPECT_TRUE(toy.value(r.best).stable);
    EXPECT_LE(toy.value(r.best).tangency, toy.eps);
  }
  // A larger min_generations moves the stop accordingly.
  TangencyToy toy;
  auto ga = make("ga", {{"min_generations", "35"}, {"feasible_stop", "on"}});
  EXPECT_EQ(run(*ga, toy, 100000, 1).evaluations, ga_evaluations(35));
  // A band 1e-5 wide (h <= 1e-10) is found only after generation 20: the stop follows it.
  bool found_late = false;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    TangencyToy thin;
    thin.eps = 1e-10;
    auto ga_thin = make("ga", {{"feasible_stop", "on"}, {"variance_tol", "0"}});
    const OptimizationResult r = run(*ga_thin, thin, 100000, seed);
    ASSERT_GT(thin.first_feasible_call, 0);
    const long generation = ga_generation_of(thin.first_feasible_call);
    found_late = found_late || generation > 20;
    EXPECT_EQ(r.evaluations, ga_evaluations(std::max(20L, generation))) << r.stop_reason;
    EXPECT_LE(thin.value(r.best).tangency, 1e-10);
  }
  EXPECT_TRUE(found_late) << "no seed exercised a stop after generation 20";
}

TEST(GeneticAlgorithm, VarianceStopOnAFlatLandscape) {
  // Every best fitness equals 1: the variance of the window is 0 as soon as it holds 10
  // generations (0..9); no early stop comes before min_generations = 20 generations.
  Flat flat;
  auto ga = make("ga");
  const OptimizationResult r = run(*ga, flat, 100000, 1);
  EXPECT_EQ(r.evaluations, ga_evaluations(20));
  EXPECT_NE(r.stop_reason.find("variance"), std::string::npos) << r.stop_reason;
  auto ga9 = make("ga", {{"min_generations", "0"}});
  Flat flat9;
  EXPECT_EQ(run(*ga9, flat9, 100000, 1).evaluations, ga_evaluations(9));
  auto ga30 = make("ga", {{"variance_window", "30"}, {"population", "50"}, {"elite_count", "2"}});
  Flat flat30;
  EXPECT_EQ(run(*ga30, flat30, 100000, 1).evaluations, ga_evaluations(29, 50, 2));
}

TEST(GeneticAlgorithm, VarianceStopFiresAtTheFirstQuietWindow) {
  // Elitism: the GA's best is the best-so-far, whose history the tracker records. Rebuild the best per generation from it and check the stop came at the first
  // generation >= 20 whose last-10 window has sample variance < 1e-7.
  Sphere sphere;
  auto ga = make("ga");
  const OptimizationResult r = run(*ga, sphere, 100000, 11);
  ASSERT_NE(r.stop_reason.find("variance"), std::string::npos) << r.stop_reason;
  ASSERT_EQ((r.evaluations - 100) % 95, 0) << "stopped inside a generation";
  const long last = (r.evaluations - 100) / 95;
  std::vector<double> bests;
  for (long g = 0; g <= last; ++g) bests.push_back(best_after(r, ga_evaluations(g)));
  const auto window_variance = [&](long g) {
    return sample_variance(std::vector<double>(bests.begin() + g - 9, bests.begin() + g + 1));
  };
  EXPECT_LT(window_variance(last), 1e-7);
  ASSERT_GE(last, 20);
  for (long g = 20; g < last; ++g) EXPECT_GE(window_variance(g), 1e-7) << "generation " << g;
  std::cout << "[figure] sphere-5d ga: variance stop after " << last
            << " generations, " << r.evaluations << " evaluations, f = "
            << r.best_evaluation.fitness << "\n";
}

TEST(GeneticAlgorithm, InitialPopulationSeedsTheFirstGeneration) {
  Sphere sphere;
  sphere.keep_points = true;
  std::vector<Eigen::VectorXd> seeds = {Eigen::VectorXd::Constant(5, 0.5),
                                        Eigen::VectorXd::Constant(5, 9.0),  // clipped to 5
                                        Eigen::VectorXd::Constant(5, -1.0)};
  auto ga = make("ga");
  run(*ga, sphere, 150, 1, 0.0, seeds);
  ASSERT_GE(sphere.points.size(), 3u);
  EXPECT_EQ(sphere.points[0], seeds[0]);
  EXPECT_EQ(sphere.points[1], Eigen::VectorXd::Constant(5, 5.0));
  EXPECT_EQ(sphere.points[2], seeds[2]);
  // A seed of the wrong size is an error, not a crash.
  auto ga2 = make("ga");
  Sphere other;
  EXPECT_THROW(run(*ga2, other, 150, 1, 0.0, {Eigen::VectorXd::Zero(3)}), Error);
}

// ------------------------------------------------------------------ common contract

TEST(MetaheuristicsContract, SameSeedSameRunDifferentSeedDifferentRun) {
  for (const std::string& name : kOptimizers) {
    ShiftedRastrigin a, b, c;
    auto o1 = make(name, plain(name));
    auto o2 = make(name, plain(name));
    const OptimizationResult r1 = run(*o1, a, 3000, 42);
    const OptimizationResult r2 = run(*o2, b, 3000, 42);
    const OptimizationResult r3 = run(*o1, c, 3000, 43);
    EXPECT_EQ(r1.best, r2.best) << name;
    EXPECT_EQ(r1.evaluations, r2.evaluations) << name;
    EXPECT_EQ(r1.history, r2.history) << name;
    EXPECT_NE(r1.history, r3.history) << name;
    EXPECT_NE(r1.best, r3.best) << name;
  }
}

TEST(MetaheuristicsContract, BudgetIsRespectedExactly) {
  for (const std::string& name : kOptimizers) {
    for (long budget : {0L, 7L, 1234L}) {
      Sphere sphere;
      auto optimizer = make(name, plain(name));
      const OptimizationResult r = run(*optimizer, sphere, budget, 1);
      EXPECT_EQ(r.evaluations, budget) << name;
      EXPECT_EQ(sphere.calls, budget) << name << ": evaluations bypassed the tracker";
      EXPECT_EQ(r.stop_reason, "evaluation budget exhausted") << name;
    }
  }
}

TEST(MetaheuristicsContract, TimeLimitIsRespected) {
  // ~1 ms per evaluation, 0.05 s allowed, a budget far out of reach: the run must end on the
  // time limit, promptly (the bound is loose: it only fails if done() is ignored for ~1000
  // evaluations).
  for (const std::string& name : kOptimizers) {
    SlowSphere slow;
    auto optimizer = make(name, plain(name));
    const OptimizationResult r = run(*optimizer, slow, 10000000, 1, 0.05);
    EXPECT_EQ(r.stop_reason, "time limit reached") << name;
    EXPECT_LT(r.evaluations, 1000) << name;
    EXPECT_GE(r.wall_time_s, 0.05) << name;
    EXPECT_LT(r.wall_time_s, 1.05) << name;
  }
}

TEST(MetaheuristicsContract, OptionsAreListedAndChecked) {
  auto ga = make("ga");
  EXPECT_EQ(ga->options().at("population"), "100");
  EXPECT_EQ(ga->options().at("feasible_stop"), "off");
  EXPECT_EQ(ga->options().at("variance_tol"), "1e-07");
  EXPECT_EQ(ga->options().at("min_generations"), "20");
  auto pso = make("pso");
  EXPECT_EQ(pso->options().at("chi"), "0.7298");
  EXPECT_EQ(pso->options().at("c1"), "2.05");
  EXPECT_EQ(pso->options().at("swarm_size"), "40");
  auto de = make("de");
  EXPECT_EQ(de->options().at("F"), "0.5");
  EXPECT_EQ(de->options().at("CR"), "0.9");
  EXPECT_EQ(de->options().at("variant"), "rand1bin");
  EXPECT_EQ(de->options().at("tau1"), "0.1");

  for (const std::string& name : kOptimizers) {
    auto optimizer = make(name);
    try {
      optimizer->set_option("no_such_option", "3");
      ADD_FAILURE() << name << ": unknown option accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("no_such_option"), std::string::npos) << e.what();
    }
  }
  const std::vector<std::tuple<std::string, std::string, std::string>> bad = {
      {"ga", "population", "abc"},   {"ga", "population", "1"},     {"ga", "feasible_stop", "best"},
      {"ga", "variance_tol", "nan"}, {"ga", "mutation_rate", "1.5"}, {"pso", "topology", "star"},
      // sizes are range-checked (a population of 1e9 is a one-line error, not an allocation failure)
      {"ga", "population", "1000000000"}, {"ga", "elite_count", "1000000000"},
      {"pso", "swarm_size", "1000000000"}, {"de", "population", "1000000000"},
      {"pso", "chi", "0"},           {"pso", "swarm_size", "3.5"},  {"de", "CR", "-0.1"},
      {"de", "population", "3"},     {"de", "variant", "shade"},    {"de", "F", "1e400"}};
  for (const auto& [name, key, value] : bad) {
    auto optimizer = make(name);
    try {
      optimizer->set_option(key, value);
      ADD_FAILURE() << name << ": " << key << " = " << value << " accepted";
    } catch (const Error& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(key), std::string::npos) << message;
      EXPECT_NE(message.find(value), std::string::npos) << message;
    }
  }
  // Cross-field checks happen when the run starts.
  auto ga2 = make("ga", {{"population", "10"}, {"elite_count", "10"}});
  Sphere sphere;
  EXPECT_THROW(run(*ga2, sphere, 100), Error);
  EXPECT_EQ(sphere.calls, 0);
  // Values set are listed back.
  auto de2 = make("de", {{"variant", "jde"}, {"population", "30"}});
  EXPECT_EQ(de2->options().at("variant"), "jde");
  EXPECT_EQ(de2->options().at("population"), "30");
}

TEST(MetaheuristicsContract, DePopulationDefaultsToTenTimesTheDimensionInTwentyToHundred) {
  DeOptions o;
  EXPECT_EQ(o.population_for(1), 20);
  EXPECT_EQ(o.population_for(5), 50);
  EXPECT_EQ(o.population_for(30), 100);
  // The stall stop: on a flat landscape generation 1 brings no improvement.
  auto de = make("de", {{"stall_generations", "1"}});
  Flat flat;
  const OptimizationResult r = run(*de, flat, 100000, 1);
  EXPECT_EQ(r.evaluations, 2 * 30);  // dimension 3 -> population 30, generations 0 and 1
  EXPECT_NE(r.stop_reason.find("no improvement"), std::string::npos);
}

// ------------------------------------------------------------------ default stopping rules

TEST(DefaultStopRules, StallEndsDeAndPsoOnAFlatLandscapeAfterThirtyGenerations) {
  // No point is ever better than the first generation's best: the stall counter starts after
  // generation 0 and fires after 30 more generations (de: population 30 in 3-d, pso: 40).
  for (const auto& [name, n] : {std::pair<std::string, long>{"de", 30}, {"pso", 40}}) {
    Flat flat;
    auto optimizer = make(name);
    const OptimizationResult r = run(*optimizer, flat, 100000, 1, 0.0, {}, true);
    EXPECT_EQ(r.status, RunStatus::stalled) << name << ": " << r.stop_reason;
    EXPECT_EQ(r.stop_reason, "no improvement in 30 generations") << name;
    EXPECT_EQ(r.evaluations, n * 31) << name;
  }
}

TEST(DefaultStopRules, PopulationCollapseEndsDeAndPsoOnTheSphere) {
  // The stall rule off: on the sphere both keep improving until the population (pso: the
  // personal bests) shrinks to 1e-9 of the box, far inside the budget.
  for (const std::string& name : {std::string("de"), std::string("pso")}) {
    Sphere sphere;
    auto optimizer = make(name, {{"stall_generations", "0"}});
    const OptimizationResult r = run(*optimizer, sphere, 2000000, 1, 0.0, {}, true);
    EXPECT_EQ(r.status, RunStatus::converged) << name << ": " << r.stop_reason;
    EXPECT_NE(r.stop_reason.find("collapsed"), std::string::npos) << r.stop_reason;
    EXPECT_LT(r.evaluations, 2000000) << name;
    EXPECT_LT(r.best_evaluation.f, 1e-12) << name << ": collapsed at the optimum";
  }
}

TEST(DefaultStopRules, OffTheBudgetIsTheOnlyStopButExplicitOptionsStillApply) {
  for (const std::string& name : {std::string("de"), std::string("pso")}) {
    Flat flat;
    auto optimizer = make(name);
    const OptimizationResult r = run(*optimizer, flat, 5000, 1, 0.0, {}, false);
    EXPECT_EQ(r.status, RunStatus::budget_exhausted) << name << ": " << r.stop_reason;
    EXPECT_EQ(r.evaluations, 5000) << name;
    Flat flat5;
    auto explicit_stall = make(name, {{"stall_generations", "5"}});
    const OptimizationResult s = run(*explicit_stall, flat5, 5000, 1, 0.0, {}, false);
    EXPECT_EQ(s.status, RunStatus::stalled) << name;
    EXPECT_EQ(s.stop_reason, "no improvement in 5 generations") << name;
  }
}

TEST(DefaultStopRules, OptionsAcceptTheDefaultRuleAndRefuseBelowIt) {
  for (const std::string& name : {std::string("de"), std::string("pso")}) {
    auto optimizer = make(name);
    EXPECT_EQ(optimizer->options().at("stall_generations"), "-1") << name;
    EXPECT_EQ(optimizer->options().at("collapse_tol"), "-1") << name;
    EXPECT_THROW(optimizer->set_option("stall_generations", "-2"), Error) << name;
    EXPECT_THROW(optimizer->set_option("collapse_tol", "-0.5"), Error) << name;
  }
}

}  // namespace
}  // namespace receptune
