//! Verification of the gas solver against analytic solutions and conservation laws.

use ddpm::boundary::{Boundaries, Boundary};
use ddpm::fields::{CellField, XFaceField, YFaceField};
use ddpm::grid::Grid;
use ddpm::models::gas::{
    Coupling, GasSettings, GasSolver, MeanPressureGradient, TimeScheme, face_alpha_x, face_alpha_y,
};
use std::f64::consts::PI;

/// Taylor–Green vortex u = U sin x cos y e^{−2νt}, v = −U cos x sin y e^{−2νt} on
/// [0, 2π]²; returns (L2 velocity error at T, kinetic-energy decay rate).
fn taylor_green(n: usize, dt: f64, t_end: f64) -> (f64, f64) {
    let (gas, _, rate) = taylor_green_run(n, dt, t_end, 0.05, 1.0, TimeScheme::SecondOrder);
    (gas, rate)
}

/// Runs the vortex; returns (L2 error against the exact solution, the final u field,
/// the kinetic-energy decay rate).
fn taylor_green_run(
    n: usize,
    dt: f64,
    t_end: f64,
    mu: f64,
    amp: f64,
    scheme: TimeScheme,
) -> (f64, Vec<f64>, f64) {
    let rho = 1.0;
    let nu = mu / rho;
    let grid = Grid::new(n, n, 2.0 * PI, 2.0 * PI);
    let settings = GasSettings {
        density: rho,
        viscosity: mu,
        gravity: [0.0, 0.0],
        time_scheme: scheme,
        pressure_tolerance: 1e-12,
        momentum_tolerance: 1e-12,
        ..GasSettings::default()
    };
    let alpha = CellField::new(&grid, 1.0);
    let mut gas = GasSolver::new(
        grid.clone(),
        Boundaries::periodic(),
        settings,
        alpha.clone(),
    );
    gas.set_velocity(
        XFaceField::from_fn(&grid, |x, y| amp * x.sin() * y.cos()),
        YFaceField::from_fn(&grid, |x, y| -amp * x.cos() * y.sin()),
    );
    let coupling = Coupling::none(&grid);
    let energy = |g: &GasSolver| -> f64 {
        g.u.data
            .iter()
            .take((n + 1) * n)
            .map(|v| v * v)
            .sum::<f64>()
            + g.v.data.iter().map(|v| v * v).sum::<f64>()
    };
    let e0 = energy(&gas);
    let steps = (t_end / dt).round() as usize;
    for _ in 0..steps {
        gas.step(dt, &alpha, &coupling).unwrap();
    }
    let t = steps as f64 * dt;
    let decay = (-2.0 * nu * t).exp();
    let mut err2 = 0.0;
    let mut norm2 = 0.0;
    for j in 0..n {
        for i in 0..n {
            let (x, y) = grid.xface_center(i, j);
            let ue = amp * x.sin() * y.cos() * decay;
            err2 += (gas.u.at(i, j) - ue).powi(2);
            let (x, y) = grid.yface_center(i, j);
            let ve = -amp * x.cos() * y.sin() * decay;
            err2 += (gas.v.at(i, j) - ve).powi(2);
            norm2 += ue * ue + ve * ve;
        }
    }
    // Energy over the faces (the seam rows counted on both sides cancel in the ratio).
    let rate = -(energy(&gas) / e0).ln() / t;
    ((err2 / norm2).sqrt(), gas.u.data.clone(), rate)
}

/// The temporal order of the two implicit schemes, from the Taylor–Green vortex on a
/// fixed grid at Re = 2e-3 (amplitude 1e-3), so that the viscous decay dominates and
/// the limiter of the convection scheme never acts (λΔt = 0.05 … 0.0125). The
/// reference is the exact solution of the space-discrete equations: the vortex is an
/// eigenmode of the MAC Laplacian with eigenvalue λ_h = 2 (2 − 2 cos h)/h², so its
/// amplitude decays as e^{−ν λ_h t}; the amplitude error must fall as Δt^p.
#[test]
fn time_schemes_are_first_and_second_order() {
    let (n, mu, t_end) = (32usize, 0.5, 1.0);
    let h = 2.0 * PI / n as f64;
    let lambda_h = 2.0 * (2.0 - 2.0 * h.cos()) / (h * h);
    let exact = (-mu * lambda_h * t_end).exp();
    let grid = Grid::new(n, n, 2.0 * PI, 2.0 * PI);
    let u0 = XFaceField::from_fn(&grid, |x, y| x.sin() * y.cos());
    let amplitude = |u: &[f64]| {
        let (mut uu, mut u0u0) = (0.0, 0.0);
        for j in 0..n {
            for i in 0..n {
                uu += u[i + (n + 1) * j] * u0.at(i, j);
                u0u0 += u0.at(i, j) * u0.at(i, j);
            }
        }
        uu / u0u0
    };
    for (scheme, lo, hi) in [
        (TimeScheme::FirstOrder, 0.9, 1.1),
        (TimeScheme::SecondOrder, 1.85, 2.2),
    ] {
        let errs: Vec<f64> = [0.05, 0.025, 0.0125]
            .iter()
            .map(|&dt| {
                (amplitude(&taylor_green_run(n, dt, t_end, mu, 1e-3, scheme).1) / 1e-3 - exact)
                    .abs()
            })
            .collect();
        let (o1, o2) = ((errs[0] / errs[1]).log2(), (errs[1] / errs[2]).log2());
        println!("{scheme:?}: amplitude errors {errs:?}, temporal orders {o1:.3} {o2:.3}");
        assert!(
            o1 > lo && o1 < hi && o2 > lo && o2 < hi,
            "{scheme:?}: observed temporal orders {o1:.3}, {o2:.3}"
        );
    }
}

/// Between free-slip walls a uniform stream feels no shear: it stays uniform, and the
/// mean pressure gradient carries exactly the weight of the gas.
#[test]
fn free_slip_walls_carry_a_plug_flow() {
    let grid = Grid::new(16, 12, 0.02, 0.03);
    let bcs = Boundaries {
        left: Boundary::FreeSlipWall,
        right: Boundary::FreeSlipWall,
        ..Boundaries::periodic()
    };
    let settings = GasSettings {
        mean_pressure_gradient: MeanPressureGradient::SuperficialVelocity(0.3),
        ..GasSettings::default()
    };
    let alpha = CellField::new(&grid, 1.0);
    let mut gas = GasSolver::new(grid.clone(), bcs, settings, alpha.clone());
    gas.set_velocity(XFaceField::new(&grid, 0.0), YFaceField::new(&grid, 0.3));
    for _ in 0..50 {
        gas.step(1e-3, &alpha, &Coupling::none(&grid)).unwrap();
    }
    assert!(
        gas.v.data.iter().all(|v| (v - 0.3).abs() < 1e-12),
        "not uniform"
    );
    assert!(gas.u.max_abs() < 1e-12);
    let weight = 1.225 * 9.81;
    assert!(
        (gas.g_mean - weight).abs() < 1e-9 * weight,
        "G = {}",
        gas.g_mean
    );
}

#[test]
fn taylor_green_decay_rate_and_second_order_convergence() {
    let nu = 0.05;
    // Δt ∝ h (CFL 0.25 on every grid), so the observed order is that of space and time
    // together; both are second order.
    let grids = [16usize, 32, 64];
    let errs: Vec<(f64, f64)> = grids
        .iter()
        .map(|&n| taylor_green(n, 0.25 * (2.0 * PI / n as f64), 1.0))
        .collect();
    let o1 = (errs[0].0 / errs[1].0).log2();
    let o2 = (errs[1].0 / errs[2].0).log2();
    println!("errors {errs:?}, orders {o1:.3} {o2:.3}");
    assert!(o2 >= 1.8 && o1 >= 1.8, "observed orders {o1:.3}, {o2:.3}");
    // Kinetic energy decays as e^{−4νt}: rate 4ν = 0.2. The finest grid holds it to
    // 0.5 % (its velocity error is ~1e-3 of the amplitude).
    let rate = errs[2].1;
    assert!(
        (rate - 4.0 * nu).abs() < 0.005 * 4.0 * nu,
        "decay rate {rate} vs {}",
        4.0 * nu
    );
}

/// Plane Poiseuille flow between no-slip walls at x = 0 and x = W, periodic in y,
/// held at a superficial velocity U by G: v(x) = 6 U ξ (1 − ξ), ξ = x/W, and
/// G = 12 μ U / W² + ρ g.
#[test]
fn plane_poiseuille_profile_and_pressure_gradient() {
    let (w, h, nx, ny) = (0.01, 0.02, 32, 8);
    let (rho, mu, u_mean, g) = (1.225, 1.7894e-5, 0.1, 9.81);
    let grid = Grid::new(nx, ny, w, h);
    let bcs = Boundaries {
        left: Boundary::NoSlipWall,
        right: Boundary::NoSlipWall,
        ..Boundaries::periodic()
    };
    let settings = GasSettings {
        density: rho,
        viscosity: mu,
        gravity: [0.0, -g],
        mean_pressure_gradient: MeanPressureGradient::SuperficialVelocity(u_mean),
        ..GasSettings::default()
    };
    let alpha = CellField::new(&grid, 1.0);
    let mut gas = GasSolver::new(grid.clone(), bcs, settings, alpha.clone());
    let coupling = Coupling::none(&grid);
    let dt = 0.05;
    for _ in 0..500 {
        let r = gas.step(dt, &alpha, &coupling).unwrap();
        assert!((r.superficial_velocity - u_mean).abs() < 1e-12 * u_mean);
    }
    let peak = 1.5 * u_mean;
    let mut worst = 0.0f64;
    for i in 0..nx {
        let xi = (i as f64 + 0.5) / nx as f64;
        let exact = 6.0 * u_mean * xi * (1.0 - xi);
        for j in 0..ny {
            worst = worst.max((gas.v.at(i, j) - exact).abs());
        }
        // No cross flow, to the momentum solve's tolerance (1e-7 of its right-hand
        // side): the Gauss–Seidel sweeps of its preconditioner run from one wall to the
        // other, so its residual is not mirror-symmetric and leaves a cross flow of a
        // few 1e-9 m/s, 2e-8 of the peak.
        assert!(
            gas.u.at(i, 3).abs() < 1e-7 * peak,
            "cross flow {} at {i}",
            gas.u.at(i, 3)
        );
    }
    // The wall treatment is second order: the error is O((Δx/W)²) ≈ 1e-3 of the peak.
    println!("max profile error {:.3e} of the peak", worst / peak);
    assert!(worst < 2e-3 * peak, "profile error {worst}");
    let g_exact = 12.0 * mu * u_mean / (w * w) + rho * g;
    assert!(
        (gas.g_mean - g_exact).abs() < 2e-3 * g_exact,
        "G = {} vs {g_exact}",
        gas.g_mean
    );
}

/// The discrete gas continuity, recomputed from the public fields after a step whose
/// α_g history is `hist` (newest last), with BDF coefficients `c`: the largest cell
/// residual |∇·(α u) + ∂α/∂t|, the 2-norm of the flux magnitudes ‖(|α u| summed over
/// the faces)/h‖₂ the pressure solve's tolerance is relative to, and the storage
/// Σ V ∂α/∂t.
fn continuity_residual(
    gas: &GasSolver,
    bcs: &Boundaries,
    hist: &[CellField],
    (c0, c1, c2): (f64, f64, f64),
    dt: f64,
) -> (f64, f64, f64) {
    let grid = &gas.grid;
    let n = hist.len() - 1;
    let (cur, prev, prev2) = (&hist[n], &hist[n - 1], &hist[n.saturating_sub(2)]);
    let (mut worst, mut scale2, mut storage) = (0.0f64, 0.0f64, 0.0);
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let flux_x = |ii| face_alpha_x(cur, grid, bcs, ii, j) * gas.u.at(ii, j);
            let flux_y = |jj| face_alpha_y(cur, grid, bcs, i, jj) * gas.v.at(i, jj);
            let div = (flux_x(i + 1) - flux_x(i)) / grid.dx + (flux_y(j + 1) - flux_y(j)) / grid.dy;
            let mag = (flux_x(i + 1).abs() + flux_x(i).abs()) / grid.dx
                + (flux_y(j + 1).abs() + flux_y(j).abs()) / grid.dy;
            scale2 += mag * mag;
            let dadt = (c0 * cur.at(i, j) + c1 * prev.at(i, j) + c2 * prev2.at(i, j)) / dt;
            worst = worst.max((div + dadt).abs());
            storage += grid.cell_volume() * dadt;
        }
    }
    (worst, scale2.sqrt(), storage)
}

/// A prescribed, moving α_g wave (total gas volume conserved): the discrete gas
/// continuity equation holds in every cell to the solver tolerance, every step, with
/// the residual computed here from the public fields, and ⟨α_g v⟩ equals its target.
#[test]
fn continuity_holds_with_a_prescribed_moving_volume_fraction() {
    for scheme in [TimeScheme::FirstOrder, TimeScheme::SecondOrder] {
        let (nx, ny) = (30, 60);
        let grid = Grid::new(nx, ny, 0.05, 0.1);
        let bcs = Boundaries::periodic();
        let target = 5.0;
        let settings = GasSettings {
            time_scheme: scheme,
            mean_pressure_gradient: MeanPressureGradient::SuperficialVelocity(target),
            pressure_tolerance: 1e-12,
            ..GasSettings::default()
        };
        let alpha_at = |t: f64| {
            CellField::from_fn(&grid, |x, y| {
                1.0 - 0.2
                    - 0.15 * (2.0 * PI * x / 0.05).sin() * (2.0 * PI * (y - 0.5 * t) / 0.1).sin()
            })
        };
        let mut gas = GasSolver::new(grid.clone(), bcs, settings, alpha_at(0.0));
        let mut coupling = Coupling::none(&grid);
        // A drag toward solids moving down, so that K enters the projection.
        coupling.k_x.data.iter_mut().for_each(|k| *k = 300.0);
        coupling.k_y.data.iter_mut().for_each(|k| *k = 300.0);
        coupling.us_y.data.iter_mut().for_each(|v| *v = -0.5);
        let dt = 2e-4;
        let mut hist = vec![alpha_at(0.0)];
        for n in 1..=40 {
            let next = alpha_at(n as f64 * dt);
            let report = gas.step(dt, &next, &coupling).unwrap();
            hist.push(next);
            let bdf = if scheme == TimeScheme::SecondOrder && n > 1 {
                (1.5, -2.0, 0.5)
            } else {
                (1.0, -1.0, 0.0)
            };
            let cur = &hist[n];
            // The pressure solve is converged to ‖r‖₂ ≤ tol · ‖flux magnitudes / h‖₂
            // (tol = 1e-12); the max-norm residual is bounded by the 2-norm.
            let (worst, scale, _) = continuity_residual(&gas, &bcs, &hist, bdf, dt);
            assert!(
                worst < 1e-11 * scale,
                "{scheme:?} step {n}: residual {worst:.3e}, scale {scale:.3e}"
            );
            assert!(report.continuity_residual < 1e-11 * scale);
            assert!((report.superficial_velocity - target).abs() < 1e-12 * target);
            // The superficial velocity from the public fields agrees.
            let mut s = 0.0;
            for j in 0..ny {
                for i in 0..nx {
                    s += face_alpha_y(cur, &grid, &bcs, i, j) * gas.v.at(i, j);
                }
            }
            assert!((s / (nx * ny) as f64 - target).abs() < 1e-12 * target);
        }
    }
}

/// Developing flow in a channel: uniform inflow through the bottom, a pressure outlet
/// at the top, no-slip side walls. What enters leaves, and far downstream the profile
/// is the Poiseuille parabola (entrance length ≈ 0.05 Re W = 0.2 W at Re = 4).
#[test]
fn channel_with_inlet_and_outlet() {
    let (w, h, nx, ny) = (0.01, 0.04, 20, 80);
    let (rho, mu) = (1.0, 1e-3);
    let u_in = 0.4; // Re = ρ U W / μ = 4
    let grid = Grid::new(nx, ny, w, h);
    let bcs = Boundaries {
        left: Boundary::NoSlipWall,
        right: Boundary::NoSlipWall,
        bottom: Boundary::VelocityInlet {
            velocity: [0.0, u_in],
        },
        top: Boundary::PressureOutlet { pressure: 0.0 },
        ..Boundaries::periodic()
    };
    let settings = GasSettings {
        density: rho,
        viscosity: mu,
        gravity: [0.0, 0.0],
        ..GasSettings::default()
    };
    let alpha = CellField::new(&grid, 1.0);
    let mut gas = GasSolver::new(grid.clone(), bcs, settings, alpha.clone());
    let coupling = Coupling::none(&grid);
    for _ in 0..400 {
        gas.step(2e-3, &alpha, &coupling).unwrap();
    }
    let outflow: f64 = (0..nx).map(|i| gas.v.at(i, ny)).sum::<f64>() / nx as f64;
    assert!((outflow - u_in).abs() < 1e-9 * u_in, "outflow {outflow}");
    let j = ny - 10;
    let mut worst = 0.0f64;
    for i in 0..nx {
        let xi = (i as f64 + 0.5) / nx as f64;
        worst = worst.max((gas.v.at(i, j) - 6.0 * u_in * xi * (1.0 - xi)).abs());
    }
    assert!(worst < 0.01 * 1.5 * u_in, "profile error {worst}");
}

/// The discrete momentum balance of the gas holds to round-off in a periodic domain
/// (convective and viscous fluxes telescope): over one BDF1 step,
/// Σ_f V (ρα^{n+1}u^{n+1} − ρα^n u^n)/Δt = Σ_f V [−α ∂p/∂n + αρg + α G ŷ + K (u_s − u)]^{n+1},
/// whatever the linear-solver tolerances.
#[test]
fn gas_momentum_changes_only_by_the_forces() {
    let (nx, ny) = (24, 40);
    let grid = Grid::new(nx, ny, 0.04, 0.08);
    let bcs = Boundaries::periodic();
    let settings = GasSettings {
        time_scheme: TimeScheme::FirstOrder,
        mean_pressure_gradient: MeanPressureGradient::SuperficialVelocity(2.0),
        // Loose on purpose: the balance must not depend on them.
        momentum_tolerance: 1e-3,
        pressure_tolerance: 1e-6,
        ..GasSettings::default()
    };
    let alpha_at = |t: f64| {
        CellField::from_fn(&grid, |x, y| {
            0.75 - 0.2 * (2.0 * PI * x / 0.04).cos() * (2.0 * PI * (y - t) / 0.08).sin()
        })
    };
    let mut gas = GasSolver::new(grid.clone(), bcs, settings, alpha_at(0.0));
    gas.set_velocity(
        XFaceField::from_fn(&grid, |_, y| 0.3 * (2.0 * PI * y / 0.08).sin()),
        YFaceField::from_fn(&grid, |x, _| 2.0 + 0.5 * (2.0 * PI * x / 0.04).cos()),
    );
    let mut c = Coupling::none(&grid);
    c.k_x = XFaceField::from_fn(&grid, |x, y| 500.0 + 400.0 * (x * 100.0 + y * 37.0).sin());
    c.k_y = YFaceField::from_fn(&grid, |x, y| 500.0 + 400.0 * (x * 53.0 - y * 71.0).cos());
    c.us_x = XFaceField::from_fn(&grid, |_, y| 0.1 * (y * 90.0).cos());
    c.us_y = YFaceField::from_fn(&grid, |x, _| -0.4 + 0.2 * (x * 150.0).sin());
    let dt = 5e-4;
    let rho = gas.settings.density;
    let g = gas.settings.gravity;
    let vol = grid.cell_volume();
    let mut alpha_old = alpha_at(0.0);
    for n in 1..=5 {
        let alpha_new = alpha_at(n as f64 * dt);
        let (u0, v0) = (gas.u.clone(), gas.v.clone());
        gas.step(dt, &alpha_new, &c).unwrap();
        let p = |i: usize, j: usize| gas.p.at(i % nx, j % ny);
        let (mut lhs, mut rhs, mut scale) = ([0.0; 2], [0.0; 2], 0.0f64);
        for j in 0..ny {
            for i in 0..nx {
                let (a1, a0) = (
                    face_alpha_x(&alpha_new, &grid, &bcs, i, j),
                    face_alpha_x(&alpha_old, &grid, &bcs, i, j),
                );
                let u = gas.u.at(i, j);
                lhs[0] += vol * rho * (a1 * u - a0 * u0.at(i, j)) / dt;
                let dpdx = (p(i + nx, j) - p(i + nx - 1, j)) / grid.dx;
                let terms = [
                    -a1 * dpdx,
                    a1 * rho * g[0],
                    c.k_x.at(i, j) * (c.us_x.at(i, j) - u),
                ];
                rhs[0] += vol * terms.iter().sum::<f64>();
                scale = scale.max(vol * rho * a1 * u.abs() / dt);
                let (a1, a0) = (
                    face_alpha_y(&alpha_new, &grid, &bcs, i, j),
                    face_alpha_y(&alpha_old, &grid, &bcs, i, j),
                );
                let v = gas.v.at(i, j);
                lhs[1] += vol * rho * (a1 * v - a0 * v0.at(i, j)) / dt;
                let dpdy = (p(i, j + ny) - p(i, j + ny - 1)) / grid.dy;
                let terms = [
                    -a1 * dpdy,
                    a1 * rho * g[1],
                    a1 * gas.g_mean,
                    c.k_y.at(i, j) * (c.us_y.at(i, j) - v),
                ];
                rhs[1] += vol * terms.iter().sum::<f64>();
                scale = scale.max(vol * rho * a1 * v.abs() / dt);
            }
        }
        for d in 0..2 {
            // Round-off of sums of ~2000 terms of size `scale`.
            assert!(
                (lhs[d] - rhs[d]).abs() < 1e-11 * scale * (nx * ny) as f64,
                "step {n}, component {d}: {} vs {}",
                lhs[d],
                rhs[d]
            );
        }
        alpha_old = alpha_new;
    }
}

/// A bottom side split wall–inlet–wall (a patch of gas inlet over x ∈ [0.006, 0.014) m of
/// a 0.02 m side: the four faces whose centres lie on it), walls left and right and an
/// outlet at the top:
/// the patch's faces carry its velocity and the walls' none, and the gas leaves through
/// the top exactly at the rate the patch lets it in, every step (incompressible, α = 1:
/// Σ_top v Δx = v_in · 4Δx to the pressure solve's tolerance, 1e-10 relative). The x
/// velocity is not zero (the jet spreads).
#[test]
fn a_wall_inlet_wall_side_lets_in_the_patchs_flux() {
    use ddpm::boundary::Patch;
    let grid = Grid::new(10, 20, 0.02, 0.04);
    let v_in = 0.4;
    let bcs = Boundaries {
        left: Boundary::NoSlipWall,
        right: Boundary::NoSlipWall,
        bottom: Boundary::NoSlipWall,
        top: Boundary::PressureOutlet { pressure: 0.0 },
        ..Boundaries::periodic()
    }
    .with_patch(Patch {
        side: ddpm::boundary::Side::Bottom,
        start: 0.006,
        end: 0.014,
        gas: Boundary::VelocityInlet {
            velocity: [0.0, v_in],
        },
        solids: None,
    });
    let settings = GasSettings {
        gravity: [0.0, 0.0],
        ..GasSettings::default()
    };
    let alpha = CellField::new(&grid, 1.0);
    let mut gas = GasSolver::new(grid.clone(), bcs, settings, alpha.clone());
    let on_patch = |i: usize| (3..=6).contains(&i);
    for _ in 0..40 {
        gas.step(1e-3, &alpha, &Coupling::none(&grid)).unwrap();
        for i in 0..grid.nx {
            let want = if on_patch(i) { v_in } else { 0.0 };
            assert_eq!(gas.v.at(i, 0), want, "bottom face {i}");
        }
        let inflow: f64 = (0..grid.nx).map(|i| gas.v.at(i, 0) * grid.dx).sum();
        let outflow: f64 = (0..grid.nx).map(|i| gas.v.at(i, grid.ny) * grid.dx).sum();
        assert!((inflow - v_in * 4.0 * grid.dx).abs() < 1e-15);
        assert!(
            (outflow - inflow).abs() < 1e-9 * inflow,
            "out {outflow:e} against in {inflow:e}"
        );
    }
    assert!(gas.u.max_abs() > 1e-3 * v_in, "the jet spreads");
}

/// The Poiseuille flow's wall friction on three grids: the part of G the walls take,
/// G − ρg, against 12 μU/W², and the profile against the parabola, for 8, 16 and 32
/// cells across. The mirrored ghost of a no-slip wall is second order: expected order 2
/// (within 0.2) for both, and on 32 cells the friction within 0.2 % — a 1 % error in the
/// wall shear would fail it. (Gravity off, so that G is the friction alone.)
#[test]
fn poiseuille_wall_friction_converges_at_second_order() {
    let (w, h) = (0.01, 0.01);
    let (rho, mu, u_mean) = (1.225, 1.7894e-5, 0.1);
    let friction = 12.0 * mu * u_mean / (w * w);
    let errors: Vec<(f64, f64)> = [8usize, 16, 32]
        .iter()
        .map(|&nx| {
            let grid = Grid::new(nx, 4, w, h);
            let bcs = Boundaries {
                left: Boundary::NoSlipWall,
                right: Boundary::NoSlipWall,
                ..Boundaries::periodic()
            };
            let settings = GasSettings {
                density: rho,
                viscosity: mu,
                gravity: [0.0, 0.0],
                mean_pressure_gradient: MeanPressureGradient::SuperficialVelocity(u_mean),
                ..GasSettings::default()
            };
            let alpha = CellField::new(&grid, 1.0);
            let mut gas = GasSolver::new(grid.clone(), bcs, settings, alpha.clone());
            for _ in 0..1500 {
                gas.step(0.05, &alpha, &Coupling::none(&grid)).unwrap();
            }
            let profile = (0..nx)
                .map(|i| {
                    let xi = (i as f64 + 0.5) / nx as f64;
                    (gas.v.at(i, 1) - 6.0 * u_mean * xi * (1.0 - xi)).abs()
                })
                .fold(0.0, f64::max);
            (
                (gas.g_mean - friction).abs() / friction,
                profile / (1.5 * u_mean),
            )
        })
        .collect();
    let order = |k: usize, f: fn(&(f64, f64)) -> f64| (f(&errors[k]) / f(&errors[k + 1])).log2();
    let friction_orders = [order(0, |e| e.0), order(1, |e| e.0)];
    let profile_orders = [order(0, |e| e.1), order(1, |e| e.1)];
    println!(
        "Poiseuille: errors {errors:?}, friction orders {friction_orders:?}, profile orders {profile_orders:?}"
    );
    assert!(
        friction_orders
            .iter()
            .chain(&profile_orders)
            .all(|o| (o - 2.0).abs() < 0.2)
    );
    assert!(errors[2].0 < 2e-3, "friction off by {:.3e}", errors[2].0);
}

/// The gas volume budget of an open channel: a wall–inlet–wall bottom (the patch lets in
/// v_in over x ∈ [0.01, 0.03) m), a no-slip left wall, a free-slip right wall and a
/// pressure outlet on top, with a prescribed α_g that moves and whose total changes in
/// time, and a drag toward solids. Every step, with either time scheme, the discrete
/// continuity equation holds in every cell to the pressure solve's tolerance (as in the
/// periodic test above), and so the whole domain's budget closes:
/// Σ V ∂α/∂t (BDF) = Σ_bottom α v Δx − Σ_top α v Δx, to 1e-11 of the inflow. The inlet
/// faces carry exactly v_in, the walls exactly nothing.
#[test]
fn an_open_channel_keeps_its_gas_volume_budget() {
    use ddpm::boundary::{Patch, Side};
    for scheme in [TimeScheme::FirstOrder, TimeScheme::SecondOrder] {
        let (nx, ny, w, h) = (20, 40, 0.04, 0.08);
        let grid = Grid::new(nx, ny, w, h);
        let v_in = 1.5;
        let bcs = Boundaries {
            left: Boundary::NoSlipWall,
            right: Boundary::FreeSlipWall,
            bottom: Boundary::NoSlipWall,
            top: Boundary::PressureOutlet { pressure: 0.0 },
            ..Boundaries::periodic()
        }
        .with_patch(Patch {
            side: Side::Bottom,
            start: 0.01,
            end: 0.03,
            gas: Boundary::VelocityInlet {
                velocity: [0.0, v_in],
            },
            solids: None,
        });
        let settings = GasSettings {
            time_scheme: scheme,
            pressure_tolerance: 1e-12,
            ..GasSettings::default()
        };
        // The solids fill up (α_g falls by 0.5 %/ms) under a travelling wave.
        let alpha_at = |t: f64| {
            CellField::from_fn(&grid, |x, y| {
                0.85 - 5.0 * t - 0.1 * (PI * x / w).sin() * (2.0 * PI * (y - 0.6 * t) / h).sin()
            })
        };
        let mut gas = GasSolver::new(grid.clone(), bcs, settings, alpha_at(0.0));
        let mut coupling = Coupling::none(&grid);
        coupling.k_x =
            XFaceField::from_fn(&grid, |x, y| 400.0 + 300.0 * (x * 80.0 + y * 31.0).sin());
        coupling.k_y =
            YFaceField::from_fn(&grid, |x, y| 400.0 + 300.0 * (x * 47.0 - y * 63.0).cos());
        coupling.us_y = YFaceField::from_fn(&grid, |x, _| -0.3 + 0.2 * (x * 120.0).sin());
        let dt = 2e-4;
        let on_patch = |i: usize| {
            let x = (i as f64 + 0.5) * grid.dx;
            (0.01..0.03).contains(&x)
        };
        let mut hist = vec![alpha_at(0.0)];
        for n in 1..=30 {
            let next = alpha_at(n as f64 * dt);
            gas.step(dt, &next, &coupling).unwrap();
            hist.push(next);
            let bdf = if scheme == TimeScheme::SecondOrder && n > 1 {
                (1.5, -2.0, 0.5)
            } else {
                (1.0, -1.0, 0.0)
            };
            let cur = &hist[n];
            for i in 0..nx {
                assert_eq!(gas.v.at(i, 0), if on_patch(i) { v_in } else { 0.0 });
            }
            for j in 0..ny {
                assert_eq!(gas.u.at(0, j), 0.0);
                assert_eq!(gas.u.at(nx, j), 0.0);
            }
            let (worst, scale, storage) = continuity_residual(&gas, &bcs, &hist, bdf, dt);
            assert!(
                worst < 1e-11 * scale,
                "{scheme:?} step {n}: cell residual {worst:.3e}"
            );
            // Per unit depth: volumes are areas, fluxes are per metre of side.
            let side_flux = |j: usize| -> f64 {
                (0..nx)
                    .map(|i| face_alpha_y(cur, &grid, &bcs, i, j) * gas.v.at(i, j) * grid.dx)
                    .sum()
            };
            let (inflow, outflow) = (side_flux(0), side_flux(ny));
            assert!(
                (storage - (inflow - outflow)).abs() < 1e-11 * inflow,
                "{scheme:?} step {n}: storage {storage:e}, in {inflow:e}, out {outflow:e}"
            );
            // The domain fills with solids: more gas leaves than enters.
            assert!(outflow > inflow, "{scheme:?} step {n}");
        }
    }
}

/// The momentum budget of an open channel to the solvers' tolerance, both components:
/// periodic in x, a velocity inlet at the bottom that brings gas in with a tangential
/// velocity u_in, a pressure outlet at the top, a prescribed α_g that moves and whose
/// total changes, and a drag. Over one BDF1 step the interior fluxes telescope, so
///
/// ```text
/// Σ_f V (ρα¹u¹ − ρα⁰u⁰)/Δt = Σ_f V [−α¹ ∂p¹/∂x + α¹ρg_x + K(u_s − u¹)]
///     + Σ_bottom Δx [F u_in − 2 α_node μ (u − u_in)/Δy]     (inflow, the wall-like shear)
///     − Σ_top Δx [max(F, 0) u − α_node μ ∂v/∂x]            (outflow, the transpose stress)
/// ```
///
/// with F the node face's mass flux ½ Σ ρ α¹ vⁿ of the two y-faces beside it and, at the
/// boundary rows, u the predictor, u* = u¹ + (α¹/M) ∂(p¹ − p⁰)/∂x, M = ρα¹/Δt + K (the
/// predictor's fluxes are taken with the predictor). For v the budget runs over the inner
/// faces, and the fluxes through the cell centres of the first and last rows remain:
/// upwind convection, diffusion, deferred correction and the transpose and dilatation
/// stress, with the inlet's v_in and the outlet's vⁿ (fixed in the predictor's solve)
/// beyond them. Each balance holds to 1e-9 of its largest single term (the momentum solve
/// converged to 1e-13, the pressure's to 1e-12; observed 3e-13); leaving out any one
/// boundary term, taking the shear at u¹ for u*, the outlet's predictor for its vⁿ or a
/// central value for the upwind one moves it by 1e-6 to 3 times that term.
#[test]
fn an_open_channel_keeps_its_momentum_budget() {
    let (nx, ny, lx, ly) = (16, 24, 0.02, 0.03);
    let grid = Grid::new(nx, ny, lx, ly);
    let u_in = [0.3, 1.2];
    let bcs = Boundaries {
        bottom: Boundary::VelocityInlet { velocity: u_in },
        top: Boundary::PressureOutlet { pressure: 0.0 },
        ..Boundaries::periodic()
    };
    let settings = GasSettings {
        time_scheme: TimeScheme::FirstOrder,
        momentum_tolerance: 1e-13,
        pressure_tolerance: 1e-12,
        ..GasSettings::default()
    };
    let alpha_at = |t: f64| {
        CellField::from_fn(&grid, |x, y| {
            0.8 - 2.0 * t - 0.1 * (2.0 * PI * x / lx).sin() * (2.0 * PI * (y - 0.5 * t) / ly).sin()
        })
    };
    let mut gas = GasSolver::new(grid.clone(), bcs, settings, alpha_at(0.0));
    gas.set_velocity(
        XFaceField::from_fn(&grid, |x, y| {
            0.3 + 0.2 * (2.0 * PI * y / ly).sin() * (x * 300.0).cos()
        }),
        YFaceField::from_fn(&grid, |x, _| 1.2 + 0.3 * (2.0 * PI * x / lx).cos()),
    );
    let mut c = Coupling::none(&grid);
    c.k_x = XFaceField::from_fn(&grid, |x, y| 500.0 + 400.0 * (x * 100.0 + y * 37.0).sin());
    c.k_y = YFaceField::from_fn(&grid, |x, y| 500.0 + 400.0 * (x * 53.0 - y * 71.0).cos());
    c.us_x = XFaceField::from_fn(&grid, |_, y| 0.1 * (y * 90.0).cos());
    c.us_y = YFaceField::from_fn(&grid, |x, _| -0.4 + 0.2 * (x * 150.0).sin());
    let dt = 2e-4;
    let (rho, mu, gx) = (
        gas.settings.density,
        gas.settings.viscosity,
        gas.settings.gravity[0],
    );
    let vol = grid.cell_volume();
    let mut alpha_old = alpha_at(0.0);
    for n in 1..=5 {
        let alpha_new = alpha_at(n as f64 * dt);
        let (u0, v0, p0) = (gas.u.clone(), gas.v.clone(), gas.p.clone());
        gas.step(dt, &alpha_new, &c).unwrap();
        let a1 = |i: usize, j: usize| face_alpha_x(&alpha_new, &grid, &bcs, i % nx, j);
        let dpdx = |p: &CellField, i: usize, j: usize| {
            (p.at(i % nx, j) - p.at((i + nx - 1) % nx, j)) / grid.dx
        };
        let u_star = |i: usize, j: usize| {
            let m = rho * a1(i, j) / dt + c.k_x.at(i, j);
            gas.u.at(i, j) + a1(i, j) / m * (dpdx(&gas.p, i, j) - dpdx(&p0, i, j))
        };
        let (mut lhs, mut rhs, mut largest) = (0.0, 0.0, 0.0f64);
        let mut add = |sum: &mut f64, x: f64| {
            *sum += x;
            largest = largest.max(x.abs());
        };
        for j in 0..ny {
            for i in 0..nx {
                let u = gas.u.at(i, j);
                add(
                    &mut lhs,
                    vol * rho
                        * (a1(i, j) * u
                            - face_alpha_x(&alpha_old, &grid, &bcs, i, j) * u0.at(i, j))
                        / dt,
                );
                add(&mut rhs, -vol * a1(i, j) * dpdx(&gas.p, i, j));
                add(&mut rhs, vol * a1(i, j) * rho * gx);
                add(&mut rhs, vol * c.k_x.at(i, j) * (c.us_x.at(i, j) - u));
            }
        }
        // The node faces of the boundary rows: the mass flux of the two y-faces beside x-face i.
        let node_alpha =
            |i: usize, j: usize| 0.5 * (alpha_new.at((i + nx - 1) % nx, j) + alpha_new.at(i, j));
        let flux = |i: usize, j: usize| {
            let f = |ii: usize| rho * face_alpha_y(&alpha_new, &grid, &bcs, ii, j) * v0.at(ii, j);
            0.5 * (f((i + nx - 1) % nx) + f(i))
        };
        for i in 0..nx {
            let f = flux(i, 0);
            assert!(f > 0.0, "the inlet lets gas in");
            add(&mut rhs, grid.dx * f * u_in[0]);
            add(
                &mut rhs,
                -grid.dx * 2.0 * node_alpha(i, 0) * mu * (u_star(i, 0) - u_in[0]) / grid.dy,
            );
            let f = flux(i, ny);
            add(&mut rhs, -grid.dx * f.max(0.0) * u_star(i, ny - 1));
            let dvdx = (v0.at(i, ny) - v0.at((i + nx - 1) % nx, ny)) / grid.dx;
            add(&mut rhs, grid.dx * node_alpha(i, ny - 1) * mu * dvdx);
        }
        println!(
            "step {n}: lhs {lhs:.6e}, rhs {rhs:.6e}, residual {:.3e} of the largest term {largest:.3e}",
            (lhs - rhs).abs() / largest
        );
        assert!(
            (lhs - rhs).abs() < 1e-9 * largest,
            "step {n}: {lhs:e} against {rhs:e}"
        );
        // The streamwise component over the inner faces j = 1..ny−1: the fluxes through the
        // cell centres of the first and last rows remain, each the upwind convection of
        // the predictor (the inlet's v_in below row 0, the outlet's vⁿ above the last row,
        // fixed in the solve), its diffusion, and the explicit deferred correction less
        // the transpose and dilatation stress α μ (∂v/∂y − ⅔ ∇·u) at uⁿ, vⁿ.
        let a1y = |i: usize, j: usize| face_alpha_y(&alpha_new, &grid, &bcs, i, j);
        let dpdy = |p: &CellField, i: usize, j: usize| (p.at(i, j) - p.at(i, j - 1)) / grid.dy;
        let v_star = |i: usize, j: usize| {
            let m = rho * a1y(i, j) / dt + c.k_y.at(i, j);
            gas.v.at(i, j) + a1y(i, j) / m * (dpdy(&gas.p, i, j) - dpdy(&p0, i, j))
        };
        let conv = gas.settings.convection;
        let centre_flux = |i: usize, j: usize| {
            let predictor = |jj: usize| match jj {
                0 => u_in[1],
                jj if jj == ny => v0.at(i, ny),
                jj => v_star(i, jj),
            };
            let mass = |jj: usize| rho * a1y(i, jj) * v0.at(i, jj);
            let f = 0.5 * (mass(j) + mass(j + 1));
            let upwind = if f >= 0.0 {
                predictor(j)
            } else {
                predictor(j + 1)
            };
            let alpha = alpha_new.at(i, j);
            let diffusion = -alpha * mu * (predictor(j + 1) - predictor(j)) / grid.dy;
            let correction = if f >= 0.0 {
                (j > 0).then(|| conv.correction(v0.at(i, j - 1), v0.at(i, j), v0.at(i, j + 1)))
            } else {
                (j + 2 <= ny)
                    .then(|| conv.correction(v0.at(i, j + 2), v0.at(i, j + 1), v0.at(i, j)))
            };
            let dvdy = (v0.at(i, j + 1) - v0.at(i, j)) / grid.dy;
            let dudx = (u0.at(i + 1, j) - u0.at(i, j)) / grid.dx;
            let tau = alpha * mu * (dvdy - 2.0 / 3.0 * (dvdy + dudx));
            f * upwind + diffusion + f * correction.unwrap_or(0.0) - tau
        };
        let (mut lhs, mut rhs, mut largest) = (0.0, 0.0, 0.0f64);
        let mut add = |sum: &mut f64, x: f64| {
            *sum += x;
            largest = largest.max(x.abs());
        };
        let gy = gas.settings.gravity[1];
        for j in 1..ny {
            for i in 0..nx {
                let v = gas.v.at(i, j);
                let a0 = face_alpha_y(&alpha_old, &grid, &bcs, i, j);
                add(
                    &mut lhs,
                    vol * rho * (a1y(i, j) * v - a0 * v0.at(i, j)) / dt,
                );
                add(&mut rhs, -vol * a1y(i, j) * dpdy(&gas.p, i, j));
                add(&mut rhs, vol * a1y(i, j) * (rho * gy + gas.g_mean));
                add(&mut rhs, vol * c.k_y.at(i, j) * (c.us_y.at(i, j) - v));
            }
        }
        for i in 0..nx {
            add(&mut rhs, grid.dx * centre_flux(i, 0));
            add(&mut rhs, -grid.dx * centre_flux(i, ny - 1));
        }
        println!(
            "step {n}, y: lhs {lhs:.6e}, rhs {rhs:.6e}, residual {:.3e} of the largest term {largest:.3e}",
            (lhs - rhs).abs() / largest
        );
        assert!(
            (lhs - rhs).abs() < 1e-9 * largest,
            "step {n}, y: {lhs:e} against {rhs:e}"
        );
        alpha_old = alpha_new;
    }
}
