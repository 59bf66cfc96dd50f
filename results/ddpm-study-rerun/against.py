#!/usr/bin/env python3
"""This folder's runs against the campaign's runs of the same cases
(../ddpm-study/<case>), on the study's three measures: per case the relative difference
of the window means, rerun − campaign, and the same in combined blocking standard
errors, (b − a) / sqrt(σa² + σb²); then per measure the mean of the relative
differences over the cases, with its standard error from their scatter, Student's t
on n − 1 degrees of freedom and its 95 % interval (one run per case and code, each
pair from the same seed: a bias of the code shared by the loadings shows there).
Standard library only; the measures and the t distribution are those of
../dt-check/distances.py and groups.py.

    python3 against.py [CASE ...]     # default: every run folder here
"""
import math
import statistics
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "dt-check"))
from distances import MEASURES, measure  # noqa: E402
from groups import difference  # noqa: E402


def main(args):
    cases = args or sorted(p.name for p in HERE.iterdir() if (p / "summary.json").exists())
    rel = {key: [] for key, _ in MEASURES}
    for case in cases:
        parts = []
        for key, name in MEASURES:
            (x, sx), (y, sy) = measure(HERE.parent / "ddpm-study" / case, key), measure(HERE / case, key)
            rel[key].append((y - x) / x)
            parts.append(f"{name} {100 * (y - x) / x:+.2f} % ({(y - x) / math.hypot(sx, sy):+.2f})")
        print(f"{case}: " + ", ".join(parts))
    n = len(cases)
    if n < 2:
        return
    print(f"over the {n} cases, rerun − campaign relative to the campaign:")
    for key, name in MEASURES:
        d = rel[key]
        print(f"  {name}: {difference(statistics.mean(d), statistics.stdev(d) / math.sqrt(n), 1.0, n - 1)}")


if __name__ == "__main__":
    main(sys.argv[1:])
