//! Bad input to every command and faults during a run, through the binary: each is
//! refused before anything runs (exit 2, the file, line, key or option named) or
//! recovered, and nothing in a run folder is lost or rewritten with values a command
//! did not compute.

mod common;

use assert_cmd::Command;
use std::fs;
use std::path::Path;
use std::time::{Duration, Instant};

fn ddpm() -> Command {
    Command::cargo_bin("ddpm").unwrap()
}

/// The exit status and stderr of a command.
fn status_and_err(cmd: &mut Command) -> (Option<i32>, String) {
    let out = cmd.timeout(Duration::from_secs(120)).output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

/// A finished short run of the small KTGF riser in `dir`.
fn short_run(dir: &Path) {
    let mut cmd = ddpm();
    cmd.args(["run", "riser-ktgf"]).args(common::SMALL_RISER);
    cmd.args([
        "--set",
        "time.end=0.004",
        "--set",
        "output.statistics_start=0.0",
        "--set",
        "output.monitor_interval=0.001",
        "--out",
    ])
    .arg(dir);
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A case bigger than the machine is refused by `check` and by `run`, before anything
/// is allocated or written, with the estimate and the machine's memory named.
#[test]
fn a_case_beyond_the_machine_is_refused_with_its_memory() {
    let tmp = tempfile::tempdir().unwrap();
    let case = tmp.path().join("big.toml");
    fs::write(
        &case,
        "[case]\nname = \"big\"\nmodel = \"gas\"\n[grid]\nlx = 1.0\nly = 1.0\nnx = 100000\n\
         ny = 100000\n[boundaries]\nleft = { type = \"periodic\" }\nright = { type = \"periodic\" }\n\
         bottom = { type = \"periodic\" }\ntop = { type = \"periodic\" }\n[time]\ndt = 1e-3\nend = 1e-2\n",
    )
    .unwrap();
    let (code, err) = status_and_err(ddpm().arg("check").arg(&case));
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("needs about 8.5 TB") && err.contains("more than this machine has"),
        "{err}"
    );
    let out = tmp.path().join("out");
    let (code, err) = status_and_err(ddpm().arg("run").arg(&case).arg("--out").arg(&out));
    assert_eq!(code, Some(2), "{err}");
    assert!(!out.exists(), "a run folder was left behind");
    // A case that fits says what it needs.
    let ok = ddpm().args(["check", "riser-short"]).output().unwrap();
    assert!(String::from_utf8_lossy(&ok.stdout).contains("memory ≈"));
}

/// A case name is a plain file name: `.` and `..` (which would put the run's files into
/// the current or the parent folder) are refused.
#[test]
fn a_case_name_is_not_a_path() {
    for name in ["..", ".", ".hidden"] {
        let (code, err) = status_and_err(ddpm().args([
            "check",
            "taylor-green",
            "--set",
            &format!("case.name=\"{name}\""),
        ]));
        assert_eq!(code, Some(2), "{name}: {err}");
        assert!(
            err.contains("key `case.name`") && err.contains("plain file name"),
            "{err}"
        );
    }
}

/// Thread counts are bounded and checked alike by every command that takes them.
#[test]
fn thread_counts_are_bounded_in_every_command() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    short_run(&run);
    for threads in ["0", "100000"] {
        for args in [
            vec!["run", "taylor-green", "--threads", threads],
            vec![
                "bench",
                "taylor-green",
                "--steps",
                "1",
                "--threads",
                threads,
            ],
            vec![
                "study",
                "/nonexistent-study",
                "taylor-green",
                "--threads",
                threads,
            ],
            vec![
                "resume",
                run.to_str().unwrap(),
                "--until",
                "0.01",
                "--threads",
                threads,
            ],
        ] {
            let (code, err) = status_and_err(ddpm().args(&args));
            assert_eq!(code, Some(2), "{args:?}: {err}");
            assert!(err.contains("--threads"), "{args:?}: {err}");
        }
    }
    let (code, err) =
        status_and_err(ddpm().args(["study", "/nonexistent-study", "taylor-green", "--jobs", "0"]));
    assert_eq!(code, Some(2), "{err}");
    // Nothing was written by the refused resumes.
    let case = fs::read_to_string(run.join("case.toml")).unwrap();
    assert!(case.contains("end = 0.004"), "{case}");
}

/// `resume` of a finished run, or to an end before its checkpoint, refuses and leaves
/// the summary as the run wrote it; `--until` is checked as a time and named.
#[test]
fn resume_refuses_what_it_cannot_do_and_keeps_the_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    short_run(&run);
    let summary = fs::read(run.join("summary.json")).unwrap();
    let case = fs::read(run.join("case.toml")).unwrap();
    for (until, says) in [
        (None, "is finished"),
        (Some("0.002"), "is not after the checkpoint's time"),
        (Some("nan"), "--until must be a finite time"),
        (Some("1e300"), "--until 1e300: key `time.end`: "),
    ] {
        let mut cmd = ddpm();
        cmd.arg("resume").arg(&run);
        if let Some(t) = until {
            cmd.args(["--until", t]);
        }
        let (code, err) = status_and_err(&mut cmd);
        assert_eq!(code, Some(2), "{until:?}: {err}");
        assert!(err.contains(says), "{until:?}: {err}");
        assert_eq!(
            fs::read(run.join("summary.json")).unwrap(),
            summary,
            "{until:?}"
        );
        assert_eq!(fs::read(run.join("case.toml")).unwrap(), case, "{until:?}");
    }
}

/// A resume refused for a damaged checkpoint changes nothing in the run folder (the
/// new end is written only once the state is restored).
#[test]
fn a_refused_resume_edits_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    short_run(&run);
    let mut bytes = fs::read(run.join("checkpoint.bin")).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 0x55;
    fs::write(run.join("checkpoint.bin"), &bytes).unwrap();
    let case = fs::read(run.join("case.toml")).unwrap();
    let (code, err) = status_and_err(ddpm().arg("resume").arg(&run).args(["--until", "0.25"]));
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("checkpoint.bin") && err.contains("CRC"),
        "{err}"
    );
    assert_eq!(fs::read(run.join("case.toml")).unwrap(), case);
}

/// Every reader of a run folder names the file and the line it cannot use, exit 2:
/// `summarize`, `report` and `plot` on a truncated or junk `monitors.csv`, `report` on
/// a `summary.json` that is not a run's.
#[test]
fn readers_of_a_run_folder_name_what_they_cannot_use() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    short_run(&run);
    let monitors = fs::read_to_string(run.join("monitors.csv")).unwrap();
    let cut = monitors.len() - 7;
    for (damaged, line) in [
        (
            format!("{}\n", &monitors[..cut]),
            monitors[..cut].lines().count(),
        ),
        (
            format!("{monitors}junk,row\n"),
            monitors.lines().count() + 1,
        ),
    ] {
        fs::write(run.join("monitors.csv"), &damaged).unwrap();
        for cmd in ["summarize", "report", "plot"] {
            let (code, err) = status_and_err(ddpm().arg(cmd).arg(&run));
            assert_eq!(code, Some(2), "{cmd}: {err}");
            assert!(
                err.contains("monitors.csv: line ") && err.contains(&format!("line {line}:")),
                "{cmd}: {err}"
            );
        }
    }
    fs::write(run.join("monitors.csv"), &monitors).unwrap();
    for junk in ["[1, 2]", "3", "{\"case\": 1}"] {
        fs::write(run.join("summary.json"), junk).unwrap();
        let (code, err) = status_and_err(ddpm().arg("report").arg(&run));
        assert_eq!(code, Some(2), "{junk}: {err}");
        assert!(
            err.contains("summary.json: not the summary of a run"),
            "{err}"
        );
    }
}

/// `bench`'s counts are checked: no step at all, or more than a benchmark takes, is
/// refused rather than printing NaN or panicking.
#[test]
fn bench_refuses_counts_it_cannot_time() {
    for (option, n) in [
        ("--steps", "0"),
        ("--steps", "18446744073709551615"),
        ("--warmup", "99999999999"),
    ] {
        let (code, err) =
            status_and_err(ddpm().args(["bench", "taylor-green", option, n, "--no-copy"]));
        assert_eq!(code, Some(2), "{option} {n}: {err}");
        assert!(err.contains(option), "{err}");
    }
}

/// SIGTERM, as a batch scheduler sends at a job's time limit, stops a run after its
/// step with a checkpoint and the conventional status 143; `resume` goes on from it.
#[cfg(unix)]
#[test]
fn sigterm_stops_a_run_with_a_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("t");
    let bin = assert_cmd::cargo::cargo_bin("ddpm");
    let mut child = std::process::Command::new(bin)
        .args(["run", "riser-ktgf", "--out"])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !out.join("fields.pvd").exists() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the run did not start"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(143), "{status:?}");
    assert!(out.join("checkpoint.bin").is_file());
    let (code, err) = status_and_err(ddpm().arg("resume").arg(&out).args(["--until", "0.002"]));
    assert_eq!(code, Some(0), "{err}");
}

/// After a resume the printed split between the stages is of the steps since the
/// resume and says so: the stages add up to the time a step of that stretch took.
#[test]
fn the_stage_split_after_a_resume_is_of_its_steps() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    short_run(&run);
    // Long enough that the final outputs, timed in no stage, are a small part.
    let out = ddpm()
        .arg("resume")
        .arg(&run)
        .args(["--until", "0.044"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find(|l| l.contains("the split below: the 400 steps since the resume"))
        .unwrap_or_else(|| panic!("{text}"));
    let per_step: f64 = line
        .rsplit(", ")
        .next()
        .unwrap()
        .trim_end_matches(" ms/step")
        .parse()
        .unwrap();
    let groups: f64 = text
        .lines()
        .filter(|l| l.starts_with("  gas ") || l.starts_with("  solids "))
        .map(|l| l.split_whitespace().nth(1).unwrap().parse::<f64>().unwrap())
        .sum();
    // The stages are timed inside the step; the step's own bookkeeping and the outputs
    // are the rest. (Before, the split was of the resumed steps' times over all 440
    // steps: a tenth of this.)
    assert!(
        groups <= per_step && groups > 0.5 * per_step,
        "{groups} of {per_step}: {text}"
    );
}

/// A resume whose case changes the model (here the particle density) is refused unless
/// forced; forced, it goes on and its summary records the change. Changing the end is
/// what `--until` is for, and goes on.
#[test]
fn resume_refuses_a_changed_model_unless_forced() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("r");
    short_run(&run);
    fs::remove_file(run.join("summary.json")).unwrap();
    let case = fs::read_to_string(run.join("case.toml")).unwrap();
    let changed = case.replace("density = 1500.0", "density = 2500.0");
    assert_ne!(changed, case);
    fs::write(run.join("case.toml"), &changed).unwrap();
    let (code, err) = status_and_err(ddpm().arg("resume").arg(&run).args(["--until", "0.006"]));
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("solids.density") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(fs::read_to_string(run.join("case.toml")).unwrap(), changed);
    let (code, err) = status_and_err(
        ddpm()
            .arg("resume")
            .arg(&run)
            .args(["--until", "0.006", "--force"]),
    );
    assert_eq!(code, Some(0), "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["changed_on_resume"],
        serde_json::json!(["solids.density"])
    );
}
