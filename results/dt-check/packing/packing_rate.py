"""The table of the packing runs (run.sh): for each run, from its monitors after the
common start, how many cells are at the α_s cap and above the g0 cap, mean over its steps, the
std of α_s averaged over each window of W s (default 0.1 s), the mass-averaged Θ over
the whole span, and the steps the granular CFL reduced.

    python3 packing_rate.py RUN_DIR... [--window W]

A run folder's short.csv is read if it has one (the rows run.sh keeps), else its
monitors.csv from the first row on. Standard library only.
"""
import csv
import os
import sys


def rows_of(d):
    path = os.path.join(d, "short.csv")
    if not os.path.exists(path):
        path = os.path.join(d, "monitors.csv")
    with open(path) as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def summary(rows, window):
    first, last = rows[0], rows[-1]
    span = last["time_s"] - first["time_s"]
    # Steps from the time and the step of each monitor interval: the monitors are
    # written every interval, each row holding the step in use at its end. Where the
    # granular CFL shortened steps (the last column) this count, and so the cells per
    # step, is an estimate: the monitors do not count the steps themselves.
    steps = 0.0
    for a, b in zip(rows, rows[1:]):
        steps += (b["time_s"] - a["time_s"]) / b["dt_s"]
    reduced = last["dt_reduced_steps"] - first["dt_reduced_steps"]
    caps = last["alpha_cap_count"] - first["alpha_cap_count"]
    g0 = last["g0_cap_count"] - first["g0_cap_count"]
    # Each row closes the interval before it; the windows of W s from the start, the
    # complete ones only.
    t0, n_win = first["time_s"], int(span / window + 1e-6)
    sums = [[0.0, 0] for _ in range(n_win)]
    for r in rows[1:]:
        k = int((r["time_s"] - t0) / window - 1e-6)
        if k < n_win:
            sums[k][0] += r["alpha_std"]
            sums[k][1] += 1
    stds = [a / n for a, n in sums if n > 0]
    theta = sum(r["theta_mass_avg_m2_s2"] for r in rows[1:]) / (len(rows) - 1)
    return {
        "caps_per_step": caps / (steps + reduced),
        "g0_per_step": g0 / (steps + reduced),
        "stds": stds,
        "theta": theta,
        "reduced": reduced,
    }


def main():
    args = sys.argv[1:]
    window = 0.1
    if "--window" in args:
        k = args.index("--window")
        window = float(args[k + 1])
        del args[k : k + 2]
    print(
        "| run | Δt (s) | cells at the α_s cap (mean over the steps) | above the g0 cap |"
        f" std of α_s, {window} s windows | mass-avg Θ (m²/s²) | steps reduced |"
    )
    print("|---|---|---|---|---|---|---|")
    for d in (a for a in args if os.path.isdir(a)):
        rows = rows_of(d)
        if len(rows) < 2:
            continue
        s = summary(rows, window)
        with open(os.path.join(d, "case.toml")) as f:
            dt = next(l.split("=")[1].split()[0] for l in f if l.startswith("dt ="))
        stds = " / ".join(f"{v:.4f}" for v in s["stds"])
        print(
            f"| {os.path.basename(os.path.normpath(d))} | {dt} |"
            f" {s['caps_per_step']:.2f} | {s['g0_per_step']:.2f} | {stds} |"
            f" {s['theta']:.5f} | {s['reduced']:.0f} |"
        )


if __name__ == "__main__":
    main()
