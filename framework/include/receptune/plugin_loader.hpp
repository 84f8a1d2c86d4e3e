#pragma once
// Out-of-tree plugins: shared libraries that register controllers and/or optimizers through the
// same registries as the built-ins. A plugin defines (see receptune/plugin.hpp):
//     RECEPTUNE_PLUGIN { registry calls }
// which exports the ABI version it was built against and a registration entry point.
#include <string>
#include <vector>

namespace receptune {

/// ABI version of the plugin interface; bumped whenever Controller/Optimizer/Objective change.
constexpr int kPluginAbiVersion = 1;

/// Loads one plugin; throws Error (file missing, not a plugin, other ABI version, name clash).
/// Loading the same path twice is a no-op.
void load_plugin(const std::string& path);
/// Loads every plugin listed in RECEPTUNE_PLUGIN_PATH (':'-separated files).
void load_plugins_from_environment();
/// Paths loaded so far.
const std::vector<std::string>& loaded_plugins();

}  // namespace receptune
