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


# ---- more suites: every key with a wrong type or a value past its range
case_suite() {  # NAME PATTERN CONTENT(printf %b)
  printf '%b' "$3" > s.toml
  expect_error "$1" "$2" "$R" bench ./s.toml --out "$PWD/b_case" --quiet
}
B='[budget]\nevaluations = 50\n'
CELL='[[cells]]\nproblem = "mass_spring_1dof"\ncontroller = "RE"\nformulation = "F1"\noptimizers = ["pso"]\n'
case_suite suite-unknown-top-key "colour" "name = \"t\"\nseeds = [1]\ncolour = 1\n$B$CELL"
case_suite suite-unknown-cell-key "colour" "name = \"t\"\nseeds = [1]\n$B${CELL}colour = 1\n"
case_suite suite-no-cells "cells" "name = \"t\"\nseeds = [1]\n$B"
case_suite suite-cells-not-array "cells" "name = \"t\"\nseeds = [1]\ncells = 3\n$B"
case_suite suite-cell-no-problem "problem" "name = \"t\"\nseeds = [1]\n$B[[cells]]\ncontroller = \"RE\"\nformulation = \"F1\"\noptimizers = [\"pso\"]\n"
case_suite suite-cell-both-problem-keys "problem" "name = \"t\"\nseeds = [1]\n$B${CELL}problems = [\"mass_spring_1dof\"]\n"
case_suite suite-controller-unknown "LQR" "name = \"t\"\nseeds = [1]\n$B[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"LQR\"\nformulation = \"F1\"\noptimizers = [\"pso\"]\n"
case_suite suite-formulation-unknown "F7" "name = \"t\"\nseeds = [1]\n$B[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RE\"\nformulation = \"F7\"\noptimizers = [\"pso\"]\n"
case_suite suite-formulation-objective "" "name = \"t\"\nseeds = [1]\n$B[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RE\"\nformulation = \"F5-FAST\"\noptimizers = [\"pso\"]\n"
case_suite suite-empty-optimizers "optimizers" "name = \"t\"\nseeds = [1]\n$B[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RE\"\nformulation = \"F1\"\noptimizers = []\n"
case_suite suite-duplicate-cell "appears twice in the suite" "name = \"t\"\nseeds = [1]\n$B$CELL$CELL"
case_suite suite-variant-unknown-optimizer "nosuch" "name = \"t\"\nseeds = [1]\n$B[optimizers]\nv = { optimizer = \"nosuch\" }\n[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RE\"\nformulation = \"F1\"\noptimizers = [\"v\"]\n"
case_suite suite-variant-bad-option "swarm_size" "name = \"t\"\nseeds = [1]\n$B[optimizers]\nv = { optimizer = \"pso\", options = { swarm_size = 0 } }\n[[cells]]\nproblem = \"mass_spring_1dof\"\ncontroller = \"RE\"\nformulation = \"F1\"\noptimizers = [\"v\"]\n"
case_suite suite-cell-option-unknown "colour" "name = \"t\"\nseeds = [1]\n$B${CELL}options = { colour = 1 }\n"
case_suite suite-cell-option-ms "Ms target must be a finite number > 1 (got 0.5)" "name = \"t\"\nseeds = [1]\n$B${CELL}options = { ms = 0.5 }\n"
case_suite suite-budget-negative "positive integer" "name = \"t\"\nseeds = [1]\n[budget]\nevaluations = -5\n$CELL"
case_suite suite-budget-string "" "name = \"t\"\nseeds = [1]\n[budget]\nevaluations = \"50\"\n$CELL"
case_suite suite-time-limit-negative "time_limit_s" "name = \"t\"\nseeds = [1]\n[budget]\nevaluations = 50\ntime_limit_s = -1\n$CELL"
case_suite suite-time-limit-nan "time_limit_s" "name = \"t\"\nseeds = [1]\n[budget]\nevaluations = 50\ntime_limit_s = nan\n$CELL"
case_suite suite-budget-empty "" "name = \"t\"\nseeds = [1]\n[budget]\n$CELL"
case_suite suite-restarts "restarts" "name = \"t\"\nseeds = [1]\nrestarts = \"sometimes\"\n$B$CELL"
case_suite suite-threads-zero "threads" "name = \"t\"\nseeds = [1]\nthreads = 0\n$B$CELL"
case_suite suite-threads-huge "threads" "name = \"t\"\nseeds = [1]\nthreads = 100000000\n$B$CELL"
case_suite suite-stop-rules "stop_rules" "name = \"t\"\nseeds = [1]\nstop_rules = \"maybe\"\n$B$CELL"
case_suite suite-seeds-fraction "non-negative integers" "name = \"t\"\nseeds = [1.5]\n$B$CELL"
case_suite suite-seeds-huge "" "name = \"t\"\nseeds = [1e30]\n$B$CELL"
case_suite suite-seeds-duplicate "" "name = \"t\"\nseeds = [1, 1]\n$B$CELL"
# A suite named "../../x" writes its default folder bench-.._.._x here, nothing outside.
mkdir -p esc/inner; printf 'name = "../../x"\nseeds = [1]\n%b%b' "$B" "$CELL" > esc/inner/s.toml
(cd esc/inner && expect_ok suite-name-escape "$R" bench ./s.toml --quiet)
if [ -f esc/inner/bench-.._.._x/runs.jsonl ] && [ "$(ls esc)" = inner ]; then report suite-name-escape-folder 0 ""
else report suite-name-escape-folder 1 "wrote outside the working folder: $(ls esc esc/inner)"; fi
case_suite suite-plugins-missing "" "name = \"t\"\nseeds = [1]\nplugins = [\"./nope.so\"]\n$B$CELL"
case_suite suite-problem-broken "" "name = \"t\"\nseeds = [1]\n$B[[cells]]\nproblem = \"p_broken.toml\"\ncontroller = \"RE\"\nformulation = \"F1\"\noptimizers = [\"pso\"]\n"
truncate -s 100M s_big.toml;                                       expect_error suite-100MB "more than the limit of" "$R" bench ./s_big.toml --out "$PWD/b_case"
ln -s /dev/zero s_zero.toml;                                       expect_error suite-devzero "not a regular file" "$R" bench ./s_zero.toml --out "$PWD/b_case"

# ---- more runs.jsonl files (resume and summarize read them; each record is checked)
cp -r r_ok r_binary; head -c 3000 /dev/urandom > r_binary/runs.jsonl 2> /dev/null
expect_error records-binary "runs.jsonl" "$R" bench ./s_ok.toml --out r_binary --resume --quiet
cp -r r_ok r_nonl; head -c -1 r_ok/runs.jsonl > r_nonl/runs.jsonl  # complete record, no final newline
expect_ok records-no-final-newline "$R" bench ./s_ok.toml --out r_nonl --resume --quiet
cp -r r_ok r_blank; (printf '\n\n'; cat r_ok/runs.jsonl; printf '\n\n') > r_blank/runs.jsonl
expect_ok records-blank-lines "$R" bench ./s_ok.toml --out r_blank --resume --quiet
cp -r r_ok r_dupl; (cat r_ok/runs.jsonl; cat r_ok/runs.jsonl) > r_dupl/runs.jsonl
expect_error records-duplicated "" "$R" bench --summarize r_dupl
cp -r r_ok r_other; sed 's/"evaluations":50/"evaluations":51/' s_ok.toml > /dev/null; suite t [1] 60 > s_other.toml
expect_error records-other-budget "" "$R" bench ./s_other.toml --out r_other --resume --quiet
cp -r r_ok r_json; (printf '[1,2,3]\n'; cat r_ok/runs.jsonl) > r_json/runs.jsonl
expect_error records-json-not-object "runs.jsonl:1" "$R" bench --summarize r_json
cp -r r_ok r_nan; (sed 's/"ms":[-0-9.e+]*/"ms":NaN/' r_ok/runs.jsonl; cat r_ok/runs.jsonl) > r_nan/runs.jsonl
expect_error records-nan-value "runs.jsonl:1: not a bench record" "$R" bench --summarize r_nan
cp -r r_ok r_huge; { head -c 5000000 /dev/zero | tr '\0' 'x'; printf '\n'; cat r_ok/runs.jsonl; } > r_huge/runs.jsonl
expect_error records-5MB-line "runs.jsonl:1: not a bench record" "$R" bench --summarize r_huge
if [ "$(wc -c < err.txt)" -gt 300 ]; then report records-5MB-line-short 1 "a $(wc -c < err.txt)-byte message"; else report records-5MB-line-short 0 ""; fi
mkdir -p r_sym; ln -s ../r_ok/runs.jsonl r_sym/runs.jsonl
expect_ok records-symlink-to-regular "$R" bench --summarize r_sym --out "$PWD/r_sym_out"
expect_error summarize-file-not-folder "" "$R" bench --summarize ./s_ok.toml
expect_error bench-out-proc "" "$R" bench ./s_ok.toml --out /proc/x --quiet
