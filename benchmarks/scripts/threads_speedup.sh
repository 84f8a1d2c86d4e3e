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
# Virtual cores need not run at one speed (a host core shared with another guest runs this work
# up to 2x slower, and which core is slow changes): each pair is therefore followed by a 1-thread
# run pinned to each of the first two cores (taskset), and the 2-thread wall is compared with the
# mean of the two (what an unpinned 1-thread run takes on average) and with the faster one (the
# conservative figure: a 2-thread run on cores of speeds a >= b is at most (a + b) / a faster).
# Cores may also slow each other down when both are busy (a host sharing them): two independent
# 1-thread runs are then started together, and 2 x (the mean pinned 1-thread wall) / (the later
# one's wall) is what the machine itself gives two cores' worth of this work at that moment, the
# ceiling of the 2-thread run; its speed-up over that ceiling is the threads' own efficiency.
# Usage: threads_speedup.sh BINARY [BUDGET] [REPS]
set -eu
bin="$1"; budget="${2:-6000}"; reps="${3:-5}"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for opt in de pso; do
  python3 - "$bin" "$opt" "$budget" "$reps" <<'PY'
import json, statistics, subprocess, sys, tempfile
binary, opt, budget, reps = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
wall, cpu, results, pinned, both = {1: [], 2: []}, {1: [], 2: []}, {}, [], []
def start(threads, prefix=()):
    return subprocess.Popen(list(prefix) + [binary, "design", "two_dof_colocated_tau5", "--controller", "PID",
                            "--formulation", "F5", "--objective", "iae", "--optimizer", opt, "--budget", budget,
                            "--seed", "1", "--stop-rules", "off", "--threads", str(threads), "--json", "--no-plots",
                            "--quiet", "--out", tempfile.mkdtemp()], stdout=subprocess.PIPE, text=True)
def finish(process):
    return json.loads(process.communicate()[0])
for _ in range(reps):
    for threads in (1, 2):
        j = finish(start(threads))
        wall[threads].append(j["cost"]["wall_seconds"])
        cpu[threads].append(j["cost"]["cpu_seconds"])
        results[threads] = (j["gains"], j["history"], j["cost"]["evaluations"], j["cost"]["simulations"],
                            j["cost"]["assessments"], j["cost"]["exact_checks"])
    pinned.append([finish(start(1, ("taskset", "-c", str(c))))["cost"]["wall_seconds"] for c in (0, 1)])
    pair = [start(1), start(1)]
    both.append(max(finish(p)["cost"]["wall_seconds"] for p in pair))
m1, m2 = statistics.median(wall[1]), statistics.median(wall[2])
b1, b2 = min(wall[1]), min(wall[2])
pairs = sorted(a / b for a, b in zip(wall[1], wall[2]))
print("%s: budget %s, %d pairs; search wall median %.3f / %.3f s, minimum %.3f / %.3f s (1 / 2 threads); "
      "speed-up of medians %.2fx, of minima %.2fx, per-pair ratios %.2f..%.2f; CPU median %.3f / %.3f s; "
      "identical results: %s"
      % (opt, budget, reps, m1, m2, b1, b2, m1 / m2, b1 / b2, pairs[0], pairs[-1],
         statistics.median(cpu[1]), statistics.median(cpu[2]), results[1] == results[2]))
mean = sorted(0.5 * (a + b) / w for (a, b), w in zip(pinned, wall[2]))
fast = sorted(min(a, b) / w for (a, b), w in zip(pinned, wall[2]))
skew = statistics.median(max(a, b) / min(a, b) for a, b in pinned)
ceiling = sorted((a + b) / t for (a, b), t in zip(pinned, both))
efficiency = sorted(0.5 * t / w for t, w in zip(both, wall[2]))  # (speed-up over the mean core) / ceiling
print("%s: 1 thread pinned to core 0 / 1, median %.3f / %.3f s (slower core %.2fx the faster, median per pair); "
      "2 threads vs the mean of the two cores: median %.2fx (%.2f..%.2f), vs the faster core: median %.2fx (%.2f..%.2f)"
      % (opt, statistics.median(p[0] for p in pinned), statistics.median(p[1] for p in pinned), skew,
         statistics.median(mean), mean[0], mean[-1], statistics.median(fast), fast[0], fast[-1]))
print("%s: two independent 1-thread runs at once: the machine gives median %.2fx (%.2f..%.2f); "
      "the 2-thread speed-up over the mean core is median %.0f %% of that (%.0f..%.0f %%)"
      % (opt, statistics.median(ceiling), ceiling[0], ceiling[-1], 100 * statistics.median(efficiency),
         100 * efficiency[0], 100 * efficiency[-1]))
PY
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
