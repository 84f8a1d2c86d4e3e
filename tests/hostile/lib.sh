# Helpers of the hostile-input tests (sourced by run_hostile.sh; every case is one call).
# Each case states its correct outcome: expect_error (one line "receptune: error: ..." with the
# reason, exit 1 or 2), expect_output / expect_ok (a result, no NaN), expect_verdict (the verdict
# AND, where the tool prints the closed-loop roots, the same answer from them), expect_close (a
# figure against an independent one: a scaling identity, the built-in structure, the roots).
report() {  # name, ok(0/1), detail; HOSTILE_VERBOSE=1 also prints what every passing case said
  if [ "$2" = 0 ]; then
    pass=$((pass + 1))
    if [ "${HOSTILE_VERBOSE:-0}" = 1 ]; then echo "ok $1: $(head -c 200 err.txt 2> /dev/null)"; fi
  else fail=$((fail + 1)); echo "FAIL $1: $3"; fi
}

# expect_error NAME PATTERN CMD...: one-line error containing PATTERN, exit 1 or 2.
expect_error() {
  local name=$1 pattern=$2
  shift 2
  timeout "$LIMIT" "$@" > out.txt 2> err.txt < /dev/null
  local rc=$?
  local lines
  lines=$(wc -l < err.txt)
  if [ "$rc" -ge 124 ]; then report "$name" 1 "exit $rc (timeout or signal); stderr: $(head -c 300 err.txt)"
  elif [ "$rc" != 1 ] && [ "$rc" != 2 ]; then report "$name" 1 "exit $rc, expected 1 or 2; stderr: $(head -c 300 err.txt)"
  elif [ "$lines" != 1 ] || ! head -1 err.txt | grep -q '^receptune: error: '; then
    report "$name" 1 "stderr is not one 'receptune: error:' line: $(head -c 300 err.txt)"
  elif ! grep -qF -- "$pattern" err.txt; then report "$name" 1 "error lacks '$pattern': $(cat err.txt)"
  else report "$name" 0 ""; fi
}

# expect_output NAME PATTERN CMD...: exit 0 (or 1 for "no feasible design"), PATTERN in stdout,
# no NaN anywhere in the output (lines matching $NAN_OK excepted: a message quoting a bad value).
expect_output() {
  local name=$1 pattern=$2
  shift 2
  timeout "$LIMIT" "$@" > out.txt 2> err.txt < /dev/null
  local rc=$?
  if [ "$rc" -ge 124 ]; then report "$name" 1 "exit $rc (timeout or signal)"
  elif [ "$rc" -gt 1 ]; then report "$name" 1 "exit $rc: $(head -c 300 err.txt)"
  elif grep -v -e "${NAN_OK:-^\$never}" out.txt | grep -qiw -e nan -e -nan; then report "$name" 1 "NaN in the output: $(grep -iw nan out.txt | head -2)"
  elif ! grep -qF -- "$pattern" out.txt; then report "$name" 1 "output lacks '$pattern': $(head -c 400 out.txt)"
  else report "$name" 0 ""; fi
}

matrices() {  # M C K b l delay [extra]
  printf 'delay = %s\n%b\n[plant]\ntype = "matrices"\nM = %s\nC = %s\nK = %s\nb = %s\nl = %s\n' "$6" "${7:-}" "$1" "$2" "$3" "$4" "$5"
}
GOOD_PLANT='[plant]\ntype = "matrices"\nM = [[1.0]]\nC = [[0.01]]\nK = [[5.0]]\nb = [1.0]\n'
good() { printf "delay = 0.1\n%b%b" "${1:-}" "$GOOD_PLANT"; }

measured() { printf 'delay = 0.1\n[plant]\ntype = "measured"\nfrf = "%s"\nrhp_poles = %s\n' "$1" "${2:-0}"; }
frf_exact() {  # w_lo w_hi N: H = 1/(5 - w^2 + 0.01 j w), log-spaced rows
  awk -v a="$1" -v b="$2" -v n="$3" 'BEGIN { for (i = 0; i < n; ++i) { w = a * exp(log(b / a) * i / (n - 1));
    d = (5 - w * w) ^ 2 + (0.01 * w) ^ 2; printf "%.17g,%.17g,%.17g\n", w, (5 - w * w) / d, -0.01 * w / d } }'
}
# suite NAME SEEDS EVALUATIONS PROBLEM OPTIMIZER [EXTRA]: a one-cell suite (RE, F1).
suite() {
  printf 'name = "%s"\nseeds = %s\n[budget]\nevaluations = %s\n[[cells]]\nproblem = "%s"\ncontroller = "RE"\nformulation = "F1"\noptimizers = ["%s"]\n%b' \
    "${1:-t}" "${2:-[1]}" "${3:-50}" "${4:-mass_spring_1dof}" "${5:-pso}" "${6:-}"
}
# expect_ok NAME CMD...: exit 0, no NaN in stdout.
expect_ok() {
  local name=$1
  shift
  timeout "$LIMIT" "$@" > out.txt 2> err.txt < /dev/null
  local rc=$?
  if [ "$rc" != 0 ]; then report "$name" 1 "exit $rc: $(head -c 300 err.txt)"
  elif grep -qiw -e nan -e -nan out.txt; then report "$name" 1 "NaN in the output"
  else report "$name" 0 ""; fi
}

# verdict_matches GOT WANT: GOT is WANT, or WANT followed by " (reason)"; WANT ending in '*' is a prefix.
verdict_matches() {
  case "$2" in
    *'*') [ "${1#"${2%'*'}"}" != "$1" ] ;;
    *) [ "$1" = "$2" ] || [ "${1%% (*}" = "$2" ] ;;
  esac
}

# expect_verdict NAME VERDICT CMD...: exit 0, "verdict: VERDICT" (a word, not a prefix of another
# verdict), no NaN; where the output has the closed-loop roots, their spectral abscissa must say
# the same (STABLE <=> abscissa < 0): the Nyquist count checked against the root-based analysis.
expect_verdict() {
  local name=$1 verdict=$2
  shift 2
  timeout "$LIMIT" "$@" > out.txt 2> err.txt < /dev/null
  local rc=$?
  local got abscissa
  got=$(sed -n 's/^verdict: *//p' out.txt | head -1)
  abscissa=$(sed -n 's/^spectral abscissa: *\([-+0-9.eE]*\).*/\1/p' out.txt | head -1)
  if [ "$rc" -ge 124 ]; then report "$name" 1 "exit $rc (timeout or signal)"
  elif [ "$rc" != 0 ]; then report "$name" 1 "exit $rc: $(head -c 300 err.txt)"
  elif grep -qiw -e nan -e -nan out.txt; then report "$name" 1 "NaN in the output: $(grep -iw nan out.txt | head -2)"
  elif ! verdict_matches "$got" "$verdict"; then report "$name" 1 "verdict '$got', expected '$verdict'"
  elif [ -n "$abscissa" ] && ! awk -v a="$abscissa" -v v="$verdict" 'BEGIN { exit !((v ~ /^STABLE/) == (a < 0)) }'; then
    report "$name" 1 "verdict $verdict but the roots' spectral abscissa is $abscissa"
  else report "$name" 0 ""; fi
}

# field FILE PREFIX: the first number after PREFIX at the start of a line of FILE.
field() { sed -n "s/^$2 *\([-+0-9.eE]*\).*/\1/p" "$1" | head -1; }

# expect_close NAME GOT WANT RELTOL: |GOT - WANT| <= RELTOL |WANT| (both numbers).
expect_close() {
  if [ -z "$2" ] || [ -z "$3" ]; then report "$1" 1 "missing figure (got '$2', want '$3')"
  elif awk -v g="$2" -v w="$3" -v t="$4" 'BEGIN { d = g - w; if (d < 0) d = -d; a = w < 0 ? -w : w; exit !(d <= t * a) }'; then
    report "$1" 0 ""
  else report "$1" 1 "got $2, want $3 (relative tolerance $4)"; fi
}
