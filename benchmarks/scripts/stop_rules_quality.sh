#!/usr/bin/env bash
# Default stopping rules vs the budget as the only stop (design --stop-rules on / off), SEEDS
# seeds 1..SEEDS each, for the built-in optimizers on two bundled problems:
#   mass_spring_1dof RD F2      (2 gains; figure: the verified tangency (min|1+L| - 1/Ms)^2)
#   two_dof_colocated_tau5 PID F5-IAE (3 gains; figure: the verified IAE, best known 7.3369)
# at the default budget (20000) for the first and BUDGET (default 4000) for the second. Prints per
# case: the median verified figure, the median evaluations and search wall time with the rules on
# and off, and how many of the seeds gave a verified design; the ratio of the medians.
# Usage: stop_rules_quality.sh BINARY [SEEDS] [BUDGET]
set -eu
bin="$1"; seeds="${2:-5}"; budget="${3:-4000}"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$bin" "$seeds" "$budget" <<'PY'
import json, statistics, subprocess, sys, tempfile
binary, seeds, budget = sys.argv[1], int(sys.argv[2]), sys.argv[3]
cases = [("mass_spring_1dof", "RD", ["--formulation", "F2"], "20000", lambda j: (j["min_distance"] - 1.0 / j["ms_target"]) ** 2),
         ("two_dof_colocated_tau5", "PID", ["--formulation", "F5", "--objective", "iae"], budget, lambda j: j["iae"])]
optimizers = [("de", []), ("pso", []), ("ipopt", []), ("nlopt-slsqp", ["--option", "algorithm=LD_SLSQP"]),
              ("nlopt-isres", []), ("pagmo-sade", [])]
for problem, controller, formulation, case_budget, figure in cases:
    for label, extra in optimizers:
        opt = label.split("-")[0]
        if label == "pagmo-sade":
            extra = ["--option", "algorithm=sade"]
        row = {}
        for rules in ("on", "off"):
            figs, evals, walls, ok, status = [], [], [], 0, {}
            for seed in range(1, seeds + 1):
                out = subprocess.run([binary, "design", problem, "--controller", controller, *formulation,
                                      "--optimizer", opt, *extra, "--budget", case_budget, "--seed", str(seed),
                                      "--stop-rules", rules, "--threads", "1", "--json", "--no-plots", "--quiet",
                                      "--out", tempfile.mkdtemp()], capture_output=True, text=True).stdout
                j = json.loads(out)
                ok += bool(j["success"])
                figs.append(figure(j))
                evals.append(j["cost"]["evaluations"])
                walls.append(j["cost"]["wall_seconds"])
                status[j["status"]] = status.get(j["status"], 0) + 1
            row[rules] = (statistics.median(figs), statistics.median(evals), statistics.median(walls), ok, status)
        on, off = row["on"], row["off"]
        print("%s %s %s %s: median figure on %.6g / off %.6g; evaluations %d / %d (%.2fx fewer); search wall %.3f / %.3f s; "
              "verified %d / %d of %d; status on %s"
              % (problem, controller, formulation[1], label, on[0], off[0], on[1], off[1], off[1] / max(1, on[1]),
                 on[2], off[2], on[3], off[3], seeds, on[4]))
PY
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
