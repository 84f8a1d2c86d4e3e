// The gate distrusts the optimizer (optimizer.hpp): a plugin optimizer built as a real .so
// (tests/plugins/hostile_optimizer.cpp) that passes an empty point, a point of the wrong size,
// NaN or inf coordinates, a batch with a point of the wrong size, ignores the stop, returns a
// best point outside the box or of the wrong size, or throws an int. Each must be a clean, named
// failure of that run (status optimizer_failed, the defect in the message, the budget kept, the
// gate's best point inside the box), never a crash; and a bench with such runs goes on with its
// other runs.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/plugin_loader.hpp>
#include <receptune/registry.hpp>

namespace receptune {
namespace {

namespace fs = std::filesystem;

const std::string kPlugin = std::string(RECEPTUNE_TEST_PLUGIN_DIR) + "/libhostile_optimizer.so";

/// min |x|^2 on [-1, 2]^2.
class Bowl : public Objective {
 public:
  int dimension() const override { return 2; }
  void bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    lower = Eigen::VectorXd::Constant(2, -1.0);
    upper = Eigen::VectorXd::Constant(2, 2.0);
  }
  void fitness(const Eigen::VectorXd& x, Fitness& out) override {
    ++calls;
    out.f = x.squaredNorm();
  }
  long calls = 0;
};

struct Case {
  std::string mode, expected;  ///< words the failure must contain
};

const std::vector<Case> kCases = {
    {"empty", "asked for a point with 0 coordinates"},
    {"wrong_size", "asked for a point with 5 coordinates; the problem has 2"},
    {"nan", "coordinate 1 is nan"},
    {"inf", "coordinate 1 is inf"},
    {"batch_wrong_size", "asked for a point with 3 coordinates"},
    {"ignores_stop", "ignored the gate's stop"},
    {"best_outside", "returned a best point outside the box"},
    {"best_wrong_size", "returned a best point with 4 coordinates"},
    {"throws_int", "threw a non-standard exception"},
};

TEST(HostileOptimizer, EveryBreachIsACleanNamedFailureOfTheRun) {
  load_plugin(kPlugin);
  for (const Case& c : kCases) {
    for (const long after : {0L, 3L}) {
      std::unique_ptr<Optimizer> opt = optimizer_registry().create("hostile");
      opt->set_option("mode", c.mode);
      opt->set_option("after", std::to_string(after));
      Bowl bowl;
      RunOptions ro;
      ro.budget = 200;
      Tracker gate(bowl, ro);
      const OptimizationResult r = run_optimizer(*opt, gate);
      const std::string where = c.mode + " after " + std::to_string(after) + ": " + r.stop_reason;
      EXPECT_EQ(r.status, RunStatus::optimizer_failed) << where;
      EXPECT_NE(r.stop_reason.find("optimizer hostile"), std::string::npos) << where;
      EXPECT_NE(r.stop_reason.find(c.expected), std::string::npos) << where;
      EXPECT_LE(bowl.calls, ro.budget) << where;
      EXPECT_EQ(bowl.calls, r.evaluations) << where;
      if (r.evaluations > 0) {
        // The gate's best is the result, never what the optimizer claimed.
        ASSERT_EQ(r.best.size(), 2) << where;
        EXPECT_TRUE((r.best.array() >= -1.0).all() && (r.best.array() <= 2.0).all()) << where;
      }
    }
  }
}

// A bench with every breach plus a well-behaved optimizer: it completes, with one record per run;
// each hostile run is a failed run naming its defect, the good one designs.
TEST(HostileOptimizer, ABenchGoesOnWithItsOtherRuns) {
  const fs::path dir = fs::temp_directory_path() / ("receptune_hostile_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream suite(dir / "suite.toml");
  suite << "name = \"hostile\"\nseeds = [1]\nplugins = [\"" << kPlugin << "\"]\n[budget]\nevaluations = 150\n[optimizers]\n";
  std::string names = "\"de\"";
  for (const Case& c : kCases) {
    suite << "h-" << c.mode << " = { optimizer = \"hostile\", options = { mode = \"" << c.mode << "\" } }\n";
    names += ", \"h-" + c.mode + "\"";
  }
  suite << "[[cells]]\nproblem = \"two_dof_colocated_tau5\"\ncontroller = \"PID\"\nformulation = \"F5-IAE\"\n"
        << "optimizers = [" << names << "]\n";
  suite.close();
  const std::string command = "'" + std::string(RECEPTUNE_BINARY) + "' bench '" + (dir / "suite.toml").string() +
                              "' --jobs 2 --quiet --out '" + (dir / "out").string() + "' >'" +
                              (dir / "log").string() + "' 2>&1";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status)) << "the bench process crashed";
  std::ifstream records(dir / "out" / "runs.jsonl");
  std::map<std::string, nlohmann::json> by_optimizer;
  for (std::string line; std::getline(records, line);) {
    if (line.empty()) continue;
    const nlohmann::json j = nlohmann::json::parse(line);
    by_optimizer[j.at("cell").get<std::string>()] = j;
  }
  ASSERT_EQ(by_optimizer.size(), kCases.size() + 1) << "one record per run";
  for (const auto& [cell, j] : by_optimizer) {
    if (cell.size() >= 3 && cell.substr(cell.size() - 3) == "/de") {
      EXPECT_TRUE(j.at("success").get<bool>()) << j.dump();
      continue;
    }
    EXPECT_FALSE(j.at("success").get<bool>()) << cell;
    EXPECT_EQ(j.value("status", ""), "optimizer_failed") << j.dump();
    EXPECT_NE(j.value("failure", "").find("optimizer hostile"), std::string::npos) << j.dump();
    EXPECT_LE(j.at("cost").at("evaluations").get<long>(), 150) << cell;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace receptune
