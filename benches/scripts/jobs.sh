#!/bin/bash
# Campaign throughput on this machine's two cores: one run on 2 threads against two
# runs side by side on 1 thread each (what `ddpm study --jobs 2` does), REPS rounds
# (default 3) of `ddpm bench CASE`, each round both ways, so that a change in the
# machine's speed touches both alike. Prints per round the median ms a step of each
# run and the throughput ratio (steps a second of the two runs together over those of
# the one; > 1: side by side finishes a campaign sooner).
#
#   benches/scripts/jobs.sh [CASE] [BINARY]        # default study-a-ddpm-0.01, target/release/ddpm
#   REPS=5 STEPS=300 benches/scripts/jobs.sh
set -euo pipefail
CASE=${1:-study-a-ddpm-0.01}
BIN=${2:-target/release/ddpm}
REPS=${REPS:-3}
STEPS=${STEPS:-300}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
median() { grep -o '"ms_per_step_median":[0-9.e+-]*' "$1" | cut -d: -f2; }
for r in $(seq "$REPS"); do
  "$BIN" bench "$CASE" --steps "$STEPS" --warmup 20 --threads 2 --no-copy > "$tmp/one" 2>/dev/null
  "$BIN" bench "$CASE" --steps "$STEPS" --warmup 20 --threads 1 --no-copy > "$tmp/a" 2>/dev/null &
  "$BIN" bench "$CASE" --steps "$STEPS" --warmup 20 --threads 1 --no-copy > "$tmp/b" 2>/dev/null
  wait
  python3 -c "
o, a, b = $(median "$tmp/one"), $(median "$tmp/a"), $(median "$tmp/b")
print(f'round $r: one run on 2 threads {o:.2f} ms/step; two runs on 1 thread {a:.2f} and {b:.2f} ms/step; throughput ratio {(1 / a + 1 / b) * o:.2f}')"
done
