#!/usr/bin/env python3
"""Whether the blocking standard errors of runs of one model and step cover their
scatter: for each of the study's three measures, the runs' window means, the sample
standard deviation of those means, the root mean square of their blocking standard
errors, the ratio of the two, and chi² = Σ (x_i − x̄)² / σ_i² on n − 1 degrees of
freedom (its expectation is n − 1 where the errors are right). Reads each run's
summary.json; standard library only.

    python3 ensemble.py RUN RUN [RUN ...]
"""
import math
import statistics
import sys

from distances import MEASURES, summary


def main(runs):
    if len(runs) < 2:
        sys.exit(__doc__)
    summaries = [summary(r) for r in runs]
    n = len(runs)
    for key, name in MEASURES:
        means = [s[key]["mean"] for s in summaries]
        errs = [s[key]["stderr"] for s in summaries]
        centre = statistics.mean(means)
        spread = statistics.stdev(means)
        rms = math.sqrt(sum(e * e for e in errs) / n)
        chi2 = sum((m - centre) ** 2 / e**2 for m, e in zip(means, errs))
        print(
            f"{name}: means {', '.join(f'{m:.6g}' for m in means)}; "
            f"spread {spread:.3g}, rms blocking error {rms:.3g}, ratio {spread / rms:.2f}; "
            f"chi² {chi2:.2f} on {n - 1}"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
