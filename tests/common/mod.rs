//! Helpers shared by the integration tests.

use std::fs;
use std::path::Path;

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
