//! Closures of the solids phase, a folder per kind and a file per law, each law's
//! equation and reference in its file's header; a case selects a law of each kind by
//! name. Each is pointwise so that it inlines into cell and parcel loops, and the same
//! closures serve the DDPM and the TFM.
//!
//! | kind | folder | laws |
//! |---|---|---|
//! | drag | [`drag`] | Wen–Yu (and its literal reading), Gidaspow, Syamlal–O'Brien, Schiller–Naumann, none |
//! | radial distribution g0 | [`radial`] | Lun et al., Carnahan–Starling, Lun–Savage, Syamlal–O'Brien, Ma–Ahmadi |
//! | granular pressure p_s | [`pressure`] | Lun et al. |
//! | shear and bulk viscosity μ_s, λ_s | [`viscosity`] | Gidaspow, Syamlal–Rogers–O'Brien; bulk: Lun et al. |
//! | conductivity k_Θ | [`conductivity`] | Gidaspow, Syamlal |
//! | dissipation γ_Θ | [`dissipation`] | Lun et al. |
//! | frictional stress | [`frictional`] | Schaeffer, Johnson–Jackson (off by default) |
//!
//! [`ktgf`] puts the granular kinds of one case together.

pub mod conductivity;
pub mod dissipation;
pub mod drag;
pub mod frictional;
pub mod ktgf;
pub mod pressure;
pub mod radial;
#[cfg(test)]
mod reference;
pub mod viscosity;
