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
