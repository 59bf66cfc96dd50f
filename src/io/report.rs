//! The combined report of several runs: the study's three measures (MODEL.md
//! Section 7) with their standard errors, the mean pressure gradient against the
//! mixture weight it balances, how often the limiters acted while the averages were
//! taken, and the cost of each run, from the runs' `summary.json` and `monitors.csv`,
//! as Markdown or CSV.

use crate::models::granular::ThetaModel;
use std::path::Path;

use serde_json::Value;

use crate::io::case::Case;
use crate::simulation::{MonitorTable, statistics};

/// The monitors the report shows, with their column titles.
pub(crate) const COLUMNS: &[(&str, &str)] = &[
    ("solids_flux_kg_m2s", "solids flux (kg/m²s)"),
    ("alpha_std", "std of α_s"),
    ("theta_mass_avg_m2_s2", "mass-avg Θ (m²/s²)"),
    ("theta_parcel_avg_m2_s2", "parcels' mass-avg Θ_p (m²/s²)"),
    ("mean_pressure_gradient_pa_m", "G (Pa/m)"),
];

/// The limiters' counters (cumulative monitors of the DDPM), with their titles.
const LIMITS: &[(&str, &str)] = &[
    ("theta_clip_count", "Θ clipped"),
    ("alpha_cap_count", "α_s cap"),
    ("g0_cap_count", "g0 cap"),
];

/// One run's row: its name, the summary it wrote and what its limiters did.
pub struct Row {
    pub name: String,
    pub summary: Value,
    /// Per limiter of [`LIMITS`], how often it acted per step of the case's Δt within
    /// the averaging window (cells, or parcels for the transported Θ_p); `None` where
    /// the run has no such counter or no monitors.
    pub limits: Vec<Option<f64>>,
    /// [`limiter_warnings`] of the run.
    pub warnings: Vec<String>,
}

/// How often each limiter acted per step within `[from, to]`: the growth of its
/// cumulative counter ([`statistics::growth`]) per step of `dt`.
pub fn limits_per_step(monitors: &MonitorTable, from: f64, to: f64, dt: f64) -> Vec<Option<f64>> {
    LIMITS
        .iter()
        .map(|(key, _)| statistics::growth(monitors, key, from, to, dt).map(|g| g.per_step))
        .collect()
}

/// A limiter acting on more than this share of its cells (or parcels) a step sets the
/// averages as much as the model does.
pub const LIMITER_WARNING_SHARE: f64 = 0.01;

/// Warnings for the limiters of [`LIMITS`] that acted, on average over the window, on
/// more than [`LIMITER_WARNING_SHARE`] of what they count: cells, or for the Θ clip of
/// a transported Θ the run's `parcels`. `per_step` as [`limits_per_step`] gives it.
///
/// A transported Θ clipped on fewer parcels is warned about too where those parcels,
/// held at Θ_max, make more than that share of the run's mass-averaged Θ (`theta_mean`,
/// the mean of its monitor): Θ_max is far above the flow's Θ (1 m²/s² against a few
/// 1e-3 in the study's riser), so a runaway on 0.1 % of the parcels can set a tenth of
/// the average.
pub fn limiter_warnings(
    case: &Case,
    parcels: f64,
    theta_mean: Option<f64>,
    per_step: &[Option<f64>],
) -> Vec<String> {
    let cells = case.grid.n_cells() as f64;
    let ktgf = case.ktgf.as_ref().map(|k| &k.settings);
    let transported = ktgf.is_some_and(|k| k.theta == ThetaModel::Transported);
    let theta_max = ktgf.map_or(f64::INFINITY, |k| k.theta_max);
    LIMITS
        .iter()
        .zip(per_step)
        .filter_map(|(&(key, title), v)| {
            let (whole, what) = if key == "theta_clip_count" && transported {
                (parcels, "parcels")
            } else {
                (cells, "cells")
            };
            let share = (*v)? / whole;
            // The clipped parcels' part of the mass-averaged Θ.
            let of_theta = (key == "theta_clip_count" && transported)
                .then_some(theta_mean)
                .flatten()
                .filter(|m| *m > 0.0)
                .map(|m| share * theta_max / m);
            let warn = share > LIMITER_WARNING_SHARE
                || of_theta.is_some_and(|f| f > LIMITER_WARNING_SHARE);
            warn.then(|| {
                let setting = match key {
                    "theta_clip_count" => " (ktgf.theta_max)",
                    "g0_cap_count" => " (ktgf.g0_alpha_cap)",
                    _ => " (solids.alpha_max)",
                };
                let part = of_theta.map_or(String::new(), |f| {
                    format!(", at Θ_max {:.1} % of the mass-averaged Θ,", 100.0 * f)
                });
                format!(
                    "{title} in {:.1} % of the {what} a step{part} while the averages were \
                     taken: they are set by the limiter{setting} as much as by the model",
                    100.0 * share
                )
            })
        })
        .collect()
}

/// The limiters of a run folder, from its monitors and its summary's window and case;
/// a `monitors.csv` that cannot be read is an error that names it.
fn limits_of(dir: &Path, summary: &Value, case: Option<&Case>) -> Result<Vec<Option<f64>>, String> {
    let table = MonitorTable::read(&dir.join("monitors.csv"))?;
    Ok(match (window(summary), case) {
        (Some((from, to)), Some(case)) => limits_per_step(&table, from, to, case.dt),
        _ => vec![None; LIMITS.len()],
    })
}

/// The case a run read, from its summary.
fn case_of(s: &Value) -> Option<Case> {
    Case::from_str(s.get("case_file")?.as_str()?, "summary.json", &[]).ok()
}

/// A count per step as the report writes it: whole numbers from 10 on, two decimals
/// from 0.1, two significant digits below.
fn count(v: Option<f64>) -> String {
    match v {
        None => "—".into(),
        Some(0.0) => "0".into(),
        Some(v) if v >= 10.0 => format!("{v:.0}"),
        Some(v) if v >= 0.1 => format!("{v:.2}"),
        Some(v) => format!("{v:.1e}"),
    }
}

/// Reads `summary.json` of each run folder.
pub fn load(dirs: &[impl AsRef<Path>]) -> Result<Vec<Row>, String> {
    dirs.iter()
        .map(|d| {
            let d = d.as_ref();
            let path = d.join("summary.json");
            let text =
                std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            let summary: Value =
                serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
            if !summary.get("steps").is_some_and(Value::is_u64) {
                return Err(format!(
                    "{}: not the summary of a run (no step count)",
                    path.display()
                ));
            }
            let name = d.file_name().map_or_else(
                || d.display().to_string(),
                |n| n.to_string_lossy().to_string(),
            );
            // The case the run read, parsed once for both.
            let case = case_of(&summary);
            let limits = limits_of(d, &summary, case.as_ref())?;
            let parcels = mean_err(&summary, "parcels").map_or(0.0, |(m, _)| m);
            let theta = mean_err(&summary, "theta_mass_avg_m2_s2").map(|(m, _)| m);
            let warnings = case
                .map(|case| limiter_warnings(&case, parcels, theta, &limits))
                .unwrap_or_default();
            Ok(Row {
                name,
                summary,
                limits,
                warnings,
            })
        })
        .collect()
}

/// The window mean and blocking standard error of a measure in a summary.
pub(crate) fn mean_err(s: &Value, key: &str) -> Option<(f64, f64)> {
    let a = s.get(key)?;
    Some((
        a.get("mean")?.as_f64()?,
        a.get("stderr").and_then(Value::as_f64).unwrap_or(f64::NAN),
    ))
}

/// The weight of the mixture per unit volume, (ρ_s ᾱ_s + ρ_g (1 − ᾱ_s)) |g|, Pa/m, that
/// the mean pressure gradient G balances on time average in a domain periodic on every
/// side (no wall carries a force; MODEL.md Section 7), from the case the run read and
/// its mean α_s. None for other domains, or a summary without its case.
pub fn mixture_weight(s: &Value) -> Option<f64> {
    let case = case_of(s)?;
    let b = case.boundaries;
    if !(b.periodic_x() && b.periodic_y()) {
        return None;
    }
    let (rho_s, alpha) = match &case.solids {
        Some(solids) => (solids.settings.density, mean_err(s, "alpha_s_mean")?.0),
        None => (0.0, 0.0),
    };
    let g = case.gas.gravity;
    Some((rho_s * alpha + case.gas.density * (1.0 - alpha)) * g[0].hypot(g[1]))
}

/// The averaging window of a summary, s.
pub(crate) fn window(s: &Value) -> Option<(f64, f64)> {
    let a = &s["solids_flux_kg_m2s"];
    let a = if a.is_object() {
        a
    } else {
        &s["mean_pressure_gradient_pa_m"]
    };
    Some((a["from_s"].as_f64()?, a["to_s"].as_f64()?))
}

fn range(s: &Value) -> String {
    match window(s) {
        Some((f, t)) => format!("{f:.3}–{t:.3}"),
        None => "—".into(),
    }
}

/// The report as a Markdown table.
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::from("| run |");
    for (_, title) in COLUMNS {
        s.push_str(&format!(" {title} |"));
    }
    s.push_str(" G − mixture weight (Pa/m) | averaged over (s) |");
    let titles: Vec<&str> = LIMITS.iter().map(|(_, t)| *t).collect();
    s.push_str(&format!(" {} per step |", titles.join(" / ")));
    s.push_str(" wall time (s) | threads | steps | parcel steps/s |\n|---|");
    for _ in 0..COLUMNS.len() + 7 {
        s.push_str("---|");
    }
    s.push('\n');
    for r in rows {
        s.push_str(&format!("| {} |", r.name));
        for (key, _) in COLUMNS {
            match mean_err(&r.summary, key) {
                Some((m, e)) => s.push_str(&format!(" {m:.4e} ± {e:.1e} |")),
                None => s.push_str(" — |"),
            }
        }
        match (
            mixture_weight(&r.summary),
            mean_err(&r.summary, "mean_pressure_gradient_pa_m"),
        ) {
            (Some(w), Some((g, e))) => s.push_str(&format!(" {:.2} ± {e:.2} (of {w:.2}) |", g - w)),
            _ => s.push_str(" — |"),
        }
        let num = |k: &str| r.summary[k].as_f64().unwrap_or(f64::NAN);
        let threads = r.summary["threads"]
            .as_u64()
            .map_or("—".to_string(), |n| n.to_string());
        let limits: Vec<String> = r.limits.iter().map(|v| count(*v)).collect();
        s.push_str(&format!(
            " {} | {} | {:.1} | {threads} | {} | {:.3e} |\n",
            range(&r.summary),
            limits.join(" / "),
            num("wall_seconds"),
            r.summary["steps"].as_u64().unwrap_or(0),
            num("parcel_steps_per_second")
        ));
    }
    if rows.iter().any(|r| !r.warnings.is_empty()) {
        s.push_str(&format!(
            "\nLimiters that acted on more than {} % of their cells or parcels a step, or whose \
             clipped Θ made more than that share of the mass-averaged Θ:\n\n",
            100.0 * LIMITER_WARNING_SHARE
        ));
        for r in rows {
            for w in &r.warnings {
                s.push_str(&format!("- {}: {w}\n", r.name));
            }
        }
    }
    s
}

/// The report as CSV, one column for each mean and standard error.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from("run");
    for (key, _) in COLUMNS {
        s.push_str(&format!(",{key}_mean,{key}_stderr"));
    }
    s.push_str(",mixture_weight_pa_m,from_s,to_s");
    for (key, _) in LIMITS {
        s.push_str(&format!(",{key}_per_step"));
    }
    s.push_str(",wall_seconds,threads,steps,parcel_steps_per_second\n");
    for r in rows {
        s.push_str(&r.name);
        for (key, _) in COLUMNS {
            let (m, e) = mean_err(&r.summary, key).unwrap_or((f64::NAN, f64::NAN));
            s.push_str(&format!(",{m:e},{e:e}"));
        }
        let (from, to) = window(&r.summary).unwrap_or((f64::NAN, f64::NAN));
        let num = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
        s.push_str(&format!(
            ",{:e}",
            mixture_weight(&r.summary).unwrap_or(f64::NAN)
        ));
        s.push_str(&format!(",{from:e},{to:e}"));
        for v in &r.limits {
            s.push_str(&v.map_or(",".to_string(), |v| format!(",{v:e}")));
        }
        s.push_str(&format!(
            ",{:e},{},{},{:e}\n",
            num(&r.summary["wall_seconds"]),
            r.summary["threads"]
                .as_u64()
                .map_or(String::new(), |n| n.to_string()),
            r.summary["steps"].as_u64().unwrap_or(0),
            num(&r.summary["parcel_steps_per_second"])
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::case::builtin;

    fn summary(case: &str, alpha: f64, g: f64) -> Value {
        let text = builtin().iter().find(|b| b.name == case).unwrap().text;
        serde_json::json!({
            "case_file": text,
            "alpha_s_mean": { "mean": alpha, "stderr": 0.0 },
            "mean_pressure_gradient_pa_m": { "mean": g, "stderr": 1.6, "from_s": 5.0, "to_s": 20.0 },
        })
    }

    /// The periodic riser at 0.01: (1500 × 0.01 + 1.225 × 0.99) × 9.81 = 159.047 Pa/m,
    /// by hand; the report shows G minus it. A domain with walls has no such balance.
    #[test]
    fn mixture_weight_of_the_periodic_riser() {
        let s = summary("study-a-ddpm-0.01", 0.01, 163.63);
        let w = mixture_weight(&s).unwrap();
        assert!((w - 159.047_077_5).abs() < 1e-9, "{w}");
        let rows = [Row {
            name: "r".into(),
            summary: s,
            limits: vec![None; LIMITS.len()],
            warnings: Vec::new(),
        }];
        assert!(
            markdown(&rows).contains(" 4.58 ± 1.60 (of 159.05) |"),
            "{}",
            markdown(&rows)
        );
        assert!(csv(&rows).contains(",1.59047077"), "{}", csv(&rows));
        assert_eq!(mixture_weight(&summary("poiseuille", 0.0, 1.0)), None);
    }

    /// The riser of CASES.md A has 67 × 133 = 8,911 cells, so the warning's 1 % is
    /// 89.11 cells a step: 89 is below it, 90 above. A transported Θ is clipped on
    /// parcels, so the same count is judged against the parcels (here 89,110: 0.1 %);
    /// the α_s and g0 caps count cells in every variant.
    #[test]
    fn limiters_warn_above_one_percent_of_their_cells_or_parcels() {
        let case = |name: &str| {
            let text = builtin().iter().find(|b| b.name == name).unwrap().text;
            Case::from_str(text, "test", &[]).unwrap()
        };
        let (algebraic, transported) = (
            case("study-a-ddpm-0.01-algebraic-pressure"),
            case("study-a-ddpm-0.01"),
        );
        assert_eq!(algebraic.grid.n_cells(), 8911);
        let w = |c: &Case, v: [f64; 3]| limiter_warnings(c, 89_110.0, None, &v.map(Some));
        assert!(w(&algebraic, [89.0, 89.0, 89.0]).is_empty());
        let above = w(&algebraic, [3742.0, 0.0, 90.0]);
        assert_eq!(above.len(), 2, "{above:?}");
        assert!(
            above[0].starts_with("Θ clipped in 42.0 % of the cells")
                && above[0].contains("ktgf.theta_max"),
            "{above:?}"
        );
        assert!(
            above[1].starts_with("g0 cap in 1.0 % of the cells"),
            "{above:?}"
        );
        let t = w(&transported, [3742.0, 90.0, 0.0]);
        assert_eq!(t.len(), 2, "{t:?}");
        assert!(
            t[0].starts_with("Θ clipped in 4.2 % of the parcels"),
            "{t:?}"
        );
        assert!(t[1].starts_with("α_s cap in 1.0 % of the cells"), "{t:?}");
        assert!(w(&transported, [891.0, 0.0, 0.0]).is_empty());
        // No counters, no warnings.
        assert!(limiter_warnings(&algebraic, 0.0, None, &[None, None, None]).is_empty());
        // With the mass-averaged Θ known (0.005 m²/s²), a transported Θ clipped at
        // Θ_max = 1 m²/s² on 5 of the 89,110 parcels a step holds 5/89,110/0.005 =
        // 1.1 % of the average, 4 parcels 0.9 %: the first is warned about, the second
        // not; 62 parcels (0.07 %, the half-step-ahead run at 4e-4 s) are 13.9 %.
        let wt = |c: &Case, clips: f64| {
            limiter_warnings(
                c,
                89_110.0,
                Some(0.005),
                &[Some(clips), Some(0.0), Some(0.0)],
            )
        };
        assert!(wt(&transported, 4.0).is_empty());
        let five = wt(&transported, 5.0);
        assert_eq!(five.len(), 1, "{five:?}");
        assert!(
            five[0].contains("at Θ_max 1.1 % of the mass-averaged Θ"),
            "{five:?}"
        );
        let runaway = wt(&transported, 62.0);
        assert!(
            runaway[0].starts_with(
                "Θ clipped in 0.1 % of the parcels a step, at Θ_max 13.9 % of the mass-averaged Θ,"
            ),
            "{runaway:?}"
        );
        // A cell Θ (the algebraic variant) is judged by its cells alone.
        assert!(wt(&algebraic, 62.0).is_empty());
    }

    /// By hand: from the row at 1 s to the row at 3 s, 20,000 steps of 1e-4 s, the Θ
    /// clip counter rises by 600 and the α_s cap's not at all; the g0 counter is not
    /// among the monitors. Rows outside the window do not count.
    #[test]
    fn limiters_per_step_in_the_window() {
        let csv_text = "time_s,dt_s,theta_clip_count,alpha_cap_count,other\n\
                        0,1e-4,0,0,1\n\
                        1,1e-4,100,5,1\n\
                        2,1e-4,300,5,1\n\
                        3,1e-4,700,5,1\n\
                        4,1e-4,9000,9,1\n";
        let table = MonitorTable::from_csv(csv_text).unwrap();
        let l = limits_per_step(&table, 1.0, 3.0, 1e-4);
        assert_eq!(l, vec![Some(0.03), Some(0.0), None]);
        // A window without two rows has nothing to say.
        assert_eq!(limits_per_step(&table, 3.5, 3.9, 1e-4), vec![None; 3]);
        let rows = [Row {
            name: "r".into(),
            summary: summary("study-a-ddpm-0.01", 0.01, 163.63),
            limits: vec![Some(3729.6), Some(0.0), Some(0.00123)],
            warnings: vec!["Θ clipped in 41.9 % of the cells".into()],
        }];
        let md = markdown(&rows);
        assert!(
            md.contains("| Θ clipped / α_s cap / g0 cap per step |"),
            "{md}"
        );
        assert!(md.contains("| 3730 / 0 / 1.2e-3 |"), "{md}");
        assert!(
            md.contains("of the mass-averaged Θ:\n\n- r: Θ clipped in 41.9 % of the cells\n"),
            "{md}"
        );
        assert!(
            csv(&rows).contains(",3.7296e3,0e0,1.23e-3,"),
            "{}",
            csv(&rows)
        );
        assert_eq!(count(Some(1.234)), "1.23");
    }
}
