#pragma once
// Out-of-tree plugins: shared libraries that register controllers and/or optimizers through the
// same registries as the built-ins. A plugin defines (see receptune/plugin.hpp, docs/plugins.md)
//     RECEPTUNE_PLUGIN(registrar) { registrar.add_controller<T>(...); ... }
// which exports the ABI version and framework version it was built against and a registration
// entry point. Every refusal is a receptune::Error with a one-line message naming the file.
#include <string>
#include <vector>

namespace receptune {

/// ABI version of the plugin interface; bumped whenever a type a plugin compiles against changes
/// its layout or virtual table (Controller, ControllerStateSpace, Optimizer, Objective, Tracker
/// and the SDK's inline code). 4: Objective::target_value, the Tracker's memo of refused points.
/// 5: the Tracker's gate activity count (in_gate, gate_calls) instead of a time stamp, its
/// memo's ring position from the rejection count. 6: the Tracker's pool of threads may be the
/// run's (use_pool), its scans (evaluate_scan).
constexpr int kPluginAbiVersion = 6;

/// Loads one plugin. Throws Error when the file is missing, is not a shared library, has no
/// RECEPTUNE_PLUGIN entry points, was built for another ABI or framework major.minor version,
/// or registers a name already taken (then nothing it registered is kept).
/// A relative path is taken relative to `relative_to` when that is non-empty (e.g. the folder
/// of a bench suite file), else to the working directory. Loading the same file twice (by any
/// path that resolves to it) is a no-op.
void load_plugin(const std::string& path, const std::string& relative_to = "");
/// Loads every entry of RECEPTUNE_PLUGIN_PATH (':'-separated). An entry that is a folder loads
/// every *.so file in it, in name order.
void load_plugins_from_environment();
/// Canonical paths of the plugins loaded so far, in load order.
const std::vector<std::string>& loaded_plugins();

/// The address of `symbol` in the built-in module `file_name`, a shared library installed beside
/// libreceptune.so (found relative to it, in the build tree and after `cmake --install`). The
/// built-in optimizers that link heavy libraries (Ipopt with MUMPS, pagmo with TBB and Boost) live
/// in such a module, opened on their first use, so that a process that does not use them does not
/// pay their start-up (docs/plugins.md). Opened once per process and never closed; thread-safe.
/// Throws Error naming the file when it cannot be opened or has no such symbol.
void* builtin_module_symbol(const std::string& file_name, const std::string& symbol);

/// Where builtin_module_symbol looks for the built-in module `file_name` (beside libreceptune.so),
/// without opening it.
std::string builtin_module_path(const std::string& file_name);

}  // namespace receptune
