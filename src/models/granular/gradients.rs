//! The solids velocity gradients per cell: central differences over the neighbours,
//! one-sided beside a wall, and a neighbour without solids counted as having the
//! centre's velocity (no gradient towards empty space).

use rayon::prelude::*;

use super::*;
use crate::fields::span;
use crate::models::ROWS_MIN;

impl KtgfFields {
    /// [∂u/∂x, ∂u/∂y, ∂v/∂x, ∂v/∂y] of u_s = (us, vs) per cell, into `self.grad`.
    pub(super) fn velocity_gradients(
        &mut self,
        g: &Grid,
        bc: &Boundaries,
        alpha: &CellField,
        us: &CellField,
        vs: &CellField,
    ) {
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
    }
}

/// ∇u_s at cell c (row offsets `rows` of its south and north neighbours, column i):
/// central differences over the neighbours `(iw, ie, fx)` along x and the rows along y
/// (spacing fx Δx and fy Δy). A neighbour without solids counts as having the centre's
/// velocity (no gradient towards empty space). [∂u/∂x, ∂u/∂y, ∂v/∂x, ∂v/∂y].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn gradient(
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

/// The neighbours of position i along an axis of n cells and the spacing, in cells, of
/// the difference between them: i ∓ 1 (wrapped where periodic) two cells apart, or, at
/// a wall, the cell itself and its inner neighbour one apart.
#[inline(always)]
pub(super) fn axis_neighbours(i: usize, n: usize, periodic: bool) -> (usize, usize, f64) {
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
