//! The hot kernels of a DDPM step, one by one, on the state of the study's
//! full-physics case (CASES.md A at 0.01, transport-full: 67 × 133 cells, 89,110
//! parcels) after 50 steps, ten after the last re-sort: the parcels' shape functions,
//! the drag law per parcel, the KTGF fields per cell, the minimum-parcel smoothing and
//! its transpose, and the re-sort of the parcels by cell. Each runs on the calling
//! thread, except the KTGF fields, whose closures are split over the default thread
//! pool, and the re-sort, which runs on a pool's worker; `ddpm bench` gives the passes
//! and stages in place.
//!
//! The KTGF fields and the smoothing's passes are also timed one by one before
//! criterion's runs, and the minimum printed (as in the pressure bench: on a machine
//! whose speed swings within seconds the minimum of many short runs is the steadiest
//! measure, and two builds run alternately compare to about a per cent).

use criterion::{Criterion, criterion_group, criterion_main};
use ddpm::closures::drag::{DragBatch, DragLaw, DragState};
use ddpm::io::case::{Case, find_builtin};
use ddpm::io::setup;
use ddpm::models::Model;
use ddpm::parcels::SortScratch;
use ddpm::parcels::shape::{BATCH, Deposition, NearestBatch, Shapes, cell_of};
use ddpm::parcels::smoothing::{Neighbours, Smoother};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// The shortest of `reps` timings of `f`, in µs.
fn minimum_us(reps: usize, f: impl FnMut()) -> f64 {
    ddpm::cli::sorted_timings(reps, f)[0] * 1e6
}

fn bench(c: &mut Criterion) {
    let b = find_builtin("study-a-ddpm-0.01").unwrap();
    let case = Case::from_str(b.text, b.name, &[]).unwrap();
    let mut m = setup::ddpm(&case, None);
    for _ in 0..50 {
        m.step(case.dt).unwrap();
    }
    let g = m.gas.grid.clone();
    let bc = m.gas.boundaries;
    let p = m.parcels.clone();
    let n = p.len();
    let mut group = c.benchmark_group("kernels");
    group.sample_size(30);

    let shapes = Shapes::new(&g, &bc, Deposition::NearestCell);
    group.bench_function("shape_functions_three_stencils_89k_parcels", |bch| {
        bch.iter(|| {
            let mut s = 0.0;
            for k in 0..n {
                let [sx, sy, sc] = shapes.all::<true>(p.x[k], p.y[k]);
                s += sx.w[0] + sy.w[3] + sc.idx[0] as f64;
            }
            black_box(s)
        })
    });

    // The drag pass's stencils: one position at a time (`all_parts`) and in batches of
    // 64 (`nearest_batch`, four wide with AVX2), both kept as the pass keeps them.
    group.bench_function("shape_functions_compact_one_by_one_89k_parcels", |bch| {
        bch.iter(|| {
            let (mut s, mut f) = (0u32, 0.0);
            for k in 0..n {
                let ([bx, by], sc) = shapes.all_parts::<true>(p.x[k], p.y[k]);
                s = s.wrapping_add(bx.idx.iter().chain(&by.idx).fold(sc.idx[0], |a, &b| a ^ b));
                f += bx.fx + bx.fy + by.fx + by.fy;
            }
            black_box((s, f))
        })
    });
    group.bench_function("shape_functions_compact_batches_89k_parcels", |bch| {
        let mut out = NearestBatch::default();
        bch.iter(|| {
            let (mut s, mut f) = (0u32, 0.0);
            for start in (0..n).step_by(BATCH) {
                let end = (start + BATCH).min(n);
                shapes.nearest_batch(&p.x[start..end], &p.y[start..end], &mut out);
                for k in 0..end - start {
                    let [bx, by] = out.faces(k);
                    s = s.wrapping_add(
                        bx.idx
                            .iter()
                            .chain(&by.idx)
                            .fold(out.cell[k], |a, &b| a ^ b),
                    );
                    f += bx.fx + bx.fy + by.fx + by.fy;
                }
            }
            black_box((s, f))
        })
    });

    group.bench_function("drag_law_wen_yu_89k_parcels", |bch| {
        bch.iter(|| {
            let mut s = 0.0;
            for k in 0..n {
                let state = DragState {
                    alpha_g: m.alpha_g.data[cell_of(&g, p.x[k], p.y[k])],
                    slip: (p.u[k] * p.u[k] + (5.0 - p.v[k]).powi(2)).sqrt(),
                    d: p.d[k],
                    rho_p: p.rho[k],
                    rho_g: 1.225,
                    mu_g: 1.7894e-5,
                };
                s += DragLaw::WenYu.f_d(black_box(&state));
            }
            black_box(s)
        })
    });

    // The drag pass's form: α_g, |slip|² and the hindrance per cell gathered first,
    // then the law over batches of 64 parcels, on the plain and the dispatched path.
    let ag: Vec<f64> = (0..n)
        .map(|k| m.alpha_g.data[cell_of(&g, p.x[k], p.y[k])])
        .collect();
    let slip2: Vec<f64> = (0..n)
        .map(|k| p.u[k] * p.u[k] + (5.0 - p.v[k]).powi(2))
        .collect();
    let hind: Vec<f64> = ag
        .iter()
        .map(|&a| DragLaw::WenYu.hindrance(a).unwrap())
        .collect();
    let mut fd = vec![0.0; n];
    for (name, wide) in [
        ("drag_law_wen_yu_batches_plain_89k_parcels", false),
        ("drag_law_wen_yu_batches_dispatched_89k_parcels", true),
    ] {
        group.bench_function(name, |bch| {
            bch.iter(|| {
                for start in (0..n).step_by(64) {
                    let r = start..(start + 64).min(n);
                    let b = DragBatch {
                        alpha_g: &ag[r.clone()],
                        slip2: &slip2[r.clone()],
                        d: &p.d[r.clone()],
                        rho_p: &p.rho[r.clone()],
                        hindrance: Some(&hind[r.clone()]),
                        rho_g: 1.225,
                        mu_g: 1.7894e-5,
                    };
                    if wide {
                        DragLaw::WenYu.f_d_batch(black_box(&b), &mut fd[r]);
                    } else {
                        DragLaw::WenYu.f_d_batch_plain(black_box(&b), &mut fd[r]);
                    }
                }
                black_box(fd[n / 2])
            })
        });
    }

    let set = m.ktgf.unwrap();
    let k_gs = vec![0.0; g.n_cells()];
    let mut fields = m.ktgf_fields.clone();
    let update = minimum_us(400, || {
        fields.update(
            &g, &bc, &set, &m.alpha_s, &m.us[0], &m.us[1], &m.theta, &k_gs, case.dt,
        )
    });
    eprintln!("ktgf_fields_67x133_cells one by one: min {update:.1} µs");
    group.bench_function("ktgf_fields_67x133_cells", |bch| {
        bch.iter(|| {
            fields.update(
                &g, &bc, &set, &m.alpha_s, &m.us[0], &m.us[1], &m.theta, &k_gs, case.dt,
            )
        })
    });
    // The same with the viscous stress implicit, over a step of 6e-4 s.
    let implicit = ddpm::models::granular::KtgfSettings {
        viscous_stress: ddpm::models::granular::ViscousStress::Implicit,
        ..set
    };
    group.bench_function(
        "ktgf_fields_67x133_cells_viscous_stress_implicit_dt6e-4",
        |bch| {
            bch.iter(|| {
                fields.update(
                    &g, &bc, &implicit, &m.alpha_s, &m.us[0], &m.us[1], &m.theta, &k_gs, 6e-4,
                )
            })
        },
    );

    let neighbours = Neighbours::new(&g, &bc);
    let sm = Smoother {
        neighbours: &neighbours,
        n_min: 10.0,
    };
    let mut count = vec![0.0; g.n_cells()];
    for k in 0..n {
        count[cell_of(&g, p.x[k], p.y[k])] += 1.0;
    }
    let (mut w, mut out) = (vec![0.0; g.n_cells()], vec![0.0; g.n_cells()]);
    {
        let (q, mass) = (&m.alpha_s_raw.data, &count);
        let weights = minimum_us(2000, || sm.weights(black_box(&count), &mut w));
        let extensive = minimum_us(2000, || sm.extensive(&w, black_box(q), &mut out));
        let mut y = q.clone();
        let adjoint = minimum_us(2000, || {
            y.copy_from_slice(q);
            sm.extensive_adjoint(&w, black_box(&mut y), &mut out)
        });
        let intensive = minimum_us(2000, || sm.intensive(&w, mass, black_box(q), &mut out));
        eprintln!(
            "smoothing one by one, min: weights {weights:.1} µs, extensive {extensive:.1}, \
             transpose {adjoint:.1}, intensive {intensive:.1}"
        );
    }
    group.bench_function("smoothing_weights_and_one_field_67x133_cells", |bch| {
        bch.iter(|| {
            sm.weights(&count, &mut w);
            sm.extensive(&w, &m.alpha_s_raw.data, &mut out);
            black_box(out[0])
        })
    });
    let y: Vec<f64> = (0..g.n_cells()).map(|c| (c % 17) as f64 - 8.0).collect();
    sm.weights(&count, &mut w);
    let mut yy = y.clone();
    group.bench_function("smoothing_transpose_one_field_67x133_cells", |bch| {
        bch.iter(|| {
            yy.copy_from_slice(&y);
            sm.extensive_adjoint(&w, &mut yy, &mut out);
            black_box(out[0])
        })
    });

    // The re-sort is parallel: it runs on a worker of a pool of RAYON_NUM_THREADS
    // threads (all the processors by default), as in a step. Called from outside one,
    // each of its parallel loops would be handed to the pool and waited for.
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let mut scratch = SortScratch::default();
    group.bench_function("sort_by_cell_89k_parcels_10_steps_after_the_last", |bch| {
        bch.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let mut q = p.clone();
                total += pool.install(|| {
                    let start = Instant::now();
                    q.sort_by_cell(&g, &mut scratch);
                    start.elapsed()
                });
            }
            total
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
