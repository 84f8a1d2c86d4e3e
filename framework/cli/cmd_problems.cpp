// `receptune problems`: the bundled problems that PROBLEM may name, with where each was found.
#include <iostream>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include <receptune/problem.hpp>

namespace receptune::cli {
namespace {

int run_problems(const std::vector<std::string>& argv) {
  Args a = parse_args(argv, {}, {"json"});
  if (!a.positional.empty()) throw Error("problems takes no arguments");
  nlohmann::json out = {{"search_path", problem_search_path()}, {"problems", nlohmann::json::array()}};
  for (const std::string& name : bundled_problem_names()) {
    nlohmann::json p = {{"name", name}, {"path", find_bundled_problem(name)}};
    // A file that does not parse is listed with its error, not skipped: the user sees why.
    try {
      const ProblemSummary pr = summarize_problem(name);  // listing does not analyse the plant
      p["description"] = pr.description;
      p["dofs"] = pr.dofs;
      p["delay"] = pr.delay;
      p["ms"] = pr.ms;
    } catch (const std::exception& e) {
      p["error"] = e.what();
    }
    out["problems"].push_back(p);
  }
  if (a.has("json")) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  for (const auto& p : out["problems"]) {
    std::cout << p["name"].get<std::string>();
    if (p.contains("error")) {
      std::cout << "  (unreadable: " << p["error"].get<std::string>() << ")\n";
      continue;
    }
    std::cout << "  " << p["dofs"].get<int>() << " DOF, tau = " << p["delay"].get<double>()
              << " s, Ms = " << p["ms"].get<double>();
    if (!p["description"].get<std::string>().empty()) std::cout << "  " << p["description"].get<std::string>();
    std::cout << "\n    " << p["path"].get<std::string>() << "\n";
  }
  std::cout << "search path (RECEPTUNE_PROBLEM_PATH, installed, source tree):\n";
  for (const auto& d : out["search_path"]) std::cout << "  " << d.get<std::string>() << "\n";
  return 0;
}

}  // namespace
RECEPTUNE_CLI_COMMAND(problems_cmd, "problems", "list the bundled problems that PROBLEM may name",
                      "usage: receptune problems [--json]\n\nLists the problems found by name on the search path "
                      "(the folders of RECEPTUNE_PROBLEM_PATH, colon-separated; then the installed "
                      "share/receptune/problems; then the source tree), first match wins, with each one's "
                      "size, delay, Ms target and file. --json: the same as one JSON object.\n",
                      run_problems);
}  // namespace receptune::cli
