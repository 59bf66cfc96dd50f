//! The memory a case needs, estimated before anything is allocated, against the
//! machine's, so that a case too large for the machine is refused with both named
//! rather than dying of a failed allocation.
//!
//! The estimate is linear in the cells and the parcels, its coefficients measured as
//! the peak resident memory of runs of the shipped cases on grids of 8,911 to 160,000
//! cells and with 89,110 to 356,440 parcels (outputs and checkpoints included):
//! about 800 bytes a cell for the gas alone, 1,430 with the DDPM's fields, 395 a parcel,
//! and 7 MB besides. The coefficients here are those rounded up.

use crate::io::case::{Case, ModelKind};

/// Bytes besides the cells and parcels (the program, its threads, its buffers).
const FIXED_BYTES: f64 = 8e6;
/// Bytes a cell for the gas alone and with a solids model's fields.
const GAS_BYTES_PER_CELL: f64 = 850.0;
const SOLIDS_BYTES_PER_CELL: f64 = 1500.0;
/// Bytes a parcel, with the chunks' buffers and the outputs.
const BYTES_PER_PARCEL: f64 = 420.0;

/// The estimated peak memory of a run of `case`, bytes: its cells, its initial parcels.
pub fn estimate(case: &Case) -> f64 {
    let cells = case.grid.n_cells() as f64;
    let (per_cell, parcels) = match (case.model, &case.solids) {
        (ModelKind::Ddpm, Some(s)) => {
            let initial = if s.volume_fraction > 0.0 {
                s.parcels_per_cell * cells
            } else {
                0.0
            };
            (SOLIDS_BYTES_PER_CELL, initial)
        }
        _ => (GAS_BYTES_PER_CELL, 0.0),
    };
    FIXED_BYTES + per_cell * cells + BYTES_PER_PARCEL * parcels
}

/// The machine's total and available memory, bytes, where the system says
/// (`/proc/meminfo`); `None` elsewhere.
pub fn machine() -> Option<(f64, f64)> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let field = |name: &str| {
        text.lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<f64>().ok())
            .map(|kb| kb * 1024.0)
    };
    let total = field("MemTotal:")?;
    Some((total, field("MemAvailable:").unwrap_or(total)))
}

/// Whether `case` fits the machine: an error naming the estimate and the machine's
/// memory where the estimate exceeds its total memory.
pub fn check(case: &Case) -> Result<(), String> {
    let need = estimate(case);
    match machine() {
        Some((total, _)) if need > total => Err(format!(
            "case `{}` needs about {} of memory ({} cells{}), more than this machine has ({})",
            case.name,
            human(need),
            case.grid.n_cells(),
            parcels_note(case),
            human(total)
        )),
        _ => Ok(()),
    }
}

/// A one-line statement of the estimate and the machine's memory, for `ddpm check`.
pub fn describe(case: &Case) -> String {
    let need = estimate(case);
    match machine() {
        Some((total, available)) => format!(
            "memory ≈ {} ({} available of {})",
            human(need),
            human(available),
            human(total)
        ),
        None => format!("memory ≈ {}", human(need)),
    }
}

fn parcels_note(case: &Case) -> String {
    match &case.solids {
        Some(s) if s.volume_fraction > 0.0 => format!(
            ", {:.3e} parcels",
            s.parcels_per_cell * case.grid.n_cells() as f64
        ),
        _ => String::new(),
    }
}

/// Bytes as MB, GB or TB.
fn human(bytes: f64) -> String {
    if bytes >= 1e12 {
        format!("{:.1} TB", bytes / 1e12)
    } else if bytes >= 1e9 {
        format!("{:.1} GB", bytes / 1e9)
    } else {
        format!("{:.0} MB", bytes / 1e6)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The estimate of the shipped riser (8,911 cells, 89,110 parcels) lies above its
    /// measured peak of 54.7 MB and within 30 % of it; a 10⁵ × 10⁵ grid needs terabytes.
    #[test]
    fn the_estimate_is_near_what_a_run_takes() {
        let riser = crate::io::case::find_builtin("riser-short").unwrap();
        let case = Case::from_str(riser.text, "riser-short", &[]).unwrap();
        let e = estimate(&case);
        assert!(e > 54.7e6 && e < 1.3 * 54.7e6, "{e}");
        let set = [
            "grid.cell_size=2e-6".into(),
            "solids.diameter=1e-6".into(),
            "solids.parcels_per_cell=1e-3".into(),
        ];
        let huge = Case::from_str(riser.text, "riser-short", &set).unwrap();
        assert!(estimate(&huge) > 1e12, "{}", estimate(&huge));
        if let Some((total, _)) = machine() {
            assert!(check(&huge).unwrap_err().contains(&human(total)));
        }
        assert_eq!(human(2.5e12), "2.5 TB");
    }
}
