//! `ddpm plot`: a run folder's monitors drawn into `monitors.png`.

use super::BAD_INPUT;
use std::path::Path;
use std::process::ExitCode;

use crate::io::picture;

/// Draws monitors.csv of a run folder into monitors.png.
pub(crate) fn plot(dir: &Path, wanted: &[String]) -> ExitCode {
    let path = dir.join("monitors.csv");
    let table = match crate::simulation::MonitorTable::read(&path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(BAD_INPUT);
        }
    };
    let (header, rows) = (&table.header, &table.rows);
    let default: &[&str] = if table.column("solids_flux_kg_m2s").is_some() {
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
    let names: Vec<&str> = if wanted.is_empty() {
        default.to_vec()
    } else {
        wanted.iter().map(String::as_str).collect()
    };
    let mut series = Vec::new();
    for n in &names {
        let Some(k) = table.column(n) else {
            eprintln!(
                "error: {} has no monitor `{n}`; it has: {}",
                path.display(),
                header[2..].join(", ")
            );
            return ExitCode::from(BAD_INPUT);
        };
        series.push((
            *n,
            rows.iter()
                .map(|r| r.get(k).copied().unwrap_or(f64::NAN))
                .collect::<Vec<f64>>(),
        ));
    }
    let time: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let out = dir.join("monitors.png");
    match picture::write_time_series(&out, &time, &series) {
        Ok(()) => {
            println!("wrote {}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
