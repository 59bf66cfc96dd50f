//! The structured, uniform 2D grid and its staggered (MAC) index conventions.
//!
//! ```text
//!            v(i,j+1)
//!        +-----^-----+        cell (i, j) spans [i dx, (i+1) dx] × [j dy, (j+1) dy]
//!        |           |        p, α, Θ live at the cell centre  (nx × ny values)
//! u(i,j) >  p(i,j)   > u(i+1,j)   u lives on x-faces: face i is the west face of cell i
//!        |           |            ((nx+1) × ny values)
//!        +-----^-----+        v lives on y-faces: face j is the south face of cell j
//!            v(i,j)           (nx × (ny+1) values)
//! ```
//!
//! Corners (grid nodes) are numbered like faces: node (i, j) sits at (i dx, j dy).
//! All flat arrays are row-major with x fastest: `index = i + stride_x * j`.
//! The code is 2D; a third axis would enter as `+ stride_x * stride_y * k` in these
//! helpers, with nz = 1 meaning a flat axis.

/// A uniform Cartesian grid of `nx × ny` cells covering `[0, lx] × [0, ly]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub nx: usize,
    pub ny: usize,
    pub dx: f64,
    pub dy: f64,
}

impl Grid {
    /// A grid of `nx × ny` cells over a domain of `lx × ly` metres.
    pub fn new(nx: usize, ny: usize, lx: f64, ly: f64) -> Self {
        assert!(nx >= 2 && ny >= 2, "a grid needs at least 2 × 2 cells");
        Grid {
            nx,
            ny,
            dx: lx / nx as f64,
            dy: ly / ny as f64,
        }
    }

    pub fn lx(&self) -> f64 {
        self.dx * self.nx as f64
    }

    pub fn ly(&self) -> f64 {
        self.dy * self.ny as f64
    }

    pub fn n_cells(&self) -> usize {
        self.nx * self.ny
    }

    pub fn cell_volume(&self) -> f64 {
        self.dx * self.dy
    }

    /// Flat index of cell (i, j).
    #[inline(always)]
    pub fn cell(&self, i: usize, j: usize) -> usize {
        i + self.nx * j
    }

    /// Flat index of x-face (i, j), `i ∈ 0..=nx`.
    #[inline(always)]
    pub fn xface(&self, i: usize, j: usize) -> usize {
        i + (self.nx + 1) * j
    }

    /// Flat index of y-face (i, j), `j ∈ 0..=ny`.
    #[inline(always)]
    pub fn yface(&self, i: usize, j: usize) -> usize {
        i + self.nx * j
    }

    /// Centre of cell (i, j).
    pub fn cell_center(&self, i: usize, j: usize) -> (f64, f64) {
        ((i as f64 + 0.5) * self.dx, (j as f64 + 0.5) * self.dy)
    }

    /// Centre of x-face (i, j).
    pub fn xface_center(&self, i: usize, j: usize) -> (f64, f64) {
        (i as f64 * self.dx, (j as f64 + 0.5) * self.dy)
    }

    /// Centre of y-face (i, j).
    pub fn yface_center(&self, i: usize, j: usize) -> (f64, f64) {
        ((i as f64 + 0.5) * self.dx, j as f64 * self.dy)
    }
}

/// x mod n for 0 ≤ x < 2n (a periodic neighbour or seam index): one compare instead
/// of an integer division, which costs tens of cycles inside the per-face loops.
#[inline(always)]
pub fn wrap_once(x: usize, n: usize) -> usize {
    debug_assert!(x < 2 * n);
    if x >= n { x - n } else { x }
}
