//! The gas phase (MODEL.md Section 1), shared by the DDPM and the TFM.
//!
//! Equations, with α = α_g(x, t) given by the caller and ρ = ρ_g constant:
//!
//! ```text
//! ∂α/∂t + ∇·(α u) = 0                                                     (1)
//! ∂(αρu)/∂t + ∇·(αρ u u) = −α∇p + ∇·(α τ) + αρ g + K (u_s − u)             (3)
//! τ = μ (∇u + ∇uᵀ) − ⅔ μ (∇·u) I,     p = −G(t) y + p′   (periodic y only)
//! ```
//!
//! Discretisation:
//! - finite volumes on the staggered MAC grid of [`crate::grid`]; momentum control
//!   volumes are centred on the faces, α on a face is the mean of its two cells, α on a
//!   grid node the mean of its (up to four) cells;
//! - time: BDF1 or BDF2 applied to the conservative momentum α ρ u and to α in (1); the
//!   first step (and a step whose Δt differs from the last) is BDF1;
//! - convection in conservative form with a bounded scheme of
//!   [`crate::operators::Convection`] by deferred correction: first-order upwind is
//!   implicit, the high-order correction is explicit from the velocity extrapolated to
//!   t^{n+1} (u^n for BDF1, 2u^n − u^{n−1} for BDF2), as are the advecting mass fluxes;
//! - viscous stress: the part μ α ∇u is implicit, the transpose and dilatation parts
//!   are explicit (extrapolated), all in flux form;
//! - the interphase exchange K (u_s − u) is implicit in u (K and u_s given on the
//!   faces by the caller), and enters the pressure equation (partial elimination), so
//!   that a dense cluster with K Δt ≫ αρ stays stable;
//! - pressure–velocity coupling by an incremental projection: the predictor uses
//!   p′ⁿ and Gⁿ; the correction u = u* + β (δG ŷ − ∇φ), β = α / (a₀αρ/Δt + K), makes the
//!   discrete (1) hold in every cell: −∇·(αβ∇φ) = −∇·(αu*) − D_t α − δG ∂_y(αβ);
//! - the mean gradient G: the superficial velocity ⟨α v⟩ over all y-faces is linear in
//!   (φ, δG); its constraint borders the pressure equation symmetrically and both are
//!   solved in one CG ([`PoissonSolver::solve_bordered`]); δG is then recomputed from
//!   the constraint with the final φ, so that ⟨α v⟩ equals its target to round-off;
//! - after the iterative predictor solve, one explicit conservative evaluation
//!   u* ← u* + r / M (r the linear residual, M the mass-and-drag diagonal) makes the
//!   discrete momentum balance hold to round-off whatever the solver tolerance: the
//!   total gas momentum then changes only by the boundary, pressure, gravity, G and
//!   exchange forces.
//!
//! Boundaries ([`crate::boundary`]): faces of walls and inlets carry their prescribed
//! normal velocity; an outlet face takes the predictor value of its inner neighbour and
//! is corrected with φ = 0 on the boundary (the prescribed pressure). Tangential
//! velocity uses ghost values: mirrored (no-slip, inlet) or copied (free-slip, outlet).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::boundary::{Boundaries, Boundary, Side};
use crate::fields::state::{StateError, StateReader, StateWriter};
use crate::fields::{CellField, XFaceField, YFaceField};
use crate::grid::Grid;
use crate::models::ROWS_MIN;
use crate::models::stages::{Stage, StageTimes, Stopwatch};
use crate::operators::Convection;
use crate::solvers::poisson::PoissonSolver;
use crate::solvers::stencil::{BiCgStab, Stencil5};

/// Implicit time-stepping scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TimeScheme {
    /// First-order backward Euler (BDF1).
    FirstOrder,
    /// Second-order backward differentiation (BDF2).
    SecondOrder,
}

/// How the uniform mean pressure gradient G (Pa/m, pushing the gas in +y) is set.
/// Only a domain periodic in y has one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MeanPressureGradient {
    Off,
    /// A fixed G.
    Fixed(f64),
    /// G adjusted every step so that ⟨α v⟩ equals this superficial velocity (m/s).
    SuperficialVelocity(f64),
}

/// Settings of the gas solver.
#[derive(Debug, Clone, PartialEq)]
pub struct GasSettings {
    /// ρ_g, kg/m³.
    pub density: f64,
    /// μ_g, Pa·s.
    pub viscosity: f64,
    /// m/s².
    pub gravity: [f64; 2],
    pub convection: Convection,
    pub time_scheme: TimeScheme,
    pub mean_pressure_gradient: MeanPressureGradient,
    /// Relative residual of the momentum predictor solve.
    pub momentum_tolerance: f64,
    /// Relative residual of the pressure solve.
    pub pressure_tolerance: f64,
    pub max_iterations: usize,
}

impl Default for GasSettings {
    fn default() -> Self {
        GasSettings {
            density: 1.225,
            viscosity: 1.7894e-5,
            gravity: [0.0, -9.81],
            convection: Convection::BoundedQuick,
            time_scheme: TimeScheme::SecondOrder,
            mean_pressure_gradient: MeanPressureGradient::Off,
            momentum_tolerance: 1e-7,
            pressure_tolerance: 1e-10,
            max_iterations: 200,
        }
    }
}

/// The interphase coupling the gas sees during one step: the exchange coefficient
/// K_gs (kg/m³s) and the solids velocity on the faces.
#[derive(Debug, Clone, PartialEq)]
pub struct Coupling {
    pub k_x: XFaceField,
    pub k_y: YFaceField,
    pub us_x: XFaceField,
    pub us_y: YFaceField,
}

impl Coupling {
    pub fn none(grid: &Grid) -> Self {
        Coupling {
            k_x: XFaceField::new(grid, 0.0),
            k_y: YFaceField::new(grid, 0.0),
            us_x: XFaceField::new(grid, 0.0),
            us_y: YFaceField::new(grid, 0.0),
        }
    }
}

/// What one gas step did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GasStepReport {
    pub momentum_iterations: [usize; 2],
    pub pressure_iterations: usize,
    pub pressure_residual: f64,
    /// G after the step (Pa/m).
    pub mean_gradient: f64,
    /// ⟨α v⟩ over the y-faces after the step (m/s).
    pub superficial_velocity: f64,
    /// max over cells of |D_t α + ∇·(α u)| after the step (1/s).
    pub continuity_residual: f64,
    /// Wall time of the stages of this step.
    pub times: StageTimes,
}

/// The gas's stages of a step, in its order.
pub const MOMENTUM_ASSEMBLY: Stage = Stage::new("gas", "momentum", "gas_momentum_assembly");
pub const MOMENTUM_SOLVE: Stage = Stage::new("gas", "+ solve", "gas_momentum_solve");
/// The pressure operator, its multigrid hierarchy and the right-hand sides.
pub const PRESSURE_SETUP: Stage = Stage::new("gas", "pressure", "gas_pressure_setup");
pub const PRESSURE_SOLVE: Stage = Stage::new("gas", "+ solve", "gas_pressure_solve");
/// The velocity and pressure correction and the checks.
pub const CORRECTION: Stage = Stage::new("gas", "correction", "gas_correction");

/// The coefficients of a step's BDF time derivative, D_t φ = (a₀φⁿ⁺¹ + a₁φⁿ + a₂φⁿ⁻¹)/Δt:
/// BDF2 where the scheme is second order and the step follows one of the same Δt,
/// else BDF1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bdf {
    pub coefficients: (f64, f64, f64),
    pub second_order: bool,
}

impl Bdf {
    pub fn of_step(scheme: TimeScheme, same_dt_as_last: bool) -> Self {
        let second_order = scheme == TimeScheme::SecondOrder && same_dt_as_last;
        Bdf {
            coefficients: if second_order {
                (1.5, -2.0, 0.5)
            } else {
                (1.0, -1.0, 0.0)
            },
            second_order,
        }
    }
}

/// A gas step between [`GasSolver::predict`] and [`GasSolver::correct`].
#[derive(Debug)]
pub struct PendingStep {
    dt: f64,
    mean: projection::MeanChange,
    /// The scale the pressure tolerance is relative to.
    flux_scale: Option<f64>,
    momentum_iterations: [usize; 2],
    times: StageTimes,
    /// The pressure solve's outcome, once [`GasSolver::solve_pressure`] has run.
    solved: Option<crate::solvers::poisson::SolveStats>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GasError {
    #[error("the {what} solve did not converge (relative residual {residual:.3e})")]
    NotConverged { what: &'static str, residual: f64 },
    #[error("the gas {field} became non-finite at cell/face ({i}, {j})")]
    NonFinite {
        field: &'static str,
        i: usize,
        j: usize,
    },
}

/// The gas-phase solver and its state.
#[derive(Debug, Clone)]
pub struct GasSolver {
    pub grid: Grid,
    pub boundaries: Boundaries,
    pub settings: GasSettings,
    /// u at tⁿ (after a step: the new time level).
    pub u: XFaceField,
    pub v: YFaceField,
    u_prev: XFaceField,
    v_prev: YFaceField,
    /// The periodic part p′ of the pressure (Pa); the full pressure is p′ − G y.
    pub p: CellField,
    /// The mean pressure gradient G (Pa/m), acting on the gas in +y.
    pub g_mean: f64,
    alpha: CellField,
    alpha_prev: CellField,
    steps: usize,
    last_dt: f64,
    work: Work,
}

/// Per-step work arrays, allocated once.
#[derive(Debug, Clone)]
struct Work {
    ax: [XFaceField; 3],
    ay: [YFaceField; 3],
    alpha_node: Vec<f64>,
    fx: XFaceField,
    fy: YFaceField,
    u_ext: XFaceField,
    v_ext: YFaceField,
    u_star: XFaceField,
    v_star: YFaceField,
    beta_x: XFaceField,
    beta_y: YFaceField,
    /// The work arrays of the x- and the y-momentum equations (solved side by side).
    momentum: [MomentumWork; 2],
    poisson: PoissonSolver,
    /// The pressure increment φ of the last step (the next step's initial guess).
    phi: Vec<f64>,
    /// The border column c of the pressure equation with a superficial-velocity
    /// constraint.
    border: Vec<f64>,
    rhs: Vec<f64>,
    dt_alpha: Vec<f64>,
}

impl GasSolver {
    /// A gas at rest (velocity zero, boundary values applied) with the volume fraction
    /// `alpha` as its initial α_g.
    pub fn new(
        grid: Grid,
        boundaries: Boundaries,
        settings: GasSettings,
        alpha: CellField,
    ) -> Self {
        let g = &grid;
        let nu = |f: &Frame| f.nua() * f.n_across;
        let (fx_, fy_) = (Frame::x(g, &boundaries), Frame::y(g, &boundaries));
        let ncorner = (g.nx + 1) * (g.ny + 1);
        let work = Work {
            ax: std::array::from_fn(|_| XFaceField::new(g, 0.0)),
            ay: std::array::from_fn(|_| YFaceField::new(g, 0.0)),
            alpha_node: vec![0.0; ncorner],
            fx: XFaceField::new(g, 0.0),
            fy: YFaceField::new(g, 0.0),
            u_ext: XFaceField::new(g, 0.0),
            v_ext: YFaceField::new(g, 0.0),
            u_star: XFaceField::new(g, 0.0),
            v_star: YFaceField::new(g, 0.0),
            beta_x: XFaceField::new(g, 0.0),
            beta_y: YFaceField::new(g, 0.0),
            momentum: [&fx_, &fy_].map(|f| MomentumWork {
                flux_cell: vec![0.0; g.n_cells()],
                flux_corner: vec![0.0; ncorner],
                stencil: Stencil5::new(nu(f)),
                indexed: false,
                sol: Vec::new(),
                resid: Vec::new(),
                bicg: BiCgStab::default(),
            }),
            poisson: PoissonSolver::new(
                g.nx,
                g.ny,
                settings.pressure_tolerance,
                settings.max_iterations,
            ),
            phi: vec![0.0; g.n_cells()],
            border: vec![0.0; g.n_cells()],
            rhs: vec![0.0; g.n_cells()],
            dt_alpha: vec![0.0; g.n_cells()],
        };
        let g_mean = match settings.mean_pressure_gradient {
            MeanPressureGradient::Off => 0.0,
            MeanPressureGradient::Fixed(gm) => gm,
            // Start from the weight of the gas column; the first step corrects it.
            MeanPressureGradient::SuperficialVelocity(_) => {
                -settings.density * settings.gravity[1] * alpha.mean()
            }
        };
        let mut s = GasSolver {
            u: XFaceField::new(g, 0.0),
            v: YFaceField::new(g, 0.0),
            u_prev: XFaceField::new(g, 0.0),
            v_prev: YFaceField::new(g, 0.0),
            p: CellField::new(g, 0.0),
            g_mean,
            alpha_prev: alpha.clone(),
            alpha,
            steps: 0,
            last_dt: 0.0,
            work,
            grid,
            boundaries,
            settings,
        };
        // The pressure level is fixed by an outlet; start the field there.
        if let Some(p_out) = s.boundaries.outlet_pressure() {
            s.p.data.iter_mut().for_each(|v| *v = p_out);
        }
        s.apply_boundary_values();
        s
    }

    /// Sets the velocity (e.g. an initial condition); boundary values are re-applied
    /// and the time history restarts (the next step is BDF1).
    pub fn set_velocity(&mut self, u: XFaceField, v: YFaceField) {
        self.u = u;
        self.v = v;
        self.apply_boundary_values();
        self.u_prev = self.u.clone();
        self.v_prev = self.v.clone();
        self.steps = 0;
    }

    /// Replaces the gas volume fraction of the current and previous time levels (an
    /// initial condition); the next step is BDF1.
    pub fn reset_alpha(&mut self, alpha: &CellField) {
        self.alpha.data.copy_from_slice(&alpha.data);
        self.alpha_prev.data.copy_from_slice(&alpha.data);
        self.steps = 0;
    }

    /// Writes the state that the next steps depend on (checkpoints).
    pub fn save_state(&self, w: &mut StateWriter) {
        for f in [&self.u.data, &self.u_prev.data] {
            w.f64s(f);
        }
        for f in [&self.v.data, &self.v_prev.data] {
            w.f64s(f);
        }
        w.f64s(&self.p.data);
        w.f64s(&self.alpha.data);
        w.f64s(&self.alpha_prev.data);
        w.f64s(&self.work.phi);
        w.f64(self.g_mean);
        w.f64(self.last_dt);
        w.u64(self.steps as u64);
    }

    /// Restores what [`GasSolver::save_state`] wrote; the continuation is bitwise
    /// that of the run that wrote it.
    pub fn load_state(&mut self, r: &mut StateReader) -> Result<(), StateError> {
        let (nu, nv, nc) = (self.u.data.len(), self.v.data.len(), self.p.data.len());
        r.f64s(&mut self.u.data, Some(nu), "u")?;
        r.f64s(&mut self.u_prev.data, Some(nu), "u")?;
        r.f64s(&mut self.v.data, Some(nv), "v")?;
        r.f64s(&mut self.v_prev.data, Some(nv), "v")?;
        r.f64s(&mut self.p.data, Some(nc), "p")?;
        r.f64s(&mut self.alpha.data, Some(nc), "α_g")?;
        r.f64s(&mut self.alpha_prev.data, Some(nc), "α_g")?;
        r.f64s(&mut self.work.phi, Some(nc), "φ")?;
        self.g_mean = r.f64()?;
        self.last_dt = r.f64()?;
        self.steps = r.u64()? as usize;
        // The face volume fractions of tⁿ and tⁿ⁻¹, as the last steps left them (the
        // step rotates them into levels 1 and 2).
        let (g, bc) = (self.grid.clone(), self.boundaries);
        let w = &mut self.work;
        let [ax0, ax1, _] = &mut w.ax;
        let [ay0, ay1, _] = &mut w.ay;
        fill_face_alpha(&self.alpha, &g, &bc, ax0, ay0);
        fill_face_alpha(&self.alpha_prev, &g, &bc, ax1, ay1);
        Ok(())
    }

    /// The current gas volume fraction α_gⁿ.
    pub fn alpha(&self) -> &CellField {
        &self.alpha
    }

    pub fn steps_taken(&self) -> usize {
        self.steps
    }

    fn apply_boundary_values(&mut self) {
        let g = self.grid.clone();
        let bc = self.boundaries;
        if bc.periodic_x() {
            for j in 0..g.ny {
                let v0 = self.u.at(0, j);
                self.u.set(g.nx, j, v0);
            }
        } else {
            for (side, i, inner) in [(Side::Left, 0, 1), (Side::Right, g.nx, g.nx - 1)] {
                for j in 0..g.ny {
                    let fixed = bc.face(side, j, g.dy).fixed_normal_velocity(0);
                    let val = fixed.unwrap_or(self.u.at(inner, j));
                    self.u.set(i, j, val);
                }
            }
        }
        if bc.periodic_y() {
            for i in 0..g.nx {
                let v0 = self.v.at(i, 0);
                self.v.set(i, g.ny, v0);
            }
        } else {
            for (side, j, inner) in [(Side::Bottom, 0, 1), (Side::Top, g.ny, g.ny - 1)] {
                for i in 0..g.nx {
                    let fixed = bc.face(side, i, g.dx).fixed_normal_velocity(1);
                    let val = fixed.unwrap_or(self.v.at(i, inner));
                    self.v.set(i, j, val);
                }
            }
        }
    }

    /// Superficial velocity ⟨α v⟩ over the nx × ny y-faces of a y-periodic domain
    /// (all nx × (ny + 1) faces otherwise), with α from the current state.
    pub fn superficial_velocity(&self) -> f64 {
        let g = &self.grid;
        let rows = if self.boundaries.periodic_y() {
            g.ny
        } else {
            g.ny + 1
        };
        let mut sum = 0.0;
        for j in 0..rows {
            for i in 0..g.nx {
                sum += face_alpha_y(&self.alpha, g, &self.boundaries, i, j) * self.v.at(i, j);
            }
        }
        sum / (rows * g.nx) as f64
    }

    /// Advances the gas from tⁿ to tⁿ⁺¹ = tⁿ + Δt, given α_g at tⁿ⁺¹ and the coupling:
    /// the incremental projection of the module's header, in its parts.
    pub fn step(
        &mut self,
        dt: f64,
        alpha_next: &CellField,
        coupling: &Coupling,
    ) -> Result<GasStepReport, GasError> {
        let mut step = self.predict(dt, alpha_next, coupling)?;
        self.solve_pressure(&mut step);
        self.correct(step, alpha_next)
    }

    /// The step up to its pressure solve: (1) the volume fractions at n+1 and the
    /// advecting mass fluxes, (2) the momentum predictor u*, (3) the pressure equation.
    /// The solve that follows ([`GasSolver::solve_pressure`]) is serial, so a caller
    /// with work that does not depend on this step of the gas can run it beside.
    pub fn predict(
        &mut self,
        dt: f64,
        alpha_next: &CellField,
        coupling: &Coupling,
    ) -> Result<PendingStep, GasError> {
        let bdf = Bdf::of_step(
            self.settings.time_scheme,
            self.steps > 0 && dt == self.last_dt,
        );
        let (mut clock, mut times) = (Stopwatch::start(), StageTimes::default());
        self.volume_fractions_and_fluxes(alpha_next, bdf);
        clock.lap(&mut times, MOMENTUM_ASSEMBLY);
        let momentum_iterations =
            self.momentum_predictor(dt, bdf, alpha_next, coupling, &mut clock, &mut times)?;
        let mean = self.mean_change();
        let flux_scale = self.pressure_equation(dt, bdf, alpha_next, mean);
        clock.lap(&mut times, PRESSURE_SETUP);
        Ok(PendingStep {
            dt,
            mean,
            flux_scale,
            momentum_iterations,
            times,
            solved: None,
        })
    }

    /// The step after its pressure solve: (5) the correction of u and p′, G, the
    /// bookkeeping of the time levels, and the checks (convergence, finite fields).
    pub fn correct(
        &mut self,
        step: PendingStep,
        alpha_next: &CellField,
    ) -> Result<GasStepReport, GasError> {
        let mut clock = Stopwatch::start();
        let stats = step
            .solved
            .expect("GasSolver::solve_pressure before correct");
        if !stats.converged {
            return Err(GasError::NotConverged {
                what: "pressure",
                residual: stats.relative_residual,
            });
        }
        let (dt, dg, mut times) = (step.dt, step.mean.dg, step.times);
        let (x_bad, (y_bad, p_bad)) = self.correct_fields(dg);
        self.g_mean += dg;
        self.alpha_prev.data.copy_from_slice(&self.alpha.data);
        self.alpha.data.copy_from_slice(&alpha_next.data);
        self.steps += 1;
        self.last_dt = dt;

        for (name, bad, sx) in [
            ("x-velocity", x_bad, self.grid.nx + 1),
            ("y-velocity", y_bad, self.grid.nx),
            ("pressure", p_bad, self.grid.nx),
        ] {
            if let Some(k) = bad {
                return Err(GasError::NonFinite {
                    field: name,
                    i: k % sx,
                    j: k / sx,
                });
            }
        }
        let continuity_residual = self.continuity_residual();
        clock.lap(&mut times, CORRECTION);
        Ok(GasStepReport {
            momentum_iterations: step.momentum_iterations,
            pressure_iterations: stats.iterations,
            pressure_residual: stats.relative_residual,
            mean_gradient: self.g_mean,
            superficial_velocity: self.superficial_velocity(),
            continuity_residual,
            times,
        })
    }

    /// max over cells of |D_t α + ∇·(α u)| of the last step (1/s); the rows in
    /// parallel (a maximum does not depend on the order, and a NaN is passed over in
    /// every order).
    pub fn continuity_residual(&self) -> f64 {
        let g = &self.grid;
        let w = &self.work;
        let dt_alpha = &w.dt_alpha;
        (0..g.ny)
            .into_par_iter()
            .with_min_len(ROWS_MIN)
            .map(|j| {
                let mut worst = 0.0f64;
                for i in 0..g.nx {
                    let div = (w.ax[0].at(i + 1, j) * self.u.at(i + 1, j)
                        - w.ax[0].at(i, j) * self.u.at(i, j))
                        / g.dx
                        + (w.ay[0].at(i, j + 1) * self.v.at(i, j + 1)
                            - w.ay[0].at(i, j) * self.v.at(i, j))
                            / g.dy;
                    worst = worst.max((div + dt_alpha[g.cell(i, j)]).abs());
                }
                worst
            })
            .reduce(|| 0.0, f64::max)
    }

    /// Total gas momentum Σ α ρ u V over the momentum control volumes (kg m/s per m
    /// of depth), x and y; a periodic seam face is counted once.
    pub fn momentum(&self) -> [f64; 2] {
        let g = &self.grid;
        let bc = &self.boundaries;
        let rho = self.settings.density;
        let vol = g.cell_volume();
        let mut m = [0.0; 2];
        for j in 0..g.ny {
            let i_end = if bc.periodic_x() { g.nx } else { g.nx + 1 };
            for i in 0..i_end {
                let wgt = if !bc.periodic_x() && (i == 0 || i == g.nx) {
                    0.5
                } else {
                    1.0
                };
                m[0] += wgt * rho * face_alpha_x(&self.alpha, g, bc, i, j) * self.u.at(i, j) * vol;
            }
        }
        let j_end = if bc.periodic_y() { g.ny } else { g.ny + 1 };
        for j in 0..j_end {
            let wgt = if !bc.periodic_y() && (j == 0 || j == g.ny) {
                0.5
            } else {
                1.0
            };
            for i in 0..g.nx {
                m[1] += wgt * rho * face_alpha_y(&self.alpha, g, bc, i, j) * self.v.at(i, j) * vol;
            }
        }
        m
    }
}

/// (Σ α v*, Σ α β) over the nx × ny y-faces of a y-periodic grid: both in one loop,
/// each in face order from −0 as `Iterator::sum` adds (two independent chains of
/// additions the processor overlaps).
fn superficial_sums(g: &Grid, ay: &YFaceField, v: &YFaceField, beta: &YFaceField) -> (f64, f64) {
    let n = g.nx * g.ny;
    let (ay, v, beta) = (&ay.data[..n], &v.data[..n], &beta.data[..n]);
    let (mut s_star, mut s_ab) = (-0.0, -0.0);
    for k in 0..n {
        s_star += ay[k] * v[k];
        s_ab += ay[k] * beta[k];
    }
    (s_star, s_ab)
}

fn is_outlet(b: &Boundary) -> bool {
    matches!(b, Boundary::PressureOutlet { .. })
}

mod fractions;
mod momentum;
mod projection;
mod strips;

use fractions::fill_face_alpha;
pub use fractions::{face_alpha_x, face_alpha_y};
use momentum::{Frame, MomentumWork};
