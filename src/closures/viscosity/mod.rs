//! Solids viscosities per unit volume fraction (the convention of the Fluent theory
//! guide and MODEL.md Section 4: the stress carries α_s once, τ_s = α_s μ_s(∇u_s +
//! ∇u_sᵀ) + α_s(λ_s − ⅔μ_s)(∇·u_s)I). The shear viscosity is a collisional part shared
//! by both laws plus a kinetic part of each law; [`Viscosity`] selects the law by the
//! name a case gives. The bulk viscosity is Lun et al.'s ([`bulk_lun`]).

pub mod bulk_lun;
mod gidaspow;
mod syamlal_rogers_obrien;

use serde::Deserialize;
use std::f64::consts::PI;

/// The shear viscosity a case chooses (`ktgf.viscosity`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Viscosity {
    /// Gidaspow (1994), collisional + kinetic (MODEL.md Section 4).
    Gidaspow,
    /// Syamlal, Rogers & O'Brien (1993), Fluent's form: the collisional part of
    /// Gidaspow and μ_kin = α d ρ √(Θπ) / (6(3−e)) · [1 + ⅖(1+e)(3e−1) α g0].
    #[serde(rename = "syamlal-rogers-obrien")]
    SyamlalRogersOBrien,
}

impl Viscosity {
    /// Every law, for tests and listings.
    pub const ALL: [Viscosity; 2] = [Viscosity::Gidaspow, Viscosity::SyamlalRogersOBrien];

    /// μ_s / √Θ (Pa·s per √(m²/s²)): the collisional part
    /// μ_col = ⅘ α_s ρ_s d g0 (1+e) √(Θ/π) plus the law's kinetic part. Where
    /// α_s ≤ 0 Gidaspow's kinetic part (∝ 1/α_s) is left out.
    #[inline(always)]
    pub fn coefficient(self, alpha: f64, g0: f64, restitution: f64, rho: f64, d: f64) -> f64 {
        let col = 0.8 * alpha * rho * d * g0 * (1.0 + restitution) / PI.sqrt();
        let kin = match self {
            Viscosity::Gidaspow => {
                if alpha <= 0.0 {
                    return col;
                }
                gidaspow::kinetic_coefficient(alpha, g0, restitution, rho, d)
            }
            Viscosity::SyamlalRogersOBrien => {
                syamlal_rogers_obrien::kinetic_coefficient(alpha, g0, restitution, rho, d)
            }
        };
        col + kin
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closures::reference::*;

    /// Every shear law, and Lun et al.'s bulk viscosity, at the table's volume fractions.
    #[test]
    fn every_law_matches_independent_values() {
        let rows = table();
        for law in Viscosity::ALL {
            let mine: Vec<_> = rows.iter().filter(|r| r.1 == law).collect();
            assert!(mine.len() >= 3, "{law:?}");
            for (r, _, _, alpha, want) in mine {
                let g0 = r.g0(*alpha, ALPHA_MAX);
                let got = law.coefficient(*alpha, g0, E, RHO, D) * THETA.sqrt();
                assert!(
                    close(got, want[2]),
                    "{law:?} α = {alpha}: {got} vs {}",
                    want[2]
                );
            }
        }
        for (r, _, _, alpha, want) in &rows {
            let got =
                bulk_lun::coefficient(*alpha, r.g0(*alpha, ALPHA_MAX), E, RHO, D) * THETA.sqrt();
            assert!(
                close(got, want[3]),
                "λ_s at α = {alpha}: {got} vs {}",
                want[3]
            );
        }
    }
}
