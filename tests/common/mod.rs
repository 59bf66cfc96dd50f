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
