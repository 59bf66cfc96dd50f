//! Helpers shared by the integration tests.

#![allow(dead_code)] // each test crate uses some of these

use ddpm::io::case::Case;

/// The forms of a DDPM step the step-wide tests run: the instant the gas sees the
/// solids at (`solids.gas_alpha_at`) and the viscous stress (`ktgf.viscous_stress`).
pub const STEP_VARIANTS: [(&str, &str); 3] = [
    ("start-of-step", "explicit"),
    ("mid-step", "explicit"),
    ("mid-step", "implicit"),
];
use std::fs;
use std::path::Path;

/// A case named `name` of `nx × ny` cells of 1.5 mm with the boundary types `sides`
/// (left, right, bottom, top), Δt = 1e-4 s to 1 s, and `extra` (further sections).
pub fn grid_case(
    name: &str,
    seed: u64,
    nx: usize,
    ny: usize,
    sides: [&str; 4],
    extra: &str,
) -> Case {
    let text = format!(
        r#"
[case]
name = "{name}"
model = "ddpm"
seed = {seed}
[grid]
lx = {lx}
ly = {ly}
nx = {nx}
ny = {ny}
[boundaries]
left = {{ type = "{l}" }}
right = {{ type = "{r}" }}
bottom = {{ type = "{b}" }}
top = {{ type = "{t}" }}
[time]
dt = 1e-4
end = 1.0
{extra}
"#,
        lx = nx as f64 * 0.0015,
        ly = ny as f64 * 0.0015,
        l = sides[0],
        r = sides[1],
        b = sides[2],
        t = sides[3],
    );
    Case::from_str(&text, &format!("{name}.toml"), &[]).unwrap()
}

/// The files a `.pvd` series lists, in order.
pub fn pvd_files(pvd: &Path) -> Vec<String> {
    fs::read_to_string(pvd)
        .unwrap()
        .lines()
        .filter_map(|l| l.split("file=\"").nth(1))
        .map(|s| s.trim_end_matches("\"/>").to_string())
        .collect()
}

/// `--set` overrides that shrink the shipped `riser-ktgf` case to a 16 × 24 section with
/// a hot square inside it.
pub const SMALL_RISER: &[&str] = &[
    "--set",
    "grid.lx=0.024",
    "--set",
    "grid.ly=0.036",
    "--set",
    "ktgf.hot_square={center=[0.012,0.018],size=0.006,theta=1.0}",
];

/// A run of the built-in KTGF riser on the cells of [`SMALL_RISER`] into `dir`, with
/// the settings `set` (each a `--set`); panics with its stderr if it fails.
pub fn small_ktgf_run(dir: &Path, set: &[&str]) {
    let mut cmd = assert_cmd::Command::cargo_bin("ddpm").unwrap();
    cmd.args(["run", "riser-ktgf"]).args(SMALL_RISER);
    for kv in set {
        cmd.args(["--set", kv]);
    }
    let st = cmd.arg("--out").arg(dir).output().unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
}

/// A blob of solids near packing: 720 parcels of 100 μm (ρ_p = 1500 kg/m³, at rest,
/// Θ = 0.01 m²/s²) placed at random (seed 9) over the 6 × 6 cells from cell (5, 5) of
/// `grid`, holding α_s = 0.6 on average there.
pub fn dense_blob(grid: &ddpm::grid::Grid) -> ddpm::parcels::Parcels {
    use ddpm::parcels::random::{Purpose, Stream};
    let (d, n): (f64, usize) = (100e-6, 36 * 20);
    let weight =
        0.6 * 36.0 * grid.cell_volume() / (n as f64 * std::f64::consts::PI / 6.0 * d.powi(3));
    let mut rng = Stream::new(9, Purpose::InitialPositions, 1);
    let mut p = ddpm::parcels::Parcels::default();
    for id in 0..n {
        let (x, y) = (
            (5.0 + 6.0 * rng.uniform()) * grid.dx,
            (5.0 + 6.0 * rng.uniform()) * grid.dy,
        );
        p.push(ddpm::parcels::NewParcel {
            x,
            y,
            u: 0.0,
            v: 0.0,
            d,
            rho: 1500.0,
            weight,
            theta: 0.01,
            tag: 0,
            id: id as u64,
        });
    }
    p
}
