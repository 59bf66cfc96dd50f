//! The granular conductivity k_Θ of the conduction ∇·(k_Θ∇Θ), kg/(m·s); [`Conductivity`]
//! selects the law by the name a case gives.

mod gidaspow;
mod syamlal;

use serde::Deserialize;

/// The conductivity a case chooses (`ktgf.conductivity`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Conductivity {
    /// Gidaspow (1994) (MODEL.md Section 4).
    Gidaspow,
    /// Syamlal, Rogers & O'Brien (1993), Fluent's form with η = (1+e)/2:
    /// k = 15 d ρ α √(Θπ) / (4(41−33η)) · [1 + 12/5 η²(4η−3) α g0 + 16/(15π)(41−33η) η α g0].
    Syamlal,
}

impl Conductivity {
    /// Every law, for tests and listings.
    pub const ALL: [Conductivity; 2] = [Conductivity::Gidaspow, Conductivity::Syamlal];

    /// k_Θ at √Θ = `sqrt_theta`.
    #[inline(always)]
    pub fn conductivity(
        self,
        alpha: f64,
        g0: f64,
        restitution: f64,
        rho: f64,
        d: f64,
        sqrt_theta: f64,
    ) -> f64 {
        match self {
            Conductivity::Gidaspow => {
                gidaspow::conductivity(alpha, g0, restitution, rho, d, sqrt_theta)
            }
            Conductivity::Syamlal => {
                syamlal::conductivity(alpha, g0, restitution, rho, d, sqrt_theta)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closures::reference::*;

    /// Every law at the table's volume fractions.
    #[test]
    fn every_law_matches_independent_values() {
        let rows = table();
        for law in Conductivity::ALL {
            let mine: Vec<_> = rows.iter().filter(|r| r.2 == law).collect();
            assert!(mine.len() >= 3, "{law:?}");
            for (r, _, _, alpha, want) in mine {
                let g0 = r.g0(*alpha, ALPHA_MAX);
                let got = law.conductivity(*alpha, g0, E, RHO, D, THETA.sqrt());
                assert!(
                    close(got, want[4]),
                    "{law:?} α = {alpha}: {got} vs {}",
                    want[4]
                );
            }
        }
    }
}
