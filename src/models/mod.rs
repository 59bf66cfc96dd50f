//! The models: the gas phase shared by all ([`gas`]), and the models a case runs
//! ([`gas_only`]; the DDPM and the TFM join here). A model advances its state by one
//! time step and reports its monitors; it knows nothing of files or terminals.

pub mod gas;
pub mod gas_only;

use gas::GasTimings;

/// A named scalar a model reports every monitor interval; the name carries the SI
/// unit (`superficial_velocity_m_s`).
#[derive(Debug, Clone, PartialEq)]
pub struct Monitor {
    pub name: &'static str,
    pub value: f64,
}

/// What one model step did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepReport {
    pub pressure_iterations: usize,
    pub momentum_iterations: usize,
    pub gas_timings: GasTimings,
}

/// Why a step failed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ModelError {
    #[error(transparent)]
    Gas(#[from] gas::GasError),
}

/// A model a [`crate::simulation::Simulation`] can run.
pub trait Model {
    /// Advances by `dt` seconds.
    fn step(&mut self, dt: f64) -> Result<StepReport, ModelError>;
    /// The monitors of the current state (always the same names, in the same order).
    fn monitors(&self) -> Vec<Monitor>;
}
