//! The frictional stress of enduring contacts near packing, added to the kinetic and
//! collisional stress above the volume fraction α_fr,min where particles start to touch
//! for long (`alpha_min`). MODEL.md's closures do not use it (the study runs without):
//! it is off by default and there for a two-fluid model near packing, where the
//! collisional pressure alone lets the solids overpack.
//!
//! Each law gives a frictional pressure p_fr(α_s) (Pa) and its derivative (for the
//! implicit ∂p/∂α of a packing treatment); both share Schaeffer's frictional
//! viscosity, the Coulomb yield |τ| = p_fr sin φ of a plastic flow at the strain rate
//! D = ½(∇u + ∇uᵀ):
//!
//! ```text
//! α_s μ_fr = p_fr sin φ / (2 √I_2D),   I_2D = ⅙[(D₁₁−D₂₂)² + (D₂₂−D₃₃)² + (D₃₃−D₁₁)²] + D₁₂² + D₂₃² + D₃₁²
//! ```
//!
//! The yield fixes the *total* shear stress, so this is the total viscosity α_s μ_fr of
//! MFiX and Schaeffer's paper ([`Frictional::viscosity_total`]); per unit volume fraction,
//! as the rest of the stress is written here, it is divided by α_s. I_2D is floored at
//! [`STRAIN_INVARIANT_FLOOR`] so that the viscosity of a resting bed stays finite.

mod johnson_jackson;
mod schaeffer;

use serde::Deserialize;

/// The floor of I_2D, 1/s²: the frictional viscosity of a bed at rest is that of a
/// strain rate of 1e-3 1/s (the floor OpenFOAM and MFiX use, in their forms).
pub const STRAIN_INVARIANT_FLOOR: f64 = 1e-6;

/// The frictional stress a case chooses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FrictionalStress {
    /// No frictional stress (the study's setting).
    #[default]
    None,
    /// Schaeffer (1987): p_fr = A (α_s − α_fr,min)^n, A = 1e24 Pa, n = 10.
    Schaeffer,
    /// Johnson & Jackson (1987): p_fr = Fr (α_s − α_fr,min)^η / (α_max − α_s)^p, Fr =
    /// 0.05 Pa, η = 2, p = 5, the gap α_max − α_s floored at 0.05.
    JohnsonJackson,
}

impl FrictionalStress {
    /// Every law, for tests and listings.
    pub const ALL: [FrictionalStress; 3] = [
        FrictionalStress::None,
        FrictionalStress::Schaeffer,
        FrictionalStress::JohnsonJackson,
    ];
}

/// The frictional closures of one case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frictional {
    pub law: FrictionalStress,
    /// α_fr,min: below it no frictional stress.
    pub alpha_min: f64,
    pub alpha_max: f64,
    /// The angle of internal friction φ, radians.
    pub angle: f64,
}

impl Frictional {
    /// p_fr, Pa.
    #[inline(always)]
    pub fn pressure(&self, alpha: f64) -> f64 {
        match self.law {
            FrictionalStress::None => 0.0,
            FrictionalStress::Schaeffer => schaeffer::pressure(alpha, self.alpha_min),
            FrictionalStress::JohnsonJackson => {
                johnson_jackson::pressure(alpha, self.alpha_min, self.alpha_max)
            }
        }
    }

    /// dp_fr/dα_s, Pa.
    #[inline(always)]
    pub fn pressure_derivative(&self, alpha: f64) -> f64 {
        match self.law {
            FrictionalStress::None => 0.0,
            FrictionalStress::Schaeffer => schaeffer::pressure_derivative(alpha, self.alpha_min),
            FrictionalStress::JohnsonJackson => {
                johnson_jackson::pressure_derivative(alpha, self.alpha_min, self.alpha_max)
            }
        }
    }

    /// The total frictional shear viscosity α_s μ_fr = p_fr sin φ / (2 √I_2D), Pa·s,
    /// at the strain-rate invariant `i2d` (1/s², floored at [`STRAIN_INVARIANT_FLOOR`]).
    #[inline(always)]
    pub fn viscosity_total(&self, alpha: f64, i2d: f64) -> f64 {
        self.pressure(alpha) * self.angle.sin() / (2.0 * i2d.max(STRAIN_INVARIANT_FLOOR).sqrt())
    }
}

/// I_2D of a plane strain rate: the in-plane gradients ∂u/∂x, ∂u/∂y, ∂v/∂x, ∂v/∂y,
/// with D₃₃ = D₂₃ = D₃₁ = 0.
#[inline(always)]
pub fn strain_invariant_2d(dudx: f64, dudy: f64, dvdx: f64, dvdy: f64) -> f64 {
    let d12 = 0.5 * (dudy + dvdx);
    ((dudx - dvdy).powi(2) + dvdy * dvdy + dudx * dudx) / 6.0 + d12 * d12
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frictional(law: FrictionalStress) -> Frictional {
        Frictional {
            law,
            alpha_min: 0.5,
            alpha_max: 0.63,
            angle: 28.5f64.to_radians(),
        }
    }

    /// Each law against `validation/ktgf_values.py` (written from the papers): p_fr,
    /// its derivative and the total viscosity at one plane strain rate, below α_fr,min,
    /// above it, and beyond α_max (at the Johnson–Jackson gap's floor). 1e-12
    /// relative: a few roundings of formulas of up to ten factors.
    #[test]
    fn every_law_matches_independent_values() {
        use FrictionalStress as F;
        let cases: &[(F, f64, [f64; 3])] = &include!("../../../validation/frictional_values.in");
        let i2d = strain_invariant_2d(0.3, 2.0, -0.5, -0.1);
        assert!((i2d - 0.6058333333333333).abs() < 1e-15, "{i2d}");
        for law in FrictionalStress::ALL {
            let rows: Vec<_> = cases.iter().filter(|c| c.0 == law).collect();
            match law {
                F::None => assert!(rows.is_empty()),
                F::Schaeffer | F::JohnsonJackson => assert_eq!(rows.len(), 5, "{law:?}"),
            }
            for &&(_, alpha, [p, dp, mu]) in &rows {
                let f = frictional(law);
                let got = [
                    f.pressure(alpha),
                    f.pressure_derivative(alpha),
                    f.viscosity_total(alpha, i2d),
                ];
                for (g, x) in got.iter().zip([p, dp, mu]) {
                    assert!(
                        (g - x).abs() <= 1e-12 * x.abs(),
                        "{law:?} α = {alpha}: {g} vs {x}"
                    );
                }
            }
        }
        let off = frictional(F::None);
        assert_eq!(
            (off.pressure(0.62), off.pressure_derivative(0.62)),
            (0.0, 0.0)
        );
        assert_eq!(off.viscosity_total(0.62, 1.0), 0.0);
    }

    /// The derivative against a central difference of the pressure (h = 1e-7: the
    /// truncation error (h/x)² ~ 1e-10 for x = α − α_min ≥ 0.01, round-off 1e-16/h ~ 1e-9),
    /// on both sides of the Johnson–Jackson gap's floor.
    #[test]
    fn the_derivative_is_that_of_the_pressure() {
        for law in [
            FrictionalStress::Schaeffer,
            FrictionalStress::JohnsonJackson,
        ] {
            let f = frictional(law);
            for alpha in [0.51, 0.53, 0.56, 0.575, 0.59, 0.61, 0.65] {
                let h = 1e-7;
                let fd = (f.pressure(alpha + h) - f.pressure(alpha - h)) / (2.0 * h);
                let an = f.pressure_derivative(alpha);
                assert!(
                    (an - fd).abs() < 1e-6 * an.abs(),
                    "{law:?} at α = {alpha}: {an} vs {fd}"
                );
            }
        }
    }

    /// A resting bed (zero strain rate) has a finite viscosity, that of the floor.
    #[test]
    fn a_resting_bed_has_a_finite_viscosity() {
        let f = frictional(FrictionalStress::Schaeffer);
        let mu = f.viscosity_total(0.6, strain_invariant_2d(0.0, 0.0, 0.0, 0.0));
        let want = f.pressure(0.6) * f.angle.sin() / (2.0 * STRAIN_INVARIANT_FLOOR.sqrt());
        assert_eq!(mu, want);
    }
}
