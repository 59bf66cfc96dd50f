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

use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::boundary::{Boundaries, Boundary, Side};
use crate::fields::state::{StateError, StateReader, StateWriter};
use crate::fields::{CellField, XFaceField, YFaceField, span};
use crate::grid::{Grid, wrap_once};
use crate::models::ROWS_MIN;
use crate::operators::Convection;
use crate::solvers::poisson::PoissonSolver;
use crate::solvers::stencil::{BiCgStab, E, N, S, Stencil5, W};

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
    pub timings: GasTimings,
}

/// Wall time (s) spent in the stages of one gas step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GasTimings {
    /// Face volume fractions, mass fluxes, explicit fluxes and predictor assembly.
    pub momentum_assembly: f64,
    pub momentum_solve: f64,
    /// Pressure operator, multigrid hierarchy and right-hand sides.
    pub pressure_setup: f64,
    pub pressure_solve: f64,
    /// Velocity and pressure correction and checks.
    pub correction: f64,
}

impl GasTimings {
    pub fn total(&self) -> f64 {
        self.momentum_assembly
            + self.momentum_solve
            + self.pressure_setup
            + self.pressure_solve
            + self.correction
    }

    pub fn add(&mut self, o: &GasTimings) {
        self.momentum_assembly += o.momentum_assembly;
        self.momentum_solve += o.momentum_solve;
        self.pressure_setup += o.pressure_setup;
        self.pressure_solve += o.pressure_solve;
        self.correction += o.correction;
    }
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

/// One velocity component seen in its own frame: `a` runs along the component, `b`
/// across it. The x-component uses (a, b) = (i, j), the y-component (a, b) = (j, i);
/// strides map frame indices to the flat layouts of [`crate::grid`].
#[derive(Debug, Clone, Copy)]
struct Frame {
    comp: usize,
    na: usize,
    nb: usize,
    ha: f64,
    hb: f64,
    pa: bool,
    pb: bool,
    cell: (usize, usize),
    nf: (usize, usize),
    tf: (usize, usize),
    corner: (usize, usize),
    a_lo: Boundary,
    a_hi: Boundary,
    b_lo: Boundary,
    b_hi: Boundary,
}

impl Frame {
    fn x(g: &Grid, bc: &Boundaries) -> Self {
        Frame {
            comp: 0,
            na: g.nx,
            nb: g.ny,
            ha: g.dx,
            hb: g.dy,
            pa: bc.periodic_x(),
            pb: bc.periodic_y(),
            cell: (1, g.nx),
            nf: (1, g.nx + 1),
            tf: (1, g.nx),
            corner: (1, g.nx + 1),
            a_lo: bc.left,
            a_hi: bc.right,
            b_lo: bc.bottom,
            b_hi: bc.top,
        }
    }

    fn y(g: &Grid, bc: &Boundaries) -> Self {
        Frame {
            comp: 1,
            na: g.ny,
            nb: g.nx,
            ha: g.dy,
            hb: g.dx,
            pa: bc.periodic_y(),
            pb: bc.periodic_x(),
            cell: (g.nx, 1),
            nf: (g.nx, 1),
            tf: (g.nx + 1, 1),
            corner: (g.nx + 1, 1),
            a_lo: bc.bottom,
            a_hi: bc.top,
            b_lo: bc.left,
            b_hi: bc.right,
        }
    }

    /// Number of normal-face positions along a that are unknowns of the stencil.
    fn nua(&self) -> usize {
        if self.pa { self.na } else { self.na + 1 }
    }

    #[inline(always)]
    fn c(&self, a: usize, b: usize) -> usize {
        a * self.cell.0 + b * self.cell.1
    }
    #[inline(always)]
    fn n(&self, a: usize, b: usize) -> usize {
        a * self.nf.0 + b * self.nf.1
    }
    #[inline(always)]
    fn t(&self, a: usize, b: usize) -> usize {
        a * self.tf.0 + b * self.tf.1
    }
    #[inline(always)]
    fn k(&self, a: usize, b: usize) -> usize {
        a * self.corner.0 + b * self.corner.1
    }

    /// Normal-face position a + off, wrapped when periodic; None outside 0..=na.
    #[inline(always)]
    fn face_a(&self, a: usize, off: isize) -> Option<usize> {
        if self.pa {
            wrap(a, off, self.na, true)
        } else {
            let x = a as isize + off;
            if x >= 0 && x <= self.na as isize {
                Some(x as usize)
            } else {
                None
            }
        }
    }

    /// Cell position a + off along a, wrapped when periodic; None outside 0..na.
    #[inline(always)]
    fn cell_a(&self, a: usize, off: isize) -> Option<usize> {
        wrap(a, off, self.na, self.pa)
    }

    /// Row (cell or normal-face) position b + off across, wrapped when periodic.
    #[inline(always)]
    fn row_b(&self, b: usize, off: isize) -> Option<usize> {
        wrap(b, off, self.nb, self.pb)
    }
}

#[inline(always)]
fn wrap(x: usize, off: isize, n: usize, periodic: bool) -> Option<usize> {
    // Offsets are small (|off| ≤ 2 < n), so one correction replaces a division.
    let y = x as isize + off;
    let n = n as isize;
    if y >= 0 && y < n {
        Some(y as usize)
    } else if periodic {
        Some(if y < 0 { y + n } else { y - n } as usize)
    } else {
        None
    }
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
    a_corner: Vec<f64>,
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
        let nu = |f: &Frame| f.nua() * f.nb;
        let (fx_, fy_) = (Frame::x(g, &boundaries), Frame::y(g, &boundaries));
        let ncorner = (g.nx + 1) * (g.ny + 1);
        let work = Work {
            ax: std::array::from_fn(|_| XFaceField::new(g, 0.0)),
            ay: std::array::from_fn(|_| YFaceField::new(g, 0.0)),
            a_corner: vec![0.0; ncorner],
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
        if let Some(p_out) = Side::ALL
            .iter()
            .find_map(|&side| match s.boundaries.side(side) {
                Boundary::PressureOutlet { pressure } => Some(*pressure),
                _ => None,
            })
        {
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
            for (side, i, inner) in [(bc.left, 0, 1), (bc.right, g.nx, g.nx - 1)] {
                for j in 0..g.ny {
                    let val = side.fixed_normal_velocity(0).unwrap_or(self.u.at(inner, j));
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
            for (side, j, inner) in [(bc.bottom, 0, 1), (bc.top, g.ny, g.ny - 1)] {
                for i in 0..g.nx {
                    let val = side.fixed_normal_velocity(1).unwrap_or(self.v.at(i, inner));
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

    /// Advances the gas from tⁿ to tⁿ⁺¹ = tⁿ + Δt, given α_g at tⁿ⁺¹ and the coupling.
    pub fn step(
        &mut self,
        dt: f64,
        alpha_next: &CellField,
        coupling: &Coupling,
    ) -> Result<GasStepReport, GasError> {
        self.step_beside(dt, alpha_next, coupling, &mut || {})
    }

    /// [`GasSolver::step`], with `beside` run once alongside the pressure solve (on
    /// another worker thread where one is free; after the solve on one thread), for
    /// the caller's work that does not depend on this step of the gas: the solve is
    /// serial and would leave the other threads idle. `beside` is not run when the
    /// step fails before the pressure solve; its time is in no stage of the timings
    /// (the pressure solve's is its own).
    pub fn step_beside(
        &mut self,
        dt: f64,
        alpha_next: &CellField,
        coupling: &Coupling,
        beside: &mut (dyn FnMut() + Send),
    ) -> Result<GasStepReport, GasError> {
        let order2 = self.settings.time_scheme == TimeScheme::SecondOrder
            && self.steps > 0
            && dt == self.last_dt;
        let (a0, a1, a2) = if order2 {
            (1.5, -2.0, 0.5)
        } else {
            (1.0, -1.0, 0.0)
        };
        let g = self.grid.clone();
        let bc = self.boundaries;
        let rho = self.settings.density;
        let w = &mut self.work;
        let mut timings = GasTimings::default();
        let mut clock = Instant::now();
        let mut lap = |slot: &mut f64| {
            let now = Instant::now();
            *slot += (now - clock).as_secs_f64();
            clock = now;
        };

        // Face and node volume fractions at n+1, n, n−1; the older two are the newer
        // two of the last step, rotated.
        if self.steps > 0 {
            w.ax.rotate_right(1);
            w.ay.rotate_right(1);
        }
        let fresh = if self.steps > 0 { 1 } else { 3 };
        for (k, a) in [alpha_next, &self.alpha, &self.alpha_prev]
            .into_iter()
            .enumerate()
            .take(fresh)
        {
            fill_face_alpha(a, &g, &bc, &mut w.ax[k], &mut w.ay[k]);
        }
        node_alpha(alpha_next, &g, &bc, &mut w.a_corner);
        // Extrapolated (advecting) velocity and mass fluxes ρ α u.
        // The two components side by side.
        let ex = if order2 { 1.0 } else { 0.0 };
        let extrapolate = |un: &[f64], up: &[f64], a: &[f64], ue: &mut [f64], f: &mut [f64]| {
            for k in 0..un.len() {
                ue[k] = un[k] + ex * (un[k] - up[k]);
                f[k] = rho * a[k] * ue[k];
            }
        };
        rayon::join(
            || {
                let (a, ue, f) = (&w.ax[0].data, &mut w.u_ext.data, &mut w.fx.data);
                extrapolate(&self.u.data, &self.u_prev.data, a, ue, f)
            },
            || {
                let (a, ve, f) = (&w.ay[0].data, &mut w.v_ext.data, &mut w.fy.data);
                extrapolate(&self.v.data, &self.v_prev.data, a, ve, f)
            },
        );

        // Momentum predictor: the x and the y component are independent equations,
        // assembled and solved side by side (each on its own arrays, so the result does
        // not depend on which thread takes which).
        lap(&mut timings.momentum_assembly);
        let frames = [Frame::x(&g, &bc), Frame::y(&g, &bc)];
        let [mwx, mwy] = &mut w.momentum;
        let shared = |c: usize| {
            let (un, up, uext, kk, us, al, fn_, ft, wext) = if c == 0 {
                (
                    &self.u.data[..],
                    &self.u_prev.data[..],
                    &w.u_ext.data[..],
                    &coupling.k_x.data[..],
                    &coupling.us_x.data[..],
                    [&w.ax[0].data[..], &w.ax[1].data, &w.ax[2].data],
                    &w.fx.data[..],
                    &w.fy.data[..],
                    &w.v_ext.data[..],
                )
            } else {
                (
                    &self.v.data[..],
                    &self.v_prev.data[..],
                    &w.v_ext.data[..],
                    &coupling.k_y.data[..],
                    &coupling.us_y.data[..],
                    [&w.ay[0].data[..], &w.ay[1].data, &w.ay[2].data],
                    &w.fy.data[..],
                    &w.fx.data[..],
                    &w.u_ext.data[..],
                )
            };
            FrameInputs {
                un,
                up,
                uext,
                wext,
                al,
                fn_,
                ft,
                a_cell: &alpha_next.data,
                a_corner: &w.a_corner,
                p: &self.p.data,
                k: kk,
                us,
            }
        };
        let (ix, iy) = (shared(0), shared(1));
        let step = MomentumStep {
            settings: &self.settings,
            dt,
            coefficients: (a0, a1, a2),
            g_mean: self.g_mean,
        };
        let (rx, ry) = rayon::join(
            || step.solve(&frames[0], &ix, mwx, &mut w.u_star.data, &mut w.beta_x.data),
            || step.solve(&frames[1], &iy, mwy, &mut w.v_star.data, &mut w.beta_y.data),
        );
        let ([ax_s, sx_s, itx], [ay_s, sy_s, ity]) = (rx?, ry?);
        // Wall time of the two side by side, split between assembly and solve as the
        // two components' own times are.
        let mut wall = 0.0;
        lap(&mut wall);
        let assembly = ax_s + ay_s;
        let share = if assembly + sx_s + sy_s > 0.0 {
            assembly / (assembly + sx_s + sy_s)
        } else {
            0.5
        };
        timings.momentum_assembly += wall * share;
        timings.momentum_solve += wall * (1.0 - share);
        let iters = [itx as usize, ity as usize];

        // Pressure equation.
        let target = match self.settings.mean_pressure_gradient {
            MeanPressureGradient::SuperficialVelocity(t) if bc.periodic_y() => Some(t),
            _ => None,
        };
        let mut dg = match self.settings.mean_pressure_gradient {
            MeanPressureGradient::Fixed(gm) if bc.periodic_y() => gm - self.g_mean,
            _ => 0.0,
        };
        // The operator and its coarse levels on one side, D_t α, the right-hand side and
        // the border column on the other: independent, each on its own arrays.
        let bordered = target.is_some() || dg != 0.0;
        let ((), flux_scale) = rayon::join(
            || {
                {
                    let op = w.poisson.operator_mut();
                    op.d.iter_mut().for_each(|v| *v = 0.0);
                    for j in 0..g.ny {
                        for i in 0..=g.nx {
                            let f = g.xface(i, j);
                            let boundary = !bc.periodic_x() && (i == 0 || i == g.nx);
                            let c = w.ax[0].data[f] * w.beta_x.data[f] / (g.dx * g.dx);
                            op.cx[f] = if boundary { 0.0 } else { c };
                            if boundary && is_outlet(if i == 0 { &bc.left } else { &bc.right }) {
                                let cell = g.cell(if i == 0 { 0 } else { g.nx - 1 }, j);
                                op.d[cell] += 2.0 * c;
                            }
                        }
                    }
                    for j in 0..=g.ny {
                        for i in 0..g.nx {
                            let f = g.yface(i, j);
                            let boundary = !bc.periodic_y() && (j == 0 || j == g.ny);
                            let c = w.ay[0].data[f] * w.beta_y.data[f] / (g.dy * g.dy);
                            op.cy[f] = if boundary { 0.0 } else { c };
                            if boundary && is_outlet(if j == 0 { &bc.bottom } else { &bc.top }) {
                                let cell = g.cell(i, if j == 0 { 0 } else { g.ny - 1 });
                                op.d[cell] += 2.0 * c;
                            }
                        }
                    }
                }
                w.poisson.set_operator();
            },
            || {
                for k in 0..g.n_cells() {
                    w.dt_alpha[k] = (a0 * alpha_next.data[k]
                        + a1 * self.alpha.data[k]
                        + a2 * self.alpha_prev.data[k])
                        / dt;
                }
                // The response of the continuity equation to δG: c = −∂_y(αβ) per cell.
                if bordered {
                    for j in 0..g.ny {
                        for i in 0..g.nx {
                            let d = (w.ay[0].at(i, j + 1) * w.beta_y.at(i, j + 1)
                                - w.ay[0].at(i, j) * w.beta_y.at(i, j))
                                / g.dy;
                            w.border[g.cell(i, j)] = -d;
                        }
                    }
                }
                // Right-hand side, and the scale of the terms it is made of: the pressure
                // tolerance is relative to ‖Σ_f |αu*|/Δx + |D_t α|‖ over the cells, so that an
                // already nearly divergence-free predictor is not driven to a tighter absolute
                // error than a strongly compressed one (nor a resting gas to round-off noise).
                let mut flux_scale = 0.0;
                for j in 0..g.ny {
                    for i in 0..g.nx {
                        let (fe, fw) = (
                            w.ax[0].at(i + 1, j) * w.u_star.at(i + 1, j),
                            w.ax[0].at(i, j) * w.u_star.at(i, j),
                        );
                        let (fnn, fs) = (
                            w.ay[0].at(i, j + 1) * w.v_star.at(i, j + 1),
                            w.ay[0].at(i, j) * w.v_star.at(i, j),
                        );
                        let div = (fe - fw) / g.dx + (fnn - fs) / g.dy;
                        let mag = (fe.abs() + fw.abs()) / g.dx
                            + (fnn.abs() + fs.abs()) / g.dy
                            + w.dt_alpha[g.cell(i, j)].abs();
                        flux_scale += mag * mag;
                        w.rhs[g.cell(i, j)] = -(div + w.dt_alpha[g.cell(i, j)]);
                    }
                }
                Some(flux_scale.sqrt()).filter(|s| *s > 0.0)
            },
        );
        lap(&mut timings.pressure_setup);
        let solve = || {
            let start = Instant::now();
            let stats = if let Some(t) = target {
                // ⟨αv⟩ = S* − ⟨αβ ∂_yφ⟩ + δG ⟨αβ⟩ = U, with Σ_f αβ ∂_yφ = cᵀφ: the
                // constraint row −cᵀφ + δG Σαβ = N (U − S*) borders the pressure equation.
                let (s_star, s_ab) = superficial_sums(&g, &w.ay[0], &w.v_star, &w.beta_y);
                let nf = (g.nx * g.ny) as f64;
                dg = 0.0;
                let stats = w.poisson.solve_bordered(
                    &mut w.rhs,
                    &mut w.phi,
                    Some((&w.border, s_ab, nf * (t - s_star / nf))),
                    &mut dg,
                    flux_scale,
                );
                // δG from the constraint row with the final φ: ⟨αv⟩ = U to round-off.
                let mut s_phi = 0.0;
                for k in 0..g.n_cells() {
                    s_phi += w.border[k] * w.phi[k];
                }
                dg = (nf * t - s_star + s_phi) / s_ab;
                stats
            } else {
                if dg != 0.0 {
                    for k in 0..g.n_cells() {
                        w.rhs[k] += dg * w.border[k];
                    }
                }
                w.poisson.solve(&mut w.rhs, &mut w.phi, flux_scale)
            };
            (stats, start.elapsed().as_secs_f64())
        };
        let ((stats, solve_s), ()) = rayon::join(solve, beside);
        timings.pressure_solve += solve_s;
        lap(&mut 0.0);
        if !stats.converged {
            return Err(GasError::NotConverged {
                what: "pressure",
                residual: stats.relative_residual,
            });
        }
        let (p_iters, p_res) = (stats.iterations, stats.relative_residual);
        let phi = &w.phi;

        // Correction: the two components side by side (each on its own arrays), the
        // pressure's increment beside the y component; each side then looks for the first
        // non-finite value of its fields.
        let not_finite = |f: &[f64]| f.iter().position(|x| !x.is_finite());
        // A row's inner faces (x) and the inner rows (y) on slices, with no branch; the
        // same expressions as the faces at the sides.
        let (x_bad, (y_bad, p_bad)) = rayon::join(
            || {
                let (nx, dx) = (g.nx, g.dx);
                for j in 0..g.ny {
                    let (f0, c0) = (g.xface(1, j), g.cell(0, j));
                    let m = nx - 1;
                    let (us, be) = (span(&w.u_star.data, f0, m), span(&w.beta_x.data, f0, m));
                    let (pe, pw) = (span(phi, c0 + 1, m), span(phi, c0, m));
                    let (u, u_prev) = (
                        &mut self.u.data[f0..f0 + m],
                        &mut self.u_prev.data[f0..f0 + m],
                    );
                    for k in 0..m {
                        u_prev[k] = u[k];
                        u[k] = us[k] - be[k] * (pe[k] - pw[k]) / dx;
                    }
                    // The faces at the sides (one face, the seam, where periodic).
                    for i in [0, nx] {
                        let f = g.xface(i, j);
                        let val = if bc.periodic_x() {
                            let (ie, iw) =
                                (wrap_once(i, g.nx), if i == 0 { g.nx - 1 } else { i - 1 });
                            w.u_star.data[f]
                                - w.beta_x.data[f] * (phi[g.cell(ie, j)] - phi[g.cell(iw, j)])
                                    / g.dx
                        } else if i == 0 && is_outlet(&bc.left) {
                            w.u_star.data[f] - w.beta_x.data[f] * 2.0 * phi[g.cell(0, j)] / g.dx
                        } else if i == g.nx && is_outlet(&bc.right) {
                            w.u_star.data[f]
                                + w.beta_x.data[f] * 2.0 * phi[g.cell(g.nx - 1, j)] / g.dx
                        } else {
                            w.u_star.data[f]
                        };
                        self.u_prev.data[f] = self.u.data[f];
                        self.u.data[f] = val;
                    }
                }
                not_finite(&self.u.data)
            },
            || {
                let (nx, dy) = (g.nx, g.dy);
                for j in 1..g.ny {
                    let (f0, c0) = (g.yface(0, j), g.cell(0, j));
                    let (vs, be) = (span(&w.v_star.data, f0, nx), span(&w.beta_y.data, f0, nx));
                    let (pn, ps) = (span(phi, c0, nx), span(phi, c0 - nx, nx));
                    let (v, v_prev) = (
                        &mut self.v.data[f0..f0 + nx],
                        &mut self.v_prev.data[f0..f0 + nx],
                    );
                    for k in 0..nx {
                        v_prev[k] = v[k];
                        v[k] = vs[k] + be[k] * (dg - (pn[k] - ps[k]) / dy);
                    }
                }
                // The face rows at the sides (one row, the seam, where periodic).
                for j in [0, g.ny] {
                    for i in 0..g.nx {
                        let f = g.yface(i, j);
                        let val = if bc.periodic_y() {
                            let (jn, js) =
                                (wrap_once(j, g.ny), if j == 0 { g.ny - 1 } else { j - 1 });
                            w.v_star.data[f]
                                + w.beta_y.data[f]
                                    * (dg - (phi[g.cell(i, jn)] - phi[g.cell(i, js)]) / g.dy)
                        } else if j == 0 && is_outlet(&bc.bottom) {
                            w.v_star.data[f] - w.beta_y.data[f] * 2.0 * phi[g.cell(i, 0)] / g.dy
                        } else if j == g.ny && is_outlet(&bc.top) {
                            w.v_star.data[f]
                                + w.beta_y.data[f] * 2.0 * phi[g.cell(i, g.ny - 1)] / g.dy
                        } else {
                            w.v_star.data[f]
                        };
                        self.v_prev.data[f] = self.v.data[f];
                        self.v.data[f] = val;
                    }
                }
                for k in 0..g.n_cells() {
                    self.p.data[k] += phi[k];
                }
                (not_finite(&self.v.data), not_finite(&self.p.data))
            },
        );
        self.g_mean += dg;
        self.alpha_prev.data.copy_from_slice(&self.alpha.data);
        self.alpha.data.copy_from_slice(&alpha_next.data);
        self.steps += 1;
        self.last_dt = dt;

        for (name, bad, sx) in [
            ("x-velocity", x_bad, g.nx + 1),
            ("y-velocity", y_bad, g.nx),
            ("pressure", p_bad, g.nx),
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
        lap(&mut timings.correction);
        Ok(GasStepReport {
            momentum_iterations: iters,
            pressure_iterations: p_iters,
            pressure_residual: p_res,
            mean_gradient: self.g_mean,
            superficial_velocity: self.superficial_velocity(),
            continuity_residual,
            timings,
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

/// α on every x- and y-face.
fn fill_face_alpha(
    a: &CellField,
    g: &Grid,
    bc: &Boundaries,
    ax: &mut XFaceField,
    ay: &mut YFaceField,
) {
    for j in 0..g.ny {
        let row = &a.data[g.nx * j..g.nx * (j + 1)];
        let out = &mut ax.data[(g.nx + 1) * j..(g.nx + 1) * (j + 1)];
        for i in 1..g.nx {
            out[i] = 0.5 * (row[i - 1] + row[i]);
        }
        out[0] = face_alpha_x(a, g, bc, 0, j);
        out[g.nx] = face_alpha_x(a, g, bc, g.nx, j);
    }
    for j in 0..=g.ny {
        if j == 0 || j == g.ny {
            for i in 0..g.nx {
                ay.data[g.nx * j + i] = face_alpha_y(a, g, bc, i, j);
            }
        } else {
            let (lo, hi) = (
                &a.data[g.nx * (j - 1)..g.nx * j],
                &a.data[g.nx * j..g.nx * (j + 1)],
            );
            for i in 0..g.nx {
                ay.data[g.nx * j + i] = 0.5 * (lo[i] + hi[i]);
            }
        }
    }
}

/// α on x-face (i, j): mean of the two cells, or the inner cell on a boundary.
pub fn face_alpha_x(a: &CellField, g: &Grid, bc: &Boundaries, i: usize, j: usize) -> f64 {
    if i == 0 || i == g.nx {
        if bc.periodic_x() {
            0.5 * (a.at(0, j) + a.at(g.nx - 1, j))
        } else {
            a.at(if i == 0 { 0 } else { g.nx - 1 }, j)
        }
    } else {
        0.5 * (a.at(i - 1, j) + a.at(i, j))
    }
}

/// α on y-face (i, j): mean of the two cells, or the inner cell on a boundary.
pub fn face_alpha_y(a: &CellField, g: &Grid, bc: &Boundaries, i: usize, j: usize) -> f64 {
    if j == 0 || j == g.ny {
        if bc.periodic_y() {
            0.5 * (a.at(i, 0) + a.at(i, g.ny - 1))
        } else {
            a.at(i, if j == 0 { 0 } else { g.ny - 1 })
        }
    } else {
        0.5 * (a.at(i, j - 1) + a.at(i, j))
    }
}

/// α on every grid node: the mean of the (up to four) cells around it.
#[inline(never)]
fn node_alpha(a: &CellField, g: &Grid, bc: &Boundaries, out: &mut [f64]) {
    // Node by node, the rows of nodes in parallel.
    out[..(g.nx + 1) * (g.ny + 1)]
        .par_chunks_mut(g.nx + 1)
        .with_min_len(ROWS_MIN)
        .enumerate()
        .for_each(|(j, out)| {
            for (i, out) in out.iter_mut().enumerate() {
                let mut sum = 0.0;
                let mut n = 0.0;
                for di in [-1isize, 0] {
                    for dj in [-1isize, 0] {
                        if let (Some(ci), Some(cj)) = (
                            wrap(i, di, g.nx, bc.periodic_x()),
                            wrap(j, dj, g.ny, bc.periodic_y()),
                        ) {
                            sum += a.at(ci, cj);
                            n += 1.0;
                        }
                    }
                }
                *out = sum / n;
            }
        });
}

/// The arrays of one momentum component's equation.
#[derive(Debug, Clone)]
struct MomentumWork {
    flux_cell: Vec<f64>,
    flux_corner: Vec<f64>,
    stencil: Stencil5,
    /// Whether the stencil's neighbour indices, which depend on the frame alone, have
    /// been written (by the first assembly; later ones write the coefficients only).
    indexed: bool,
    sol: Vec<f64>,
    resid: Vec<f64>,
    bicg: BiCgStab,
}

/// What the two momentum components of one step share.
struct MomentumStep<'a> {
    settings: &'a GasSettings,
    dt: f64,
    /// BDF coefficients (a0, a1, a2).
    coefficients: (f64, f64, f64),
    g_mean: f64,
}

impl MomentumStep<'_> {
    /// Assembles and solves one component's predictor, then the conservative
    /// evaluation u* = u + r/M and the face coefficient β = α/M of the pressure
    /// equation. Returns the seconds of assembly and of solve, and the iterations.
    fn solve(
        &self,
        fr: &Frame,
        inputs: &FrameInputs,
        w: &mut MomentumWork,
        ustar: &mut [f64],
        beta: &mut [f64],
    ) -> Result<[f64; 3], GasError> {
        let t0 = Instant::now();
        let (a0, _, _) = self.coefficients;
        let (dt, rho) = (self.dt, self.settings.density);
        let (al, kk, uext) = (inputs.al, inputs.k, inputs.uext);
        explicit_fluxes(
            fr,
            inputs,
            self.settings,
            &mut w.flux_cell,
            &mut w.flux_corner,
        );
        let st = &mut w.stencil;
        assemble(
            fr,
            inputs,
            self.settings,
            dt,
            self.coefficients,
            self.g_mean,
            &w.flux_cell,
            &w.flux_corner,
            st,
            !w.indexed,
        );
        w.indexed = true;
        st.find_rows(fr.nua());
        let t1 = Instant::now();
        let nrow = st.n();
        w.sol.resize(nrow, 0.0);
        w.resid.resize(nrow, 0.0);
        for run in fr.runs() {
            for k in 0..run.len {
                w.sol[run.row + run.stride * k] = uext[run.face + k];
            }
        }
        let stats = w.bicg.solve(
            st,
            &mut w.sol,
            self.settings.momentum_tolerance,
            self.settings.max_iterations,
        );
        if !stats.converged {
            return Err(GasError::NotConverged {
                what: if fr.comp == 0 {
                    "x-momentum"
                } else {
                    "y-momentum"
                },
                residual: stats.relative_residual,
            });
        }
        // Conservative evaluation: u ← u + r / M, M the mass-and-drag diagonal.
        st.apply(&w.sol, &mut w.resid);
        for run in fr.runs() {
            let Run {
                face,
                row,
                stride,
                len,
                fixed,
            } = run;
            let faces = face..face + len;
            let (al0, kk) = (&al[0][faces.clone()], &kk[faces.clone()]);
            let (ustar, beta) = (&mut ustar[faces.clone()], &mut beta[faces]);
            let (sol, rhs, resid) = (&w.sol[row..], &st.b[row..], &w.resid[row..]);
            if fixed {
                for k in 0..len {
                    ustar[k] = sol[stride * k];
                    beta[k] = 0.0;
                }
                continue;
            }
            for k in 0..len {
                let m = a0 * rho * al0[k] / dt + kk[k];
                let r = stride * k;
                ustar[k] = sol[r] + (rhs[r] - resid[r]) / m;
                beta[k] = al0[k] / m;
            }
        }
        // Periodic copy, outlet faces (zero-gradient predictor, β of the face).
        for b in 0..fr.nb {
            if fr.pa {
                ustar[fr.n(fr.na, b)] = ustar[fr.n(0, b)];
                beta[fr.n(fr.na, b)] = beta[fr.n(0, b)];
            }
            for (side, a, inner) in [(fr.a_lo, 0, 1), (fr.a_hi, fr.na, fr.na - 1)] {
                if matches!(side, Boundary::PressureOutlet { .. }) {
                    let f = fr.n(a, b);
                    ustar[f] = ustar[fr.n(inner, b)];
                    let m = a0 * rho * al[0][f] / dt + kk[f];
                    beta[f] = al[0][f] / m;
                }
            }
        }
        let t2 = Instant::now();
        Ok([
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            stats.iterations as f64,
        ])
    }
}

/// The arrays one momentum component is assembled from, in its frame's layouts.
struct FrameInputs<'a> {
    /// Normal velocity at n and n−1, and extrapolated to n+1 (normal faces).
    un: &'a [f64],
    up: &'a [f64],
    uext: &'a [f64],
    /// Extrapolated tangential velocity (tangential faces).
    wext: &'a [f64],
    /// α on the normal faces at n+1, n, n−1.
    al: [&'a [f64]; 3],
    /// Mass fluxes ρ α u (extrapolated) on normal and tangential faces.
    fn_: &'a [f64],
    ft: &'a [f64],
    a_cell: &'a [f64],
    a_corner: &'a [f64],
    p: &'a [f64],
    k: &'a [f64],
    us: &'a [f64],
}

/// Explicit fluxes (per unit area, outward in +a / +b) of the deferred convection
/// correction and of the explicit viscous stress, at cell centres and nodes.
///
/// The positions whose neighbours all exist without wrapping go by strips along the
/// frame's contiguous direction ([`strips`]); the others (a row's ends, the seams, the
/// sides) by [`Explicit::cell`] and [`Explicit::node`] with the wrapping index tests.
/// The same expressions either way ([`explicit_fluxes_by_position`] is the reference).
#[inline(never)]
fn explicit_fluxes(
    fr: &Frame,
    inp: &FrameInputs,
    set: &GasSettings,
    fc: &mut [f64],
    fk: &mut [f64],
) {
    let ex = Explicit::new(fr, inp, set);
    // Cell centres (a, b), a ∈ 0..na: between normal faces a and a+1. Inner: the
    // faces a − 1 and a + 2 of the correction exist and none wraps.
    let inner = 1..fr.na.saturating_sub(2);
    if fr.comp == 0 {
        for b in 0..fr.nb {
            for a in (0..fr.na).filter(|a| !inner.contains(a)) {
                fc[fr.c(a, b)] = ex.cell_at(a, b);
            }
            if !inner.is_empty() {
                let first = fr.c(inner.start, b);
                strips::cells(&ex, inner.start, b, inner.len(), &mut fc[first..]);
            }
        }
    } else {
        for a in 0..fr.na {
            if inner.contains(&a) {
                let first = fr.c(a, 0);
                strips::cells(&ex, a, 0, fr.nb, &mut fc[first..]);
            } else {
                for b in 0..fr.nb {
                    fc[fr.c(a, b)] = ex.cell_at(a, b);
                }
            }
        }
    }
    // Nodes (a, b), a ∈ 0..na (a = na is the periodic copy or unused), b ∈ 0..=nb.
    if fr.comp == 0 {
        for b in 0..=fr.nb {
            let (bt, across) = fr.node_rows(b);
            fk[fr.k(0, b)] = ex.node_at(0, b);
            match across {
                Some((bw, bm, Some(b2), Some(b1))) if fr.na > 1 => {
                    let first = fr.k(1, b);
                    let rows = (bw, bm, b2, b1);
                    strips::nodes(&ex, (1, b), rows, bt, fr.na - 1, &mut fk[first..]);
                }
                _ => {
                    for a in 1..fr.na {
                        fk[fr.k(a, b)] = ex.node(a, b, bt, (a - 1, a), across);
                    }
                }
            }
        }
    } else {
        // Along b, the nodes 2 ≤ b ≤ nb − 2 have their rows of the correction across
        // (b, b − 1, b − 2, b + 1) without wrapping.
        let inner_b = 2..fr.nb.saturating_sub(1);
        for a in 0..fr.na {
            if a == 0 || inner_b.is_empty() {
                for b in 0..=fr.nb {
                    fk[fr.k(a, b)] = ex.node_at(a, b);
                }
                continue;
            }
            for b in (0..=fr.nb).filter(|b| !inner_b.contains(b)) {
                fk[fr.k(a, b)] = ex.node_at(a, b);
            }
            let b = inner_b.start;
            let first = fr.k(a, b);
            let rows = (b, b - 1, b - 2, b + 1);
            strips::nodes(&ex, (a, b), rows, b, inner_b.len(), &mut fk[first..]);
        }
    }
}

/// [`explicit_fluxes`] position by position with [`Explicit::cell_at`] and
/// [`Explicit::node_at`]: the reference the strips are tested against.
#[cfg(test)]
fn explicit_fluxes_by_position(
    fr: &Frame,
    inp: &FrameInputs,
    set: &GasSettings,
    fc: &mut [f64],
    fk: &mut [f64],
) {
    let ex = Explicit::new(fr, inp, set);
    for b in 0..fr.nb {
        for a in 0..fr.na {
            fc[fr.c(a, b)] = ex.cell_at(a, b);
        }
    }
    for b in 0..=fr.nb {
        for a in 0..fr.na {
            fk[fr.k(a, b)] = ex.node_at(a, b);
        }
    }
}

impl Frame {
    /// Node row b's stored tangential-face row and its rows of the correction across
    /// (b wrapped, b − 1, b − 2, b + 1; None on a non-periodic side).
    #[inline(always)]
    fn node_rows(&self, b: usize) -> (usize, NodeRows) {
        let interior_b = self.pb || (b > 0 && b < self.nb);
        let across = interior_b.then(|| {
            let bw = wrap_once(b, self.nb);
            (
                bw,
                self.row_b(bw, -1).unwrap(),
                self.row_b(bw, -2),
                self.row_b(bw, 1),
            )
        });
        let bt = if self.pb { wrap_once(b, self.nb) } else { b };
        (bt, across)
    }
}

/// The rows (b, b − 1, b − 2, b + 1) of a node's correction across.
type NodeRows = Option<(usize, usize, Option<usize>, Option<usize>)>;

/// What the explicit fluxes of one component are computed from.
struct Explicit<'a> {
    fr: &'a Frame,
    inp: &'a FrameInputs<'a>,
    mu: f64,
    conv: Convection,
}

impl<'a> Explicit<'a> {
    fn new(fr: &'a Frame, inp: &'a FrameInputs<'a>, set: &GasSettings) -> Self {
        Explicit {
            fr,
            inp,
            mu: set.viscosity,
            conv: set.convection,
        }
    }

    /// The flux at cell centre (a, b), its faces along found with the wrapping tests.
    #[inline(always)]
    fn cell_at(&self, a: usize, b: usize) -> f64 {
        let fr = self.fr;
        let along = (fr.face_a(a, 1).unwrap(), fr.face_a(a, -1), fr.face_a(a, 2));
        self.cell(a, b, along)
    }

    /// The flux at node (a, b), a ∈ 0..na, its cells and rows found with the wrapping
    /// tests (0 at a = 0 on a non-periodic side).
    #[inline(always)]
    fn node_at(&self, a: usize, b: usize) -> f64 {
        let fr = self.fr;
        let (bt, across) = fr.node_rows(b);
        if a > 0 {
            self.node(a, b, bt, (a - 1, a), across)
        } else if fr.pa {
            self.node(0, b, bt, (fr.cell_a(0, -1).unwrap(), 0), across)
        } else {
            0.0
        }
    }

    /// The flux at cell centre (a, b); `(a1, am, a2)` are the normal faces a + 1, a − 1
    /// and a + 2 (None past a non-periodic end).
    #[inline(always)]
    fn cell(&self, a: usize, b: usize, (a1, am, a2): (usize, Option<usize>, Option<usize>)) -> f64 {
        let Explicit { fr, inp, mu, conv } = *self;
        let u = inp.uext;
        let f0 = fr.n(a, b);
        let f1 = fr.n(a1, b);
        let flux = 0.5 * (inp.fn_[f0] + inp.fn_[f1]);
        let corr = if conv == Convection::Upwind {
            0.0
        } else if flux >= 0.0 {
            am.map_or(0.0, |am| {
                flux * conv.correction(u[fr.n(am, b)], u[f0], u[f1])
            })
        } else {
            a2.map_or(0.0, |a2| {
                flux * conv.correction(u[fr.n(a2, b)], u[f1], u[f0])
            })
        };
        let dudn = (u[f1] - u[f0]) / fr.ha;
        // Tangential faces b and b+1 of this cell (row nb is stored for walls and, as a
        // copy of row 0, for a periodic seam).
        let dwdt = (inp.wext[fr.t(a, b + 1)] - inp.wext[fr.t(a, b)]) / fr.hb;
        let tau = inp.a_cell[fr.c(a, b)] * mu * (dudn - 2.0 / 3.0 * (dudn + dwdt));
        corr - tau
    }

    /// The flux at node (a, b), between cells `am` = a − 1 and `ac` = a (wrapped);
    /// `across` the rows (b, b − 1, b − 2, b + 1) of the correction, None on a
    /// non-periodic side; `bt` the stored tangential-face row of the node.
    #[inline(always)]
    fn node(
        &self,
        a: usize,
        b: usize,
        bt: usize,
        (am, ac): (usize, usize),
        across: NodeRows,
    ) -> f64 {
        let Explicit { fr, inp, mu, conv } = *self;
        let u = inp.uext;
        let corr = match across {
            Some((bw, bm, b2, b1)) if conv != Convection::Upwind => {
                let flux = 0.5 * (inp.ft[fr.t(am, bw)] + inp.ft[fr.t(ac, bw)]);
                let bc = bw;
                if flux >= 0.0 {
                    b2.map_or(0.0, |b2| {
                        flux * conv.correction(u[fr.n(a, b2)], u[fr.n(a, bm)], u[fr.n(a, bc)])
                    })
                } else {
                    b1.map_or(0.0, |b1| {
                        flux * conv.correction(u[fr.n(a, b1)], u[fr.n(a, bc)], u[fr.n(a, bm)])
                    })
                }
            }
            _ => 0.0,
        };
        let dwdn = (inp.wext[fr.t(ac, bt)] - inp.wext[fr.t(am, bt)]) / fr.ha;
        let tau = inp.a_corner[fr.k(a, b)] * mu * dwdn;
        corr - tau
    }
}

/// The faces, cells and rows the predictor row of normal face (a, b) reaches besides
/// its own: cell a − 1 (west of the face), normal faces a ± 1, and the rows b ± 1
/// (None past a non-periodic side), all wrapped where periodic.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Reach {
    cell_w: usize,
    face_e: usize,
    face_w: usize,
    north: Option<usize>,
    south: Option<usize>,
}

impl Frame {
    /// The reach of face (a, b), any a of the stencil but a non-periodic end.
    #[inline(always)]
    fn reach(&self, a: usize, north: Option<usize>, south: Option<usize>) -> Reach {
        Reach {
            cell_w: self.cell_a(a, -1).unwrap(),
            face_e: self.face_a(a, 1).unwrap(),
            face_w: self.face_a(a, -1).unwrap(),
            north,
            south,
        }
    }

    /// The faces whose reach along a wraps nowhere: 1 ≤ a ≤ na − 2.
    fn inner_faces(&self) -> std::ops::Range<usize> {
        1..self.na.saturating_sub(1)
    }
}

/// What the rows of one component's predictor are assembled from.
struct Assembly<'a> {
    fr: &'a Frame,
    inp: &'a FrameInputs<'a>,
    /// Explicit fluxes at the cell centres and the nodes.
    fc: &'a [f64],
    fk: &'a [f64],
    rho: f64,
    mu: f64,
    dt: f64,
    bdf: (f64, f64, f64),
    gravity: f64,
    g_mean: f64,
}

impl<'a> Assembly<'a> {
    fn new(
        fr: &'a Frame,
        inp: &'a FrameInputs<'a>,
        set: &GasSettings,
        dt: f64,
        bdf: (f64, f64, f64),
        g_mean: f64,
        (fc, fk): (&'a [f64], &'a [f64]),
    ) -> Self {
        Assembly {
            fr,
            inp,
            fc,
            fk,
            rho: set.density,
            mu: set.viscosity,
            dt,
            bdf,
            gravity: set.gravity[fr.comp],
            g_mean,
        }
    }

    /// The row of normal face (a, b), a ∈ 0..nua, its reach found with the wrapping
    /// tests; on a non-periodic a's end, the fixed value of the face.
    #[inline(always)]
    fn face_at(&self, st: &mut Stencil5, a: usize, b: usize) {
        let fr = self.fr;
        if !fr.pa && (a == 0 || a == fr.na) {
            let row = a + fr.nua() * b;
            for d in 0..4 {
                st.anb[d][row] = 0.0;
                st.nb[d][row] = row as u32;
            }
            st.ap[row] = 1.0;
            st.b[row] = self.inp.un[fr.n(a, b)];
            return;
        }
        let (north, south) = (fr.row_b(b, 1), fr.row_b(b, -1));
        self.face(st, a, b, fr.node_row_above(b), fr.reach(a, north, south));
    }

    /// The row of normal face (a, b) whose reach is r; kb1 is node row b + 1 as stored.
    #[inline(always)]
    fn face(&self, st: &mut Stencil5, a: usize, b: usize, kb1: usize, r: Reach) {
        let Assembly {
            fr,
            inp,
            fc,
            fk,
            rho,
            mu,
            dt,
            bdf: (a0, a1, a2),
            gravity,
            g_mean,
        } = *self;
        let nua = fr.nua();
        let (ha, hb) = (fr.ha, fr.hb);
        let comp = fr.comp;
        let row = a + nua * b;
        let f = fr.n(a, b);
        let mut ap = a0 * rho * inp.al[0][f] / dt + inp.k[f];
        let (ca, cw) = (a, r.cell_w);
        let mut rhs = -(a1 * rho * inp.al[1][f] * inp.un[f] + a2 * rho * inp.al[2][f] * inp.up[f])
            / dt
            - inp.al[0][f] * (inp.p[fr.c(ca, b)] - inp.p[fr.c(cw, b)]) / ha
            + inp.al[0][f] * rho * gravity
            + inp.k[f] * inp.us[f];
        if comp == 1 {
            rhs += inp.al[0][f] * g_mean;
        }
        // Explicit fluxes: along (cells ca, cw) and across (nodes b+1, b).
        rhs -= (fc[fr.c(ca, b)] - fc[fr.c(cw, b)]) / ha + (fk[fr.k(a, kb1)] - fk[fr.k(a, b)]) / hb;
        // Along: east face at cell ca (neighbour face a+1), west at cw (face a−1); the
        // mass flux through the cell-centre face between normal faces a and a+1.
        let along = |lo: usize, hi: usize| 0.5 * (inp.fn_[fr.n(lo, b)] + inp.fn_[fr.n(hi, b)]);
        for (dir, cell, nbface, fout) in [
            (E, ca, r.face_e, along(a, r.face_e) / ha),
            (W, cw, r.face_w, -along(r.face_w, a) / ha),
        ] {
            let dcoef = inp.a_cell[fr.c(cell, b)] * mu / (ha * ha);
            ap += fout.max(0.0) + dcoef;
            st.anb[dir][row] = (-fout).max(0.0) + dcoef;
            st.nb[dir][row] = (nbface + nua * b) as u32;
        }
        // Across: north node b+1 (row b+1), south node b (row b−1); the mass flux
        // through the node face between cells a − 1 and a.
        let across = |node: usize| 0.5 * (inp.ft[fr.t(cw, node)] + inp.ft[fr.t(a, node)]);
        for (dir, node, fout, next, side) in [
            (N, b + 1, across(kb1) / hb, r.north, fr.b_hi),
            (S, b, -across(b) / hb, r.south, fr.b_lo),
        ] {
            let dcoef = inp.a_corner[fr.k(a, node)] * mu / (hb * hb);
            match next {
                Some(bn) => {
                    ap += fout.max(0.0) + dcoef;
                    st.anb[dir][row] = (-fout).max(0.0) + dcoef;
                    st.nb[dir][row] = (a + nua * bn) as u32;
                }
                None => {
                    st.anb[dir][row] = 0.0;
                    st.nb[dir][row] = row as u32;
                    let ghost = side.tangential_ghost(comp);
                    let inflow = match side {
                        Boundary::VelocityInlet { velocity } => velocity[comp],
                        _ => 0.0,
                    };
                    if fout > 0.0 {
                        ap += fout;
                    } else {
                        rhs -= fout * inflow;
                    }
                    ap += dcoef * (1.0 - ghost.s);
                    rhs += dcoef * ghost.t;
                }
            }
        }
        st.ap[row] = ap;
        st.b[row] = rhs;
    }
}

/// Assembles the predictor system of one component.
///
/// The inner faces whose rows b ± 1 exist without wrapping go by strips along the
/// frame's contiguous direction ([`strips`]); the others (a row's ends, the seams and,
/// where a is not periodic, the boundary faces with their fixed value) by
/// [`Assembly::face`] with the wrapping index tests. The same expressions either way
/// ([`assemble_by_position`] is the reference). The strips write their rows' neighbour
/// indices only with `indices` (they depend on the frame alone).
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn assemble(
    fr: &Frame,
    inp: &FrameInputs,
    set: &GasSettings,
    dt: f64,
    (a0, a1, a2): (f64, f64, f64),
    g_mean: f64,
    fc: &[f64],
    fk: &[f64],
    st: &mut Stencil5,
    indices: bool,
) {
    let asm = Assembly::new(fr, inp, set, dt, (a0, a1, a2), g_mean, (fc, fk));
    let inner = fr.inner_faces();
    // The y component's face rows whose rows b ± 1 exist without wrapping.
    let inner_b = 1..fr.nb.saturating_sub(1);
    for b in 0..fr.nb {
        let by_strip = if fr.comp == 0 {
            match (fr.row_b(b, 1), fr.row_b(b, -1)) {
                (Some(north), Some(south)) => Some((north, south)),
                _ => None,
            }
        } else {
            inner_b.contains(&b).then_some((b + 1, b - 1))
        };
        for a in 0..fr.nua() {
            if by_strip.is_none() || !inner.contains(&a) {
                asm.face_at(st, a, b);
            }
        }
        if let (0, Some(rows)) = (fr.comp, by_strip) {
            strips::x_row(&asm, st, b, fr.node_row_above(b), rows, indices);
        }
    }
    if fr.comp == 1 && !inner_b.is_empty() {
        strips::y_columns(&asm, st, inner, indices);
    }
}

/// [`assemble`] face by face with [`Assembly::face_at`]: the reference the strips are
/// tested against.
#[cfg(test)]
#[allow(clippy::too_many_arguments)]
fn assemble_by_position(
    fr: &Frame,
    inp: &FrameInputs,
    set: &GasSettings,
    dt: f64,
    bdf: (f64, f64, f64),
    g_mean: f64,
    fc: &[f64],
    fk: &[f64],
    st: &mut Stencil5,
) {
    let asm = Assembly::new(fr, inp, set, dt, bdf, g_mean, (fc, fk));
    for b in 0..fr.nb {
        for a in 0..fr.nua() {
            asm.face_at(st, a, b);
        }
    }
}

/// A run of normal faces adjacent in the frame's arrays, from `face` on, and their
/// predictor rows, from `row` on, `stride` apart; `fixed` for faces of a fixed value
/// (a non-periodic a's ends).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Run {
    face: usize,
    row: usize,
    stride: usize,
    len: usize,
    fixed: bool,
}

impl Frame {
    /// Every normal face of the predictor once, in runs along the direction in which
    /// the frame's arrays are contiguous: rows b of faces along a for the x component
    /// (its ends apart where a is not periodic), columns a along b for the y component.
    fn runs(&self) -> impl Iterator<Item = Run> + '_ {
        let nua = self.nua();
        let (x, pa) = (self.comp == 0, self.pa);
        let lines = if x { self.nb } else { nua };
        (0..lines).flat_map(move |line| {
            let mut runs = [None; 3];
            if x {
                let (face, row) = (self.n(0, line), nua * line);
                let run = |a: usize, len: usize, fixed: bool| Run {
                    face: face + a,
                    row: row + a,
                    stride: 1,
                    len,
                    fixed,
                };
                if pa {
                    runs[0] = Some(run(0, nua, false));
                } else {
                    runs[0] = Some(run(0, 1, true));
                    runs[1] = Some(run(1, self.na - 1, false));
                    runs[2] = Some(run(self.na, 1, true));
                }
            } else {
                runs[0] = Some(Run {
                    face: self.n(line, 0),
                    row: line,
                    stride: nua,
                    len: self.nb,
                    fixed: !pa && (line == 0 || line == self.na),
                });
            }
            runs.into_iter().flatten()
        })
    }

    /// Node row b + 1 as stored (row 0 past the last on a periodic side).
    #[inline(always)]
    fn node_row_above(&self, b: usize) -> usize {
        if self.pb {
            wrap_once(b + 1, self.nb)
        } else {
            b + 1
        }
    }
}

mod strips;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;

    /// The runs of faces take every normal face of the predictor once, with its row
    /// (a + nua b) and whether its value is fixed, on every kind of side.
    #[test]
    fn runs_take_every_face_once() {
        let g = Grid::new(7, 5, 0.1, 0.2);
        let (periodic, wall) = (Boundary::Periodic, Boundary::NoSlipWall);
        for (lr, bt) in [
            (periodic, periodic),
            (wall, periodic),
            (periodic, wall),
            (wall, wall),
        ] {
            let bc = Boundaries {
                left: lr,
                right: lr,
                bottom: bt,
                top: bt,
            };
            for fr in [Frame::x(&g, &bc), Frame::y(&g, &bc)] {
                let mut seen = std::collections::BTreeMap::new();
                for run in fr.runs() {
                    for k in 0..run.len {
                        let old = seen.insert(run.face + k, (run.row + run.stride * k, run.fixed));
                        assert!(old.is_none(), "face {} twice", run.face + k);
                    }
                }
                let mut expected = std::collections::BTreeMap::new();
                for b in 0..fr.nb {
                    for a in 0..fr.nua() {
                        let fixed = !fr.pa && (a == 0 || a == fr.na);
                        expected.insert(fr.n(a, b), (a + fr.nua() * b, fixed));
                    }
                }
                assert_eq!(seen, expected, "component {} {bc:?}", fr.comp);
            }
        }
    }

    /// The explicit fluxes and the predictor rows by strips are those of every position
    /// by itself (`explicit_fluxes_by_position`, `assemble_by_position`), bit for bit:
    /// both components, every convection scheme, five kinds of sides, grids whose strips
    /// are one entry long or longer than a buffer, and inputs whose fluxes take both
    /// signs and whose velocities repeat (the limiter's zero jump).
    #[test]
    fn strips_are_the_position_by_position_rows() {
        use crate::parcels::random::{Purpose, Stream};
        let periodic = Boundary::Periodic;
        let wall = Boundary::NoSlipWall;
        let inlet = Boundary::VelocityInlet {
            velocity: [0.3, 2.0],
        };
        let outlet = Boundary::PressureOutlet { pressure: 0.0 };
        let sides = [
            (periodic, periodic, periodic, periodic),
            (wall, wall, periodic, periodic),
            (periodic, periodic, wall, Boundary::FreeSlipWall),
            (wall, wall, wall, wall),
            (wall, Boundary::FreeSlipWall, inlet, outlet),
        ];
        let mut rng = Stream::new(11, Purpose::Injection, 0);
        let mut draw = |n: usize, lo: f64, hi: f64| -> Vec<f64> {
            (0..n)
                .map(|k| {
                    // Every seventh value repeated, for jumps of zero.
                    let v = lo + (hi - lo) * rng.uniform();
                    if k % 7 == 3 { 0.25 } else { v }
                })
                .collect()
        };
        for (nx, ny) in [(37, 6), (7, 5), (4, 38), (3, 3)] {
            let g = Grid::new(nx, ny, 0.1, 0.2);
            let (nxf, nyf) = ((nx + 1) * ny, nx * (ny + 1));
            let (ncell, ncorner) = (nx * ny, (nx + 1) * (ny + 1));
            for (left, right, bottom, top) in sides {
                let bc = Boundaries {
                    left,
                    right,
                    bottom,
                    top,
                };
                for (comp, fr) in [Frame::x(&g, &bc), Frame::y(&g, &bc)].iter().enumerate() {
                    let (nn, nt) = if comp == 0 { (nxf, nyf) } else { (nyf, nxf) };
                    // Velocities and fluxes of both signs.
                    let (un, up) = (draw(nn, -1.0, 1.0), draw(nn, -1.0, 1.0));
                    let (uext, wext) = (draw(nn, -1.0, 1.0), draw(nt, -1.0, 1.0));
                    let al: [Vec<f64>; 3] = std::array::from_fn(|_| draw(nn, 0.4, 1.0));
                    let (fn_, ft) = (draw(nn, -1.0, 1.0), draw(nt, -1.0, 1.0));
                    let (a_cell, a_corner) = (draw(ncell, 0.4, 1.0), draw(ncorner, 0.4, 1.0));
                    let p = draw(ncell, -50.0, 50.0);
                    let (k, us) = (draw(nn, 0.0, 300.0), draw(nn, -1.0, 1.0));
                    let inp = FrameInputs {
                        un: &un,
                        up: &up,
                        uext: &uext,
                        wext: &wext,
                        al: [&al[0], &al[1], &al[2]],
                        fn_: &fn_,
                        ft: &ft,
                        a_cell: &a_cell,
                        a_corner: &a_corner,
                        p: &p,
                        k: &k,
                        us: &us,
                    };
                    for conv in strips::SCHEMES {
                        let set = GasSettings {
                            convection: conv,
                            viscosity: 0.37,
                            ..GasSettings::default()
                        };
                        let mut fluxes = [(); 2].map(|_| (vec![0.0; ncell], vec![0.0; ncorner]));
                        let [(fc, fk), (fc_ref, fk_ref)] = &mut fluxes;
                        explicit_fluxes(fr, &inp, &set, fc, fk);
                        explicit_fluxes_by_position(fr, &inp, &set, fc_ref, fk_ref);
                        let what = format!("{nx}×{ny} {bc:?} component {comp} {conv:?}");
                        let same = |v: &[f64], r: &[f64], name: &str| {
                            let bad = v
                                .iter()
                                .zip(r)
                                .position(|(v, r)| v.to_bits() != r.to_bits());
                            if let Some(i) = bad {
                                panic!("{name} {i}: {} against {}, {what}", v[i], r[i]);
                            }
                        };
                        same(fc, fc_ref, "cell");
                        same(fk, fk_ref, "node");
                        let mut st = Stencil5::new(fr.nua() * fr.nb);
                        let mut st_ref = st.clone();
                        // Twice: the second assembly writes no strip's indices and
                        // finds the first's (the coefficients written over a first
                        // set from other inputs).
                        let (dt, bdf, g_mean) = (1e-3, (1.5, -2.0, 0.5), 3.5);
                        let mut fc2 = fc.clone();
                        fc2.reverse();
                        assemble(fr, &inp, &set, dt, bdf, g_mean, &fc2, fk, &mut st, true);
                        assemble(fr, &inp, &set, dt, bdf, g_mean, fc, fk, &mut st, false);
                        assemble_by_position(fr, &inp, &set, dt, bdf, g_mean, fc, fk, &mut st_ref);
                        same(&st.ap, &st_ref.ap, "a_P of row");
                        same(&st.b, &st_ref.b, "b of row");
                        for d in 0..4 {
                            same(&st.anb[d], &st_ref.anb[d], &format!("a_nb {d} of row"));
                            let bad = st.nb[d].iter().zip(&st_ref.nb[d]).position(|(v, r)| v != r);
                            assert!(bad.is_none(), "neighbour {d} of row {bad:?}, {what}");
                        }
                    }
                }
            }
        }
    }
}
