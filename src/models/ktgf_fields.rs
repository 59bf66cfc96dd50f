//! The KTGF fields on the grid (MODEL.md Sections 2–4), from the solids volume
//! fraction, velocity and granular temperature per cell: the solids stress (9), its
//! divergence as the acceleration of the solids on the faces (8), and the terms of the
//! granular-temperature equation (10)/(11). Shared by the DDPM variants; the TFM will
//! use the same fields.
//!
//! Discretisation: cell-centred velocity gradients (central, one-sided beside a
//! wall; a neighbour without solids contributes the centre's velocity, so there is no
//! gradient towards empty space); p_s and τ′ = α μ (∇u + ∇uᵀ) + α(λ − ⅔μ)(∇·u) I per cell; on an x-face between
//! cells L and R the force density is
//! −(p_R − p_L)/Δx + (τ′xx,R − τ′xx,L)/Δx + ½(∂τ′xy/∂y|_L + ∂τ′xy/∂y|_R) (and the same
//! for y), divided by α_s,f ρ_s, α_s,f = ½(α_s,L + α_s,R), for the acceleration (zero
//! on non-periodic boundary faces, where the walls act on the parcels directly); per
//! cell, the mean of its two faces on each axis, which is what the parcels feel (see
//! [`KtgfFields::accel_cell`]: it keeps the stress an internal force). The generation term is the
//! full τ_s:∇u_s in every variant; ∇·(k_Θ∇Θ) uses face conductivities (mean of the two
//! cells) and no flux through walls or into cells without solids, and is kept as the
//! inflow from the neighbours and the coefficient of the cell's own Θ, so that the
//! parcels take their outflow implicitly (`models::ddpm::theta_p`).

use rayon::prelude::*;

use serde::Deserialize;

use crate::boundary::Boundaries;
use crate::closures::ktgf::Ktgf;
use crate::fields::{CellField, XFaceField, YFaceField, span};
use crate::grid::{Grid, wrap_once};
use crate::models::ROWS_MIN;
use crate::solvers::poisson::PoissonSolver;

/// The DDPM variants of MODEL.md Section 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KtgfVariant {
    /// Algebraic Θ per cell (3b), force −∇p_s only (the commercial default).
    AlgebraicPressure,
    /// Θ transported on the parcels (3a), force −∇p_s only.
    TransportPressure,
    /// Θ transported on the parcels, full ∇·τ_s force (the improved DDPM, default).
    TransportFull,
}

impl KtgfVariant {
    pub fn transported(self) -> bool {
        !matches!(self, KtgfVariant::AlgebraicPressure)
    }

    pub fn full_stress(self) -> bool {
        matches!(self, KtgfVariant::TransportFull)
    }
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
    /// converged there (`results/dt-check/README.md`, "The viscous stress implicit").
    /// An addition to MODEL.md, which takes the stress explicitly: the production of Θ
    /// stays τ_s:∇u_s of the start of the step (the viscous work of the implicit part is
    /// not given to Θ; first order in Δt).
    Implicit,
}

/// The KTGF settings of a case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KtgfSettings {
    pub variant: KtgfVariant,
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
        let k = &set.closures;
        let (nx, ny) = (g.nx, g.ny);
        let (px, py) = (bc.periodic_x(), bc.periodic_y());
        let nb = axis_neighbours;
        // Each row's two end cells with `nb`, its inner ones with i ∓ 1 directly (what
        // `nb` gives them), through one body; the rows in parallel (every cell is
        // independent, so the bits do not depend on the threads).
        let inner = 1..nx.saturating_sub(1);
        {
            let [g0, g1, g2, g3] = &mut self.grad;
            (
                g0.par_chunks_mut(nx),
                g1.par_chunks_mut(nx),
                g2.par_chunks_mut(nx),
                g3.par_chunks_mut(nx),
            )
                .into_par_iter()
                .with_min_len(ROWS_MIN)
                .enumerate()
                .for_each(|(j, (r0, r1, r2, r3))| {
                    let (js, jn, fy) = nb(j, ny, py);
                    let rows = [nx * js, nx * jn];
                    let mut put = |i: usize, x: (usize, usize, f64)| {
                        let g4 = gradient(g, alpha, us, vs, g.cell(i, j), x, rows, i, fy);
                        (r0[i], r1[i], r2[i], r3[i]) = (g4[0], g4[1], g4[2], g4[3]);
                    };
                    for i in (0..nx).filter(|i| !inner.contains(i)) {
                        put(i, nb(i, nx, px));
                    }
                    // The inner cells: `gradient` with its neighbours at i ∓ 1, on slices
                    // of one length (a neighbour without solids gives the cell's own value,
                    // by a select), so that the loop runs four wide.
                    let m = inner.len();
                    let r = nx * j + 1;
                    let at = |f, o| span(f, o, m);
                    let (a, u, v) = (&alpha.data, &us.data, &vs.data);
                    let (uc, vc) = (at(u, r), at(v, r));
                    let [(aw, uw, vw), (ae, ue, ve), (as_, u_s, vs_), (an, un, vn)] =
                        [r - 1, r + 1, rows[0] + 1, rows[1] + 1]
                            .map(|o| (at(a, o), at(u, o), at(v, o)));
                    let (hx, hy) = (2.0 * g.dx, fy * g.dy);
                    let (r0, r1, r2, r3) = (
                        &mut r0[inner.clone()],
                        &mut r1[inner.clone()],
                        &mut r2[inner.clone()],
                        &mut r3[inner.clone()],
                    );
                    for i in 0..m {
                        let pick = |an: f64, fnb: f64, fc: f64| if an > 0.0 { fnb } else { fc };
                        r0[i] = (pick(ae[i], ue[i], uc[i]) - pick(aw[i], uw[i], uc[i])) / hx;
                        r1[i] = (pick(an[i], un[i], uc[i]) - pick(as_[i], u_s[i], uc[i])) / hy;
                        r2[i] = (pick(ae[i], ve[i], vc[i]) - pick(aw[i], vw[i], vc[i])) / hx;
                        r3[i] = (pick(an[i], vn[i], vc[i]) - pick(as_[i], vs_[i], vc[i])) / hy;
                    }
                });
        }
        // The closures cell by cell, over fixed blocks of rows in parallel (every cell
        // is independent; the counts and the maximum do not depend on the order).
        let block = 8 * nx;
        let transported = set.variant.transported();
        let grad = &self.grad;
        let [t0, t1, t2] = &mut self.tau;
        let (g0_capped, theta_clipped, cmax) = (
            self.theta.data.par_chunks_mut(block),
            t0.par_chunks_mut(block),
            t1.par_chunks_mut(block),
            t2.par_chunks_mut(block),
            self.pressure.data.par_chunks_mut(block),
            self.production.data.par_chunks_mut(block),
            self.dissipation_coefficient.data.par_chunks_mut(block),
            self.conductivity.par_chunks_mut(block),
            self.visc.par_chunks_mut(block),
            self.g0.par_chunks_mut(block),
        )
            .into_par_iter()
            .enumerate()
            .map(
                |(blk, (th_o, txx_o, tyy_o, txy_o, ps_o, prod_o, diss_o, cond_o, visc_o, g0_o))| {
                    let (mut g0c, mut clipped, mut cmax) = (0u64, 0u64, 0.0f64);
                    let (base, len) = (blk * block, th_o.len());
                    let a_b = &alpha.data[base..base + len];
                    k.g0_into(a_b, g0_o);
                    let [ux_b, uy_b, vx_b, vy_b] = [0, 1, 2, 3].map(|d| &grad[d][base..base + len]);
                    // Θ per cell (taken, or the algebraic root, which branches), then the
                    // closures in a loop of their own without a branch (the enums are the
                    // same for every cell), which runs four wide, then the largest sound
                    // speed, a running maximum in cell order.
                    for l in 0..len {
                        let a = a_b[l];
                        if a > k.g0_alpha_cap {
                            g0c += 1;
                        }
                        th_o[l] = if transported {
                            theta.data[base + l]
                        } else {
                            let [ux, uy, vx, vy] = [ux_b[l], uy_b[l], vx_b[l], vy_b[l]];
                            let div = ux + vy;
                            let shear = 2.0 * (ux * ux + vy * vy) + (uy + vx) * (uy + vx);
                            let th = k.algebraic_theta(
                                a,
                                shear,
                                div,
                                k_gs[base + l],
                                set.algebraic_damping,
                            );
                            if th > set.theta_max {
                                clipped += 1;
                            }
                            th.min(set.theta_max)
                        };
                    }
                    let (txx_o, tyy_o, txy_o) =
                        (&mut txx_o[..len], &mut tyy_o[..len], &mut txy_o[..len]);
                    let (ps_o, prod_o, diss_o) =
                        (&mut ps_o[..len], &mut prod_o[..len], &mut diss_o[..len]);
                    let (cond_o, visc_o, g0_o) =
                        (&mut cond_o[..len], &mut visc_o[..len], &g0_o[..len]);
                    for l in 0..len {
                        let a = a_b[l];
                        let [ux, uy, vx, vy] = [ux_b[l], uy_b[l], vx_b[l], vy_b[l]];
                        let div = ux + vy;
                        let th = th_o[l];
                        let at = k.at_g0(a, g0_o[l]);
                        let sq = th.max(0.0).sqrt();
                        let ps = at.pressure_coefficient() * th;
                        let mu = at.mu_coefficient() * sq;
                        let lam = at.lambda_coefficient() * sq;
                        let bulk = a * (lam - 2.0 / 3.0 * mu) * div;
                        let (txx, tyy, txy) = (
                            a * mu * 2.0 * ux + bulk,
                            a * mu * 2.0 * vy + bulk,
                            a * mu * (uy + vx),
                        );
                        txx_o[l] = txx;
                        tyy_o[l] = tyy;
                        txy_o[l] = txy;
                        ps_o[l] = ps;
                        prod_o[l] = -ps * div + txx * ux + tyy * vy + txy * (uy + vx);
                        diss_o[l] = at.dissipation_coefficient();
                        cond_o[l] = at.conductivity(th);
                        visc_o[l] = a * (2.0 * mu + lam);
                    }
                    for l in 0..len {
                        let a = a_b[l];
                        if a > 0.0 {
                            cmax = cmax.max(k.at_g0(a, g0_o[l]).sound_speed_squared(th_o[l]));
                        }
                    }
                    (g0c, clipped, cmax)
                },
            )
            .reduce(|| (0, 0, 0.0), |x, y| (x.0 + y.0, x.1 + y.1, x.2.max(y.2)));
        self.g0_capped = g0_capped;
        self.theta_clipped = theta_clipped;
        self.sound_speed_max = cmax.sqrt();
        // ∇·(k∇Θ) as inflow − coefficient × Θ_c, no flux through non-periodic sides; each
        // row's inner cells with their x-neighbours at c ∓ 1 directly; the rows in
        // parallel.
        let (th, kk) = (&self.theta.data, &self.conductivity);
        let h = [g.dx, g.dx, g.dy, g.dy];
        (
            self.conduction_inflow.data.par_chunks_mut(nx),
            self.conduction_coefficient.data.par_chunks_mut(nx),
        )
            .into_par_iter()
            .with_min_len(ROWS_MIN)
            .enumerate()
            .for_each(|(j, (inflow, coefficient))| {
                // The y-neighbours: (exists, row offset).
                let south = (py || j > 0, (if j > 0 { j - 1 } else { ny - 1 }) * nx);
                let north = (py || j + 1 < ny, (if j + 1 < ny { j + 1 } else { 0 }) * nx);
                let mut put = |i: usize, across: [(bool, usize); 4]| {
                    let (a, b) = conduction(alpha, th, kk, g.cell(i, j), across, h);
                    (inflow[i], coefficient[i]) = (a, b);
                };
                for i in (0..nx).filter(|i| !inner.contains(i)) {
                    let c = g.cell(i, j);
                    let west = (px || i > 0, if i > 0 { c - 1 } else { g.cell(nx - 1, j) });
                    let east = (
                        px || i + 1 < nx,
                        if i + 1 < nx { c + 1 } else { g.cell(0, j) },
                    );
                    put(
                        i,
                        [west, east, (south.0, south.1 + i), (north.0, north.1 + i)],
                    );
                }
                // The inner cells: `conduction`'s terms, west, east, south, north, each
                // taken or left by a select rather than a branch, on slices of one
                // length, so that the loop runs four wide.
                let m = inner.len();
                let r = nx * j + 1;
                let at = |f, o| span(f, o, m);
                let a = &alpha.data;
                let (ac, kc) = (at(a, r), at(kk, r));
                let nbs = [
                    (true, r - 1, h[0]),
                    (true, r + 1, h[1]),
                    (south.0, south.1 + 1, h[2]),
                    (north.0, north.1 + 1, h[3]),
                ];
                let nbs = nbs.map(|(ok, o, h)| (ok, at(a, o), at(kk, o), at(th, o), h * h));
                let (inflow, coefficient) =
                    (&mut inflow[inner.clone()], &mut coefficient[inner.clone()]);
                for i in 0..m {
                    let (mut a_in, mut b_in) = (0.0, 0.0);
                    for (ok, ao, ko, to, hh) in nbs {
                        let on = ok && ac[i] > 0.0 && ao[i] > 0.0;
                        let kappa = 0.5 * (kc[i] + ko[i]) / hh;
                        a_in = if on { a_in + kappa * to[i] } else { a_in };
                        b_in = if on { b_in + kappa } else { b_in };
                    }
                    (inflow[i], coefficient[i]) = (a_in, b_in);
                }
            });
        // Face accelerations: on x-face i between cells l = i − 1 and r = i, on y-face j
        // between rows s = j − 1 and n = j (wrapped at a periodic seam); each row's inner
        // faces with their cells' neighbours at ∓ 1 directly.
        let full = set.variant.full_stress();
        let rho = k.rho;
        let (ps, tau) = (&self.pressure.data, &self.tau);
        // The force density between cells a and b over α_s,f ρ_s; `dtxy` the cross term
        // ½(∂τ′xy/∂y|_a + ∂τ′xy/∂y|_b) on an x-face (∂/∂x on a y-face), `h` the spacing
        // across the face.
        let accel = |a: usize, b: usize, h: f64, tn: &[f64], dtxy: f64| {
            let al = &alpha.data;
            face_accel(
                [ps[a], ps[b]],
                [tn[a], tn[b]],
                [al[a], al[b]],
                h,
                dtxy,
                full,
                rho,
            )
        };
        // ∂τ′xy/∂x at a cell of the row at offset r from its x-neighbours (iw, ie, fx).
        let dtxy_dx = |r: usize, (iw, ie, fx): (usize, usize, f64)| {
            (tau[2][r + ie] - tau[2][r + iw]) / (fx * g.dx)
        };
        self.accel_x
            .data
            .par_chunks_mut(nx + 1)
            .with_min_len(ROWS_MIN)
            .enumerate()
            .for_each(|(j, ax)| {
                let (js, jn, fy) = nb(j, ny, py);
                let r = nx * j;
                // ∂τ′xy/∂y at cell (i, j).
                let dy = |i: usize| (tau[2][nx * jn + i] - tau[2][nx * js + i]) / (fy * g.dy);
                let face = |l: usize, rr: usize| {
                    let dtxy = if full { 0.5 * (dy(l) + dy(rr)) } else { 0.0 };
                    accel(r + l, r + rr, g.dx, &tau[0], dtxy)
                };
                ax[0] = if px { face(nx - 1, 0) } else { 0.0 };
                // The inner faces, face i between cells i − 1 (`w`) and i (`e`): the
                // arithmetic of `face` on slices of one length, with a select for the
                // empty faces, so that the loop runs four wide.
                let m = nx.saturating_sub(1);
                let out = &mut ax[1..1 + m];
                let row = |f, o| (span(f, o, m), span(f, o + 1, m));
                let ((pw, pe), (aw, ae)) = (row(ps, r), row(&alpha.data, r));
                let ((tw, te), (nw, ne), (sw, se)) = (
                    row(&tau[0], r),
                    row(&tau[2], nx * jn),
                    row(&tau[2], nx * js),
                );
                let hy = fy * g.dy;
                for i in 0..m {
                    let dtxy = cross_term(full, [nw[i] - sw[i], ne[i] - se[i]], hy);
                    let (p, t, a) = ([pw[i], pe[i]], [tw[i], te[i]], [aw[i], ae[i]]);
                    out[i] = face_accel(p, t, a, g.dx, dtxy, full, rho);
                }
                // The periodic seam's two faces are one face.
                ax[nx] = if px { ax[0] } else { 0.0 };
            });
        self.accel_y
            .data
            .par_chunks_mut(nx)
            .with_min_len(ROWS_MIN)
            .enumerate()
            .for_each(|(j, ay)| {
                // The periodic seam's two face rows are one row: the same sum for both.
                let rows = if j > 0 && j < ny {
                    Some((j - 1, j))
                } else if py {
                    Some((ny - 1, 0))
                } else {
                    None
                };
                let Some((sj, nj)) = rows else {
                    ay.fill(0.0);
                    return;
                };
                let (rs, rn) = (nx * sj, nx * nj);
                let face = |i: usize, x: (usize, usize, f64)| {
                    let dtxy = if full {
                        0.5 * (dtxy_dx(rs, x) + dtxy_dx(rn, x))
                    } else {
                        0.0
                    };
                    accel(rs + i, rn + i, g.dy, &tau[1], dtxy)
                };
                for i in (0..nx).filter(|i| !inner.contains(i)) {
                    ay[i] = face(i, nb(i, nx, px));
                }
                // The inner cells' faces, their x-neighbours at i ∓ 1: `face` on slices
                // of one length, as for the x-faces.
                let m = inner.len();
                let out = &mut ay[inner.clone()];
                let at = |f, o| span(f, o, m);
                let (ps_s, ps_n, as_, an) = (
                    at(ps, rs + 1),
                    at(ps, rn + 1),
                    at(&alpha.data, rs + 1),
                    at(&alpha.data, rn + 1),
                );
                let (ts, tn) = (at(&tau[1], rs + 1), at(&tau[1], rn + 1));
                let (sw, se, nw, ne) = (
                    at(&tau[2], rs),
                    at(&tau[2], rs + 2),
                    at(&tau[2], rn),
                    at(&tau[2], rn + 2),
                );
                let hx = 2.0 * g.dx;
                for i in 0..m {
                    let dtxy = cross_term(full, [se[i] - sw[i], ne[i] - nw[i]], hx);
                    let (p, t, a) = ([ps_s[i], ps_n[i]], [ts[i], tn[i]], [as_[i], an[i]]);
                    out[i] = face_accel(p, t, a, g.dy, dtxy, full, rho);
                }
            });
        // Per cell, the mean of the two faces on each axis. Weighted by the cells' α_s ρ_s V
        // these give every face's force density F_f V exactly once, split between its two
        // cells in proportion to their α_s (a_f = F_f / (½(α_L + α_R) ρ_s)): summed over
        // the cells, V Σ_f F_f, which vanishes on a periodic domain (the differences
        // telescope), so the solids stress is an internal force of the solids.
        let (ax, ay) = (&self.accel_x, &self.accel_y);
        let [cx, cy] = &mut self.accel_cell;
        (cx.par_chunks_mut(nx), cy.par_chunks_mut(nx))
            .into_par_iter()
            .with_min_len(ROWS_MIN)
            .enumerate()
            .for_each(|(j, (cx, cy))| {
                for i in 0..nx {
                    cx[i] = 0.5 * (ax.at(i, j) + ax.at(i + 1, j));
                    cy[i] = 0.5 * (ay.at(i, j) + ay.at(i, j + 1));
                }
            });
        self.viscous_iterations = 0;
        if full && set.viscous_stress == ViscousStress::Implicit {
            let op = &mut self.implicit;
            op.set(g, bc, &alpha.data, &self.visc, rho, dt);
            self.viscous_iterations = op.solve(&mut self.accel_cell);
        }
    }
}

/// The implicit viscous stress ([`ViscousStress::Implicit`]): one multigrid-
/// preconditioned CG solver per velocity component (the pressure equation's), each
/// with the operator A = D − Δt L and its own coarse levels and vectors, so that the
/// two solves run side by side; made at the first step and kept.
#[derive(Debug, Clone, Default)]
struct ImplicitViscous {
    solvers: Option<[PoissonSolver; 2]>,
    b: [Vec<f64>; 2],
    x: [Vec<f64>; 2],
    ax: [Vec<f64>; 2],
}

/// The face α_s below which a face carries no solids acceleration (the stress there
/// acts on no solids; dividing by it would give an acceleration without bound).
const FACE_ALPHA_S_FLOOR: f64 = 1e-12;

/// CG tolerance of the implicit viscous solves, relative to ‖b‖ = ‖α ρ_s a‖ (the
/// force on the solids is kept to round-off whatever it is, see [`solve_one`]).
const VISCOUS_TOLERANCE: f64 = 1e-8;

impl ImplicitViscous {
    /// A = D − Δt L in the pressure solver's form Σ_f c_f (x_c − x_nb) + d_c x_c:
    /// d_c = α_c ρ_s, c_f = Δt ½(ν_c + ν_nb)/h² on the faces between two cells with
    /// solids (0 across a wall and towards a cell without solids, as for the
    /// conduction of Θ). Symmetric, positive definite on the cells with solids (a cell
    /// without has an empty row, and b = 0 there).
    fn set(&mut self, g: &Grid, bc: &Boundaries, alpha: &[f64], visc: &[f64], rho: f64, dt: f64) {
        let (nx, ny) = (g.nx, g.ny);
        let [s0, s1] = self.solvers.get_or_insert_with(|| {
            let s = PoissonSolver::new(nx, ny, VISCOUS_TOLERANCE, 200);
            [s.clone(), s]
        });
        let (px, py) = (bc.periodic_x(), bc.periodic_y());
        let coefficient = |a: usize, b: usize, h: f64| {
            if alpha[a] > 0.0 && alpha[b] > 0.0 {
                dt * 0.5 * (visc[a] + visc[b]) / (h * h)
            } else {
                0.0
            }
        };
        let op = s0.operator_mut();
        for j in 0..ny {
            let row = nx * j;
            for i in 0..=nx {
                op.cx[i + (nx + 1) * j] = if i > 0 && i < nx {
                    coefficient(row + i - 1, row + i, g.dx)
                } else if px {
                    coefficient(row + nx - 1, row, g.dx)
                } else {
                    0.0
                };
            }
        }
        for j in 0..=ny {
            for i in 0..nx {
                op.cy[i + nx * j] = if j > 0 && j < ny {
                    coefficient(i + nx * (j - 1), i + nx * j, g.dy)
                } else if py {
                    coefficient(i + nx * (ny - 1), i, g.dy)
                } else {
                    0.0
                };
            }
        }
        for (d, &a) in op.d.iter_mut().zip(alpha) {
            *d = if a > 0.0 { a * rho } else { 0.0 };
        }
        let (from, to) = (s0.operator(), s1.operator_mut());
        to.cx.copy_from_slice(&from.cx);
        to.cy.copy_from_slice(&from.cy);
        to.d.copy_from_slice(&from.d);
        s0.set_operator();
        s1.set_operator();
    }

    /// The accelerations of both components replaced, side by side (see
    /// [`solve_one`]), after [`ImplicitViscous::set`]; returns the CG iterations of the
    /// two.
    fn solve(&mut self, accel: &mut [Vec<f64>; 2]) -> usize {
        let [sx, sy] = self
            .solvers
            .as_mut()
            .expect("the operators are set before the solves");
        let ([bx, by], [xx, xy], [ax, ay]) = (&mut self.b, &mut self.x, &mut self.ax);
        let [cx, cy] = accel;
        let (i, j) = rayon::join(
            || solve_one(sx, bx, xx, ax, cx),
            || solve_one(sy, by, xy, ay, cy),
        );
        i + j
    }
}

/// Replaces the accelerations `a` by a + (Δt L x)/d in the cells with solids, x the
/// solution of A x = d a (from x = a): Σ_c d_c a_c, the force the solids feel, is kept
/// to round-off for any x, since Δt L x = d x − A x is a sum of face differences
/// between cells with solids; at the solution a + (Δt L x)/d = x. Returns the CG
/// iterations.
fn solve_one(
    s: &mut PoissonSolver,
    b: &mut Vec<f64>,
    x: &mut Vec<f64>,
    ax: &mut Vec<f64>,
    a: &mut [f64],
) -> usize {
    let n = a.len();
    b.resize(n, 0.0);
    x.resize(n, 0.0);
    ax.resize(n, 0.0);
    let d = &s.operator().d;
    for c in 0..n {
        (b[c], x[c]) = if d[c] > 0.0 {
            (d[c] * a[c], a[c])
        } else {
            (0.0, 0.0)
        };
    }
    if b.iter().all(|&v| v == 0.0) {
        return 0;
    }
    let stats = s.solve(b, x, None);
    let op = s.operator();
    op.apply(x, ax);
    for c in 0..n {
        let dc = op.d[c];
        if dc > 0.0 {
            a[c] += (dc * x[c] - ax[c]) / dc;
        }
    }
    stats.iterations
}

/// ∇u_s at cell c (row offsets `rows` of its south and north neighbours, column i):
/// central differences over the neighbours `(iw, ie, fx)` along x and the rows along y
/// (spacing fx Δx and fy Δy). A neighbour without solids counts as having the centre's
/// velocity (no gradient towards empty space). [∂u/∂x, ∂u/∂y, ∂v/∂x, ∂v/∂y].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn gradient(
    g: &Grid,
    alpha: &CellField,
    us: &CellField,
    vs: &CellField,
    c: usize,
    (iw, ie, fx): (usize, usize, f64),
    [rs, rn]: [usize; 2],
    i: usize,
    fy: f64,
) -> [f64; 4] {
    let row = c - i;
    let (w, e, s, n) = (row + iw, row + ie, rs + i, rn + i);
    let at = |f: &CellField, k: usize| {
        if alpha.data[k] > 0.0 {
            f.data[k]
        } else {
            f.data[c]
        }
    };
    [
        (at(us, e) - at(us, w)) / (fx * g.dx),
        (at(us, n) - at(us, s)) / (fy * g.dy),
        (at(vs, e) - at(vs, w)) / (fx * g.dx),
        (at(vs, n) - at(vs, s)) / (fy * g.dy),
    ]
}

/// The cross term of an inner face's force density with the full stress: the mean of
/// the two cells' differences `d` of τ_xy across, each over `h`; 0 without it.
#[inline(always)]
fn cross_term(full: bool, d: [f64; 2], h: f64) -> f64 {
    if full {
        0.5 * (d[0] / h + d[1] / h)
    } else {
        0.0
    }
}

/// The KTGF force density on the face between cells a and b, h apart, over α_s,f ρ_s:
/// −(p_b − p_a)/h, with the full stress also (τ_b − τ_a)/h + `dtxy` (the cross term),
/// and 0 on a face without solids. `p`, `tau` and `alpha` are [a, b]. No branch but
/// the loop-invariant `full`, so that loops of it run vector-wide.
#[inline(always)]
fn face_accel(
    p: [f64; 2],
    tau: [f64; 2],
    alpha: [f64; 2],
    h: f64,
    dtxy: f64,
    full: bool,
    rho: f64,
) -> f64 {
    let mut f = -(p[1] - p[0]) / h;
    if full {
        f += (tau[1] - tau[0]) / h + dtxy;
    }
    let af = 0.5 * (alpha[0] + alpha[1]);
    if af > FACE_ALPHA_S_FLOOR { f / (af * rho) } else { 0.0 }
}

/// The neighbours of position i along an axis of n cells and the spacing, in cells, of
/// the difference between them: i ∓ 1 (wrapped where periodic) two cells apart, or, at
/// a wall, the cell itself and its inner neighbour one apart.
#[inline(always)]
fn axis_neighbours(i: usize, n: usize, periodic: bool) -> (usize, usize, f64) {
    if periodic {
        (wrap_once(i + n - 1, n), wrap_once(i + 1, n), 2.0)
    } else if i == 0 {
        (0, 1, 1.0)
    } else if i + 1 == n {
        (n - 2, n - 1, 1.0)
    } else {
        (i - 1, i + 1, 2.0)
    }
}

/// ∇·(k_Θ ∇Θ) at cell c from its four neighbours `(exists, index)` at spacings `h`, as
/// (a, b) with ∇·(k_Θ ∇Θ) = a − b Θ_c: face coefficient κ = ½(k_c + k_nb)/h² (the mean
/// conductivity of the two cells), no conduction into or out of a cell without solids.
#[inline(always)]
fn conduction(
    alpha: &CellField,
    th: &[f64],
    kk: &[f64],
    c: usize,
    across: [(bool, usize); 4],
    h: [f64; 4],
) -> (f64, f64) {
    let (mut inflow, mut coefficient) = (0.0, 0.0);
    for ((ok, o), h) in across.into_iter().zip(h) {
        if ok && alpha.data[c] > 0.0 && alpha.data[o] > 0.0 {
            let kappa = 0.5 * (kk[c] + kk[o]) / (h * h);
            inflow += kappa * th[o];
            coefficient += kappa;
        }
    }
    (inflow, coefficient)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closures::ktgf::{Conductivity, RadialDistribution, Viscosity};
    use crate::parcels::random::{Purpose, Stream};
    use std::f64::consts::PI;

    fn settings(viscous_stress: ViscousStress) -> KtgfSettings {
        KtgfSettings {
            variant: KtgfVariant::TransportFull,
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
            let th = if set.variant.transported() {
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
        let full = set.variant.full_stress();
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
            for variant in [
                KtgfVariant::TransportFull,
                KtgfVariant::TransportPressure,
                KtgfVariant::AlgebraicPressure,
            ] {
                for radial in [
                    RadialDistribution::LunEtAl,
                    RadialDistribution::CarnahanStarling,
                ] {
                    let mut set = settings(ViscousStress::Explicit);
                    set.variant = variant;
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
                            "field {k}, {bc:?}, {variant:?}, {radial:?}"
                        );
                    }
                    assert!(same(&f.accel_x.data, &ax), "x-faces, {bc:?}, {variant:?}");
                    assert!(same(&f.accel_y.data, &ay), "y-faces, {bc:?}, {variant:?}");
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
