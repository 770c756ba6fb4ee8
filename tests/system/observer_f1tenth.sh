#!/usr/bin/env bash
# The 1/10 car's twin on its real session DS1 (docs/f1tenth_twin.md): the session's by-wire
# commands (roles steering_angle, speed_command) drive the model, the IMU corrects it, and
# the particle filter's odometry and pose, which the twin does not read, judge it.
#   - offline: the twin's yaw rate against the PF's under half the model alone's error, and
#     its forward speed against the PF odometry no worse than the model alone's;
#   - live: the same session replayed through twin-ingest into twin-observer (commands over
#     twin/bywire by role) gives twinctl estimate's rows to round-off.
#   observer_f1tenth.sh OUTDIR
source "$(dirname "$0")/lib.sh"
out=$1
rm -rf "$out" && mkdir -p "$out"
root=$(cd "$(dirname "$0")/../.." && pwd)
model="$root/twin/models/f1tenth.yaml"
session="$root/tests/data/f1tenth/DS1.yaml"
obs="$root/examples/observers"

for o in f1tenth_imu f1tenth_commands_only; do
  RUN_TIMEOUT=300 run_expect 0 "$out/$o.log" "$TWIN_BIN/twinctl" estimate --model "$model" --session "$session" \
    --observer "$obs/$o.yaml" --out "$out/$o.csv" --summary-json "$out/$o.json" --quiet
done
python3 "$root/tests/data/f1tenth/pf_yaw_rate.py" "$root/tests/data/f1tenth/DS1/pfPoseData.csv" "$out/pf_yaw_rate.csv" ||
  fail "pf_yaw_rate.py exited $?"
rmse() {  # rmse NAME MEASURED PAIR [ARGS]: twinctl validate's RMSE of the pair
  local name=$1 measured=$2 pair=$3
  shift 3
  run_expect 0 "$out/validate_$name.log" "$TWIN_BIN/twinctl" validate --measured "$measured" --model "$out/${name%%.*}.csv" \
    --pair "$pair" --time-column source_time_ns --time-unit ns --align source --allow-gaps --json "$out/$name.json" "$@"
  jq -r '.pairs[0].rmse' "$out/$name.json"
}
for o in f1tenth_imu f1tenth_commands_only; do
  declare "speed_$o=$(rmse "$o.speed" "$session" pfodom.vel.x=chassis:forward_velocity --model-unit m/s)"
  declare "yaw_$o=$(rmse "$o.yaw" "$out/pf_yaw_rate.csv" pf_yaw_rate=chassis:yaw_rate --model-unit rad/s --measured-unit rad/s)"
done
echo "forward speed RMSE: twin $speed_f1tenth_imu, model alone $speed_f1tenth_commands_only m/s"
echo "yaw rate RMSE: twin $yaw_f1tenth_imu, model alone $yaw_f1tenth_commands_only rad/s"
below "twin yaw-rate RMSE under half the model alone's" "$yaw_f1tenth_imu" "$(python3 -c "print($yaw_f1tenth_commands_only * 0.5)")"
below "twin forward-speed RMSE no worse than the model alone's" "$speed_f1tenth_imu" "$speed_f1tenth_commands_only"
expect_eq "by-wire commands applied" "$(jq -r '.bywire_commands' "$out/f1tenth_imu.json")" 1320

# Live: the commands arrive as twin/bywire by role, the IMU as twin/sensors.
start_bg twin "$TWIN_BIN/twin-observer" --model "$model" --observer "$obs/f1tenth_imu.yaml" \
  --exit-on-end --idle-timeout 60 --out "$out/live.csv"
sleep 1
timeout 120 "$TWIN_BIN/twin-ingest" "$session" --speed max --wait-subscribers 1 --wait-timeout 30 \
  > "$out/ingest.log" 2>&1 || { cat "$out/ingest.log"; fail "twin-ingest exited $?"; }
wait_bounded "$twin" 120 twin-observer || fail "twin-observer exited $?"
python3 "$root/tests/system/compare_estimates.py" "$out/live.csv" "$out/f1tenth_imu.csv" || fail "live and offline estimates differ"
