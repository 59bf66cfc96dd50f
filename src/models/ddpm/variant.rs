//! The DDPM variants of MODEL.md Section 2: how the parcels' granular temperature is
//! found and which part of the KTGF stress they feel.

use serde::Deserialize;

use crate::models::granular::{SolidsForce, ThetaModel};

/// The DDPM variants of MODEL.md Section 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KtgfVariant {
    /// Algebraic Θ per cell (3b), force −∇p_s only (the commercial default).
    AlgebraicPressure,
    /// Θ transported on the parcels (3a), force −∇p_s only.
    TransportPressure,
    /// Θ transported on the parcels, full ∇·τ_s force (the improved DDPM, default).
    TransportFull,
}

impl KtgfVariant {
    pub fn transported(self) -> bool {
        !matches!(self, KtgfVariant::AlgebraicPressure)
    }

    pub fn full_stress(self) -> bool {
        matches!(self, KtgfVariant::TransportFull)
    }

    /// The granular temperature the grid's closures use.
    pub fn theta_model(self) -> ThetaModel {
        if self.transported() {
            ThetaModel::Transported
        } else {
            ThetaModel::Algebraic
        }
    }

    /// The part of the stress the parcels feel.
    pub fn force(self) -> SolidsForce {
        if self.full_stress() {
            SolidsForce::FullStress
        } else {
            SolidsForce::PressureOnly
        }
    }
}
