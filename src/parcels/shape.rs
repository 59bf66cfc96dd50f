//! Shape functions that map parcels to the grid and back. One [`Stencil4`] of indices
//! and weights per parcel serves both the deposition of a parcel quantity onto the
//! grid and the interpolation of a grid field to the parcel, so the two are exact
//! transposes of each other (Σ_p a_p·(I f)_p = Σ_f (D a)_f·f_f).
//!
//! - Cell-centred quantities (α_s, u_s, Θ, α_g): [`Deposition::NearestCell`] (the cell
//!   the parcel is in, the study's choice) or [`Deposition::AreaWeighting`] (bilinear
//!   "cloud in cell" over the four nearest cell centres).
//! - Face quantities (the gas velocity, the pressure gradient, the drag exchanged with
//!   the gas): bilinear over the four nearest faces of each staggered grid, so that the
//!   momentum given to the gas lands where the gas velocity is stored.
//!
//! Near a non-periodic side the stencil is folded back into the boundary cell (or
//! face row), so weights always sum to 1 and deposition conserves what it deposits.

use serde::Deserialize;

use crate::boundary::Boundaries;
use crate::grid::Grid;

/// How parcels are mapped to cell-centred fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Deposition {
    NearestCell,
    AreaWeighting,
}

/// Four grid indices and their weights (unused entries have weight 0).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stencil4 {
    pub idx: [u32; 4],
    pub w: [f64; 4],
}

impl Stencil4 {
    /// Σ w `f[idx]`.
    #[inline(always)]
    pub fn gather(&self, f: &[f64]) -> f64 {
        self.w[0] * f[self.idx[0] as usize]
            + self.w[1] * f[self.idx[1] as usize]
            + self.w[2] * f[self.idx[2] as usize]
            + self.w[3] * f[self.idx[3] as usize]
    }

    /// `f[idx] += w a`.
    #[inline(always)]
    pub fn scatter(&self, f: &mut [f64], a: f64) {
        for k in 0..4 {
            f[self.idx[k] as usize] += self.w[k] * a;
        }
    }
}

/// The cell that contains (x, y), clamped into the grid.
#[inline(always)]
pub fn cell_of(g: &Grid, x: f64, y: f64) -> usize {
    g.cell(clamped_index(x / g.dx, g.nx), cell_row(g, y))
}

/// The row of cells that contains height y, clamped into the grid.
#[inline(always)]
pub fn cell_row(g: &Grid, y: f64) -> usize {
    clamped_index(y / g.dy, g.ny)
}

/// ⌊s⌋ clamped into 0..n (NaN gives 0). Truncation toward zero equals the floor for
/// s ≥ 0 and gives 0 or less for s < 0, so after the clamp it is the same integer as
/// `s.floor().max(0.0) as usize` bounded by n − 1, in a conversion and two compares.
#[inline(always)]
fn clamped_index(s: f64, n: usize) -> usize {
    (s as i64).clamp(0, n as i64 - 1) as usize
}

/// Linear weights along one axis at position s (in units of the spacing, measured
/// from the first point): the two point indices in 0..n and the weight of the second.
#[inline(always)]
fn linear(s: f64, n: usize, periodic: bool) -> (usize, usize, f64) {
    let f0 = s.floor();
    let f = s - f0;
    let i0 = f0 as isize;
    let n = n as isize;
    if periodic {
        // Inside the domain i0 ∈ [−1, n−1]: one correction instead of a division.
        let wrap = |i: isize| {
            if (0..n).contains(&i) {
                i as usize
            } else if i == -1 {
                (n - 1) as usize
            } else if i == n {
                0
            } else {
                i.rem_euclid(n) as usize
            }
        };
        (wrap(i0), wrap(i0 + 1), f)
    } else if i0 < 0 {
        (0, 0, f)
    } else if i0 + 1 >= n {
        ((n - 1) as usize, (n - 1) as usize, f)
    } else {
        (i0 as usize, (i0 + 1) as usize, f)
    }
}

/// The shape functions of one grid and set of boundaries.
#[derive(Debug, Clone)]
pub struct Shapes {
    grid: Grid,
    px: bool,
    py: bool,
    pub deposition: Deposition,
}

impl Shapes {
    pub fn new(grid: &Grid, bc: &Boundaries, deposition: Deposition) -> Self {
        Shapes {
            grid: grid.clone(),
            px: bc.periodic_x(),
            py: bc.periodic_y(),
            deposition,
        }
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    pub fn periodic_y(&self) -> bool {
        self.py
    }

    /// Cell-centred stencil of the chosen deposition.
    #[inline(always)]
    pub fn cell(&self, x: f64, y: f64) -> Stencil4 {
        match self.deposition {
            Deposition::NearestCell => self.nearest_cell(x, y),
            Deposition::AreaWeighting => self.area_weighting(x, y),
        }
    }

    /// The nearest-cell stencil: the cell the parcel is in, with weight 1.
    #[inline(always)]
    pub fn nearest_cell(&self, x: f64, y: f64) -> Stencil4 {
        Stencil4 {
            idx: [cell_of(&self.grid, x, y) as u32; 4],
            w: [1.0, 0.0, 0.0, 0.0],
        }
    }

    /// The area-weighting stencil: bilinear over the four nearest cell centres.
    #[inline(always)]
    pub fn area_weighting(&self, x: f64, y: f64) -> Stencil4 {
        let g = &self.grid;
        let (i0, i1, fx) = linear(x / g.dx - 0.5, g.nx, self.px);
        let (j0, j1, fy) = linear(y / g.dy - 0.5, g.ny, self.py);
        bilinear([i0, i1], [j0, j1], fx, fy, g.nx)
    }

    /// The x-face, y-face and cell stencils of one position, as [`Shapes::xface`],
    /// [`Shapes::yface`] and [`Shapes::nearest_cell`] (`NEAREST`) or
    /// [`Shapes::area_weighting`] give them, bit for bit, with the divisions and
    /// floors they share done once.
    #[inline(always)]
    pub fn all<const NEAREST: bool>(&self, x: f64, y: f64) -> [Stencil4; 3] {
        let ([bx, by], cell) = self.all_parts::<NEAREST>(x, y);
        [bx.expand(), by.expand(), cell]
    }

    /// [`Shapes::all`] with the two face stencils in their compact form.
    #[inline(always)]
    pub fn all_parts<const NEAREST: bool>(&self, x: f64, y: f64) -> ([Bilinear; 2], Stencil4) {
        let g = &self.grid;
        let (sx, sy) = (x / g.dx, y / g.dy);
        let (fi0, fi1, ffx) = face_axis(sx, g.nx, self.px);
        let (fj0, fj1, ffy) = face_axis(sy, g.ny, self.py);
        let (ci0, ci1, cfx) = linear(sx - 0.5, g.nx, self.px);
        let (cj0, cj1, cfy) = linear(sy - 0.5, g.ny, self.py);
        let cell = if NEAREST {
            // face_axis's lower index is the clamped floor, the cell the point is in.
            Stencil4 {
                idx: [(fi0 + g.nx * fj0) as u32; 4],
                w: [1.0, 0.0, 0.0, 0.0],
            }
        } else {
            bilinear([ci0, ci1], [cj0, cj1], cfx, cfy, g.nx)
        };
        (
            [
                Bilinear::new([fi0, fi1], [cj0, cj1], ffx, cfy, g.nx + 1),
                Bilinear::new([ci0, ci1], [fj0, fj1], cfx, ffy, g.nx),
            ],
            cell,
        )
    }

    /// Stencil on the x-faces (layout of [`crate::fields::XFaceField`]); on a periodic
    /// x the seam face is face 0.
    #[inline(always)]
    pub fn xface(&self, x: f64, y: f64) -> Stencil4 {
        let g = &self.grid;
        let (i0, i1, fx) = face_axis(x / g.dx, g.nx, self.px);
        let (j0, j1, fy) = linear(y / g.dy - 0.5, g.ny, self.py);
        bilinear([i0, i1], [j0, j1], fx, fy, g.nx + 1)
    }

    /// Stencil on the y-faces (layout of [`crate::fields::YFaceField`]).
    #[inline(always)]
    pub fn yface(&self, x: f64, y: f64) -> Stencil4 {
        let g = &self.grid;
        let (i0, i1, fx) = linear(x / g.dx - 0.5, g.nx, self.px);
        let (j0, j1, fy) = face_axis(y / g.dy, g.ny, self.py);
        bilinear([i0, i1], [j0, j1], fx, fy, g.nx)
    }
}

/// The most positions [`Shapes::nearest_batch`] takes at once.
pub const BATCH: usize = 64;

/// [`Shapes::all_parts`] for the nearest cell, of a batch of positions, by columns:
/// the four indices and the two fractions of each face stencil, and the cell.
#[derive(Debug, Clone)]
pub struct NearestBatch {
    pub xface: [[u32; BATCH]; 4],
    pub yface: [[u32; BATCH]; 4],
    /// (fx, fy) of the x-face stencil and of the y-face stencil.
    pub xfrac: [[f64; BATCH]; 2],
    pub yfrac: [[f64; BATCH]; 2],
    pub cell: [u32; BATCH],
}

impl Default for NearestBatch {
    fn default() -> Self {
        NearestBatch {
            xface: [[0; BATCH]; 4],
            yface: [[0; BATCH]; 4],
            xfrac: [[0.0; BATCH]; 2],
            yfrac: [[0.0; BATCH]; 2],
            cell: [0; BATCH],
        }
    }
}

impl NearestBatch {
    /// Position k's face stencils, as [`Shapes::all_parts`] gives them.
    #[inline(always)]
    pub fn faces(&self, k: usize) -> [Bilinear; 2] {
        let (x, y) = (&self.xface, &self.yface);
        [
            Bilinear {
                idx: [x[0][k], x[1][k], x[2][k], x[3][k]],
                fx: self.xfrac[0][k],
                fy: self.xfrac[1][k],
            },
            Bilinear {
                idx: [y[0][k], y[1][k], y[2][k], y[3][k]],
                fx: self.yfrac[0][k],
                fy: self.yfrac[1][k],
            },
        ]
    }

    #[inline(always)]
    fn set(&mut self, k: usize, [bx, by]: [Bilinear; 2], cell: u32) {
        for m in 0..4 {
            self.xface[m][k] = bx.idx[m];
            self.yface[m][k] = by.idx[m];
        }
        (self.xfrac[0][k], self.xfrac[1][k]) = (bx.fx, bx.fy);
        (self.yfrac[0][k], self.yfrac[1][k]) = (by.fx, by.fy);
        self.cell[k] = cell;
    }
}

impl Shapes {
    crate::by_width! {
        /// [`Shapes::all_parts`] with the nearest cell for the positions (x, y), at most
        /// [`BATCH`] of them, bit for bit. Where the processor has AVX2 the positions go
        /// four at a time.
        pub fn nearest_batch(&self, x: &[f64], y: &[f64], out: &mut NearestBatch) = nearest_batch_plain;
        nearest_batch_avx2, nearest_batch_avx512
    }

    /// The batch without branches, for positions within half a cell of the grid (every
    /// position the push leaves): there the floors are small whole numbers, so the
    /// index arithmetic is exact in f64 and its results fit `u32`, and the periodic wrap
    /// needs one correction. A batch with any other position (outside, or NaN) takes
    /// [`Shapes::all_parts`] one by one.
    #[inline(always)]
    fn nearest_batch_plain(&self, x: &[f64], y: &[f64], out: &mut NearestBatch) {
        let n = x.len();
        assert!(n <= BATCH && y.len() == n);
        let g = &self.grid;
        let (mut sx, mut sy) = ([0.0; BATCH], [0.0; BATCH]);
        let mut inside = true;
        let (wx, wy) = (g.nx as f64 + 0.5, g.ny as f64 + 0.5);
        for k in 0..n {
            sx[k] = x[k] / g.dx;
            sy[k] = y[k] / g.dy;
            inside &= sx[k] >= -0.5 && sx[k] <= wx && sy[k] >= -0.5 && sy[k] <= wy;
        }
        if !inside {
            for k in 0..n {
                let (faces, cell) = self.all_parts::<true>(x[k], y[k]);
                out.set(k, faces, cell.idx[0]);
            }
            return;
        }
        let (nx, ny) = (g.nx as f64, g.ny as f64);
        let (sxf, syf) = (nx + 1.0, nx);
        for k in 0..n {
            let (fi0, fi1, ffx) = face_axis_small(sx[k], nx, self.px);
            let (fj0, fj1, ffy) = face_axis_small(sy[k], ny, self.py);
            let (ci0, ci1, cfx) = linear_small(sx[k] - 0.5, nx, self.px);
            let (cj0, cj1, cfy) = linear_small(sy[k] - 0.5, ny, self.py);
            out.xface[0][k] = small_u32(fi0 + sxf * cj0);
            out.xface[1][k] = small_u32(fi1 + sxf * cj0);
            out.xface[2][k] = small_u32(fi0 + sxf * cj1);
            out.xface[3][k] = small_u32(fi1 + sxf * cj1);
            out.yface[0][k] = small_u32(ci0 + syf * fj0);
            out.yface[1][k] = small_u32(ci1 + syf * fj0);
            out.yface[2][k] = small_u32(ci0 + syf * fj1);
            out.yface[3][k] = small_u32(ci1 + syf * fj1);
            (out.xfrac[0][k], out.xfrac[1][k]) = (ffx, cfy);
            (out.yfrac[0][k], out.yfrac[1][k]) = (cfx, ffy);
            out.cell[k] = small_u32(fi0 + syf * fj0);
        }
    }
}

/// [`Shapes::nearest_cell`] of a position inside the grid (0 ≤ x < l_x, 0 ≤ y < l_y),
/// bit for bit, without a branch or a conversion to a 64-bit integer (AVX2 has none):
/// ⌊s⌋ of s = x/Δx ≥ 0 is the truncation `cell_of` takes, the bound n − 1 its clamp
/// (s may round up to n), and the index, a whole number held in an f64, is exact.
#[inline(always)]
pub(crate) fn nearest_cell_inside(g: &Grid, x: f64, y: f64) -> u32 {
    let (nx, ny) = (g.nx as f64, g.ny as f64);
    let i = (x / g.dx).floor().min(nx - 1.0);
    let j = (y / g.dy).floor().min(ny - 1.0);
    small_u32(i + nx * j)
}

/// A whole number in [0, 2³²) held in an f64, as u32: added to 2⁵², its low 32
/// mantissa bits are the number (a float addition and a move of bits, which AVX2 does
/// four wide, unlike a conversion to a 64-bit integer).
#[inline(always)]
fn small_u32(v: f64) -> u32 {
    (v + 4_503_599_627_370_496.0).to_bits() as u32
}

/// [`face_axis`] for s in [−0.5, n + 0.5] (not NaN), its indices as whole f64: the same
/// values (s ≥ 0 after the clamp, so the truncation is the floor).
#[inline(always)]
fn face_axis_small(s: f64, n: f64, periodic: bool) -> (f64, f64, f64) {
    // max and min rather than clamp, whose assertion would be an exit from the loop
    // that keeps it from being vectorised (the same values for s not NaN).
    let s = s.max(0.0).min(n);
    let i0 = s.floor().min(n - 1.0);
    let f = s - i0;
    let i1 = if periodic && i0 + 1.0 == n {
        0.0
    } else {
        i0 + 1.0
    };
    (i0, i1, f)
}

/// [`linear`] for s in [−1, n] (not NaN), its indices as whole f64: the same values.
/// The floor lies in [−1, n], so a periodic index needs at most one correction (n + 1
/// wraps to 1, as `rem_euclid` gives), and a wall's clamps give its fold into the end
/// cells.
#[inline(always)]
fn linear_small(s: f64, n: f64, periodic: bool) -> (f64, f64, f64) {
    let f0 = s.floor();
    let f = s - f0;
    let wrap = |i: f64| {
        if i < 0.0 {
            i + n
        } else if i >= n {
            i - n
        } else {
            i
        }
    };
    let (a, b) = if periodic {
        (wrap(f0), wrap(f0 + 1.0))
    } else {
        (f0.max(0.0).min(n - 1.0), (f0 + 1.0).max(0.0).min(n - 1.0))
    };
    (a, b, f)
}

/// Linear weights along the normal axis of a face grid (faces 0..=n at s = 0..=n).
#[inline(always)]
fn face_axis(s: f64, n: usize, periodic: bool) -> (usize, usize, f64) {
    let s = s.clamp(0.0, n as f64);
    // s ≥ 0 (or NaN), so truncation is the floor (NaN gives 0, as before the clamp).
    let i0 = ((s as i64) as usize).min(n - 1);
    let f = s - i0 as f64;
    let i1 = if periodic && i0 + 1 == n { 0 } else { i0 + 1 };
    (i0, i1, f)
}

#[inline(always)]
fn bilinear(i: [usize; 2], j: [usize; 2], fx: f64, fy: f64, stride: usize) -> Stencil4 {
    Bilinear::new(i, j, fx, fy, stride).expand()
}

/// A bilinear stencil as its four indices and its two fractions: 32 bytes to keep
/// instead of the 48 of its [`Stencil4`], which [`Bilinear::expand`] gives back bit
/// for bit (the weights are the same products of the fractions).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Bilinear {
    pub idx: [u32; 4],
    pub fx: f64,
    pub fy: f64,
}

impl Bilinear {
    #[inline(always)]
    fn new(i: [usize; 2], j: [usize; 2], fx: f64, fy: f64, stride: usize) -> Self {
        Bilinear {
            idx: [
                (i[0] + stride * j[0]) as u32,
                (i[1] + stride * j[0]) as u32,
                (i[0] + stride * j[1]) as u32,
                (i[1] + stride * j[1]) as u32,
            ],
            fx,
            fy,
        }
    }

    /// The stencil: weights (1−fx)(1−fy), fx(1−fy), (1−fx)fy, fx fy.
    #[inline(always)]
    pub fn expand(&self) -> Stencil4 {
        let (fx, fy) = (self.fx, self.fy);
        Stencil4 {
            idx: self.idx,
            w: [
                (1.0 - fx) * (1.0 - fy),
                fx * (1.0 - fy),
                (1.0 - fx) * fy,
                fx * fy,
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::Boundary;
    use crate::parcels::random::{Purpose, Stream};

    /// No-slip walls on all four sides.
    fn walls() -> Boundaries {
        Boundaries {
            left: Boundary::NoSlipWall,
            right: Boundary::NoSlipWall,
            bottom: Boundary::NoSlipWall,
            top: Boundary::NoSlipWall,
            ..Boundaries::periodic()
        }
    }

    /// The truncation in `clamped_index` and `face_axis` gives the integer the floor
    /// did, for every kind of input: inside, on cell edges, just below 0, beyond the
    /// grid, huge, infinite and NaN.
    #[test]
    fn truncation_is_the_clamped_floor() {
        let n = 7usize;
        let mut values = vec![
            0.0,
            -0.0,
            -1e-300,
            -0.5,
            -1.0,
            -1.5,
            6.999999999999999,
            7.0,
            7.5,
            1e30,
            -1e30,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        values.extend((0..=140).map(|k| -1.0 + k as f64 * 0.0625));
        for s in values {
            let old = (s.floor().max(0.0) as usize).min(n - 1);
            assert_eq!(clamped_index(s, n), old, "s = {s}");
            let c = s.clamp(0.0, n as f64);
            let old_face = (c.floor() as usize).min(n - 1);
            assert_eq!(face_axis(s, n, false).0, old_face, "s = {s}");
        }
    }

    fn check_adjoint(bc: Boundaries, dep: Deposition) {
        let g = Grid::new(7, 5, 0.7, 0.5);
        let sh = Shapes::new(&g, &bc, dep);
        let mut rng = Stream::new(3, Purpose::InitialPositions, 0);
        let parcels: Vec<(f64, f64, f64)> = (0..200)
            .map(|_| {
                (
                    0.7 * rng.uniform(),
                    0.5 * rng.uniform(),
                    rng.uniform() - 0.5,
                )
            })
            .collect();
        type Kernel = fn(&Shapes, f64, f64) -> Stencil4;
        let kernels: [(Kernel, usize); 3] = [
            (Shapes::cell, g.n_cells()),
            (Shapes::xface, (g.nx + 1) * g.ny),
            (Shapes::yface, g.nx * (g.ny + 1)),
        ];
        for (kernel, n) in kernels {
            let field: Vec<f64> = (0..n).map(|k| ((k * 31 % 17) as f64).sin()).collect();
            let mut dep_field = vec![0.0; n];
            let mut lhs = 0.0;
            for &(x, y, a) in &parcels {
                let s = kernel(&sh, x, y);
                assert!(
                    (s.w.iter().sum::<f64>() - 1.0).abs() < 1e-14,
                    "weights must sum to 1"
                );
                assert!(s.w.iter().all(|&w| w >= 0.0));
                lhs += a * s.gather(&field);
                s.scatter(&mut dep_field, a);
            }
            let rhs: f64 = dep_field.iter().zip(&field).map(|(d, f)| d * f).sum();
            assert!(
                (lhs - rhs).abs() < 1e-12,
                "deposition and interpolation are not transposes: {lhs} vs {rhs}"
            );
            let total: f64 = parcels.iter().map(|p| p.2).sum();
            assert!(
                (dep_field.iter().sum::<f64>() - total).abs() < 1e-12,
                "deposition lost mass"
            );
        }
    }

    #[test]
    fn deposition_and_interpolation_are_transposes() {
        let walls = walls();
        for dep in [Deposition::NearestCell, Deposition::AreaWeighting] {
            check_adjoint(Boundaries::periodic(), dep);
            check_adjoint(walls, dep);
        }
    }

    #[test]
    fn all_stencils_at_once_are_the_separate_ones() {
        let g = Grid::new(7, 5, 0.7, 0.5);
        let walls = walls();
        let mut rng = Stream::new(5, Purpose::InitialPositions, 0);
        for bc in [Boundaries::periodic(), walls] {
            let near = Shapes::new(&g, &bc, Deposition::NearestCell);
            let area = Shapes::new(&g, &bc, Deposition::AreaWeighting);
            // Random points, and the corners and edges of the domain.
            let mut points: Vec<(f64, f64)> = (0..500)
                .map(|_| (0.7 * rng.uniform(), 0.5 * rng.uniform()))
                .collect();
            points.extend([
                (0.0, 0.0),
                (0.7 * (1.0 - 1e-15), 0.5 * (1.0 - 1e-15)),
                (0.35, 0.0),
            ]);
            for (x, y) in points {
                assert_eq!(
                    near.all::<true>(x, y),
                    [near.xface(x, y), near.yface(x, y), near.cell(x, y)]
                );
                assert_eq!(
                    area.all::<false>(x, y),
                    [area.xface(x, y), area.yface(x, y), area.cell(x, y)]
                );
            }
        }
    }

    /// The batch (both paths: in-grid positions, and a batch with one outside) is
    /// [`Shapes::all_parts`] bit for bit, on periodic and walled grids, at the corners,
    /// edges and cell edges, up to half a cell outside, beyond, and at NaN.
    #[test]
    fn nearest_batch_is_all_parts() {
        let g = Grid::new(7, 5, 0.7, 0.5);
        let walls = walls();
        let mixed = Boundaries {
            bottom: Boundary::NoSlipWall,
            top: Boundary::NoSlipWall,
            ..Boundaries::periodic()
        };
        let mut rng = Stream::new(9, Purpose::InitialPositions, 0);
        let edges = [0.0, 0.05, 0.1, 0.15, 0.3, 0.45, 0.5, 0.65, 0.7];
        let mut inside: Vec<(f64, f64)> = (0..600)
            .map(|_| (0.7 * rng.uniform(), 0.5 * rng.uniform()))
            .collect();
        for &a in &edges {
            for &b in &edges {
                inside.push((a, b.min(0.5)));
            }
        }
        inside.extend([
            (-0.0, -0.0),
            (0.7 * (1.0 - 1e-15), 0.5 * (1.0 - 1e-15)),
            (-0.0499, -0.0499),
            (0.7499, 0.5499),
            (0.75, 0.55),
            (-0.05, -0.05),
        ]);
        for bc in [Boundaries::periodic(), walls, mixed] {
            let sh = Shapes::new(&g, &bc, Deposition::NearestCell);
            for outside in [
                None,
                Some((0.9, 0.2)),
                Some((-3.0, 0.2)),
                Some((f64::NAN, 0.2)),
            ] {
                for batch in inside.chunks(BATCH) {
                    let mut pts = batch.to_vec();
                    if let Some(p) = outside {
                        pts[batch.len() / 2] = p;
                    }
                    let (x, y): (Vec<f64>, Vec<f64>) = pts.iter().copied().unzip();
                    let mut out = NearestBatch::default();
                    sh.nearest_batch(&x, &y, &mut out);
                    let mut plain = NearestBatch::default();
                    sh.nearest_batch_plain(&x, &y, &mut plain);
                    // Every width this processor has, not only the one dispatched.
                    let mut wide = vec![];
                    #[cfg(target_arch = "x86_64")]
                    for w in [
                        crate::platform::simd::Width::Avx2,
                        crate::platform::simd::Width::Avx512,
                    ] {
                        if crate::platform::simd::supports(w) {
                            let mut o = NearestBatch::default();
                            // SAFETY: the processor supports the width (checked).
                            unsafe {
                                match w {
                                    crate::platform::simd::Width::Avx2 => {
                                        sh.nearest_batch_avx2(&x, &y, &mut o)
                                    }
                                    _ => sh.nearest_batch_avx512(&x, &y, &mut o),
                                }
                            };
                            wide.push(o);
                        }
                    }
                    for (k, &(px, py)) in pts.iter().enumerate() {
                        let (faces, cell) = sh.all_parts::<true>(px, py);
                        for o in [&out, &plain].into_iter().chain(&wide) {
                            let got = o.faces(k);
                            for d in 0..2 {
                                assert_eq!(got[d].idx, faces[d].idx, "({px}, {py}) {bc:?}");
                                assert_eq!(got[d].fx.to_bits(), faces[d].fx.to_bits());
                                assert_eq!(got[d].fy.to_bits(), faces[d].fy.to_bits());
                            }
                            assert_eq!(o.cell[k], cell.idx[0], "({px}, {py})");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn bilinear_interpolation_is_exact_for_linear_fields() {
        // A linear field sampled on the x-faces is reproduced at any interior point.
        let g = Grid::new(8, 6, 0.8, 0.6);
        let sh = Shapes::new(&g, &Boundaries::periodic(), Deposition::AreaWeighting);
        let f = crate::fields::XFaceField::from_fn(&g, |x, y| 2.0 * x + 3.0 * y);
        for (x, y) in [(0.33, 0.21), (0.51, 0.44), (0.12, 0.3)] {
            let s = sh.xface(x, y);
            assert!((s.gather(&f.data) - (2.0 * x + 3.0 * y)).abs() < 1e-12);
        }
    }
}
