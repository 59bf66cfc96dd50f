#!/usr/bin/env python3
"""The study's three measures of run A against run B, as the relative difference and in
combined standard errors, (a − b) / sqrt(σa² + σb²), from each run's summary.json
(its window means and their blocking standard errors). Standard library only.

    python3 distances.py A B [A B ...]     # pairs of run folders

For example, from this folder:

    python3 distances.py full-length-mid-step-dt3e-4 full-length-mid-step-dt1.5e-4
"""
import json
import math
import sys
from pathlib import Path

# The study's three measures, as summary.json keys and as printed (also used by
# ensemble.py and groups.py).
MEASURES = [
    ("solids_flux_kg_m2s", "flux"),
    ("alpha_std", "std of α_s"),
    ("theta_mass_avg_m2_s2", "Θ"),
]


def summary(run):
    """A run folder's summary.json (also used by ensemble.py and groups.py)."""
    return json.loads((Path(run) / "summary.json").read_text())


def measure(run, key):
    entry = summary(run)[key]
    return entry["mean"], entry["stderr"]


def main(args):
    if not args or len(args) % 2:
        sys.exit(__doc__)
    for a, b in zip(args[::2], args[1::2]):
        parts = []
        for key, name in MEASURES:
            (x, sx), (y, sy) = measure(a, key), measure(b, key)
            parts.append(
                f"{name} {100 * (x - y) / y:+.2f} % ({(x - y) / math.hypot(sx, sy):+.2f})"
            )
        print(f"{Path(a).name} against {Path(b).name}: " + ", ".join(parts))


if __name__ == "__main__":
    main(sys.argv[1:])
