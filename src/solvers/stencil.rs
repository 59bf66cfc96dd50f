//! A general 5-point linear system `a_P x_P − Σ_nb a_nb x_nb = b` on an arbitrary
//! numbering (the staggered velocity components), solved by BiCGSTAB with Jacobi
//! preconditioning. The momentum predictor is dominated by its mass (and drag)
//! diagonal, so a few iterations suffice; it is not symmetric (upwind convection).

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
            rs.regular[r] = (1..len - 1).all(|a| {
                let p = a + len * r;
                let at = |d: usize, q: usize| self.anb[d][p] == 0.0 || self.nb[d][p] as usize == q;
                at(W, p - 1)
                    && at(E, p + 1)
                    && at(S, a + len * rs.south[r])
                    && at(N, a + len * rs.north[r])
            });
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

/// Work arrays of BiCGSTAB, kept between solves.
#[derive(Debug, Clone, Default)]
pub struct BiCgStab {
    r: Vec<f64>,
    r0: Vec<f64>,
    p: Vec<f64>,
    v: Vec<f64>,
    s: Vec<f64>,
    t: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    /// 1 / a_P, the Jacobi preconditioner.
    inv_ap: Vec<f64>,
}

impl BiCgStab {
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
                self.y[k] = self.p[k] * self.inv_ap[k];
            }
            a.apply(&self.y, &mut self.v);
            alpha = rho / dot(&self.r0, &self.v);
            let (r, v, sv, z, inv) = (&self.r, &self.v, &mut self.s, &mut self.z, &self.inv_ap);
            let (r, v, sv, z, inv) = (&r[..n], &v[..n], &mut sv[..n], &mut z[..n], &inv[..n]);
            let [ss] = lane_sums(n, |k| {
                let s = r[k] - alpha * v[k];
                sv[k] = s;
                z[k] = s * inv[k];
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
    /// ring of rows, on rows with walls (identity rows, missing neighbours with zero
    /// coefficients at any index) and on a numbering with no structure at all.
    #[test]
    fn row_structured_apply_is_the_indexed_one() {
        let (len, nrows) = (7, 5);
        let n = len * nrows;
        let mut a = Stencil5::new(n);
        for r in 0..nrows {
            for i in 0..len {
                let p = i + len * r;
                a.ap[p] = 10.0 + (p % 3) as f64;
                a.nb[W][p] = ((i + len - 1) % len + len * r) as u32;
                a.nb[E][p] = ((i + 1) % len + len * r) as u32;
                a.nb[S][p] = (i + len * ((r + nrows - 1) % nrows)) as u32;
                a.nb[N][p] = (i + len * ((r + 1) % nrows)) as u32;
                for d in 0..4 {
                    a.anb[d][p] = 0.5 + ((p * 7 + d * 3) % 5) as f64 * 0.25;
                }
            }
        }
        // Row 0 a wall row: identity, neighbours at the unknown itself with 0.
        for i in 0..len {
            a.ap[i] = 1.0;
            for d in 0..4 {
                a.anb[d][i] = 0.0;
                a.nb[d][i] = i as u32;
            }
        }
        // Row 3 couples one inner unknown to a far one: not regular.
        a.nb[N][2 + len * 3] = 0;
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
}
