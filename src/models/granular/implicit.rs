//! The implicit form of the viscous solids stress ([`ViscousStress::Implicit`]).

use super::*;
use crate::solvers::poisson::PoissonSolver;

/// The implicit viscous stress ([`ViscousStress::Implicit`]): one multigrid-
/// preconditioned CG solver per velocity component (the pressure equation's), each
/// with the operator A = D − Δt L and its own coarse levels and vectors, so that the
/// two solves run side by side; made at the first step and kept.
#[derive(Debug, Clone, Default)]
pub(super) struct ImplicitViscous {
    solvers: Option<[PoissonSolver; 2]>,
    b: [Vec<f64>; 2],
    x: [Vec<f64>; 2],
    ax: [Vec<f64>; 2],
}

/// CG tolerance of the implicit viscous solves, relative to ‖b‖ = ‖α ρ_s a‖ (the
/// force on the solids is kept to round-off whatever it is, see [`solve_one`]).
const VISCOUS_TOLERANCE: f64 = 1e-8;

impl ImplicitViscous {
    /// A = D − Δt L in the pressure solver's form Σ_f c_f (x_c − x_nb) + d_c x_c:
    /// d_c = α_c ρ_s, c_f = Δt ½(ν_c + ν_nb)/h² on the faces between two cells with
    /// solids (0 across a wall and towards a cell without solids, as for the
    /// conduction of Θ). Symmetric, positive definite on the cells with solids (a cell
    /// without has an empty row, and b = 0 there).
    pub(super) fn set(
        &mut self,
        g: &Grid,
        bc: &Boundaries,
        alpha: &[f64],
        visc: &[f64],
        rho: f64,
        dt: f64,
    ) {
        let (nx, ny) = (g.nx, g.ny);
        let [s0, s1] = self.solvers.get_or_insert_with(|| {
            let s = PoissonSolver::new(nx, ny, VISCOUS_TOLERANCE, 200);
            [s.clone(), s]
        });
        let (px, py) = (bc.periodic_x(), bc.periodic_y());
        let coefficient = |a: usize, b: usize, h: f64| {
            if alpha[a] > 0.0 && alpha[b] > 0.0 {
                dt * 0.5 * (visc[a] + visc[b]) / (h * h)
            } else {
                0.0
            }
        };
        let op = s0.operator_mut();
        for j in 0..ny {
            let row = nx * j;
            for i in 0..=nx {
                op.cx[i + (nx + 1) * j] = if i > 0 && i < nx {
                    coefficient(row + i - 1, row + i, g.dx)
                } else if px {
                    coefficient(row + nx - 1, row, g.dx)
                } else {
                    0.0
                };
            }
        }
        for j in 0..=ny {
            for i in 0..nx {
                op.cy[i + nx * j] = if j > 0 && j < ny {
                    coefficient(i + nx * (j - 1), i + nx * j, g.dy)
                } else if py {
                    coefficient(i + nx * (ny - 1), i, g.dy)
                } else {
                    0.0
                };
            }
        }
        for (d, &a) in op.d.iter_mut().zip(alpha) {
            *d = if a > 0.0 { a * rho } else { 0.0 };
        }
        let (from, to) = (s0.operator(), s1.operator_mut());
        to.cx.copy_from_slice(&from.cx);
        to.cy.copy_from_slice(&from.cy);
        to.d.copy_from_slice(&from.d);
        s0.set_operator();
        s1.set_operator();
    }

    /// The accelerations of both components replaced, side by side (see
    /// [`solve_one`]), after [`ImplicitViscous::set`]; returns the CG iterations of the
    /// two.
    pub(super) fn solve(&mut self, accel: &mut [Vec<f64>; 2]) -> usize {
        let [sx, sy] = self
            .solvers
            .as_mut()
            .expect("the operators are set before the solves");
        let ([bx, by], [xx, xy], [ax, ay]) = (&mut self.b, &mut self.x, &mut self.ax);
        let [cx, cy] = accel;
        let (i, j) = rayon::join(
            || solve_one(sx, bx, xx, ax, cx),
            || solve_one(sy, by, xy, ay, cy),
        );
        i + j
    }
}

/// Replaces the accelerations `a` by a + (Δt L x)/d in the cells with solids, x the
/// solution of A x = d a (from x = a): Σ_c d_c a_c, the force the solids feel, is kept
/// to round-off for any x, since Δt L x = d x − A x is a sum of face differences
/// between cells with solids; at the solution a + (Δt L x)/d = x. Returns the CG
/// iterations.
fn solve_one(
    s: &mut PoissonSolver,
    b: &mut Vec<f64>,
    x: &mut Vec<f64>,
    ax: &mut Vec<f64>,
    a: &mut [f64],
) -> usize {
    let n = a.len();
    b.resize(n, 0.0);
    x.resize(n, 0.0);
    ax.resize(n, 0.0);
    let d = &s.operator().d;
    for c in 0..n {
        (b[c], x[c]) = if d[c] > 0.0 {
            (d[c] * a[c], a[c])
        } else {
            (0.0, 0.0)
        };
    }
    if b.iter().all(|&v| v == 0.0) {
        return 0;
    }
    let stats = s.solve(b, x, None);
    let op = s.operator();
    op.apply(x, ax);
    for c in 0..n {
        let dc = op.d[c];
        if dc > 0.0 {
            a[c] += (dc * x[c] - ax[c]) / dc;
        }
    }
    stats.iterations
}
