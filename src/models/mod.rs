//! The models: the gas phase (shared), and later the DDPM and the TFM.

pub mod gas;
