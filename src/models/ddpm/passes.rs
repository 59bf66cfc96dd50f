//! The passes of a DDPM step over the parcels, threaded over fixed chunks.
//!
//! The parcels are cut into chunks of [`CHUNK`] consecutive parcels, a size that does
//! not depend on the number of threads. Each chunk deposits into buffers of its own
//! that cover only the band of grid rows its parcels touch (the parcels are kept
//! ordered by cell, so a chunk spans a few rows); the buffers are then added into the
//! grid in chunk order, the grid rows in parallel. Every grid sum is thus the same
//! sequence of floating-point additions whatever the number of threads, and a run gives
//! the same numbers, bit for bit, on 1, 2 or N threads (no atomics, no per-thread
//! partial sums).
//!
//! 1. [`deposit`]: parcel count, volume, mass, momentum and m Θ per cell.
//! 2. [`drag`]: F_D, B = ΔtF_D/(1+ΔtF_D) and ũ_old of every parcel (kept in its
//!    chunk for the push), β̃ and β̃ ũ_old on the faces, m F_D per cell.
//! 3. [`theta`]: Θ_p of every parcel, from the KTGF fields and what the drag pass kept
//!    (run beside the gas's pressure solve: it does not need the new gas).
//! 4. [`push`]: the new velocity and position of every parcel with the new gas, and the
//!    sides (periodic wrap, wall reflection, outlet flagged).
//!
//! With the gas given the solids of the middle of the step ([`super::GasAlphaAt`]),
//! [`deposit_ahead`] runs between the drag and the gas: parcel count and volume per
//! cell of the parcels moved half a step ahead, each parcel's cell of that deposit kept
//! for the push (the pressure force comes back through it).
//!
//! The band of a chunk is found in [`deposit`] and reused by [`drag`], which runs on
//! the same positions (both come before the push of the step); so are, with the
//! nearest-cell deposition, each parcel's cell and face stencils.

use rayon::prelude::*;

use super::theta_p;
use crate::boundary::{Boundaries, Boundary, Side};
use crate::closures::drag::{ALPHA_G_MIN, DragBatch, DragLaw};
use crate::grid::Grid;
use crate::models::ROWS_MIN;
use crate::parcels::shape::{Bilinear, Deposition, NearestBatch, Shapes, Stencil4, cell_row};
use crate::parcels::{ParcelSlices, Parcels};

/// Bytes of the parcel arrays one DDPM step with the KTGF reads or writes per parcel
/// (the grid fields, a few hundred kB, stay in cache and are not counted), with the
/// nearest-cell deposition of the study: the deposit reads x, y, u, v, ρ, Θ and the
/// volume (56) and writes the two face stencils (64, compact) and the cell (4); the drag
/// reads u, v, d, ρ and the volume (40) and the stencils and cell (68), and writes B,
/// F_D, ũ_old, ṽ_old (32) and the KTGF acceleration (16); the Θ_p update reads ρ, Θ (16),
/// the cell and F_D (12) and writes Θ (8); the push reads x, y, u, v, ρ (40) and what
/// the drag wrote for it (108: the stencils, the cell, the KTGF acceleration, B, ũ_old,
/// ṽ_old) and writes x, y, u, v (32). The re-sort every few steps is not counted.
pub const PARCEL_BYTES_PER_STEP: usize =
    (56 + 68) + (40 + 68 + 32 + 16) + (16 + 12 + 8) + (40 + 108 + 32);

/// Parcels per chunk: small enough that two threads share the work evenly, large
/// enough that a chunk's band (its rows plus one on either side) is mostly its own.
pub const CHUNK: usize = 2048;

/// Re-slices each named slice to its first `n` entries: the compiler then knows their
/// length, so that a loop over `0..n` indexes them without bounds checks (a
/// comparison and a branch per array and parcel otherwise).
macro_rules! first_n {
    ($n:expr; $($s:ident),+ $(,)?) => {
        $(let $s = &$s[..$n];)+
    };
}

/// The grid rows a chunk touches: `rows` rows from `base`, wrapping past the last row
/// when y is periodic.
#[derive(Debug, Clone, Copy, Default)]
struct Band {
    base: usize,
    rows: usize,
    ny: usize,
    periodic: bool,
}

/// The lowest and highest of the heights `y` that are not NaN (∞ and −∞ if none), and
/// whether any is NaN. Eight lanes of plain minima and maxima, so that successive
/// comparisons do not wait on each other and the loop vectorises; the lowest and
/// highest are exact whatever the order they are found in.
fn extremes(y: &[f64]) -> (f64, f64, bool) {
    const L: usize = 8;
    let (mut lo, mut hi) = ([f64::INFINITY; L], [f64::NEG_INFINITY; L]);
    // 1 in a lane that met a NaN (a float, so that the lanes stay vector lanes).
    let mut nan = [0.0f64; L];
    let mut take = |k: usize, yk: f64| {
        // A NaN compares false and leaves the lane as it was.
        lo[k] = if yk < lo[k] { yk } else { lo[k] };
        hi[k] = if yk > hi[k] { yk } else { hi[k] };
        nan[k] = if yk.is_nan() { 1.0 } else { nan[k] };
    };
    let blocks = y.chunks_exact(L);
    for (k, &yk) in blocks.remainder().iter().enumerate() {
        take(k, yk);
    }
    for q in blocks {
        for k in 0..L {
            take(k, q[k]);
        }
    }
    let lowest = lo
        .into_iter()
        .fold(f64::INFINITY, |a, b| if b < a { b } else { a });
    let highest = hi
        .into_iter()
        .fold(f64::NEG_INFINITY, |a, b| if b > a { b } else { a });
    (lowest, highest, nan.contains(&1.0))
}

/// The lowest height of the upper half of the domain (at or above `half`) and the
/// highest of the lower half, where both halves hold heights of `y` (NaN heights in
/// neither).
fn halves(y: &[f64], half: f64) -> Option<(f64, f64)> {
    let (mut lo_u, mut hi_l) = (None::<f64>, None::<f64>);
    for &yk in y {
        if yk >= half && lo_u.is_none_or(|v| yk < v) {
            lo_u = Some(yk);
        }
        if yk < half && hi_l.is_none_or(|v| yk > v) {
            hi_l = Some(yk);
        }
    }
    lo_u.zip(hi_l)
}

impl Band {
    /// The band of the parcels at heights `y`: their cell rows and one more on either
    /// side (the bilinear stencils reach the neighbouring row, the y-faces the row
    /// above). With y periodic the rows may run across the top and on from row 0: the
    /// chunk of the highest rows holds, a step after a sort, parcels that crossed the top
    /// into the lowest rows (and the chunk of the lowest rows parcels that crossed the
    /// bottom), whose band is then the few rows on either side of the seam, not every
    /// row between.
    fn of(grid: &Grid, periodic: bool, y: &[f64]) -> Band {
        let ny = grid.ny;
        if y.is_empty() {
            return Band {
                base: 0,
                rows: 0,
                ny,
                periodic,
            };
        }
        // The row of a height is monotone in it, so the lowest and highest rows are
        // those of the lowest and highest parcel: two comparisons a parcel, one
        // division a chunk. A NaN height (row 0, as `cell_row` gives it) takes no part
        // in the comparisons and puts row 0 in the band.
        let (y_lo, y_hi, nan) = extremes(y);
        let (mut lo, mut hi) = (usize::MAX, 0);
        if y_lo <= y_hi {
            (lo, hi) = (cell_row(grid, y_lo), cell_row(grid, y_hi));
        }
        if nan {
            lo = 0;
        }
        let (base, rows) = if periodic {
            // Across the seam: from the lowest row of the upper half up through the top
            // and on to the highest row of the lower half, where that is the shorter
            // way round (both halves hold parcels). It is never shorter where the rows
            // between the lowest and the highest parcel are at most half the domain (it
            // holds the rows outside them), so the halves are looked at only where they
            // are more: in the chunks that hold parcels on either side of the seam.
            let seam = (!nan && hi - lo > ny / 2)
                .then(|| halves(y, 0.5 * grid.ly()))
                .flatten()
                .map(|(lo_u, hi_l)| {
                    let (from, to) = (cell_row(grid, lo_u), cell_row(grid, hi_l));
                    (from, to + ny - from)
                });
            match seam {
                Some((from, span)) if span < hi - lo && span + 3 < ny => {
                    ((from + ny - 1) % ny, span + 3)
                }
                _ if hi - lo + 3 >= ny => (0, ny),
                _ => ((lo + ny - 1) % ny, hi - lo + 3),
            }
        } else {
            // The y-faces have ny + 1 rows; the top wall face is row ny.
            let base = lo.saturating_sub(1);
            (base, (hi + 1).min(ny) + 1 - base)
        };
        Band {
            base,
            rows,
            ny,
            periodic,
        }
    }

    /// The index in the band's buffer of grid index `idx` of a layout with `stride`
    /// entries a row.
    #[inline(always)]
    fn local(&self, idx: u32, stride: usize) -> usize {
        let (idx, off) = (idx as usize, self.base * stride);
        if idx >= off {
            idx - off
        } else {
            debug_assert!(self.periodic);
            idx + self.ny * stride - off
        }
    }

    /// The row in the band of grid row `g` of a layout of `n_rows` rows, if the band
    /// holds it: the inverse of [`Band::rows`].
    #[inline]
    fn local_row(&self, g: usize, n_rows: usize) -> Option<usize> {
        if g >= n_rows {
            return None;
        }
        let r = if self.periodic {
            if g >= self.ny {
                return None;
            }
            (g + self.ny - self.base) % self.ny
        } else {
            g.checked_sub(self.base)?
        };
        (r < self.rows).then_some(r)
    }

    /// (row in the band, row in the grid) of every band row that exists in a layout
    /// of `n_rows` rows: the reference of [`Band::local_row`] in the tests.
    #[cfg(test)]
    fn rows(&self, n_rows: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.rows).filter_map(move |r| {
            let g = if self.periodic {
                (self.base + r) % self.ny
            } else {
                self.base + r
            };
            (g < n_rows).then_some((r, g))
        })
    }
}

/// What one chunk of parcels keeps between the passes of a step.
#[derive(Debug, Clone, Default)]
pub struct Chunk {
    band: Band,
    /// Deposit: count, volume, mass, x and y momentum, m Θ per cell of the band.
    cells: Vec<[f64; 6]>,
    /// Drag: m F_D per cell, β̃ and β̃ ũ_old per x-face and per y-face of the band.
    k_cell: Vec<f64>,
    xf: Vec<[f64; 2]>,
    yf: Vec<[f64; 2]>,
    /// Per parcel of the chunk: B, F_D and ũ_old from the drag pass.
    b: Vec<f64>,
    f_d: Vec<f64>,
    u_old: Vec<f64>,
    v_old: Vec<f64>,
    /// Per parcel: its x-face and y-face stencils (compact), its cell (the index alone for the
    /// nearest cell, `cell_idx`; the stencil for area weighting, `cell_st`) and its
    /// KTGF acceleration, used by the drag pass and again by the push (same positions,
    /// same KTGF fields). The stencils are found by the deposit with the nearest cell
    /// (in batches, with the cell it deposits to), by the drag with area weighting.
    faces: Vec<[Bilinear; 2]>,
    cell_idx: Vec<u32>,
    cell_st: Vec<Stencil4>,
    kacc: Vec<[f64; 2]>,
    /// The deposit half a step ahead (`deposit_ahead`): the parcels' heights there
    /// (for the band), the band of rows they touch, count and volume per cell of that
    /// band, and each parcel's cell (`cell_ahead`, nearest cell) or cell stencil
    /// (`st_ahead`, area weighting) there, which the push gathers the pressure
    /// gradient with.
    y_ahead: Vec<f64>,
    band_ahead: Band,
    cells_ahead: Vec<[f64; 2]>,
    cell_ahead: Vec<u32>,
    st_ahead: Vec<Stencil4>,
    floor_hits: u64,
    theta_clips: u64,
    /// Parcels of the chunk (index within it) that left through an outlet.
    leaving: Vec<u32>,
    /// The first parcel of the chunk whose velocity is not finite: id, x, y.
    non_finite: Option<(u64, f64, f64)>,
}

impl Chunk {
    /// The cells (nearest cell) or cell stencils (area weighting) of the chunk's first
    /// `n` parcels, of the deposit of the start of the step or of that half a step
    /// ahead (`ahead`); the other slice is empty.
    fn cells<const NEAREST: bool>(&self, n: usize, ahead: bool) -> (&[u32], &[Stencil4]) {
        let (idx, st) = if ahead {
            (&self.cell_ahead, &self.st_ahead)
        } else {
            (&self.cell_idx, &self.cell_st)
        };
        if NEAREST {
            (&idx[..n], &st[..0])
        } else {
            (&idx[..0], &st[..n])
        }
    }
}

/// The chunks of `n` parcels, grown as needed (their buffers are reused step to step).
pub fn chunks(all: &mut Vec<Chunk>, n: usize) -> &mut [Chunk] {
    let m = n.div_ceil(CHUNK);
    if all.len() < m {
        all.resize_with(m, Chunk::default);
    }
    &mut all[..m]
}

fn zeroed<T: Copy>(v: &mut Vec<T>, n: usize, zero: T) {
    v.clear();
    v.resize(n, zero);
}

/// The cell sums a deposition fills.
pub struct CellSums<'a> {
    pub count: &'a mut [f64],
    pub volume: &'a mut [f64],
    pub mass: &'a mut [f64],
    pub mom: [&'a mut [f64]; 2],
    pub mtheta: &'a mut [f64],
}

/// Deposits the parcels onto the cells: count, volume, mass, momentum and m Θ.
pub fn deposit(shapes: &Shapes, p: &Parcels, all: &mut Vec<Chunk>, out: CellSums) {
    let g = shapes.grid();
    let nx = g.nx;
    let py = shapes.periodic_y();
    let nearest = shapes.deposition == Deposition::NearestCell;
    chunks(all, p.len())
        .par_iter_mut()
        .with_max_len(1)
        .enumerate()
        .for_each(|(c, ch)| {
            let range = c * CHUNK..((c + 1) * CHUNK).min(p.len());
            ch.band = Band::of(g, py, &p.y[range.clone()]);
            zeroed(&mut ch.cells, ch.band.rows * nx, [0.0; 6]);
            if nearest {
                // Every entry is written by the pass.
                ch.faces.resize(range.len(), [Bilinear::default(); 2]);
                ch.cell_idx.resize(range.len(), 0);
                deposit_chunk::<true>(shapes, p, range, ch);
            } else {
                deposit_chunk::<false>(shapes, p, range, ch);
            }
        });
    // The chunks' buffers added into the grid row by row, the rows in parallel: each
    // cell gets its chunks' sums in chunk order, whatever the thread that does its row.
    let [mx, my] = out.mom;
    let chunks = &all[..p.len().div_ceil(CHUNK)];
    (
        out.count.par_chunks_mut(nx),
        out.volume.par_chunks_mut(nx),
        out.mass.par_chunks_mut(nx),
        mx.par_chunks_mut(nx),
        my.par_chunks_mut(nx),
        out.mtheta.par_chunks_mut(nx),
    )
        .into_par_iter()
        .with_min_len(ROWS_MIN)
        .enumerate()
        .for_each(|(row, (count, volume, mass, mx, my, mtheta))| {
            for f in [&mut *count, volume, mass, mx, my, mtheta] {
                f.fill(0.0);
            }
            for ch in chunks {
                let Some(r) = ch.band.local_row(row, g.ny) else {
                    continue;
                };
                let cells = &ch.cells[r * nx..(r + 1) * nx];
                for i in 0..nx {
                    let s = cells[i];
                    count[i] += s[0];
                    volume[i] += s[1];
                    mass[i] += s[2];
                    mx[i] += s[3];
                    my[i] += s[4];
                    mtheta[i] += s[5];
                }
            }
        });
}

fn deposit_chunk<const NEAREST: bool>(
    shapes: &Shapes,
    p: &Parcels,
    range: std::ops::Range<usize>,
    ch: &mut Chunk,
) {
    let nx = shapes.grid().nx;
    let n = range.len();
    let ParcelSlices {
        x,
        y,
        u,
        v,
        rho,
        theta,
        vol,
        ..
    } = p.slices(range);
    first_n!(n; x, y, u, v, rho, theta, vol);
    let sums = |k: usize| {
        let vk = vol[k];
        let mk = rho[k] * vk;
        [1.0, vk, mk, mk * u[k], mk * v[k], mk * theta[k]]
    };
    if !NEAREST {
        for k in 0..n {
            let a = sums(k);
            let sc = shapes.area_weighting(x[k], y[k]);
            for m in 0..4 {
                let s = &mut ch.cells[ch.band.local(sc.idx[m], nx)];
                for q in 0..6 {
                    s[q] += sc.w[m] * a[q];
                }
            }
        }
        return;
    }
    // The nearest cell with the two face stencils, in batches (four wide where the
    // processor can), kept for the drag pass, which runs on the same positions.
    let mut stencils = NearestBatch::default();
    const BATCH: usize = crate::parcels::shape::BATCH;
    let (faces, cells) = (&mut ch.faces[..n], &mut ch.cell_idx[..n]);
    for start in (0..n).step_by(BATCH) {
        let end = (start + BATCH).min(n);
        shapes.nearest_batch(&x[start..end], &y[start..end], &mut stencils);
        for k in start..end {
            let cell = stencils.cell[k - start];
            faces[k] = stencils.faces(k - start);
            cells[k] = cell;
            let a = sums(k);
            let s = &mut ch.cells[ch.band.local(cell, nx)];
            for q in 0..6 {
                s[q] += a[q];
            }
        }
    }
}

/// Parcel count and volume per cell of the parcels moved half a step ahead,
/// x + ½Δt u (the sides as [`ahead`] takes them), with the deposition's kernel: what the
/// gas is given with [`super::GasAlphaAt::MidStep`]. Each cell's sums are the same
/// sequence of additions as [`deposit`]'s of parcels placed there, so they are the same
/// bits. The parcels are not moved; each one's cell (stencil) there is kept for the push.
pub fn deposit_ahead(
    shapes: &Shapes,
    bc: &Boundaries,
    p: &Parcels,
    half_dt: f64,
    all: &mut Vec<Chunk>,
    count: &mut [f64],
    volume: &mut [f64],
) {
    let g = shapes.grid();
    let (nx, ny) = (g.nx, g.ny);
    let (lx, ly) = (g.lx(), g.ly());
    let nearest = shapes.deposition == Deposition::NearestCell;
    let n = p.len();
    chunks(all, n)
        .par_iter_mut()
        .with_max_len(1)
        .enumerate()
        .for_each(|(c, ch)| {
            let range = c * CHUNK..((c + 1) * CHUNK).min(n);
            let len = range.len();
            let ParcelSlices {
                x, y, u, v, vol, ..
            } = p.slices(range);
            first_n!(len; x, y, u, v, vol);
            // The heights first, for the band (with the nearest cell, the cells with
            // them); x ahead where the cells are found.
            if nearest {
                // Every entry is written.
                ch.y_ahead.resize(len, 0.0);
                ch.cell_ahead.resize(len, 0);
                let a = Ahead {
                    shapes,
                    bc,
                    half_dt,
                    pos: [x, y, u, v],
                };
                nearest_ahead(&a, &mut ch.y_ahead, &mut ch.cell_ahead);
            } else {
                ch.y_ahead.clear();
                for k in 0..len {
                    ch.y_ahead
                        .push(ahead(y[k], v[k], half_dt, ly, AxisEnds::y(bc), x[k]));
                }
            }
            ch.band_ahead = Band::of(g, shapes.periodic_y(), &ch.y_ahead);
            zeroed(&mut ch.cells_ahead, ch.band_ahead.rows * nx, [0.0; 2]);
            let ya = &ch.y_ahead[..len];
            let xa = |k: usize| ahead(x[k], u[k], half_dt, lx, AxisEnds::x(bc), y[k]);
            let (band, cells) = (ch.band_ahead, &mut ch.cells_ahead);
            if nearest {
                for (k, &cell) in ch.cell_ahead[..len].iter().enumerate() {
                    let s = &mut cells[band.local(cell, nx)];
                    s[0] += 1.0;
                    s[1] += vol[k];
                }
            } else {
                ch.st_ahead.resize(len, Stencil4::default());
                for k in 0..len {
                    let sc = shapes.area_weighting(xa(k), ya[k]);
                    ch.st_ahead[k] = sc;
                    let vk = vol[k];
                    for m in 0..4 {
                        let s = &mut cells[band.local(sc.idx[m], nx)];
                        s[0] += sc.w[m];
                        s[1] += sc.w[m] * vk;
                    }
                }
            }
        });
    let chunks = &all[..n.div_ceil(CHUNK)];
    (count.par_chunks_mut(nx), volume.par_chunks_mut(nx))
        .into_par_iter()
        .with_min_len(ROWS_MIN)
        .enumerate()
        .for_each(|(row, (count, volume))| {
            count.fill(0.0);
            volume.fill(0.0);
            for ch in chunks {
                if let Some(r) = ch.band_ahead.local_row(row, ny) {
                    for (i, s) in ch.cells_ahead[r * nx..(r + 1) * nx].iter().enumerate() {
                        count[i] += s[0];
                        volume[i] += s[1];
                    }
                }
            }
        });
}

/// What [`nearest_ahead`] reads: the parcels at `pos = [x, y, u, v]` moved by
/// `half_dt`, the sides as `bc` takes them.
#[derive(Clone, Copy)]
struct Ahead<'a> {
    shapes: &'a Shapes,
    bc: &'a Boundaries,
    half_dt: f64,
    pos: [&'a [f64]; 4],
}

crate::by_width! {
    /// The heights `ya` and nearest cells `cell` half a step ahead of the parcels of `a`, as
    /// [`ahead`] and [`Shapes::nearest_cell`] give them, bit for bit. Where the processor
    /// has AVX2 the parcels go four at a time, with AVX-512 eight.
    fn nearest_ahead(a: &Ahead, ya: &mut [f64], cell: &mut [u32]) = nearest_ahead_plain;
    nearest_ahead_avx2, nearest_ahead_avx512
}

/// [`nearest_ahead`] in batches: a batch whose positions all stay inside the domain
/// (all but the few at a side) takes them without branches, as [`ahead`] leaves them,
/// and its cells by `shape::nearest_cell_inside`. Any other batch takes [`ahead`]
/// parcel by parcel.
#[inline(always)]
fn nearest_ahead_plain(a: &Ahead, ya: &mut [f64], cell: &mut [u32]) {
    let Ahead {
        shapes,
        bc,
        half_dt,
        pos: [x, y, u, v],
    } = *a;
    use crate::parcels::shape::{BATCH, nearest_cell_inside};
    let g = shapes.grid();
    let n = ya.len();
    first_n!(n; x, y, u, v);
    let cell = &mut cell[..n];
    let (lx, ly) = (g.lx(), g.ly());
    let mut xa = [0.0; BATCH];
    for start in (0..n).step_by(BATCH) {
        let end = (start + BATCH).min(n);
        let mut inside = true;
        for k in start..end {
            let (sx, sy) = (x[k] + half_dt * u[k], y[k] + half_dt * v[k]);
            xa[k - start] = sx;
            ya[k] = sy;
            inside &= sx >= 0.0 && sx < lx && sy >= 0.0 && sy < ly;
        }
        if inside {
            for k in start..end {
                cell[k] = nearest_cell_inside(g, xa[k - start], ya[k]);
            }
        } else {
            for k in start..end {
                let sx = ahead(x[k], u[k], half_dt, lx, AxisEnds::x(bc), y[k]);
                ya[k] = ahead(y[k], v[k], half_dt, ly, AxisEnds::y(bc), x[k]);
                cell[k] = shapes.nearest_cell(sx, ya[k]).idx[0];
            }
        }
    }
}

/// The fraction of a side's length a position is clamped below after a wrap or a
/// reflection, so that it lies inside the domain ([0, L) and not at L).
const JUST_INSIDE: f64 = 1.0 - 1e-15;

/// The position half a step ahead along one axis, pos + ½Δt vel, brought back into
/// the domain as the push would take the parcel there: wrapped at a periodic side,
/// reflected at a wall or an inlet, held inside at an outlet (the parcel is still in
/// the domain at the start of the step).
#[inline(always)]
fn ahead(pos: f64, vel: f64, half_dt: f64, len: f64, ends: AxisEnds, along: f64) -> f64 {
    let s = pos + half_dt * vel;
    if (0.0..len).contains(&s) {
        return s;
    }
    let (b, at) = if s < 0.0 {
        (ends.lo(along), 0.0)
    } else {
        (ends.hi(along), len)
    };
    let s = match b {
        Boundary::Periodic => s.rem_euclid(len),
        Boundary::PressureOutlet { .. } => s,
        _ => 2.0 * at - s,
    };
    s.clamp(0.0, len * JUST_INSIDE)
}

/// The two sides an axis of the domain ends at, whose conditions a parcel that crosses
/// one meets where it crosses: at the point `along` of the other axis (a patch's, or the
/// side's own).
#[derive(Clone, Copy)]
struct AxisEnds<'a> {
    bc: &'a Boundaries,
    sides: [Side; 2],
}

impl<'a> AxisEnds<'a> {
    /// Left and right.
    fn x(bc: &'a Boundaries) -> Self {
        AxisEnds {
            bc,
            sides: [Side::Left, Side::Right],
        }
    }

    /// Bottom and top.
    fn y(bc: &'a Boundaries) -> Self {
        AxisEnds {
            bc,
            sides: [Side::Bottom, Side::Top],
        }
    }

    #[inline]
    fn lo(&self, along: f64) -> Boundary {
        self.bc.at(self.sides[0], along)
    }

    #[inline]
    fn hi(&self, along: f64) -> Boundary {
        self.bc.at(self.sides[1], along)
    }
}

/// The cell stencil of parcel l of a chunk, from what the drag pass kept of it.
#[inline(always)]
fn cell_stencil_of<const NEAREST: bool>(idx: &[u32], st: &[Stencil4], l: usize) -> Stencil4 {
    if NEAREST {
        Stencil4 {
            idx: [idx[l]; 4],
            w: [1.0, 0.0, 0.0, 0.0],
        }
    } else {
        st[l]
    }
}

/// Σ w f over the cell stencil (only its first entry for the nearest cell).
#[inline(always)]
fn gather_cell<const NEAREST: bool>(s: &Stencil4, f: &[f64]) -> f64 {
    if NEAREST {
        f[s.idx[0] as usize]
    } else {
        s.gather(f)
    }
}

/// What the parcels feel besides drag: gravity, the KTGF acceleration on the faces
/// (when there is one) and the pressure gradient per cell (the parcels' share).
#[derive(Clone, Copy)]
pub struct BodyForces<'a> {
    pub gravity: [f64; 2],
    /// The KTGF acceleration per cell, the parcels' share (carried back through the
    /// transposes of the cap and the smoothing, like the pressure gradient).
    pub ktgf_accel: Option<[&'a [f64]; 2]>,
    pub pgrad: [&'a [f64]; 2],
}

impl BodyForces<'_> {
    /// The KTGF acceleration at the parcel, gathered with its cell stencil (the
    /// transpose of its deposition; zero without the KTGF).
    #[inline(always)]
    fn ktgf<const NEAREST: bool>(&self, sc: &Stencil4) -> [f64; 2] {
        match self.ktgf_accel {
            Some([ax, ay]) => [
                gather_cell::<NEAREST>(sc, ax),
                gather_cell::<NEAREST>(sc, ay),
            ],
            None => [0.0, 0.0],
        }
    }

    /// Gravity, the KTGF acceleration `k` and the pressure gradient over ρ_p.
    #[inline(always)]
    fn with<const NEAREST: bool>(&self, k: [f64; 2], rho: f64, sc: &Stencil4) -> [f64; 2] {
        self.of(k, self.pressure_gradient::<NEAREST>(sc), rho)
    }

    /// The pressure gradient at the parcel, gathered with its cell stencil.
    #[inline(always)]
    fn pressure_gradient<const NEAREST: bool>(&self, sc: &Stencil4) -> [f64; 2] {
        [
            gather_cell::<NEAREST>(sc, self.pgrad[0]),
            gather_cell::<NEAREST>(sc, self.pgrad[1]),
        ]
    }

    /// [`BodyForces::with`] from the gathered KTGF acceleration `k` and pressure
    /// gradient `pg`.
    #[inline(always)]
    fn of(&self, k: [f64; 2], pg: [f64; 2], rho: f64) -> [f64; 2] {
        [
            self.gravity[0] + k[0] - pg[0] / rho,
            self.gravity[1] + k[1] - pg[1] / rho,
        ]
    }
}

/// Inputs of the drag pass.
pub struct DragInputs<'a> {
    pub shapes: &'a Shapes,
    pub u_g: &'a [f64],
    pub v_g: &'a [f64],
    pub alpha_g: &'a [f64],
    /// The drag law's hindrance factor per cell, where it can be taken per cell
    /// (nearest-cell kernel and a Wen–Yu law).
    pub hindrance: Option<&'a [f64]>,
    pub forces: BodyForces<'a>,
    pub law: DragLaw,
    pub dt: f64,
    pub rho_g: f64,
    pub mu_g: f64,
}

/// What the drag pass deposits: m F_D per cell (where the caller asks for it: only
/// the algebraic Θ reads it), β̃ and β̃ ũ_old per face.
pub struct DragSums<'a> {
    pub k_cell: Option<&'a mut [f64]>,
    pub k_x: &'a mut [f64],
    pub ku_x: &'a mut [f64],
    pub k_y: &'a mut [f64],
    pub kv_y: &'a mut [f64],
}

/// The linearised implicit drag of every parcel (see the module doc of the DDPM);
/// returns how many parcels had their α_g raised to the drag laws' floor.
pub fn drag(inp: &DragInputs, p: &Parcels, all: &mut Vec<Chunk>, out: DragSums) -> u64 {
    let g = inp.shapes.grid();
    let (nx, ny) = (g.nx, g.ny);
    let nearest = inp.shapes.deposition == Deposition::NearestCell;
    let n = p.len();
    let want_k = out.k_cell.is_some();
    chunks(all, n)
        .par_iter_mut()
        .with_max_len(1)
        .enumerate()
        .for_each(|(c, ch)| {
            let range = c * CHUNK..((c + 1) * CHUNK).min(n);
            let rows = ch.band.rows;
            zeroed(&mut ch.k_cell, if want_k { rows * nx } else { 0 }, 0.0);
            zeroed(&mut ch.xf, rows * (nx + 1), [0.0; 2]);
            zeroed(&mut ch.yf, rows * nx, [0.0; 2]);
            let len = range.len();
            // Per-parcel values: every entry is written by the pass, none is summed.
            for v in [&mut ch.b, &mut ch.f_d, &mut ch.u_old, &mut ch.v_old] {
                v.resize(len, 0.0);
            }
            // With the nearest cell the deposit pass found the stencils.
            if !nearest {
                ch.faces.resize(len, [Bilinear::default(); 2]);
                ch.cell_st.resize(len, Stencil4::default());
            }
            ch.kacc.resize(len, [0.0; 2]);
            ch.floor_hits = if nearest {
                drag_chunk::<true>(inp, p, range, want_k, ch)
            } else {
                drag_chunk::<false>(inp, p, range, want_k, ch)
            };
        });
    // Added into the grid row by row, the rows in parallel, each cell and face in chunk
    // order (as in `deposit`).
    let chunks = &all[..n.div_ceil(CHUNK)];
    let s = nx + 1;
    let x_faces = (out.k_x.par_chunks_mut(s), out.ku_x.par_chunks_mut(s)).into_par_iter();
    let y_faces = (out.k_y.par_chunks_mut(nx), out.kv_y.par_chunks_mut(nx)).into_par_iter();
    let cells = |k: &mut [f64]| {
        k.par_chunks_mut(nx)
            .with_min_len(ROWS_MIN)
            .enumerate()
            .for_each(|(row, k)| {
                k.fill(0.0);
                for ch in chunks {
                    if let Some(r) = ch.band.local_row(row, ny) {
                        for (k, v) in k.iter_mut().zip(&ch.k_cell[r * nx..(r + 1) * nx]) {
                            *k += v;
                        }
                    }
                }
            });
    };
    rayon::join(
        || {
            x_faces
                .with_min_len(ROWS_MIN)
                .enumerate()
                .for_each(|(row, (k, ku))| {
                    sum_face_row(chunks, row, ny, s, |ch| &ch.xf, k, ku);
                });
            y_faces
                .with_min_len(ROWS_MIN)
                .enumerate()
                .for_each(|(row, (k, kv))| {
                    sum_face_row(chunks, row, ny + 1, nx, |ch| &ch.yf, k, kv);
                });
        },
        || {
            if let Some(k) = out.k_cell {
                cells(k);
            }
        },
    );
    chunks.iter().map(|ch| ch.floor_hits).sum()
}

/// Face row `row` (of `n_rows`, `stride` faces each) of β̃ (`k`) and β̃ ũ_old (`ku`): the
/// `faces` buffers of the chunks whose bands hold it, added in chunk order.
fn sum_face_row(
    chunks: &[Chunk],
    row: usize,
    n_rows: usize,
    stride: usize,
    faces: impl Fn(&Chunk) -> &Vec<[f64; 2]>,
    k: &mut [f64],
    ku: &mut [f64],
) {
    k.fill(0.0);
    ku.fill(0.0);
    for ch in chunks {
        if let Some(r) = ch.band.local_row(row, n_rows) {
            for (i, v) in faces(ch)[r * stride..(r + 1) * stride].iter().enumerate() {
                k[i] += v[0];
                ku[i] += v[1];
            }
        }
    }
}

fn drag_chunk<const NEAREST: bool>(
    inp: &DragInputs,
    p: &Parcels,
    range: std::ops::Range<usize>,
    want_k: bool,
    ch: &mut Chunk,
) -> u64 {
    let sh = inp.shapes;
    let nx = sh.grid().nx;
    let dt = inp.dt;
    let band = ch.band;
    let mut floor_hits = 0;
    let n = range.len();
    let ParcelSlices {
        x,
        y,
        u,
        v,
        d,
        rho,
        vol,
        ..
    } = p.slices(range);
    first_n!(n; x, y, u, v, d, rho, vol);
    let (b, fd, u_old, v_old) = (
        &mut ch.b[..n],
        &mut ch.f_d[..n],
        &mut ch.u_old[..n],
        &mut ch.v_old[..n],
    );
    let (faces, kaccs) = (&mut ch.faces[..n], &mut ch.kacc[..n]);
    let (cell_idx, cell_st) = if NEAREST {
        (&mut ch.cell_idx[..n], &mut ch.cell_st[..0])
    } else {
        (&mut ch.cell_idx[..0], &mut ch.cell_st[..n])
    };
    // In batches of BATCH parcels, three loops each: the stencils and gathers; the drag
    // law; the deposits. Short loop bodies whose iterations are independent let the
    // processor overlap the long latency chains of successive parcels (a square root,
    // a logarithm, an exponential and divisions in the drag law), which one loop body
    // of ~1,000 instructions a parcel did not; the arithmetic is the same.
    const BATCH: usize = crate::parcels::shape::BATCH;
    let (mut slip, mut ag, mut hind) = ([0.0; BATCH], [0.0; BATCH], [0.0; BATCH]);
    for start in (0..n).step_by(BATCH) {
        let end = (start + BATCH).min(n);
        for l in start..end {
            let (compact, sc) = if NEAREST {
                (faces[l], cell_stencil_of::<true>(cell_idx, &[], l))
            } else {
                sh.all_parts::<false>(x[l], y[l])
            };
            let (sx, sy) = (compact[0].expand(), compact[1].expand());
            let ug = sx.gather(inp.u_g);
            let vg = sy.gather(inp.v_g);
            let alpha_g = gather_cell::<NEAREST>(&sc, inp.alpha_g);
            if alpha_g < ALPHA_G_MIN {
                floor_hits += 1;
            }
            let k = l - start;
            // |slip|², its square root taken with the drag law.
            slip[k] = (ug - u[l]).powi(2) + (vg - v[l]).powi(2);
            ag[k] = alpha_g;
            if let (Some(h), true) = (inp.hindrance, NEAREST) {
                hind[k] = h[sc.idx[0] as usize];
            }
            let kacc = inp.forces.ktgf::<NEAREST>(&sc);
            let [ax, ay] = inp.forces.with::<NEAREST>(kacc, rho[l], &sc);
            u_old[l] = u[l] + dt * ax;
            v_old[l] = v[l] + dt * ay;
            kaccs[l] = kacc;
            if !NEAREST {
                faces[l] = compact;
                cell_st[l] = sc;
            }
        }
        let len = end - start;
        let batch = DragBatch {
            alpha_g: &ag[..len],
            slip2: &slip[..len],
            d: &d[start..end],
            rho_p: &rho[start..end],
            hindrance: (inp.hindrance.is_some() && NEAREST).then_some(&hind[..len]),
            rho_g: inp.rho_g,
            mu_g: inp.mu_g,
        };
        inp.law.f_d_batch(&batch, &mut fd[start..end]);
        for l in start..end {
            let f_d = fd[l];
            let (sx, sy) = (&faces[l][0].expand(), &faces[l][1].expand());
            let sc = &cell_stencil_of::<NEAREST>(cell_idx, cell_st, l);
            let mk = rho[l] * vol[l];
            let beta = mk * f_d / (1.0 + dt * f_d);
            let (uo, vo) = (u_old[l], v_old[l]);
            b[l] = dt * f_d / (1.0 + dt * f_d);
            if want_k {
                for m in 0..if NEAREST { 1 } else { 4 } {
                    let w = if NEAREST { 1.0 } else { sc.w[m] };
                    ch.k_cell[band.local(sc.idx[m], nx)] += w * (mk * f_d);
                }
            }
            for m in 0..4 {
                let s = &mut ch.xf[band.local(sx.idx[m], nx + 1)];
                s[0] += sx.w[m] * beta;
                s[1] += sx.w[m] * (beta * uo);
                let s = &mut ch.yf[band.local(sy.idx[m], nx)];
                s[0] += sy.w[m] * beta;
                s[1] += sy.w[m] * (beta * vo);
            }
        }
    }
    floor_hits
}

/// The granular temperature fields the parcels' Θ_p equation reads.
#[derive(Clone, Copy)]
pub struct ThetaInputs<'a> {
    /// Θ_p transported (MODEL.md equation 11), or taken from the grid Θ.
    pub transported: bool,
    /// The limiter Θ_max, m²/s².
    pub theta_max: f64,
    pub alpha_s: &'a [f64],
    pub production: &'a [f64],
    /// The conduction as inflow − coefficient × Θ (`KtgfFields::conduction_inflow`).
    pub conduction_inflow: &'a [f64],
    pub conduction_coefficient: &'a [f64],
    pub dissipation_coefficient: &'a [f64],
    pub theta: &'a [f64],
    /// The fields taken at each parcel's cell of [`deposit_ahead`] rather than of the
    /// start of the step (`alpha_s` is then that deposit's).
    pub ahead: bool,
}

/// Inputs of the push.
pub struct PushInputs<'a> {
    pub shapes: &'a Shapes,
    pub u_g: &'a [f64],
    pub v_g: &'a [f64],
    pub forces: BodyForces<'a>,
    pub boundaries: Boundaries,
    pub wall_restitution: f64,
    pub dt: f64,
    /// The pressure gradient gathered at the parcels' cells of [`deposit_ahead`] (the
    /// deposit the gas saw) rather than at their cells of the start of the step.
    pub pressure_ahead: bool,
}

/// What the push found: the first non-finite parcel (id, x, y).
pub struct PushReport {
    pub non_finite: Option<(u64, f64, f64)>,
}

/// New velocities and positions of every parcel with the new gas, then the sides.
/// Parcels that left through an outlet are listed in `leaving` (ascending), for the
/// caller to remove.
pub fn push(
    inp: &PushInputs,
    p: &mut Parcels,
    all: &mut Vec<Chunk>,
    leaving: &mut Vec<usize>,
) -> PushReport {
    let nearest = inp.shapes.deposition == Deposition::NearestCell;
    let n = p.len();
    let chunks = chunks(all, n);
    p.par_chunks_mut(CHUNK)
        .zip(chunks.par_iter_mut())
        .with_max_len(1)
        .for_each(|(mut pc, ch)| {
            if nearest {
                push_chunk::<true>(inp, &mut pc, ch);
            } else {
                push_chunk::<false>(inp, &mut pc, ch);
            }
        });
    leaving.clear();
    let mut report = PushReport { non_finite: None };
    for (c, ch) in chunks.iter().enumerate() {
        report.non_finite = report.non_finite.or(ch.non_finite);
        leaving.extend(ch.leaving.iter().map(|&l| c * CHUNK + l as usize));
    }
    report
}

fn push_chunk<const NEAREST: bool>(
    inp: &PushInputs,
    p: &mut crate::parcels::ChunkMut,
    ch: &mut Chunk,
) {
    let sh = inp.shapes;
    let g = sh.grid();
    let (lx, ly) = (g.lx(), g.ly());
    let bc = inp.boundaries;
    let dt = inp.dt;
    // Taken out of the chunk while its other buffers are read, and put back at the end
    // (a `Vec` moves without allocating).
    let mut non_finite = None;
    let mut leaving = std::mem::take(&mut ch.leaving);
    leaving.clear();
    let n = p.x.len();
    let (x, y, u, v) = (&mut p.x[..n], &mut p.y[..n], &mut p.u[..n], &mut p.v[..n]);
    let (rho, id) = (p.rho, p.id);
    let (faces, kacc, b, u_old, v_old) = (&ch.faces, &ch.kacc, &ch.b, &ch.u_old, &ch.v_old);
    first_n!(n; rho, id, faces, kacc, b, u_old, v_old);
    // The cells the pressure gradient is gathered with: those of the deposit the gas saw.
    let (cell_idx, cell_st) = ch.cells::<NEAREST>(n, inp.pressure_ahead);
    // In batches, three loops each: the gathers; the new velocities and positions, with
    // no branch (vector-wide, the divisions by ρ_p four at a time); the checks and the
    // sides. Each parcel's arithmetic is the same, in the same order.
    const BATCH: usize = crate::parcels::shape::BATCH;
    let (mut ug, mut vg, mut pg) = ([0.0; BATCH], [0.0; BATCH], [[0.0; 2]; BATCH]);
    for start in (0..n).step_by(BATCH) {
        let end = (start + BATCH).min(n);
        for l in start..end {
            let (sx, sy) = (&faces[l][0].expand(), &faces[l][1].expand());
            let sc = &cell_stencil_of::<NEAREST>(cell_idx, cell_st, l);
            ug[l - start] = sx.gather(inp.u_g);
            vg[l - start] = sy.gather(inp.v_g);
            // The KTGF acceleration was gathered by the drag pass (`kacc`); `sc` serves
            // the pressure gradient alone.
            pg[l - start] = inp.forces.pressure_gradient::<NEAREST>(sc);
        }
        for l in start..end {
            let k = l - start;
            let [ax, ay] = inp.forces.of(kacc[l], pg[k], rho[l]);
            let (un, vn) = (u[l] + dt * ax, v[l] + dt * ay);
            u[l] = un + b[l] * (ug[k] - u_old[l]);
            v[l] = vn + b[l] * (vg[k] - v_old[l]);
            x[l] += dt * u[l];
            y[l] += dt * v[l];
        }
        for l in start..end {
            if non_finite.is_none() && !(u[l].is_finite() && v[l].is_finite()) {
                non_finite = Some((id[l], x[l], y[l]));
            }
            let mut remove = false;
            remove |= side(&mut x[l], &mut u[l], lx, AxisEnds::x(&bc), y[l], inp);
            remove |= side(&mut y[l], &mut v[l], ly, AxisEnds::y(&bc), x[l], inp);
            if remove {
                leaving.push(l as u32);
            }
        }
    }
    ch.non_finite = non_finite;
    ch.leaving = leaving;
}

/// Θ_p of every parcel (MODEL.md equation 11, or the grid Θ at its cell when Θ is not
/// transported), from the KTGF fields of the step and what the drag pass kept (the
/// cell and F_D of each parcel; with `ahead`, the fields are taken at the parcel's cell
/// of the deposit half a step ahead, the middle of its move): it depends on neither the
/// new gas nor the move, so it can run beside the gas step. Returns how many parcels were clipped at Θ_max.
pub fn theta(t: &ThetaInputs, nearest: bool, dt: f64, p: &mut Parcels, all: &mut [Chunk]) -> u64 {
    let n = p.len();
    let chunks = &mut all[..n.div_ceil(CHUNK)];
    p.theta
        .par_chunks_mut(CHUNK)
        .zip(p.rho.par_chunks(CHUNK))
        .zip(chunks.par_iter_mut())
        .with_max_len(1)
        .for_each(|((theta, rho), ch)| {
            ch.theta_clips = if nearest {
                theta_chunk::<true>(t, dt, theta, rho, ch)
            } else {
                theta_chunk::<false>(t, dt, theta, rho, ch)
            };
        });
    chunks.iter().map(|ch| ch.theta_clips).sum()
}

fn theta_chunk<const NEAREST: bool>(
    t: &ThetaInputs,
    dt: f64,
    theta: &mut [f64],
    rho: &[f64],
    ch: &Chunk,
) -> u64 {
    let n = theta.len();
    let (cell_idx, cell_st) = ch.cells::<NEAREST>(n, t.ahead);
    if !t.transported {
        for l in 0..n {
            // The cell stencil of the parcel before the move, as in the drag (or half a
            // step ahead).
            let sc = &cell_stencil_of::<NEAREST>(cell_idx, cell_st, l);
            theta[l] = gather_cell::<NEAREST>(sc, t.theta);
        }
        return 0;
    }
    // In batches: the grid values gathered at each parcel's cell stencil (before the
    // move, as in the drag, or half a step ahead), then the update (`theta_p`), four wide where it can be;
    // batches of the drag pass's size.
    const BATCH: usize = crate::parcels::shape::BATCH;
    let mut clips = 0;
    let (mut alpha, mut source, mut diss) = ([0.0; BATCH], [0.0; BATCH], [0.0; BATCH]);
    let mut cond = [0.0; BATCH];
    for start in (0..n).step_by(BATCH) {
        let end = (start + BATCH).min(n);
        for l in start..end {
            let sc = &cell_stencil_of::<NEAREST>(cell_idx, cell_st, l);
            let k = l - start;
            alpha[k] = gather_cell::<NEAREST>(sc, t.alpha_s);
            source[k] = gather_cell::<NEAREST>(sc, t.production)
                + gather_cell::<NEAREST>(sc, t.conduction_inflow);
            cond[k] = gather_cell::<NEAREST>(sc, t.conduction_coefficient);
            diss[k] = gather_cell::<NEAREST>(sc, t.dissipation_coefficient);
        }
        let len = end - start;
        let batch = theta_p::ThetaBatch {
            alpha_s: &alpha[..len],
            source: &source[..len],
            conduction_coefficient: &cond[..len],
            dissipation_coefficient: &diss[..len],
            rho_p: &rho[start..end],
            f_d: &ch.f_d[start..end],
            dt,
            theta_max: t.theta_max,
        };
        clips += theta_p::advance(&batch, &mut theta[start..end]);
    }
    clips
}

/// Applies the sides of one axis to a parcel at `pos` moving at `vel`: a periodic
/// side wraps it, a wall or inlet reflects it specularly (normal restitution), an
/// outlet lets it leave (returns true).
#[inline(always)]
fn side(
    pos: &mut f64,
    vel: &mut f64,
    len: f64,
    ends: AxisEnds,
    along: f64,
    inp: &PushInputs,
) -> bool {
    let (b, at) = if *pos < 0.0 {
        (ends.lo(along), 0.0)
    } else if *pos >= len {
        (ends.hi(along), len)
    } else {
        return false;
    };
    let mut leaves = false;
    match b {
        Boundary::Periodic => *pos = if at == 0.0 { *pos + len } else { *pos - len },
        Boundary::PressureOutlet { .. } => leaves = true,
        _ => {
            *pos = 2.0 * at - *pos;
            *vel *= -inp.wall_restitution;
        }
    }
    // A reflection can only overshoot for a move longer than the domain.
    *pos = pos.clamp(0.0, len * JUST_INSIDE);
    leaves
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The batched heights and cells half a step ahead are those of [`ahead`] and
    /// `nearest_cell` parcel by parcel, bit for bit: batches that stay inside (the
    /// branch-free path), batches with parcels across a periodic side, a wall or an
    /// outlet, a NaN velocity, and a length that is not a whole number of batches.
    #[test]
    fn nearest_ahead_is_ahead_and_nearest_cell_one_by_one() {
        use crate::parcels::random::{Purpose, Stream};
        let g = Grid::new(67, 133, 0.1005, 0.1995);
        let periodic = Boundaries::periodic();
        let walled = Boundaries {
            left: Boundary::NoSlipWall,
            right: Boundary::FreeSlipWall,
            bottom: Boundary::VelocityInlet {
                velocity: [0.0, 1.0],
            },
            top: Boundary::PressureOutlet { pressure: 0.0 },
            ..Boundaries::periodic()
        };
        let mut rng = Stream::new(3, Purpose::InitialPositions, 0);
        let n = 5 * crate::parcels::shape::BATCH + 17;
        for bc in [periodic, walled] {
            let sh = Shapes::new(&g, &bc, Deposition::NearestCell);
            for corner in [false, true] {
                let mut p: [Vec<f64>; 4] = Default::default();
                for k in 0..n {
                    // Inside by more than a step's travel (2 mm and at most 0.3 mm),
                    // and with `corner` the parcels of the second batch at a corner,
                    // with speeds that take them across both sides.
                    let side = corner && (64..128).contains(&k);
                    let (fx, fy) = (rng.uniform(), rng.uniform());
                    let (fx, fy) = if side {
                        (1e-4 * fx, 1.0 - 1e-4 * fy)
                    } else {
                        (0.02 + 0.96 * fx, 0.02 + 0.96 * fy)
                    };
                    p[0].push(g.lx() * fx);
                    p[1].push(g.ly() * fy);
                    p[2].push(if side {
                        -5.0
                    } else {
                        4.0 * rng.uniform() - 2.0
                    });
                    p[3].push(if side { 5.0 } else { 4.0 * rng.uniform() - 2.0 });
                }
                if corner {
                    p[2][200] = f64::NAN;
                }
                let half_dt = 1.5e-4;
                let (mut ya, mut cell) = (vec![0.0; n], vec![0u32; n]);
                let a = Ahead {
                    shapes: &sh,
                    bc: &bc,
                    half_dt,
                    pos: [&p[0][..], &p[1][..], &p[2][..], &p[3][..]],
                };
                nearest_ahead(&a, &mut ya, &mut cell);
                // Every width this processor has gives the same, bit for bit.
                #[cfg(target_arch = "x86_64")]
                type Wide = unsafe fn(&Ahead, &mut [f64], &mut [u32]);
                #[cfg(target_arch = "x86_64")]
                for (w, wide) in [
                    (
                        crate::platform::simd::Width::Avx2,
                        nearest_ahead_avx2 as Wide,
                    ),
                    (crate::platform::simd::Width::Avx512, nearest_ahead_avx512),
                ] {
                    if crate::platform::simd::supports(w) {
                        let (mut ya_w, mut cell_w) = (vec![0.0; n], vec![0u32; n]);
                        // SAFETY: the processor supports the width (checked).
                        unsafe { wide(&a, &mut ya_w, &mut cell_w) };
                        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                        assert_eq!(bits(&ya_w), bits(&ya), "{w:?}");
                        assert_eq!(cell_w, cell, "{w:?}");
                    }
                }
                for k in 0..n {
                    let (lx, ly) = (g.lx(), g.ly());
                    let xa = ahead(p[0][k], p[2][k], half_dt, lx, AxisEnds::x(&bc), p[1][k]);
                    let y = ahead(p[1][k], p[3][k], half_dt, ly, AxisEnds::y(&bc), p[0][k]);
                    assert_eq!(ya[k].to_bits(), y.to_bits(), "height of parcel {k}");
                    assert_eq!(cell[k], sh.nearest_cell(xa, y).idx[0], "cell of parcel {k}");
                }
            }
        }
    }

    /// The band's rows come from the lowest and highest height, found in four lanes:
    /// the same band as the rows of every parcel give one by one, for any length (the
    /// lanes' remainder) and any order, with a NaN height putting row 0 in.
    #[test]
    fn band_spans_the_rows_of_its_lowest_and_highest_parcel() {
        let g = Grid::new(4, 40, 4.0, 40.0);
        let mut y: Vec<f64> = (0..23)
            .map(|k| 3.0 + ((k * 37) % 23) as f64 * 0.5)
            .collect();
        for len in 1..=y.len() {
            for periodic in [true, false] {
                let b = Band::of(&g, periodic, &y[..len]);
                let rows: Vec<usize> = y[..len].iter().map(|&v| cell_row(&g, v)).collect();
                let (lo, hi) = (*rows.iter().min().unwrap(), *rows.iter().max().unwrap());
                let want = if periodic {
                    (lo - 1, hi - lo + 3)
                } else {
                    (lo - 1, hi + 2 - (lo - 1))
                };
                assert_eq!((b.base, b.rows), want, "{len} heights, periodic {periodic}");
            }
        }
        y[5] = f64::NAN;
        let b = Band::of(&g, false, &y);
        assert_eq!(b.base, 0, "a NaN height puts row 0 in the band");
    }

    /// With y periodic, a chunk of the highest rows whose parcels partly crossed the top
    /// (and one of the lowest rows whose parcels partly crossed the bottom) gets the
    /// rows on either side of the seam, not all of them. Any set of heights gets a band
    /// that holds every row its stencils reach; one within less than half the height of
    /// the domain (a chunk a few steps after a sort) gets the shortest way round its
    /// rows plus the row on either side.
    #[test]
    fn periodic_band_runs_across_the_seam_the_shorter_way() {
        let g = Grid::new(4, 40, 4.0, 40.0);
        // Rows 36–39 and, across the top, 0–1.
        let b = Band::of(&g, true, &[36.2, 39.9, 0.1, 1.5, 38.0]);
        assert_eq!((b.base, b.rows), (35, 8), "{b:?}");
        // Rows 0–2 and, across the bottom, 38.
        let b = Band::of(&g, true, &[0.3, 2.7, 38.5]);
        assert_eq!((b.base, b.rows), (37, 7), "{b:?}");
        // Without periodic sides the same heights span the rows between.
        let b = Band::of(&g, false, &[36.2, 39.9, 0.1, 1.5, 38.0]);
        assert_eq!((b.base, b.rows), (0, 41), "{b:?}");
        // Pseudo-random clusters of heights anywhere, wrapped into the domain.
        let mut state = 12345_u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for trial in 0..4000 {
            let centre = 40.0 * next();
            // Half the trials within 19 of the 40 rows, half anywhere.
            let narrow = trial % 2 == 0;
            let width = if narrow { 19.0 } else { 60.0 } * next();
            let ys: Vec<f64> = (0..1 + (next() * 9.0) as usize)
                .map(|_| (centre + width * (next() - 0.5)).rem_euclid(40.0))
                .collect();
            let b = Band::of(&g, true, &ys);
            let mut rows: Vec<usize> = ys.iter().map(|&y| cell_row(&g, y)).collect();
            rows.sort();
            rows.dedup();
            // The shortest arc holding every row: 40 less the widest gap between
            // successive rows round the circle.
            let widest_gap = (0..rows.len())
                .map(|k| (rows[(k + 1) % rows.len()] + 40 - rows[k] - 1) % 40 + 1)
                .max()
                .unwrap();
            let shortest = 40 - widest_gap;
            if narrow {
                assert_eq!(b.rows, shortest + 3, "{ys:?}: {b:?}");
            }
            for &r in &rows {
                for dr in [39, 0, 1] {
                    let row = (r + dr) % 40;
                    assert!(
                        b.local_row(row, 40).is_some(),
                        "{ys:?}: row {row} not in {b:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn band_maps_every_row_it_holds_once() {
        let g = Grid::new(4, 10, 4.0, 10.0);
        for periodic in [true, false] {
            for ys in [
                vec![0.5],
                vec![9.5],
                vec![0.2, 9.7],
                vec![4.1, 5.9, 6.3],
                vec![],
            ] {
                let b = Band::of(&g, periodic, &ys);
                let n_rows = if periodic { g.ny } else { g.ny + 1 };
                let mapped: Vec<(usize, usize)> = b.rows(n_rows).collect();
                // `local_row` is its inverse: the band row of each of these grid rows,
                // and no other grid row, for the cell rows and the y-face rows alike.
                for rows in [g.ny, g.ny + 1] {
                    let mapped: Vec<(usize, usize)> = b.rows(rows).collect();
                    for row in 0..rows + 2 {
                        let want = mapped.iter().find(|m| m.1 == row).map(|m| m.0);
                        assert_eq!(b.local_row(row, rows), want, "row {row} of {b:?}");
                    }
                }
                let mut grid_rows: Vec<usize> = mapped.iter().map(|m| m.1).collect();
                grid_rows.sort();
                grid_rows.dedup();
                assert_eq!(grid_rows.len(), mapped.len(), "a grid row twice: {ys:?}");
                // Every row a stencil of these parcels can reach is in the band, and
                // its local index is the one the reduction reads.
                for &y in &ys {
                    let j = cell_row(&g, y) as isize;
                    for dj in -1..=1 {
                        let row = j + dj;
                        let row = if periodic {
                            row.rem_euclid(g.ny as isize) as usize
                        } else if row < 0 || row > g.ny as isize {
                            continue;
                        } else {
                            row as usize
                        };
                        let local = b.local((row * g.nx) as u32, g.nx) / g.nx;
                        assert!(
                            mapped.contains(&(local, row)),
                            "row {row} of y = {y} not in the band {b:?}"
                        );
                    }
                }
            }
        }
    }
}
