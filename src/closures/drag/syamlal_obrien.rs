//! Syamlal & O'Brien (1989), with the terminal-velocity correlation v_r of the
//! particle's Reynolds number:
//!
//! ```text
//! K = ¾ α_s α_g ρ_g C_D(Re/v_r) |slip| / (v_r² d),   C_D = (0.63 + 4.8 (Re/v_r)^−½)²
//! v_r = ½ (A − 0.06Re + √((0.06Re)² + 0.12Re(2B−A) + A²))
//! A = α_g^4.14,  B = 0.8 α_g^1.28 (α_g ≤ 0.85) or α_g^2.65
//! ```

use super::DragState;

/// F_D at α_g = `ag` (floored by the caller).
#[inline(always)]
pub fn f_d(s: &DragState, ag: f64) -> f64 {
    let re = s.rho_g * s.d * s.slip / s.mu_g;
    let a = ag.powf(4.14);
    let b = if ag <= 0.85 {
        0.8 * ag.powf(1.28)
    } else {
        ag.powf(2.65)
    };
    let vr =
        0.5 * (a - 0.06 * re + ((0.06 * re).powi(2) + 0.12 * re * (2.0 * b - a) + a * a).sqrt());
    // C_D |slip| without dividing by a vanishing Re: (0.63√(Re/v_r) + 4.8)² μ v_r/(ρ_g d Re)·|slip| …
    // written as 3 α_g ρ_g C_D |slip| / (4 v_r² d ρ_p) with the Stokes limit kept finite.
    let x = (re / vr).max(0.0);
    let cd_slip = (0.63 * x.sqrt() + 4.8).powi(2) * s.mu_g * vr / (s.rho_g * s.d);
    0.75 * ag * s.rho_g * cd_slip / (vr * vr * s.d * s.rho_p)
}
