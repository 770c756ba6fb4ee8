#!/usr/bin/env bash
# The seed scooter study on twin/models/scooter.yaml (docs/scooter.md): the seven-step track
# at 6 and 11 km/h; handlebar vertical acceleration; ISO 2631-1 Wk weighted r.m.s. over the
# passage; the front suspension at 200/160/120 N/mm and the front tyre at 119/99/79 N/mm.
#
# Usage: docs/studies/scooter_study.sh [BUILD_DIR] [OUT_DIR]
#   BUILD_DIR default build (deploy/build.sh), OUT_DIR default build/scooter_study.
# Writes per run OUT_DIR/<run>.csv (t and the outputs, 25.6 kHz) and <run>.json (twinctl
# comfort), the table OUT_DIR/table.md and the figures OUT_DIR/*.png.
#
# Passage: from the front wheel's first contact with the first step (its centre 2 cm
# before the step: a 0.1 m ring meets a 2 mm edge sqrt(2 R h) ahead), minus 0.1 s, to the
# rear wheel leaving the last step, plus 0.5 s for the ring-down. Pre-processing as in the
# seed: low-pass 250 Hz (zero phase), then Wk (comfort, z), decimation as twin-monitor.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$root/build}"
out="${2:-$build/scooter_study}"
twinctl="$build/bin/twinctl"
model="$root/twin/models/scooter.yaml"
mkdir -p "$out"
[ -x "$twinctl" ] || { echo "scooter_study: no $twinctl (run deploy/build.sh first)" >&2; exit 2; }

last_step_end=7.982   # first_step_x 4.0 + 6 x 0.65 + 0.08 + 2 x 0.001 (scooter.yaml road)
cols="out:handlebar_acc.y,out:fork_acc.y,out:footrest_acc.y,out:rear_axle.x,out:front_axle.x,out:speed.x,out:fork_travel"

# run NAME KMH [--set ...]: simulate, find the passage, weight it.
run() {
  local name="$1" kmh="$2"
  shift 2
  local v="($kmh/3.6)"
  local duration
  duration=$(awk -v k="$kmh" 'BEGIN { printf "%.3f", (8.0 + 1.0) / (k / 3.6) + 0.6 }')
  echo "scooter_study: $name ($kmh km/h, ${duration} s)" >&2
  "$twinctl" simulate "$model" --duration "$duration" --out "$out/$name.csv" --columns "$cols" -q \
    --set "drivers.theta_r.coefficients=[0, -$v/0.1]" \
    --set "initial.velocities.R=[$v, 0]" --set "initial.velocities.St=[$v, 0]" \
    --set "initial.velocities.Fr=[$v, -0.05*$v/0.1]" "$@" > /dev/null
  # Passage window from the axle positions (columns by name).
  read -r t0 t1 vmean < <(awk -F, -v e="$last_step_end" '
    NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
    !a && $c["out:front_axle.x"] >= 3.98 { a = $1 - 0.1; xa = $c["out:rear_axle.x"]; ta = $1 }
    a && !b && $c["out:rear_axle.x"] >= e + 0.02 { b = $1 + 0.5; vm = ($c["out:rear_axle.x"] - xa) / ($1 - ta) }
    END { printf "%.4f %.4f %.4f\n", a, b, vm }' "$out/$name.csv")
  "$twinctl" comfort "$out/$name.csv" --column out:handlebar_acc.y --axis z --weighting Wk --location seat_surface \
    --unit m/s^2 --from "$t0" --to "$t1" --lowpass 250 --zero-phase --json "$out/$name.json" > /dev/null
  "$twinctl" comfort "$out/$name.csv" --column out:handlebar_acc.y --axis z --weighting Wk --location seat_surface \
    --unit m/s^2 --from "$t0" --to "$t1" --lowpass 50 --zero-phase --json "$out/${name}_lp50.json" > /dev/null
  local aw aw50
  aw=$(sed -n 's/.*"a_w": *\([-0-9.e+]*\).*/\1/p' "$out/$name.json" | head -1)
  aw50=$(sed -n 's/.*"a_w": *\([-0-9.e+]*\).*/\1/p' "$out/${name}_lp50.json" | head -1)
  echo "$name $kmh $vmean $t0 $t1 $aw $aw50" >> "$out/results.txt"
}

rm -f "$out/results.txt"
for kmh in 6 11; do
  run "rigid_${kmh}" "$kmh"
  for k in 200 160 120; do
    run "susp${k}_${kmh}" "$kmh" --set drivers.s.enabled=false --set "forces.fork_spring.stiffness=${k}e3"
  done
  for k in 119 99 79; do
    run "tyre${k}_${kmh}" "$kmh" --set "forces.front_tyre.stiffness=${k}e3"
  done
  run "point_${kmh}" "$kmh" --set forces.front_tyre.contact=point --set forces.rear_tyres.contact=point
done

# Table (markdown) and the stiffness tables for the figures.
{
  echo "| variant | a_w 6 km/h [m/s^2] | a_w 11 km/h [m/s^2] | ratio 11/6 | with 50 Hz low-pass: 6 / 11 km/h |"
  echo "|---|---|---|---|---|"
  for v in rigid susp200 susp160 susp120 tyre119 tyre99 tyre79 point; do
    a6=$(awk -v n="${v}_6" '$1 == n { print $6 }' "$out/results.txt")
    a11=$(awk -v n="${v}_11" '$1 == n { print $6 }' "$out/results.txt")
    b6=$(awk -v n="${v}_6" '$1 == n { print $7 }' "$out/results.txt")
    b11=$(awk -v n="${v}_11" '$1 == n { print $7 }' "$out/results.txt")
    awk -v v="$v" -v a="$a6" -v b="$a11" -v c="$b6" -v d="$b11" \
      'BEGIN { printf "| %s | %.3f | %.3f | %.2f | %.3f / %.3f |\n", v, a, b, b / a, c, d }'
  done
} > "$out/table.md"
{
  echo "k_N_per_mm,aw_6,aw_11"
  for k in 120 160 200; do
    echo "$k,$(awk -v n="susp${k}_6" '$1 == n { print $6 }' "$out/results.txt"),$(awk -v n="susp${k}_11" '$1 == n { print $6 }' "$out/results.txt")"
  done
} > "$out/suspension.csv"
{
  echo "k_N_per_mm,aw_6,aw_11"
  for k in 79 99 119; do
    echo "$k,$(awk -v n="tyre${k}_6" '$1 == n { print $6 }' "$out/results.txt"),$(awk -v n="tyre${k}_11" '$1 == n { print $6 }' "$out/results.txt")"
  done
  echo "139,$(awk '$1 == "rigid_6" { print $6 }' "$out/results.txt"),$(awk '$1 == "rigid_11" { print $6 }' "$out/results.txt")"
} > "$out/tyre.csv"

# Figures: the passage at both speeds (rigid), and a_w against stiffness.
w6=($(awk '$1 == "rigid_6" { print $4, $5 }' "$out/results.txt"))
w11=($(awk '$1 == "rigid_11" { print $4, $5 }' "$out/results.txt"))
"$twinctl" plot "$out/rigid_6.csv" --y out:handlebar_acc.y --y out:front_axle.x --from "${w6[0]}" --to "${w6[1]}" \
  --ylabel "handlebar vertical acc. [m/s^2]" --ylabel "front axle x [m]" \
  --title "Scooter, rigid fork, 6 km/h: the seven-step passage" --out "$out/scooter_passage_6kmh.png"
"$twinctl" plot "$out/rigid_11.csv" --y out:handlebar_acc.y --y out:front_axle.x --from "${w11[0]}" --to "${w11[1]}" \
  --ylabel "handlebar vertical acc. [m/s^2]" --ylabel "front axle x [m]" \
  --title "Scooter, rigid fork, 11 km/h: the seven-step passage" --out "$out/scooter_passage_11kmh.png"
"$twinctl" plot "$out/rigid_6.csv" "$out/point_6.csv" --label "rigid ring (default)" --label "point follower" \
  --y out:handlebar_acc.y --from "${w6[0]}" --to "$(awk -v a="${w6[0]}" 'BEGIN { print a + 0.7 }')" \
  --ylabel "handlebar vertical acc. [m/s^2]" \
  --title "Scooter, 6 km/h, the first step: ring contact against a point follower" --out "$out/scooter_contact_6kmh.png"
"$twinctl" plot "$out/suspension.csv" "$out/tyre.csv" --x k_N_per_mm --y aw_6 --y aw_11 --markers \
  --label "front suspension spring" --label "front tyre (rigid fork; 139 = baseline)" \
  --xlabel "stiffness [N/mm]" --ylabel "a_w (Wk) 6 km/h [m/s^2]" --ylabel "a_w (Wk) 11 km/h [m/s^2]" \
  --title "Scooter: handlebar Wk-weighted r.m.s. over the passage" --out "$out/scooter_aw_vs_stiffness.png"
cat "$out/table.md"
