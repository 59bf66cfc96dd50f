//! The pressure equation on the 67 × 133 periodic riser grid with a 10:1 coefficient
//! contrast (a cluster), solved to 1e-10: CG preconditioned by the aggregation
//! multigrid V-cycle against CG with the Jacobi preconditioner, from a zero guess.
//!
//! Before criterion's runs, the multigrid solve and the hierarchy's set-up are also
//! timed one by one, 400 times each, and their minimum, tenth percentile and median
//! printed: on a shared machine whose speed swings by tens of per cent within seconds,
//! the minimum of many short runs is the steadiest measure of the code's own speed (a
//! slower phase only adds time), and two builds run alternately a few times each
//! compare to about a per cent where criterion's means do not.

use criterion::{Criterion, criterion_group, criterion_main};
use ddpm::solvers::poisson::{PoissonSolver, Preconditioner};
use std::hint::black_box;

fn solver(pre: Preconditioner) -> PoissonSolver {
    let (nx, ny) = (67, 133);
    let mut s = PoissonSolver::new(nx, ny, 1e-10, 5000);
    s.preconditioner = pre;
    {
        let op = s.operator_mut();
        for j in 0..ny {
            for i in 0..=nx {
                op.cx[i + (nx + 1) * j] = 1.0 + 9.0 * (((i % nx) * 7 + j * 3) % 11) as f64 / 10.0;
            }
        }
        for j in 0..=ny {
            for i in 0..nx {
                op.cy[i + nx * j] = 1.0 + 9.0 * ((i * 5 + (j % ny) * 2) % 13) as f64 / 12.0;
            }
        }
    }
    s.set_operator();
    s
}

/// Minimum, tenth percentile and median of `reps` timings of `f`, in seconds.
fn spread(reps: usize, f: impl FnMut()) -> [f64; 3] {
    let t = ddpm::cli::sorted_timings(reps, f);
    [t[0], t[reps / 10], t[reps / 2]]
}

fn bench(c: &mut Criterion) {
    let n = 67 * 133;
    let rhs: Vec<f64> = (0..n)
        .map(|k| ((k * 37 % 101) as f64 - 50.0) / 50.0)
        .collect();
    {
        let mut s = solver(Preconditioner::Multigrid);
        let (mut x, mut b) = (vec![0.0; n], rhs.clone());
        let solve = spread(400, || {
            x.iter_mut().for_each(|v| *v = 0.0);
            b.copy_from_slice(&rhs);
            black_box(s.solve(&mut b, &mut x, None));
        });
        let setup = spread(400, || s.set_operator());
        eprintln!(
            "pressure_solve_multigrid_cg one by one: min {:.3} ms, p10 {:.3}, median {:.3}; \
             pressure_setup_hierarchy: min {:.1} µs, p10 {:.1}, median {:.1}",
            solve[0] * 1e3,
            solve[1] * 1e3,
            solve[2] * 1e3,
            setup[0] * 1e6,
            setup[1] * 1e6,
            setup[2] * 1e6
        );
    }
    for (name, pre) in [
        ("pressure_solve_multigrid_cg", Preconditioner::Multigrid),
        ("pressure_solve_jacobi_cg", Preconditioner::Jacobi),
    ] {
        let mut s = solver(pre);
        let mut x = vec![0.0; n];
        let mut b = rhs.clone();
        let stats = s.solve(&mut b, &mut x, None);
        eprintln!(
            "{name}: {} iterations to {:.1e}",
            stats.iterations, stats.relative_residual
        );
        c.bench_function(name, |bch| {
            bch.iter(|| {
                x.iter_mut().for_each(|v| *v = 0.0);
                b.copy_from_slice(&rhs);
                s.solve(&mut b, &mut x, None)
            })
        });
    }
    let mut s = solver(Preconditioner::Multigrid);
    c.bench_function("pressure_setup_hierarchy", |bch| {
        bch.iter(|| s.set_operator())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
