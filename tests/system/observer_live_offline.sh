#!/usr/bin/env bash
# The twin service adds no error: a synthetic session of the by-wire car (its observer
# file's IMU at 1 kHz and wheel speeds at 100 Hz, by-wire commands of the J-turn) is
# replayed through twin-ingest into twin-observer, whose estimate (--out) must equal
# `twinctl estimate` on the same files to numerical precision, row by row. Also: the
# published twin/state and twin/innovation, and nothing late at replay speed.
#   observer_live_offline.sh OUTDIR
source "$(dirname "$0")/lib.sh"
out=$1
rm -rf "$out" && mkdir -p "$out"
root=$(cd "$(dirname "$0")/../.." && pwd)
model="$root/twin/models/bywire_car.yaml"
obs="$root/examples/observers/bywire_car_imu_wheels.yaml"

RUN_TIMEOUT=300 run_expect 0 "$out/session.log" "$TWIN_BIN/twinctl" observer-session "$model" --observer "$obs" \
  --inputs "$root/twin/models/inputs/bywire_car_jturn.csv" --duration 1.5 --out "$out/car"

t_start=$(date +%s)
start_bg twin "$TWIN_BIN/twin-observer" --model "$model" --set bodies.chassis.mass=913 --observer "$obs" \
  --exit-on-end --idle-timeout 60 --out "$out/live.csv"
start_bg rec "$TWIN_BIN/twin-record" --out "$out/twin.mcap"
sleep 2  # (discovery of the twin's writers by the recorder, as in monitor_live_offline.sh)
timeout 120 "$TWIN_BIN/twin-ingest" "$out/car/session.yaml" --speed max --wait-subscribers 2 --wait-timeout 30 \
  --summary-json "$out/ingest.json" > "$out/ingest.log" 2>&1 || { cat "$out/ingest.log"; fail "twin-ingest exited $?"; }
wait_bounded "$twin" 120 twin-observer || fail "twin-observer exited $?"
sleep 1
kill -TERM "$rec"
wait_bounded "$rec" 30 twin-record || fail "twin-record exited $?"
echo "replay + twin: $(( $(date +%s) - t_start )) s"

run_expect 0 "$out/estimate.log" "$TWIN_BIN/twinctl" estimate --model "$model" --set bodies.chassis.mass=913 \
  --session "$out/car/session.yaml" --observer "$obs" --out "$out/offline.csv" --quiet

# Row by row, every column: the same times; values within 1e-9 of their scale (both run the
# same filter on the same doubles; the inputs are interpolated the same way, in another
# order of operations, and readings of one time go in channel order live, in file order
# offline: round-off apart).
python3 - "$out/live.csv" "$out/offline.csv" <<'PY' || fail "live and offline estimates differ"
import csv, math, sys
live = list(csv.reader(open(sys.argv[1]))); off = list(csv.reader(open(sys.argv[2])))
assert live[0] == off[0], "headers differ"
print(f"rows: live {len(live) - 1}, offline {len(off) - 1}")
assert len(live) == len(off), "row counts differ"
worst, where = 0.0, ""
for r, (a, b) in enumerate(zip(live[1:], off[1:]), 1):
    assert a[0] == b[0], f"row {r}: t {a[0]} against {b[0]}"
    for h, x, y in zip(live[0][1:], a[1:], b[1:]):
        x, y = float(x), float(y)
        if math.isnan(x) and math.isnan(y): continue
        d = abs(x - y) / max(1.0, abs(y))
        if d > worst: worst, where = d, f"row {r} column {h}: {x} against {y}"
print(f"largest difference {worst:.3g} ({where})")
sys.exit(0 if worst <= 1e-9 else 1)
PY

"$TWIN_BIN/twinctl" mcap info --json "$out/twin.mcap" > "$out/info.json" || fail "mcap info exited $?"
rows=$(( $(wc -l < "$out/live.csv") - 1 ))
used=$(python3 -c "import csv, sys; print(sum(int(r['used']) for r in csv.DictReader(open(sys.argv[1]))))" "$out/live.csv")
n_state=$(jq -r '.topics["twin/state"].messages' "$out/info.json")
n_innov=$(jq -r '.topics["twin/innovation"].messages' "$out/info.json")
echo "updates $rows, readings used $used; recorded twin/state $n_state, twin/innovation $n_innov"
# twin/innovation is a stream (reliable, every sample): one per reading used. twin/state
# keeps the last 16 per reader: a recorder that falls behind on a loaded host loses older
# states by the profile's design (CI, 2026-12-17: 8 of 1500), never more than it was sent.
expect_eq "twin/innovation messages (one per reading used)" "$n_innov" "$used"
[ "$n_state" -le "$rows" ] || fail "more states recorded ($n_state) than updates ($rows)"
below "states recorded against 90 % of the updates" "$(( rows * 9 / 10 ))" "$((n_state + 1))"
