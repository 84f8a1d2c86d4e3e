#!/usr/bin/env bash
# Hostile inputs against the receptune tool: malformed problem and CSV files, bad CLI invocations,
# plugin files that are no plugins, and numeric abuse. Every bad input must end in exactly one
# line "receptune: error: ..." on stderr and exit code 1 or 2 -- never a signal, an internal
# error, a hang (each case runs under `timeout`) or a NaN in the output; the numeric-abuse cases
# must give the right verdict.
#   bash tests/hostile/run_hostile.sh path/to/receptune [source-dir]
set -uo pipefail
R=$(readlink -f "${1:?usage: run_hostile.sh RECEPTUNE [SOURCE_DIR]}")
SRC=$(readlink -f "${2:-$(dirname "$0")/../..}")
T=$(mktemp -d "${TMPDIR:-/tmp}/receptune-hostile.XXXXXX")
trap 'rm -rf "$T"' EXIT
cd "$T"
LIMIT=${HOSTILE_TIMEOUT:-30}
pass=0
fail=0

report() {  # name, ok(0/1), detail
  if [ "$2" = 0 ]; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAIL $1: $3"; fi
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
# no NaN anywhere in the output.
expect_output() {
  local name=$1 pattern=$2
  shift 2
  timeout "$LIMIT" "$@" > out.txt 2> err.txt < /dev/null
  local rc=$?
  if [ "$rc" -ge 124 ]; then report "$name" 1 "exit $rc (timeout or signal)"
  elif [ "$rc" -gt 1 ]; then report "$name" 1 "exit $rc: $(head -c 300 err.txt)"
  elif grep -qiw -e nan -e -nan out.txt; then report "$name" 1 "NaN in the output: $(grep -iw nan out.txt | head -2)"
  elif ! grep -qF -- "$pattern" out.txt; then report "$name" 1 "output lacks '$pattern': $(head -c 400 out.txt)"
  else report "$name" 0 ""; fi
}

matrices() {  # M C K b l delay [extra]
  printf 'delay = %s\n%b\n[plant]\ntype = "matrices"\nM = %s\nC = %s\nK = %s\nb = %s\nl = %s\n' "$6" "${7:-}" "$1" "$2" "$3" "$4" "$5"
}
GOOD_PLANT='[plant]\ntype = "matrices"\nM = [[1.0]]\nC = [[0.01]]\nK = [[5.0]]\nb = [1.0]\n'
good() { printf "delay = 0.1\n%b%b" "${1:-}" "$GOOD_PLANT"; }

# ---------------------------------------------------------------- problem files
printf 'delay = 0.1\n[plant\n' > p_syntax.toml;                         expect_error toml-syntax "p_syntax.toml" "$R" analyze ./p_syntax.toml --controller PID --gains 1,1,1
printf '' > p_empty.toml;                                              expect_error empty-file "missing delay" "$R" analyze ./p_empty.toml --controller PID --gains 1,1,1
printf "$GOOD_PLANT" > p_nodelay.toml;                                 expect_error no-delay "missing delay" "$R" analyze ./p_nodelay.toml --controller PID --gains 1,1,1
good | sed 's/delay = 0.1/delay = -1/' > p_negdelay.toml;              expect_error negative-delay "must be >= 0" "$R" analyze ./p_negdelay.toml --controller PID --gains 1,1,1
good | sed 's/delay = 0.1/delay = nan/' > p_nandelay.toml;             expect_error nan-delay "not finite" "$R" analyze ./p_nandelay.toml --controller PID --gains 1,1,1
good | sed 's/delay = 0.1/delay = inf/' > p_infdelay.toml;             expect_error inf-delay "not finite" "$R" analyze ./p_infdelay.toml --controller PID --gains 1,1,1
good | sed 's/delay = 0.1/delay = "x"/' > p_strdelay.toml;             expect_error string-delay "not a number" "$R" analyze ./p_strdelay.toml --controller PID --gains 1,1,1
good 'ms = 1.0\n' > p_ms1.toml;                                         expect_error ms-one "must be > 1" "$R" analyze ./p_ms1.toml --controller PID --gains 1,1,1
good 'typo = 1\n' > p_typo.toml;                                        expect_error unknown-key "typo" "$R" analyze ./p_typo.toml --controller PID --gains 1,1,1
good 'regulation_horizon = 0\n' > p_hor0.toml;                          expect_error horizon-zero "must be > 0" "$R" analyze ./p_hor0.toml --controller PID --gains 1,1,1
good 'x0 = [1, 2]\n' > p_x0.toml;                                       expect_error x0-size "x0 has 2 entries" "$R" analyze ./p_x0.toml --controller PID --gains 1,1,1
good 'name = "../../../x"\n' > p_name.toml;                              expect_error name-escape "must be a plain name" "$R" analyze ./p_name.toml --controller PID --gains 1,1,1
good 'name = ".hidden"\n' > p_name2.toml;                                expect_error name-hidden "must be a plain name" "$R" analyze ./p_name2.toml --controller PID --gains 1,1,1
printf 'delay = 0.1\n[plant]\ntype = "beam"\n' > p_type.toml;           expect_error plant-type "is unknown" "$R" analyze ./p_type.toml --controller PID --gains 1,1,1
printf 'delay = 0.1\nplant = 3\n' > p_plantnum.toml;                    expect_error plant-not-table "missing [plant]" "$R" analyze ./p_plantnum.toml --controller PID --gains 1,1,1
matrices '[[1.0, 0.0]]' '[[0.0]]' '[[1.0]]' '[1.0]' '[1.0]' 0.1 > p_rect.toml;              expect_error m-rectangular "expected square" "$R" analyze ./p_rect.toml --controller PID --gains 1,1,1
matrices '[[1.0]]' '[[0.0]]' '[[1.0, 2.0]]' '[1.0]' '[1.0]' 0.1 > p_ksize.toml;             expect_error k-size "K is 1x2" "$R" analyze ./p_ksize.toml --controller PID --gains 1,1,1
matrices '[[1.0]]' '[[0.0]]' '[[1.0]]' '[1.0, 1.0]' '[1.0]' 0.1 > p_bsize.toml;             expect_error b-size "b has 2 entries" "$R" analyze ./p_bsize.toml --controller PID --gains 1,1,1
matrices '[[1.0]]' '[[0.0]]' '[[1.0]]' '[0.0]' '[1.0]' 0.1 > p_b0.toml;                     expect_error b-zero "actuator b is zero" "$R" analyze ./p_b0.toml --controller PID --gains 1,1,1
matrices '[[1.0]]' '[[0.0]]' '[[1.0]]' '[1.0]' '[0.0]' 0.1 > p_l0.toml;                     expect_error l-zero "sensor l is zero" "$R" analyze ./p_l0.toml --controller PID --gains 1,1,1
matrices '[[0.0]]' '[[0.0]]' '[[0.0]]' '[1.0]' '[1.0]' 0.1 > p_mck0.toml;                   expect_error mck-zero "singular at every s" "$R" analyze ./p_mck0.toml --controller PID --gains 1,1,1
matrices '[[1e308]]' '[[1e308]]' '[[1e308]]' '[1e308]' '[1e308]' 0.1 > p_1e308.toml;        expect_error all-1e308 "outside 1e-100..1e100" "$R" analyze ./p_1e308.toml --controller PID --gains 1,1,1
matrices '[[1.0]]' '[[0.01]]' '[[1e308]]' '[1.0]' '[1.0]' 0.1 > p_k1e308.toml;              expect_error k-1e308 "outside 1e-100..1e100" "$R" analyze ./p_k1e308.toml --controller PID --gains 1,1,1
matrices '[[1e-300]]' '[[0.0]]' '[[1.0]]' '[1.0]' '[1.0]' 0.1 > p_tiny.toml;                expect_error m-1e-300 "outside 1e-100..1e100" "$R" analyze ./p_tiny.toml --controller PID --gains 1,1,1
matrices '[[1.0]]' '[[0.0]]' '[[1e40]]' '[1.0]' '[1.0]' 0.1 > p_fast.toml;                  expect_error mode-1e20 "beyond 1e+13 rad/s" "$R" analyze ./p_fast.toml --controller PID --gains 1,1,1
matrices '[[1.0]]' '[[0.0]]' '[[nan]]' '[1.0]' '[1.0]' 0.1 > p_nan.toml;                    expect_error k-nan "not finite" "$R" analyze ./p_nan.toml --controller PID --gains 1,1,1
matrices '[]' '[[0.0]]' '[[1.0]]' '[1.0]' '[1.0]' 0.1 > p_mempty.toml;                      expect_error m-empty "non-empty array" "$R" analyze ./p_mempty.toml --controller PID --gains 1,1,1
matrices '[["a"]]' '[[0.0]]' '[[1.0]]' '[1.0]' '[1.0]' 0.1 > p_mstr.toml;                   expect_error m-string "not a number" "$R" analyze ./p_mstr.toml --controller PID --gains 1,1,1
good '[bounds.FOO]\nlower = [0]\nupper = [1]\n' > p_bfoo.toml;          expect_error bounds-typo "'FOO' is not a registered structure" "$R" analyze ./p_bfoo.toml --controller PID --gains 1,1,1
good '[[published]]\ncontroller = "XYZ"\ngains = [1]\n' > p_pub.toml;   expect_error published-unknown "'XYZ' is not a registered structure" "$R" analyze ./p_pub.toml --controller PID --gains 1,1,1
good '[[published]]\ncontroller = "PID"\ngains = [1]\n' > p_pubn.toml;  expect_error published-count "expected 3" "$R" analyze ./p_pubn.toml --controller PID --gains 1,1,1
good '[bounds.PID]\nlower = [0, 0, 0]\nupper = [1, 0, 1]\n' > p_box.toml; expect_error bounds-inverted "must be below upper" "$R" analyze ./p_box.toml --controller PID --gains 1,1,1
printf 'delay = 0.1\n[plant]\ntype = "chain"\nn = 0\nmass = 1\nstiffness = 1\nalpha = 0\nbeta = 0\n' > p_chain0.toml; expect_error chain-n0 "must be between 1 and" "$R" analyze ./p_chain0.toml --controller PID --gains 1,1,1
printf 'delay = 0.1\n[plant]\ntype = "chain"\nn = 99999999999\nmass = 1\nstiffness = 1\nalpha = 0\nbeta = 0\n' > p_chainbig.toml; expect_error chain-huge "must be between 1 and" "$R" analyze ./p_chainbig.toml --controller PID --gains 1,1,1
printf 'delay = 0.1\n[plant]\ntype = "chain"\nn = 3\nmass = -1\nstiffness = 1\nalpha = 0\nbeta = 0\n' > p_chainm.toml; expect_error chain-mass "must be > 0" "$R" analyze ./p_chainm.toml --controller PID --gains 1,1,1
mkdir -p folder.toml;                                                   expect_error problem-folder "cannot open problem file" "$R" analyze ./folder.toml --controller PID --gains 1,1,1
mkfifo fifo.toml;                                                       expect_error problem-fifo "cannot open problem file" "$R" analyze ./fifo.toml --controller PID --gains 1,1,1
expect_error problem-missing "no such file" "$R" analyze nonexistent_problem_xyz --controller PID --gains 1,1,1

# ---------------------------------------------------------------- measured data (CSV)
measured() { printf 'delay = 0.1\n[plant]\ntype = "measured"\nfrf = "%s"\nrhp_poles = %s\n' "$1" "${2:-0}"; }
measured c_missing.csv > m_missing.toml;                                expect_error csv-missing "cannot open FRF file" "$R" analyze ./m_missing.toml --controller PID --gains 1,1,1
mkdir -p c_dir.csv; measured c_dir.csv > m_dir.toml;                    expect_error csv-folder "is a folder" "$R" analyze ./m_dir.toml --controller PID --gains 1,1,1
mkfifo c_fifo.csv; measured c_fifo.csv > m_fifo.toml;                   expect_error csv-fifo "not a regular file" "$R" analyze ./m_fifo.toml --controller PID --gains 1,1,1
ln -s /dev/zero c_zero.csv; measured c_zero.csv > m_zero.toml;          expect_error csv-devzero "not a regular file" "$R" analyze ./m_zero.toml --controller PID --gains 1,1,1
: > c_empty.csv; measured c_empty.csv > m_empty.toml;                   expect_error csv-empty "no data rows" "$R" analyze ./m_empty.toml --controller PID --gains 1,1,1
printf 'w,re,im\n1,1,0\n2,1\n' > c_cols.csv; measured c_cols.csv > m_cols.toml; expect_error csv-columns "2 columns" "$R" analyze ./m_cols.toml --controller PID --gains 1,1,1
printf '1,1,0\n1,1,0\n' > c_dup.csv; measured c_dup.csv > m_dup.toml;   expect_error csv-not-increasing "increasing" "$R" analyze ./m_dup.toml --controller PID --gains 1,1,1
printf '1,nan,0\n2,1,0\n' > c_nan.csv; measured c_nan.csv > m_nan.toml; expect_error csv-nan "not a finite number" "$R" analyze ./m_nan.toml --controller PID --gains 1,1,1
printf '1,0,0\n2,1,0\n' > c_zero0.csv; measured c_zero0.csv > m_zero0.toml; expect_error csv-zero-sample "|H| = 0" "$R" analyze ./m_zero0.toml --controller PID --gains 1,1,1
printf '1,1,0\n2,x,0\n' > c_text.csv; measured c_text.csv > m_text.toml; expect_error csv-text "'x' is not a number" "$R" analyze ./m_text.toml --controller PID --gains 1,1,1
printf '1,1,0\n2,1,0\n' > c_ok.csv; measured c_ok.csv -1 > m_negp.toml; expect_error rhp-negative "must be >= 0" "$R" analyze ./m_negp.toml --controller PID --gains 1,1,1
measured c_ok.csv 99999999 > m_bigp.toml;                               expect_error rhp-huge "implausibly large" "$R" analyze ./m_bigp.toml --controller PID --gains 1,1,1

# ---------------------------------------------------------------- CLI invocations
expect_error no-command "" "$R" nosuchcommand
expect_error no-problem "missing PROBLEM" "$R" analyze --controller PID --gains 1,1,1
expect_error no-controller "missing --controller" "$R" analyze mass_spring_1dof --gains 1,1,1
expect_error bad-controller "LQR" "$R" analyze mass_spring_1dof --controller LQR --gains 1,1,1
expect_error no-gains "missing --gains" "$R" analyze mass_spring_1dof --controller PID
expect_error gains-count "" "$R" analyze mass_spring_1dof --controller PID --gains 1,1
expect_error gains-text "is not a number" "$R" analyze mass_spring_1dof --controller PID --gains 1,x,1
expect_error gains-empty-item "empty item" "$R" analyze mass_spring_1dof --controller PID --gains 1,,1
expect_error gains-nan "not a finite number" "$R" analyze mass_spring_1dof --controller PID --gains 1,nan,1
expect_error gains-inf "not a finite number" "$R" analyze mass_spring_1dof --controller PID --gains 1,inf,1
expect_error ms-below-one "(got 0.9999999)" "$R" analyze mass_spring_1dof --controller PID --gains 1,1,1 --ms 0.9999999
expect_error horizon-negative "--horizon must be > 0" "$R" analyze mass_spring_1dof --controller PID --gains 1,1,1 --horizon -1
expect_error horizon-huge "more than the limit of" "$R" simulate mass_spring_1dof --controller PID --gains 1,1,1 --horizon 1e300
expect_error unknown-option "unknown option --frobnicate" "$R" analyze mass_spring_1dof --controller PID --gains 1,1,1 --frobnicate
expect_error option-no-value "needs a value" "$R" analyze mass_spring_1dof --controller PID --gains
expect_error derivative-on "must be 'measurement' or 'error'" "$R" analyze mass_spring_1dof --controller PID --gains 1,1,1 --derivative-on x
expect_error scenario "" "$R" analyze mass_spring_1dof --controller PID --gains 1,1,1 --scenario flying
expect_error noise-filter "--noise-filter must be > 1" "$R" analyze mass_spring_1dof --controller PID --gains 1,1,1 --noise-filter 0.5
expect_error extra-arg "unexpected argument" "$R" analyze mass_spring_1dof extra --controller PID --gains 1,1,1
expect_error design-out-proc "output folder '/proc/x" "$R" design mass_spring_1dof --controller PID --optimizer pso --budget 200 --out /proc/x/y
expect_error design-bad-optimizer "" "$R" design mass_spring_1dof --controller PID --optimizer nosuch --budget 200 --out "$T/d1"
expect_error problems-arg "takes no arguments" "$R" problems extra

# ---------------------------------------------------------------- suites and runs.jsonl files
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
printf 'name = "x"\n[budget\n' > s_syntax.toml;                     expect_error suite-syntax "TOML syntax error" "$R" bench ./s_syntax.toml --out "$T/b"
printf 'name = "x"\nseeds = [1]\n' > s_nobudget.toml;             expect_error suite-no-budget "missing [budget]" "$R" bench ./s_nobudget.toml --out "$T/b"
mkdir -p s_dir.toml;                                               expect_error suite-folder "is a folder" "$R" bench ./s_dir.toml --out "$T/b"
mkfifo s_fifo.toml;                                                expect_error suite-fifo "not a regular file" "$R" bench ./s_fifo.toml --out "$T/b"
expect_error suite-missing "no such file" "$R" bench ./s_none.toml --out "$T/b"
suite t [1] 50 mass_spring_1dof nosuchopt > s_opt.toml;           expect_error suite-optimizer "unknown optimizer 'nosuchopt'" "$R" bench ./s_opt.toml --out "$T/b"
suite t [1] 50 nosuchproblem > s_prob.toml;                        expect_error suite-problem "cannot open problem file 'nosuchproblem'" "$R" bench ./s_prob.toml --out "$T/b"
suite t [] > s_seeds0.toml;                                        expect_error suite-no-seeds "seeds is empty" "$R" bench ./s_seeds0.toml --out "$T/b"
suite t [-1] > s_seedneg.toml;                                     expect_error suite-negative-seed "non-negative integers" "$R" bench ./s_seedneg.toml --out "$T/b"
suite t '["a"]' > s_seedstr.toml;                                  expect_error suite-string-seed "non-negative integers" "$R" bench ./s_seedstr.toml --out "$T/b"
suite t [1] 0 > s_budget0.toml;                                    expect_error suite-budget-zero "positive integer" "$R" bench ./s_budget0.toml --out "$T/b"
suite t [1] 1e300 > s_budgetbig.toml;                              expect_error suite-budget-huge "positive integer" "$R" bench ./s_budgetbig.toml --out "$T/b"
suite t [1] 50 > s_ok.toml
expect_error bench-jobs-zero "--jobs must be between 1 and 1024" "$R" bench ./s_ok.toml --jobs 0 --out "$T/b"
expect_error bench-jobs-huge "--jobs must be between 1 and 1024" "$R" bench ./s_ok.toml --jobs 99999999 --out "$T/b"
expect_error summarize-missing "to summarize" "$R" bench --summarize ./nonexistent_folder
mkdir -p r_empty; expect_error summarize-empty "to summarize" "$R" bench --summarize ./r_empty
expect_ok bench-runs "$R" bench ./s_ok.toml --out r_ok --quiet
mkdir -p r_full; ln -s /dev/full r_full/runs.jsonl;                expect_error records-devfull "is not a regular file" "$R" bench ./s_ok.toml --out r_full --resume --quiet
mkdir -p r_fifo; mkfifo r_fifo/runs.jsonl;                          expect_error records-fifo "is not a regular file" "$R" bench ./s_ok.toml --out r_fifo --resume --quiet
mkdir -p r_dir/runs.jsonl;                                         expect_error records-folder "r_dir/runs.jsonl" "$R" bench ./s_ok.toml --out r_dir --resume --quiet
cp -r r_ok r_trunc; head -c 100 r_ok/runs.jsonl > r_trunc/runs.jsonl; printf '\n' >> r_trunc/runs.jsonl
expect_ok records-truncated-then-blank "$R" bench ./s_ok.toml --out r_trunc --resume --quiet
cp -r r_ok r_mid; (cat r_ok/runs.jsonl; printf 'garbage\n'; cat r_ok/runs.jsonl) > r_mid/runs.jsonl
expect_error records-corrupt-middle "runs.jsonl:2: not a bench record" "$R" bench ./s_ok.toml --out r_mid --resume --quiet
cp -r r_ok r_edit; sed -i 's/"seed":1/"seed":99/' r_edit/runs.jsonl; expect_error records-edited "the record was edited" "$R" bench --summarize r_edit
if command -v flock > /dev/null; then
  cp -r r_ok r_lock; flock -x r_lock/runs.jsonl sleep 10 & holder=$!
  sleep 0.5; expect_error records-locked "another bench is writing" "$R" bench ./s_ok.toml --out r_lock --resume --quiet
  kill "$holder" 2> /dev/null; wait "$holder" 2> /dev/null
fi

# ---------------------------------------------------------------- plugins
expect_error plugin-missing "no such file" "$R" --plugin ./nope.so plugins
mkdir -p dir.so;  expect_error plugin-folder "is a folder" "$R" --plugin ./dir.so plugins
mkfifo fifo.so;   expect_error plugin-fifo "is not a regular file" "$R" --plugin ./fifo.so plugins
ln -s /dev/null null.so; expect_error plugin-devnull "is not a regular file" "$R" --plugin ./null.so plugins
printf 'hello\n' > text.so; expect_error plugin-text "no ELF header" "$R" --plugin ./text.so plugins
: > empty.so;     expect_error plugin-empty "no ELF header" "$R" --plugin ./empty.so plugins
libm=$(ls /lib/x86_64-linux-gnu/libm.so.6 /usr/lib64/libm.so.6 2> /dev/null | head -1)
if [ -n "$libm" ]; then expect_error plugin-not-receptune "not a receptune plugin" "$R" --plugin "$libm" plugins; fi
expect_error plugin-no-path "needs the path" "$R" --plugin plugins
mkdir -p pdir; ln -s "$T/gone.so" pdir/gone.so
RECEPTUNE_PLUGIN_PATH="$T/pdir" expect_error plugin-dangling "is a dangling symbolic link" "$R" plugins
expect_error plugin-env-missing "no such file" env RECEPTUNE_PLUGIN_PATH="$T/none.so" "$R" plugins

# ---------------------------------------------------------------- numeric abuse: verdicts
# M = 1e-12, C = 1e-14, K = 1e12 (a mode at 1e12 rad/s): unstable, never "STABLE".
matrices '[[1e-12]]' '[[1e-14]]' '[[1e12]]' '[1.0]' '[1.0]' 0.1 > n_stiff.toml
expect_output stiff-mode "verdict:            UNSTABLE" "$R" analyze ./n_stiff.toml --controller RE --gains -2.6097,-5.9599
# The search's grid judges the same loop as the verification (once: 2.5e11 delay seeds, a hang).
matrices '[[1e-12]]' '[[1e-14]]' '[[1e12]]' '[1.0]' '[1.0]' 0.1 'x0 = [1e-6]' > n_stiff_d.toml
expect_output stiff-design "RESULT: no feasible design" "$R" design ./n_stiff_d.toml --controller RE --optimizer pso --budget 200 --formulation F1 --no-plots --threads 1 --out "$T/d_stiff"
# The slow mirror (mode at 1e-12 rad/s) with a tiny state feedback: the roots are exact here.
matrices '[[1e12]]' '[[1e-2]]' '[[1e-12]]' '[1.0]' '[1.0]' 0 > n_slow.toml
expect_output slow-mode "P = 0" "$R" analyze ./n_slow.toml --controller RE --gains -1e-13,-1e-2
for d in 1e7 5e7 1e300; do
  sed "s/^delay = .*/delay = $d/" "$SRC/benchmarks/problems/mass_spring_1dof.toml" > n_delay.toml
  expect_output "delay-$d" "encirclements of -1: not determined" "$R" analyze ./n_delay.toml --controller RE --gains -2.6097,-5.9599
  if grep -q "Z = " out.txt; then report "delay-$d-no-Z" 1 "prints a root count: $(grep -o 'Z = [-0-9]*' out.txt)"; fi
  if ! grep -q "^delay margin: *not determined" out.txt; then report "delay-$d-margin" 1 "claims a delay margin: $(grep '^delay margin' out.txt)"; fi
done
expect_output published-re "verdict:            STABLE" "$R" analyze mass_spring_1dof --controller RE --gains -2.6097,-5.9599
expect_output measured-scope "STABLE within the measured band [0.01, 100] rad/s, assuming |L| stays below" \
  "$R" analyze mass_spring_1dof_measured --controller PID --gains 1.7283,1.0606,1.9955
expect_output measured-scope-json '"verdict_scope": "within the measured band' \
  "$R" analyze mass_spring_1dof_measured --controller PID --gains 1.7283,1.0606,1.9955 --json
expect_output zero-gains "STABLE" "$R" analyze mass_spring_1dof --controller PID --gains 0,0,0
expect_output huge-gains "UNSTABLE" "$R" analyze mass_spring_1dof --controller PID --gains 1e12,1e12,1e12
expect_output pd-no-crossover "no gain crossover" "$R" analyze mass_spring_1dof --controller PID --gains 0.001,0,0.0001

# Numbers at the edge of double precision: a verdict or a one-line error, never a hang or a NaN.
expect_output gains-1e308 "verdict:            UNSTABLE" "$R" analyze mass_spring_1dof --controller PID --gains 1e308,1e308,1e308
expect_output gains-minus-1e308 "verdict:            UNSTABLE" "$R" analyze mass_spring_1dof --controller PID --gains -1e308,0,0
expect_output gains-denormal "verdict:            STABLE" "$R" analyze mass_spring_1dof --controller PID --gains 1e-320,1e-320,1e-320
expect_output ms-1e308 "verdict:" "$R" analyze mass_spring_1dof --controller PID --gains 1,1,1 --ms 1e308
expect_error ms-inf "not a finite number" "$R" analyze mass_spring_1dof --controller PID --gains 1,1,1 --ms inf
expect_output noise-filter-1e308 "verdict:" "$R" analyze mass_spring_1dof --controller PID --gains 1,1,1 --noise-filter 1e308
expect_error horizon-tiny "more than the limit of" "$R" simulate mass_spring_1dof --controller PID --gains 1,1,1 --horizon 1e-300
expect_error saturation-inverted "needs lo < hi" "$R" simulate mass_spring_1dof --controller PID --gains 1,1,1 --saturation 2,1
good | sed 's/delay = 0.1/delay = 1e-300/' > n_tinydelay.toml;   expect_error delay-1e-300 "use delay = 0" "$R" analyze ./n_tinydelay.toml --controller PID --gains 1,1,1
good 'x0 = [1e300]\n' > n_bigx0.toml;                             expect_error x0-1e300 "beyond 1e100" "$R" analyze ./n_bigx0.toml --controller RE --gains -2.6097,-5.9599
expect_error design-alpha "(got 2)" "$R" design mass_spring_1dof --controller PID --optimizer pso --formulation F4 --alpha 2 --budget 100 --out "$T/d2"
expect_error design-budget-huge "positive whole number" "$R" design mass_spring_1dof --controller PID --optimizer pso --budget 1e30 --out "$T/d2"
expect_error design-threads-zero "threads must be a whole number" "$R" design mass_spring_1dof --controller PID --optimizer pso --threads 0 --out "$T/d2"
expect_error design-population-huge "expected an integer in" "$R" design mass_spring_1dof --controller PID --optimizer ga --option population=1e9 --budget 100 --out "$T/d2"

echo "hostile inputs: $pass passed, $fail failed"
[ "$fail" = 0 ]
