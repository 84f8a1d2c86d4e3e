"""scipy.optimize.differential_evolution as a receptune optimizer, beside the built-in `de`.

    PYTHONPATH=build/python python3 examples/python/scipy_de.py [--budget N] [--seeds K] [--out DIR]

Registers "scipy-de" (docs/python.md, "Python optimizers"), then on one cell (a PID for
two_dof_tau05, formulation F5 with the IAE objective) runs it and the built-in `de`
  1. through receptune.design, with the same seed and budget, and
  2. through receptune.bench, on a suite with `optimizers = ["de", "scipy-de"]`,
and prints what the exact analysis verified for each. Every point scipy asks for goes through
the run's counting gate, so both optimizers get the same budget, seeding included; the script
checks that the gate's count is the points scipy asked for plus the design's seeds, and exits
non-zero if it is not. Exit code 77 (and a message) when scipy is not installed.
"""
import argparse
import pathlib
import shutil
import sys
import tempfile

try:
    import numpy as np
    from scipy.optimize import differential_evolution
except ImportError as e:  # pragma: no cover - depends on the machine
    print(f"scipy_de.py: skipped: {e} (Debian: python3-scipy)")
    sys.exit(77)

import receptune


class ScipyDE:
    """differential_evolution on the gate's scalar fitness (f when feasible, else the penalty:
    receptune's constraints are handled as for every optimizer without constraints). Vectorized:
    scipy hands a whole generation to fitness_batch, which the gate evaluates on the run's threads.
    scipy's own stopping rule (tol) can end the run; otherwise the gate's budget does."""

    def __init__(self, popsize=15, mutation=0.8, recombination=0.7, strategy="best1bin", tol=0.01,
                 polish=False):
        self.options = dict(popsize=popsize, mutation=mutation, recombination=recombination, strategy=strategy,
                            tol=tol, polish=polish)

    def minimize(self, problem):
        asked = ScipyDE.asked_by_seed[problem.seed] = {"answered": 0, "refused_batch": 0}

        def fitness(X):  # X: (dimension, S) in scipy's vectorized convention
            points = np.atleast_2d(np.asarray(X).T)
            try:
                values = problem.fitness_batch(points).fitness
            except receptune.BudgetExhausted:
                asked["refused_batch"] = len(points)  # evaluated only up to the budget
                raise
            asked["answered"] += len(points)
            return values

        result = differential_evolution(fitness, problem.bounds, seed=problem.seed, maxiter=10**6,
                                        vectorized=True, updating="deferred", **self.options)
        return {"status": "converged" if result.success else "finished", "message": f"scipy: {result.message}"}

    asked_by_seed = {}  # seed -> points scipy got answers for, and the batch the budget cut (the example's check)


OPTIONS = {"popsize": 15, "mutation": 0.8, "recombination": 0.7, "strategy": "best1bin", "tol": 0.01,
           "polish": False}

CELL = dict(problem="two_dof_tau05", controller="PID", formulation="F5", objective="iae")


def show(label, d):
    verdict = "stable" if d["stable"] else "UNSTABLE"
    ok = "meets" if d["success"] else "does not meet"
    print(f"  {label:9s} IAE {d['iae']:.6g}  Ms {d['ms']:.4f} ({ok} the constraints, {verdict})  "
          f"evaluations {d['evaluations']} (seeding {d['seeding_evaluations']})  status {d['status']}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=3000)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--out", default=None, help="bench folder (default: a temporary one)")
    args = ap.parse_args()

    receptune.register_optimizer("scipy-de", ScipyDE, options=OPTIONS,
                                 description="scipy.optimize.differential_evolution (vectorized)")
    failures = 0

    print(f"design: {CELL['problem']} / {CELL['controller']} / {CELL['formulation']}-{CELL['objective']}, "
          f"budget {args.budget}, seed 1")
    for name in ("de", "scipy-de"):
        ScipyDE.asked_by_seed.clear()
        d = receptune.design(CELL["problem"], CELL["controller"], name, CELL["formulation"], CELL["objective"],
                             seed=1, budget=args.budget)
        show(name, d)
        # The verified figures are the exact analysis of the returned gains, not the search's belief.
        a = receptune.analyze(CELL["problem"], CELL["controller"], d["gains"])
        assert a["ms"] == d["ms"] and a["stable"] == d["stable"]
        if name == "scipy-de":
            counted = d["evaluations"] - d["seeding_evaluations"]
            asked = ScipyDE.asked_by_seed[1]
            # Every answered point is counted; of the batch the budget cut, fewer than all (the
            # points up to the budget) are; nothing past the budget.
            cut = counted - asked["answered"]
            exact = cut == 0 if not asked["refused_batch"] else 0 <= cut < asked["refused_batch"]
            if not exact or d["evaluations"] > args.budget:
                print(f"  COUNT MISMATCH: gate {counted}, scipy {asked}")
                failures += 1
            else:
                print(f"  scipy got answers for {asked['answered']} points"
                      + (f" and was refused {asked['refused_batch'] - cut} of a last batch of {asked['refused_batch']}"
                         if asked["refused_batch"] else "")
                      + f"; the gate counted {counted} (+ {d['seeding_evaluations']} seeds = {d['evaluations']}"
                      f" of {args.budget})")

    out = pathlib.Path(args.out) if args.out else pathlib.Path(tempfile.mkdtemp(prefix="scipy-de-bench-"))
    out.mkdir(parents=True, exist_ok=True)
    suite = out / "suite.toml"
    suite.write_text(f"""name = "scipy-de-vs-de"
seeds = {list(range(1, args.seeds + 1))}
[budget]
evaluations = {args.budget}
[[cells]]
problem = "{CELL['problem']}"
controller = "{CELL['controller']}"
formulation = "{CELL['formulation']}-{CELL['objective'].upper()}"
optimizers = ["de", "scipy-de"]
""")
    print(f"\nbench: {suite} -> {out / 'runs'}")
    receptune.bench(suite, out / "runs", jobs=2, resume=(out / "runs" / "runs.jsonl").exists())
    records = receptune.bench_records(out / "runs")
    if not isinstance(records, list):
        records = records.to_dict("records")
    for name in ("de", "scipy-de"):
        mine = sorted((r for r in records if r["optimizer"] == name), key=lambda r: r["seed"])
        for r in mine:
            if r["evaluations"] > args.budget:
                print(f"  BUDGET EXCEEDED: {name} seed {r['seed']}: {r['evaluations']}")
                failures += 1
        iae = [r["iae"] for r in mine if r["success"]]
        print(f"  {name:9s} {len(mine)} runs, {len(iae)} feasible, median verified IAE "
              f"{np.median(iae) if iae else float('nan'):.6g}, evaluations {[r['evaluations'] for r in mine]}")
    if args.out:
        print(f"summary: {out / 'runs' / 'summary.md'}")
    else:
        shutil.rmtree(out)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
