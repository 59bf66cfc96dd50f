//! The end of a run and `ddpm summarize`: the time averages of the monitors over the
//! averaging window, the summary printed and written to `summary.json`.

use super::BAD_INPUT;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use serde_json::json;

use crate::io::case::Case;
use crate::io::output::write_atomic;
use crate::io::report;
use crate::simulation::statistics;
use crate::simulation::verification::Check;
use crate::simulation::{MonitorTable, Simulation};

/// Time averages of every monitor column, from the statistics start (or the detected
/// end of the transient of the solids flux, or of the first monitor).
pub(crate) fn time_averages(
    table: &MonitorTable,
    start: Option<f64>,
) -> Vec<(String, statistics::Average)> {
    let col = |k: usize| table.rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
    let time = col(0);
    let columns: Vec<(&str, Vec<f64>)> = (2..table.header.len())
        .map(|k| (table.header[k].as_str(), col(k)))
        .collect();
    let reference = columns
        .iter()
        .position(|(n, _)| *n == "solids_flux_kg_m2s")
        .unwrap_or(0);
    statistics::averages(&time, &columns, reference, start)
}

/// `ddpm summarize`: every folder is read and averaged before any summary is written,
/// so that a bad folder or window leaves all of them as they were.
pub(crate) fn summarize(dirs: &[PathBuf], from: Option<f64>) -> ExitCode {
    if let Some(f) = from
        && !(f.is_finite() && f >= 0.0)
    {
        eprintln!("error: --from {f}: the start of the averaging window must be a time ≥ 0 s");
        return ExitCode::from(BAD_INPUT);
    }
    let mut done = Vec::with_capacity(dirs.len());
    for dir in dirs {
        match summarized(dir, from) {
            Ok(s) => done.push(s),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(BAD_INPUT);
            }
        }
    }
    // Every summary written before any table is printed.
    for Summarized { dir, summary, .. } in &done {
        let path = dir.join("summary.json");
        let text = serde_json::to_string_pretty(summary).expect("serialisable") + "\n";
        if let Err(e) = write_atomic(&path, text.as_bytes()) {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    }
    for Summarized {
        dir, finals, av, ..
    } in &done
    {
        println!("{}:", dir.join("summary.json").display());
        let finals: Vec<(&str, f64)> = finals.iter().map(|(n, v)| (n.as_str(), *v)).collect();
        print_averages(&finals, av);
        println!();
    }
    ExitCode::SUCCESS
}

/// A run folder's summary averaged again by [`summarized`], before it is written.
pub(crate) struct Summarized {
    dir: PathBuf,
    summary: serde_json::Value,
    /// Each monitor's last value, in the order of `av.stats`.
    finals: Vec<(String, f64)>,
    av: Averaged,
}

/// A run folder's summary with its monitors averaged again from `from` (the case's
/// window when `None`), and the monitors' final values.
pub(crate) fn summarized(dir: &Path, from: Option<f64>) -> Result<Summarized, String> {
    let read = |name: &str| {
        let path = dir.join(name);
        std::fs::read_to_string(&path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound if name == "summary.json" => format!(
                "{}: not found: the run has not finished (ddpm resume {})",
                path.display(),
                dir.display()
            ),
            _ => format!("{}: {e}", path.display()),
        })
    };
    let case = Case::from_file(&dir.join("case.toml"), &[]).map_err(|e| e.to_string())?;
    let path = dir.join("summary.json");
    let mut summary: serde_json::Value = serde_json::from_str(&read("summary.json")?)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    if !summary.get("steps").is_some_and(serde_json::Value::is_u64) {
        return Err(format!("{}: not the summary of a run", path.display()));
    }
    let table = MonitorTable::read(&dir.join("monitors.csv"))?;
    let span = table
        .column("time_s")
        .filter(|_| table.rows.len() >= 2)
        .map(|k| (table.rows[0][k], table.rows[table.rows.len() - 1][k]));
    let Some((first, last)) = span else {
        return Err(format!(
            "{}: fewer than two monitor rows, nothing to average",
            dir.join("monitors.csv").display()
        ));
    };
    if let Some(f) = from
        && f >= last
    {
        return Err(format!(
            "--from {f}: the monitors of {} run from {first} to {last} s",
            dir.display()
        ));
    }
    let av = averaged(&case, &table, from.or(case.statistics_start));
    av.put(&mut summary);
    let finals = table.header[2..]
        .iter()
        .cloned()
        .zip(table.rows[table.rows.len() - 1][2..].iter().copied())
        .collect();
    Ok(Summarized {
        dir: dir.to_path_buf(),
        summary,
        finals,
        av,
    })
}

/// What a run's monitors say over its averaging window: what `summary.json` and the
/// end-of-run table give of them.
pub(crate) struct Averaged {
    /// The time average of every monitor column.
    pub(crate) stats: Vec<(String, statistics::Average)>,
    /// The growth of each cumulative monitor in the window.
    pub(crate) growths: Vec<(String, statistics::Growth)>,
    /// The limiters that acted on a large share of the domain in the window.
    pub(crate) warnings: Vec<String>,
}

/// The averages of a run's monitor table from `start` (the detected end of the
/// transient when `None`) to its end.
pub(crate) fn averaged(case: &Case, table: &MonitorTable, start: Option<f64>) -> Averaged {
    let stats = time_averages(table, start);
    let (growths, warnings) = window_counts(case, table, &stats);
    Averaged {
        stats,
        growths,
        warnings,
    }
}

impl Averaged {
    /// Writes the averages into a summary: a mean and standard error for each monitor,
    /// the growth in the window for a counter, and the limiter warnings. Whatever the
    /// summary held under those keys (from another window, or in the form of an older
    /// version) is replaced.
    pub(crate) fn put(&self, summary: &mut serde_json::Value) {
        if let Some(map) = summary.as_object_mut() {
            for (name, _) in &self.stats {
                map.remove(name);
            }
        }
        for (name, a) in self
            .stats
            .iter()
            .filter(|(n, _)| !crate::models::is_cumulative(n))
        {
            summary[name.as_str()] = json!(a);
        }
        for (name, g) in &self.growths {
            summary[name.as_str()] = json!(g);
        }
        summary["limiter_warnings"] = json!(self.warnings);
    }
}

/// What the cumulative monitors did in the averaging window of `stats`, and the
/// warnings for limiters that acted on a large share of the domain in it.
pub(crate) fn window_counts(
    case: &Case,
    table: &MonitorTable,
    stats: &[(String, statistics::Average)],
) -> (Vec<(String, statistics::Growth)>, Vec<String>) {
    let Some((from, to)) = stats.first().map(|(_, a)| (a.from_s, a.to_s)) else {
        return (Vec::new(), Vec::new());
    };
    let growths = crate::models::CUMULATIVE_MONITORS
        .iter()
        .filter_map(|n| {
            Some((
                n.to_string(),
                statistics::growth(table, n, from, to, case.dt)?,
            ))
        })
        .collect();
    let parcels = stats
        .iter()
        .find(|(n, _)| n == "parcels")
        .map_or(0.0, |(_, a)| a.mean);
    let theta = stats
        .iter()
        .find(|(n, _)| n == "theta_mass_avg_m2_s2")
        .map(|(_, a)| a.mean);
    let limits = report::limits_per_step(table, from, to, case.dt);
    (
        growths,
        report::limiter_warnings(case, parcels, theta, &limits),
    )
}

pub(crate) fn print_summary<M: crate::models::Model>(
    sim: &Simulation<M>,
    checks: &[Check],
    av: &Averaged,
) {
    let t = &sim.totals;
    let per = |x: f64| 1e3 * x / t.steps.max(1) as f64;
    println!(
        "\n  {} steps to t = {:.6} s in {:.2} s of wall time ({:.3} ms/step)",
        t.steps,
        sim.time,
        t.wall_seconds,
        per(t.wall_seconds),
    );
    // The split is of this process's steps (a resumed run's checkpoint does not carry
    // the stages of the steps before it).
    let per_session = |x: f64| 1e3 * x / t.session_steps.max(1) as f64;
    if t.session_steps < t.steps {
        println!(
            "  the split below: the {} steps since the resume, {:.3} ms/step",
            t.session_steps,
            per_session(t.session_seconds)
        );
    }
    for group in t.times.groups() {
        println!(
            "  {group} {:.3} ms/step: {}",
            per_session(t.times.total_of(group)),
            t.times.describe(group, per_session(1.0))
        );
    }
    if t.parcel_steps > 0 {
        println!(
            "  {:.3e} parcel steps/s",
            t.parcel_steps as f64 / t.wall_seconds
        );
    }
    let finals: Vec<(&str, f64)> = sim.latest().iter().map(|m| (m.name, m.value)).collect();
    print_averages(&finals, av);
    if !checks.is_empty() {
        println!(
            "\n  {:<34} {:>14} {:>14} {:>10}",
            "analytic comparison", "measured", "analytic", "rel. err."
        );
        for c in checks {
            let rel = if c.analytic == 0.0 {
                "—".to_string()
            } else {
                format!("{:.2e}", c.relative_error())
            };
            println!(
                "  {:<34} {:>14.6e} {:>14.6e} {:>10}",
                c.quantity, c.measured, c.analytic, rel
            );
        }
    }
}

/// The study's measures, every monitor's final value and mean (or, for a counter, its
/// growth in the window), and the limiter warnings. `finals` pairs each monitor of
/// `av.stats`, in its order, with its last value.
pub(crate) fn print_averages(finals: &[(&str, f64)], av: &Averaged) {
    let get = |n: &str| av.stats.iter().find(|(k, _)| k == n).map(|(_, a)| *a);
    if let (Some(flux), Some(std), Some(theta)) = (
        get("solids_flux_kg_m2s"),
        get("alpha_std"),
        get("theta_mass_avg_m2_s2"),
    ) {
        println!(
            "\n  the study's measures (MODEL.md Section 7), averaged over {:.3}–{:.3} s:",
            flux.from_s, flux.to_s
        );
        println!(
            "    solids flux                     {:>12.5e} ± {:.2e} kg/m²s",
            flux.mean, flux.stderr
        );
        println!(
            "    standard deviation of α_s       {:>12.5e} ± {:.2e}",
            std.mean, std.stderr
        );
        println!(
            "    mass-averaged Θ                 {:>12.5e} ± {:.2e} m²/s²",
            theta.mean, theta.stderr
        );
        if let Some(parcels) = get("theta_parcel_avg_m2_s2") {
            println!(
                "      (the parcels' own, Σm_pΘ_p/Σm_p {:>10.5e} ± {:.2e} m²/s²)",
                parcels.mean, parcels.stderr
            );
        }
    }
    let from = av.stats.first().map_or(0.0, |(_, a)| a.from_s);
    println!(
        "\n  {:<32} {:>14} {:>14}   ± stderr (mean from {from:.4} s)",
        "monitor", "final", "mean"
    );
    for (&(name, value), (_, a)) in finals.iter().zip(&av.stats) {
        match av.growths.iter().find(|(n, _)| n == name) {
            // A counter: what it added in the window, not a mean of its running total.
            Some((_, g)) => println!(
                "  {:<32} {:>14.6e} {:>14}   +{:.6e} in the window, {:.3e} a step",
                name, value, "", g.in_window, g.per_step
            ),
            None => println!(
                "  {:<32} {:>14.6e} {:>14.6e}   ± {:.2e}",
                name, value, a.mean, a.stderr
            ),
        }
    }
    for w in &av.warnings {
        println!("\n  warning: {w}");
    }
}
