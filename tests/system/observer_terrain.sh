#!/usr/bin/env bash
# A twin whose model's road is {type: terrain} takes its road mesh from twin/terrain/mesh:
# a surveyed mesh (a flat ground of 2 m squares, here) published as tiles by
# `twinctl terrain-publish` before the twin starts (latched: the twin joins late), then the
# car's synthetic session replayed into the twin. Its estimate must equal `twinctl
# estimate` with the same mesh read from the file, row by row. And a twin whose road never
# comes stops with exit 2 naming the map.
#   observer_terrain.sh OUTDIR
source "$(dirname "$0")/lib.sh"
out=$1
rm -rf "$out" && mkdir -p "$out"
root=$(cd "$(dirname "$0")/../.." && pwd)
model="$root/twin/models/bywire_car.yaml"
obs="$root/examples/observers/bywire_car_imu_wheels.yaml"

# The ground: 80 m x 60 m of 2 m squares around the J-turn's start, z = 0.
python3 - "$out/ground.obj" <<'PY'
import sys
nx, ny, h, x0, y0 = 40, 30, 2.0, -20.0, -30.0
with open(sys.argv[1], "w") as f:
    for j in range(ny + 1):
        for i in range(nx + 1):
            f.write(f"v {x0 + i * h} {y0 + j * h} 0\n")
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i + 1
            f.write(f"f {a} {a + 1} {a + nx + 2}\nf {a} {a + nx + 2} {a + nx + 1}\n")
PY

RUN_TIMEOUT=300 run_expect 0 "$out/session.log" "$TWIN_BIN/twinctl" observer-session "$model" --observer "$obs" \
  --inputs "$root/twin/models/inputs/bywire_car_jturn.csv" --duration 1.5 --out "$out/car"
run_expect 0 "$out/estimate.log" "$TWIN_BIN/twinctl" estimate --model "$model" --set "road={type: mesh, file: $out/ground.obj}" \
  --session "$out/car/session.yaml" --observer "$obs" --out "$out/offline.csv" --quiet

start_bg pub "$TWIN_BIN/twinctl" terrain-publish "$out/ground.obj" --map-id ground --tile-size 20 --duration 120
sleep 1
start_bg twin "$TWIN_BIN/twin-observer" --model "$model" --set "road={type: terrain, map_id: ground}" --observer "$obs" \
  --terrain-timeout 30 --exit-on-end --idle-timeout 60 --out "$out/live.csv"
sleep 2  # (the road mesh, then discovery of the twin's readers)
timeout 120 "$TWIN_BIN/twin-ingest" "$out/car/session.yaml" --speed max --wait-subscribers 1 --wait-timeout 30 \
  > "$out/ingest.log" 2>&1 || { cat "$out/ingest.log"; fail "twin-ingest exited $?"; }
wait_bounded "$twin" 120 twin-observer || fail "twin-observer exited $?"
kill -TERM "$pub"
wait_bounded "$pub" 30 "twinctl terrain-publish" || fail "twinctl terrain-publish exited $?"
python3 "$root/tests/system/compare_estimates.py" "$out/live.csv" "$out/offline.csv" || fail "the twin on the published mesh differs from offline"

# Nobody publishes the map: the twin stops, naming it.
set +e
TWIN_LOG_LEVEL=info timeout 60 "$TWIN_BIN/twin-observer" --model "$model" --set "road={type: terrain, map_id: nowhere}" \
  --observer "$obs" --terrain-timeout 2 > "$out/no_map.log" 2>&1
status=$?
set -e
expect_eq "twin-observer without its road mesh: exit status" "$status" 2
grep -q "no whole road mesh 'nowhere' on twin/terrain/mesh within" "$out/no_map.log" || { cat "$out/no_map.log"; fail "no message naming the map"; }
# Offline without the mesh: refused, saying what to give instead.
run_expect 2 "$out/offline_terrain.log" "$TWIN_BIN/twinctl" estimate --model "$model" --set "road={type: terrain}" \
  --session "$out/car/session.yaml" --observer "$obs" --out "$out/x.csv"
grep -q "type terrain is the road mesh of twin/terrain/mesh" "$out/offline_terrain.log" || fail "no message for a terrain road offline"
echo "observer_terrain: the twin on the published mesh equals offline"
