//! Syamlal, Rogers & O'Brien (1993), the MFiX documentation's form:
//!
//! ```text
//! g0 = 1/(1−α) + 3α/(2(1−α)²)
//! ```

#[inline(always)]
pub fn g0(a: f64) -> f64 {
    let g = 1.0 - a;
    1.0 / g + 3.0 * a / (2.0 * g * g)
}

/// dg0/dα = 5/(2(1−α)²) + 3α/(1−α)³.
#[inline(always)]
pub fn dg0(a: f64) -> f64 {
    let g = 1.0 - a;
    2.5 / (g * g) + 3.0 * a / (g * g * g)
}
