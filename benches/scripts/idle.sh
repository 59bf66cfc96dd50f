#!/bin/bash
# Where the two threads of a step wait: builds the working tree with frame pointers
# (into TARGET, default /tmp/ddpm-fp-target; the same code and target CPU as the
# release build), records `ddpm bench` on two threads with call graphs (perf, Debian's
# linux-perf), and runs idle.py on it. Needs perf; sampling with cpu-clock does where
# the processor's counters are not available.
#
#   benches/scripts/idle.sh RUN_DIR            # steps from a run's last checkpoint
#   STEPS=300 benches/scripts/idle.sh CASE
set -euo pipefail
CASE=$1
STEPS=${STEPS:-300}
TARGET=${TARGET:-/tmp/ddpm-fp-target}
here=$(cd "$(dirname "$0")" && pwd)
SOURCE=("$CASE")
[ -d "$CASE" ] && SOURCE=(--from "$CASE")
RUSTFLAGS="-C target-cpu=native -C force-frame-pointers=yes" \
  cargo build --release --quiet --target-dir "$TARGET"
data=$(mktemp -d)
perf record -q -F 3000 -g -o "$data/perf.data" -- \
  "$TARGET/release/ddpm" bench "${SOURCE[@]}" --steps "$STEPS" --threads 2 --no-copy 2>&1 |
  grep "ms per step"
perf script -i "$data/perf.data" -F tid,time,ip,sym 2>/dev/null >"$data/perf.txt"
python3 "$here/idle.py" "$data/perf.txt"
rm -rf "$data"
