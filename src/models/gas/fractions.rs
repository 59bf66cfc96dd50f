//! The gas volume fraction on the faces (the mean of the two cells) and on the grid
//! nodes (the mean of the up to four cells), with the boundaries' ghost rules.

use rayon::prelude::*;

use crate::boundary::Boundaries;
use crate::fields::{CellField, XFaceField, YFaceField};
use crate::grid::Grid;

use super::*;
use momentum::wrap;

/// α on every x- and y-face.
pub(super) fn fill_face_alpha(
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
pub(super) fn node_alpha(a: &CellField, g: &Grid, bc: &Boundaries, out: &mut [f64]) {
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

impl GasSolver {
    /// Part 1 of a step: the face and node volume fractions at n+1 (those at n and n−1
    /// kept from the last step), the velocity extrapolated to n+1 and the advecting mass
    /// fluxes ρ α u.
    pub(super) fn volume_fractions_and_fluxes(&mut self, alpha_next: &CellField, bdf: Bdf) {
        let g = self.grid.clone();
        let bc = self.boundaries;
        let rho = self.settings.density;
        let w = &mut self.work;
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
        node_alpha(alpha_next, &g, &bc, &mut w.alpha_node);
        // Extrapolated (advecting) velocity and mass fluxes ρ α u.
        // The two components side by side.
        let ex = if bdf.second_order { 1.0 } else { 0.0 };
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
    }
}
