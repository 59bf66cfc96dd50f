//! The conduction of granular energy ∇·(k_Θ∇Θ) per cell, split as a − b Θ_c: the
//! inflow a = Σ_f κ_f Θ_nb(f) and the coefficient b = Σ_f κ_f, κ_f = ½(k_c + k_nb)/h²
//! over the faces that conduct (no flux through walls or into cells without solids), so
//! that a model can take the outflow b Θ implicitly.

use rayon::prelude::*;

use super::*;
use crate::fields::span;
use crate::models::ROWS_MIN;

impl KtgfFields {
    /// The conduction's inflow and coefficient per cell from `self.theta` and
    /// `self.conductivity`.
    pub(super) fn conduction_split(&mut self, g: &Grid, bc: &Boundaries, alpha: &CellField) {
        let (nx, ny) = (g.nx, g.ny);
        let (px, py) = (bc.periodic_x(), bc.periodic_y());
        let inner = 1..nx.saturating_sub(1);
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
    }
}

/// ∇·(k_Θ ∇Θ) at cell c from its four neighbours `(exists, index)` at spacings `h`, as
/// (a, b) with ∇·(k_Θ ∇Θ) = a − b Θ_c: face coefficient κ = ½(k_c + k_nb)/h² (the mean
/// conductivity of the two cells), no conduction into or out of a cell without solids.
#[inline(always)]
pub(super) fn conduction(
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
