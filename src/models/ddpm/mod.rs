//! The dense discrete phase model (MODEL.md Sections 2 and 5): the gas of
//! [`super::gas`] coupled to Lagrangian parcels.
//!
//! One step from tⁿ to tⁿ⁺¹:
//!
//! 1. Deposit the parcels (at xⁿ) onto the grid: parcel count, α_s, mass and momentum
//!    per cell with the cell shape function, and the solids volume S_f per face with
//!    the face shape function. Smooth α_s and u_s over N_min parcels. The gas sees
//!    α_g = 1 − α_s (α_s capped at α_max, counted). The gas continuity is thus fed the
//!    parcel positions at the start of the step: ∂α_g/∂t over a gas step is the change
//!    over the last parcel move (an O(Δt) lag). The smoothing does not conserve the
//!    grid integral of α_s (the error is a monitor); in a closed domain, where the
//!    incompressible gas cannot change its volume, the cap keeps the grid's solids
//!    volume the parcels' total: one factor on every cell below α_max takes up what
//!    the cap removes (`parcels::cap`).
//!
//!    With [`GasAlphaAt::MidStep`] the gas is given instead the α_g of the parcels moved
//!    half a step ahead, xⁿ + ½Δt u_pⁿ (deposited, smoothed and capped the same way,
//!    after step 2): the middle of the move the step makes, so that ∂α_g/∂t over a gas
//!    step is centred on it rather than lagging it. The new pressure comes back to the
//!    parcels through the transposes of that deposit (its cap, its smoothing, each
//!    parcel's cell there), so momentum still adds up to round-off, and Θ_p takes its
//!    grid terms at the parcel's cell there, with that deposit's α_s (the midpoint of
//!    its path; the KTGF fields themselves, the drag and ũ_old stay those of xⁿ). It
//!    costs a second deposit of count and volume a step.
//! 2. For every parcel, with F_D frozen from the slip at tⁿ, the implicit parcel
//!    velocity is affine in the gas velocity at the parcel:
//!
//!    ```text
//!    u_p^{n+1} = ũ_new + B (u_g^{n+1}(x_p) − ũ_old),   B = Δt F_D / (1 + Δt F_D),
//!    ũ_old = u_pⁿ + Δt (g − (∇p)ⁿ/ρ_p),   ũ_new = u_pⁿ + Δt (g − (∇p)ⁿ⁺¹/ρ_p)
//!    ```
//!
//!    so the drag impulse is Δt β̃ (u_g^{n+1}(x_p) − ũ_old), β̃ = m_p F_D / (1 + Δt F_D).
//!    β̃ and β̃ ũ_old are deposited to the faces (the face shape function) as the gas's
//!    K_gs and K_gs u_s; the gas takes the drag implicitly, K_gs (u_s − u_g^{n+1}), and so
//!    receives exactly the negative of the parcels' drag impulses (same weights, same
//!    positions, same u_g^{n+1}): momentum is exchanged, never created, to round-off.
//! 3. The gas step (continuity, momentum, pressure, mean gradient).
//! 4. Every parcel takes u_p^{n+1} from the formula above with the new pressure, then
//!    moves, x_p^{n+1} = x_pⁿ + Δt u_p^{n+1}; walls reflect it (normal restitution),
//!    periodic sides wrap it, an outlet removes it (its mass is counted).
//! 5. Injection patches add parcels; every few steps the parcels are re-sorted by cell.
//!
//! The pressure force on the solids, −V_p ∇p (equation 5, full pressure including the
//! mean gradient), is taken as the adjoint of what the gas equations leave to the
//! solids. The gas on face f feels −α_g,f V ∇p_f with α_g,f = 1 − ½(α_s,L + α_s,R),
//! α_s = C S α_raw the smoothed (S) and capped (C) deposit of the parcels. The solids'
//! share, −½(α_s,L + α_s,R) V ∇p_f, is carried back to the parcels through the
//! transposes of the cap, the smoothing and the deposition: each parcel feels
//! −V_p [Dᵀ Sᵀ C ∇̄p]_p, ∇̄p the cell average of the face gradients. For an isolated
//! parcel, or wherever the smoothing conserves, this is exactly −V_p ∇p at the parcel;
//! in general it makes the pressure forces on gas and solids add up to −V ∇p_f on every
//! face, so that the mixture momentum changes only by the mean gradient, gravity and
//! the walls, to round-off.
//!
//! The KTGF force on the solids (equation 8) goes the same way: the face accelerations
//! a_f = F_f / (α_s,f ρ_s) of the solids stress (`models::granular`) are averaged to the cells,
//! and each parcel feels m_p [Dᵀ Sᵀ C a]_p. Summed over the parcels that is
//! Σ_c α_s,c ρ_s V a_c = V Σ_f F_f, each face's force once, which is zero on a periodic
//! domain: the stress is internal to the solids. (Interpolating a_f to the parcels with
//! the face shape function instead weighs each face with the parcel mass that shape
//! gathers, not with α_s,f: in the study's riser at 0.01 that left a net downward force
//! of about 4 Pa/m, 3 % of the mixture weight, which the mean pressure gradient carried.)

use rayon::prelude::*;

use super::gas::{Coupling, GasSolver};
use super::gas_only::gas_monitors;
use super::granular::{KtgfFields, KtgfSettings, ThetaModel};
use super::stages::{Stage, StageTimes, Stopwatch};
use super::{Model, ModelError, Monitor, OutputField, PointOutput, ROWS_MIN, StepReport};
use crate::platform::threads::beside;

/// The DDPM's stages of a step (the gas times its own).
/// Parcels → raw cell fields (with `mid-step`, also the count and volume of the
/// parcels half a step ahead).
pub const DEPOSIT: Stage = Stage::new("solids", "deposit", "deposit");
/// The minimum-parcel smoothing and the cap of the deposited fields (of both deposits
/// with `mid-step`), and the pressure gradient the parcels feel at tⁿ.
pub const SMOOTHING: Stage = Stage::new("solids", "smoothing", "smoothing");
/// The KTGF fields (stress, force, Θ terms).
pub const KTGF: Stage = Stage::new("solids", "KTGF", "ktgf");
/// Drag linearisation and its deposition to the faces (before the gas).
pub const DRAG: Stage = Stage::new("solids", "drag", "drag");
/// Velocity update, move, boundaries, injection, sorting (after the gas).
pub const PUSH: Stage = Stage::new("solids", "push", "push");
/// The Θ_p update, beside the gas's pressure solve.
pub const THETA_P: Stage = Stage::beside("solids", "Θ_p", "theta_p");
use crate::boundary::{Boundaries, Patch, Side};
use crate::closures::drag::DragLaw;
use crate::fields::state::{StateError, StateReader, StateWriter};
use crate::fields::{CellField, XFaceField, YFaceField};
use crate::grid::Grid;
use crate::parcels::random::{Purpose, Stream};
use crate::parcels::shape::{Deposition, Shapes};
use crate::parcels::smoothing::{Neighbours, Smoother};
use crate::parcels::{NewParcel, Parcels, SortScratch};
use std::time::Instant;

mod passes;
mod theta_p;
mod variant;

pub use variant::KtgfVariant;

pub use passes::PARCEL_BYTES_PER_STEP;

/// Which solids the gas step is given: the α_g of the parcels at the start of the step
/// (the study's DDPM, and the default), or of the parcels moved half a step ahead, with
/// Θ_p's grid terms taken there too (the module header, step 1). At ᾱ_s = 0.01 and
/// 2e-4 s half a step ahead gives the study's measures of 1e-4 s, and runs away in Θ at
/// 4e-4 s; at 0.03–0.05 it is no nearer the small-step values than the start of the
/// step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GasAlphaAt {
    StartOfStep,
    MidStep,
}

/// Properties and numerical choices of the solids phase.
#[derive(Debug, Clone, PartialEq)]
pub struct SolidsSettings {
    /// ρ_p, kg/m³.
    pub density: f64,
    /// d, m.
    pub diameter: f64,
    /// Packing limit α_max; the gas never sees more solids than this.
    pub alpha_max: f64,
    /// Normal restitution coefficient of parcel–wall collisions.
    pub wall_restitution: f64,
    pub deposition: Deposition,
    /// N_min of the smoothing; ≤ 1 switches it off.
    pub smoothing_min_parcels: f64,
    pub drag: DragLaw,
    /// Steps between re-sorts of the parcels by cell.
    pub sort_interval: u64,
    /// The instant whose solids the gas sees.
    pub gas_alpha_at: GasAlphaAt,
}

/// The least depth an injected parcel enters to, as a fraction of the domain's smaller
/// side (a parcel entered at the side itself would lie on it).
const INJECTION_DEPTH_FLOOR: f64 = 1e-12;

/// Cumulative counts of what the DDPM clipped, removed or injected.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DdpmCounters {
    /// Cells where α_s was capped at α_max before the gas saw it (summed over steps).
    pub alpha_cap: u64,
    /// Parcels whose drag was evaluated at α_g raised to the drag laws' floor.
    pub drag_alpha_floor: u64,
    /// Cell evaluations with α_s above the g0 cap (summed over steps).
    pub g0_cap: u64,
    /// Parcel (transported) or cell (algebraic) granular temperatures clipped at θ_max.
    pub theta_clip: u64,
    /// Steps whose time step was reduced below the case's for the granular sound speed.
    pub dt_reduced: u64,
    pub parcels_out: u64,
    pub mass_out: f64,
    pub parcels_in: u64,
    pub mass_in: f64,
}

/// The DDPM: gas, parcels, and the grid fields that connect them.
pub struct Ddpm {
    pub gas: GasSolver,
    pub parcels: Parcels,
    pub solids: SolidsSettings,
    /// Particle interactions by the KTGF; `None` for drag only.
    pub ktgf: Option<KtgfSettings>,
    pub ktgf_fields: KtgfFields,
    /// Largest granular CFL number c Δt / Δx allowed (the time step is reduced to it).
    pub granular_cfl: f64,
    /// K_gs per cell from the last drag deposition (for the algebraic Θ's damping; not
    /// deposited, so zero, for the other variants).
    k_cell: Vec<f64>,
    /// The drag law's hindrance factor per cell (nearest-cell kernel).
    hindrance: Vec<f64>,
    /// The boundary patches with solids coming in, the gas boundaries' (parcels enter
    /// there at the flux each states).
    pub inflows: Vec<Patch>,
    patch_carry: Vec<f64>,
    seed: u64,
    step: u64,
    next_id: u64,
    shapes: Shapes,
    neighbours: Neighbours,
    sort_scratch: SortScratch,
    /// Raw cell sums: parcel count, solids volume, mass, momentum.
    count: Vec<f64>,
    volume: Vec<f64>,
    mass: Vec<f64>,
    mom: [Vec<f64>; 2],
    /// Σ m Θ per cell.
    mtheta: Vec<f64>,
    smooth_w: Vec<f64>,
    /// Work fields of the smoothing and its transpose, two so that the x and y
    /// components are done side by side; the raw mass-weighted u_s and Θ per cell.
    scratch: [Vec<f64>; 2],
    us_raw: [Vec<f64>; 2],
    theta_raw: Vec<f64>,
    /// α_s from the parcels before and after the smoothing.
    pub alpha_s_raw: CellField,
    pub alpha_s: CellField,
    /// The smoothed, mass-weighted solids velocity per cell.
    pub us: [CellField; 2],
    /// The smoothed, mass-weighted granular temperature of the parcels per cell, m²/s².
    pub theta: CellField,
    /// The α_g the gas sees.
    pub alpha_g: CellField,
    /// The pressure gradient the parcels feel, per cell (Sᵀ C ∇̄p), x and y.
    pgrad: [Vec<f64>; 2],
    /// The parcels' share of the KTGF acceleration per cell, Sᵀ C a (x, y).
    ktgf_accel: [Vec<f64>; 2],
    /// α_s used / α_s smoothed per cell: the closed-domain rescaling and the cap.
    cap_factor: Vec<f64>,
    /// The deposit half a step ahead that the gas sees with `GasAlphaAt::MidStep`.
    ahead: AheadDeposit,
    /// (Σ α_s smoothed − Σ α_s raw) / Σ α_s raw of the last deposition.
    smoothing_volume_error: f64,
    coupling: Coupling,
    /// The parcels in fixed chunks: their buffers and what passes between the passes.
    chunks: Vec<passes::Chunk>,
    /// Parcels that left through an outlet in the last push.
    leaving: Vec<usize>,
    pub counters: DdpmCounters,
    last: StepReport,
    continuity_residual: f64,
}

impl Ddpm {
    /// A DDPM with the given parcels; the gas's α_g is set from them.
    pub fn new(
        gas: GasSolver,
        parcels: Parcels,
        solids: SolidsSettings,
        ktgf: Option<KtgfSettings>,
        seed: u64,
    ) -> Self {
        let g = gas.grid.clone();
        let inflows: Vec<Patch> = gas
            .boundaries
            .patches()
            .filter(|p| p.solids.is_some())
            .copied()
            .collect();
        let n = g.n_cells();
        let next_id = parcels.id.iter().max().map_or(0, |m| m + 1);
        let mut s = Ddpm {
            shapes: Shapes::new(&g, &gas.boundaries, solids.deposition),
            neighbours: Neighbours::new(&g, &gas.boundaries),
            sort_scratch: SortScratch::default(),
            count: vec![0.0; n],
            volume: vec![0.0; n],
            mass: vec![0.0; n],
            mom: [vec![0.0; n], vec![0.0; n]],
            mtheta: vec![0.0; n],
            smooth_w: vec![0.0; n],
            scratch: [vec![0.0; n], vec![0.0; n]],
            us_raw: [vec![0.0; n], vec![0.0; n]],
            theta_raw: vec![0.0; n],
            alpha_s_raw: CellField::new(&g, 0.0),
            alpha_s: CellField::new(&g, 0.0),
            us: [CellField::new(&g, 0.0), CellField::new(&g, 0.0)],
            theta: CellField::new(&g, 0.0),
            alpha_g: CellField::new(&g, 1.0),
            pgrad: [vec![0.0; n], vec![0.0; n]],
            ktgf_accel: [vec![0.0; n], vec![0.0; n]],
            cap_factor: vec![1.0; n],
            ahead: AheadDeposit::new(&g),
            smoothing_volume_error: 0.0,
            coupling: Coupling::none(&g),
            chunks: Vec::new(),
            leaving: Vec::new(),
            patch_carry: vec![0.0; inflows.len()],
            ktgf,
            ktgf_fields: KtgfFields::new(&g),
            granular_cfl: 0.5,
            k_cell: vec![0.0; n],
            hindrance: Vec::new(),
            inflows,
            seed,
            step: 0,
            next_id,
            parcels,
            solids,
            gas,
            counters: DdpmCounters::default(),
            last: StepReport::default(),
            continuity_residual: 0.0,
        };
        // Ordered by cell from the start, so that each chunk of the passes spans a
        // few grid rows.
        s.parcels.sort_by_cell(&g, &mut s.sort_scratch);
        s.deposit();
        s.smooth();
        s.gas.reset_alpha(&s.alpha_g);
        s
    }

    /// Deposits the parcels onto the grid: the raw α_s, u_s and Θ of each cell
    /// ([`Ddpm::smooth`] then gives the fields the step uses).
    fn deposit(&mut self) {
        let g = self.gas.grid.clone();
        let [mx, my] = &mut self.mom;
        passes::deposit(
            &self.shapes,
            &self.parcels,
            &mut self.chunks,
            passes::CellSums {
                count: &mut self.count,
                volume: &mut self.volume,
                mass: &mut self.mass,
                mom: [mx, my],
                mtheta: &mut self.mtheta,
            },
        );
        let vol = g.cell_volume();
        // Cell by cell, the rows in parallel.
        let nx = g.nx;
        let (volume, mass, mom, mtheta) = (&self.volume, &self.mass, &self.mom, &self.mtheta);
        let [ux, uy] = &mut self.us_raw;
        (
            self.alpha_s_raw.data.par_chunks_mut(nx),
            ux.par_chunks_mut(nx),
            uy.par_chunks_mut(nx),
            self.theta_raw.par_chunks_mut(nx),
        )
            .into_par_iter()
            .with_min_len(ROWS_MIN)
            .enumerate()
            .for_each(|(j, (alpha, ux, uy, theta))| {
                for i in 0..nx {
                    let c = j * nx + i;
                    alpha[i] = volume[c] / vol;
                    // Raw velocity per cell; the mass weights go into the smoothing.
                    let per_mass = |q: f64| if mass[c] > 0.0 { q / mass[c] } else { 0.0 };
                    ux[i] = per_mass(mom[0][c]);
                    uy[i] = per_mass(mom[1][c]);
                    theta[i] = per_mass(mtheta[c]);
                }
            });
    }

    /// The deposited fields smoothed (the minimum-parcel smoothing) and capped: α_s,
    /// u_s, Θ and the α_g the gas sees.
    fn smooth(&mut self) {
        if let Some(sm) = smoother(&self.neighbours, &self.solids) {
            sm.weights(&self.count, &mut self.smooth_w);
            // The four fields are smoothed independently of each other, two by two side
            // by side.
            let (w, mass) = (&self.smooth_w, &self.mass);
            let [ux, uy] = &mut self.us;
            let ([rx, ry], theta_raw) = (&self.us_raw, &self.theta_raw);
            let (alpha_raw, alpha, theta) = (
                &self.alpha_s_raw.data,
                &mut self.alpha_s.data,
                &mut self.theta.data,
            );
            rayon::join(
                || {
                    sm.extensive(w, alpha_raw, alpha);
                    sm.intensive(w, mass, theta_raw, theta);
                },
                || {
                    sm.intensive(w, mass, rx, &mut ux.data);
                    sm.intensive(w, mass, ry, &mut uy.data);
                },
            );
        } else {
            self.alpha_s.data.copy_from_slice(&self.alpha_s_raw.data);
            for d in 0..2 {
                self.us[d].data.copy_from_slice(&self.us_raw[d]);
            }
            self.theta.data.copy_from_slice(&self.theta_raw);
        }
        let (error, capped) = cap_alpha(
            &self.alpha_s_raw.data,
            &mut self.alpha_s.data,
            &mut self.cap_factor,
            &mut self.alpha_g.data,
            self.solids.alpha_max,
            !self.gas.boundaries.fixes_pressure(),
        );
        self.smoothing_volume_error = error;
        self.counters.alpha_cap += capped;
    }

    /// The deposit of the parcels moved half a step ahead (`GasAlphaAt::MidStep`):
    /// count and volume per cell ([`Ddpm::smooth_ahead`] then gives the α_g the gas
    /// sees).
    fn deposit_ahead(&mut self, dt: f64) {
        let a = &mut self.ahead;
        passes::deposit_ahead(
            &self.shapes,
            &self.gas.boundaries,
            &self.parcels,
            0.5 * dt,
            &mut self.chunks,
            &mut a.count,
            &mut a.volume,
        );
    }

    /// The deposit half a step ahead as α_s, smoothed (with weights of its own counts)
    /// and capped as [`Ddpm::smooth`] does it, and the α_g the gas then sees. Cells
    /// capped are counted with the start of the step's.
    fn smooth_ahead(&mut self) {
        let a = &mut self.ahead;
        let vol = self.gas.grid.cell_volume();
        for (r, v) in a.alpha_raw.iter_mut().zip(&a.volume) {
            *r = v / vol;
        }
        if let Some(sm) = smoother(&self.neighbours, &self.solids) {
            sm.weights(&a.count, &mut a.smooth_w);
            sm.extensive(&a.smooth_w, &a.alpha_raw, &mut a.alpha_s);
        } else {
            a.alpha_s.copy_from_slice(&a.alpha_raw);
        }
        let (_, capped) = cap_alpha(
            &a.alpha_raw,
            &mut a.alpha_s,
            &mut a.cap_factor,
            &mut a.alpha_g.data,
            self.solids.alpha_max,
            !self.gas.boundaries.fixes_pressure(),
        );
        self.counters.alpha_cap += capped;
    }

    /// The pressure gradient the parcels feel, Sᵀ C ∇̄p per cell, from the gas
    /// pressure (p′ and G): ∇̄p is the mean of the two face gradients of each cell; a
    /// boundary face takes the gradient of its inner neighbour. Carried back through the
    /// deposit half a step ahead where `ahead` (the one the gas saw with
    /// `GasAlphaAt::MidStep`), else through that of the start of the step.
    fn parcel_pressure_gradient(&mut self, ahead: bool) {
        let gas = &self.gas;
        let [px, py] = &mut self.pgrad;
        cell_pressure_gradient(&gas.grid, &gas.boundaries, &gas.p, gas.g_mean, [px, py]);
        self.carry_to_parcels(Carried::PressureGradient, ahead);
    }

    /// Replaces the x and y components of a cell vector field by the parcels' share of
    /// them, Sᵀ C f: the transposes of the cap (the diagonal `cap_factor`) and of the
    /// smoothing, so that what the parcels feel from it sums to what the grid's
    /// α_s = C S α_raw gives it; the cap and smoothing of the deposit half a step ahead
    /// where `ahead`. The two components side by side.
    fn carry_to_parcels(&mut self, which: Carried, ahead: bool) {
        let [fx, fy] = match which {
            Carried::PressureGradient => &mut self.pgrad,
            Carried::KtgfAcceleration => &mut self.ktgf_accel,
        };
        let [sx, sy] = &mut self.scratch;
        let sm = smoother(&self.neighbours, &self.solids);
        let (cap, w) = if ahead {
            (&self.ahead.cap_factor, &self.ahead.smooth_w)
        } else {
            (&self.cap_factor, &self.smooth_w)
        };
        let carry = |field: &mut Vec<f64>, scratch: &mut Vec<f64>| {
            for (s, (f, c)) in scratch.iter_mut().zip(field.iter().zip(cap)) {
                *s = f * c;
            }
            match &sm {
                Some(sm) => sm.extensive_adjoint(w, scratch, field),
                None => field.copy_from_slice(scratch),
            }
        };
        rayon::join(|| carry(fx, sx), || carry(fy, sy));
    }

    /// The parcels' share of the KTGF acceleration per cell: the cells' accelerations
    /// carried back through the transposes of the cap and the smoothing, as the pressure
    /// gradient is. Each parcel then feels m_p [Dᵀ Sᵀ C a]_p, so the parcels together
    /// feel Σ_c α_s,c ρ_s V a_c (α_s = C S α_raw), every face's KTGF force once: the
    /// solids stress changes the solids' momentum by what the walls take, nothing in a
    /// periodic domain.
    fn parcel_ktgf_acceleration(&mut self) {
        for d in 0..2 {
            self.ktgf_accel[d].copy_from_slice(&self.ktgf_fields.accel_cell[d]);
        }
        self.carry_to_parcels(Carried::KtgfAcceleration, false);
    }

    /// Injects the parcels of every patch for one step.
    fn inject(&mut self, dt: f64) {
        let g = self.gas.grid.clone();
        let (lx, ly) = (g.lx(), g.ly());
        for (n, patch) in self.inflows.iter().enumerate() {
            let inflow = patch.solids.expect("an inflow patch has solids");
            let nrm = patch.inward();
            let un = inflow.velocity[0] * nrm[0] + inflow.velocity[1] * nrm[1];
            let length = patch.end - patch.start;
            let v_parcel = inflow.volume_fraction * g.cell_volume() / inflow.parcels_per_cell;
            let want = inflow.volume_fraction * un * length * dt / v_parcel + self.patch_carry[n];
            let count = want.floor();
            self.patch_carry[n] = want - count;
            let mut rng = Stream::new(self.seed, Purpose::Injection, self.step * 1024 + n as u64);
            let d = self.solids.diameter;
            let weight = v_parcel / (std::f64::consts::PI / 6.0 * d.powi(3));
            for _ in 0..count as u64 {
                let along = patch.start + length * rng.uniform();
                // Entered at a random instant of the step: up to un Δt inside.
                let depth = (un * dt * rng.uniform()).max(INJECTION_DEPTH_FLOOR * lx.min(ly));
                let (x, y) = match patch.side {
                    Side::Left => (depth, along),
                    Side::Right => (lx - depth, along),
                    Side::Bottom => (along, depth),
                    Side::Top => (along, ly - depth),
                };
                self.parcels.push(NewParcel {
                    x,
                    y,
                    u: inflow.velocity[0],
                    v: inflow.velocity[1],
                    d,
                    rho: self.solids.density,
                    weight,
                    theta: inflow.theta,
                    tag: inflow.tag,
                    id: self.next_id,
                });
                self.next_id += 1;
                self.counters.parcels_in += 1;
                self.counters.mass_in += self.solids.density * v_parcel;
            }
        }
    }

    /// The mass-averaged granular temperature Σ α_s Θ / Σ α_s over the cells (MODEL.md
    /// Section 7), of the Θ field the closures use.
    pub fn theta_mass_average(&self) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for c in 0..self.alpha_s.data.len() {
            num += self.alpha_s.data[c] * self.ktgf_fields.theta.data[c];
            den += self.alpha_s.data[c];
        }
        if den > 0.0 { num / den } else { 0.0 }
    }

    /// The parcels' mass-averaged granular temperature Σ m_p Θ_p / Σ m_p, m²/s² (0
    /// without parcels): the average the parcels carry, beside the cells' one
    /// ([`Ddpm::theta_mass_average`]) that the smoothing and the deposit shape.
    pub fn theta_parcel_average(&self) -> f64 {
        let p = &self.parcels;
        let (mut num, mut den) = (0.0, 0.0);
        for k in 0..p.len() {
            let m = p.mass(k);
            num += m * p.theta[k];
            den += m;
        }
        if den > 0.0 { num / den } else { 0.0 }
    }

    /// Total momentum of gas and parcels, x and y (per metre of depth).
    pub fn total_momentum(&self) -> [f64; 2] {
        let (g, p) = (self.gas.momentum(), self.parcels.momentum());
        [g[0] + p[0], g[1] + p[1]]
    }
}

/// What the Θ_p update reads from the KTGF fields of the step (with `ahead`, α_s of the
/// deposit half a step ahead and the fields at each parcel's cell there); `None`
/// without the KTGF.
fn theta_inputs<'a>(
    ktgf: Option<&KtgfSettings>,
    f: &'a KtgfFields,
    alpha_s: &'a [f64],
    ahead: bool,
) -> Option<passes::ThetaInputs<'a>> {
    ktgf.map(|set| passes::ThetaInputs {
        transported: set.theta == ThetaModel::Transported,
        theta_max: set.theta_max,
        alpha_s,
        production: &f.production.data,
        conduction_inflow: &f.conduction_inflow.data,
        conduction_coefficient: &f.conduction_coefficient.data,
        dissipation_coefficient: &f.dissipation_coefficient.data,
        theta: &f.theta.data,
        ahead,
    })
}

/// The smoothing over N_min parcels of the settings, `None` where it is switched off
/// (N_min ≤ 1).
fn smoother<'a>(neighbours: &'a Neighbours, solids: &SolidsSettings) -> Option<Smoother<'a>> {
    (solids.smoothing_min_parcels > 1.0).then_some(Smoother {
        neighbours,
        n_min: solids.smoothing_min_parcels,
    })
}

/// The cap of a smoothed deposit `alpha` (of the raw `raw`) at `alpha_max`, its factors
/// into `factor` and 1 − α into `alpha_g`; returns the smoothing's relative volume error
/// and how many cells were capped. The smoothing does not conserve the grid integral of
/// α_s; its error is reported. In a `closed` domain (no outlet) the incompressible gas
/// cannot take a change of its total volume, so there the cap keeps α_s's total the
/// parcels' (`parcels::cap`).
fn cap_alpha(
    raw: &[f64],
    alpha: &mut [f64],
    factor: &mut [f64],
    alpha_g: &mut [f64],
    alpha_max: f64,
    closed: bool,
) -> (f64, u64) {
    // Both sums in one loop, each in cell order from −0 as `Iterator::sum` adds (two
    // independent chains of additions the processor overlaps).
    let (mut raw_sum, mut smoothed) = (-0.0, -0.0);
    for (r, a) in raw.iter().zip(&alpha[..raw.len()]) {
        raw_sum += r;
        smoothed += a;
    }
    let raw = raw_sum;
    let error = if raw > 0.0 {
        (smoothed - raw) / raw
    } else {
        0.0
    };
    let capped =
        crate::parcels::cap::cap(alpha, factor, alpha_max, closed.then_some((raw, smoothed)));
    for (ag, a) in alpha_g.iter_mut().zip(alpha.iter()) {
        *ag = 1.0 - a;
    }
    (error, capped)
}

/// The grid fields of the deposit half a step ahead (`Ddpm::deposit_ahead`).
struct AheadDeposit {
    count: Vec<f64>,
    volume: Vec<f64>,
    alpha_raw: Vec<f64>,
    alpha_s: Vec<f64>,
    smooth_w: Vec<f64>,
    cap_factor: Vec<f64>,
    alpha_g: CellField,
}

impl AheadDeposit {
    fn new(g: &crate::grid::Grid) -> Self {
        let n = g.n_cells();
        AheadDeposit {
            count: vec![0.0; n],
            volume: vec![0.0; n],
            alpha_raw: vec![0.0; n],
            alpha_s: vec![0.0; n],
            smooth_w: vec![0.0; n],
            cap_factor: vec![1.0; n],
            alpha_g: CellField::new(g, 1.0),
        }
    }
}

/// The cell vector fields the parcels feel through the transposes of the cap and the
/// smoothing (`Ddpm::carry_to_parcels`).
#[derive(Clone, Copy)]
enum Carried {
    PressureGradient,
    KtgfAcceleration,
}

/// Copies face 0 onto the periodic seam face of face fields that were deposited into.
fn sync_seams(
    g: &crate::grid::Grid,
    bc: &crate::boundary::Boundaries,
    fx: &mut XFaceField,
    fy: &mut YFaceField,
) {
    if bc.periodic_x() {
        for j in 0..g.ny {
            let v = fx.at(0, j);
            fx.set(g.nx, j, v);
        }
    }
    if bc.periodic_y() {
        for i in 0..g.nx {
            let v = fy.at(i, 0);
            fy.set(i, g.ny, v);
        }
    }
}

impl Ddpm {
    /// Step 1's KTGF fields on the grid (with `[ktgf]`) and the acceleration they give
    /// the parcels.
    fn ktgf_terms(&mut self, dt: f64) {
        let g = &self.gas.grid;
        if let Some(set) = &self.ktgf {
            let f = &mut self.ktgf_fields;
            f.update(
                g,
                &self.gas.boundaries,
                set,
                &self.alpha_s,
                &self.us[0],
                &self.us[1],
                &self.theta,
                &self.k_cell,
                dt,
            );
            self.counters.g0_cap += f.g0_capped;
            self.counters.theta_clip += f.theta_clipped;
            self.parcel_ktgf_acceleration();
        }
    }

    /// Step 2: the drag of each parcel linearised (β̃ and ũ_old), deposited to the faces
    /// as the gas's K_gs and u_s.
    fn drag_coupling(&mut self, dt: f64) {
        let g = self.gas.grid.clone();
        let grav = self.gas.settings.gravity;
        let (rho_g, mu_g) = (self.gas.settings.density, self.gas.settings.viscosity);
        let drag = self.solids.drag;
        let hoisted =
            self.solids.deposition == Deposition::NearestCell && drag.hindrance(1.0).is_some();
        if hoisted {
            // A power per cell: the rows in parallel.
            self.hindrance.resize(g.n_cells(), 0.0);
            self.hindrance
                .par_chunks_mut(g.nx)
                .zip(self.alpha_g.data.par_chunks(g.nx))
                .with_min_len(ROWS_MIN)
                .for_each(|(h, a)| {
                    for (h, &a) in h.iter_mut().zip(a) {
                        *h = drag.hindrance(a).unwrap_or(1.0);
                    }
                });
        }
        let ktgf_accel = self
            .ktgf
            .is_some()
            .then(|| [&self.ktgf_accel[0][..], &self.ktgf_accel[1][..]]);
        // K_gs per cell feeds only the algebraic Θ (at the next step).
        let want_k = self
            .ktgf
            .as_ref()
            .is_some_and(|s| s.theta == ThetaModel::Algebraic);
        let c = &mut self.coupling;
        let floor_hits = passes::drag(
            &passes::DragInputs {
                shapes: &self.shapes,
                u_g: &self.gas.u.data,
                v_g: &self.gas.v.data,
                alpha_g: &self.alpha_g.data,
                hindrance: hoisted.then_some(&self.hindrance[..]),
                forces: passes::BodyForces {
                    gravity: grav,
                    ktgf_accel,
                    pgrad: [&self.pgrad[0], &self.pgrad[1]],
                },
                law: drag,
                dt,
                rho_g,
                mu_g,
            },
            &self.parcels,
            &mut self.chunks,
            passes::DragSums {
                k_cell: want_k.then_some(&mut self.k_cell[..]),
                k_x: &mut c.k_x.data,
                ku_x: &mut c.us_x.data,
                k_y: &mut c.k_y.data,
                kv_y: &mut c.us_y.data,
            },
        );
        self.counters.drag_alpha_floor += floor_hits;
        let vol = g.cell_volume();
        if want_k {
            self.k_cell.iter_mut().for_each(|v| *v /= vol);
        }
        // ũ_old per face, β̃ per volume; the two components side by side.
        let per_face = |k: &mut Vec<f64>, us: &mut Vec<f64>| {
            for f in 0..k.len() {
                us[f] = if k[f] > 0.0 { us[f] / k[f] } else { 0.0 };
                k[f] /= vol;
            }
        };
        rayon::join(
            || per_face(&mut c.k_x.data, &mut c.us_x.data),
            || per_face(&mut c.k_y.data, &mut c.us_y.data),
        );
        sync_seams(&g, &self.gas.boundaries, &mut c.k_x, &mut c.k_y);
        sync_seams(&g, &self.gas.boundaries, &mut c.us_x, &mut c.us_y);
    }

    /// Step 3: the gas step with K_gs (u_s − u_g^{n+1}) implicit; beside its serial
    /// pressure solve, each parcel's Θ_p, which depends on neither the new gas nor the
    /// move (only on this step's KTGF fields and drag): on two or more threads it takes
    /// a thread the solve leaves idle ([`crate::platform::awake::beside`]). Its time is
    /// kept apart ([`THETA_P`]), outside the stages that add up to the step.
    fn gas_step(
        &mut self,
        dt: f64,
        mid: bool,
        times: &mut StageTimes,
    ) -> Result<crate::models::gas::GasStepReport, ModelError> {
        let alpha_s = if mid {
            &self.ahead.alpha_s
        } else {
            &self.alpha_s.data
        };
        let theta = theta_inputs(self.ktgf.as_ref(), &self.ktgf_fields, alpha_s, mid);
        let nearest = self.solids.deposition == Deposition::NearestCell;
        let (gas, parcels, chunks) = (&mut self.gas, &mut self.parcels, &mut self.chunks);
        let alpha_g = if mid {
            &self.ahead.alpha_g
        } else {
            &self.alpha_g
        };
        let coupling = &self.coupling;
        let mut pending = gas.predict(dt, alpha_g, coupling)?;
        let ((), (theta_clips, theta_s)) = beside(
            || gas.solve_pressure(&mut pending),
            || match &theta {
                Some(t) => {
                    let start = Instant::now();
                    let clips = passes::theta(t, nearest, dt, parcels, chunks);
                    (clips, start.elapsed().as_secs_f64())
                }
                None => (0, 0.0),
            },
        );
        let report = gas.correct(pending, alpha_g)?;
        self.counters.theta_clip += theta_clips;
        times.add_all(&report.times);
        times.add(THETA_P, theta_s);
        self.continuity_residual = report.continuity_residual;
        Ok(report)
    }

    /// Step 4: each parcel's new velocity from the new gas velocity and pressure, its
    /// move and the boundaries (wrap, reflect, leave); injection; every `sort_interval`
    /// steps the re-sort by cell.
    fn push(&mut self, dt: f64, mid: bool) -> Result<(), ModelError> {
        let g = self.gas.grid.clone();
        let grav = self.gas.settings.gravity;
        self.parcel_pressure_gradient(mid);
        let ktgf_accel = self
            .ktgf
            .is_some()
            .then(|| [&self.ktgf_accel[0][..], &self.ktgf_accel[1][..]]);
        let pushed = passes::push(
            &passes::PushInputs {
                shapes: &self.shapes,
                u_g: &self.gas.u.data,
                v_g: &self.gas.v.data,
                forces: passes::BodyForces {
                    gravity: grav,
                    ktgf_accel,
                    pgrad: [&self.pgrad[0], &self.pgrad[1]],
                },
                boundaries: self.gas.boundaries,
                wall_restitution: self.solids.wall_restitution,
                dt,
                pressure_ahead: mid,
            },
            &mut self.parcels,
            &mut self.chunks,
            &mut self.leaving,
        );
        // Outlets: removed last to first, each replaced by the last parcel.
        for &k in self.leaving.iter().rev() {
            self.counters.parcels_out += 1;
            self.counters.mass_out += self.parcels.mass(k);
            self.parcels.swap_remove(k);
        }
        self.inject(dt);
        self.step += 1;
        if self.solids.sort_interval > 0 && self.step.is_multiple_of(self.solids.sort_interval) {
            self.parcels.sort_by_cell(&g, &mut self.sort_scratch);
        }
        if let Some((id, x, y)) = pushed.non_finite {
            return Err(ModelError::NonFiniteParcel { id, x, y });
        }
        Ok(())
    }
}

impl Model for Ddpm {
    /// One step of the DDPM, the algorithm of the module's header.
    fn step(&mut self, dt: f64) -> Result<StepReport, ModelError> {
        let (mut clock, mut times) = (Stopwatch::start(), StageTimes::default());
        // 1. Parcels → grid, and the pressure gradient the solids feel at tⁿ; the KTGF
        // fields of the smoothed solids.
        self.deposit();
        clock.lap(&mut times, DEPOSIT);
        self.smooth();
        self.parcel_pressure_gradient(false);
        clock.lap(&mut times, SMOOTHING);
        self.ktgf_terms(dt);
        clock.lap(&mut times, KTGF);
        // 2. Implicit drag, linearised: β̃ and ũ_old per parcel, deposited to the faces;
        // with `mid-step`, the α_g the gas sees from the parcels half a step ahead.
        self.drag_coupling(dt);
        clock.lap(&mut times, DRAG);
        let mid = self.solids.gas_alpha_at == GasAlphaAt::MidStep;
        if mid {
            self.deposit_ahead(dt);
            clock.lap(&mut times, DEPOSIT);
            self.smooth_ahead();
            clock.lap(&mut times, SMOOTHING);
        }
        // 3. The gas (timed by its stages), Θ_p beside its pressure solve.
        let gas = self.gas_step(dt, mid, &mut times)?;
        clock.take();
        // 4. Parcel velocities with the new gas, then positions, outlets, injection.
        let parcels = self.parcels.len();
        self.push(dt, mid)?;
        clock.lap(&mut times, PUSH);
        self.last = StepReport {
            pressure_iterations: gas.pressure_iterations,
            momentum_iterations: gas.momentum_iterations[0] + gas.momentum_iterations[1],
            times,
            parcels,
        };
        Ok(self.last)
    }

    fn monitors(&self) -> Vec<Monitor> {
        let g = &self.gas.grid;
        let area = g.lx() * g.ly();
        let p = &self.parcels;
        let mom = p.momentum();
        let std = |f: &CellField| {
            let m = f.mean();
            (f.data.iter().map(|a| (a - m).powi(2)).sum::<f64>() / f.data.len() as f64).sqrt()
        };
        let mut m = gas_monitors(&self.gas, self.continuity_residual, &self.last);
        m.extend([
            Monitor::value("solids_flux_kg_m2s", mom[1] / area),
            Monitor::value("alpha_std", std(&self.alpha_s)),
            Monitor::value("alpha_std_raw", std(&self.alpha_s_raw)),
            Monitor::value(
                "alpha_s_max",
                self.alpha_s.data.iter().fold(0.0, |a: f64, b| a.max(*b)),
            ),
            Monitor::value("alpha_s_mean", self.alpha_s.mean()),
            Monitor::value("parcels", p.len() as f64),
            Monitor::value("solids_mass_kg_m", p.total_mass()),
            Monitor::value("grid_minus_parcel_volume_rel", self.smoothing_volume_error),
            Monitor::count("solids_mass_out_kg_m", self.counters.mass_out),
            Monitor::count("alpha_cap_count", self.counters.alpha_cap as f64),
            Monitor::count(
                "drag_alpha_floor_count",
                self.counters.drag_alpha_floor as f64,
            ),
            Monitor::value("theta_mass_avg_m2_s2", self.theta_mass_average()),
            Monitor::value("theta_parcel_avg_m2_s2", self.theta_parcel_average()),
            Monitor::value(
                "granular_sound_speed_max_m_s",
                self.ktgf_fields.sound_speed_max,
            ),
            Monitor::count("g0_cap_count", self.counters.g0_cap as f64),
            Monitor::count("theta_clip_count", self.counters.theta_clip as f64),
            Monitor::count("dt_reduced_steps", self.counters.dt_reduced as f64),
        ]);
        m
    }

    fn gas(&self) -> &GasSolver {
        &self.gas
    }

    fn max_dt(&self) -> Option<f64> {
        let c = self.ktgf_fields.sound_speed_max;
        (self.ktgf.is_some() && c > 0.0)
            .then(|| self.granular_cfl * self.gas.grid.dx.min(self.gas.grid.dy) / c)
    }

    fn note_reduced_step(&mut self) {
        self.counters.dt_reduced += 1;
    }

    fn output_fields(&self) -> Vec<OutputField> {
        let mut f = super::gas_only::gas_output_fields(&self.gas);
        let us: Vec<[f64; 2]> = self.us[0]
            .data
            .iter()
            .zip(&self.us[1].data)
            .map(|(a, b)| [*a, *b])
            .collect();
        f.insert(0, OutputField::Scalar("alpha_s", self.alpha_s.data.clone()));
        f.extend([
            OutputField::Scalar("alpha_s_raw", self.alpha_s_raw.data.clone()),
            OutputField::Vector("solids_velocity_m_s", us),
            OutputField::Scalar("parcels_per_cell", self.count.clone()),
        ]);
        if self.ktgf.is_some() {
            let k = &self.ktgf_fields;
            f.extend([
                OutputField::Scalar("theta_m2_s2", k.theta.data.clone()),
                OutputField::Scalar("solids_pressure_pa", k.pressure.data.clone()),
                OutputField::Scalar("theta_production_w_m3", k.production.data.clone()),
            ]);
        }
        f
    }

    fn output_points(&self, every: usize) -> Option<PointOutput> {
        let p = &self.parcels;
        let idx: Vec<usize> = (0..p.len()).step_by(every.max(1)).collect();
        let f = |a: &[f64]| idx.iter().map(|&k| a[k]).collect::<Vec<_>>();
        Some(PointOutput {
            positions: idx.iter().map(|&k| [p.x[k], p.y[k]]).collect(),
            vectors: vec![("velocity", idx.iter().map(|&k| [p.u[k], p.v[k]]).collect())],
            scalars: vec![
                ("theta", f(&p.theta)),
                ("diameter", f(&p.d)),
                ("weight", f(&p.weight)),
            ],
            integers: vec![
                ("tag", idx.iter().map(|&k| p.tag[k] as i64).collect()),
                ("id", idx.iter().map(|&k| p.id[k] as i64).collect()),
            ],
        })
    }

    fn save_state(&self, w: &mut StateWriter) {
        self.gas.save_state(w);
        let p = &self.parcels;
        for f in [&p.x, &p.y, &p.u, &p.v, &p.d, &p.rho, &p.weight, &p.theta] {
            w.f64s(f);
        }
        w.u32s(&p.tag);
        w.u64s(&p.id);
        w.f64s(&self.patch_carry);
        w.f64s(&self.k_cell);
        let c = &self.counters;
        w.u64s(&[
            self.step,
            self.next_id,
            c.alpha_cap,
            c.drag_alpha_floor,
            c.g0_cap,
            c.theta_clip,
            c.dt_reduced,
            c.parcels_out,
            c.parcels_in,
        ]);
        w.f64s(&[c.mass_out, c.mass_in, self.ktgf_fields.sound_speed_max]);
    }

    fn load_state(&mut self, r: &mut StateReader) -> Result<(), StateError> {
        self.gas.load_state(r)?;
        let p = &mut self.parcels;
        for f in [
            &mut p.x,
            &mut p.y,
            &mut p.u,
            &mut p.v,
            &mut p.d,
            &mut p.rho,
            &mut p.weight,
            &mut p.theta,
        ] {
            r.f64s(f, None, "parcels")?;
        }
        r.u32s(&mut p.tag)?;
        r.u64s(&mut p.id)?;
        let n = p.x.len();
        if [
            p.y.len(),
            p.u.len(),
            p.v.len(),
            p.d.len(),
            p.rho.len(),
            p.weight.len(),
            p.theta.len(),
            p.tag.len(),
            p.id.len(),
        ]
        .iter()
        .any(|&l| l != n)
        {
            return Err(StateError("the parcel arrays differ in length".into()));
        }
        p.refresh_volumes();
        let np = self.patch_carry.len();
        r.f64s(&mut self.patch_carry, Some(np), "injection patches")?;
        let nc = self.k_cell.len();
        r.f64s(&mut self.k_cell, Some(nc), "K_gs")?;
        let mut u = Vec::new();
        r.u64s(&mut u)?;
        let mut f = Vec::new();
        r.f64s(&mut f, Some(3), "counters")?;
        let [
            step,
            next_id,
            alpha_cap,
            drag_alpha_floor,
            g0_cap,
            theta_clip,
            dt_reduced,
            parcels_out,
            parcels_in,
        ] = u.try_into().map_err(|_| StateError("counters".into()))?;
        self.step = step;
        self.next_id = next_id;
        self.counters = DdpmCounters {
            alpha_cap,
            drag_alpha_floor,
            g0_cap,
            theta_clip,
            dt_reduced,
            parcels_out,
            parcels_in,
            mass_out: f[0],
            mass_in: f[1],
        };
        self.ktgf_fields.sound_speed_max = f[2];
        Ok(())
    }
}

/// ∇̄p − (0, G) per cell into `[px, py]`: the mean of the cell's two face gradients on
/// each axis, a boundary face taking the gradient of its inner neighbour. The rows in
/// parallel (every cell from the pressure alone); each row's inner cells' x-component
/// and every cell's y-component on slices of one length (the rows of the y-faces fixed
/// for the row), so that the loops run four wide, with the arithmetic of the
/// cell-by-cell formulas (`tests::pressure_gradient_is_the_cell_by_cell_formulas`).
fn cell_pressure_gradient(
    g: &Grid,
    bc: &Boundaries,
    p: &CellField,
    g_mean: f64,
    [px, py]: [&mut [f64]; 2],
) {
    let gx = |i: usize, j: usize| {
        let (ie, iw) = face_cells(i, g.nx, bc.periodic_x());
        (p.at(ie, j) - p.at(iw, j)) / g.dx
    };
    (px.par_chunks_mut(g.nx), py.par_chunks_mut(g.nx))
        .into_par_iter()
        .with_min_len(ROWS_MIN)
        .enumerate()
        .for_each(|(j, (px, py))| {
            let nx = g.nx;
            for i in [0, nx - 1] {
                px[i] = 0.5 * (gx(i, j) + gx(i + 1, j));
            }
            let m = nx.saturating_sub(2);
            let row = |jj: usize| &p.data[nx * jj..nx * (jj + 1)];
            let pr = row(j);
            let (pw, pc, pe) = (&pr[..m], &pr[1..1 + m], &pr[2..2 + m]);
            let out = &mut px[1..1 + m];
            for i in 0..m {
                out[i] = 0.5 * ((pc[i] - pw[i]) / g.dx + (pe[i] - pc[i]) / g.dx);
            }
            // ∂p/∂y − G on the faces below and above.
            let rows_y = |jj: usize| {
                let (jn, js) = face_cells(jj, g.ny, bc.periodic_y());
                (row(jn), row(js))
            };
            let ((n0, s0), (n1, s1)) = (rows_y(j), rows_y(j + 1));
            let py = &mut py[..nx];
            for i in 0..nx {
                py[i] =
                    0.5 * (((n0[i] - s0[i]) / g.dy - g_mean) + ((n1[i] - s1[i]) / g.dy - g_mean));
            }
        });
}

/// The two cells across face k of an axis of n cells (face k lies below, or west of,
/// cell k), the upper first: wrapped at a periodic seam, or, beside a wall, those of the
/// first or last inner face.
#[inline(always)]
fn face_cells(k: usize, n: usize, periodic: bool) -> (usize, usize) {
    let hi = if periodic {
        crate::grid::wrap_once(k, n)
    } else {
        k.clamp(1, n - 1)
    };
    (hi, if hi == 0 { n - 1 } else { hi - 1 })
}

#[cfg(test)]
mod tests;
