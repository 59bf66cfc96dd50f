//! The command line, through the binary: bad case files, overrides, built-in cases,
//! output folders and a short run.

mod common;

use assert_cmd::Command;
use std::fs;
use std::path::{Path, PathBuf};

fn ddpm() -> Command {
    Command::cargo_bin("ddpm").unwrap()
}

/// The output of the command, which must succeed (else the test fails with its stderr).
fn succeeds(cmd: &mut Command) -> std::process::Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Every file in tests/bad_cases/ is refused by `ddpm check` with exit status 2 and a
/// message holding each line of its `.expected` file (file:line:, the key, the reason).
#[test]
fn bad_case_files_are_refused_with_file_line_and_key() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_cases");
    let mut n = 0;
    let mut entries: Vec<_> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
    {
        let expected = fs::read_to_string(path.with_extension("expected")).unwrap();
        let out = ddpm().arg("check").arg(path).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {stderr}", path.display());
        for line in expected.lines().filter(|l| !l.is_empty()) {
            assert!(
                stderr.contains(line),
                "{}: expected `{line}` in:\n{stderr}",
                path.display()
            );
        }
        // The same refusal stops `run` before anything is written.
        let tmp = tempfile::tempdir().unwrap();
        let out = ddpm()
            .arg("run")
            .arg(path)
            .arg("--out")
            .arg(tmp.path().join("o"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        assert!(!tmp.path().join("o").exists());
        n += 1;
    }
    assert!(n >= 15, "only {n} bad cases found");
}

#[test]
fn overrides_are_validated_and_named() {
    let out = ddpm()
        .args(["check", "taylor-green", "--set", "grid.nx=-3"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr.contains("--set grid.nx=-3: key `grid.nx`"),
        "{stderr}"
    );
    // An error in a --set names the --set argument, not a line of the case file: an
    // unknown key, a value of the wrong type, a value out of range.
    for (set, says) in [
        ("time.ende=1", "unknown field `ende`"),
        ("time.end=abc", "invalid type"),
        ("time.dt=-1", "must be a positive number"),
    ] {
        let out = ddpm()
            .args(["check", "riser-short", "--set", set])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{set}");
        assert!(
            stderr.starts_with(&format!("error: --set {set}: key `")) && stderr.contains(says),
            "{set}: {stderr}"
        );
    }
    succeeds(ddpm().args([
        "check",
        "taylor-green",
        "--set",
        "time.end=0.01",
        "--set",
        "gas.convection=upwind",
    ]));
    let out = ddpm()
        .args(["check", "taylor-green", "--set", "grid.bogus=1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown field `bogus`"));
    let out = ddpm().args(["check", "no-such-case"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn built_in_cases_are_listed_printed_and_valid() {
    let list = ddpm().arg("cases").output().unwrap();
    let list = String::from_utf8_lossy(&list.stdout).to_string();
    let names: Vec<&str> = list
        .lines()
        .map(|l| l.split_whitespace().next().unwrap())
        .collect();
    assert!(names.len() >= 3);
    // Every shipped case folder is a built-in case.
    let shipped = fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("cases"))
        .unwrap()
        .count();
    assert_eq!(
        names.len(),
        shipped,
        "cases/ and `ddpm cases` differ: {names:?}"
    );
    for name in names {
        let printed = ddpm().args(["case", name]).output().unwrap();
        assert!(printed.status.success());
        // The embedded case is the shipped file, and it validates.
        let file = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("cases")
            .join(name)
            .join("case.toml");
        assert_eq!(
            String::from_utf8_lossy(&printed.stdout),
            fs::read_to_string(&file).unwrap()
        );
        assert!(
            file.with_file_name("README.md").exists(),
            "{name} has no README"
        );
        let check = ddpm().arg("check").arg(&file).output().unwrap();
        assert!(
            check.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&check.stderr)
        );
    }
    assert_eq!(
        ddpm()
            .args(["case", "nope"])
            .output()
            .unwrap()
            .status
            .code(),
        Some(2)
    );
}

/// A short run writes its outputs, refuses to overwrite them, and replaces them only
/// with --force; the analytic comparison of the Taylor–Green case is printed.
#[test]
fn run_writes_outputs_and_protects_them() {
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("tg");
    let run = |extra: &[&str]| {
        ddpm()
            .args([
                "run",
                "taylor-green",
                "--set",
                "time.end=0.01",
                "--set",
                "grid.nx=16",
                "--set",
                "grid.ny=16",
                "--out",
            ])
            .arg(&out_dir)
            .args(extra)
            .output()
            .unwrap()
    };
    let first = run(&[]);
    let stdout = String::from_utf8_lossy(&first.stdout);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    assert!(stdout.contains("kinetic-energy decay rate"), "{stdout}");
    for f in ["case.toml", "monitors.csv", "summary.json"] {
        assert!(out_dir.join(f).is_file(), "{f} missing");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 10);
    // Every monitor has its time average with a standard error and the averaged range.
    let ke = &summary["gas_kinetic_energy_j_m"];
    assert!(
        ke["mean"].as_f64().unwrap() > 0.0 && ke["stderr"].as_f64().is_some(),
        "{ke}"
    );
    assert!(ke["from_s"].as_f64().unwrap() <= ke["to_s"].as_f64().unwrap());
    assert!(summary["wall_seconds"].as_f64().unwrap() > 0.0);
    let csv = fs::read_to_string(out_dir.join("monitors.csv")).unwrap();
    assert!(csv.starts_with("time_s,dt_s,"));
    // The case copy holds the overrides.
    assert!(
        fs::read_to_string(out_dir.join("case.toml"))
            .unwrap()
            .contains("nx = 16")
    );
    let second = run(&[]);
    assert_eq!(second.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&second.stderr).contains("exists"));
    assert!(run(&["--force"]).status.success());
}

/// A shortened Taylor–Green and Poiseuille case in `dir`, as files.
fn two_small_cases(dir: &Path) -> (PathBuf, PathBuf) {
    let (c1, c2) = (dir.join("tg.toml"), dir.join("poi.toml"));
    let tg = String::from_utf8(
        ddpm()
            .args(["case", "taylor-green"])
            .output()
            .unwrap()
            .stdout,
    )
    .unwrap();
    fs::write(
        &c1,
        tg.replace("nx = 64", "nx = 16")
            .replace("ny = 64", "ny = 16")
            .replace("end = 0.05", "end = 0.01"),
    )
    .unwrap();
    let poi =
        String::from_utf8(ddpm().args(["case", "poiseuille"]).output().unwrap().stdout).unwrap();
    fs::write(&c2, poi.replace("end = 25.0", "end = 1.0")).unwrap();
    (c1, c2)
}

/// `ddpm study --jobs 2` runs its cases side by side, each on its own single worker
/// thread, and they compute what the same cases run one after the other compute: the
/// monitor files are the same byte for byte.
#[test]
fn study_jobs_side_by_side_give_the_same_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let (c1, c2) = two_small_cases(tmp.path());
    let (one, two) = (tmp.path().join("one"), tmp.path().join("two"));
    succeeds(ddpm().arg("study").arg(&one).arg(&c1).arg(&c2));
    let out = ddpm()
        .arg("study")
        .arg(&two)
        .arg(&c1)
        .arg(&c2)
        .args(["--jobs", "2", "--threads", "1"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert_eq!(text.matches(" finished, ").count(), 2, "{text}");
    for run in ["taylor-green", "poiseuille"] {
        let csv = |d: &Path| fs::read(d.join(run).join("monitors.csv")).unwrap();
        assert!(csv(&one) == csv(&two), "{run}: the monitors differ");
        let summary: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(two.join(run).join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["threads"], 1, "{summary}");
    }
    assert!(
        fs::read_to_string(two.join("report.md"))
            .unwrap()
            .contains("| poiseuille |")
    );
    let bad = ddpm()
        .arg("study")
        .arg(&two)
        .args(["--jobs", "0"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}

/// `ddpm study` runs its cases into their folders and writes the combined report of
/// every finished run in the folder (a campaign run in parts gets one table), and a
/// later call skips what is finished; `ddpm report` prints the same rows as CSV.
#[test]
fn study_runs_skips_and_reports() {
    let tmp = tempfile::tempdir().unwrap();
    let (c1, c2) = two_small_cases(tmp.path());
    let dir = tmp.path().join("study");
    succeeds(ddpm().arg("study").arg(&dir).arg(&c2));
    let report = fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("| poiseuille |") && !report.contains("| taylor-green |"),
        "{report}"
    );
    succeeds(ddpm().arg("study").arg(&dir).arg(&c1));
    let report = fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("| poiseuille |") && report.contains("| taylor-green |"),
        "{report}"
    );
    assert!(
        report.find("| poiseuille |") < report.find("| taylor-green |"),
        "sorted by name: {report}"
    );
    // Each run says how many threads it ran on, and the report shows it.
    assert!(report.contains("| threads |"), "{report}");
    for run in ["taylor-green", "poiseuille"] {
        let summary: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(dir.join(run).join("summary.json")).unwrap())
                .unwrap();
        assert!(summary["threads"].as_u64().unwrap() >= 1, "{summary}");
    }
    let second = ddpm()
        .arg("study")
        .arg(&dir)
        .arg(&c1)
        .arg(&c2)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&second.stdout);
    assert!(
        second.status.success() && text.matches("finished, skipped").count() == 2,
        "{text}"
    );
    let csv = ddpm()
        .arg("report")
        .arg(dir.join("taylor-green"))
        .arg(dir.join("poiseuille"))
        .args(["--format", "csv"])
        .output()
        .unwrap();
    let csv = String::from_utf8_lossy(&csv.stdout);
    assert_eq!(csv.lines().count(), 3);
    assert!(csv.starts_with("run,solids_flux_kg_m2s_mean"));
    // The monitor plot decodes as a PNG with one panel per monitor.
    succeeds(ddpm().arg("plot").arg(dir.join("poiseuille")));
    let dec = png::Decoder::new(std::io::BufReader::new(
        fs::File::open(dir.join("poiseuille/monitors.png")).unwrap(),
    ));
    let info = dec.read_info().unwrap();
    assert!(info.info().width >= 800 && info.info().height >= 4 * 150);
    let bad = ddpm()
        .arg("plot")
        .arg(dir.join("poiseuille"))
        .args(["--monitor", "nope"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}

/// The default case (CASES.md C, `riser-short`) runs with no case argument and prints
/// the study's three measures (shortened here to 3 ms of simulated time).
#[test]
fn default_case_prints_the_three_measures() {
    let tmp = tempfile::tempdir().unwrap();
    let out = succeeds(
        ddpm()
            .args([
                "run",
                "--set",
                "time.end=0.003",
                "--set",
                "output.statistics_start=0.0",
                "--out",
            ])
            .arg(tmp.path().join("c")),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("case `riser-short`"), "{stdout}");
    for measure in [
        "the study's measures",
        "solids flux",
        "standard deviation of α_s",
        "mass-averaged Θ",
    ] {
        assert!(stdout.contains(measure), "no `{measure}` in:\n{stdout}");
    }
}

/// Where stderr is not a terminal (a log file), the progress comes as lines: one at
/// every 5 % of the steps, the last at 100 %, each with the step count, the rate and
/// the time left.
#[test]
fn progress_goes_to_a_log_as_lines() {
    let tmp = tempfile::tempdir().unwrap();
    let out = succeeds(
        ddpm()
            .args([
                "run",
                "taylor-green",
                "--set",
                "time.end=0.04",
                "--set",
                "grid.nx=16",
                "--set",
                "grid.ny=16",
                "--out",
            ])
            .arg(tmp.path().join("tg")),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("taylor-green: step "))
        .collect();
    // 40 steps: a line at every second step (each 5 %), the first at step 2.
    assert_eq!(lines.len(), 20, "{stderr}");
    assert!(lines[0].contains("step 2/40 (5 %)"), "{}", lines[0]);
    let last = lines.last().unwrap();
    assert!(
        last.contains("step 40/40 (100 %)") && last.contains("ETA 0:00:00"),
        "{last}"
    );
    assert!(
        lines
            .iter()
            .all(|l| l.contains("steps/s") && l.contains("t = "))
    );
}

/// `ddpm bench` times steps of a case and ends with a JSON line of the same numbers.
#[test]
fn bench_prints_text_and_json() {
    let out = succeeds(ddpm().args([
        "bench",
        "taylor-green",
        "--steps",
        "5",
        "--warmup",
        "2",
        "--set",
        "grid.nx=16",
        "--set",
        "grid.ny=16",
    ]));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("ms per step: median"));
    let json: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(json["steps"], 5);
    assert!(json["ms_per_step_median"].as_f64().unwrap() > 0.0);
    assert!(json["stages_ms"]["gas_pressure_solve"].as_f64().unwrap() >= 0.0);
}

/// `ddpm report` reads each run's monitors for how often its limiters acted per step in
/// the averaging window: for a DDPM run, the increase of each cumulative counter from
/// the window's first monitor row to its last, over the steps between them.
#[test]
fn report_counts_the_limiters_in_the_window() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    common::small_ktgf_run(
        &run,
        &[
            "time.end=0.006",
            "output.monitor_interval=0.001",
            "output.statistics_start=0.002",
        ],
    );
    let out = succeeds(ddpm().args(["report", "--format", "csv"]).arg(&run));
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    let csv_text = fs::read_to_string(run.join("monitors.csv")).unwrap();
    let mut m = csv_text.lines();
    let names: Vec<&str> = m.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = m
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let first = rows.iter().position(|r| r[0] >= 0.002 - 1e-9).unwrap();
    let last = rows.len() - 1;
    let steps = ((rows[last][0] - rows[first][0]) / 1e-4).round();
    for key in ["theta_clip_count", "alpha_cap_count", "g0_cap_count"] {
        let k = names.iter().position(|n| *n == key).unwrap();
        let want = (rows[last][k] - rows[first][k]) / steps;
        let col = header
            .iter()
            .position(|h| *h == format!("{key}_per_step"))
            .unwrap();
        let got: f64 = row[col].parse().unwrap_or_else(|_| panic!("{key}: {text}"));
        assert_eq!(got, want, "{key}: {text}");
    }
    let md = String::from_utf8_lossy(&succeeds(ddpm().arg("report").arg(&run)).stdout).to_string();
    assert!(
        md.contains("| Θ clipped / α_s cap / g0 cap per step |"),
        "{md}"
    );
    // The run's own summary gives the same growth of each counter in the window, not a
    // mean of its running total.
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    for key in ["theta_clip_count", "alpha_cap_count", "g0_cap_count"] {
        let k = names.iter().position(|n| *n == key).unwrap();
        let s = &summary[key];
        assert_eq!(s["in_window"], rows[last][k] - rows[first][k], "{key}: {s}");
        assert_eq!(
            s["per_step"],
            (rows[last][k] - rows[first][k]) / steps,
            "{key}: {s}"
        );
        assert!(s.get("mean").is_none(), "{key}: {s}");
    }
    assert!(summary["solids_flux_kg_m2s"]["mean"].is_f64(), "{summary}");
}

/// A limiter that acts on much of the domain is named at the end of the run, in the
/// summary and in the report: here the algebraic Θ with `theta_max` far below what the
/// flow's shear gives, so that Θ is clipped in nearly every cell with solids.
#[test]
fn a_limiter_that_sets_the_flow_is_warned_of() {
    let tmp = tempfile::tempdir().unwrap();
    // A small algebraic-Θ riser, 40 steps, with `extra` settings, into `dir`.
    let run_in = |dir: &Path, extra: &[&str]| {
        let out = succeeds(
            ddpm()
                .args(["run", "riser-ktgf", "--set", "grid.lx=0.024"])
                .args(["--set", "grid.ly=0.036", "--set", "time.end=0.004"])
                .args(["--set", "ktgf.variant=\"algebraic-pressure\"", "--set"])
                .args(["ktgf.hot_square={center=[0.012,0.018],size=0.006,theta=1e-4}"])
                .args(["--set", "output.monitor_interval=0.001"])
                .args(extra)
                .arg("--out")
                .arg(dir),
        );
        String::from_utf8_lossy(&out.stdout).to_string()
    };
    let run = tmp.path().join("r");
    let stdout = run_in(&run, &["--set", "ktgf.theta_max=1e-9"]);
    assert!(stdout.contains("warning: Θ clipped in "), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    let warnings = summary["limiter_warnings"].as_array().unwrap();
    assert_eq!(warnings.len(), 1, "{summary}");
    assert!(
        warnings[0].as_str().unwrap().contains("(ktgf.theta_max)"),
        "{summary}"
    );
    let md = String::from_utf8_lossy(&succeeds(ddpm().arg("report").arg(&run)).stdout).to_string();
    assert!(md.contains("- r: Θ clipped in "), "{md}");
    // With the shipped limit the same run warns of nothing.
    let stdout = run_in(&tmp.path().join("q"), &[]);
    assert!(!stdout.contains("warning:"), "{stdout}");
}

/// `ddpm summarize` averages a finished run's `monitors.csv` again: over the case's
/// window it writes the run's own `summary.json` back byte for byte (the CSV and the
/// JSON both carry every value exactly), also from a summary in the form of an older
/// version (its counters as a mean and standard error, no warnings); from another start
/// it gives the plain mean of the rows from there, which `ddpm report` then shows. A
/// window past the monitors, or a run without a summary, is refused and nothing written.
#[test]
fn summarize_averages_a_run_again() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    common::small_ktgf_run(
        &run,
        &[
            "time.end=0.008",
            "output.monitor_interval=0.0005",
            "output.statistics_start=0.002",
        ],
    );
    let path = run.join("summary.json");
    let written = fs::read_to_string(&path).unwrap();
    let again = |extra: &[&str]| succeeds(ddpm().arg("summarize").arg(&run).args(extra));
    again(&[]);
    assert_eq!(fs::read_to_string(&path).unwrap(), written);

    // The older form: counters averaged like the other monitors, no warnings.
    let mut old: serde_json::Value = serde_json::from_str(&written).unwrap();
    for key in ["theta_clip_count", "alpha_cap_count", "dt_reduced_steps"] {
        old[key] = serde_json::json!({"mean": 3.5, "stderr": 0.5, "from_s": 0.002, "to_s": 0.008});
    }
    old.as_object_mut().unwrap().remove("limiter_warnings");
    fs::write(&path, serde_json::to_string_pretty(&old).unwrap()).unwrap();
    again(&[]);
    assert_eq!(fs::read_to_string(&path).unwrap(), written);

    // From 0.005 s: the mean of the flux over the rows from there.
    let out = again(&["--from", "0.005"]);
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(stdout.contains("averaged over 0.005–0.008 s"), "{stdout}");
    let csv_text = fs::read_to_string(run.join("monitors.csv")).unwrap();
    let mut lines = csv_text.lines();
    let names: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = names
        .iter()
        .position(|n| *n == "solids_flux_kg_m2s")
        .unwrap();
    let flux: Vec<f64> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap())
                .collect::<Vec<f64>>()
        })
        .filter(|r| r[0] >= 0.005 - 1e-12)
        .map(|r| r[k])
        .collect();
    assert_eq!(flux.len(), 7);
    let s: serde_json::Value = serde_json::from_str(&fs::read_to_string(&path).unwrap()).unwrap();
    let mean = flux.iter().sum::<f64>() / flux.len() as f64;
    assert_eq!(s["solids_flux_kg_m2s"]["mean"], mean, "{s}");
    assert!((s["solids_flux_kg_m2s"]["from_s"].as_f64().unwrap() - 0.005).abs() < 1e-12);
    assert_eq!(s["wall_seconds"], old["wall_seconds"]);
    let md = String::from_utf8_lossy(&succeeds(ddpm().arg("report").arg(&run)).stdout).to_string();
    assert!(md.contains("| 0.005–0.008 |"), "{md}");

    // Refused: a window that starts after the last row, a run that has not finished.
    let before = fs::read_to_string(&path).unwrap();
    let out = ddpm()
        .arg("summarize")
        .arg(&run)
        .args(["--from", "0.01"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--from 0.01") && err.contains("to 0.008 s"),
        "{err}"
    );
    assert_eq!(fs::read_to_string(&path).unwrap(), before);
    fs::remove_file(&path).unwrap();
    let out = ddpm().arg("summarize").arg(&run).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("has not finished"), "{err}");
}

/// A table printed into a pipe whose reader has gone (`ddpm cases | head -1` once `head`
/// has its line) ends the command quietly, as other command-line tools do, not with a
/// panic and its backtrace on the terminal.
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_a_command_quietly() {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = std::process::Command::new(assert_cmd::cargo::cargo_bin!("ddpm"))
        .arg("cases")
        .stdout(writer)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(out.status.signal(), Some(libc::SIGPIPE), "{:?}", out.status);
}

/// `ddpm compare --format csv` of the folders (relative to results/dt-check), as one
/// map of column to value per row (a measure and a group).
fn compare_csv(dirs: &[&str]) -> Vec<std::collections::HashMap<String, String>> {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("results/dt-check");
    let out = succeeds(
        ddpm()
            .args(["compare", "--format", "csv"])
            .args(dirs.iter().map(|d| base.join(d))),
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

fn row<'a>(
    rows: &'a [std::collections::HashMap<String, String>],
    measure: &str,
    group: usize,
) -> &'a std::collections::HashMap<String, String> {
    rows.iter()
        .find(|r| r["measure"] == measure && r["group"] == group.to_string())
        .unwrap_or_else(|| panic!("no row {measure} {group}"))
}

fn num(r: &std::collections::HashMap<String, String>, col: &str) -> f64 {
    r[col].parse().unwrap_or_else(|_| panic!("{col}: {r:?}"))
}

/// The seed ensembles of results/dt-check: `ddpm compare` groups the 15 runs into the
/// five settings by their cases alone (two of the groups hold runs of two code versions
/// with the same bits, under names that do not say so), and gives the statistics that
/// `results/dt-check/groups.py`, an independent script, prints for those groups:
///
/// ```sh
/// cd results/dt-check && python3 groups.py full-length-mid-step-dt1.5e-4 \
///   full-length-mid-step-dt1.5e-4-seed2 full-length-mid-step-dt1.5e-4-seed3 \
///   -- full-length-mid-step-dt3e-4 full-length-mid-step-dt3e-4-seed2 full-length-mid-step-dt3e-4-seed3 \
///   -- full-length-c98fbc5-dt2e-4 full-length-dt2e-4-seed2 full-length-dt2e-4-seed3 \
///   -- full-length-c98fbc5-dt4e-4 full-length-dt4e-4-seed2 full-length-dt4e-4-seed3 \
///      full-length-dt4e-4-seed4 full-length-dt4e-4-seed5 -- ../ddpm-study/study-a-ddpm-0.01
/// ```
///
/// The script writes group 1 against group j, this command group j against group 1, so
/// t changes sign, and the script's interval is relative to group j's mean. The
/// tolerances are half a unit of the script's last printed digit.
#[test]
fn compare_groups_seeds_as_groups_py_does() {
    // Given out of order: the groups follow their first runs.
    let rows = compare_csv(&[
        "full-length-mid-step-dt1.5e-4",
        "full-length-mid-step-dt3e-4",
        "full-length-mid-step-dt1.5e-4-seed2",
        "full-length-mid-step-dt1.5e-4-seed3",
        "full-length-mid-step-dt3e-4-seed2",
        "full-length-mid-step-dt3e-4-seed3",
        "full-length-c98fbc5-dt2e-4",
        "full-length-dt2e-4-seed2",
        "full-length-dt2e-4-seed3",
        "full-length-c98fbc5-dt4e-4",
        "full-length-dt4e-4-seed2",
        "full-length-dt4e-4-seed3",
        "full-length-dt4e-4-seed4",
        "full-length-dt4e-4-seed5",
        "../ddpm-study/study-a-ddpm-0.01",
    ]);
    // (measure, the groups' means, scatter over blocking errors, (t, p) of groups 2–5
    // as groups.py prints them, its upper interval bounds in % of group j's mean).
    let expected = [
        (
            "solids_flux_kg_m2s",
            [62.2806, 62.1954, 62.5162, 62.7913, 62.3116],
            0.79,
            [
                (0.54, 0.601),
                (-1.49, 0.166),
                (-3.62, 0.005),
                (-0.14, 0.892),
            ],
            [0.70, 0.19, -0.31, 0.75],
        ),
        (
            "alpha_std",
            [0.0139294, 0.0138963, 0.0136056, 0.0132571, 0.0138362],
            1.05,
            [(0.29, 0.778), (2.83, 0.018), (6.58, 0.000), (0.58, 0.577)],
            [2.07, 4.25, 6.79, 3.27],
        ),
        (
            "theta_mass_avg_m2_s2",
            [0.00482829, 0.00490528, 0.00444374, 0.00429375, 0.00474785],
            0.75,
            [(-0.63, 0.540), (3.17, 0.010), (4.92, 0.001), (0.47, 0.649)],
            [3.94, 14.74, 18.08, 9.75],
        ),
    ];
    for (g, runs) in [3, 3, 3, 5, 1].into_iter().enumerate() {
        assert_eq!(row(&rows, "alpha_std", g + 1)["runs"], runs.to_string());
    }
    for (key, means, ratio, tests, upper) in expected {
        for (g, m) in means.iter().enumerate() {
            let got = num(row(&rows, key, g + 1), "mean");
            assert!((got - m).abs() <= 5e-6 * m, "{key} group {}: {got}", g + 1);
        }
        let r1 = row(&rows, key, 1);
        assert_eq!(r1["scatter_dof"], "10");
        let sp_ratio = num(r1, "scatter") / num(r1, "blocking_error_rms");
        assert!((sp_ratio - ratio).abs() <= 0.005, "{key}: {sp_ratio}");
        for (j, ((t, p), hi)) in tests.iter().zip(upper).enumerate() {
            let r = row(&rows, key, j + 2);
            let (stat, pj) = (num(r, "stat"), num(r, "p"));
            assert!((stat + t).abs() <= 0.005, "{key} group {}: t {stat}", j + 2);
            assert!((pj - p).abs() <= 0.0005, "{key} group {}: p {pj}", j + 2);
            let low = num(r, "diff_low_95");
            let want = -hi / 100.0 * means[j + 1];
            assert!(
                (low - want).abs() <= 0.00005 * means[j + 1],
                "{key} group {}: {low} against {want}",
                j + 2
            );
        }
    }
}

/// Single runs (no replicas anywhere) are compared on their blocking errors, as
/// `results/dt-check/distances.py` does (`python3 distances.py full-length-c98fbc5-dt4e-4
/// full-length-c98fbc5-dt2e-4`: flux +0.60 % (+1.10), std of α_s −2.48 % (−1.86),
/// Θ −6.44 % (−0.94)), with the normal distribution's p (z = 1.86: 0.0629 from the
/// tables).
#[test]
fn compare_without_replicas_rests_on_the_blocking_errors() {
    let rows = compare_csv(&["full-length-c98fbc5-dt2e-4", "full-length-c98fbc5-dt4e-4"]);
    for (key, rel, z) in [
        ("solids_flux_kg_m2s", 0.60, 1.10),
        ("alpha_std", -2.48, -1.86),
        ("theta_mass_avg_m2_s2", -6.44, -0.94),
    ] {
        let (r1, r2) = (row(&rows, key, 1), row(&rows, key, 2));
        assert_eq!(r1["scatter"], "", "{key}");
        let got = 100.0 * num(r2, "diff") / num(r1, "mean");
        assert!((got - rel).abs() <= 0.005, "{key}: {got}");
        assert!((num(r2, "stat") - z).abs() <= 0.005, "{key}: {r2:?}");
    }
    let p = num(row(&rows, "alpha_std", 2), "p");
    assert!((p - 0.0629).abs() < 0.0005, "{p}");
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("results/dt-check");
    let md = succeeds(
        ddpm()
            .arg("compare")
            .arg(base.join("full-length-c98fbc5-dt2e-4"))
            .arg(base.join("full-length-c98fbc5-dt4e-4")),
    );
    let md = String::from_utf8(md.stdout).unwrap();
    assert!(md.contains("z on the two runs' blocking errors"), "{md}");
    assert!(md.contains("| 2 | `time.dt = 0.0004` | 1 |"), "{md}");
}

/// Runs group by what their cases mean, not how they are written: a key set to its
/// default joins the runs that leave it out, and a summary without its case (an older
/// version's) is read with the run's case.toml. One run given twice, two runs of the
/// same case and seed, a folder without a summary, or one with no case at all, are
/// refused with exit status 2.
#[test]
fn compare_groups_by_the_case_and_refuses_what_it_cannot_group() {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("results/dt-check");
    let tmp = tempfile::tempdir().unwrap();
    let copy = |name: &str, edit: &dyn Fn(&str) -> String| {
        let dir = tmp.path().join(name);
        fs::create_dir(&dir).unwrap();
        let text = fs::read_to_string(base.join("full-length-dt2e-4-seed2/summary.json")).unwrap();
        let mut s: serde_json::Value = serde_json::from_str(&text).unwrap();
        let case = edit(s["case_file"].as_str().unwrap());
        s["case_file"] = case.into();
        fs::write(dir.join("summary.json"), s.to_string()).unwrap();
        dir
    };
    let explicit = copy("explicit-default", &|c| {
        c.replace("seed = 2", "seed = 7")
            .replace("[solids]\n", "[solids]\ngas_alpha_at = \"start-of-step\"\n")
    });
    assert!(
        fs::read_to_string(explicit.join("summary.json"))
            .unwrap()
            .contains("gas_alpha_at"),
        "the edit took"
    );
    let out = succeeds(
        ddpm()
            .args(["compare", "--format", "csv"])
            .arg(base.join("full-length-dt2e-4-seed2"))
            .arg(&explicit)
            .arg(base.join("full-length-dt2e-4-seed3")),
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("\nalpha_std,1,3,"),
        "one group of three: {text}"
    );

    let same_seed = copy("same-seed", &|c| c.replace("end = 20.0", "end = 21.0"));
    // A summary without its case (an older version's) is read with the run's case.toml.
    let older = tmp.path().join("older");
    fs::create_dir(&older).unwrap();
    let mut s: serde_json::Value = serde_json::from_str(
        &fs::read_to_string(base.join("full-length-dt2e-4-seed3/summary.json")).unwrap(),
    )
    .unwrap();
    s.as_object_mut().unwrap().remove("case_file");
    fs::write(older.join("summary.json"), s.to_string()).unwrap();
    fs::copy(
        base.join("full-length-dt2e-4-seed3/case.toml"),
        older.join("case.toml"),
    )
    .unwrap();
    let out = succeeds(
        ddpm()
            .args(["compare", "--format", "csv"])
            .arg(base.join("full-length-dt2e-4-seed2"))
            .arg(&older),
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("\nalpha_std,1,2,"),
        "one group of two: {text}"
    );
    // Without replicas a measure with no blocking error cannot be tested, and is left
    // out, the others kept.
    let no_error = tmp.path().join("no-error");
    fs::create_dir(&no_error).unwrap();
    let mut s: serde_json::Value = serde_json::from_str(
        &fs::read_to_string(base.join("full-length-dt2e-4-seed2/summary.json")).unwrap(),
    )
    .unwrap();
    s["alpha_std"].as_object_mut().unwrap().remove("stderr");
    fs::write(no_error.join("summary.json"), s.to_string()).unwrap();
    let out = succeeds(
        ddpm()
            .args(["compare", "--format", "csv"])
            .arg(&no_error)
            .arg(base.join("full-length-c98fbc5-dt4e-4")),
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(!text.contains("\nalpha_std,"), "{text}");
    assert!(text.contains("\nsolids_flux_kg_m2s,2,1,"), "{text}");
    let no_case = tmp.path().join("no-case");
    fs::create_dir(&no_case).unwrap();
    fs::write(no_case.join("summary.json"), "{\"steps\": 1}").unwrap();
    let seed2 = base.join("full-length-dt2e-4-seed2");
    for (dirs, says) in [
        (
            vec![seed2.clone(), seed2.clone()],
            "is given twice".to_string(),
        ),
        (
            vec![seed2.clone(), same_seed],
            "with the same seed 2".to_string(),
        ),
        (
            vec![seed2.clone(), tmp.path().join("none")],
            "none/summary.json".to_string(),
        ),
        (
            vec![seed2.clone(), no_case],
            "no-case/summary.json: no `case_file`, and".to_string(),
        ),
    ] {
        let out = ddpm().arg("compare").args(&dirs).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(&says), "{err}");
    }
}

/// On a processor without the extensions the build was compiled to use (an emulated
/// Nehalem: SSE4.2 and nothing newer), the binary names them and says how to build one
/// that runs, and exits with status 1, instead of dying of an illegal instruction; a
/// build that uses none of them runs there. Needs `qemu-x86_64` (Debian's `qemu-user`,
/// which `.ci/run` installs); without it the test says so and passes, except under CI.
#[cfg(target_arch = "x86_64")]
#[test]
fn an_older_processor_is_told_what_it_lacks() {
    let Some(qemu) = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join("qemu-x86_64"))
            .find(|p| p.is_file())
    }) else {
        assert!(
            std::env::var_os("CI").is_none(),
            "qemu-x86_64 is needed here (apt-get install qemu-user)"
        );
        eprintln!("qemu-x86_64 not found: the emulated older processor is not tried");
        return;
    };
    let exe = assert_cmd::cargo::cargo_bin("ddpm");
    let out = std::process::Command::new(qemu)
        .args(["-cpu", "Nehalem"])
        .arg(&exe)
        .arg("--version")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let newer = cfg!(target_feature = "movbe")
        || cfg!(target_feature = "lzcnt")
        || cfg!(target_feature = "bmi1")
        || cfg!(target_feature = "bmi2")
        || cfg!(target_feature = "avx")
        || cfg!(target_feature = "f16c")
        || cfg!(target_feature = "fma")
        || cfg!(target_feature = "avx2")
        || cfg!(target_feature = "avx512f");
    if newer {
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(
            stderr.contains("error: this ddpm was built for a processor with")
                && stderr.contains("RUSTFLAGS=\"-C target-cpu=x86-64-v2\" cargo build --release"),
            "{stderr}"
        );
        if cfg!(target_feature = "avx2") {
            assert!(stderr.contains("avx2"), "{stderr}");
        }
    } else {
        assert!(out.status.success(), "{stderr}");
        assert!(String::from_utf8_lossy(&out.stdout).starts_with("ddpm "));
    }
}
