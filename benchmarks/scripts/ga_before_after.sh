#!/usr/bin/env bash
# GA results on the bundled problems with two receptune binaries (e.g. before / after a change of
# the optimizer boundary): verified objective, evaluations and success per (problem, controller,
# formulation, seed). Usage: ga_before_after.sh OLD_BINARY NEW_BINARY [SEEDS]
# Prints one line per cell: old and new verified figure (IAE for F3/F5, min|1+L| tangency h for
# F1/F2), evaluations, success.
set -u
old="$1"; new="$2"; seeds="${3:-1 2 3}"
cells=(
  "two_dof_colocated_tau5 PID F3" "two_dof_colocated_tau5 PID F5"
  "two_dof_tau05 PID F3" "two_dof_tau05 PIDA F3" "unstable_two_dof_tau05 PID F3"
  "mass_spring_1dof RE F1" "mass_spring_1dof RD F2" "three_dof_tau07 RD F2"
)
figure() {  # binary problem controller formulation seed -> "value evaluations success"
  local out
  out=$("$1" design "$2" --controller "$3" --optimizer ga --formulation "$4" --seed "$5" --json --no-plots \
          --out "$(mktemp -d)" 2>/dev/null)
  python3 -c '
import json,sys
j=json.loads(sys.stdin.read() or "{}")
f=sys.argv[1]
v=j.get("iae") if f in ("F3","F5") else j.get("min_distance")
if v is None: v=j.get("objective_value", float("nan"))
print("%.6g %s %s" % (v, j.get("evaluations"), j.get("success")))' "$4" <<< "$out"
}
printf "%-28s %-5s %-3s %-4s | %-26s | %-26s\n" problem ctrl F seed "old: value evals ok" "new: value evals ok"
for c in "${cells[@]}"; do
  set -- $c
  for s in $seeds; do
    printf "%-28s %-5s %-3s %-4s | %-26s | %-26s\n" "$1" "$2" "$3" "$s" "$(figure "$old" "$1" "$2" "$3" "$s")" \
      "$(figure "$new" "$1" "$2" "$3" "$s")"
  done
done
