#!/usr/bin/env bash
# Live equals offline: a 25.6 kHz session (seat accelerometer x, y, z, a model of z at 1 kHz,
# a 100 Hz channel and a channel with a NaN) is replayed through twin-ingest into
# twin-monitor (and twin-record); the monitor's final summary must equal `twinctl comfort`
# and `twinctl validate` on the same files. Also: the published topics hold running
# metrics at 1 Hz of source time and one final summary per channel; the 100 Hz channel is
# refused, the NaN counted; the offline commands refuse the bad channels.
#   monitor_live_offline.sh OUTDIR
source "$(dirname "$0")/lib.sh"
out=$1
rm -rf "$out" && mkdir -p "$out"

# 6 s at 25.6 kHz (153600 rows), deterministic. Times in s with 10 decimals: k / 25600 s
# is exact in decimal, so the batches are uniform (39062500 ps).
awk 'BEGIN {
  srand(7); pi = atan2(0, -1); fs = 25600; n = 6 * fs;
  print "t,ax,ay,az,floor_z";
  for (k = 0; k < n; k++) {
    t = k / fs;
    bump = (t > 2.0 && t < 2.3) ? 3.0 * sin(2 * pi * 12 * (t - 2.0)) : 0;
    ax = 0.4 * sin(2 * pi * 1.5 * t) + 0.2 * (rand() - 0.5);
    ay = 0.3 * sin(2 * pi * 2.5 * t + 0.4) + 0.2 * (rand() - 0.5);
    az = 9.80665 + 0.8 * sin(2 * pi * 5 * t) + 0.3 * sin(2 * pi * 40 * t) + bump + 0.3 * (rand() - 0.5);
    fz = (k == 70000) ? "nan" : sprintf("%.9f", 0.5 * sin(2 * pi * 8 * t));
    printf "%.10f,%.9f,%.9f,%.9f,%s\n", t, ax, ay, az, fz;
  }
}' > "$out/daq.csv"
# The model: z at 1 kHz, 5 % high and slightly late (2 ms), no noise.
awk 'BEGIN {
  pi = atan2(0, -1); fs = 1000; n = 6 * fs;
  print "t,mz";
  for (k = 0; k <= n; k++) {
    t = k / fs; u = t - 0.002;
    bump = (u > 2.0 && u < 2.3) ? 3.0 * sin(2 * pi * 12 * (u - 2.0)) : 0;
    printf "%.6f,%.9f\n", t, 1.05 * (9.80665 + 0.8 * sin(2 * pi * 5 * u) + 0.3 * sin(2 * pi * 40 * u) + bump);
  }
}' > "$out/model.csv"
awk 'BEGIN { print "t,imu_z"; for (k = 0; k < 600; k++) printf "%.4f,%.6f\n", k / 100, 9.81 + 0.1 * sin(k / 10) }' \
  > "$out/imu.csv"
cat > "$out/session.yaml" <<'YAML'
version: 1
session: {id: monitor-live-1, vehicle_id: testcar, batch_period_s: 0.02}
sources:
  - name: daq
    type: csv
    path: daq.csv
    time: {column: t, unit: s, epoch_ns: 1700000000000000000}
    channels:
      - {name: seat.acc.x, column: ax, quantity: acceleration, unit: m/s^2, body: cabin, location: seat, axis: x, rate_hz: 25600}
      - {name: seat.acc.y, column: ay, quantity: acceleration, unit: m/s^2, body: cabin, location: seat, axis: y, rate_hz: 25600}
      - {name: seat.acc.z, column: az, quantity: acceleration, unit: m/s^2, body: cabin, location: seat, axis: z, rate_hz: 25600}
      - {name: floor.acc.z, column: floor_z, quantity: acceleration, unit: m/s^2, body: cabin, location: floor, axis: z, rate_hz: 25600}
  - name: model
    type: csv
    path: model.csv
    time: {column: t, unit: s, epoch_ns: 1700000000000000000}
    channels:
      - {name: model.acc.z, column: mz, quantity: acceleration, unit: m/s^2, rate_hz: 1000}
  - name: imu
    type: csv
    path: imu.csv
    time: {column: t, unit: s, epoch_ns: 1700000000000000000}
    channels:
      - {name: imu.acc.z, column: imu_z, quantity: acceleration, unit: m/s^2, body: chassis, location: imu, axis: z, rate_hz: 100}
YAML
cat > "$out/monitor.yaml" <<'YAML'
version: 1
channels:
  - {name: model.acc.z, ignore: true}
pairs:
  - {measured: seat.acc.z, model: model.acc.z}
YAML

t_start=$(date +%s)
start_bg mon "$TWIN_BIN/twin-monitor" --config "$out/monitor.yaml" --exit-on-end --idle-timeout 60 \
  --summary-json "$out/summary.json"
start_bg rec "$TWIN_BIN/twin-record" --out "$out/metrics.mcap"
# twin-ingest waits for the monitor's and the recorder's readers of twin/sensors, not for
# the recorder to match the monitor's metrics writers; on a loaded host that discovery
# took longer than the 2 s replay, and the recording held no metrics (CI, 2026-12-17).
# Two seconds for it (discovery on loopback takes tens of milliseconds when idle).
sleep 2
timeout 120 "$TWIN_BIN/twin-ingest" "$out/session.yaml" --speed max --wait-subscribers 2 --wait-timeout 30 \
  --summary-json "$out/ingest.json" > "$out/ingest.log" 2>&1 || { cat "$out/ingest.log"; fail "twin-ingest exited $?"; }
wait_bounded "$mon" 60 twin-monitor || fail "twin-monitor exited $?"
sleep 1
kill -TERM "$rec"
wait_bounded "$rec" 30 twin-record || fail "twin-record exited $?"
echo "replay + monitor: $(( $(date +%s) - t_start )) s"

S="$out/summary.json"
[ -s "$S" ] || fail "no summary written"
expect_eq "sessions in the summary" "$(jq length "$S")" 1
expect_eq "end reason" "$(jq -r '.[0].end_reason' "$S")" "twin-ingest finished"
jq -r '.[0].refused[]' "$S"
jq -e '.[0].channels["imu.acc.z"].refused | test("Wk")' "$S" > /dev/null || fail "the 100 Hz channel was not refused"
expect_eq "floor.acc.z gaps (the NaN row the ingest dropped)" "$(jq '.[0].channels["floor.acc.z"].gaps' "$S")" 1
expect_eq "ingest rejected" "$(jq .rejected "$out/ingest.json")" 1

# Offline, on the same files.
status=0
for ch in seat.acc.x seat.acc.y seat.acc.z; do
  "$TWIN_BIN/twinctl" comfort "$out/session.yaml" --column "$ch" --json "$out/$ch.json" || fail "twinctl comfort $ch exited $?"
  # Relative difference of each metric; 1e-12: both run the same filter and accumulator on the
  # same doubles (CDR carries them bit for bit), so anything but round-off-free agreement is a bug.
  for k in a_w vdv mtvv crest_factor running_rms.max_exponential msdv; do
    live=$(jq ".[0].channels[\"$ch\"].comfort.$k" "$S")
    off=$(jq ".$k" "$out/$ch.json")
    rel=$(jq -n --argjson a "$live" --argjson b "$off" '(($a - $b) | fabs) / ([($b | fabs), 1e-300] | max)')
    printf '%-11s %-28s live %-22s offline %-22s rel %s\n' "$ch" "$k" "$live" "$off" "$rel"
    jq -e -n --argjson r "$rel" '$r <= 1e-12' > /dev/null || status=1
  done
done
[ "$status" = 0 ] || fail "live and offline comfort metrics differ"
vs_live=$(jq '.[0].channels["seat.acc.z"].comfort.vector_sum' "$S")
vs_off=$(jq -n --slurpfile x "$out/seat.acc.x.json" --slurpfile y "$out/seat.acc.y.json" --slurpfile z "$out/seat.acc.z.json" \
  '[$x[0], $y[0], $z[0]] | map(.axis_factor * .a_w | . * .) | add | sqrt')
echo "vector sum live $vs_live offline $vs_off"
jq -e -n --argjson a "$vs_live" --argjson b "$vs_off" '(($a - $b) | fabs) <= 1e-12 * $b' > /dev/null || fail "vector sum differs"

"$TWIN_BIN/twinctl" validate --measured "$out/session.yaml" --model "$out/session.yaml" --pair seat.acc.z=model.acc.z \
  --json "$out/validate.json" || fail "twinctl validate exited $?"
# The plain model CSV (no epoch: aligned at the start) gives the same numbers.
"$TWIN_BIN/twinctl" validate --measured "$out/session.yaml" --model "$out/model.csv" --pair seat.acc.z=mz \
  --model-unit m/s^2 --align start --json "$out/validate_csv.json" || fail "twinctl validate (csv) exited $?"
for k in samples rmse nrmse theil_u theil_um theil_us theil_uc sprague_geers_m sprague_geers_p sprague_geers_c \
         russell_rm russell_rp russell_rc correlation; do
  live=$(jq ".[0].pairs[0].validation.$k" "$S")
  off=$(jq ".pairs[0].$k" "$out/validate.json")
  csv=$(jq ".pairs[0].$k" "$out/validate_csv.json")
  rel=$(jq -n --argjson a "$live" --argjson b "$off" '(($a - $b) | fabs) / ([($b | fabs), 1e-300] | max)')
  printf 'validation %-18s live %-22s offline %-22s csv %-22s rel %s\n' "$k" "$live" "$off" "$csv" "$rel"
  jq -e -n --argjson r "$rel" '$r <= 1e-12' > /dev/null || status=1
  [ "$off" = "$csv" ] || status=1
done
[ "$status" = 0 ] || fail "live and offline validation metrics differ"

# The published topics: running metrics at 1 Hz of source time and one final summary per channel.
"$TWIN_BIN/twinctl" mcap info --json "$out/metrics.mcap" > "$out/metrics_info.json"
n_comfort=$(jq -r '.topics["twin/metrics/comfort"].messages' "$out/metrics_info.json")
n_valid=$(jq -r '.topics["twin/metrics/validation"].messages' "$out/metrics_info.json")
echo "recorded: $n_comfort comfort, $n_valid validation messages"
# 4 weighted channels x (5 or 6 running + 1 final); the pair: >= 5.
[ "$n_comfort" -ge 24 ] && [ "$n_comfort" -le 28 ] || fail "comfort messages: $n_comfort, expected 24..28"
[ "$n_valid" -ge 5 ] || fail "validation messages: $n_valid"

# Offline refusals: the NaN channel (naming file and line), the 100 Hz channel (rate too low).
set +e
"$TWIN_BIN/twinctl" comfort "$out/session.yaml" --column floor.acc.z > /dev/null 2> "$out/nan.err"; rc_nan=$?
"$TWIN_BIN/twinctl" comfort "$out/session.yaml" --column imu.acc.z > /dev/null 2> "$out/rate.err"; rc_rate=$?
set -e
cat "$out/nan.err" "$out/rate.err"
expect_eq "NaN channel exit status" "$rc_nan" 2
grep -q "daq.csv:70002" "$out/nan.err" || fail "the NaN message does not name daq.csv:70002"
expect_eq "low-rate channel exit status" "$rc_rate" 2
grep -q "Wk" "$out/rate.err" && grep -q "imu.acc.z" "$out/rate.err" || fail "the low-rate message does not name the weighting and column"
echo "PASS ($(( $(date +%s) - t_start )) s)"
