// receptune: robust delayed-feedback controller design from receptances.
#include <iostream>
#include <string>
#include <vector>

#include "cli.hpp"
#include <receptune/plugin_loader.hpp>

using namespace receptune;

namespace {
void usage(std::ostream& os) {
  os << "usage: receptune [--plugin LIB.so]... COMMAND [options]\n\ncommands:\n";
  for (const auto& c : cli::commands()) os << "  " << c.name << std::string(c.name.size() < 10 ? 10 - c.name.size() : 1, ' ') << c.summary << "\n";
  os << "\n`receptune COMMAND --help` for a command's options.\n"
        "Plugins are also loaded from the ':'-separated list in RECEPTUNE_PLUGIN_PATH.\n";
}
}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  try {
    std::vector<std::string> plugins;
    size_t i = 0;
    while (i < args.size() && (args[i] == "--plugin" || args[i].rfind("--plugin=", 0) == 0)) {
      if (args[i] == "--plugin") {
        // A command name or an option after --plugin means the path was forgotten.
        if (i + 1 >= args.size() ||
            (!args[i + 1].empty() && (args[i + 1][0] == '-' || (args[i + 1].find('/') == std::string::npos &&
                                                               args[i + 1].find(".so") == std::string::npos))))
          throw Error("option --plugin needs the path of a shared library (e.g. --plugin ./libx.so), got '" +
                      (i + 1 < args.size() ? args[i + 1] : std::string()) + "'");
        plugins.push_back(args[i + 1]);
        i += 2;
      } else {
        plugins.push_back(args[i].substr(9));
        i += 1;
      }
    }
    args.erase(args.begin(), args.begin() + static_cast<long>(i));
    load_plugins_from_environment();
    for (const auto& p : plugins) load_plugin(p);
    if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
      usage(std::cout);
      return args.empty() ? 2 : 0;
    }
    if (args[0] == "--version") {
      std::cout << "receptune " << RECEPTUNE_VERSION_STRING << "\n";
      return 0;
    }
    for (const auto& c : cli::commands()) {
      if (c.name == args[0]) {
        std::vector<std::string> rest(args.begin() + 1, args.end());
        for (const auto& a : rest)
          if (a == "--help" || a == "-h") {
            std::cout << c.help;
            return 0;
          }
        return c.run(rest);
      }
    }
    throw Error("unknown command '" + args[0] + "' (see receptune --help)");
  } catch (const Error& e) {
    std::cerr << "receptune: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "receptune: internal error: " << e.what() << "\n";
    return 3;
  }
}
