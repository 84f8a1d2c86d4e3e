// The phases of one `receptune design PROBLEM --controller C --formulation F2` with the default
// optimizer, in-process: problem loading, grid set-up, the whole design (seeding + search +
// exact verification), the verification alone, and the pictures' SVG text (the exact Nyquist
// report is the verification's; the response needs one recorded simulation).
// BM_AllPictures: every picture of a design on 1 and 2 threads.
// Run: build/benchmarks/bench_design   (the whole process: benchmarks/process_times.py)
#include <benchmark/benchmark.h>

#include <receptune/design.hpp>
#include <receptune/design_plots.hpp>
#include <receptune/loop_grid.hpp>
#include <receptune/problem.hpp>
#include <receptune/registry.hpp>
#include <receptune/report_pictures.hpp>
#include <receptune/simulation.hpp>

using namespace receptune;

namespace {

struct Setup {
  Problem problem;
  std::shared_ptr<Loop> loop;
  DesignSpec spec;
};

Setup make(const std::string& problem, const std::string& controller) {
  Setup s;
  s.problem = load_problem(problem);
  s.loop = std::make_shared<Loop>(s.problem.plant,
                                  std::shared_ptr<const Controller>(controller_registry().create(controller)),
                                  s.problem.delay);
  s.spec.formulation.kind = FormulationKind::F2;
  s.spec.formulation.ms = s.problem.ms;
  s.spec.formulation.simulation = simulation_options_for(s.problem, default_scenario(s.loop->controller()));
  return s;
}

void BM_LoadProblem(benchmark::State& state, std::string problem) {
  for (auto _ : state) benchmark::DoNotOptimize(load_problem(problem).delay);
}

void BM_GridSetup(benchmark::State& state, std::string problem, std::string controller) {
  Setup s = make(problem, controller);
  LoopGridOptions go;
  search_box(s.problem, *s.loop, s.spec, go.lower, go.upper);
  int points = 0;
  for (auto _ : state) {
    LoopGrid grid(s.loop, go);
    points = grid.size();
    benchmark::DoNotOptimize(points);
  }
  state.counters["grid_points"] = points;
}

void BM_Design(benchmark::State& state, std::string problem, std::string controller) {
  Setup s = make(problem, controller);
  long evaluations = 0;
  for (auto _ : state) {
    const DesignOutcome out = run_design(s.problem, s.loop, s.spec);
    evaluations = out.evaluations;
    benchmark::DoNotOptimize(out.gains.data());
  }
  state.counters["evaluations"] = static_cast<double>(evaluations);
}

void BM_Verify(benchmark::State& state, std::string problem, std::string controller) {
  Setup s = make(problem, controller);
  const DesignOutcome out = run_design(s.problem, s.loop, s.spec);
  for (auto _ : state) benchmark::DoNotOptimize(verify_design(s.problem, *s.loop, s.spec, out.gains).nyquist.ms);
}

void BM_Pictures(benchmark::State& state, std::string problem, std::string controller) {
  Setup s = make(problem, controller);
  const DesignOutcome out = run_design(s.problem, s.loop, s.spec);
  SimulationOptions so = s.spec.formulation.simulation;
  so.record = true;
  for (auto _ : state) {
    size_t bytes = nyquist_svg(out.verification.nyquist, s.spec.formulation.ms, "Nyquist").size();
    Simulator sim(*s.loop, so);
    const SimulationResult r = sim.simulate(out.gains);
    bytes += response_svg(r.series->t, {r.series->y}, {"y"}, r.series->u, nullptr, "Response").size();
    if (out.verification.roots)
      bytes += poles_svg(out.verification.roots->dominant, out.verification.roots->essential_abscissa, "Poles").size();
    benchmark::DoNotOptimize(bytes);
  }
}

// Every picture of a design, as `receptune design` draws them (verification_pictures), on
// state.range(0) threads (wall time: the threads share the pictures and the Nyquist panels).
void BM_AllPictures(benchmark::State& state, std::string problem, std::string controller) {
  Setup s = make(problem, controller);
  const DesignOutcome out = run_design(s.problem, s.loop, s.spec);
  PictureOptions po;
  po.ms_target = s.spec.formulation.ms;
  po.scenario = s.spec.formulation.simulation;
  po.threads = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(verification_pictures(s.problem, *s.loop, out.gains, out.verification, po).size());
}
BENCHMARK_CAPTURE(BM_AllPictures, two_dof_colocated_tau5_PID, "two_dof_colocated_tau5", "PID")
    ->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

#define RECEPTUNE_DESIGN_PHASES(problem, controller)                                                                \
  BENCHMARK_CAPTURE(BM_GridSetup, problem##_##controller, #problem, #controller)->Unit(benchmark::kMillisecond);    \
  BENCHMARK_CAPTURE(BM_Design, problem##_##controller, #problem, #controller)->Unit(benchmark::kMillisecond);       \
  BENCHMARK_CAPTURE(BM_Verify, problem##_##controller, #problem, #controller)->Unit(benchmark::kMillisecond);       \
  BENCHMARK_CAPTURE(BM_Pictures, problem##_##controller, #problem, #controller)->Unit(benchmark::kMillisecond)

BENCHMARK_CAPTURE(BM_LoadProblem, mass_spring_1dof, "mass_spring_1dof")->Unit(benchmark::kMillisecond);
RECEPTUNE_DESIGN_PHASES(mass_spring_1dof, RD);
RECEPTUNE_DESIGN_PHASES(two_dof_colocated_tau5, PID);

}  // namespace

BENCHMARK_MAIN();
