//! The pressure equation: a symmetric 5-point operator on the cells, solved by
//! conjugate gradients preconditioned with an aggregation multigrid V-cycle.
//!
//! The operator is
//!
//! ```text
//! (L φ)_P = Σ_f c_f (φ_P − φ_N(f)) + d_P φ_P
//! ```
//!
//! over the four faces f of cell P, with c_f ≥ 0 on x-faces (`cx`, layout of
//! [`crate::fields::XFaceField`]) and y-faces (`cy`), and d_P ≥ 0 from Dirichlet
//! (pressure-outlet) faces. Neighbours wrap around periodically; on a non-periodic side
//! the boundary face coefficient is zero (a Neumann face) and a Dirichlet face is folded
//! into d. Without any d > 0 the operator is singular with the constants as null
//! space; the right-hand side is then projected onto zero mean and so is the solution.
//!
//! Multigrid: cells are aggregated 2 × 2 (an odd count leaves one aggregate 3 wide);
//! the coarse face coefficient is half the sum of the fine coefficients across the
//! aggregate boundary, i.e. the re-discretised operator with the averaged coefficient
//! (the Galerkin product with piecewise-constant transfer, which is twice too stiff,
//! scaled to the geometric one). Smoothing is symmetric Gauss–Seidel (forward before,
//! backward after the coarse correction), so the V-cycle is a symmetric preconditioner
//! and CG applies. The coarsest level (≤ 64 cells) is solved by a dense Cholesky
//! factorisation.

/// A 5-point symmetric operator on an `nx × ny` cell grid.
#[derive(Debug, Clone)]
pub struct Poisson5 {
    pub nx: usize,
    pub ny: usize,
    /// x-face coefficients, `(nx + 1) × ny`; face i lies west of cell i. For a
    /// periodic x, face nx equals face 0.
    pub cx: Vec<f64>,
    /// y-face coefficients, `nx × (ny + 1)`.
    pub cy: Vec<f64>,
    /// Diagonal addition (Dirichlet faces), `nx × ny`.
    pub d: Vec<f64>,
    /// 1 / (Σ c_f + d), filled by [`Poisson5::update_diagonal`] (0 for an empty row).
    inv_diag: Vec<f64>,
    /// The west and east coefficients over the diagonal, c_w/D and c_e/D per cell, for
    /// the Gauss–Seidel recurrence along a row (filled with `inv_diag`).
    west: Vec<f64>,
    east: Vec<f64>,
}

impl Poisson5 {
    pub fn zeros(nx: usize, ny: usize) -> Self {
        Poisson5 {
            nx,
            ny,
            cx: vec![0.0; (nx + 1) * ny],
            cy: vec![0.0; nx * (ny + 1)],
            d: vec![0.0; nx * ny],
            inv_diag: vec![0.0; nx * ny],
            west: vec![0.0; nx * ny],
            east: vec![0.0; nx * ny],
        }
    }

    /// Recomputes the inverse diagonal used by the smoother after the coefficients
    /// changed.
    pub fn update_diagonal(&mut self) {
        for j in 0..self.ny {
            for i in 0..self.nx {
                let (cw, ce, cs, cn) = self.coeffs(i, j);
                let diag = cw + ce + cs + cn + self.d[i + self.nx * j];
                let inv = if diag > 0.0 { 1.0 / diag } else { 0.0 };
                self.inv_diag[i + self.nx * j] = inv;
                self.west[i + self.nx * j] = cw * inv;
                self.east[i + self.nx * j] = ce * inv;
            }
        }
    }

    pub fn n(&self) -> usize {
        self.nx * self.ny
    }

    /// True when no Dirichlet face fixes the level of φ.
    pub fn is_singular(&self) -> bool {
        self.d.iter().all(|&v| v == 0.0)
    }

    #[inline(always)]
    fn coeffs(&self, i: usize, j: usize) -> (f64, f64, f64, f64) {
        let nx = self.nx;
        (
            self.cx[i + (nx + 1) * j],
            self.cx[i + 1 + (nx + 1) * j],
            self.cy[i + nx * j],
            self.cy[i + nx * (j + 1)],
        )
    }

    /// y = L x.
    pub fn apply(&self, x: &[f64], y: &mut [f64]) {
        let (nx, ny) = (self.nx, self.ny);
        for j in 0..ny {
            let jm = if j == 0 { ny - 1 } else { j - 1 };
            let jp = if j + 1 == ny { 0 } else { j + 1 };
            let r = self.rows(x, j, jm, jp);
            let yr = &mut y[nx * j..nx * (j + 1)];
            yr[0] = r.cell(0, nx - 1, 1);
            for i in 1..nx - 1 {
                yr[i] = r.cell(i, i - 1, i + 1);
            }
            yr[nx - 1] = r.cell(nx - 1, nx - 2, 0);
        }
    }

    /// The row slices of cell row j and its neighbours (bounds checked once here).
    #[inline(always)]
    fn rows<'a>(&'a self, x: &'a [f64], j: usize, jm: usize, jp: usize) -> Rows<'a> {
        let nx = self.nx;
        Rows {
            x: &x[nx * j..nx * (j + 1)],
            xs: &x[nx * jm..nx * (jm + 1)],
            xn: &x[nx * jp..nx * (jp + 1)],
            cx: &self.cx[(nx + 1) * j..(nx + 1) * (j + 1)],
            cs: &self.cy[nx * j..nx * (j + 1)],
            cn: &self.cy[nx * (j + 1)..nx * (j + 2)],
            d: &self.d[nx * j..nx * (j + 1)],
        }
    }

    /// Gauss–Seidel over cell row j for L x = b, forward or backward in i; `s` is a
    /// scratch row.
    ///
    /// x_i ← (b_i + c_s x_s + c_n x_n + c_w x_{i−1} + c_e x_{i+1}) / D_i is split into
    /// what does not depend on the neighbour updated just before, gathered first over
    /// the whole row (vectorisable), and a recurrence of one multiply and one add a
    /// cell: forward x_i ← (c_w/D)_i x_{i−1} + t_i, backward x_i ← (c_e/D)_i x_{i+1} +
    /// t_i. The dependency chain along the row, which sets the speed of this loop, is
    /// then a multiply and an add long instead of a multiply, two adds and a multiply
    /// (not fused: Rust contracts no multiply and add by itself, and a fused one would
    /// round differently).
    fn relax_row(&self, x: &mut [f64], b: &[f64], s: &mut [f64], j: usize, forward: bool) {
        let (nx, ny) = (self.nx, self.ny);
        let jm = if j == 0 { ny - 1 } else { j - 1 };
        let jp = if j + 1 == ny { 0 } else { j + 1 };
        let (cs, cn) = (
            &self.cy[nx * j..nx * (j + 1)],
            &self.cy[nx * (j + 1)..nx * (j + 2)],
        );
        let r = nx * j..nx * (j + 1);
        let (inv, west, east) = (
            &self.inv_diag[r.clone()],
            &self.west[r.clone()],
            &self.east[r.clone()],
        );
        let br = &b[r.clone()];
        // The vertical neighbours (rows jm, jp ≠ j, as ny ≥ 2) do not change during
        // this row's update.
        {
            let (xs, xn) = (&x[nx * jm..nx * (jm + 1)], &x[nx * jp..nx * (jp + 1)]);
            for i in 0..nx {
                s[i] = (br[i] + cs[i] * xs[i] + cn[i] * xn[i]) * inv[i];
            }
        }
        let row = &mut x[r];
        let s = &mut s[..nx];
        if forward {
            // The first cell sees the old last one (periodic) and the old second one.
            row[0] = s[0] + west[0] * row[nx - 1] + east[0] * row[1];
            // Then every cell's east neighbour is still old, except the last one's,
            // which is the new first.
            for i in 1..nx {
                let e = if i + 1 < nx { row[i + 1] } else { row[0] };
                s[i] += east[i] * e;
            }
            let mut prev = row[0];
            for i in 1..nx {
                prev = west[i] * prev + s[i];
                row[i] = prev;
            }
        } else {
            row[nx - 1] = s[nx - 1] + west[nx - 1] * row[nx - 2] + east[nx - 1] * row[0];
            for i in 0..nx - 1 {
                let w = if i > 0 { row[i - 1] } else { row[nx - 1] };
                s[i] += west[i] * w;
            }
            let mut next = row[nx - 1];
            for i in (0..nx - 1).rev() {
                next = east[i] * next + s[i];
                row[i] = next;
            }
        }
    }

    /// The rows a paired relaxation of rows j and j + 1 reads and writes: the pair
    /// itself (mutable), the rows below (j − 1) and above (j + 2), wrapped, and the
    /// coefficients and right-hand side of the pair. Needs ny ≥ 3, so that the rows
    /// below and above are not rows of the pair.
    #[inline(always)]
    fn pair_rows<'a>(&'a self, x: &'a mut [f64], b: &'a [f64], j: usize) -> PairRows<'a> {
        let (nx, ny) = (self.nx, self.ny);
        debug_assert!(ny >= 3 && j + 1 < ny);
        let jm = if j == 0 { ny - 1 } else { j - 1 };
        let jp2 = if j + 2 == ny { 0 } else { j + 2 };
        let (before, rest) = x.split_at_mut(nx * j);
        let (pair, after) = rest.split_at_mut(2 * nx);
        let (before, after) = (&*before, &*after);
        // A row outside the pair lies below it (in `before`) or above it (in `after`).
        let other = |row: usize| -> &'a [f64] {
            if row < j {
                &before[nx * row..nx * (row + 1)]
            } else {
                let k = row - (j + 2);
                &after[nx * k..nx * (k + 1)]
            }
        };
        let (ra, rc) = pair.split_at_mut(nx);
        let c = |jj: usize| nx * jj..nx * (jj + 1);
        PairRows {
            x_first: &mut ra[..nx],
            x_second: &mut rc[..nx],
            x_below: &other(jm)[..nx],
            x_above: &other(jp2)[..nx],
            c_south_first: &self.cy[c(j)],
            c_between: &self.cy[c(j + 1)],
            c_north_second: &self.cy[c(j + 2)],
            inv_diag_first: &self.inv_diag[c(j)],
            west_first: &self.west[c(j)],
            east_first: &self.east[c(j)],
            inv_diag_second: &self.inv_diag[c(j + 1)],
            west_second: &self.west[c(j + 1)],
            east_second: &self.east[c(j + 1)],
            b_first: &b[c(j)],
            b_second: &b[c(j + 1)],
        }
    }

    /// Forward Gauss–Seidel over the two rows j and j + 1 together, with the same
    /// arithmetic as [`Self::relax_row`] on row j and then on row j + 1 (so the same
    /// bits): the second row's cell i needs the first row's new cell i and its own new
    /// cell i − 1, so both recurrences run side by side in one loop, and the processor
    /// overlaps the two dependency chains instead of waiting on one. Needs ny ≥ 3 (the
    /// rows below and above the pair are then other rows).
    // Not inlined: inlined into the sweep, the loop was compiled to run as slowly as the
    // single-row one (`cargo bench --bench pressure`: 3.1 against 2.4 ms a solve).
    #[inline(never)]
    fn relax_pair_forward(&self, x: &mut [f64], b: &[f64], s: &mut [f64], j: usize) {
        let nx = self.nx;
        let PairRows {
            x_first: ra,
            x_second: rc,
            x_below: xs,
            x_above: xn2,
            c_south_first: csa,
            c_between: cna,
            c_north_second: cnc,
            inv_diag_first: inva,
            west_first: wa,
            east_first: ea,
            inv_diag_second: invc,
            west_second: wc,
            east_second: ec,
            b_first: ba,
            b_second: bc,
        } = self.pair_rows(x, b, j);
        let s = &mut s[..nx];
        // Row j up to its recurrence, as in `relax_row` (its north row j + 1 is old).
        for i in 0..nx {
            s[i] = (ba[i] + csa[i] * xs[i] + cna[i] * rc[i]) * inva[i];
        }
        ra[0] = s[0] + wa[0] * ra[nx - 1] + ea[0] * ra[1];
        for i in 1..nx {
            let e = if i + 1 < nx { ra[i + 1] } else { ra[0] };
            s[i] += ea[i] * e;
        }
        // Row j + 1's first cell, from row j's new first cell and its own old cells.
        let s0 = (bc[0] + cna[0] * ra[0] + cnc[0] * xn2[0]) * invc[0];
        rc[0] = s0 + wc[0] * rc[nx - 1] + ec[0] * rc[1];
        // The cells just updated are carried in registers: read back from memory,
        // each would add a store-to-load forwarding to the chain.
        let (mut pa, mut pc) = (ra[0], rc[0]);
        for i in 1..nx {
            pa = wa[i] * pa + s[i];
            ra[i] = pa;
            let mut si = (bc[i] + cna[i] * pa + cnc[i] * xn2[i]) * invc[i];
            // The east neighbour is still old, except the last cell's (the new first).
            let e = if i + 1 < nx { rc[i + 1] } else { rc[0] };
            si += ec[i] * e;
            pc = wc[i] * pc + si;
            rc[i] = pc;
        }
    }

    /// Backward Gauss–Seidel over rows j + 1 and then j, together, with the same
    /// arithmetic as [`Self::relax_row`] backward on each (see
    /// [`Self::relax_pair_forward`]).
    // Not inlined, as the forward pair.
    #[inline(never)]
    fn relax_pair_backward(&self, x: &mut [f64], b: &[f64], s: &mut [f64], j: usize) {
        let nx = self.nx;
        let PairRows {
            x_first: ra,
            x_second: rc,
            x_below: xs,
            x_above: xn2,
            c_south_first: csa,
            c_between: cna,
            c_north_second: cnc,
            inv_diag_first: inva,
            west_first: wa,
            east_first: ea,
            inv_diag_second: invc,
            west_second: wc,
            east_second: ec,
            b_first: ba,
            b_second: bc,
        } = self.pair_rows(x, b, j);
        let s = &mut s[..nx];
        // Row j + 1 up to its recurrence (its south row j is old, its north one new).
        for i in 0..nx {
            s[i] = (bc[i] + cna[i] * ra[i] + cnc[i] * xn2[i]) * invc[i];
        }
        rc[nx - 1] = s[nx - 1] + wc[nx - 1] * rc[nx - 2] + ec[nx - 1] * rc[0];
        for i in 0..nx - 1 {
            let w = if i > 0 { rc[i - 1] } else { rc[nx - 1] };
            s[i] += wc[i] * w;
        }
        // Row j's last cell, from row j + 1's new last cell and its own old cells.
        let sl = (ba[nx - 1] + csa[nx - 1] * xs[nx - 1] + cna[nx - 1] * rc[nx - 1]) * inva[nx - 1];
        ra[nx - 1] = sl + wa[nx - 1] * ra[nx - 2] + ea[nx - 1] * ra[0];
        let (mut pa, mut pc) = (ra[nx - 1], rc[nx - 1]);
        for i in (0..nx - 1).rev() {
            pc = ec[i] * pc + s[i];
            rc[i] = pc;
            let mut si = (ba[i] + csa[i] * xs[i] + cna[i] * pc) * inva[i];
            // The west neighbour is still old, except the first cell's (the new last).
            let w = if i > 0 { ra[i - 1] } else { ra[nx - 1] };
            si += wa[i] * w;
            pa = ea[i] * pa + si;
            ra[i] = pa;
        }
    }

    /// Forward Gauss–Seidel over all rows, j = 0, 1, …: two rows at a time where
    /// there are at least three (same bits as row by row).
    fn sweep_forward(&self, x: &mut [f64], b: &[f64], s: &mut [f64]) {
        let ny = self.ny;
        let mut j = 0;
        if ny >= 3 {
            while j + 1 < ny {
                self.relax_pair_forward(x, b, s, j);
                j += 2;
            }
        }
        for j in j..ny {
            self.relax_row(x, b, s, j, true);
        }
    }

    /// Backward Gauss–Seidel over all rows, j = ny − 1, ny − 2, …, pairwise as
    /// [`Self::sweep_forward`].
    fn sweep_backward(&self, x: &mut [f64], b: &[f64], s: &mut [f64]) {
        let ny = self.ny;
        let mut top = ny;
        if ny >= 3 {
            while top >= 2 {
                self.relax_pair_backward(x, b, s, top - 2);
                top -= 2;
            }
        }
        for j in (0..top).rev() {
            self.relax_row(x, b, s, j, false);
        }
    }

    /// The row-by-row sweeps, the reference of the paired ones.
    #[cfg(test)]
    fn sweep_rows(&self, x: &mut [f64], b: &[f64], s: &mut [f64], forward: bool) {
        if forward {
            (0..self.ny).for_each(|j| self.relax_row(x, b, s, j, true));
        } else {
            (0..self.ny)
                .rev()
                .for_each(|j| self.relax_row(x, b, s, j, false));
        }
    }
}

/// What a paired relaxation of rows j (a) and j + 1 (c) works on: the two rows of x,
/// the row below j (`xs`) and the row above j + 1 (`xn2`), the y-face coefficients
/// south of j, between the two and north of j + 1, and per row the inverse diagonal,
/// c_w/D, c_e/D and b.
struct PairRows<'a> {
    /// Row j of x (the first of the pair), and row j + 1 (the second).
    x_first: &'a mut [f64],
    x_second: &'a mut [f64],
    /// The row of x below the pair and the row above it (other rows: ny ≥ 3).
    x_below: &'a [f64],
    x_above: &'a [f64],
    /// The y-face coefficients south of the first row, between the two, north of the second.
    c_south_first: &'a [f64],
    c_between: &'a [f64],
    c_north_second: &'a [f64],
    /// Per row: the inverse diagonal 1/D, c_w/D and c_e/D of the first row, then of the second.
    inv_diag_first: &'a [f64],
    west_first: &'a [f64],
    east_first: &'a [f64],
    inv_diag_second: &'a [f64],
    west_second: &'a [f64],
    east_second: &'a [f64],
    /// The right-hand side of the two rows.
    b_first: &'a [f64],
    b_second: &'a [f64],
}

/// Row slices used by the kernels.
struct Rows<'a> {
    x: &'a [f64],
    xs: &'a [f64],
    xn: &'a [f64],
    cx: &'a [f64],
    cs: &'a [f64],
    cn: &'a [f64],
    d: &'a [f64],
}

impl Rows<'_> {
    /// (L x) at cell i of the row, its west and east neighbours at `im` and `ip`. A
    /// method rather than a closure so that it is inlined (a closure here was called
    /// once a cell).
    #[inline(always)]
    fn cell(&self, i: usize, im: usize, ip: usize) -> f64 {
        let xp = self.x[i];
        self.cx[i] * (xp - self.x[im])
            + self.cx[i + 1] * (xp - self.x[ip])
            + self.cs[i] * (xp - self.xs[i])
            + self.cn[i] * (xp - self.xn[i])
            + self.d[i] * xp
    }
}

/// Aggregation map of one axis: fine index → coarse index.
fn aggregate_axis(n: usize) -> (usize, Vec<usize>) {
    let nc = n / 2;
    (nc, (0..n).map(|i| (i / 2).min(nc - 1)).collect())
}

/// One level of the hierarchy: the operator and the map to the next coarser level.
#[derive(Debug, Clone)]
struct Level {
    op: Poisson5,
    /// The coarse cell of the next level of each fine cell, per axis: the coarse
    /// column of each fine column, the coarse row of each fine row (empty on the
    /// coarsest).
    to_coarse_x: Vec<usize>,
    to_coarse_y: Vec<usize>,
    /// The fine columns of coarse column c are `cols[c]..cols[c + 1]`, the fine rows of
    /// coarse row c `rows[c]..rows[c + 1]` (empty on the coarsest).
    cols: Vec<usize>,
    rows: Vec<usize>,
    x: Vec<f64>,
    b: Vec<f64>,
    r: Vec<f64>,
    scratch: Vec<f64>,
}

impl Level {
    /// The operator of the next coarser level, `c`, from this level's (Galerkin with
    /// piecewise-constant aggregates, halved): each coarse cell's diagonal term the sum
    /// of its aggregate's, each coarse face's coefficient the sum of the fine faces on
    /// it. Every coarse entry gathers its own terms, added from 0 in the order of the
    /// fine cells they come from (rows upwards, each row west to east): the order in
    /// which a pass over the fine cells adding each one's terms into its coarse cell
    /// and faces adds them, with no chain of additions through memory from one fine
    /// cell to the next.
    fn coarse_operator(&self, c: &mut Poisson5) {
        let f = &self.op;
        let (fnx, fny) = (f.nx, f.ny);
        let (cnx, cny) = (c.nx, c.ny);
        let (mx, my, cols, rows) = (&self.to_coarse_x, &self.to_coarse_y, &self.cols, &self.rows);
        // A fine cell's west (south) face is a coarse face where its west (south)
        // neighbour, wrapped, lies in another aggregate.
        let west_is_coarse =
            |i: usize| mx[if i == 0 { fnx - 1 } else { i - 1 }] != mx[i] || fnx == 1;
        let south_is_coarse = |j: usize| my[if j == 0 { fny - 1 } else { j - 1 }] != my[j];
        for cj in 0..cny {
            let fine_rows = rows[cj]..rows[cj + 1];
            for ci in 0..cnx {
                let fine_cols = cols[ci]..cols[ci + 1];
                let (mut d, mut west, mut south) = (0.0, 0.0, 0.0);
                for j in fine_rows.clone() {
                    let south_face = south_is_coarse(j);
                    for i in fine_cols.clone() {
                        d += 0.5 * f.d[i + fnx * j];
                        if west_is_coarse(i) {
                            west += 0.5 * f.cx[i + (fnx + 1) * j];
                        }
                        if south_face {
                            south += 0.5 * f.cy[i + fnx * j];
                        }
                    }
                }
                c.d[ci + cnx * cj] = d;
                c.cx[ci + (cnx + 1) * cj] = west;
                c.cy[ci + cnx * cj] = south;
            }
            // The east side's faces (on a periodic side, the seam again).
            let mut east = 0.0;
            for j in fine_rows {
                east += 0.5 * f.cx[fnx + (fnx + 1) * j];
            }
            c.cx[cnx + (cnx + 1) * cj] = east;
        }
        // The top side's faces.
        for ci in 0..cnx {
            let mut top = 0.0;
            for i in cols[ci]..cols[ci + 1] {
                top += 0.5 * f.cy[i + fnx * fny];
            }
            c.cy[ci + cnx * cny] = top;
        }
    }

    /// The coarse right-hand side `cb` (`cnx` cells a row) from this level's residual:
    /// each coarse cell the sum of its aggregate's fine residuals, added from 0 in the
    /// order of the fine cells (row by row, each row west to east), the order in which
    /// a pass over the fine cells adding each into its coarse cell would add them. The
    /// aggregates are products of runs of rows and of columns (`aggregate_axis`), so
    /// each coarse cell gathers its own, with no index array and no chain of additions
    /// into memory from one fine cell to the next.
    fn restrict(&self, cb: &mut [f64], cnx: usize) {
        let fnx = self.op.nx;
        let (cols, rows, r) = (&self.cols, &self.rows, &self.r);
        for (cj, row) in cb.chunks_exact_mut(cnx).enumerate() {
            for (ci, out) in row.iter_mut().enumerate() {
                let mut sum = 0.0;
                for j in rows[cj]..rows[cj + 1] {
                    for v in &r[fnx * j + cols[ci]..fnx * j + cols[ci + 1]] {
                        sum += v;
                    }
                }
                *out = sum;
            }
        }
    }

    /// x += the coarse correction `cx` (`cnx` cells a row), each fine cell taking its
    /// coarse cell's value.
    fn prolong_add(&mut self, cx: &[f64], cnx: usize) {
        let fnx = self.op.nx;
        let (mx, my) = (&self.to_coarse_x, &self.to_coarse_y);
        for (j, row) in self.x.chunks_exact_mut(fnx).enumerate() {
            let crow = &cx[cnx * my[j]..cnx * (my[j] + 1)];
            for (x, &ci) in row.iter_mut().zip(mx) {
                *x += crow[ci];
            }
        }
    }
}

/// Statistics of one linear solve.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolveStats {
    pub iterations: usize,
    /// Final ‖b − L x‖₂ over the solve's scale (0 when b = 0).
    pub relative_residual: f64,
    pub converged: bool,
}

/// The preconditioner of the conjugate gradients.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preconditioner {
    /// One symmetric V-cycle of the aggregation multigrid (the default).
    Multigrid,
    /// The inverse diagonal (for comparison in benchmarks and tests).
    Jacobi,
}

/// Multigrid-preconditioned conjugate-gradient solver for a [`Poisson5`] operator whose
/// sparsity (grid and periodicity) is fixed and whose coefficients change every step.
#[derive(Debug, Clone)]
pub struct PoissonSolver {
    levels: Vec<Level>,
    coarse_factor: Vec<f64>,
    singular: bool,
    pub tolerance: f64,
    pub max_iterations: usize,
    pub preconditioner: Preconditioner,
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
}

const COARSEST_CELLS: usize = 64;

impl PoissonSolver {
    /// A solver for `nx × ny` cells; call [`PoissonSolver::set_operator`] before solving.
    pub fn new(nx: usize, ny: usize, tolerance: f64, max_iterations: usize) -> Self {
        let mut levels = Vec::new();
        let (mut n1, mut n2) = (nx, ny);
        loop {
            let op = Poisson5::zeros(n1, n2);
            let n = op.n();
            let coarsest = n <= COARSEST_CELLS || n1 < 4 || n2 < 4;
            let (to_coarse_x, to_coarse_y) = if coarsest {
                (Vec::new(), Vec::new())
            } else {
                (aggregate_axis(n1).1, aggregate_axis(n2).1)
            };
            // Each coarse column (row) takes a run of consecutive fine ones.
            let runs = |m: &[usize]| {
                let mut start = vec![0; m.last().map_or(0, |&c| c + 2)];
                for (k, &c) in m.iter().enumerate() {
                    start[c + 1] = k + 1;
                }
                start
            };
            let (cols, rows) = (runs(&to_coarse_x), runs(&to_coarse_y));
            levels.push(Level {
                op,
                to_coarse_x,
                to_coarse_y,
                cols,
                rows,
                x: vec![0.0; n],
                b: vec![0.0; n],
                r: vec![0.0; n],
                scratch: vec![0.0; n1],
            });
            if coarsest {
                break;
            }
            n1 /= 2;
            n2 /= 2;
        }
        let n = nx * ny;
        PoissonSolver {
            levels,
            coarse_factor: Vec::new(),
            singular: true,
            tolerance,
            max_iterations,
            preconditioner: Preconditioner::Multigrid,
            r: vec![0.0; n],
            z: vec![0.0; n],
            p: vec![0.0; n],
            q: vec![0.0; n],
        }
    }

    /// The finest operator, to be filled by the caller before [`Self::set_operator`].
    pub fn operator_mut(&mut self) -> &mut Poisson5 {
        &mut self.levels[0].op
    }

    pub fn operator(&self) -> &Poisson5 {
        &self.levels[0].op
    }

    /// Builds the coarse levels and the coarsest factorisation from the finest operator.
    pub fn set_operator(&mut self) {
        self.singular = self.levels[0].op.is_singular();
        self.levels[0].op.update_diagonal();
        for l in 1..self.levels.len() {
            let (fine, coarse) = self.levels.split_at_mut(l);
            let c = &mut coarse[0].op;
            fine[l - 1].coarse_operator(c);
            c.update_diagonal();
        }
        self.factor_coarsest();
    }

    fn factor_coarsest(&mut self) {
        let level = self.levels.last_mut().unwrap();
        let op = &level.op;
        let n = op.n();
        // The factor and the unit vector and column are reused from one step to the next.
        let mut a = std::mem::take(&mut self.coarse_factor);
        a.clear();
        a.resize(n * n, 0.0);
        let (e, col) = (&mut level.x, &mut level.r);
        for k in 0..n {
            e.iter_mut().for_each(|v| *v = 0.0);
            e[k] = 1.0;
            op.apply(e, col);
            for i in 0..n {
                a[i + n * k] = col[i];
            }
        }
        if self.singular {
            // Regularise the null space: A + s 11ᵀ/n is SPD and, for b ⟂ 1, its solution
            // is the zero-mean solution of A x = b.
            let s = (0..n).map(|i| a[i + n * i]).sum::<f64>() / n as f64;
            a.iter_mut().for_each(|v| *v += s / n as f64);
        }
        // Dense Cholesky, lower triangle in place.
        for k in 0..n {
            let mut dkk = a[k + n * k];
            for m in 0..k {
                dkk -= a[k + n * m] * a[k + n * m];
            }
            let lkk = dkk.max(f64::MIN_POSITIVE).sqrt();
            a[k + n * k] = lkk;
            for i in k + 1..n {
                let mut v = a[i + n * k];
                for m in 0..k {
                    v -= a[i + n * m] * a[k + n * m];
                }
                a[i + n * k] = v / lkk;
            }
        }
        self.coarse_factor = a;
    }

    fn solve_coarsest(&mut self) {
        let level = self.levels.last_mut().unwrap();
        let n = level.op.n();
        let l = &self.coarse_factor;
        let x = &mut level.x;
        x.copy_from_slice(&level.b);
        if self.singular {
            let mean = sum(x) / n as f64;
            x.iter_mut().for_each(|v| *v -= mean);
        }
        for i in 0..n {
            let mut v = x[i];
            for m in 0..i {
                v -= l[i + n * m] * x[m];
            }
            x[i] = v / l[i + n * i];
        }
        for i in (0..n).rev() {
            let mut v = x[i];
            for m in i + 1..n {
                v -= l[m + n * i] * x[m];
            }
            x[i] = v / l[i + n * i];
        }
    }

    /// One V-cycle on level `l` for `levels[l].b`, result in `levels[l].x`.
    fn vcycle(&mut self, l: usize) {
        if l + 1 == self.levels.len() {
            self.solve_coarsest();
            return;
        }
        {
            let lev = &mut self.levels[l];
            lev.x.iter_mut().for_each(|v| *v = 0.0);
            lev.op.sweep_forward(&mut lev.x, &lev.b, &mut lev.scratch);
            lev.op.sweep_forward(&mut lev.x, &lev.b, &mut lev.scratch);
            lev.op.apply(&lev.x, &mut lev.r);
            for (r, b) in lev.r.iter_mut().zip(&lev.b) {
                *r = b - *r;
            }
        }
        {
            let (fine, coarse) = self.levels.split_at_mut(l + 1);
            let (f, c) = (&fine[l], &mut coarse[0]);
            f.restrict(&mut c.b, c.op.nx);
        }
        self.vcycle(l + 1);
        {
            let (fine, coarse) = self.levels.split_at_mut(l + 1);
            let (f, c) = (&mut fine[l], &coarse[0]);
            f.prolong_add(&c.x, c.op.nx);
            f.op.sweep_backward(&mut f.x, &f.b, &mut f.scratch);
            f.op.sweep_backward(&mut f.x, &f.b, &mut f.scratch);
        }
    }

    /// z = M⁻¹ r.
    fn precondition(&mut self) {
        if self.preconditioner == Preconditioner::Jacobi {
            let inv = &self.levels[0].op.inv_diag;
            for k in 0..self.z.len() {
                self.z[k] = self.r[k] * inv[k];
            }
            if self.singular {
                remove_mean(&mut self.z);
            }
            return;
        }
        // The V-cycle reads r as the finest level's b and leaves it as it was, and
        // overwrites the finest level's x before it reads it: r and z are swapped in
        // and out rather than copied (two copies of a fine field an iteration, on the
        // step's serial stretch).
        let fine = &mut self.levels[0];
        std::mem::swap(&mut fine.b, &mut self.r);
        self.vcycle(0);
        let fine = &mut self.levels[0];
        std::mem::swap(&mut fine.b, &mut self.r);
        std::mem::swap(&mut fine.x, &mut self.z);
        if self.singular {
            remove_mean(&mut self.z);
        }
    }

    /// Solves L x = b with x as the initial guess; b is projected onto zero mean when
    /// the operator is singular. Converged when ‖b − L x‖₂ ≤ tolerance · scale, where
    /// `scale` is the caller's magnitude of the terms that make up b (for the pressure
    /// equation, the norm of the face fluxes whose divergence b is); `None` means ‖b‖₂.
    pub fn solve(&mut self, b: &mut [f64], x: &mut [f64], scale: Option<f64>) -> SolveStats {
        let mut g = 0.0;
        self.solve_bordered(b, x, None, &mut g, scale)
    }

    /// Solves the bordered system
    ///
    /// ```text
    /// [ L    −c ] [x]   [b]
    /// [ −cᵀ   σ ] [g] = [t]
    /// ```
    ///
    /// with `border = (c, σ, t)` (symmetric; positive definite when its Schur
    /// complement σ − cᵀL⁻¹c is positive), or L x = b without one. This is how a
    /// scalar constraint on x (the superficial velocity, with g the mean pressure
    /// gradient) is solved together with the pressure in one CG. The preconditioner is
    /// block diagonal: the V-cycle for x, 1/σ for g. With a border the convergence test
    /// includes the constraint row, weighted by ‖c‖/σ (what its residual does to the
    /// x rows once g is corrected). When L is singular, c must have zero mean.
    pub fn solve_bordered(
        &mut self,
        b: &mut [f64],
        x: &mut [f64],
        border: Option<(&[f64], f64, f64)>,
        g: &mut f64,
        scale: Option<f64>,
    ) -> SolveStats {
        if self.singular {
            remove_mean(b);
            remove_mean(x);
        }
        let (c, sigma, t) = border.unwrap_or((&[], 1.0, 0.0));
        let bordered = border.is_some();
        let cnorm = if bordered { dot(c, c).sqrt() } else { 0.0 };
        let weight = cnorm / sigma;
        let bnorm = scale.unwrap_or_else(|| (dot(b, b) + (t * weight).powi(2)).sqrt());
        let rhs_zero = dot(b, b) == 0.0 && t == 0.0;
        if bnorm == 0.0 || rhs_zero {
            // Nothing to solve: x = 0 (and g = 0) is the solution.
            x.iter_mut().for_each(|v| *v = 0.0);
            *g = 0.0;
            return SolveStats {
                iterations: 0,
                relative_residual: 0.0,
                converged: true,
            };
        }
        if !bordered {
            *g = 0.0;
        }
        // Residual r = rhs − A [x; g].
        let mut r = std::mem::take(&mut self.r);
        self.levels[0].op.apply(x, &mut r);
        for k in 0..r.len() {
            r[k] = b[k] - r[k] + if bordered { c[k] * *g } else { 0.0 };
        }
        self.r = r;
        let mut rg = if bordered {
            t + dot(c, x) - sigma * *g
        } else {
            0.0
        };
        let norm = |r: &[f64], rg: f64| (dot(r, r) + (rg * weight).powi(2)).sqrt();
        let mut rel = norm(&self.r, rg) / bnorm;
        if rel <= self.tolerance || bnorm == 0.0 {
            return SolveStats {
                iterations: 0,
                relative_residual: rel,
                converged: true,
            };
        }
        self.precondition();
        let mut zg = rg / sigma;
        self.p.copy_from_slice(&self.z);
        let mut pg = zg;
        let mut rz = dot(&self.r, &self.z) + rg * zg;
        for it in 1..=self.max_iterations {
            self.levels[0].op.apply(&self.p, &mut self.q);
            let mut qg = 0.0;
            if bordered {
                for k in 0..self.q.len() {
                    self.q[k] -= c[k] * pg;
                }
                qg = -dot(c, &self.p) + sigma * pg;
            }
            let pq = dot(&self.p, &self.q) + pg * qg;
            if !(pq > 0.0 && pq.is_finite()) {
                // Breakdown: the residual is at round-off level of the operator.
                return SolveStats {
                    iterations: it,
                    relative_residual: rel,
                    converged: rel <= self.tolerance,
                };
            }
            let alpha = rz / pq;
            for k in 0..x.len() {
                x[k] += alpha * self.p[k];
                self.r[k] -= alpha * self.q[k];
            }
            *g += alpha * pg;
            rg -= alpha * qg;
            rel = norm(&self.r, rg) / bnorm;
            if rel <= self.tolerance {
                return SolveStats {
                    iterations: it,
                    relative_residual: rel,
                    converged: true,
                };
            }
            self.precondition();
            zg = rg / sigma;
            let rz_new = dot(&self.r, &self.z) + rg * zg;
            let beta = rz_new / rz;
            rz = rz_new;
            for k in 0..x.len() {
                self.p[k] = self.z[k] + beta * self.p[k];
            }
            pg = zg + beta * pg;
        }
        SolveStats {
            iterations: self.max_iterations,
            relative_residual: rel,
            converged: false,
        }
    }
}

/// Lanes of the reductions: independent partial sums, so that the additions do not
/// wait on each other (a single running sum is one add latency per element) and
/// vectorise. The order is fixed by the length alone, so the result is reproducible.
const LANES: usize = 8;

/// Σ a_k b_k, summed in [`LANES`] interleaved partial sums, then pairwise.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; LANES];
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..LANES {
            acc[l] += x[l] * y[l];
        }
    }
    for (l, (x, y)) in ra.iter().zip(rb).enumerate() {
        acc[l] += x * y;
    }
    fold_lanes(acc)
}

/// M sums Σ_k f(k)[m] over k in 0..n, each summed exactly as [`dot`] sums its
/// products (element k into lane k mod [`LANES`], in increasing k, then the same
/// pairwise fold): a loop that writes a vector and sums products of it in the same
/// pass gives the bits of the two passes it replaces.
#[inline(always)]
pub(crate) fn lane_sums<const M: usize>(
    n: usize,
    mut f: impl FnMut(usize) -> [f64; M],
) -> [f64; M] {
    let mut acc = [[0.0; LANES]; M];
    let full = n - n % LANES;
    for c in (0..full).step_by(LANES) {
        for l in 0..LANES {
            let v = f(c + l);
            for m in 0..M {
                acc[m][l] += v[m];
            }
        }
    }
    for k in full..n {
        let v = f(k);
        for m in 0..M {
            acc[m][k - full] += v[m];
        }
    }
    acc.map(fold_lanes)
}

/// Σ v_k, as [`dot`] sums.
pub(crate) fn sum(v: &[f64]) -> f64 {
    let mut acc = [0.0; LANES];
    let c = v.chunks_exact(LANES);
    let r = c.remainder();
    for x in c {
        for l in 0..LANES {
            acc[l] += x[l];
        }
    }
    for (l, x) in r.iter().enumerate() {
        acc[l] += x;
    }
    fold_lanes(acc)
}

#[inline(always)]
fn fold_lanes(a: [f64; LANES]) -> f64 {
    ((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]))
}

fn remove_mean(v: &mut [f64]) {
    let mean = sum(v) / v.len() as f64;
    v.iter_mut().for_each(|x| *x -= mean);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A variable-coefficient operator with a 10:1 contrast, like the gas pressure
    /// equation in a cluster.
    fn fill(op: &mut Poisson5, px: bool, py: bool, dirichlet_top: bool) {
        let (nx, ny) = (op.nx, op.ny);
        for j in 0..ny {
            for i in 0..=nx {
                let c = 1.0 + 9.0 * (((i * 7 + j * 3) % 11) as f64 / 10.0);
                op.cx[i + (nx + 1) * j] = if !px && (i == 0 || i == nx) { 0.0 } else { c };
            }
        }
        if px {
            for j in 0..ny {
                op.cx[nx + (nx + 1) * j] = op.cx[(nx + 1) * j];
            }
        }
        for j in 0..=ny {
            for i in 0..nx {
                let c = 1.0 + 9.0 * (((i * 5 + j * 2) % 13) as f64 / 12.0);
                op.cy[i + nx * j] = if !py && (j == 0 || j == ny) { 0.0 } else { c };
            }
        }
        if py {
            for i in 0..nx {
                op.cy[i + nx * ny] = op.cy[i];
            }
        }
        if dirichlet_top {
            for i in 0..nx {
                op.d[i + nx * (ny - 1)] = 2.0;
            }
        }
    }

    fn check(nx: usize, ny: usize, px: bool, py: bool, dirichlet: bool) -> SolveStats {
        let mut s = PoissonSolver::new(nx, ny, 1e-10, 200);
        fill(s.operator_mut(), px, py, dirichlet);
        s.set_operator();
        let n = nx * ny;
        let mut b: Vec<f64> = (0..n)
            .map(|k| ((k * 37 % 101) as f64 - 50.0) / 50.0)
            .collect();
        let mut x = vec![0.0; n];
        let stats = s.solve(&mut b, &mut x, None);
        // Independent check of the residual with the operator itself.
        let mut lx = vec![0.0; n];
        s.operator().apply(&x, &mut lx);
        let res: f64 = lx
            .iter()
            .zip(&b)
            .map(|(a, c)| (a - c) * (a - c))
            .sum::<f64>()
            .sqrt();
        let bn = dot(&b, &b).sqrt();
        assert!(stats.converged, "{stats:?}");
        assert!(
            res / bn < 2e-10,
            "true residual {} vs reported {}",
            res / bn,
            stats.relative_residual
        );
        stats
    }

    #[test]
    fn periodic_odd_grid_converges_in_few_iterations() {
        // The 67 × 133 grid of the periodic riser: odd in both directions.
        let stats = check(67, 133, true, true, false);
        assert!(stats.iterations <= 30, "{stats:?}");
    }

    #[test]
    fn walls_and_dirichlet_outlet() {
        let stats = check(40, 80, false, false, true);
        assert!(stats.iterations <= 30, "{stats:?}");
        check(33, 20, true, false, false);
        check(16, 16, false, true, true);
    }

    #[test]
    fn bordered_system_matches_two_solves() {
        // The bordered solve gives the same (x, g) as the Schur-complement route with
        // two separate solves: x = x0 + g x1, L x0 = b, L x1 = c,
        // g = (t + cᵀx0) / (σ − cᵀx1).
        let (nx, ny) = (24, 40);
        let mut s = PoissonSolver::new(nx, ny, 1e-12, 300);
        fill(s.operator_mut(), true, true, false);
        s.set_operator();
        let n = nx * ny;
        let mut c: Vec<f64> = (0..n)
            .map(|k| ((k * 13 % 29) as f64 - 14.0) / 7.0)
            .collect();
        remove_mean(&mut c);
        let b0: Vec<f64> = (0..n)
            .map(|k| ((k * 37 % 101) as f64 - 50.0) / 50.0)
            .collect();
        let (sigma, t) = (4.0 * dot(&c, &c), 3.0);
        let (mut x0, mut x1) = (vec![0.0; n], vec![0.0; n]);
        let mut b = b0.clone();
        s.solve(&mut b, &mut x0, None);
        let mut cc = c.clone();
        s.solve(&mut cc, &mut x1, None);
        let g_ref = (t + dot(&c, &x0)) / (sigma - dot(&c, &x1));
        let mut x = vec![0.0; n];
        let mut g = 0.0;
        let mut b = b0.clone();
        let stats = s.solve_bordered(&mut b, &mut x, Some((&c, sigma, t)), &mut g, None);
        assert!(stats.converged, "{stats:?}");
        assert!((g - g_ref).abs() < 1e-9 * g_ref.abs(), "{g} vs {g_ref}");
        let err = (0..n).fold(0.0f64, |m, k| m.max((x[k] - x0[k] - g_ref * x1[k]).abs()));
        let xmax = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(err < 1e-9 * xmax, "{err}");
    }

    #[test]
    fn constant_coefficient_periodic_mode_is_exact() {
        // L φ for φ = cos(2π i/n) with unit coefficients has eigenvalue 2 − 2cos(2π/n).
        let (nx, ny) = (32, 24);
        let mut s = PoissonSolver::new(nx, ny, 1e-12, 100);
        {
            let op = s.operator_mut();
            op.cx.iter_mut().for_each(|v| *v = 1.0);
            op.cy.iter_mut().for_each(|v| *v = 1.0);
        }
        s.set_operator();
        let k = 2.0 * std::f64::consts::PI / nx as f64;
        let lambda = 2.0 - 2.0 * k.cos();
        let exact: Vec<f64> = (0..nx * ny).map(|p| ((p % nx) as f64 * k).cos()).collect();
        let mut b: Vec<f64> = exact.iter().map(|v| lambda * v).collect();
        let mut x = vec![0.0; nx * ny];
        s.solve(&mut b, &mut x, None);
        let err = x
            .iter()
            .zip(&exact)
            .fold(0.0f64, |m, (a, e)| m.max((a - e).abs()));
        assert!(err < 1e-9, "max error {err}");
    }

    /// CG needs a symmetric preconditioner: ⟨M⁻¹r₁, r₂⟩ = ⟨r₁, M⁻¹r₂⟩ for the V-cycle
    /// (forward sweeps before the coarse correction, backward after), also on odd
    /// periodic grids and with walls and a Dirichlet side (to round-off: 1e-12
    /// relative); and positive.
    #[test]
    fn vcycle_is_symmetric_and_positive() {
        for (nx, ny, px, py, dirichlet) in [
            (67, 133, true, true, false),
            (40, 80, false, false, true),
            (33, 21, true, false, false),
            (9, 8, false, true, true),
        ] {
            let mut s = PoissonSolver::new(nx, ny, 1e-10, 200);
            fill(s.operator_mut(), px, py, dirichlet);
            s.set_operator();
            let n = nx * ny;
            let mut r1: Vec<f64> = (0..n).map(|k| ((k * 37 % 101) as f64).sin()).collect();
            let mut r2: Vec<f64> = (0..n).map(|k| ((k * 17 % 29) as f64).cos()).collect();
            if s.singular {
                remove_mean(&mut r1);
                remove_mean(&mut r2);
            }
            let mut m = |r: &[f64]| {
                s.r.copy_from_slice(r);
                s.precondition();
                s.z.clone()
            };
            let (z1, z2) = (m(&r1), m(&r2));
            let (a, b) = (dot(&z1, &r2), dot(&r1, &z2));
            assert!(
                (a - b).abs() < 1e-12 * a.abs().max(b.abs()),
                "{nx}×{ny}: {a} vs {b}"
            );
            assert!(dot(&z1, &r1) > 0.0);
        }
    }

    /// The coarse operator as a pass over the fine cells adding each one's terms into
    /// its coarse cell and faces: the reference of `Level::coarse_operator`.
    fn coarse_operator_by_fine_cells(f: &Level, c: &mut Poisson5) {
        let to_coarse = to_coarse(f, c.nx);
        c.cx.iter_mut().for_each(|v| *v = 0.0);
        c.cy.iter_mut().for_each(|v| *v = 0.0);
        c.d.iter_mut().for_each(|v| *v = 0.0);
        let (fnx, fny) = (f.op.nx, f.op.ny);
        let (cnx, cny) = (c.nx, c.ny);
        for j in 0..fny {
            for i in 0..fnx {
                let p = i + fnx * j;
                let cp = to_coarse[p];
                let (ci, cj) = (f.to_coarse_x[i], f.to_coarse_y[j]);
                debug_assert_eq!(cp, ci + cnx * cj);
                c.d[cp] += 0.5 * f.op.d[p];
                // West face of the fine cell is a coarse face if the west neighbour
                // belongs to another aggregate (or is across the periodic seam).
                let im = if i == 0 { fnx - 1 } else { i - 1 };
                if to_coarse[im + fnx * j] != cp || fnx == 1 {
                    c.cx[ci + (cnx + 1) * cj] += 0.5 * f.op.cx[i + (fnx + 1) * j];
                }
                let jm = if j == 0 { fny - 1 } else { j - 1 };
                if to_coarse[i + fnx * jm] != cp {
                    c.cy[ci + cnx * cj] += 0.5 * f.op.cy[i + fnx * j];
                }
                if i + 1 == fnx {
                    c.cx[cnx + (cnx + 1) * cj] += 0.5 * f.op.cx[fnx + (fnx + 1) * j];
                }
                if j + 1 == fny {
                    c.cy[ci + cnx * cny] += 0.5 * f.op.cy[i + fnx * fny];
                }
            }
        }
    }

    /// The coarse cell of each fine cell of level `f` (for the passes over the fine
    /// cells).
    fn to_coarse(f: &Level, cnx: usize) -> Vec<usize> {
        let (mx, my) = (&f.to_coarse_x, &f.to_coarse_y);
        (0..my.len())
            .flat_map(|j| mx.iter().map(move |&ci| ci + cnx * my[j]))
            .collect()
    }

    /// The coarse operators gathered per coarse entry are the pass over the fine cells
    /// bit for bit, on every level of grids odd and even in either direction, with
    /// coefficients of very different sizes (so that the order of the additions shows
    /// in the last bits) and a diagonal term in some cells.
    #[test]
    fn coarse_operators_are_the_pass_over_fine_cells() {
        let mut checked = 0;
        for (nx, ny) in [(67, 133), (16, 10), (9, 15), (8, 8)] {
            let mut s = PoissonSolver::new(nx, ny, 1e-10, 10);
            {
                let op = &mut s.levels[0].op;
                let size = |k: usize| (1.0 + (k % 13) as f64) * 10f64.powi((k % 5) as i32 - 2);
                for (k, v) in op.cx.iter_mut().enumerate() {
                    *v = size(k * 7);
                }
                for (k, v) in op.cy.iter_mut().enumerate() {
                    *v = size(k * 11 + 3);
                }
                for (k, v) in op.d.iter_mut().enumerate() {
                    *v = if k % 9 == 0 { size(k) } else { 0.0 };
                }
            }
            for l in 0..s.levels.len() - 1 {
                let (fine, coarse) = s.levels.split_at_mut(l + 1);
                let (f, c) = (&fine[l], &mut coarse[0].op);
                let mut expected = c.clone();
                coarse_operator_by_fine_cells(f, &mut expected);
                f.coarse_operator(c);
                for (got, want) in [
                    (&c.cx, &expected.cx),
                    (&c.cy, &expected.cy),
                    (&c.d, &expected.d),
                ] {
                    for (a, e) in got.iter().zip(want) {
                        assert_eq!(a.to_bits(), e.to_bits(), "{nx}×{ny} level {l}");
                    }
                }
                checked += c.n();
            }
        }
        assert!(checked > 2_000);
    }

    /// The restriction by aggregates is a pass over the fine cells adding each residual
    /// into its coarse cell, bit for bit, and the prolongation adds each fine cell its
    /// coarse cell's value: on every level of grids odd and even in either direction
    /// (aggregates of two and three), with residuals of either sign and very different
    /// sizes, so that the order of the additions shows in the last bits.
    #[test]
    fn restriction_and_prolongation_are_the_passes_over_fine_cells() {
        let mut checked = 0;
        for (nx, ny) in [(67, 133), (16, 10), (9, 15), (8, 8)] {
            let mut s = PoissonSolver::new(nx, ny, 1e-10, 10);
            for l in 0..s.levels.len() - 1 {
                let (fine, coarse) = s.levels.split_at_mut(l + 1);
                let (f, c) = (&mut fine[l], &mut coarse[0]);
                let n = f.r.len();
                for (k, r) in f.r.iter_mut().enumerate() {
                    *r = (((k * 37) % 11) as f64 - 5.3) * 10f64.powi((k % 7) as i32 - 3);
                }
                let mut expected = vec![0.0; c.b.len()];
                let to_coarse = to_coarse(f, c.op.nx);
                for (p, &cp) in to_coarse.iter().enumerate() {
                    expected[cp] += f.r[p];
                }
                f.restrict(&mut c.b, c.op.nx);
                for (a, e) in c.b.iter().zip(&expected) {
                    assert_eq!(a.to_bits(), e.to_bits(), "{nx}×{ny} level {l}");
                }
                for (k, v) in c.x.iter_mut().enumerate() {
                    *v = (k as f64).sin();
                }
                let before: Vec<f64> = (0..n).map(|k| (k as f64 * 0.37).cos()).collect();
                f.x.copy_from_slice(&before);
                f.prolong_add(&c.x, c.op.nx);
                for p in 0..n {
                    let e = before[p] + c.x[to_coarse[p]];
                    assert_eq!(
                        f.x[p].to_bits(),
                        e.to_bits(),
                        "{nx}×{ny} level {l} cell {p}"
                    );
                }
                checked += n;
            }
        }
        assert!(checked > 10_000);
    }

    /// The sweeps two rows at a time give the same bits as row by row, forward and
    /// backward, on even and odd row counts, periodic, wall and Dirichlet grids (the
    /// smallest, three rows, has the rows below and above the pair equal).
    #[test]
    fn paired_sweeps_are_the_row_sweeps() {
        for (nx, ny, px, py, dirichlet) in [
            (67, 133, true, true, false),
            (8, 7, false, false, false),
            (5, 3, true, true, false),
            (6, 4, true, false, true),
            (33, 66, false, true, false),
        ] {
            let mut op = Poisson5::zeros(nx, ny);
            fill(&mut op, px, py, dirichlet);
            op.update_diagonal();
            let n = nx * ny;
            let b: Vec<f64> = (0..n)
                .map(|k| ((k * 37 % 101) as f64 - 50.0) / 50.0)
                .collect();
            let x0: Vec<f64> = (0..n)
                .map(|k| ((k * 13 % 29) as f64 - 14.0) / 7.0)
                .collect();
            for forward in [true, false] {
                let (mut x1, mut x2) = (x0.clone(), x0.clone());
                let mut s = vec![0.0; nx];
                for _ in 0..2 {
                    if forward {
                        op.sweep_forward(&mut x1, &b, &mut s);
                    } else {
                        op.sweep_backward(&mut x1, &b, &mut s);
                    }
                    op.sweep_rows(&mut x2, &b, &mut s, forward);
                }
                assert!(x1 != x0, "{nx} × {ny}: the sweep changed nothing");
                let same = x1.iter().zip(&x2).all(|(a, c)| a.to_bits() == c.to_bits());
                assert!(same, "{nx} × {ny}, forward = {forward}");
            }
        }
    }

    /// The lane sums against a plain running sum: equal for small integers (every
    /// partial sum exact in f64) at every length 0..40 (all remainders), and within
    /// 1e-14 relative for 9,000 squares (each order's rounding error ≲ n ε/2 ≈ 1e-12 in
    /// the worst case, ~√n ε ≈ 2e-14 typically; here both orders are far closer).
    #[test]
    fn lane_sums_are_the_sums() {
        for n in 0..40usize {
            let a: Vec<f64> = (0..n).map(|k| (k * 7 % 11) as f64 - 5.0).collect();
            let b: Vec<f64> = (0..n).map(|k| (k * 3 % 5) as f64).collect();
            let plain: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert_eq!(dot(&a, &b), plain, "n = {n}");
            assert_eq!(sum(&a), a.iter().sum::<f64>(), "n = {n}");
        }
        // The fused sums are the separate ones, bit for bit.
        for n in [0usize, 3, 8, 13, 8911] {
            let a: Vec<f64> = (0..n).map(|k| ((k as f64) * 0.37).sin()).collect();
            let b: Vec<f64> = (0..n).map(|k| ((k as f64) * 0.11).cos()).collect();
            let [ab, aa] = lane_sums(n, |k| [a[k] * b[k], a[k] * a[k]]);
            assert_eq!(ab.to_bits(), dot(&a, &b).to_bits(), "n = {n}");
            assert_eq!(aa.to_bits(), dot(&a, &a).to_bits(), "n = {n}");
        }
        let a: Vec<f64> = (0..9000).map(|k| ((k as f64) * 0.37).sin()).collect();
        let exact: f64 = a.iter().map(|&v| v * v).sum();
        assert!((dot(&a, &a) - exact).abs() < 1e-14 * exact);
    }
}
