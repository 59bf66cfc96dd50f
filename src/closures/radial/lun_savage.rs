//! Lun & Savage (1986):
//!
//! ```text
//! g0 = (1 − α_s/α_max)^{−2.5 α_max}
//! ```

#[inline(always)]
pub fn g0(a: f64, alpha_max: f64) -> f64 {
    (1.0 - a / alpha_max).powf(-2.5 * alpha_max)
}

/// dg0/dα = 2.5 g0 / (1 − α/α_max).
#[inline(always)]
pub fn dg0(a: f64, g0: f64, alpha_max: f64) -> f64 {
    2.5 * g0 / (1.0 - a / alpha_max)
}
