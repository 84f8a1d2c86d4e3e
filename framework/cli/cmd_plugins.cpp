// `receptune plugins`: the registered controller structures (with their gains) and optimizers
// (with their options and defaults), built-in or loaded from plugin libraries.
#include <iostream>
#include <optional>

#include "cli.hpp"
#include <receptune/bench/requests.hpp>
#include <receptune/plugin_loader.hpp>

namespace receptune::cli {
namespace {

using bench::plugins_json;

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

int run_plugins(const std::vector<std::string>& argv) {
  Args a = parse_args(argv, {"problem"}, {"json"});
  if (!a.positional.empty()) throw Error("plugins takes no arguments (a problem is given with --problem NAME)");
  std::optional<Problem> problem;
  if (auto p = a.get("problem")) problem = load_problem(*p);
  const nlohmann::json out = plugins_json(problem ? &*problem : nullptr);
  if (a.has("json")) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  if (problem) std::cout << "plant scale of " << problem->name << ": " << out["plant_scale"].get<std::string>() << "\n";
  std::cout << "controllers:\n";
  for (const auto& c : out["controllers"]) {
    std::cout << "  " << c["name"].get<std::string>() << "  " << c["description"].get<std::string>();
    if (c["origin"] != "built-in") std::cout << "  [" << c["origin"].get<std::string>() << "]";
    std::string gains = joined(c["gains_for_2_dof"].get<std::vector<std::string>>());
    if (c["gains_per_dof"].get<bool>()) gains += "  (shown for 2 DOF; the count follows the DOFs)";
    std::cout << "\n      gains: " << gains << "\n";
    std::cout << "      default box: " << c["default_box_rule"].get<std::string>() << "\n";
    if (c.contains("search_box")) {
      const auto& b = c["search_box"];
      if (b.contains("not_applicable")) {
        std::cout << "      search box for " << out["problem"].get<std::string>() << ": not applicable ("
                  << b["not_applicable"].get<std::string>() << ")\n";
      } else {
        std::cout << "      search box for " << out["problem"].get<std::string>() << " (" << b["origin"].get<std::string>() << "):";
        const auto names = b["gains"].get<std::vector<std::string>>();
        for (size_t i = 0; i < names.size(); ++i)
          std::cout << (i ? ", " : " ") << names[i] << " in [" << b["lower"][i].get<double>() << ", " << b["upper"][i].get<double>() << "]";
        std::cout << "\n";
      }
    }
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
                      "usage: receptune plugins [--problem PROBLEM] [--json]\n\nLists every registered controller structure (with its "
                      "gains, in the order --gains takes them, and the rule of its default search box; with "
                      "--problem, that problem's plant scale and the box a design would search) and optimizer (with its options and their "
                      "defaults, settable with --option KEY=VALUE or in a problem/suite file), built-in or "
                      "loaded with --plugin / RECEPTUNE_PLUGIN_PATH. --json: the same as one JSON object.\n",
                      run_plugins);
}  // namespace receptune::cli
