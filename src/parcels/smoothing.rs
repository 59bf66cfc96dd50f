//! The study's minimum-parcel smoothing (MODEL.md Section 5).
//!
//! A cell holding n_c ≥ N_min parcels keeps its value. Otherwise L = N_min − n_c
//! parcels are lacking; its face neighbours (four, fewer beside a wall) hold N_nb
//! together and get the weight w = min(1, L / N_nb) (w = 1 when N_nb = 0). The
//! smoothed value is the weighted average of the cell (weight 1) and its k neighbours
//! (weight w each):
//!
//! ```text
//! extensive q (α_s, the parcel count):  (q_c + w Σ q_nb) / (1 + k w)
//! intensive φ (u_s, Θ), mass-weighted:  (M_c φ_c + w Σ M_nb φ_nb) / (M_c + w Σ M_nb)
//! ```
//!
//! Every cell is smoothed from the raw fields (one pass, not iterated). The smoothing
//! does not conserve the grid integral of α_s; the DDPM reports the difference.

use crate::boundary::Boundaries;
use crate::grid::Grid;

/// The four face neighbours of every cell (periodic wrap; `u32::MAX` where a wall is).
#[derive(Debug, Clone)]
pub struct Neighbours {
    nb: Vec<[u32; 4]>,
    /// How many of each cell's four are there (not [`NONE`]), as a float.
    count: Vec<f64>,
}

pub const NONE: u32 = u32::MAX;

impl Neighbours {
    pub fn new(g: &Grid, bc: &Boundaries) -> Self {
        let mut nb = Vec::with_capacity(g.n_cells());
        let (px, py) = (bc.periodic_x(), bc.periodic_y());
        for j in 0..g.ny {
            for i in 0..g.nx {
                let w = if i > 0 {
                    Some(i - 1)
                } else if px {
                    Some(g.nx - 1)
                } else {
                    None
                };
                let e = if i + 1 < g.nx {
                    Some(i + 1)
                } else if px {
                    Some(0)
                } else {
                    None
                };
                let s = if j > 0 {
                    Some(j - 1)
                } else if py {
                    Some(g.ny - 1)
                } else {
                    None
                };
                let n = if j + 1 < g.ny {
                    Some(j + 1)
                } else if py {
                    Some(0)
                } else {
                    None
                };
                nb.push([
                    w.map_or(NONE, |i| g.cell(i, j) as u32),
                    e.map_or(NONE, |i| g.cell(i, j) as u32),
                    s.map_or(NONE, |j| g.cell(i, j) as u32),
                    n.map_or(NONE, |j| g.cell(i, j) as u32),
                ]);
            }
        }
        let count = nb
            .iter()
            .map(|n| n.iter().filter(|&&k| k != NONE).count() as f64)
            .collect();
        Neighbours { nb, count }
    }

    pub fn of(&self, cell: usize) -> &[u32; 4] {
        &self.nb[cell]
    }

    /// The number k of a cell's face neighbours (4, fewer beside a wall).
    #[inline(always)]
    pub fn count(&self, cell: usize) -> f64 {
        self.count[cell]
    }
}

/// The neighbour weight w of a cell with `n_c` parcels whose neighbours hold `n_nb`.
#[inline(always)]
pub fn neighbour_weight(n_c: f64, n_nb: f64, n_min: f64) -> f64 {
    if n_c >= n_min {
        0.0
    } else if n_nb > 0.0 {
        ((n_min - n_c) / n_nb).min(1.0)
    } else {
        1.0
    }
}

/// The smoothing of one grid: neighbour tables and N_min.
pub struct Smoother<'a> {
    pub neighbours: &'a Neighbours,
    pub n_min: f64,
}

impl Smoother<'_> {
    /// The neighbour weight of every cell, into `w`.
    pub fn weights(&self, count: &[f64], w: &mut [f64]) {
        for c in 0..count.len() {
            let n_nb: f64 = self
                .neighbours
                .of(c)
                .iter()
                .filter(|&&k| k != NONE)
                .map(|&k| count[k as usize])
                .sum();
            w[c] = neighbour_weight(count[c], n_nb, self.n_min);
        }
    }

    /// Extensive field q → smoothed `out`, with the weights from [`Smoother::weights`].
    pub fn extensive(&self, w: &[f64], q: &[f64], out: &mut [f64]) {
        for c in 0..q.len() {
            if w[c] == 0.0 {
                out[c] = q[c];
                continue;
            }
            let mut sum = 0.0;
            for &nb in self.neighbours.of(c) {
                if nb != NONE {
                    sum += q[nb as usize];
                }
            }
            out[c] = (q[c] + w[c] * sum) / (1.0 + self.neighbours.count(c) * w[c]);
        }
    }

    /// The transpose of [`Smoother::extensive`]: `out = Sᵀ y`. A force that the gas
    /// assigns to the smoothed α_s is carried back to the parcels through it, so that
    /// gas and parcels together feel it exactly once.
    pub fn extensive_adjoint(&self, w: &[f64], y: &[f64], out: &mut [f64]) {
        for c in 0..y.len() {
            out[c] = 0.0;
        }
        for c in 0..y.len() {
            if w[c] == 0.0 {
                out[c] += y[c];
                continue;
            }
            let a = y[c] / (1.0 + self.neighbours.count(c) * w[c]);
            out[c] += a;
            let wa = w[c] * a;
            for &nb in self.neighbours.of(c) {
                if nb != NONE {
                    out[nb as usize] += wa;
                }
            }
        }
    }

    /// Intensive field φ, mass-weighted by `mass` (cell sums), → smoothed `out`.
    /// A cell whose smoothed mass is zero gets 0.
    pub fn intensive(&self, w: &[f64], mass: &[f64], phi: &[f64], out: &mut [f64]) {
        for c in 0..phi.len() {
            let (mut num, mut den) = (mass[c] * phi[c], mass[c]);
            if w[c] > 0.0 {
                for &nb in self.neighbours.of(c) {
                    if nb != NONE {
                        num += w[c] * mass[nb as usize] * phi[nb as usize];
                        den += w[c] * mass[nb as usize];
                    }
                }
            }
            out[c] = if den > 0.0 { num / den } else { 0.0 };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The worked example of the study: 2 parcels, neighbours with 3, 5, 4 and 4,
    /// N_min = 10: L = 8, N_nb = 16, w = 0.5, smoothed count 10/3.
    #[test]
    fn worked_example_of_the_study() {
        let g = Grid::new(3, 3, 3.0, 3.0);
        let bc = Boundaries::periodic();
        let nb = Neighbours::new(&g, &bc);
        let mut count = vec![0.0; 9];
        count[g.cell(1, 1)] = 2.0;
        count[g.cell(0, 1)] = 3.0;
        count[g.cell(2, 1)] = 5.0;
        count[g.cell(1, 0)] = 4.0;
        count[g.cell(1, 2)] = 4.0;
        let sm = Smoother {
            neighbours: &nb,
            n_min: 10.0,
        };
        let mut w = vec![0.0; 9];
        sm.weights(&count, &mut w);
        assert_eq!(w[g.cell(1, 1)], 0.5);
        let mut out = vec![0.0; 9];
        sm.extensive(&w, &count, &mut out);
        assert!(
            (out[g.cell(1, 1)] - 10.0 / 3.0).abs() < 1e-15,
            "{}",
            out[g.cell(1, 1)]
        );
    }

    #[test]
    fn adjoint_is_the_transpose() {
        let g = Grid::new(5, 4, 5.0, 4.0);
        let bc = Boundaries {
            left: crate::boundary::Boundary::NoSlipWall,
            right: crate::boundary::Boundary::NoSlipWall,
            ..Boundaries::periodic()
        };
        let nb = Neighbours::new(&g, &bc);
        // Walls on the left and right: three neighbours in the first and last column,
        // four elsewhere.
        for c in 0..20 {
            assert_eq!(
                nb.count(c),
                if c % 5 == 0 || c % 5 == 4 { 3.0 } else { 4.0 }
            );
        }
        let count: Vec<f64> = (0..20).map(|k| ((k * 7) % 13) as f64).collect();
        let q: Vec<f64> = (0..20).map(|k| ((k * 3) % 5) as f64 * 0.1).collect();
        let y: Vec<f64> = (0..20).map(|k| ((k * 11) % 7) as f64 - 3.0).collect();
        let sm = Smoother {
            neighbours: &nb,
            n_min: 10.0,
        };
        let mut w = vec![0.0; 20];
        sm.weights(&count, &mut w);
        let (mut sq, mut sty) = (vec![0.0; 20], vec![0.0; 20]);
        sm.extensive(&w, &q, &mut sq);
        sm.extensive_adjoint(&w, &y, &mut sty);
        let lhs: f64 = sq.iter().zip(&y).map(|(a, b)| a * b).sum();
        let rhs: f64 = q.iter().zip(&sty).map(|(a, b)| a * b).sum();
        assert!((lhs - rhs).abs() < 1e-12, "{lhs} vs {rhs}");
    }

    #[test]
    fn full_cells_keep_their_value_and_intensive_fields_are_mass_weighted() {
        let g = Grid::new(3, 1 + 2, 3.0, 3.0);
        let bc = Boundaries::periodic();
        let nb = Neighbours::new(&g, &bc);
        let count = vec![12.0, 1.0, 12.0, 12.0, 12.0, 12.0, 12.0, 12.0, 12.0];
        let sm = Smoother {
            neighbours: &nb,
            n_min: 10.0,
        };
        let mut w = vec![0.0; 9];
        sm.weights(&count, &mut w);
        assert_eq!(w[0], 0.0);
        // Cell 1 lacks 9 parcels, its neighbours hold 48: w = 9/48.
        assert!((w[1] - 9.0 / 48.0).abs() < 1e-15);
        let mass = vec![2.0, 1.0, 3.0, 1.0, 4.0, 1.0, 1.0, 5.0, 1.0];
        let phi = vec![1.0, 10.0, 2.0, 0.0, 3.0, 0.0, 0.0, 4.0, 0.0];
        let mut out = vec![0.0; 9];
        sm.intensive(&w, &mass, &phi, &mut out);
        assert_eq!(out[0], 1.0);
        // Neighbours of cell 1 (i=1, j=0): cells 0, 2 (x) and 7 (periodic south), 4 (north).
        let wt = 9.0 / 48.0;
        let num = 1.0 * 10.0 + wt * (2.0 * 1.0 + 3.0 * 2.0 + 5.0 * 4.0 + 4.0 * 3.0);
        let den = 1.0 + wt * (2.0 + 3.0 + 5.0 + 4.0);
        assert!((out[1] - num / den).abs() < 1e-14);
    }
}
