#pragma once
// Name -> factory registries for controller structures and optimizers. Built-in plugins and
// out-of-tree shared libraries register through the same objects (they live in the framework's
// shared library, so there is exactly one of each per process). Lookup is case-insensitive.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <receptune/error.hpp>

namespace receptune {

class Controller;
class Optimizer;

template <class T>
class Registry {
 public:
  using Factory = std::function<std::unique_ptr<T>()>;
  struct Entry {
    std::string name;
    std::string description;
    std::string origin;  ///< "built-in" or the path of the plugin library
    Factory make;
  };

  /// Throws Error when the name is already taken.
  void add(const std::string& name, const std::string& description, Factory make,
           const std::string& origin = "built-in");
  bool contains(const std::string& name) const;
  /// Throws Error naming the known entries when the name is unknown. Controllers accept options
  /// after a colon, "PIDF:N=10" (Controller::configure).
  std::unique_ptr<T> create(const std::string& name) const;
  const std::vector<Entry>& entries() const { return entries_; }
  /// Removes every entry registered from `origin` (used when a plugin fails to load half-way).
  void remove_origin(const std::string& origin);
  /// Removes the entry of that name (case-insensitive); false when there is none.
  bool remove(const std::string& name);
  /// Kind of thing registered, for messages ("controller", "optimizer").
  explicit Registry(std::string kind) : kind_(std::move(kind)) {}

 private:
  const Entry* find(const std::string& name) const;
  std::string kind_;
  std::vector<Entry> entries_;
};

template <>
bool Registry<Controller>::contains(const std::string& name) const;
template <>
std::unique_ptr<Controller> Registry<Controller>::create(const std::string& name) const;

Registry<Controller>& controller_registry();
Registry<Optimizer>& optimizer_registry();

namespace detail {
/// True while the plugin loader opens a library. Static registration (the built-ins' macros
/// below) is then not performed but recorded, so the loader can refuse the plugin with a message
/// instead of an exception escaping a static constructor (terminate) or an entry left pointing
/// into a library that is unloaded.
bool& opening_plugin();
std::vector<std::string>& refused_static_registrations();

struct AutoRegister {
  template <class Reg, class F>
  AutoRegister(Reg& reg, const char* name, const char* description, F make) {
    if (opening_plugin()) {
      refused_static_registrations().push_back(name);
      return;
    }
    reg.add(name, description, make);
  }
};
}  // namespace detail

}  // namespace receptune

#define RECEPTUNE_CONCAT_INNER(a, b) a##b
#define RECEPTUNE_CONCAT(a, b) RECEPTUNE_CONCAT_INNER(a, b)

/// In a built-in plugin's .cpp: RECEPTUNE_REGISTER_CONTROLLER(PidController, "PID", "...");
#define RECEPTUNE_REGISTER_CONTROLLER(Type, name, description)                                    \
  static ::receptune::detail::AutoRegister RECEPTUNE_CONCAT(receptune_reg_, __LINE__)(            \
      ::receptune::controller_registry(), name, description,                                       \
      []() -> std::unique_ptr<::receptune::Controller> { return std::make_unique<Type>(); })
#define RECEPTUNE_REGISTER_OPTIMIZER(Type, name, description)                                     \
  static ::receptune::detail::AutoRegister RECEPTUNE_CONCAT(receptune_reg_, __LINE__)(            \
      ::receptune::optimizer_registry(), name, description,                                        \
      []() -> std::unique_ptr<::receptune::Optimizer> { return std::make_unique<Type>(); })
