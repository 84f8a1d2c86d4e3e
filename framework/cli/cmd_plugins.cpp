// `receptune plugins`: the registered controller structures (with their gains) and optimizers
// (with their options and defaults), built-in or loaded from plugin libraries.
#include <iostream>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include <receptune/controller.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/plugin_loader.hpp>
#include <receptune/registry.hpp>

namespace receptune::cli {
namespace {

// Gains of a structure in the order --gains takes them, shown for a 2-DOF plant, and whether
// their number grows with the DOF count (RE/RD: f1..fn, g1..gn).
struct GainList {
  std::vector<std::string> two_dof;
  bool per_dof;
};

GainList gain_list(const Controller& c) {
  return {c.parameter_names(2), c.parameter_names(2).size() != c.parameter_names(1).size()};
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

int run_plugins(const std::vector<std::string>& argv) {
  Args a = parse_args(argv, {}, {"json"});
  if (!a.positional.empty()) throw Error("plugins takes no arguments");
  nlohmann::json out = {{"controllers", nlohmann::json::array()}, {"optimizers", nlohmann::json::array()}};
  for (const auto& e : controller_registry().entries()) {
    const std::unique_ptr<Controller> c = e.make();
    const GainList g = gain_list(*c);
    out["controllers"].push_back({{"name", e.name},
                                  {"description", e.description},
                                  {"origin", e.origin},
                                  {"feedback", c->feedback() == Feedback::State ? "state" : "output"},
                                  {"gains_for_2_dof", g.two_dof},
                                  {"gains_per_dof", g.per_dof},
                                  {"linear_in_gains", c->linear_in_gains()},
                                  {"neutral", c->neutral()}});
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
  if (a.has("json")) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  std::cout << "controllers:\n";
  for (const auto& c : out["controllers"]) {
    std::cout << "  " << c["name"].get<std::string>() << "  " << c["description"].get<std::string>();
    if (c["origin"] != "built-in") std::cout << "  [" << c["origin"].get<std::string>() << "]";
    std::string gains = joined(c["gains_for_2_dof"].get<std::vector<std::string>>());
    if (c["gains_per_dof"].get<bool>()) gains += "  (shown for 2 DOF; the count follows the DOFs)";
    std::cout << "\n      gains: " << gains << "\n";
  }
  std::cout << "optimizers:\n";
  for (const auto& o : out["optimizers"]) {
    std::cout << "  " << o["name"].get<std::string>() << "  " << o["description"].get<std::string>();
    if (o["origin"] != "built-in") std::cout << "  [" << o["origin"].get<std::string>() << "]";
    std::string opts;
    for (const auto& [k, v] : o["options"].items()) opts += (opts.empty() ? "" : ", ") + k + "=" + v.get<std::string>();
    std::cout << "\n      options: " << (opts.empty() ? "(none)" : opts) << "\n";
  }
  if (!loaded_plugins().empty()) {
    std::cout << "plugin libraries:\n";
    for (const auto& p : loaded_plugins()) std::cout << "  " << p << "\n";
  }
  return 0;
}

}  // namespace
RECEPTUNE_CLI_COMMAND(plugins_cmd, "plugins", "list the registered controllers and optimizers",
                      "usage: receptune plugins [--json]\n\nLists every registered controller structure (with its "
                      "gains, in the order --gains takes them) and optimizer (with its options and their "
                      "defaults, settable with --option KEY=VALUE or in a problem/suite file), built-in or "
                      "loaded with --plugin / RECEPTUNE_PLUGIN_PATH. --json: the same as one JSON object.\n",
                      run_plugins);
}  // namespace receptune::cli
