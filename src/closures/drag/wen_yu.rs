//! Wen & Yu (1966) in the exchange-coefficient form shared with the TFM (ANSYS Fluent
//! theory guide, eq. 14-106):
//!
//! ```text
//! C_D = 24/(α_g Re_s)·[1 + 0.15 (α_g Re_s)^0.687]   (0.44 above α_g Re_s = 1000)
//! K_gs = ¾ C_D α_s α_g ρ_g |u_g − u_s| / d · α_g^−2.65
//! F_D  = ¾ C_D ρ_g |u_g − u_p| / (ρ_p d) · α_g^−1.65,   Re_s = ρ_g d |u_g − u_p| / μ_g
//! ```
//!
//! F_D separates into the unhindered part (below) and the hindrance α_g^−1.65 (or
//! α_g^−3.65 for the study's literal reading), which a caller with many parcels in a
//! cell computes once per cell.

use super::{ALPHA_G_MIN, DragState, exp_power, reynolds_correction_of, stokes_rate};
use crate::platform::elementary;

/// The hindrance exponent of F_D.
pub const HINDRANCE_EXPONENT: f64 = -1.65;
/// The hindrance exponent of the literal reading (α_g^−2 more).
pub const LITERAL_HINDRANCE_EXPONENT: f64 = -3.65;

/// Wen–Yu without its hindrance factor: ¾ C_D ρ_g |slip| / (ρ_p d) with
/// C_D = 24/(α_g Re)·(1 + 0.15 (α_g Re)^0.687), i.e. 18 μ / (ρ_p d² α_g) ·
/// (1 + 0.15 (α_g Re)^0.687); finite as slip → 0.
#[inline(always)]
pub fn unhindered(s: &DragState) -> f64 {
    let re = reynolds(s);
    unhindered_of(s, re, elementary::ln(re))
}

/// [`unhindered`] with Re and ln Re given.
#[inline(always)]
pub fn unhindered_of(s: &DragState, re: f64, ln_re: f64) -> f64 {
    stokes_rate(s) * reynolds_correction_of(re, exp_power(ln_re)) / s.alpha_g.max(ALPHA_G_MIN)
}

/// The Reynolds number of Wen–Yu, α_g ρ_g d |slip| / μ, α_g at the laws' floor.
#[inline(always)]
pub fn reynolds(s: &DragState) -> f64 {
    s.alpha_g.max(ALPHA_G_MIN) * s.rho_g * s.d * s.slip / s.mu_g
}
