#!/bin/bash
# Compares `ddpm` binaries (say, two commits built into two target folders) on one case,
# on 1 and 2 threads: REPS rounds (default 3), every binary and thread count once a
# round, so that a change in the machine's speed touches all alike. Prints, for each
# binary and thread count, the median ms a step of each round's run.
#
#   benches/scripts/compare.sh CASE old/target/release/ddpm target/release/ddpm
set -euo pipefail
CASE=$1
shift
REPS=${REPS:-3}
for r in $(seq "$REPS"); do
  for b in "$@"; do
    for t in 1 2; do
      m=$("$b" bench "$CASE" --steps 60 --warmup 10 --threads "$t" 2>&1 |
        grep -o '"ms_per_step_median":[0-9.]*' | cut -d: -f2)
      echo "$b $t $m"
    done
  done
done | sort | awk '{k=$1" "$2; v[k]=v[k]" "$3} END {for (k in v) print k, v[k]}' | sort
