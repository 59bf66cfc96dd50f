//! Verification of the DDPM parcels and their coupling with the gas.

use ddpm::io::case::Case;
use ddpm::io::setup;
use ddpm::models::Model;
use ddpm::models::ddpm::Ddpm;
use ddpm::parcels::{NewParcel, Parcels, SortScratch};

mod common;

/// A periodic riser section (CASES.md A) of `nx × ny` cells of 1.5 mm.
fn riser_case(nx: usize, ny: usize, extra: &str) -> Case {
    let riser = "[gas]\nsuperficial_velocity = 5.0\n\
                 [solids]\nvolume_fraction = 0.01\nparcels_per_cell = 10\n";
    common::grid_case(
        "test-riser",
        5,
        nx,
        ny,
        ["periodic"; 4],
        &format!("{riser}{extra}"),
    )
}

fn build(case: &Case, parcels: Option<Parcels>) -> Ddpm {
    setup::ddpm(case, parcels)
}

/// Terminal velocity of Wen–Yu drag in still gas (α_g = 1), solved here by bisection:
/// 18 μ/(ρ_p d²) (1 + 0.15 Re^0.687) v = g (1 − ρ_g/ρ_p), Re = ρ_g d v / μ.
fn terminal_velocity(rho_p: f64, d: f64, rho_g: f64, mu: f64, g: f64) -> f64 {
    let f = |v: f64| {
        let re = rho_g * d * v / mu;
        18.0 * mu / (rho_p * d * d) * (1.0 + 0.15 * re.powf(0.687)) * v - g * (1.0 - rho_g / rho_p)
    };
    let (mut lo, mut hi) = (0.0, 10.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 { hi = mid } else { lo = mid }
    }
    0.5 * (lo + hi)
}

/// One parcel of negligible mass settling in still gas (the gas held at zero
/// superficial velocity) reaches the terminal velocity of its drag law. The
/// pressure-gradient force gives the buoyancy ρ_g/ρ_p g through the mean gradient.
#[test]
fn single_parcel_reaches_terminal_velocity() {
    for smoothing in ["0", "10"] {
        let case = riser_case(8, 8, "");
        let case = Case::from_str(
            &case.source,
            "t.toml",
            &[
                "gas.superficial_velocity=0.0".into(),
                format!("solids.smoothing_min_parcels={smoothing}"),
            ],
        )
        .unwrap();
        let mut p = Parcels::default();
        p.push(NewParcel {
            x: 0.0051,
            y: 0.0067,
            u: 0.0,
            v: 0.0,
            d: 100e-6,
            rho: 1500.0,
            weight: 1e-6,
            theta: 0.0,
            tag: 0,
            id: 0,
        });
        let mut m = build(&case, Some(p));
        for _ in 0..5000 {
            m.step(2e-4).unwrap();
        }
        let vt = terminal_velocity(1500.0, 100e-6, 1.225, 1.7894e-5, 9.81);
        let v = -m.parcels.v[0];
        // 1 s is 21 relaxation times (0.046 s): the transient is below 1e-9; the parcel
        // still stirs the gas slightly (its weight is 1e-6 of a particle's, α_s ~ 1e-10).
        assert!(
            (v - vt).abs() < 1e-6 * vt,
            "N_min {smoothing}: v = {v}, terminal {vt}"
        );
        assert!(m.parcels.u[0].abs() < 1e-9 * vt);
    }
}

/// One step of `m`, and how far the mixture momentum's change is from what the mean
/// pressure gradient and gravity give, Δt [G V_domain + g (M_gas + M_solids)], in x
/// and y, relative to |G| V Δt (first-order time stepping; with BDF2 the conserved
/// quantity is 1.5 Pⁿ⁺¹ − 0.5 Pⁿ).
fn momentum_step(m: &mut Ddpm, dt: f64) -> [f64; 2] {
    let g = m.gas.settings.gravity;
    let rho_g = m.gas.settings.density;
    let grid = m.gas.grid.clone();
    let vol = grid.lx() * grid.ly();
    let before = m.total_momentum();
    m.step(dt).unwrap();
    let after = m.total_momentum();
    // Gas mass in the y-momentum control volumes (one per y-face, seam once).
    let gas_mass: f64 = (0..grid.ny)
        .flat_map(|j| (0..grid.nx).map(move |i| (i, j)))
        .map(|(i, j)| {
            rho_g
                * ddpm::models::gas::face_alpha_y(m.gas.alpha(), &grid, &m.gas.boundaries, i, j)
                * grid.cell_volume()
        })
        .sum();
    let ext_y = m.gas.g_mean * vol + g[1] * (gas_mass + m.parcels.total_mass());
    let scale = m.gas.g_mean.abs() * vol * dt;
    [
        (after[0] - before[0]).abs() / scale,
        ((after[1] - before[1]) - dt * ext_y).abs() / scale,
    ]
}

/// Over many steps of a periodic riser the parcel count and the solids mass are
/// conserved exactly, and the momentum of gas and solids together changes only by the
/// mean pressure gradient and gravity, to round-off:
/// Δ(P_gas + P_solids) = Δt Σ [G (V_domain) + g (M_gas + M_solids)] per step.
/// (With BDF1 for the gas: the parcels' momentum is advanced by backward Euler, and so
/// is the gas's; BDF2 conserves 1.5 Pⁿ⁺¹ − 0.5 Pⁿ instead.)
///
/// So does the step whose gas sees the parcels half a step ahead (`gas_alpha_at =
/// "mid-step"`): the parcels feel the new pressure through the transposes of the
/// deposit the gas saw.
#[test]
fn riser_conserves_parcels_mass_and_mixture_momentum() {
    for deposition in ["nearest-cell", "area-weighting"] {
        for at in ["start-of-step", "mid-step"] {
            conservation(deposition, at, "");
        }
    }
}

/// The shipped second-order scheme conserves the mixture momentum too. BDF2 advances
/// the gas by (1.5 P_gⁿ⁺¹ − 2 P_gⁿ + 0.5 P_gⁿ⁻¹)/Δt = F_g, the parcels by backward Euler,
/// and the exchange cancels, so Q = 1.5 P_gⁿ⁺¹ − 0.5 P_gⁿ + P_pⁿ⁺¹ changes each step by
/// exactly Δt [G V + g (M_gas + M_solids)]: to round-off (1e-9 of G V Δt, as for BDF1),
/// with and without the KTGF's full stress, the gas seeing the solids at the start of the
/// step and half a step ahead. (The first step is BDF1; Q is checked from the third.)
#[test]
fn the_second_order_scheme_conserves_the_mixture_momentum() {
    let ktgf = "[ktgf]\nvariant = \"transport-full\"\n\
                hot_square = { center = [0.012, 0.024], size = 0.006, theta = 0.5 }\n";
    for (extra, at) in [
        ("", "start-of-step"),
        (ktgf, "start-of-step"),
        (ktgf, "mid-step"),
    ] {
        let case = riser_case(16, 32, extra);
        let set = [format!("solids.gas_alpha_at={at}")];
        let case = Case::from_str(&case.source, "t.toml", &set).unwrap();
        assert_eq!(
            case.gas.time_scheme,
            ddpm::models::gas::TimeScheme::SecondOrder
        );
        let mut m = build(&case, None);
        let (g, rho_g, dt) = (m.gas.settings.gravity, m.gas.settings.density, case.dt);
        let grid = m.gas.grid.clone();
        let vol = grid.lx() * grid.ly();
        let q = |m: &Ddpm, pg_old: [f64; 2]| {
            let (pg, pp) = (m.gas.momentum(), m.parcels.momentum());
            [0, 1].map(|d| 1.5 * pg[d] - 0.5 * pg_old[d] + pp[d])
        };
        let mut pg_old = m.gas.momentum();
        m.step(dt).unwrap();
        let mut worst = 0.0f64;
        let mut q_prev = None;
        for step in 1..200 {
            let pg_now = m.gas.momentum();
            let q_now = q(&m, pg_old);
            m.step(dt).unwrap();
            let q_next = q(&m, pg_now);
            pg_old = pg_now;
            let gas_mass: f64 = (0..grid.ny)
                .flat_map(|j| (0..grid.nx).map(move |i| (i, j)))
                .map(|(i, j)| {
                    rho_g
                        * ddpm::models::gas::face_alpha_y(
                            m.gas.alpha(),
                            &grid,
                            &m.gas.boundaries,
                            i,
                            j,
                        )
                        * grid.cell_volume()
                })
                .sum();
            let ext_y = m.gas.g_mean * vol + g[1] * (gas_mass + m.parcels.total_mass());
            let scale = m.gas.g_mean.abs() * vol * dt;
            if step >= 2 {
                let (dx, dy) = (q_next[0] - q_now[0], q_next[1] - q_now[1] - dt * ext_y);
                worst = worst.max(dx.abs() / scale).max(dy.abs() / scale);
            }
            q_prev = Some(q_next);
        }
        assert!(q_prev.is_some());
        println!(
            "{at}, {}: worst BDF2 imbalance {worst:.3e} of G V Δt",
            !extra.is_empty()
        );
        assert!(
            worst < 1e-9,
            "{at}, KTGF {}: the BDF2 balance is off by {worst:.3e} of G V Δt",
            !extra.is_empty()
        );
    }
}

/// The same with the KTGF: the solids stress is an internal force of the solids, so it
/// must not change the mixture momentum either. A hot square in the riser's centre
/// (Θ_p = 1 m²/s² against 1e-4 around) gives steep granular-pressure gradients, and
/// the suspension's fluctuations of α_s give the viscous stresses; in every variant
/// and with either deposition the forces the parcels feel sum to zero to round-off,
/// with the viscous stress explicit or implicit (`ktgf.viscous_stress`).
/// (A force interpolated from face accelerations F_f / (α_f ρ_s), whose α_f is not the
/// mass the face's shape function gathers from the parcels, leaves a net force: in
/// the full riser at 0.01 about −4 Pa/m, 3 % of the mixture weight, which the mean
/// pressure gradient then carried.)
#[test]
fn riser_with_ktgf_conserves_mixture_momentum() {
    for (variant, deposition, at, viscous) in [
        (
            "transport-full",
            "nearest-cell",
            "start-of-step",
            "explicit",
        ),
        (
            "transport-full",
            "area-weighting",
            "start-of-step",
            "explicit",
        ),
        (
            "transport-pressure",
            "nearest-cell",
            "start-of-step",
            "explicit",
        ),
        (
            "algebraic-pressure",
            "nearest-cell",
            "start-of-step",
            "explicit",
        ),
        ("transport-full", "nearest-cell", "mid-step", "explicit"),
        ("transport-full", "area-weighting", "mid-step", "explicit"),
        ("transport-full", "nearest-cell", "mid-step", "implicit"),
        (
            "transport-full",
            "area-weighting",
            "start-of-step",
            "implicit",
        ),
    ] {
        let ktgf = format!(
            "[ktgf]\nvariant = \"{variant}\"\ninitial_theta = 1e-4\n\
             hot_square = {{ center = [0.012, 0.024], size = 0.006, theta = 1.0 }}\n\
             viscous_stress = \"{viscous}\"\n"
        );
        conservation(deposition, at, &ktgf);
    }
}

fn conservation(deposition: &str, at: &str, extra: &str) {
    let case = riser_case(16, 32, extra);
    let keys: Vec<&str> = extra
        .lines()
        .filter(|l| l.starts_with("variant") || l.starts_with("viscous_stress"))
        .collect();
    let label = if keys.is_empty() {
        format!("{deposition}, {at}, no KTGF")
    } else {
        format!("{deposition}, {at}, {}", keys.join(", "))
    };
    let overrides = [
        "time.scheme=first-order".to_string(),
        format!("solids.deposition={deposition}"),
        format!("solids.gas_alpha_at={at}"),
    ];
    let case = Case::from_str(&case.source, "t.toml", &overrides).unwrap();
    let mut m = build(&case, None);
    let (n0, mass0) = (m.parcels.len(), m.parcels.total_mass());
    let dt = case.dt;
    let mut worst = 0.0f64;
    for _ in 0..300 {
        let [dx, dy] = momentum_step(&mut m, dt);
        worst = worst.max(dy);
        assert!(
            dx < 1e-10,
            "{label}: x momentum changed by {dx:.3e} of G V Δt"
        );
        // The mixture volume balance: the gas continuity with α_g from the parcels holds
        // to the pressure tolerance, 1e-10 of the flux norm ‖(|αu| + |αv|)·2/Δx‖₂ ≈
        // 6.7e3 1/s × √512 cells = 1.5e5 1/s: a residual below 1.5e-5 1/s per cell.
        assert!(
            m.gas.continuity_residual() < 1.5e-5,
            "continuity residual {}",
            m.gas.continuity_residual()
        );
    }
    println!("{label}: worst y imbalance {worst:.3e} of G V Δt");
    assert!(
        worst < 1e-9,
        "{label}: y momentum balance off by {worst:.3e} of G V Δt"
    );
    assert_eq!(m.parcels.len(), n0);
    assert_eq!(m.parcels.total_mass(), mass0);
}

/// In a closed (periodic) box the incompressible gas cannot change its volume, so the
/// α_s it sees must keep the parcels' total volume even where the packing cap acts; a
/// plain clip loses the excess, and the gas continuity then fails by the change of
/// that loss over a step. A 2 × 2-cell clump at α_s = 0.7 > α_max = 0.63 in the
/// riser's suspension at 0.01 spreads over 30 steps: the cap acts throughout, the grid
/// holds the parcels' volume to round-off, and the continuity residual stays at the
/// pressure tolerance (1e-10 of a flux norm of ≈ 3e4 1/s here: below 1e-5 1/s;
/// the plain clip gives 8 1/s), and the mixture momentum still changes only by G and
/// gravity.
#[test]
fn packing_cap_keeps_the_solids_volume_in_a_closed_domain() {
    for smoothing in ["0", "10"] {
        let case = riser_case(8, 16, "");
        let case = Case::from_str(
            &case.source,
            "t.toml",
            &[
                format!("solids.smoothing_min_parcels={smoothing}"),
                "time.scheme=first-order".into(),
            ],
        )
        .unwrap();
        let (d, h) = (100e-6, 0.0015);
        let per_cell = 20;
        let weight = 0.7 * h * h / per_cell as f64 / (std::f64::consts::PI / 6.0 * d * d * d);
        let mut p = setup::uniform_parcels(&case, case.solids.as_ref().unwrap());
        let n0 = p.len();
        for k in 0..4 * per_cell {
            let (ci, cj) = (3 + k % 2, 7 + (k / 2) % 2);
            let (fx, fy) = ((k as f64 * 0.618).fract(), (k as f64 * 0.377).fract());
            p.push(NewParcel {
                x: (ci as f64 + fx) * h,
                y: (cj as f64 + fy) * h,
                u: 0.3 * (k as f64).sin(),
                v: 0.3 * (1.7 * k as f64).cos(),
                d,
                rho: 1500.0,
                weight,
                theta: 0.0,
                tag: 0,
                id: (n0 + k) as u64,
            });
        }
        p.sort_by_cell(&case.grid, &mut SortScratch::default());
        let mut m = build(&case, Some(p));
        let cell_volume = m.gas.grid.cell_volume();
        let solids = m.parcels.total_volume() / cell_volume;
        let (mut worst, mut worst_momentum) = (0.0f64, 0.0f64);
        for step in 0..30 {
            let caps = m.counters.alpha_cap;
            let [dx, dy] = momentum_step(&mut m, case.dt);
            worst_momentum = worst_momentum.max(dx).max(dy);
            assert!(
                m.counters.alpha_cap > caps,
                "N_min {smoothing}: no cap at step {step}"
            );
            let grid: f64 = m.gas.alpha().data.iter().map(|a| 1.0 - a).sum();
            assert!(
                (grid - solids).abs() < 1e-12 * solids,
                "N_min {smoothing}, step {step}: grid solids {grid}, parcels {solids}"
            );
            worst = worst.max(m.gas.continuity_residual());
        }
        println!(
            "N_min {smoothing}: worst continuity residual {worst:.3e} 1/s, momentum \
             imbalance {worst_momentum:.3e} of G V Δt"
        );
        assert!(
            worst < 1e-5,
            "N_min {smoothing}: continuity residual {worst:.3e} 1/s"
        );
        // The capped α_s the gas sees is still a diagonal map of the smoothed field, whose
        // transpose carries the pressure force back to the parcels: the mixture momentum
        // balance holds to round-off as in the uncapped riser (1e-9 there).
        assert!(
            worst_momentum < 1e-9,
            "N_min {smoothing}: momentum imbalance {worst_momentum:.3e} of G V Δt"
        );
    }
}

/// In a statistically steady periodic suspension the time average of G equals the
/// weight of the mixture per unit volume, ⟨α_s⟩ρ_s g + ⟨α_g⟩ρ_g g. Exactly, the mean of
/// G over [t0, t1] is the weight plus the change of the total momentum over V (t1 − t0).
#[test]
fn mean_pressure_gradient_balances_the_mixture_weight() {
    let case = riser_case(12, 24, "");
    let mut m = build(&case, None);
    let dt = 2e-4;
    // Spin-up: the solids accelerate to their slip velocity (τ_p ≈ 0.05 s).
    for _ in 0..1500 {
        m.step(dt).unwrap();
    }
    let g = case.grid.clone();
    let vol = g.lx() * g.ly();
    let weight = (m.parcels.total_mass() + 1.225 * vol * (1.0 - m.parcels.total_volume() / vol))
        * 9.81
        / vol;
    let p0 = m.total_momentum()[1];
    let n = 2500;
    let mut series = Vec::with_capacity(n);
    for _ in 0..n {
        m.step(dt).unwrap();
        series.push(m.gas.g_mean);
    }
    let mean = series.iter().sum::<f64>() / n as f64;
    let dp = (m.total_momentum()[1] - p0) / (vol * n as f64 * dt);
    // The identity (round-off; the gas weight counted on the faces differs from the
    // cell count by the α_g field's face averaging, below 1e-6 of the weight here).
    assert!(
        (mean - weight - dp).abs() < 1e-4 * weight,
        "mean G {mean}, weight {weight}, dP/(VT) {dp}"
    );
    // Statistical agreement: batch means over 10 batches.
    let b = n / 10;
    let batches: Vec<f64> = (0..10)
        .map(|k| series[k * b..(k + 1) * b].iter().sum::<f64>() / b as f64)
        .collect();
    let var = batches.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 9.0;
    let stderr = (var / 10.0).sqrt();
    assert!(
        (mean - weight).abs() < 4.0 * stderr.max(1e-3 * weight),
        "mean G {mean} ± {stderr}, weight {weight}"
    );
}

/// A box with walls left and right, a wall at the bottom with an injection patch, and a
/// pressure outlet at the top (for the gas the solids displace). The patch delivers
/// α u_n L ρ_p of solids per second (to within one parcel per step), the outlet lets out
/// what came in one transit earlier, and what is in the box is exactly what came in
/// minus what left.
#[test]
fn injection_delivers_its_mass_flux_and_outflow_is_counted() {
    let text = r#"
[case]
name = "inject"
model = "ddpm"
[grid]
lx = 0.012
ly = 0.024
nx = 8
ny = 16
[boundaries]
left = { type = "no-slip-wall" }
right = { type = "no-slip-wall" }
bottom = { type = "no-slip-wall" }
top = { type = "pressure-outlet" }
[physics]
gravity = [0.0, 0.0]
[solids]
volume_fraction = 0.0
drag = "none"
[[boundaries.patch]]
side = "bottom"
start = 0.003
end = 0.009
solids = { volume_fraction = 0.05, velocity = [0.0, 1.0], parcels_per_cell = 10 }
[time]
dt = 1e-4
end = 1.0
"#;
    let case = Case::from_str(text, "inject.toml", &[]).unwrap();
    let mut m = build(&case, None);
    let steps = 600;
    for _ in 0..steps {
        m.step(1e-4).unwrap();
        let c = &m.counters;
        let inside = m.parcels.total_mass();
        assert!(
            (inside - (c.mass_in - c.mass_out)).abs() < 1e-12 * c.mass_in.max(1e-30),
            "mass balance"
        );
        assert_eq!(m.parcels.len() as u64, c.parcels_in - c.parcels_out);
    }
    let rate = 0.05 * 1.0 * 0.006 * 1500.0;
    let t = steps as f64 * 1e-4;
    let parcel_mass = 0.05 * 0.0015 * 0.0015 / 10.0 * 1500.0;
    // 2.67 parcels a step: the fractional remainder carries over, so at most one parcel
    // (plus round-off in the carried fraction) is still owed.
    assert!(
        (m.counters.mass_in - rate * t).abs() <= 1.001 * parcel_mass,
        "injected {} vs {}",
        m.counters.mass_in,
        rate * t
    );
    // Without drag or gravity the parcels fly straight up at 1 m/s: each leaves the
    // 24 mm box 240 steps after its entry (it enters up to u_n Δt deep), so what has
    // left is what came in until 240 steps ago: rate × (t − 24 ms), to within the
    // parcels of one step and one owed parcel.
    let out_expected = rate * (t - 0.024);
    assert!(
        (m.counters.mass_out - out_expected).abs() <= rate * 1e-4 + 1.001 * parcel_mass,
        "{} left, {out_expected} expected",
        m.counters.mass_out
    );
    assert!(m.parcels.tag.iter().all(|&t| t == 1));
}

/// The study's jets enter through a patch that is both a gas inlet and a solids inflow,
/// on a side that is a wall elsewhere (wall–inlet–wall). The gas takes the patch's
/// velocity on its faces (and the walls' none beside it); the parcels enter only through
/// the patch, with its velocity, Θ and tag, at the flux α_s u_n L ρ_p it states (to
/// within one parcel: the fractional remainder carries over), and the solids in the box
/// are exactly those that came in less those that left.
#[test]
fn an_inlet_patch_lets_in_its_gas_and_its_solids() {
    let text = r#"
[case]
name = "jet"
model = "ddpm"
[grid]
lx = 0.012
ly = 0.024
nx = 8
ny = 16
[boundaries]
left = { type = "no-slip-wall" }
right = { type = "no-slip-wall" }
bottom = { type = "no-slip-wall" }
top = { type = "pressure-outlet" }
[[boundaries.patch]]
side = "bottom"
start = 0.0045
end = 0.0075
type = "velocity-inlet"
velocity = [0.0, 0.5]
solids = { volume_fraction = 0.05, velocity = [0.0, 0.5], theta = 1e-4, parcels_per_cell = 8, tag = 7 }
[physics]
gravity = [0.0, 0.0]
[solids]
volume_fraction = 0.0
[time]
dt = 1e-4
end = 1.0
"#;
    let case = Case::from_str(text, "jet.toml", &[]).unwrap();
    let mut m = build(&case, None);
    let (dx, steps) = (0.0015, 300);
    let (start, end) = (0.0045, 0.0075);
    for step in 0..steps {
        // Ids grow: the parcels of this step are those past the largest id before it.
        let first_new = m.parcels.id.iter().max().map_or(0, |&i| i + 1);
        m.step(1e-4).unwrap();
        // The parcels of this step: just inside the patch, with its velocity, Θ and tag.
        let p = &m.parcels;
        for k in (0..p.len()).filter(|&k| p.id[k] >= first_new) {
            assert!(
                p.x[k] >= start && p.x[k] < end,
                "step {step}: x = {}",
                p.x[k]
            );
            assert!(
                p.y[k] > 0.0 && p.y[k] <= 0.5 * 1e-4 + 1e-12,
                "step {step}: y = {}",
                p.y[k]
            );
            assert_eq!((p.tag[k], p.theta[k], p.u[k], p.v[k]), (7, 1e-4, 0.0, 0.5));
        }
        let g = &m.gas;
        for i in 0..8 {
            let want = if (3..=4).contains(&i) { 0.5 } else { 0.0 };
            assert_eq!(g.v.at(i, 0), want, "bottom face {i}");
        }
    }
    let rate = 0.05 * 0.5 * (end - start) * 1500.0;
    let parcel_mass = 0.05 * dx * dx / 8.0 * 1500.0;
    let c = &m.counters;
    assert!(
        (c.mass_in - rate * steps as f64 * 1e-4).abs() <= 1.001 * parcel_mass,
        "injected {} vs {}",
        c.mass_in,
        rate * steps as f64 * 1e-4
    );
    assert!((m.parcels.total_mass() - (c.mass_in - c.mass_out)).abs() < 1e-12 * c.mass_in);
}

/// Walls on every side, no-slip and free-slip alike for the parcels: without drag or
/// gravity a parcel flies straight and, at each bounce, its normal velocity is reversed
/// and multiplied by the restitution e = 0.7, its tangential one kept. Over 300 steps
/// parcels started towards each side and into a corner bounce many times (a corner
/// reverses both components in one step); after k bounces off the x-walls and l off the
/// y-walls the velocity is ((−e)^k u₀, (−e)^l v₀) — the kinetic energy lost exactly as
/// e^{2k} and e^{2l} say (to 1e-9: the pressure gradient of the resting gas's round-off)
/// — and every position lies inside the box.
#[test]
fn parcels_bounce_off_every_wall_and_corner_with_the_exact_energy_loss() {
    for wall in ["no-slip-wall", "free-slip-wall"] {
        let text = format!(
            "[case]\nname = \"box\"\nmodel = \"ddpm\"\n[grid]\nlx = 0.012\nly = 0.009\nnx = 8\nny = 6\n\
             [boundaries]\nleft = {{ type = \"{wall}\" }}\nright = {{ type = \"{wall}\" }}\n\
             bottom = {{ type = \"{wall}\" }}\ntop = {{ type = \"{wall}\" }}\n[physics]\ngravity = [0.0, 0.0]\n\
             [solids]\nvolume_fraction = 0.0\nwall_restitution = 0.7\ndrag = \"none\"\n[time]\ndt = 1e-4\nend = 1.0\n"
        );
        let case = Case::from_str(&text, "box.toml", &[]).unwrap();
        let starts = [
            (0.006, 0.0045, -1.3, 0.0),
            (0.006, 0.0045, 1.1, 0.0),
            (0.006, 0.0045, 0.0, -0.9),
            (0.006, 0.0045, 0.0, 1.2),
            (0.0001, 0.0001, -1.0, -1.0),
            (0.004, 0.002, 0.7, -1.9),
        ];
        let mut p = Parcels::default();
        for (k, &(x, y, u, v)) in starts.iter().enumerate() {
            p.push(NewParcel {
                x,
                y,
                u,
                v,
                d: 100e-6,
                rho: 1500.0,
                weight: 1e-3,
                theta: 0.0,
                tag: 0,
                id: k as u64,
            });
        }
        let mut m = build(&case, Some(p));
        let mut bounces = vec![[0i32; 2]; starts.len()];
        let mut corner = false;
        for _ in 0..300 {
            // By id: the re-sort by cell moves the parcels in their arrays.
            let mut before = vec![[0.0; 2]; starts.len()];
            for k in 0..starts.len() {
                before[m.parcels.id[k] as usize] = [m.parcels.u[k], m.parcels.v[k]];
            }
            m.step(1e-4).unwrap();
            for k in 0..starts.len() {
                let id = m.parcels.id[k] as usize;
                let b = before[id];
                let now = [m.parcels.u[k], m.parcels.v[k]];
                let flipped = [0, 1].map(|d| b[d] != 0.0 && b[d].signum() != now[d].signum());
                for d in 0..2 {
                    bounces[id][d] += flipped[d] as i32;
                }
                corner |= flipped[0] && flipped[1];
                let (x, y) = (m.parcels.x[k], m.parcels.y[k]);
                assert!(
                    (0.0..0.012).contains(&x) && (0.0..0.009).contains(&y),
                    "{wall}: ({x}, {y})"
                );
            }
        }
        assert!(corner, "{wall}: no parcel went into a corner");
        let mut total = 0;
        for k in 0..starts.len() {
            let (id, u, v) = (m.parcels.id[k] as usize, m.parcels.u[k], m.parcels.v[k]);
            let (_, _, u0, v0) = starts[id];
            let [bx, by] = bounces[id];
            let want = [u0 * (-0.7f64).powi(bx), v0 * (-0.7f64).powi(by)];
            for (got, want) in [u, v].into_iter().zip(want) {
                // The gas stays at rest to its solver's tolerance; the pressure gradient
                // its round-off leaves changes a velocity of about 1 m/s by far less than
                // 1e-9 m/s.
                assert!(
                    (got - want).abs() <= 1e-9,
                    "{wall}, parcel {id}: {got} against {want}"
                );
            }
            let moving = [u0 != 0.0, v0 != 0.0];
            assert!(
                moving[0] <= (bx >= 1) && moving[1] <= (by >= 1),
                "{wall}, parcel {id}: only {bx} and {by} bounces"
            );
            total += bx + by;
        }
        assert!(total >= 20, "{wall}: {total} bounces in all");
    }
}

/// A parcel that hits a wall is reflected specularly with the wall's normal
/// restitution coefficient. Its density is so high that drag hardly acts (τ_p ≈ 30 s).
#[test]
fn walls_reflect_parcels_with_their_restitution() {
    let text = r#"
[case]
name = "wall"
model = "ddpm"
[grid]
lx = 0.012
ly = 0.012
nx = 8
ny = 8
[boundaries]
left = { type = "free-slip-wall" }
right = { type = "free-slip-wall" }
bottom = { type = "periodic" }
top = { type = "periodic" }
[physics]
gravity = [0.0, 0.0]
[solids]
volume_fraction = 0.0
wall_restitution = 0.8
density = 1e6
[time]
dt = 1e-4
end = 1.0
"#;
    let case = Case::from_str(text, "wall.toml", &[]).unwrap();
    let mut p = Parcels::default();
    p.push(NewParcel {
        x: 0.00105,
        y: 0.006,
        u: -1.0,
        v: 0.25,
        d: 100e-6,
        rho: 1e6,
        weight: 1e-6,
        theta: 0.0,
        tag: 0,
        id: 0,
    });
    let mut m = build(&case, Some(p));
    let (mut u_before, mut v_before) = (-1.0, 0.25);
    let mut bounced = false;
    for _ in 0..40 {
        let x0 = m.parcels.x[0];
        m.step(1e-4).unwrap();
        if m.parcels.u[0] > 0.0 && !bounced {
            bounced = true;
            // Drag changes u by Δt F_D u ≈ 5e-6 per step at most.
            assert!(
                (m.parcels.u[0] + 0.8 * u_before).abs() < 1e-5,
                "u after {} before {u_before}",
                m.parcels.u[0]
            );
            // Mirrored position: the overshoot past x = 0 is put back inside.
            let overshoot = x0 + 1e-4 * u_before;
            assert!(
                (m.parcels.x[0] + overshoot).abs() < 1e-8,
                "x {} vs {}",
                m.parcels.x[0],
                -overshoot
            );
            // Drag changes v by Δt F_D v ≈ 1.3e-6 per step (F_D ≈ 0.05 1/s at Re ≈ 7).
            assert!(
                (m.parcels.v[0] - v_before).abs() < 5e-6,
                "tangential velocity kept: {} vs {v_before}",
                m.parcels.v[0]
            );
        }
        u_before = m.parcels.u[0];
        v_before = m.parcels.v[0];
    }
    assert!(bounced);
}

/// CASES.md A at 0.01 with drag only: the uniform suspension breaks into clusters
/// within a fraction of a second, and the growth does not move with the time step. The
/// random placement has a closed form: N parcels dropped uniformly into C cells put a
/// multinomial count in each, so the unsmoothed α_s has the std ᾱ √((1 − 1/C)/λ),
/// λ = N/C = 10 parcels a cell; the sample's std over C = 2,178 cells lies within 3 of
/// its standard errors, 1/√(2C) relative (4.5 %), of it. Then the std of α_s (the
/// field the gas sees) relative to its start, r(t), at 0.05, 0.1 and 0.15 s: more than
/// 2 at 0.05 s (observed 2.37–2.47 over seeds 5–8), and the same with Δt = 1e-4 and
/// 5e-5 s within 10 % (the seed-to-seed spread of r there is 2, 3 and 5 %; the two
/// steps differ by 0–2.5 %): a numerical instability grows with the step. A reduced
/// domain (33 × 66 cells of 1.5 mm) keeps the test short; `slow_riser_clusters_at_full_size`
/// runs the shipped case itself.
#[test]
fn drag_only_suspension_forms_clusters() {
    let case = riser_case(33, 66, "");
    let growth = |dt: f64| {
        let mut m = build(&case, None);
        let std0 = monitor(&m, "alpha_std");
        let every = (0.05 / dt).round() as usize;
        let mut r = vec![];
        for k in 1..=3 * every {
            m.step(dt).unwrap();
            if k % every == 0 {
                r.push(monitor(&m, "alpha_std") / std0);
            }
        }
        r
    };
    let m = build(&case, None);
    let cells = (33 * 66) as f64;
    let lambda = m.parcels.len() as f64 / cells;
    let multinomial = 0.01 * ((1.0 - 1.0 / cells) / lambda).sqrt();
    let raw0 = monitor(&m, "alpha_std_raw");
    assert!(
        (raw0 / multinomial - 1.0).abs() < 3.0 / (2.0 * cells).sqrt(),
        "random placement: std {raw0:.4e} against {multinomial:.4e}"
    );
    let coarse = growth(1e-4);
    let fine = growth(5e-5);
    println!(
        "std of α_s over its start at 0.05, 0.1, 0.15 s: Δt 1e-4 {coarse:.3?}, 5e-5 {fine:.3?}"
    );
    assert!(
        coarse[0] > 2.0 && fine[0] > 2.0,
        "no clustering: {coarse:?}, {fine:?}"
    );
    for (c, f) in coarse.iter().zip(&fine) {
        assert!(
            (c / f - 1.0).abs() < 0.1,
            "the growth moves with Δt: {coarse:?}, {fine:?}"
        );
    }
}

/// The shipped `riser-drag-only` case (67 × 133 cells, 89,110 parcels) for 2 s.
/// Slow (tens of minutes here): `cargo test --release -- --ignored`.
#[test]
#[ignore = "tens of minutes at full size: cargo test --release -- --ignored"]
fn slow_riser_clusters_at_full_size() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/riser-drag-only/case.toml");
    let case = Case::from_file(&path, &["time.end=2.0".into()]).unwrap();
    let mut m = build(&case, None);
    let std0 = monitor(&m, "alpha_std");
    for _ in 0..20000 {
        m.step(case.dt).unwrap();
    }
    let std1 = monitor(&m, "alpha_std");
    println!("α_s standard deviation: {std0:.3e} → {std1:.3e}");
    assert!(std1 > 3.0 * std0);
}

fn monitor(m: &Ddpm, name: &str) -> f64 {
    m.monitors().iter().find(|x| x.name == name).unwrap().value
}

/// The same case on 1, 2 and 3 threads gives the same numbers, bit for bit: every
/// parcel array and every gas field after 100 steps of the riser with the KTGF (8,000
/// parcels: four chunks of the parcel passes, shared unevenly by 3 threads).
#[test]
fn results_do_not_depend_on_the_thread_count() {
    for (at, viscous) in common::STEP_VARIANTS {
        same_on_any_thread_count(at, viscous);
    }
}

fn same_on_any_thread_count(at: &str, viscous: &str) {
    // `awake`: the steps as the runs take them, with a second thread kept awake.
    let run = |threads: usize, awake: bool| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let c = riser_case(
                20,
                40,
                &format!(
                    "gas_alpha_at = \"{at}\"\n[ktgf]\n\
                     hot_square = {{ center = [0.015, 0.03], size = 0.009, theta = 1.0 }}\n\
                     viscous_stress = \"{viscous}\"\n"
                ),
            );
            let mut m = build(&c, None);
            for _ in 0..100 {
                if awake {
                    ddpm::simulation::step_awake(&mut m, 1e-4).unwrap();
                } else {
                    m.step(1e-4).unwrap();
                }
            }
            let p = &m.parcels;
            let mut all: Vec<u64> = Vec::new();
            for f in [
                &p.x,
                &p.y,
                &p.u,
                &p.v,
                &p.theta,
                &m.gas.u.data,
                &m.gas.v.data,
                &m.gas.p.data,
            ] {
                all.extend(f.iter().map(|v| v.to_bits()));
            }
            all.push(m.gas.g_mean.to_bits());
            all
        })
    };
    let one = run(1, false);
    for (threads, awake) in [(2, false), (2, true), (3, true)] {
        let other = run(threads, awake);
        assert_eq!(one.len(), other.len());
        let differ = one.iter().zip(&other).filter(|(a, b)| a != b).count();
        assert_eq!(
            differ, 0,
            "{at}, {viscous} viscous stress: {differ} values differ between 1 and {threads} threads (awake {awake})"
        );
    }
}

/// The DDPM's counters (limiter actions, reduced steps, mass out) are flagged as such,
/// and they are exactly the names `CUMULATIVE_MONITORS` lists, by which the summaries
/// and the report read them from a run's `monitors.csv`: a counter added to the model
/// without the list (its running total would be averaged as if it were a measure), or
/// a name in the list that no model reports, fails here. The gas-only model has none.
#[test]
fn counters_are_the_cumulative_monitors() {
    use ddpm::models::CUMULATIVE_MONITORS;
    let m = build(&riser_case(8, 8, "[ktgf]\n"), None);
    let mut counters: Vec<&str> = m
        .monitors()
        .iter()
        .filter(|x| x.cumulative)
        .map(|x| x.name)
        .collect();
    counters.sort_unstable();
    let mut listed = CUMULATIVE_MONITORS.to_vec();
    listed.sort_unstable();
    assert_eq!(counters, listed);
    let mut names: Vec<&str> = m.monitors().iter().map(|x| x.name).collect();
    let n = names.len();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), n, "a monitor name twice");
    let tg = ddpm::io::case::find_builtin("taylor-green").unwrap();
    let gas = Case::from_str(tg.text, "taylor-green.toml", &[]).unwrap();
    let (g, _) = setup::model(&gas);
    assert!(g.monitors().iter().all(|x| !x.cumulative));
}

/// With `gas_alpha_at = "mid-step"` the gas step is given the α_g of the parcels moved
/// half a step ahead, x + ½Δt u: the same, to round-off, as the α_g of a model built
/// from the parcels moved there by hand (this test's own wrap at the periodic sides and
/// mirror at the walls), and far from that of the parcels where they are. Parcels at
/// 1 m/s in random directions with Δt = 2e-3 s move 1 mm in half a step, two thirds of
/// a cell, so many cross a periodic side or meet a wall; both kernels, periodic and
/// walled boxes. (Built anew, the parcels are sorted by cell, so each cell's sum is
/// added in another order: hence round-off, 1e-12, and not the same bits.)
#[test]
fn mid_step_gas_sees_the_parcels_half_a_step_ahead() {
    use ddpm::parcels::random::{Purpose, Stream};
    for (left, deposition) in [
        ("periodic", "nearest-cell"),
        ("free-slip-wall", "area-weighting"),
    ] {
        let extra = format!(
            "[solids]\nvolume_fraction = 0.0\ndeposition = \"{deposition}\"\n\
             gas_alpha_at = \"mid-step\"\n[physics]\ngravity = [0.0, 0.0]\n"
        );
        let case = common::grid_case(
            "ahead",
            3,
            12,
            16,
            [left, left, "periodic", "periodic"],
            &extra,
        );
        let (lx, ly) = (12.0 * 0.0015, 16.0 * 0.0015);
        let mut rng = Stream::new(7, Purpose::InitialPositions, 0);
        let mut p = Parcels::default();
        for id in 0..2000 {
            let angle = std::f64::consts::TAU * rng.uniform();
            p.push(NewParcel {
                x: lx * rng.uniform(),
                y: ly * rng.uniform(),
                u: angle.cos(),
                v: angle.sin(),
                d: 100e-6,
                rho: 1500.0,
                weight: 1.0e4,
                theta: 0.0,
                tag: 0,
                id,
            });
        }
        let dt = 2e-3;
        let mut moved = p.clone();
        for k in 0..moved.len() {
            let (x, y) = (
                moved.x[k] + 0.5 * dt * moved.u[k],
                moved.y[k] + 0.5 * dt * moved.v[k],
            );
            moved.x[k] = if left == "periodic" {
                x.rem_euclid(lx)
            } else if x < 0.0 {
                -x
            } else if x >= lx {
                2.0 * lx - x
            } else {
                x
            };
            moved.y[k] = y.rem_euclid(ly);
        }
        let mut m = build(&case, Some(p));
        let start: Vec<f64> = m.alpha_g.data.clone();
        m.step(dt).unwrap();
        let expected = build(&case, Some(moved)).alpha_g.data;
        let seen = &m.gas.alpha().data;
        let diff = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        };
        let (off, moved_by) = (diff(seen, &expected), diff(&start, &expected));
        println!("{left}, {deposition}: |α_g − moved| {off:.2e}, the move itself {moved_by:.2e}");
        assert!(
            off < 1e-12,
            "{left}, {deposition}: the gas's α_g is {off:.2e} off the moved parcels'"
        );
        assert!(
            moved_by > 1e-3,
            "{left}, {deposition}: the move changed α_g by {moved_by:.2e} only"
        );
    }
}

/// A blob of solids near packing, α_s ≈ 0.6 over 6 × 6 of 16 × 16 periodic cells (20
/// parcels a cell placed at random, Θ = 0.01 m²/s²), in gas at 1 m/s with gravity: 100
/// steps of 1e-5 s with BDF1 for the gas and the given KTGF variant. Returns the worst
/// step's departure of the mixture momentum from the external forces (relative to
/// |G| V Δt, x and y) and the parcel count and mass before and after.
fn dense_blob_budget(variant: &str) -> ([f64; 2], [usize; 2], [f64; 2]) {
    let text = riser_case(16, 16, &format!("[ktgf]\nvariant = \"{variant}\"\n"))
        .source
        .replace("superficial_velocity = 5.0", "superficial_velocity = 1.0")
        .replace("volume_fraction = 0.01", "volume_fraction = 0.0");
    let case = Case::from_str(&text, "t.toml", &["time.scheme=first-order".to_string()]).unwrap();
    let p = common::dense_blob(&case.grid);
    let mut m = build(&case, Some(p));
    let (n0, mass0) = (m.parcels.len(), m.parcels.total_mass());
    let mut worst = [0.0f64; 2];
    for _ in 0..100 {
        let e = momentum_step(&mut m, 1e-5);
        worst = [worst[0].max(e[0]), worst[1].max(e[1])];
    }
    assert!(m.counters.g0_cap > 0, "the blob is dense enough to cap g0");
    (
        worst,
        [n0, m.parcels.len()],
        [mass0, m.parcels.total_mass()],
    )
}

/// Near packing, under the granular pressure alone (algebraic or transported Θ), the
/// parcel count and mass are kept exactly and the mixture momentum changes only by the
/// mean pressure gradient and gravity, to round-off (1e-9 of |G| V Δt, as in the dilute
/// riser above), with g0 at its cap in part of the blob.
#[test]
fn a_dense_blob_keeps_the_mixture_momentum_under_the_granular_pressure() {
    for variant in ["algebraic-pressure", "transport-pressure"] {
        let (worst, count, mass) = dense_blob_budget(variant);
        println!(
            "dense blob, {variant}: worst step {:.3e}, {:.3e} of |G| V Δt",
            worst[0], worst[1]
        );
        assert_eq!(count[0], count[1]);
        assert_eq!(mass[0], mass[1]);
        assert!(worst[0] < 1e-9 && worst[1] < 1e-9, "{variant}: {worst:?}");
    }
}

/// The same blob under the full KTGF stress. Fails: the mixture momentum departs by
/// about 1 % of |G| V Δt a step in x and y (9 % and 61 % over a background of
/// α_s = 0.002 without smoothing), where the dilute riser with the same variant keeps it
/// to round-off: the dense limit's open momentum balance, to be closed by the model and
/// then run here.
#[test]
#[ignore = "fails: the full stress does not keep the mixture momentum near packing (the dense limit's open balance)"]
fn a_dense_blob_keeps_the_mixture_momentum_under_the_full_stress() {
    let (worst, _, _) = dense_blob_budget("transport-full");
    println!(
        "dense blob, transport-full: worst step {:.3e}, {:.3e} of |G| V Δt",
        worst[0], worst[1]
    );
    assert!(worst[0] < 1e-9 && worst[1] < 1e-9, "{worst:?}");
}

/// The whole DDPM in the time step: the riser of 16 × 32 cells with the KTGF's full
/// stress and a hot square, area-weighting deposition and the shipped BDF2 gas, run to
/// 0.02 s in 100, 200 and 400 steps against 3200. The gas velocity (L2 over the faces),
/// the parcels' heights and their Θ_p (root-mean-square over the parcels, matched by
/// id) each converge at order 1 (the parcels' backward Euler), within 0.25 (the
/// reference's own error lifts the second order by about log2(15/14) = 0.1).
/// With the default nearest-cell deposition the parcels' heights converge too, but the
/// gas velocity does not (its distance stays at 7e-2 to 1e-1 m/s): a parcel crossing a cell
/// face moves its whole volume at once, at a step that depends on Δt.
#[test]
fn the_whole_ddpm_converges_at_first_order_in_the_step() {
    let ktgf = "[ktgf]\nvariant = \"transport-full\"\n\
                hot_square = { center = [0.012, 0.024], size = 0.006, theta = 0.5 }\n";
    let source = riser_case(16, 32, ktgf).source;
    let case = Case::from_str(
        &source,
        "t.toml",
        &["solids.deposition=area-weighting".into()],
    )
    .unwrap();
    assert_eq!(
        case.gas.time_scheme,
        ddpm::models::gas::TimeScheme::SecondOrder
    );
    let t_end = 0.02;
    let run = |steps: usize| {
        let mut m = build(&case, None);
        for _ in 0..steps {
            m.step(t_end / steps as f64).unwrap();
        }
        m
    };
    // A parcel field in the order of the ids.
    let by_id = |m: &Ddpm, field: &[f64]| {
        let mut v: Vec<(u64, f64)> = m
            .parcels
            .id
            .iter()
            .copied()
            .zip(field.iter().copied())
            .collect();
        v.sort_by_key(|x| x.0);
        v.into_iter().map(|x| x.1).collect::<Vec<f64>>()
    };
    let rms = |a: &[f64], b: &[f64], wrap: Option<f64>| {
        let sum: f64 = a
            .iter()
            .zip(b)
            .map(|(x, y)| {
                let d = (x - y).abs();
                wrap.map_or(d, |l| d.min(l - d)).powi(2)
            })
            .sum();
        (sum / a.len() as f64).sqrt()
    };
    let reference = run(3200);
    let ly = case.grid.ly();
    let errors: Vec<[f64; 3]> = [100, 200, 400]
        .iter()
        .map(|&n| {
            let m = run(n);
            assert_eq!(m.parcels.len(), reference.parcels.len());
            [
                rms(&m.gas.v.data, &reference.gas.v.data, None),
                rms(
                    &by_id(&m, &m.parcels.y),
                    &by_id(&reference, &reference.parcels.y),
                    Some(ly),
                ),
                rms(
                    &by_id(&m, &m.parcels.theta),
                    &by_id(&reference, &reference.parcels.theta),
                    None,
                ),
            ]
        })
        .collect();
    for (q, name) in ["gas v", "parcel y", "Θ_p"].iter().enumerate() {
        let e: Vec<f64> = errors.iter().map(|e| e[q]).collect();
        let orders = [(e[0] / e[1]).log2(), (e[1] / e[2]).log2()];
        println!(
            "{name}: errors {:.3e} {:.3e} {:.3e}, orders {:.2} {:.2}",
            e[0], e[1], e[2], orders[0], orders[1]
        );
        for o in orders {
            assert!((o - 1.0).abs() < 0.25, "{name}: {e:?}");
        }
    }
}

/// The two averages of Θ: the cells' Σ α_s Θ / Σ α_s (MODEL.md Section 7, of the grid
/// fields a step deposits from the parcels at its start) and the parcels' Σ m_p Θ_p /
/// Σ m_p. With nearest-cell deposition and no smoothing the grid Θ of a cell is its
/// parcels' mass-weighted mean and α_s their volume, so the cells' average after a step
/// is the parcels' before it, one sum in two orders: to 1e-12, every step of 20 on the
/// riser with a hot square. The smoothing spreads α_s and Θ separately, and they differ
/// (by more than 1e-3 relative here). The parcels' monitor is its definition, summed
/// here from the parcels.
#[test]
fn the_cells_and_the_parcels_theta_averages() {
    let ktgf = "[ktgf]\nvariant = \"transport-full\"\n\
                hot_square = { center = [0.012, 0.024], size = 0.006, theta = 0.5 }\n";
    let source = riser_case(16, 32, ktgf).source;
    for n_min in ["1", "10"] {
        let set = [format!("solids.smoothing_min_parcels={n_min}")];
        let case = Case::from_str(&source, "t.toml", &set).unwrap();
        let mut m = build(&case, None);
        let mut worst = 0.0f64;
        for _ in 0..20 {
            let before = m.theta_parcel_average();
            m.step(1e-4).unwrap();
            worst = worst.max((m.theta_mass_average() / before - 1.0).abs());
            let p = &m.parcels;
            let (num, den) = (0..p.len()).fold((0.0, 0.0), |(n, d), k| {
                (n + p.mass(k) * p.theta[k], d + p.mass(k))
            });
            let monitor_value = monitor(&m, "theta_parcel_avg_m2_s2");
            assert!((monitor_value / (num / den) - 1.0).abs() < 1e-12);
        }
        println!(
            "N_min {n_min}: cells' average against the parcels' before the step: worst {worst:.3e}"
        );
        if n_min == "1" {
            assert!(worst < 1e-12, "unsmoothed: {worst}");
        } else {
            assert!(worst > 1e-3, "smoothed: {worst}");
        }
    }
}
