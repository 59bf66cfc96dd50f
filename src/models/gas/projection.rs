//! The projection of a gas step ([`super`], "pressure–velocity coupling"): the
//! pressure equation from the discrete continuity (1) with β = α/(a₀αρ/Δt + K), its
//! border for the superficial-velocity constraint on G, the solve, and the correction
//! of the velocity and the pressure.

use std::time::Instant;

use crate::fields::span;
use crate::grid::wrap_once;

use super::*;

/// How G changes in a step: to hold the superficial velocity at `target` (bordering
/// the pressure equation with its constraint), or by a fixed `dg` towards a fixed G.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct MeanChange {
    pub(super) target: Option<f64>,
    /// δG, Pa/m (found by the bordered solve where there is a target).
    pub(super) dg: f64,
}

impl MeanChange {
    /// Whether the pressure equation carries G's column.
    pub(super) fn bordered(&self) -> bool {
        self.target.is_some() || self.dg != 0.0
    }
}

impl GasSolver {
    /// How G changes in this step ([`MeanPressureGradient`]; only a domain periodic
    /// in y has a G).
    pub(super) fn mean_change(&self) -> MeanChange {
        let bc = self.boundaries;
        let target = match self.settings.mean_pressure_gradient {
            MeanPressureGradient::SuperficialVelocity(t) if bc.periodic_y() => Some(t),
            _ => None,
        };
        let dg = match self.settings.mean_pressure_gradient {
            MeanPressureGradient::Fixed(gm) if bc.periodic_y() => gm - self.g_mean,
            _ => 0.0,
        };
        MeanChange { target, dg }
    }

    /// Part 3 of a step: the pressure equation −∇·(αβ∇φ) = −∇·(αu*) − D_t α with the
    /// operator and its coarse levels on one side, D_t α, the right-hand side and G's
    /// border column on the other (independent, each on its own arrays). Returns the
    /// scale the pressure tolerance is relative to.
    pub(super) fn pressure_equation(
        &mut self,
        dt: f64,
        bdf: Bdf,
        alpha_next: &CellField,
        mean: MeanChange,
    ) -> Option<f64> {
        let g = self.grid.clone();
        let bc = self.boundaries;
        let w = &mut self.work;
        let bordered = mean.bordered();
        let (a0, a1, a2) = bdf.coefficients;
        rayon::join(
            || {
                {
                    let op = w.poisson.operator_mut();
                    op.d.iter_mut().for_each(|v| *v = 0.0);
                    for j in 0..g.ny {
                        for i in 0..=g.nx {
                            let f = g.xface(i, j);
                            let boundary = !bc.periodic_x() && (i == 0 || i == g.nx);
                            let c = w.ax[0].data[f] * w.beta_x.data[f] / (g.dx * g.dx);
                            op.cx[f] = if boundary { 0.0 } else { c };
                            if boundary
                                && is_outlet(&bc.face(
                                    if i == 0 { Side::Left } else { Side::Right },
                                    j,
                                    g.dy,
                                ))
                            {
                                let cell = g.cell(if i == 0 { 0 } else { g.nx - 1 }, j);
                                op.d[cell] += 2.0 * c;
                            }
                        }
                    }
                    for j in 0..=g.ny {
                        for i in 0..g.nx {
                            let f = g.yface(i, j);
                            let boundary = !bc.periodic_y() && (j == 0 || j == g.ny);
                            let c = w.ay[0].data[f] * w.beta_y.data[f] / (g.dy * g.dy);
                            op.cy[f] = if boundary { 0.0 } else { c };
                            if boundary
                                && is_outlet(&bc.face(
                                    if j == 0 { Side::Bottom } else { Side::Top },
                                    i,
                                    g.dx,
                                ))
                            {
                                let cell = g.cell(i, if j == 0 { 0 } else { g.ny - 1 });
                                op.d[cell] += 2.0 * c;
                            }
                        }
                    }
                }
                w.poisson.set_operator();
            },
            || {
                for k in 0..g.n_cells() {
                    w.dt_alpha[k] = (a0 * alpha_next.data[k]
                        + a1 * self.alpha.data[k]
                        + a2 * self.alpha_prev.data[k])
                        / dt;
                }
                // The response of the continuity equation to δG: c = −∂_y(αβ) per cell.
                if bordered {
                    for j in 0..g.ny {
                        for i in 0..g.nx {
                            let d = (w.ay[0].at(i, j + 1) * w.beta_y.at(i, j + 1)
                                - w.ay[0].at(i, j) * w.beta_y.at(i, j))
                                / g.dy;
                            w.border[g.cell(i, j)] = -d;
                        }
                    }
                }
                // Right-hand side, and the scale of the terms it is made of: the pressure
                // tolerance is relative to ‖Σ_f |αu*|/Δx + |D_t α|‖ over the cells, so that an
                // already nearly divergence-free predictor is not driven to a tighter absolute
                // error than a strongly compressed one (nor a resting gas to round-off noise).
                let mut flux_scale = 0.0;
                for j in 0..g.ny {
                    for i in 0..g.nx {
                        let (fe, fw) = (
                            w.ax[0].at(i + 1, j) * w.u_star.at(i + 1, j),
                            w.ax[0].at(i, j) * w.u_star.at(i, j),
                        );
                        let (fnn, fs) = (
                            w.ay[0].at(i, j + 1) * w.v_star.at(i, j + 1),
                            w.ay[0].at(i, j) * w.v_star.at(i, j),
                        );
                        let div = (fe - fw) / g.dx + (fnn - fs) / g.dy;
                        let mag = (fe.abs() + fw.abs()) / g.dx
                            + (fnn.abs() + fs.abs()) / g.dy
                            + w.dt_alpha[g.cell(i, j)].abs();
                        flux_scale += mag * mag;
                        w.rhs[g.cell(i, j)] = -(div + w.dt_alpha[g.cell(i, j)]);
                    }
                }
                Some(flux_scale.sqrt()).filter(|s| *s > 0.0)
            },
        )
        .1
    }

    /// Part 4 of a step: the pressure solve, one CG with a multigrid V-cycle, bordered
    /// by the superficial-velocity constraint where G holds it (then δG follows from the
    /// constraint row with the final φ, so that ⟨α v⟩ equals its target to round-off).
    /// Serial: a caller may run other work beside it ([`GasSolver::predict`]).
    pub fn solve_pressure(&mut self, step: &mut PendingStep) {
        let g = self.grid.clone();
        let w = &mut self.work;
        let (target, flux_scale) = (step.mean.target, step.flux_scale);
        let mut dg = step.mean.dg;
        let start = Instant::now();
        let stats = if let Some(t) = target {
            // ⟨αv⟩ = S* − ⟨αβ ∂_yφ⟩ + δG ⟨αβ⟩ = U, with Σ_f αβ ∂_yφ = cᵀφ: the
            // constraint row −cᵀφ + δG Σαβ = N (U − S*) borders the pressure equation.
            let (s_star, s_ab) = superficial_sums(&g, &w.ay[0], &w.v_star, &w.beta_y);
            let nf = (g.nx * g.ny) as f64;
            dg = 0.0;
            let stats = w.poisson.solve_bordered(
                &mut w.rhs,
                &mut w.phi,
                Some((&w.border, s_ab, nf * (t - s_star / nf))),
                &mut dg,
                flux_scale,
            );
            // δG from the constraint row with the final φ: ⟨αv⟩ = U to round-off.
            let mut s_phi = 0.0;
            for k in 0..g.n_cells() {
                s_phi += w.border[k] * w.phi[k];
            }
            dg = (nf * t - s_star + s_phi) / s_ab;
            stats
        } else {
            if dg != 0.0 {
                for k in 0..g.n_cells() {
                    w.rhs[k] += dg * w.border[k];
                }
            }
            w.poisson.solve(&mut w.rhs, &mut w.phi, flux_scale)
        };
        let solve_s = start.elapsed().as_secs_f64();
        step.mean.dg = dg;
        step.times.add(PRESSURE_SOLVE, solve_s);
        step.solved = Some(stats);
    }

    /// Part 5 of a step: the correction u = u* + β(δG ŷ − ∇φ) and p′ += φ. Returns the
    /// first non-finite index of u, v and p′, if any.
    pub(super) fn correct_fields(
        &mut self,
        dg: f64,
    ) -> (Option<usize>, (Option<usize>, Option<usize>)) {
        let g = self.grid.clone();
        let bc = self.boundaries;
        let w = &mut self.work;
        let phi = &w.phi;
        // Correction: the two components side by side (each on its own arrays), the
        // pressure's increment beside the y component; each side then looks for the first
        // non-finite value of its fields.
        let not_finite = |f: &[f64]| f.iter().position(|x| !x.is_finite());
        // A row's inner faces (x) and the inner rows (y) on slices, with no branch; the
        // same expressions as the faces at the sides.
        rayon::join(
            || {
                let (nx, dx) = (g.nx, g.dx);
                for j in 0..g.ny {
                    let (f0, c0) = (g.xface(1, j), g.cell(0, j));
                    let m = nx - 1;
                    let (us, be) = (span(&w.u_star.data, f0, m), span(&w.beta_x.data, f0, m));
                    let (pe, pw) = (span(phi, c0 + 1, m), span(phi, c0, m));
                    let (u, u_prev) = (
                        &mut self.u.data[f0..f0 + m],
                        &mut self.u_prev.data[f0..f0 + m],
                    );
                    for k in 0..m {
                        u_prev[k] = u[k];
                        u[k] = us[k] - be[k] * (pe[k] - pw[k]) / dx;
                    }
                    // The faces at the sides (one face, the seam, where periodic).
                    for i in [0, nx] {
                        let f = g.xface(i, j);
                        let val = if bc.periodic_x() {
                            let (ie, iw) =
                                (wrap_once(i, g.nx), if i == 0 { g.nx - 1 } else { i - 1 });
                            w.u_star.data[f]
                                - w.beta_x.data[f] * (phi[g.cell(ie, j)] - phi[g.cell(iw, j)])
                                    / g.dx
                        } else if i == 0 && is_outlet(&bc.face(Side::Left, j, g.dy)) {
                            w.u_star.data[f] - w.beta_x.data[f] * 2.0 * phi[g.cell(0, j)] / g.dx
                        } else if i == g.nx && is_outlet(&bc.face(Side::Right, j, g.dy)) {
                            w.u_star.data[f]
                                + w.beta_x.data[f] * 2.0 * phi[g.cell(g.nx - 1, j)] / g.dx
                        } else {
                            w.u_star.data[f]
                        };
                        self.u_prev.data[f] = self.u.data[f];
                        self.u.data[f] = val;
                    }
                }
                not_finite(&self.u.data)
            },
            || {
                let (nx, dy) = (g.nx, g.dy);
                for j in 1..g.ny {
                    let (f0, c0) = (g.yface(0, j), g.cell(0, j));
                    let (vs, be) = (span(&w.v_star.data, f0, nx), span(&w.beta_y.data, f0, nx));
                    let (pn, ps) = (span(phi, c0, nx), span(phi, c0 - nx, nx));
                    let (v, v_prev) = (
                        &mut self.v.data[f0..f0 + nx],
                        &mut self.v_prev.data[f0..f0 + nx],
                    );
                    for k in 0..nx {
                        v_prev[k] = v[k];
                        v[k] = vs[k] + be[k] * (dg - (pn[k] - ps[k]) / dy);
                    }
                }
                // The face rows at the sides (one row, the seam, where periodic).
                for j in [0, g.ny] {
                    for i in 0..g.nx {
                        let f = g.yface(i, j);
                        let val = if bc.periodic_y() {
                            let (jn, js) =
                                (wrap_once(j, g.ny), if j == 0 { g.ny - 1 } else { j - 1 });
                            w.v_star.data[f]
                                + w.beta_y.data[f]
                                    * (dg - (phi[g.cell(i, jn)] - phi[g.cell(i, js)]) / g.dy)
                        } else if j == 0 && is_outlet(&bc.face(Side::Bottom, i, g.dx)) {
                            w.v_star.data[f] - w.beta_y.data[f] * 2.0 * phi[g.cell(i, 0)] / g.dy
                        } else if j == g.ny && is_outlet(&bc.face(Side::Top, i, g.dx)) {
                            w.v_star.data[f]
                                + w.beta_y.data[f] * 2.0 * phi[g.cell(i, g.ny - 1)] / g.dy
                        } else {
                            w.v_star.data[f]
                        };
                        self.v_prev.data[f] = self.v.data[f];
                        self.v.data[f] = val;
                    }
                }
                for k in 0..g.n_cells() {
                    self.p.data[k] += phi[k];
                }
                (not_finite(&self.v.data), not_finite(&self.p.data))
            },
        )
    }
}
