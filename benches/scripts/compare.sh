#!/bin/bash
# Compares `ddpm` binaries (say, two commits built into two target folders) on one case,
# on 1 and 2 threads: REPS rounds (default 3), every binary and thread count once a
# round, in an order rotated from round to round, so that a change in the machine's
# speed, or a place in the round, touches all alike (use a multiple of the number of
# binaries for REPS). Prints each round's
# median ms a step per binary (in round order), then per thread count the median over
# the rounds of each binary and, for every binary after the first, the median of the
# per-round ratios first / this one (> 1: this one is faster), with its distribution-free
# 95 % interval (from 6 rounds on). On a machine whose speed drifts, the per-round ratio
# is the number to quote, and a difference inside its interval is not resolved.
#
# CASE may be a run's folder instead: the steps then start from its last checkpoint
# (`ddpm bench --from`, a developed flow). SET adds `--set` overrides (space-separated
# KEY=VALUE), THREADS picks the thread counts (default "1 2").
#
#   benches/scripts/compare.sh CASE old/target/release/ddpm target/release/ddpm
#   REPS=6 STEPS=30 benches/scripts/compare.sh …
#   SET="time.dt=3e-4 solids.gas_alpha_at=mid-step" THREADS=2 benches/scripts/compare.sh RUN_DIR …
set -euo pipefail
CASE=$1
shift
REPS=${REPS:-3}
STEPS=${STEPS:-60}
SOURCE=("$CASE")
[ -d "$CASE" ] && SOURCE=(--from "$CASE")
OVERRIDES=()
for kv in ${SET:-}; do OVERRIDES+=(--set "$kv"); done
BINS=("$@")
K=${#BINS[@]}
for r in $(seq "$REPS"); do
  for t in ${THREADS:-1 2}; do
    # The binaries run in an order rotated by one each round (A B C, B C A, …): a run
    # can be faster or slower for its place in the round alone (two copies of one
    # binary have differed by 7 % in the median per-round ratio), which the rotation
    # spreads over all of them alike. The line keeps the order given.
    vals=()
    for i in $(seq 0 $((K - 1))); do
      j=$(((i + r - 1) % K))
      vals[j]=$("${BINS[j]}" bench "${SOURCE[@]}" "${OVERRIDES[@]}" --steps "$STEPS" --warmup 10 --threads "$t" --no-copy 2>&1 |
        grep -o '"ms_per_step_median":[0-9.]*' | cut -d: -f2)
    done
    echo "round $r threads $t ${vals[*]}"
  done
done | awk -v bins="$*" '
  function median(a, n,   i, j, t) {
    for (i = 2; i <= n; i++) for (j = i; j > 1 && a[j - 1] > a[j]; j--) {
      t = a[j]; a[j] = a[j - 1]; a[j - 1] = t
    }
    return n % 2 ? a[(n + 1) / 2] : (a[n / 2] + a[n / 2 + 1]) / 2
  }
  { print; t = $4; n[t]++; for (b = 5; b <= NF; b++) v[t, b - 4, n[t]] = $b; nb = NF - 4 }
  END {
    split(bins, name, " ")
    for (t = 1; t <= 2; t++) {
      if (!n[t]) continue
      for (b = 1; b <= nb; b++) {
        for (k = 1; k <= n[t]; k++) { x[k] = v[t, b, k]; q[k] = v[t, 1, k] / v[t, b, k] }
        m = median(x, n[t])
        if (b == 1) { printf "threads %d  %s  median %.2f ms\n", t, name[b], m; continue }
        printf "threads %d  %s  median %.2f ms  per-round ratio %.3f", t, name[b], m, median(q, n[t])
        # The distribution-free 95 % interval of a median: the order statistics k and
        # n + 1 − k of the sorted ratios (median() sorted q), k the largest with
        # 2 P(X < k) ≤ 0.05 for X ~ Binomial(n, 1/2).
        k = 0; pj = 0.5 ^ n[t]; cdf = 0
        for (j = 0; j < n[t]; j++) {
          cdf += pj; if (2 * cdf > 0.05) break
          k = j + 1; pj *= (n[t] - j) / (j + 1)
        }
        if (k >= 1) printf " (95 %%: %.3f–%.3f)", q[k], q[n[t] + 1 - k]
        printf "\n"
      }
    }
  }'
