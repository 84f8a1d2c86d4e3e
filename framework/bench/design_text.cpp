#include <receptune/bench/design_text.hpp>

#include <algorithm>
#include <cmath>
#include <charconv>
#include <limits>
#include <optional>
#include <set>

#include <receptune/bench/requests.hpp>
#include <receptune/bench/text.hpp>
#include <receptune/error.hpp>
#include <receptune/margins.hpp>

namespace receptune::bench {

namespace {
const std::set<std::string> kKeys = {"optimizer", "formulation", "objective", "ms", "alpha", "tangency_tol",
                                     "scenario", "horizon", "derivative_on", "setpoint_weights", "budget", "time_limit", "idle_limit", "seed",
                                     "seeds", "seeding", "mt", "min_damping", "max_effort", "noise_gain", "noise_filter",
                                     "saturation", "anti_windup", "threads", "restarts", "exact_recheck", "stop_rules",
                                     "search_step_accuracy"};
}

void merge(DesignText& base, const DesignText& over) {
  for (const auto& [k, v] : over.values) base.values[k] = v;
  for (const auto& kv : over.optimizer_options) base.optimizer_options.push_back(kv);
}

DesignText design_text_from_problem(const Problem& problem) {
  DesignText t;
  for (const auto& [k, v] : problem.design_options) {
    const auto dot = k.find('.');
    if (dot != std::string::npos) {
      t.optimizer_options.push_back({k, v});  // filtered by optimizer name in make_design_spec
    } else {
      t.values[k] = v;
    }
  }
  return t;
}

namespace {

// Exact whole-number parsing (seeds must not collide through a double, and 1e3 or 2.0 are not
// evaluation counts): decimal digits only, no sign, in range of unsigned long long.
std::optional<unsigned long long> parse_whole(const std::string& text) {
  if (text.empty() || text.size() > 20 || !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return std::nullopt;
  unsigned long long v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return v;
}

}  // namespace

DesignSpec make_design_spec(const Problem& problem, const Loop& loop, const DesignText& text) {
  for (const auto& [k, v] : text.values)
    if (!kKeys.count(k)) throw Error("unknown design option '" + k + "'");
  auto get = [&](const std::string& k) -> const std::string* {
    auto it = text.values.find(k);
    return it == text.values.end() ? nullptr : &it->second;
  };
  DesignSpec s;
  if (auto v = get("optimizer")) s.optimizer = *v;
  FormulationOptions& f = s.formulation;
  f.ms = problem.ms;
  if (auto v = get("ms")) f.ms = parse_number(*v, "ms");
  if (auto v = get("formulation")) f.kind = formulation_from_string(*v);
  if (auto v = get("objective")) f.objective = index_from_string(*v);
  if (auto v = get("alpha")) f.alpha = parse_number(*v, "alpha");
  if (auto v = get("tangency_tol")) f.tangency_tol = parse_number(*v, "tangency_tol");
  const Scenario sc = get("scenario") ? scenario_from_string(*get("scenario")) : default_scenario(loop.controller());
  check_scenario(loop.controller(), sc);
  f.simulation = simulation_options_for(problem, sc);
  {
    auto opt = [&](const char* k) { return get(k) ? std::optional<std::string>(*get(k)) : std::nullopt; };
    f.simulation.saturation = saturation_from_text(opt("saturation"), opt("anti_windup"));
  }
  if (auto v = get("horizon")) f.simulation.horizon = parse_number(*v, "horizon");
  {
    auto opt = [&](const char* k) { return get(k) ? std::optional<std::string>(*get(k)) : std::nullopt; };
    f.simulation.setpoint = setpoint_weights_from(opt("derivative_on"), opt("setpoint_weights"));
  }
  // Practical constraints; "none" or "" leaves one unset (overrides a problem-file value).
  auto bound = [&](const char* key, std::optional<double>& target) {
    if (auto v = get(key)) {
      if (v->empty() || *v == "none") target.reset();
      else target = parse_number(*v, key);
    }
  };
  bound("mt", f.mt);
  bound("min_damping", f.min_damping);
  bound("max_effort", f.max_effort);
  bound("noise_gain", f.noise_gain);
  if (auto v = get("noise_filter")) f.noise_filter = parse_number(*v, "noise_filter");
  if (auto v = get("search_step_accuracy")) f.search_step_accuracy = parse_number(*v, "search_step_accuracy");
  f.validate();
  if (auto v = get("budget")) {
    const std::optional<unsigned long long> b = parse_whole(*v);
    if (!b || *b < 1 || *b > static_cast<unsigned long long>(std::numeric_limits<long>::max()))
      throw Error("budget must be a positive whole number of evaluations (got '" + *v + "')");
    s.run.budget = static_cast<long>(*b);
  }
  if (auto v = get("time_limit")) {
    s.run.time_limit_s = parse_number(*v, "time_limit");
    if (s.run.time_limit_s < 0) throw Error("time_limit must be >= 0");
  }
  if (auto v = get("idle_limit")) {
    s.run.idle_limit_s = parse_number(*v, "idle_limit");
    if (!(s.run.idle_limit_s >= 0) || !std::isfinite(s.run.idle_limit_s))
      throw Error("idle_limit must be a finite number of seconds >= 0 (0: off; got '" + *v + "')");
  }
  if (auto v = get("seed")) {
    const std::optional<unsigned long long> x = parse_whole(*v);
    if (!x) throw Error("seed must be a whole number in [0, 2^64 - 1] (got '" + *v + "')");
    s.run.seed = static_cast<std::uint64_t>(*x);
  }
  if (auto v = get("seeds")) {
    const std::optional<unsigned long long> x = parse_whole(*v);
    if (!x || *x > 100000) throw Error("seeds must be a whole number in [0, 100000] (got '" + *v + "')");
    s.seeds = static_cast<int>(*x);
  }
  if (auto v = get("restarts")) {
    if (*v != "none" && *v != "until-budget")
      throw Error("restarts must be 'none' or 'until-budget' (got '" + *v + "')");
    s.restarts = *v;
  }
  if (auto v = get("seeding")) {
    if (*v != "detuned" && *v != "none") throw Error("seeding must be 'detuned' or 'none' (got '" + *v + "')");
    s.seeding = *v;
  }
  if (auto v = get("exact_recheck")) {
    if (*v != "on" && *v != "off") throw Error("exact_recheck must be 'on' or 'off' (got '" + *v + "')");
    s.formulation.exact_recheck = *v == "on";
  }
  if (auto v = get("stop_rules")) {
    if (*v != "on" && *v != "off") throw Error("stop_rules must be 'on' or 'off' (got '" + *v + "')");
    s.run.stop_rules = *v == "on";
  }
  if (auto v = get("threads")) {
    const std::optional<unsigned long long> x = parse_whole(*v);
    if (!x || *x < 1 || *x > 1024) throw Error("threads must be a whole number in [1, 1024] (got '" + *v + "')");
    s.run.threads = static_cast<int>(*x);
  }
  // Optimizer options: "name.key" applies to optimizer `name`, "option.key" to whichever runs.
  const std::string opt_lower = lower(s.optimizer);
  for (const auto& [k, v] : text.optimizer_options) {
    const auto dot = k.find('.');
    const std::string owner = lower(dot == std::string::npos ? "option" : k.substr(0, dot));
    std::string key = dot == std::string::npos ? k : k.substr(dot + 1);
    if (owner == "option" || owner == opt_lower) s.optimizer_options.push_back({key, v});
  }
  return s;
}

nlohmann::json number_or_null(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

nlohmann::json verification_json(const Verification& v) {
  const NyquistReport& n = v.nyquist;
  nlohmann::json j;
  j["stable"] = n.stable;
  j["certified"] = n.certified;
  j["open_loop_rhp_poles"] = n.rhp_poles;
  // An undetermined winding counts nothing: null, never a made-up root count.
  j["encirclements_ccw"] = n.winding_determined ? nlohmann::json(n.encirclements_ccw) : nlohmann::json(nullptr);
  j["closed_loop_rhp_poles"] = n.winding_determined ? nlohmann::json(n.closed_loop_rhp) : nlohmann::json(nullptr);
  j["winding_determined"] = n.winding_determined;
  j["verdict_scope"] = n.verdict_scope.empty() ? nlohmann::json(nullptr) : nlohmann::json(n.verdict_scope);
  j["ms"] = number_or_null(n.ms);
  j["ms_target"] = v.ms_target;
  j["ms_met"] = v.ms_met;
  j["min_distance"] = n.min_distance;
  j["w_min_distance"] = number_or_null(n.w_min_distance);
  j["gain_margins_db"] = n.gain_margins_db;
  j["gain_margin_frequencies"] = n.gain_margin_frequencies;
  j["phase_margins_deg"] = n.phase_margins_deg;
  j["phase_margin_frequencies"] = n.phase_margin_frequencies;
  // The extra input delay the loop tolerates (docs/method.md section 3); null when |L| < 1 at
  // every frequency (no gain crossover: the margin is infinite).
  const DelayMargin dm = delay_margin(n);
  // Not determined with the winding (a crossover beyond the resolved band may be nearer): null.
  j["delay_margin"] = n.winding_determined ? number_or_null(dm.margin) : nlohmann::json(nullptr);
  j["delay_margin_frequency"] = n.winding_determined ? number_or_null(dm.frequency) : nlohmann::json(nullptr);
  j["high_frequency_gain"] = n.high_frequency_gain ? nlohmann::json(*n.high_frequency_gain) : nlohmann::json(nullptr);
  j["grid_points"] = n.grid_points;
  j["winding_residual"] = n.winding_residual;
  j["reason"] = n.reason;
  j["warnings"] = n.warnings;
  // Closed-loop gains beyond Ms.
  const ExactClosedLoopGains& g = v.closed_loop;
  j["mt"] = number_or_null(g.mt);
  j["w_mt"] = number_or_null(g.w_mt);
  j["noise_gain"] = number_or_null(g.noise_gain);
  j["w_noise_gain"] = number_or_null(g.w_noise_gain);
  j["noise_gain_assumption"] = g.noise_assumption;
  j["noise_filter_time_constant"] = g.filter_time_constant;
  // PID: Ms of the loop with that filter (the derivative as implemented), null otherwise.
  j["filtered_ms"] = v.filtered_ms ? number_or_null(*v.filtered_ms) : nlohmann::json(nullptr);
  j["filtered_stable"] = v.filtered_stable ? nlohmann::json(*v.filtered_stable) : nlohmann::json(nullptr);
  // Null when |L| never crosses 1 (no phase margin): g.crossover is then only where the PID
  // noise filter is placed (the frequency of the largest |L|, closed_loop_gains.hpp).
  j["gain_crossover_frequency"] = n.phase_margins_deg.empty() ? nlohmann::json(nullptr) : number_or_null(g.crossover);
  j["min_damping_ratio"] = v.roots ? number_or_null(v.roots->min_damping) : nlohmann::json(nullptr);
  // Keys whose figure was not computed (measured data: no simulation, no roots) are null, so that
  // every record has the same keys.
  for (const char* k : {"load_horizon", "load_iae", "load_ise", "load_itae", "load_itse", "load_peak", "load_peak_u",
                        "load_settling_time", "load_settled", "load_diverged", "scenario", "horizon", "iae", "ise", "itae", "itse",
                        "overshoot", "settling_time", "settled", "peak_u", "diverged", "dominant_poles", "damping_ratios",
                        "spectral_abscissa", "essential_spectrum_abscissa", "roots_stable"})
    j[k] = nullptr;
  if (v.load) {
    const auto& l = *v.load;
    j["load_horizon"] = l.horizon;
    j["load_iae"] = l.iae;
    j["load_ise"] = l.ise;
    j["load_itae"] = l.itae;
    j["load_itse"] = l.itse;
    j["load_peak"] = l.peak;
    j["load_peak_u"] = l.peak_u;
    j["load_settling_time"] = l.settled ? number_or_null(l.settling_time) : nlohmann::json(nullptr);
    j["load_settled"] = l.settled;
    j["load_diverged"] = l.diverged;
  }
  if (v.indices) {
    const auto& i = *v.indices;
    j["scenario"] = i.scenario;
    j["horizon"] = i.horizon;
    j["iae"] = i.iae;
    j["ise"] = i.ise;
    j["itae"] = i.itae;
    j["itse"] = i.itse;
    j["overshoot"] = i.diverged ? nlohmann::json(nullptr) : nlohmann::json(i.overshoot);
    j["settling_time"] = i.settled ? number_or_null(i.settling_time) : nlohmann::json(nullptr);
    j["settled"] = i.settled;
    j["peak_u"] = i.diverged ? nlohmann::json(nullptr) : nlohmann::json(i.peak_u);
    j["diverged"] = i.diverged;
  }
  if (v.roots) {
    nlohmann::json dp = nlohmann::json::array();
    for (const auto& p : v.roots->dominant) dp.push_back({p.real(), p.imag()});
    j["dominant_poles"] = dp;
    j["damping_ratios"] = v.roots->damping;
    j["spectral_abscissa"] = v.roots->spectral_abscissa;
    j["essential_spectrum_abscissa"] =
        v.roots->essential_abscissa ? number_or_null(*v.roots->essential_abscissa) : nlohmann::json(nullptr);
    j["roots_stable"] = v.roots->stable;
  }
  j["notes"] = v.notes;
  return j;
}

nlohmann::json design_json(const Problem& problem, const Loop& loop, const DesignSpec& spec,
                           const DesignOutcome& out) {
  nlohmann::json j = verification_json(out.verification);
  j["problem"] = problem.name;
  j["problem_path"] = problem.source_path;  // what `receptune export` reloads
  j["controller"] = loop.controller().name();
  j["parameter_names"] = loop.parameter_names();
  j["gains"] = std::vector<double>(out.gains.data(), out.gains.data() + out.gains.size());
  j["lower"] = std::vector<double>(out.lower.data(), out.lower.data() + out.lower.size());
  j["upper"] = std::vector<double>(out.upper.data(), out.upper.data() + out.upper.size());
  nlohmann::json at = nlohmann::json::array();
  for (const GainAtBound& g : out.gains_at_bounds)
    at.push_back({{"index", g.index}, {"name", g.name}, {"bound", g.upper ? "upper" : "lower"}, {"value", g.value}});
  j["gains_at_bounds"] = at;
  j["optimizer"] = out.optimizer;
  j["optimizer_options"] = out.optimizer_options;
  j["formulation"] = to_string(spec.formulation.kind);
  // The Ms target as this formulation judges it (ms_requirement): ms_met to its tolerance, whether
  // it is a constraint (F3, F5) or the objective (F1, F2, F4); ms_within_target is the plain
  // comparison Ms <= target (1e-6 relative slack). success implies ms_met when ms_constraint.
  const MsRequirement req = ms_requirement(out.verification.nyquist, spec.formulation);
  j["ms_within_target"] = out.verification.ms_met;
  j["ms_met"] = req.met;
  j["ms_constraint"] = req.constraint;
  j["ms_status"] = req.text;
  // The objective actually minimised: F1/F2 are tangency formulations whatever --objective says.
  const FormulationKind k = spec.formulation.kind;
  j["objective"] = k == FormulationKind::F1 ? "tangency"
                   : k == FormulationKind::F2 ? "tangency+real-axis"
                   : k == FormulationKind::F4 ? "alpha*tangency+(1-alpha)*" + to_string(spec.formulation.objective)
                                              : to_string(spec.formulation.objective);
  j["design_scenario"] = to_string(spec.formulation.simulation.scenario);
  // How the reference entered the figures (analyze needs the same flags).
  put_setpoint_weights(j, loop.controller(), spec.formulation.simulation.setpoint);
  nlohmann::json cons = nlohmann::json::object();
  const FormulationOptions& f = spec.formulation;
  cons["ms"] = f.ms;
  if (f.mt) cons["mt"] = *f.mt;
  if (f.min_damping) cons["min_damping"] = *f.min_damping;
  if (f.max_effort) cons["max_effort"] = *f.max_effort;
  if (f.noise_gain) cons["noise_gain"] = *f.noise_gain;
  j["constraints"] = cons;
  const Saturation& sat = spec.formulation.simulation.saturation;
  if (sat.active())
    j["saturation"] = {{"lo", sat.lo}, {"hi", sat.hi}, {"anti_windup", to_string(sat.anti_windup)},
                       {"tracking_time", sat.tracking_time > 0 ? nlohmann::json(sat.tracking_time) : nlohmann::json(nullptr)}};
  j["noise_filter"] = f.noise_filter;
  j["search_step_accuracy"] = f.search_step_accuracy;
  j["seed"] = spec.run.seed;
  j["budget"] = spec.run.budget;
  j["evaluations"] = out.evaluations;
  j["seeding_evaluations"] = out.seeding_evaluations;
  j["seeding"] = spec.seeding;
  j["restart_policy"] = spec.restarts;
  j["stop_rules"] = spec.run.stop_rules ? "on" : "off";
  j["optimizer_restarts"] = out.restarts;
  j["exact_recheck"] = spec.formulation.exact_recheck;
  j["wall_time_s"] = out.wall_time_s;
  j["stop_reason"] = out.search.stop_reason;
  j["status"] = to_string(out.search.status);
  const Cost& c = out.search.cost;
  j["cost"] = {{"evaluations", c.evaluations},
               {"assessments", c.assessments},
               {"simulations", c.simulations},
               {"gradient_evaluations", c.gradient_evaluations},
               {"exact_checks", c.exact_checks},
               {"exact_rejections", c.exact_rejections},
               {"cpu_seconds", c.cpu_seconds},
               {"wall_seconds", c.wall_seconds}};
  nlohmann::json h = nlohmann::json::array();
  for (const auto& [e, f] : out.search.history) h.push_back({e, f});  // the gate counts the seeding too
  j["history"] = h;
  j["search_belief"] = {{"fitness", out.search_belief.fitness},
                        {"objective", out.search_belief.objective},
                        {"tangency", out.search_belief.tangency},
                        {"stable", out.search_belief.stable},
                        {"violation", out.search_belief.violation}};
  // Where the search and the exact verification disagreed: the gate's exact re-checks that
  // refused a candidate the grid found feasible (cost.exact_rejections), and the pool's
  // candidates the verification refused before the returned one (run_design).
  nlohmann::json dis = nlohmann::json::array();
  for (const Disagreement& d : out.disagreements)
    dis.push_back({{"gains", std::vector<double>(d.gains.data(), d.gains.data() + d.gains.size())},
                   {"search_min_distance", d.search_min_distance},
                   {"verified_ms", d.verified_ms > 0 ? nlohmann::json(d.verified_ms) : nlohmann::json(nullptr)},
                   {"reason", d.reason}});
  j["search_verification"] = {{"disagreed", !out.disagreements.empty() || c.exact_rejections > 0},
                              {"exact_checks", c.exact_checks},
                              {"exact_rejections", c.exact_rejections},
                              {"verifications", out.verifications},
                              {"pool_rank", out.pool_rank},
                              {"refused_candidates", dis}};
  j["success"] = out.success;
  j["failure"] = out.failure;
  return j;
}

}  // namespace receptune::bench
