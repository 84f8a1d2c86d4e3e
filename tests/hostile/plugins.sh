expect_error plugin-missing "no such file" "$R" --plugin ./nope.so plugins
mkdir -p dir.so;  expect_error plugin-folder "is a folder" "$R" --plugin ./dir.so plugins
mkfifo fifo.so;   expect_error plugin-fifo "is not a regular file" "$R" --plugin ./fifo.so plugins
ln -s /dev/null null.so; expect_error plugin-devnull "is not a regular file" "$R" --plugin ./null.so plugins
printf 'hello\n' > text.so; expect_error plugin-text "no ELF header" "$R" --plugin ./text.so plugins
: > empty.so;     expect_error plugin-empty "no ELF header" "$R" --plugin ./empty.so plugins
libm=$(ls /lib/x86_64-linux-gnu/libm.so.6 /usr/lib64/libm.so.6 2> /dev/null | head -1)
if [ -n "$libm" ]; then expect_error plugin-not-receptune "not a receptune plugin" "$R" --plugin "$libm" plugins; fi
expect_error plugin-no-path "needs the path" "$R" --plugin plugins
mkdir -p pdir; ln -s "$PWD/gone.so" pdir/gone.so
RECEPTUNE_PLUGIN_PATH="$PWD/pdir" expect_error plugin-dangling "is a dangling symbolic link" "$R" plugins
expect_error plugin-env-missing "no such file" env RECEPTUNE_PLUGIN_PATH="$T/none.so" "$R" plugins

so=$(ls /lib/x86_64-linux-gnu/libz.so.1 /usr/lib64/libz.so.1 2> /dev/null | head -1)
if [ -n "$so" ]; then
  # A copy cut short: dlopen would map its segments past the end of the file (SIGBUS).
  head -c 3000 "$so" > trunc.so; expect_error plugin-truncated-elf "truncated" "$R" --plugin ./trunc.so plugins
  # Another class, another machine, an executable: refused from the header, before dlopen.
  cp "$so" class32.so; printf '\001' | dd of=class32.so bs=1 seek=4 conv=notrunc 2> /dev/null
  expect_error plugin-elf-32bit "a 32-bit ELF file" "$R" --plugin ./class32.so plugins
  cp "$so" arm.so; printf '\267\000' | dd of=arm.so bs=1 seek=18 conv=notrunc 2> /dev/null
  expect_error plugin-elf-other-machine "built for another machine (ELF machine 183" "$R" --plugin ./arm.so plugins
  cp "$so" exec.so; printf '\002\000' | dd of=exec.so bs=1 seek=16 conv=notrunc 2> /dev/null
  expect_error plugin-elf-executable "not a shared library (ELF type 2)" "$R" --plugin ./exec.so plugins
fi
expect_error plugin-executable "" "$R" --plugin "$(command -v bash)" plugins
expect_error plugin-empty-path "" "$R" --plugin '' plugins
expect_error plugin-env-text "no ELF header" env RECEPTUNE_PLUGIN_PATH="$PWD/text.so" "$R" plugins
mkdir -p pdir2; cp text.so pdir2/bad.so
expect_error plugin-env-folder-with-text "no ELF header" env RECEPTUNE_PLUGIN_PATH="$PWD/pdir2" "$R" plugins
expect_output plugin-env-empty-entries "controllers:" env RECEPTUNE_PLUGIN_PATH="::" "$R" plugins

# ---- the test plugins (build/tests/plugins): a controller and an optimizer that break their
# contracts, and libraries whose registration misbehaves. Each must end in one named error, or a
# verdict that is the built-in structure's.
if [ -n "$PLUGINS" ] && [ -f "$PLUGINS/libhostile_controller.so" ]; then
  HC="$PLUGINS/libhostile_controller.so"
  G=1.7283,1.0606,1.9955
  "$R" analyze mass_spring_1dof --controller PID --gains $G > pid.txt 2>&1
  # HOSTILE:pid is the PID: the same verdict, Ms and roots as the built-in structure.
  expect_verdict hc-pid "$(sed -n 's/^verdict: *//p' pid.txt)" "$R" --plugin "$HC" analyze mass_spring_1dof --controller HOSTILE:pid --gains $G
  expect_close hc-pid-ms "$(field out.txt 'achieved Ms:')" "$(field pid.txt 'achieved Ms:')" 1e-9
  expect_close hc-pid-abscissa "$(field out.txt 'spectral abscissa:')" "$(field pid.txt 'spectral abscissa:')" 1e-9
  # integrators() claims 1000 poles at s = 0 that C(s) does not have: the curve decides, unchanged.
  expect_verdict hc-integrators "$(sed -n 's/^verdict: *//p' pid.txt)" "$R" --plugin "$HC" analyze mass_spring_1dof --controller HOSTILE:integrators --gains $G
  expect_close hc-integrators-ms "$(field out.txt 'achieved Ms:')" "$(field pid.txt 'achieved Ms:')" 1e-9
  for m in nan inf nan_tail; do
    expect_error "hc-$m" "transfer() returned a value that is not a finite number" "$R" --plugin "$HC" analyze mass_spring_1dof --controller HOSTILE:$m --gains $G
  done
  expect_error hc-wrong-size "transfer() returned 3 entries, expected 1" "$R" --plugin "$HC" analyze mass_spring_1dof --controller HOSTILE:wrong_size --gains $G
  expect_error hc-empty "transfer() returned 0 entries, expected 1" "$R" --plugin "$HC" analyze mass_spring_1dof --controller HOSTILE:empty --gains $G
  expect_error hc-throws "transfer() threw: HOSTILE: runtime_error from transfer" "$R" --plugin "$HC" analyze mass_spring_1dof --controller HOSTILE:throws --gains $G
  expect_error hc-throws-int "transfer() threw an exception that is not a std::exception" "$R" --plugin "$HC" analyze mass_spring_1dof --controller HOSTILE:throws_int --gains $G
  expect_error hc-no-gains "takes 0 gains" "$R" --plugin "$HC" analyze mass_spring_1dof --controller HOSTILE:no_gains --gains $G
  expect_error hc-neutral-nan "high_frequency_gain() returned nan" "$R" --plugin "$HC" analyze mass_spring_1dof --controller HOSTILE:neutral_nan --gains $G
  expect_error hc-unknown-mode "unknown mode 'x'" "$R" --plugin "$HC" analyze mass_spring_1dof --controller HOSTILE:x --gains $G
  # A broken time-domain law: the frequency-domain verdict stands, roots and indices are "not
  # computed" with the reason (never numbers from mismatched matrices).
  for m in law_wrong_size law_nan; do
    expect_verdict "hc-$m" "$(sed -n 's/^verdict: *//p' pid.txt)" "$R" --plugin "$HC" analyze mass_spring_1dof --controller HOSTILE:$m --gains $G
    if grep -q "^note: time-domain indices not computed: controller time law" out.txt && ! grep -q "^time domain" out.txt; then
      report "hc-$m-no-indices" 0 ""; else report "hc-$m-no-indices" 1 "time-domain figures from a broken law"; fi
  done
  expect_error hc-simulate-law-nan "non-finite" "$R" --plugin "$HC" simulate mass_spring_1dof --controller HOSTILE:law_nan --gains $G
  HD="design mass_spring_1dof --optimizer pso --budget 100 --no-plots --threads 2"
  expect_error hc-design-box-size "default_box() returned 1 lower and 3 upper bounds, expected 3" "$R" --plugin "$HC" $HD --controller HOSTILE:box_wrong_size --out "$PWD/d"
  expect_error hc-design-box-nan "default_box() returned the bounds [0, nan] for gain 2" "$R" --plugin "$HC" $HD --controller HOSTILE:box_nan --out "$PWD/d"
  expect_error hc-design-throws-int "transfer() threw an exception that is not a std::exception" "$R" --plugin "$HC" $HD --controller HOSTILE:throws_int --out "$PWD/d"
  expect_error hc-design-nan-tail "not a finite number at s = 0 + " "$R" --plugin "$HC" $HD --controller HOSTILE:nan_tail --out "$PWD/d"
  expect_output hc-design-pid "RESULT: verified design" "$R" --plugin "$HC" $HD --controller HOSTILE:pid --out "$PWD/d"
  for v in 1 2 3 5; do
    expect_error "registration-$v" "refused" "$R" --plugin "$PLUGINS/libhostile_registration_$v.so" plugins
  done
  # A refused library leaves nothing registered, even what it added before it threw.
  "$R" --plugin "$PLUGINS/libhostile_registration_2.so" --plugin "$HC" plugins > both.txt 2>&1
  if grep -q HOSTILE_PARTIAL both.txt; then report registration-rolled-back 1 "HOSTILE_PARTIAL survived"; else report registration-rolled-back 0 ""; fi
  expect_output registration-nothing "controllers:" "$R" --plugin "$PLUGINS/libhostile_registration_4.so" plugins
  # The same file twice (two spellings) is loaded once.
  expect_output plugin-twice "HOSTILE" "$R" --plugin "$HC" --plugin "$(dirname "$HC")/../plugins/$(basename "$HC")" plugins
  if [ "$(grep -c '^  HOSTILE ' out.txt)" = 1 ]; then report plugin-twice-once 0 ""; else report plugin-twice-once 1 "listed $(grep -c '^  HOSTILE ' out.txt) times"; fi
  cp "$HC" copy_controller.so
  expect_error plugin-copy-clash "'HOSTILE' is already registered" "$R" --plugin "$HC" --plugin ./copy_controller.so plugins
  HO="$PLUGINS/libhostile_optimizer.so"
  for m in empty wrong_size nan inf batch_wrong_size ignores_stop best_outside best_wrong_size throws_int; do
    # (the NaN case names the bad coordinate's value in its message: that line is not a figure)
    NAN_OK='asked for a point whose coordinate' expect_output "ho-$m" "RESULT: the search failed (optimizer hostile" "$R" --plugin "$HO" design mass_spring_1dof --controller PID --optimizer hostile --option mode=$m --budget 100 --no-plots --threads 1 --out "$PWD/d"
    if grep -q "best point found verified" out.txt || grep -q "no point" out.txt; then :; else report "ho-$m-verified" 1 "no verification of the gate's best: $(tail -2 out.txt)"; fi
  done
  expect_error ho-option-bad "mode" "$R" --plugin "$HO" design mass_spring_1dof --controller PID --optimizer hostile --option mode=sleep --budget 100 --out "$PWD/d"
  # A hung optimizer (never returns, never calls the gate again): the watchdog ends the process
  # with one line, after the idle limit, or max(30 s, 25 %) after the time limit when not watched
  # for idleness; a bench run the same (the suite's idle_limit_s).
  HH="design mass_spring_1dof --controller PID --optimizer hostile --option mode=hangs --budget 100 --no-plots --threads 1 --out $PWD/d"
  expect_error ho-hangs-idle "s (idle limit 1 s): it is taken as hung" "$R" --plugin "$HO" $HH --idle-limit 1
  LIMIT=60 expect_error ho-hangs-time-limit "has not ended 30 s after its time limit of 0.2 s (the optimizer does not return)" "$R" --plugin "$HO" $HH --idle-limit 0 --time-limit 0.2
  expect_error ho-idle-limit-bad "idle_limit must be a finite number of seconds >= 0" "$R" --plugin "$HO" $HH --idle-limit -1
  # A process stopped (SIGSTOP, Ctrl-Z) for longer than the idle limit while its optimizer
  # computes outside the gate, then continued, is not taken as hung: the watchdog credits only
  # the time it saw the process run (run_watchdog.hpp, CreditedSeconds). Idle limit 4 s: looks
  # every 0.4 s credited up to 1.6 s each, so the 4.5 s stop counts 1.6 s, plus the rest of the
  # 0.2 s of CPU outside the gate (under 2 s of wall time even at 8x overload): < 4 s. The
  # watchdog before this rule read ~4.5 s at the continue, with the optimizer still computing,
  # and ended the run. The stop comes as soon as the optimizer announces its 0.2 s (mark file).
  rm -f naps.mark
  HOSTILE_NAPS_MARK="$PWD/naps.mark" "$R" --plugin "$HO" design mass_spring_1dof --controller PID --optimizer hostile \
    --option mode=naps --budget 100 --no-plots --threads 1 --idle-limit 4 --out "$PWD/dn" > out.txt 2> err.txt < /dev/null &
  pid=$!
  for _ in $(seq 2000); do [ -e naps.mark ] && break; sleep 0.01; done
  kill -STOP "$pid" 2> /dev/null
  sleep 0.1
  state=$(ps -o stat= -p "$pid" 2> /dev/null | cut -c1)
  sleep 4.4
  kill -CONT "$pid" 2> /dev/null
  wait "$pid"
  rc=$?
  if [ "$state" != T ]; then report ho-stopped-not-hung 1 "the run was not stopped (state '$state')"
  elif [ "$rc" = 2 ] || grep -q "taken as hung" err.txt; then report ho-stopped-not-hung 1 "exit $rc: $(tail -c 300 err.txt)"
  elif grep -q "^RESULT" out.txt; then report ho-stopped-not-hung 0 ""
  else report ho-stopped-not-hung 1 "exit $rc, no RESULT line: $(tail -c 300 out.txt) $(tail -c 200 err.txt)"; fi
  printf 'name = "hang"\nseeds = [1]\nplugins = ["%s"]\n[budget]\nevaluations = 100\nidle_limit_s = 0.5\n[optimizers]\nh = { optimizer = "hostile", options = { mode = "hangs" } }\n[[cells]]\nproblem = "mass_spring_1dof"\ncontroller = "PID"\nformulation = "F1"\noptimizers = ["h"]\n' "$HO" > hang.toml
  # (bench prints its plan on stderr first: the error is the last line)
  timeout "$LIMIT" "$R" bench hang.toml --out "$PWD/hb" --quiet > out.txt 2> err.txt < /dev/null
  rc=$?
  if [ "$rc" = 2 ] && tail -1 err.txt | grep -q '^receptune: error: optimizer hostile has not called the objective for'; then
    report ho-hangs-bench 0 ""; else report ho-hangs-bench 1 "exit $rc: $(tail -c 300 err.txt)"; fi
  printf 'name = "hang"\nseeds = [1]\n[budget]\nevaluations = 100\nidle_limit_s = -2\n[[cells]]\nproblem = "mass_spring_1dof"\ncontroller = "PID"\nformulation = "F1"\noptimizers = ["pso"]\n' > hang2.toml
  expect_error ho-idle-limit-suite-bad "idle_limit_s must be a finite number >= 0" "$R" bench hang2.toml --out "$PWD/hb2" --quiet
fi
