#include "nlopt_optimizer.hpp"

#include <nlopt.h>

#include <algorithm>
#include <cctype>
#include <climits>
#include <cmath>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>

#include <receptune/error.hpp>
#include <receptune/registry.hpp>

namespace receptune {

namespace {

// ---------------------------------------------------------------- algorithm names

using OptPtr = std::unique_ptr<std::remove_pointer<nlopt_opt>::type, decltype(&nlopt_destroy)>;

OptPtr make_opt(nlopt_algorithm a, unsigned n) { return OptPtr(nlopt_create(a, n), &nlopt_destroy); }

std::string upper_case(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::toupper(c); });
  if (s.rfind("NLOPT_", 0) == 0) s.erase(0, 6);
  return s;
}

/// NLopt's own name table (nlopt_algorithm_from_string), so every algorithm of the installed
/// NLopt is available; -1 when unknown.
int find_algorithm(const std::string& name) {
  return static_cast<int>(nlopt_algorithm_from_string(upper_case(name).c_str()));
}

std::string algorithm_name(nlopt_algorithm a) { return nlopt_algorithm_to_string(a); }

[[noreturn]] void unknown_algorithm(const std::string& key, const std::string& value) {
  throw Error("nlopt: option '" + key + "' = '" + value +
              "' is not an NLopt algorithm (e.g. GN_ISRES, GN_ESCH, GN_CRS2_LM, GN_DIRECT_L, "
              "G_MLSL_LDS, LN_COBYLA, LN_BOBYQA, LN_SBPLX, LD_SLSQP, LD_MMA, LD_LBFGS, AUGLAG)");
}

/// The families that take a subsidiary local optimizer (nlopt_set_local_optimizer).
bool takes_local(const std::string& name) {
  return name.find("MLSL") != std::string::npos || name.find("AUGLAG") != std::string::npos;
}
/// L*: a local method (multi-start applies). The AUGLAG family is as local as its subsolver.
bool is_local(const std::string& name) {
  return name[0] == 'L' || name.rfind("AUGLAG", 0) == 0;
}
/// LD_* / GD_*: NLopt's naming says the algorithm itself asks for gradients.
bool named_gradient(const std::string& name) { return name.size() > 1 && name[1] == 'D'; }

/// Asks NLopt whether the algorithm accepts inequality constraints: it refuses them with
/// NLOPT_INVALID_ARGS for the algorithms that do not.
bool accepts_constraints(nlopt_algorithm a, unsigned n) {
  OptPtr opt = make_opt(a, n);
  if (!opt) return false;
  const auto dummy = [](unsigned, double*, unsigned, const double*, double*, void*) {};
  return nlopt_add_inequality_mconstraint(opt.get(), 1, dummy, nullptr, nullptr) == NLOPT_SUCCESS;
}

// ---------------------------------------------------------------- the resolved plan of a run

enum class Mode {
  Fitness,        ///< derivative-free, minimise Tracker::evaluate(x).fitness
  Smooth,         ///< minimise f from evaluate_constrained (with gradient when asked)
  Native,         ///< f and c from evaluate_constrained, c passed as NLopt constraints
  SmoothPenalty,  ///< gradient-based without constraint support: f + rho sum max(0, c)^2
};

struct Plan {
  nlopt_algorithm algorithm;
  std::string name;
  bool has_local = false;
  nlopt_algorithm local = NLOPT_LN_BOBYQA;
  std::string local_name;
  bool gradient = false;  ///< the run asks for gradients
  bool local_search = false;
  std::string handling;   ///< none | native | penalty
  Mode mode = Mode::Fitness;
};

/// local_algorithm = auto (measured on the toys of tests/test_optimizers_gradient.cpp):
/// - AUGLAG*: its subproblems are smooth (augmented Lagrangian): LD_SLSQP with gradients, else
///   LN_BOBYQA;
/// - *MLSL* on a constrained formulation: MLSL cannot pass constraints on, so the local solver
///   sees the penalised fitness, whose L1 penalty has a kink at the optimum: LN_SBPLX (BOBYQA's
///   quadratic models stall 3e-3 away, SLSQP on the smooth quadratic penalty ends infeasible);
/// - *MLSL* unconstrained: LD_SLSQP with gradients, else LN_BOBYQA.
/// GN_MLSL* is derivative-free and GD_MLSL* gradient-based by name.
/// A gradient solver makes sense: the problem has a smooth model (its gradient analytic or by
/// the gate's counted differences) or analytic derivatives.
bool smooth_model(const Objective& objective) { return objective.has_model() || objective.has_analytic_gradient(); }
int model_constraints(const Objective& objective) {
  return objective.has_model() ? objective.model_inequality_count() : objective.inequality_count();
}

std::string auto_local(const std::string& name, const Objective& objective) {
  const bool gradient = name.rfind("GN_", 0) == 0   ? false
                        : name.rfind("GD_", 0) == 0 ? true
                                                    : smooth_model(objective);
  if (name.find("AUGLAG") != std::string::npos) return gradient ? "LD_SLSQP" : "LN_BOBYQA";
  if (model_constraints(objective) > 0 && name.rfind("GD_", 0) != 0) return "LN_SBPLX";
  return gradient ? "LD_SLSQP" : "LN_BOBYQA";
}

Plan make_plan(const NloptOptions& o, const Objective& objective) {
  Plan p;
  const int a = find_algorithm(o.algorithm);
  if (a < 0) unknown_algorithm("algorithm", o.algorithm);
  p.algorithm = static_cast<nlopt_algorithm>(a);
  p.name = algorithm_name(p.algorithm);
  p.gradient = named_gradient(p.name);
  p.local_search = is_local(p.name);
  if (takes_local(p.name)) {
    p.has_local = true;
    std::string local = o.local_algorithm;
    if (upper_case(local) == "AUTO") local = auto_local(p.name, objective);
    const int l = find_algorithm(local);
    if (l < 0) unknown_algorithm("local_algorithm", o.local_algorithm);
    p.local = static_cast<nlopt_algorithm>(l);
    p.local_name = algorithm_name(p.local);
    if (takes_local(p.local_name))
      throw Error("nlopt: local_algorithm " + p.local_name + " itself needs a local algorithm");
    p.gradient = p.gradient || named_gradient(p.local_name);
  }
  if ((objective.has_model() ? objective.model_equality_count() : objective.equality_count()) > 0)
    throw Error("nlopt: equality constraints are not supported by this plugin yet");

  const unsigned n = static_cast<unsigned>(std::max(1, objective.dimension()));
  if (model_constraints(objective) == 0) {
    p.handling = "none";
  } else if (o.constraints == "penalty") {
    p.handling = "penalty";
  } else if (accepts_constraints(p.algorithm, n)) {
    p.handling = "native";
  } else if (o.constraints == "native") {
    throw Error("nlopt: " + p.name + " does not accept constraints (constraints = native); use "
                "constraints = auto or penalty, or GN_ISRES, LN_COBYLA, LD_SLSQP, LD_MMA");
  } else {
    p.handling = "penalty";
  }
  if (p.handling == "native")
    p.mode = Mode::Native;
  else if (!p.gradient)
    p.mode = Mode::Fitness;
  else
    p.mode = p.handling == "penalty" ? Mode::SmoothPenalty : Mode::Smooth;
  return p;
}

// ---------------------------------------------------------------- callbacks

/// State shared by the objective and constraint callbacks of one nlopt_optimize call.
struct Callbacks {
  Tracker& tracker;
  Mode mode;
  bool gradient;
  int n, m;
  double penalty;
  nlopt_opt opt = nullptr;
  // The last point evaluated (NLopt asks for f and c separately at the same x).
  bool cached = false;
  Eigen::VectorXd x;
  double f = 0.0;
  Eigen::VectorXd grad, c;
  Eigen::MatrixXd jac;
  Fitness smooth;
  ModelDerivatives derivatives;
  double last_returned = 0.0;
  std::exception_ptr error;
  sdk::EvaluationStall* stall = nullptr;  // a global method's stop rule (none for local searches)
  bool stalled = false;

  Callbacks(Tracker& t, Mode mo, bool g, int n_, int m_, double rho)
      : tracker(t), mode(mo), gradient(g), n(n_), m(m_), penalty(rho), x(Eigen::VectorXd::Zero(n_)),
        grad(Eigen::VectorXd::Zero(n_)), c(Eigen::VectorXd::Zero(m_)), jac(Eigen::MatrixXd::Zero(m_, n_)) {}

  /// Evaluates x unless it is the cached point; false when the run must stop instead.
  bool evaluate(const double* xp) {
    const Eigen::Map<const Eigen::VectorXd> point(xp, n);
    if (cached && point == x) return true;
    if (stall && stall->check(tracker)) stalled = true;
    if (stalled || tracker.done()) {
      nlopt_force_stop(opt);
      return false;
    }
    x = point;
    cached = false;
    if (mode == Mode::Fitness) {
      f = tracker.evaluate(x).fitness;
    } else {
      tracker.evaluate_model(x, smooth, gradient ? &derivatives : nullptr);
      f = smooth.f;
      c = smooth.c_ineq;
      if (gradient) {
        grad = derivatives.grad_f;
        jac = derivatives.jac_ineq;
      }
      check_sizes();
    }
    if (!std::isfinite(f) || (mode != Mode::Fitness && !c.allFinite()) ||
        (gradient && !grad.allFinite()))
      throw ObjectiveFault("the objective's smooth model returned a non-finite value at a point");
    if (mode == Mode::SmoothPenalty) {
      // f + rho * sum max(0, c_i)^2 and its exact gradient (C1 across c_i = 0).
      for (int i = 0; i < m; ++i) {
        if (c[i] <= 0.0) continue;
        f += penalty * c[i] * c[i];
        grad += (2.0 * penalty * c[i]) * jac.row(i).transpose();
      }
    }
    cached = true;
    return true;
  }

  void check_sizes() const {
    const int expected_c = mode == Mode::Smooth ? static_cast<int>(c.size()) : m;
    if (c.size() != expected_c || (gradient && grad.size() != n) ||
        (gradient && m > 0 && (jac.rows() != m || jac.cols() != n)))
      throw ObjectiveFault("nlopt: the smooth model returned arrays of the wrong size (" +
                  std::to_string(c.size()) + " constraints for " + std::to_string(m) + ")");
  }

  static double objective(unsigned, const double* xp, double* g, void* data) {
    auto* self = static_cast<Callbacks*>(data);
    try {
      if (!self->evaluate(xp)) {
        if (g) std::fill(g, g + self->n, 0.0);
        return self->last_returned;
      }
      if (g) Eigen::Map<Eigen::VectorXd>(g, self->n) = self->grad;
      self->last_returned = self->f;
      return self->f;
    } catch (...) {
      self->error = std::current_exception();
      nlopt_force_stop(self->opt);
      return self->last_returned;
    }
  }

  static void constraints(unsigned m, double* result, unsigned, const double* xp, double* g,
                          void* data) {
    auto* self = static_cast<Callbacks*>(data);
    try {
      if (!self->evaluate(xp)) {
        std::fill(result, result + m, 0.0);
        if (g) std::fill(g, g + m * self->n, 0.0);
        return;
      }
      Eigen::Map<Eigen::VectorXd>(result, m) = self->c;
      // NLopt's layout: grad[i * n + j] = d c_i / d x_j (row-major).
      if (g)
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
            g, m, self->n) = self->jac;
    } catch (...) {
      self->error = std::current_exception();
      nlopt_force_stop(self->opt);
      std::fill(result, result + m, 0.0);
    }
  }
};

void set_tolerances(nlopt_opt opt, const NloptOptions& o) {
  nlopt_set_xtol_rel(opt, o.xtol_rel);
  nlopt_set_ftol_rel(opt, o.ftol_rel);
  nlopt_set_ftol_abs(opt, o.ftol_abs);
}


/// One run of a small stochastic NLopt search, returning the points it asked for. With
/// `disturb`, a second thread reseeds NLopt's generator in the middle of the run.
std::vector<double> probe_run(bool disturb) {
  struct State {
    std::vector<double> xs;
    bool disturb;
  } state{{}, disturb};
  OptPtr opt = make_opt(NLOPT_GN_CRS2_LM, 1);
  const double lo = -1.0, hi = 1.0;
  nlopt_set_lower_bounds(opt.get(), &lo);
  nlopt_set_upper_bounds(opt.get(), &hi);
  nlopt_set_maxeval(opt.get(), 40);
  nlopt_set_min_objective(
      opt.get(),
      [](unsigned, const double* x, double*, void* data) {
        auto* s = static_cast<State*>(data);
        s->xs.push_back(x[0]);
        if (s->disturb && s->xs.size() == 3) std::thread([] { nlopt_srand(987654321UL); }).join();
        return x[0] * x[0];
      },
      &state);
  nlopt_srand(12345UL);
  double x = 0.5, f = 0.0;
  nlopt_optimize(opt.get(), &x, &f);
  return state.xs;
}

std::mutex& global_rng_mutex() {
  static std::mutex m;
  return m;
}

}  // namespace

void NloptOptions::describe(sdk::OptionTable& t) {
  NloptOptions& o = *this;
  const auto nonnegative = [](double v) { return v >= 0.0; };
  t.choice("constraints", o.constraints, {"auto", "native", "penalty"});
  t.integer("restarts", o.restarts, [](long v) { return v >= -1; },
            "an integer >= 0, or -1 (restart while the budget lasts)");
  t.integer("stall_starts", o.stall_starts, [](long v) { return v >= -1; },
            "an integer >= 0 (0 disables the stop), or -1 (the default rule)");
  t.integer("stall_evaluations", o.stall_evaluations, [](long v) { return v >= -1; },
            "an integer >= 0 (0 disables the stop), or -1 (the default rule)");
  t.integer("population", o.population, [](long v) { return v >= 0 && v <= sdk::kMaxPopulation; },
            "an integer in [0, 1000000] (0: NLopt's default)");
  t.real("xtol_rel", o.xtol_rel, nonnegative, "a number >= 0");
  t.real("ftol_rel", o.ftol_rel, nonnegative, "a number >= 0");
  t.real("ftol_abs", o.ftol_abs, nonnegative, "a number >= 0");
  t.real("constraint_tol", o.constraint_tol, nonnegative, "a number >= 0");
  t.real("penalty", o.penalty, [](double v) { return v > 0.0; }, "a number > 0");
}


// ---------------------------------------------------------------- NloptOptimizer

bool NloptOptimizer::rng_is_thread_local() {
  static const bool thread_local_rng = probe_run(false) == probe_run(true);
  return thread_local_rng;
}

std::string NloptOptimizer::description() const {
  return "any NLopt algorithm by name (default GN_ISRES); constraints native where NLopt accepts "
         "them, penalised otherwise; multi-start for local algorithms";
}

void NloptOptimizer::set_option(const std::string& key, const std::string& value) {
  if (key == "algorithm" || key == "local_algorithm") {
    const bool is_auto = key == "local_algorithm" && upper_case(value) == "AUTO";
    if (!is_auto && find_algorithm(value) < 0) unknown_algorithm(key, value);
    const std::string canonical =
        is_auto ? "auto" : algorithm_name(static_cast<nlopt_algorithm>(find_algorithm(value)));
    (key == "algorithm" ? options_.algorithm : options_.local_algorithm) = canonical;
    return;
  }
  TabledOptimizer::set_option(key, value);
}

std::map<std::string, std::string> NloptOptimizer::options() const {
  std::map<std::string, std::string> values = TabledOptimizer::options();
  values["algorithm"] = options_.algorithm;
  values["local_algorithm"] = options_.local_algorithm;
  return values;
}

bool NloptOptimizer::uses_gradients() const {
  const int a = find_algorithm(options_.algorithm);
  if (a >= 0 && named_gradient(options_.algorithm)) return true;
  const int l = find_algorithm(options_.local_algorithm);
  return a >= 0 && takes_local(options_.algorithm) && l >= 0 &&
         named_gradient(options_.local_algorithm);
}

void NloptOptimizer::validate(const Objective& problem) const { make_plan(options_, problem); }

std::string NloptOptimizer::constraint_handling(const Objective& objective) const {
  return make_plan(options_, objective).handling;
}

OptimizationResult NloptOptimizer::minimize(Tracker& tracker) {
  const NloptOptions& o = options_;
  const Plan plan = make_plan(o, tracker.problem());
  const int n = tracker.dimension();
  // Constraint values are asked for only when NLopt gets them or the smooth penalty uses them.
  const bool uses_c = plan.mode == Mode::Native || plan.mode == Mode::SmoothPenalty;
  const int m = uses_c ? tracker.model_inequality_count() : 0;

  OptPtr opt = make_opt(plan.algorithm, static_cast<unsigned>(n));
  if (!opt) throw Error("nlopt: cannot create " + plan.name + " for dimension " + std::to_string(n));
  Callbacks callbacks(tracker, plan.mode, plan.gradient, n, m, o.penalty);
  callbacks.opt = opt.get();
  nlopt_set_lower_bounds(opt.get(), tracker.lower().data());
  nlopt_set_upper_bounds(opt.get(), tracker.upper().data());
  nlopt_set_min_objective(opt.get(), &Callbacks::objective, &callbacks);
  if (plan.mode == Mode::Native) {
    const std::vector<double> tol(m, o.constraint_tol);
    if (nlopt_add_inequality_mconstraint(opt.get(), static_cast<unsigned>(m), &Callbacks::constraints,
                                         &callbacks, tol.data()) != NLOPT_SUCCESS)
      throw Error("nlopt: " + plan.name + " refused the constraints: " + nlopt_get_errmsg(opt.get()));
  }
  // NLopt's global methods are meant to be stopped by the budget: an ftol / xtol stop ends CRS2
  // or DIRECT at the first small improvement, far from the optimum (measured on the toys of
  // tests/test_optimizers_gradient.cpp), so the tolerances apply to local searches only.
  if (plan.local_search) set_tolerances(opt.get(), o);
  if (o.population > 0) nlopt_set_population(opt.get(), static_cast<unsigned>(o.population));
  if (plan.has_local) {
    OptPtr local = make_opt(plan.local, static_cast<unsigned>(n));
    set_tolerances(local.get(), o);
    nlopt_set_local_optimizer(opt.get(), local.get());  // NLopt keeps its own copy
  }

  // NLopt's generator: per thread in the usual builds; otherwise one run at a time (see header).
  std::unique_lock<std::mutex> lock(global_rng_mutex(), std::defer_lock);
  if (!rng_is_thread_local()) lock.lock();
  nlopt_srand(static_cast<unsigned long>(tracker.options().seed));

  // Multi-start for local algorithms (the seeds first, then points drawn from the run's seed).
  sdk::StartPoints starts(tracker, tracker.options().seed, "nlopt");
  sdk::Restarts restarts(plan.local_search ? o.restarts : 0,
                         plan.local_search ? sdk::rule_setting(tracker, o.stall_starts, sdk::kDefaultStallStarts) : 0);
  restarts.use_start_points(starts);
  // Global methods: no better point in stall_evaluations evaluations (default 30 generations of
  // the population: `population`, else 20 (n + 1), ISRES's default).
  const long generation = o.population > 0 ? o.population : 20L * (n + 1);
  sdk::EvaluationStall stall(plan.local_search ? 0 : sdk::rule_setting(tracker, o.stall_evaluations, 30 * generation), 1e-9);
  if (stall.window() > 0) callbacks.stall = &stall;
  std::string label = plan.name + (plan.has_local ? "/" + plan.local_name : std::string()) + ", " +
                      (plan.handling == "none" ? std::string("no constraints")
                                               : plan.handling + " constraints");
  const RunStatus status = restarts.run(tracker, [&](long) {
    Eigen::VectorXd x = starts.next();
    callbacks.cached = false;
    // NLopt's own count includes repeated points, which the cache answers without an evaluation
    // (DIRECT_L and ESCH re-ask the previous point for 60-75 % of their calls on the toys of the
    // tests), so NLopt's maxeval would end them early: the Tracker's budget is the real stop
    // (force_stop), and the factor 10 only bounds a run that asks nothing but repeats.
    nlopt_set_maxeval(opt.get(), static_cast<int>(std::min<long>(10 * tracker.remaining(), INT_MAX)));
    double f = 0.0;
    const nlopt_result r = nlopt_optimize(opt.get(), x.data(), &f);
    if (callbacks.error) std::rethrow_exception(callbacks.error);
    if (r == NLOPT_INVALID_ARGS || r == NLOPT_OUT_OF_MEMORY) {
      const char* message = nlopt_get_errmsg(opt.get());
      throw Error("nlopt " + plan.name + ": " + (message ? message : nlopt_result_to_string(r)));
    }
    if (callbacks.stalled) return sdk::StartOutcome{stall.reason(), RunStatus::stalled, false};
    const bool converged =
        r == NLOPT_FTOL_REACHED || r == NLOPT_XTOL_REACHED || r == NLOPT_SUCCESS || r == NLOPT_STOPVAL_REACHED;
    return sdk::StartOutcome{nlopt_result_to_string(r), converged ? RunStatus::converged : RunStatus::finished,
                             r == NLOPT_FORCED_STOP};
  });
  return tracker.result(label + ", " + restarts.summary() + ": " + restarts.last(), status);
}

RECEPTUNE_REGISTER_OPTIMIZER(NloptOptimizer, "nlopt",
                             "any NLopt algorithm by name (GN_ISRES, GN_CRS2_LM, GN_DIRECT_L, "
                             "G_MLSL_LDS, LN_COBYLA, LN_BOBYQA, LD_SLSQP, ...), constraints native "
                             "or penalised");

}  // namespace receptune
