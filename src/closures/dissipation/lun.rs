//! Lun et al. (1984):
//!
//! ```text
//! γ_Θ = 12 (1 − e²) g0 / (d √π) · ρ_s α_s² Θ^{3/2}     (W/m³)
//! ```

use std::f64::consts::PI;

/// γ_Θ / Θ^{3/2}.
#[inline(always)]
pub fn coefficient(alpha: f64, g0: f64, restitution: f64, rho: f64, d: f64) -> f64 {
    let e = restitution;
    12.0 * (1.0 - e * e) * g0 / (d * PI.sqrt()) * rho * alpha * alpha
}
