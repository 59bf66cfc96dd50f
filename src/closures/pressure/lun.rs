//! Lun et al. (1984), the kinetic and collisional solids pressure:
//!
//! ```text
//! p_s = α_s ρ_s Θ + 2 ρ_s (1+e) α_s² g0 Θ
//! c²  = (1/ρ_s) ∂p_s/∂α_s |_Θ = Θ [1 + 4(1+e) α_s g0 + 2(1+e) α_s² g0′]
//! ```
//!
//! c is the granular sound speed that limits an explicit step.

/// p_s / Θ, kg/m³ (so Pa per m²/s²).
#[inline(always)]
pub fn coefficient(alpha: f64, g0: f64, restitution: f64, rho: f64) -> f64 {
    alpha * rho * (1.0 + 2.0 * (1.0 + restitution) * alpha * g0)
}

/// c², m²/s², with dg0/dα given.
#[inline(always)]
pub fn sound_speed_squared(alpha: f64, g0: f64, dg0: f64, restitution: f64, theta: f64) -> f64 {
    let e = restitution;
    theta * (1.0 + 4.0 * (1.0 + e) * alpha * g0 + 2.0 * (1.0 + e) * alpha * alpha * dg0)
}
