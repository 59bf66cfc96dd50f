//! The granular layer on the grid (MODEL.md Sections 2–4), shared by the solids
//! models: from the solids volume fraction α_s, velocity u_s and granular temperature Θ
//! per cell, the KTGF solids stress (9), its divergence as the acceleration of the
//! solids on the faces (8), and the terms of the granular-energy equation (10)/(11):
//!
//! ```text
//! τ_s = −p_s I + τ′,   τ′ = α_s μ_s (∇u_s + ∇u_sᵀ) + α_s (λ_s − ⅔μ_s)(∇·u_s) I
//! generation  (−p_s I + τ′):∇u_s        dissipation  γ_Θ = c_γ Θ^{3/2}
//! conduction  ∇·(k_Θ∇Θ) = a − b Θ_c     force  (∇·τ_s)/(α_s ρ_s) on the faces
//! ```
//!
//! One evaluation ([`KtgfFields::update`]) goes in named parts, each in its file:
//! 1. [`gradients`]: cell-centred velocity gradients (central, one-sided beside a
//!    wall; a neighbour without solids contributes the centre's velocity, so there is
//!    no gradient towards empty space);
//! 2. [`closures`]: per cell the Θ the closures use (given, or the algebraic root),
//!    p_s, τ′, the generation (the full (−p_s I + τ′):∇u_s whatever force acts), the
//!    dissipation coefficient, the conductivity, ν = α_s(2μ_s + λ_s) and the largest
//!    granular sound speed;
//! 3. [`conduction`]: ∇·(k_Θ∇Θ) with face conductivities (the mean of the two cells),
//!    no flux through walls or into cells without solids, kept as the inflow a from the
//!    neighbours and the coefficient b of the cell's own Θ;
//! 4. [`force`]: the force density on each face over α_s,f ρ_s, and per cell the mean
//!    of its two faces on each axis (which keeps the stress an internal force of the
//!    solids);
//! 5. [`implicit`]: with [`ViscousStress::Implicit`], the cell accelerations made
//!    implicit in the viscous operator.
//!
//! The DDPM carries the cell terms to its parcels (`models::ddpm`); a two-fluid model
//! takes the same cell and face terms into its own equations.

use serde::Deserialize;

use crate::boundary::Boundaries;
use crate::closures::ktgf::Ktgf;
use crate::fields::{CellField, XFaceField, YFaceField};
use crate::grid::{Grid, wrap_once};

mod closures;
mod conduction;
mod force;
mod gradients;
mod implicit;

use gradients::axis_neighbours;
use implicit::ImplicitViscous;

/// How the granular temperature the closures use is found (MODEL.md 3a or 3b).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ThetaModel {
    /// Transported by the solids model (on the parcels, or by the TFM's equation (10))
    /// and given to the fields.
    Transported,
    /// The algebraic root of the local balance of generation, dissipation and damping
    /// (3b), per cell.
    Algebraic,
}

/// Which part of the solids stress acts on the solids.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolidsForce {
    /// −∇p_s alone.
    PressureOnly,
    /// The full ∇·τ_s, p_s and the viscous stress.
    FullStress,
}

/// How the viscous part of the solids stress acts on the solids in a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ViscousStress {
    /// The whole stress of the start of the step (the study's).
    #[default]
    Explicit,
    /// The cell accelerations a (the explicit stress's) replaced by a′ solving
    /// (α_c ρ_s − Δt L) a′ = α_c ρ_s a, L the compact five-point form of the viscous
    /// operator ∇·(ν∇·), ν = α_s(2μ_s + λ_s): its stiff part taken on the change of
    /// velocity Δt a′ at the end of the step (backward Euler). The same a where
    /// Δt ν/(α_s ρ_s h²) is small; bounded where it is not (the dilute cells), so
    /// that the step is not limited by the viscous diffusion
    /// ([`KtgfFields::update`]). Stable half a step ahead at 4e-4 and 6e-4 s on the
    /// study's riser, where the explicit stress runs away from 3.5e-4 s on, but not
    /// converged there.
    /// An addition to MODEL.md, which takes the stress explicitly: the production of Θ
    /// stays τ_s:∇u_s of the start of the step (the viscous work of the implicit part is
    /// not given to Θ; first order in Δt).
    Implicit,
}

/// The KTGF settings of a case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KtgfSettings {
    pub theta: ThetaModel,
    pub force: SolidsForce,
    pub closures: Ktgf,
    /// Keep the interphase damping −3K_gsΘ in the algebraic form (as the commercial
    /// code does).
    pub algebraic_damping: bool,
    /// Granular temperatures are clipped to this (m²/s²; a named limiter).
    pub theta_max: f64,
    pub viscous_stress: ViscousStress,
}

/// The KTGF fields of one step.
#[derive(Debug, Clone)]
pub struct KtgfFields {
    /// The granular temperature the closures use (transported grid field, or the
    /// algebraic one), m²/s².
    pub theta: CellField,
    pub pressure: CellField,
    /// τ_s : ∇u_s per cell (W/m³), full stress.
    pub production: CellField,
    /// The conduction ∇·(k_Θ ∇Θ) per cell split as a − b Θ_c: the inflow
    /// a = Σ_f κ_f Θ_nb(f) (W/m³) and the coefficient b = Σ_f κ_f (W/m³ per m²/s²),
    /// κ_f = ½(k_c + k_nb)/h² over the faces that conduct, so that the parcels can take
    /// the outflow b Θ_p implicitly.
    pub conduction_inflow: CellField,
    pub conduction_coefficient: CellField,
    /// γ_Θ / Θ^{3/2} per cell.
    pub dissipation_coefficient: CellField,
    /// Acceleration of the solids by the KTGF force on the faces (m/s²).
    pub accel_x: XFaceField,
    pub accel_y: YFaceField,
    /// The same per cell, x and y: the mean of the cell's two faces on each axis
    /// (what the parcels feel, through the transposes of their deposition).
    pub accel_cell: [Vec<f64>; 2],
    /// Largest granular sound speed over cells with solids (m/s).
    pub sound_speed_max: f64,
    /// Cells whose α_s exceeded the g0 cap in this evaluation.
    pub g0_capped: u64,
    /// Cells whose algebraic Θ was clipped at θ_max.
    pub theta_clipped: u64,
    /// CG iterations of the implicit viscous stress in this evaluation, both components
    /// ([`ViscousStress::Implicit`]; 0 otherwise).
    pub viscous_iterations: usize,
    grad: [Vec<f64>; 4],
    tau: [Vec<f64>; 3],
    conductivity: Vec<f64>,
    /// ν = α_s(2μ_s + λ_s) per cell (Pa·s), the implicit viscous operator's coefficient.
    visc: Vec<f64>,
    /// g0 per cell, found a block of rows at a time ([`Ktgf::g0_into`]).
    g0: Vec<f64>,
    implicit: ImplicitViscous,
}

impl KtgfFields {
    pub fn new(g: &Grid) -> Self {
        let n = g.n_cells();
        KtgfFields {
            theta: CellField::new(g, 0.0),
            pressure: CellField::new(g, 0.0),
            production: CellField::new(g, 0.0),
            conduction_inflow: CellField::new(g, 0.0),
            conduction_coefficient: CellField::new(g, 0.0),
            dissipation_coefficient: CellField::new(g, 0.0),
            accel_x: XFaceField::new(g, 0.0),
            accel_y: YFaceField::new(g, 0.0),
            accel_cell: [vec![0.0; n], vec![0.0; n]],
            sound_speed_max: 0.0,
            g0_capped: 0,
            theta_clipped: 0,
            viscous_iterations: 0,
            grad: std::array::from_fn(|_| vec![0.0; n]),
            tau: std::array::from_fn(|_| vec![0.0; n]),
            conductivity: vec![0.0; n],
            visc: vec![0.0; n],
            g0: vec![0.0; n],
            implicit: ImplicitViscous::default(),
        }
    }

    /// Evaluates the fields from α_s, u_s = (us, vs) and — for the transported variants —
    /// the grid Θ; `k_gs` per cell enters the algebraic Θ's damping. `dt` is the step
    /// the accelerations act over ([`ViscousStress::Implicit`] alone reads it).
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        g: &Grid,
        bc: &Boundaries,
        set: &KtgfSettings,
        alpha: &CellField,
        us: &CellField,
        vs: &CellField,
        theta: &CellField,
        k_gs: &[f64],
        dt: f64,
    ) {
        self.velocity_gradients(g, bc, alpha, us, vs);
        self.cell_closures(g, set, alpha, theta, k_gs);
        self.conduction_split(g, bc, alpha);
        self.face_accelerations(g, bc, set, alpha);
        self.cell_accelerations(g);
        self.viscous_iterations = 0;
        if set.force == SolidsForce::FullStress && set.viscous_stress == ViscousStress::Implicit {
            let op = &mut self.implicit;
            op.set(g, bc, &alpha.data, &self.visc, set.closures.rho, dt);
            self.viscous_iterations = op.solve(&mut self.accel_cell);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closures::ktgf::{Conductivity, RadialDistribution, Viscosity};
    use crate::parcels::random::{Purpose, Stream};
    use conduction::conduction;
    use gradients::gradient;
    use std::f64::consts::PI;

    fn settings(viscous_stress: ViscousStress) -> KtgfSettings {
        KtgfSettings {
            theta: ThetaModel::Transported,
            force: SolidsForce::FullStress,
            closures: Ktgf {
                restitution: 0.9,
                alpha_max: 0.63,
                g0_alpha_cap: 0.99 * 0.63,
                radial: RadialDistribution::LunEtAl,
                viscosity: Viscosity::Gidaspow,
                conductivity: Conductivity::Gidaspow,
                rho: 1500.0,
                d: 100e-6,
            },
            algebraic_damping: true,
            theta_max: 1.0,
            viscous_stress,
        }
    }

    /// The fields of [`KtgfFields::update`] computed cell by cell and face by face in
    /// the plain form of each formula (every cell through `gradient` and `conduction`
    /// with its wrapped neighbours, the closures through [`Ktgf::at`], the face
    /// accelerations with their branches): the reference the vectorised loops of
    /// `update` must give bit for bit.
    #[allow(clippy::type_complexity, clippy::too_many_arguments)]
    fn reference(
        g: &Grid,
        bc: &Boundaries,
        set: &KtgfSettings,
        alpha: &CellField,
        us: &CellField,
        vs: &CellField,
        theta: &CellField,
        k_gs: &[f64],
    ) -> (Vec<Vec<f64>>, Vec<f64>, Vec<f64>, f64, u64) {
        let k = &set.closures;
        let (nx, ny) = (g.nx, g.ny);
        let (px, py) = (bc.periodic_x(), bc.periodic_y());
        let n = g.n_cells();
        let nb = axis_neighbours;
        let mut grad = vec![[0.0; 4]; n];
        for j in 0..ny {
            let (js, jn, fy) = nb(j, ny, py);
            for i in 0..nx {
                let c = g.cell(i, j);
                grad[c] = gradient(
                    g,
                    alpha,
                    us,
                    vs,
                    c,
                    nb(i, nx, px),
                    [nx * js, nx * jn],
                    i,
                    fy,
                );
            }
        }
        let (mut th_f, mut ps_f, mut prod, mut diss, mut cond, mut visc) = (
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
            vec![0.0; n],
        );
        let mut tau = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        let (mut cmax, mut g0c) = (0.0f64, 0);
        for c in 0..n {
            let a = alpha.data[c];
            let [ux, uy, vx, vy] = grad[c];
            let div = ux + vy;
            let shear = 2.0 * (ux * ux + vy * vy) + (uy + vx) * (uy + vx);
            if a > k.g0_alpha_cap {
                g0c += 1;
            }
            let th = if set.theta == ThetaModel::Transported {
                theta.data[c]
            } else {
                k.algebraic_theta(a, shear, div, k_gs[c], set.algebraic_damping)
                    .min(set.theta_max)
            };
            th_f[c] = th;
            let at = k.at(a);
            let sq = th.max(0.0).sqrt();
            let ps = at.pressure_coefficient() * th;
            let mu = at.mu_coefficient() * sq;
            let lam = at.lambda_coefficient() * sq;
            let bulk = a * (lam - 2.0 / 3.0 * mu) * div;
            let t = [
                a * mu * 2.0 * ux + bulk,
                a * mu * 2.0 * vy + bulk,
                a * mu * (uy + vx),
            ];
            for d in 0..3 {
                tau[d][c] = t[d];
            }
            ps_f[c] = ps;
            prod[c] = -ps * div + t[0] * ux + t[1] * vy + t[2] * (uy + vx);
            diss[c] = at.dissipation_coefficient();
            cond[c] = at.conductivity(th);
            visc[c] = a * (2.0 * mu + lam);
            if a > 0.0 {
                cmax = cmax.max(at.sound_speed_squared(th));
            }
        }
        let (mut inflow, mut coefficient) = (vec![0.0; n], vec![0.0; n]);
        let h = [g.dx, g.dx, g.dy, g.dy];
        for j in 0..ny {
            for i in 0..nx {
                let c = g.cell(i, j);
                let across = [
                    (px || i > 0, g.cell(if i > 0 { i - 1 } else { nx - 1 }, j)),
                    (
                        px || i + 1 < nx,
                        g.cell(if i + 1 < nx { i + 1 } else { 0 }, j),
                    ),
                    (py || j > 0, g.cell(i, if j > 0 { j - 1 } else { ny - 1 })),
                    (
                        py || j + 1 < ny,
                        g.cell(i, if j + 1 < ny { j + 1 } else { 0 }),
                    ),
                ];
                (inflow[c], coefficient[c]) = conduction(alpha, &th_f, &cond, c, across, h);
            }
        }
        let full = set.force == SolidsForce::FullStress;
        let accel = |a: usize, b: usize, h: f64, tn: &[f64], dtxy: f64| {
            let mut f = -(ps_f[b] - ps_f[a]) / h;
            if full {
                f += (tn[b] - tn[a]) / h + dtxy;
            }
            let af = 0.5 * (alpha.data[a] + alpha.data[b]);
            if af > 1e-12 { f / (af * k.rho) } else { 0.0 }
        };
        let (mut ax, mut ay) = (vec![0.0; (nx + 1) * ny], vec![0.0; nx * (ny + 1)]);
        for j in 0..ny {
            let (js, jn, fy) = nb(j, ny, py);
            let dy = |i: usize| (tau[2][nx * jn + i] - tau[2][nx * js + i]) / (fy * g.dy);
            for f in 0..=nx {
                // The seam's faces (0 and nx, one face) lie between the last cell and the
                // first.
                let (l, r) = if f == 0 || f == nx {
                    (nx - 1, 0)
                } else {
                    (f - 1, f)
                };
                let inside = f > 0 && f < nx;
                ax[f + (nx + 1) * j] = if inside || px {
                    let dtxy = if full { 0.5 * (dy(l) + dy(r)) } else { 0.0 };
                    accel(nx * j + l, nx * j + r, g.dx, &tau[0], dtxy)
                } else {
                    0.0
                };
            }
        }
        for j in 0..=ny {
            let rows = if j > 0 && j < ny {
                Some((j - 1, j))
            } else if py {
                Some((ny - 1, 0))
            } else {
                None
            };
            let Some((sj, nj)) = rows else { continue };
            for i in 0..nx {
                let (iw, ie, fx) = nb(i, nx, px);
                let dx = |r: usize| (tau[2][r + ie] - tau[2][r + iw]) / (fx * g.dx);
                let dtxy = if full {
                    0.5 * (dx(nx * sj) + dx(nx * nj))
                } else {
                    0.0
                };
                ay[i + nx * j] = accel(nx * sj + i, nx * nj + i, g.dy, &tau[1], dtxy);
            }
        }
        let mut fields = vec![th_f, ps_f, prod, diss, cond, visc, inflow, coefficient];
        fields.extend(tau);
        for d in 0..4 {
            fields.push(grad.iter().map(|g4| g4[d]).collect());
        }
        (fields, ax, ay, cmax.sqrt(), g0c)
    }

    /// `update`'s fields are the cell-by-cell formulas bit for bit (see [`reference`]),
    /// on a random field with empty cells and cells past the g0 cap, on grids periodic
    /// on both axes, with walls on the sides, and with walls all round; for the three
    /// variants, and for a radial distribution other than Lun et al.'s.
    #[test]
    fn update_is_the_cell_by_cell_formulas() {
        let (nx, ny, h) = (13, 11, 1.5e-3);
        let g = Grid::new(nx, ny, nx as f64 * h, ny as f64 * h);
        let mut rng = Stream::new(11, Purpose::InitialPositions, 0);
        let mut rnd = || rng.uniform();
        let mut fields = [0; 5].map(|_| CellField::new(&g, 0.0));
        let mut k_gs = vec![0.0; g.n_cells()];
        for c in 0..g.n_cells() {
            let x = rnd();
            fields[0].data[c] = if x < 0.15 {
                0.0
            } else if x < 0.2 {
                0.625
            } else {
                0.5 * rnd()
            };
            for f in 1..4 {
                fields[f].data[c] = rnd() - 0.5;
            }
            fields[3].data[c] = 0.05 * rnd();
            k_gs[c] = 1e4 * rnd();
        }
        let [a_f, us, vs, th, _] = &fields;
        for bc in Boundaries::three_kinds() {
            // The three combinations the DDPM's variants use.
            for (theta_model, force) in [
                (ThetaModel::Transported, SolidsForce::FullStress),
                (ThetaModel::Transported, SolidsForce::PressureOnly),
                (ThetaModel::Algebraic, SolidsForce::PressureOnly),
            ] {
                for radial in [
                    RadialDistribution::LunEtAl,
                    RadialDistribution::CarnahanStarling,
                ] {
                    let mut set = settings(ViscousStress::Explicit);
                    (set.theta, set.force) = (theta_model, force);
                    set.closures.radial = radial;
                    let mut f = KtgfFields::new(&g);
                    f.update(&g, &bc, &set, a_f, us, vs, th, &k_gs, 1e-4);
                    let (want, ax, ay, c, g0c) = reference(&g, &bc, &set, a_f, us, vs, th, &k_gs);
                    let got = [
                        &f.theta.data,
                        &f.pressure.data,
                        &f.production.data,
                        &f.dissipation_coefficient.data,
                        &f.conductivity,
                        &f.visc,
                        &f.conduction_inflow.data,
                        &f.conduction_coefficient.data,
                        &f.tau[0],
                        &f.tau[1],
                        &f.tau[2],
                        &f.grad[0],
                        &f.grad[1],
                        &f.grad[2],
                        &f.grad[3],
                    ];
                    let same = |a: &[f64], b: &[f64]| {
                        a.len() == b.len()
                            && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
                    };
                    for (k, (got, want)) in got.iter().zip(&want).enumerate() {
                        assert!(
                            same(got, want),
                            "field {k}, {bc:?}, {theta_model:?} {force:?}, {radial:?}"
                        );
                    }
                    assert!(
                        same(&f.accel_x.data, &ax),
                        "x-faces, {bc:?}, {theta_model:?} {force:?}"
                    );
                    assert!(
                        same(&f.accel_y.data, &ay),
                        "y-faces, {bc:?}, {theta_model:?} {force:?}"
                    );
                    assert_eq!(f.sound_speed_max.to_bits(), c.to_bits());
                    assert_eq!(f.g0_capped, g0c);
                }
            }
        }
    }

    /// A shear wave u_s = U sin(k y) in uniform α_s and Θ on a periodic grid: the
    /// explicit stress gives the cells accelerations a ∝ sin(k y), and the implicit
    /// form must scale them by the symbol of its operator, a′ = a α ρ / (α ρ + 4 ν Δt
    /// sin²(k h/2)/h²), ν = α(2μ + λ): a discrete Fourier mode of (α ρ − Δt L) a′ = α ρ a.
    /// Checked in every cell to 1e-7 of the largest a (the CG stops at 1e-8 of ‖b‖), at a
    /// step where the factor is below 0.3 and at one where it is above 1 − 1e-4; and the
    /// v-component, zero, stays zero.
    #[test]
    fn implicit_viscous_stress_scales_a_shear_wave_by_its_symbol() {
        let (nx, ny, h) = (8, 32, 1.5e-3);
        let g = Grid::new(nx, ny, nx as f64 * h, ny as f64 * h);
        let bc = Boundaries::periodic();
        let (alpha, theta, u0) = (0.05, 1.0, 0.3);
        let kw = 2.0 * PI * 12.0 / g.ly();
        let a_f = CellField::new(&g, alpha);
        let th = CellField::new(&g, theta);
        let mut us = CellField::new(&g, 0.0);
        for j in 0..ny {
            for i in 0..nx {
                us.set(i, j, u0 * (kw * (j as f64 + 0.5) * h).sin());
            }
        }
        let vs = CellField::new(&g, 0.0);
        let k_gs = vec![0.0; g.n_cells()];
        let run = |set: &KtgfSettings, dt: f64| {
            let mut f = KtgfFields::new(&g);
            f.update(&g, &bc, set, &a_f, &us, &vs, &th, &k_gs, dt);
            f
        };
        let explicit = run(&settings(ViscousStress::Explicit), 1e-3);
        let k = settings(ViscousStress::Explicit).closures;
        let nu = alpha * (2.0 * k.mu(alpha, theta) + k.lambda(alpha, theta));
        let amax = explicit.accel_cell[0]
            .iter()
            .fold(0.0f64, |m, a| m.max(a.abs()));
        assert!(amax > 0.0);
        for dt in [1e-2, 1e-8] {
            let implicit = run(&settings(ViscousStress::Implicit), dt);
            let r = 4.0 * nu * dt * (0.5 * kw * h).sin().powi(2) / (h * h);
            let factor = alpha * 1500.0 / (alpha * 1500.0 + r);
            println!(
                "dt {dt:e}: factor {factor:.6}, {} CG iterations",
                implicit.viscous_iterations
            );
            assert!(if dt > 1e-6 {
                factor < 0.3
            } else {
                factor > 0.9999
            });
            for c in 0..g.n_cells() {
                let want = factor * explicit.accel_cell[0][c];
                let got = implicit.accel_cell[0][c];
                assert!(
                    (got - want).abs() <= 1e-7 * amax,
                    "dt {dt:e}, cell {c}: a′ {got:e}, want {want:e}"
                );
                assert_eq!(implicit.accel_cell[1][c], 0.0);
            }
        }
    }

    /// In a field of clusters and empty cells (α_s from 0 to 0.4, random velocities and
    /// Θ), on a grid with walls on two sides, the implicit form keeps Σ α_c ρ a_c, the
    /// force the solids feel, to round-off; it does not add energy: Σ α_c (Δt a′_c)² ≤
    /// Σ α_c (Δt a_c)² (A = D − Δt L with L symmetric and negative semidefinite makes
    /// D^{-1}A's inverse a contraction in the norm of D = α ρ); and at a long step it
    /// takes the dilute cells' accelerations down by more than ten times.
    #[test]
    fn implicit_viscous_stress_keeps_the_force_and_bounds_the_dilute_cells() {
        let (nx, ny, h) = (20, 30, 1.5e-3);
        let g = Grid::new(nx, ny, nx as f64 * h, ny as f64 * h);
        let bc = Boundaries {
            left: crate::boundary::Boundary::NoSlipWall,
            right: crate::boundary::Boundary::NoSlipWall,
            ..Boundaries::periodic()
        };
        let mut rng = Stream::new(7, Purpose::InitialPositions, 0);
        let mut rnd = || rng.uniform();
        let (mut a_f, mut us, mut vs, mut th) = (
            CellField::new(&g, 0.0),
            CellField::new(&g, 0.0),
            CellField::new(&g, 0.0),
            CellField::new(&g, 0.0),
        );
        for c in 0..g.n_cells() {
            let x = rnd();
            a_f.data[c] = if x < 0.2 {
                0.0
            } else if x < 0.5 {
                1e-4 * rnd()
            } else {
                0.4 * rnd()
            };
            us.data[c] = rnd() - 0.5;
            vs.data[c] = rnd() - 0.5;
            th.data[c] = 0.05 * rnd();
        }
        let k_gs = vec![0.0; g.n_cells()];
        let rho = 1500.0;
        let dt = 1e-3;
        let run = |viscous: ViscousStress| {
            let mut f = KtgfFields::new(&g);
            f.update(&g, &bc, &settings(viscous), &a_f, &us, &vs, &th, &k_gs, dt);
            f
        };
        let (ex, im) = (run(ViscousStress::Explicit), run(ViscousStress::Implicit));
        assert!(im.viscous_iterations > 0);
        for d in 0..2 {
            let force = |a: &[f64]| -> (f64, f64) {
                let terms = (0..g.n_cells()).map(|c| a_f.data[c] * rho * a[c]);
                (terms.clone().sum(), terms.map(f64::abs).sum())
            };
            let ((fe, scale), (fi, _)) = (force(&ex.accel_cell[d]), force(&im.accel_cell[d]));
            assert!(
                (fi - fe).abs() <= 1e-12 * scale,
                "component {d}: {fi:e} against {fe:e}"
            );
            let energy = |a: &[f64]| -> f64 {
                (0..g.n_cells())
                    .map(|c| a_f.data[c] * (dt * a[c]).powi(2))
                    .sum()
            };
            assert!(energy(&im.accel_cell[d]) <= energy(&ex.accel_cell[d]));
        }
        // What it takes off: the dilute cells' accelerations (α_s ≤ 1e-4, between
        // cells of any kind) are where the explicit stress is large.
        let dilute_max = |a: &[f64]| {
            (0..g.n_cells())
                .filter(|&c| a_f.data[c] > 0.0 && a_f.data[c] <= 1e-4)
                .map(|c| a[c].abs())
                .fold(0.0f64, f64::max)
        };
        println!(
            "largest |a| of a dilute cell: explicit {:.3e}, implicit {:.3e} m/s²; {} CG iterations",
            dilute_max(&ex.accel_cell[0]),
            dilute_max(&im.accel_cell[0]),
            im.viscous_iterations
        );
        assert!(dilute_max(&im.accel_cell[0]) < 0.1 * dilute_max(&ex.accel_cell[0]));
    }
}
