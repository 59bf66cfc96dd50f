//! One gas step on the 67 × 133 periodic riser grid of CASES.md A, with a moving,
//! clustered α_g field and interphase drag, Δt = 1e-4 s, BDF2, superficial velocity 5 m/s.

use criterion::{Criterion, criterion_group, criterion_main};
use ddpm::boundary::Boundaries;
use ddpm::fields::CellField;
use ddpm::grid::Grid;
use ddpm::models::gas::{Coupling, GasSettings, GasSolver, MeanPressureGradient};
use std::f64::consts::PI;

/// Solids strands (α_s between 0 and 0.3) falling at 0.5 m/s.
fn strands(grid: &Grid, t: f64) -> CellField {
    CellField::from_fn(grid, |x, y| {
        1.0 - 0.15
            * (1.0 + (2.0 * PI * x / 0.1005).sin() * (4.0 * PI * (y + 0.5 * t) / 0.1995).cos())
    })
}

fn riser_gas() -> (GasSolver, CellField, Coupling) {
    let grid = Grid::new(67, 133, 0.1005, 0.1995);
    let settings = GasSettings {
        mean_pressure_gradient: MeanPressureGradient::SuperficialVelocity(5.0),
        ..GasSettings::default()
    };
    let alpha = strands(&grid, 0.0);
    let mut coupling = Coupling::none(&grid);
    coupling.k_x.data.iter_mut().for_each(|k| *k = 2000.0);
    coupling.k_y.data.iter_mut().for_each(|k| *k = 2000.0);
    coupling.us_y.data.iter_mut().for_each(|v| *v = -0.5);
    let mut gas = GasSolver::new(grid, Boundaries::periodic(), settings, alpha.clone());
    for n in 1..=20 {
        gas.step(
            1e-4,
            &strands(&gas.grid.clone(), n as f64 * 1e-4),
            &coupling,
        )
        .unwrap();
    }
    (gas, alpha, coupling)
}

fn bench(c: &mut Criterion) {
    let (mut gas, _, coupling) = riser_gas();
    let grid = gas.grid.clone();
    let mut n = 20;
    // The α field of the next step is made outside the timed region.
    c.bench_function("gas_step_67x133_periodic", |b| {
        b.iter_batched(
            || {
                n += 1;
                strands(&grid, n as f64 * 1e-4)
            },
            |alpha| gas.step(1e-4, &alpha, &coupling).unwrap(),
            criterion::BatchSize::SmallInput,
        )
    });
    // Stage split, averaged over 200 steps.
    let mut t = ddpm::models::stages::StageTimes::default();
    let mut it = 0;
    let mut mit = 0;
    for _ in 0..200 {
        n += 1;
        let r = gas
            .step(1e-4, &strands(&grid, n as f64 * 1e-4), &coupling)
            .unwrap();
        t.add_all(&r.times);
        it += r.pressure_iterations;
        mit += r.momentum_iterations[0] + r.momentum_iterations[1];
    }
    let ms = |x: f64| x / 200.0 * 1e3;
    eprintln!(
        "stages (ms/step): {}; total {:.3} ({:.1} BiCGSTAB iterations, both components, {:.1} CG iterations)",
        t.describe("gas", ms(1.0)),
        ms(t.total_of("gas")),
        mit as f64 / 200.0,
        it as f64 / 200.0,
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
