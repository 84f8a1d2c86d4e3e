#!/usr/bin/env bash
# Hostile inputs against the receptune tool, by category (one file each, sourced here):
#   problems  malformed or extreme problem files and FRF CSV files
#   cli       bad command lines, options at and past every range limit
#   suites    bench suites and runs.jsonl files
#   plugins   files that are no plugins, plugins that throw, return garbage or break the contract
#   numeric   numeric abuse whose verdicts are checked against an independent figure
# Every bad input must end in exactly one line "receptune: error: ..." on stderr and exit code 1
# or 2 -- never a signal, an internal error, a hang (each case runs under `timeout`) or a NaN in
# the output; the numeric-abuse cases must give the right verdict (lib.sh).
#   bash tests/hostile/run_hostile.sh RECEPTUNE [SOURCE_DIR [PLUGIN_DIR [CATEGORY...]]]
# PLUGIN_DIR holds the test plugins (build/tests/plugins); without it the plugin cases that need
# them are skipped. Prints "hostile inputs (CATEGORY): N passed, M failed" per category.
set -uo pipefail
HERE=$(dirname "$(readlink -f "$0")")
R=$(readlink -f "${1:?usage: run_hostile.sh RECEPTUNE [SOURCE_DIR [PLUGIN_DIR [CATEGORY...]]]}")
SRC=$(readlink -f "${2:-$HERE/../..}")
PLUGINS=${3:-}
[ -n "$PLUGINS" ] && PLUGINS=$(readlink -f "$PLUGINS")
shift $(( $# < 3 ? $# : 3 ))
CATEGORIES=${*:-problems cli suites plugins numeric}
T=$(mktemp -d "${TMPDIR:-/tmp}/receptune-hostile.XXXXXX")
trap 'rm -rf "$T"' EXIT
LIMIT=${HOSTILE_TIMEOUT:-30}
source "$HERE/lib.sh"
total_fail=0
for category in $CATEGORIES; do
  pass=0
  fail=0
  mkdir -p "$T/$category"
  cd "$T/$category" || exit 1
  source "$HERE/$category.sh"
  echo "hostile inputs ($category): $pass passed, $fail failed"
  total_fail=$((total_fail + fail))
done
[ "$total_fail" = 0 ]
