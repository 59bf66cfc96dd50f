//! The TOML schema of a case file: one struct a section, with the defaults of the
//! optional keys (`docs/CASE_FILES.md` documents each).

use serde::de::{DeserializeOwned, IntoDeserializer};
use serde::{Deserialize, Deserializer};

use crate::closures::drag::DragLaw;
use crate::closures::ktgf::{Conductivity, RadialDistribution, Viscosity};
use crate::models::ddpm::GasAlphaAt;
use crate::models::ddpm::KtgfVariant;
use crate::models::gas::{GasSettings, TimeScheme};
use crate::models::granular::ViscousStress;
use crate::operators::Convection;
use crate::parcels::shape::Deposition;

/// Deserialises a kebab-case name from a string (never from a table, so that no
/// stray keys can hide in it), with serde's "unknown variant, expected one of" error.
fn choice<'de, D: Deserializer<'de>, T: DeserializeOwned>(d: D) -> Result<T, D::Error> {
    let s = String::deserialize(d)?;
    T::deserialize(s.as_str().into_deserializer())
        .map_err(|e: serde::de::value::Error| serde::de::Error::custom(e))
}

fn default_choice<'de, D: Deserializer<'de>, T: DeserializeOwned>(d: D) -> Result<T, D::Error> {
    choice(d)
}

fn optional_choice<'de, D: Deserializer<'de>, T: DeserializeOwned>(
    d: D,
) -> Result<Option<T>, D::Error> {
    choice(d).map(Some)
}

// ----- The schema -------------------------------------------------------------------

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    pub case: CaseMeta,
    pub grid: GridSpec,
    pub boundaries: BoundarySpecs,
    #[serde(default)]
    pub physics: PhysicsSpec,
    #[serde(default)]
    pub gas: GasSpec,
    #[serde(default)]
    pub initial: InitialSpec,
    pub time: TimeSpec,
    #[serde(default)]
    pub solver: SolverSpec,
    #[serde(default)]
    pub output: OutputSpec,
    pub solids: Option<SolidsSpec>,
    pub ktgf: Option<KtgfSpec>,
}

/// Particle interactions by the kinetic theory of granular flow (model `ddpm`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KtgfSpec {
    #[serde(default = "default_variant", deserialize_with = "default_choice")]
    pub variant: KtgfVariant,
    /// Particle–particle restitution coefficient e.
    #[serde(default = "default_e")]
    pub restitution: f64,
    #[serde(default = "default_radial", deserialize_with = "default_choice")]
    pub radial_distribution: RadialDistribution,
    #[serde(
        default = "default_viscosity_closure",
        deserialize_with = "default_choice"
    )]
    pub viscosity: Viscosity,
    #[serde(default = "default_conductivity", deserialize_with = "default_choice")]
    pub conductivity: Conductivity,
    /// Keep −3K_gsΘ in the algebraic Θ (as the commercial code does).
    #[serde(default = "default_true")]
    pub algebraic_damping: bool,
    /// How the viscous part of the solids stress acts in the step (full stress only).
    #[serde(default, deserialize_with = "default_choice")]
    pub viscous_stress: ViscousStress,
    /// Limiter: Θ is clipped to this, m²/s².
    #[serde(default = "default_theta_max")]
    pub theta_max: f64,
    /// Limiter: g0 is evaluated at α_s ≤ this (default 0.99 α_max).
    pub g0_alpha_cap: Option<f64>,
    /// Initial granular temperature of every parcel, m²/s².
    #[serde(default = "default_initial_theta")]
    pub initial_theta: f64,
    /// Largest granular CFL number c Δt/Δx; the time step is halved to stay below it.
    #[serde(default = "default_granular_cfl")]
    pub granular_cfl: f64,
    pub hot_square: Option<HotSquareSpec>,
}

/// A square of high granular temperature patched in at the start (CASES.md A).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HotSquareSpec {
    /// Centre, m.
    pub center: [f64; 2],
    /// Side length, m.
    pub size: f64,
    /// Granular temperature inside, m²/s².
    pub theta: f64,
}

fn default_variant() -> KtgfVariant {
    KtgfVariant::TransportFull
}
fn default_e() -> f64 {
    0.9
}
fn default_radial() -> RadialDistribution {
    RadialDistribution::LunEtAl
}
fn default_viscosity_closure() -> Viscosity {
    Viscosity::Gidaspow
}
fn default_conductivity() -> Conductivity {
    Conductivity::Gidaspow
}
fn default_true() -> bool {
    true
}
fn default_theta_max() -> f64 {
    // The upper end of what is measured in risers (about 1 m²/s² for FCC, Gidaspow &
    // Huilin 1998). In nearly empty cells the KTGF's generation per particle grows as
    // 1/α_s and the transported Θ runs away without this limiter (see ARCHITECTURE.md).
    1.0
}
fn default_initial_theta() -> f64 {
    1e-4
}
fn default_granular_cfl() -> f64 {
    0.5
}

/// The solids of a DDPM case.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolidsSpec {
    /// ρ_p, kg/m³.
    #[serde(default = "default_solids_density")]
    pub density: f64,
    /// d, m.
    #[serde(default = "default_diameter")]
    pub diameter: f64,
    /// Initial, uniform solids volume fraction.
    #[serde(default)]
    pub volume_fraction: f64,
    /// Initial parcels per cell, on average.
    #[serde(default = "default_ppc")]
    pub parcels_per_cell: f64,
    /// Initial solids velocity, m/s.
    #[serde(default)]
    pub velocity: [f64; 2],
    #[serde(default = "default_alpha_max")]
    pub alpha_max: f64,
    #[serde(default = "default_restitution")]
    pub wall_restitution: f64,
    #[serde(default = "default_deposition", deserialize_with = "default_choice")]
    pub deposition: Deposition,
    /// N_min of the study's smoothing; 0 or 1 switches it off.
    #[serde(default = "default_n_min")]
    pub smoothing_min_parcels: i64,
    #[serde(default = "default_drag", deserialize_with = "default_choice")]
    pub drag: DragLaw,
    /// Steps between re-sorts of the parcels by cell.
    #[serde(default = "default_sort_interval")]
    pub sort_interval: i64,
    /// Which solids the gas step sees: of the start of the step or half a step ahead.
    #[serde(default = "default_gas_alpha_at", deserialize_with = "default_choice")]
    pub gas_alpha_at: GasAlphaAt,
}

fn default_solids_density() -> f64 {
    1500.0
}
fn default_diameter() -> f64 {
    100e-6
}
fn default_ppc() -> f64 {
    10.0
}
fn default_alpha_max() -> f64 {
    0.63
}
fn default_restitution() -> f64 {
    1.0
}
fn default_deposition() -> Deposition {
    Deposition::NearestCell
}
fn default_n_min() -> i64 {
    10
}
fn default_drag() -> DragLaw {
    DragLaw::WenYu
}
fn default_sort_interval() -> i64 {
    20
}
fn default_gas_alpha_at() -> GasAlphaAt {
    GasAlphaAt::StartOfStep
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SideName {
    Left,
    Right,
    Bottom,
    Top,
}

/// A patch of a side (`[[boundaries.patch]]`): its own condition for the gas over part
/// of the side and, optionally, solids entering there.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatchSpec {
    #[serde(deserialize_with = "choice")]
    pub side: SideName,
    /// Start and end along the side (x for bottom and top, y for left and right), m.
    pub start: f64,
    pub end: f64,
    /// The gas condition on the patch (default: the side's own).
    #[serde(rename = "type", default, deserialize_with = "optional_choice")]
    pub kind: Option<BoundaryKind>,
    /// Gas velocity of a velocity inlet, m/s.
    pub velocity: Option<[f64; 2]>,
    /// Pressure of a pressure outlet, Pa (gauge).
    pub pressure: Option<f64>,
    pub solids: Option<SolidsInflowSpec>,
}

/// The solids entering through a patch.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolidsInflowSpec {
    pub volume_fraction: f64,
    /// m/s, pointing into the domain.
    pub velocity: [f64; 2],
    /// Granular temperature of the incoming solids, m²/s².
    #[serde(default)]
    pub theta: f64,
    #[serde(default = "default_ppc")]
    pub parcels_per_cell: f64,
    /// Tag of the incoming solids (default: the patch's position in the list, from 1).
    pub tag: Option<u32>,
}

/// The model a case runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// The gas phase alone (α_g = 1).
    Gas,
    /// The dense discrete phase model: gas and Lagrangian parcels.
    Ddpm,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseMeta {
    pub name: String,
    #[serde(default)]
    pub description: String,
    #[serde(deserialize_with = "choice")]
    pub model: ModelKind,
    /// Seed of every random stream of the run.
    #[serde(default)]
    pub seed: u64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// Domain width and height, m.
    pub lx: f64,
    pub ly: f64,
    /// Cell counts; or `cell_size` (m) for square cells that must fit the domain.
    pub nx: Option<i64>,
    pub ny: Option<i64>,
    pub cell_size: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundaryKind {
    Periodic,
    NoSlipWall,
    FreeSlipWall,
    VelocityInlet,
    PressureOutlet,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundarySpec {
    #[serde(rename = "type", deserialize_with = "choice")]
    pub kind: BoundaryKind,
    /// Gas velocity of a velocity inlet, m/s.
    pub velocity: Option<[f64; 2]>,
    /// Pressure of a pressure outlet, Pa (gauge).
    pub pressure: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundarySpecs {
    pub left: BoundarySpec,
    pub right: BoundarySpec,
    pub bottom: BoundarySpec,
    pub top: BoundarySpec,
    #[serde(default)]
    pub patch: Vec<PatchSpec>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSpec {
    /// m/s².
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 2],
}

fn default_gravity() -> [f64; 2] {
    [0.0, -9.81]
}

impl Default for PhysicsSpec {
    fn default() -> Self {
        PhysicsSpec {
            gravity: default_gravity(),
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GasSpec {
    /// kg/m³.
    #[serde(default = "default_density")]
    pub density: f64,
    /// Pa·s.
    #[serde(default = "default_viscosity")]
    pub viscosity: f64,
    #[serde(default = "default_convection", deserialize_with = "default_choice")]
    pub convection: Convection,
    /// Hold ⟨α_g v_g⟩ at this value (m/s) with the mean pressure gradient.
    pub superficial_velocity: Option<f64>,
    /// Or a fixed mean pressure gradient (Pa/m, pushing the gas upward).
    pub mean_pressure_gradient: Option<f64>,
}

fn default_density() -> f64 {
    1.225
}
fn default_viscosity() -> f64 {
    1.7894e-5
}
fn default_convection() -> Convection {
    Convection::BoundedQuick
}

impl Default for GasSpec {
    fn default() -> Self {
        GasSpec {
            density: default_density(),
            viscosity: default_viscosity(),
            convection: default_convection(),
            superficial_velocity: None,
            mean_pressure_gradient: None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InitialVelocity {
    /// `velocity` everywhere (and the superficial velocity, if one is held, in y).
    Uniform,
    /// u = U sin(2πx/lx) cos(2πy/ly), v = −U (ly/lx) cos(2πx/lx) sin(2πy/ly).
    TaylorGreen,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    #[serde(default = "default_initial", deserialize_with = "default_choice")]
    pub gas: InitialVelocity,
    /// m/s: the uniform velocity (default: at rest, or [0, U] when a superficial
    /// velocity U is held), or [U, 0] for the Taylor–Green amplitude U.
    pub velocity: Option<[f64; 2]>,
}

fn default_initial() -> InitialVelocity {
    InitialVelocity::Uniform
}

impl Default for InitialSpec {
    fn default() -> Self {
        InitialSpec {
            gas: default_initial(),
            velocity: None,
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Time step, s.
    pub dt: f64,
    /// Simulated end time, s.
    pub end: f64,
    #[serde(default = "default_scheme", deserialize_with = "default_choice")]
    pub scheme: TimeScheme,
}

fn default_scheme() -> TimeScheme {
    TimeScheme::SecondOrder
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    #[serde(default = "default_momentum_tol")]
    pub momentum_tolerance: f64,
    #[serde(default = "default_pressure_tol")]
    pub pressure_tolerance: f64,
    #[serde(default = "default_max_iter")]
    pub max_iterations: i64,
}

fn default_momentum_tol() -> f64 {
    GasSettings::default().momentum_tolerance
}
fn default_pressure_tol() -> f64 {
    GasSettings::default().pressure_tolerance
}
fn default_max_iter() -> i64 {
    GasSettings::default().max_iterations as i64
}

impl Default for SolverSpec {
    fn default() -> Self {
        SolverSpec {
            momentum_tolerance: default_momentum_tol(),
            pressure_tolerance: default_pressure_tol(),
            max_iterations: default_max_iter(),
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Simulated time between rows of `monitors.csv`, s.
    #[serde(default = "default_monitor_interval")]
    pub monitor_interval: f64,
    /// Start of the time averages, s (default: detected, MSER on the solids flux).
    pub statistics_start: Option<f64>,
    /// Simulated time between VTK fields and PNG pictures, s (default: at the end only).
    pub fields_interval: Option<f64>,
    /// Every how many parcels go into the parcel files (0: none).
    #[serde(default = "default_parcels_every")]
    pub parcels_every: i64,
    /// Simulated time between checkpoints, s (default: at the end, and on Ctrl-C).
    pub checkpoint_interval: Option<f64>,
}

fn default_parcels_every() -> i64 {
    1
}

fn default_monitor_interval() -> f64 {
    0.01
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            monitor_interval: default_monitor_interval(),
            statistics_start: None,
            fields_interval: None,
            parcels_every: default_parcels_every(),
            checkpoint_interval: None,
        }
    }
}

// ----- The resolved case --------------------------------------------------------------
