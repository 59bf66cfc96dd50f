//! Gidaspow (1994), MODEL.md Section 4:
//!
//! ```text
//! k_Θ = 150 ρ_s d √(Θπ) / (384 (1+e) g0) · [1 + (6/5) α_s g0 (1+e)]²
//!     + 2 ρ_s α_s² d (1+e) g0 √(Θ/π)
//! ```

use std::f64::consts::PI;

#[inline(always)]
pub fn conductivity(
    alpha: f64,
    g0: f64,
    restitution: f64,
    rho: f64,
    d: f64,
    sqrt_theta: f64,
) -> f64 {
    let (e, sq) = (restitution, sqrt_theta);
    150.0 * rho * d * (PI.sqrt() * sq) / (384.0 * (1.0 + e) * g0)
        * (1.0 + 1.2 * alpha * g0 * (1.0 + e)).powi(2)
        + 2.0 * rho * alpha * alpha * d * (1.0 + e) * g0 * sq / PI.sqrt()
}
