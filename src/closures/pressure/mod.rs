//! The granular (solids) pressure p_s(α_s, Θ). One law, Lun et al.'s, which MODEL.md
//! Section 4 prescribes; the frictional pressure near packing is a kind of its own
//! ([`super::frictional`]).

pub mod lun;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closures::reference::*;

    /// Lun et al.'s p_s at every row of the table.
    #[test]
    fn lun_matches_independent_values() {
        for (r, _, _, alpha, want) in table() {
            let got = lun::coefficient(alpha, r.g0(alpha, ALPHA_MAX), E, RHO) * THETA;
            assert!(close(got, want[1]), "α = {alpha}: {got} vs {}", want[1]);
        }
    }
}
