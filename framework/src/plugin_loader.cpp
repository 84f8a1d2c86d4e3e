#include <receptune/plugin_loader.hpp>

#include <dlfcn.h>
#include <sys/stat.h>

#include <cstdlib>
#include <sstream>

#include <receptune/error.hpp>
#include <receptune/plugin.hpp>

namespace receptune {

namespace {
std::vector<std::string>& loaded() {
  static std::vector<std::string> v;
  return v;
}
}  // namespace

const std::vector<std::string>& loaded_plugins() { return loaded(); }

void load_plugin(const std::string& path) {
  for (const auto& p : loaded())
    if (p == path) return;
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) throw Error("plugin '" + path + "': no such file");
  void* h = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!h) {
    const char* e = dlerror();
    throw Error("plugin '" + path + "': cannot be loaded (" + std::string(e ? e : "unknown reason") + ")");
  }
  using AbiFn = int (*)();
  using RegFn = void (*)(PluginRegistrar*);
  auto abi = reinterpret_cast<AbiFn>(dlsym(h, "receptune_plugin_abi_version"));
  auto reg = reinterpret_cast<RegFn>(dlsym(h, "receptune_plugin_register"));
  if (!abi || !reg) {
    dlclose(h);
    throw Error("plugin '" + path + "': not a receptune plugin (no RECEPTUNE_PLUGIN entry point)");
  }
  if (int v = abi(); v != kPluginAbiVersion) {
    dlclose(h);
    throw Error("plugin '" + path + "': built against plugin ABI " + std::to_string(v) +
                ", this receptune has ABI " + std::to_string(kPluginAbiVersion) + "; rebuild it");
  }
  PluginRegistrar r(path);
  try {
    reg(&r);
  } catch (const Error& e) {
    controller_registry().remove_origin(path);
    optimizer_registry().remove_origin(path);
    // The library stays loaded: factories of other plugins never point into it, but static
    // objects might; unloading is not worth the risk.
    throw Error("plugin '" + path + "': " + e.what());
  }
  loaded().push_back(path);
}

void load_plugins_from_environment() {
  const char* env = std::getenv("RECEPTUNE_PLUGIN_PATH");
  if (!env || !*env) return;
  std::stringstream ss(env);
  std::string item;
  while (std::getline(ss, item, ':'))
    if (!item.empty()) load_plugin(item);
}

}  // namespace receptune
