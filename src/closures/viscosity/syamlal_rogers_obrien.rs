//! Syamlal, Rogers & O'Brien (1993), the kinetic part of the shear viscosity in the
//! Fluent theory guide's form:
//!
//! ```text
//! μ_kin = α_s d ρ_s √(Θπ) / (6(3−e)) · [1 + ⅖(1+e)(3e−1) α_s g0]
//! ```

use std::f64::consts::PI;

/// μ_kin / √Θ.
#[inline(always)]
pub fn kinetic_coefficient(alpha: f64, g0: f64, restitution: f64, rho: f64, d: f64) -> f64 {
    let e = restitution;
    alpha * d * rho * PI.sqrt() / (6.0 * (3.0 - e))
        * (1.0 + 0.4 * (1.0 + e) * (3.0 * e - 1.0) * alpha * g0)
}
