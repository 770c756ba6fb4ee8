#!/usr/bin/env bash
# The observers on the vehicles (docs/observers.md, "Vehicles"): synthetic sessions of the
# by-wire car (the J-turn's launch and turn-in, driven by its by-wire commands) and of the
# scooter over its step track, estimated by the errorEKF (tangent transition) and the SSUKF
# with models whose errors the example files describe. Checks that each runs to the end
# without a failed correction or a bad covariance, that the errorEKF cuts the open loop's
# error where the model error shows (the car's forward speed and yaw rate, the scooter's
# pitch rate), and the by-wire channels and multi-rate readings of the session. No DDS.
#   estimate_vehicles.sh OUTDIR
source "$(dirname "$0")/lib.sh"
out=$1
rm -rf "$out" && mkdir -p "$out"
twinctl="$TWIN_BIN/twinctl"
root="$(cd "$(dirname "$0")/../.." && pwd)"
observers="$root/examples/observers"

# The car: 8 s of the J-turn (launch at 0.7 s, steering from 6 s).
car=(--model "$root/twin/models/bywire_car.yaml" --set bodies.chassis.mass=913)
run_expect 0 "$out/car_session.log" "$twinctl" observer-session "$root/twin/models/bywire_car.yaml" \
  --observer "$observers/bywire_car_imu_wheels.yaml" --inputs "$root/twin/models/inputs/bywire_car_jturn.csv" \
  --duration 8 --out "$out/car"
expect_eq "IMU rows (header + 8000, every 1 ms step)" "$(wc -l < "$out/car/readings.csv")" 8001
expect_eq "wheel-speed rows (header + 800, at 100 Hz)" "$(wc -l < "$out/car/readings_100hz.csv")" 801
expect_eq "by-wire rows (header + 801: at 100 Hz over 8 s; the inputs file's 8 rows fall on that grid)" "$(wc -l < "$out/car/bywire.csv")" 802
RUN_TIMEOUT=300 run_expect 0 "$out/car_errorekf.log" "$twinctl" estimate "${car[@]}" --session "$out/car/session.yaml" \
  --observer "$observers/bywire_car_imu_wheels.yaml" --out "$out/car_errorekf.csv" --summary-json "$out/car_errorekf.json" -q
for q in forward_velocity yaw_rate; do
  rmse=$(summary "$out/car_errorekf.json" "j['chassis_rmse']['$q']")
  open=$(summary "$out/car_errorekf.json" "j['chassis_open_loop_rmse']['$q']")
  below "car errorEKF $q RMSE under half the open loop's" "$rmse" "$(times "$open" 0.5)"
done
expect_eq "car errorEKF failed corrections" "$(summary "$out/car_errorekf.json" "j['failed']")" 0
expect_eq "car errorEKF bad covariances" "$(summary "$out/car_errorekf.json" "j['covariance_bad']")" 0

# The SSUKF on the car costs 30 multibody steps per update: 1 s of it.
run_expect 0 "$out/car_short.log" "$twinctl" observer-session "$root/twin/models/bywire_car.yaml" \
  --observer "$observers/bywire_car_imu_wheels.yaml" --inputs "$root/twin/models/inputs/bywire_car_jturn.csv" \
  --duration 1 --out "$out/car_short"
RUN_TIMEOUT=300 run_expect 0 "$out/car_ssukf.log" "$twinctl" estimate "${car[@]}" --session "$out/car_short/session.yaml" \
  --observer "$observers/bywire_car_imu_wheels.yaml" --filter ssukf --out "$out/car_ssukf.csv" --summary-json "$out/car_ssukf.json" -q
expect_eq "car SSUKF multibody steps per update" "$(summary "$out/car_ssukf.json" "round(j['multibody_steps_per_update'])")" 30
expect_eq "car SSUKF failed corrections" "$(summary "$out/car_ssukf.json" "j['failed']")" 0

# The scooter over its track.
scooter=(--model "$root/twin/models/scooter.yaml" --set bodies.frame_and_rider.mass=14+70
         --set forces.front_tyre.stiffness=111e3 --set 'forces.rear_tyres.stiffness=2*70e3')
run_expect 0 "$out/scooter_session.log" "$twinctl" observer-session "$root/twin/models/scooter.yaml" \
  --observer "$observers/scooter_imu_wheel.yaml" --duration 6 --out "$out/scooter"
for f in errorekf ssukf; do
  run_expect 0 "$out/scooter_$f.log" "$twinctl" estimate "${scooter[@]}" --session "$out/scooter/session.yaml" \
    --observer "$observers/scooter_imu_wheel.yaml" --filter $f --out "$out/scooter_$f.csv" --summary-json "$out/scooter_$f.json" -q
  expect_eq "scooter $f failed corrections" "$(summary "$out/scooter_$f.json" "j['failed']")" 0
  expect_eq "scooter $f bad covariances" "$(summary "$out/scooter_$f.json" "j['covariance_bad']")" 0
done
rmse=$(summary "$out/scooter_errorekf.json" "j['chassis_rmse']['pitch_rate']")
open=$(summary "$out/scooter_errorekf.json" "j['chassis_open_loop_rmse']['pitch_rate']")
below "scooter errorEKF pitch-rate RMSE under half the open loop's" "$rmse" "$(times "$open" 0.5)"

# Bad input: a model input without its channel.
sed 's/  brake: {channel: bywire.brake}/  brake: {channel: bywire.pedal}/' "$observers/bywire_car_imu_wheels.yaml" > "$out/no_brake.yaml"
run_expect 2 "$out/no_brake.log" "$twinctl" estimate "${car[@]}" --session "$out/car_short/session.yaml" \
  --observer "$out/no_brake.yaml" --out "$out/x.csv" -q
grep -q "model input 'brake' reads channel 'bywire.pedal', which session .* does not have" "$out/no_brake.log" ||
  fail "no message naming the input's missing channel"
echo "estimate_vehicles: ok"
