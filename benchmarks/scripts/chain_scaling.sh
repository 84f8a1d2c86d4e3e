#!/usr/bin/env bash
# The chain's size limit (docs/problem-format.md, type = "chain"): for each n, the chain_200
# problem with n masses; `analyze` with PID gains 1, 0.1, 1 and a PID design (pso, --budget 200,
# one thread), each timed by /usr/bin/time: wall seconds, CPU seconds (user + system) and peak
# resident memory (MiB). The documented limit is the largest n whose two runs both stay within
# 60 s and 2 GiB.
# Usage: chain_scaling.sh BINARY [N...]     (default N: 50 100 200 400 800)
set -u
bin=$(readlink -f "$1"); shift
src=$(cd "$(dirname "$0")/../.." && pwd)
ns=("$@"); [ ${#ns[@]} -gt 0 ] || ns=(50 100 200 400 800)
t=$(mktemp -d); trap 'rm -rf "$t"' EXIT
measure() {  # label, command...
  local label=$1; shift
  /usr/bin/time -f "%e %U %S %M" -o "$t/time" timeout 600 "$@" > "$t/out" 2>&1
  local rc=$?
  read -r wall user sys rss < <(tail -1 "$t/time")
  awk -v l="$label" -v w="$wall" -v u="$user" -v s="$sys" -v r="$rss" -v rc="$rc" \
    'BEGIN { printf "%-18s wall %7.1f s  cpu %7.1f s  peak %7.0f MiB  exit %s\n", l, w, u + s, r / 1024, rc }'
}
for n in "${ns[@]}"; do
  sed "s/^n = .*/n = $n/; s/^description = .*/description = \"chain of $n masses\"/" \
    "$src/benchmarks/problems/chain_200.toml" > "$t/chain_$n.toml"
  measure "n = $n analyze" "$bin" analyze "$t/chain_$n.toml" --controller PID --gains 1,0.1,1
  measure "n = $n design" "$bin" design "$t/chain_$n.toml" --controller PID --optimizer pso --budget 200 \
    --threads 1 --no-plots --out "$t/design_$n"
done
