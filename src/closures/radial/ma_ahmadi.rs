//! Ma & Ahmadi (1986):
//!
//! ```text
//! g0 = (1 + 2.5α + 4.5904α² + 4.515439α³) / [1 − (α/α_max)³]^0.67802
//! ```

/// The exponent of the denominator.
const EXPONENT: f64 = 0.67802;

#[inline(always)]
pub fn g0(a: f64, alpha_max: f64) -> f64 {
    (1.0 + 2.5 * a + 4.5904 * a * a + 4.515439 * a * a * a)
        / (1.0 - (a / alpha_max).powi(3)).powf(EXPONENT)
}

/// dg0/dα by the quotient rule.
#[inline(always)]
pub fn dg0(a: f64, alpha_max: f64) -> f64 {
    let am = alpha_max;
    let n = 1.0 + 2.5 * a + 4.5904 * a * a + 4.515439 * a * a * a;
    let dn = 2.5 + 2.0 * 4.5904 * a + 3.0 * 4.515439 * a * a;
    let q = 1.0 - (a / am).powi(3);
    let den = q.powf(EXPONENT);
    let dden = EXPONENT * den / q * (-3.0 * a * a / (am * am * am));
    dn / den - n * dden / (den * den)
}
