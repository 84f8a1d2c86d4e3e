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


# ---- options at and past every range limit (analyze / simulate / design / export)
AN="$R analyze mass_spring_1dof --controller PID --gains 1,1,1"
SIM="$R simulate mass_spring_1dof --controller PID --gains 1,1,1"
DES="$R design mass_spring_1dof --controller PID --optimizer pso --budget 60 --no-plots --threads 1"
expect_error ms-exactly-one "must be > 1" $AN --ms 1
expect_output ms-just-above-one "verdict:" $AN --ms 1.0000001
expect_error ms-negative "must be > 1" $AN --ms -2
expect_error ms-text "is not a number" $AN --ms abc
expect_error ms-hex-garbage "" $AN --ms 1.5x
expect_error noise-filter-one "--noise-filter must be > 1" $AN --noise-filter 1
expect_error noise-filter-nan "not a finite number" $AN --noise-filter nan
expect_error setpoint-weights-one "" $AN --setpoint-weights 1
expect_error setpoint-weights-three "" $AN --setpoint-weights 1,0,1
expect_error setpoint-weights-nan "" $AN --setpoint-weights nan,0
expect_error horizon-zero "--horizon must be > 0" $AN --horizon 0
expect_error horizon-nan "" $AN --horizon nan
expect_error saturation-zero "" $SIM --saturation 0
expect_error saturation-negative "" $SIM --saturation -1
expect_error saturation-equal "needs lo < hi" $SIM --saturation 1,1
expect_error saturation-nan "" $SIM --saturation nan
expect_error anti-windup-unknown "" $SIM --saturation 1 --anti-windup magic
expect_error anti-windup-tt-zero "" $SIM --saturation 1 --anti-windup back-calculation:0
expect_error anti-windup-tt-negative "" $SIM --saturation 1 --anti-windup back-calculation:-1
expect_error anti-windup-without-saturation "" $SIM --anti-windup clamping
expect_error record-every-zero "" $SIM --record-every 0 --csv "$PWD/x.csv"
expect_error record-every-negative "" $SIM --record-every -5 --csv "$PWD/x.csv"
expect_error steps-per-delay-zero "" $SIM --steps-per-delay 0
expect_error steps-per-delay-huge "must be in 1..1000000" $SIM --steps-per-delay 1000000000000
expect_error steps-per-delay-fraction "is not an integer" $SIM --steps-per-delay 1e12
expect_error steps-per-delay-many-steps "more than the limit of 20000000" $SIM --steps-per-delay 100000
expect_error output-row-size "" $SIM --output-row 1,2
expect_error output-row-nan "" $SIM --output-row nan
expect_error csv-into-proc "" $SIM --csv /proc/x/y.csv
expect_error plots-into-proc "" $AN --plots /proc/x
expect_error design-budget-zero "positive whole number" $DES --budget 0 --out "$PWD/d"
expect_error design-budget-negative "positive whole number" $DES --budget -5 --out "$PWD/d"
expect_error design-budget-fraction "positive whole number" $DES --budget 1.5 --out "$PWD/d"
expect_error design-alpha-negative "(got -0.5)" $DES --formulation F4 --alpha -0.5 --out "$PWD/d"
expect_error design-alpha-nan "" $DES --formulation F4 --alpha nan --out "$PWD/d"
expect_error design-formulation-f6 "F6" $DES --formulation F6 --out "$PWD/d"
expect_error design-objective-unknown "" $DES --objective fast --out "$PWD/d"
expect_error design-seed-negative "" $DES --seed -1 --out "$PWD/d"
expect_error design-seed-huge "" $DES --seed 1e30 --out "$PWD/d"
expect_error design-seeding-unknown "" $DES --seeding random --out "$PWD/d"
# --time-limit 0 is "no limit" (the help says so): the budget stops the search.
expect_output design-time-limit-zero "stopped: evaluation budget exhausted" $DES --time-limit 0 --out "$PWD/d"
expect_error design-time-limit-negative "" $DES --time-limit -1 --out "$PWD/d"
expect_error design-time-limit-nan "" $DES --time-limit nan --out "$PWD/d"
expect_error design-threads-huge "threads must be a whole number" $DES --threads 1000000 --out "$PWD/d"
expect_error design-stop-rules "" $DES --stop-rules maybe --out "$PWD/d"
expect_error design-exact-recheck "" $DES --exact-recheck maybe --out "$PWD/d"
# Mt <= 1 is feasible only as |T(0)| = 1 with integral action: a verified design with Mt = 1 (1e-6 slack).
expect_output design-mt-one "RESULT: verified design" $DES --mt 1 --out "$PWD/d"
expect_close design-mt-one-value "$(field out.txt 'Mt:')" 1 1e-6
expect_error design-min-damping-above-one "" $DES --min-damping 1.5 --out "$PWD/d"
expect_error design-min-damping-negative "" $DES --min-damping -0.1 --out "$PWD/d"
expect_error design-max-effort-zero "" $DES --max-effort 0 --out "$PWD/d"
expect_error design-noise-gain-zero "" $DES --noise-gain 0 --out "$PWD/d"
expect_error design-initial-size "" $DES --initial 1,1 --out "$PWD/d"
expect_error design-initial-nan "" $DES --initial 1,nan,1 --out "$PWD/d"
expect_error design-option-no-equals "" $DES --option swarm_size --out "$PWD/d"
expect_error design-option-unknown "" $DES --option nosuch=1 --out "$PWD/d"
expect_error pso-swarm-zero "" $DES --option swarm_size=0 --out "$PWD/d"
expect_error pso-swarm-huge "" $DES --option swarm_size=1e9 --out "$PWD/d"
expect_error pso-chi-nan "" $DES --option chi=nan --out "$PWD/d"
expect_error de-population-huge "" $R design mass_spring_1dof --controller PID --optimizer de --option population=1e9 --budget 60 --out "$PWD/d"
expect_error de-cr-above-one "" $R design mass_spring_1dof --controller PID --optimizer de --option CR=1.5 --budget 60 --out "$PWD/d"
expect_error nlopt-algorithm-unknown "" $R design mass_spring_1dof --controller PID --optimizer nlopt --option algorithm=GN_NOPE --budget 60 --out "$PWD/d"
expect_error ipopt-max-iter-negative "" $R design mass_spring_1dof --controller PID --optimizer ipopt --option max_iter=-1 --budget 60 --out "$PWD/d"
expect_error pagmo-algorithm-unknown "" $R design mass_spring_1dof --controller PID --optimizer pagmo --option algorithm=nope --budget 60 --out "$PWD/d"
expect_error ga-population-one "" $R design mass_spring_1dof --controller PID --optimizer ga --option population=1 --budget 60 --out "$PWD/d"
expect_error out-is-a-file "" $DES --out /etc/passwd
expect_error export-missing "" $R export ./no_result.json
printf '{"not": "a result"}' > bad_result.json; expect_error export-not-a-result "" $R export ./bad_result.json
printf '{' > trunc_result.json;                expect_error export-truncated-json "" $R export ./trunc_result.json
expect_error export-folder "" $R export /tmp
expect_error reference-no-out "--out" $R reference "$SRC/benchmarks/suites/quick.toml"
expect_error controller-option-unknown "" $R analyze mass_spring_1dof --controller PIDF:N=0 --gains 1,1,1
expect_error controller-option-on-pid "takes no options" $R analyze mass_spring_1dof --controller PID:x --gains 1,1,1
expect_error gains-1e400 "" $AN --gains 1e400,1,1
# A C hexadecimal float is a number (strtod): 0x10 is 16, the same analysis as --gains 16,1,1.
"$R" analyze mass_spring_1dof --controller PID --gains 16,1,1 > g16.txt 2>&1
expect_output gains-hex "$(grep '^achieved Ms' g16.txt)" $R analyze mass_spring_1dof --controller PID --gains 0x10,1,1
# An option given twice: the last one counts (as getopt).
expect_output option-twice "(target 1.6," $AN --ms 1.5 --ms 1.6
# A picture that cannot be written (its name is a folder) is the run's one-line error, but the
# run's record and every other picture are still written, for 1 and 2 threads alike.
for t in 1 2; do
  rm -rf "pic$t"; mkdir -p "pic$t/nyquist.svg"
  expect_error "picture-unwritable-t$t" "pic$t/nyquist.svg" $R design mass_spring_1dof --controller PID --optimizer pso \
    --budget 60 --threads $t --out "$PWD/pic$t"
  if [ -s "pic$t/result.json" ] && [ -s "pic$t/search_report.txt" ] && [ -s "pic$t/bode.svg" ]; then
    report "picture-unwritable-keeps-record-t$t" 0 ""
  else report "picture-unwritable-keeps-record-t$t" 1 "left: $(ls "pic$t" | tr '\n' ' ')"; fi
done
# A filter time constant just above the smallest normal double (its state has entries ~1/Tf):
# the roots' frequency scan would never end (it allocated until std::bad_alloc); now a note.
expect_output pidf-tf-1e-306 "beyond double precision's range" $R analyze two_dof_tau5 --controller PIDF --gains 1,0.5,0.1,1e-306
