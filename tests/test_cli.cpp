// The command line as a user meets it: bad input gets one clear error line and a
// non-zero exit code, never a crash or a hang; good input gives the documented JSON keys.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

namespace {

struct Outcome {
  int code;
  std::string out, err;
};

/// The tool run with `args`, and with the environment variables `env` ("A=1 B=2") when given.
Outcome run_with_env(const std::string& env, const std::string& args) {
  // Each test runs in its own process (gtest_discover_tests) and ctest -j runs them in parallel:
  // the pid keeps their files apart.
  static int counter = 0;
  const std::string base =
      ::testing::TempDir() + "/receptune_cli_" + std::to_string(::getpid()) + "_" + std::to_string(counter++);
  const std::string cmd = "timeout 120 " + (env.empty() ? std::string() : "env " + env + " ") +
                          std::string(RECEPTUNE_BINARY) + " " + args + " > " + base + ".out 2> " + base + ".err";
  const int rc = std::system(cmd.c_str());
  auto slurp = [](const std::string& p) {
    std::ifstream f(p);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  };
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, slurp(base + ".out"), slurp(base + ".err")};
}

Outcome run(const std::string& args) { return run_with_env("", args); }

std::string write_problem(const std::string& name, const std::string& text) {
  const std::string p = ::testing::TempDir() + "/" + name + "_" + std::to_string(::getpid()) + ".toml";
  std::ofstream(p) << text;
  return p;
}

const char* kGood = R"(delay = 0.1
ms = 1.66
[plant]
type = "matrices"
M = [[1.0]]
C = [[0.01]]
K = [[5.0]]
b = [1.0]
l = [1.0]
)";

void expect_error(const Outcome& r, const std::string& fragment) {
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.code, -1) << "killed or crashed";
  EXPECT_GE(r.code, 1);
  EXPECT_LE(r.code, 2) << "internal error instead of a clear message: " << r.err;
  EXPECT_NE(r.err.find(fragment), std::string::npos) << "stderr: " << r.err;
  // one line
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

}  // namespace

TEST(Cli, AnalyzeJsonHasTheDocumentedKeys) {
  // Negative gains typed as a user would; the unstable plant needs 2 ccw encirclements.
  Outcome r = run("analyze unstable_two_dof_tau05 --controller PID --gains -4.4787,-3.3738,-11.1194 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"stable", "open_loop_rhp_poles", "encirclements_ccw", "ms", "min_distance", "gain_margins_db",
                        "phase_margins_deg", "high_frequency_gain", "iae", "ise", "itae", "itse", "overshoot",
                        "settling_time", "dominant_poles", "spectral_abscissa"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_TRUE(j["stable"].get<bool>());
  EXPECT_EQ(j["open_loop_rhp_poles"].get<int>(), 2);
  EXPECT_EQ(j["encirclements_ccw"].get<int>(), 2);
  EXPECT_TRUE(j["high_frequency_gain"].is_null());
  auto gm = j["gain_margins_db"].get<std::vector<double>>();
  EXPECT_TRUE(std::is_sorted(gm.begin(), gm.end()));
  EXPECT_LT(j["spectral_abscissa"].get<double>(), 0.0);
  EXPECT_GT(j["gain_crossover_frequency"].get<double>(), 0.0);
  // |L| never crosses 1: no gain crossover (null), no phase margin.
  const Outcome z = run("analyze two_dof_tau05 --controller PID --gains 0,0,0 --json");
  ASSERT_EQ(z.code, 0) << z.err;
  const auto jz = nlohmann::json::parse(z.out);
  EXPECT_TRUE(jz["gain_crossover_frequency"].is_null());
  EXPECT_TRUE(jz["phase_margins_deg"].empty());
}

TEST(Cli, NeutralStructureReportsItsHighFrequencyGain) {
  Outcome r = run("analyze mass_spring_1dof --controller RD --gains -0.3656,-4.1493 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["high_frequency_gain"].get<double>(), 0.3656, 1e-12);  // |f^T M^-1 b|
}

TEST(Cli, PluginsListsBuiltIns) {
  Outcome r = run("plugins");
  ASSERT_EQ(r.code, 0);
  for (const char* n : {"RE", "RD", "PID", "PIDA", "ga", "pso", "de", "nlopt", "ipopt"})
    EXPECT_NE(r.out.find(std::string("  ") + n + "  "), std::string::npos) << n;
}


// Start-up: the tool does not link the libraries it opens on demand - Ipopt (with MUMPS), pagmo
// (with TBB), MPI (only a bench under an MPI launcher) - so a design with ga, de or pso does not
// pay their loading. The dynamic loader lists what a process loads at start
// (LD_TRACE_LOADED_OBJECTS, what ldd reads; set through env, so `timeout` itself runs normally).
TEST(Cli, StartUpLoadsNoOnDemandLibrary) {
  const Outcome r = run_with_env("LD_TRACE_LOADED_OBJECTS=1", "--version");
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_NE(r.out.find("libreceptune"), std::string::npos) << "no list of loaded objects: " << r.out;
  for (const char* lib : {"libmpi", "libopen-pal", "libopen-rte", "libhwloc", "libipopt", "mumps", "libpagmo", "libtbb"})
    EXPECT_EQ(r.out.find(lib), std::string::npos) << lib << " is loaded at start-up:\n" << r.out;
}
// `bench --help` describes this installation: a build with MPI whose module is not beside
// libreceptune.so (a copy of the library alone, loaded first through LD_LIBRARY_PATH) says that
// the module is missing instead of "with MPI".
TEST(Cli, BenchHelpSaysWhenTheMpiModuleIsMissing) {
  const Outcome normal = run("bench --help");
  ASSERT_EQ(normal.code, 0) << normal.err;
  const Outcome trace = run_with_env("LD_TRACE_LOADED_OBJECTS=1", "--version");
  const size_t at = trace.out.find("=> ", trace.out.find("libreceptune.so"));
  ASSERT_NE(at, std::string::npos) << trace.out;
  const std::string lib = trace.out.substr(at + 3, trace.out.find(' ', at + 3) - at - 3);
  const std::string dir = ::testing::TempDir() + "/receptune_lib_alone_" + std::to_string(::getpid());
  ASSERT_EQ(std::system(("mkdir -p " + dir + " && cp " + lib + " " + dir + "/").c_str()), 0) << lib;
  const Outcome alone = run_with_env("LD_LIBRARY_PATH=" + dir, "bench --help");
  std::system(("rm -rf " + dir).c_str());
  ASSERT_EQ(alone.code, 0) << alone.err;
  if (normal.out.find("This build: without MPI.") != std::string::npos) {
    EXPECT_NE(alone.out.find("This build: without MPI."), std::string::npos) << alone.out;
  } else {
    EXPECT_NE(normal.out.find("This build: with MPI.\n"), std::string::npos) << normal.out;
    EXPECT_NE(alone.out.find("libreceptune_bench_mpi"), std::string::npos) << alone.out;
    EXPECT_NE(alone.out.find("is missing"), std::string::npos) << alone.out;
  }
}

// --json: each structure's gains in --gains order (method.md section 2) and each optimizer's
// options with the defaults its Options struct documents.
TEST(Cli, PluginsJsonListsGainsAndOptionDefaults) {
  Outcome r = run("plugins --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  std::map<std::string, nlohmann::json> c, o;
  for (const auto& e : j.at("controllers")) c[e.at("name")] = e;
  for (const auto& e : j.at("optimizers")) o[e.at("name")] = e;
  EXPECT_EQ(c.at("PID").at("gains_for_2_dof"), nlohmann::json({"kp", "ki", "kd"}));
  EXPECT_EQ(c.at("PIDA").at("gains_for_2_dof"), nlohmann::json({"kp", "ki", "kd", "ka"}));
  EXPECT_EQ(c.at("RE").at("gains_for_2_dof"), nlohmann::json({"f1", "f2", "g1", "g2"}));
  EXPECT_TRUE(c.at("RD").at("gains_per_dof").get<bool>());
  EXPECT_FALSE(c.at("PID").at("gains_per_dof").get<bool>());
  EXPECT_TRUE(c.at("RD").at("neutral").get<bool>());
  EXPECT_FALSE(c.at("RE").at("neutral").get<bool>());
  EXPECT_EQ(c.at("RE").at("feedback"), "state");
  EXPECT_EQ(o.at("ga").at("options").at("population"), "100");  // the papers' GA population
  EXPECT_EQ(o.at("nlopt").at("options").at("algorithm"), "GN_ISRES");
  EXPECT_TRUE(o.at("ipopt").at("uses_gradients").get<bool>());
  EXPECT_FALSE(o.at("pso").at("uses_gradients").get<bool>());
}

// Every reference problem of problems.md is listed by name with its size, delay and Ms target.
TEST(Cli, ProblemsListsTheReferenceProblems) {
  Outcome r = run("problems --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  std::map<std::string, nlohmann::json> p;
  for (const auto& e : j.at("problems")) p[e.at("name")] = e;
  const std::map<std::string, int> dofs = {{"mass_spring_1dof", 1}, {"three_dof_tau07", 3},
                                           {"two_dof_colocated_tau5", 2}, {"two_dof_noncolocated_tau5", 2},
                                           {"unstable_two_dof_tau05", 2}, {"two_dof_tau5", 2},
                                           {"two_dof_tau05", 2}, {"chain_200", 200}};
  for (const auto& [name, n] : dofs) {
    ASSERT_TRUE(p.count(name)) << name;
    EXPECT_FALSE(p[name].contains("error")) << p[name].dump();
    EXPECT_EQ(p[name].at("dofs").get<int>(), n) << name;
  }
  EXPECT_DOUBLE_EQ(p["three_dof_tau07"].at("delay").get<double>(), 0.7);
  EXPECT_DOUBLE_EQ(p["unstable_two_dof_tau05"].at("delay").get<double>(), 0.5);
  EXPECT_FALSE(j.at("search_path").empty());
  const Outcome bad = run("problems extra");
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.err.find("problems takes no arguments"), std::string::npos) << bad.err;
}

// Design flags that would be ignored or mean nothing are refused with one line, before a search.
TEST(Cli, DesignRefusesMeaninglessFlags) {
  struct Case {
    const char* args;
    const char* message;
  };
  for (const Case& c : {
           Case{"design mass_spring_1dof --controller RE --optimizer de --scenario tracking", "needs a reference input"},
           Case{"design mass_spring_1dof --controller RE --optimizer de --formulation F1 --objective iae",
                "takes no objective"},
           Case{"design mass_spring_1dof --controller RE --optimizer de --formulation F2 --alpha 0.3",
                "--alpha is the weight of F4"},
           Case{"design mass_spring_1dof --controller RE --optimizer de --seed 1.5", "seed must be a whole number"},
           Case{"design mass_spring_1dof --controller RE --optimizer de --seed -1", "seed must be a whole number"},
           Case{"design mass_spring_1dof --controller RE --optimizer de --seed 18446744073709551616",
                "seed must be a whole number"},
           Case{"design mass_spring_1dof --controller RE --optimizer de --budget 1e3", "budget must be a positive whole"},
           Case{"design mass_spring_1dof --controller RE --optimizer de --budget 99999999999999999999",
                "budget must be a positive whole"},
           Case{"simulate mass_spring_1dof --controller RE --gains -2.6097,-5.9599 --scenario tracking",
                "needs a reference input"},
           Case{"--plugin plugins", "option --plugin needs the path of a shared library"},
           Case{"design mass_spring_1dof --controller RE --optimizer de --threads 0", "threads must be a whole number"},
           Case{"design mass_spring_1dof --controller RE --optimizer de --threads 2.5", "threads must be a whole number"},
       }) {
    const std::string args = c.args;
    const Outcome r = run(args.rfind("design", 0) == 0
                              ? args + " --no-plots --out " + ::testing::TempDir() + "/receptune_refused"
                              : args);
    EXPECT_NE(r.code, 0) << c.args;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
}

// Measured data that stop below the resonance (the bundled FRF cut at w <= 1 rad/s, where
// |L| = 0.25 for kp = 1): no verdict, never "stable, Ms met" from the extrapolated mass line.
// The matrix plant says unstable for these gains.
TEST(Cli, MeasuredBandThatStopsTooEarlyGivesNoVerdict) {
  const std::string dir = ::testing::TempDir() + "/receptune_band_" + std::to_string(::getpid());
  std::system(("mkdir -p " + dir).c_str());
  std::ifstream in(std::string(RECEPTUNE_SOURCE_DIR) + "/benchmarks/problems/mass_spring_1dof_frf.csv");
  std::ofstream csv(dir + "/lo.csv");
  for (std::string line; std::getline(in, line);)
    if (line.empty() || !std::isdigit(static_cast<unsigned char>(line[0])) || std::stod(line) <= 1.0) csv << line << "\n";
  csv.close();
  std::ofstream(dir + "/lo.toml") << "delay = 0.1\nms = 1.66\n[plant]\ntype = \"measured\"\nfrf = \"lo.csv\"\n"
                                     "rhp_poles = 0\nl = [1.0]\n";
  const Outcome r = run("analyze " + dir + "/lo.toml --controller PID --gains 1,0,0 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j.at("stable").get<bool>());
  const Outcome full = run("analyze mass_spring_1dof --controller PID --gains 1,0,0 --json");
  EXPECT_FALSE(nlohmann::json::parse(full.out).at("stable").get<bool>());
}

// A singular M: the Nyquist verdict is given, the time domain is skipped with a note.
TEST(Cli, SingularMassMatrixKeepsTheFrequencyDomainVerdict) {
  const std::string p = write_problem("singM", "delay = 0.1\nms = 1.66\n[plant]\ntype = \"matrices\"\n"
                                               "M = [[1.0, 0.0], [0.0, 0.0]]\nC = [[0.1, 0.0], [0.0, 1.0]]\n"
                                               "K = [[5.0, -1.0], [-1.0, 3.0]]\nb = [1.0, 0.0]\nl = [1.0, 0.0]\n");
  const Outcome r = run("analyze " + p + " --controller PID --gains 1,1,0.5");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("verdict:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("time-domain indices not computed"), std::string::npos) << r.out;
}

// An unstable loop whose growth is too slow to diverge within the horizon (RD, |L(j inf)| = 1,
// spectral abscissa ~0.15) gets the documented penalty, not a good-looking IAE; a problem
// without x0 has no regulation scenario.
TEST(Cli, UnstableLoopIndicesAreThePenalty) {
  const Outcome r = run("analyze mass_spring_1dof --controller RD --gains -1,-4 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j.at("stable").get<bool>());
  EXPECT_DOUBLE_EQ(j.at("iae").get<double>(), 1e6);
  EXPECT_DOUBLE_EQ(j.at("load_iae").get<double>(), 1e6);
  const std::string p = write_problem("nox0", "delay = 0.1\nms = 1.66\n[plant]\ntype = \"matrices\"\n"
                                              "M = [[1.0]]\nC = [[0.01]]\nK = [[5.0]]\nb = [1.0]\nl = [1.0]\n");
  const Outcome s = run("simulate " + p + " --controller RE --gains -2.6097,-5.9599");
  EXPECT_NE(s.code, 0);
  EXPECT_NE(s.err.find("regulation from x0 = v0 = 0"), std::string::npos) << s.err;
}

// Measured data: no simulation and no roots, but the same keys, null.
TEST(Cli, MeasuredPlantJsonHasTheSameKeysAsNull) {
  const Outcome r = run("analyze mass_spring_1dof_measured --controller PID --gains 1.416,1.5225,0.8718 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"iae", "ise", "itae", "itse", "overshoot", "settling_time", "dominant_poles",
                        "spectral_abscissa", "load_iae", "min_damping_ratio"}) {
    ASSERT_TRUE(j.contains(k)) << k;
    EXPECT_TRUE(j.at(k).is_null()) << k;
  }
  EXPECT_TRUE(j.at("stable").get<bool>());
}

// design writes its pictures: Nyquist, poles, the design scenario's response and the other
// practical view (load step; for a load design the setpoint step or the regulation from x0).
TEST(Cli, DesignWritesItsPictures) {
  struct Case {
    const char* args;
    std::vector<const char*> files;
  };
  const std::vector<Case> cases = {
      {"mass_spring_1dof --controller RE --optimizer de",
       {"nyquist.svg", "bode.svg", "sensitivity.svg", "poles.svg", "response.svg", "response_load.svg"}},
      {"mass_spring_1dof --controller RE --optimizer de --scenario load", {"response.svg", "response_regulation.svg"}},
      {"two_dof_tau05 --controller PID --optimizer de --scenario load", {"response.svg", "response_tracking.svg"}},
  };
  int k = 0;
  for (const Case& c : cases) {
    const std::string dir = ::testing::TempDir() + "/receptune_pics_" + std::to_string(::getpid()) + "_" + std::to_string(k++);
    const Outcome r = run(std::string("design ") + c.args + " --budget 300 --quiet --out " + dir);
    ASSERT_NE(r.code, 2) << c.args << ": " << r.err;  // 0 (verified) or 1 (no feasible design)
    for (const char* f : c.files) {
      std::ifstream in(dir + "/" + f);
      std::stringstream ss;
      ss << in.rdbuf();
      const std::string svg = ss.str();
      EXPECT_NE(svg.find("<svg"), std::string::npos) << c.args << ": " << f;
      EXPECT_NE(svg.find("</svg>"), std::string::npos) << c.args << ": " << f;
      for (const char* bad : {"\"nan", "\"-nan", "\"inf", "\"-inf", " nan", ",nan"})  // no non-finite coordinate
        EXPECT_EQ(svg.find(bad), std::string::npos) << c.args << ": " << f << " has " << bad;
    }
  }
}

// --threads changes nothing but the wall time: the same result.json figures for 1 and 2 threads
// (cost.cpu_seconds / wall_seconds aside), and every design writes the search's full report.
TEST(Cli, DesignThreadsGiveTheSameResultAndAFullReport) {
  std::string json[2];
  for (int t = 1; t <= 2; ++t) {
    const std::string dir = ::testing::TempDir() + "/receptune_threads_" + std::to_string(::getpid()) + "_" + std::to_string(t);
    const Outcome r = run("design two_dof_colocated_tau5 --controller PID --optimizer pso --budget 400 --seed 4 --threads " +
                          std::to_string(t) + " --no-plots --quiet --out " + dir);
    ASSERT_NE(r.code, 2) << r.err;
    std::ifstream in(dir + "/result.json");
    nlohmann::json j = nlohmann::json::parse(in);
    j["cost"].erase("cpu_seconds");
    j["cost"].erase("wall_seconds");
    for (const char* timing : {"wall_time_s", "search_wall_time_s"}) j.erase(timing);
    json[t - 1] = j.dump();
    std::ifstream report(dir + "/search_report.txt");
    std::stringstream ss;
    ss << report.rdbuf();
    EXPECT_NE(ss.str().find("status: "), std::string::npos) << ss.str();
    EXPECT_NE(ss.str().find("cost: 400 evaluations"), std::string::npos) << ss.str();
  }
  EXPECT_EQ(json[0], json[1]);
}

TEST(Cli, HelpOnEveryCommand) {
  for (const char* c : {"analyze", "design", "simulate", "bench", "plugins", "problems", "export"}) {
    Outcome r = run(std::string(c) + " --help");
    EXPECT_EQ(r.code, 0) << c;
    EXPECT_NE(r.out.find("usage: receptune"), std::string::npos) << c;
  }
}

TEST(Cli, BadInputsGetOneClearLine) {
  expect_error(run("analyze /nonexistent/x.toml --controller PID --gains 1,1,1"), "cannot open problem file");
  expect_error(run("analyze mass_spring_1dof --controller NOPE --gains 1,1"), "unknown controller 'NOPE'");
  expect_error(run("analyze mass_spring_1dof --controller PID --gains 1,1"), "takes 3 gains");
  expect_error(run("analyze mass_spring_1dof --controller PID --gains 1,x,1"), "not a number");
  expect_error(run("analyze mass_spring_1dof --controller PID --gains 1,nan,1"), "not a finite number");
  expect_error(run("analyze mass_spring_1dof --controller PID"), "missing --gains");
  expect_error(run("analyze mass_spring_1dof --controller PID --gains 1,1,1 --ms 0.9"), "--ms must be > 1");
  expect_error(run("analyze mass_spring_1dof --controller PID --gains 1,1,1 --bogus 3"), "unknown option --bogus");
  expect_error(run("frobnicate"), "unknown command");

  std::string good = kGood;
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  expect_error(run("analyze " + write_problem("badK", with("K = [[5.0]]", "K = [[5.0, 1.0]]")) +
                   " --controller PID --gains 1,1,1"),
               "K is 1x2");
  expect_error(run("analyze " + write_problem("nanC", with("C = [[0.01]]", "C = [[nan]]")) +
                   " --controller PID --gains 1,1,1"),
               "is not finite");
  expect_error(run("analyze " + write_problem("negdelay", with("delay = 0.1", "delay = -0.1")) +
                   " --controller PID --gains 1,1,1"),
               "delay");
  expect_error(run("analyze " + write_problem("lowms", with("ms = 1.66", "ms = 1.0")) +
                   " --controller PID --gains 1,1,1"),
               "ms");
  expect_error(run("analyze " + write_problem("syntax", "delay = [") + " --controller PID --gains 1,1,1"), "syntax");
  expect_error(run("design mass_spring_1dof --controller PID --optimizer nope --budget 10"), "unknown optimizer 'nope'");
  expect_error(run("design mass_spring_1dof --controller PID --optimizer ga --option population=abc --budget 10"),
               "population");
  expect_error(run("design mass_spring_1dof --controller PID --optimizer ga --formulation F9"), "unknown formulation");
}

// analyze reports the delay margin (docs/method.md section 3), text and JSON. The RE F1 design of
// mass_spring_1dof crosses |L| = 1 once; DM = PM / wc with both taken from the same JSON record.
TEST(Cli, AnalyzeReportsTheDelayMargin) {
  const Outcome r = run("analyze mass_spring_1dof --controller RE --gains -2.6097,-5.9599 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j.at("delay_margin").is_number());
  const auto& pm = j.at("phase_margins_deg");
  const auto& wc = j.at("phase_margin_frequencies");
  ASSERT_EQ(pm.size(), 1u);
  EXPECT_NEAR(j.at("delay_margin").get<double>(), pm[0].get<double>() * 3.14159265358979323846 / 180.0 / wc[0].get<double>(),
              1e-12);
  EXPECT_DOUBLE_EQ(j.at("delay_margin_frequency").get<double>(), wc[0].get<double>());
  const Outcome t = run("analyze mass_spring_1dof --controller RE --gains -2.6097,-5.9599");
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_NE(t.out.find("delay margin:"), std::string::npos) << t.out;
  // Tiny gains: |L| < 1 everywhere, the margin is infinite (null in JSON, inf in text).
  const Outcome z = run("analyze mass_spring_1dof --controller RE --gains -0.001,-0.001 --json");
  ASSERT_EQ(z.code, 0) << z.err;
  EXPECT_TRUE(nlohmann::json::parse(z.out).at("delay_margin").is_null());
}

// analyze --plots DIR writes the same set of pictures as design, for the gains given.
TEST(Cli, AnalyzeWritesPlots) {
  const std::string dir = ::testing::TempDir() + "/receptune_analyze_plots_" + std::to_string(::getpid());
  const Outcome r = run("analyze two_dof_colocated_tau5 --controller PID --gains 0.5710,0.2829,0.4713 --plots " + dir);
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"nyquist.svg", "bode.svg", "sensitivity.svg", "poles.svg", "response.svg", "response_load.svg"}) {
    std::ifstream in(dir + "/" + f);
    std::stringstream ss;
    ss << in.rdbuf();
    EXPECT_NE(ss.str().find("</svg>"), std::string::npos) << f;
  }
  expect_error(run("analyze two_dof_colocated_tau5 --controller PID --gains 0.5710,0.2829,0.4713 --plots /proc/no/such"),
               "cannot create the plots folder");
}
