#pragma once
// Include this in an out-of-tree plugin (docs/plugins.md) and write, at namespace scope:
//     RECEPTUNE_PLUGIN(registrar) {
//       registrar.add_controller<MyController>("MYCTRL", "what it is");
//       registrar.add_optimizer<MyOptimizer>("myopt", "what it is");
//     }
// The macro exports three C entry points that the loader (plugin_loader.cpp) checks in this order:
//   receptune_plugin_abi_version()        the plugin interface ABI the plugin was compiled with,
//   receptune_plugin_framework_version()  the framework version string (major.minor must match),
//   receptune_plugin_register(registrar)  the registrations, run once, after both checks passed.
// Do not use RECEPTUNE_REGISTER_CONTROLLER/OPTIMIZER (registry.hpp) in a plugin: those run during
// dlopen, before the loader can check anything or report a name clash cleanly.
#include <memory>
#include <string>

#include <receptune/controller.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/plugin_loader.hpp>
#include <receptune/registry.hpp>

#ifndef RECEPTUNE_VERSION_STRING
#error "RECEPTUNE_VERSION_STRING is not defined: link the plugin against receptune::framework (find_package(receptune))"
#endif

namespace receptune {

class PluginRegistrar {
 public:
  explicit PluginRegistrar(std::string origin) : origin_(std::move(origin)) {}
  /// Throws Error when the name is taken (by a built-in or another plugin); the loader then
  /// removes everything this plugin registered before and refuses it.
  template <class T>
  void add_controller(const std::string& name, const std::string& description) {
    controller_registry().add(name, description, [] { return std::unique_ptr<Controller>(new T()); }, origin_);
  }
  template <class T>
  void add_optimizer(const std::string& name, const std::string& description) {
    optimizer_registry().add(name, description, [] { return std::unique_ptr<Optimizer>(new T()); }, origin_);
  }
  /// The plugin's (canonical) path, recorded as the origin of its registry entries.
  const std::string& origin() const { return origin_; }

 private:
  std::string origin_;
};

}  // namespace receptune

#define RECEPTUNE_PLUGIN_EXPORT extern "C" __attribute__((visibility("default")))

#define RECEPTUNE_PLUGIN(registrar)                                                                    \
  RECEPTUNE_PLUGIN_EXPORT int receptune_plugin_abi_version() { return ::receptune::kPluginAbiVersion; } \
  RECEPTUNE_PLUGIN_EXPORT const char* receptune_plugin_framework_version() { return RECEPTUNE_VERSION_STRING; } \
  static void receptune_plugin_body(::receptune::PluginRegistrar&);                                    \
  RECEPTUNE_PLUGIN_EXPORT void receptune_plugin_register(::receptune::PluginRegistrar* r) { receptune_plugin_body(*r); } \
  static void receptune_plugin_body(::receptune::PluginRegistrar& registrar)
