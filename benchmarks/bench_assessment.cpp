// One fast assessment of a gain vector (precomputed regressor, method.md section 8) and one exact
// Nyquist analysis, per reference problem and controller. Run: build/benchmarks/bench_assessment
#include <benchmark/benchmark.h>

#include <receptune/design.hpp>
#include <receptune/loop_grid.hpp>
#include <receptune/nyquist.hpp>
#include <receptune/problem.hpp>
#include <receptune/registry.hpp>

using namespace receptune;

namespace {

struct Fixture {
  Problem problem;
  std::shared_ptr<Loop> loop;
  Eigen::VectorXd gains, lower, upper;
};

Fixture make(const std::string& problem, const std::string& controller) {
  Fixture f;
  f.problem = load_problem(problem);
  f.loop = std::make_shared<Loop>(f.problem.plant, std::shared_ptr<const Controller>(controller_registry().create(controller)),
                                  f.problem.delay);
  DesignSpec spec;
  search_box(f.problem, *f.loop, spec, f.lower, f.upper);
  for (const auto& d : f.problem.published)
    if (d.controller == controller) {
      f.gains = Eigen::Map<const Eigen::VectorXd>(d.gains.data(), static_cast<Eigen::Index>(d.gains.size()));
      break;
    }
  // PIDF: the published PID with a filter Tf = 0.05 s (the box centre is a loop with |L| << 1,
  // where every sample is a near-minimum and the refinement dominates: not a design's case);
  // PIDF:N=10: the published PID (its filter Tf = |kd/kp|/10).
  if (f.gains.size() == 0 && controller.rfind("PIDF", 0) == 0)
    for (const auto& d : f.problem.published)
      if (d.controller == "PID") {
        f.gains = controller == "PIDF" ? Eigen::VectorXd(Eigen::Vector4d(d.gains[0], d.gains[1], d.gains[2], 0.05))
                                       : Eigen::VectorXd(Eigen::Vector3d(d.gains[0], d.gains[1], d.gains[2]));
        break;
      }
  // No published design (the PIDA cells): the cell's best-known design ([[reference]]).
  if (f.gains.size() == 0)
    for (const ReferenceValue& r : f.problem.references)
      if (r.controller == controller) {
        f.gains = Eigen::Map<const Eigen::VectorXd>(r.gains.data(), static_cast<Eigen::Index>(r.gains.size()));
        break;
      }
  if (f.gains.size() == 0) f.gains = 0.5 * (f.lower + f.upper);
  return f;
}

void BM_GridAssessment(benchmark::State& state, std::string problem, std::string controller) {
  Fixture f = make(problem, controller);
  LoopGridOptions go;
  go.lower = f.lower;
  go.upper = f.upper;
  LoopGrid grid(f.loop, go);
  auto ws = grid.make_workspace();
  GridAssessment a;
  for (auto _ : state) {
    grid.assess(f.gains, ws, a);
    benchmark::DoNotOptimize(a.min_distance);
  }
  state.counters["grid_points"] = grid.size();
  // Time per grid point (the counter is inverted: seconds per point).
  state.counters["per_point"] = benchmark::Counter(grid.size(), benchmark::Counter::kIsIterationInvariantRate |
                                                                      benchmark::Counter::kInvert);
}

void BM_ExactNyquist(benchmark::State& state, std::string problem, std::string controller) {
  Fixture f = make(problem, controller);
  NyquistOptions o;
  o.keep_curve = false;
  for (auto _ : state) {
    NyquistReport r = analyze_nyquist(*f.loop, f.gains, o);
    benchmark::DoNotOptimize(r.ms);
    state.counters["grid_points"] = r.grid_points;
  }
}

#define RECEPTUNE_BENCH_PAIR(problem, controller)                                              \
  BENCHMARK_CAPTURE(BM_GridAssessment, problem##_##controller, #problem, #controller)          \
      ->Unit(benchmark::kMicrosecond);                                                         \
  BENCHMARK_CAPTURE(BM_ExactNyquist, problem##_##controller, #problem, #controller)->Unit(benchmark::kMillisecond)

RECEPTUNE_BENCH_PAIR(mass_spring_1dof, RE);
RECEPTUNE_BENCH_PAIR(mass_spring_1dof, RD);
RECEPTUNE_BENCH_PAIR(mass_spring_1dof, PID);
RECEPTUNE_BENCH_PAIR(three_dof_tau07, RE);
RECEPTUNE_BENCH_PAIR(three_dof_tau07, RD);
RECEPTUNE_BENCH_PAIR(two_dof_colocated_tau5, PID);
RECEPTUNE_BENCH_PAIR(two_dof_noncolocated_tau5, PID);
RECEPTUNE_BENCH_PAIR(unstable_two_dof_tau05, PID);
RECEPTUNE_BENCH_PAIR(two_dof_tau5, PID);
RECEPTUNE_BENCH_PAIR(two_dof_tau05, PID);
RECEPTUNE_BENCH_PAIR(two_dof_tau05, PIDA);
RECEPTUNE_BENCH_PAIR(unstable_1dof_tau015, PID);
// Every other pair with a search box in its problem file (the papers' PIDA cells, the measured plant).
RECEPTUNE_BENCH_PAIR(mass_spring_1dof, PIDA);
RECEPTUNE_BENCH_PAIR(two_dof_colocated_tau5, PIDA);
RECEPTUNE_BENCH_PAIR(two_dof_noncolocated_tau5, PIDA);
RECEPTUNE_BENCH_PAIR(two_dof_tau5, PIDA);
RECEPTUNE_BENCH_PAIR(unstable_two_dof_tau05, PIDA);
RECEPTUNE_BENCH_PAIR(unstable_1dof_tau015, PIDA);
RECEPTUNE_BENCH_PAIR(mass_spring_1dof_measured, RE);
RECEPTUNE_BENCH_PAIR(mass_spring_1dof_measured, RD);
RECEPTUNE_BENCH_PAIR(mass_spring_1dof_measured, PID);
RECEPTUNE_BENCH_PAIR(mass_spring_1dof_measured, PIDA);
RECEPTUNE_BENCH_PAIR(two_dof_colocated_tau5, PIDF);
RECEPTUNE_BENCH_PAIR(unstable_two_dof_tau05, PIDF);
// PIDF with its filter fixed through N (MATLAB's pidstd N), not linear in the gains either.
BENCHMARK_CAPTURE(BM_GridAssessment, two_dof_colocated_tau5_PIDF_N10, "two_dof_colocated_tau5", "PIDF:N=10")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ExactNyquist, two_dof_colocated_tau5_PIDF_N10, "two_dof_colocated_tau5", "PIDF:N=10")
    ->Unit(benchmark::kMillisecond);

// What a grid assessment of a structure that is not linear in its gains cost before the plant
// part was cached on the grid: the exact L(jw_i; theta) (a plant solve) at every grid point.
void BM_DirectLoopOnGrid(benchmark::State& state, std::string problem, std::string controller) {
  Fixture f = make(problem, controller);
  LoopGridOptions go;
  go.lower = f.lower;
  go.upper = f.upper;
  LoopGrid grid(f.loop, go);
  for (auto _ : state) {
    double acc = 0.0;
    for (double w : grid.frequencies()) acc += std::norm(1.0 + f.loop->L(cplx(0.0, w), f.gains));
    benchmark::DoNotOptimize(acc);
  }
  state.counters["grid_points"] = grid.size();
}
BENCHMARK_CAPTURE(BM_DirectLoopOnGrid, two_dof_colocated_tau5_PIDF, "two_dof_colocated_tau5", "PIDF")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_DirectLoopOnGrid, unstable_two_dof_tau05_PIDF, "unstable_two_dof_tau05", "PIDF")
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
