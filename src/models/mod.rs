//! The models: the gas phase shared by all ([`gas`]), and the models a case runs
//! ([`gas_only`], [`ddpm`]; the TFM joins here). A model advances its state by one
//! time step and reports its monitors; it knows nothing of files or terminals.

pub mod ddpm;
pub mod gas;
pub mod gas_only;
pub mod granular;
pub mod stages;

use crate::fields::state::{StateError, StateReader, StateWriter};
use stages::StageTimes;

/// A named scalar a model reports every monitor interval; the name carries the SI
/// unit (`superficial_velocity_m_s`).
#[derive(Debug, Clone, PartialEq)]
pub struct Monitor {
    pub name: &'static str,
    pub value: f64,
    /// A counter from the start of the run (one of [`CUMULATIVE_MONITORS`]): what it
    /// says about a stretch of the run is its growth, not its mean.
    pub cumulative: bool,
}

impl Monitor {
    /// A monitor of the state: its time average is a measure of the flow.
    pub fn value(name: &'static str, value: f64) -> Self {
        Monitor {
            name,
            value,
            cumulative: false,
        }
    }

    /// A counter from the start of the run; its name must be in
    /// [`CUMULATIVE_MONITORS`] (which reads the counters of a run's `monitors.csv` by
    /// name), as the models' tests check.
    pub fn count(name: &'static str, value: f64) -> Self {
        Monitor {
            name,
            value,
            cumulative: true,
        }
    }
}

/// Grid rows a task of the models' row-parallel loops takes at least (a row is little
/// work: one row of cells, or a few chunks' buffers of one row, as in the reductions of
/// the parcel passes).
pub(crate) const ROWS_MIN: usize = 8;

/// The monitors that count from the start of a run (limiter actions, steps taken at a
/// reduced Δt, solids mass removed at outlets). Their time average means nothing; what
/// they say about a stretch of the run is how much they grew in it
/// ([`crate::simulation::statistics::growth`]).
pub const CUMULATIVE_MONITORS: &[&str] = &[
    "solids_mass_out_kg_m",
    "alpha_cap_count",
    "drag_alpha_floor_count",
    "g0_cap_count",
    "theta_clip_count",
    "dt_reduced_steps",
];

/// Whether the monitor `name` is one of the [`CUMULATIVE_MONITORS`].
pub fn is_cumulative(name: &str) -> bool {
    CUMULATIVE_MONITORS.contains(&name)
}

/// A cell-centred field written to the output files.
#[derive(Debug, Clone, PartialEq)]
pub enum OutputField {
    Scalar(&'static str, Vec<f64>),
    Vector(&'static str, Vec<[f64; 2]>),
}

/// A set of points written to the output files (a particle model's parcels), every
/// array one entry a point.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointOutput {
    pub positions: Vec<[f64; 2]>,
    /// Named vectors (the first is the default vector of a viewer).
    pub vectors: Vec<(&'static str, Vec<[f64; 2]>)>,
    /// Named scalars (the first is the default scalar).
    pub scalars: Vec<(&'static str, Vec<f64>)>,
    pub integers: Vec<(&'static str, Vec<i64>)>,
}

/// What one model step did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepReport {
    pub pressure_iterations: usize,
    pub momentum_iterations: usize,
    /// The wall time of the step's stages, named by the model ([`stages`]).
    pub times: StageTimes,
    /// Parcels advanced in this step.
    pub parcels: usize,
}

/// Why a step failed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ModelError {
    #[error(transparent)]
    Gas(#[from] gas::GasError),
    #[error("the velocity of parcel {id} at ({x:.6}, {y:.6}) m became non-finite")]
    NonFiniteParcel { id: u64, x: f64, y: f64 },
}

/// A model a [`crate::simulation::Simulation`] can run.
pub trait Model: Send {
    /// Advances by `dt` seconds.
    fn step(&mut self, dt: f64) -> Result<StepReport, ModelError>;
    /// The monitors of the current state (always the same names, in the same order).
    fn monitors(&self) -> Vec<Monitor>;
    /// The gas phase.
    fn gas(&self) -> &gas::GasSolver;
    /// The largest stable time step of the current state, if the model limits it.
    fn max_dt(&self) -> Option<f64> {
        None
    }
    /// Told that the coming step was shortened to [`Model::max_dt`] (for the counts).
    fn note_reduced_step(&mut self) {}
    /// The cell fields for the output files.
    fn output_fields(&self) -> Vec<OutputField> {
        gas_only::gas_output_fields(self.gas())
    }
    /// Every `every`-th of the model's points with their data, for models that have
    /// points (the DDPM's parcels).
    fn output_points(&self, every: usize) -> Option<PointOutput> {
        let _ = every;
        None
    }
    /// Writes the state the next steps depend on (checkpoints).
    fn save_state(&self, w: &mut StateWriter);
    /// Restores it; the continuation is bitwise that of the run that wrote it.
    fn load_state(&mut self, r: &mut StateReader) -> Result<(), StateError>;
}

impl<M: Model + ?Sized> Model for Box<M> {
    fn step(&mut self, dt: f64) -> Result<StepReport, ModelError> {
        (**self).step(dt)
    }
    fn monitors(&self) -> Vec<Monitor> {
        (**self).monitors()
    }
    fn gas(&self) -> &gas::GasSolver {
        (**self).gas()
    }
    fn max_dt(&self) -> Option<f64> {
        (**self).max_dt()
    }
    fn note_reduced_step(&mut self) {
        (**self).note_reduced_step()
    }
    fn output_fields(&self) -> Vec<OutputField> {
        (**self).output_fields()
    }
    fn output_points(&self, every: usize) -> Option<PointOutput> {
        (**self).output_points(every)
    }
    fn save_state(&self, w: &mut StateWriter) {
        (**self).save_state(w)
    }
    fn load_state(&mut self, r: &mut StateReader) -> Result<(), StateError> {
        (**self).load_state(r)
    }
}
