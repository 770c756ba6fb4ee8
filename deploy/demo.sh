#!/usr/bin/env bash
# The main job, end to end on embedded defaults: a bundled real session (the 1/10-scale
# car's DS1) through twin-ingest -> DDS -> twin-record -> MCAP, then the MCAP replayed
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

step "1/6 $(basename "$manifest") -> twin-ingest (speed $speed) -> DDS -> twin-record -> session.mcap"
"$bin/twin-record" --out "$out/session.mcap" --exit-on-end --summary-json "$out/record1.json" &
pids+=($!)
"$bin/twin-ingest" "$manifest" --speed "$speed" --wait-subscribers 1 --summary-json "$out/ingest1.json"
wait "${pids[0]}"

step "2/6 session.mcap -> twin-ingest --from (speed $speed) -> DDS -> twin-record -> replay.mcap"
"$bin/twin-record" --out "$out/replay.mcap" --exit-on-end --summary-json "$out/record2.json" &
pids+=($!)
"$bin/twin-ingest" --from "$out/session.mcap" --speed "$speed" --wait-subscribers 1 --summary-json "$out/ingest2.json"
wait "${pids[1]}"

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
"$bin/twin-ingest" "$out/ride/ride.yaml" --speed "$speed" --wait-subscribers 1 --summary-json "$out/ingest3.json"
wait "${pids[2]}"
"$bin/twinctl" comfort "$out/ride/ride.yaml" --column footrest.acc.z --plot "$out/ride_footrest_z.png" \
  --json "$out/ride_footrest_z.json"
printf 'footrest z (offline, equal to the monitor'"'"'s final summary in ride_monitor.json): '
grep -o '"a_w": [0-9.e-]*' "$out/ride_footrest_z.json" || true
printf '\nRecordings in %s (open them in Foxglove: File > Open local file); the 1/10 car'"'"'s path f1tenth_path.png; the by-wire car'"'"'s J-turn bywire_car_jturn.png; comfort plots\n' "$out"
printf 'ride_footrest_z.png and ride_footrest_z_spectrum.png.\n'

