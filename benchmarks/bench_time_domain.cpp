// One IAE evaluation (exact delayed simulation over the problem's horizon, default accuracy) and
// one closed-loop root computation per reference problem, at each published design's gains.
// Run: build/benchmarks/bench_time_domain
#include <benchmark/benchmark.h>

#include <receptune/problem.hpp>
#include <receptune/registry.hpp>
#include <receptune/roots.hpp>
#include <receptune/simulation.hpp>

#include <string>
#include <vector>

using namespace receptune;

namespace {

struct Case {
  Problem problem;
  std::shared_ptr<Loop> loop;
  Eigen::VectorXd gains;
};

Case make(const std::string& problem, const PublishedDesign& d) {
  Case c;
  c.problem = load_problem(problem);
  c.loop = std::make_shared<Loop>(c.problem.plant,
                                  std::shared_ptr<const Controller>(controller_registry().create(d.controller)),
                                  c.problem.delay);
  c.gains = Eigen::Map<const Eigen::VectorXd>(d.gains.data(), static_cast<Eigen::Index>(d.gains.size()));
  return c;
}

// The Simulator is built once (what an optimizer does); each iteration is one gain vector.
// Horizon 100 s (the figure), default scenario of the structure. BM_Iae computes every
// figure (what `simulate` and the verification report); BM_IaeObjective only the IAE, the request
// of an F5-IAE design's objective (SimulationFigures; the same IAE bits).
void run_iae(benchmark::State& state, const std::string& problem, const PublishedDesign& d,
             const SimulationFigures& figures) {
  Case c = make(problem, d);
  SimulationOptions o = simulation_options_for(c.problem, default_scenario(c.loop->controller()));
  o.horizon = 100.0;
  Simulator sim(*c.loop, o);
  double iae = 0;
  for (auto _ : state) {
    iae = sim.simulate(c.gains, figures).indices.iae;
    benchmark::DoNotOptimize(iae);
  }
  state.counters["steps"] = static_cast<double>(sim.simulate(c.gains).steps);
  state.counters["iae"] = iae;
}

void BM_Iae(benchmark::State& state, std::string problem, PublishedDesign d) {
  run_iae(state, problem, d, SimulationFigures{});
}

void BM_IaeObjective(benchmark::State& state, std::string problem, PublishedDesign d) {
  run_iae(state, problem, d, SimulationFigures::only(IndexCutoff::Index::IAE));
}

void BM_Roots(benchmark::State& state, std::string problem, PublishedDesign d) {
  Case c = make(problem, d);
  RootReport r;
  for (auto _ : state) {
    r = closed_loop_roots(*c.loop, c.gains);
    benchmark::DoNotOptimize(r.spectral_abscissa);
  }
  state.counters["decay_rate"] = -r.spectral_abscissa;
  state.counters["collocation_points"] = r.collocation_points;
}

const int registered = [] {
  for (const std::string name : {"mass_spring_1dof", "three_dof_tau07", "two_dof_colocated_tau5", "two_dof_noncolocated_tau5",
                                 "unstable_two_dof_tau05", "two_dof_tau5", "two_dof_tau05"}) {
    const Problem p = load_problem(name);
    std::map<std::string, bool> seen;  // first published design of each structure
    for (const auto& d : p.published) {
      if (seen[d.controller]) continue;
      seen[d.controller] = true;
      const std::string tag = name + "/" + d.controller + "/" + d.label;
      benchmark::RegisterBenchmark(("BM_Iae/" + tag).c_str(), BM_Iae, name, d)->Unit(benchmark::kMicrosecond);
      benchmark::RegisterBenchmark(("BM_IaeObjective/" + tag).c_str(), BM_IaeObjective, name, d)
          ->Unit(benchmark::kMicrosecond);
      benchmark::RegisterBenchmark(("BM_Roots/" + tag).c_str(), BM_Roots, name, d)->Unit(benchmark::kMicrosecond);
    }
  }
  // PIDF (no published design): the PID's published gains (mass_spring_1dof: 0.5, 0.2, 0.3, the
  // chain's below) and a filter resolved by the step (Tf = 0.05 s), below it (1e-3 s, and 1e-12 s:
  // the limit), docs/method.md section 6, "A law with an output lag"; the chain on the modal path,
  // the shear building (9 states: the dense path's run-time size; gains of an F5-IAE PID design).
  struct Pidf {
    const char* problem;
    std::vector<double> pid;
  };
  for (const Pidf& c : {Pidf{"mass_spring_1dof", {0.5, 0.2, 0.3}}, Pidf{"two_dof_colocated_tau5", {0.571, 0.2829, 0.4713}},
                        Pidf{"chain_50", {0.0989, 0.0308, 0.318}}, Pidf{"shear_building_4storey", {33.91, 166.1, 6.924}}})
    for (const char* tf : {"0.05", "1e-3", "1e-12"}) {
      PublishedDesign d;
      d.controller = "PIDF";
      d.label = std::string("Tf=") + tf;
      d.gains = c.pid;
      d.gains.push_back(std::stod(tf));
      const std::string tag = std::string(c.problem) + "/PIDF/" + d.label;
      benchmark::RegisterBenchmark(("BM_IaeObjective/" + tag).c_str(), BM_IaeObjective, std::string(c.problem), d)
          ->Unit(benchmark::kMicrosecond);
    }
  return 0;
}();

}  // namespace

BENCHMARK_MAIN();
