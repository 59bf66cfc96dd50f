//! The independent values the closures' tests compare with: `validation/ktgf_values.in`,
//! written by `validation/ktgf_values.py` from MODEL.md Section 4 and the papers, not
//! from this code.

pub use crate::closures::conductivity::Conductivity as C;
pub use crate::closures::radial::RadialDistribution as R;
pub use crate::closures::viscosity::Viscosity as V;

/// The rows: radial law, viscosity, conductivity, α_s and [g0, p_s, μ_s, λ_s, k_Θ, γ_Θ]
/// at [`THETA`], [`E`], [`ALPHA_MAX`], [`RHO`], [`D`].
pub fn table() -> Vec<(R, V, C, f64, [f64; 6])> {
    include!("../../validation/ktgf_values.in").to_vec()
}
/// Θ, m²/s².
pub const THETA: f64 = 0.05;
/// The restitution coefficient.
pub const E: f64 = 0.9;
pub const ALPHA_MAX: f64 = 0.63;
/// ρ_s, kg/m³.
pub const RHO: f64 = 1500.0;
/// d, m.
pub const D: f64 = 100e-6;

/// 1e-12 relative: the Python and the Rust formulas differ only in the order of a few
/// roundings.
pub fn close(got: f64, want: f64) -> bool {
    (got - want).abs() <= 1e-12 * want.abs()
}
