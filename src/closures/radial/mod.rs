//! Radial distribution functions g0(α_s): the contact value of the pair distribution,
//! which carries the collisional parts of every KTGF closure and diverges at packing.
//! One file a law; [`RadialDistribution`] selects one by the name a case gives.
//!
//! Every law is evaluated at α_s capped by the caller (`ktgf.g0_alpha_cap`, a named
//! limiter counted where it acts): [`g0`] and [`dg0`] take that capped `a`.

mod carnahan_starling;
mod lun_et_al;
mod lun_savage;
mod ma_ahmadi;
mod syamlal_obrien;

use serde::Deserialize;

/// The radial distribution a case chooses (`ktgf.radial_distribution`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RadialDistribution {
    /// Lun et al. (1984), Fluent's "lun-et-al", OpenFOAM's "SinclairJackson":
    /// g0 = [1 − (α/α_max)^{1/3}]^{−1}.
    LunEtAl,
    /// Carnahan & Starling (1969): g0 = 1/(1−α) + 3α/(2(1−α)²) + α²/(2(1−α)³);
    /// diverges at α = 1, not at α_max.
    CarnahanStarling,
    /// Lun & Savage (1986): g0 = (1 − α/α_max)^{−2.5 α_max}.
    LunSavage,
    /// Syamlal, Rogers & O'Brien (1993, MFiX): g0 = 1/(1−α) + 3α/(2(1−α)²).
    #[serde(rename = "syamlal-obrien")]
    SyamlalOBrien,
    /// Ma & Ahmadi (1986): g0 = (1 + 2.5α + 4.5904α² + 4.515439α³) / [1 − (α/α_max)³]^0.67802.
    MaAhmadi,
}

impl RadialDistribution {
    /// Every law, for tests and listings.
    pub const ALL: [RadialDistribution; 5] = [
        RadialDistribution::LunEtAl,
        RadialDistribution::CarnahanStarling,
        RadialDistribution::LunSavage,
        RadialDistribution::SyamlalOBrien,
        RadialDistribution::MaAhmadi,
    ];

    /// g0 at the capped volume fraction `a`.
    #[inline(always)]
    pub fn g0(self, a: f64, alpha_max: f64) -> f64 {
        match self {
            RadialDistribution::LunEtAl => lun_et_al::g0(a, alpha_max),
            RadialDistribution::CarnahanStarling => carnahan_starling::g0(a),
            RadialDistribution::LunSavage => lun_savage::g0(a, alpha_max),
            RadialDistribution::SyamlalOBrien => syamlal_obrien::g0(a),
            RadialDistribution::MaAhmadi => ma_ahmadi::g0(a, alpha_max),
        }
    }

    /// dg0/dα at the capped `a`, given `g0` there (as [`RadialDistribution::g0`] gives it).
    #[inline(always)]
    pub fn dg0(self, a: f64, g0: f64, alpha_max: f64) -> f64 {
        match self {
            RadialDistribution::LunEtAl => lun_et_al::dg0(a, g0, alpha_max),
            RadialDistribution::CarnahanStarling => carnahan_starling::dg0(a),
            RadialDistribution::LunSavage => lun_savage::dg0(a, g0, alpha_max),
            RadialDistribution::SyamlalOBrien => syamlal_obrien::dg0(a),
            RadialDistribution::MaAhmadi => ma_ahmadi::dg0(a, alpha_max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closures::reference::*;

    /// Every law's g0 at three volume fractions (dilute, medium, near packing).
    #[test]
    fn every_law_matches_independent_values() {
        for law in RadialDistribution::ALL {
            let rows: Vec<_> = table().into_iter().filter(|r| r.0 == law).collect();
            assert_eq!(rows.len(), 3, "{law:?}");
            for (_, _, _, alpha, want) in rows {
                let got = law.g0(alpha, ALPHA_MAX);
                assert!(
                    close(got, want[0]),
                    "{law:?} α = {alpha}: {got} vs {}",
                    want[0]
                );
            }
        }
    }
}
