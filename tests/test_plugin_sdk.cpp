// Plugin SDK end to end (docs/plugins.md): the framework of THIS build tree is installed
// to a prefix, plugins/examples is configured and built against it as a separate CMake project
// (exactly as a user would), plus a small generated project of broken plugins; then the
// `receptune` tool and the in-process loader use them.
//
// The prefix and both plugin builds live in BUILD/test_plugin_sdk.work and are refreshed
// incrementally by every test process (ctest runs each TEST as its own process): the first
// process pays for the install and the two plugin builds (~30-60 s), the others ~1-2 s. A file
// lock serialises the processes, so `ctest -j` is safe.
#include <gtest/gtest.h>

#include <dlfcn.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include <receptune/controller.hpp>
#include <receptune/error.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/objective.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/plugin_loader.hpp>
#include <receptune/registry.hpp>

#include "test_support.hpp"

using namespace receptune;
namespace fs = std::filesystem;

namespace {

const std::string kProblem = std::string(RECEPTUNE_SOURCE_DIR) + "/benchmarks/problems/two_dof_colocated_tau5.toml";

std::string read_text(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

/// Writes only when the content changed, so the plugin builds stay incremental.
void write_if_changed(const fs::path& p, const std::string& text) {
  if (fs::exists(p) && read_text(p) == text) return;
  std::ofstream(p) << text;
}

std::string quote(const std::string& s) { return "'" + s + "'"; }

struct Result {
  int rc = -1;
  std::string out, err;
};

struct Sdk {
  fs::path work, prefix, examples, bad, runs;
  std::string cmake = "cmake", cxx;
  std::string setup_failure;  ///< non-empty when the install or a plugin build failed
  int lock_fd = -1;

  fs::path pidf() const { return examples / "libpidf.so"; }
  fs::path es() const { return examples / "libone_plus_one_es.so"; }

  /// Runs a shell command with RECEPTUNE_PLUGIN_PATH unset (unless the command sets it).
  Result sh(const std::string& command) const {
    static int counter = 0;
    const fs::path o = runs / ("out" + std::to_string(++counter)), e = runs / ("err" + std::to_string(counter));
    const std::string full = "unset RECEPTUNE_PLUGIN_PATH; " + command + " >" + quote(o) + " 2>" + quote(e);
    const int status = std::system(full.c_str());
    Result r;
    r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = read_text(o);
    r.err = read_text(e);
    return r;
  }
  /// `receptune ARGS` of this build tree.
  Result receptune(const std::string& args) const { return sh(quote(RECEPTUNE_BINARY) + " " + args); }
  std::string step(const std::string& what, const std::string& command) {
    Result r = sh(command);
    if (r.rc != 0) setup_failure = what + " failed (exit " + std::to_string(r.rc) + "):\n" + r.out + r.err;
    return r.out;
  }
};

Sdk* sdk = nullptr;

/// KEY:TYPE=VALUE lines of a CMakeCache.txt.
std::map<std::string, std::string> cmake_cache(const fs::path& file) {
  std::map<std::string, std::string> v;
  std::ifstream f(file);
  std::string line;
  while (std::getline(f, line)) {
    const auto colon = line.find(':'), eq = line.find('=');
    if (line.empty() || line[0] == '#' || line[0] == '/' || colon == std::string::npos || eq == std::string::npos || eq < colon)
      continue;
    v[line.substr(0, colon)] = line.substr(eq + 1);
  }
  return v;
}

const char* const kBadProject = R"(cmake_minimum_required(VERSION 3.20)
project(receptune_sdk_test_bad_plugins LANGUAGES CXX)
find_package(receptune REQUIRED)
receptune_add_plugin(bad_abi SOURCES bad_abi.cpp)
receptune_add_plugin(bad_version SOURCES bad_version.cpp)
receptune_add_plugin(clash SOURCES clash.cpp)
receptune_add_plugin(static_reg SOURCES static_reg.cpp)
)";
// The do-nothing optimizer of the refused test plugins below (never run: they are refused).
const std::string kDummyOptimizer = R"(#include <receptune/plugin.hpp>
#include <receptune/registry.hpp>
namespace {
class Dummy final : public receptune::Optimizer {
 public:
  std::string name() const override { return "sdk_test_dummy"; }
  std::string description() const override { return "test"; }
  void set_option(const std::string&, const std::string&) override {}
  std::map<std::string, std::string> options() const override { return {}; }
  receptune::OptimizationResult minimize(receptune::Tracker& t) override { return t.result("none"); }
};
}  // namespace
)";
// Uses the built-ins' static registration macro with a taken name: must be refused with a line,
// not abort in a static constructor; nothing stays registered.
const std::string kStaticReg = kDummyOptimizer + R"(RECEPTUNE_REGISTER_OPTIMIZER(Dummy, "pso", "clashes with the built-in pso, statically");
RECEPTUNE_REGISTER_OPTIMIZER(Dummy, "sdk_test_static_fresh", "a fresh name, statically");
RECEPTUNE_PLUGIN(registrar) { (void)registrar; }
)";
// Hand-written entry points: a plugin of another ABI generation.
const char* const kBadAbi = R"(extern "C" int receptune_plugin_abi_version() { return 999; }
extern "C" const char* receptune_plugin_framework_version() { return RECEPTUNE_VERSION_STRING; }
extern "C" void receptune_plugin_register(void*) {}
)";
// Right ABI number, but stamped with another framework major.minor.
const char* const kBadVersion = R"(#include <receptune/plugin_loader.hpp>
extern "C" int receptune_plugin_abi_version() { return receptune::kPluginAbiVersion; }
extern "C" const char* receptune_plugin_framework_version() { return "99.0.0"; }
extern "C" void receptune_plugin_register(void*) {}
)";
// Registers a fresh name, then one taken by a built-in: the loader must refuse it and roll back.
const std::string kClash = kDummyOptimizer + R"(RECEPTUNE_PLUGIN(registrar) {
  registrar.add_optimizer<Dummy>("sdk_test_fresh", "registered before the clash");
  registrar.add_optimizer<Dummy>("pso", "clashes with the built-in pso");
}
)";

class PluginSdk : public ::testing::Test {
 public:
  static void SetUpTestSuite() {
    sdk = new Sdk();
    const fs::path build = fs::path(RECEPTUNE_BINARY).parent_path();
    sdk->work = build / "test_plugin_sdk.work";
    sdk->prefix = sdk->work / "prefix";
    sdk->examples = sdk->work / "examples";
    sdk->bad = sdk->work / "bad";
    fs::create_directories(sdk->bad / "src");
    sdk->lock_fd = ::open((sdk->work / "lock").c_str(), O_CREAT | O_RDWR, 0644);
    if (sdk->lock_fd >= 0) flock(sdk->lock_fd, LOCK_EX);  // held until the process ends
    sdk->runs = sdk->work / ("run-" + std::to_string(::getpid()));
    fs::remove_all(sdk->runs);
    fs::create_directories(sdk->runs);

    const auto cache = cmake_cache(build / "CMakeCache.txt");
    if (cache.count("CMAKE_COMMAND")) sdk->cmake = cache.at("CMAKE_COMMAND");
    if (cache.count("CMAKE_CXX_COMPILER")) sdk->cxx = cache.at("CMAKE_CXX_COMPILER");
    const std::string cmake = quote(sdk->cmake);

    sdk->step("install", cmake + " --install " + quote(build) + " --prefix " + quote(sdk->prefix));
    write_if_changed(sdk->bad / "src/CMakeLists.txt", kBadProject);
    write_if_changed(sdk->bad / "src/bad_abi.cpp", kBadAbi);
    write_if_changed(sdk->bad / "src/bad_version.cpp", kBadVersion);
    write_if_changed(sdk->bad / "src/clash.cpp", kClash);
    write_if_changed(sdk->bad / "src/static_reg.cpp", kStaticReg);
    struct Project {
      fs::path source, binary;
    };
    for (const Project& p : {Project{fs::path(RECEPTUNE_SOURCE_DIR) / "plugins/examples", sdk->examples},
                             Project{sdk->bad / "src", sdk->bad / "build"}}) {
      if (!sdk->setup_failure.empty()) break;
      std::string configure = cmake + " -S " + quote(p.source) + " -B " + quote(p.binary) +
                              " -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=" + quote(sdk->prefix);
      if (!sdk->cxx.empty() && !fs::exists(p.binary / "CMakeCache.txt")) configure += " -DCMAKE_CXX_COMPILER=" + quote(sdk->cxx);
      sdk->step("configure " + p.source.string(), configure);
      if (sdk->setup_failure.empty()) sdk->step("build " + p.source.string(), cmake + " --build " + quote(p.binary) + " -j2");
    }
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(sdk->runs, ec);
    if (sdk->lock_fd >= 0) ::close(sdk->lock_fd);
    delete sdk;
    sdk = nullptr;
  }
  void SetUp() override { ASSERT_TRUE(sdk->setup_failure.empty()) << sdk->setup_failure; }

  static fs::path bad(const std::string& name) { return sdk->bad / "build" / ("lib" + name + ".so"); }
  static std::string plugin(const fs::path& p) { return "--plugin " + quote(p); }
  /// `receptune analyze` of the reference problem as JSON.
  static nlohmann::json analyze(const std::string& plugins, const std::string& controller, const std::string& gains) {
    Result r = sdk->receptune(plugins + " analyze " + quote(kProblem) + " --controller " + controller + " --gains " + gains + " --json");
    EXPECT_EQ(r.rc, 0) << r.err;
    return r.rc == 0 ? nlohmann::json::parse(r.out) : nlohmann::json::object();
  }
  /// A refused plugin: exit code 2 and exactly one line "receptune: error: plugin '...': <why>".
  static void expect_refused(const std::string& plugins, const std::string& why) {
    Result r = sdk->receptune(plugins + " plugins");
    EXPECT_EQ(r.rc, 2) << r.out << r.err;
    EXPECT_EQ(r.err.rfind("receptune: error: plugin '", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(why), std::string::npos) << "expected '" << why << "' in: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
};

TEST_F(PluginSdk, InstalledPackageIsFoundByTheOutsideProject) {
  EXPECT_TRUE(fs::exists(sdk->prefix / "include/receptune/plugin.hpp"));
  EXPECT_TRUE(fs::exists(sdk->prefix / "include/receptune/controller.hpp"));
  EXPECT_TRUE(fs::exists(sdk->prefix / "bin/receptune"));
  bool library = false, config = false, version = false;
  for (const auto& e : fs::recursive_directory_iterator(sdk->prefix)) {
    const std::string f = e.path().filename().string();
    library |= f == "libreceptune.so";
    config |= f == "receptuneConfig.cmake";
    version |= f == "receptuneConfigVersion.cmake";
  }
  EXPECT_TRUE(library && config && version);
  // The bundled problems are installed, and the installed tool finds them there by name first
  // (not in this source tree), so it works where the sources are gone.
  EXPECT_TRUE(fs::exists(sdk->prefix / "share/receptune/problems/mass_spring_1dof.toml"));
  EXPECT_TRUE(fs::exists(sdk->prefix / "share/receptune/problems/mass_spring_1dof_frf.csv"));
  EXPECT_TRUE(fs::exists(sdk->prefix / "share/receptune/suites/quick.toml"));
  {
    const Result p = sdk->sh(quote(sdk->prefix / "bin/receptune") + " problems --json");
    ASSERT_EQ(p.rc, 0) << p.err;
    const auto j = nlohmann::json::parse(p.out);
    const std::string installed = fs::canonical(sdk->prefix / "share/receptune/problems").string();
    ASSERT_FALSE(j.at("search_path").empty());
    EXPECT_EQ(j.at("search_path")[0].get<std::string>(), installed);
    bool found = false;
    for (const auto& e : j.at("problems"))
      if (e.at("name") == "mass_spring_1dof_measured") {
        found = true;
        EXPECT_EQ(e.at("path").get<std::string>().rfind(installed, 0), 0u) << e.dump();
        EXPECT_FALSE(e.contains("error")) << e.dump();  // its CSV was installed beside it
      }
    EXPECT_TRUE(found);
  }
  // The example project found THIS prefix, not some other installed receptune.
  const auto cache = cmake_cache(sdk->examples / "CMakeCache.txt");
  ASSERT_TRUE(cache.count("receptune_DIR"));
  EXPECT_EQ(cache.at("receptune_DIR").rfind(sdk->prefix.string(), 0), 0u) << cache.at("receptune_DIR");
  // The installed tool runs from its own lib folder (install RPATH).
  Result r = sdk->sh(quote(sdk->prefix / "bin/receptune") + " " + plugin(sdk->pidf()) + " plugins");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("PIDF_example"), std::string::npos);
}

TEST_F(PluginSdk, PluginsCommandListsBothExamples) {
  Result r = sdk->receptune(plugin(sdk->pidf()) + " " + plugin(sdk->es()) + " plugins");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("  PIDF_example  PID with a first-order derivative filter"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  one_plus_one_es  (1+1)-ES"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[" + fs::canonical(sdk->pidf()).string() + "]"), std::string::npos) << r.out;
  // RECEPTUNE_PLUGIN_PATH: a folder loads every *.so in it; a second spelling of a loaded file is a no-op.
  r = sdk->sh("RECEPTUNE_PLUGIN_PATH=" + quote(sdk->examples) + " " + quote(RECEPTUNE_BINARY) + " " +
              plugin(sdk->examples / "." / "libpidf.so") + " plugins");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("  PIDF_example  "), std::string::npos);
  EXPECT_NE(r.out.find("  one_plus_one_es  "), std::string::npos);
}

TEST_F(PluginSdk, PidfWithATinyFilterHasThePidVerdictAndMs) {
  // The papers' F3 PID gains. kd s/(1 + Tf s) - kd s = -kd Tf s^2/(1 + Tf s): with Tf = 1e-6
  // the loop moves by ~kd Tf w^2 |lHb| ~ 1e-7 near the minimum distance (w = 0.56 rad/s), far
  // inside the 1e-3 asked; the time law (2 states, simulated) must reproduce the PID's IAE too.
  const nlohmann::json pid = analyze("", "PID", "0.5710,0.2829,0.4713");
  const nlohmann::json pidf = analyze(plugin(sdk->pidf()), "PIDF_example", "0.5710,0.2829,0.4713,1e-6");
  ASSERT_FALSE(pid.empty());
  ASSERT_FALSE(pidf.empty());
  EXPECT_TRUE(pid["stable"].get<bool>());
  EXPECT_EQ(pidf["stable"], pid["stable"]);
  EXPECT_EQ(pidf["encirclements_ccw"], pid["encirclements_ccw"]);
  EXPECT_EQ(pidf["roots_stable"], pid["roots_stable"]);
  EXPECT_NEAR(pidf["ms"].get<double>(), pid["ms"].get<double>(), 1e-3);
  EXPECT_NEAR(pidf["w_min_distance"].get<double>(), pid["w_min_distance"].get<double>(), 1e-3);
  EXPECT_NEAR(pidf["iae"].get<double>(), pid["iae"].get<double>(), 1e-3);
  EXPECT_NEAR(pidf["spectral_abscissa"].get<double>(), pid["spectral_abscissa"].get<double>(), 1e-3);
  // A real filter (Tf = 0.5 s) changes the loop: the plugin does use Tf.
  const nlohmann::json slow = analyze(plugin(sdk->pidf()), "PIDF_example", "0.5710,0.2829,0.4713,0.5");
  ASSERT_FALSE(slow.empty());
  EXPECT_GT(std::abs(slow["ms"].get<double>() - pid["ms"].get<double>()), 0.1);
  // Tf <= 0 is refused by the plugin's validate().
  Result r = sdk->receptune(plugin(sdk->pidf()) + " analyze " + quote(kProblem) + " --controller PIDF_example --gains 0.5,0.2,0.4,0");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("Tf must be > 0"), std::string::npos) << r.err;
}

// The non-linear PIDF structure on measured data: design's grid extends the data below the band
// as analyze does (plant held, controller exact), instead of failing outside the band.
TEST_F(PluginSdk, PidfDesignsOnMeasuredDataAsAnalyzeChecksIt) {
  Result r = sdk->receptune(plugin(sdk->pidf()) + " design mass_spring_1dof_measured --controller PIDF_example --optimizer de"
                            " --formulation F5 --objective tangency --budget 1500 --seed 1 --no-plots --json --out " +
                            quote(sdk->runs / "pidf_measured"));
  ASSERT_EQ(r.rc, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["success"].get<bool>());
  EXPECT_LE(j["ms"].get<double>(), 1.66 * (1 + 1e-6));
}

TEST_F(PluginSdk, DesignWithTheEsPluginIsVerifiedAndSeedDeterministic) {
  auto design = [](const std::string& plugins, const std::string& controller, const std::string& optimizer,
                   const std::string& seed, const std::string& out) {
    Result r = sdk->receptune(plugins + " design " + quote(kProblem) + " --controller " + controller + " --optimizer " +
                           optimizer + " --budget 1500 --seed " + seed + " --no-plots --json --out " + quote(sdk->runs / out));
    EXPECT_EQ(r.rc, 0) << r.err;
    return r.rc == 0 ? nlohmann::json::parse(r.out) : nlohmann::json::object();
  };
  const std::string es = plugin(sdk->es());
  const nlohmann::json a = design(es, "PID", "one_plus_one_es", "3", "a");
  const nlohmann::json b = design(es, "PID", "one_plus_one_es", "3", "b");
  ASSERT_FALSE(a.empty());
  ASSERT_FALSE(b.empty());
  EXPECT_TRUE(a["success"].get<bool>());
  EXPECT_TRUE(a["stable"].get<bool>());
  EXPECT_TRUE(a["roots_stable"].get<bool>());
  EXPECT_LE(a["ms"].get<double>(), 2.0 + 1e-9);
  EXPECT_LE(a["evaluations"].get<long>(), 1500);
  EXPECT_EQ(a["gains"], b["gains"]);  // same seed, same run
  EXPECT_EQ(a["evaluations"], b["evaluations"]);
  // F5-IAE: the ES must get within 2% of the built-in PSO under the same budget.
  const nlohmann::json pso = design("", "PID", "pso", "3", "pso");
  ASSERT_FALSE(pso.empty());
  EXPECT_LE(a["iae"].get<double>(), 1.02 * pso["iae"].get<double>()) << "pso " << pso["iae"] << ", es " << a["iae"];
  // Both plugins together: the non-linear PIDF structure designed by the plugin optimizer.
  const nlohmann::json f = design(es + " " + plugin(sdk->pidf()), "PIDF_example", "one_plus_one_es", "3", "pidf");
  ASSERT_FALSE(f.empty());
  EXPECT_TRUE(f["success"].get<bool>());
  EXPECT_LE(f["ms"].get<double>(), 2.0 + 1e-9);
  EXPECT_GT(f["gains"][3].get<double>(), 0.0);
}

TEST_F(PluginSdk, OneCellBench) {
  Result help = sdk->receptune("--help");
  if (help.out.find("\n  bench") == std::string::npos) GTEST_SKIP() << "`receptune bench` does not exist in this build yet";
  const fs::path suite = sdk->runs / "one_cell.toml";
  std::ofstream(suite) << "name = \"sdk_one_cell\"\nseeds = [1]\n[budget]\nevaluations = 400\n[[cells]]\n"
                       << "problem = \"" << kProblem << "\"\ncontroller = \"PID\"\nformulation = \"F5-IAE\"\n"
                       << "optimizer = \"one_plus_one_es\"\n";
  Result r = sdk->receptune(plugin(sdk->es()) + " bench " + quote(suite) + " --jobs 1 --out " + quote(sdk->runs / "bench"));
  ASSERT_EQ(r.rc, 0) << r.out << r.err;
  std::ifstream runs(sdk->runs / "bench/runs.jsonl");
  std::string line;
  int records = 0;
  while (std::getline(runs, line))
    if (!line.empty()) {
      ++records;
      ASSERT_TRUE(nlohmann::json::accept(line)) << line;
      const nlohmann::json j = nlohmann::json::parse(line);
      EXPECT_EQ(j.value("optimizer", ""), "one_plus_one_es") << line;
      EXPECT_TRUE(j.value("success", false)) << line;  // verified stable and Ms met
      EXPECT_LE(j.value("evaluations", 1L << 40), 400) << line;
    }
  EXPECT_EQ(records, 1);
  EXPECT_TRUE(fs::exists(sdk->runs / "bench/summary.md"));
}

// A suite may name the plugins it needs (paths relative to the suite file); no --plugin needed.
TEST_F(PluginSdk, SuiteNamesItsPlugins) {
  const fs::path suite = sdk->runs / "suite_with_plugins.toml";
  std::ofstream(suite) << "name = \"sdk_suite_plugins\"\nseeds = [2]\nplugins = [\"" << sdk->es().string()
                       << "\", \"" << sdk->pidf().string() << "\"]\n[budget]\nevaluations = 300\n[[cells]]\n"
                       << "problem = \"" << kProblem << "\"\ncontroller = \"PIDF_example\"\nformulation = \"F5-IAE\"\n"
                       << "optimizer = \"one_plus_one_es\"\n";
  Result r = sdk->receptune("bench " + quote(suite) + " --jobs 1 --out " + quote(sdk->runs / "bench_plugins"));
  ASSERT_EQ(r.rc, 0) << r.out << r.err;
  std::ifstream runs(sdk->runs / "bench_plugins/runs.jsonl");
  std::string line;
  ASSERT_TRUE(static_cast<bool>(std::getline(runs, line)));
  const nlohmann::json j = nlohmann::json::parse(line);
  EXPECT_EQ(j.value("controller", ""), "PIDF_example");
  EXPECT_EQ(j.value("optimizer", ""), "one_plus_one_es");
  // A suite naming a file that is not a plugin fails up front with one line.
  const fs::path bad_suite = sdk->runs / "suite_bad_plugin.toml";
  std::ofstream(bad_suite) << "seeds = [1]\nplugins = [\"" << suite.string() << "\"]\n[budget]\nevaluations = 10\n"
                           << "[[cells]]\nproblem = \"" << kProblem << "\"\ncontroller = \"PID\"\n"
                           << "formulation = \"F3\"\noptimizer = \"ga\"\n";
  Result b = sdk->receptune("bench " + quote(bad_suite) + " --out " + quote(sdk->runs / "bench_bad_plugin"));
  EXPECT_NE(b.rc, 0);
  EXPECT_NE(b.err.find("plugins"), std::string::npos) << b.err;
  EXPECT_FALSE(fs::exists(sdk->runs / "bench_bad_plugin/runs.jsonl"));
}

TEST_F(PluginSdk, BrokenPluginsAreRefusedWithOneLine) {
  expect_refused(plugin(bad("bad_abi")), "built for plugin ABI 999, this receptune has ABI " + std::to_string(kPluginAbiVersion));
  expect_refused(plugin(bad("bad_version")), "built against receptune 99.0.0");
  expect_refused(plugin(bad("clash")), "optimizer 'pso' is already registered (by built-in)");
  expect_refused(plugin(bad("static_reg")), "registers 'pso' with RECEPTUNE_REGISTER_CONTROLLER/OPTIMIZER");
  {
    const Result after = sdk->receptune(plugin(bad("static_reg")) + " plugins");
    EXPECT_EQ(after.rc, 2);  // refused again, and no crash at exit
    EXPECT_EQ(after.out.find("sdk_test_static_fresh"), std::string::npos);
  }
  // Another plugin's name: the same library under a second file name.
  const fs::path copy = sdk->runs / "libpidf_copy.so";
  fs::copy_file(sdk->pidf(), copy, fs::copy_options::overwrite_existing);
  expect_refused(plugin(sdk->pidf()) + " " + plugin(copy),
                 "controller 'PIDF_example' is already registered (by " + fs::canonical(sdk->pidf()).string() + ")");
  const fs::path text = sdk->runs / "notes.txt";
  std::ofstream(text) << "not a plugin\n";
  expect_refused(plugin(text), "not a shared library");
  // A shared library without the entry points: the libm this test itself runs with.
  void* libm = dlopen("libm.so.6", RTLD_LAZY | RTLD_NOLOAD);
  ASSERT_NE(libm, nullptr);
  Dl_info info{};
  ASSERT_NE(dladdr(dlsym(libm, "cos"), &info), 0);
  ASSERT_NE(std::string(info.dli_fname).find("libm"), std::string::npos) << info.dli_fname;
  expect_refused(plugin(info.dli_fname), "not a receptune plugin");
  expect_refused(plugin(sdk->runs / "missing.so"), "no such file");
  expect_refused(plugin(sdk->runs), "is a folder");
  expect_refused("--plugin ''", "");  // empty path: still one line, not a crash
}

TEST_F(PluginSdk, RefusedPluginLeavesNothingRegistered) {
  // In-process: the library this test links is the one the plugins were built against (same soname).
  ASSERT_TRUE(optimizer_registry().contains("pso"));
  try {
    load_plugin(bad("clash").string());
    ADD_FAILURE() << "the clashing plugin was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'pso' is already registered"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(optimizer_registry().contains("sdk_test_fresh"));
  EXPECT_TRUE(optimizer_registry().create("pso") != nullptr);  // the built-in is untouched
  EXPECT_THROW(load_plugin(bad("bad_abi").string()), Error);
  for (const std::string& p : loaded_plugins()) {
    EXPECT_NE(p, fs::canonical(bad("clash")).string());
    EXPECT_NE(p, fs::canonical(bad("bad_abi")).string());
  }
}

TEST_F(PluginSdk, PidfTimeLawRealisesItsTransfer) {
  load_plugin(sdk->pidf().string());
  const size_t loaded = loaded_plugins().size();
  load_plugin("libpidf.so", sdk->examples.string());  // same file, relative to a folder: no-op
  EXPECT_EQ(loaded_plugins().size(), loaded);
  EXPECT_EQ(std::count(loaded_plugins().begin(), loaded_plugins().end(), fs::canonical(sdk->pidf()).string()), 1);
  auto c = controller_registry().create("pidf_example");
  EXPECT_FALSE(c->linear_in_gains());
  ASSERT_EQ(c->parameter_count(2), 4);
  const Eigen::Vector4d theta(0.571, 0.2829, 0.4713, 0.37);
  EXPECT_EQ(c->integrators(theta), 1);
  EXPECT_THROW(c->validate(Eigen::Vector4d(1, 1, 1, -0.1)), Error);
  const MatrixPlantData d = testing_support::two_dof_test_plant();
  MatrixPlant plant(d);
  for (DerivativeOn on : {DerivativeOn::Measurement, DerivativeOn::Error}) {
    const ControllerStateSpace ss = c->time_law(plant, theta, SetpointWeights::derivative_on(on));
    ASSERT_EQ(ss.A.rows(), 2);
    EXPECT_FALSE(ss.uses_acceleration());
    for (cplx s : {cplx(0.0, 0.7), cplx(0.3, 2.5), cplx(-0.2, 0.05)}) {
      // u = [Cc (sI - A)^-1 Bz + Dz] z + [Cc (sI - A)^-1 Br + Dr + Dr1 s + Dr2 s^2] r,  z = [x; s x; s^2 x].
      const Eigen::MatrixXcd resolvent = (s * Eigen::Matrix2cd::Identity() - ss.A.cast<cplx>()).inverse();
      const Eigen::RowVectorXcd g = ss.C.cast<cplx>() * resolvent * ss.Bz.cast<cplx>() + ss.Dz.cast<cplx>();
      const Eigen::RowVectorXcd from_x = g.segment(0, 2) + s * g.segment(2, 2) + s * s * g.segment(4, 2);
      const cplx from_r = (ss.C.cast<cplx>() * resolvent * ss.Br.cast<cplx>())(0) + ss.Dr + ss.Dr1 * s + ss.Dr2 * s * s;
      const cplx q = theta[0] + theta[1] / s + theta[2] * s / (1.0 + theta[3] * s);  // the law of pidf.cpp's header
      const cplx cs = c->transfer(s, theta, 2)(0);
      EXPECT_LT(std::abs(cs + q), 1e-12);
      EXPECT_LT((from_x - cs * d.l.transpose().cast<cplx>()).norm(), 1e-12 * std::abs(q));
      const cplx expected_r = on == DerivativeOn::Error ? q : theta[0] + theta[1] / s;  // derivative on -y only
      EXPECT_LT(std::abs(from_r - expected_r), 1e-12 * std::abs(q));
    }
  }
}

/// f = |x - c|^2 on [-5, 5]^3, always feasible.
class Sphere : public Objective {
 public:
  int dimension() const override { return 3; }
  void bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    lower = Eigen::VectorXd::Constant(3, -5.0);
    upper = Eigen::VectorXd::Constant(3, 5.0);
  }
  void fitness(const Eigen::VectorXd& x, Fitness& out) override {
    out.f = (x - Eigen::Vector3d(1.0, -2.0, 0.5)).squaredNorm();
  }
};

TEST_F(PluginSdk, EsPluginGoesThroughTheTrackerAndConverges) {
  load_plugin(sdk->es().string());
  auto run = [](std::uint64_t seed) {
    auto opt = optimizer_registry().create("one_plus_one_es");
    opt->set_option("sigma0", "0.2");
    Sphere sphere;
    RunOptions ro;
    ro.budget = 3000;
    ro.seed = seed;
    Tracker tracker(sphere, ro);
    OptimizationResult r = run_optimizer(*opt, tracker);
    EXPECT_EQ(r.evaluations, tracker.evaluations());
    EXPECT_LE(r.evaluations, ro.budget);
    return r;
  };
  const OptimizationResult a = run(7), b = run(7), c = run(8);
  // (1+1)-ES with the 1/5th rule converges linearly on the sphere: from ~30 down to 1e-10 takes a
  // few hundred steps in 3-D, well inside the budget (it stops when sigma < sigma_min).
  EXPECT_LT(a.best_evaluation.fitness, 1e-10) << a.stop_reason;
  EXPECT_EQ(a.best, b.best);
  EXPECT_EQ(a.history, b.history);
  EXPECT_NE(a.history, c.history);
  auto opt = optimizer_registry().create("one_plus_one_es");
  EXPECT_THROW(opt->set_option("sigma0", "-1"), Error);
  EXPECT_THROW(opt->set_option("lambda", "3"), Error);
  EXPECT_EQ(opt->options().at("sigma_min"), "1e-09");
}

}  // namespace
