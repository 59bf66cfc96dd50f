"""Independent values of the Wen-Yu exchange coefficient for the unit test in
src/closures/drag.rs, written straight from MODEL.md Section 2:

    Re_s = rho_g d |slip| / mu_g
    C_D  = 24 / (alpha_g Re_s) [1 + 0.15 (alpha_g Re_s)^0.687]
    K_gs = 3/4 C_D alpha_s alpha_g rho_g |slip| / d * alpha_g^(-2.65)

Run: python3 validation/drag_values.py
"""

rho_g, mu_g, d = 1.225, 1.7894e-5, 100e-6

for alpha_g, slip in [(0.99, 0.5), (0.9, 0.3), (0.6, 1.0)]:
    alpha_s = 1.0 - alpha_g
    re = rho_g * d * slip / mu_g
    cd = 24.0 / (alpha_g * re) * (1.0 + 0.15 * (alpha_g * re) ** 0.687)
    k = 0.75 * cd * alpha_s * alpha_g * rho_g * slip / d * alpha_g ** -2.65
    print(f"alpha_g = {alpha_g}, slip = {slip}: K_gs = {k:.7f}")


# Gidaspow: Ergun below alpha_g = 0.8, Wen-Yu above.
def ergun(alpha_g, slip):
    a_s = 1 - alpha_g
    return 150 * a_s**2 * mu_g / (alpha_g * d**2) + 1.75 * rho_g * a_s * slip / d

print(f"Gidaspow alpha_g = 0.6, slip = 1.0: K_gs = {ergun(0.6, 1.0):.7f}")

# Syamlal-O'Brien (1989).
from math import sqrt
for alpha_g, slip in [(0.9, 0.3), (0.6, 1.0)]:
    a_s = 1 - alpha_g
    re = rho_g * d * slip / mu_g
    A = alpha_g**4.14
    B = 0.8 * alpha_g**1.28 if alpha_g <= 0.85 else alpha_g**2.65
    vr = 0.5 * (A - 0.06 * re + sqrt((0.06 * re) ** 2 + 0.12 * re * (2 * B - A) + A * A))
    cd = (0.63 + 4.8 / sqrt(re / vr)) ** 2
    k = 0.75 * a_s * alpha_g * rho_g / (vr**2 * d) * cd * slip
    print(f"Syamlal-O'Brien alpha_g = {alpha_g}, slip = {slip}: K_gs = {k:.7f}")

# Schiller-Naumann: K = alpha_s rho_p f / tau_p, f = C_D Re / 24, no hindrance.
rho_p = 1500.0
alpha_g, slip = 0.9, 0.3
re = rho_g * d * slip / mu_g
f = 1 + 0.15 * re**0.687
print(f"Schiller-Naumann alpha_g = 0.9, slip = 0.3: K_gs = {(1 - alpha_g) * rho_p * f * 18 * mu_g / (rho_p * d * d):.7f}")
