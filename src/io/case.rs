//! Case files: the TOML schema, its validation, and the resolved [`Case`].
//!
//! Every key is documented in `docs/CASE_FILES.md`. A case file is refused before
//! anything runs when it has an unknown key, a value of the wrong type or a
//! non-physical value; the error names the file, the line and the key
//! ([`CaseError`]). Built-in cases are embedded in the binary ([`builtin`]).

use std::fmt;
use std::path::Path;

use serde::de::{DeserializeOwned, IntoDeserializer};
use serde::{Deserialize, Deserializer};

use crate::boundary::{Boundaries, Boundary, Side};
use crate::closures::drag::DragLaw;
use crate::closures::ktgf::{Conductivity, Ktgf, RadialDistribution, Viscosity};
use crate::grid::Grid;
use crate::models::ddpm::{GasAlphaAt, InjectionPatch, SolidsSettings};
use crate::models::gas::{GasSettings, MeanPressureGradient, TimeScheme};
use crate::models::ktgf_fields::{KtgfSettings, KtgfVariant, ViscousStress};
use crate::operators::Convection;
use crate::parcels::shape::Deposition;

/// A refused case file: where, which key, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseError {
    pub file: String,
    /// 1-based line and column, when the position is known.
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// Dotted key path, e.g. `grid.nx`.
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for CaseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(col) = self.column {
                write!(f, ":{col}")?;
            }
        }
        write!(f, ": ")?;
        if let Some(key) = &self.key {
            write!(f, "key `{key}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for CaseError {}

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
    #[serde(default)]
    pub injection: Vec<InjectionSpec>,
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

/// A patch of a side through which parcels enter.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InjectionSpec {
    #[serde(deserialize_with = "choice")]
    pub side: SideName,
    /// Start and end along the side (x for bottom and top, y for left and right), m.
    pub start: f64,
    pub end: f64,
    pub volume_fraction: f64,
    /// m/s, pointing into the domain.
    pub velocity: [f64; 2],
    #[serde(default = "default_ppc")]
    pub parcels_per_cell: f64,
    /// Tag of the injected parcels (default: the patch's position in the list, from 1).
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

/// The validated solids of a DDPM case.
#[derive(Debug, Clone)]
pub struct Solids {
    pub settings: SolidsSettings,
    pub volume_fraction: f64,
    pub parcels_per_cell: f64,
    pub velocity: [f64; 2],
    pub injection: Vec<InjectionPatch>,
}

/// The validated KTGF of a case.
#[derive(Debug, Clone)]
pub struct KtgfCase {
    pub settings: KtgfSettings,
    pub initial_theta: f64,
    pub granular_cfl: f64,
    /// (centre, size, Θ) of the initial hot square.
    pub hot_square: Option<([f64; 2], f64, f64)>,
}

/// A validated case, ready to run.
#[derive(Debug, Clone)]
pub struct Case {
    pub name: String,
    pub description: String,
    pub model: ModelKind,
    pub seed: u64,
    pub grid: Grid,
    pub boundaries: Boundaries,
    pub gas: GasSettings,
    pub initial: InitialSpec,
    pub dt: f64,
    pub end: f64,
    pub monitor_interval: f64,
    /// Start of the time averages, s (`None`: detected).
    pub statistics_start: Option<f64>,
    /// Simulated time between field outputs (`None`: at the end only).
    pub fields_interval: Option<f64>,
    /// Every how many parcels go into the parcel files (0: none).
    pub parcels_every: usize,
    /// Simulated time between checkpoints (`None`: at the end and on Ctrl-C only).
    pub checkpoint_interval: Option<f64>,
    /// The solids of a DDPM case.
    pub solids: Option<Solids>,
    /// The KTGF of a DDPM case (none: drag only).
    pub ktgf: Option<KtgfCase>,
    /// The case file text the case was read from (after `--set` overrides).
    pub source: String,
}

impl Case {
    /// Reads and validates a case file, applying `key=value` overrides first.
    pub fn from_file(path: &Path, overrides: &[String]) -> Result<Case, CaseError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| CaseError {
            file: file.clone(),
            line: None,
            column: None,
            key: None,
            message: format!("cannot read the case file: {e}"),
        })?;
        Case::from_str(&text, &file, overrides)
    }

    /// Parses and validates case text; `file` names it in errors.
    pub fn from_str(text: &str, file: &str, overrides: &[String]) -> Result<Case, CaseError> {
        let text = apply_overrides(text, file, overrides)?;
        let err_at =
            |span: Option<std::ops::Range<usize>>, key: Option<String>, message: String| {
                let (line, column) = span.map(|s| line_col(&text, s.start)).unzip();
                CaseError {
                    file: file.to_string(),
                    line,
                    column,
                    key,
                    message,
                }
            };
        let doc = toml_edit::Document::parse(text.as_str())
            .map_err(|e| err_at(e.span(), None, e.message().to_string()))?;
        let raw: CaseFile = toml::from_str(&text).map_err(|e| {
            let key = e.span().and_then(|s| key_path_at(doc.as_table(), s.start));
            err_at(e.span(), key, e.message().trim().to_string())
        })?;
        validate(raw, &text).map_err(|(key, message)| {
            let span = span_of(doc.as_table(), &key);
            let mut message = message;
            if overrides
                .iter()
                .any(|o| o.split('=').next().map(str::trim) == Some(key.as_str()))
            {
                message.push_str(" (as set on the command line)");
            }
            err_at(span, Some(key), message)
        })
    }
}

/// A validation failure: the dotted key and the message.
type Invalid = (String, String);

fn bad<T>(key: &str, msg: String) -> Result<T, Invalid> {
    Err((key.to_string(), msg))
}

fn validate(raw: CaseFile, text: &str) -> Result<Case, Invalid> {
    let positive = |key: &str, v: f64, unit: &str| -> Result<(), Invalid> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            bad(key, format!("must be a positive number of {unit}, got {v}"))
        }
    };
    let finite = |key: &str, v: f64| -> Result<(), Invalid> {
        if v.is_finite() {
            Ok(())
        } else {
            bad(key, format!("must be finite, got {v}"))
        }
    };
    if raw.case.name.trim().is_empty() {
        return bad("case.name", "must not be empty".into());
    }
    if !raw
        .case
        .name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
    {
        return bad(
            "case.name",
            format!(
                "`{}` may hold only letters, digits, '-', '_' and '.' (it names the output folder)",
                raw.case.name
            ),
        );
    }

    // Grid.
    let gs = &raw.grid;
    positive("grid.lx", gs.lx, "metres")?;
    positive("grid.ly", gs.ly, "metres")?;
    let count = |key: &str, n: Option<i64>, length: f64| -> Result<usize, Invalid> {
        match (n, gs.cell_size) {
            (Some(_), Some(_)) => bad(
                key,
                "give either grid.nx and grid.ny or grid.cell_size, not both".into(),
            ),
            (Some(n), None) => {
                if n < 2 {
                    bad(key, format!("must be at least 2 cells, got {n}"))
                } else if n > 100_000 {
                    bad(
                        key,
                        format!("{n} cells is more than this 2D grid supports (100000)"),
                    )
                } else {
                    Ok(n as usize)
                }
            }
            (None, Some(h)) => {
                positive("grid.cell_size", h, "metres")?;
                let cells = length / h;
                let n = cells.round();
                if (cells - n).abs() > 1e-6 * cells.max(1.0) {
                    bad(
                        "grid.cell_size",
                        format!(
                            "a domain of {length} m is not a whole number of {h} m cells ({cells:.4}); adjust the domain or give nx and ny"
                        ),
                    )
                } else if n < 2.0 {
                    bad(
                        "grid.cell_size",
                        format!("{h} m cells give fewer than 2 cells across {length} m"),
                    )
                } else {
                    Ok(n as usize)
                }
            }
            (None, None) => bad(key, "is missing (or give grid.cell_size)".into()),
        }
    };
    let nx = count("grid.nx", gs.nx, gs.lx)?;
    let ny = count("grid.ny", gs.ny, gs.ly)?;
    let grid = Grid::new(nx, ny, gs.lx, gs.ly);

    // Boundaries.
    let b = &raw.boundaries;
    let mut sides = [Boundary::Periodic; 4];
    for (k, (side, spec)) in [
        (Side::Left, &b.left),
        (Side::Right, &b.right),
        (Side::Bottom, &b.bottom),
        (Side::Top, &b.top),
    ]
    .into_iter()
    .enumerate()
    {
        let key = |sub: &str| format!("boundaries.{}{}", side.name(), sub);
        let kind_name = match spec.kind {
            BoundaryKind::Periodic => "periodic",
            BoundaryKind::NoSlipWall => "no-slip-wall",
            BoundaryKind::FreeSlipWall => "free-slip-wall",
            BoundaryKind::VelocityInlet => "velocity-inlet",
            BoundaryKind::PressureOutlet => "pressure-outlet",
        };
        if spec.velocity.is_some() && spec.kind != BoundaryKind::VelocityInlet {
            return bad(
                &key(".velocity"),
                format!("only a velocity-inlet takes a velocity (this side is {kind_name})"),
            );
        }
        if spec.pressure.is_some() && spec.kind != BoundaryKind::PressureOutlet {
            return bad(
                &key(".pressure"),
                format!("only a pressure-outlet takes a pressure (this side is {kind_name})"),
            );
        }
        sides[k] = match spec.kind {
            BoundaryKind::Periodic => Boundary::Periodic,
            BoundaryKind::NoSlipWall => Boundary::NoSlipWall,
            BoundaryKind::FreeSlipWall => Boundary::FreeSlipWall,
            BoundaryKind::VelocityInlet => {
                let Some(v) = spec.velocity else {
                    return bad(
                        &key(""),
                        "a velocity-inlet needs `velocity = [u, v]` (m/s)".into(),
                    );
                };
                finite(&key(".velocity"), v[0])?;
                finite(&key(".velocity"), v[1])?;
                Boundary::VelocityInlet { velocity: v }
            }
            BoundaryKind::PressureOutlet => {
                let p = spec.pressure.unwrap_or(0.0);
                finite(&key(".pressure"), p)?;
                Boundary::PressureOutlet { pressure: p }
            }
        };
    }
    let boundaries = Boundaries {
        left: sides[0],
        right: sides[1],
        bottom: sides[2],
        top: sides[3],
    };
    if let Err(side) = boundaries.check_pairing() {
        let other = match side {
            Side::Left => "right",
            Side::Right => "left",
            Side::Bottom => "top",
            Side::Top => "bottom",
        };
        return bad(
            &format!("boundaries.{}", side.name()),
            format!("must be periodic because boundaries.{other} is"),
        );
    }
    let has_inlet = Side::ALL
        .iter()
        .any(|&s| matches!(boundaries.side(s), Boundary::VelocityInlet { .. }));
    if has_inlet && !boundaries.fixes_pressure() {
        return bad(
            "boundaries",
            "a velocity inlet needs a pressure outlet for the gas to leave by".into(),
        );
    }

    // Physics and gas.
    finite("physics.gravity", raw.physics.gravity[0])?;
    finite("physics.gravity", raw.physics.gravity[1])?;
    let g = &raw.gas;
    positive("gas.density", g.density, "kg/m³")?;
    positive("gas.viscosity", g.viscosity, "Pa·s")?;
    let mean = match (g.superficial_velocity, g.mean_pressure_gradient) {
        (Some(_), Some(_)) => {
            return bad(
                "gas.mean_pressure_gradient",
                "give either gas.superficial_velocity or gas.mean_pressure_gradient, not both"
                    .into(),
            );
        }
        (Some(u), None) => {
            finite("gas.superficial_velocity", u)?;
            MeanPressureGradient::SuperficialVelocity(u)
        }
        (None, Some(gm)) => {
            finite("gas.mean_pressure_gradient", gm)?;
            MeanPressureGradient::Fixed(gm)
        }
        (None, None) => MeanPressureGradient::Off,
    };
    if mean != MeanPressureGradient::Off && !boundaries.periodic_y() {
        let key = if g.superficial_velocity.is_some() {
            "gas.superficial_velocity"
        } else {
            "gas.mean_pressure_gradient"
        };
        return bad(
            key,
            "a mean pressure gradient needs a domain periodic in y (bottom and top periodic)"
                .into(),
        );
    }

    // Time, solver, output.
    let t = &raw.time;
    positive("time.dt", t.dt, "seconds")?;
    positive("time.end", t.end, "seconds")?;
    if t.end < t.dt {
        return bad(
            "time.end",
            format!("{} s is shorter than one time step ({} s)", t.end, t.dt),
        );
    }
    if t.end / t.dt > 1e9 {
        return bad(
            "time.end",
            format!(
                "{:.3e} steps are more than a run may take (1e9)",
                t.end / t.dt
            ),
        );
    }
    let s = &raw.solver;
    for (key, v) in [
        ("solver.momentum_tolerance", s.momentum_tolerance),
        ("solver.pressure_tolerance", s.pressure_tolerance),
    ] {
        if !(v > 0.0 && v < 1.0) {
            return bad(key, format!("must lie in (0, 1), got {v}"));
        }
    }
    if s.max_iterations < 1 {
        return bad(
            "solver.max_iterations",
            format!("must be at least 1, got {}", s.max_iterations),
        );
    }
    positive(
        "output.monitor_interval",
        raw.output.monitor_interval,
        "seconds",
    )?;
    if let Some(t0) = raw.output.statistics_start
        && !(t0 >= 0.0 && t0 < t.end)
    {
        return bad(
            "output.statistics_start",
            format!("must lie in [0, time.end = {}) s, got {t0}", t.end),
        );
    }
    if let Some(dt_out) = raw.output.fields_interval {
        positive("output.fields_interval", dt_out, "seconds")?;
    }
    if let Some(dt_ck) = raw.output.checkpoint_interval {
        positive("output.checkpoint_interval", dt_ck, "seconds")?;
    }
    if raw.output.parcels_every < 0 {
        return bad(
            "output.parcels_every",
            format!(
                "must be 0 (no parcel files) or more, got {}",
                raw.output.parcels_every
            ),
        );
    }
    if let Some(v) = raw.initial.velocity {
        finite("initial.velocity", v[0])?;
        finite("initial.velocity", v[1])?;
    }
    if raw.initial.gas == InitialVelocity::TaylorGreen
        && !(boundaries.periodic_x() && boundaries.periodic_y())
    {
        return bad(
            "initial.gas",
            "the taylor-green initial field needs a fully periodic domain".into(),
        );
    }

    let solids = match (raw.case.model, &raw.solids) {
        (ModelKind::Gas, Some(_)) => {
            return bad(
                "solids",
                "the gas model has no solids; use model = \"ddpm\"".into(),
            );
        }
        (ModelKind::Gas, None) => None,
        (ModelKind::Ddpm, None) => {
            return bad(
                "case.model",
                "the ddpm model needs a [solids] section".into(),
            );
        }
        (ModelKind::Ddpm, Some(sp)) => Some(validate_solids(sp, &grid, &boundaries)?),
    };

    let ktgf = match (&raw.ktgf, &solids) {
        (None, _) => None,
        (Some(_), None) => {
            return bad(
                "ktgf",
                "the KTGF acts on solids; it needs model = \"ddpm\" and [solids]".into(),
            );
        }
        (Some(k), Some(s)) => Some(validate_ktgf(k, s, &grid)?),
    };

    let gas = GasSettings {
        density: g.density,
        viscosity: g.viscosity,
        gravity: raw.physics.gravity,
        convection: g.convection,
        time_scheme: t.scheme,
        mean_pressure_gradient: mean,
        momentum_tolerance: s.momentum_tolerance,
        pressure_tolerance: s.pressure_tolerance,
        max_iterations: s.max_iterations as usize,
    };
    Ok(Case {
        name: raw.case.name,
        description: raw.case.description,
        model: raw.case.model,
        seed: raw.case.seed,
        grid,
        boundaries,
        gas,
        initial: raw.initial,
        dt: t.dt,
        end: t.end,
        monitor_interval: raw.output.monitor_interval,
        statistics_start: raw.output.statistics_start,
        fields_interval: raw.output.fields_interval,
        parcels_every: raw.output.parcels_every.max(0) as usize,
        checkpoint_interval: raw.output.checkpoint_interval,
        ktgf,
        solids,
        source: text.to_string(),
    })
}

fn validate_ktgf(k: &KtgfSpec, s: &Solids, grid: &Grid) -> Result<KtgfCase, Invalid> {
    if !(k.restitution > 0.0 && k.restitution <= 1.0) {
        return bad(
            "ktgf.restitution",
            format!("must lie in (0, 1], got {}", k.restitution),
        );
    }
    if k.viscous_stress == ViscousStress::Implicit && !k.variant.full_stress() {
        return bad(
            "ktgf.viscous_stress",
            "\"implicit\" needs the full solids stress of variant \"transport-full\": the \
             pressure-only variants have no viscous stress"
                .to_string(),
        );
    }
    if !(k.theta_max.is_finite() && k.theta_max > 0.0) {
        return bad(
            "ktgf.theta_max",
            format!("must be a positive number of m²/s², got {}", k.theta_max),
        );
    }
    let amax = s.settings.alpha_max;
    let cap = k.g0_alpha_cap.unwrap_or(0.99 * amax);
    if !(cap > 0.0 && cap < amax) {
        return bad(
            "ktgf.g0_alpha_cap",
            format!("must lie in (0, alpha_max = {amax}), got {cap}"),
        );
    }
    if !(k.initial_theta.is_finite() && k.initial_theta >= 0.0) {
        return bad(
            "ktgf.initial_theta",
            format!(
                "must be 0 or a positive number of m²/s², got {}",
                k.initial_theta
            ),
        );
    }
    if !(k.granular_cfl > 0.0 && k.granular_cfl <= 1.0) {
        return bad(
            "ktgf.granular_cfl",
            format!("must lie in (0, 1], got {}", k.granular_cfl),
        );
    }
    let hot_square = match &k.hot_square {
        None => None,
        Some(h) => {
            let inside = h.size > 0.0
                && h.center[0] - 0.5 * h.size >= 0.0
                && h.center[0] + 0.5 * h.size <= grid.lx()
                && h.center[1] - 0.5 * h.size >= 0.0
                && h.center[1] + 0.5 * h.size <= grid.ly();
            if !inside {
                return bad(
                    "ktgf.hot_square.center",
                    format!(
                        "the square of side {} m at {:?} m must lie inside the domain",
                        h.size, h.center
                    ),
                );
            }
            if !(h.theta.is_finite() && h.theta >= 0.0) {
                return bad(
                    "ktgf.hot_square.theta",
                    format!("must be 0 or a positive number of m²/s², got {}", h.theta),
                );
            }
            Some((h.center, h.size, h.theta))
        }
    };
    let closures = Ktgf {
        restitution: k.restitution,
        alpha_max: amax,
        g0_alpha_cap: cap,
        radial: k.radial_distribution,
        viscosity: k.viscosity,
        conductivity: k.conductivity,
        rho: s.settings.density,
        d: s.settings.diameter,
    };
    Ok(KtgfCase {
        settings: KtgfSettings {
            variant: k.variant,
            closures,
            algebraic_damping: k.algebraic_damping,
            theta_max: k.theta_max,
            viscous_stress: k.viscous_stress,
        },
        initial_theta: k.initial_theta,
        granular_cfl: k.granular_cfl,
        hot_square,
    })
}

fn validate_solids(
    sp: &SolidsSpec,
    grid: &Grid,
    boundaries: &Boundaries,
) -> Result<Solids, Invalid> {
    let positive = |key: &str, v: f64, unit: &str| -> Result<(), Invalid> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            bad(key, format!("must be a positive number of {unit}, got {v}"))
        }
    };
    positive("solids.density", sp.density, "kg/m³")?;
    positive("solids.diameter", sp.diameter, "metres")?;
    if sp.diameter >= grid.dx.min(grid.dy) {
        return bad(
            "solids.diameter",
            format!(
                "{} m particles do not fit in {:.4e} m cells",
                sp.diameter,
                grid.dx.min(grid.dy)
            ),
        );
    }
    if !(sp.alpha_max > 0.0 && sp.alpha_max < 1.0) {
        return bad(
            "solids.alpha_max",
            format!("must lie in (0, 1), got {}", sp.alpha_max),
        );
    }
    if !(sp.volume_fraction >= 0.0 && sp.volume_fraction < sp.alpha_max) {
        return bad(
            "solids.volume_fraction",
            format!(
                "must lie in [0, alpha_max = {}), got {}",
                sp.alpha_max, sp.volume_fraction
            ),
        );
    }
    if sp.volume_fraction > 0.0 && !(sp.parcels_per_cell.is_finite() && sp.parcels_per_cell > 0.0) {
        return bad(
            "solids.parcels_per_cell",
            format!("must be a positive number, got {}", sp.parcels_per_cell),
        );
    }
    if sp.volume_fraction > 0.0 && sp.parcels_per_cell * (grid.n_cells() as f64) > 5e7 {
        return bad(
            "solids.parcels_per_cell",
            format!(
                "{:.3e} parcels are more than a run may hold (5e7)",
                sp.parcels_per_cell * grid.n_cells() as f64
            ),
        );
    }
    if !(0.0..=1.0).contains(&sp.wall_restitution) {
        return bad(
            "solids.wall_restitution",
            format!("must lie in [0, 1], got {}", sp.wall_restitution),
        );
    }
    if sp.smoothing_min_parcels < 0 {
        return bad(
            "solids.smoothing_min_parcels",
            format!("must be 0 or more, got {}", sp.smoothing_min_parcels),
        );
    }
    if sp.sort_interval < 0 {
        return bad(
            "solids.sort_interval",
            format!("must be 0 (never) or more steps, got {}", sp.sort_interval),
        );
    }
    if !sp.velocity.iter().all(|v| v.is_finite()) {
        return bad("solids.velocity", "must be finite".into());
    }
    let mut injection = Vec::new();
    for (k, inj) in sp.injection.iter().enumerate() {
        let key = |sub: &str| format!("solids.injection[{k}].{sub}");
        let side = match inj.side {
            SideName::Left => Side::Left,
            SideName::Right => Side::Right,
            SideName::Bottom => Side::Bottom,
            SideName::Top => Side::Top,
        };
        if boundaries.side(side).is_periodic() {
            return bad(
                &key("side"),
                format!(
                    "parcels cannot be injected through the periodic side {}",
                    side.name()
                ),
            );
        }
        let length = if matches!(side, Side::Left | Side::Right) {
            grid.ly()
        } else {
            grid.lx()
        };
        if !(inj.start >= 0.0 && inj.end <= length && inj.start < inj.end) {
            return bad(
                &key("start"),
                format!(
                    "the patch [{}, {}] m must lie inside the {} side, [0, {length}] m, with start < end",
                    inj.start,
                    inj.end,
                    side.name()
                ),
            );
        }
        if !(inj.volume_fraction > 0.0 && inj.volume_fraction < sp.alpha_max) {
            return bad(
                &key("volume_fraction"),
                format!(
                    "must lie in (0, alpha_max = {}), got {}",
                    sp.alpha_max, inj.volume_fraction
                ),
            );
        }
        if !(inj.parcels_per_cell.is_finite() && inj.parcels_per_cell > 0.0) {
            return bad(
                &key("parcels_per_cell"),
                format!("must be a positive number, got {}", inj.parcels_per_cell),
            );
        }
        let patch = InjectionPatch {
            side,
            start: inj.start,
            end: inj.end,
            volume_fraction: inj.volume_fraction,
            velocity: inj.velocity,
            parcels_per_cell: inj.parcels_per_cell,
            tag: inj.tag.unwrap_or(k as u32 + 1),
        };
        let n = patch.inward();
        if !(inj.velocity.iter().all(|v| v.is_finite())
            && inj.velocity[0] * n[0] + inj.velocity[1] * n[1] > 0.0)
        {
            return bad(
                &key("velocity"),
                format!(
                    "must point into the domain through the {} side",
                    side.name()
                ),
            );
        }
        injection.push(patch);
    }
    Ok(Solids {
        settings: SolidsSettings {
            density: sp.density,
            diameter: sp.diameter,
            alpha_max: sp.alpha_max,
            wall_restitution: sp.wall_restitution,
            deposition: sp.deposition,
            smoothing_min_parcels: sp.smoothing_min_parcels as f64,
            drag: sp.drag,
            sort_interval: sp.sort_interval as u64,
            gas_alpha_at: sp.gas_alpha_at,
        },
        volume_fraction: sp.volume_fraction,
        parcels_per_cell: sp.parcels_per_cell,
        velocity: sp.velocity,
        injection,
    })
}

// ----- Overrides and positions --------------------------------------------------------

/// Applies `key.path=value` overrides to the case text. The value is read as a TOML
/// value (`3`, `1e-4`, `"upwind"`, `[0, 1]`), or as a string when it is not one.
fn apply_overrides(text: &str, file: &str, overrides: &[String]) -> Result<String, CaseError> {
    if overrides.is_empty() {
        return Ok(text.to_string());
    }
    let err = |key: Option<String>, message: String| CaseError {
        file: file.to_string(),
        line: None,
        column: None,
        key,
        message,
    };
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
        let (line, column) = e.span().map(|s| line_col(text, s.start)).unzip();
        CaseError {
            file: file.to_string(),
            line,
            column,
            key: None,
            message: e.message().to_string(),
        }
    })?;
    for o in overrides {
        let Some((key, value)) = o.split_once('=') else {
            return Err(err(
                None,
                format!("--set `{o}` is not of the form key=value"),
            ));
        };
        let key = key.trim();
        let parts: Vec<&str> = key.split('.').map(str::trim).collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(err(
                Some(key.to_string()),
                format!("--set `{o}`: the key is not a dotted path like grid.nx"),
            ));
        }
        let value: toml_edit::Value = value
            .trim()
            .parse()
            .unwrap_or_else(|_| toml_edit::Value::from(value.trim().to_string()));
        let mut item = doc.as_item_mut();
        for (k, part) in parts.iter().enumerate() {
            let last = k + 1 == parts.len();
            let Some(table) = item.as_table_like_mut() else {
                return Err(err(
                    Some(key.to_string()),
                    format!("--set `{o}`: `{}` is not a table", parts[..k].join(".")),
                ));
            };
            if last {
                table.insert(part, toml_edit::Item::Value(value.clone()));
                break;
            }
            if table.get(part).is_none() {
                table.insert(part, toml_edit::Item::Table(toml_edit::Table::new()));
            }
            item = table.get_mut(part).unwrap();
        }
    }
    Ok(doc.to_string())
}

/// 1-based (line, column) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// The span of the key at a dotted path (the deepest part that exists); a part may
/// index an array of tables, `injection[1]`.
fn span_of(root: &toml_edit::Table, path: &str) -> Option<std::ops::Range<usize>> {
    let mut table: &dyn toml_edit::TableLike = root;
    let mut span = None;
    for part in path.split('.') {
        let (name, index) = match part.split_once('[') {
            Some((n, rest)) => (n, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (part, None),
        };
        let Some((key, item)) = table.get_key_value(name) else {
            break;
        };
        span = key.span().or_else(|| item.span()).or(span);
        let next: Option<&dyn toml_edit::TableLike> = match (index, item) {
            (Some(k), toml_edit::Item::ArrayOfTables(a)) => {
                if let Some(s) = a.get(k).and_then(|t| t.span()) {
                    span = Some(s);
                }
                a.get(k).map(|t| t as &dyn toml_edit::TableLike)
            }
            (Some(k), toml_edit::Item::Value(toml_edit::Value::Array(a))) => {
                if let Some(s) = a.get(k).and_then(|v| v.span()) {
                    span = Some(s);
                }
                a.get(k)
                    .and_then(|v| v.as_inline_table())
                    .map(|t| t as &dyn toml_edit::TableLike)
            }
            _ => item.as_table_like(),
        };
        match next {
            Some(t) => table = t,
            None => break,
        }
    }
    span
}

/// The dotted path of the key or value that contains a byte offset.
fn key_path_at(root: &toml_edit::Table, offset: usize) -> Option<String> {
    fn walk(t: &dyn toml_edit::TableLike, offset: usize, path: &mut Vec<String>) -> bool {
        for (k, item) in t.iter() {
            let Some((key, _)) = t.get_key_value(k) else {
                continue;
            };
            let in_key = key.span().is_some_and(|s| s.contains(&offset));
            let in_item = item
                .span()
                .is_some_and(|s| s.contains(&offset) || s.end == offset);
            path.push(k.to_string());
            if in_key {
                return true;
            }
            if let Some(sub) = item.as_table_like()
                && walk(sub, offset, path)
            {
                return true;
            }
            if in_item {
                return true;
            }
            path.pop();
        }
        false
    }
    let mut path = Vec::new();
    walk(root, offset, &mut path).then(|| path.join("."))
}

// ----- Built-in cases -----------------------------------------------------------------

/// A case shipped with the binary (and as `cases/NAME/case.toml`).
#[derive(Debug, Clone, Copy)]
pub struct Builtin {
    pub name: &'static str,
    pub summary: &'static str,
    pub text: &'static str,
}

macro_rules! builtin {
    ($name:literal, $summary:literal) => {
        Builtin {
            name: $name,
            summary: $summary,
            text: include_str!(concat!("../../cases/", $name, "/case.toml")),
        }
    };
}

/// The built-in cases; the first is the default of `ddpm run`.
pub fn builtin() -> &'static [Builtin] {
    const CASES: &[Builtin] = &[
        builtin!(
            "riser-short",
            "CASES.md C: the short riser (DDPM transport-full at 0.01, 1 s), prints the three measures"
        ),
        builtin!(
            "taylor-green",
            "Taylor–Green vortex decay on a periodic square; compares with the analytic decay"
        ),
        builtin!(
            "poiseuille",
            "plane Poiseuille flow between walls held at a superficial velocity; analytic profile and G"
        ),
        builtin!(
            "channel-inlet-outlet",
            "developing laminar flow from a velocity inlet to a pressure outlet"
        ),
        builtin!(
            "riser-drag-only",
            "DDPM periodic riser (CASES.md A at 0.01) with drag only: clusters form without KTGF"
        ),
        builtin!(
            "study-a-ddpm-0.01",
            "study run: the improved DDPM (transport-full, second-order time stepping) at an overall solids volume fraction of 0.01"
        ),
        builtin!(
            "study-a-ddpm-0.02",
            "study run: the improved DDPM (transport-full, second-order time stepping) at an overall solids volume fraction of 0.02"
        ),
        builtin!(
            "study-a-ddpm-0.03",
            "study run: the improved DDPM (transport-full, second-order time stepping) at an overall solids volume fraction of 0.03"
        ),
        builtin!(
            "study-a-ddpm-0.04",
            "study run: the improved DDPM (transport-full, second-order time stepping) at an overall solids volume fraction of 0.04"
        ),
        builtin!(
            "study-a-ddpm-0.05",
            "study run: the improved DDPM (transport-full, second-order time stepping) at an overall solids volume fraction of 0.05"
        ),
        builtin!(
            "study-a-ddpm-0.01-algebraic-pressure",
            "study run: the DDPM variant algebraic-pressure at an overall solids volume fraction of 0.01"
        ),
        builtin!(
            "study-a-ddpm-0.01-transport-pressure",
            "study run: the DDPM variant transport-pressure at an overall solids volume fraction of 0.01"
        ),
        builtin!(
            "study-a-ddpm-0.01-first-order",
            "study run: the improved DDPM at 0.01 with first-order (BDF1) time stepping, against study-a-ddpm-0.01 (second order)"
        ),
        builtin!(
            "riser-ktgf",
            "the improved DDPM (transported Θ, full KTGF stress) on the periodic riser of CASES.md A at 0.01"
        ),
        builtin!(
            "riser-0.01-long-step",
            "CASES.md A at 0.01 (DDPM transport-full, 20 s) at its longest converged step: 3e-4 s, the gas seeing the parcels half a step ahead"
        ),
    ];
    CASES
}

/// Finds a built-in case by name.
pub fn find_builtin(name: &str) -> Option<&'static Builtin> {
    builtin().iter().find(|b| b.name == name)
}
