#!/usr/bin/env bash
# twinctl observer-session and twinctl estimate: the observer benchmark's five-bar with two
# crank encoders as a synthetic session, estimated by the errorEKF and the SSUKF with the
# benchmark's wrong model (gravity 8.81, cranks pi/16 off); then bad input: a sensor
# channel the session lacks, an unknown filter, an observer file with an unknown key, and
# a session whose readings hold NaN and a row with time going backwards. No DDS.
#   estimate.sh OUTDIR
source "$(dirname "$0")/lib.sh"
out=$1
rm -rf "$out" && mkdir -p "$out"
twinctl="$TWIN_BIN/twinctl"
root="$(cd "$(dirname "$0")/../.." && pwd)"
models="$root/examples/models"
observers="$root/examples/observers"


run_expect 0 "$out/session.log" "$twinctl" observer-session "$models/five_bar.yaml" \
  --observer "$observers/five_bar_encoders.yaml" --duration 10 --seed 7 --out "$out/five_bar"
expect_eq "readings rows (header + 2000)" "$(wc -l < "$out/five_bar/readings.csv")" 2001

wrong=(--model "$models/five_bar.yaml" --set 'gravity=[0, -8.81]' --set 'coordinates.theta1.initial=pi/16'
       --set 'coordinates.theta2.initial=pi + pi/16')
for f in errorekf ssukf; do
  run_expect 0 "$out/$f.log" "$twinctl" estimate "${wrong[@]}" --session "$out/five_bar/session.yaml" \
    --observer "$observers/five_bar_encoders.yaml" --filter $f --out "$out/$f.csv" --summary-json "$out/$f.json" -q
  expect_eq "$f rows (header + 2000)" "$(wc -l < "$out/$f.csv")" 2001
  for c in theta1 theta2; do
    rmse=$(summary "$out/$f.json" "j['rmse']['$c']['position']")
    open=$(summary "$out/$f.json" "j['open_loop_rmse']['$c']['position']")
    below "$f $c angle RMSE under the encoder's sigma (1 deg)" "$rmse" 0.017453
    below "$f $c angle RMSE under 10 % of the open loop's" "$rmse" "$(times "$open" 0.1)"
  done
  expect_eq "$f covariance failures" "$(summary "$out/$f.json" "j['covariance_bad']")" 0
done

# The SSUKF in dependent coordinates (filter.formulation: penalty): every coordinate in
# the estimate, the angles as good.
sed 's/^  kind: errorekf/  kind: ssukf\n  formulation: penalty/' "$observers/five_bar_encoders.yaml" > "$out/penalty.yaml"
run_expect 0 "$out/penalty.log" "$twinctl" estimate "${wrong[@]}" --session "$out/five_bar/session.yaml" \
  --observer "$out/penalty.yaml" --out "$out/penalty.csv" --summary-json "$out/penalty.json" -q
head -1 "$out/penalty.csv" | grep -q ",P2.x,P2.x.std," || fail "the dependent-coordinate estimate has no column P2.x"
for c in theta1 theta2; do
  below "SSUKF penalty $c angle RMSE under the encoder's sigma" "$(summary "$out/penalty.json" "j['rmse']['$c']['position']")" 0.017453
done
run_expect 2 "$out/penalty_ekf.log" "$twinctl" estimate "${wrong[@]}" --session "$out/five_bar/session.yaml" \
  --observer "$out/penalty.yaml" --filter errorekf --out "$out/x.csv"
grep -q "run on the matrix-R formulation .*the UKF and SSUKF run on the penalty formulation too" "$out/penalty_ekf.log" \
  || fail "no message that the errorEKF needs matrix-R"

# Bad input.
run_expect 2 "$out/bad_filter.log" "$twinctl" estimate "${wrong[@]}" --session "$out/five_bar/session.yaml" \
  --observer "$observers/five_bar_encoders.yaml" --filter kalman --out "$out/x.csv"
sed 's/channel: encoder.theta2,/channel: encoder.theta3,/' "$observers/five_bar_encoders.yaml" > "$out/missing_channel.yaml"
run_expect 2 "$out/missing_channel.log" "$twinctl" estimate "${wrong[@]}" --session "$out/five_bar/session.yaml" \
  --observer "$out/missing_channel.yaml" --out "$out/x.csv"
grep -q "sensor 'crank_b' reads channel 'encoder.theta3', which session .* does not have (channels: encoder.theta1, encoder.theta2" \
  "$out/missing_channel.log" || fail "no message naming the missing channel"
sed 's/^  dt: 0.005 .*/  dt: 0.005\n  colour: blue/' "$observers/five_bar_encoders.yaml" > "$out/unknown_key.yaml"
run_expect 2 "$out/unknown_key.log" "$twinctl" estimate "${wrong[@]}" --session "$out/five_bar/session.yaml" \
  --observer "$out/unknown_key.yaml" --out "$out/x.csv"
grep -q "unknown_key.yaml:[0-9]*: unknown key 'colour' in 'filter'" "$out/unknown_key.log" || fail "no message naming the unknown key"
# An output selection that matches nothing names the pattern and the outputs there are; a
# negative std rate names its field and line.
{ cat "$observers/five_bar_encoders.yaml"; printf 'outputs:\n  select: [tire_*]\n'; } > "$out/bad_select.yaml"
run_expect 2 "$out/bad_select.log" "$twinctl" estimate "${wrong[@]}" --session "$out/five_bar/session.yaml" \
  --observer "$out/bad_select.yaml" --out "$out/x.csv"
grep -q "outputs.select: 'tire_\*' matches none of the outputs of" "$out/bad_select.log" || fail "no message naming the pattern"
{ cat "$observers/five_bar_encoders.yaml"; printf 'outputs:\n  std_rate: -5\n'; } > "$out/bad_rate.yaml"
run_expect 2 "$out/bad_rate.log" "$twinctl" estimate "${wrong[@]}" --session "$out/five_bar/session.yaml" \
  --observer "$out/bad_rate.yaml" --out "$out/x.csv"
grep -q "bad_rate.yaml:[0-9]*: .*std_rate.*>= 0 Hz" "$out/bad_rate.log" || fail "no message naming std_rate"
# NaN readings are skipped and counted; a row whose time goes backwards is dropped by the
# session reader and reported; the rest is estimated.
mkdir -p "$out/damaged" && cp "$out/five_bar/session.yaml" "$out/five_bar/truth.csv" "$out/damaged/"
awk -F, 'NR == 101 || NR == 102 { $2 = "nan" } NR == 201 { print "0.5," $2 "," $3; } { print }' OFS=, \
  "$out/five_bar/readings.csv" > "$out/damaged/readings.csv"
run_expect 0 "$out/damaged.log" "$twinctl" estimate "${wrong[@]}" --session "$out/damaged/session.yaml" \
  --observer "$observers/five_bar_encoders.yaml" --out "$out/damaged.csv" --summary-json "$out/damaged.json"
grep -q "time goes backwards" "$out/damaged.log" || fail "the backwards row was not reported"
nan=$(summary "$out/damaged.json" "j['not_finite'] + j['rejected_samples']")
below "NaN readings counted" 0 "$nan"
below "damaged session: angle RMSE under 1 deg" "$(summary "$out/damaged.json" "j['rmse']['theta1']['position']")" 0.017453
echo "estimate.sh: ok"
