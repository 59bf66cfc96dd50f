#!/bin/bash
# The measurements of BENCHMARKS.md: `ddpm bench` of the study's full-physics case
# (CASES.md A at 0.01, transport-full) on 1 and 2 threads, with 5, 10 and 20 parcels a
# cell on the 67 × 133 grid, and on grids of 33 × 66, 67 × 133 and 134 × 266 cells of
# 1.5 mm (the same Δt and CFL number) with the same ≈ 89,000 parcels.
# Configurations are interleaved and repeated (REPS, default 3) so that a change in the
# machine's speed during the run touches all of them alike; the table gives the median
# over the repetitions of each run's median ms per step.
#
#   benches/scripts/scaling.sh [path/to/ddpm] > scaling.txt
set -euo pipefail
BIN=${1:-target/release/ddpm}
REPS=${REPS:-3}
CASE=study-a-ddpm-0.01
declare -A CONF=(
  [threads-1]="--threads 1"
  [threads-2]="--threads 2"
  [ppc-05]="--threads 2 --set solids.parcels_per_cell=5"
  [ppc-20]="--threads 2 --set solids.parcels_per_cell=20"
  [cells-33x66]="--threads 2 --set grid.lx=0.0495 --set grid.ly=0.099 --set ktgf.hot_square.center=[0.02475,0.0495] --set solids.parcels_per_cell=40"
  [cells-134x266]="--threads 2 --set grid.lx=0.201 --set grid.ly=0.399 --set solids.parcels_per_cell=2.5"
)
TMP=$(mktemp -d)
for r in $(seq "$REPS"); do
  for name in "${!CONF[@]}"; do
    # shellcheck disable=SC2086
    "$BIN" bench "$CASE" --steps 60 --warmup 10 --no-copy ${CONF[$name]} | tail -1 >> "$TMP/$name.json"
  done
done
"$BIN" bench "$CASE" --steps 60 --warmup 10 --threads 2 | tail -1 > "$TMP/copy.json"
python3 - "$TMP" <<'PY'
import json, os, statistics, sys
d = sys.argv[1]
rows = []
for f in sorted(os.listdir(d)):
    if f == "copy.json":
        continue
    runs = [json.loads(l) for l in open(os.path.join(d, f))]
    med = statistics.median(r["ms_per_step_median"] for r in runs)
    st = {k: statistics.median(r["stages_ms"][k] for r in runs) for k in runs[0]["stages_ms"]}
    pps = statistics.median(r["parcel_steps_per_second"] for r in runs)
    rows.append((f[:-5], med, pps, st, runs[0]["threads"]))
keys = ["gas_momentum_assembly", "gas_momentum_solve", "gas_pressure_setup", "gas_pressure_solve",
        "gas_correction", "deposit", "smoothing", "ktgf", "drag", "push"]
print("| run | threads | ms/step (median) | parcel steps/s | " + " | ".join(keys) + " |")
print("|---|---|---|---|" + "---|" * len(keys))
for name, med, pps, st, th in rows:
    print(f"| {name} | {th} | {med:.2f} | {pps:.3e} | " + " | ".join(f"{st[k]:.2f}" for k in keys) + " |")
c = json.loads(open(os.path.join(d, "copy.json")).read())
m = c["memory"]
print()
print(f"copy: {m['copy_gb_s_1_thread']:.1f} GB/s on 1 thread, {m['copy_gb_s_all_threads']:.1f} GB/s on "
      f"{c['threads']} ({m['copy_bytes']/1e6:.0f} MB); cache-resident {m['cached_copy_gb_s_1_thread']:.1f} / "
      f"{m['cached_copy_gb_s_all_threads']:.1f} GB/s ({m['cached_copy_bytes']/1e6:.1f} MB); parcel passes "
      f"{m['parcel_bytes_per_step']} B a parcel step at {m['parcel_passes_gb_s']:.2f} GB/s")
PY
rm -r "$TMP"
