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


# ---- scale invariance: the plant M, C a, K a^2 (times m), tau / a with the gains scaled to match
# has L(s) = L_1(s / a): the same verdict and achieved Ms, the roots scaled by a, the tracking IAE
# divided by a. Checked from 1e-12 to 1e12 in time and 1e-30..1e30 in amplitude (tau = 0.1 / a
# reaches the 1e-13 s floor at a = 1e12).
scaled() {  # a m -> n_scaled.toml (mass_spring_1dof scaled)
  awk -v a="$1" -v m="$2" 'BEGIN { printf "delay = %.17g\ntracking_horizon = %.17g\n[plant]\ntype = \"matrices\"\nM = [[%.17g]]\nC = [[%.17g]]\nK = [[%.17g]]\nb = [1.0]\nl = [1.0]\n", 0.1 / a, 100 / a, m, 0.01 * m * a, 5 * m * a * a }' > n_scaled.toml
}
sg() { awk -v a="$1" -v m="$2" -v kp="$3" -v ki="$4" -v kd="$5" 'BEGIN { printf "%.17g,%.17g,%.17g", m * a * a * kp, m * a * a * a * ki, m * a * kd }'; }
re() { awk -v a="$1" -v m="$2" 'BEGIN { printf "%.17g,%.17g", -2.6097 * m * a, -5.9599 * m * a * a }'; }
scaled 1 1
"$R" analyze ./n_scaled.toml --controller RE --gains "$(re 1 1)" > re1.txt 2>&1
"$R" analyze ./n_scaled.toml --controller PID --gains "$(sg 1 1 1.7283 1.0606 1.9955)" > pid1.txt 2>&1
for am in "1e-12 1" "1e-6 1e3" "1e6 1e-3" "1e11 1" "1e12 1" "1 1e-30" "1 1e30"; do
  set -- $am
  scaled "$1" "$2"
  expect_verdict "scale-$1-$2-re" STABLE "$R" analyze ./n_scaled.toml --controller RE --gains "$(re "$1" "$2")"
  expect_close "scale-$1-$2-re-ms" "$(field out.txt 'achieved Ms:')" "$(field re1.txt 'achieved Ms:')" 1e-6
  expect_close "scale-$1-$2-re-abscissa" "$(field out.txt 'spectral abscissa:')" \
    "$(awk -v a="$1" -v x="$(field re1.txt 'spectral abscissa:')" 'BEGIN { printf "%.17g", a * x }')" 1e-6
  expect_verdict "scale-$1-$2-pid" STABLE "$R" analyze ./n_scaled.toml --controller PID --gains "$(sg "$1" "$2" 1.7283 1.0606 1.9955)"
  expect_close "scale-$1-$2-pid-ms" "$(field out.txt 'achieved Ms:')" "$(field pid1.txt 'achieved Ms:')" 1e-6
  expect_close "scale-$1-$2-pid-iae" "$(sed -n 's/^time domain.*IAE \([-0-9.e+]*\),.*/\1/p' out.txt)" \
    "$(awk -v a="$1" -v x="$(sed -n 's/^time domain.*IAE \([-0-9.e+]*\),.*/\1/p' pid1.txt)" 'BEGIN { printf "%.17g", x / a }')" 1e-4
done

# ---- the stability boundary from both sides, judged by the roots: gains k times the published RE
# design with k just inside / outside the gain margin, and the delay just inside / outside the delay margin.
"$R" analyze mass_spring_1dof --controller RE --gains -2.6097,-5.9599 > re_pub.txt 2>&1
gm_db=$(field re_pub.txt 'gain margin:')
dm=$(field re_pub.txt 'delay margin:')
for k in 0.98 1.02; do
  g=$(awk -v k="$k" -v db="$gm_db" 'BEGIN { f = k * 10 ^ (db / 20); printf "%.17g,%.17g", -2.6097 * f, -5.9599 * f }')
  expect_verdict "gain-margin-x$k" "$([ "$k" = 0.98 ] && echo STABLE || echo UNSTABLE)" "$R" analyze mass_spring_1dof --controller RE --gains "$g"
  sed "s/^delay = .*/delay = $(awk -v k="$k" -v d="$dm" 'BEGIN { printf "%.17g", 0.1 + k * d }')/" "$SRC/benchmarks/problems/mass_spring_1dof.toml" > n_dm.toml
  expect_verdict "delay-margin-x$k" "$([ "$k" = 0.98 ] && echo STABLE || echo UNSTABLE)" "$R" analyze ./n_dm.toml --controller RE --gains -2.6097,-5.9599
done

# ---- indefinite K: an open-loop unstable plant (P = 1); no control is UNSTABLE, a stiffening
# state feedback (5 - g > 0) stabilises it -- the roots agree either way.
matrices '[[1.0]]' '[[0.01]]' '[[-5.0]]' '[1.0]' '[1.0]' 0.1 > n_negk.toml
expect_verdict negative-stiffness-open UNSTABLE "$R" analyze ./n_negk.toml --controller RE --gains 0,0
if grep -q "P = 1" out.txt; then report negative-stiffness-P 0 ""; else report negative-stiffness-P 1 "P != 1: $(grep 'P =' out.txt)"; fi
expect_verdict negative-stiffness-stabilised STABLE "$R" analyze ./n_negk.toml --controller RE --gains -2,-10
matrices '[[-1.0]]' '[[-0.01]]' '[[-5.0]]' '[1.0]' '[1.0]' 0.1 > n_negm.toml
# M, C, K all negated is the same plant with b negated: RE gains negated give the published loop.
expect_verdict negative-mass STABLE "$R" analyze ./n_negm.toml --controller RE --gains 2.6097,5.9599
expect_close negative-mass-ms "$(field out.txt 'achieved Ms:')" "$(field re_pub.txt 'achieved Ms:')" 1e-6

# ---- a 300-mass chain: the modal path's verdict against its own roots.
printf 'delay = 0.05\n[plant]\ntype = "chain"\nn = 300\nmass = 1.0\nstiffness = 100.0\nalpha = 0.002\nbeta = 5.01\n' > n_chain300.toml
expect_verdict chain-300-pid STABLE "$R" analyze ./n_chain300.toml --controller PID --gains 0.5,0.01,0.5

# ---- measured FRFs: noisy, band-limited, too short.
frf_exact 0.01 100 4000 > c_exact.csv
awk -F, 'BEGIN { srand(7) } { f = 1 + 0.01 * (2 * rand() - 1); printf "%.17g,%.17g,%.17g\n", $1, $2 * f, $3 * f }' c_exact.csv > c_noisy.csv
measured c_noisy.csv > m_noisy.toml
"$R" analyze mass_spring_1dof --controller PID --gains 1.7283,1.0606,1.9955 > pid_exact.txt 2>&1
# 1 % multiplicative noise moves |1 + L| by at most ~1 % of |L| near its minimum: Ms within 2 %.
expect_verdict measured-noisy "STABLE within the measured band [0.01, 100] rad/s, assuming |L| stays below*" "$R" analyze ./m_noisy.toml --controller PID --gains 1.7283,1.0606,1.9955
expect_close measured-noisy-ms "$(field out.txt 'achieved Ms:')" "$(field pid_exact.txt 'achieved Ms:')" 0.02
# Mode at 30 rad/s beyond data on 0.01..10 rad/s: the true loop is unstable; a scoped verdict only.
awk 'BEGIN { for (i = 0; i < 400; ++i) { w = 0.01 * exp(log(1000) * i / 399); re = 900 - w * w; im = 0.06 * w; d = re * re + im * im; printf "%.17g,%.17g,%.17g\n", w, re / d, -im / d } }' > c_band.csv
measured c_band.csv > m_band.toml
expect_output measured-band-limited "within the measured band [0.01, 10] rad/s" "$R" analyze ./m_band.toml --controller PID --gains 20,5,0.5
if grep -q '^verdict: *STABLE$' out.txt; then report measured-band-limited-scoped 1 "an unscoped STABLE"; else report measured-band-limited-scoped 0 ""; fi
printf '1,0.25,-0.0025\n2,1,-0.02\n' > c_two.csv; measured c_two.csv > m_two.toml
expect_output measured-two-rows "verdict:" "$R" analyze ./m_two.toml --controller PID --gains 0.1,0.01,0.01
if grep -q '^verdict: *STABLE$' out.txt; then report measured-two-rows-scoped 1 "an unscoped STABLE from two samples"; else report measured-two-rows-scoped 0 ""; fi
