#!/usr/bin/env python3
"""The hottest cell of each field output of a run: where the granular temperature runs
away. Reads the run's `vtk/fields_*.vti` (VTK XML image data, appended raw binary with
UInt64 headers, as `ddpm` writes them) with the standard library alone, and prints for
the last N outputs the cell of the largest Θ, its α_s, parcel count, Θ production and
the production per unit solids volume fraction, P/α_s (the source of the parcels' Θ_p
equation is (2/3) P/(α_s ρ_p)).

With --dt, the solids' viscous diffusion number of the same outputs instead, from their
α_s and Θ fields: D = Δt μ_s / (ρ_p Δx²) per cell, with the study's Gidaspow shear
viscosity (MODEL.md Section 4: μ_s = μ_s,col + μ_s,kin, μ_s,kin ∝ 1/α_s; the stress
is α_s μ_s (∇u_s + ∇u_sᵀ) and the acceleration ∇·τ_s/(α_s ρ_p), so its kinematic
viscosity is μ_s/ρ_p) and the Lun et al. g0 capped as the riser case caps it: the
largest D, where it is, and how many cells exceed 0.25 (the bound of an explicit
diffusion step in two dimensions). The riser case's constants: d = 100 µm,
ρ_p = 1500 kg/m³, e = 0.9, α_max = 0.63, Δx = 1.5 mm.

    python3 results/dt-check/hottest_cells.py RUN_DIR [--last N] [--dt DT]
"""
import argparse
import glob
import math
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


E_REST, ALPHA_MAX, G0_CAP, D_P, RHO_P, DX = 0.9, 0.63, 0.6293, 100e-6, 1500.0, 0.0015


def nu(alpha, theta):
    """μ_s / ρ_p at α_s and Θ, m²/s."""
    if alpha <= 0.0:
        return 0.0
    g0 = 1.0 / (1.0 - (min(alpha, G0_CAP) / ALPHA_MAX) ** (1.0 / 3.0))
    e = E_REST
    col = 0.8 * alpha * RHO_P * D_P * g0 * (1 + e) / math.sqrt(math.pi)
    kin = (10 * RHO_P * D_P * math.sqrt(math.pi) / (96 * alpha * (1 + e) * g0)
           * (1 + 0.8 * g0 * alpha * (1 + e)) ** 2)
    return (col + kin) * math.sqrt(max(theta, 0.0)) / RHO_P


def hottest(a, t, nx):
    """One row of the hottest-cell table."""
    theta = a["theta_m2_s2"]
    c = max(range(len(theta)), key=lambda k: theta[k])
    alpha, prod = a["alpha_s"][c], a["theta_production_w_m3"][c]
    ratio = prod / alpha if alpha > 0 else float("inf")
    return (
        f"| {t:.2f} | ({c % nx}, {c // nx}) | {theta[c]:.3g} | {alpha:.3g} | "
        f"{a['parcels_per_cell'][c]:.0f} | {prod:.3g} | {ratio:.3g} |"
    )


def diffusion(a, t, dt):
    """One row of the diffusion-number table."""
    alpha, theta = a["alpha_s"], a["theta_m2_s2"]
    d = [dt * nu(alpha[c], theta[c]) / DX**2 for c in range(len(alpha))]
    c = max(range(len(d)), key=lambda k: d[k])
    over = sum(1 for x in d if x > 0.25)
    return f"| {t:.2f} | {d[c]:.2f} | {alpha[c]:.2g} | {theta[c]:.2g} | {over} |"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run")
    ap.add_argument("--last", type=int, default=12)
    ap.add_argument("--dt", type=float, help="the run's Δt: the diffusion numbers instead")
    args = ap.parse_args()
    files = sorted(glob.glob(os.path.join(args.run, "vtk", "fields_*.vti")))
    if args.dt is None:
        print("| t (s) | cell (i, j) | Θ (m²/s²) | α_s | parcels | P (W/m³) | P/α_s (W/m³) |")
        print("|---|---|---|---|---|---|---|")
    else:
        print("| t (s) | largest D | at α_s | Θ (m²/s²) | cells with D > 0.25 |")
        print("|---|---|---|---|---|")
    for path in files[-args.last :]:
        a, nx, t = read(path)
        print(hottest(a, t, nx) if args.dt is None else diffusion(a, t, args.dt))


if __name__ == "__main__":
    main()
