#!/usr/bin/env python3
"""Where the threads of a `ddpm bench` wait, and what the other thread does meanwhile.

Reads the text of `perf script -F tid,time,ip,sym` of a run recorded with call graphs
(`perf record -g`, a build with frame pointers: see idle.sh), standard library only.
A sample is *idle* when its innermost frames are rayon's or the kernel's waiting (a
yield, a steal, a sleep) before any of the program's own work. For each idle sample of
one thread the other thread's sample nearest in time (within 0.2 ms) is looked up, and
its place in the step (the chain of the program's functions below `Ddpm::step`) is
counted: the serial stretches of the step, by how much of the waiting thread's time
each costs.

    python3 idle.py perf.txt [--top N]

Prints, per thread, the share of its samples that are idle and the places where the
other thread was meanwhile, as shares of the waiting thread's samples, then the same
shares added up by stage of the step (the first of STAGES whose words a place holds).
"""

import bisect
import collections
import re
import sys

WAIT = (
    "yield_now",
    "wait_until",
    "sched_yield",
    "find_work",
    "Stealer",
    "Worker<T>::pop",
    "__schedule",
    "crossbeam",
    "Latch",
    "Sleep::sleep",
    "futex",
)
WORK = ("ddpm::", "call_mut", "memset", "memmove", "memcpy", "cbrt", "pow", "exp", "log")
# Stages of the step by the functions in a place, matched in this order.
STAGES = (
    ("the pressure solve", ("solve_bordered",)),
    ("the re-sort", ("sort_by_cell",)),
    ("the gas step's other work", ("GasSolver::predict", "GasSolver::correct")),
    ("the drag pass", ("passes::drag",)),
    ("the deposits", ("deposit",)),
    ("the push", ("passes::push",)),
    ("the parcels' pressure gradient and the transposes",
     ("parcel_pressure_gradient", "extensive_adjoint", "carry_to_parcels")),
    ("the smoothing", ("smooth",)),
    ("the KTGF fields", ("granular::",)),
    ("the step's own loops", ("Ddpm::step",)),
)
HEADER = re.compile(r"\s*(\d+)\s+([\d.]+):\s*$")


def samples(path):
    """(thread, time, frames innermost first) of every sample."""
    out, cur = [], None
    for line in open(path, encoding="utf-8", errors="replace"):
        line = line.rstrip("\n")
        m = HEADER.match(line)
        if m:
            if cur:
                out.append(cur)
            cur = (int(m.group(1)), float(m.group(2)), [])
        elif line.strip() and cur is not None:
            parts = line.strip().split(" ", 1)
            cur[2].append(parts[1] if len(parts) > 1 else "?")
    if cur:
        out.append(cur)
    return out


def idle(frames):
    for f in frames:
        if any(k in f for k in WAIT):
            return True
        if any(k in f for k in WORK):
            return False
    return True


def place(frames):
    """The program's functions from the step inwards, at most four."""
    names = []
    for f in reversed(frames):
        if "ddpm::" not in f or "simulation::" in f or "cli::" in f:
            continue
        f = f.replace("<ddpm::models::ddpm::Ddpm as ddpm::models::Model>::step", "Ddpm::step")
        f = f.replace("ddpm::", "")
        if f not in names:
            names.append(f)
    return " > ".join(names[:4]) if names else "(outside the program's functions)"


def main():
    args = sys.argv[1:]
    top = 25
    if "--top" in args:
        i = args.index("--top")
        top = int(args[i + 1])
        del args[i : i + 2]
    if len(args) != 1:
        sys.exit(__doc__)
    by = collections.defaultdict(list)
    for s in samples(args[0]):
        by[s[0]].append(s)
    threads = sorted(by, key=lambda t: -len(by[t]))[:2]
    if len(threads) < 2:
        sys.exit("fewer than two threads recorded")
    times = {t: [s[1] for s in by[t]] for t in threads}
    for t in threads:
        other = threads[1] if t == threads[0] else threads[0]
        n, waiting = len(by[t]), 0
        meanwhile = collections.Counter()
        for s in by[t]:
            if not idle(s[2]):
                continue
            waiting += 1
            k = bisect.bisect_left(times[other], s[1])
            near = [j for j in (k - 1, k) if 0 <= j < len(times[other])]
            j = min(near, key=lambda j: abs(times[other][j] - s[1]), default=None)
            if j is None or abs(times[other][j] - s[1]) > 2e-4:
                meanwhile["(no sample of the other thread near)"] += 1
                continue
            o = by[other][j][2]
            meanwhile[("waiting too: " if idle(o) else "") + place(o)] += 1
        print(f"thread {t}: {waiting} of {n} samples idle ({100 * waiting / n:.1f} %); "
              "the other thread meanwhile:")
        for k, v in meanwhile.most_common(top):
            print(f"  {100 * v / n:5.2f} %  {k}")
        stages = collections.Counter()
        for k, v in meanwhile.items():
            label = "elsewhere"
            if not k.startswith("waiting too"):
                label = next((l for l, words in STAGES if any(w in k for w in words)), label)
            stages[label] += v
        print("  by stage:")
        for k, v in stages.most_common():
            print(f"  {100 * v / n:5.2f} %  {k}")
        print()


if __name__ == "__main__":
    main()
