#!/usr/bin/env bash
# The twin's pipeline benchmarks (docs/performance.md, "The twin service"). Not a test:
# ctest never runs it, and no figure fails it (it exits non-zero only when a program
# fails). The machine should be otherwise idle.
#
#   tests/bench/twin_pipeline.sh [--build DIR] [--runs N] [--duration S] [--participant P]
#                                [--state-rate HZ] [--no-record] [--only rtf|latency]
#                                [--twin-observer FILE] [--monitor]
#
# The session: the by-wire car's J-turn (twinctl observer-session, its observer file's IMU
# at 1 kHz, six channels, wheel speeds at 100 Hz, by-wire commands at 100 Hz), S seconds
# (default 14), made once into BUILD/bench/twin/car, and streamed without its truth channels.
#   rtf      twin-ingest --speed max -> twin-observer (errorEKF; --twin-observer: another
#            observer file for the twin, e.g. with outputs.select) + twin-record, on the
#            participant profile P (default shm; twin/state at HZ of source time, default
#            the observer file's outputs.state_rate, the car's 100 Hz; 0: every update;
#            --no-record: without twin-record; --monitor: with twin-monitor too,
#            tests/bench/car_monitor.yaml: comfort on the IMU, the twin's yaw rate against the
#            gyroscope): the wall time from twin-ingest's start to twin-observer's exit;
#            real-time factor = S / wall. N runs (default 3).
#   latency  the same at --speed 1 (the session's own pace): twin-observer's latency from
#            a sample's arrival to the publication of the state it released, and the same
#            less the filter's compute in between, and less the filter's and the named
#            outputs' (--summary-json), p50 and p99. N runs.
# DDS domain 94 (TWIN_DOMAIN_ID overrides), apart from the tests' domains.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="$root/build"
runs=3
duration=14
participant=shm
state_rate=""  # (the observer file's)
record=1
monitor=0
only="rtf,latency"
twin_obs=""  # the twin's observer file, when not the session's (outputs.select, std_rate)
while [ $# -gt 0 ]; do
  case "$1" in
    --build) build="$(cd "$2" && pwd)"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    --participant) participant="$2"; shift 2 ;;
    --state-rate) state_rate="$2"; shift 2 ;;
    --no-record) record=0; shift ;;
    --monitor) monitor=1; shift ;;
    --only) only="$2"; shift 2 ;;
    --twin-observer) twin_obs="$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"; shift 2 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d'; exit 0 ;;
    *) echo "twin_pipeline.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
bin="$build/bin"
out="$build/bench/twin"
mkdir -p "$out"
export TWIN_DOMAIN_ID="${TWIN_DOMAIN_ID:-94}"
export TWIN_LOG_LEVEL="${TWIN_LOG_LEVEL:-warn}"
model="$root/twin/models/bywire_car.yaml"
obs="$root/examples/observers/bywire_car_imu_wheels.yaml"
twin_obs="${twin_obs:-$obs}"
for exe in twin-ingest twin-observer twin-record twin-monitor twinctl; do
  [ -x "$bin/$exe" ] || { echo "twin_pipeline.sh: $bin/$exe missing: build first" >&2; exit 2; }
done

pids=()
cleanup() { for p in "${pids[@]:-}"; do [ -n "$p" ] && kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

if [ ! -f "$out/car/session.yaml" ] || [ "$(cat "$out/car/duration" 2>/dev/null)" != "$duration" ]; then
  "$bin/twinctl" observer-session "$model" --observer "$obs" --inputs "$root/twin/models/inputs/bywire_car_jturn.csv" \
    --duration "$duration" --out "$out/car" 2> "$out/session.log"
  echo "$duration" > "$out/car/duration"
  # As a vehicle streams it: the readings and the by-wire commands, not the truth.
  awk '/^  - name: truth$/ { skip = 1; next } /^  - name: / { skip = 0 } !skip' "$out/car/session.yaml" > "$out/car/vehicle.yaml"
fi

# run_once NAME SPEED: ingest + twin + recorder; prints the wall seconds.
run_once() {
  local name=$1 speed=$2
  rm -f "$out/$name.mcap"
  "${TWIN_OBSERVER_EXE:-$bin/twin-observer}" --model "$model" --set bodies.chassis.mass=913 --observer "$twin_obs" --participant "$participant" \
    ${state_rate:+--state-rate "$state_rate"} --exit-on-end --idle-timeout 60 --summary-json "$out/$name.twin.json" > "$out/$name.twin.log" 2>&1 &
  local twin=$!
  pids+=("$twin")
  local rec="" subscribers=1
  if [ "$record" = 1 ]; then
    "$bin/twin-record" --out "$out/$name.mcap" --participant "$participant" > "$out/$name.record.log" 2>&1 &
    rec=$!
    pids+=("$rec")
    subscribers=2
  fi
  local mon=""
  if [ "$monitor" = 1 ]; then
    "$bin/twin-monitor" --config "$root/tests/bench/car_monitor.yaml" --participant "$participant" --exit-on-end \
      --summary-json "$out/$name.monitor.json" > "$out/$name.monitor.log" 2>&1 &
    mon=$!
    pids+=("$mon")
    subscribers=$((subscribers + 1))
  fi
  sleep 2  # (discovery)
  local t0 t1
  t0=$(date +%s.%N)
  "$bin/twin-ingest" "$out/car/vehicle.yaml" --speed "$speed" --participant "$participant" --wait-subscribers "$subscribers" \
    --wait-timeout 30 --summary-json "$out/$name.ingest.json" > "$out/$name.ingest.log" 2>&1
  wait "$twin"
  t1=$(date +%s.%N)
  if [ -n "$rec" ]; then
    kill -TERM "$rec" 2>/dev/null || true
    wait "$rec" || true
  fi
  if [ -n "$mon" ]; then
    wait "$mon" || true  # (it ends its session 1 s after the twin's last state)
  fi
  python3 -c "print(f'{$t1 - $t0:.3f}')"
}

rate_text="at the observer file's rate"
[ -n "$state_rate" ] && rate_text="at $state_rate Hz (0: every update)"
echo "twin pipeline: the car's J-turn, $duration s, errorEKF, participant $participant, twin/state $rate_text," \
  "recorder $record, monitor $monitor, $runs runs"
rtf=()
[[ ",$only," == *",rtf,"* ]] && for k in $(seq 1 "$runs"); do
  wall=$(run_once "rtf_$k" max)
  r=$(python3 -c "print(f'{$duration / $wall:.2f}')")
  rtf+=("$r")
  echo "  rtf run $k: $wall s wall, ${r}x real time"
done
[ ${#rtf[@]} -gt 0 ] && echo "  real-time factor, median of $runs: $(printf '%s\n' "${rtf[@]}" | sort -n | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')x"

[[ ",$only," == *",latency,"* ]] && for k in $(seq 1 "$runs"); do
  run_once "latency_$k" 1 > /dev/null
  python3 - "$out/latency_$k.twin.json" "$k" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
l, b, c = j["latency_ms"], j["latency_beyond_filter_ms"], j["latency_beyond_compute_ms"]
print(f"  latency run {sys.argv[2]}: {l['samples']} states; arrival -> state p50 {l['p50']:.3f} ms, p99 {l['p99']:.3f} ms; "
      f"beyond the filter p50 {b['p50']:.3f} ms, p99 {b['p99']:.3f} ms; beyond the filter and the outputs "
      f"p50 {c['p50']:.3f} ms, p99 {c['p99']:.3f} ms, max {c['max']:.3f} ms; "
      f"filter {1e3 * j['filter_s'] / max(1, j['updates']):.3f} ms, outputs {1e3 * j['outputs_s'] / max(1, j['updates']):.3f} ms per update; late {j['late']}")
PY
done
