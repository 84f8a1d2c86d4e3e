// Plugin loading. Every way a file can fail to be a usable plugin ends in one Error line
// naming the file; nothing of a refused plugin stays registered. Checks, cheapest and safest first:
//   1. the file exists, is not a folder, and starts with an ELF header (a text file, a CSV...) of
//      this machine whose segments all lie inside the file (a truncated copy would die of SIGBUS
//      inside dlopen);
//   2. dlopen succeeds (RTLD_NOW: unresolved symbols are reported here, not at first call);
//   3. the RECEPTUNE_PLUGIN entry points exist (libm.so.6 is a shared library but no plugin);
//   4. the ABI number matches (an int returned by a C function: safe to call whatever the ABI);
//   5. the framework version's major.minor matches (the C++ interfaces may change between minors);
//   6. the registration runs; a name clash (Registry::add throws) removes what was added.
// The library's own static constructors run inside dlopen (step 2); the registries' static
// registration macros are not honoured there (the plugin is refused, nothing is registered).
#include <receptune/plugin_loader.hpp>

#include <dlfcn.h>
#include <link.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>

#include <receptune/error.hpp>
#include <receptune/plugin.hpp>

namespace receptune {

namespace fs = std::filesystem;

namespace {

std::vector<std::string>& loaded() {
  static std::vector<std::string> v;
  return v;
}

/// "0.1.0" -> "0.1": plugins must match the framework's major.minor (0.x minors break the
/// C++ interfaces; patch releases do not).
std::string major_minor(const std::string& version) {
  const auto first = version.find('.');
  if (first == std::string::npos) return version;
  const auto second = version.find('.', first + 1);
  return version.substr(0, second);
}

bool has_elf_header(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  char magic[4] = {0, 0, 0, 0};
  if (!f.read(magic, 4)) return false;
  return magic[0] == 0x7f && magic[1] == 'E' && magic[2] == 'L' && magic[3] == 'F';
}

#ifdef __ELF__
/// What makes an ELF file unloadable before dlopen sees it, or "" when nothing does. dlopen maps
/// the segments the program headers name: a truncated library (a copy cut short) is mapped past
/// its end and the first access kills the process with SIGBUS. So: the header is this machine's
/// class, byte order and architecture, and every program header, segment and the section table
/// lie inside the file.
std::string elf_problem(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  ElfW(Ehdr) eh{};
  if (!f.read(reinterpret_cast<char*>(&eh), sizeof eh)) return "truncated ELF header";
  ElfW(Ehdr) self{};
  std::ifstream me("/proc/self/exe", std::ios::binary);
  const bool know_self = static_cast<bool>(me.read(reinterpret_cast<char*>(&self), sizeof self));
  if (eh.e_ident[EI_CLASS] != (sizeof(void*) == 8 ? ELFCLASS64 : ELFCLASS32))
    return sizeof(void*) == 8 ? "a 32-bit ELF file, this receptune is 64-bit" : "a 64-bit ELF file, this receptune is 32-bit";
  if (know_self && eh.e_ident[EI_DATA] != self.e_ident[EI_DATA]) return "ELF file of the other byte order";
  if (know_self && eh.e_machine != self.e_machine)
    return "built for another machine (ELF machine " + std::to_string(eh.e_machine) + ", this one is " +
           std::to_string(self.e_machine) + ")";
  if (eh.e_type != ET_DYN) return "not a shared library (ELF type " + std::to_string(eh.e_type) + ")";
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(p, ec);
  if (ec) return "cannot read its size";
  auto inside = [&](std::uintmax_t offset, std::uintmax_t bytes) { return offset <= size && bytes <= size - offset; };
  if (eh.e_phentsize != sizeof(ElfW(Phdr)) || !inside(eh.e_phoff, std::uintmax_t{eh.e_phnum} * sizeof(ElfW(Phdr))))
    return "truncated or corrupt ELF file (program headers beyond its " + std::to_string(size) + " bytes)";
  if (eh.e_shoff != 0 && !inside(eh.e_shoff, std::uintmax_t{eh.e_shnum} * eh.e_shentsize))
    return "truncated ELF file (section headers beyond its " + std::to_string(size) + " bytes)";
  f.seekg(static_cast<std::streamoff>(eh.e_phoff));
  for (int k = 0; k < eh.e_phnum; ++k) {
    ElfW(Phdr) ph{};
    if (!f.read(reinterpret_cast<char*>(&ph), sizeof ph)) return "truncated ELF program header";
    if (ph.p_type == PT_LOAD && !inside(ph.p_offset, ph.p_filesz))
      return "truncated ELF file (a segment ends at byte " + std::to_string(ph.p_offset + ph.p_filesz) + " of " +
             std::to_string(size) + ")";
  }
  return "";
}
#endif

std::string dl_error() {
  const char* e = dlerror();
  return e ? std::string(e) : std::string("unknown reason");
}

/// Removes every registry entry of `origin` (a plugin refused half-way leaves nothing behind).
void roll_back(const std::string& origin) {
  controller_registry().remove_origin(origin);
  optimizer_registry().remove_origin(origin);
}

}  // namespace

const std::vector<std::string>& loaded_plugins() { return loaded(); }

std::string builtin_module_path(const std::string& file_name) {
  Dl_info info;
  if (dladdr(reinterpret_cast<void*>(&builtin_module_symbol), &info) && info.dli_fname)
    return (fs::path(info.dli_fname).parent_path() / file_name).string();
  return file_name;
}

void* builtin_module_symbol(const std::string& file_name, const std::string& symbol) {
  static std::mutex mutex;
  static std::map<std::string, void*> handles;  // never closed: their objects may outlive any scope
  const std::lock_guard<std::mutex> lock(mutex);
  void*& h = handles[file_name];
  const std::string path = builtin_module_path(file_name);
  const std::string what = "built-in module '" + path + "'";
  if (!h) {
    dlerror();
    h = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) throw Error(what + ": cannot be loaded (" + dl_error() + "); reinstall receptune");
  }
  dlerror();
  void* s = dlsym(h, symbol.c_str());
  if (!s) throw Error(what + ": has no entry point '" + symbol + "' (" + dl_error() + ")");
  return s;
}

void load_plugin(const std::string& path, const std::string& relative_to) {
  const std::string what = "plugin '" + path + "'";
  if (path.empty()) throw Error(what + ": empty path");
  fs::path p(path);
  if (p.is_relative() && !relative_to.empty()) p = fs::path(relative_to) / p;
  std::error_code ec;
  const fs::file_status st = fs::status(p, ec);
  if (ec || !fs::exists(st)) throw Error(what + ": no such file");
  if (fs::is_directory(st)) throw Error(what + ": is a folder, not a shared library");
  // A FIFO would block the ELF check (and dlopen) forever; a device or socket is no library either.
  if (!fs::is_regular_file(st)) throw Error(what + ": is not a regular file (FIFO, device or socket), not a shared library");
  // Canonical path: dlopen("libx.so") without a slash would search the library path instead of
  // the working directory, and two spellings of one file must not load it twice.
  const fs::path canonical_path = fs::canonical(p, ec);
  if (ec) throw Error(what + ": cannot resolve the path (" + ec.message() + ")");
  const std::string canonical = canonical_path.string();
  if (std::find(loaded().begin(), loaded().end(), canonical) != loaded().end()) return;
#ifdef __ELF__
  if (!has_elf_header(canonical_path)) throw Error(what + ": not a shared library (no ELF header)");
  if (const std::string why = elf_problem(canonical_path); !why.empty()) throw Error(what + ": cannot be loaded: " + why);
#endif

  dlerror();  // clear a stale message
  // Static registration inside dlopen (RECEPTUNE_REGISTER_*, meant for built-ins) is recorded
  // instead of performed (registry.hpp), then refused below.
  detail::refused_static_registrations().clear();
  detail::opening_plugin() = true;
  void* h = dlopen(canonical.c_str(), RTLD_NOW | RTLD_LOCAL);
  detail::opening_plugin() = false;
  if (!h) throw Error(what + ": cannot be loaded (" + dl_error() + ")");
  if (!detail::refused_static_registrations().empty()) {
    const std::string name = detail::refused_static_registrations().front();
    detail::refused_static_registrations().clear();
    dlclose(h);
    throw Error(what + ": registers '" + name + "' with RECEPTUNE_REGISTER_CONTROLLER/OPTIMIZER (static "
                "registration of the built-ins); a plugin registers in RECEPTUNE_PLUGIN(registrar) { ... }");
  }
  using AbiFn = int (*)();
  using VersionFn = const char* (*)();
  using RegFn = void (*)(PluginRegistrar*);
  auto abi = reinterpret_cast<AbiFn>(dlsym(h, "receptune_plugin_abi_version"));
  auto version = reinterpret_cast<VersionFn>(dlsym(h, "receptune_plugin_framework_version"));
  auto reg = reinterpret_cast<RegFn>(dlsym(h, "receptune_plugin_register"));
  if (!abi || !reg) {
    dlclose(h);
    throw Error(what + ": not a receptune plugin (no RECEPTUNE_PLUGIN entry points)");
  }
  if (const int v = abi(); v != kPluginAbiVersion) {
    dlclose(h);
    throw Error(what + ": built for plugin ABI " + std::to_string(v) + ", this receptune has ABI " +
                std::to_string(kPluginAbiVersion) + "; rebuild it against this receptune");
  }
  const char* pv = version ? version() : nullptr;
  const std::string plugin_version = pv ? std::string(pv) : std::string();
  if (plugin_version.empty()) {
    dlclose(h);
    throw Error(what + ": has no framework version stamp (not built with RECEPTUNE_PLUGIN of receptune/plugin.hpp)");
  }
  if (major_minor(plugin_version) != major_minor(RECEPTUNE_VERSION_STRING)) {
    dlclose(h);
    throw Error(what + ": built against receptune " + plugin_version + ", this is receptune " +
                RECEPTUNE_VERSION_STRING + "; rebuild it against this receptune");
  }

  PluginRegistrar r(canonical);
  std::string failure;
  try {
    reg(&r);
    // Every factory must produce an object: a null one would crash the first command using it.
    for (const auto& e : controller_registry().entries())
      if (e.origin == canonical && !e.make()) failure = "controller '" + e.name + "' has a factory that returns null";
    for (const auto& e : optimizer_registry().entries())
      if (e.origin == canonical && !e.make()) failure = "optimizer '" + e.name + "' has a factory that returns null";
  } catch (const std::exception& e) {
    failure = e.what();
  } catch (...) {
    failure = "its registration threw an unknown exception";
  }
  if (!failure.empty()) {
    roll_back(canonical);
    // The library stays loaded: it may have left static objects behind; unloading is not worth
    // the risk, and nothing in the registries points into it any more.
    throw Error(what + ": refused: " + failure);
  }
  loaded().push_back(canonical);
}

void load_plugins_from_environment() {
  const char* env = std::getenv("RECEPTUNE_PLUGIN_PATH");
  if (!env || !*env) return;
  std::stringstream ss(env);
  std::string item;
  while (std::getline(ss, item, ':')) {
    if (item.empty()) continue;
    std::error_code ec;
    if (!fs::is_directory(item, ec)) {
      load_plugin(item);
      continue;
    }
    std::vector<std::string> files;
    for (const auto& entry : fs::directory_iterator(item, ec)) {
      if (entry.path().extension() != ".so") continue;
      std::error_code entry_ec;  // one entry's trouble is that entry's, not the folder's
      const fs::file_status st = entry.status(entry_ec);
      if (entry.is_symlink(entry_ec) && !fs::exists(st))
        throw Error("RECEPTUNE_PLUGIN_PATH: '" + entry.path().string() + "' is a dangling symbolic link");
      if (fs::is_regular_file(st)) files.push_back(entry.path().string());
    }
    if (ec) throw Error("RECEPTUNE_PLUGIN_PATH: cannot list folder '" + item + "' (" + ec.message() + ")");
    std::sort(files.begin(), files.end());
    for (const auto& f : files) load_plugin(f);
  }
}

}  // namespace receptune
