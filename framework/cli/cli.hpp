#pragma once
// Shared pieces of the `receptune` sub-commands: argument parsing, problem/controller/gains
// set-up and the command table. Each sub-command lives in its own cmd_<name>.cpp and registers
// itself with RECEPTUNE_CLI_COMMAND.
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <receptune/bench/text.hpp>
#include <receptune/controller.hpp>
#include <receptune/error.hpp>
#include <receptune/loop.hpp>
#include <receptune/problem.hpp>
#include <receptune/saturation.hpp>

namespace receptune::cli {

/// Parsed command line: positionals, `--name value` options (repeatable) and `--flag`s.
/// An option's value is always the next token, so `--gains -4.4,-3.3` works.
struct Args {
  std::vector<std::string> positional;
  std::map<std::string, std::vector<std::string>> values;
  std::set<std::string> flags;

  bool has(const std::string& name) const { return values.count(name) || flags.count(name); }
  std::optional<std::string> get(const std::string& name) const;
  std::string get_or(const std::string& name, const std::string& fallback) const;
  std::vector<std::string> all(const std::string& name) const;
  /// Parsed numbers; throw Error naming the option on bad text.
  std::optional<double> number(const std::string& name) const;
  std::optional<long> integer(const std::string& name) const;
};

/// Throws Error for an unknown option or a missing value.
Args parse_args(const std::vector<std::string>& argv, const std::set<std::string>& value_options,
                const std::set<std::string>& flag_options);

/// "1.5,-2,3e-1" -> numbers; throws Error on empty items, junk or non-finite values.
std::vector<double> parse_number_list(const std::string& text, const std::string& what);
using bench::parse_number;  // receptune/bench/text.hpp

/// Problem + controller + loop from PROBLEM (positional 0) and --controller.
struct Setup {
  Problem problem;
  std::shared_ptr<const Controller> controller;
  std::shared_ptr<Loop> loop;
};
Setup make_setup(const Args& args);
/// --gains parsed and checked against the controller (count, finiteness, admissibility).
Eigen::VectorXd gains_from_args(const Args& args, const Loop& loop);
DerivativeOn derivative_on_from_args(const Args& args);

struct Command {
  std::string name;
  std::string summary;
  std::string help;  ///< full usage text printed by --help
  int (*run)(const std::vector<std::string>& argv);  ///< argv after the command name
};
std::vector<Command>& commands();
struct CommandRegistrar {
  explicit CommandRegistrar(Command c) { commands().push_back(std::move(c)); }
};

/// True when stdout/stderr is a terminal (progress bars).
bool stderr_is_terminal();

}  // namespace receptune::cli

#define RECEPTUNE_CLI_COMMAND(var, ...) static ::receptune::cli::CommandRegistrar var{::receptune::cli::Command{__VA_ARGS__}}
