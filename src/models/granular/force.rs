//! The KTGF force on the solids (MODEL.md (8)): on an x-face between cells L and R the
//! force density −(p_R − p_L)/Δx + (τ′xx,R − τ′xx,L)/Δx + ½(∂τ′xy/∂y|_L + ∂τ′xy/∂y|_R)
//! (the same for y; −∇p_s alone with the pressure-only force), over α_s,f ρ_s,
//! α_s,f = ½(α_s,L + α_s,R), for the acceleration (zero on non-periodic boundary faces,
//! where the walls act on the solids directly); per cell the mean of its two faces on
//! each axis, which keeps the stress an internal force of the solids.

use rayon::prelude::*;

use super::*;
use crate::fields::span;
use crate::models::ROWS_MIN;

/// The face α_s below which a face carries no solids acceleration (the stress there
/// acts on no solids; dividing by it would give an acceleration without bound).
const FACE_ALPHA_S_FLOOR: f64 = 1e-12;

impl KtgfFields {
    /// The accelerations on the faces, from `self.pressure` and `self.tau`.
    pub(super) fn face_accelerations(
        &mut self,
        g: &Grid,
        bc: &Boundaries,
        set: &KtgfSettings,
        alpha: &CellField,
    ) {
        let k = &set.closures;
        let (nx, ny) = (g.nx, g.ny);
        let (px, py) = (bc.periodic_x(), bc.periodic_y());
        let nb = axis_neighbours;
        let inner = 1..nx.saturating_sub(1);
        // Face accelerations: on x-face i between cells l = i − 1 and r = i, on y-face j
        // between rows s = j − 1 and n = j (wrapped at a periodic seam); each row's inner
        // faces with their cells' neighbours at ∓ 1 directly.
        let full = set.force == SolidsForce::FullStress;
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
    }

    /// Per cell, the mean of its two faces on each axis, into `self.accel_cell`.
    pub(super) fn cell_accelerations(&mut self, g: &Grid) {
        let nx = g.nx;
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
    if af > FACE_ALPHA_S_FLOOR {
        f / (af * rho)
    } else {
        0.0
    }
}
