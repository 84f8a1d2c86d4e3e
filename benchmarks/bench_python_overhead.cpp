// The C++ side of benchmarks/python_overhead.py: the same work as one `receptune.analyze(...)`
// call from Python, and as one ProblemView.fitness(x) of a Python optimizer, without Python.
// python_overhead.py runs this binary and subtracts. Run alone: build/benchmarks/bench_python_overhead
#include <benchmark/benchmark.h>

#include <receptune/bench/requests.hpp>
#include <receptune/design.hpp>
#include <receptune/formulation.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/problem.hpp>
#include <receptune/registry.hpp>

using namespace receptune;

namespace {

const Eigen::VectorXd kReGains = (Eigen::VectorXd(2) << -2.6097, -5.9599).finished();

// What python/src/module.cpp's analyze() does for mass_spring_1dof / RE, from the loaded problem
// on: a copy of the problem, the controller and loop, the checks, the verification and its JSON.
void BM_AnalyzeCall(benchmark::State& state) {
  const Problem loaded = load_problem("mass_spring_1dof");
  for (auto _ : state) {
    Problem p = loaded;
    std::shared_ptr<const Controller> c(controller_registry().create("RE"));
    auto loop = std::make_shared<Loop>(p.plant, c, p.delay);
    bench::apply_ms_target(p, std::nullopt);
    loop->check_gains(kReGains);
    const VerificationOptions vo = bench::verification_options(bench::AnalysisRequest{});
    nlohmann::json j = bench::analysis_json(p, *loop, kReGains, verify(p, *loop, kReGains, vo));
    benchmark::DoNotOptimize(j);
  }
}
BENCHMARK(BM_AnalyzeCall)->Unit(benchmark::kMicrosecond);

// One counted evaluation through the gate, on the objective design() builds for
// mass_spring_1dof / RE with the problem's [design] table (what a Python optimizer's fitness(x)
// evaluates in python_overhead.py).
void BM_GateEvaluate(benchmark::State& state) {
  const Problem p = load_problem("mass_spring_1dof");
  auto loop = std::make_shared<Loop>(p.plant, std::shared_ptr<const Controller>(controller_registry().create("RE")), p.delay);
  const DesignSpec spec = bench::design_spec_with_overrides(p, *loop, bench::DesignText{});
  Eigen::VectorXd lower, upper;
  search_box(p, *loop, spec, lower, upper);
  DesignObjective objective(loop, spec.formulation, lower, upper);
  RunOptions ro;
  ro.budget = std::numeric_limits<long>::max() / 2;
  Tracker tracker(objective, ro);
  for (auto _ : state) {
    const Evaluation e = tracker.evaluate(kReGains);
    benchmark::DoNotOptimize(e.fitness);
  }
}
BENCHMARK(BM_GateEvaluate)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
