//! Syamlal, Rogers & O'Brien (1993), the Fluent theory guide's form, η = (1+e)/2:
//!
//! ```text
//! k_Θ = 15 d ρ_s α_s √(Θπ) / (4(41−33η))
//!       · [1 + (12/5) η²(4η−3) α_s g0 + 16/(15π) (41−33η) η α_s g0]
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
    let eta = 0.5 * (1.0 + restitution);
    15.0 * d * rho * alpha * PI.sqrt() * sqrt_theta / (4.0 * (41.0 - 33.0 * eta))
        * (1.0
            + 2.4 * eta * eta * (4.0 * eta - 3.0) * alpha * g0
            + 16.0 / (15.0 * PI) * (41.0 - 33.0 * eta) * eta * alpha * g0)
}
