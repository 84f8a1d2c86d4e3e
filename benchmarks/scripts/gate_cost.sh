#!/usr/bin/env bash
# The gate's counting on the colocated F5-IAE example (docs: cost record): for every optimizer
# configuration of benchmarks/suites/papers.toml, --budget 300, prints cost.evaluations,
# cost.simulations, cost.gradient_evaluations, cost.cpu_seconds; then ten seeds of LD_SLSQP.
# Usage: gate_cost.sh BINARY
set -u
bin="$1"
run() {
  "$bin" design two_dof_colocated_tau5 --controller PID --formulation F5 --objective iae --budget 300 "$@" \
    --json --no-plots --out "$(mktemp -d)" 2>/dev/null |
    python3 -c 'import json,sys; j=json.load(sys.stdin); c=j["cost"]; print(c["evaluations"], c["simulations"], c["gradient_evaluations"], round(c["cpu_seconds"],3), j["status"], round(j["iae"],6))'
}
for cfg in "ga" "pso" "de" "ipopt" "nlopt algorithm=GN_ISRES" "nlopt algorithm=LD_SLSQP" "pagmo algorithm=sga" \
           "pagmo algorithm=pso" "pagmo algorithm=de" "pagmo algorithm=sade" "pagmo algorithm=cmaes"; do
  set -- $cfg
  opt="$1"; shift
  o=(); for kv in "$@"; do o+=(--option "$kv"); done
  echo "$cfg: $(run --optimizer "$opt" "${o[@]}")"
done
echo "LD_SLSQP seeds 1..10 (evaluations simulations gradients cpu status iae):"
for s in 1 2 3 4 5 6 7 8 9 10; do echo "  seed $s: $(run --optimizer nlopt --option algorithm=LD_SLSQP --seed $s)"; done
