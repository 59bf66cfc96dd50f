//! `ddpm plot` (and the end of every run): a run folder's monitors drawn into
//! `monitors.png` (or the file `--out` names, SVG for `.svg`), one panel a monitor with
//! its unit, the averaging window and its mean ± standard error from `summary.json`.

use super::BAD_INPUT;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::io::plot;
use crate::io::plot::series::{MonitorPlot, WindowMean};
use crate::simulation::MonitorTable;

/// The monitors drawn when none are asked for: the study's measures and G, or the gas's.
fn default_monitors(table: &MonitorTable) -> Vec<String> {
    let names: &[&str] = if table.column("solids_flux_kg_m2s").is_some() {
        &[
            "solids_flux_kg_m2s",
            "alpha_std",
            "theta_mass_avg_m2_s2",
            "mean_pressure_gradient_pa_m",
        ]
    } else {
        &[
            "mean_pressure_gradient_pa_m",
            "superficial_velocity_m_s",
            "gas_kinetic_energy_j_m",
            "continuity_residual_1_s",
        ]
    };
    names.iter().map(|s| s.to_string()).collect()
}

/// Draws the monitors `wanted` (default: [`default_monitors`]) of the run folder `dir`
/// into `out`; the window and the means come from its `summary.json` where there is one.
/// Returns the file written.
pub(crate) fn draw_monitors(dir: &Path, wanted: &[String], out: &Path) -> Result<PathBuf, String> {
    let path = dir.join("monitors.csv");
    let table = MonitorTable::read(&path)?;
    let names = if wanted.is_empty() {
        default_monitors(&table)
    } else {
        wanted.to_vec()
    };
    if let Some(n) = names.iter().find(|n| table.column(n).is_none()) {
        return Err(format!(
            "{} has no monitor `{n}`; it has: {}",
            path.display(),
            table.header[2..].join(", ")
        ));
    }
    let summary: Option<serde_json::Value> = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let stat = |n: &str| summary.as_ref().and_then(|s| s.get(n));
    let panels = names
        .iter()
        .map(|n| {
            let mean = stat(n).and_then(|a| {
                Some(WindowMean {
                    mean: a.get("mean")?.as_f64()?,
                    stderr: a.get("stderr").and_then(|e| e.as_f64()).unwrap_or(f64::NAN),
                })
            });
            (n.clone(), mean)
        })
        .collect();
    let window = names.iter().find_map(|n| {
        let a = stat(n)?;
        Some((a.get("from_s")?.as_f64()?, a.get("to_s")?.as_f64()?))
    });
    let drawing = MonitorPlot::new(&table, panels, window);
    plot::write(out, &drawing).map_err(|e| e.to_string())?;
    Ok(out.to_path_buf())
}

/// `ddpm plot DIR`.
pub(crate) fn plot(dir: &Path, wanted: &[String], out: Option<&Path>) -> ExitCode {
    let out = out.map_or_else(|| dir.join("monitors.png"), Path::to_path_buf);
    match draw_monitors(dir, wanted, &out) {
        Ok(p) => {
            println!("wrote {}", p.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(BAD_INPUT)
        }
    }
}
