#!/usr/bin/env bash
# Wall time of the search (cost.wall_seconds: seeding + search, the part the threads run) with
# `design --threads 1` and `--threads 2` for de and pso on two_dof_colocated_tau5 PID F5-IAE
# (the default stop rules off, so both run the whole budget), REPS repetitions run as interleaved
# pairs (1 then 2 threads, so slow phases of a shared machine hit both alike). Prints, per
# optimizer: the median and the minimum wall of each variant, the speed-up of the medians and of
# the minima (the minimum is the least disturbed run: on a loaded machine it is the better
# estimate of what an idle one gives), the range of the per-pair ratios, the CPU seconds (a
# second thread that only waits for a core shows as wall, not CPU), whether the results are
# identical, and the load average before and after (the ratios mean most on an idle machine).
# Usage: threads_speedup.sh BINARY [BUDGET] [REPS]
set -eu
bin="$1"; budget="${2:-6000}"; reps="${3:-5}"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for opt in de pso; do
  python3 - "$bin" "$opt" "$budget" "$reps" <<'PY'
import json, statistics, subprocess, sys, tempfile
binary, opt, budget, reps = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
wall, cpu, results = {1: [], 2: []}, {1: [], 2: []}, {}
for _ in range(reps):
    for threads in (1, 2):
        out = subprocess.run([binary, "design", "two_dof_colocated_tau5", "--controller", "PID", "--formulation", "F5",
                              "--objective", "iae", "--optimizer", opt, "--budget", budget, "--seed", "1",
                              "--stop-rules", "off", "--threads", str(threads), "--json", "--no-plots", "--quiet",
                              "--out", tempfile.mkdtemp()], capture_output=True, text=True).stdout
        j = json.loads(out)
        wall[threads].append(j["cost"]["wall_seconds"])
        cpu[threads].append(j["cost"]["cpu_seconds"])
        results[threads] = (j["gains"], j["history"], j["cost"]["evaluations"], j["cost"]["simulations"],
                            j["cost"]["assessments"], j["cost"]["exact_checks"])
m1, m2 = statistics.median(wall[1]), statistics.median(wall[2])
b1, b2 = min(wall[1]), min(wall[2])
pairs = sorted(a / b for a, b in zip(wall[1], wall[2]))
print("%s: budget %s, %d pairs; search wall median %.3f / %.3f s, minimum %.3f / %.3f s (1 / 2 threads); "
      "speed-up of medians %.2fx, of minima %.2fx, per-pair ratios %.2f..%.2f; CPU median %.3f / %.3f s; "
      "identical results: %s"
      % (opt, budget, reps, m1, m2, b1, b2, m1 / m2, b1 / b2, pairs[0], pairs[-1],
         statistics.median(cpu[1]), statistics.median(cpu[2]), results[1] == results[2]))
PY
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
