//! Discrete operators shared by the phases: the bounded convection schemes.
//!
//! Convection is written as a face value reconstructed from the upwind side,
//!
//! ```text
//! φ_f = φ_C + ½ ψ(r) (φ_D − φ_C),      r = (φ_C − φ_U) / (φ_D − φ_C),
//! ```
//!
//! with U the far-upwind, C the upwind and D the downwind value (Sweby's flux-limiter
//! form). ψ = 0 is first-order upwind, ψ = 1 central differencing, ψ = (3 + r)/4 is
//! Leonard's QUICK. The bounded schemes keep ψ inside the TVD region
//! 0 ≤ ψ ≤ min(2r, 2); `bounded-quick` is QUICK clipped to that region, the bounded
//! QUICK of the study's commercial code.

use serde::{Deserialize, Serialize};

/// The convection scheme of a transported quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Convection {
    /// First-order upwind.
    Upwind,
    /// Second-order central (unbounded; for verification).
    Central,
    /// Leonard's QUICK, third-order upwind-biased (unbounded).
    Quick,
    /// QUICK limited to the TVD region: ψ = max(0, min(2r, (3 + r)/4, 2)).
    BoundedQuick,
    /// Van Leer's limiter ψ = (r + |r|)/(1 + |r|).
    VanLeer,
    /// Minmod ψ = max(0, min(1, r)).
    Minmod,
    /// Koren's third-order limiter ψ = max(0, min(2r, (1 + 2r)/3, 2)).
    Koren,
    /// Roe's superbee ψ = max(0, min(2r, 1), min(r, 2)).
    Superbee,
}

impl Convection {
    /// The limiter function ψ(r).
    #[inline(always)]
    pub fn psi(self, r: f64) -> f64 {
        match self {
            Convection::Upwind => 0.0,
            Convection::Central => 1.0,
            Convection::Quick => 0.25 * (3.0 + r),
            Convection::BoundedQuick => (2.0 * r).min(0.25 * (3.0 + r)).min(2.0).max(0.0),
            Convection::VanLeer => (r + r.abs()) / (1.0 + r.abs()),
            Convection::Minmod => r.min(1.0).max(0.0),
            Convection::Koren => (2.0 * r).min((1.0 + 2.0 * r) / 3.0).min(2.0).max(0.0),
            Convection::Superbee => (2.0 * r).min(1.0).max(r.min(2.0)).max(0.0),
        }
    }

    /// The face value minus the upwind value, φ_f − φ_C, from U, C and D.
    ///
    /// The zero jump is taken by a select (the quotient it then skips is computed and
    /// dropped), so that a loop of it has no branch and runs vector-wide.
    #[inline(always)]
    pub fn correction(self, far: f64, up: f64, down: f64) -> f64 {
        let jump = down - up;
        let value = 0.5 * self.psi((up - far) / jump) * jump;
        if jump == 0.0 { 0.0 } else { value }
    }
}

#[cfg(test)]
mod tests {
    use super::Convection::*;

    #[test]
    fn quick_reproduces_its_three_point_formula() {
        // QUICK face value: 3/8 φ_D + 6/8 φ_C − 1/8 φ_U.
        let (u, c, d) = (1.0, 2.5, 3.25);
        let face = c + Quick.correction(u, c, d);
        assert!((face - (0.375 * d + 0.75 * c - 0.125 * u)).abs() < 1e-14);
        assert_eq!(Central.correction(u, c, d), 0.5 * (d - c));
    }

    #[test]
    fn bounded_schemes_stay_in_the_tvd_region() {
        for scheme in [BoundedQuick, VanLeer, Minmod, Koren, Superbee] {
            for k in -400..=400 {
                let r = k as f64 / 40.0;
                let psi = scheme.psi(r);
                assert!(
                    (0.0..=2.0).contains(&psi) && psi <= 2.0 * r.max(0.0) + 1e-15,
                    "{scheme:?} r={r}"
                );
            }
            // Second-order schemes pass through ψ(1) = 1.
            assert!((scheme.psi(1.0) - 1.0).abs() < 1e-15, "{scheme:?}");
            // At an extremum (r < 0) they fall back to upwind: no new extrema.
            assert_eq!(scheme.psi(-0.5), 0.0);
        }
    }
}
