#include <receptune/design.hpp>

#include <chrono>
#include <cmath>
#include <optional>
#include <sstream>

#include <receptune/error.hpp>
#include <receptune/registry.hpp>
#include <receptune/sdk/random.hpp>

#include "batch_pool.hpp"

namespace receptune {

void search_box(const Problem& problem, const Loop& loop, const DesignSpec& spec, Eigen::VectorXd& lower,
                Eigen::VectorXd& upper) {
  const int p = loop.gains();
  if (spec.lower.size() > 0 || spec.upper.size() > 0) {
    lower = spec.lower;
    upper = spec.upper;
  } else {
    std::string key = loop.controller().bounds_name();
    for (auto& ch : key) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    auto it = problem.bounds.find(key);
    if (it != problem.bounds.end()) {
      lower = Eigen::Map<const Eigen::VectorXd>(it->second.lower.data(), static_cast<Eigen::Index>(it->second.lower.size()));
      upper = Eigen::Map<const Eigen::VectorXd>(it->second.upper.data(), static_cast<Eigen::Index>(it->second.upper.size()));
    } else {
      loop.controller().default_box(plant_scale(loop.plant(), loop.delay()), loop.plant().dofs(), lower, upper);
    }
  }
  if (lower.size() != p || upper.size() != p)
    throw Error("search box for " + loop.controller().name() + " has " + std::to_string(lower.size()) +
                " entries, expected " + std::to_string(p));
}

std::vector<GainAtBound> gains_at_bounds(const Eigen::VectorXd& theta, const Eigen::VectorXd& lower,
                                         const Eigen::VectorXd& upper, const std::vector<std::string>& names) {
  std::vector<GainAtBound> at;
  for (Eigen::Index k = 0; k < theta.size() && k < lower.size() && k < upper.size(); ++k) {
    const double tol = 1e-9 * (upper[k] - lower[k]);
    const bool lo = std::abs(theta[k] - lower[k]) <= tol, hi = std::abs(theta[k] - upper[k]) <= tol;
    if (!lo && !hi) continue;
    GainAtBound g;
    g.index = static_cast<int>(k);
    g.name = static_cast<size_t>(k) < names.size() ? names[static_cast<size_t>(k)] : "gain " + std::to_string(k + 1);
    g.upper = hi;
    g.value = theta[k];
    at.push_back(g);
  }
  return at;
}

std::string gains_at_bounds_text(const std::vector<GainAtBound>& at, const std::string& structure) {
  if (at.empty()) return "";
  std::ostringstream os;
  os.precision(6);
  os << "gains at the search box bounds:";
  for (size_t i = 0; i < at.size(); ++i)
    os << (i ? ", " : " ") << at[i].name << " = " << at[i].value << " (" << (at[i].upper ? "upper" : "lower") << ")";
  os << "; WARNING: the box may be limiting the design (widen [bounds." << structure << "] in the problem file)";
  return os.str();
}

std::vector<std::string> search_verification_notes(const DesignOutcome& out) {
  std::vector<std::string> notes;
  const Cost& c = out.search.cost;
  std::ostringstream os;
  os.precision(6);
  if (c.exact_rejections > 0) {
    os << "the exact re-check refused " << c.exact_rejections << " of the " << c.exact_checks
       << " candidates the search grid found feasible and best so far (the grid under-resolved them)";
    notes.push_back(os.str());
  }
  for (const Disagreement& d : out.disagreements) {
    os.str("");
    os << "the search judged gains [";
    for (Eigen::Index k = 0; k < d.gains.size(); ++k) os << (k ? ", " : "") << d.gains[k];
    os << "] feasible (min |1+L| " << d.search_min_distance << "), the verification refused them: " << d.reason;
    notes.push_back(os.str());
  }
  if (!out.disagreements.empty()) {
    os.str("");
    if (out.success || out.pool_rank > 0)
      os << "returned candidate " << out.pool_rank + 1 << " of the search's pool of feasible bests, the best one the verification accepts";
    else
      os << "no candidate of the search's pool of " << out.search.pool.size() << " feasible bests passed the verification";
    notes.push_back(os.str());
  }
  return notes;
}

std::string check_constraints(const Verification& v, const FormulationOptions& f) {
  const NyquistReport& n = v.nyquist;
  std::ostringstream why;
  if (!n.stable) return (n.certified ? "unstable closed loop (" : "not certified (") + n.reason + ")";
  if (v.roots && !v.roots->stable)
    return "the closed-loop roots are not all in the left half-plane (spectral abscissa " +
           std::to_string(v.roots->spectral_abscissa) + ")";
  const double target = 1.0 / f.ms;
  switch (f.kind) {
    case FormulationKind::F1:
    case FormulationKind::F2: {
      const std::string rule = real_axis_rule_failure(n, f);
      if (!rule.empty()) return rule;
      break;
    }
    case FormulationKind::F3: {
      const double h = (n.min_distance - target) * (n.min_distance - target);
      if (h > f.tangency_tol * 1.0001) {
        why << "tangency not reached: h = " << h << " > " << f.tangency_tol << " (achieved Ms " << n.ms << ")";
        return why.str();
      }
      break;
    }
    case FormulationKind::F4: break;
    case FormulationKind::F5:
      if (n.ms > f.ms * (1.0 + 1e-6)) {
        why << "achieved Ms " << n.ms << " exceeds the target " << f.ms;
        return why.str();
      }
      break;
  }
  // Practical constraints, on the exact figures, same 1e-6 relative slack as Ms.
  const ExactClosedLoopGains& g = v.closed_loop;
  if (f.mt && !(g.mt <= *f.mt * (1.0 + 1e-6))) {
    why << "achieved Mt " << g.mt << " exceeds the bound " << *f.mt;
    return why.str();
  }
  if (f.noise_gain && !(g.noise_gain <= *f.noise_gain * (1.0 + 1e-6))) {
    why << "noise gain " << g.noise_gain << " exceeds the bound " << *f.noise_gain;
    return why.str();
  }
  if (f.max_effort) {
    if (!v.indices) return "max_effort cannot be verified (no time-domain simulation for this plant)";
    if (v.indices->diverged || !(v.indices->peak_u <= *f.max_effort * (1.0 + 1e-6))) {
      why << "peak |u| " << v.indices->peak_u << " of the " << v.indices->scenario << " scenario exceeds the bound "
          << *f.max_effort;
      return why.str();
    }
  }
  if (f.min_damping) {
    if (!v.roots) return "min_damping cannot be verified (no closed-loop roots for this plant)";
    if (!(v.roots->min_damping >= *f.min_damping - 1e-9)) {
      why << "closed-loop damping ratio " << v.roots->min_damping << " is below the floor " << *f.min_damping;
      return why.str();
    }
  }
  return "";
}

Verification verify_design(const Problem& problem, const Loop& loop, const DesignSpec& spec,
                           const Eigen::VectorXd& theta) {
  VerificationOptions vo = spec.verification;
  if (vo.scenario.empty()) vo.scenario = to_string(spec.formulation.simulation.scenario);
  if (!vo.horizon) vo.horizon = spec.formulation.simulation.horizon;
  vo.setpoint = spec.formulation.simulation.setpoint;
  vo.saturation = spec.formulation.simulation.saturation;
  vo.noise_filter = spec.formulation.noise_filter;
  Problem p = problem;
  p.ms = spec.formulation.ms;
  return verify(p, loop, theta, vo);
}

std::unique_ptr<Optimizer> make_optimizer(const DesignSpec& spec) {
  if (spec.restarts != "none" && spec.restarts != "until-budget")
    throw Error("restarts must be 'none' or 'until-budget' (got '" + spec.restarts + "')");
  std::unique_ptr<Optimizer> opt = optimizer_registry().create(spec.optimizer);
  for (const auto& [k, v] : spec.optimizer_options) {
    if (spec.restarts == "until-budget" && k == "restarts" && v != "0")
      throw Error("optimizer option restarts = " + v + " with the restart policy 'until-budget': the policy " +
                  "restarts every optimizer itself (the optimizer's own restarts are set to 0); drop the option");
    opt->set_option(k, v);
  }
  if (spec.restarts == "until-budget" && opt->options().count("restarts")) opt->set_option("restarts", "0");
  return opt;
}

namespace {

// The seeding and the search (with the uniform restarts) through one gate: the budget counts
// both. The gate runs its batches on the run's threads (no thread of its own to start or end).
void seed_and_search(Optimizer& opt, DesignObjective& objective, const DesignSpec& spec, BatchPool& threads,
                     DesignOutcome& out) {
  Tracker gate(objective, spec.run);
  gate.use_pool(threads);
  std::vector<Eigen::VectorXd> seeds;
  if (spec.seeding == "detuned") {
    // Detuned seeds (method.md section 5), at most a quarter of the budget, factors from the seed.
    Eigen::VectorXd theta0;
    if (spec.initial) {
      theta0 = *spec.initial;
    } else {
      theta0 = 0.5 * (out.lower + out.upper);
      for (Eigen::Index k = 0; k < theta0.size(); ++k)
        if (theta0[k] == 0.0) theta0[k] = 0.5 * out.upper[k] + 0.25 * out.lower[k];
    }
    const long seeding_cap = spec.run.budget / 4;
    try {
      // F5: detuned until feasible, not only stable (a stable but non-robust anchor can have no
      // stable point between it and zero gain, and then seeds nothing the search can start from).
      seeds = detuned_population(gate, theta0, std::max(0, std::min<int>(spec.seeds, static_cast<int>(seeding_cap))),
                                 seeding_cap, spec.run.seed, 0.7, spec.formulation.kind == FormulationKind::F5);
    } catch (const StopRequest&) {  // the time limit ended the seeding: search with what we have
    }
  } else if (spec.initial) {
    seeds.push_back(*spec.initial);
  }
  out.seeding_evaluations = gate.evaluations();
  seeds.insert(seeds.begin(), spec.run.initial_population.begin(), spec.run.initial_population.end());
  // The optimizer sees the seeds as its initial population (RunOptions is read through the gate).
  RunOptions run = spec.run;
  run.initial_population = seeds;
  gate.set_initial_population(std::move(run.initial_population));

  out.search = run_optimizer(opt, gate);
  // Uniform restarts: a run that ended by its own rule while budget and time remain.
  auto own_end = [](RunStatus s) {
    return s == RunStatus::converged || s == RunStatus::stalled || s == RunStatus::finished;
  };
  while (spec.restarts == "until-budget" && own_end(out.search.status) && !gate.done() && gate.remaining() > 0) {
    const long before = gate.evaluations();
    ++out.restarts;
    gate.set_seed(sdk::derive_seed(spec.run.seed, 1000 + static_cast<std::uint64_t>(out.restarts)));
    gate.set_initial_population({});
    std::unique_ptr<Optimizer> fresh = make_optimizer(spec);
    out.search = run_optimizer(*fresh, gate);
    if (gate.evaluations() == before) break;  // it would end at once again: no endless loop
  }
}

}  // namespace

DesignOutcome run_design(const Problem& problem, std::shared_ptr<const Loop> loop, const DesignSpec& spec) {
  const auto t0 = std::chrono::steady_clock::now();
  // The run's threads (started first: they start while the run is set up): the search grid's
  // samples are computed as parts on them (loop_grid.cpp), the gate's batches and re-checks run
  // on them, and so do the verification's pieces below.
  BatchPool threads(std::max(1, spec.run.threads));
  DesignOutcome out;
  std::unique_ptr<Optimizer> opt = make_optimizer(spec);
  out.optimizer = opt->name();
  out.optimizer_options = opt->options();
  if (spec.run.budget <= 0) throw Error("evaluation budget must be > 0");
  if (spec.seeding != "detuned" && spec.seeding != "none")
    throw Error("seeding must be 'detuned' or 'none' (got '" + spec.seeding + "')");
  search_box(problem, *loop, spec, out.lower, out.upper);
  auto outside = [&](const Eigen::VectorXd& x) {
    for (Eigen::Index k = 0; k < x.size(); ++k)
      if (!(x[k] >= out.lower[k] && x[k] <= out.upper[k])) return k;
    return Eigen::Index{-1};
  };
  if (spec.initial) {
    loop->check_gains(*spec.initial);
    if (const Eigen::Index k = outside(*spec.initial); k >= 0)
      throw Error("initial gain " + std::to_string(k + 1) + " = " + std::to_string((*spec.initial)[k]) +
                  " lies outside the search box [" + std::to_string(out.lower[k]) + ", " +
                  std::to_string(out.upper[k]) + "]");
  }
  for (const Eigen::VectorXd& s : spec.run.initial_population)
    if (s.size() != loop->gains() || outside(s) >= 0)
      throw Error("an initial population point has the wrong size or lies outside the search box");

  std::optional<DesignObjective> made;
  threads.run_one([&] { made.emplace(loop, spec.formulation, out.lower, out.upper); });
  DesignObjective& objective = *made;
  opt->validate(objective);  // every option checked before the first evaluation
  // An optimizer that ranks by fitness alone never reads the objective of a refused candidate:
  // no simulation there (the clones of the gate's threads copy the setting; off again below).
  objective.set_skip_infeasible_simulation(!opt->uses_infeasible_objective());

  seed_and_search(*opt, objective, spec, threads, out);
  out.evaluations = out.search.evaluations;
  if (out.search.best.size() != loop->gains()) {
    out.success = false;
    out.failure = "the optimizer returned no candidate (" + out.search.stop_reason + ")";
    out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
  }
  out.gains = out.search.best;
  objective.set_skip_infeasible_simulation(false);
  // Reporting, not search (like the verification): not counted against the budget.
  out.search_belief = objective.evaluate(out.gains);

  // The verification's independent pieces and the parts of its exact analyses on the run's threads.
  threads.run_one([&] { out.verification = verify_design(problem, *loop, spec, out.gains); });
  ++out.verifications;
  out.failure = check_constraints(out.verification, spec.formulation);
  // The search judged its best feasible and the verification did not: try the pool's other
  // feasible bests, best first, and keep the first the verification accepts (every refusal is
  // reported as a disagreement).
  if (!out.failure.empty() && out.search.best_evaluation.feasible()) {
    const std::vector<Eigen::VectorXd>& pool = out.search.pool;
    auto refused = [&](const Eigen::VectorXd& g, const Verification& v, const std::string& why) {
      Disagreement d;
      d.gains = g;
      d.search_min_distance = objective.evaluate(g).min_distance;
      d.verified_ms = v.nyquist.stable ? v.nyquist.ms : 0.0;
      d.reason = why;
      out.disagreements.push_back(std::move(d));
    };
    refused(out.gains, out.verification, out.failure);
    for (size_t k = 0; k < pool.size(); ++k) {
      if (pool[k] == out.gains) continue;
      Verification v;
      threads.run_one([&] { v = verify_design(problem, *loop, spec, pool[k]); });
      ++out.verifications;
      const std::string why = check_constraints(v, spec.formulation);
      if (why.empty()) {
        out.gains = pool[k];
        out.pool_rank = static_cast<int>(k);
        out.verification = std::move(v);
        out.search_belief = objective.evaluate(out.gains);
        out.failure.clear();
        break;
      }
      refused(pool[k], v, why);
    }
  }
  out.gains_at_bounds = gains_at_bounds(out.gains, out.lower, out.upper, loop->parameter_names());
  const bool failed =
      out.search.status == RunStatus::optimizer_failed || out.search.status == RunStatus::objective_failed;
  out.success = out.failure.empty() && !failed;
  if (!out.failure.empty()) out.failure = "no feasible design: " + out.failure;
  if (failed)
    out.failure = "the search failed (" + out.search.stop_reason + "); best point found verified" +
                  (out.failure.empty() ? std::string(" and meets the constraints") : ", " + out.failure);
  out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace receptune
