#!/usr/bin/env bash
# Wall time of `design --threads 1` and `--threads 2` for de and pso on two_dof_colocated_tau5 PID
# F5-IAE (the default stop rules off, so both run the whole budget): the search (cost.wall_seconds:
# seeding + search, the part the threads run) and the whole process (start to exit, pictures
# written to a fresh folder), REPS repetitions run as interleaved pairs (1 then 2 threads, so slow
# phases of a shared machine hit both alike). BINARY may be several binaries separated by ':'
# (e.g. before:after); they are interleaved too, so an A/B comparison sees the same moments.
# Prints, per optimizer and binary: the median and the minimum wall of each variant, the speed-up
# of the medians and of the minima (the minimum is the least disturbed run), the median and the
# quartiles of the per-pair ratios (each pair ran at nearly the same moment: the statistic least
# moved by a slow phase), the CPU seconds (a second thread that only waits for a core shows as
# wall, not CPU), whether the results are identical, the whole process's time outside the search
# (its serial part: start-up, set-up, verification, pictures, exit), and the load average before
# and after.
# What the machine allows: virtual cores need not run at one speed (a host core shared with
# another guest runs this work up to 2x slower, and which core is slow changes), so each pair is
# followed by a 1-thread run pinned to each of the first two cores (taskset), and the 2-thread
# wall is compared with the mean of the two (what an unpinned 1-thread run takes on average).
# Cores may also slow each other down when both are busy (a host sharing them): two independent
# 1-thread runs are therefore started together, searches and whole processes alike. Their walls
# t0, t1 give what the two cores together do at that moment: 1/t0 + 1/t1 runs per second, so a
# perfectly shared 2-thread run would take 1 / (1/t0 + 1/t1). That is the ceiling of the 2-thread
# run, as a speed-up over the mean pinned core (for the whole process: over its 1-thread run of
# that repetition); the ideal wall divided by the measured 2-thread
# wall is the threads' own efficiency (100 %: nothing lost to the code; for the whole process the
# serial start-up, set-up and output count as lost). On two equal, independent, idle cores the
# ceiling is 2x and the speed-up 2 x the efficiency: that figure is printed as what this code
# would give there (an estimate: it assumes the losses scale with the cores' speed).
# Every repetition is used (no run is dropped); the ranges printed are over all of them. The last
# line per optimizer states the goal (>= 1.7x as the ratio of the median walls, search and whole
# process) and the ceiling of the window beside it.
# Usage: threads_speedup.sh BINARY[:BINARY...] [BUDGET] [REPS]
set -eu
bins="$1"; budget="${2:-6000}"; reps="${3:-5}"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for opt in de pso; do
  python3 - "$bins" "$opt" "$budget" "$reps" <<'PY'
import atexit, json, shutil, statistics, subprocess, sys, tempfile, threading, time
binaries, opt, budget, reps = sys.argv[1].split(":"), sys.argv[2], sys.argv[3], int(sys.argv[4])
scratch = tempfile.mkdtemp(prefix="threads_speedup.")  # every run's --out folder, removed at the end
atexit.register(shutil.rmtree, scratch, True)
def start(binary, threads, prefix=(), plots=False):
    return subprocess.Popen(list(prefix) + [binary, "design", "two_dof_colocated_tau5", "--controller", "PID",
                            "--formulation", "F5", "--objective", "iae", "--optimizer", opt, "--budget", budget,
                            "--seed", "1", "--stop-rules", "off", "--threads", str(threads), "--json", "--quiet",
                            "--out", tempfile.mkdtemp(dir=scratch)] + ([] if plots else ["--no-plots"]),
                            stdout=subprocess.PIPE, text=True)
def finish(process):  # the run's JSON; a run that failed ends the measurement (its time means nothing)
    out = process.communicate()[0]
    if process.returncode != 0:
        sys.exit(f"threads_speedup: `{' '.join(process.args)}` exited with code {process.returncode}")
    return json.loads(out)
def whole(binary, threads):  # the process's wall, pictures written, and the search's within it
    t0 = time.perf_counter()
    j = finish(start(binary, threads, plots=True))
    return time.perf_counter() - t0, j["cost"]["wall_seconds"]
def together(f):  # f() twice at the same moment, each on its own thread; both results
    out = [None, None]
    def run(k):
        out[k] = f()
    ts = [threading.Thread(target=run, args=(k,)) for k in (0, 1)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    return out
def med(v):
    return statistics.median(v)
def quartiles(v):
    q = statistics.quantiles(v, n=4, method="inclusive") if len(v) > 1 else [v[0]] * 3
    return q[0], q[2]
rec = {b: {"wall": {1: [], 2: []}, "cpu": {1: [], 2: []}, "proc": {1: [], 2: []}, "outside": {1: [], 2: []},
           "results": {}, "pinned": [],
           "both": [], "both_proc": []} for b in binaries}
for _ in range(reps):
    for b in binaries:
        r = rec[b]
        for threads in (1, 2):
            j = finish(start(b, threads))
            r["wall"][threads].append(j["cost"]["wall_seconds"])
            r["cpu"][threads].append(j["cost"]["cpu_seconds"])
            r["results"].setdefault(threads, set()).add(json.dumps((j["gains"], j["history"], j["cost"]["evaluations"],
                j["cost"]["simulations"], j["cost"]["assessments"], j["cost"]["exact_checks"])))
        for threads in (1, 2):
            wall, search = whole(b, threads)
            r["proc"][threads].append(wall)
            r["outside"][threads].append(wall - search)
        r["pinned"].append([finish(start(b, 1, ("taskset", "-c", str(c))))["cost"]["wall_seconds"] for c in (0, 1)])
        pair = [start(b, 1), start(b, 1)]
        r["both"].append([finish(p)["cost"]["wall_seconds"] for p in pair])
        r["both_proc"].append(together(lambda: whole(b, 1)[0]))
def report(name, what, w1, w2, both, reference, reference_name):
    pairs = sorted(a / c for a, c in zip(w1, w2))
    lo, hi = quartiles(pairs)
    print("%s: %s wall median %.3f / %.3f s, minimum %.3f / %.3f s (1 / 2 threads); speed-up of medians %.2fx, "
          "of minima %.2fx; per-pair ratios median %.2fx (quartiles %.2f..%.2f, all %.2f..%.2f)"
          % (name, what, med(w1), med(w2), min(w1), min(w2), med(w1) / med(w2), min(w1) / min(w2), med(pairs), lo, hi,
             pairs[0], pairs[-1]))
    ceiling = sorted(m * (1.0 / t0 + 1.0 / t1) for m, (t0, t1) in zip(reference, both))
    eff = sorted(1.0 / (1.0 / t0 + 1.0 / t1) / w for (t0, t1), w in zip(both, w2))
    print("%s: %s, what the machine allows: two independent 1-thread runs at once give median %.2fx %s "
          "(%.2f..%.2f); the 2-thread run reaches median %.0f %% of that ideal (%.0f..%.0f %%), i.e. an estimated "
          "%.2fx on two equal idle cores" % (name, what, med(ceiling), reference_name, ceiling[0], ceiling[-1],
                                             100 * med(eff), 100 * eff[0], 100 * eff[-1], 2 * med(eff)))
    return med(w1) / med(w2), med(ceiling)
for b in binaries:
    r = rec[b]
    name = "%s %s" % (opt, b) if len(binaries) > 1 else opt
    same = len(r["results"][1]) == 1 and r["results"][1] == r["results"][2]
    print("%s: budget %s, %d pairs; CPU median %.3f / %.3f s (1 / 2 threads); identical results: %s"
          % (name, budget, reps, med(r["cpu"][1]), med(r["cpu"][2]), same))
    mean = sorted(0.5 * (a + c) / w for (a, c), w in zip(r["pinned"], r["wall"][2]))
    skew = med(max(a, c) / min(a, c) for a, c in r["pinned"])
    print("%s: search, 1 thread pinned to core 0 / 1, median %.3f / %.3f s (slower core %.2fx the faster, median "
          "per pair); 2 threads vs the mean of the two cores: median %.2fx (%.2f..%.2f)"
          % (name, med(p[0] for p in r["pinned"]), med(p[1] for p in r["pinned"]), skew, med(mean), mean[0], mean[-1]))
    search, search_ceiling = report(name, "search", r["wall"][1], r["wall"][2], r["both"],
                                    [0.5 * (a + c) for a, c in r["pinned"]], "a mean pinned core")
    whole_, whole_ceiling = report(name, "whole process", r["proc"][1], r["proc"][2], r["both_proc"], r["proc"][1],
                                   "its 1-thread run")
    o1, o2 = r["outside"][1], r["outside"][2]
    print("%s: whole process outside the search (start-up, set-up, verification, pictures, exit): median %.1f / "
          "%.1f ms, minimum %.1f / %.1f ms (1 / 2 threads)" % (name, 1e3 * med(o1), 1e3 * med(o2), 1e3 * min(o1),
                                                               1e3 * min(o2)))
    # The goal as stated (1.7x, plain ratio of the median walls), beside what the window allowed.
    print("%s: goal >= 1.7x (ratio of the median walls): search %.2fx (%s), whole process %.2fx (%s); the two cores "
          "of this window allowed %.2fx / %.2fx" % (name, search, "met" if search >= 1.7 else "not met", whole_,
                                                   "met" if whole_ >= 1.7 else "not met", search_ceiling, whole_ceiling))
PY
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
