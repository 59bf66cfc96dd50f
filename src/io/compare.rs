//! Groups of runs compared on the study's measures by the scatter of their run means.
//!
//! One run's time average carries a blocking standard error, but whether a change of
//! setting (a halved time step, a tolerance, a kernel) moved a measure is a question
//! about runs, which also differ by their seeds. `ddpm compare` groups the runs it is
//! given by their case, seeds apart (the replicas of one setting), and tests each
//! group against the first on the scatter of the run means:
//!
//! - each group's mean x̄ᵢ is the mean of its runs' means;
//! - a run's scatter about its group's mean is taken to be the same in every group
//!   (runs of one model at nearby settings) and pooled, s_p² = Σᵢ Σ (x − x̄ᵢ)² / ν on
//!   ν = Σ (nᵢ − 1) degrees of freedom (a group of one run adds none but is compared);
//! - group j against group 1: d = x̄ⱼ − x̄₁, t = d / (s_p √(1/n₁ + 1/nⱼ)), its
//!   two-sided p on Student's t with ν degrees of freedom and the 95 % interval of d.
//!
//! With no replicas at all (ν = 0) the groups are single runs and the test falls back
//! on their blocking errors, z = d / √(σ₁² + σⱼ²) against the normal distribution;
//! the report says so, since the blocking errors of a run can understate the scatter
//! between runs. The pooled scatter is also given in the runs' blocking errors (their
//! root mean square): about 1 where those errors are right.
//!
//! The grouping reads the case each run recorded in its summary, not the code that ran
//! it: runs of two versions of the program with one case fall in one group, and so do
//! runs whose cases differ only through the environment (an experiment's patch).
//!
//! The same statistics as `results/dt-check/groups.py`, written independently of it;
//! the tests hold this module to that script's printed values.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

use crate::io::case::Case;
use crate::io::report::{COLUMNS, mean_err, window};

/// Case keys that do not change the flow, left out of the grouping and of the labels:
/// the run's identity, its length and what it writes.
const NOT_SETTINGS: &[&str] = &["case.seed", "case.name", "case.description", "time.end"];

/// One run: its folder's name, its summary, the seed and the settings it ran with.
struct Run {
    name: String,
    summary: Value,
    seed: u64,
    /// The case file flattened to `table.key = value` lines (without [`NOT_SETTINGS`]
    /// and `output.*`).
    settings: BTreeMap<String, String>,
    /// [`flow_of`] its case: the runs of one group share it.
    flow: String,
}

/// Runs of one setting.
pub struct Group {
    /// The folder names of its runs, in the order given.
    pub runs: Vec<String>,
    pub seeds: Vec<u64>,
    /// The settings in which the groups differ (`(default)` where a case leaves a key
    /// to its default), the same keys for every group.
    pub label: Vec<(String, String)>,
    /// The averaging windows of its runs, s: the earliest start and the latest end.
    pub window: Option<(f64, f64)>,
}

/// What the test of a difference rests on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Basis {
    /// The pooled scatter of the run means, on this many degrees of freedom.
    Scatter { dof: usize },
    /// The runs' blocking errors (no group has two runs).
    BlockingErrors,
}

/// One group against the first on one measure.
#[derive(Debug, Clone, Copy)]
pub struct Difference {
    /// x̄ⱼ − x̄₁.
    pub diff: f64,
    /// Its standard error.
    pub stderr: f64,
    /// The bounds of its 95 % interval.
    pub low: f64,
    pub high: f64,
    /// t (or z on the blocking errors) and its two-sided p.
    pub stat: f64,
    pub p: f64,
}

/// One measure over the groups.
pub struct Measure {
    pub key: &'static str,
    pub title: &'static str,
    /// Each group's mean of its run means.
    pub means: Vec<f64>,
    /// A run's pooled scatter about its group's mean (None without replicas).
    pub scatter: Option<f64>,
    /// The root mean square of the runs' blocking errors (NaN where a run has none).
    pub blocking: f64,
    /// Each group after the first against the first.
    pub against_first: Vec<Difference>,
}

/// Runs grouped and compared.
pub struct Comparison {
    pub groups: Vec<Group>,
    pub basis: Basis,
    /// The measures that every run has.
    pub measures: Vec<Measure>,
}

/// The settings of a case file: every value as `table.key = value`, nested tables
/// flattened, without the keys that do not change the flow.
fn settings(case_file: &str) -> Result<BTreeMap<String, String>, String> {
    let mut out = flattened(case_file)?;
    out.retain(|k, _| !NOT_SETTINGS.contains(&k.as_str()) && !k.starts_with("output."));
    Ok(out)
}

/// Every value of a case file as `table.key = value`, nested tables flattened.
pub(crate) fn flattened(case_file: &str) -> Result<BTreeMap<String, String>, String> {
    fn flatten(prefix: &str, t: &toml::Table, out: &mut BTreeMap<String, String>) {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(t) => flatten(&key, t, out),
                // 1e-9 rather than TOML's 0.000000001.
                toml::Value::Float(f) => {
                    out.insert(key, format!("{f:?}"));
                }
                v => {
                    out.insert(key, v.to_string());
                }
            }
        }
    }
    let table: toml::Table = case_file.parse().map_err(|e| format!("{e}"))?;
    let mut out = BTreeMap::new();
    flatten("", &table, &mut out);
    Ok(out)
}

/// The case of a run with what does not change the flow set aside, written out: two
/// runs are replicas of one setting where these agree (defaults filled in, so a key
/// left to its default and the same value written out agree).
fn flow_of(case: &Case) -> String {
    let mut c = case.clone();
    c.name.clear();
    c.description.clear();
    c.source.clear();
    c.seed = 0;
    c.end = 0.0;
    c.monitor_interval = 0.0;
    c.statistics_start = None;
    c.fields_interval = None;
    c.parcels_every = 0;
    c.checkpoint_interval = None;
    format!("{c:?}")
}

fn read_run(dir: &Path) -> Result<Run, String> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let summary: Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    // The case the summary recorded, or (a summary of an older version) the case file
    // the run wrote beside it.
    let (case_file, source) = match summary["case_file"].as_str() {
        Some(text) => (text.to_string(), path.clone()),
        None => {
            let file = dir.join("case.toml");
            let text = std::fs::read_to_string(&file).map_err(|e| {
                format!(
                    "{}: no `case_file`, and {}: {e}",
                    path.display(),
                    file.display()
                )
            })?;
            (text, file)
        }
    };
    let unreadable = |e: String| format!("{}: the case cannot be read: {e}", source.display());
    let case = Case::from_str(&case_file, &source.display().to_string(), &[])
        .map_err(|e| unreadable(e.to_string()))?;
    let settings = settings(&case_file).map_err(unreadable)?;
    let name = dir.file_name().map_or_else(
        || dir.display().to_string(),
        |n| n.to_string_lossy().to_string(),
    );
    Ok(Run {
        name,
        summary,
        seed: case.seed,
        settings,
        flow: flow_of(&case),
    })
}

/// Two-sided p of a statistic and the 95 % point of its distribution: Student's t on
/// `dof` degrees of freedom, or the normal distribution for `None`.
fn p_and_q95(stat: f64, dof: Option<usize>) -> (f64, f64) {
    match dof {
        Some(nu) => {
            let t = StudentsT::new(0.0, 1.0, nu as f64).expect("at least one degree of freedom");
            (2.0 * t.sf(stat.abs()), t.inverse_cdf(0.975))
        }
        None => {
            let n = Normal::standard();
            (2.0 * n.sf(stat.abs()), n.inverse_cdf(0.975))
        }
    }
}

/// Reads the runs' summaries, groups them by their case, seeds apart, in the order in
/// which each group's first run is given, and compares them.
pub fn compare(dirs: &[PathBuf]) -> Result<Comparison, String> {
    for (i, d) in dirs.iter().enumerate() {
        if dirs[..i].contains(d) {
            return Err(format!("{} is given twice", d.display()));
        }
    }
    let mut members: Vec<Vec<Run>> = Vec::new();
    for d in dirs {
        let run = read_run(d)?;
        match members.iter_mut().find(|g| g[0].flow == run.flow) {
            Some(g) => g.push(run),
            None => members.push(vec![run]),
        }
    }
    if members.is_empty() {
        return Err("no runs given".into());
    }
    for g in &members {
        for (i, r) in g.iter().enumerate() {
            if let Some(o) = g[..i].iter().find(|o| o.seed == r.seed) {
                return Err(format!(
                    "{} and {} ran the same case with the same seed {}: one run twice, not \
                     two replicas",
                    o.name, r.name, r.seed
                ));
            }
        }
    }
    // The keys in which the first runs of the groups differ.
    let keys: Vec<&String> = {
        let mut all: Vec<&String> = members.iter().flat_map(|g| g[0].settings.keys()).collect();
        all.sort();
        all.dedup();
        all.into_iter()
            .filter(|k| {
                let first = members[0][0].settings.get(*k);
                members.iter().any(|g| g[0].settings.get(*k) != first)
            })
            .collect()
    };
    let groups: Vec<Group> = members
        .iter()
        .map(|g| Group {
            runs: g.iter().map(|r| r.name.clone()).collect(),
            seeds: g.iter().map(|r| r.seed).collect(),
            label: keys
                .iter()
                .map(|k| {
                    let v = g[0].settings.get(*k).cloned();
                    let v = v.unwrap_or_else(|| "(default)".into());
                    ((*k).clone(), v)
                })
                .collect(),
            window: g
                .iter()
                .filter_map(|r| window(&r.summary))
                .reduce(|(f, t), (f2, t2)| (f.min(f2), t.max(t2))),
        })
        .collect();
    let dof: usize = members.iter().map(|g| g.len() - 1).sum();
    let basis = if dof > 0 {
        Basis::Scatter { dof }
    } else {
        Basis::BlockingErrors
    };
    let mut measures = Vec::new();
    'measures: for &(key, title) in COLUMNS {
        let mut values: Vec<Vec<(f64, f64)>> = Vec::new();
        for g in &members {
            let mut v = Vec::new();
            for r in g {
                // Without replicas the test rests on the blocking errors, which must
                // then be there too.
                match mean_err(&r.summary, key) {
                    Some(me) if me.0.is_finite() && (dof > 0 || me.1.is_finite()) => v.push(me),
                    _ => continue 'measures,
                }
            }
            values.push(v);
        }
        let means: Vec<f64> = values
            .iter()
            .map(|v| v.iter().map(|x| x.0).sum::<f64>() / v.len() as f64)
            .collect();
        let n_runs: usize = values.iter().map(Vec::len).sum();
        let blocking =
            (values.iter().flatten().map(|x| x.1 * x.1).sum::<f64>() / n_runs as f64).sqrt();
        let scatter = (dof > 0).then(|| {
            let ss: f64 = values
                .iter()
                .zip(&means)
                .map(|(v, m)| v.iter().map(|x| (x.0 - m).powi(2)).sum::<f64>())
                .sum();
            (ss / dof as f64).sqrt()
        });
        let against_first = (1..values.len())
            .map(|j| {
                let diff = means[j] - means[0];
                let stderr = match scatter {
                    Some(s) => {
                        s * (1.0 / values[0].len() as f64 + 1.0 / values[j].len() as f64).sqrt()
                    }
                    None => values[0][0].1.hypot(values[j][0].1),
                };
                let stat = diff / stderr;
                let (p, q) = p_and_q95(stat, scatter.map(|_| dof));
                Difference {
                    diff,
                    stderr,
                    low: diff - q * stderr,
                    high: diff + q * stderr,
                    stat,
                    p,
                }
            })
            .collect();
        measures.push(Measure {
            key,
            title,
            means,
            scatter,
            blocking,
            against_first,
        });
    }
    Ok(Comparison {
        groups,
        basis,
        measures,
    })
}

/// A relative difference in per cent, with its sign.
fn percent(x: f64, of: f64) -> String {
    format!("{:+.2} %", 100.0 * x / of)
}

impl Comparison {
    /// The comparison as Markdown: the groups, the measures' means and scatter, and
    /// each group against the first.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let n_runs: usize = self.groups.iter().map(|g| g.runs.len()).sum();
        let groups = match self.groups.len() {
            1 => "one group of one setting".to_string(),
            n => format!("{n} groups of one setting each"),
        };
        s.push_str(&format!(
            "{n_runs} runs in {groups} (runs whose cases differ only in \
             the seed, the name, the end time and the output):\n\n"
        ));
        s.push_str(
            "| group | settings | seeds | runs | averaged over (s) |\n|---|---|---|---|---|\n",
        );
        for (i, g) in self.groups.iter().enumerate() {
            let label = if g.label.is_empty() {
                "—".to_string()
            } else {
                g.label
                    .iter()
                    .map(|(k, v)| format!("`{k} = {v}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let seeds: Vec<String> = g.seeds.iter().map(u64::to_string).collect();
            let window = g
                .window
                .map_or("—".into(), |(f, t)| format!("{f:.3}–{t:.3}"));
            s.push_str(&format!(
                "| {} | {label} | {} | {} | {window} |\n",
                i + 1,
                seeds.join(", "),
                g.runs.join(", ")
            ));
        }
        match self.basis {
            Basis::Scatter { dof } => s.push_str(&format!(
                "\nEach group's mean of its run means, and a run's scatter about its group's \
                 mean, pooled over {dof} degrees of freedom, also in the runs' blocking \
                 errors (about 1 where those errors are right):\n\n"
            )),
            Basis::BlockingErrors => s.push_str(
                "\nEach group's mean (every group is one run, so there is no scatter between \
                 runs to pool, and the differences below rest on the runs' blocking errors, \
                 which can understate it):\n\n",
            ),
        }
        s.push_str("| measure |");
        for i in 0..self.groups.len() {
            s.push_str(&format!(" group {} |", i + 1));
        }
        s.push_str(" a run's scatter | in blocking errors |\n|---|");
        for _ in 0..self.groups.len() + 2 {
            s.push_str("---|");
        }
        s.push('\n');
        for m in &self.measures {
            s.push_str(&format!("| {} |", m.title));
            for x in &m.means {
                s.push_str(&format!(" {x:.5e} |"));
            }
            match m.scatter {
                Some(sp) if m.blocking.is_finite() => {
                    s.push_str(&format!(" {sp:.2e} | {:.2} |\n", sp / m.blocking));
                }
                Some(sp) => s.push_str(&format!(" {sp:.2e} | — |\n")),
                None => s.push_str(" — | — |\n"),
            }
        }
        if self.groups.len() > 1 {
            let (stat, on) = match self.basis {
                Basis::Scatter { dof } => (
                    "t",
                    format!("Student's t on the pooled scatter ({dof} degrees of freedom)"),
                ),
                Basis::BlockingErrors => ("z", "z on the two runs' blocking errors".to_string()),
            };
            s.push_str(&format!(
                "\nEach group against group 1: the difference of the means relative to group \
                 1's, its 95 % interval, {on} and the two-sided p (below 0.05: a difference \
                 resolved at 5 %):\n\n| measure | group | difference | 95 % interval | {stat} | \
                 p |\n|---|---|---|---|---|---|\n"
            ));
            for m in &self.measures {
                for (j, d) in m.against_first.iter().enumerate() {
                    let m1 = m.means[0];
                    s.push_str(&format!(
                        "| {} | {} | {} | {} to {} | {:+.2} | {:.3} |\n",
                        m.title,
                        j + 2,
                        percent(d.diff, m1),
                        percent(d.low, m1),
                        percent(d.high, m1),
                        d.stat,
                        d.p
                    ));
                }
            }
        }
        s
    }

    /// The comparison as CSV: one row per measure and group, the differences against
    /// group 1 (empty for group 1 itself) in the measure's units.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "measure,group,runs,mean,scatter,scatter_dof,blocking_error_rms,diff,diff_stderr,\
             diff_low_95,diff_high_95,stat,p\n",
        );
        let dof = match self.basis {
            Basis::Scatter { dof } => dof.to_string(),
            Basis::BlockingErrors => String::new(),
        };
        for m in &self.measures {
            for (i, g) in self.groups.iter().enumerate() {
                let scatter = m.scatter.map_or(String::new(), |x| format!("{x:e}"));
                s.push_str(&format!(
                    "{},{},{},{:e},{scatter},{dof},{:e}",
                    m.key,
                    i + 1,
                    g.runs.len(),
                    m.means[i],
                    m.blocking
                ));
                match i.checked_sub(1).map(|j| m.against_first[j]) {
                    Some(d) => s.push_str(&format!(
                        ",{:e},{:e},{:e},{:e},{:e},{:e}\n",
                        d.diff, d.stderr, d.low, d.high, d.stat, d.p
                    )),
                    None => s.push_str(",,,,,,\n"),
                }
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_flatten_nested_tables_and_leave_out_what_does_not_change_the_flow() {
        let s = settings(
            "[case]\nname = \"a\"\nseed = 3\nmodel = \"ddpm\"\n[time]\ndt = 2e-4\nend = 20.0\n\
             [output]\nmonitor_interval = 0.01\n[boundaries]\nleft = { type = \"periodic\" }\n",
        )
        .unwrap();
        let keys: Vec<&str> = s.keys().map(String::as_str).collect();
        assert_eq!(keys, ["boundaries.left.type", "case.model", "time.dt"]);
        assert_eq!(s["time.dt"], "0.0002");
        assert_eq!(
            settings("[solver]\nmomentum_tolerance = 1e-9\n").unwrap()["solver.momentum_tolerance"],
            "1e-9"
        );
        assert_eq!(s["boundaries.left.type"], "\"periodic\"");
    }

    /// The 95 % points and tail areas of Student's t that the test uses, against
    /// tabulated values (to the 4 decimals of the tables), and the normal's.
    #[test]
    fn p_and_q95_against_tables() {
        for (nu, q) in [(3, 3.1824), (5, 2.5706), (10, 2.2281), (30, 2.0423)] {
            assert!((p_and_q95(0.0, Some(nu)).1 - q).abs() < 1e-4, "{nu}");
        }
        assert!((p_and_q95(2.0, Some(10)).0 - 0.0734).abs() < 1e-4);
        assert!((p_and_q95(-1.0, Some(1)).0 - 0.5).abs() < 1e-12);
        let (p, q) = p_and_q95(1.959964, None);
        assert!((p - 0.05).abs() < 1e-6 && (q - 1.959964).abs() < 1e-6);
    }
}
