//! Johnson & Jackson (1987), with Ogawa's constants as Fluent, MFiX and OpenFOAM give
//! them:
//!
//! ```text
//! p_fr = Fr (α_s − α_fr,min)^η / (α_max − α_s)^p   for α_s > α_fr,min
//! Fr = 0.05 Pa, η = 2, p = 5
//! ```
//!
//! The gap α_max − α_s is floored at [`GAP_FLOOR`], so that p_fr stays finite at and
//! beyond packing: there p_fr = 1.6e5 (α_s − α_fr,min)² Pa.

/// Fr, Pa.
pub const COEFFICIENT: f64 = 0.05;
/// η.
pub const NUMERATOR_EXPONENT: i32 = 2;
/// p.
pub const DENOMINATOR_EXPONENT: i32 = 5;
/// The smallest gap α_max − α_s the pressure is evaluated at (OpenFOAM's
/// `alphaDeltaMin` of its tutorials).
pub const GAP_FLOOR: f64 = 0.05;

#[inline(always)]
pub fn pressure(alpha: f64, alpha_min: f64, alpha_max: f64) -> f64 {
    let excess = (alpha - alpha_min).max(0.0);
    let gap = (alpha_max - alpha).max(GAP_FLOOR);
    COEFFICIENT * excess.powi(NUMERATOR_EXPONENT) / gap.powi(DENOMINATOR_EXPONENT)
}

/// dp_fr/dα_s: Fr [η x^{η−1} g + p x^η] / g^{p+1}, x = α_s − α_fr,min, g = α_max − α_s;
/// where the gap is at its floor the pressure grows as x^η alone.
#[inline(always)]
pub fn pressure_derivative(alpha: f64, alpha_min: f64, alpha_max: f64) -> f64 {
    let excess = (alpha - alpha_min).max(0.0);
    let (eta, p) = (NUMERATOR_EXPONENT as f64, DENOMINATOR_EXPONENT as f64);
    let gap = alpha_max - alpha;
    if gap > GAP_FLOOR {
        COEFFICIENT
            * (eta * excess.powi(NUMERATOR_EXPONENT - 1) * gap
                + p * excess.powi(NUMERATOR_EXPONENT))
            / gap.powi(DENOMINATOR_EXPONENT + 1)
    } else {
        COEFFICIENT * eta * excess.powi(NUMERATOR_EXPONENT - 1)
            / GAP_FLOOR.powi(DENOMINATOR_EXPONENT)
    }
}
