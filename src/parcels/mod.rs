//! Lagrangian parcels of the DDPM: storage, shape functions, deposition to the grid,
//! the minimum-parcel smoothing, and random streams.
//!
//! A parcel stands for `weight` real particles of one diameter and density; it
//! carries its position, velocity, granular temperature Θ_p and a tag (e.g. which
//! injection patch it came from). Parcels are a structure of arrays, kept ordered by
//! cell ([`Parcels::sort_by_cell`]) so that the deposition and interpolation loops walk
//! the grid in order.

pub mod cap;
pub mod random;
pub mod shape;
pub mod smoothing;

use rayon::prelude::*;

use crate::grid::Grid;

/// The parcels, one entry per parcel in each array.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Parcels {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    /// Particle diameter, m.
    pub d: Vec<f64>,
    /// Particle density, kg/m³.
    pub rho: Vec<f64>,
    /// Number of real particles the parcel stands for (per metre of depth in 2D).
    pub weight: Vec<f64>,
    /// Granular temperature Θ_p, m²/s².
    pub theta: Vec<f64>,
    pub tag: Vec<u32>,
    /// Unique id, for random streams and tracing.
    pub id: Vec<u64>,
    /// The volume of each parcel's particles, [`volume`]`(weight, d)`: fixed for a
    /// parcel's life, and kept so that the passes of a step read it instead of
    /// computing it (a division a parcel and pass). Every method that adds, removes or
    /// reorders parcels keeps it; code that writes `weight` or `d` itself calls
    /// [`Parcels::refresh_volumes`].
    vol: Vec<f64>,
}

/// Volume of the particles of a parcel of `weight` particles of diameter `d` (per metre
/// of depth), m³: what [`Parcels::volume`] gives, for loops over parcel slices.
#[inline(always)]
pub fn volume(weight: f64, d: f64) -> f64 {
    weight * std::f64::consts::PI / 6.0 * d.powi(3)
}

/// Consecutive parcels, read only: each array's slice over the same range.
#[derive(Debug, Clone, Copy)]
pub struct ParcelSlices<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub u: &'a [f64],
    pub v: &'a [f64],
    pub d: &'a [f64],
    pub rho: &'a [f64],
    pub weight: &'a [f64],
    pub theta: &'a [f64],
    /// The volume of each parcel's particles ([`volume`]).
    pub vol: &'a [f64],
}

/// One chunk of consecutive parcels: what a pass that moves them may change, and what
/// it reads.
pub struct ChunkMut<'a> {
    pub x: &'a mut [f64],
    pub y: &'a mut [f64],
    pub u: &'a mut [f64],
    pub v: &'a mut [f64],
    pub theta: &'a mut [f64],
    pub rho: &'a [f64],
    pub id: &'a [u64],
}

/// Everything needed to add one parcel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewParcel {
    pub x: f64,
    pub y: f64,
    pub u: f64,
    pub v: f64,
    pub d: f64,
    pub rho: f64,
    pub weight: f64,
    pub theta: f64,
    pub tag: u32,
    pub id: u64,
}

impl Parcels {
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    pub fn push(&mut self, p: NewParcel) {
        self.x.push(p.x);
        self.y.push(p.y);
        self.u.push(p.u);
        self.v.push(p.v);
        self.d.push(p.d);
        self.rho.push(p.rho);
        self.weight.push(p.weight);
        self.theta.push(p.theta);
        self.tag.push(p.tag);
        self.id.push(p.id);
        self.vol.push(volume(p.weight, p.d));
    }

    /// Recomputes every parcel's volume from `weight` and `d`, after they were written
    /// other than through [`Parcels::push`] (a checkpoint read into the arrays).
    pub fn refresh_volumes(&mut self) {
        self.vol.clear();
        let (w, d) = (&self.weight, &self.d);
        self.vol
            .extend(w.iter().zip(d).map(|(&w, &d)| volume(w, d)));
    }

    /// The parcels `range`, every array sliced over it.
    pub fn slices(&self, range: std::ops::Range<usize>) -> ParcelSlices<'_> {
        ParcelSlices {
            x: &self.x[range.clone()],
            y: &self.y[range.clone()],
            u: &self.u[range.clone()],
            v: &self.v[range.clone()],
            d: &self.d[range.clone()],
            rho: &self.rho[range.clone()],
            weight: &self.weight[range.clone()],
            theta: &self.theta[range.clone()],
            vol: &self.vol[range],
        }
    }

    /// The parcels in chunks of `size` consecutive parcels (the last may be shorter),
    /// for a pass that moves them in parallel.
    pub fn par_chunks_mut(
        &mut self,
        size: usize,
    ) -> impl IndexedParallelIterator<Item = ChunkMut<'_>> {
        (
            self.x.par_chunks_mut(size),
            self.y.par_chunks_mut(size),
            self.u.par_chunks_mut(size),
            self.v.par_chunks_mut(size),
            self.theta.par_chunks_mut(size),
            self.rho.par_chunks(size),
            self.id.par_chunks(size),
        )
            .into_par_iter()
            .map(|(x, y, u, v, theta, rho, id)| ChunkMut {
                x,
                y,
                u,
                v,
                theta,
                rho,
                id,
            })
    }

    /// Removes parcel k by moving the last one into its place.
    pub fn swap_remove(&mut self, k: usize) {
        self.x.swap_remove(k);
        self.y.swap_remove(k);
        self.u.swap_remove(k);
        self.v.swap_remove(k);
        self.d.swap_remove(k);
        self.rho.swap_remove(k);
        self.weight.swap_remove(k);
        self.theta.swap_remove(k);
        self.tag.swap_remove(k);
        self.id.swap_remove(k);
        self.vol.swap_remove(k);
    }

    /// Volume of the particles of parcel k (per metre of depth), m³.
    #[inline(always)]
    pub fn volume(&self, k: usize) -> f64 {
        self.vol[k]
    }

    #[inline(always)]
    pub fn mass(&self, k: usize) -> f64 {
        self.rho[k] * self.volume(k)
    }

    pub fn total_mass(&self) -> f64 {
        (0..self.len()).map(|k| self.mass(k)).sum()
    }

    pub fn total_volume(&self) -> f64 {
        (0..self.len()).map(|k| self.volume(k)).sum()
    }

    /// Σ m_p u_p, Σ m_p v_p.
    pub fn momentum(&self) -> [f64; 2] {
        let mut m = [0.0; 2];
        for k in 0..self.len() {
            let mk = self.mass(k);
            m[0] += mk * self.u[k];
            m[1] += mk * self.v[k];
        }
        m
    }

    /// Reorders the parcels by the cell they are in (a stable counting sort), so that
    /// loops over parcels walk the grid in order. The order of parcels within a cell is
    /// kept, so the result is deterministic.
    pub fn sort_by_cell(&mut self, grid: &Grid, scratch: &mut SortScratch) {
        let n = self.len();
        let nc = grid.n_cells();
        scratch.start.clear();
        scratch.start.resize(nc + 1, 0);
        // The cells in parallel; the counts, their running sums and the order (a
        // stable counting sort) one after the other; the arrays permuted in parallel.
        // The order is that of a serial sort, whatever the threads.
        scratch.cell.clear();
        scratch.cell.resize(n, 0);
        let (x, y) = (&self.x[..n], &self.y[..n]);
        scratch
            .cell
            .par_chunks_mut(SORT_CHUNK)
            .enumerate()
            .for_each(|(b, cells)| {
                for (l, c) in cells.iter_mut().enumerate() {
                    let k = b * SORT_CHUNK + l;
                    *c = shape::cell_of(grid, x[k], y[k]) as u32;
                }
            });
        for &c in &scratch.cell {
            scratch.start[c as usize + 1] += 1;
        }
        for c in 0..nc {
            scratch.start[c + 1] += scratch.start[c];
        }
        scratch.order.clear();
        scratch.order.resize(n, 0);
        for k in 0..n {
            let c = scratch.cell[k] as usize;
            scratch.order[scratch.start[c]] = k as u32;
            scratch.start[c] += 1;
        }
        let perm = &scratch.order;
        fn permute<T: Copy + Default + Send + Sync>(
            v: &mut Vec<T>,
            perm: &[u32],
            tmp: &mut Vec<T>,
        ) {
            tmp.clear();
            tmp.resize(perm.len(), T::default());
            let src = &v[..];
            tmp.par_chunks_mut(SORT_CHUNK)
                .zip(perm.par_chunks(SORT_CHUNK))
                .for_each(|(t, p)| {
                    for (t, &k) in t.iter_mut().zip(p) {
                        *t = src[k as usize];
                    }
                });
            std::mem::swap(v, tmp);
        }
        let mut f = std::mem::take(&mut scratch.f64s);
        for v in [
            &mut self.x,
            &mut self.y,
            &mut self.u,
            &mut self.v,
            &mut self.d,
            &mut self.rho,
            &mut self.weight,
            &mut self.theta,
            &mut self.vol,
        ] {
            permute(v, perm, &mut f);
        }
        scratch.f64s = f;
        let mut t = std::mem::take(&mut scratch.u32s);
        permute(&mut self.tag, perm, &mut t);
        scratch.u32s = t;
        let mut i = std::mem::take(&mut scratch.u64s);
        permute(&mut self.id, perm, &mut i);
        scratch.u64s = i;
    }
}

/// Parcels a parallel piece of [`Parcels::sort_by_cell`] takes.
const SORT_CHUNK: usize = 8192;

/// Work arrays of [`Parcels::sort_by_cell`].
#[derive(Debug, Clone, Default)]
pub struct SortScratch {
    start: Vec<usize>,
    cell: Vec<u32>,
    order: Vec<u32>,
    f64s: Vec<f64>,
    u32s: Vec<u32>,
    u64s: Vec<u64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Over 10,000 parcels in 143 cells the sort gives the order of a stable sort by
    /// cell (the standard library's, as reference), with every array moved alike; and
    /// sorting again changes nothing.
    /// `n` parcels placed at random over `lx × ly`, every property varied (diameter,
    /// density, weight and Θ at random; velocity and tag from the index).
    fn random_parcels(n: u64, lx: f64, ly: f64, seed: u64) -> Parcels {
        let mut p = Parcels::default();
        let mut rng = random::Stream::new(seed, random::Purpose::InitialPositions, 0);
        let mut next = || rng.uniform();
        for k in 0..n {
            p.push(NewParcel {
                x: lx * next(),
                y: ly * next(),
                u: k as f64,
                v: -(k as f64),
                d: 1e-4 * (1.0 + next()),
                rho: 1500.0 + next(),
                weight: 1.0 + next(),
                theta: next(),
                tag: (k % 7) as u32,
                id: k,
            });
        }
        p
    }

    #[test]
    fn sort_by_cell_is_the_stable_order() {
        let grid = Grid::new(13, 11, 1.3, 1.1);
        let p = random_parcels(10_000, 1.3, 1.1, 12345);
        let mut expected: Vec<usize> = (0..p.len()).collect();
        expected.sort_by_key(|&k| shape::cell_of(&grid, p.x[k], p.y[k]));
        let mut q = p.clone();
        let mut scratch = SortScratch::default();
        q.sort_by_cell(&grid, &mut scratch);
        for (k, &j) in expected.iter().enumerate() {
            assert_eq!(q.id[k], j as u64);
            assert_eq!(
                (q.x[k], q.y[k], q.u[k], q.v[k], q.d[k]),
                (p.x[j], p.y[j], p.u[j], p.v[j], p.d[j])
            );
            assert_eq!(
                (q.rho[k], q.weight[k], q.theta[k], q.tag[k]),
                (p.rho[j], p.weight[j], p.theta[j], p.tag[j])
            );
        }
        let sorted = q.clone();
        q.sort_by_cell(&grid, &mut scratch);
        assert_eq!(q, sorted);
    }

    #[test]
    fn sort_by_cell_orders_and_keeps_every_parcel() {
        let grid = Grid::new(4, 3, 4.0, 3.0);
        let mut p = Parcels::default();
        for k in 0..50u64 {
            let x = ((k * 37) % 400) as f64 / 100.0;
            let y = ((k * 53) % 300) as f64 / 100.0;
            p.push(NewParcel {
                x,
                y,
                u: k as f64,
                v: 0.0,
                d: 1e-4,
                rho: 1.0,
                weight: 1.0,
                theta: 0.0,
                tag: k as u32,
                id: k,
            });
        }
        let before = p.clone();
        p.sort_by_cell(&grid, &mut SortScratch::default());
        let cells: Vec<usize> = (0..p.len())
            .map(|k| shape::cell_of(&grid, p.x[k], p.y[k]))
            .collect();
        assert!(cells.windows(2).all(|w| w[0] <= w[1]));
        let mut ids = p.id.clone();
        ids.sort();
        assert_eq!(ids, before.id);
        for k in 0..p.len() {
            let j = p.id[k] as usize;
            assert_eq!(
                (p.x[k], p.u[k], p.tag[k]),
                (before.x[j], before.u[j], before.tag[j])
            );
        }
    }

    /// The volume each parcel keeps is `volume(weight, d)` bit for bit, whatever moved
    /// the parcels: adding, removing from the middle, re-sorting, and weights written
    /// directly and then refreshed (as a checkpoint is read).
    #[test]
    fn volumes_follow_the_parcels() {
        let grid = Grid::new(7, 5, 0.7, 0.5);
        let mut p = random_parcels(2_000, 0.7, 0.5, 7);
        let check = |p: &Parcels, what: &str| {
            assert_eq!(p.slices(0..p.len()).vol.len(), p.len(), "{what}");
            for k in 0..p.len() {
                let v = volume(p.weight[k], p.d[k]);
                assert_eq!(p.volume(k).to_bits(), v.to_bits(), "{what}: parcel {k}");
            }
        };
        check(&p, "pushed");
        for k in [0, 17, 999, 500] {
            p.swap_remove(k);
        }
        check(&p, "removed");
        p.sort_by_cell(&grid, &mut SortScratch::default());
        check(&p, "sorted");
        for w in p.weight.iter_mut() {
            *w *= 3.0;
        }
        p.refresh_volumes();
        check(&p, "refreshed");
        assert!(p.total_volume() > 0.0);
    }
}
