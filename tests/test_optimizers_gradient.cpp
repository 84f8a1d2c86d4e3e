// The constrained / gradient-based optimizer plugins (nlopt, ipopt) and the pagmo baselines on toy
// objectives with optima known in closed form:
//
//  DiscQuadratic: min (x0 - 2)^2 + (x1 - 1)^2  s.t.  x0^2 + x1^2 <= 1, box [-2, 2]^2.
//    The optimum is the projection of (2, 1) on the unit disc: x* = (2, 1) / sqrt(5),
//    f* = (sqrt(5) - 1)^2 = 6 - 2 sqrt(5), multiplier lambda* = sqrt(5) - 1 = 1.236.
//  MsCircle (shaped like the Ms constraint of method.md section 4): a "Nyquist curve"
//    L_k(x) = phi_k^T x with phi_k = (-1, e^{j t_k}), t_k = 2 pi k / 64, i.e. a circle of radius
//    x1 centred at -x0; constraints c_k = 1/Ms^2 - |1 + L_k|^2 <= 0 with Ms = 2 (r = 0.5), and
//    the objective (x0 - 0.4)^2 + (x1 - 0.4)^2 on the box [-1, 1] x [0, 1]. For 0 <= x0 <= 1 the
//    point of the circle nearest to -1 is t = pi (on the grid), |1 + L| = |1 - x0 - x1|, so the
//    feasible set is x0 + x1 <= 0.5 (curve outside the disc, not around -1) or x0 + x1 >= 1.5
//    (curve around the disc). Projections of (0.4, 0.4): x* = (0.25, 0.25), f* = 0.045 (global;
//    the curve just touches the circle at -1 + r, as in F2), and (0.75, 0.75), f = 0.245 (local).
//    Multiplier of the active constraint: lambda* = 0.3.
//  Both have fitness = f + 10 * sum max(0, c_k): an exact L1 penalty (10 > lambda*), so the
//  penalised minimiser is the constrained one and derivative-free penalised searches aim at x*.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <memory>
#include <thread>

#include <receptune/error.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/registry.hpp>

#include "ipopt_optimizer.hpp"
#include "nlopt_optimizer.hpp"

using namespace receptune;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

VectorXd v2(double a, double b) {
  VectorXd v(2);
  v << a, b;
  return v;
}

/// A toy formulation: smooth f and c with exact gradients, L1-penalised fitness, call counters.
class Toy : public Objective {
 public:
  long penalised_calls = 0;    ///< evaluate()
  long constrained_calls = 0;  ///< evaluate_constrained()
  bool gradients = true;
  double rho = 10.0;

  virtual double f(const VectorXd& x, VectorXd* grad) const = 0;
  virtual void c(const VectorXd& x, VectorXd& c, MatrixXd* jac) const = 0;

  virtual int constraint_count() const { return 0; }
  int inequality_count() const override { return constraint_count(); }
  bool has_analytic_gradient() const override { return gradients; }
  double penalised_fitness(double fx, double violation) const override { return fx + rho * violation; }
  void fitness(const VectorXd& x, Fitness& out) override {
    ++penalised_calls;
    out.f = f(x, nullptr);
    c(x, out.c_ineq, nullptr);
    out.c_eq.resize(0);
  }
  // The model is the exact fitness itself (has_model() is false), with exact derivatives.
  void model(const VectorXd& x, Fitness& exact, Fitness& smooth, ModelDerivatives* d) override {
    ++constrained_calls;
    exact.f = f(x, d ? &d->grad_f : nullptr);
    c(x, exact.c_ineq, d ? &d->jac_ineq : nullptr);
    exact.c_eq.resize(0);
    if (d) d->jac_eq.resize(0, x.size());
    smooth = exact;
  }
  long calls() const { return penalised_calls + constrained_calls; }
};

class DiscQuadratic : public Toy {
 public:
  static VectorXd optimum() { return v2(2.0, 1.0) / std::sqrt(5.0); }
  static double optimal_value() { return 6.0 - 2.0 * std::sqrt(5.0); }
  int dimension() const override { return 2; }
  void bounds(VectorXd& lo, VectorXd& hi) const override {
    lo = VectorXd::Constant(2, -2.0);
    hi = VectorXd::Constant(2, 2.0);
  }
  int constraint_count() const override { return 1; }
  double f(const VectorXd& x, VectorXd* grad) const override {
    const VectorXd d = x - v2(2.0, 1.0);
    if (grad) *grad = 2.0 * d;
    return d.squaredNorm();
  }
  void c(const VectorXd& x, VectorXd& cx, MatrixXd* jac) const override {
    cx.resize(1);
    cx[0] = x.squaredNorm() - 1.0;
    if (jac) *jac = 2.0 * x.transpose();
  }
};

class MsCircle : public Toy {
 public:
  static constexpr int kPoints = 64;
  static constexpr double kRadius = 0.5;  // 1 / Ms, Ms = 2
  static VectorXd optimum() { return v2(0.25, 0.25); }
  static double optimal_value() { return 0.045; }
  MsCircle() {
    for (int k = 0; k < kPoints; ++k) phi_[k] = std::polar(1.0, 2.0 * M_PI * k / kPoints);
  }
  int dimension() const override { return 2; }
  void bounds(VectorXd& lo, VectorXd& hi) const override {
    lo = v2(-1.0, 0.0);
    hi = v2(1.0, 1.0);
  }
  int constraint_count() const override { return kPoints; }
  double f(const VectorXd& x, VectorXd* grad) const override {
    const VectorXd d = x - v2(0.4, 0.4);
    if (grad) *grad = 2.0 * d;
    return d.squaredNorm();
  }
  // c_k = r^2 - |1 + L_k|^2, d|1 + L|^2 / dx_i = 2 Re(conj(1 + L) dL/dx_i), dL/dx = (-1, phi_k).
  void c(const VectorXd& x, VectorXd& cx, MatrixXd* jac) const override {
    cx.resize(kPoints);
    if (jac) jac->resize(kPoints, 2);
    for (int k = 0; k < kPoints; ++k) {
      const std::complex<double> one_plus_l = 1.0 - x[0] + x[1] * phi_[k];
      cx[k] = kRadius * kRadius - std::norm(one_plus_l);
      if (jac) {
        (*jac)(k, 0) = 2.0 * std::real(std::conj(one_plus_l));
        (*jac)(k, 1) = -2.0 * std::real(std::conj(one_plus_l) * phi_[k]);
      }
    }
  }

 private:
  std::complex<double> phi_[kPoints];
};

/// Unconstrained: min sum (x_i - 0.3)^2 on [-1, 1]^n (the pagmo sphere, shifted off the centre).
class Sphere : public Toy {
 public:
  explicit Sphere(int n) : n_(n) {}
  int dimension() const override { return n_; }
  void bounds(VectorXd& lo, VectorXd& hi) const override {
    lo = VectorXd::Constant(n_, -1.0);
    hi = VectorXd::Constant(n_, 1.0);
  }
  double f(const VectorXd& x, VectorXd* grad) const override {
    const VectorXd d = x.array() - 0.3;
    if (grad) *grad = 2.0 * d;
    return d.squaredNorm();
  }
  void c(const VectorXd&, VectorXd& cx, MatrixXd* jac) const override {
    cx.resize(0);
    if (jac) jac->resize(0, n_);
  }

 private:
  int n_;
};

/// DiscQuadratic with a wrong d f / d x1 (factor 1.5): what a derivative checker must catch.
class WrongGradient : public DiscQuadratic {
 public:
  double f(const VectorXd& x, VectorXd* grad) const override {
    const double value = DiscQuadratic::f(x, grad);
    if (grad) (*grad)[1] *= 1.5;
    return value;
  }
};

/// The default stopping rules off (RunOptions::stop_rules): these tests are about what the solvers
/// reach and count within a fixed budget.
OptimizationResult run(Optimizer& opt, Objective& objective, long budget, std::uint64_t seed = 1,
                       std::vector<VectorXd> initial = {}) {
  RunOptions options;
  options.stop_rules = false;
  options.budget = budget;
  options.seed = seed;
  options.initial_population = std::move(initial);
  Tracker tracker(objective, options);
  return run_optimizer(opt, tracker);
}

/// Runs job(t) for t = 0..count-1 in parallel threads; an exception becomes a test failure.
template <class Job>
void in_threads(int count, Job job) {
  std::vector<std::string> errors(count);
  std::vector<std::thread> threads;
  for (int t = 0; t < count; ++t)
    threads.emplace_back([&, t] {
      try {
        job(t);
      } catch (const std::exception& e) {
        errors[t] = e.what();
      }
    });
  for (auto& thread : threads) thread.join();
  for (const std::string& e : errors) EXPECT_EQ(e, "");
}

NloptOptimizer nlopt_with(const std::string& algorithm) {
  NloptOptimizer opt;
  opt.set_option("algorithm", algorithm);
  return opt;
}

// ---------------------------------------------------------------- nlopt: known optima

struct Case {
  std::string algorithm;
  double tolerance;  ///< on |x - x*| (max norm)
};

// Tolerances on |x - x*| (the runs use seed 3 and 20000 evaluations; in brackets the largest
// error measured over seeds 1-4 and both toys):
// - local solvers run multi-start to the budget and converge to their xtol_rel = 1e-8 step
//   tolerance: COBYLA, SLSQP, CCSAQ, AUGLAG, LN_AUGLAG (native; 1e-9..1e-12), MMA (6.8e-7),
//   Subplex on the penalised fitness (5e-8): 1e-6 (1e-5 for MMA);
// - BOBYQA on the penalised fitness: its quadratic models stall at the kink of the L1 penalty
//   (1.9e-3): 2e-3;
// - G_MLSL_LDS (local LN_SBPLX by default on constrained formulations): 4e-8: 1e-6;
// - CRS2 (5e-9): 1e-6; DIRECT_L (3.3e-5, deterministic): 1e-4; ISRES (2.9e-3): 5e-3;
// - ESCH, NLopt's Cauchy-mutation evolution strategy, is by far the weakest (0.21): 0.25 only
//   asserts that it ends in the right basin (the circle's local optimum is 0.5 away).
// GN_ORIG_DIRECT(_L) is left out: its cost grows quadratically with the evaluations (5 s for 4000
// on these toys); the constraint-handling test covers it.
const std::vector<Case> kNloptCases = {
    {"GN_ISRES", 5e-3},  {"GN_ESCH", 0.25},     {"GN_CRS2_LM", 1e-6}, {"GN_DIRECT_L", 1e-4},
    {"G_MLSL_LDS", 1e-6}, {"LN_COBYLA", 1e-6},  {"LN_BOBYQA", 2e-3},  {"LN_SBPLX", 1e-6},
    {"LD_SLSQP", 1e-6},  {"LD_MMA", 1e-5},      {"LD_CCSAQ", 1e-6},   {"AUGLAG", 1e-6},
    {"LN_AUGLAG", 1e-6},
};

template <class Problem>
void expect_optimum(const Case& c, long budget) {
  Problem problem;
  NloptOptimizer opt = nlopt_with(c.algorithm);
  const OptimizationResult r = run(opt, problem, budget, 3);
  SCOPED_TRACE(c.algorithm + ": " + r.stop_reason);
  ASSERT_EQ(r.best.size(), 2);
  EXPECT_TRUE(r.best_evaluation.feasible());
  const VectorXd error = r.best - Problem::optimum();
  EXPECT_LE(error.lpNorm<Eigen::Infinity>(), c.tolerance)
      << "best " << r.best.transpose();
  // f(x) - f* <= |grad f| |dx| + O(dx^2) with |grad f| <= 3 here.
  EXPECT_NEAR(r.best_evaluation.f, Problem::optimal_value(), 3.0 * c.tolerance);
  EXPECT_LE(r.evaluations, budget);
  EXPECT_EQ(problem.calls(), r.evaluations) << "every objective call is counted exactly once";
}

TEST(Nlopt, EveryAlgorithmReachesTheDiscOptimum) {
  for (const Case& c : kNloptCases) expect_optimum<DiscQuadratic>(c, 20000);
}

TEST(Nlopt, EveryAlgorithmReachesTheMsCircleTangency) {
  for (const Case& c : kNloptCases) expect_optimum<MsCircle>(c, 20000);
}

// ---------------------------------------------------------------- nlopt: constraint handling

TEST(Nlopt, ConstraintsNativeWhereNloptAcceptsThemPenalisedOtherwise) {
  MsCircle circle;
  Sphere sphere(2);
  for (const std::string a : {"GN_ISRES", "LN_COBYLA", "LD_SLSQP", "LD_MMA", "GN_ORIG_DIRECT", "AUGLAG"})
    EXPECT_EQ(nlopt_with(a).constraint_handling(circle), "native") << a;
  for (const std::string a : {"GN_ESCH", "GN_CRS2_LM", "GN_DIRECT_L", "LN_BOBYQA", "G_MLSL_LDS", "LD_LBFGS"})
    EXPECT_EQ(nlopt_with(a).constraint_handling(circle), "penalty") << a;
  EXPECT_EQ(nlopt_with("LD_SLSQP").constraint_handling(sphere), "none");
  NloptOptimizer forced = nlopt_with("LD_SLSQP");
  forced.set_option("constraints", "penalty");
  EXPECT_EQ(forced.constraint_handling(circle), "penalty");
  NloptOptimizer refused = nlopt_with("LN_BOBYQA");
  refused.set_option("constraints", "native");
  EXPECT_THROW(refused.constraint_handling(circle), Error);
}

TEST(Nlopt, NativeModeUsesTheConstraintsPenaltyModeTheFitness) {
  // Native: only evaluate_constrained (f and the 64 c_k) is called; derivative-free penalty:
  // only the penalised evaluate(); gradient-based penalty: evaluate_constrained for the gradients.
  MsCircle native, penalised, smooth;
  NloptOptimizer cobyla = nlopt_with("LN_COBYLA"), bobyqa = nlopt_with("LN_BOBYQA"),
                 lbfgs = nlopt_with("LD_LBFGS");
  run(cobyla, native, 500);
  EXPECT_GT(native.constrained_calls, 0);
  EXPECT_EQ(native.penalised_calls, 0);
  run(bobyqa, penalised, 500);
  EXPECT_EQ(penalised.constrained_calls, 0);
  EXPECT_GT(penalised.penalised_calls, 0);
  run(lbfgs, smooth, 500);
  EXPECT_GT(smooth.constrained_calls, 0);
  EXPECT_EQ(smooth.penalised_calls, 0);
}

TEST(Nlopt, SmoothPenaltyOfGradientSolversLandsNearTheConstrainedOptimum) {
  // LD_LBFGS minimises f + rho sum max(0, c)^2, whose minimiser violates the active constraint by
  // about lambda* / (2 rho |grad c|^2) = 1.5e-7 for rho = 1e6 (lambda* = 1.236, |grad c| = 2 on
  // the disc); the Tracker keeps the best FEASIBLE point, an iterate from before the crossing, so
  // the result is only as close as the iterates happen to be: measured 1.7e-5..2.7e-4 (seeds 1-4)
  // with 20000 evaluations; a smaller penalty is worse (1.6e-3 for rho = 1e4, seed 3).
  DiscQuadratic disc, disc_low;
  NloptOptimizer opt = nlopt_with("LD_LBFGS");
  const OptimizationResult r = run(opt, disc, 20000, 3);
  EXPECT_TRUE(r.best_evaluation.feasible()) << r.stop_reason;
  EXPECT_LT((r.best - DiscQuadratic::optimum()).norm(), 1e-3) << r.best.transpose();
  opt.set_option("penalty", "1e4");
  const OptimizationResult low = run(opt, disc_low, 20000, 3);
  EXPECT_GT(low.best_evaluation.f, r.best_evaluation.f);
}

TEST(Nlopt, GradientAlgorithmsWithoutAnalyticGradientsPayForTheDifferences) {
  // No analytic gradient: the gate differentiates the model forward (h = 1e-6 max(1, |x_k|)) and
  // counts every perturbation, so a gradient point costs 1 + n = 3 evaluations and the objective
  // sees exactly as many calls as the budget counts. SLSQP still reaches the disc optimum: the
  // forward-difference error of grad f and grad c is O(h) = 1e-6 here (second derivatives 2),
  // which moves the KKT point by about as much: 1e-5 allows for it.
  for (const std::string a : {"LD_SLSQP", "LD_MMA"}) {
    DiscQuadratic disc;
    disc.gradients = false;
    NloptOptimizer opt = nlopt_with(a);
    const OptimizationResult r = run(opt, disc, 3000, 3);
    SCOPED_TRACE(a + ": " + r.stop_reason);
    EXPECT_EQ(disc.calls(), r.evaluations);
    EXPECT_LE(r.evaluations, 3000);
    EXPECT_GT(r.cost.gradient_evaluations, 0);
    EXPECT_GE(r.evaluations, 3 * r.cost.gradient_evaluations) << "every gradient costs 1 + n";
    EXPECT_TRUE(r.best_evaluation.feasible());
    EXPECT_LT((r.best - DiscQuadratic::optimum()).lpNorm<Eigen::Infinity>(), 1e-5) << r.best.transpose();
  }
  // With analytic gradients a gradient point costs one evaluation.
  DiscQuadratic exact;
  NloptOptimizer slsqp = nlopt_with("LD_SLSQP");
  const OptimizationResult r = run(slsqp, exact, 3000, 3);
  EXPECT_EQ(exact.calls(), r.evaluations);
  EXPECT_LT(r.evaluations, 3 * r.cost.gradient_evaluations);
  // MLSL picks its local solver by what the formulation offers: derivative-free here.
  DiscQuadratic disc;
  disc.gradients = false;
  NloptOptimizer mlsl = nlopt_with("G_MLSL_LDS");
  EXPECT_NO_THROW(run(mlsl, disc, 200));
  EXPECT_GT(disc.calls(), 0);
}

TEST(Nlopt, OptionsAreCheckedAndListed) {
  NloptOptimizer opt;
  const auto defaults = opt.options();
  EXPECT_EQ(defaults.at("algorithm"), "GN_ISRES");
  EXPECT_EQ(defaults.at("local_algorithm"), "auto");
  EXPECT_EQ(defaults.at("restarts"), "-1");
  opt.set_option("algorithm", "ln_cobyla");  // case-insensitive, stored canonically
  EXPECT_EQ(opt.options().at("algorithm"), "LN_COBYLA");
  opt.set_option("algorithm", "NLOPT_GN_CRS2_LM");
  EXPECT_EQ(opt.options().at("algorithm"), "GN_CRS2_LM");
  try {
    opt.set_option("algorithm", "GN_FOO");
    ADD_FAILURE();
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("'algorithm'"), std::string::npos) << m;
    EXPECT_NE(m.find("GN_FOO"), std::string::npos) << m;
    EXPECT_NE(m.find("GN_ISRES"), std::string::npos) << m;
  }
  try {
    opt.set_option("xtol_rel", "-1");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("xtol_rel"), std::string::npos) << e.what();
  }
  EXPECT_THROW(opt.set_option("no_such_key", "1"), Error);
  NloptOptimizer nested = nlopt_with("G_MLSL_LDS");
  nested.set_option("local_algorithm", "AUGLAG");
  DiscQuadratic disc;
  EXPECT_THROW(run(nested, disc, 100), Error);
}

// ---------------------------------------------------------------- nlopt: budget, seeds, threads

TEST(Nlopt, BudgetIsNeverExceeded) {
  for (const std::string a : {"GN_ISRES", "GN_DIRECT_L", "LN_COBYLA", "LD_SLSQP", "G_MLSL_LDS"}) {
    for (const long budget : {1L, 7L, 137L}) {
      MsCircle circle;
      NloptOptimizer opt = nlopt_with(a);
      const OptimizationResult r = run(opt, circle, budget);
      EXPECT_EQ(r.evaluations, budget) << a << " " << r.stop_reason;
      EXPECT_EQ(circle.calls(), budget) << a;
      EXPECT_NE(r.stop_reason.find("budget exhausted"), std::string::npos) << r.stop_reason;
    }
  }
}

TEST(Nlopt, LocalAlgorithmsMultiStartFromTheInitialPopulation) {
  // Started at (0.9, 0.9) COBYLA falls into the local optimum (0.75, 0.75) (f = 0.245); with one
  // restart it goes on from the next initial point, (0, 0), and finds the global one.
  MsCircle one, two;
  NloptOptimizer opt = nlopt_with("LN_COBYLA");
  opt.set_option("restarts", "0");
  const std::vector<VectorXd> seeds = {v2(0.9, 0.9), v2(0.0, 0.0)};
  const OptimizationResult r1 = run(opt, one, 5000, 1, seeds);
  EXPECT_NEAR(r1.best[0], 0.75, 1e-5) << r1.stop_reason;
  EXPECT_NEAR(r1.best_evaluation.f, 0.245, 1e-5);
  opt.set_option("restarts", "1");
  const OptimizationResult r2 = run(opt, two, 5000, 1, seeds);
  EXPECT_NEAR(r2.best[0], 0.25, 1e-5) << r2.stop_reason;
  EXPECT_NE(r2.stop_reason.find("2 starts"), std::string::npos) << r2.stop_reason;
}

TEST(Nlopt, SameSeedSameResultAlsoInParallelThreads) {
  const auto solve = [](const std::string& algorithm, std::uint64_t seed) {
    MsCircle circle;
    NloptOptimizer opt = nlopt_with(algorithm);
    return run(opt, circle, 3000, seed);
  };
  for (const std::string a : {"GN_ISRES", "GN_CRS2_LM", "GN_ESCH"}) {
    const OptimizationResult serial = solve(a, 11);
    const OptimizationResult again = solve(a, 11);
    EXPECT_EQ(serial.best, again.best) << a;
    EXPECT_EQ(serial.history, again.history) << a;
    EXPECT_NE(serial.history, solve(a, 12).history) << a << ": the seed is used";
    // Four concurrent runs, two with the same seed: each equals its serial run.
    std::vector<OptimizationResult> parallel(4);
    in_threads(4, [&](int t) { parallel[t] = solve(a, t % 2 == 0 ? 11 : 12); });
    EXPECT_EQ(parallel[0].history, serial.history) << a;
    EXPECT_EQ(parallel[2].history, serial.history) << a;
    EXPECT_EQ(parallel[1].history, parallel[3].history) << a;
  }
  EXPECT_TRUE(NloptOptimizer::rng_is_thread_local()) << "Debian's NLopt keeps its RNG per thread";
}

// ---------------------------------------------------------------- ipopt

TEST(Ipopt, ConvergesToTheKnownOptima) {
  {
    DiscQuadratic disc;
    IpoptOptimizer opt;
    opt.set_option("restarts", "0");
    const OptimizationResult r = run(opt, disc, 2000);
    SCOPED_TRACE(r.stop_reason);
    EXPECT_TRUE(r.best_evaluation.feasible());
    EXPECT_LT((r.best - DiscQuadratic::optimum()).lpNorm<Eigen::Infinity>(), 1e-6);
    EXPECT_NE(r.stop_reason.find("solved"), std::string::npos);
    EXPECT_LT(r.evaluations, 200) << "an interior point method on a 2-D smooth problem";
    EXPECT_EQ(disc.calls(), r.evaluations);
  }
  {
    // Multi-start: from (0.9, 0.9) Ipopt ends on the local branch; the random restarts that
    // follow within the budget find the global tangency point.
    MsCircle circle;
    IpoptOptimizer opt;
    // (About half of the box lies in the basin of the global branch, so a few random starts
    // suffice; Ipopt's own overhead is ~3 ms per iteration here, hence the small budget.)
    const OptimizationResult r = run(opt, circle, 300, 5, {v2(0.9, 0.9)});
    SCOPED_TRACE(r.stop_reason);
    EXPECT_TRUE(r.best_evaluation.feasible());
    EXPECT_LT((r.best - MsCircle::optimum()).lpNorm<Eigen::Infinity>(), 1e-6);
    EXPECT_NEAR(r.best_evaluation.f, MsCircle::optimal_value(), 1e-6);
    EXPECT_EQ(r.evaluations, 300);
    EXPECT_EQ(circle.calls(), 300);
  }
}

TEST(Ipopt, BothLowRankSolversTakeTheSameSteps) {
  // limited_memory_aug_solver only changes how Ipopt solves its Newton system with the L-BFGS
  // Hessian (an extended augmented system, the default, or Sherman-Morrison's formula, Ipopt's
  // default), and min_refinement_steps 0 only skips a refinement step that Ipopt's residual test
  // does not ask for: the steps agree up to rounding, so one start (restarts 0) takes the same
  // iterations and ends at the same point. On the disc and on MsCircle (64 constraints, the
  // Ms-circle shape) the rounding differences (~1e-15) never flip a line-search decision, so the
  // evaluation counts are equal; the optima agree to tol = 1e-8 (1e-7 allows Ipopt's scaling).
  struct Case {
    std::unique_ptr<Toy> problem;
    VectorXd start;
  };
  std::vector<Case> cases;
  cases.push_back({std::make_unique<DiscQuadratic>(), v2(-1.5, 1.5)});
  cases.push_back({std::make_unique<MsCircle>(), v2(0.1, 0.1)});
  for (Case& c : cases) {
    std::vector<OptimizationResult> results;
    for (const char* solver : {"extended", "sherman-morrison"})
      for (const char* refinement : {"0", "1"}) {
        IpoptOptimizer opt;
        opt.set_option("restarts", "0");
        opt.set_option("limited_memory_aug_solver", solver);
        opt.set_option("min_refinement_steps", refinement);
        results.push_back(run(opt, *c.problem, 2000, 1, {c.start}));
        SCOPED_TRACE(std::string(solver) + ", min_refinement_steps " + refinement + ": " +
                     results.back().stop_reason);
        EXPECT_NE(results.back().stop_reason.find("solved"), std::string::npos);
      }
    for (const OptimizationResult& r : results) {
      EXPECT_EQ(r.evaluations, results[0].evaluations);
      EXPECT_LT((r.best - results[0].best).lpNorm<Eigen::Infinity>(), 1e-7);
    }
  }
  IpoptOptimizer defaults;
  EXPECT_EQ(defaults.options().at("limited_memory_aug_solver"), "extended");
  EXPECT_EQ(defaults.options().at("min_refinement_steps"), "0");
  EXPECT_EQ(defaults.options().at("limited_memory_max_history"), "6");
  EXPECT_EQ(defaults.options().at("mu_oracle"), "loqo");
  EXPECT_THROW(defaults.set_option("limited_memory_aug_solver", "woodbury"), Error);
  EXPECT_THROW(defaults.set_option("min_refinement_steps", "11"), Error);
  EXPECT_THROW(defaults.set_option("limited_memory_max_history", "-1"), Error);
  EXPECT_THROW(defaults.set_option("mu_oracle", "mehrotra"), Error);
  // Cross-field: a barrier rule of the adaptive strategy given with the monotone one is refused
  // before the first evaluation; the default rule with monotone runs (nothing was asked of it).
  DiscQuadratic disc;
  IpoptOptimizer monotone;
  monotone.set_option("mu_strategy", "monotone");
  monotone.set_option("restarts", "0");
  EXPECT_NO_THROW(run(monotone, disc, 200, 1, {v2(-1.5, 1.5)}));
  monotone.set_option("mu_oracle", "probing");
  EXPECT_THROW(monotone.validate(disc), Error);
}

TEST(Ipopt, EveryBarrierOracleReachesTheKnownOptima) {
  // mu_oracle changes the iterates (the barrier parameter of each iteration), not the problem:
  // from the same start, one start of each reaches the known optimum (tol 1e-8; 1e-6 as above).
  for (const char* oracle : {"loqo", "probing", "quality-function"}) {
    DiscQuadratic disc;
    MsCircle circle;
    IpoptOptimizer opt;
    opt.set_option("restarts", "0");
    opt.set_option("mu_oracle", oracle);
    const OptimizationResult d = run(opt, disc, 2000, 1, {v2(-1.5, 1.5)});
    const OptimizationResult c = run(opt, circle, 2000, 1, {v2(0.1, 0.1)});
    SCOPED_TRACE(std::string(oracle) + ": " + d.stop_reason + "; " + c.stop_reason);
    EXPECT_LT((d.best - DiscQuadratic::optimum()).lpNorm<Eigen::Infinity>(), 1e-6);
    EXPECT_LT((c.best - MsCircle::optimum()).lpNorm<Eigen::Infinity>(), 1e-6);
    EXPECT_NE(d.stop_reason.find("solved"), std::string::npos);
    EXPECT_NE(c.stop_reason.find("solved"), std::string::npos);
  }
}

TEST(Ipopt, DerivativeCheckerCatchesAWrongGradient) {
  DiscQuadratic right;
  WrongGradient wrong;
  IpoptOptimizer opt;
  opt.set_option("restarts", "0");
  opt.set_option("derivative_test", "first-order");
  const OptimizationResult good = run(opt, right, 500);
  EXPECT_EQ(opt.derivative_errors(), 0) << good.stop_reason;
  EXPECT_NE(good.stop_reason.find("derivative checker: 0 error(s)"), std::string::npos);
  run(opt, wrong, 500);
  EXPECT_GE(opt.derivative_errors(), 1) << "grad f[1] is 1.5 times too large";
  opt.set_option("derivative_test", "none");
  run(opt, right, 500);
  EXPECT_EQ(opt.derivative_errors(), -1);
}

TEST(Ipopt, DifferencedGradientsRespectTheBudgetAndIsDeterministic) {
  // Without analytic gradients the gate's counted forward differences feed Ipopt (1e-5: as for
  // SLSQP above, the O(h) = 1e-6 gradient error moves the solution by about as much).
  DiscQuadratic no_gradients;
  no_gradients.gradients = false;
  IpoptOptimizer opt;
  {
    IpoptOptimizer once;
    once.set_option("restarts", "0");
    const OptimizationResult r = run(once, no_gradients, 2000);
    EXPECT_EQ(no_gradients.calls(), r.evaluations) << r.stop_reason;
    EXPECT_LT((r.best - DiscQuadratic::optimum()).lpNorm<Eigen::Infinity>(), 1e-5) << r.stop_reason;
  }
  for (const long budget : {1L, 5L, 133L}) {
    MsCircle circle;
    const OptimizationResult r = run(opt, circle, budget, 9);
    EXPECT_EQ(r.evaluations, budget) << r.stop_reason;
    EXPECT_EQ(circle.calls(), budget);
  }
  MsCircle a, b;
  const OptimizationResult ra = run(opt, a, 200, 21), rb = run(opt, b, 200, 21);
  EXPECT_EQ(ra.best, rb.best);
  EXPECT_EQ(ra.history, rb.history);
  EXPECT_THROW(opt.set_option("mu_strategy", "fast"), Error);
  EXPECT_THROW(opt.set_option("tol", "0"), Error);
  EXPECT_EQ(opt.options().at("max_iter"), "500");
}

TEST(Ipopt, UnconstrainedAndInParallelThreads) {
  Sphere sphere(3);
  IpoptOptimizer opt;
  opt.set_option("restarts", "0");
  const OptimizationResult r = run(opt, sphere, 200);
  EXPECT_LT(r.best_evaluation.fitness, 1e-12) << r.stop_reason;
  // Ipopt runs are serialised by a mutex (MUMPS); results do not depend on the threads.
  const auto solve = [](std::uint64_t seed) {
    MsCircle circle;
    IpoptOptimizer ipopt;
    return run(ipopt, circle, 120, seed);
  };
  const OptimizationResult serial = solve(4);
  std::vector<OptimizationResult> parallel(3);
  in_threads(3, [&](int t) { parallel[t] = solve(4); });
  for (const OptimizationResult& p : parallel) EXPECT_EQ(p.history, serial.history);
}

// ---------------------------------------------------------------- default stopping rules

/// As run(), with the default stopping rules on (RunOptions::stop_rules, design's default).
OptimizationResult run_with_rules(Optimizer& opt, Objective& objective, long budget, std::uint64_t seed = 1) {
  RunOptions options;
  options.budget = budget;
  options.seed = seed;
  Tracker tracker(objective, options);
  return run_optimizer(opt, tracker);
}

TEST(DefaultStopRules, MultiStartsEndAfterFiveStartsWithoutABetterPoint) {
  // On the disc every start of a local solver converges to the one optimum: after the first
  // start no start finds a better point, so the run ends after 1 + 5 starts, far inside the
  // budget, reported as stalled.
  std::vector<std::unique_ptr<Optimizer>> local;
  local.push_back(std::make_unique<IpoptOptimizer>());
  local.push_back(std::make_unique<NloptOptimizer>(nlopt_with("LD_SLSQP")));
  for (auto& opt : local) {
    DiscQuadratic disc;
    const OptimizationResult r = run_with_rules(*opt, disc, 100000);
    SCOPED_TRACE(opt->name() + ": " + r.stop_reason);
    EXPECT_EQ(r.status, RunStatus::stalled);
    EXPECT_NE(r.stop_reason.find("6 starts"), std::string::npos);
    EXPECT_NE(r.stop_reason.find("no better point in the last 5 starts"), std::string::npos);
    EXPECT_LT(r.evaluations, 5000);
    EXPECT_LT((r.best - DiscQuadratic::optimum()).lpNorm<Eigen::Infinity>(), 1e-6) << "as good as before";
  }
}

TEST(DefaultStopRules, GlobalMethodsEndWhenTheBestStopsImproving) {
  // NLopt's CRS2 on the disc reaches the optimum to rounding long before 100000 evaluations; the
  // gate's best then stops improving and the run ends 30 x 60 = 1800 evaluations later.
  DiscQuadratic disc;
  NloptOptimizer crs = nlopt_with("GN_CRS2_LM");
  const OptimizationResult r = run_with_rules(crs, disc, 100000);
  SCOPED_TRACE(r.stop_reason);
  EXPECT_EQ(r.status, RunStatus::stalled);
  EXPECT_NE(r.stop_reason.find("no improvement in the last 1800 evaluations"), std::string::npos);
  EXPECT_LT(r.evaluations, 100000);
#ifdef RECEPTUNE_HAVE_PAGMO
  // pso has no stop of its own in pagmo: the bridge's rule ends it (30 generations of 40).
  Sphere sphere(3);
  std::unique_ptr<Optimizer> pso = optimizer_registry().create("pagmo");
  pso->set_option("algorithm", "pso");
  const OptimizationResult p = run_with_rules(*pso, sphere, 1000000);
  SCOPED_TRACE(p.stop_reason);
  EXPECT_EQ(p.status, RunStatus::stalled);
  EXPECT_NE(p.stop_reason.find("no improvement in the last 1200 evaluations"), std::string::npos);
  EXPECT_LT(p.evaluations, 1000000);
  // Improvements below 1e-9 (1 + |f|) do not count, so the run ends once the swarm's gains are
  // that small: 8.7e-12 measured (seed 1); 1e-8 leaves room for other platforms' rounding.
  EXPECT_LT(p.best_evaluation.fitness, 1e-8);
#endif
}

TEST(AllThree, StopOnTheTimeLimit) {
  // A budget that would take hours and a 0.1 s limit: each returns, saying why.
  std::vector<std::unique_ptr<Optimizer>> optimizers;
  optimizers.push_back(std::make_unique<NloptOptimizer>(nlopt_with("GN_ISRES")));
  optimizers.push_back(std::make_unique<NloptOptimizer>(nlopt_with("LD_SLSQP")));
  optimizers.push_back(std::make_unique<IpoptOptimizer>());
#ifdef RECEPTUNE_HAVE_PAGMO
  optimizers.push_back(optimizer_registry().create("pagmo"));
  optimizers.back()->set_option("restarts", "-1");
#endif
  for (auto& opt : optimizers) {
    MsCircle circle;
    RunOptions options;
    options.stop_rules = false;  // the time limit must be what ends the run
    options.budget = 1000000000L;
    options.time_limit_s = 0.1;
    Tracker tracker(circle, options);
    const OptimizationResult r = run_optimizer(*opt, tracker);
    EXPECT_NE(r.stop_reason.find("time limit reached"), std::string::npos) << r.stop_reason;
    EXPECT_LT(r.evaluations, options.budget);
    EXPECT_EQ(circle.calls(), r.evaluations);
  }
}

// ---------------------------------------------------------------- pagmo

TEST(Pagmo, IsRegisteredWhenBuiltWithPagmo) {
#ifdef RECEPTUNE_HAVE_PAGMO
  EXPECT_TRUE(optimizer_registry().contains("pagmo"));
#else
  EXPECT_FALSE(optimizer_registry().contains("pagmo"));
  GTEST_SKIP() << "built without pagmo";
#endif
}

#ifdef RECEPTUNE_HAVE_PAGMO
std::unique_ptr<Optimizer> pagmo_with(const std::string& algorithm) {
  std::unique_ptr<Optimizer> opt = optimizer_registry().create("pagmo");
  opt->set_option("algorithm", algorithm);
  return opt;
}

TEST(Pagmo, EveryAlgorithmReachesTheSphereOptimum) {
  // 4-D sphere f = |x - 0.3|^2 on [-1, 1]^4, budget 10000, population 40. Thresholds from what
  // each reached for seeds 1, 4, 7 (measured, in brackets): the DE family, cmaes and xnes stop by
  // pagmo's ftol = 1e-6 on the population's spread after 1200-4100 evaluations (1e-9..5e-8);
  // pso / pso_gen use the whole budget (1e-17..6e-16); sga's polynomial mutation (3e-5..4e-5)
  // and gaco's kernel density resolution (1.7e-4..2.1e-4) are coarser.
  const std::vector<std::pair<std::string, double>> cases = {
      {"sga", 2e-4},   {"pso", 1e-12},  {"pso_gen", 1e-12}, {"de", 1e-6},  {"sade", 1e-6},
      {"de1220", 1e-6}, {"cmaes", 1e-6}, {"xnes", 1e-6},    {"gaco", 1e-3}};
  for (const auto& [algorithm, threshold] : cases) {
    Sphere sphere(4);
    auto opt = pagmo_with(algorithm);
    const OptimizationResult r = run(*opt, sphere, 10000, 4);
    SCOPED_TRACE(algorithm + ": " + r.stop_reason);
    EXPECT_LT(r.best_evaluation.fitness, threshold);
    EXPECT_LE(r.evaluations, 10000);
    EXPECT_EQ(sphere.calls(), r.evaluations);
  }
}

TEST(Pagmo, BudgetSeedsAndInitialPopulation) {
  for (const std::string a : {"sga", "de", "cmaes", "pso"}) {
    for (const long budget : {3L, 40L, 1001L}) {
      Sphere sphere(3);
      auto opt = pagmo_with(a);
      opt->set_option("restarts", "-1");
      const OptimizationResult r = run(*opt, sphere, budget, 2);
      EXPECT_EQ(r.evaluations, budget) << a << " " << r.stop_reason;
      EXPECT_EQ(sphere.calls(), budget) << a;
    }
    Sphere s1(3), s2(3), s3(3);
    auto opt = pagmo_with(a);
    const OptimizationResult r1 = run(*opt, s1, 2000, 8), r2 = run(*opt, s2, 2000, 8);
    EXPECT_EQ(r1.best, r2.best) << a;
    EXPECT_EQ(r1.history, r2.history) << a;
    EXPECT_NE(r1.history, run(*opt, s3, 2000, 9).history) << a;
  }
  // The first initial point is evaluated first: the optimum given as a seed is found at once.
  Sphere sphere(3);
  auto opt = pagmo_with("sade");
  const OptimizationResult r = run(*opt, sphere, 500, 1, {VectorXd::Constant(3, 0.3)});
  EXPECT_EQ(r.best_evaluation.fitness, 0.0);
  ASSERT_FALSE(r.history.empty());
  EXPECT_EQ(r.history.front().first, 1);
  // Concurrent runs give the serial result.
  const auto solve = [](std::uint64_t seed) {
    Sphere s(3);
    auto de = pagmo_with("de");
    return run(*de, s, 1000, seed);
  };
  const OptimizationResult serial = solve(5);
  std::vector<OptimizationResult> parallel(3);
  in_threads(3, [&](int t) { parallel[t] = solve(5); });
  for (const OptimizationResult& p : parallel) EXPECT_EQ(p.history, serial.history);
  EXPECT_THROW(opt->set_option("algorithm", "nsga2"), Error);
  EXPECT_THROW(opt->set_option("population", "3"), Error);
  opt->set_option("algorithm", "cmaes");
  opt->set_option("variant", "3");
  EXPECT_THROW(run(*opt, sphere, 100), Error);
}
#endif

}  // namespace
