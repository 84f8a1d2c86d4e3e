#!/usr/bin/python3
"""The kernel figures in one run: assessment time per grid point and per assessment for every
reference problem x controller, the numpy peer's fitness timed in the same run (ratio printed),
and IAE time per evaluation (every figure, and the IAE alone as an F5-IAE objective asks).

    /usr/bin/python3 benchmarks/kernel_figures.py [--build build] [--min-time 0.5]

Needs the Google Benchmark targets (build/benchmarks/bench_assessment, bench_time_domain).
The numpy peer (benchmarks/numpy_fitness.py) needs Debian's python3-numpy; without it the
ratio is reported as absent. Times are CPU times (the machine may be shared): compare ratios.
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def run_bench(binary, pattern, min_time):
    out = subprocess.run([binary, f"--benchmark_filter={pattern}", f"--benchmark_min_time={min_time}",
                          "--benchmark_format=json", "--benchmark_repetitions=3",
                          "--benchmark_report_aggregates_only=false"],
                         check=True, capture_output=True, text=True).stdout
    best = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("run_type") != "iteration":
            continue
        name = b["run_name"]
        unit = {"ns": 1e-3, "us": 1.0, "ms": 1e3, "s": 1e6}[b["time_unit"]]
        us = b["cpu_time"] * unit
        if name not in best or us < best[name][0]:  # best of the repetitions: least disturbed
            best[name] = (us, b)
    return best


def numpy_peer(points, problem="mass_spring_1dof", controller="RD"):
    r = subprocess.run(["/usr/bin/python3", os.path.join(HERE, "numpy_fitness.py"), problem, controller,
                        str(points), "2000"], capture_output=True, text=True)
    if r.returncode != 0:
        return None, r.stdout.strip() or r.stderr.strip()
    line = next(l for l in r.stdout.splitlines() if l.startswith("numpy plain"))
    return float(line.split("us_per_eval=")[1].split()[0]), line


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(os.path.dirname(HERE), "build"))
    ap.add_argument("--min-time", default="0.5")
    a = ap.parse_args()
    bench = os.path.join(a.build, "benchmarks")
    grid = run_bench(os.path.join(bench, "bench_assessment"), "BM_GridAssessment", a.min_time)
    print("assessment (certified grid, one gain vector)")
    print(f"  {'problem/controller':44s} {'points':>6s} {'us/assess':>10s} {'ns/point':>9s}")
    mine = {}
    for name, (us, b) in grid.items():
        pts = int(b["grid_points"])
        tag = name.split("/", 1)[1]
        print(f"  {tag:44s} {pts:6d} {us:10.2f} {1e3 * us / pts:9.2f}")
        mine[tag] = (us, pts)
    # The peer on a linear pair and on the non-linear PIDF (its q(jw) evaluated at every point).
    for problem, controller in (("mass_spring_1dof", "RD"), ("two_dof_colocated_tau5", "PIDF")):
        rd = mine.get(f"{problem}_{controller}")
        if not rd:
            continue
        for points in (2000, rd[1]):
            peer, line = numpy_peer(points, problem, controller)
            if peer is None:
                print(f"numpy peer absent: {line}")
                break
            print(f"numpy peer, {problem} {controller} F2 fitness on {points} points: {peer:.2f} us/eval; "
                  f"receptune {rd[0]:.2f} us on its {rd[1]}-point certified grid: ratio {peer / rd[0]:.1f}x")
    # BM_Iae: every figure (simulate, the verification); BM_IaeObjective: the IAE alone, what an
    # F5-IAE design's objective asks a run for (the same IAE bits).
    for pattern, title in (("BM_Iae/", "every figure"), ("BM_IaeObjective/", "the IAE alone: the objective's request")):
        iae = run_bench(os.path.join(bench, "bench_time_domain"), pattern, a.min_time)
        print(f"IAE, one evaluation (exact delayed simulation, T = 100 s), {title}")
        for name, (us, b) in iae.items():
            print(f"  {name.split('/', 1)[1]:44s} {int(b['steps']):6d} steps {us:9.2f} us/eval "
                  f"{1e3 * us / b['steps']:7.1f} ns/step")
    return 0


if __name__ == "__main__":
    sys.exit(main())
