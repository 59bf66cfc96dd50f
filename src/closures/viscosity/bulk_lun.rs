//! Lun et al. (1984), the bulk viscosity per unit volume fraction:
//!
//! ```text
//! λ_s = (4/3) α_s ρ_s d g0 (1+e) √(Θ/π)
//! ```

use std::f64::consts::PI;

/// λ_s / √Θ.
#[inline(always)]
pub fn coefficient(alpha: f64, g0: f64, restitution: f64, rho: f64, d: f64) -> f64 {
    4.0 / 3.0 * alpha * rho * d * g0 * (1.0 + restitution) / PI.sqrt()
}
