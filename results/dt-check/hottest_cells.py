#!/usr/bin/env python3
"""The hottest cell of each field output of a run: where the granular temperature runs
away. Reads the run's `vtk/fields_*.vti` (VTK XML image data, appended raw binary with
UInt64 headers, as `ddpm` writes them) with the standard library alone, and prints for
the last N outputs the cell of the largest Θ, its α_s, parcel count, Θ production and
the production per unit solids volume fraction, P/α_s (the source of the parcels' Θ_p
equation is (2/3) P/(α_s ρ_p)).

    python3 results/dt-check/hottest_cells.py RUN_DIR [--last N]
"""
import argparse
import glob
import os
import re
import struct

ARRAY = re.compile(
    rb'<DataArray type="(\w+)" Name="([^"]+)" NumberOfComponents="(\d+)" '
    rb'format="appended" offset="(\d+)"'
)
EXTENT = re.compile(rb'WholeExtent="0 (\d+) 0 (\d+) 0 0"')
TIME = re.compile(rb'Name="TimeValue" NumberOfTuples="1" format="ascii">([^<]+)<')


def read(path):
    """The arrays of one .vti file by name, its nx and its time."""
    raw = open(path, "rb").read()
    head, _, data = raw.partition(b'<AppendedData encoding="raw">')
    data = data[data.index(b"_") + 1 :]
    arrays = {}
    for m in ARRAY.finditer(head):
        kind, name, offset = m.group(1).decode(), m.group(2).decode(), int(m.group(4))
        size = struct.unpack_from("<Q", data, offset)[0]
        code = {"Float64": "d", "Float32": "f", "Int32": "i", "UInt32": "I"}[kind]
        count = size // struct.calcsize(code)
        arrays[name] = struct.unpack_from("<%d%s" % (count, code), data, offset + 8)
    nx = int(EXTENT.search(head).group(1))
    time = float(TIME.search(head).group(1))
    return arrays, nx, time


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run")
    ap.add_argument("--last", type=int, default=12)
    args = ap.parse_args()
    files = sorted(glob.glob(os.path.join(args.run, "vtk", "fields_*.vti")))
    print("| t (s) | cell (i, j) | Θ (m²/s²) | α_s | parcels | P (W/m³) | P/α_s (W/m³) |")
    print("|---|---|---|---|---|---|---|")
    for path in files[-args.last :]:
        a, nx, t = read(path)
        theta = a["theta_m2_s2"]
        c = max(range(len(theta)), key=lambda k: theta[k])
        alpha, prod = a["alpha_s"][c], a["theta_production_w_m3"][c]
        ratio = prod / alpha if alpha > 0 else float("inf")
        print(
            f"| {t:.2f} | ({c % nx}, {c // nx}) | {theta[c]:.3g} | {alpha:.3g} | "
            f"{a['parcels_per_cell'][c]:.0f} | {prod:.3g} | {ratio:.3g} |"
        )


if __name__ == "__main__":
    main()
