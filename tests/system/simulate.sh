#!/usr/bin/env bash
# twinctl simulate: the IFToMM A01 pendulum to CSV and to MCAP against the exact solution,
# a bad model file, and inputs files (good, a missing column, an unknown column, NaN).
# No DDS.
#   simulate.sh OUTDIR
source "$(dirname "$0")/lib.sh"
RUN_TIMEOUT=60
out=$1
rm -rf "$out" && mkdir -p "$out"
twinctl="$TWIN_BIN/twinctl"
models="$(cd "$(dirname "$0")/../../examples/models" && pwd)"

# expect_near WHAT ACTUAL EXPECTED TOLERANCE
expect_near() {
  awk -v a="$2" -v e="$3" -v tol="$4" 'BEGIN { d = a - e; if (d < 0) d = -d; exit !(d <= tol) }' \
    || fail "$1: got $2, expected $3 +- $4"
}
# column FILE.csv NAME: the 1-based index of NAME in the header
column() {
  awk -F, -v n="$2" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == n) { print i; exit } }' "$1"
}
# last FILE.csv NAME: NAME in the last row
last() {
  local c
  c=$(column "$1" "$2")
  [ -n "$c" ] || fail "$1: no column $2 in $(head -1 "$1")"
  tail -1 "$1" | cut -d, -f"$c"
}

# 1. Pendulum, 1 s at dt 1e-3, to CSV: the exact A01 solution at t = 1 s.
run_expect 0 "$out/csv.log" "$twinctl" simulate "$models/pendulum.yaml" --duration 1 --dt 1e-3 \
  --out "$out/pendulum.csv" --summary-json "$out/pendulum.csv.json"
expect_eq "CSV rows (header + initial state + 1000 steps)" "$(wc -l < "$out/pendulum.csv")" 1002
expect_eq "last t" "$(last "$out/pendulum.csv" t)" 1
for col in P.x out:P.x; do
  expect_near "$col at t = 1 s" "$(last "$out/pendulum.csv" "$col")" -0.986291751 1e-4
done
for col in P.y out:P.y; do
  expect_near "$col at t = 1 s" "$(last "$out/pendulum.csv" "$col")" -0.165010853 1e-4
done
for col in v:P.x v:P.y kinetic_energy potential_energy total_energy constraint_violation velocity_violation iterations; do
  [ -n "$(column "$out/pendulum.csv" "$col")" ] || fail "no column $col in $(head -1 "$out/pendulum.csv")"
done
expect_eq "completed" "$(json "$out/pendulum.csv.json" .completed)" true
expect_eq "steps" "$(json "$out/pendulum.csv.json" .steps)" 1000
expect_near "energy drift (J)" "$(json "$out/pendulum.csv.json" .energy_drift)" 0 1e-3
expect_near "max constraint violation" "$(json "$out/pendulum.csv.json" .max_constraint_violation)" 0 1e-8
grep -q "done: 1000 steps" "$out/csv.log" || fail "no summary line"

# The other formulations get there too (penalty, with its soft constraints, less closely).
for f in matrixr:1e-4 penalty:5e-3; do
  tol=${f#*:} f=${f%:*}
  run_expect 0 "$out/$f.log" "$twinctl" simulate "$models/pendulum.yaml" --duration 1 --dt 1e-3 --formulation "$f" \
    --every 100 --quiet --out "$out/pendulum_$f.csv"
  expect_eq "$f: rows with --every 100" "$(wc -l < "$out/pendulum_$f.csv")" 12
  expect_near "$f: P.x at t = 1 s" "$(last "$out/pendulum_$f.csv" P.x)" -0.986291751 "$tol"
  expect_near "$f: P.y at t = 1 s" "$(last "$out/pendulum_$f.csv" P.y)" -0.165010853 "$tol"
done

# 2. The same to MCAP: one json message per step on twin/simulation, a closed file.
run_expect 0 "$out/mcap.log" "$twinctl" simulate "$models/pendulum.yaml" --duration 1 --dt 1e-3 --quiet \
  --out "$out/pendulum.mcap"
"$twinctl" mcap info --json "$out/pendulum.mcap" > "$out/pendulum.mcap.json"
expect_eq "MCAP messages" "$(json "$out/pendulum.mcap.json" '.topics["twin/simulation"].messages')" 1001
expect_eq "MCAP closed" "$(json "$out/pendulum.mcap.json" .complete)" true
expect_eq "MCAP schema" "$(json "$out/pendulum.mcap.json" '.schemas[0].encoding')" jsonschema
expect_near "MCAP duration (s)" "$(json "$out/pendulum.mcap.json" '.topics["twin/simulation"].duration_s')" 1 1e-9

# 3. A bad model file: exit 2, the message names the file and the line.
sed 's/^bodies:/bodys:/' "$models/pendulum.yaml" > "$out/bad_model.yaml"
line=$(grep -n '^bodys:' "$out/bad_model.yaml" | cut -d: -f1)
run_expect 2 "$out/bad_model.log" "$twinctl" simulate "$out/bad_model.yaml" --duration 1 --out "$out/bad.csv"
grep -q "^twinctl simulate: .*bad_model.yaml:$line:" "$out/bad_model.log" || fail "no message naming bad_model.yaml:$line"
[ ! -e "$out/bad.csv" ] || fail "a bad model still created the output"

# 4. Inputs: the pendulum with a force on the bob from inputs Fx, Fy.
cat > "$out/pushed.yaml" <<'YAML'
format: twin-model/1
name: pushed_pendulum
dimension: 2
gravity: [0, -9.81]
points:
  O: {fixed: [0, 0]}
  P: [1, 0]
bodies:
  link: {type: bar, points: [O, P], mass: 0}
  bob: {type: point_mass, point: P, mass: 1}
inputs: {Fx: N, Fy: N}
forces:
  push: {type: point_load, point: P, inputs: [Fx, Fy]}
outputs: [P]
YAML
# Fy = m g holds the bob where it is released.
printf 't,Fx,Fy\n0,0,9.81\n0.5,0,9.81\n2,0,9.81\n' > "$out/hold.csv"
run_expect 0 "$out/hold.log" "$twinctl" simulate "$out/pushed.yaml" --duration 1 --dt 1e-3 --quiet \
  --inputs "$out/hold.csv" --out "$out/hold.csv.out.csv"
expect_near "held: P.x" "$(last "$out/hold.csv.out.csv" P.x)" 1 1e-9
expect_near "held: P.y" "$(last "$out/hold.csv.out.csv" P.y)" 0 1e-9
# No inputs file for a model with inputs.
run_expect 2 "$out/no_inputs.log" "$twinctl" simulate "$out/pushed.yaml" --duration 1 --out "$out/x.csv"
grep -q "Fx" "$out/no_inputs.log" || fail "no message naming the inputs"
# A missing input column: rejected, naming it.
printf 't,Fx\n0,0\n1,0\n' > "$out/missing.csv"
run_expect 2 "$out/missing.log" "$twinctl" simulate "$out/pushed.yaml" --duration 1 --inputs "$out/missing.csv" \
  --out "$out/x.csv"
grep -q "missing.csv:1: no column for model input 'Fy'" "$out/missing.log" || fail "missing column not named"
# A column that is no input of the model.
printf 't,Fx,Fy,Fz\n0,0,0,0\n1,0,0,0\n' > "$out/unknown.csv"
run_expect 2 "$out/unknown.log" "$twinctl" simulate "$out/pushed.yaml" --duration 1 --inputs "$out/unknown.csv" \
  --out "$out/x.csv"
grep -q "unknown.csv:1: column 'Fz' is not an input" "$out/unknown.log" || fail "unknown column not named"
# NaN and time that does not increase: the line is named.
printf 't,Fx,Fy\n0,0,0\n0.5,nan,0\n' > "$out/nan.csv"
run_expect 2 "$out/nan.log" "$twinctl" simulate "$out/pushed.yaml" --duration 1 --inputs "$out/nan.csv" --out "$out/x.csv"
grep -q "nan.csv:3: column 'Fx'" "$out/nan.log" || fail "NaN not rejected on its line"
printf 't,Fx,Fy\n0,0,0\n0.5,0,0\n0.5,0,0\n' > "$out/time.csv"
run_expect 2 "$out/time.log" "$twinctl" simulate "$out/pushed.yaml" --duration 1 --inputs "$out/time.csv" --out "$out/x.csv"
grep -q "time.csv:4: t = 0.5 s does not come after" "$out/time.log" || fail "non-increasing time not rejected on its line"
[ ! -e "$out/x.csv" ] || fail "a rejected run still created the output"

# 5. Steps that do not converge. One Newton iteration with a 1e-13 tolerance: a 1 ms step
# misses it, a step halved a few times meets it; each interval starts again at 1 ms.
run_expect 0 "$out/retry.log" "$twinctl" simulate "$models/pendulum.yaml" --duration 0.005 --dt 1e-3 \
  --max-iterations 1 --tolerance 1e-13 --out "$out/retry.csv" --summary-json "$out/retry.json"
grep -q "retry: step from t = 0 s with h = 0.001 s did not converge" "$out/retry.log" || fail "no retry line"
grep -q "retry: step from t = 0.001 s with h = 0.001 s" "$out/retry.log" || fail "the next interval did not start at the nominal step"
expect_eq "retried run completed" "$(json "$out/retry.json" .completed)" true
[ "$(json "$out/retry.json" .retries)" -ge 2 ] || fail "retries not counted"
[ "$(json "$out/retry.json" .accepted_steps)" -gt 5 ] || fail "no sub-steps"
expect_eq "retried run rows" "$(wc -l < "$out/retry.csv")" 7
expect_eq "retried run last t" "$(last "$out/retry.csv" t)" 0.005
# A force of 1e300 N from t = 0.5 s: every step after that diverges, however small; the
# run stops after 6 halvings naming time, iterations and residual, exit 1, and the file
# holds every step up to t = 0.5 s, closed and valid.
printf 't,Fx,Fy\n0,0,0\n0.5,0,0\n0.5000001,1e300,0\n' > "$out/blow_up.csv"
for ext in csv mcap; do
  run_expect 1 "$out/fail_$ext.log" "$twinctl" simulate "$out/pushed.yaml" --duration 1 --dt 1e-3 \
    --inputs "$out/blow_up.csv" --out "$out/fail.$ext" --summary-json "$out/fail_$ext.json"
  grep -q "no convergence in the step from t = 0.5 s .*halved 6 times): [0-9]* Newton iterations, residual" \
    "$out/fail_$ext.log" || fail "$ext: no clear message on the failed step"
  expect_eq "$ext: retry lines" "$(grep -c 'retry:' "$out/fail_$ext.log")" 6
  expect_eq "$ext: failed run rows" "$(json "$out/fail_$ext.json" .rows)" 501
done
expect_eq "failed run: CSV rows" "$(wc -l < "$out/fail.csv")" 502
expect_eq "failed run: CSV last t" "$(last "$out/fail.csv" t)" 0.5
"$twinctl" mcap info --json "$out/fail.mcap" > "$out/fail.mcap.json"
expect_eq "failed run: MCAP closed" "$(json "$out/fail.mcap.json" .complete)" true
expect_eq "failed run: MCAP messages" "$(json "$out/fail.mcap.json" '.topics["twin/simulation"].messages')" 501

# 6. The scooter (a wheel model on the step track): --set variants, --columns, units,
# and twinctl plot over the result.
scooter="$(cd "$models/../.." && pwd)/twin/models/scooter.yaml"
run_expect 0 "$out/scooter.log" "$twinctl" simulate "$scooter" --duration 0.05 --every 64 \
  --set drivers.s.enabled=false --set forces.fork_spring.stiffness=120e3 \
  --columns out:handlebar_acc.y,out:fork_travel --out "$out/scooter.csv"
expect_eq "scooter: selected columns" "$(head -1 "$out/scooter.csv")" "t,out:handlebar_acc.y,out:fork_travel"
run_expect 0 "$out/scooter_mcap.log" "$twinctl" simulate "$scooter" --duration 0.01 --every 64 \
  --columns out:handlebar_acc.y --out "$out/scooter.mcap"
run_expect 2 "$out/scooter_col.log" "$twinctl" simulate "$scooter" --duration 0.01 --columns out:nothing --out "$out/x.csv"
grep -q "no column 'out:nothing' (the model's columns: " "$out/scooter_col.log" || fail "unknown column not named"
run_expect 2 "$out/scooter_set.log" "$twinctl" simulate "$scooter" --duration 0.01 --set forces.front_tyre.radius=oops --out "$out/x.csv"
grep -q "'radius' of force 'front_tyre'" "$out/scooter_set.log" || fail "bad override not named"
run_expect 0 "$out/plot.log" "$twinctl" plot "$out/scooter.csv" --y out:handlebar_acc.y --y out:fork_travel --out "$out/scooter.png"
[ -s "$out/scooter.png" ] || fail "no plot"
run_expect 2 "$out/plot_bad.log" "$twinctl" plot "$out/scooter.csv" --y out:nothing --out "$out/bad.png"

# 7. The 1/10 car with by-wire inputs from a file, and an input outside its declared range.
car="$(dirname "$scooter")/f1tenth.yaml"
run_expect 0 "$out/car.log" "$twinctl" simulate "$car" --inputs "$(dirname "$scooter")/inputs/f1tenth_step_steer.csv" \
  --duration 2 --every 100 --columns out:cog.x,out:cog.y,out:steer --out "$out/car.csv"
expect_eq "car: steer at 2 s" "$(last "$out/car.csv" out:steer)" 0.1
printf 't,steer,speed\n0,0,2\n1,0.5,2\n' > "$out/car_bad.csv"
run_expect 2 "$out/car_bad.log" "$twinctl" simulate "$car" --inputs "$out/car_bad.csv" --duration 1 --out "$out/x.csv"
grep -q "car_bad.csv:3: column 'steer': 0.5 rad is outside the input's declared range \[-0.35, 0.35\]" "$out/car_bad.log" \
  || fail "out-of-range input not named"

# 8. The 14-DOF by-wire car on its J-turn inputs (steer, throttle, brake from a file):
# moving at 5 s, stopped again after the braking; a throttle above 1 refused.
bywire="$(dirname "$scooter")/bywire_car.yaml"
run_expect 0 "$out/bywire.log" "$twinctl" simulate "$bywire" --inputs "$(dirname "$scooter")/inputs/bywire_car_jturn.csv" \
  --duration 14 --every 100 --columns out:cog.x,out:cog.y,out:velocity.x,out:velocity.y --out "$out/bywire.csv"
grep -q "0 retries" "$out/bywire.log" || fail "by-wire car: steps were retried"
row5=$(awk -F, 'NR > 1 && $1 + 0 >= 5 { print; exit }' "$out/bywire.csv")
v5=$(echo "$row5" | cut -d, -f4)
awk -v v="$v5" 'BEGIN { exit !(v > 5 && v < 12) }' || fail "by-wire car: vx at 5 s is $v5 m/s (expected 5..12)"
vend=$(last "$out/bywire.csv" out:velocity.x)
awk -v v="$vend" 'BEGIN { exit !(v < 0.05 && v > -0.05) }' || fail "by-wire car: not stopped at 14 s (vx $vend m/s)"
yend=$(last "$out/bywire.csv" out:cog.y)
awk -v y="$yend" 'BEGIN { exit !(y > 10) }' || fail "by-wire car: the J-turn did not turn left (y $yend m)"
printf 't,steer,throttle,brake,speed\n0,0,0,0,0\n1,0,1.5,0,0\n' > "$out/bywire_bad.csv"
run_expect 2 "$out/bywire_bad.log" "$twinctl" simulate "$bywire" --inputs "$out/bywire_bad.csv" --duration 1 --out "$out/x.csv"
grep -q "bywire_bad.csv:3: column 'throttle': 1.5 is outside the input's declared range \[0, 1\]" "$out/bywire_bad.log" \
  || { cat "$out/bywire_bad.log"; fail "out-of-range throttle not named"; }

echo "simulate: all checks passed"
