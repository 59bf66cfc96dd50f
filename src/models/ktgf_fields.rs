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
use crate::fields::{CellField, XFaceField, YFaceField};
use crate::grid::{Grid, wrap_once};
use crate::models::ROWS_MIN;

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
    grad: [Vec<f64>; 4],
    tau: [Vec<f64>; 3],
    conductivity: Vec<f64>,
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
            grad: std::array::from_fn(|_| vec![0.0; n]),
            tau: std::array::from_fn(|_| vec![0.0; n]),
            conductivity: vec![0.0; n],
        }
    }

    /// Evaluates the fields from α_s, u_s = (us, vs) and — for the transported variants —
    /// the grid Θ; `k_gs` per cell enters the algebraic Θ's damping.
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
    ) {
        let k = &set.closures;
        let (nx, ny) = (g.nx, g.ny);
        let (px, py) = (bc.periodic_x(), bc.periodic_y());
        // Neighbours along an axis and the spacing of the difference between them.
        let nb = |i: usize, n: usize, periodic: bool| -> (usize, usize, f64) {
            if periodic {
                (wrap_once(i + n - 1, n), wrap_once(i + 1, n), 2.0)
            } else if i == 0 {
                (0, 1, 1.0)
            } else if i + 1 == n {
                (n - 2, n - 1, 1.0)
            } else {
                (i - 1, i + 1, 2.0)
            }
        };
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
                    for i in inner.clone() {
                        put(i, (i - 1, i + 1, 2.0));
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
        )
            .into_par_iter()
            .enumerate()
            .map(
                |(blk, (th_o, txx_o, tyy_o, txy_o, ps_o, prod_o, diss_o, cond_o))| {
                    let (mut g0c, mut clipped, mut cmax) = (0u64, 0u64, 0.0f64);
                    for l in 0..th_o.len() {
                        let c = blk * block + l;
                        let a = alpha.data[c];
                        let [ux, uy, vx, vy] = [grad[0][c], grad[1][c], grad[2][c], grad[3][c]];
                        let div = ux + vy;
                        let shear = 2.0 * (ux * ux + vy * vy) + (uy + vx) * (uy + vx);
                        if a > k.g0_alpha_cap {
                            g0c += 1;
                        }
                        let th = if transported {
                            theta.data[c]
                        } else {
                            let th =
                                k.algebraic_theta(a, shear, div, k_gs[c], set.algebraic_damping);
                            if th > set.theta_max {
                                clipped += 1;
                            }
                            th.min(set.theta_max)
                        };
                        th_o[l] = th;
                        let at = k.at(a);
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
                        if a > 0.0 {
                            cmax = cmax.max(at.sound_speed_squared(th));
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
                for i in inner.clone() {
                    let c = g.cell(i, j);
                    put(
                        i,
                        [
                            (true, c - 1),
                            (true, c + 1),
                            (south.0, south.1 + i),
                            (north.0, north.1 + i),
                        ],
                    );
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
            let mut f = -(ps[b] - ps[a]) / h;
            if full {
                f += (tn[b] - tn[a]) / h + dtxy;
            }
            let af = 0.5 * (alpha.data[a] + alpha.data[b]);
            if af > 1e-12 { f / (af * rho) } else { 0.0 }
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
                for i in 1..nx {
                    ax[i] = face(i - 1, i);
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
                for i in inner.clone() {
                    ay[i] = face(i, (i - 1, i + 1, 2.0));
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
    }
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
