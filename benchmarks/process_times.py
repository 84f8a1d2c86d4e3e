#!/usr/bin/python3
"""Whole-process times of `receptune design`: wall and CPU (user + sys) per run, best of R runs,
pictures included (as a user runs it) and without them (--no-plots).

    /usr/bin/python3 benchmarks/process_times.py [--receptune build/receptune] [--repeats 5]
        [-- PROBLEM --controller C [design options...]]

Default case: mass_spring_1dof --controller RD --formulation F2 (the default optimizer).
On a shared machine the wall time includes waiting for a core; the CPU time does not.
"""
import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def one_run(cmd):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if r.returncode not in (0, 1):  # 1: no feasible design, still a complete run
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr.strip()}")
    return wall, cpu


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--receptune", default=os.path.join(os.path.dirname(HERE), "build", "receptune"))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("case", nargs="*")
    a = ap.parse_args()
    case = a.case or ["mass_spring_1dof", "--controller", "RD", "--formulation", "F2"]
    with tempfile.TemporaryDirectory() as out:
        for label, extra in (("with pictures", []), ("--no-plots", ["--no-plots"])):
            cmd = [a.receptune, "design", *case, "--out", out, *extra]
            runs = [one_run(cmd) for _ in range(a.repeats)]
            wall = min(w for w, _ in runs)
            cpu = min(c for _, c in runs)
            print(f"design {' '.join(case)} ({label}): best of {a.repeats}: wall {1e3 * wall:.1f} ms, "
                  f"cpu {1e3 * cpu:.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
