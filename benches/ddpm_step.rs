//! One DDPM step of the shipped `riser-drag-only` case (CASES.md A at 0.01: 67 × 133
//! cells, 89,110 parcels, Δt = 1e-4 s), after 200 steps of spin-up; then the split
//! between the stages over 100 further steps.

use criterion::{Criterion, criterion_group, criterion_main};
use ddpm::io::case::Case;
use ddpm::io::setup;
use ddpm::models::Model;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/riser-drag-only/case.toml");
    let case = Case::from_file(&path, &[]).unwrap();
    let mut m = setup::ddpm(&case, None);
    for _ in 0..200 {
        m.step(case.dt).unwrap();
    }
    let mut group = c.benchmark_group("ddpm");
    group.sample_size(20);
    group.bench_function("ddpm_step_riser_0.01_89k_parcels", |b| {
        b.iter(|| m.step(case.dt).unwrap())
    });
    group.finish();
    let (mut times, mut wall) = (ddpm::models::stages::StageTimes::default(), 0.0);
    let n = 100;
    let start = std::time::Instant::now();
    for _ in 0..n {
        times.add_all(&m.step(case.dt).unwrap().times);
    }
    wall += start.elapsed().as_secs_f64();
    let ms = |x: f64| 1e3 * x / n as f64;
    eprintln!(
        "stages (ms/step, mean of {n}): gas {:.2} ({}), solids {:.2} ({}); total {:.2}; {:.3e} parcel steps/s",
        ms(times.total_of("gas")),
        times.describe("gas", ms(1.0)),
        ms(times.total_of("solids")),
        times.describe("solids", ms(1.0)),
        ms(wall),
        m.parcels.len() as f64 * n as f64 / wall
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
