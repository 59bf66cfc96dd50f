//! Gidaspow (1994): Ergun's packed-bed law below α_g = 0.8, Wen–Yu above:
//!
//! ```text
//! K = 150 α_s² μ_g / (α_g d²) + 1.75 ρ_g α_s |slip| / d      (α_g < 0.8)
//! ```

use super::{DragState, wen_yu};

/// The gas fraction below which Ergun's law applies.
pub const ERGUN_BELOW: f64 = 0.8;

/// F_D at α_g = `ag` (floored by the caller).
#[inline(always)]
pub fn f_d(s: &DragState, ag: f64) -> f64 {
    if ag < ERGUN_BELOW {
        let alpha_s = 1.0 - ag;
        150.0 * alpha_s * s.mu_g / (ag * s.d * s.d * s.rho_p)
            + 1.75 * s.rho_g * s.slip / (s.d * s.rho_p)
    } else {
        wen_yu::unhindered(s) * ag.powf(wen_yu::HINDRANCE_EXPONENT)
    }
}
