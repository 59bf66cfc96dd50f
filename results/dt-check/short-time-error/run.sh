#!/usr/bin/env bash
# The short-time error of the step from a developed flow: five runs of SPAN s from the
# last checkpoint of a run, at Δt = 4e-4, 2e-4, 1e-4, 5e-5 and 2.5e-5 s, each on one
# thread, then their differences against the smallest step (trajectory_error.py).
#
#   run.sh FROM OUT [BIN] [SED]
#
# FROM: a run folder with a checkpoint (results/ddpm-study/study-a-ddpm-0.01 at 20 s);
# OUT: where the runs go; BIN: the ddpm binary (default target/release/ddpm); SED: a
# sed expression applied to each run's case.toml (another deposition, say). The
# variants of the step in variants.patch are chosen by environment variables
# (DDPM_TRAP, DDPM_CN, DDPM_PREDICT), passed through. SPAN (default 0.02 s) in the
# environment. About 2 minutes of one CPU for the study's case.
set -euo pipefail
FROM=$(realpath "$1"); OUT=$2; BIN=$(realpath "${3:-target/release/ddpm}"); SED=${4:-}
SPAN=${SPAN:-0.02}
HERE=$(dirname "$(realpath "$0")")
mkdir -p "$OUT"
cd "$OUT"
T0=$(awk -F, 'END { print $1 }' "$FROM/monitors.csv")
END=$(python3 -c "print($T0 + $SPAN)")
for dt in 4e-4 2e-4 1e-4 5e-5 2.5e-5; do
  d=dt$dt
  rm -rf "$d"; mkdir "$d"
  cp "$FROM/case.toml" "$FROM/checkpoint.bin" "$FROM/monitors.csv" "$d/"
  # The step; fields and every parcel at the end only.
  sed -i -E "s/^dt = [^ ]+/dt = $dt/; s/^fields_interval = .*/fields_interval = $SPAN/; \
    s/^parcels_every = .*/parcels_every = 1/; s/^checkpoint_interval = .*/checkpoint_interval = $SPAN/" "$d/case.toml"
  if [ -n "$SED" ]; then sed -i -E "$SED" "$d/case.toml"; fi
  RAYON_NUM_THREADS=1 "$BIN" resume "$d" --until "$END" > "$d.log" 2>&1
done
python3 "$HERE/trajectory_error.py" dt2.5e-5 dt4e-4 dt2e-4 dt1e-4 dt5e-5
