"""What the Python module adds on top of the C++ work, per call (a measurement, not a test).

    PYTHONPATH=build/python python3 benchmarks/python_overhead.py build/benchmarks/bench_python_overhead

1. `receptune.analyze(p, "RE", gains)` on mass_spring_1dof (a loaded Problem, gains as a list)
   against the same work in C++ (BM_AnalyzeCall: problem copy, loop, checks, verification, JSON);
2. a Python optimizer's `problem.fitness(x)` (one counted evaluation through the run's gate)
   against Tracker::evaluate on the same objective in C++ (BM_GateEvaluate), and
   `problem.fitness_batch(X)` per point (batch of 100, threads=1).
Each Python figure is the median of 7 repeats of many calls; the C++ figures are Google
Benchmark's (3 repetitions, median). Prints both, the difference and the ratio.
"""
import json
import statistics
import subprocess
import sys
import time

import numpy as np

import receptune

GAINS = [-2.6097, -5.9599]


def cpp_figures(binary):
    out = subprocess.run([binary, "--benchmark_format=json", "--benchmark_repetitions=3",
                          "--benchmark_report_aggregates_only=true"], capture_output=True, text=True, check=True)
    figures = {}
    for b in json.loads(out.stdout)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            scale = {"us": 1e-6, "ms": 1e-3, "ns": 1e-9}[b["time_unit"]]
            figures[b["run_name"]] = b["real_time"] * scale
    return figures


def median_per_call(fn, calls, repeats=7):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn(calls)
        times.append((time.perf_counter() - t) / calls)
    return statistics.median(times)


def python_analyze(calls):
    p = receptune.load_problem("mass_spring_1dof")
    def run(n):
        for _ in range(n):
            receptune.analyze(p, "RE", GAINS)
    return median_per_call(run, calls)


class Timer:
    """A Python optimizer that times its fitness calls at one point (the published RE gains)."""
    result = {}

    def __init__(self, calls=20000, batch=0):
        self.calls, self.batch = calls, batch

    def minimize(self, problem):
        x = np.array(GAINS)
        if self.batch:
            X = np.tile(x, (self.batch, 1))
            def run(n):
                for _ in range(n // self.batch):
                    problem.fitness_batch(X)
        else:
            def run(n):
                for _ in range(n):
                    problem.fitness(x)
        Timer.result[self.batch] = median_per_call(run, self.calls)


def python_fitness(batch):
    calls = 20000
    receptune.register_optimizer("timer", Timer, options={"calls": calls, "batch": batch}, replace=True)
    receptune.design("mass_spring_1dof", "RE", "timer", budget=8 * calls + 1000, seeding="none", threads=1,
                     optimizer_options={"batch": batch})
    return Timer.result[batch]


def main():
    binary = sys.argv[1] if len(sys.argv) > 1 else "build/benchmarks/bench_python_overhead"
    cpp = cpp_figures(binary)
    rows = [("analyze() call", python_analyze(2000), cpp["BM_AnalyzeCall"]),
            ("fitness(x) through the gate", python_fitness(0), cpp["BM_GateEvaluate"]),
            ("fitness_batch(X), per point (100)", python_fitness(100), cpp["BM_GateEvaluate"])]
    print(f"{'':36s} {'Python':>10s} {'C++':>10s} {'added':>10s} {'ratio':>7s}")
    for name, py, c in rows:
        print(f"{name:36s} {py * 1e6:8.2f}us {c * 1e6:8.2f}us {(py - c) * 1e6:8.2f}us {py / c:7.3f}")


if __name__ == "__main__":
    main()
