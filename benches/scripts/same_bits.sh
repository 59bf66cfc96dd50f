#!/bin/bash
# Checks that two `ddpm` binaries compute the same bits: short runs of the study's riser
# (transport-full, and the algebraic-pressure and transport-pressure variants; at the
# long step with the gas seeing the parcels half a step ahead), the KTGF riser with
# walls on the sides (and half a step ahead, with the nearest cell and with area weighting), a closed box with
# walls on every side, a walled Poiseuille flow and an inlet–outlet channel, each on
# one thread with either binary;
# the monitors (every column both binaries write) and every VTK file must be identical
# byte for byte. Prints one line a
# run ("same" or "DIFFER") and exits non-zero if any differs or fails.
#
#   benches/scripts/same_bits.sh old/target/release/ddpm target/release/ddpm   # ≈ 1 min
set -uo pipefail
A=$1
B=$2
R=$(mktemp -d)
trap 'rm -rf "$R"' EXIT
short=(--set output.statistics_start=0.0 --set output.monitor_interval=0.001 --threads 1)
walls_x=(--set 'boundaries.left={type="no-slip-wall"}' --set 'boundaries.right={type="no-slip-wall"}')
walls_y=(--set 'boundaries.bottom={type="no-slip-wall"}' --set 'boundaries.top={type="no-slip-wall"}')
"$B" case riser-ktgf | sed 's/^superficial_velocity.*$//' > "$R/box.toml"
runs=(
  "riser|study-a-ddpm-0.01|--set time.end=0.02"
  "algebraic|study-a-ddpm-0.01-algebraic-pressure|--set time.end=0.01"
  "transport-pressure|study-a-ddpm-0.01-transport-pressure|--set time.end=0.01"
  "mid-step|riser-0.01-long-step|--set time.end=0.03"
  "walled-riser|riser-ktgf|--set time.end=0.01 WALLS_X"
  "walled-mid-step|riser-ktgf|--set time.end=0.01 --set solids.gas_alpha_at=\"mid-step\" WALLS_X"
  "walled-mid-step-area|riser-ktgf|--set time.end=0.01 --set solids.gas_alpha_at=\"mid-step\" --set solids.deposition=\"area-weighting\" WALLS_X"
  "box|$R/box.toml|--set time.end=0.01 WALLS_X WALLS_Y"
  "poiseuille|poiseuille|--set time.end=0.05"
  "channel|channel-inlet-outlet|--set time.end=0.05"
)
status=0
for entry in "${runs[@]}"; do
  IFS='|' read -r tag case extra <<< "$entry"
  args=()
  for w in $extra; do
    case $w in
      WALLS_X) args+=("${walls_x[@]}") ;;
      WALLS_Y) args+=("${walls_y[@]}") ;;
      *) args+=("$w") ;;
    esac
  done
  for side in a b; do
    bin=$A
    [ $side = b ] && bin=$B
    if ! "$bin" run "$case" --out "$R/$side-$tag" "${short[@]}" "${args[@]}" > "$R/$side-$tag.log" 2>&1; then
      echo "FAIL $tag with $bin (see its log)"; tail -3 "$R/$side-$tag.log"; status=1
    fi
  done
  if "$(dirname "$0")/same_monitors.py" "$R/a-$tag/monitors.csv" "$R/b-$tag/monitors.csv" && diff -rq "$R/a-$tag/vtk" "$R/b-$tag/vtk" > /dev/null; then
    echo "same $tag ($(($(wc -l < "$R/a-$tag/monitors.csv") - 1)) monitor rows, $(ls "$R/a-$tag/vtk" | wc -l) VTK files)"
  else
    echo "DIFFER $tag"; status=1
  fi
done
exit $status
