#!/usr/bin/env bash
# Bad input to twinctl comfort / validate and twin-monitor: a clear message naming file,
# column and line or index, no number, exit status 2. And the repeated-runs band.
#   monitor_bad_input.sh OUTDIR
source "$(dirname "$0")/lib.sh"
out=$1
rm -rf "$out" && mkdir -p "$out"

# 1 kHz, 4 s; a NaN at line 1502 (row 1500) in one copy, a 0.1 s gap in another.
awk 'BEGIN { pi = atan2(0, -1); print "time,az";
  for (k = 0; k < 4000; k++) printf "%.3f,%.6f\n", k / 1000, sin(2 * pi * 6 * k / 1000) }' > "$out/good.csv"
awk -F, 'NR == 1502 { print $1 ",nan"; next } { print }' "$out/good.csv" > "$out/nan.csv"
awk -F, 'NR < 2000 || NR > 2100 { print }' "$out/good.csv" > "$out/gap.csv"
awk -F, 'NR == 1 || NR % 10 == 2 { print }' "$out/good.csv" > "$out/slow.csv"   # 100 Hz
awk -F, 'NR <= 3001 { print }' "$out/good.csv" > "$out/short.csv"                 # 3 s of 4

run() {  # run NAME CMD...: status in $rc, stderr in $out/NAME.err
  local name=$1; shift
  set +e
  "$@" > "$out/$name.out" 2> "$out/$name.err"
  rc=$?
  set -e
  echo "--- $name: exit $rc"; cat "$out/$name.err"
}
no_number() { [ ! -s "$out/$1.out" ] || fail "$1 printed a result: $(head -c 200 "$out/$1.out")"; }

run comfort_ok "$TWIN_BIN/twinctl" comfort "$out/good.csv" --column az --axis z
expect_eq "good file" "$rc" 0
jq -e '.a_w > 0 and .weighting == "Wk" and .weighting_validity.valid_at_this_rate' "$out/comfort_ok.out" > /dev/null \
  || fail "good file: unexpected JSON"

run comfort_nan "$TWIN_BIN/twinctl" comfort "$out/nan.csv" --column az --axis z
expect_eq "NaN exit status" "$rc" 2; no_number comfort_nan
grep -q "nan.csv:1502: field 'az'" "$out/comfort_nan.err" || fail "NaN: no message naming nan.csv:1502 and column az"

run comfort_gap "$TWIN_BIN/twinctl" comfort "$out/gap.csv" --column az --axis z
expect_eq "gap exit status" "$rc" 2; no_number comfort_gap
grep -q "gap.csv: column 'az': gap in time before sample 1998" "$out/comfort_gap.err" || fail "gap: message"

run comfort_rate "$TWIN_BIN/twinctl" comfort "$out/slow.csv" --column az --axis z
expect_eq "low rate exit status" "$rc" 2; no_number comfort_rate
grep -q "slow.csv: column 'az'" "$out/comfort_rate.err" && grep -q "Wk" "$out/comfort_rate.err" \
  || fail "low rate: message does not name file, column and weighting"

run comfort_fs "$TWIN_BIN/twinctl" comfort "$out/good.csv" --column az --axis z --fs 2000
expect_eq "--fs against the times" "$rc" 2

# Units: g against m/s^2 is refused unless converted.
run validate_units "$TWIN_BIN/twinctl" validate --measured "$out/good.csv" --measured-unit m/s^2 --model "$out/good.csv" \
  --model-unit g --column az
expect_eq "unit mismatch exit status" "$rc" 2; no_number validate_units
grep -q "m/s^2" "$out/validate_units.err" && grep -q "'g'\| g:\|in g" "$out/validate_units.err" || fail "units: message"
run validate_convert "$TWIN_BIN/twinctl" validate --measured "$out/good.csv" --measured-unit m/s^2 --model "$out/good.csv" \
  --model-unit g --column az --convert-units
expect_eq "--convert-units" "$rc" 0
jq -e '.pairs[0].sprague_geers_m - 8.80665 | fabs < 1e-9' "$out/validate_convert.out" > /dev/null || fail "g -> m/s^2: M"

# Lengths: a model that stops after 3 s of a 4 s measurement.
run validate_short "$TWIN_BIN/twinctl" validate --measured "$out/good.csv" --model "$out/short.csv" --column az
expect_eq "short model exit status" "$rc" 2; no_number validate_short
grep -q "short.csv" "$out/validate_short.err" && grep -q "index" "$out/validate_short.err" || fail "short model: message"
run validate_span "$TWIN_BIN/twinctl" validate --measured "$out/good.csv" --model "$out/short.csv" --column az --to 2.5
expect_eq "the common span" "$rc" 0

# Repeated runs: n = 3 at 95 %: t(0.975, 2) = 4.303.
awk -F, 'NR == 1 { print; next } { printf "%s,%.6f\n", $1, $2 * 1.02 }' "$out/good.csv" > "$out/run2.csv"
awk -F, 'NR == 1 { print; next } { printf "%s,%.6f\n", $1, $2 * 0.97 }' "$out/good.csv" > "$out/run3.csv"
run runs "$TWIN_BIN/twinctl" validate --measured "$out/good.csv" --model "$out/run2.csv" --column az \
  --runs "$out/good.csv,$out/run2.csv,$out/run3.csv" --by time --plot "$out/runs.png"
expect_eq "runs exit status" "$rc" 0
jq -e '.pairs[0].runs.n == 3 and (.pairs[0].runs.t_quantile - 4.303 | fabs) < 5e-4' "$out/runs.out" > /dev/null \
  || fail "runs: n or t quantile"
[ -s "$out/runs.png" ] && [ -s "$out/runs_spectrum.png" ] || fail "runs: plots missing"

# twin-monitor: a config error names the file, the line and the key; exit 2 before any DDS.
printf 'version: 1\nchannels:\n  - {name: seat.z, weighting: Wq}\n' > "$out/bad_monitor.yaml"
run monitor_config "$TWIN_BIN/twin-monitor" --config "$out/bad_monitor.yaml"
expect_eq "monitor config exit status" "$rc" 2
grep -q "bad_monitor.yaml:3: field 'weighting'" "$out/monitor_config.err" || fail "monitor config: message"
echo PASS
