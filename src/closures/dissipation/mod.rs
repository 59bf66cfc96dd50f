//! The collisional dissipation of granular energy γ_Θ. One law, Lun et al.'s, which
//! MODEL.md Section 4 prescribes.

pub mod lun;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closures::reference::*;

    /// Lun et al.'s γ_Θ at every row of the table.
    #[test]
    fn lun_matches_independent_values() {
        for (r, _, _, alpha, want) in table() {
            let got = lun::coefficient(alpha, r.g0(alpha, ALPHA_MAX), E, RHO, D) * THETA.powf(1.5);
            assert!(close(got, want[5]), "α = {alpha}: {got} vs {}", want[5]);
        }
    }
}
