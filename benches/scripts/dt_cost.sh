#!/bin/bash
# The cost of a step at several time steps, timed from a run's last checkpoint (a
# developed flow): REPS rounds (default 3), every Δt and thread count once a round, the
# Δts in an order rotated from round to round, so that a change in the machine's speed,
# or a place in the round, touches all alike. Prints for each
# the median over the rounds of `ddpm bench`'s median ms a step, and the stages that
# change with Δt (the momentum and pressure solves).
#
#   benches/scripts/dt_cost.sh results/ddpm-study/study-a-ddpm-0.01 1e-4 2e-4 4e-4
#   REPS=3 STEPS=100 THREADS="1 2" BIN=target/release/ddpm benches/scripts/dt_cost.sh …
#   SET='ktgf.variant="transport-full"' benches/scripts/dt_cost.sh …   # one more --set
#   benches/scripts/dt_cost.sh FROM 2e-4 4e-4,solids.gas_alpha_at=mid-step   # a Δt with a --set of its own
set -euo pipefail
FROM=$1
shift
REPS=${REPS:-3}
STEPS=${STEPS:-100}
THREADS=${THREADS:-1 2}
BIN=${BIN:-target/release/ddpm}
EXTRA=()
[ -n "${SET:-}" ] && EXTRA=(--set "$SET")
ARGS=("$@")
K=${#ARGS[@]}
for r in $(seq "$REPS"); do
  # The order rotated by one each round (as in compare.sh: a place in the round can
  # make a run faster or slower by itself).
  for i in $(seq 0 $((K - 1))); do
    arg=${ARGS[$(((i + r - 1) % K))]}
    # "Δt" or "Δt,key=value": the second form adds that --set for this Δt alone.
    dt=${arg%%,*}
    OWN=()
    [ "$arg" != "$dt" ] && OWN=(--set "${arg#*,}")
    for t in $THREADS; do
      echo "$arg $t $("$BIN" bench --from "$FROM" --set time.dt="$dt" "${EXTRA[@]}" "${OWN[@]}" \
        --steps "$STEPS" --warmup 10 --threads "$t" --no-copy 2>&1 | grep '^{')"
    done
  done
done | python3 -c '
import json, statistics, sys
runs = {}
for line in sys.stdin:
    dt, threads, js = line.split(" ", 2)
    runs.setdefault((dt, threads), []).append(json.loads(js))
print("dt (s)", "threads", "ms/step", "momentum solve", "pressure solve", "deposit", sep="\t")
for (dt, threads), js in runs.items():
    med = lambda f: "%.3f" % statistics.median(f(j) for j in js)
    print(dt, threads, med(lambda j: j["ms_per_step_median"]),
          med(lambda j: j["stages_ms"]["gas_momentum_solve"]),
          med(lambda j: j["stages_ms"]["gas_pressure_solve"]),
          med(lambda j: j["stages_ms"]["deposit"]), sep="\t")
'
