#!/bin/bash
# Compares `ddpm` binaries stage by stage on one case: REPS rounds (default 5), every
# binary once a round, in an order rotated from round to round so that a change in the
# machine's speed, or a place in the round, touches all alike. Prints per stage of
# `ddpm bench` (and the whole step) the median over the rounds for each binary, and the
# median of the per-round ratios first / last (> 1: the last is faster).
#
# CASE may be a run's output folder: the steps are then timed from its last checkpoint
# (a developed flow, `ddpm bench --from`). EXTRA holds further `ddpm bench` arguments,
# split at spaces.
#
#   benches/scripts/stages.sh CASE old/target/release/ddpm target/release/ddpm
#   REPS=5 STEPS=100 THREADS=1 benches/scripts/stages.sh …
#   EXTRA='--set time.dt=2e-4' benches/scripts/stages.sh results/ddpm-study/study-a-ddpm-0.01 …
set -euo pipefail
CASE=$1
shift
REPS=${REPS:-5}
STEPS=${STEPS:-100}
THREADS=${THREADS:-1}
START=("$CASE")
[ -d "$CASE" ] && START=(--from "$CASE")
read -r -a MORE <<< "${EXTRA:-}"
BINS=("$@")
K=${#BINS[@]}
for r in $(seq "$REPS"); do
  # The order rotated by one each round (as in compare.sh: a place in the round can
  # make a run faster or slower by itself).
  for i in $(seq 0 $((K - 1))); do
    b=${BINS[$(((i + r - 1) % K))]}
    echo "$b $("$b" bench "${START[@]}" "${MORE[@]}" --steps "$STEPS" --warmup 10 --threads "$THREADS" --no-copy 2>&1 | grep '^{')"
  done
done | python3 -c '
import json, statistics, sys
runs = {}
for line in sys.stdin:
    binary, js = line.split(" ", 1)
    j = json.loads(js)
    runs.setdefault(binary, []).append(dict(j["stages_ms"], step=j["ms_per_step_median"]))
names = list(runs)
first, last = runs[names[0]], runs[names[-1]]
print("stage (ms)", *names, "ratio first/last", sep="\t")
for k in first[0]:
    medians = ["%.3f" % statistics.median(r[k] for r in runs[b]) for b in names]
    ratio = statistics.median(a[k] / c[k] for a, c in zip(first, last))
    print(k, *medians, "%.3f" % ratio, sep="\t")
'
