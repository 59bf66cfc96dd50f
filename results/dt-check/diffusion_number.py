#!/usr/bin/env python3
"""The solids' viscous diffusion number of each field output of a run, from its α_s and
Θ fields: D = Δt μ_s / (ρ_p Δx²) per cell, with the study's Gidaspow shear viscosity
(MODEL.md Section 4: μ_s = μ_s,col + μ_s,kin, μ_s,kin ∝ 1/α_s; the stress is
α_s μ_s (∇u_s + ∇u_sᵀ) and the acceleration ∇·τ_s/(α_s ρ_p), so its kinematic
viscosity is μ_s/ρ_p) and the Lun et al. g0 capped as the riser case caps it. Prints
the largest D, where it is, and how many cells exceed 0.25 (the bound of an explicit
diffusion step in two dimensions). The riser case's constants: d = 100 µm,
ρ_p = 1500 kg/m³, e = 0.9, α_max = 0.63, Δx = 1.5 mm.

    python3 results/dt-check/diffusion_number.py RUN_DIR DT [--last N]
"""
import argparse
import glob
import math
import os

from hottest_cells import read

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


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run")
    ap.add_argument("dt", type=float)
    ap.add_argument("--last", type=int, default=12)
    args = ap.parse_args()
    files = sorted(glob.glob(os.path.join(args.run, "vtk", "fields_*.vti")))
    print("| t (s) | largest D | at α_s | Θ (m²/s²) | cells with D > 0.25 |")
    print("|---|---|---|---|---|")
    for path in files[-args.last:]:
        a, _, t = read(path)
        alpha, theta = a["alpha_s"], a["theta_m2_s2"]
        d = [args.dt * nu(alpha[c], theta[c]) / DX**2 for c in range(len(alpha))]
        c = max(range(len(d)), key=lambda k: d[k])
        over = sum(1 for x in d if x > 0.25)
        print(f"| {t:.2f} | {d[c]:.2f} | {alpha[c]:.2g} | {theta[c]:.2g} | {over} |")


if __name__ == "__main__":
    main()
