#!/usr/bin/env bash
# Paired short runs from one developed state: what the step changes in the clustering
# (the std of α_s and the cells at the packing limit) at the dense loadings. Every run
# starts from the same checkpoint and runs SPAN s (default 0.3 s) on one thread, two
# runs at a time; the runs differ in Δt and in one choice of the model or the scheme
# each. While their flows are still close to each other (about the first 0.1 s), the
# differences between them are the effect of that choice, not the chaos of the flow.
#
#   run.sh FROM OUT [BIN] [PATCHED_BIN]
#
# FROM: a run folder with a checkpoint of a developed flow (full-length-0.05-dt2e-4 at
# 20 s; for the other loadings see README.md); OUT: where the runs go; BIN: the ddpm
# binary (default target/release/ddpm); PATCHED_BIN: a binary built with
# variants.patch applied (the experiments chosen by DDPM_* variables; the runs that
# need it are skipped without it). ONLY (an extended regular expression) runs the runs
# whose names it matches, all of them by default; SED_ALL, a sed expression applied to
# every run's case.toml first (the scheme of a run made with another). Then
# packing_rate.py OUT/* prints the table of the README. All the runs take about 40
# minutes on two CPUs.
set -euo pipefail
FROM=$(realpath "$1"); OUT=$2; BIN=$(realpath "${3:-target/release/ddpm}")
PATCHED=${4:+$(realpath "$4")}
SPAN=${SPAN:-0.3}
ONLY=${ONLY:-[^|]+}
SED_ALL=${SED_ALL:-}
mkdir -p "$OUT"
cd "$OUT"
T0=$(awk -F, 'END { print $1 }' "$FROM/monitors.csv")
END=$(python3 -c "print($T0 + $SPAN)")
NOKTGF='/^\[ktgf\]/,$d'
# name | Δt | sed expression on case.toml | environment | which binary
MID='s/^\[solids\]/[solids]\ngas_alpha_at = "mid-step"/'
RUNS="full-4e-4|4e-4|||plain
full-2e-4|2e-4|||plain
full-1e-4|1e-4|||plain
full-5e-5|5e-5|||plain
full-2.5e-5|2.5e-5|||plain
theta-substeps-1e-4|1e-4||DDPM_THETA_SUBSTEPS=4|patched
pressure-only-2e-4|2e-4|s/^variant = .*/variant = \"transport-pressure\"/||plain
pressure-only-5e-5|5e-5|s/^variant = .*/variant = \"transport-pressure\"/||plain
drag-only-2e-4|2e-4|$NOKTGF||plain
drag-only-5e-5|5e-5|$NOKTGF||plain
drag-only-1e-4|1e-4|$NOKTGF||plain
drag-only-2.5e-5|2.5e-5|$NOKTGF||plain
drag-only-1.25e-5|1.25e-5|$NOKTGF||plain
drag-only-predicted-2e-4|2e-4|$NOKTGF|DDPM_PREDICT=1|patched
drag-only-predicted-1e-4|1e-4|$NOKTGF|DDPM_PREDICT=1|patched
drag-only-predicted-5e-5|5e-5|$NOKTGF|DDPM_PREDICT=1|patched
drag-only-predicted-2.5e-5|2.5e-5|$NOKTGF|DDPM_PREDICT=1|patched
drag-only-predicted-1.25e-5|1.25e-5|$NOKTGF|DDPM_PREDICT=1|patched
drag-only-half-predicted-4e-4|4e-4|$NOKTGF|DDPM_PREDICT=0.5|patched
drag-only-half-predicted-2e-4|2e-4|$NOKTGF|DDPM_PREDICT=0.5|patched
drag-only-half-predicted-1e-4|1e-4|$NOKTGF|DDPM_PREDICT=0.5|patched
drag-only-half-predicted-5e-5|5e-5|$NOKTGF|DDPM_PREDICT=0.5|patched
drag-only-half-predicted-2.5e-5|2.5e-5|$NOKTGF|DDPM_PREDICT=0.5|patched
full-predicted-1e-4|1e-4||DDPM_PREDICT=1|patched
full-predicted-5e-5|5e-5||DDPM_PREDICT=1|patched
full-half-predicted-4e-4|4e-4||DDPM_PREDICT=0.5|patched
full-half-predicted-2e-4|2e-4||DDPM_PREDICT=0.5|patched
full-half-predicted-1e-4|1e-4||DDPM_PREDICT=0.5|patched
full-half-predicted-5e-5|5e-5||DDPM_PREDICT=0.5|patched
full-mid-conservative-2e-4|2e-4||DDPM_PREDICT=0.5 DDPM_CONSERVE=1|patched
full-mid-conservative-1e-4|1e-4||DDPM_PREDICT=0.5 DDPM_CONSERVE=1|patched
full-mid-conservative-5e-5|5e-5||DDPM_PREDICT=0.5 DDPM_CONSERVE=1|patched
full-mid-conservative-2.5e-5|2.5e-5||DDPM_PREDICT=0.5 DDPM_CONSERVE=1|patched
full-1.25e-5|1.25e-5|||plain
drag-only-area-2e-4|2e-4|$NOKTGF;s/^deposition = .*/deposition = \"area-weighting\"/||plain
drag-only-area-5e-5|5e-5|$NOKTGF;s/^deposition = .*/deposition = \"area-weighting\"/||plain
drag-only-bdf1-2e-4|2e-4|$NOKTGF;s/^scheme = .*/scheme = \"first-order\"/||plain
drag-only-bdf1-5e-5|5e-5|$NOKTGF;s/^scheme = .*/scheme = \"first-order\"/||plain
g0-cap-0.999-1e-4|1e-4|s/^granular_cfl = .*/granular_cfl = 0.5\ng0_alpha_cap = 0.6293/||plain
g0-cap-0.999-5e-5|5e-5|s/^granular_cfl = .*/granular_cfl = 0.5\ng0_alpha_cap = 0.6293/||plain
packing-1e-4|1e-4||DDPM_PACKING=1|patched
packing-5e-5|5e-5||DDPM_PACKING=1|patched
full-mid-step-4e-4|4e-4|$MID||plain
full-mid-step-2e-4|2e-4|$MID||plain
full-mid-step-1e-4|1e-4|$MID||plain
full-mid-step-5e-5|5e-5|$MID||plain"
one() {
  IFS='|' read -r name dt sed envs which <<< "$1"
  local bin=$BIN
  if [ "$which" = patched ]; then
    if [ -z "$PATCHED" ]; then echo "skipped $name (no patched binary)"; return; fi
    bin=$PATCHED
  fi
  rm -rf "$name"; mkdir "$name"
  cp "$FROM/case.toml" "$FROM/checkpoint.bin" "$FROM/monitors.csv" "$name/"
  sed -i -E "s/^dt = [^ ]+/dt = $dt/; s/^fields_interval = .*/fields_interval = 100.0/; \
    s/^checkpoint_interval = .*/checkpoint_interval = 100.0/" "$name/case.toml"
  if [ -n "$SED_ALL" ]; then sed -i "$SED_ALL" "$name/case.toml"; fi
  if [ -n "$sed" ]; then sed -i "$sed" "$name/case.toml"; fi
  env RAYON_NUM_THREADS=1 $envs "$bin" resume "$name" --until "$END" > "$name.log" 2>&1
  # Only the rows of the short run are kept.
  awk -F, -v t0="$T0" 'NR == 1 || $1 + 0 >= t0 - 1e-9' "$name/monitors.csv" > "$name/short.csv"
  echo "done $name"
}
export -f one; export BIN PATCHED FROM END T0 SED_ALL
echo "$RUNS" | grep -E "^($ONLY)\|" | tr '\n' '\0' | xargs -0 -P 2 -I{} bash -c 'one "$@"' _ {}
