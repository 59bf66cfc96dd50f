//! Typed grid fields over flat `Vec<f64>` storage (layouts in [`crate::grid`]).
//!
//! Cell-centred, x-face and y-face fields are different types so that a face value
//! cannot be passed where a cell value is meant.

pub mod state;

use crate::grid::Grid;

/// The `m` values of `f` from `o` on: a run of cells of one row, for the loops that take
/// a row's inner cells and their neighbours as slices of one length (so that the
/// compiler checks their bounds once and runs the loop vector-wide).
#[inline(always)]
pub(crate) fn span(f: &[f64], o: usize, m: usize) -> &[f64] {
    &f[o..o + m]
}

macro_rules! field_type {
    ($(#[$doc:meta])* $name:ident, $sx:expr, $sy:expr) => {
        $(#[$doc])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct $name {
            /// Number of values along x (the row stride).
            pub sx: usize,
            /// Number of values along y.
            pub sy: usize,
            pub data: Vec<f64>,
        }

        impl $name {
            /// A field filled with `value`.
            pub fn new(grid: &Grid, value: f64) -> Self {
                let (sx, sy) = ($sx(grid), $sy(grid));
                Self { sx, sy, data: vec![value; sx * sy] }
            }

            /// A field sampled from `f(x, y)` at its own points.
            pub fn from_fn(grid: &Grid, f: impl Fn(f64, f64) -> f64) -> Self {
                let mut out = Self::new(grid, 0.0);
                for j in 0..out.sy {
                    for i in 0..out.sx {
                        let (x, y) = Self::point(grid, i, j);
                        out.data[i + out.sx * j] = f(x, y);
                    }
                }
                out
            }

            #[inline(always)]
            pub fn at(&self, i: usize, j: usize) -> f64 {
                self.data[i + self.sx * j]
            }

            #[inline(always)]
            pub fn set(&mut self, i: usize, j: usize, value: f64) {
                self.data[i + self.sx * j] = value;
            }

            /// Largest absolute value, or 0 for an empty field.
            pub fn max_abs(&self) -> f64 {
                self.data.iter().fold(0.0, |m, v| m.max(v.abs()))
            }

            /// Position of the first non-finite value, as (i, j), if any.
            pub fn first_non_finite(&self) -> Option<(usize, usize)> {
                self.data.iter().position(|v| !v.is_finite()).map(|k| (k % self.sx, k / self.sx))
            }
        }
    };
}

field_type!(
    /// A value per cell centre, `nx × ny`.
    CellField, |g: &Grid| g.nx, |g: &Grid| g.ny
);
field_type!(
    /// A value per x-face (normal velocity u), `(nx + 1) × ny`.
    XFaceField, |g: &Grid| g.nx + 1, |g: &Grid| g.ny
);
field_type!(
    /// A value per y-face (normal velocity v), `nx × (ny + 1)`.
    YFaceField, |g: &Grid| g.nx, |g: &Grid| g.ny + 1
);

impl CellField {
    fn point(g: &Grid, i: usize, j: usize) -> (f64, f64) {
        g.cell_center(i, j)
    }

    /// Arithmetic mean over the cells.
    pub fn mean(&self) -> f64 {
        self.data.iter().sum::<f64>() / self.data.len() as f64
    }
}

impl XFaceField {
    fn point(g: &Grid, i: usize, j: usize) -> (f64, f64) {
        g.xface_center(i, j)
    }
}

impl YFaceField {
    fn point(g: &Grid, i: usize, j: usize) -> (f64, f64) {
        g.yface_center(i, j)
    }
}
