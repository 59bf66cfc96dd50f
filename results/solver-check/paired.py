#!/usr/bin/env python3
"""Runs of two settings paired by seed (each pair starts from the same parcels), on the
study's three measures: per pair the difference B - A of the run means, then the mean
difference, its standard error from the pairs' scatter, Student's t on n - 1 degrees of
freedom, its two-sided p and 95 % interval. Where a measure depends on the seed's start
(the clustering transient of a short run) the pairing removes that part of the scatter.
The t distribution and the measures are those of ../dt-check/groups.py and distances.py.

    python3 paired.py A1 B1 A2 B2 ...     # the two runs of each seed, A first
"""
import math
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "dt-check"))
from distances import MEASURES, summary  # noqa: E402
from groups import difference  # noqa: E402


def main(args):
    if len(args) < 4 or len(args) % 2:
        sys.exit("usage: paired.py A1 B1 A2 B2 ... (at least two pairs)")
    pairs = [(summary(a), summary(b)) for a, b in zip(args[0::2], args[1::2])]
    n = len(pairs)
    print(f"{n} pairs")
    for key, label in MEASURES:
        a = [p[0][key]["mean"] for p in pairs]
        d = [p[1][key]["mean"] - p[0][key]["mean"] for p in pairs]
        mean, se = statistics.mean(d), statistics.stdev(d) / math.sqrt(n)
        ref = statistics.mean(a)
        signs = "".join("+" if v > 0 else "-" for v in d)
        print(f"{label}: A {ref:.6g}, B − A {difference(mean, se, ref, n - 1)}; signs {signs}")


if __name__ == "__main__":
    main(sys.argv[1:])
