//! Lun, Savage, Jeffrey & Chepurniy (1984), as ANSYS Fluent's "lun-et-al" and
//! OpenFOAM's "SinclairJackson" write it, and MODEL.md Section 4:
//!
//! ```text
//! g0 = [1 − (α_s/α_max)^{1/3}]^{−1}
//! ```

/// g0 at the capped α_s `a`.
#[inline(always)]
pub fn g0(a: f64, alpha_max: f64) -> f64 {
    1.0 / (1.0 - (a / alpha_max).cbrt())
}

/// The α below which dg0/dα (which diverges as α^{−2/3} at 0) is taken at this α: it
/// only ever multiplies α_s².
pub const DERIVATIVE_FLOOR: f64 = 1e-12;

/// dg0/dα from g0 alone: with c = (a/α_max)^{1/3} = 1 − 1/g0, dg0/dα = g0² c/(3a).
#[inline(always)]
pub fn dg0(a: f64, g0: f64, alpha_max: f64) -> f64 {
    if a > DERIVATIVE_FLOOR {
        g0 * g0 * (1.0 - 1.0 / g0) / (3.0 * a)
    } else {
        let c = (DERIVATIVE_FLOOR / alpha_max).cbrt();
        c / ((1.0 - c) * (1.0 - c) * (3.0 * DERIVATIVE_FLOOR))
    }
}
