#include "cli.hpp"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include <receptune/bench/requests.hpp>
#include <receptune/registry.hpp>

namespace receptune::cli {

std::optional<std::string> Args::get(const std::string& name) const {
  auto it = values.find(name);
  if (it == values.end() || it->second.empty()) return std::nullopt;
  return it->second.back();
}
std::string Args::get_or(const std::string& name, const std::string& fallback) const {
  auto v = get(name);
  return v ? *v : fallback;
}
std::vector<std::string> Args::all(const std::string& name) const {
  auto it = values.find(name);
  return it == values.end() ? std::vector<std::string>{} : it->second;
}
std::optional<double> Args::number(const std::string& name) const {
  auto v = get(name);
  if (!v) return std::nullopt;
  return parse_number(*v, "--" + name);
}
std::optional<long> Args::integer(const std::string& name) const {
  auto v = get(name);
  if (!v) return std::nullopt;
  errno = 0;
  char* end = nullptr;
  long x = std::strtol(v->c_str(), &end, 10);
  if (v->empty() || *end != '\0' || errno == ERANGE) throw Error("--" + name + ": '" + *v + "' is not an integer");
  return x;
}

Args parse_args(const std::vector<std::string>& argv, const std::set<std::string>& value_options,
                const std::set<std::string>& flag_options) {
  Args a;
  for (size_t i = 0; i < argv.size(); ++i) {
    const std::string& t = argv[i];
    if (t.size() > 2 && t.compare(0, 2, "--") == 0) {
      std::string name = t.substr(2), value;
      bool inline_value = false;
      if (auto eq = name.find('='); eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
        inline_value = true;
      }
      if (flag_options.count(name)) {
        if (inline_value) throw Error("option --" + name + " takes no value");
        a.flags.insert(name);
      } else if (value_options.count(name)) {
        if (!inline_value) {
          if (i + 1 >= argv.size()) throw Error("option --" + name + " needs a value");
          value = argv[++i];
        }
        a.values[name].push_back(value);
      } else {
        throw Error("unknown option --" + name + " (see --help)");
      }
    } else {
      a.positional.push_back(t);
    }
  }
  return a;
}

std::vector<double> parse_number_list(const std::string& text, const std::string& what) {
  std::vector<double> out;
  std::string item;
  std::stringstream ss(text);
  while (std::getline(ss, item, ',')) {
    if (item.find_first_not_of(' ') == std::string::npos) throw Error(what + ": empty item in '" + text + "'");
    out.push_back(parse_number(item, what));
  }
  if (!text.empty() && text.back() == ',') throw Error(what + ": empty item in '" + text + "'");
  if (out.empty()) throw Error(what + ": no numbers given");
  return out;
}

Setup make_setup(const Args& args) {
  if (args.positional.empty()) throw Error("missing PROBLEM (a problem file or a bundled problem's name)");
  if (args.positional.size() > 1) throw Error("unexpected argument '" + args.positional[1] + "'");
  auto name = args.get("controller");
  if (!name) throw Error("missing --controller NAME (see `receptune plugins`)");
  Setup s;
  s.problem = load_problem(args.positional[0]);
  s.controller = std::shared_ptr<const Controller>(controller_registry().create(*name));
  s.loop = std::make_shared<Loop>(s.problem.plant, s.controller, s.problem.delay);
  bench::apply_ms_target(s.problem, args.number("ms"));
  return s;
}

Eigen::VectorXd gains_from_args(const Args& args, const Loop& loop) {
  auto g = args.get("gains");
  if (!g) throw Error("missing --gains v1,v2,... (order: see `receptune plugins`)");
  std::vector<double> v = parse_number_list(*g, "--gains");
  Eigen::VectorXd theta = Eigen::Map<Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
  loop.check_gains(theta);
  return theta;
}

DerivativeOn derivative_on_from_args(const Args& args) {
  return bench::derivative_on_from_string(args.get_or("derivative-on", "measurement"));
}

std::vector<Command>& commands() {
  static std::vector<Command> c;
  return c;
}

bool stderr_is_terminal() { return isatty(STDERR_FILENO) != 0; }

}  // namespace receptune::cli
