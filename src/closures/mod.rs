//! Closures of the solids phase, one module per kind, each pointwise so that it
//! inlines into cell and parcel loops. The same closures serve the DDPM and the TFM.

pub mod drag;
pub mod ktgf;
