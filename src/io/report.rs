//! The combined report of several runs: the study's three measures (MODEL.md
//! Section 7) with their standard errors, the mean pressure gradient and the cost of
//! each run, from the runs' `summary.json`, as Markdown or CSV.

use std::path::Path;

use serde_json::Value;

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
    s.push_str(" averaged over (s) | wall time (s) | threads | steps | parcel steps/s |\n|---|");
    for _ in 0..COLUMNS.len() + 5 {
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
    s.push_str(",from_s,to_s,wall_seconds,threads,steps,parcel_steps_per_second\n");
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
