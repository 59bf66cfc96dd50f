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
use crate::fields::span;
use crate::grid::Grid;

/// The four face neighbours of every cell (periodic wrap; `u32::MAX` where a wall is).
#[derive(Debug, Clone)]
pub struct Neighbours {
    nb: Vec<[u32; 4]>,
    /// How many of each cell's four are there (not [`NONE`]), as a float.
    count: Vec<f64>,
    /// Cells a row.
    nx: usize,
    /// Per row, the first cells of the rows below and above where both are there: its
    /// inner cells' four neighbours are then at c ∓ 1 and in those rows, and the passes
    /// take them on slices.
    rows: Vec<Option<(usize, usize)>>,
    /// Per cell, itself and its neighbours in increasing number (a neighbour listed
    /// twice twice, [`NONE`] after the last): the order in which a scatter over the
    /// cells in order reaches it, for the gathers that keep that order.
    givers: Vec<[u32; 5]>,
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
        let rows = (0..g.ny)
            .map(|j| {
                let below = if j > 0 {
                    Some(j - 1)
                } else {
                    py.then(|| g.ny - 1)
                };
                let above = if j + 1 < g.ny {
                    Some(j + 1)
                } else {
                    py.then_some(0)
                };
                below.zip(above).map(|(s, n)| (s * g.nx, n * g.nx))
            })
            .collect();
        let givers = nb
            .iter()
            .enumerate()
            .map(|(c, of)| {
                let mut g = [NONE; 5];
                g[0] = c as u32;
                let mut m = 1;
                for &k in of.iter().filter(|&&k| k != NONE) {
                    g[m] = k;
                    m += 1;
                }
                g[..m].sort_unstable();
                g
            })
            .collect();
        Neighbours {
            nb,
            count,
            nx: g.nx,
            rows,
            givers,
        }
    }

    pub fn of(&self, cell: usize) -> &[u32; 4] {
        &self.nb[cell]
    }

    /// The number k of a cell's face neighbours (4, fewer beside a wall).
    #[inline(always)]
    pub fn count(&self, cell: usize) -> f64 {
        self.count[cell]
    }

    /// Writes `cell(c)` into `out[c]` for every cell, except that each row with
    /// neighbours below and above hands its inner cells to `inner(o, c0, below, above)`
    /// instead: `o` their `out`, the cells from c0 on, whose neighbours are at c ∓ 1
    /// and at the same column from `below` and `above` on.
    #[inline(always)]
    fn each(
        &self,
        out: &mut [f64],
        mut cell: impl FnMut(usize) -> f64,
        mut inner: impl FnMut(&mut [f64], usize, usize, usize),
    ) {
        let nx = self.nx;
        for (j, rows) in self.rows.iter().enumerate() {
            let r = nx * j;
            match rows {
                Some((below, above)) if nx >= 3 => {
                    out[r] = cell(r);
                    inner(&mut out[r + 1..r + nx - 1], r + 1, below + 1, above + 1);
                    out[r + nx - 1] = cell(r + nx - 1);
                }
                _ => (r..r + nx).for_each(|c| out[c] = cell(c)),
            }
        }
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

/// What a cell of weight w and share a gives each neighbour in the transpose: w a, or
/// nothing from a cell the smoothing leaves alone (w = 0).
#[inline(always)]
fn given(w: f64, a: f64) -> f64 {
    if w == 0.0 { 0.0 } else { w * a }
}

impl Smoother<'_> {
    /// The neighbour weight of cell c.
    #[inline(always)]
    fn weight(&self, count: &[f64], c: usize) -> f64 {
        let n_nb: f64 = self
            .neighbours
            .of(c)
            .iter()
            .filter(|&&k| k != NONE)
            .map(|&k| count[k as usize])
            .sum();
        neighbour_weight(count[c], n_nb, self.n_min)
    }

    /// The neighbour weight of every cell, into `w`. The inner cells of a row with
    /// neighbours below and above on slices, with selects for `neighbour_weight`'s
    /// cases, so that the loop runs four wide; the same operations as [`Self::weight`]
    /// (the sum of the four counts, none of them −0, does not depend on the sum's start).
    pub fn weights(&self, count: &[f64], w: &mut [f64]) {
        let n_min = self.n_min;
        self.neighbours.each(
            w,
            |c| self.weight(count, c),
            |out, c0, below, above| {
                let m = out.len();
                let at = |o| span(count, o, m);
                let (nc, nw, ne, ns, nn) = (at(c0), at(c0 - 1), at(c0 + 1), at(below), at(above));
                for i in 0..m {
                    let n_nb = nw[i] + ne[i] + ns[i] + nn[i];
                    let lacking = ((n_min - nc[i]) / n_nb).min(1.0);
                    let partial = if n_nb > 0.0 { lacking } else { 1.0 };
                    out[i] = if nc[i] >= n_min { 0.0 } else { partial };
                }
            },
        );
    }

    /// Cell c of [`Smoother::extensive`].
    #[inline(always)]
    fn extensive_cell(&self, w: &[f64], q: &[f64], c: usize) -> f64 {
        if w[c] == 0.0 {
            return q[c];
        }
        let mut sum = 0.0;
        for &nb in self.neighbours.of(c) {
            if nb != NONE {
                sum += q[nb as usize];
            }
        }
        (q[c] + w[c] * sum) / (1.0 + self.neighbours.count(c) * w[c])
    }

    /// Extensive field q → smoothed `out`, with the weights from [`Smoother::weights`];
    /// the inner cells of a row as in [`Smoother::weights`], with the operations of
    /// [`Self::extensive_cell`] (the neighbours in its order, west, east, south, north).
    pub fn extensive(&self, w: &[f64], q: &[f64], out: &mut [f64]) {
        self.neighbours.each(
            out,
            |c| self.extensive_cell(w, q, c),
            |o, c0, below, above| {
                let m = o.len();
                let at = |f, o| span(f, o, m);
                let (qc, qw, qe, qs, qn) = (
                    at(q, c0),
                    at(q, c0 - 1),
                    at(q, c0 + 1),
                    at(q, below),
                    at(q, above),
                );
                let wc = at(w, c0);
                for i in 0..m {
                    let sum = 0.0 + qw[i] + qe[i] + qs[i] + qn[i];
                    // These cells have all four neighbours (`count` 4).
                    let v = (qc[i] + wc[i] * sum) / (1.0 + 4.0 * wc[i]);
                    o[i] = if wc[i] == 0.0 { qc[i] } else { v };
                }
            },
        );
    }

    /// The transpose of [`Smoother::extensive`]: `out = Sᵀ y`. A force that the gas
    /// assigns to the smoothed α_s is carried back to the parcels through it, so that
    /// gas and parcels together feel it exactly once. `y` is overwritten (with each
    /// cell's share a = y / (1 + k w) it keeps, y itself where w = 0).
    ///
    /// Cell c gives a to itself and w a to each of its neighbours. Each cell gathers
    /// what it is given, adding it from 0 in the order of the giving cells' numbers: the
    /// sums of the form that scatters the cells in order ([`Self::adjoint_by_scatter`],
    /// the reference), bit for bit. The inner cells of a row with neighbours below and
    /// above, whose givers in order are below, c − 1, c, c + 1 and above (or, across a
    /// periodic seam, those rows' order turned), take them on slices.
    pub fn extensive_adjoint(&self, w: &[f64], y: &mut [f64], out: &mut [f64]) {
        let n = y.len();
        let (w, count) = (&w[..n], &self.neighbours.count[..n]);
        for c in 0..n {
            let a = y[c] / (1.0 + count[c] * w[c]);
            y[c] = if w[c] == 0.0 { y[c] } else { a };
        }
        let a = &*y;
        self.neighbours.each(
            out,
            |c| self.adjoint_cell(w, a, c),
            |o, c0, below, above| {
                let m = o.len();
                let at = |f, o| span(f, o, m);
                let (ws, wwst, weast, wn) =
                    (at(w, below), at(w, c0 - 1), at(w, c0 + 1), at(w, above));
                let (as_, awst, ac, aeast, an) = (
                    at(a, below),
                    at(a, c0 - 1),
                    at(a, c0),
                    at(a, c0 + 1),
                    at(a, above),
                );
                let g = given;
                // The givers in increasing number: below, c − 1, c, c + 1, above; across a
                // periodic seam the row below (of the first row) comes last, or the row
                // above (of the last row) first.
                match (below < c0, above > c0) {
                    (true, true) => {
                        for i in 0..m {
                            o[i] = 0.0
                                + g(ws[i], as_[i])
                                + g(wwst[i], awst[i])
                                + ac[i]
                                + g(weast[i], aeast[i])
                                + g(wn[i], an[i]);
                        }
                    }
                    (false, true) => {
                        for i in 0..m {
                            o[i] = 0.0
                                + g(wwst[i], awst[i])
                                + ac[i]
                                + g(weast[i], aeast[i])
                                + g(wn[i], an[i])
                                + g(ws[i], as_[i]);
                        }
                    }
                    (true, false) => {
                        for i in 0..m {
                            o[i] = 0.0
                                + g(wn[i], an[i])
                                + g(ws[i], as_[i])
                                + g(wwst[i], awst[i])
                                + ac[i]
                                + g(weast[i], aeast[i]);
                        }
                    }
                    // Below after and above before: a row both first and last, which
                    // a grid of at least two rows never has; cell by cell all the same.
                    (false, false) => {
                        for (i, o) in o.iter_mut().enumerate() {
                            *o = self.adjoint_cell(w, a, c0 + i);
                        }
                    }
                }
            },
        );
    }

    /// What cell c gathers in [`Self::extensive_adjoint`] from the shares `a`: from each
    /// of its givers in increasing number.
    #[inline(always)]
    fn adjoint_cell(&self, w: &[f64], a: &[f64], c: usize) -> f64 {
        let mut sum = 0.0;
        for &k in &self.neighbours.givers[c] {
            if k == NONE {
                break;
            }
            let k = k as usize;
            sum += if k == c { a[c] } else { given(w[k], a[k]) };
        }
        sum
    }

    /// [`Self::extensive_adjoint`] as a scatter over the cells in order: the reference
    /// the gather is tested against.
    #[cfg(test)]
    fn adjoint_by_scatter(&self, w: &[f64], y: &[f64], out: &mut [f64]) {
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
    ///
    /// The inner cells of a row as in [`Smoother::weights`], with the operations of
    /// [`Self::intensive_cell`].
    pub fn intensive(&self, w: &[f64], mass: &[f64], phi: &[f64], out: &mut [f64]) {
        self.neighbours.each(
            out,
            |c| self.intensive_cell(w, mass, phi, c),
            |o, c0, below, above| {
                let m = o.len();
                let at = |f, o| span(f, o, m);
                let (mc, pc, wc) = (at(mass, c0), at(phi, c0), at(w, c0));
                let (mw, pw, me, pe) = (
                    at(mass, c0 - 1),
                    at(phi, c0 - 1),
                    at(mass, c0 + 1),
                    at(phi, c0 + 1),
                );
                let (ms, ps, mn, pn) = (
                    at(mass, below),
                    at(phi, below),
                    at(mass, above),
                    at(phi, above),
                );
                for i in 0..m {
                    let (num0, den0) = (mc[i] * pc[i], mc[i]);
                    let wi = wc[i];
                    let num = num0
                        + wi * mw[i] * pw[i]
                        + wi * me[i] * pe[i]
                        + wi * ms[i] * ps[i]
                        + wi * mn[i] * pn[i];
                    let den = den0 + wi * mw[i] + wi * me[i] + wi * ms[i] + wi * mn[i];
                    let (num, den) = if wi > 0.0 { (num, den) } else { (num0, den0) };
                    o[i] = if den > 0.0 { num / den } else { 0.0 };
                }
            },
        );
    }

    /// Cell c of [`Smoother::intensive`].
    #[inline(always)]
    fn intensive_cell(&self, w: &[f64], mass: &[f64], phi: &[f64], c: usize) -> f64 {
        let (mut num, mut den) = (mass[c] * phi[c], mass[c]);
        if w[c] > 0.0 {
            for &nb in self.neighbours.of(c) {
                if nb != NONE {
                    num += w[c] * mass[nb as usize] * phi[nb as usize];
                    den += w[c] * mass[nb as usize];
                }
            }
        }
        if den > 0.0 { num / den } else { 0.0 }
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

    /// The passes, whose inner cells go four wide, are their cells' formulas bit for
    /// bit ([`Smoother::weight`], [`Smoother::extensive_cell`],
    /// [`Smoother::intensive_cell`], which take every neighbour from the table), on
    /// random counts with full and empty cells, periodic, walled on the sides and
    /// walled all round.
    #[test]
    fn passes_are_their_cells_formulas() {
        let g = Grid::new(9, 7, 9.0, 7.0);
        let n = g.n_cells();
        // Counts 0–22, and an empty block whose middle cell has no parcel around it.
        let count: Vec<f64> = (0..n)
            .map(|k| {
                let (i, j) = (k % 9, k / 9);
                let empty = (3..6).contains(&i) && (2..5).contains(&j);
                if empty { 0.0 } else { ((k * 7919) % 23) as f64 }
            })
            .collect();
        let q: Vec<f64> = (0..n).map(|k| ((k * 31) % 17) as f64 * 0.01).collect();
        let phi: Vec<f64> = (0..n).map(|k| ((k * 13) % 11) as f64 - 5.0).collect();
        for bc in Boundaries::three_kinds() {
            let nb = Neighbours::new(&g, &bc);
            let sm = Smoother {
                neighbours: &nb,
                n_min: 10.0,
            };
            let mut w = vec![0.0; n];
            sm.weights(&count, &mut w);
            assert!(w.contains(&0.0) && w.contains(&1.0));
            assert!(w.iter().any(|&v| v > 0.0 && v < 1.0));
            let (mut e, mut i) = (vec![0.0; n], vec![0.0; n]);
            sm.extensive(&w, &q, &mut e);
            sm.intensive(&w, &count, &phi, &mut i);
            for c in 0..n {
                assert_eq!(
                    w[c].to_bits(),
                    sm.weight(&count, c).to_bits(),
                    "{bc:?} w {c}"
                );
                assert_eq!(
                    e[c].to_bits(),
                    sm.extensive_cell(&w, &q, c).to_bits(),
                    "{bc:?} e {c}"
                );
                let want = sm.intensive_cell(&w, &count, &phi, c);
                assert_eq!(i[c].to_bits(), want.to_bits(), "{bc:?} i {c}");
            }
        }
    }

    /// The gathered transpose is the scattered one, bit for bit: walls and periodic
    /// sides in both directions, grids two cells wide or high (a neighbour listed
    /// twice), weights with zeros.
    #[test]
    fn adjoint_gather_is_the_scatter() {
        use crate::boundary::Boundary;
        let wall = Boundary::NoSlipWall;
        let periodic = Boundaries::periodic();
        let sides = [
            periodic,
            Boundaries {
                left: wall,
                right: wall,
                ..periodic
            },
            Boundaries {
                bottom: wall,
                top: wall,
                ..periodic
            },
            Boundaries {
                left: wall,
                right: wall,
                bottom: wall,
                top: wall,
                ..Boundaries::periodic()
            },
        ];
        for (nx, ny) in [(7, 6), (9, 8), (2, 5), (5, 2), (3, 3), (2, 2)] {
            let g = Grid::new(nx, ny, 1.0, 1.0);
            let n = nx * ny;
            for bc in sides {
                let nb = Neighbours::new(&g, &bc);
                let sm = Smoother {
                    neighbours: &nb,
                    n_min: 10.0,
                };
                // Any weights give the same sums both ways: every fifth zero (a full
                // cell), the others of any size.
                let w: Vec<f64> = (0..n)
                    .map(|k| {
                        if k % 5 == 0 {
                            0.0
                        } else {
                            0.1 + (k as f64 * 1.3).sin().abs()
                        }
                    })
                    .collect();
                // Values whose sums round, so that their order shows.
                let y: Vec<f64> = (0..n).map(|k| (k as f64 * 0.77).sin() * 3.1).collect();
                let (mut gathered, mut scattered) = (vec![0.0; n], vec![0.0; n]);
                sm.adjoint_by_scatter(&w, &y, &mut scattered);
                sm.extensive_adjoint(&w, &mut y.clone(), &mut gathered);
                for c in 0..n {
                    assert_eq!(
                        gathered[c].to_bits(),
                        scattered[c].to_bits(),
                        "{nx}×{ny} {bc:?} cell {c}: {} against {}",
                        gathered[c],
                        scattered[c]
                    );
                }
            }
        }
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
        sm.extensive_adjoint(&w, &mut y.clone(), &mut sty);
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
