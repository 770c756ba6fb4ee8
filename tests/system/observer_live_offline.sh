#!/usr/bin/env bash
# The twin service adds no error: synthetic sessions of the by-wire car (its observer
# file's IMU at 1 kHz and wheel speeds at 100 Hz, by-wire commands of the J-turn) and of
# the scooter (IMU and wheel speed over its step track) are replayed through twin-ingest
# into twin-observer, whose estimate (--out) must equal `twinctl estimate` on the same
# files to numerical precision, row by row. Also, for the car: the published twin/state
# and twin/innovation, and its tire forces, slips and spring travel against the truth.
#   observer_live_offline.sh OUTDIR
source "$(dirname "$0")/lib.sh"
out=$1
rm -rf "$out" && mkdir -p "$out"
root=$(cd "$(dirname "$0")/../.." && pwd)
model="$root/twin/models/bywire_car.yaml"
obs="$root/examples/observers/bywire_car_imu_wheels.yaml"

# live_offline NAME MODEL OBSERVER "SET ..." SESSION-ARGS...: a synthetic session replayed
# live (twin-ingest --speed max -> twin-observer, with twin-record) and estimated offline;
# the two estimates compared row by row.
live_offline() {
  local name=$1 model=$2 obs=$3 set=$4
  shift 4
  RUN_TIMEOUT=300 run_expect 0 "$out/$name.session.log" "$TWIN_BIN/twinctl" observer-session "$model" --observer "$obs" \
    "$@" --out "$out/$name"
  local t_start
  t_start=$(date +%s)
  # shellcheck disable=SC2086
  start_bg twin "$TWIN_BIN/twin-observer" --model "$model" $set --observer "$obs" \
    --exit-on-end --idle-timeout 60 --out "$out/$name.live.csv"
  # The recorder stops by itself once the producer and the twin have both finished (the
  # twin's last states come after the producer's end).
  start_bg rec "$TWIN_BIN/twin-record" --out "$out/$name.mcap" --exit-on-end --wait-for twin-ingest,twin-observer
  sleep 2  # (discovery of the twin's writers by the recorder, as in monitor_live_offline.sh)
  timeout 120 "$TWIN_BIN/twin-ingest" "$out/$name/session.yaml" --speed max --wait-subscribers 2 --wait-timeout 30 \
    --summary-json "$out/$name.ingest.json" > "$out/$name.ingest.log" 2>&1 || { cat "$out/$name.ingest.log"; fail "twin-ingest exited $?"; }
  wait_bounded "$twin" 120 twin-observer || fail "twin-observer exited $?"
  wait_bounded "$rec" 30 "twin-record --exit-on-end --wait-for twin-ingest,twin-observer" || fail "twin-record exited $?"
  echo "$name: replay + twin: $(( $(date +%s) - t_start )) s"
  # shellcheck disable=SC2086
  run_expect 0 "$out/$name.estimate.log" "$TWIN_BIN/twinctl" estimate --model "$model" $set \
    --session "$out/$name/session.yaml" --observer "$obs" --out "$out/$name.offline.csv" --quiet
  # Row by row, every column: the same times; values within 1e-9 of their scale (both run
  # the same engine on the same doubles).
  python3 "$root/tests/system/compare_estimates.py" "$out/$name.live.csv" "$out/$name.offline.csv" || fail "$name: live and offline estimates differ"
}

live_offline car "$model" "$obs" "--set bodies.chassis.mass=913" \
  --inputs "$root/twin/models/inputs/bywire_car_jturn.csv" --duration 1.5
# The car's named outputs on twin/state (the live CSV above holds the same values, equal to
# offline): with the exact model the tire forces and slips and the spring travel follow the
# truth within 3 standard deviations.
run_expect 0 "$out/car.exact.log" "$TWIN_BIN/twinctl" estimate --model "$model" \
  --session "$out/car/session.yaml" --observer "$obs" --out "$out/car.exact.csv" --quiet
head -1 "$out/car.live.csv" | tr ',' '\n' | grep -qx 'out:tire_fl.Fz' || fail "the live estimate has no out:tire_fl.Fz"
python3 "$root/tests/system/check_output_truth.py" "$out/car.exact.csv" "$out/car/truth.csv" \
  tire_fl.Fz tire_fr.Fz tire_rl.Fz tire_rr.Fz tire_fl.Fy tire_rr.Fy tire_fl.Fx tire_rr.Fx \
  tire_fl.slip_angle tire_rl.slip_ratio spring_fl.deflection spring_rr.deflection spring_fl.force ||
  fail "the car's estimated tire forces and spring travel are not within 3 std of the truth"
# The scooter over its step track (IMU and wheel speed; no by-wire inputs), 1.5 s.
live_offline scooter "$root/twin/models/scooter.yaml" "$root/examples/observers/scooter_imu_wheel.yaml" \
  "--set bodies.frame_and_rider.mass=14+70 --set forces.front_tyre.stiffness=111e3 --set forces.rear_tyres.stiffness=2*70e3" \
  --duration 1.5

"$TWIN_BIN/twinctl" mcap info --json "$out/car.mcap" > "$out/info.json" || fail "mcap info exited $?"
rows=$(( $(wc -l < "$out/car.live.csv") - 1 ))
used=$(python3 -c "import csv, sys; print(sum(int(r['used']) for r in csv.DictReader(open(sys.argv[1]))))" "$out/car.live.csv")
with_readings=$(python3 -c "import csv, sys; print(sum(1 for r in csv.DictReader(open(sys.argv[1])) if any(k.startswith('innovation:') and v not in ('', 'nan') for k, v in r.items())))" "$out/car.live.csv")
n_state=$(jq -r '.topics["twin/state"].messages' "$out/info.json")
n_innov=$(jq -r '.topics["twin/innovation"].messages' "$out/info.json")
echo "updates $rows ($with_readings with readings), readings used $used; recorded twin/state $n_state, twin/innovation $n_innov"
# twin/innovation is a stream (reliable, every sample): one per update with readings.
# twin/state at the observer file's outputs.state_rate, 100 Hz of source time: one state per
# ten of the car's 1 kHz updates (the CSV has them all), and the session's last update's.
# It keeps the last 16 per reader: a recorder that falls behind on a loaded host loses older
# states by the profile's design (CI, 2026-12-17: 8 of 1500 at every update), never more
# than it was sent.
expect_eq "twin/innovation messages (one per update with readings)" "$n_innov" "$with_readings"
states=$(( (rows + 9) / 10 + 1 ))
[ "$n_state" -le "$states" ] || fail "more states recorded ($n_state) than the 100 Hz rate gives ($states of $rows updates)"
below "states recorded against 90 % of those at 100 Hz" "$(( states * 9 / 10 ))" "$((n_state + 1))"
