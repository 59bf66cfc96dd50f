//! The combined report of several runs: the study's three measures (MODEL.md
//! Section 7) with their standard errors, the mean pressure gradient against the
//! mixture weight it balances, and the cost of each run, from the runs'
//! `summary.json`, as Markdown or CSV.

use std::path::Path;

use serde_json::Value;

use crate::io::case::Case;

/// The monitors the report shows, with their column titles.
const COLUMNS: &[(&str, &str)] = &[
    ("solids_flux_kg_m2s", "solids flux (kg/m²s)"),
    ("alpha_std", "std of α_s"),
    ("theta_mass_avg_m2_s2", "mass-avg Θ (m²/s²)"),
    ("mean_pressure_gradient_pa_m", "G (Pa/m)"),
];

/// One run's row: its name and the summary it wrote.
pub struct Row {
    pub name: String,
    pub summary: Value,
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
            let name = d.file_name().map_or_else(
                || d.display().to_string(),
                |n| n.to_string_lossy().to_string(),
            );
            Ok(Row { name, summary })
        })
        .collect()
}

fn mean_err(s: &Value, key: &str) -> Option<(f64, f64)> {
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
    let case = Case::from_str(s.get("case_file")?.as_str()?, "summary.json", &[]).ok()?;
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

fn range(s: &Value) -> String {
    let a = &s["solids_flux_kg_m2s"];
    let a = if a.is_object() {
        a
    } else {
        &s["mean_pressure_gradient_pa_m"]
    };
    match (a["from_s"].as_f64(), a["to_s"].as_f64()) {
        (Some(f), Some(t)) => format!("{f:.3}–{t:.3}"),
        _ => "—".into(),
    }
}

/// The report as a Markdown table.
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::from("| run |");
    for (_, title) in COLUMNS {
        s.push_str(&format!(" {title} |"));
    }
    s.push_str(
        " G − mixture weight (Pa/m) | averaged over (s) | wall time (s) | threads | steps | parcel steps/s |\n|---|",
    );
    for _ in 0..COLUMNS.len() + 6 {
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
        s.push_str(&format!(
            " {} | {:.1} | {threads} | {} | {:.3e} |\n",
            range(&r.summary),
            num("wall_seconds"),
            r.summary["steps"].as_u64().unwrap_or(0),
            num("parcel_steps_per_second")
        ));
    }
    s
}

/// The report as CSV, one column for each mean and standard error.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from("run");
    for (key, _) in COLUMNS {
        s.push_str(&format!(",{key}_mean,{key}_stderr"));
    }
    s.push_str(
        ",mixture_weight_pa_m,from_s,to_s,wall_seconds,threads,steps,parcel_steps_per_second\n",
    );
    for r in rows {
        s.push_str(&r.name);
        for (key, _) in COLUMNS {
            let (m, e) = mean_err(&r.summary, key).unwrap_or((f64::NAN, f64::NAN));
            s.push_str(&format!(",{m:e},{e:e}"));
        }
        let a = &r.summary["solids_flux_kg_m2s"];
        let a = if a.is_object() {
            a
        } else {
            &r.summary["mean_pressure_gradient_pa_m"]
        };
        let num = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
        s.push_str(&format!(
            ",{:e}",
            mixture_weight(&r.summary).unwrap_or(f64::NAN)
        ));
        s.push_str(&format!(
            ",{:e},{:e},{:e},{},{},{:e}\n",
            num(&a["from_s"]),
            num(&a["to_s"]),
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
        }];
        assert!(
            markdown(&rows).contains(" 4.58 ± 1.60 (of 159.05) |"),
            "{}",
            markdown(&rows)
        );
        assert!(csv(&rows).contains(",1.59047077"), "{}", csv(&rows));
        assert_eq!(mixture_weight(&summary("poiseuille", 0.0, 1.0)), None);
    }
}
