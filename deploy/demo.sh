#!/usr/bin/env bash
# The main job, end to end on embedded defaults: a bundled real session (the 1/10-scale
# car's DS1) through twin-ingest -> DDS -> the twin (twin-observer: the 1/10 car's model
# and its errorEKF), twin-monitor (its forward speed against the particle filter's
# odometry, comfort) and twin-record -> MCAP, with what the twin estimated printed; then
# the MCAP replayed
# through twin-ingest --from -> DDS -> twin-record -> a second MCAP, and the two
# recordings compared message by message; then the multibody engine on the shipped
# five-bar linkage (twinctl simulate, ALI3-P, 5 s) to CSV and MCAP, the 1/10 car model
# driven by by-wire inputs from a file (a step steer) and the 14-DOF by-wire car through
# a J-turn (steer, throttle, brake from a file), with plots.
#
#   deploy/demo.sh [MANIFEST]          (default tests/data/f1tenth/DS1.yaml)
#   TWIN_DEMO_SPEED=realtime deploy/demo.sh    (default: max)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${TWIN_BUILD_DIR:-$root/build}"
manifest="${1:-$root/tests/data/f1tenth/DS1.yaml}"
speed="${TWIN_DEMO_SPEED:-max}"
out="${TWIN_DEMO_OUT:-$build/demo}"
# A domain of its own, so the demo does not mix with other twins on this host.
export TWIN_DOMAIN_ID="${TWIN_DOMAIN_ID:-77}"

"$root/deploy/setup.sh"
"$root/deploy/build.sh"
bin="$build/bin"
mkdir -p "$out"
rm -f "$out/session.mcap" "$out/replay.mcap"

pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

step() { printf '\n== %s\n' "$*"; }

step "1/6 $(basename "$manifest") -> twin-ingest (speed $speed) -> DDS -> twin-observer + twin-monitor + twin-record -> session.mcap"
# The twin: the 1/10 car's model driven by the session's commands, corrected by its IMU.
"$bin/twin-observer" --model "$root/twin/models/f1tenth.yaml" --observer "$root/examples/observers/f1tenth_imu.yaml" \
  --exit-on-end --idle-timeout 60 --out "$out/twin_estimate.csv" --summary-json "$out/twin.json" &
pids+=($!)
twin_pid=$!
"$bin/twin-monitor" --config "$root/examples/monitor/f1tenth.yaml" --exit-on-end --summary-json "$out/monitor.json" \
  > "$out/monitor.log" 2>&1 &
pids+=($!)
monitor_pid=$!
"$bin/twin-record" --out "$out/session.mcap" --exit-on-end --wait-for twin-ingest,twin-observer,twin-monitor \
  --summary-json "$out/record1.json" &
pids+=($!)
record_pid=$!
sleep 2  # (the recorder discovers the twin's and the monitor's writers before data flows)
"$bin/twin-ingest" "$manifest" --speed "$speed" --wait-subscribers 3 --summary-json "$out/ingest1.json"
wait "$twin_pid" "$monitor_pid" "$record_pid"
python3 - "$out/twin.json" "$out/monitor.json" "$out/twin_estimate.csv" <<'PY'
import csv, json, math, sys
twin, monitor = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
rows = list(csv.DictReader(open(sys.argv[3])))
print(f"twin: {twin['updates']} updates of the errorEKF, {twin['late']} late, {twin['not_finite']} not finite; "
      f"{twin['source_s'] / max(1e-9, twin['filter_s']):.0f}x real time in the filter")
print("twin estimate (chassis), every 5 s of the session:")
print("      t    forward m/s   lateral m/s   yaw rate rad/s   sideslip deg")
next_t = 0.0
for r in rows:
    t = float(r["t"])
    if t >= next_t or r is rows[-1]:
        next_t += 5.0
        u = float(r['chassis:forward_velocity'])
        slip = f"{math.degrees(float(r['chassis:sideslip'])):13.1f}" if abs(u) > 0.5 else "    (at rest)"
        print(f"  {t:6.1f}  {u:11.2f}  {float(r['chassis:lateral_velocity']):12.2f}"
              f"  {float(r['chassis:yaw_rate']):15.2f}  {slip}")
for session in monitor:
    for p in session.get("pairs", []):
        v = p.get("validation")
        if v:
            print(f"validation (twin-monitor): {p['model']} against {p['measured']} (the PF odometry, not read by the twin): "
                  f"RMSE {v['rmse']:.2f}, correlation {v['correlation']:.2f}, {v['samples']} samples")
        else:
            print(f"validation (twin-monitor): {p['model']} against {p['measured']}: {p.get('error') or p.get('refused')}")
    refused = [c for c, ch in session.get("channels", {}).items() if ch.get("refused")]
    weighted = [c for c, ch in session.get("channels", {}).items() if ch.get("comfort")]
    print(f"comfort (twin-monitor): {len(weighted)} channels weighted; {len(refused)} refused "
          f"({', '.join(refused)}: the IMU's 30 Hz is below ISO 2631-1's minimum; step 6 has a 25.6 kHz ride)")
PY

step "2/6 session.mcap -> twin-ingest --from (speed $speed) -> DDS -> twin-record -> replay.mcap"
"$bin/twin-record" --out "$out/replay.mcap" --exit-on-end --summary-json "$out/record2.json" &
pids+=($!)
replay_pid=$!
"$bin/twin-ingest" --from "$out/session.mcap" --speed "$speed" --wait-subscribers 1 --summary-json "$out/ingest2.json"
wait "$replay_pid"

step "3/6 the two recordings, message by message"
"$bin/twinctl" mcap compare "$out/session.mcap" "$out/replay.mcap"
"$bin/twinctl" mcap info "$out/session.mcap"

step "4/6 examples/models/five_bar.yaml -> twinctl simulate (ALI3-P, 2 ms, 5 s) -> five_bar.csv, five_bar.mcap"
"$bin/twinctl" simulate "$root/examples/models/five_bar.yaml" --duration 5 --dt 2e-3 --out "$out/five_bar.csv"
"$bin/twinctl" simulate "$root/examples/models/five_bar.yaml" --duration 5 --dt 2e-3 --out "$out/five_bar.mcap" --quiet
step "5/6 twin/models/f1tenth.yaml + by-wire inputs (step steer at 2 m/s), twin/models/bywire_car.yaml + a J-turn -> twinctl simulate -> f1tenth.csv, bywire_car.csv, plots"
"$bin/twinctl" simulate "$root/twin/models/f1tenth.yaml" --inputs "$root/twin/models/inputs/f1tenth_step_steer.csv" \
  --duration 5 --every 10 --out "$out/f1tenth.csv" --quiet
"$bin/twinctl" plot "$out/f1tenth.csv" --x out:cog.x --y out:cog.y --xlabel "x [m]" --ylabel "y [m]" --height 420 \
  --title "1/10 car: step steer 0.1 rad at 2 m/s" --out "$out/f1tenth_path.png"
"$bin/twinctl" simulate "$root/twin/models/bywire_car.yaml" --inputs "$root/twin/models/inputs/bywire_car_jturn.csv" \
  --duration 14 --every 20 --out "$out/bywire_car.csv" --quiet
"$bin/twinctl" plot "$out/bywire_car.csv" --y out:velocity.x --y out:acceleration.y --y out:spin_rl \
  --ylabel "vx [m/s]" --ylabel "ay [m/s^2]" --ylabel "rear left spin [rad/s]" \
  --title "by-wire car: launch, J-turn, braking to a stop" --out "$out/bywire_car_jturn.png"
step "6/6 a synthetic 25.6 kHz ride (3 triaxial accelerometers, 10 s) -> twin-ingest -> twin-monitor; twinctl comfort with plots"
"$bin/make_highrate_session" --out "$out/ride" --name ride --duration 10 >/dev/null
"$bin/twin-monitor" --exit-on-end --summary-json "$out/ride_monitor.json" &
pids+=($!)
ride_pid=$!
"$bin/twin-ingest" "$out/ride/ride.yaml" --speed "$speed" --wait-subscribers 1 --summary-json "$out/ingest3.json"
wait "$ride_pid"
"$bin/twinctl" comfort "$out/ride/ride.yaml" --column footrest.acc.z --plot "$out/ride_footrest_z.png" \
  --json "$out/ride_footrest_z.json"
printf 'footrest z (offline, equal to the monitor'"'"'s final summary in ride_monitor.json): '
grep -o '"a_w": [0-9.e-]*' "$out/ride_footrest_z.json" || true
printf '\nRecordings in %s: session.mcap holds the session with the twin'"'"'s states, innovations and the monitor'"'"'s metrics (open it in Foxglove: File > Open local file); the twin'"'"'s estimate twin_estimate.csv; the 1/10 car'"'"'s path f1tenth_path.png; the by-wire car'"'"'s J-turn bywire_car_jturn.png; comfort plots\n' "$out"
printf 'ride_footrest_z.png and ride_footrest_z_spectrum.png.\n'

