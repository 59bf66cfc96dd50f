//! A general 5-point linear system `a_P x_P − Σ_nb a_nb x_nb = b` on an arbitrary
//! numbering (the staggered velocity components), solved by BiCGSTAB with Jacobi
//! preconditioning. The momentum predictor is dominated by its mass (and drag)
//! diagonal, so a few iterations suffice; it is not symmetric (upwind convection).

use super::poisson::{SolveStats, dot};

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
}

impl Stencil5 {
    pub fn new(n: usize) -> Self {
        Stencil5 {
            ap: vec![0.0; n],
            anb: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            nb: [vec![0; n], vec![0; n], vec![0; n], vec![0; n]],
            b: vec![0.0; n],
        }
    }

    pub fn n(&self) -> usize {
        self.ap.len()
    }

    /// y = A x.
    pub fn apply(&self, x: &[f64], y: &mut [f64]) {
        for p in 0..self.n() {
            let mut v = self.ap[p] * x[p];
            for d in 0..4 {
                v -= self.anb[d][p] * x[self.nb[d][p] as usize];
            }
            y[p] = v;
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
        for it in 1..=max_iter {
            let rho_new = dot(&self.r0, &self.r);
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
            for k in 0..n {
                self.s[k] = self.r[k] - alpha * self.v[k];
            }
            let snorm = dot(&self.s, &self.s).sqrt();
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
            for k in 0..n {
                self.z[k] = self.s[k] * self.inv_ap[k];
            }
            a.apply(&self.z, &mut self.t);
            omega = dot(&self.t, &self.s) / dot(&self.t, &self.t);
            for k in 0..n {
                x[k] += alpha * self.y[k] + omega * self.z[k];
                self.r[k] = self.s[k] - omega * self.t[k];
            }
            rel = dot(&self.r, &self.r).sqrt() / bnorm;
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
}
