#include <receptune/bench/requests.hpp>

#include <cctype>
#include <cmath>
#include <cstdlib>

#include <receptune/bench/design_text.hpp>
#include <receptune/controller.hpp>
#include <receptune/design.hpp>
#include <receptune/plant_scale.hpp>
#include <receptune/error.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/plugin_loader.hpp>
#include <receptune/registry.hpp>

#include "number_text.hpp"  // framework/src: shared with the framework's messages

namespace receptune::bench {

DerivativeOn derivative_on_from_string(const std::string& v) {
  if (v == "measurement") return DerivativeOn::Measurement;
  if (v == "error") return DerivativeOn::Error;
  throw Error("--derivative-on must be 'measurement' or 'error' (got '" + v + "')");
}

SetpointWeights setpoint_weights_from(const std::optional<std::string>& derivative_on,
                                      const std::optional<std::string>& weights) {
  SetpointWeights w;
  if (derivative_on) w = SetpointWeights::derivative_on(derivative_on_from_string(*derivative_on));
  if (!weights) return w;
  const std::string& t = *weights;
  const std::size_t comma = t.find(',');
  auto number = [&](const std::string& x, double& v) {
    char* end = nullptr;
    v = std::strtod(x.c_str(), &end);
    return !x.empty() && end == x.c_str() + x.size() && std::isfinite(v);
  };
  double b = 0.0, c = 0.0;
  if (comma == std::string::npos || !number(t.substr(0, comma), b) || !number(t.substr(comma + 1), c))
    throw Error("--setpoint-weights must be b,c: two finite numbers (got '" + t + "')");
  if (derivative_on && c != w.c)
    throw Error("--derivative-on " + *derivative_on + " means c = " + (w.c == 0.0 ? "0" : "1") +
                ", but --setpoint-weights " + t + " gives c = " + t.substr(comma + 1) + ": give one of them");
  return {b, c};
}

void put_setpoint_weights(nlohmann::json& j, const Controller& controller, const SetpointWeights& w) {
  // Only output feedback has a reference path with weights (RE/RD: none).
  if (controller.feedback() != Feedback::Output) {
    j["derivative_on"] = nullptr;
    j["setpoint_weights"] = nullptr;
    return;
  }
  j["derivative_on"] = w.c == 0.0 ? nlohmann::json("measurement") : w.c == 1.0 ? nlohmann::json("error") : nlohmann::json();
  j["setpoint_weights"] = {w.b, w.c};
}

void apply_ms_target(Problem& problem, std::optional<double> ms) {
  if (!ms) return;
  if (!(*ms > 1.0)) throw Error("--ms must be > 1 (got " + detail::exact_number(*ms) + ")");  // the value given, not a 6-digit rounding
  problem.ms = *ms;
}

VerificationOptions verification_options(const AnalysisRequest& r) {
  VerificationOptions vo;
  vo.setpoint = setpoint_weights_from(r.derivative_on, r.setpoint_weights);
  if (r.horizon) {
    if (!(*r.horizon > 0)) throw Error("--horizon must be > 0");
    vo.horizon = *r.horizon;
  }
  vo.scenario = r.scenario;
  if (r.noise_filter) {
    if (!(*r.noise_filter > 1.0)) throw Error("--noise-filter must be > 1");
    vo.noise_filter = *r.noise_filter;
  }
  vo.saturation = saturation_from_text(r.saturation, r.anti_windup);
  return vo;
}

namespace {
nlohmann::json gains_record(const Problem& problem, const Loop& loop, const Eigen::VectorXd& theta) {
  return {{"problem", problem.name},
          {"controller", loop.controller().name()},
          {"parameter_names", loop.parameter_names()},
          {"gains", std::vector<double>(theta.data(), theta.data() + theta.size())}};
}
}  // namespace

nlohmann::json analysis_json(const Problem& problem, const Loop& loop, const Eigen::VectorXd& theta,
                             const Verification& v) {
  nlohmann::json j = verification_json(v);
  j.update(gains_record(problem, loop, theta));
  // The weights the time-domain indices were simulated with (as simulate --json gives them).
  if (v.indices) put_setpoint_weights(j, loop.controller(), v.indices->setpoint.value_or(SetpointWeights{}));
  return j;
}

SimulationOptions simulation_options(const Problem& problem, const Controller& controller, const SimulationRequest& r) {
  const Scenario sc = !r.scenario.empty() ? scenario_from_string(r.scenario) : default_scenario(controller);
  check_scenario(controller, sc);
  SimulationOptions o = simulation_options_for(problem, sc);
  o.setpoint = setpoint_weights_from(r.derivative_on, r.setpoint_weights);
  if (r.horizon) {
    if (!(*r.horizon > 0)) throw Error("--horizon must be > 0");
    o.horizon = *r.horizon;
  }
  if (r.steps_per_delay) {
    if (*r.steps_per_delay < 1 || *r.steps_per_delay > 1000000) throw Error("--steps-per-delay must be in 1..1000000");
    o.steps_per_delay = static_cast<int>(*r.steps_per_delay);
  }
  if (r.output_row) o.output_row = *r.output_row;
  o.record = r.record;
  if (r.record_every) {
    if (*r.record_every < 1 || *r.record_every > 1000000000L) throw Error("--record-every must be an integer in [1, 1e9]");
    o.record_every = static_cast<int>(*r.record_every);
  }
  o.saturation = saturation_from_text(r.saturation, r.anti_windup);
  return o;
}

nlohmann::json simulation_json(const Problem& problem, const Loop& loop, const Eigen::VectorXd& theta,
                               const SimulationOptions& o, const SimulationResult& res) {
  const TimeIndices& ix = res.indices;
  nlohmann::json j = gains_record(problem, loop, theta);
  j["scenario"] = to_string(o.scenario);
  put_setpoint_weights(j, loop.controller(), o.setpoint);
  j["horizon"] = o.horizon;
  j["step"] = res.step;
  j["steps_per_delay"] = res.steps_per_delay;
  j["iae"] = ix.iae;
  j["ise"] = ix.ise;
  j["itae"] = ix.itae;
  j["itse"] = ix.itse;
  j["overshoot"] = ix.overshoot;
  // Not settled within the horizon: null, as design and analyze report it (never the horizon).
  j["settling_time"] = ix.settled ? number_or_null(ix.settling_time) : nlohmann::json(nullptr);
  j["settled"] = ix.settled;
  j["peak_control"] = ix.peak_control;
  // max |y - target| (tracking: max |e|) and max |y|, each under its own name.
  j["peak_error"] = ix.peak_output;
  j["peak_y"] = ix.peak_y;
  j["final_value"] = ix.final_value;
  j["steady_state_error"] = ix.steady_state_error;
  j["impulsive_control"] = ix.impulsive_control;
  j["diverged"] = ix.diverged;
  j["stop_time"] = ix.stop_time;
  if (res.series) {
    nlohmann::json imp = nlohmann::json::array();
    for (const auto& i : res.series->impulses) imp.push_back({{"t", i.t}, {"delta", i.delta}, {"delta_prime", i.delta_prime}});
    j["impulses"] = imp;
  }
  return j;
}

DesignSpec design_spec_with_overrides(const Problem& problem, const Loop& loop, const DesignText& overrides) {
  DesignText text = design_text_from_problem(problem);
  merge(text, overrides);
  const auto f = text.values.find("formulation");
  const FormulationKind kind = f == text.values.end() ? FormulationOptions{}.kind : formulation_from_string(f->second);
  if (overrides.values.count("objective") && (kind == FormulationKind::F1 || kind == FormulationKind::F2))
    throw Error("--objective: " + to_string(kind) + " minimises the tangency measure h and takes no objective");
  if (overrides.values.count("alpha") && kind != FormulationKind::F4)
    throw Error("--alpha is the weight of F4 (alpha h + (1 - alpha) IAE); " + to_string(kind) + " has none");
  return make_design_spec(problem, loop, text);
}

nlohmann::json plugins_json(const Problem* problem) {
  nlohmann::json out = {{"controllers", nlohmann::json::array()}, {"optimizers", nlohmann::json::array()}};
  if (problem) {
    out["problem"] = problem->name;
    out["plant_scale"] = plant_scale(*problem->plant, problem->delay).describe();
  }
  for (const auto& e : controller_registry().entries()) {
    const std::unique_ptr<Controller> c = e.make();
    // Gains in the order --gains takes them, shown for a 2-DOF plant, and whether their number
    // grows with the DOF count (RE/RD: f1..fn, g1..gn).
    const std::vector<std::string> two_dof = c->parameter_names(2);
    out["controllers"].push_back({{"name", e.name},
                                  {"description", e.description},
                                  {"origin", e.origin},
                                  {"feedback", c->feedback() == Feedback::State ? "state" : "output"},
                                  {"gains_for_2_dof", two_dof},
                                  {"gains_per_dof", two_dof.size() != c->parameter_names(1).size()},
                                  {"linear_in_gains", c->linear_in_gains()},
                                  {"neutral", c->neutral()},
                                  {"default_box_rule", c->default_box_rule()}});
    if (problem) {
      nlohmann::json& entry = out["controllers"].back();
      try {
        const Loop loop(problem->plant, std::shared_ptr<const Controller>(e.make()), problem->delay);
        Eigen::VectorXd lo, hi;
        search_box(*problem, loop, DesignSpec{}, lo, hi);
        std::string key = loop.controller().name();
        for (auto& ch : key) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
        entry["search_box"] = {{"gains", loop.parameter_names()},
                               {"lower", std::vector<double>(lo.data(), lo.data() + lo.size())},
                               {"upper", std::vector<double>(hi.data(), hi.data() + hi.size())},
                               {"origin", problem->bounds.count(key) ? "problem file [bounds." + key + "]" : "default"}};
      } catch (const Error& ex) {
        entry["search_box"] = {{"not_applicable", ex.what()}};
      }
    }
  }
  for (const auto& e : optimizer_registry().entries()) {
    const std::unique_ptr<Optimizer> o = e.make();
    out["optimizers"].push_back({{"name", e.name},
                                 {"description", e.description},
                                 {"origin", e.origin},
                                 {"uses_gradients", o->uses_gradients()},
                                 {"uses_constraints", o->uses_constraints()},
                                 {"options", o->options()}});
  }
  out["plugin_libraries"] = loaded_plugins();
  return out;
}

}  // namespace receptune::bench
