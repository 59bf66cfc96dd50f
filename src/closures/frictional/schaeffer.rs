//! Schaeffer (1987), the frictional pressure in the form MFiX and OpenFOAM use:
//!
//! ```text
//! p_fr = A (α_s − α_fr,min)^n   for α_s > α_fr,min,   A = 10²⁴ Pa, n = 10
//! ```

/// A, Pa.
pub const COEFFICIENT: f64 = 1e24;
/// n.
pub const EXPONENT: i32 = 10;

#[inline(always)]
pub fn pressure(alpha: f64, alpha_min: f64) -> f64 {
    COEFFICIENT * (alpha - alpha_min).max(0.0).powi(EXPONENT)
}

/// n A (α_s − α_fr,min)^{n−1}.
#[inline(always)]
pub fn pressure_derivative(alpha: f64, alpha_min: f64) -> f64 {
    EXPONENT as f64 * COEFFICIENT * (alpha - alpha_min).max(0.0).powi(EXPONENT - 1)
}
