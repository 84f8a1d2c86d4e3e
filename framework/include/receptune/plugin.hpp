#pragma once
// Include this in an out-of-tree plugin and write
//     RECEPTUNE_PLUGIN(registrar) {
//       registrar.add_controller<MyController>("MYCTRL", "what it is");
//       registrar.add_optimizer<MyOptimizer>("myopt", "what it is");
//     }
#include <memory>
#include <string>

#include <receptune/controller.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/plugin_loader.hpp>
#include <receptune/registry.hpp>

namespace receptune {

class PluginRegistrar {
 public:
  explicit PluginRegistrar(std::string origin) : origin_(std::move(origin)) {}
  template <class T>
  void add_controller(const std::string& name, const std::string& description) {
    controller_registry().add(name, description, [] { return std::unique_ptr<Controller>(new T()); }, origin_);
  }
  template <class T>
  void add_optimizer(const std::string& name, const std::string& description) {
    optimizer_registry().add(name, description, [] { return std::unique_ptr<Optimizer>(new T()); }, origin_);
  }
  const std::string& origin() const { return origin_; }

 private:
  std::string origin_;
};

}  // namespace receptune

#define RECEPTUNE_PLUGIN(registrar)                                                              \
  extern "C" int receptune_plugin_abi_version() { return ::receptune::kPluginAbiVersion; }     \
  static void receptune_plugin_body(::receptune::PluginRegistrar&);                              \
  extern "C" void receptune_plugin_register(::receptune::PluginRegistrar* r) { receptune_plugin_body(*r); } \
  static void receptune_plugin_body(::receptune::PluginRegistrar& registrar)
