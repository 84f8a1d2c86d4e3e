#!/usr/bin/env bash
# Is a GA difference between two receptune binaries more than seed noise? Runs the GA with its
# defaults on one cell for seeds 1..N with both binaries and compares the verified figures (IAE
# for F3/F5, min|1+L| for F1/F2): medians, the Hodges-Lehmann shift (median of all new - old
# differences) and a two-sided Mann-Whitney U test (normal approximation with tie correction).
# Usage: ga_seed_statistics.sh OLD_BINARY NEW_BINARY PROBLEM CONTROLLER FORMULATION [N]
# NEW_OPTIONS="--option feasible_stop=on" passes options to the new binary only (e.g. the old
# default stopping rule, to compare at equal rules).
set -eu
old="$1"; new="$2"; problem="$3"; controller="$4"; formulation="$5"; n="${6:-20}"
run() {  # binary seed [options] -> verified figure
  local b="$1" s="$2"; shift 2
  "$b" design "$problem" --controller "$controller" --optimizer ga --formulation "$formulation" --seed "$s" "$@" \
    --json --no-plots --quiet --out "$(mktemp -d)" 2>/dev/null | python3 -c '
import json, sys
j = json.loads(sys.stdin.read() or "{}")
v = j.get("iae") if sys.argv[1] in ("F3", "F5") else j.get("min_distance")
print(v if v is not None and j.get("success") else "nan")' "$formulation"
}
a=(); b=()
for s in $(seq 1 "$n"); do a+=("$(run "$old" "$s")"); b+=("$(run "$new" "$s" ${NEW_OPTIONS:-})"); done
python3 - "${a[*]}" "${b[*]}" "$problem $controller $formulation" <<'PY'
import math, statistics, sys
old = [float(v) for v in sys.argv[1].split()]
new = [float(v) for v in sys.argv[2].split()]
print(sys.argv[3], "seeds 1..%d" % len(old))
print("old:", " ".join("%.6g" % v for v in old))
print("new:", " ".join("%.6g" % v for v in new))
old = [v for v in old if not math.isnan(v)]; new = [v for v in new if not math.isnan(v)]
m, k = len(old), len(new)
pooled = sorted([(v, 0) for v in old] + [(v, 1) for v in new])
ranks, i = [0.0] * len(pooled), 0
ties = 0.0
while i < len(pooled):
    j = i
    while j + 1 < len(pooled) and pooled[j + 1][0] == pooled[i][0]: j += 1
    for t in range(i, j + 1): ranks[t] = (i + j) / 2 + 1
    c = j - i + 1; ties += c ** 3 - c; i = j + 1
r_new = sum(r for r, (_, g) in zip(ranks, pooled) if g == 1)
u = r_new - k * (k + 1) / 2
mu = m * k / 2
sigma = math.sqrt(m * k / 12 * ((m + k + 1) - ties / ((m + k) * (m + k - 1))))
z = (u - mu) / sigma if sigma > 0 else 0.0
p = math.erfc(abs(z) / math.sqrt(2))
shift = statistics.median([y - x for x in old for y in new])
print("median old %.6g, new %.6g; Hodges-Lehmann shift new - old %.3g (%.3g %%); "
      "Mann-Whitney U = %.1f, z = %.2f, two-sided p = %.3f; new better in %d of %d pairs"
      % (statistics.median(old), statistics.median(new), shift, 100 * shift / statistics.median(old), u, z, p,
         sum(1 for x in old for y in new if y < x), m * k))
PY
