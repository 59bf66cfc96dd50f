//! The pressure equation on the 67 × 133 periodic riser grid with a 10:1 coefficient
//! contrast (a cluster), solved to 1e-10: CG preconditioned by the aggregation
//! multigrid V-cycle against CG with the Jacobi preconditioner, from a zero guess.

use criterion::{Criterion, criterion_group, criterion_main};
use ddpm::solvers::poisson::{PoissonSolver, Preconditioner};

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

fn bench(c: &mut Criterion) {
    let n = 67 * 133;
    let rhs: Vec<f64> = (0..n)
        .map(|k| ((k * 37 % 101) as f64 - 50.0) / 50.0)
        .collect();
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
