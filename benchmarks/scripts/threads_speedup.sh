#!/usr/bin/env bash
# Wall time of the search (cost.wall_seconds: seeding + search, the part the threads run) with
# `design --threads 1` and `--threads 2` for de and pso on two_dof_colocated_tau5 PID F5-IAE,
# REPS interleaved repetitions each; prints the medians, their ratio, the results' identity and
# the load average before and after (the ratio means something only on an otherwise idle machine).
# Usage: threads_speedup.sh BINARY [BUDGET] [REPS]
set -eu
bin="$1"; budget="${2:-6000}"; reps="${3:-5}"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for opt in de pso; do
  python3 - "$bin" "$opt" "$budget" "$reps" <<'PY'
import json, statistics, subprocess, sys, tempfile
binary, opt, budget, reps = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
times, results = {1: [], 2: []}, {}
for _ in range(reps):
    for threads in (1, 2):
        out = subprocess.run([binary, "design", "two_dof_colocated_tau5", "--controller", "PID", "--formulation", "F5",
                              "--objective", "iae", "--optimizer", opt, "--budget", budget, "--seed", "1",
                              "--threads", str(threads), "--json", "--no-plots", "--quiet", "--out", tempfile.mkdtemp()],
                             capture_output=True, text=True).stdout
        j = json.loads(out)
        times[threads].append(j["cost"]["wall_seconds"])
        results[threads] = (j["gains"], j["history"], j["cost"]["evaluations"], j["cost"]["simulations"])
m1, m2 = statistics.median(times[1]), statistics.median(times[2])
print("%s: budget %s, median search wall %.3f s (1 thread) / %.3f s (2 threads): speed-up %.2fx; identical results: %s"
      % (opt, budget, m1, m2, m1 / m2, results[1] == results[2]))
PY
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
