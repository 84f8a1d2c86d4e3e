// The gate's cost per evaluation (optimizer.hpp, Tracker): one grid assessment of
// two_dof_colocated_tau5 / PID / F5 with the tangency objective (no simulation: the cheapest
// evaluation there is, so the gate's share is the largest) called directly on the objective, and
// the same points through Tracker::evaluate and Tracker::evaluate_batch (1 thread). The ratio
// (gate - direct) / direct is the gate's overhead; goal < 2 %. On a loaded machine that
// difference drowns in the noise of the assessment itself, so the gate is also timed alone, on a
// trivial objective of the same shape (3 gains, 2 inequalities): its time per evaluation over
// BM_FitnessDirect's is the overhead.
// BM_ExactRecheck/N: the gate's exact re-check of a new best (DesignObjective::confirm: grid
// assessment, exact Nyquist analysis, simulation) at two_dof_colocated_tau5 PID's F5-IAE
// reference, run as the gate runs one at the commit, in BatchPool::run_one on N threads (the
// other threads take parts of the analysis): wall time, so /1 over /2 is the re-checks' own
// speed-up on two threads (about a third of de's one-thread search there, docs/optimizers.md).
// Run: build/benchmarks/bench_gate --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "batch_pool.hpp"

#include <receptune/design.hpp>
#include <receptune/formulation.hpp>
#include <receptune/problem.hpp>
#include <receptune/registry.hpp>
#include <receptune/sdk/box.hpp>

using namespace receptune;

namespace {

/// 256 points drawn uniformly in the box (seed 1).
std::vector<Eigen::VectorXd> points_in(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) {
  sdk::Random random(1);
  std::vector<Eigen::VectorXd> points;
  for (int i = 0; i < 256; ++i) points.push_back(sdk::random_point(random, lower, upper));
  return points;
}

struct Setup {
  Problem problem;
  std::unique_ptr<DesignObjective> objective;
  std::vector<Eigen::VectorXd> points;
};

/// two_dof_colocated_tau5 / PID / F5 with the given objective, and points_in() its box.
Setup make(PerformanceIndex index) {
  Setup s;
  s.problem = load_problem("two_dof_colocated_tau5");
  auto loop = std::make_shared<Loop>(s.problem.plant, std::shared_ptr<const Controller>(controller_registry().create("PID")),
                                     s.problem.delay);
  DesignSpec spec;
  spec.formulation.kind = FormulationKind::F5;
  spec.formulation.objective = index;
  spec.formulation.ms = s.problem.ms;
  Eigen::VectorXd lower, upper;
  search_box(s.problem, *loop, spec, lower, upper);
  s.objective = std::make_unique<DesignObjective>(loop, spec.formulation, lower, upper);
  s.points = points_in(lower, upper);
  return s;
}

void BM_FitnessDirect(benchmark::State& state) {
  Setup s = make(PerformanceIndex::Tangency);
  Fitness out;
  std::size_t i = 0;
  for (auto _ : state) {
    s.objective->fitness(s.points[i++ % s.points.size()], out);
    benchmark::DoNotOptimize(out.f);
  }
}

void BM_ThroughGate(benchmark::State& state) {
  Setup s = make(PerformanceIndex::Tangency);
  RunOptions ro;
  ro.budget = 1L << 62;
  Tracker gate(*s.objective, ro);
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(gate.evaluate(s.points[i++ % s.points.size()]).f);
}

void BM_ThroughGateBatch(benchmark::State& state) {
  Setup s = make(PerformanceIndex::Tangency);
  RunOptions ro;
  ro.budget = 1L << 62;
  Tracker gate(*s.objective, ro);
  std::vector<Evaluation> e;
  for (auto _ : state) {
    gate.evaluate_batch(s.points, e);
    benchmark::DoNotOptimize(e.back().f);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<long>(s.points.size()));
}

/// Same dimension and constraint layout as the design objective, nearly free to evaluate.
class Trivial : public Objective {
 public:
  int dimension() const override { return 3; }
  void bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    lower = Eigen::VectorXd::Constant(3, -1.0);
    upper = Eigen::VectorXd::Constant(3, 1.0);
  }
  int inequality_count() const override { return 2; }
  void fitness(const Eigen::VectorXd& x, Fitness& out) override {
    out.f = x[0];
    out.c_ineq.resize(2);
    out.c_ineq[0] = x[1];
    out.c_ineq[1] = x[2];
  }
};

void BM_TrivialDirect(benchmark::State& state) {
  Trivial t;
  Fitness out;
  const std::vector<Eigen::VectorXd> points = points_in(Eigen::VectorXd::Constant(3, -1.0), Eigen::VectorXd::Constant(3, 1.0));
  std::size_t i = 0;
  for (auto _ : state) {
    t.fitness(points[i++ % points.size()], out);
    benchmark::DoNotOptimize(out.f);
  }
}

void BM_TrivialThroughGate(benchmark::State& state) {
  Trivial t;
  RunOptions ro;
  ro.budget = 1L << 62;
  Tracker gate(t, ro);
  const std::vector<Eigen::VectorXd> points = points_in(gate.lower(), gate.upper());
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(gate.evaluate(points[i++ % points.size()]).f);
}

void BM_ExactRecheck(benchmark::State& state) {
  Setup s = make(PerformanceIndex::IAE);
  Eigen::VectorXd x;
  for (const ReferenceValue& r : s.problem.references)
    if (r.controller == "PID" && r.formulation == "F5")
      x = Eigen::Map<const Eigen::VectorXd>(r.gains.data(), static_cast<Eigen::Index>(r.gains.size()));
  if (x.size() != 3) {
    state.SkipWithError("no PID F5 reference in two_dof_colocated_tau5");
    return;
  }
  BatchPool pool(static_cast<int>(state.range(0)));
  Fitness out;
  for (auto _ : state) {
    pool.run_one([&] { s.objective->confirm(x, out); });
    benchmark::DoNotOptimize(out.f);
  }
}

}  // namespace

BENCHMARK(BM_ExactRecheck)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_TrivialDirect);
BENCHMARK(BM_TrivialThroughGate);
BENCHMARK(BM_FitnessDirect);
BENCHMARK(BM_ThroughGate);
BENCHMARK(BM_ThroughGateBatch)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
