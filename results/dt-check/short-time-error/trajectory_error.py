#!/usr/bin/env python3
"""Differences between ddpm runs at their last output: the grid fields and the parcels
(matched by id), as root-mean-square differences against a reference run.

    trajectory_error.py REF RUN...

REF and each RUN are run folders (with vtk/ and fields.pvd / parcels.pvd). Prints a
Markdown table, one row per RUN: rms over cells of α_s and of the gas velocity, rms
over parcels of the position (the periodic shift taken out) and velocity differences
and of Θ_p. Reads VTK XML with raw appended data and UInt64 headers, as ddpm writes it.
Needs numpy.
"""
import re
import sys
from pathlib import Path

import numpy as np

TYPES = {"Float64": np.float64, "Int64": np.int64, "UInt64": np.uint64}


def read_vtk(path):
    raw = Path(path).read_bytes()
    start = raw.index(b'<AppendedData encoding="raw">')
    head = raw[:start].decode()
    data = raw[raw.index(b"_", start) + 1:]
    out = {}
    pattern = (r'<DataArray type="(\w+)" Name="(\w+)" NumberOfComponents="(\d+)" '
               r'format="appended" offset="(\d+)"')
    for m in re.finditer(pattern, head):
        ty, name, comps, off = m.group(1), m.group(2), int(m.group(3)), int(m.group(4))
        n = int(np.frombuffer(data[off:off + 8], np.uint64)[0])
        a = np.frombuffer(data[off + 8:off + 8 + n], TYPES[ty])
        out[name] = a.reshape(-1, comps) if comps > 1 else a
    return out


def last_file(run, series):
    files = re.findall(r'file="([^"]+)"', (Path(run) / series).read_text())
    return Path(run) / files[-1]


def load(run):
    f = read_vtk(last_file(run, "fields.pvd"))
    p = read_vtk(last_file(run, "parcels.pvd"))
    o = np.argsort(p["id"])
    return f, p["Points"][o, :2], p["velocity"][o, :2], p["theta"][o]


def extent(run):
    head = last_file(run, "fields.pvd").read_bytes()[:400].decode(errors="ignore")
    ext = [int(v) for v in re.search(r'WholeExtent="([^"]+)"', head).group(1).split()]
    dx = [float(v) for v in re.search(r'Spacing="([^"]+)"', head).group(1).split()]
    return np.array([ext[1] * dx[0], ext[3] * dx[1]])


def rms(a):
    return float(np.sqrt(np.mean(a ** 2)))


def main():
    ref, runs = sys.argv[1], sys.argv[2:]
    fr, xr, ur, tr = load(ref)
    size = extent(ref)
    print(f"against `{ref}`\n")
    print("| run | rms Δα_s | rms Δu_g (m/s) | rms Δx_p (m) | rms Δu_p (m/s) | rms ΔΘ_p (m²/s²) |")
    print("|---|---|---|---|---|---|")
    for run in runs:
        f, x, u, t = load(run)
        assert len(x) == len(xr), f"{run}: another parcel count"
        dx = x - xr
        dx -= size * np.round(dx / size)  # a parcel across a periodic side
        dug = f["gas_velocity_m_s"] - fr["gas_velocity_m_s"]
        print(f"| {run} | {rms(f['alpha_s'] - fr['alpha_s']):.3e} | "
              f"{np.sqrt(np.mean(np.sum(dug ** 2, 1))):.3e} | "
              f"{np.sqrt(np.mean(np.sum(dx ** 2, 1))):.3e} | "
              f"{np.sqrt(np.mean(np.sum((u - ur) ** 2, 1))):.3e} | {rms(t - tr):.3e} |")


if __name__ == "__main__":
    main()
