#!/bin/bash
# Checks that two `ddpm` binaries give the eight runs of results/ddpm-study/ the same
# monitors: each study case for its first 0.2 s (the monitor at every 1e-3 s), with
# either binary on one thread, two runs side by side; `monitors.csv` must be identical
# byte for byte in every column both binaries write. Keeps the restructuring of the code honest: it moves code, not bits.
# Prints one line a case ("same" or "DIFFER") and exits non-zero if any differs.
#
#   benches/scripts/study_same_bits.sh old/target/release/ddpm target/release/ddpm   # ≈ 4 min
set -uo pipefail
A=$1
B=$2
END=${END:-0.2}
R=$(mktemp -d)
trap 'rm -rf "$R"' EXIT
cases=(study-a-ddpm-0.01 study-a-ddpm-0.02 study-a-ddpm-0.03 study-a-ddpm-0.04 study-a-ddpm-0.05
  study-a-ddpm-0.01-algebraic-pressure study-a-ddpm-0.01-transport-pressure study-a-ddpm-0.01-first-order)
args=(--set "time.end=$END" --set output.statistics_start=0.0 --set output.monitor_interval=0.001 --threads 1)
status=0
for c in "${cases[@]}"; do
  "$A" run "$c" --out "$R/a-$c" "${args[@]}" > "$R/a-$c.log" 2>&1 &
  pa=$!
  "$B" run "$c" --out "$R/b-$c" "${args[@]}" > "$R/b-$c.log" 2>&1
  rb=$?
  wait $pa
  ra=$?
  if [ $ra -ne 0 ] || [ $rb -ne 0 ]; then
    echo "FAIL $c (exit $ra and $rb)"; tail -3 "$R/a-$c.log" "$R/b-$c.log"; status=1
  elif "$(dirname "$0")/same_monitors.py" "$R/a-$c/monitors.csv" "$R/b-$c/monitors.csv"; then
    echo "same $c ($(($(wc -l < "$R/a-$c/monitors.csv") - 1)) monitor rows to t = $END s)"
  else
    echo "DIFFER $c"; status=1
  fi
done
exit $status
