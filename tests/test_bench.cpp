// `receptune bench` end to end through the real binary: the quick suite, records that
// are the exact analysis of their gains, a summary that follows from the records, --jobs 1 ==
// --jobs 2, a killed-then-resumed bench == an uninterrupted one, MPI ranks == threads, and
// malformed suites rejected up front with one line and no runs.jsonl.
#include <gtest/gtest.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <receptune/bench/provenance.hpp>
#include <receptune/bench/references.hpp>
#include <receptune/bench/records.hpp>
#include <receptune/bench/runner.hpp>
#include <receptune/bench/statistics.hpp>
#include <receptune/bench/suite.hpp>
#include <receptune/bench/text.hpp>
#include <receptune/design.hpp>
#include <receptune/error.hpp>
#include <receptune/loop.hpp>
#include <receptune/problem.hpp>
#include <receptune/registry.hpp>
#include <receptune/verification.hpp>

namespace fs = std::filesystem;
using nlohmann::json;
using namespace receptune;

namespace {

const std::string kBinary = RECEPTUNE_BINARY;
const std::string kQuick = std::string(RECEPTUNE_SOURCE_DIR) + "/benchmarks/suites/quick.toml";
// Fields that depend on the machine, its speed and the thread count (runner.hpp timing_fields()).
const std::set<std::string> kTiming(bench::timing_fields().begin(), bench::timing_fields().end());
// summary.csv columns that are timings.
const std::set<std::string> kTimingColumns = {"median_wall_time_s"};

fs::path temp_root() {
  static const fs::path root = [] {
    fs::path p = fs::temp_directory_path() / ("receptune-test-bench-" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return root;
}

// The temporary folder goes when the test program ends.
class RemoveTempRoot : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(temp_root(), ec);
  }
};
const ::testing::Environment* const kCleanup = ::testing::AddGlobalTestEnvironment(new RemoveTempRoot);

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

struct Result {
  int code = -1;
  std::string err;
};

/// Runs `receptune ARGS` (with a 5-minute guard), stdout discarded, stderr captured.
Result run(const std::string& args, const std::string& prefix = "") {
  static int n = 0;
  const fs::path err = temp_root() / ("stderr-" + std::to_string(++n) + ".txt");
  const std::string cmd = prefix + "timeout 300 " + kBinary + " " + args + " >/dev/null 2>" + err.string();
  const int status = std::system(cmd.c_str());
  Result r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = slurp(err);
  return r;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string l; std::getline(ss, l);) out.push_back(l);
  return out;
}

/// runs.jsonl keyed by "cell#seed", timing fields removed.
std::map<std::string, json> records(const fs::path& dir) {
  std::map<std::string, json> out;
  for (const auto& l : lines_of(slurp(dir / "runs.jsonl"))) {
    json j = json::parse(l);
    for (const auto& t : kTiming) j.erase(t);
    if (j.contains("cost"))  // the cost record's times depend on the machine too
      for (const char* t : {"cpu_seconds", "wall_seconds"}) j["cost"].erase(t);
    const std::string key = j.at("cell").get<std::string>() + "#" + std::to_string(j.at("seed").get<long>());
    EXPECT_FALSE(out.count(key)) << "run recorded twice: " << key;
    out[key] = j;
  }
  return out;
}

/// summary.csv as rows of column -> text (no field of the quick suite's summary holds a comma,
/// so no unquoting is needed).
std::vector<std::map<std::string, std::string>> csv_rows(const fs::path& file, bool drop_timing) {
  const auto ls = lines_of(slurp(file));
  std::vector<std::map<std::string, std::string>> rows;
  if (ls.empty()) return rows;
  auto split = [](const std::string& l) {
    std::vector<std::string> v;
    std::stringstream ss(l);
    for (std::string c; std::getline(ss, c, ',');) v.push_back(c);
    if (!l.empty() && l.back() == ',') v.push_back("");
    return v;
  };
  const auto head = split(ls[0]);
  for (size_t i = 1; i < ls.size(); ++i) {
    const auto cells = split(ls[i]);
    EXPECT_EQ(cells.size(), head.size()) << ls[i];
    std::map<std::string, std::string> row;
    for (size_t c = 0; c < head.size() && c < cells.size(); ++c)
      if (!drop_timing || !kTimingColumns.count(head[c])) row[head[c]] = cells[c];
    rows.push_back(row);
  }
  return rows;
}

/// The uninterrupted reference bench of the quick suite on 2 threads, run once.
const fs::path& reference_dir() {
  static const fs::path dir = [] {
    const fs::path d = temp_root() / "jobs2";
    const Result r = run("bench " + kQuick + " --jobs 2 --out " + d.string());
    EXPECT_EQ(r.code, 0) << r.err;
    return d;
  }();
  return dir;
}

double h_of(double min_distance, double ms) { return (min_distance - 1.0 / ms) * (min_distance - 1.0 / ms); }

/// The value summary.md defines (bench_summary.hpp) computed here from a record's figures.
double value_of(const json& r) {
  const std::string f = r.at("formulation");
  if (f == "F1" || f == "F2") return h_of(r.at("min_distance"), r.at("ms_target"));
  return r.at(r.at("objective").get<std::string>()).get<double>();
}

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

TEST(Bench, QuickSuiteRecordsAreTheExactAnalysisOfTheirGains) {
  const auto recs = records(reference_dir());
  // 2 cells x 2 optimizers x seeds {1, 2}.
  ASSERT_EQ(recs.size(), 8u);
  for (const char* cell : {"mass_spring_1dof/RE/F1/ga", "mass_spring_1dof/RE/F1/pso",
                           "two_dof_colocated_tau5/PID/F5-IAE/ga", "two_dof_colocated_tau5/PID/F5-IAE/pso"})
    for (int seed : {1, 2}) EXPECT_TRUE(recs.count(std::string(cell) + "#" + std::to_string(seed))) << cell;

  int successes = 0;
  for (const auto& [key, r] : recs) {
    SCOPED_TRACE(key);
    ASSERT_FALSE(r.contains("error")) << r["error"];
    // The shared budget: every run got 1500 evaluations, seeding included, and used no more.
    EXPECT_EQ(r.at("budget").get<long>(), 1500);
    EXPECT_LE(r.at("evaluations").get<long>(), 1500);
    // Best-so-far history: evaluations increase, fitness never gets worse.
    const auto& h = r.at("history");
    ASSERT_FALSE(h.empty());
    for (size_t i = 1; i < h.size(); ++i) {
      EXPECT_GT(h[i][0].get<double>(), h[i - 1][0].get<double>());
      EXPECT_LE(h[i][1].get<double>(), h[i - 1][1].get<double>());
    }
    // Re-verify the recorded gains here: the record's figures must be the exact analysis.
    const Problem p = load_problem(r.at("problem"));
    std::shared_ptr<const Controller> c(controller_registry().create(r.at("controller")));
    const Loop loop(p.plant, c, p.delay);
    std::vector<double> g = r.at("gains");
    ASSERT_EQ(static_cast<int>(g.size()), loop.gains());
    VerificationOptions vo;
    vo.scenario = r.at("scenario");
    vo.horizon = r.at("horizon").get<double>();
    Problem target = p;
    target.ms = r.at("ms_target");
    const Verification v = verify(target, loop, Eigen::Map<Eigen::VectorXd>(g.data(), static_cast<Eigen::Index>(g.size())), vo);
    EXPECT_EQ(v.nyquist.stable, r.at("stable").get<bool>());
    EXPECT_NEAR(v.nyquist.min_distance, r.at("min_distance").get<double>(), 1e-9);
    ASSERT_TRUE(v.indices);
    EXPECT_NEAR(v.indices->iae, r.at("iae").get<double>(), 1e-9 * std::max(1.0, v.indices->iae));
    if (r.at("success").get<bool>()) {
      ++successes;
      EXPECT_TRUE(v.nyquist.stable);
      // Success = the formulation's constraint holds on the exact analysis.
      if (r.at("formulation") == "F5") EXPECT_LE(v.nyquist.ms, target.ms * (1 + 1e-6));
      if (r.at("formulation") == "F1")  // no real-axis crossing left of -1 + 1/Ms
        for (double gm : v.nyquist.gain_margins_db) EXPECT_GE(gm, -20 * std::log10(1 - 1 / target.ms) - 1e-3);
    }
  }
  EXPECT_GE(successes, 4);  // PSO and GA on these two cells find verified designs at this budget
}

TEST(Bench, SummaryFollowsFromTheRecords) {
  const fs::path& dir = reference_dir();
  const auto recs = records(dir);
  const auto rows = csv_rows(dir / "summary.csv", false);
  ASSERT_EQ(rows.size(), 4u);  // (problem, controller, formulation) x optimizer
  for (const auto& row : rows) {
    const std::string cell = row.at("problem") + "/" + row.at("controller") + "/" + row.at("formulation") + "/" +
                             row.at("optimizer");
    SCOPED_TRACE(cell);
    std::vector<double> values;
    int n = 0;
    for (const auto& [key, r] : recs)
      if (r.at("cell") == cell) {
        ++n;
        if (r.at("success").get<bool>()) values.push_back(value_of(r));
      }
    EXPECT_EQ(std::stoi(row.at("runs")), n);
    EXPECT_EQ(std::stoi(row.at("successes")), static_cast<int>(values.size()));
    if (values.empty()) continue;
    // 10 significant digits in the CSV.
    EXPECT_NEAR(std::stod(row.at("best")), *std::min_element(values.begin(), values.end()), 1e-9 * std::fabs(values[0]) + 1e-18);
    EXPECT_NEAR(std::stod(row.at("worst")), *std::max_element(values.begin(), values.end()), 1e-9 * std::fabs(values[0]) + 1e-18);
    EXPECT_NEAR(std::stod(row.at("median")), median_of(values), 1e-9 * std::fabs(values[0]) + 1e-18);
    // Targets (docs/bench.md "Targets"): relative to the problem file's [[reference]] entry when the
    // cell has one, else to the best feasible (< 1e6) search value of any run of the cell.
    const std::string group = row.at("problem") + "/" + row.at("controller") + "/" + row.at("formulation") + "/";
    double ref = INFINITY;
    if (row.at("reference_source") == "best of this bench") {
      for (const auto& [key, r] : recs)
        if (r.at("cell").get<std::string>().rfind(group, 0) == 0)
          for (const auto& e : r.at("history"))
            if (e[1].get<double>() < 1e6) ref = std::min(ref, e[1].get<double>());
    } else {
      for (const auto& e : load_problem(row.at("problem")).references)
        if (e.controller == row.at("controller") && e.formulation == row.at("formulation").substr(0, 2)) ref = e.value;
    }
    ASSERT_TRUE(std::isfinite(ref));
    EXPECT_NEAR(std::stod(row.at("reference")), ref, 1e-9 * std::fabs(ref));
    // delta 1e-2: h-type values (F1) absolute, IAE relative; reached at the first feasible history
    // entry <= the level, by runs whose winner passed verification only.
    const double level = row.at("formulation") == "F1" ? ref + 1e-2 : ref * (1 + 1e-2);
    long reached = 0;
    double spent = 0;
    for (const auto& [key, r] : recs)
      if (r.at("cell") == cell) {
        double first = INFINITY;
        if (r.at("success").get<bool>())
          for (const auto& e : r.at("history"))
            if (e[1].get<double>() < 1e6 && e[1].get<double>() <= level) {
              first = e[0].get<double>();
              break;
            }
        reached += std::isfinite(first) ? 1 : 0;
        spent += std::isfinite(first) ? first : r.at("evaluations").get<double>();
      }
    EXPECT_EQ(std::stol(row.at("reached_1e-2")), reached);
    if (reached > 0) EXPECT_NEAR(std::stod(row.at("ert_1e-2")), spent / reached, 1e-9 * spent);  // COCO's ERT
    else EXPECT_EQ(row.at("ert_1e-2"), "inf");
  }

  // Published RE designs of mass_spring_1dof (problems.md: both have achieved Ms close to 1.66):
  // the row quotes the best one that meets F1's constraint, valued by h computed here.
  const Problem p = load_problem("mass_spring_1dof");
  std::shared_ptr<const Controller> re(controller_registry().create("RE"));
  const Loop loop(p.plant, re, p.delay);
  double best = INFINITY;
  std::string best_label;
  for (const auto& d : p.published) {
    if (d.controller != "RE") continue;
    std::vector<double> g = d.gains;
    const Verification v = verify(p, loop, Eigen::Map<Eigen::VectorXd>(g.data(), static_cast<Eigen::Index>(g.size())));
    EXPECT_NEAR(v.nyquist.ms, 1.66, 0.02) << d.label;
    bool meets = v.nyquist.stable;
    for (double gm : v.nyquist.gain_margins_db) meets = meets && gm >= -20 * std::log10(1 - 1 / 1.66) - 1e-3;
    const double h = h_of(v.nyquist.min_distance, 1.66);
    if (meets && h < best) {
      best = h;
      best_label = d.label;
    }
  }
  ASSERT_FALSE(best_label.empty());
  for (const auto& row : rows)
    if (row.at("controller") == "RE") {
      EXPECT_EQ(row.at("published_label"), best_label);
      EXPECT_NEAR(std::stod(row.at("published_value")), best, 1e-8 * best);
      EXPECT_EQ(row.at("published_feasible"), "true");
    }

  // Convergence pictures: one per problem, one line per optimizer.
  for (const char* prob : {"mass_spring_1dof", "two_dof_colocated_tau5"}) {
    const std::string svg = slurp(dir / ("convergence-" + std::string(prob) + ".svg"));
    ASSERT_NE(svg.find("<svg"), std::string::npos) << prob;
    EXPECT_NE(svg.find(">ga<"), std::string::npos) << prob;
    EXPECT_NE(svg.find(">pso<"), std::string::npos) << prob;
  }
  const std::string md = slurp(dir / "summary.md");
  EXPECT_NE(md.find("## mass_spring_1dof / RE / F1"), std::string::npos);
  EXPECT_NE(md.find("## two_dof_colocated_tau5 / PID / F5-IAE"), std::string::npos);

  // --summarize rebuilds the same files from runs.jsonl alone.
  const fs::path copy = temp_root() / "summarize";
  fs::create_directories(copy);
  fs::copy_file(dir / "runs.jsonl", copy / "runs.jsonl");
  const Result r = run("bench --summarize " + copy.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(slurp(copy / "summary.csv"), slurp(dir / "summary.csv"));
  EXPECT_EQ(slurp(copy / "summary.md"), slurp(dir / "summary.md"));
}

TEST(Bench, OneThreadGivesTheSameRecordsAsTwo) {
  const fs::path d = temp_root() / "jobs1";
  const Result r = run("bench " + kQuick + " --jobs 1 --out " + d.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto a = records(reference_dir()), b = records(d);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [key, rec] : a) {
    ASSERT_TRUE(b.count(key)) << key;
    EXPECT_EQ(rec, b.at(key)) << key;
  }
  EXPECT_EQ(csv_rows(d / "summary.csv", true), csv_rows(reference_dir() / "summary.csv", true));
}

TEST(Bench, ResumeAfterAKillGivesTheSameSummary) {
  const fs::path& ref = reference_dir();
  const auto ref_lines = lines_of(slurp(ref / "runs.jsonl"));
  ASSERT_EQ(ref_lines.size(), 8u);
  // A kill while the 4th record was being written: 3 complete lines and half a line.
  const fs::path d = temp_root() / "resumed";
  fs::create_directories(d);
  {
    std::ofstream f(d / "runs.jsonl", std::ios::binary);
    for (int i = 0; i < 3; ++i) f << ref_lines[static_cast<size_t>(i)] << "\n";
    f << ref_lines[3].substr(0, ref_lines[3].size() / 2);
  }
  // Without --resume an existing runs.jsonl is refused.
  const Result refused = run("bench " + kQuick + " --out " + d.string());
  EXPECT_EQ(refused.code, 2);
  EXPECT_NE(refused.err.find("--resume"), std::string::npos) << refused.err;

  const Result r = run("bench " + kQuick + " --jobs 2 --resume --out " + d.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("5 to do"), std::string::npos) << r.err;  // the 3 complete runs are kept
  const auto a = records(ref), b = records(d);
  ASSERT_EQ(b.size(), 8u);
  for (const auto& [key, rec] : a) EXPECT_EQ(rec, b.at(key)) << key;
  EXPECT_EQ(csv_rows(d / "summary.csv", true), csv_rows(ref / "summary.csv", true));

  // Resuming a finished bench runs nothing and leaves the file as it is.
  const std::string before = slurp(d / "runs.jsonl");
  const Result again = run("bench " + kQuick + " --resume --out " + d.string());
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.err.find("0 to do"), std::string::npos) << again.err;
  EXPECT_EQ(slurp(d / "runs.jsonl"), before);
}

// --resume into a folder holding another suite's runs is refused (they would be summarised
// together); nothing is run or written.
TEST(Bench, ResumeRefusesAnotherSuitesRecords) {
  const fs::path d = temp_root() / "other-suite";
  fs::remove_all(d);
  fs::create_directories(d);
  fs::copy_file(reference_dir() / "runs.jsonl", d / "runs.jsonl");
  const fs::path suite = temp_root() / "other.toml";
  std::ofstream(suite) << "name = \"quick\"\nseeds = [1]\n[budget]\nevaluations = 1500\n"
                          "[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RD\"\n"
                          "formulation = \"F1\"\noptimizer = \"de\"\n";
  const std::string before = slurp(d / "runs.jsonl");
  const Result r = run("bench " + suite.string() + " --resume --out " + d.string());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("which this suite does not have"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(d / "runs.jsonl"), before);
}

TEST(Bench, MpiRanksWriteTheSameRecordsAsThreads) {
  std::string help;
  {
    const fs::path out = temp_root() / "help.txt";
    (void)std::system((kBinary + " bench --help >" + out.string() + " 2>&1").c_str());
    help = slurp(out);
  }
  if (help.find("with MPI.") == std::string::npos || std::system("command -v mpirun >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "receptune built without MPI, or no mpirun";
  const fs::path d = temp_root() / "mpi";
  std::string launcher = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ";
#if defined(__SANITIZE_ADDRESS__)
  // Open MPI keeps allocations until exit. .ci/lsan.supp names its libraries, which LeakSanitizer
  // can match only on full allocation stacks (the fast unwinder stops at Open MPI's frames).
  launcher += "ASAN_OPTIONS=\"${ASAN_OPTIONS}:fast_unwind_on_malloc=0\" ";
#endif
  const Result r = run("bench " + kQuick + " --out " + d.string(),
                       launcher + "timeout 300 mpirun --oversubscribe -np 2 ");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("x 2 MPI ranks"), std::string::npos) << r.err;
  const auto a = records(reference_dir()), b = records(d);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [key, rec] : a) EXPECT_EQ(rec, b.at(key)) << key;
}

TEST(Bench, MalformedSuitesFailUpFrontWithOneLine) {
  const std::string ok_cell =
      "[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RE\"\nformulation = \"F1\"\noptimizer = \"pso\"\n";
  const std::string head = "seeds = [1]\n[budget]\nevaluations = 100\n";
  struct Case {
    std::string name, text, message;
  };
  const std::vector<Case> cases = {
      {"unknown problem", head + "[[cells]]\nproblem = \"no_such_problem\"\ncontroller = \"RE\"\nformulation = \"F1\"\noptimizer = \"pso\"\n",
       "cell no_such_problem/RE/F1/pso: cannot open problem file 'no_such_problem'"},
      {"unknown controller", head + "[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"LQR\"\nformulation = \"F1\"\noptimizer = \"pso\"\n",
       "unknown controller 'LQR'"},
      {"unknown optimizer", head + "[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RE\"\nformulation = \"F1\"\noptimizer = \"annealing\"\n",
       "unknown optimizer 'annealing'"},
      {"unknown optimizer option",
       head + "[optimizers]\npso2 = { optimizer = \"pso\", options = { swarm_size_typo = 30 } }\n" +
           "[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RE\"\nformulation = \"F1\"\noptimizer = \"pso2\"\n",
       "swarm_size_typo"},
      {"bad optimizer option value",
       head + "[optimizers]\nnl = { optimizer = \"nlopt\", options = { algorithm = \"GN_NOTHING\" } }\n" +
           "[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RE\"\nformulation = \"F1\"\noptimizer = \"nl\"\n",
       "GN_NOTHING"},
      {"missing seeds", "[budget]\nevaluations = 100\n" + ok_cell, "no seeds"},
      {"empty seeds", "seeds = []\n[budget]\nevaluations = 100\n" + ok_cell, "seeds is empty"},
      {"bad formulation", head + "[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RE\"\nformulation = \"F9\"\noptimizer = \"pso\"\n",
       "unknown formulation 'F9'"},
      {"objective on F1", head + "[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RE\"\nformulation = \"F1-IAE\"\noptimizer = \"pso\"\n",
       "takes no objective"},
      {"missing budget", "seeds = [1]\n" + ok_cell, "missing [budget]"},
      {"unknown design option", head + ok_cell + "options = { horizn = 5.0 }\n", "unknown design option 'horizn'"},
      {"bad Ms", head + ok_cell + "options = { ms = 0.9 }\n", "Ms target must be a finite number > 1"},
      {"budget per cell", head + ok_cell + "options = { budget = 50 }\n", "set by the suite"},
      {"time objective on measured data",
       head + "[[cells]]\nproblem = \"mass_spring_1dof_measured\"\ncontroller = \"PID\"\nformulation = \"F5-IAE\"\noptimizer = \"pso\"\n",
       "measured FRF data"},
      {"duplicate cell", head + ok_cell + ok_cell, "appears twice"},
      {"TOML syntax", "seeds = [1,\n", "TOML syntax error"},
      {"label renames a built-in", head + "[optimizers]\nga = { optimizer = \"pso\" }\n" + ok_cell,
       "the label 'ga' is the name of a registered optimizer but runs 'pso'"},
      {"tracking for state feedback", head + ok_cell + "options = { scenario = \"tracking\" }\n",
       "needs a reference input"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path suite = temp_root() / "bad.toml";
    const fs::path out = temp_root() / "bad-out";
    fs::remove_all(out);
    std::ofstream(suite) << c.text;
    const Result r = run("bench " + suite.string() + " --out " + out.string());
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;  // one line, nothing ran
    EXPECT_EQ(r.err.rfind("receptune: error: ", 0), 0u) << r.err;
    EXPECT_FALSE(fs::exists(out / "runs.jsonl"));
    EXPECT_FALSE(fs::exists(out));
  }
}

// --- Hostile record files and folders -----------------------------------------------------

/// The text of the Error `f` throws ("" when it throws none).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const receptune::Error& e) {
    return e.what();
  }
  return "";
}

// runs.jsonl as a symlink to /dev/full (reads without end) or a FIFO (blocks): refused before
// anything is read, by the library and by `bench --resume`, with one line.
TEST(BenchRecords, NonRegularRecordFilesAreRefusedBeforeReading) {
  const fs::path d = temp_root() / "devfull";
  fs::remove_all(d);
  fs::create_directories(d);
  fs::create_symlink("/dev/full", d / "runs.jsonl");
  EXPECT_NE(error_of([&] { bench::read_records((d / "runs.jsonl").string()); }).find("is not a regular file"),
            std::string::npos);
  const Result r = run("bench " + kQuick + " --resume --out " + d.string());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("is not a regular file"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  const Result s = run("bench --summarize " + d.string());
  EXPECT_EQ(s.code, 2) << s.err;
  EXPECT_NE(s.err.find("is not a regular file"), std::string::npos) << s.err;

  const fs::path fifo = temp_root() / "fifo-runs.jsonl";
  fs::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(error_of([&] { bench::read_records(fifo.string()); }).find("is not a regular file"), std::string::npos);
  EXPECT_NE(error_of([&] { bench::RecordWriter w(fifo.string()); }).find("is not a regular file"), std::string::npos);
}

// A bench holding runs.jsonl (here: this test, through the same advisory lock) makes a second
// `bench --resume` on the folder refuse at once with one line, running nothing.
TEST(BenchRecords, SecondBenchOnOneFolderRefuses) {
  const fs::path d = temp_root() / "locked";
  fs::remove_all(d);
  fs::create_directories(d);
  const std::string jsonl = (d / "runs.jsonl").string();
  {
    std::ofstream(jsonl) << "";
  }
  bench::RecordWriter first(jsonl);
  EXPECT_NE(error_of([&] { bench::RecordWriter second(jsonl); }).find("another bench is writing"), std::string::npos);
  const Result r = run("bench " + kQuick + " --resume --out " + d.string());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("another bench is writing"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(slurp(jsonl), "");  // nothing was run or written
}

// A record cut by a kill, then blank lines, is a truncated tail (dropped, the run redone), not a
// corrupt line in the middle; a bad line with a record after it still is.
TEST(BenchRecords, TruncatedLastRecordBeforeBlankLinesIsATail) {
  const fs::path p = temp_root() / "tail.jsonl";
  const std::string a = R"({"cell":"p/RE/F1/de","seed":1})", b = R"({"cell":"p/RE/F1/de","seed":2})";
  std::ofstream(p, std::ios::binary) << a << "\n" << b << "\n" << b.substr(0, 12) << "\n\n  \n";
  const bench::RecordFile rf = bench::read_records(p.string());
  EXPECT_EQ(rf.records.size(), 2u);
  EXPECT_TRUE(rf.truncated_tail);
  EXPECT_EQ(rf.valid_bytes, a.size() + b.size() + 2);

  std::ofstream(p, std::ios::binary) << a << "\n" << b.substr(0, 12) << "\n\n" << b << "\n";
  EXPECT_NE(error_of([&] { bench::read_records(p.string()); }).find(":2: not a bench record (corrupt line in the middle"),
            std::string::npos);
}

// A suite named "../../../x" must not put the default output folder outside the working
// directory: names used in paths are made safe.
TEST(BenchRecords, SuiteNamesCannotEscapeTheOutputFolder) {
  const std::string text = "name = \"../../../x\"\nseeds = [1]\n[budget]\nevaluations = 10\n"
                           "[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RE\"\nformulation = \"F1\"\n"
                           "optimizer = \"de\"\n";
  const bench::Suite s = bench::parse_suite(text, "escape.toml", ".");
  const std::string dir = bench::default_out_dir(s);
  EXPECT_EQ(dir, "bench-.._.._.._x");
  EXPECT_EQ(fs::path(dir).lexically_normal().begin()->string(), dir);  // one path part, no '..'
  EXPECT_EQ(bench::safe_file_part(".."), "__");
  EXPECT_EQ(bench::safe_file_part("."), "_");
  EXPECT_EQ(bench::safe_file_part(""), "_");
  EXPECT_EQ(bench::safe_file_part("a/b\\c"), "a_b_c");
}

// --- Provenance and integrity ---------------------------------------------------------------

// FIPS 180-4 example messages (and the empty string), digests as published with the standard.
TEST(BenchProvenance, Sha256OfKnownMessages) {
  EXPECT_EQ(bench::sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(bench::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(bench::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(bench::sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(BenchProvenance, EveryRecordCarriesItsConfigurationAndHowItWasMade) {
  const auto lines = lines_of(slurp(reference_dir() / "runs.jsonl"));
  ASSERT_EQ(lines.size(), 8u);
  for (const auto& l : lines) {
    const json r = json::parse(l);
    SCOPED_TRACE(r.at("cell").get<std::string>());
    const json& c = r.at("config");
    EXPECT_EQ(r.at("config_hash"), bench::sha256_hex(c.dump()));
    EXPECT_EQ(c.at("cell"), r.at("cell"));
    EXPECT_EQ(c.at("seed"), r.at("seed"));
    EXPECT_EQ(c.at("restarts"), "none");
    EXPECT_EQ(c.at("budget"), std::to_string(r.at("budget").get<long>()));
    EXPECT_EQ(c.at("problem_sha256").get<std::string>().size(), 64u);
    // Every option of the optimizer, the defaults the suite does not set included.
    EXPECT_GE(c.at("optimizer_options").size(), 2u) << c.dump();
    EXPECT_EQ(r.at("receptune_version"), bench::receptune_version());
    EXPECT_FALSE(r.at("git_commit").get<std::string>().empty());
    EXPECT_EQ(r.at("host"), bench::host_name());
    EXPECT_EQ(r.at("threads"), 2);
    const double cpu = r.at("cpu_seconds"), wall = r.at("wall_seconds");
    EXPECT_TRUE(std::isfinite(cpu) && cpu > 0) << cpu;
    // A run is one thread: its CPU time cannot exceed its wall time (5 ms of clock granularity).
    EXPECT_LE(cpu, wall + 5e-3);
  }
}

namespace {

/// A two-cell suite of one nlopt variant whose algorithm and budget are parameters (fast: 1-DOF).
fs::path small_suite(const std::string& name, const std::string& algorithm, int budget, const std::string& seeds) {
  const fs::path p = temp_root() / (name + ".toml");
  std::ofstream(p) << "name = \"" << name << "\"\nseeds = " << seeds << "\n[budget]\nevaluations = " << budget
                   << "\n[optimizers]\nnl = { optimizer = \"nlopt\", options = { algorithm = \"" << algorithm
                   << "\" } }\n[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RE\"\n"
                      "formulations = [\"F1\", \"F2\"]\noptimizer = \"nl\"\n";
  return p;
}

}  // namespace

// --resume after changing one optimizer option refuses with one line naming it; nothing runs.
TEST(BenchProvenance, ResumeRefusesAChangedOptimizerOption) {
  const fs::path d = temp_root() / "changed-option";
  fs::remove_all(d);
  const Result a = run("bench " + small_suite("opt", "LN_COBYLA", 120, "[1]").string() + " --jobs 2 --out " + d.string());
  ASSERT_EQ(a.code, 0) << a.err;
  const std::string before = slurp(d / "runs.jsonl");
  const Result b = run("bench " + small_suite("opt", "LN_NELDERMEAD", 120, "[1, 2]").string() + " --resume --out " +
                       d.string());
  EXPECT_EQ(b.code, 2) << b.err;
  EXPECT_EQ(std::count(b.err.begin(), b.err.end(), '\n'), 1) << b.err;
  EXPECT_NE(b.err.find("config.optimizer_options.algorithm: \"LN_COBYLA\" vs \"LN_NELDERMEAD\""), std::string::npos)
      << b.err;
  EXPECT_EQ(slurp(d / "runs.jsonl"), before);
  // The same suite with one more seed resumes.
  const Result c = run("bench " + small_suite("opt", "LN_COBYLA", 120, "[1, 2]").string() + " --resume --out " +
                       d.string());
  EXPECT_EQ(c.code, 0) << c.err;
  EXPECT_NE(c.err.find("2 to do"), std::string::npos) << c.err;
}

// --summarize over folders of two budgets refuses with one line; folders of one configuration
// merge; the same folder twice (every run duplicated) is refused.
TEST(BenchProvenance, SummarizeMergesOneConfigurationOnly) {
  const fs::path a = temp_root() / "merge-a", b = temp_root() / "merge-b", c = temp_root() / "merge-c";
  for (const auto& d : {a, b, c}) fs::remove_all(d);
  ASSERT_EQ(run("bench " + small_suite("merge", "LN_COBYLA", 120, "[1]").string() + " --out " + a.string()).code, 0);
  ASSERT_EQ(run("bench " + small_suite("merge", "LN_COBYLA", 120, "[2]").string() + " --out " + b.string()).code, 0);
  ASSERT_EQ(run("bench " + small_suite("merge", "LN_COBYLA", 100, "[3]").string() + " --out " + c.string()).code, 0);

  const fs::path out = temp_root() / "merged";
  const Result ok = run("bench --summarize " + a.string() + " " + b.string() + " --out " + out.string());
  ASSERT_EQ(ok.code, 0) << ok.err;
  EXPECT_NE(slurp(out / "summary.md").find("4 runs in 2"), std::string::npos) << slurp(out / "summary.md");

  const Result budgets = run("bench --summarize " + a.string() + " " + c.string() + " --out " + out.string());
  EXPECT_EQ(budgets.code, 2) << budgets.err;
  EXPECT_EQ(std::count(budgets.err.begin(), budgets.err.end(), '\n'), 1) << budgets.err;
  EXPECT_NE(budgets.err.find("differ in budget: \"120\" vs \"100\""), std::string::npos) << budgets.err;

  const Result twice = run("bench --summarize " + a.string() + " " + a.string() + " --out " + out.string());
  EXPECT_EQ(twice.code, 2) << twice.err;
  EXPECT_NE(twice.err.find("is recorded twice"), std::string::npos) << twice.err;

  // A record whose configuration was edited no longer matches its hash.
  auto ls = lines_of(slurp(a / "runs.jsonl"));
  ASSERT_FALSE(ls.empty());
  json first = json::parse(ls[0]);
  first["config"]["optimizer_options"]["algorithm"] = "LN_BOBYQA";
  ls[0] = first.dump();
  {
    std::ofstream f(a / "runs.jsonl", std::ios::binary);
    for (const auto& l : ls) f << l << "\n";
  }
  const Result edited = run("bench --summarize " + a.string());
  EXPECT_EQ(edited.code, 2) << edited.err;
  EXPECT_NE(edited.err.find("config_hash does not match"), std::string::npos) << edited.err;
}

// --- Statistics (reference values from scipy 1.10.1, Debian python3-scipy) -------------------

// scipy.stats.binomtest(k, n).proportion_ci(0.95, method="wilson"); 1e-12: closed form, only
// rounding differs.
TEST(BenchStatistics, WilsonIntervalMatchesScipy) {
  const auto a = bench::wilson_interval(2, 6);
  EXPECT_NEAR(a.lo, 0.09677141110578047, 1e-12);
  EXPECT_NEAR(a.hi, 0.700006684861608, 1e-12);
  const auto b = bench::wilson_interval(10, 10);
  EXPECT_NEAR(b.lo, 0.7224672001371109, 1e-12);
  EXPECT_DOUBLE_EQ(b.hi, 1.0);
  const auto c = bench::wilson_interval(0, 0);
  EXPECT_EQ(c.lo, 0.0);
  EXPECT_EQ(c.hi, 1.0);
}

TEST(BenchStatistics, MannWhitneyMatchesScipy) {
  // scipy.stats.mannwhitneyu(x, y, method="exact"): U = 2, p = 0.017316017316017316 (= 8/462).
  const auto e = bench::mann_whitney_u({1.1, 2.3, 0.7, 4.5, 3.2}, {5.1, 6.0, 2.9, 7.4, 5.5, 8.8});
  EXPECT_TRUE(e.exact);
  EXPECT_DOUBLE_EQ(e.u, 2.0);
  EXPECT_NEAR(e.p, 0.017316017316017316, 1e-14);
  // Ties and failures (+inf, ranked worst, 1e300 in scipy): the exact permutation p-value,
  // scipy.stats.permutation_test(U, permutation_type="independent", n_resamples=inf) = 0.26406926406926406.
  const double inf = std::numeric_limits<double>::infinity();
  const auto t = bench::mann_whitney_u({1, 2, 2, 3, inf}, {2, 3, 3, 4, inf, inf});
  EXPECT_TRUE(t.exact);
  EXPECT_DOUBLE_EQ(t.u, 8.0);
  EXPECT_NEAR(t.p, 0.26406926406926406, 1e-12);
  // 25 vs 27 values with ties: normal approximation, tie and continuity corrections,
  // scipy.stats.mannwhitneyu(a, b, method="asymptotic"): U = 183, p = 0.004717415044961979.
  const std::vector<double> a = {0.0, 0.3, -0.3, -0.9, -0.5, -1.0, 0.1, 1.3, -0.5, -0.6, 0.5, 0.4, 0.1,
                                 -0.9, -0.0, 0.7, -1.3, -0.5, -1.9, -1.3, -1.8, -0.2, -1.3, 0.3, 0.2};
  const std::vector<double> b = {0.4, -1.9, 0.1, 0.6, 0.7, -0.9, 0.1, -0.4, -0.2, 1.7, -0.2, 0.6, 1.5, 0.0,
                                 0.5, 0.7, 0.7, -0.6, 0.7, 2.0, -0.9, 1.5, 0.7, -0.0, 2.6, 1.4, -0.6};
  const auto z = bench::mann_whitney_u(a, b);
  EXPECT_FALSE(z.exact);
  EXPECT_DOUBLE_EQ(z.u, 183.0);
  EXPECT_NEAR(z.p, 0.004717415044961979, 1e-12);
}

// Hand-derived: Holm multiplies the k-th smallest of m p-values by (m - k + 1), then makes the
// sequence monotone: sorted 0.005, 0.01, 0.03, 0.04 -> 0.02, 0.03, 0.06, max(0.04, 0.06).
TEST(BenchStatistics, HolmAndA12ByHand) {
  const auto adj = bench::holm_adjust({0.01, 0.04, 0.03, 0.005});
  ASSERT_EQ(adj.size(), 4u);
  EXPECT_DOUBLE_EQ(adj[0], 0.03);
  EXPECT_DOUBLE_EQ(adj[1], 0.06);
  EXPECT_DOUBLE_EQ(adj[2], 0.06);
  EXPECT_DOUBLE_EQ(adj[3], 0.02);
  EXPECT_DOUBLE_EQ(bench::holm_adjust({0.5, 0.9})[1], 1.0);
  // A12 of lower-is-better x = {1, 2}, y = {2, 3}: pairs (1,2) (1,3) (2,3) won, (2,2) tied: 3.5/4.
  EXPECT_DOUBLE_EQ(bench::vargha_delaney_a12({1, 2}, {2, 3}), 0.875);
  // Values within 1e-6 of the first of their run are ties; failures stay failures.
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<double> all = {1.0, 1.0000005, 1.000002, 5.0, inf};
  const auto t = bench::tie_within({1.0000005, 1.000002, inf}, all, 1e-6);
  EXPECT_EQ(t[0], 1.0);
  EXPECT_EQ(t[1], 1.000002);
  EXPECT_TRUE(std::isinf(t[2]));
}

// COCO's ERT by hand: runs reaching the target at 100 and 300 evaluations and one of 1000
// evaluations that never does: (100 + 1000 + 300) / 2 successes = 700.
TEST(BenchStatistics, ExpectedRunningTimeByHand) {
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_DOUBLE_EQ(bench::expected_running_time({100, inf, 300}, {1000, 1000, 1000}), 700.0);
  EXPECT_TRUE(std::isinf(bench::expected_running_time({inf, inf}, {10, 10})));
  // Every run reaching it at 50: every resample's ERT is 50.
  const auto b = bench::bootstrap_ert({50, 50, 50}, {80, 90, 100});
  EXPECT_DOUBLE_EQ(b.lo, 50.0);
  EXPECT_DOUBLE_EQ(b.hi, 50.0);
  // The interval lies within the range that resamples can give: [100 (all successes), inf).
  const auto c = bench::bootstrap_ert({100, inf, 300, 200}, {1000, 1000, 1000, 1000});
  EXPECT_GE(c.lo, 100.0);
  EXPECT_LE(c.lo, bench::expected_running_time({100, inf, 300, 200}, {1000, 1000, 1000, 1000}));
  EXPECT_GT(c.hi, bench::expected_running_time({100, inf, 300, 200}, {1000, 1000, 1000, 1000}));
}

// improvements.csv has one row per history entry of every record, in the record's own numbers.
TEST(BenchExports, ImprovementsCsvIsEveryHistoryEntry) {
  const fs::path& dir = reference_dir();
  const auto rows = csv_rows(dir / "improvements.csv", false);
  size_t expected = 0;
  std::map<std::string, json> by_key;
  for (const auto& l : lines_of(slurp(dir / "runs.jsonl"))) {
    const json r = json::parse(l);
    expected += r.at("history").size();
    by_key[r.at("cell").get<std::string>() + "#" + std::to_string(r.at("seed").get<long>())] = r;
  }
  ASSERT_EQ(rows.size(), expected);
  ASSERT_GT(expected, 8u);
  std::map<std::string, size_t> seen;
  for (const auto& row : rows) {
    const std::string key = row.at("cell") + "#" + row.at("seed");
    ASSERT_TRUE(by_key.count(key)) << key;
    const json& r = by_key[key];
    const json& h = r.at("history").at(seen[key]++);
    EXPECT_EQ(std::stod(row.at("evaluation")), h.at(0).get<double>());
    EXPECT_EQ(std::stod(row.at("best_f")), h.at(1).get<double>());  // exact round-trip text
    EXPECT_EQ(row.at("feasible"), h.at(1).get<double>() < 1e6 ? "true" : "false");
    EXPECT_EQ(row.at("verified"), r.at("success").get<bool>() ? "true" : "false");
    EXPECT_EQ(row.at("optimizer"), r.at("optimizer_label").get<std::string>());
  }
}

namespace {

/// mass_spring_1dof with one [[reference]] entry for RE/F1: the published F1 gains with their
/// value as the exact analysis gives it here, times `factor` (1 = the true value).
fs::path problem_with_reference(const std::string& name, double factor) {
  const Problem p = load_problem("mass_spring_1dof");
  std::shared_ptr<const Controller> re(controller_registry().create("RE"));
  const Loop loop(p.plant, re, p.delay);
  std::vector<double> g;
  for (const auto& d : p.published)
    if (d.controller == "RE" && d.label == "F1") g = d.gains;
  EXPECT_EQ(g.size(), 2u);
  // The value as the bench's exact verification of an F1 cell gives it (references.hpp).
  bench::DesignText text;
  text.values["formulation"] = "F1";
  const DesignSpec spec = bench::make_design_spec(p, loop, text);
  std::string why;
  const double h = bench::verified_value(p, loop, spec, Eigen::Map<Eigen::VectorXd>(g.data(), 2), why);
  EXPECT_EQ(why, "");
  std::string original = slurp(p.source_path);
  original = original.substr(0, original.find("\n[[reference]]"));  // the file's own entries left out
  const fs::path file = temp_root() / (name + ".toml");
  std::ofstream(file) << original << "\n[[reference]]\ncontroller = \"RE\"\nformulation = \"F1\"\nvalue = "
                      << bench::exact_number_text(h * factor) << "\ngains = [" << bench::exact_number_text(g[0]) << ", "
                      << bench::exact_number_text(g[1]) << "]\nprovenance = \"the published F1 design (test)\"\n";
  return file;
}

/// IOHprofiler's documented data format (IOHanalyzer's "Data Format" page; read_index_file__IOH
/// and read_dat in IOHanalyzer's R/readFiles.R), checked rule by rule for minimisation data in the
/// two-column raw-data format. Each function returns "" or the first rule broken.
namespace ioh {

struct Run {
  long instance = 0, evaluations = 0;
  double final_f = 0;
};
struct Entry {
  std::map<std::string, std::string> keys;  ///< first line: key = value (quotes stripped)
  std::string comment, datafile;
  std::vector<Run> runs;
};
struct Block {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
};

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}
std::vector<std::string> split(const std::string& s, char c) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream ss(s);
  while (std::getline(ss, item, c)) out.push_back(item);
  return out;
}
bool whole(const std::string& s, long& v) {
  if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos) return false;
  v = std::stol(s);
  return true;
}
bool number(const std::string& s, double& v) {
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size() && std::isfinite(v);
}

/// A meta-data file: groups of three lines (key = value pairs with the mandatory funcId, DIM and
/// algId; a comment line starting with %; the data file's relative path and per run
/// instance:evaluations|final best-so-far f(x)).
std::string parse_info(const std::string& text, std::vector<Entry>& out) {
  const auto lines = lines_of(text);
  if (lines.empty() || lines.size() % 3 != 0) return "not groups of three lines";
  for (size_t i = 0; i < lines.size(); i += 3) {
    Entry e;
    for (const std::string& pair : split(lines[i], ',')) {
      const size_t eq = pair.find('=');
      if (eq == std::string::npos) return "a key without '=': " + pair;
      std::string v = trim(pair.substr(eq + 1));
      v.erase(std::remove(v.begin(), v.end(), '\''), v.end());
      e.keys[trim(pair.substr(0, eq))] = v;
    }
    for (const char* k : {"funcId", "DIM", "algId"})
      if (!e.keys.count(k)) return std::string("missing the mandatory key ") + k;
    long dim = 0;
    if (!whole(e.keys["DIM"], dim) || dim < 1) return "DIM is not an integer >= 1";
    if (lines[i + 1].empty() || lines[i + 1][0] != '%') return "the second line does not start with %";
    e.comment = lines[i + 1];
    const auto rec = split(lines[i + 2], ',');
    if (rec.size() < 2) return "no run on the third line";
    e.datafile = trim(rec[0]);
    for (size_t k = 1; k < rec.size(); ++k) {
      const std::string item = trim(rec[k]);
      const size_t colon = item.find(':'), bar = item.find('|');
      Run r;
      if (colon == std::string::npos || bar == std::string::npos || bar < colon ||
          !whole(item.substr(0, colon), r.instance) || !whole(item.substr(colon + 1, bar - colon - 1), r.evaluations) ||
          !number(item.substr(bar + 1), r.final_f) || r.evaluations < 1)
        return "not instance:evaluations|f: " + item;
      e.runs.push_back(r);
    }
    out.push_back(e);
  }
  return "";
}

/// A two-column raw-data file: blocks starting with the separation line "function evaluation"
/// "best-so-far f(x)" (double quotes), data lines of two fields separated by one space,
/// evaluations >= 1 increasing, best-so-far never worse (minimisation).
std::string parse_dat(const std::string& text, std::vector<Block>& out) {
  const std::string separation = "\"function evaluation\" \"best-so-far f(x)\"";
  for (const std::string& line : lines_of(text)) {
    if (line.rfind("\"function evaluation\"", 0) == 0) {
      if (line != separation) return "separation line: " + line;
      out.push_back(Block{{"function evaluation", "best-so-far f(x)"}, {}});
      continue;
    }
    if (out.empty()) return "data before the first separation line: " + line;
    if (line.find('\t') != std::string::npos || line.find("  ") != std::string::npos) return "not one space: " + line;
    const auto f = split(line, ' ');
    long e = 0;
    double v = 0;
    if (f.size() != 2 || !whole(f[0], e) || e < 1 || !number(f[1], v)) return "not 'evaluation value': " + line;
    Block& b = out.back();
    if (!b.rows.empty()) {
      double before = 0;
      number(b.rows.back()[1], before);
      if (e <= std::stol(b.rows.back()[0])) return "evaluations do not increase: " + line;
      if (v > before) return "best-so-far got worse: " + line;
    }
    b.rows.push_back(f);
  }
  for (const Block& b : out)
    if (b.rows.empty()) return "a run without data lines";
  return "";
}

/// An .info file named IOHprofiler_f<id>[_<name>].info and the data files it names
/// (IOHprofiler_f<id>_DIM<dim>.dat, one block per run, each ending at the run's evaluations with
/// its final best-so-far value).
std::string check_info_file(const fs::path& info, std::vector<Entry>& entries, std::vector<std::vector<Block>>& blocks) {
  const std::string name = info.filename().string();
  if (name.rfind("IOHprofiler_f", 0) != 0 || info.extension() != ".info") return "file name " + name;
  const std::string id = name.substr(13, name.find_first_of("_.", 13) - 13);
  if (!fs::exists(info)) return "no file " + info.string();
  if (std::string e = parse_info(slurp(info), entries); !e.empty()) return e;
  for (const Entry& en : entries) {
    if (en.keys.at("funcId") != id) return "funcId " + en.keys.at("funcId") + " in " + name;
    const fs::path dat = info.parent_path() / en.datafile;
    if (dat.filename() != "IOHprofiler_f" + id + "_DIM" + en.keys.at("DIM") + ".dat") return "data file " + en.datafile;
    if (!fs::exists(dat)) return "no data file " + dat.string();
    std::vector<Block> b;
    if (std::string e = parse_dat(slurp(dat), b); !e.empty()) return e;
    if (b.size() != en.runs.size()) return "runs in the .info and the .dat differ";
    for (size_t k = 0; k < b.size(); ++k) {
      double last = 0;
      number(b[k].rows.back()[1], last);
      if (std::stol(b[k].rows.back()[0]) != en.runs[k].evaluations) return "maxRT differs from the last line";
      if (last != en.runs[k].final_f) return "final f(x) differs from the last line";
    }
    blocks.push_back(std::move(b));
  }
  return "";
}

}  // namespace ioh

fs::path report_suite(const std::string& name, const fs::path& problem) {
  const fs::path p = temp_root() / (name + "-suite.toml");
  std::ofstream(p) << "name = \"" << name << "\"\nseeds = [1, 2, 3, 4, 5]\n[budget]\nevaluations = 150\n"
                   << "[[cells]]\nproblem = \"" << problem.string() << "\"\ncontroller = \"RE\"\nformulations = [\"F1\", \"F2\"]\n"
                   << "optimizers = [\"ga\", \"pso\", \"de\"]\n";
  return p;
}

}  // namespace

// The issue's report: 2 cells x 3 optimizers x 5 seeds give summary.md (success with its interval,
// ERT per target, the pairwise tests), ecdf.svg, profiles.svg, one fixed-budget picture per cell,
// improvements.csv and an IOHprofiler folder, each consistent with runs.jsonl; F1 has a fixed
// reference (re-verified), F2 none (said so).
TEST(BenchReport, TwoCellsThreeOptimizersFiveSeeds) {
  const fs::path problem = problem_with_reference("msd_ref", 1.0);
  const fs::path d = temp_root() / "report";
  fs::remove_all(d);
  const Result r = run("bench " + report_suite("report", problem).string() + " --jobs 2 --out " + d.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("3 of 6 suite cells have no [[reference]] value"), std::string::npos) << r.err;
  const auto recs = records(d);
  ASSERT_EQ(recs.size(), 30u);
  for (const auto& line : lines_of(slurp(d / "runs.jsonl"))) {
    const json j = json::parse(line);
    for (const char* k : {"config_hash", "receptune_version", "git_commit", "cpu_seconds"}) EXPECT_TRUE(j.contains(k)) << k;
  }
  const std::string md = slurp(d / "summary.md");
  EXPECT_NE(md.find("Reference value"), std::string::npos);
  EXPECT_NE(md.find("msd_ref.toml [[reference]] #1 (RE F1)"), std::string::npos);
  EXPECT_NE(md.find("**No reference value for this cell**"), std::string::npos);
  EXPECT_NE(md.find("| optimizer | success [Wilson 95%] |"), std::string::npos);
  EXPECT_NE(md.find("| optimizer | delta 1e-1 | delta 1e-2 | delta 1e-3 | delta 1e-4 | delta 1e-5 |"), std::string::npos);
  EXPECT_NE(md.find("| A | B | U | p | p (Holm) | A12 | verdict |"), std::string::npos);
  for (const char* f : {"summary.csv", "ecdf.svg", "profiles.svg", "improvements.csv",
                        "fixed-budget-msd_ref-RE-F1.svg", "fixed-budget-msd_ref-RE-F2.svg"})
    EXPECT_NE(slurp(d / f).size(), 0u) << f;
  EXPECT_NE(slurp(d / "profiles.svg").find("performance profile"), std::string::npos);
  EXPECT_NE(slurp(d / "profiles.svg").find("data profile"), std::string::npos);

  // Targets from the records alone: F1 h-type, absolute deltas 1e-1 .. 1e-5 from the reference;
  // F2 from the best feasible search value of the cell.
  std::map<std::string, double> ref = {{"F1", 0}, {"F2", INFINITY}};
  for (const auto& e : load_problem(problem.string()).references) ref["F1"] = e.value;
  for (const auto& [k, j] : recs)
    if (j.at("formulation") == "F2")
      for (const auto& e : j.at("history"))
        if (e[1].get<double>() < 1e6) ref["F2"] = std::min(ref["F2"], e[1].get<double>());
  std::map<std::string, std::pair<long, long>> pairs;  // optimizer -> (reached, all) (run, target) pairs
  for (const auto& [k, j] : recs) {
    for (double delta : {1e-1, 1e-2, 1e-3, 1e-4, 1e-5}) {
      const double level = ref[j.at("formulation").get<std::string>()] + delta;
      bool hit = false;
      if (j.at("success").get<bool>())
        for (const auto& e : j.at("history")) hit = hit || (e[1].get<double>() < 1e6 && e[1].get<double>() <= level);
      pairs[j.at("optimizer_label")].first += hit ? 1 : 0;
      pairs[j.at("optimizer_label")].second += 1;
    }
  }
  // The pooled ECDF ends at the fraction of (run, target) pairs reached.
  std::map<std::string, double> last;
  for (const auto& l : lines_of(slurp(d / "ecdf.csv"))) {
    if (l.rfind("all,", 0) != 0) continue;
    std::stringstream ss(l);
    std::string scope, opt, e, frac;
    std::getline(ss, scope, ',');
    std::getline(ss, opt, ',');
    std::getline(ss, e, ',');
    std::getline(ss, frac, ',');
    last[opt] = std::stod(frac);
  }
  ASSERT_EQ(last.size(), 3u);
  for (const auto& [opt, p] : pairs)
    EXPECT_NEAR(last[opt], static_cast<double>(p.first) / static_cast<double>(p.second), 1e-15) << opt;
  // summary.csv: success counts and its Wilson interval for every row.
  for (const auto& row : csv_rows(d / "summary.csv", false)) {
    const long n = std::stol(row.at("runs")), k = std::stol(row.at("successes"));
    EXPECT_EQ(n, 5);
    const bench::Interval ci = bench::wilson_interval(k, n);
    EXPECT_NEAR(std::stod(row.at("success_ci_low")), ci.lo, 1e-6);
    EXPECT_NEAR(std::stod(row.at("success_ci_high")), ci.hi, 1e-6);
    EXPECT_EQ(row.at("reference_source") != "best of this bench", row.at("formulation") == "F1");
  }

  // IOHprofiler: per optimizer one .info per cell in the documented format, naming its .dat, whose
  // blocks are the records' histories (+ a last line at the final evaluation).
  for (const char* opt : {"ga", "pso", "de"}) {
    for (const auto& [fid, form] : std::vector<std::pair<int, std::string>>{{1, "F1"}, {2, "F2"}}) {
      const fs::path info = d / "iohprofiler" / opt / ("IOHprofiler_f" + std::to_string(fid) + "_msd_ref_RE_" + form + ".info");
      std::vector<ioh::Entry> entries;
      std::vector<std::vector<ioh::Block>> blocks;
      ASSERT_EQ(ioh::check_info_file(info, entries, blocks), "") << info;
      ASSERT_EQ(entries.size(), 1u);
      EXPECT_EQ(entries[0].keys.at("algId"), opt);
      EXPECT_EQ(entries[0].keys.at("DIM"), "2");
      EXPECT_EQ(entries[0].keys.at("maximization"), "F");
      ASSERT_EQ(entries[0].runs.size(), 5u);
      // The comment line lists the seeds in the order of the blocks.
      std::istringstream seeds(entries[0].comment.substr(entries[0].comment.find("; seeds ") + 8));
      for (size_t k = 0; k < 5; ++k) {
        long seed = 0;
        seeds >> seed;
        const json& rec = recs.at("msd_ref/RE/" + form + "/" + opt + "#" + std::to_string(seed));
        const json& h = rec.at("history");
        const ioh::Block& blk = blocks[0][k];
        const long evals = rec.at("evaluations");
        const bool extra = h.back().at(0).get<long>() < evals;
        ASSERT_EQ(blk.rows.size(), h.size() + (extra ? 1 : 0)) << seed;
        for (size_t i = 0; i < h.size(); ++i) {
          EXPECT_EQ(std::stol(blk.rows[i][0]), h[i].at(0).get<long>());
          EXPECT_EQ(std::stod(blk.rows[i][1]), h[i].at(1).get<double>());
        }
        EXPECT_EQ(entries[0].runs[k].evaluations, evals);
        EXPECT_EQ(entries[0].runs[k].final_f, h.back().at(1).get<double>());
      }
    }
  }
}

// The IOHprofiler validator of these tests (ioh::check_info_file: IOHanalyzer's documented
// meta-data and two-column raw-data rules) accepts a file pair written by hand in the documented
// layout and refuses each rule broken once, so the export's check above can fail.
TEST(BenchReport, IohprofilerExportFollowsTheDocumentedFormat) {
  const fs::path dir = temp_root() / "ioh-doc";
  auto write = [&](const std::string& info, const std::string& dat) {
    fs::remove_all(dir);
    fs::create_directories(dir / "data_f3");
    std::ofstream(dir / "IOHprofiler_f3_sphere.info") << info;
    std::ofstream(dir / "data_f3" / "IOHprofiler_f3_DIM4.dat") << dat;
    std::vector<ioh::Entry> e;
    std::vector<std::vector<ioh::Block>> b;
    return ioh::check_info_file(dir / "IOHprofiler_f3_sphere.info", e, b);
  };
  const std::string head = "suite = 'demo', funcId = 3, DIM = 4, maximization = F, algId = '(1+1) ES'\n% a comment\n";
  const std::string info = head + "data_f3/IOHprofiler_f3_DIM4.dat, 1:40|2.5e-01, 1:12|3\n";
  const std::string dat = "\"function evaluation\" \"best-so-far f(x)\"\n1 +9.0e+00\n7 +4.0e+00\n40 +2.5e-01\n"
                          "\"function evaluation\" \"best-so-far f(x)\"\n1 5\n3 3\n12 3\n";
  EXPECT_EQ(write(info, dat), "");
  EXPECT_NE(write("suite = 'demo', funcId = 3, DIM = 4\n% c\ndata_f3/IOHprofiler_f3_DIM4.dat, 1:40|2.5e-01, 1:12|3\n", dat),
            "") << "algId is mandatory";
  EXPECT_NE(write(head, dat), "") << "three lines per dimension";
  EXPECT_NE(write(head + "data_f3/IOHprofiler_f3_DIM4.dat, 1:41|2.5e-01, 1:12|3\n", dat), "") << "maxRT = last line";
  EXPECT_NE(write(head + "data_f3/IOHprofiler_f3_DIM4.dat, 1:40|2.5e-01\n", dat), "") << "one entry per run";
  EXPECT_NE(write(info, "'function evaluation' 'best-so-far f(x)'\n1 9\n40 0.25\n\"function evaluation\" "
                        "\"best-so-far f(x)\"\n1 5\n12 3\n"), "") << "double quotes in the separation line";
  EXPECT_NE(write(info, "\"function evaluation\" \"best-so-far f(x)\"\n1\t9\n40 0.25\n\"function evaluation\" "
                        "\"best-so-far f(x)\"\n1 5\n12 3\n"), "") << "one separator";
  EXPECT_NE(write(info, "\"function evaluation\" \"best-so-far f(x)\"\n1 9\n40 9.5\n\"function evaluation\" "
                        "\"best-so-far f(x)\"\n1 5\n12 3\n"), "") << "best-so-far never worsens (minimisation)";
  EXPECT_NE(write(info, "\"function evaluation\" \"best-so-far f(x)\"\n7 9\n7 0.25\n\"function evaluation\" "
                        "\"best-so-far f(x)\"\n1 5\n12 3\n"), "") << "evaluations increase";
  fs::remove_all(dir);
}

// A [[reference]] whose value the exact analysis does not give (1e-3 relative off) stops the bench
// before any run, with one line naming the entry.
TEST(BenchReport, ReferenceTheAnalysisDoesNotConfirmIsRefused) {
  const fs::path problem = problem_with_reference("msd_badref", 1.001);
  const fs::path d = temp_root() / "badref";
  fs::remove_all(d);
  const Result r = run("bench " + report_suite("badref", problem).string() + " --out " + d.string());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("msd_badref.toml [[reference]] #1 (RE F1): value = "), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d / "runs.jsonl"));
}

// [[reference]] entries are checked by the problem loader: unknown keys, missing fields, wrong
// gain counts, an objective for F1, none for F5, and two entries for one cell are refused.
TEST(BenchReport, MalformedReferenceEntriesAreRefused) {
  std::string original = slurp(load_problem("mass_spring_1dof").source_path);
  const std::string head = original.substr(0, original.find("\n[[reference]]")) + "\n[[reference]]\n";
  const std::string ok = "controller = \"RE\"\nformulation = \"F1\"\nvalue = 0\ngains = [-2, -6]\nprovenance = \"x\"\n";
  EXPECT_EQ(parse_problem(head + ok, "p.toml").references.size(), 1u);
  const std::vector<std::pair<std::string, std::string>> bad = {
      {ok + "budget = 5\n", "[[reference]] #1: unknown key 'budget'"},
      {"controller = \"RE\"\nformulation = \"F1\"\ngains = [-2, -6]\nprovenance = \"x\"\n", "missing value"},
      {"controller = \"RE\"\nformulation = \"F1\"\nvalue = 0\ngains = [-2]\nprovenance = \"x\"\n",
       "gains has 1 entries, expected 2"},
      {"controller = \"RE\"\nformulation = \"F1\"\nvalue = 0\ngains = [-2, -6]\n", "missing provenance"},
      {ok + "objective = \"iae\"\n", "objective is not used by F1"},
      {"controller = \"RE\"\nformulation = \"F5\"\nvalue = 0\ngains = [-2, -6]\nprovenance = \"x\"\n",
       "missing objective"},
      {"controller = \"RE\"\nformulation = \"F7\"\nvalue = 0\ngains = [-2, -6]\nprovenance = \"x\"\n",
       "formulation = \"F7\" is unknown"},
      {ok + "\n[[reference]]\n" + ok, "is the same cell as [[reference]] #1"},
  };
  for (const auto& [text, want] : bad) {
    try {
      parse_problem(head + text, "p.toml");
      ADD_FAILURE() << "accepted: " << text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
    }
  }
}

// restarts = "until-budget": a local optimizer that converges early is restarted with fresh seeds
// until the budget is spent; its first run is the "none" run (same seed), so its best is never
// worse; the policy is part of the configuration (hash) and recorded.
TEST(BenchReport, RestartsUntilBudgetSpendTheBudget) {
  auto suite = [&](const std::string& policy) {
    const fs::path p = temp_root() / ("restarts-" + policy + ".toml");
    std::ofstream(p) << "name = \"restarts\"\nseeds = [1]\nrestarts = \"" << policy
                     << "\"\n[budget]\nevaluations = 3000\n[optimizers]\nnl = { optimizer = \"nlopt\", options = "
                        "{ algorithm = \"LN_COBYLA\", restarts = 0 } }\n[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = "
                        "\"RE\"\nformulation = \"F1\"\noptimizer = \"nl\"\n";
    return p;
  };
  std::map<std::string, json> rec;
  for (const std::string policy : {"none", "until-budget"}) {
    const fs::path d = temp_root() / ("restarts-out-" + policy);
    fs::remove_all(d);
    const Result r = run("bench " + suite(policy).string() + " --out " + d.string());
    ASSERT_EQ(r.code, 0) << r.err;
    rec[policy] = json::parse(lines_of(slurp(d / "runs.jsonl")).at(0));
    EXPECT_EQ(rec[policy].at("config").at("restarts"), policy);
    EXPECT_EQ(rec[policy].at("restart_policy"), policy);
  }
  const json& none = rec["none"];
  const json& until = rec["until-budget"];
  // COBYLA without NLopt's own multistart (restarts = 0) stops by its tolerance well inside 3000
  // evaluations on this 2-gain problem.
  ASSERT_LT(none.at("evaluations").get<long>(), 3000) << none.at("stop_reason");
  EXPECT_EQ(none.at("optimizer_restarts"), 0);
  EXPECT_GT(until.at("optimizer_restarts").get<long>(), 0);
  EXPECT_GT(until.at("evaluations").get<long>(), none.at("evaluations").get<long>());
  EXPECT_LE(until.at("evaluations").get<long>(), 3000);
  EXPECT_NE(until.at("config_hash"), none.at("config_hash"));
  // The gate's best over all runs: the restarted search's history starts as the single run's.
  const json& h0 = none.at("history");
  const json& h1 = until.at("history");
  ASSERT_GE(h1.size(), h0.size());
  for (size_t i = 0; i < h0.size(); ++i) EXPECT_EQ(h1[i], h0[i]) << i;
  EXPECT_LE(h1.back().at(1).get<double>(), h0.back().at(1).get<double>());
}

// Under restarts = "until-budget" the policy is the only restart rule: an optimizer's own
// `restarts` option (NLopt's and Ipopt's multi-start of local solvers, default -1 = while the
// budget lasts; pagmo's restarts after a convergence stop) is set to 0, so each optimizer run is
// one start and the policy draws the next; an explicit restarts other than 0 is refused (it would
// restart twice). Under "none" the optimizers keep their own rule.
TEST(BenchReport, RestartsUntilBudgetTurnOffTheOptimizersOwnRestarts) {
  for (const char* name : {"nlopt", "ipopt", "pagmo"}) {
    DesignSpec spec;
    spec.optimizer = name;
    spec.restarts = "until-budget";
    EXPECT_EQ(make_optimizer(spec)->options().at("restarts"), "0") << name;
    spec.restarts = "none";
    EXPECT_EQ(make_optimizer(spec)->options().at("restarts"), optimizer_registry().create(name)->options().at("restarts")) << name;
    spec.restarts = "until-budget";
    spec.optimizer_options = {{"restarts", "2"}};
    try {
      make_optimizer(spec);
      ADD_FAILURE() << name << ": restarts = 2 under until-budget was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("restarts = 2 with the restart policy 'until-budget'"), std::string::npos)
          << e.what();
    }
  }
  // End to end: NLopt COBYLA with its default options (its own multistart while the budget lasts).
  auto suite = [&](const std::string& policy, const std::string& options) {
    const fs::path p = temp_root() / ("own-restarts-" + policy + ".toml");
    std::ofstream(p) << "name = \"own\"\nseeds = [1]\nrestarts = \"" << policy
                     << "\"\n[budget]\nevaluations = 3000\n[optimizers]\nnl = { optimizer = \"nlopt\", options = { "
                     << options << " } }\n[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RE\"\n"
                     << "formulation = \"F1\"\noptimizer = \"nl\"\n";
    return p;
  };
  std::map<std::string, json> rec;
  for (const std::string policy : {"none", "until-budget"}) {
    const fs::path d = temp_root() / ("own-restarts-out-" + policy);
    fs::remove_all(d);
    const Result r = run("bench " + suite(policy, "algorithm = \"LN_COBYLA\"").string() + " --out " + d.string());
    ASSERT_EQ(r.code, 0) << r.err;
    rec[policy] = json::parse(lines_of(slurp(d / "runs.jsonl")).at(0));
  }
  const json& none = rec["none"];
  const json& until = rec["until-budget"];
  EXPECT_EQ(none.at("config").at("optimizer_options").at("restarts"), "-1");
  EXPECT_EQ(until.at("config").at("optimizer_options").at("restarts"), "0");
  EXPECT_EQ(until.at("optimizer_options").at("restarts"), "0") << "the options as run";
  // "none": NLopt restarted COBYLA itself (its stop reason counts the starts); "until-budget":
  // NLopt made one start per run and the policy made the restarts.
  const std::string own = none.at("stop_reason"), policy = until.at("stop_reason");
  EXPECT_NE(own.find(" starts"), std::string::npos) << own;
  EXPECT_EQ(none.at("optimizer_restarts"), 0);
  EXPECT_NE(policy.find(", 1 start"), std::string::npos) << policy;
  EXPECT_GT(until.at("optimizer_restarts").get<long>(), 0);
  // The same budget is spent either way (COBYLA converges in far fewer than 3000 evaluations).
  EXPECT_EQ(none.at("evaluations"), 3000);
  EXPECT_EQ(until.at("evaluations"), 3000);
  // A suite that sets the optimizer's own restarts under until-budget is refused before any run.
  const fs::path d = temp_root() / "own-restarts-refused";
  fs::remove_all(d);
  const Result r = run("bench " + suite("until-budget", "algorithm = \"LN_COBYLA\", restarts = 3").string() +
                       " --out " + d.string());
  EXPECT_NE(r.code, 0);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("restarts = 3 with the restart policy 'until-budget'"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d / "runs.jsonl"));
}
