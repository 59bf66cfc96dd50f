//! Unit tests of the DDPM's grid passes: the pressure gradient per cell, and the
//! conduction of Θ_p with the parcels held still.

use super::*;

/// The per-cell pressure gradient is the cell-by-cell formula bit for bit: the mean
/// of the two face gradients on each axis, a boundary face taking its inner
/// neighbour's, on a random pressure, periodic, walled on the sides and walled all
/// round.
#[test]
fn pressure_gradient_is_the_cell_by_cell_formulas() {
    let (nx, ny) = (9, 7);
    let g = Grid::new(nx, ny, 0.009, 0.014);
    let mut rng = Stream::new(3, Purpose::InitialPositions, 0);
    let mut p = CellField::new(&g, 0.0);
    p.data.iter_mut().for_each(|v| *v = rng.uniform() - 0.5);
    let g_mean = 0.37;
    for bc in Boundaries::three_kinds() {
        let (mut px, mut py) = (vec![0.0; nx * ny], vec![0.0; nx * ny]);
        cell_pressure_gradient(&g, &bc, &p, g_mean, [&mut px, &mut py]);
        for j in 0..ny {
            for i in 0..nx {
                let gx = |i: usize| {
                    let (e, w) = face_cells(i, nx, bc.periodic_x());
                    (p.at(e, j) - p.at(w, j)) / g.dx
                };
                let gy = |j: usize| {
                    let (n, s) = face_cells(j, ny, bc.periodic_y());
                    (p.at(i, n) - p.at(i, s)) / g.dy - g_mean
                };
                let c = g.cell(i, j);
                assert_eq!(
                    px[c].to_bits(),
                    (0.5 * (gx(i) + gx(i + 1))).to_bits(),
                    "{bc:?} x {i} {j}"
                );
                assert_eq!(
                    py[c].to_bits(),
                    (0.5 * (gy(j) + gy(j + 1))).to_bits(),
                    "{bc:?} y {i} {j}"
                );
            }
        }
    }
}

/// Conduction alone, with the parcels held where they are (a Θ wave among free
/// parcels drives a granular sound wave, faster than it conducts): the grid passes
/// and the Θ_p update of [`Ddpm::step`], without the gas and the push.
fn conduct_in_place(m: &mut Ddpm, dt: f64) {
    m.deposit();
    m.smooth();
    m.ktgf_terms(dt);
    m.drag_coupling(dt);
    let inputs =
        theta_inputs(m.ktgf.as_ref(), &m.ktgf_fields, &m.alpha_s.data, false).expect("a KTGF case");
    assert!(inputs.transported);
    let clips = passes::theta(&inputs, true, dt, &mut m.parcels, &mut m.chunks);
    assert_eq!(clips, 0);
}

/// The decay rate of a small Θ wave, Θ = Θ₀(1 + A sin kx), one wavelength over `nx`
/// cells (two rows), conducted for `steps` steps of `dt` among 4 parcels a cell at
/// rest (α_s = 0.1, restitution 1 and no drag, so that nothing but the conduction
/// moves Θ): −ln(amplitude ratio)/t, with the amplitude the projection of the cells'
/// Θ on sin kx. Also returns the continuum's k_Θ k²/C, C = 1.5 α_s ρ_p.
fn theta_wave_rate(nx: usize, dt_fraction: f64, steps: usize) -> (f64, f64, f64) {
    let h = 0.0015;
    let text = format!(
        "[case]\nname = \"conduction\"\nmodel = \"ddpm\"\nseed = 1\n\
         [grid]\nlx = {lx}\nly = {ly}\nnx = {nx}\nny = 2\n\
         [boundaries]\nleft = {{ type = \"periodic\" }}\nright = {{ type = \"periodic\" }}\n\
         bottom = {{ type = \"periodic\" }}\ntop = {{ type = \"periodic\" }}\n\
         [time]\ndt = 1e-4\nend = 1.0\n[physics]\ngravity = [0.0, 0.0]\n\
         [gas]\nsuperficial_velocity = 0.0\n\
         [solids]\nvolume_fraction = 0.1\ndrag = \"none\"\nsmoothing_min_parcels = 1\n\
         [ktgf]\nvariant = \"transport-full\"\nrestitution = 1.0\n",
        lx = nx as f64 * h,
        ly = 2.0 * h
    );
    let case = crate::io::case::Case::from_str(&text, "conduction.toml", &[]).unwrap();
    let (alpha, theta0, amp, d, rho) = (0.1, 0.02, 1e-4, 100e-6, 1500.0);
    let k = 2.0 * std::f64::consts::PI / (nx as f64 * h);
    let per = 2;
    let weight = alpha * h * h / ((per * per) as f64 * std::f64::consts::PI / 6.0 * d * d * d);
    let mut parcels = Parcels::default();
    for j in 0..2 * per {
        for i in 0..nx * per {
            let cell_x = ((i / per) as f64 + 0.5) * h;
            parcels.push(NewParcel {
                x: (i as f64 + 0.5) * h / per as f64,
                y: (j as f64 + 0.5) * h / per as f64,
                u: 0.0,
                v: 0.0,
                d,
                rho,
                weight,
                theta: theta0 * (1.0 + amp * (k * cell_x).sin()),
                tag: 0,
                id: (j * nx * per + i) as u64,
            });
        }
    }
    let mut m = crate::io::setup::ddpm(&case, Some(parcels));
    let amplitude = |m: &Ddpm| {
        let p = &m.parcels;
        let s: f64 = (0..p.len())
            .map(|l| (p.theta[l] - theta0) * (k * ((p.x[l] / h).floor() + 0.5) * h).sin())
            .sum();
        2.0 * s / p.len() as f64
    };
    let k_theta = case
        .ktgf
        .as_ref()
        .unwrap()
        .settings
        .closures
        .conductivity(alpha, theta0);
    let continuum = k_theta * k * k / (1.5 * alpha * rho);
    let dt = dt_fraction / continuum;
    let a0 = amplitude(&m);
    for _ in 0..steps {
        conduct_in_place(&mut m, dt);
    }
    let rate = -(amplitude(&m) / a0).ln() / (steps as f64 * dt);
    (rate, continuum, dt)
}

/// The conduction of Θ_p against the continuum's decay of a sinusoid, e^{−k_Θ k² t/C}.
/// The update takes the inflow from the neighbours at tⁿ and the outflow at tⁿ⁺¹, so a
/// mode's factor a step is (1 + 2λ_x cos kh + 2λ_y)/(1 + 2λ_x + 2λ_y), λ = Δt k_Θ/(C h²):
/// first order in the step, with an error about 2λ_x + 2λ_y relative, large wherever
/// Δt k_Θ/(C h²) is not small. In time, on 32 cells a wavelength, steps of 4, 2 and
/// 1 × 10⁻⁴ of the decay time: the error against the semi-discrete rate
/// k_Θ 4 sin²(kh/2)/(C h²) falls at order 1 and the rate is the factor's to 1e-6. In
/// the grid, at λ = 1e-5 (its time error 4e-5): the error against the continuum falls
/// at order 2 (1 − 4 sin²(kh/2)/(kh)² ≈ (kh)²/12), within 0.1 both. A factor 2 in the
/// face conductivity or the heat capacity fails them.
#[test]
fn theta_conduction_decays_a_sinusoid_at_first_order_in_time_second_in_space() {
    let nx = 32;
    let kh = 2.0 * std::f64::consts::PI / nx as f64;
    let semi_discrete = (2.0 * (kh / 2.0).sin() / kh).powi(2);
    let mut time_errors = vec![];
    for f in [4e-4, 2e-4, 1e-4] {
        // Over a decay of 0.1 of the amplitude's e-folding.
        let (rate, continuum, dt) = theta_wave_rate(nx, f, (0.1 / f).round() as usize);
        let lam = f / (kh * kh);
        let factor = (1.0 + 2.0 * lam * kh.cos() + 2.0 * lam) / (1.0 + 4.0 * lam);
        let closed_form = -factor.ln() / dt;
        assert!(
            (rate / closed_form - 1.0).abs() < 1e-6,
            "{rate} against {closed_form}"
        );
        time_errors.push((rate / continuum - semi_discrete).abs() / semi_discrete);
    }
    let grid_errors: Vec<f64> = [8usize, 16, 32]
        .iter()
        .map(|&nx| {
            let kh = 2.0 * std::f64::consts::PI / nx as f64;
            let f = 1e-5 * kh * kh;
            let (rate, continuum, _) = theta_wave_rate(nx, f, (0.01 / f).round() as usize);
            (rate - continuum).abs() / continuum
        })
        .collect();
    let order = |e: &[f64]| [(e[0] / e[1]).log2(), (e[1] / e[2]).log2()];
    println!(
        "Θ conduction: time errors {time_errors:.3?} (orders {:.3?}), grid errors \
         {grid_errors:.3?} (orders {:.3?})",
        order(&time_errors),
        order(&grid_errors)
    );
    for o in order(&time_errors) {
        assert!((o - 1.0).abs() < 0.1, "time {time_errors:?}");
    }
    for o in order(&grid_errors) {
        assert!((o - 2.0).abs() < 0.1, "grid {grid_errors:?}");
    }
}
