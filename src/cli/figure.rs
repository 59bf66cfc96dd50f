//! `ddpm figure`: figures of several run folders in the study's manner — snapshots of
//! one field side by side (rows and columns by keys of the runs' cases) with one colour
//! bar, and the study's measures against a key with error bars, one series per value of
//! another key. PNG, or SVG for `.svg`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use super::BAD_INPUT;
use crate::io::compare;
use crate::io::plot::{self, field::Scale, figure};
use crate::io::vtk;

/// The colour scale of a snapshot figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum ScaleArg {
    Linear,
    Log,
}

/// The measures of the study (MODEL.md Section 7) a measure figure draws.
const MEASURES: [&str; 3] = ["solids_flux_kg_m2s", "alpha_std", "theta_mass_avg_m2_s2"];

/// A run folder's case, flattened to `table.key = value` (from its summary, else its
/// `case.toml`).
fn settings(dir: &Path) -> Result<BTreeMap<String, String>, String> {
    let from_summary = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|s| s.get("case_file")?.as_str().map(str::to_string));
    let text = match from_summary {
        Some(t) => t,
        None => std::fs::read_to_string(dir.join("case.toml"))
            .map_err(|e| format!("{}: {e}", dir.join("case.toml").display()))?,
    };
    compare::flattened(&text).map_err(|e| format!("{}: {e}", dir.display()))
}

/// The value of `key` in a run's case, as shown (strings without their quotes).
fn value_of(s: &BTreeMap<String, String>, key: &str) -> String {
    s.get(key)
        .map(|v| v.trim_matches('"').to_string())
        .unwrap_or_else(|| "—".into())
}

/// Values in order: numerically where they are numbers.
fn sorted(mut v: Vec<String>) -> Vec<String> {
    v.sort_by(|a, b| match (a.parse::<f64>(), b.parse::<f64>()) {
        (Ok(x), Ok(y)) => x.total_cmp(&y),
        _ => a.cmp(b),
    });
    v.dedup();
    v
}

/// The field `name` of a run at the output nearest `time` (default: its last), from its
/// VTK series; `gas_speed` and `solids_speed` are the magnitudes of the velocities.
fn snapshot(dir: &Path, name: &str, time: Option<f64>) -> Result<figure::Snapshot, String> {
    let series = vtk::read_pvd(&dir.join("fields.pvd"))?;
    let chosen = match time {
        Some(t) => series
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs())),
        None => series.last(),
    }
    .ok_or_else(|| format!("{}: no field outputs", dir.join("fields.pvd").display()))?;
    let (grid, t, arrays) = vtk::read_vti(&dir.join(&chosen.1))?;
    let vector = match name {
        "gas_speed" => Some("gas_velocity_m_s"),
        "solids_speed" => Some("solids_velocity_m_s"),
        _ => None,
    };
    let values = match vector {
        Some(v) => arrays
            .iter()
            .find(|a| a.0 == v && a.1 == 3)
            .map(|a| a.2.chunks_exact(3).map(|c| c[0].hypot(c[1])).collect()),
        None => arrays
            .iter()
            .find(|a| a.0 == name && a.1 == 1)
            .map(|a| a.2.clone()),
    };
    let values = values.ok_or_else(|| {
        let names: Vec<&str> = arrays.iter().map(|a| a.0.as_str()).collect();
        format!(
            "{}: no field {name}; it has {} (and gas_speed, solids_speed)",
            chosen.1,
            names.join(", ")
        )
    })?;
    Ok(figure::Snapshot {
        grid,
        values,
        time: t,
    })
}

/// `ddpm figure snapshots`.
pub(crate) fn snapshots(
    dirs: &[PathBuf],
    field: &str,
    time: Option<f64>,
    (rows_key, columns_key): (&str, &str),
    scale: ScaleArg,
    out: &Path,
) -> ExitCode {
    let made = (|| -> Result<figure::SnapshotGrid, String> {
        let mut runs = Vec::new();
        for d in dirs {
            let s = settings(d)?;
            runs.push((
                value_of(&s, rows_key),
                value_of(&s, columns_key),
                snapshot(d, field, time)?,
            ));
        }
        let rows = sorted(runs.iter().map(|r| r.0.clone()).collect());
        let columns = sorted(runs.iter().map(|r| r.1.clone()).collect());
        let all: Vec<f64> = runs
            .iter()
            .flat_map(|r| r.2.values.iter().copied())
            .collect();
        let scale = match scale {
            ScaleArg::Log => Scale::log_of(&all, 4.0),
            ScaleArg::Linear => Scale::linear_of(&all),
        };
        let mut panels: Vec<Vec<Option<figure::Snapshot>>> = rows
            .iter()
            .map(|_| columns.iter().map(|_| None).collect())
            .collect();
        for (r, c, s) in runs {
            let (i, j) = (
                rows.iter().position(|x| *x == r).expect("a row of its own"),
                columns
                    .iter()
                    .position(|x| *x == c)
                    .expect("a column of its own"),
            );
            panels[i][j] = Some(s);
        }
        Ok(figure::SnapshotGrid {
            field: field.to_string(),
            row_labels: rows.iter().map(|r| format!("{rows_key} = {r}")).collect(),
            column_labels: columns
                .iter()
                .map(|c| format!("{columns_key} = {c}"))
                .collect(),
            panels,
            scale,
        })
    })();
    finish(made, out)
}

/// `ddpm figure measures`.
pub(crate) fn measures(dirs: &[PathBuf], against: &str, series_key: &str, out: &Path) -> ExitCode {
    let made = (|| -> Result<figure::MeasurePlot, String> {
        let mut points: BTreeMap<String, Vec<(f64, serde_json::Value)>> = BTreeMap::new();
        for d in dirs {
            let s = settings(d)?;
            let x = value_of(&s, against);
            let x: f64 = x.parse().map_err(|_| {
                format!("{}: the key {against} is `{x}`, not a number", d.display())
            })?;
            let path = d.join("summary.json");
            let summary: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?,
            )
            .map_err(|e| format!("{}: {e}", path.display()))?;
            points
                .entry(value_of(&s, series_key))
                .or_default()
                .push((x, summary));
        }
        let measures = MEASURES
            .iter()
            .map(|m| {
                let series = points
                    .iter()
                    .map(|(label, runs)| {
                        let mut p: Vec<(f64, f64, f64)> = runs
                            .iter()
                            .filter_map(|(x, s)| {
                                let a = s.get(*m)?;
                                let mean = a.get("mean")?.as_f64()?;
                                let e = a.get("stderr").and_then(|e| e.as_f64()).unwrap_or(0.0);
                                Some((*x, mean, if e.is_finite() { e } else { 0.0 }))
                            })
                            .collect();
                        p.sort_by(|a, b| a.0.total_cmp(&b.0));
                        figure::MeasureSeries {
                            label: format!("{series_key} = {label}"),
                            points: p,
                        }
                    })
                    .collect();
                (m.to_string(), series)
            })
            .collect();
        Ok(figure::MeasurePlot {
            x_label: against.to_string(),
            measures,
        })
    })();
    finish(made, out)
}

fn finish(made: Result<impl plot::Drawing, String>, out: &Path) -> ExitCode {
    match made.and_then(|f| plot::write(out, &f).map_err(|e| e.to_string())) {
        Ok(()) => {
            println!("wrote {}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(BAD_INPUT)
        }
    }
}
