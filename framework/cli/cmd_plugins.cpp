// `receptune plugins`: the registered controller structures and optimizers.
#include <iostream>

#include "cli.hpp"
#include <receptune/controller.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/plugin_loader.hpp>
#include <receptune/registry.hpp>

namespace receptune::cli {
namespace {

int run_plugins(const std::vector<std::string>& argv) {
  Args a = parse_args(argv, {}, {"json"});
  if (!a.positional.empty()) throw Error("plugins takes no arguments");
  std::cout << "controllers:\n";
  for (const auto& e : controller_registry().entries()) {
    auto c = e.make();
    std::cout << "  " << e.name << "  " << e.description;
    if (e.origin != "built-in") std::cout << "  [" << e.origin << "]";
    std::cout << "\n";
  }
  std::cout << "optimizers:\n";
  for (const auto& e : optimizer_registry().entries()) {
    std::cout << "  " << e.name << "  " << e.description;
    if (e.origin != "built-in") std::cout << "  [" << e.origin << "]";
    std::cout << "\n";
  }
  if (!loaded_plugins().empty()) {
    std::cout << "plugin libraries:\n";
    for (const auto& p : loaded_plugins()) std::cout << "  " << p << "\n";
  }
  return 0;
}

}  // namespace
RECEPTUNE_CLI_COMMAND(plugins_cmd, "plugins", "list the registered controllers and optimizers",
                      "usage: receptune plugins\n\nLists every registered controller structure (with its gains) and "
                      "optimizer, built-in or loaded with --plugin / RECEPTUNE_PLUGIN_PATH.\n",
                      run_plugins);
}  // namespace receptune::cli
