//! Gidaspow (1994), the kinetic part of the shear viscosity per unit volume fraction
//! (MODEL.md Section 4):
//!
//! ```text
//! μ_kin = 10 ρ_s d √(Θπ) / (96 α_s (1+e) g0) · [1 + ⅘ g0 α_s (1+e)]²
//! ```
//!
//! The book writes the total α_s μ_s, whose kinetic part has no 1/α_s; per unit volume
//! fraction it diverges as α_s → 0.

use std::f64::consts::PI;

/// μ_kin / √Θ, for α_s > 0.
#[inline(always)]
pub fn kinetic_coefficient(alpha: f64, g0: f64, restitution: f64, rho: f64, d: f64) -> f64 {
    let e = restitution;
    10.0 * rho * d * PI.sqrt() / (96.0 * alpha * (1.0 + e) * g0)
        * (1.0 + 0.8 * g0 * alpha * (1.0 + e)).powi(2)
}
