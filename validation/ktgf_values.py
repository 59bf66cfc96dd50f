"""Independent values of the KTGF closures for the unit test in src/closures/ (the law of each kind),
written from MODEL.md Section 4 and the papers it names (not from the Rust code).

Writes validation/ktgf_values.in, a Rust array literal of
(radial, viscosity, conductivity, alpha_s, [g0, p_s, mu_s, lambda_s, k_theta, gamma])
at Theta = 0.05 m^2/s^2, e = 0.9, alpha_max = 0.63, rho_s = 1500 kg/m^3, d = 100 um.
mu_s and lambda_s are per unit volume fraction (the Fluent convention of MODEL.md).

Run: python3 validation/ktgf_values.py
"""
from math import pi, sqrt

E, AMAX, RHO, D, THETA = 0.9, 0.63, 1500.0, 100e-6, 0.05


def g0(kind, a):
    if kind == "LunEtAl":
        return 1.0 / (1.0 - (a / AMAX) ** (1.0 / 3.0))
    if kind == "CarnahanStarling":
        return 1 / (1 - a) + 3 * a / (2 * (1 - a) ** 2) + a * a / (2 * (1 - a) ** 3)
    if kind == "LunSavage":
        return (1 - a / AMAX) ** (-2.5 * AMAX)
    if kind == "SyamlalOBrien":
        return 1 / (1 - a) + 3 * a / (2 * (1 - a) ** 2)
    if kind == "MaAhmadi":
        return (1 + 2.5 * a + 4.5904 * a**2 + 4.515439 * a**3) / (1 - (a / AMAX) ** 3) ** 0.67802
    raise ValueError(kind)


def mu(kind, a, g):
    col = 4.0 / 5.0 * a * RHO * D * g * (1 + E) * sqrt(THETA / pi)
    if kind == "Gidaspow":
        kin = 10 * RHO * D * sqrt(THETA * pi) / (96 * a * (1 + E) * g) * (1 + 4.0 / 5.0 * g * a * (1 + E)) ** 2
    else:  # Syamlal-Rogers-O'Brien, Fluent theory guide form
        kin = a * D * RHO * sqrt(THETA * pi) / (6 * (3 - E)) * (1 + 2.0 / 5.0 * (1 + E) * (3 * E - 1) * a * g)
    return col + kin


def k_theta(kind, a, g):
    if kind == "Gidaspow":
        return (150 * RHO * D * sqrt(THETA * pi) / (384 * (1 + E) * g) * (1 + 6.0 / 5.0 * a * g * (1 + E)) ** 2
                + 2 * RHO * a * a * D * (1 + E) * g * sqrt(THETA / pi))
    eta = 0.5 * (1 + E)
    return (15 * D * RHO * a * sqrt(THETA * pi) / (4 * (41 - 33 * eta))
            * (1 + 12.0 / 5.0 * eta**2 * (4 * eta - 3) * a * g + 16 / (15 * pi) * (41 - 33 * eta) * eta * a * g))


rows = []
combos = [("LunEtAl", "Gidaspow", "Gidaspow"), ("CarnahanStarling", "SyamlalRogersOBrien", "Syamlal"),
          ("LunSavage", "Gidaspow", "Syamlal"), ("SyamlalOBrien", "SyamlalRogersOBrien", "Gidaspow"),
          ("MaAhmadi", "Gidaspow", "Gidaspow")]
for r, v, c in combos:
    for a in (0.01, 0.3, 0.6):
        g = g0(r, a)
        ps = a * RHO * THETA + 2 * RHO * (1 + E) * a * a * g * THETA
        lam = 4.0 / 3.0 * a * RHO * D * g * (1 + E) * sqrt(THETA / pi)
        gam = 12 * (1 - E * E) * g / (D * sqrt(pi)) * RHO * a * a * THETA**1.5
        vals = [g, ps, mu(v, a, g), lam, k_theta(c, a, g), gam]
        rows.append(f"    (R::{r}, V::{v}, C::{c}, {a}, [{', '.join(repr(x) for x in vals)}]),")

with open("validation/ktgf_values.in", "w") as f:
    f.write("[\n" + "\n".join(rows) + "\n]\n")
print("\n".join(rows))

# The frictional stress (src/closures/frictional): p_fr, dp_fr/dalpha and the total
# viscosity alpha_s mu_fr at the plane strain rate below, alpha_min = 0.5,
# alpha_max = 0.63, phi = 28.5 degrees, written from Schaeffer (1987) and Johnson &
# Jackson (1987) with the constants of src/closures/frictional (A = 1e24 Pa, n = 10;
# Fr = 0.05 Pa, eta = 2, p = 5, gap floor 0.05).
from math import sin, radians

AMIN, PHI = 0.5, radians(28.5)
DUDX, DUDY, DVDX, DVDY = 0.3, 2.0, -0.5, -0.1


def i2d():
    d11, d22, d33, d12 = DUDX, DVDY, 0.0, 0.5 * (DUDY + DVDX)
    return ((d11 - d22) ** 2 + (d22 - d33) ** 2 + (d33 - d11) ** 2) / 6 + d12 ** 2


def friction(law, a):
    x = max(a - AMIN, 0.0)
    if law == "Schaeffer":
        p, dp = 1e24 * x ** 10, 10 * 1e24 * x ** 9
    else:
        g = AMAX - a
        if g > 0.05:
            p, dp = 0.05 * x ** 2 / g ** 5, 0.05 * (2 * x * g + 5 * x ** 2) / g ** 6
        else:
            p, dp = 0.05 * x ** 2 / 0.05 ** 5, 0.05 * 2 * x / 0.05 ** 5
    return [p, dp, p * sin(PHI) / (2 * sqrt(max(i2d(), 1e-6)))]


frows = []
for law in ("Schaeffer", "JohnsonJackson"):
    for a in (0.45, 0.55, 0.6, 0.62, 0.64):
        frows.append(f"    (F::{law}, {a}, [{', '.join(repr(v) for v in friction(law, a))}]),")
with open("validation/frictional_values.in", "w") as f:
    f.write(f"// I_2D = {i2d()!r}\n[\n" + "\n".join(frows) + "\n]\n")
print("\n".join(frows))
