//! The KTGF closures cell by cell (MODEL.md Section 4): the granular temperature the
//! closures use (given, or the algebraic root of 3b), p_s, the viscous stress
//! τ′ = α μ (∇u + ∇uᵀ) + α(λ − ⅔μ)(∇·u) I, the generation (−p_s I + τ′):∇u, the
//! dissipation coefficient, the conductivity, ν = α(2μ + λ) and the granular sound speed.

use rayon::prelude::*;

use super::*;

impl KtgfFields {
    /// The closures of every cell from α_s, the velocity gradients of `self.grad` and
    /// `theta` (the transported Θ; with the algebraic model, its root from `k_gs`).
    pub(super) fn cell_closures(
        &mut self,
        g: &Grid,
        set: &KtgfSettings,
        alpha: &CellField,
        theta: &CellField,
        k_gs: &[f64],
    ) {
        let nx = g.nx;
        let k = &set.closures;
        // The closures cell by cell, over fixed blocks of rows in parallel (every cell
        // is independent; the counts and the maximum do not depend on the order).
        let block = 8 * nx;
        let transported = set.theta == ThetaModel::Transported;
        let grad = &self.grad;
        let [t0, t1, t2] = &mut self.tau;
        let (g0_capped, theta_clipped, cmax) = (
            self.theta.data.par_chunks_mut(block),
            t0.par_chunks_mut(block),
            t1.par_chunks_mut(block),
            t2.par_chunks_mut(block),
            self.pressure.data.par_chunks_mut(block),
            self.production.data.par_chunks_mut(block),
            self.dissipation_coefficient.data.par_chunks_mut(block),
            self.conductivity.par_chunks_mut(block),
            self.visc.par_chunks_mut(block),
            self.g0.par_chunks_mut(block),
        )
            .into_par_iter()
            .enumerate()
            .map(
                |(blk, (th_o, txx_o, tyy_o, txy_o, ps_o, prod_o, diss_o, cond_o, visc_o, g0_o))| {
                    let (mut g0c, mut clipped, mut cmax) = (0u64, 0u64, 0.0f64);
                    let (base, len) = (blk * block, th_o.len());
                    let a_b = &alpha.data[base..base + len];
                    k.g0_into(a_b, g0_o);
                    let [ux_b, uy_b, vx_b, vy_b] = [0, 1, 2, 3].map(|d| &grad[d][base..base + len]);
                    // Θ per cell (taken, or the algebraic root, which branches), then the
                    // closures in a loop of their own without a branch (the enums are the
                    // same for every cell), which runs four wide, then the largest sound
                    // speed, a running maximum in cell order.
                    for l in 0..len {
                        let a = a_b[l];
                        if a > k.g0_alpha_cap {
                            g0c += 1;
                        }
                        th_o[l] = if transported {
                            theta.data[base + l]
                        } else {
                            let [ux, uy, vx, vy] = [ux_b[l], uy_b[l], vx_b[l], vy_b[l]];
                            let div = ux + vy;
                            let shear = 2.0 * (ux * ux + vy * vy) + (uy + vx) * (uy + vx);
                            let th = k.algebraic_theta(
                                a,
                                shear,
                                div,
                                k_gs[base + l],
                                set.algebraic_damping,
                            );
                            if th > set.theta_max {
                                clipped += 1;
                            }
                            th.min(set.theta_max)
                        };
                    }
                    let (txx_o, tyy_o, txy_o) =
                        (&mut txx_o[..len], &mut tyy_o[..len], &mut txy_o[..len]);
                    let (ps_o, prod_o, diss_o) =
                        (&mut ps_o[..len], &mut prod_o[..len], &mut diss_o[..len]);
                    let (cond_o, visc_o, g0_o) =
                        (&mut cond_o[..len], &mut visc_o[..len], &g0_o[..len]);
                    for l in 0..len {
                        let a = a_b[l];
                        let [ux, uy, vx, vy] = [ux_b[l], uy_b[l], vx_b[l], vy_b[l]];
                        let div = ux + vy;
                        let th = th_o[l];
                        let at = k.at_g0(a, g0_o[l]);
                        let sq = th.max(0.0).sqrt();
                        let ps = at.pressure_coefficient() * th;
                        let mu = at.mu_coefficient() * sq;
                        let lam = at.lambda_coefficient() * sq;
                        let bulk = a * (lam - 2.0 / 3.0 * mu) * div;
                        let (txx, tyy, txy) = (
                            a * mu * 2.0 * ux + bulk,
                            a * mu * 2.0 * vy + bulk,
                            a * mu * (uy + vx),
                        );
                        txx_o[l] = txx;
                        tyy_o[l] = tyy;
                        txy_o[l] = txy;
                        ps_o[l] = ps;
                        prod_o[l] = -ps * div + txx * ux + tyy * vy + txy * (uy + vx);
                        diss_o[l] = at.dissipation_coefficient();
                        cond_o[l] = at.conductivity(th);
                        visc_o[l] = a * (2.0 * mu + lam);
                    }
                    for l in 0..len {
                        let a = a_b[l];
                        if a > 0.0 {
                            cmax = cmax.max(k.at_g0(a, g0_o[l]).sound_speed_squared(th_o[l]));
                        }
                    }
                    (g0c, clipped, cmax)
                },
            )
            .reduce(|| (0, 0, 0.0), |x, y| (x.0 + y.0, x.1 + y.1, x.2.max(y.2)));
        self.g0_capped = g0_capped;
        self.theta_clipped = theta_clipped;
        self.sound_speed_max = cmax.sqrt();
    }
}
