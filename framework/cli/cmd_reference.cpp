// `receptune reference SUITE --out DIR`: parses the command line and prints; the search is the
// bench library's (receptune/bench/reference_search.hpp).
#include <iostream>
#include <sstream>

#include <receptune/bench/reference_search.hpp>
#include <receptune/bench/text.hpp>

#include "cli.hpp"

namespace receptune::cli {
namespace {

class Notes : public bench::BenchObserver {
 public:
  void note(const std::string& message) override { std::cerr << message << "\n"; }
};

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

int reference_cmd(const std::vector<std::string>& argv) {
  Args a = parse_args(argv, {"out", "budget", "seeds", "optimizers", "polish", "polish-starts", "polish-rounds", "polish-algorithm", "jobs"}, {"only-missing"});
  if (a.positional.empty()) throw Error("missing SUITE (a suite file, e.g. benchmarks/suites/papers.toml)");
  if (a.positional.size() > 1) throw Error("unexpected argument '" + a.positional[1] + "'");
  bench::ReferenceOptions o;
  o.out_dir = a.get_or("out", "");
  if (o.out_dir.empty()) throw Error("missing --out DIR");
  if (auto b = a.integer("budget")) {
    if (*b < 1) throw Error("--budget must be >= 1");
    o.budget = *b;
  }
  if (auto p = a.integer("polish")) {
    if (*p < 0) throw Error("--polish must be >= 0");
    o.polish_budget = *p;
  }
  if (auto p = a.integer("polish-starts")) {
    if (*p < 1 || *p > 1000) throw Error("--polish-starts must be between 1 and 1000");
    o.polish_starts = *p;
  }
  if (auto p = a.integer("polish-rounds")) {
    if (*p < 1 || *p > 1000) throw Error("--polish-rounds must be between 1 and 1000");
    o.polish_rounds = *p;
  }
  if (auto j = a.integer("jobs")) {
    if (*j < 1 || *j > 1024) throw Error("--jobs must be between 1 and 1024");
    o.jobs = *j;
  }
  if (auto s = a.get("seeds")) {
    o.seeds.clear();
    for (const std::string& t : split_list(*s)) {
      const double x = bench::parse_number(t, "--seeds");
      if (x < 0 || x != static_cast<double>(static_cast<std::uint64_t>(x)))
        throw Error("--seeds takes whole numbers >= 0 (got '" + t + "')");
      o.seeds.push_back(static_cast<std::uint64_t>(x));
    }
    if (o.seeds.empty()) throw Error("--seeds is empty");
  }
  if (auto opt = a.get("optimizers")) o.optimizers = split_list(*opt);
  o.only_missing = a.flags.count("only-missing") > 0;
  o.polish_algorithm = a.get_or("polish-algorithm", o.polish_algorithm);
  Notes notes;
  const bench::ReferenceOutcome out = bench::compute_references(a.positional[0], o, notes);
  std::cerr << "reference: " << out.found << " of " << out.cells << " design cells have an entry (" << out.runs
            << " runs)\n";
  for (const auto& f : out.files) std::cout << "written: " << f << "\n";
  return out.found == out.cells ? 0 : 1;
}

std::string reference_help() {
  return "usage: receptune reference SUITE --out DIR [--budget N] [--seeds 1,2] [--optimizers a,b,...]\n"
         "                           [--polish N] [--polish-starts K] [--polish-rounds R]\n"
         "                           [--polish-algorithm LN_COBYLA] [--jobs N] [--only-missing]\n\n"
         "Best-known values of SUITE's design cells (problem x controller x formulation x options): every\n"
         "chosen optimizer of the suite (default: all the cell's) for every seed with N evaluations\n"
         "(default 20000, seeding included), the published designs, and chains of local NLopt polishes\n"
         "from the K best of them (default 4 starts, up to R = 3 rounds of --polish 3000 evaluations of\n"
         "LN_COBYLA, each round from the last one's best); every value verified by the exact analysis.\n"
         "The provenance says how many polished starts agree with the value to 1e-6. --only-missing: only\n"
         "the cells that no [[reference]] entry of their problem file matches yet.\n"
         "Writes DIR/references.toml ([[reference]] entries with their provenance, grouped by problem\n"
         "file, to paste into the problem files) and DIR/references.md (every candidate). Exit 1 when a\n"
         "cell has no candidate that meets its constraints. See docs/bench.md.\n";
}

}  // namespace

RECEPTUNE_CLI_COMMAND(reference_cmd_entry, "reference",
                      "best-known values of a suite's cells, as [[reference]] entries for the problem files",
                      reference_help(), reference_cmd);

}  // namespace receptune::cli
