//! A general 5-point linear system `a_P x_P − Σ_nb a_nb x_nb = b` on an arbitrary
//! numbering (the staggered velocity components), solved by BiCGSTAB (van der Vorst
//! 1992) preconditioned on the right with symmetric Gauss–Seidel (Saad, *Iterative
//! Methods for Sparse Linear Systems*, 2nd ed., §10.2). The momentum predictor is not
//! symmetric (upwind convection); its mass, drag and upwind convection make it
//! diagonally dominant, so a few iterations suffice.

use super::poisson::{SolveStats, dot, lane_sums};

/// Neighbour order in [`Stencil5`].
pub const W: usize = 0;
pub const E: usize = 1;
pub const S: usize = 2;
pub const N: usize = 3;

#[derive(Debug, Clone)]
pub struct Stencil5 {
    pub ap: Vec<f64>,
    /// Neighbour coefficients, entered with a minus sign (`a_P x_P − a_nb x_nb`).
    pub anb: [Vec<f64>; 4],
    /// Neighbour indices; a missing neighbour has coefficient 0 (any index).
    pub nb: [Vec<u32>; 4],
    pub b: Vec<f64>,
    /// The row structure found by [`Stencil5::find_rows`], if any.
    rows: Option<RowStructure>,
}

/// Unknowns numbered as rows of `len` (p = a + len r) whose inner unknowns
/// (0 < a < len − 1) have their W and E neighbours at p ∓ 1 and their S and N
/// neighbours at the same a in rows `south[r]` and `north[r]`: `regular[r]` when every
/// inner unknown of row r is so (a neighbour with a zero coefficient may be anywhere).
/// [`Stencil5::apply`] then reads those neighbours without the index arrays.
#[derive(Debug, Clone, Default)]
struct RowStructure {
    len: usize,
    south: Vec<usize>,
    north: Vec<usize>,
    regular: Vec<bool>,
}

impl Stencil5 {
    pub fn new(n: usize) -> Self {
        Stencil5 {
            ap: vec![0.0; n],
            anb: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            nb: [vec![0; n], vec![0; n], vec![0; n], vec![0; n]],
            b: vec![0.0; n],
            rows: None,
        }
    }

    pub fn n(&self) -> usize {
        self.ap.len()
    }

    /// Looks for the row structure (`RowStructure`) with rows of `len` unknowns
    /// (call after the coefficients and indices are set; `apply` gives the same bits
    /// either way, as long as x is finite).
    pub fn find_rows(&mut self, len: usize) {
        let n = self.n();
        let mut rs = self.rows.take().unwrap_or_default();
        if len < 3 || !n.is_multiple_of(len) {
            return;
        }
        let nrows = n / len;
        rs.len = len;
        for v in [&mut rs.south, &mut rs.north] {
            v.clear();
            v.resize(nrows, 0);
        }
        rs.regular.clear();
        rs.regular.resize(nrows, true);
        for r in 0..nrows {
            for (d, side) in [(S, &mut rs.south), (N, &mut rs.north)] {
                // The row of the first inner unknown with a coupling; r if none.
                side[r] = (1..len - 1)
                    .map(|a| a + len * r)
                    .find(|&p| self.anb[d][p] != 0.0)
                    .map_or(r, |p| self.nb[d][p] as usize / len);
            }
            // Every inner unknown tested, without stopping at the first that fails (a
            // loop the compiler runs vector-wide; the same answer).
            let (base, south, north) = (len * r, len * rs.south[r], len * rs.north[r]);
            let inner = base + 1..base + len - 1;
            let (aw, ae, as_, an) = (
                &self.anb[W][inner.clone()],
                &self.anb[E][inner.clone()],
                &self.anb[S][inner.clone()],
                &self.anb[N][inner.clone()],
            );
            let (nw, ne, ns, nn) = (
                &self.nb[W][inner.clone()],
                &self.nb[E][inner.clone()],
                &self.nb[S][inner.clone()],
                &self.nb[N][inner.clone()],
            );
            let mut regular = true;
            for k in 0..len - 2 {
                let (p, a) = (base + 1 + k, 1 + k);
                let at = |c: f64, i: u32, q: usize| c == 0.0 || i as usize == q;
                regular &= at(aw[k], nw[k], p - 1)
                    & at(ae[k], ne[k], p + 1)
                    & at(as_[k], ns[k], a + south)
                    & at(an[k], nn[k], a + north);
            }
            rs.regular[r] = regular;
        }
        self.rows = Some(rs);
    }

    /// (A x)_p from the index arrays.
    #[inline(always)]
    fn row_indexed(&self, x: &[f64], p: usize) -> f64 {
        let mut v = self.ap[p] * x[p];
        for d in 0..4 {
            v -= self.anb[d][p] * x[self.nb[d][p] as usize];
        }
        v
    }

    /// y = A x.
    pub fn apply(&self, x: &[f64], y: &mut [f64]) {
        let Some(rs) = &self.rows else {
            for p in 0..self.n() {
                y[p] = self.row_indexed(x, p);
            }
            return;
        };
        let len = rs.len;
        for r in 0..rs.regular.len() {
            let base = len * r;
            if !rs.regular[r] {
                for p in base..base + len {
                    y[p] = self.row_indexed(x, p);
                }
                continue;
            }
            let (xs, xn) = (
                &x[len * rs.south[r]..len * (rs.south[r] + 1)],
                &x[len * rs.north[r]..len * (rs.north[r] + 1)],
            );
            let row = base..base + len;
            let (ap, aw, ae, asouth, anorth) = (
                &self.ap[row.clone()],
                &self.anb[W][row.clone()],
                &self.anb[E][row.clone()],
                &self.anb[S][row.clone()],
                &self.anb[N][row.clone()],
            );
            let (xr, yr) = (&x[row.clone()], &mut y[row]);
            yr[0] = self.row_indexed(x, base);
            for a in 1..len - 1 {
                // The same products and order as `row_indexed`.
                let mut v = ap[a] * xr[a];
                v -= aw[a] * xr[a - 1];
                v -= ae[a] * xr[a + 1];
                v -= asouth[a] * xs[a];
                v -= anorth[a] * xn[a];
                yr[a] = v;
            }
            yr[len - 1] = self.row_indexed(x, base + len - 1);
        }
    }
}

impl Stencil5 {
    /// z = M⁻¹ r for the symmetric Gauss–Seidel splitting M = (D − L) D⁻¹ (D − U) of
    /// A = D − L − U, L (U) the couplings to unknowns of lower (higher) index: a
    /// forward sweep w = (D − L)⁻¹ r in the numbering's order, then a backward one,
    /// z = (D − U)⁻¹ D w, in reverse. `inv` is 1/a_P per unknown.
    ///
    /// For the momentum predictor this is nearly its inverse: the implicit upwind
    /// convection at a CFL number near one couples each face mostly to its upstream
    /// neighbours, which one of the two sweeps takes in order: in the riser's developed
    /// flow BiCGSTAB takes about 2 iterations a component with it, 9 with the inverse
    /// diagonal.
    ///
    /// Rows found regular by [`Stencil5::find_rows`] are swept as the pressure
    /// smoother's rows are (`Poisson5::relax_row`): what comes from the rows below and
    /// above first, over the whole row (vectorisable), then the recurrence along the
    /// row, one multiply and one add a cell; their ends, irregular rows and a
    /// numbering without rows go unknown by unknown ([`Self::sgs_forward_at`],
    /// [`Self::sgs_backward_at`]), with the same arithmetic, so the same bits either
    /// way (as long as r is finite).
    pub fn symmetric_gauss_seidel(&self, r: &[f64], z: &mut [f64], inv: &[f64]) {
        let n = self.n();
        let (r, z, inv) = (&r[..n], &mut z[..n], &inv[..n]);
        let Some(rs) = &self.rows else {
            (0..n).for_each(|p| z[p] = self.sgs_forward_at(r, z, inv, p));
            (0..n)
                .rev()
                .for_each(|p| z[p] = self.sgs_backward_at(z, inv, p));
            return;
        };
        let len = rs.len;
        for row in 0..rs.regular.len() {
            let base = len * row;
            if !rs.regular[row] {
                (base..base + len).for_each(|p| z[p] = self.sgs_forward_at(r, z, inv, p));
                continue;
            }
            let (south, north) = (rs.south[row], rs.north[row]);
            z[base] = self.sgs_forward_at(r, z, inv, base);
            let inner = base + 1..base + len - 1;
            // The rows below and above that come earlier in the numbering.
            {
                let (before, rest) = z.split_at_mut(base);
                let zr = &mut rest[1..len - 1];
                let (rr, ir) = (&r[inner.clone()], &inv[inner.clone()]);
                let (asouth, anorth) = (&self.anb[S][inner.clone()], &self.anb[N][inner.clone()]);
                let zs = (south < row).then(|| &before[len * south + 1..len * south + len - 1]);
                let zn = (north < row).then(|| &before[len * north + 1..len * north + len - 1]);
                match (zs, zn) {
                    (Some(zs), Some(zn)) => {
                        for a in 0..len - 2 {
                            zr[a] = (rr[a] + asouth[a] * zs[a] + anorth[a] * zn[a]) * ir[a];
                        }
                    }
                    (Some(zs), None) => {
                        for a in 0..len - 2 {
                            zr[a] = (rr[a] + asouth[a] * zs[a]) * ir[a];
                        }
                    }
                    (None, Some(zn)) => {
                        for a in 0..len - 2 {
                            zr[a] = (rr[a] + anorth[a] * zn[a]) * ir[a];
                        }
                    }
                    (None, None) => {
                        for a in 0..len - 2 {
                            zr[a] = rr[a] * ir[a];
                        }
                    }
                }
            }
            // Along the row: the west neighbour, just updated.
            let (aw, ir) = (&self.anb[W][inner.clone()], &inv[inner.clone()]);
            let mut prev = z[base];
            for (a, zp) in z[inner.clone()].iter_mut().enumerate() {
                prev = *zp + aw[a] * ir[a] * prev;
                *zp = prev;
            }
            z[base + len - 1] = self.sgs_forward_at(r, z, inv, base + len - 1);
        }
        for row in (0..rs.regular.len()).rev() {
            let base = len * row;
            if !rs.regular[row] {
                (base..base + len)
                    .rev()
                    .for_each(|p| z[p] = self.sgs_backward_at(z, inv, p));
                continue;
            }
            let (south, north) = (rs.south[row], rs.north[row]);
            z[base + len - 1] = self.sgs_backward_at(z, inv, base + len - 1);
            let inner = base + 1..base + len - 1;
            {
                let (head, after) = z.split_at_mut(base + len);
                let zr = &mut head[base + 1..base + len - 1];
                let ir = &inv[inner.clone()];
                let (asouth, anorth) = (&self.anb[S][inner.clone()], &self.anb[N][inner.clone()]);
                let later = |other: usize| {
                    (other > row).then(|| {
                        let o = len * (other - row - 1);
                        &after[o + 1..o + len - 1]
                    })
                };
                match (later(south), later(north)) {
                    (Some(zs), Some(zn)) => {
                        for a in 0..len - 2 {
                            zr[a] += (asouth[a] * zs[a] + anorth[a] * zn[a]) * ir[a];
                        }
                    }
                    (Some(zs), None) => {
                        for a in 0..len - 2 {
                            zr[a] += (asouth[a] * zs[a]) * ir[a];
                        }
                    }
                    (None, Some(zn)) => {
                        for a in 0..len - 2 {
                            zr[a] += (anorth[a] * zn[a]) * ir[a];
                        }
                    }
                    (None, None) => {}
                }
            }
            // Along the row, backward: the east neighbour, just updated.
            let (ae, ir) = (&self.anb[E][inner.clone()], &inv[inner.clone()]);
            let mut next = z[base + len - 1];
            for (a, zp) in z[inner.clone()].iter_mut().enumerate().rev() {
                next = *zp + ae[a] * ir[a] * next;
                *zp = next;
            }
            z[base] = self.sgs_backward_at(z, inv, base);
        }
    }

    /// The forward sweep at unknown p: (r_p + Σ_{S,N below p} a z) / a_P, then
    /// + Σ_{W,E below p} (a / a_P) z (the order of the row-structured sweep).
    #[inline(always)]
    fn sgs_forward_at(&self, r: &[f64], z: &[f64], inv: &[f64], p: usize) -> f64 {
        let earlier = |d: usize| {
            let q = self.nb[d][p] as usize;
            (q < p).then(|| self.anb[d][p] * z[q])
        };
        let mut v = r[p];
        for d in [S, N] {
            if let Some(t) = earlier(d) {
                v += t;
            }
        }
        let mut c = v * inv[p];
        for d in [W, E] {
            let q = self.nb[d][p] as usize;
            if q < p {
                c += self.anb[d][p] * inv[p] * z[q];
            }
        }
        c
    }

    /// The backward sweep at unknown p: z_p + (Σ_{S,N above p} a z) / a_P, then
    /// + Σ_{W,E above p} (a / a_P) z.
    #[inline(always)]
    fn sgs_backward_at(&self, z: &[f64], inv: &[f64], p: usize) -> f64 {
        let later = |d: usize| {
            let q = self.nb[d][p] as usize;
            (q > p).then(|| self.anb[d][p] * z[q])
        };
        let mut c = match (later(S), later(N)) {
            (Some(s), Some(n)) => z[p] + (s + n) * inv[p],
            (Some(t), None) | (None, Some(t)) => z[p] + t * inv[p],
            (None, None) => z[p],
        };
        for d in [W, E] {
            let q = self.nb[d][p] as usize;
            if q > p {
                c += self.anb[d][p] * inv[p] * z[q];
            }
        }
        c
    }
}

/// The preconditioner of [`BiCgStab`] (applied on the right, so that the residual it
/// tests is that of the system itself).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum StencilPreconditioner {
    /// [`Stencil5::symmetric_gauss_seidel`] (the default).
    #[default]
    SymmetricGaussSeidel,
    /// The inverse diagonal, the preconditioner before 2026-12-21 (the same bits as
    /// then; for comparison in tests).
    Jacobi,
}

/// Work arrays of BiCGSTAB, kept between solves.
#[derive(Debug, Clone, Default)]
pub struct BiCgStab {
    pub preconditioner: StencilPreconditioner,
    r: Vec<f64>,
    r0: Vec<f64>,
    p: Vec<f64>,
    v: Vec<f64>,
    s: Vec<f64>,
    t: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    /// 1 / a_P, of either preconditioner.
    inv_ap: Vec<f64>,
}

impl BiCgStab {
    /// to = M⁻¹ from, M the preconditioner `kind` of `a` (1/a_P in `inv`).
    fn precondition(
        kind: StencilPreconditioner,
        a: &Stencil5,
        from: &[f64],
        to: &mut [f64],
        inv: &[f64],
    ) {
        match kind {
            StencilPreconditioner::SymmetricGaussSeidel => a.symmetric_gauss_seidel(from, to, inv),
            StencilPreconditioner::Jacobi => {
                for ((t, f), i) in to.iter_mut().zip(from).zip(inv) {
                    *t = f * i;
                }
            }
        }
    }

    /// Solves `a x = a.b` from the initial guess in `x`, to `‖r‖ ≤ tol ‖b‖`.
    pub fn solve(&mut self, a: &Stencil5, x: &mut [f64], tol: f64, max_iter: usize) -> SolveStats {
        let n = a.n();
        for w in [
            &mut self.r,
            &mut self.r0,
            &mut self.p,
            &mut self.v,
            &mut self.s,
            &mut self.t,
            &mut self.y,
            &mut self.z,
            &mut self.inv_ap,
        ] {
            w.resize(n, 0.0);
        }
        for k in 0..n {
            self.inv_ap[k] = 1.0 / a.ap[k];
        }
        let bnorm = dot(&a.b, &a.b).sqrt();
        if bnorm == 0.0 {
            x.iter_mut().for_each(|v| *v = 0.0);
            return SolveStats {
                iterations: 0,
                relative_residual: 0.0,
                converged: true,
            };
        }
        a.apply(x, &mut self.r);
        for k in 0..n {
            self.r[k] = a.b[k] - self.r[k];
        }
        let mut rel = dot(&self.r, &self.r).sqrt() / bnorm;
        if rel <= tol {
            return SolveStats {
                iterations: 0,
                relative_residual: rel,
                converged: true,
            };
        }
        self.r0.copy_from_slice(&self.r);
        self.p.iter_mut().for_each(|v| *v = 0.0);
        self.v.iter_mut().for_each(|v| *v = 0.0);
        let (mut rho, mut alpha, mut omega) = (1.0, 1.0, 1.0);
        // (r0, r) of the coming iteration; later summed in the pass that updates r.
        let mut rho_new = dot(&self.r0, &self.r);
        // The dot products are summed in the passes that write their vectors
        // (`lane_sums`, the bits of separate `dot` calls).
        for it in 1..=max_iter {
            if rho_new == 0.0 || omega == 0.0 {
                return SolveStats {
                    iterations: it,
                    relative_residual: rel,
                    converged: false,
                };
            }
            let beta = (rho_new / rho) * (alpha / omega);
            rho = rho_new;
            for k in 0..n {
                self.p[k] = self.r[k] + beta * (self.p[k] - omega * self.v[k]);
            }
            Self::precondition(self.preconditioner, a, &self.p, &mut self.y, &self.inv_ap);
            a.apply(&self.y, &mut self.v);
            alpha = rho / dot(&self.r0, &self.v);
            let (r, v, sv) = (&self.r[..n], &self.v[..n], &mut self.s[..n]);
            let [ss] = lane_sums(n, |k| {
                let s = r[k] - alpha * v[k];
                sv[k] = s;
                [s * s]
            });
            let snorm = ss.sqrt();
            if snorm / bnorm <= tol {
                for k in 0..n {
                    x[k] += alpha * self.y[k];
                }
                return SolveStats {
                    iterations: it,
                    relative_residual: snorm / bnorm,
                    converged: true,
                };
            }
            Self::precondition(self.preconditioner, a, &self.s, &mut self.z, &self.inv_ap);
            a.apply(&self.z, &mut self.t);
            let (t, sv) = (&self.t[..n], &self.s[..n]);
            let [ts, tt] = lane_sums(n, |k| [t[k] * sv[k], t[k] * t[k]]);
            omega = ts / tt;
            let (x, y, z, r, r0) = (
                &mut x[..n],
                &self.y[..n],
                &self.z[..n],
                &mut self.r[..n],
                &self.r0[..n],
            );
            let [rr, r0r] = lane_sums(n, |k| {
                x[k] += alpha * y[k] + omega * z[k];
                let rk = sv[k] - omega * t[k];
                r[k] = rk;
                [rk * rk, r0[k] * rk]
            });
            rho_new = r0r;
            rel = rr.sqrt() / bnorm;
            if rel <= tol {
                return SolveStats {
                    iterations: it,
                    relative_residual: rel,
                    converged: true,
                };
            }
        }
        SolveStats {
            iterations: max_iter,
            relative_residual: rel,
            converged: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_nonsymmetric_convection_diffusion_system() {
        // 1D upwind convection–diffusion ring with a mass term, checked through the
        // residual computed independently of the solver.
        let n = 200;
        let mut a = Stencil5::new(n);
        for p in 0..n {
            let (w, e) = ((p + n - 1) % n, (p + 1) % n);
            a.anb[W][p] = 3.0 + 1.0; // diffusion + upwind inflow from the west
            a.anb[E][p] = 1.0;
            a.nb[W][p] = w as u32;
            a.nb[E][p] = e as u32;
            a.ap[p] = 0.5 + 5.0;
            a.b[p] = (p as f64 * 0.1).sin();
        }
        let mut x = vec![0.0; n];
        let stats = BiCgStab::default().solve(&a, &mut x, 1e-12, 500);
        assert!(stats.converged);
        let mut ax = vec![0.0; n];
        a.apply(&x, &mut ax);
        let err = ax
            .iter()
            .zip(&a.b)
            .fold(0.0f64, |m, (u, v)| m.max((u - v).abs()));
        assert!(err < 1e-10, "{err}");
    }

    /// The row-structured product gives the bits of the indexed one: on a periodic
    /// ring of rows, on a wall row (identity, missing neighbours with zero coefficients
    /// at the unknown itself), on an irregular row (`ring`) and on a numbering with no
    /// structure at all.
    #[test]
    fn row_structured_apply_is_the_indexed_one() {
        let (len, nrows) = (7, 5);
        let n = len * nrows;
        let mut a = ring(len, nrows);
        let x: Vec<f64> = (0..n).map(|k| ((k * 13 % 17) as f64).sin()).collect();
        let (mut y1, mut y2) = (vec![0.0; n], vec![0.0; n]);
        a.apply(&x, &mut y1);
        a.find_rows(len);
        assert_eq!(
            a.rows.as_ref().unwrap().regular,
            vec![true, true, true, false, true]
        );
        a.apply(&x, &mut y2);
        for p in 0..n {
            assert_eq!(y1[p].to_bits(), y2[p].to_bits(), "unknown {p}");
        }
        // A length that does not divide the unknowns: no structure, same product.
        a.find_rows(6);
        assert!(a.rows.is_none());
        a.apply(&x, &mut y2);
        assert_eq!(y1, y2);
    }

    /// A ring of `nrows` rows of `len` unknowns (periodic along and across, as the
    /// riser's faces) with upwind-like unequal coefficients, row 1 a wall row
    /// (identity, missing neighbours at the unknown itself) and row 3 irregular (one
    /// inner unknown coupled to a far one).
    fn ring(len: usize, nrows: usize) -> Stencil5 {
        let n = len * nrows;
        let mut a = Stencil5::new(n);
        for r in 0..nrows {
            for i in 0..len {
                let p = i + len * r;
                a.nb[W][p] = ((i + len - 1) % len + len * r) as u32;
                a.nb[E][p] = ((i + 1) % len + len * r) as u32;
                a.nb[S][p] = (i + len * ((r + nrows - 1) % nrows)) as u32;
                a.nb[N][p] = (i + len * ((r + 1) % nrows)) as u32;
                let mut sum = 0.0;
                for d in 0..4 {
                    a.anb[d][p] = 0.2 + ((p * 7 + d * 3) % 5) as f64 * (0.3 + 0.4 * d as f64);
                    sum += a.anb[d][p];
                }
                a.ap[p] = sum + 0.5 + (p % 3) as f64;
                a.b[p] = ((p * 11 % 23) as f64 - 11.0) / 7.0;
            }
        }
        for p in len..2 * len {
            a.ap[p] = 1.0;
            for d in 0..4 {
                a.anb[d][p] = 0.0;
                a.nb[d][p] = p as u32;
            }
        }
        a.nb[N][2 + len * 3] = 0;
        a
    }

    /// M z with M = (D − L) D⁻¹ (D − U), from the index arrays: u = (D − U) z, then
    /// (D − L) D⁻¹ u.
    fn sgs_matrix_times(a: &Stencil5, z: &[f64]) -> Vec<f64> {
        let n = a.n();
        let part = |x: &[f64], upper: bool| -> Vec<f64> {
            (0..n)
                .map(|p| {
                    let mut v = a.ap[p] * x[p];
                    for d in 0..4 {
                        let q = a.nb[d][p] as usize;
                        if (upper && q > p) || (!upper && q < p) {
                            v -= a.anb[d][p] * x[q];
                        }
                    }
                    v
                })
                .collect()
        };
        let u = part(z, true);
        let scaled: Vec<f64> = u.iter().zip(&a.ap).map(|(u, d)| u / d).collect();
        part(&scaled, false)
    }

    /// The sweeps solve M z = r: M z, formed independently from the index arrays, is r
    /// to round-off (1e-13 of the largest |r|: a few dozen roundings of terms of the
    /// size of r); and the row-structured sweeps give the bits of the unknown-by-unknown
    /// ones, on regular, wall and irregular rows and without a row structure.
    #[test]
    fn symmetric_gauss_seidel_inverts_its_splitting() {
        for (len, nrows) in [(7, 5), (8, 6), (3, 4)] {
            let mut a = ring(len, nrows);
            let n = a.n();
            let inv: Vec<f64> = a.ap.iter().map(|v| 1.0 / v).collect();
            let r: Vec<f64> = (0..n).map(|k| ((k as f64) * 0.71).sin() + 0.3).collect();
            let mut z_plain = vec![0.0; n];
            a.symmetric_gauss_seidel(&r, &mut z_plain, &inv);
            let mz = sgs_matrix_times(&a, &z_plain);
            let big = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for p in 0..n {
                assert!(
                    (mz[p] - r[p]).abs() < 1e-13 * big,
                    "{len} × {nrows}, {p}: {} {}",
                    mz[p],
                    r[p]
                );
            }
            a.find_rows(len);
            let rows = a.rows.as_ref().unwrap();
            // Row 3's far coupling is at an inner unknown where the rows are longer than 3.
            let irregular: Vec<bool> = (0..nrows).map(|r| r == 3 && len > 3).collect();
            assert_eq!(
                rows.regular.iter().map(|g| !g).collect::<Vec<_>>(),
                irregular
            );
            // Stale values in z must not matter: the sweeps overwrite every unknown.
            let mut z_rows = vec![f64::MAX; n];
            a.symmetric_gauss_seidel(&r, &mut z_rows, &inv);
            for p in 0..n {
                assert_eq!(
                    z_rows[p].to_bits(),
                    z_plain[p].to_bits(),
                    "{len} × {nrows}, unknown {p}"
                );
            }
        }
    }

    /// On the ring of rows, BiCGSTAB with symmetric Gauss–Seidel reaches the tolerance
    /// in fewer iterations than with the inverse diagonal, both to the residual asked
    /// for (checked with the operator itself).
    #[test]
    fn gauss_seidel_needs_fewer_iterations_than_jacobi() {
        let mut a = ring(9, 8);
        a.find_rows(9);
        let mut iterations = Vec::new();
        for pre in [
            StencilPreconditioner::SymmetricGaussSeidel,
            StencilPreconditioner::Jacobi,
        ] {
            let mut solver = BiCgStab {
                preconditioner: pre,
                ..Default::default()
            };
            let mut x = vec![0.0; a.n()];
            let stats = solver.solve(&a, &mut x, 1e-10, 500);
            assert!(stats.converged, "{pre:?}: {stats:?}");
            let mut ax = vec![0.0; a.n()];
            a.apply(&x, &mut ax);
            let res = ax
                .iter()
                .zip(&a.b)
                .map(|(u, v)| (u - v) * (u - v))
                .sum::<f64>()
                .sqrt();
            assert!(res <= 1e-10 * dot(&a.b, &a.b).sqrt(), "{pre:?}: {res}");
            iterations.push(stats.iterations);
        }
        assert!(iterations[0] < iterations[1], "{iterations:?}");
    }
}
