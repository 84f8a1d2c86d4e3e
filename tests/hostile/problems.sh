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


# ---- more problem files: every key with a wrong type, a value past its range, broken structure
A='analyze ./p.toml --controller PID --gains 1,1,1'
case_problem() {  # NAME PATTERN CONTENT(printf %b): the file p.toml, then analyze it
  printf '%b' "$3" > p.toml
  expect_error "$1" "$2" "$R" analyze ./p.toml --controller PID --gains 1,1,1
}
case_problem delay-bool "not a number" "delay = true\n$GOOD_PLANT"
case_problem delay-array "not a number" "delay = [0.1]\n$GOOD_PLANT"
case_problem delay-twice "p.toml" "delay = 0.1\ndelay = 0.2\n$GOOD_PLANT"
case_problem delay-1e-14 "use delay = 0" "delay = 1e-14\n$GOOD_PLANT"
case_problem delay-negzero-str "not a number" "delay = \"-0\"\n$GOOD_PLANT"
case_problem ms-half "must be > 1" "delay = 0.1\nms = 0.5\n$GOOD_PLANT"
case_problem ms-nan "not finite" "delay = 0.1\nms = nan\n$GOOD_PLANT"
case_problem ms-string "not a number" "delay = 0.1\nms = \"1.5\"\n$GOOD_PLANT"
case_problem x0-nan "x0" "delay = 0.1\nx0 = [nan]\n$GOOD_PLANT"
case_problem x0-string "x0" "delay = 0.1\nx0 = \"a\"\n$GOOD_PLANT"
case_problem v0-size "v0 has 2 entries" "delay = 0.1\nv0 = [1, 2]\n$GOOD_PLANT"
case_problem v0-inf "v0" "delay = 0.1\nv0 = [inf]\n$GOOD_PLANT"
case_problem tracking-horizon-negative "must be > 0" "delay = 0.1\ntracking_horizon = -1\n$GOOD_PLANT"
case_problem tracking-horizon-nan "tracking_horizon" "delay = 0.1\ntracking_horizon = nan\n$GOOD_PLANT"
case_problem regulation-horizon-string "not a number" "delay = 0.1\nregulation_horizon = \"5\"\n$GOOD_PLANT"
case_problem name-empty "name" "delay = 0.1\nname = \"\"\n$GOOD_PLANT"
case_problem name-slash "must be a plain name" "delay = 0.1\nname = \"a/b\"\n$GOOD_PLANT"
case_problem name-number "name" "delay = 0.1\nname = 5\n$GOOD_PLANT"
case_problem description-number "description" "delay = 0.1\ndescription = 5\n$GOOD_PLANT"
case_problem plant-no-type "type" "delay = 0.1\n[plant]\nM = [[1.0]]\n"
case_problem plant-type-number "type" "delay = 0.1\n[plant]\ntype = 5\n"
case_problem plant-unknown-key "foo" "delay = 0.1\n$GOOD_PLANT""foo = 1\n"
case_problem m-missing "M" "delay = 0.1\n[plant]\ntype = \"matrices\"\nC = [[0.0]]\nK = [[1.0]]\nb = [1.0]\n"
case_problem m-ragged "M" "delay = 0.1\n[plant]\ntype = \"matrices\"\nM = [[1.0, 0.0], [0.0]]\nC = [[0.0, 0.0], [0.0, 0.0]]\nK = [[1.0, 0.0], [0.0, 1.0]]\nb = [1.0, 0.0]\nl = [1.0, 0.0]\n"
# A bare number for a 1 x 1 matrix is that matrix: the same verdict and roots as M = [[1.0]].
printf 'delay = 0.1\n[plant]\ntype = "matrices"\nM = 1.0\nC = [[0.0]]\nK = [[1.0]]\nb = [1.0]\n' > p_scalar.toml
printf 'delay = 0.1\n[plant]\ntype = "matrices"\nM = [[1.0]]\nC = [[0.0]]\nK = [[1.0]]\nb = [1.0]\n' > p_undamped.toml
"$R" analyze ./p_undamped.toml --controller PID --gains 1,1,1 > undamped.txt 2>&1
expect_verdict m-scalar "$(sed -n 's/^verdict: *//p' undamped.txt)" "$R" analyze ./p_scalar.toml --controller PID --gains 1,1,1
expect_close m-scalar-abscissa "$(field out.txt 'spectral abscissa:')" "$(field undamped.txt 'spectral abscissa:')" 1e-12
case_problem m-3d "M" "delay = 0.1\n[plant]\ntype = \"matrices\"\nM = [[[1.0]]]\nC = [[0.0]]\nK = [[1.0]]\nb = [1.0]\n"
case_problem b-matrix "b" "delay = 0.1\n[plant]\ntype = \"matrices\"\nM = [[1.0]]\nC = [[0.0]]\nK = [[1.0]]\nb = [[1.0]]\n"
case_problem l-size "l has 2 entries" "delay = 0.1\n[plant]\ntype = \"matrices\"\nM = [[1.0]]\nC = [[0.0]]\nK = [[1.0]]\nb = [1.0]\nl = [1.0, 2.0]\n"
case_problem c-inf "not finite" "delay = 0.1\n[plant]\ntype = \"matrices\"\nM = [[1.0]]\nC = [[inf]]\nK = [[1.0]]\nb = [1.0]\n"
case_problem b-nan "not finite" "delay = 0.1\n[plant]\ntype = \"matrices\"\nM = [[1.0]]\nC = [[0.0]]\nK = [[1.0]]\nb = [nan]\n"
# Singular M: DOF 2 is static and decoupled (x2 = 0), so the loop is the undamped 1-DOF's: the
# same verdict and achieved Ms (the roots need an invertible M: a note, not a number).
printf 'delay = 0.1\n[plant]\ntype = "matrices"\nM = [[1.0, 0.0], [0.0, 0.0]]\nC = [[0.0, 0.0], [0.0, 0.0]]\nK = [[1.0, 0.0], [0.0, 1.0]]\nb = [1.0, 0.0]\nl = [1.0, 0.0]\n' > p_msing.toml
expect_verdict m-singular "$(sed -n 's/^verdict: *//p' undamped.txt)" "$R" analyze ./p_msing.toml --controller PID --gains 1,1,1
expect_close m-singular-ms "$(field out.txt 'achieved Ms:')" "$(field undamped.txt 'achieved Ms:')" 1e-6
CH='delay = 0.1\n[plant]\ntype = "chain"\n'
case_problem chain-n-fraction "n" "${CH}n = 1.5\nmass = 1\nstiffness = 1\nalpha = 0\nbeta = 0\n"
case_problem chain-n-negative "must be between 1 and" "${CH}n = -3\nmass = 1\nstiffness = 1\nalpha = 0\nbeta = 0\n"
case_problem chain-n-string "n" "${CH}n = \"5\"\nmass = 1\nstiffness = 1\nalpha = 0\nbeta = 0\n"
case_problem chain-n-5001 "must be between 1 and 5000" "${CH}n = 5001\nmass = 1\nstiffness = 1\nalpha = 0\nbeta = 0\n"
case_problem chain-stiffness-zero "stiffness" "${CH}n = 3\nmass = 1\nstiffness = 0\nalpha = 0\nbeta = 0\n"
case_problem chain-stiffness-nan "stiffness" "${CH}n = 3\nmass = 1\nstiffness = nan\nalpha = 0\nbeta = 0\n"
case_problem chain-alpha-negative "alpha" "${CH}n = 3\nmass = 1\nstiffness = 1\nalpha = -1\nbeta = 0\n"
case_problem chain-beta-inf "beta" "${CH}n = 3\nmass = 1\nstiffness = 1\nalpha = 0\nbeta = inf\n"
case_problem chain-mass-1e308 "outside 1e-100..1e100" "${CH}n = 3\nmass = 1e308\nstiffness = 1\nalpha = 0\nbeta = 0\n"
case_problem chain-no-mass "mass" "${CH}n = 3\nstiffness = 1\nalpha = 0\nbeta = 0\n"
case_problem published-gains-string "gains" "delay = 0.1\n[[published]]\ncontroller = \"PID\"\ngains = [\"a\", 1, 1]\n$GOOD_PLANT"
case_problem published-no-gains "gains" "delay = 0.1\n[[published]]\ncontroller = \"PID\"\n$GOOD_PLANT"
case_problem published-no-controller "controller" "delay = 0.1\n[[published]]\ngains = [1, 1, 1]\n$GOOD_PLANT"
case_problem published-gains-nan "gains" "delay = 0.1\n[[published]]\ncontroller = \"PID\"\ngains = [nan, 1, 1]\n$GOOD_PLANT"
case_problem published-not-array "published" "delay = 0.1\npublished = 3\n$GOOD_PLANT"
case_problem bounds-length "expected 3" "delay = 0.1\n[bounds.PID]\nlower = [0, 0]\nupper = [1, 1]\n$GOOD_PLANT"
case_problem bounds-nan "lower" "delay = 0.1\n[bounds.PID]\nlower = [nan, 0, 0]\nupper = [1, 1, 1]\n$GOOD_PLANT"
case_problem bounds-inf "upper" "delay = 0.1\n[bounds.PID]\nlower = [0, 0, 0]\nupper = [inf, 1, 1]\n$GOOD_PLANT"
case_problem bounds-no-upper "upper" "delay = 0.1\n[bounds.PID]\nlower = [0, 0, 0]\n$GOOD_PLANT"
case_problem bounds-not-table "bounds" "delay = 0.1\nbounds = 1\n$GOOD_PLANT"
printf 'delay = 0.1\n[design]\nformulation = "F9"\n%b' "$GOOD_PLANT" > p_design.toml; expect_error design-table-formulation "unknown formulation 'F9'" "$R" design ./p_design.toml --controller PID --optimizer pso --budget 50 --no-plots --out "$PWD/d_design"
printf 'delay = 0.1\n[design]\nobjective = "foo"\n%b' "$GOOD_PLANT" > p_design.toml; expect_error design-table-objective "unknown objective 'foo'" "$R" design ./p_design.toml --controller PID --optimizer pso --budget 50 --no-plots --out "$PWD/d_design"
printf 'delay = 0.1\n[design]\nscenario = "flying"\n%b' "$GOOD_PLANT" > p_design.toml; expect_error design-table-scenario "scenario must be" "$R" design ./p_design.toml --controller PID --optimizer pso --budget 50 --no-plots --out "$PWD/d_design"
printf 'delay = 0.1\n[design]\ncolour = "red"\n%b' "$GOOD_PLANT" > p_design.toml; expect_error design-table-colour "unknown design option 'colour'" "$R" design ./p_design.toml --controller PID --optimizer pso --budget 50 --no-plots --out "$PWD/d_design"
case_problem reference-value-nan "value" "delay = 0.1\n[[reference]]\ncontroller = \"PID\"\nformulation = \"F5\"\nobjective = \"iae\"\nvalue = nan\ngains = [1, 1, 1]\n$GOOD_PLANT"
case_problem nul-bytes "p.toml" "delay = 0.1\n\0\0\0\n$GOOD_PLANT"
# A UTF-8 byte-order mark is allowed (TOML): the file is the plain one.
printf '\xef\xbb\xbfdelay = 0.1\n%b' "$GOOD_PLANT" > p_bom.toml; expect_verdict bom STABLE "$R" analyze ./p_bom.toml --controller PID --gains 1,0.1,1
head -c 4000 /dev/urandom > p_random.toml 2> /dev/null
expect_error binary-garbage "p_random.toml" "$R" analyze ./p_random.toml --controller PID --gains 1,1,1
# 200000 nested arrays: a recursive parser must not overflow its stack.
{ printf 'delay = 0.1\nx = '; head -c 200000 /dev/zero | tr '\0' '['; } > p_deep.toml
expect_error nested-200000 "p_deep.toml" "$R" analyze ./p_deep.toml --controller PID --gains 1,1,1
# A 3 MB description is text like any other: the analysis runs (the description is not printed).
{ printf 'description = "'; head -c 3000000 /dev/zero | tr '\0' 'a'; printf '"\n'; good; } > p_long.toml
expect_verdict long-string-3MB STABLE "$R" analyze ./p_long.toml --controller PID --gains 1,0.1,1
truncate -s 300M p_sparse.toml;                                          expect_error problem-300MB "more than the limit of" "$R" analyze ./p_sparse.toml --controller PID --gains 1,1,1
ln -s /dev/zero p_devzero.toml;                                          expect_error problem-devzero "cannot open problem file" "$R" analyze ./p_devzero.toml --controller PID --gains 1,1,1
ln -s p_loop1.toml p_loop2.toml; ln -s p_loop2.toml p_loop1.toml;        expect_error problem-symlink-loop "p_loop1.toml" "$R" analyze ./p_loop1.toml --controller PID --gains 1,1,1
good > "p with spaces.toml";                                             expect_verdict problem-path-spaces STABLE "$R" analyze "./p with spaces.toml" --controller PID --gains 1,0.1,1

# ---- more measured-data (CSV) files
case_csv() {  # NAME PATTERN CSV-CONTENT(printf %b) [RHP_POLES]
  printf '%b' "$3" > c.csv
  measured c.csv "${4:-0}" > m.toml
  expect_error "$1" "$2" "$R" analyze ./m.toml --controller PID --gains 1,1,1
}
case_csv csv-one-row "" "1,1,0\n"
case_csv csv-decreasing "increasing" "2,1,0\n1,1,0\n"
case_csv csv-w-zero "w" "0,1,0\n1,1,0\n"
case_csv csv-w-negative "w" "-1,1,0\n1,1,0\n"
case_csv csv-two-headers "" "w,re,im\nw,re,im\n1,1,0\n2,1,0\n"
case_csv csv-four-columns "columns" "1,1,0,1\n2,1,0,1\n"
case_csv csv-inf "not a finite number" "1,inf,0\n2,1,0\n"
case_csv csv-overflow "" "1,1e400,0\n2,1,0\n"
case_csv csv-trailing-comma "" "1,1,0,\n2,1,0,\n"
case_csv csv-semicolons "" "1;1;0\n2;1;0\n"
case_csv csv-comments-only "no data rows" "# nothing\n# here\n"
# Control bytes and huge fields are quoted (\xNN) and cut in the message: one short line.
case_csv csv-nul "line 2: '\\x00\\x00' is not a number" "1,1,0\n\0\0\n2,1,0\n"
case_csv csv-rhp-fraction "rhp_poles" "1,1,0\n2,1,0\n" 1.5
case_csv csv-rhp-string "rhp_poles" "1,1,0\n2,1,0\n" '"x"'
head -c 5000 /dev/urandom > c_random.csv 2> /dev/null; measured c_random.csv > m_random.toml
expect_error csv-binary-garbage "" "$R" analyze ./m_random.toml --controller PID --gains 1,1,1
truncate -s 300M c_sparse.csv; measured c_sparse.csv > m_sparse.toml
expect_error csv-300MB "256 MiB" "$R" analyze ./m_sparse.toml --controller PID --gains 1,1,1
{ printf '1,1'; head -c 2000000 /dev/zero | tr '\0' '0'; printf ',0\n2,1,0\n'; } > c_long.csv; measured c_long.csv > m_long.toml
expect_error csv-2MB-number "... (2000001 characters) is not a finite number" "$R" analyze ./m_long.toml --controller PID --gains 1,1,1
if [ "$(wc -c < err.txt)" -gt 300 ]; then report csv-2MB-number-short 1 "the message has $(wc -c < err.txt) bytes"; else report csv-2MB-number-short 0 ""; fi
printf 'delay = 0.1\n[plant]\ntype = "measured"\nrhp_poles = 0\n' > m_nofrf.toml;                   expect_error csv-no-frf-key "frf" "$R" analyze ./m_nofrf.toml --controller PID --gains 1,1,1
printf 'delay = 0.1\n[plant]\ntype = "measured"\nfrf = ""\nrhp_poles = 0\n' > m_frfempty.toml;      expect_error csv-frf-empty "" "$R" analyze ./m_frfempty.toml --controller PID --gains 1,1,1
printf 'delay = 0.1\n[plant]\ntype = "measured"\nfrf = 5\nrhp_poles = 0\n' > m_frfnum.toml;        expect_error csv-frf-number "frf" "$R" analyze ./m_frfnum.toml --controller PID --gains 1,1,1
printf 'delay = 0.1\n[plant]\ntype = "measured"\nfrf = "c_ok.csv"\n' > m_norhp.toml; frf_exact 0.1 10 50 > c_ok.csv
expect_error csv-no-rhp "rhp_poles" "$R" analyze ./m_norhp.toml --controller PID --gains 1,1,1
measured /etc/passwd > m_passwd.toml;                                   expect_error csv-etc-passwd "is not a number" "$R" analyze ./m_passwd.toml --controller PID --gains 1,1,1
printf 'delay = 0.1\n[plant]\ntype = "measured"\nfrf = "c_ok.csv"\nrhp_poles = 0\nimaginary_axis_poles = [-1]\n' > m_iaxneg.toml
expect_error csv-axis-pole-negative "imaginary-axis pole frequencies must be finite and >= 0, got -1" "$R" analyze ./m_iaxneg.toml --controller PID --gains 1,1,1
printf 'delay = 0.1\n[plant]\ntype = "measured"\nfrf = "c_ok.csv"\nrhp_poles = 0\nimaginary_axis_poles = [nan]\n' > m_iaxnan.toml
expect_error csv-axis-pole-nan "imaginary_axis_poles" "$R" analyze ./m_iaxnan.toml --controller PID --gains 1,1,1
printf 'delay = 0.1\n[plant]\ntype = "measured"\nfrf = "c_ok.csv"\nrhp_poles = 0\nl = [1.0, 1.0]\n' > m_lsize.toml
expect_error csv-l-size "" "$R" analyze ./m_lsize.toml --controller PID --gains 1,1,1
measured c_ok.csv > m_ok.toml;                                          expect_error csv-state-feedback-without-columns "" "$R" analyze ./m_ok.toml --controller RE --gains 1,1
