//! Verification of the KTGF on the DDPM parcels: Haff's cooling law for the transported
//! granular temperature, the granular-pressure push, the shear wave of the viscous
//! force, the drag relaxation, the time step near packing, and (ignored, an hour) the
//! three variants at full size.

use ddpm::io::case::Case;
use ddpm::io::setup;
use ddpm::models::Model;
use ddpm::models::ddpm::Ddpm;
use ddpm::parcels::{NewParcel, Parcels};
use std::f64::consts::PI;

mod common;

/// A case with `nx × ny` cells of 1.5 mm and the given boundaries and extras.
fn case(nx: usize, ny: usize, sides: [&str; 4], extra: &str) -> Case {
    common::grid_case("ktgf-test", 3, nx, ny, sides, extra)
}

/// Parcels on a lattice, `per` × `per` in every cell, holding the volume fraction
/// `alpha`, with Θ_p = theta(x).
fn lattice(c: &Case, per: usize, alpha: f64, theta: impl Fn(f64) -> f64) -> Parcels {
    let g = &c.grid;
    let d = 100e-6;
    let weight = alpha * g.cell_volume() / ((per * per) as f64 * PI / 6.0 * d * d * d);
    let mut p = Parcels::default();
    let mut id = 0;
    for j in 0..g.ny * per {
        for i in 0..g.nx * per {
            let (x, y) = (
                (i as f64 + 0.5) * g.dx / per as f64,
                (j as f64 + 0.5) * g.dy / per as f64,
            );
            p.push(NewParcel {
                x,
                y,
                u: 0.0,
                v: 0.0,
                d,
                rho: 1500.0,
                weight,
                theta: theta(x),
                tag: 0,
                id,
            });
            id += 1;
        }
    }
    p
}

const PERIODIC: [&str; 4] = ["periodic"; 4];
const STILL: &str = "[physics]\ngravity = [0.0, 0.0]\n[gas]\nsuperficial_velocity = 0.0\n";

/// Homogeneous cooling of a granular gas at rest (no drag, uniform α_s = 0.1): the
/// transported Θ_p follows Haff's law Θ(t) = Θ0 / (1 + t/τ)², τ = 2/(c √Θ0), with
/// c = γ̂ / (1.5 α ρ) from γ_Θ = γ̂ Θ^{3/2}.
#[test]
fn homogeneous_cooling_follows_haffs_law() {
    let extra = format!(
        "{STILL}[solids]\nvolume_fraction = 0.0\ndrag = \"none\"\n[ktgf]\nvariant = \"transport-full\"\n"
    );
    let c = case(6, 6, PERIODIC, &extra);
    let (alpha, theta0) = (0.1, 1.0);
    let mut m: Ddpm = setup::ddpm(&c, Some(lattice(&c, 4, alpha, |_| theta0)));
    let k = c.ktgf.as_ref().unwrap().settings.closures;
    let rate = k.dissipation_coefficient(alpha) / (1.5 * alpha * 1500.0);
    let tau = 2.0 / (rate * theta0.sqrt());
    let dt = tau / 1000.0;
    let mut worst = 0.0f64;
    for n in 1..=3000 {
        m.step(dt).unwrap();
        let t = n as f64 * dt;
        let haff = theta0 / (1.0 + t / tau).powi(2);
        for &th in &m.parcels.theta {
            worst = worst.max((th - haff).abs() / haff);
        }
    }
    println!("τ = {tau:.4e} s, worst relative deviation from Haff's law over 3τ: {worst:.3e}");
    // The sink is linearised implicitly (first order): the error is about Δt/τ = 1e-3.
    assert!(worst < 1e-3, "deviation {worst}");
    assert!(
        m.parcels
            .u
            .iter()
            .chain(&m.parcels.v)
            .all(|v| v.abs() < 1e-12),
        "a uniform granular gas must not move"
    );
}

/// The observed order of Haff's cooling in Δt: the error at t = τ with Δt = τ/100,
/// τ/200 and τ/400. The sink γ ∝ Θ^{3/2} is linearised about Θ_pⁿ and taken implicitly
/// (backward Euler), a first-order scheme: expected order 1, within 0.1 (the next term
/// of the error is O(Δt²), a few per cent of the first at these steps).
#[test]
fn haffs_cooling_converges_at_first_order_in_the_step() {
    let extra = format!(
        "{STILL}[solids]\nvolume_fraction = 0.0\ndrag = \"none\"\n[ktgf]\nvariant = \"transport-full\"\n"
    );
    let c = case(4, 4, PERIODIC, &extra);
    let (alpha, theta0) = (0.1, 1.0f64);
    let k = c.ktgf.as_ref().unwrap().settings.closures;
    let rate = k.dissipation_coefficient(alpha) / (1.5 * alpha * 1500.0);
    let tau = 2.0 / (rate * theta0.sqrt());
    let errors: Vec<f64> = [100usize, 200, 400]
        .iter()
        .map(|&n| {
            let mut m: Ddpm = setup::ddpm(&c, Some(lattice(&c, 2, alpha, |_| theta0)));
            let dt = tau / n as f64;
            for _ in 0..n {
                m.step(dt).unwrap();
            }
            let haff = theta0 / 4.0;
            m.parcels
                .theta
                .iter()
                .map(|th| (th - haff).abs() / haff)
                .fold(0.0, f64::max)
        })
        .collect();
    let orders = [
        (errors[0] / errors[1]).log2(),
        (errors[1] / errors[2]).log2(),
    ];
    println!("Haff at t = τ: errors {errors:?}, orders {orders:?}");
    assert!(
        orders.iter().all(|o| (o - 1.0).abs() < 0.1),
        "orders {orders:?}"
    );
}

/// A parcel relaxing to the gas at rest under Schiller–Naumann drag (a single parcel of
/// negligible mass in a periodic box, no gravity): the parcel's drag is backward Euler in
/// the velocity with F_D of the start of the step, first order. Against the exact
/// relaxation, du/dt = −F(|u|) u with F = 18 μ/(ρ_p d²)(1 + 0.15 Re^0.687), integrated
/// here by RK4 in 10⁵ steps (an error far below the scheme's), the error at t = τ_p with
/// Δt = τ_p/50, /100 and /200 falls at the expected order 1, within 0.1, with the gas
/// stepped at first and at second order alike (the parcels' coupling is backward Euler in
/// both).
#[test]
fn a_parcel_relaxes_to_the_gas_at_first_order_in_the_step() {
    for scheme in ["first-order", "second-order"] {
        let extra =
            format!("{STILL}[solids]\nvolume_fraction = 0.0\ndrag = \"schiller-naumann\"\n");
        let c = case(4, 4, PERIODIC, &extra);
        let c = Case::from_str(
            &c.source,
            "relax.toml",
            &[format!("time.scheme=\"{scheme}\"")],
        )
        .unwrap();
        let (rho_p, d, rho_g, mu) = (1500.0, 100e-6, 1.225, 1.7894e-5);
        let tau_p = rho_p * d * d / (18.0 * mu);
        let u0 = 0.02;
        let f = |u: f64| {
            let re = rho_g * d * u.abs() / mu;
            -18.0 * mu / (rho_p * d * d) * (1.0 + 0.15 * re.powf(0.687)) * u
        };
        let exact = {
            let (n, mut u) = (100_000, u0);
            let h = tau_p / n as f64;
            for _ in 0..n {
                let k1 = f(u);
                let k2 = f(u + 0.5 * h * k1);
                let k3 = f(u + 0.5 * h * k2);
                let k4 = f(u + h * k3);
                u += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            }
            u
        };
        let errors: Vec<f64> = [50usize, 100, 200]
            .iter()
            .map(|&n| {
                let mut p = Parcels::default();
                p.push(NewParcel {
                    x: 0.003,
                    y: 0.003,
                    u: u0,
                    v: 0.0,
                    d,
                    rho: rho_p,
                    weight: 1e-6,
                    theta: 0.0,
                    tag: 0,
                    id: 0,
                });
                let mut m: Ddpm = setup::ddpm(&c, Some(p));
                for _ in 0..n {
                    m.step(tau_p / n as f64).unwrap();
                }
                (m.parcels.u[0] - exact).abs() / exact
            })
            .collect();
        let orders = [
            (errors[0] / errors[1]).log2(),
            (errors[1] / errors[2]).log2(),
        ];
        println!(
            "Stokes relaxation at t = τ_p, gas {scheme}: errors {errors:?}, orders {orders:?}"
        );
        assert!(
            orders.iter().all(|o| (o - 1.0).abs() < 0.1),
            "{scheme}: orders {orders:?}"
        );
    }
}

/// A shear wave u = A sin(k y) of the parcels' velocity, one wavelength over `ny`
/// periodic cells (`nx` across), `per` × `per` parcels a cell at uniform α_s = 0.1 and
/// Θ = 0.02 (restitution 1: no dissipation; no drag, no gravity, so that the KTGF force
/// acts alone), with the viscous stress `viscous`.
struct ShearWave {
    m: Ddpm,
    /// The wavenumber, 1/m; the cell size across the wave, m.
    k: f64,
    h: f64,
    /// ν = μ_s/ρ_s, m²/s.
    nu: f64,
}

impl ShearWave {
    fn new(nx: usize, ny: usize, per: usize, amp: f64, viscous: &str) -> Self {
        let extra = format!(
            "{STILL}[solids]\nvolume_fraction = 0.0\ndrag = \"none\"\nsmoothing_min_parcels = 1\n\
             [ktgf]\nvariant = \"transport-full\"\nrestitution = 1.0\nviscous_stress = \"{viscous}\"\n"
        );
        let (alpha, theta0) = (0.1, 0.02);
        let c = case(nx, ny, PERIODIC, &extra);
        let (k, h) = (2.0 * PI / c.grid.ly(), c.grid.dy);
        let mut p = lattice(&c, per, alpha, |_| theta0);
        for i in 0..p.len() {
            p.u[i] = amp * (k * p.y[i]).sin();
        }
        let nu = c.ktgf.as_ref().unwrap().settings.closures.mu(alpha, theta0) / 1500.0;
        ShearWave {
            m: setup::ddpm(&c, Some(p)),
            k,
            h,
            nu,
        }
    }

    /// The rate of the discrete operator, ν sin²(kh)/h² (1/s).
    fn discrete_rate(&self) -> f64 {
        self.nu * (self.k * self.h).sin().powi(2) / (self.h * self.h)
    }

    /// The wave's amplitude from the parcels: 2/N Σ u_p sin(k y_p) (their velocities
    /// within a cell move together, so the projection decays as the cell means do).
    fn amplitude(&self) -> f64 {
        let p = &self.m.parcels;
        2.0 * (0..p.len())
            .map(|i| p.u[i] * (self.k * p.y[i]).sin())
            .sum::<f64>()
            / p.len() as f64
    }

    /// The decay rate of the amplitude over `steps` steps of `dt` (1/s).
    fn rate(&mut self, dt: f64, steps: usize) -> f64 {
        let a0 = self.amplitude();
        for _ in 0..steps {
            self.m.step(dt).unwrap();
        }
        -(self.amplitude() / a0).ln() / (steps as f64 * dt)
    }
}

/// An analytic check of the KTGF viscous force itself: the shear wave ([`ShearWave`])
/// decays as du/dt = (μ_s/ρ_s) ∂²u/∂y², μ_s the shear viscosity per unit volume
/// fraction. The force's discrete form (the cell gradient and then the face differences
/// of τ_xy, each central over two cells) has the symbol −sin²(kh)/h² for ∂²/∂y², and the
/// explicit step a growth factor 1 − Δt ν sin²(kh)/h² a step, ν = μ_s/ρ_s. The
/// cell-mean amplitude of the wave must follow that closed form to 1e-3 over 400 steps,
/// and its rate lies within (kh)²/3 + 1 % of the continuum's ν k²: a factor 2 in the
/// viscous force, or the α_s applied twice, fails both.
#[test]
fn a_shear_wave_decays_at_the_rate_of_the_shear_viscosity() {
    let mut wave = ShearWave::new(4, 16, 4, 1e-3, "explicit");
    let (k, h, nu, discrete) = (wave.k, wave.h, wave.nu, wave.discrete_rate());
    let a0 = wave.amplitude();
    let dt = 0.05 / discrete / 400.0;
    let steps = 400;
    for _ in 0..steps {
        wave.m.step(dt).unwrap();
    }
    let a = wave.amplitude();
    // Every parcel of a cell takes the cell's acceleration, made from the cell's mean
    // velocity: the four parcels across a cell (offsets o = ((l + ½)/4 − ½) h about its
    // centre) sample the sine, so the cell mean is m_c A sin(k y_c), m_c the mean of
    // cos(k o), and only the share m_c² of the projection decays; the rest, the parcels'
    // spread about their cell means, stays.
    let mc = (0..4)
        .map(|l| (k * ((l as f64 + 0.5) / 4.0 - 0.5) * h).cos())
        .sum::<f64>()
        / 4.0;
    let cm = mc * mc;
    let growth = (1.0 - dt * discrete).powi(steps);
    let want = a0 * (1.0 - cm) + a0 * cm * growth;
    println!(
        "shear wave: ν = {nu:.4e} m²/s, amplitude {a0:.6e} → {a:.6e}, closed form {want:.6e}; \
         decaying share {cm:.6}"
    );
    assert!(
        (a - want).abs() < 1e-3 * (a0 - want).abs().max(1e-30) + 1e-12,
        "{a} against {want}"
    );
    let rate = -(((a - a0 * (1.0 - cm)) / (a0 * cm)).ln()) / (steps as f64 * dt);
    let continuum = nu * k * k;
    assert!(
        (rate / continuum - 1.0).abs() < (k * h).powi(2) / 3.0 + 0.01,
        "rate {rate:.4e} against ν k² = {continuum:.4e}"
    );
}

/// The shear wave's decay rate in the grid: one wavelength over 8, 16 and 32 cells, one
/// parcel a cell at its centre (the cell mean is the parcel's velocity), at a step small
/// enough that its own error, O(Δt), is below 1e-4 of the rate: the rate's error against
/// the continuum's ν k² falls at order 2 (within 0.1), as the two central differences of
/// the viscous force imply (1 − sin²(kh)/(kh)² ≈ (kh)²/3).
#[test]
fn the_shear_waves_rate_converges_at_second_order_in_the_grid() {
    let errors: Vec<f64> = [8usize, 16, 32]
        .iter()
        .map(|&ny| {
            let mut wave = ShearWave::new(2, ny, 1, 1e-3, "explicit");
            let continuum = wave.nu * wave.k * wave.k;
            let steps = 400;
            let rate = wave.rate(0.02 / continuum / steps as f64, steps);
            (rate / continuum - 1.0).abs()
        })
        .collect();
    let orders = [
        (errors[0] / errors[1]).log2(),
        (errors[1] / errors[2]).log2(),
    ];
    println!("shear wave in the grid: rate errors {errors:?}, orders {orders:?}");
    assert!(
        orders.iter().all(|o| (o - 2.0).abs() < 0.1),
        "orders {orders:?}"
    );
}

/// The shear wave's decay rate in the step, on 16 cells a wavelength (one parcel a cell):
/// at Δt ν_h = 0.04, 0.02 and 0.01, ν_h = ν sin²(kh)/h² the rate of the discrete
/// operator, over a decay of 0.4, the rate's error against ν_h falls at order 1 (within
/// 0.1) with the viscous stress explicit (the factor 1 − Δt ν_h a step, its rate
/// −ln(1 − Δt ν_h)/Δt to 1e-6) and implicit (observed errors 3.6 times the explicit's).
/// The amplitude, 1e-6 m/s, keeps every parcel inside its cell: a parcel crossing a cell
/// face a step before its neighbour changes two cells' α_s, which at 1e-3 m/s shows as
/// 5e-3 of the rate.
#[test]
fn the_shear_waves_rate_converges_at_first_order_in_the_step() {
    for viscous in ["explicit", "implicit"] {
        let errors: Vec<f64> = [0.04, 0.02, 0.01]
            .iter()
            .map(|&f| {
                let mut wave = ShearWave::new(2, 16, 1, 1e-6, viscous);
                let discrete = wave.discrete_rate();
                let rate = wave.rate(f / discrete, (0.4 / f).round() as usize);
                if viscous == "explicit" {
                    let closed_form = -(1.0f64 - f).ln() / f;
                    assert!(
                        (rate / discrete - closed_form).abs() < 1e-6,
                        "{rate} at {f}"
                    );
                }
                (rate / discrete - 1.0).abs()
            })
            .collect();
        let orders = [
            (errors[0] / errors[1]).log2(),
            (errors[1] / errors[2]).log2(),
        ];
        println!(
            "shear wave in the step, {viscous}: rate errors {errors:.3?}, orders {orders:.3?}"
        );
        assert!(
            orders.iter().all(|o| (o - 1.0).abs() < 0.1),
            "{viscous}: {errors:?}"
        );
    }
}

/// A cloud at rest with uniform α_s and a linear Θ(x) is pushed down the granular
/// pressure gradient: du/dt = −(∂p_s/∂x)/(α_s ρ_p) = −[1 + 2(1+e) α g0] dΘ/dx, in both
/// the pressure-only and the full-stress force (the viscous stress vanishes at rest).
#[test]
fn granular_pressure_gradient_pushes_the_cloud() {
    for variant in ["transport-pressure", "transport-full"] {
        let extra = format!(
            "{STILL}[solids]\nvolume_fraction = 0.0\ndrag = \"none\"\n[ktgf]\nvariant = \"{variant}\"\n"
        );
        let sides = ["free-slip-wall", "free-slip-wall", "periodic", "periodic"];
        let c = case(10, 4, sides, &extra);
        let (alpha, theta0, slope) = (0.2, 0.05, 2.0);
        let mut m = setup::ddpm(&c, Some(lattice(&c, 4, alpha, |x| theta0 + slope * x)));
        let dt = 1e-5;
        m.step(dt).unwrap();
        let k = c.ktgf.as_ref().unwrap().settings.closures;
        let expected = -(1.0 + 2.0 * (1.0 + k.restitution) * alpha * k.g0(alpha)) * slope;
        let g = &c.grid;
        let mut checked = 0;
        for i in 0..m.parcels.len() {
            // Parcels at least a cell away from the walls, whose faces are all interior.
            let x = m.parcels.x[i];
            if x > 1.5 * g.dx && x < g.lx() - 1.5 * g.dx {
                let a = m.parcels.u[i] / dt;
                assert!(
                    (a - expected).abs() < 1e-9 * expected.abs(),
                    "{variant}: du/dt = {a}, expected {expected}"
                );
                assert!(m.parcels.v[i].abs() < 1e-12);
                checked += 1;
            }
        }
        assert!(checked > 100);
    }
}

/// A blob of solids near packing (α_s ≈ 0.6 over 6 × 6 cells, Θ = 0.01) released in
/// the riser gas, run by the simulation's time-step policy for 0.02 s of Δt = 1e-4 s:
/// the granular sound speed of the blob, c² = dp_s/d(α_s ρ_s), asks for shorter steps.
/// Every step is the case's Δt halved the fewest times (at most 10) that bring it to the
/// model's limit CFL · h / c_max, evaluated before the step (the last one cut to end at
/// the end time); each shortened step is
/// counted in `dt_reduced_steps`; the limit at the end is the one recomputed here from
/// the cells' α_s and Θ with the closures (to 1e-12); and Θ_p stays finite and ≥ 0. g0
/// is at its cap in part of the blob.
#[test]
fn near_packing_the_step_follows_the_granular_sound_speed() {
    let extra = "[gas]\nsuperficial_velocity = 1.0\n[solids]\nvolume_fraction = 0.0\n[ktgf]\nvariant = \"transport-full\"\n";
    let c = case(16, 16, PERIODIC, extra);
    let g = c.grid.clone();
    let p = common::dense_blob(&g);
    let m = setup::ddpm(&c, Some(p));
    let (dt, cfl) = (1e-4, m.granular_cfl);
    let first_limit = m.max_dt();
    let mut sim =
        ddpm::simulation::Simulation::new(m, dt, 0.02, ddpm::simulation::Schedule::EveryTime(1e-3));
    // The time after each step and the limit the model then sets for the next.
    struct Steps(Vec<(f64, Option<f64>)>);
    impl ddpm::simulation::Observer for Steps {
        fn step(&mut self, sim: &ddpm::simulation::Progress, model: &dyn Model) {
            self.0.push((sim.time, model.max_dt()));
        }
    }
    let mut steps = Steps(vec![(0.0, first_limit)]);
    sim.run(&mut steps).unwrap();
    let mut reduced = 0;
    for w in steps.0.windows(2) {
        let ((t0, limit), (t1, _)) = (w[0], w[1]);
        let halvings = limit.map_or(0, |l| {
            (0..10)
                .find(|&k| dt / (1u64 << k) as f64 <= l)
                .unwrap_or(10)
        });
        reduced += (halvings > 0) as u64;
        // The last step ends at the end time.
        let want = (dt / (1u64 << halvings) as f64).min(0.02 - t0);
        assert!(
            ((t1 - t0) - want).abs() < 1e-12 * dt,
            "at t = {t0}: a step of {} where the limit {limit:?} gives {want}",
            t1 - t0
        );
    }
    let mons = sim.latest();
    let get = |name: &str| mons.iter().find(|x| x.name == name).unwrap().value;
    println!(
        "{} steps, {reduced} shortened, g0 cap {} times",
        steps.0.len() - 1,
        get("g0_cap_count")
    );
    assert!(reduced > 0, "the blob's sound speed shortens some steps");
    assert_eq!(get("dt_reduced_steps"), reduced as f64);
    assert!(get("g0_cap_count") > 0.0);
    let m = &sim.model;
    let closures = c.ktgf.as_ref().unwrap().settings.closures;
    let c2 = m
        .alpha_s
        .data
        .iter()
        .zip(&m.ktgf_fields.theta.data)
        .filter(|(a, _)| **a > 0.0)
        .map(|(&a, &th)| closures.sound_speed_squared(a, th))
        .fold(0.0f64, f64::max);
    let limit = cfl * g.dx.min(g.dy) / c2.sqrt();
    let model_limit = m.max_dt().unwrap();
    assert!(
        (model_limit / limit - 1.0).abs() < 1e-12,
        "{model_limit} against {limit}"
    );
    assert!(m.parcels.theta.iter().all(|t| t.is_finite() && *t >= 0.0));
}

/// The shipped `riser-ktgf` case at full size (67 × 133 cells, 89,110 parcels) in the
/// three variants for 2 s each. Slow (about an hour here): `cargo test --release --
/// --ignored`.
#[test]
#[ignore = "about an hour at full size: cargo test --release -- --ignored"]
fn slow_three_variants_at_full_size() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/riser-ktgf/case.toml");
    let mut avg = Vec::new();
    for variant in ["algebraic-pressure", "transport-pressure", "transport-full"] {
        let c = Case::from_file(&path, &[format!("ktgf.variant={variant}")]).unwrap();
        let mut m = setup::ddpm(&c, None);
        let (mut sum, mut n) = (0.0, 0);
        for step in 0..20000 {
            m.step(c.dt).unwrap();
            if step >= 10000 {
                sum += m.theta_mass_average();
                n += 1;
            }
        }
        assert!(m.parcels.theta.iter().all(|t| t.is_finite() && *t >= 0.0));
        avg.push(sum / n as f64);
    }
    println!("mass-averaged Θ over 1–2 s: {avg:?}");
    assert!(avg[1] > avg[0] && avg[2] > avg[0]);
}
