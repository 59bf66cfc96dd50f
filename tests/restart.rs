//! Checkpoint and restart through the binary: a run stopped (at its end time, by a
//! kill, or by Ctrl-C) and resumed gives bit for bit the monitors and the final fields
//! of a run that was never stopped.

mod common;

use assert_cmd::Command;
use std::fs;
use std::path::Path;
use std::time::{Duration, Instant};

const MONITORS: &[&str] = &["--set", "output.monitor_interval=0.001"];

fn run(out: &Path, extra: &[&str]) -> std::process::Output {
    Command::cargo_bin("ddpm")
        .unwrap()
        .args(["run", "riser-ktgf"])
        .args(common::SMALL_RISER)
        .args(MONITORS)
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

fn resume(out: &Path, until: Option<&str>) -> std::process::Output {
    let mut c = Command::cargo_bin("ddpm").unwrap();
    c.arg("resume").arg(out);
    if let Some(t) = until {
        c.args(["--until", t]);
    }
    c.output().unwrap()
}

/// The last field file of a run's series.
fn last_fields(out: &Path) -> Vec<u8> {
    let f = common::pvd_files(&out.join("fields.pvd")).pop().unwrap();
    fs::read(out.join(f)).unwrap()
}

fn same(a: &Path, b: &Path) {
    assert_eq!(
        fs::read_to_string(a.join("monitors.csv")).unwrap(),
        fs::read_to_string(b.join("monitors.csv")).unwrap(),
        "monitors differ"
    );
    assert!(last_fields(a) == last_fields(b), "final fields differ");
    // The end-time picture kept beside summary.json (replaced when a run is extended).
    let kept = |d: &Path| fs::read(d.join("alpha_s_final.png")).unwrap();
    assert!(kept(a) == kept(b), "kept pictures differ");
    let last = common::pvd_files(&b.join("fields.pvd")).len();
    assert!(
        kept(b) == fs::read(b.join(format!("pictures/alpha_s_{last:06}.png"))).unwrap(),
        "the kept picture is not the last one"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(b.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["picture"], "alpha_s_final.png");
}

#[test]
fn stopped_and_resumed_equals_uninterrupted() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("c"),
    );
    assert!(run(&b, &["--set", "time.end=0.008"]).status.success());
    // Stopped at 4 ms (its end time then), resumed to 8 ms.
    assert!(run(&a, &["--set", "time.end=0.004"]).status.success());
    let r = resume(&a, Some("0.008"));
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    same(&a, &b);
    // Checkpoints every 2 ms change nothing.
    assert!(
        run(
            &c,
            &[
                "--set",
                "time.end=0.008",
                "--set",
                "output.checkpoint_interval=0.002"
            ]
        )
        .status
        .success()
    );
    same(&c, &b);
}

/// Checkpoints at an interval the step does not divide (1 ms in steps of 0.3 ms: 3⅓
/// steps) are written at the first step past each multiple, and the run gets to its end
/// with the same numbers as one without them. (The checkpoint times were once rounded
/// to the nearest step, and the run stayed at 0.9 ms writing checkpoints for ever.)
#[test]
fn checkpoints_between_steps_change_nothing_and_move_on() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let dt = ["--set", "time.dt=3e-4", "--set", "time.end=0.006"];
    assert!(run(&b, &dt).status.success());
    let r = Command::cargo_bin("ddpm")
        .unwrap()
        .args(["run", "riser-ktgf"])
        .args(common::SMALL_RISER)
        .args(MONITORS)
        .args(dt)
        .args(["--set", "output.checkpoint_interval=0.001", "--out"])
        .arg(&a)
        .timeout(Duration::from_secs(120))
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    same(&a, &b);
}

/// A run resumed at its end time (killed after its last checkpoint, before it wrote
/// its summary) steps no further and writes no picture; it still keeps the last one of
/// `pictures/` beside its new summary.
#[test]
fn resumed_at_its_end_keeps_the_last_picture() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    assert!(run(&a, &["--set", "time.end=0.002"]).status.success());
    let kept = fs::read(a.join("alpha_s_final.png")).unwrap();
    let summary = |a: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&fs::read_to_string(a.join("summary.json")).unwrap()).unwrap()
    };
    let before = summary(&a);
    // A finished run is not run again: its summary stays that of its steps.
    let r = resume(&a, None);
    assert_eq!(
        r.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert_eq!(summary(&a), before);
    fs::remove_file(a.join("alpha_s_final.png")).unwrap();
    fs::remove_file(a.join("summary.json")).unwrap();
    let r = resume(&a, None);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(fs::read(a.join("alpha_s_final.png")).unwrap() == kept);
    // Its final values are those its last step computed, not those of the restored
    // state before a step (a summary of values it did not compute).
    let after = summary(&a);
    assert_eq!(after["final"], before["final"]);
    for measure in ["solids_flux_kg_m2s", "alpha_std", "theta_mass_avg_m2_s2"] {
        assert!(before[measure].is_object(), "{measure}");
        assert_eq!(after[measure], before[measure], "{measure}");
    }
}

/// A run whose case file was given another Δt before the resume goes on in steps of
/// the new Δt from the checkpoint's time: its monitors keep their times, it ends at
/// its end time, and it says what changed. Its progress lines count from where the
/// clock is (the checkpoint's steps of the old Δt are not those of the new).
#[test]
fn resumed_with_another_time_step_keeps_its_clock() {
    let tmp = tempfile::tempdir().unwrap();
    for (new_dt, steps_after) in [("2e-4", 20), ("5e-5", 80)] {
        let a = tmp.path().join(new_dt);
        assert!(run(&a, &["--set", "time.end=0.004"]).status.success());
        let case = fs::read_to_string(a.join("case.toml")).unwrap();
        let changed = case.replace("dt = 1e-4", &format!("dt = {new_dt}"));
        assert_ne!(changed, case, "the case file names its Δt otherwise");
        fs::write(a.join("case.toml"), changed).unwrap();
        let r = resume(&a, Some("0.008"));
        let (out, err) = (
            String::from_utf8_lossy(&r.stdout),
            String::from_utf8_lossy(&r.stderr),
        );
        assert!(r.status.success(), "{err}");
        assert!(
            out.contains(&format!(
                "written with Δt = 1e-4 s; the run goes on in steps of the case's Δt = \
                 {new_dt} s"
            )),
            "{out}"
        );
        // Monitors every 1 ms: 0 to 8 ms, the last four at the new Δt.
        let csv = fs::read_to_string(a.join("monitors.csv")).unwrap();
        let rows: Vec<[f64; 2]> = csv
            .lines()
            .skip(1)
            .map(|l| {
                let mut c = l.split(',').map(|v| v.parse::<f64>().unwrap());
                [c.next().unwrap(), c.next().unwrap()]
            })
            .collect();
        assert_eq!(rows.len(), 9, "{csv}");
        for (k, [t, dt]) in rows.iter().enumerate() {
            assert!((t - k as f64 * 1e-3).abs() < 1e-15, "row {k}: t = {t}");
            let want = if k > 4 { new_dt.parse().unwrap() } else { 1e-4 };
            assert_eq!(*dt, want, "row {k}");
        }
        let summary: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
        assert_eq!(summary["steps"], 40 + steps_after, "{summary}");
        // Every progress line's rate is a rate (a count from the wrong step wraps).
        for rate in err.split(" steps/s").filter_map(|l| l.rsplit(", ").next()) {
            if let Ok(r) = rate.parse::<f64>() {
                assert!(r < 1e7, "{rate} steps/s in {err}");
            }
        }
    }
}

/// Starts a long run in the background and waits for its first checkpoint.
fn start_and_wait(out: &Path) -> std::process::Child {
    let bin = assert_cmd::cargo::cargo_bin("ddpm");
    let child = std::process::Command::new(bin)
        .args(["run", "riser-ktgf"])
        .args(common::SMALL_RISER)
        .args(MONITORS)
        .args([
            "--set",
            "time.end=0.06",
            "--set",
            "output.checkpoint_interval=0.002",
            "--out",
        ])
        .arg(out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !out.join("checkpoint.bin").exists() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no checkpoint appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

#[test]
fn killed_or_interrupted_run_resumes_bit_for_bit() {
    let tmp = tempfile::tempdir().unwrap();
    let reference = tmp.path().join("ref");
    assert!(
        run(&reference, &["--set", "time.end=0.06"])
            .status
            .success()
    );
    // Killed outright (SIGKILL) after a checkpoint.
    let killed = tmp.path().join("killed");
    let mut child = start_and_wait(&killed);
    child.kill().unwrap();
    child.wait().unwrap();
    let r = resume(&killed, None);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    same(&killed, &reference);
    // Interrupted (SIGINT, as Ctrl-C): a clean stop with a checkpoint, exit 130.
    let interrupted = tmp.path().join("int");
    let child = start_and_wait(&interrupted);
    std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let status = child.wait_with_output().unwrap().status;
    // It may also have finished before the signal arrived.
    assert!(status.code() == Some(130) || status.success(), "{status:?}");
    let r = resume(&interrupted, None);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    same(&interrupted, &reference);
}

/// Ctrl-C stops a run after the step it is in, not at its next checkpoint: here a run
/// without a checkpoint interval, 30 s of simulated time long, is interrupted once its
/// first fields are written and must stop within seconds with a checkpoint at an early
/// time, which `ddpm resume` continues.
#[test]
fn interrupted_run_stops_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("int");
    let bin = assert_cmd::cargo::cargo_bin("ddpm");
    let child = std::process::Command::new(bin)
        .args(["run", "riser-ktgf"])
        .args(common::SMALL_RISER)
        .args(MONITORS)
        .args(["--set", "time.end=30", "--out"])
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while std::fs::read_dir(out.join("vtk")).map_or(true, |mut d| d.next().is_none()) {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no fields appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let signalled = Instant::now();
    let mut child = child;
    while child.try_wait().unwrap().is_none() {
        if signalled.elapsed() > Duration::from_secs(20) {
            child.kill().unwrap();
            panic!("still running 20 s after Ctrl-C");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let output = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(130), "{stdout}");
    // "stopped at step N (t = T s)", T far from the end.
    let t: f64 = stdout
        .split("(t = ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no stop line: {stdout}"));
    assert!(t > 0.0 && t < 5.0, "stopped at t = {t}: {stdout}");
    assert!(out.join("checkpoint.bin").is_file());
    let r = resume(&out, Some(&format!("{}", t + 0.002)));
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

/// `ddpm bench --from DIR` times steps from a run's last checkpoint (its case and its
/// state), and refuses a folder without one, naming the file.
#[test]
fn bench_starts_from_a_run_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    assert!(run(&a, &["--set", "time.end=0.004"]).status.success());
    let out = Command::cargo_bin("ddpm")
        .unwrap()
        .args([
            "bench",
            "--steps",
            "2",
            "--warmup",
            "1",
            "--no-copy",
            "--from",
        ])
        .arg(&a)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(json["case"], "riser-ktgf");
    assert!(
        (json["from_time_s"].as_f64().unwrap() - 0.004).abs() < 1e-12,
        "{json}"
    );
    assert_eq!(json["steps"], 2);
    // No checkpoint in the folder: refused with the file named.
    fs::remove_file(a.join("checkpoint.bin")).unwrap();
    let out = Command::cargo_bin("ddpm")
        .unwrap()
        .args(["bench", "--from"])
        .arg(&a)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("checkpoint.bin"), "{stderr}");
}

/// Stopped at 4 ms and resumed to 8 ms, a run gives the bits of one never stopped in
/// every mode a case can select, one at a time: solids injected through a wall patch
/// (its random streams and the carried fraction of a parcel), the gas seeing the
/// parcels half a step ahead, the implicit viscous stress, and each of the three
/// variants (the algebraic Θ's lagged K_gs, the transported Θ_p).
#[test]
fn restart_is_bitwise_in_every_mode() {
    let walls = [
        "--set",
        "boundaries.left={type=\"no-slip-wall\"}",
        "--set",
        "boundaries.right={type=\"no-slip-wall\"}",
    ];
    let injection = [
        "--set",
        "boundaries.patch=[{side=\"left\",start=0.01,end=0.02,solids={volume_fraction=0.02,velocity=[0.5,0.2],theta=1e-3}}]",
    ];
    let modes: [(&str, Vec<&str>); 6] = [
        ("injection", [&walls[..], &injection[..]].concat()),
        (
            "mid-step",
            vec!["--set", "solids.gas_alpha_at=\"mid-step\""],
        ),
        (
            "implicit stress",
            vec!["--set", "ktgf.viscous_stress=\"implicit\""],
        ),
        (
            "algebraic-pressure",
            vec!["--set", "ktgf.variant=\"algebraic-pressure\""],
        ),
        (
            "transport-pressure",
            vec!["--set", "ktgf.variant=\"transport-pressure\""],
        ),
        (
            "transport-full",
            vec!["--set", "ktgf.variant=\"transport-full\""],
        ),
    ];
    for (mode, extra) in modes {
        let tmp = tempfile::tempdir().unwrap();
        let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
        let with = |end: &'static str| [&extra[..], &["--set", end][..]].concat();
        let r = run(&b, &with("time.end=0.008"));
        assert!(
            r.status.success(),
            "{mode}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        assert!(run(&a, &with("time.end=0.004")).status.success(), "{mode}");
        let r = resume(&a, Some("0.008"));
        assert!(
            r.status.success(),
            "{mode}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        let monitors = |d: &Path| fs::read_to_string(d.join("monitors.csv")).unwrap();
        assert_eq!(monitors(&a), monitors(&b), "{mode}: the monitors differ");
        assert!(
            last_fields(&a) == last_fields(&b),
            "{mode}: the final fields differ"
        );
        if mode == "injection" {
            // The patch let parcels in: the count grew (there is no outlet).
            let table = ddpm::simulation::MonitorTable::from_csv(&monitors(&b)).unwrap();
            let k = table.column("parcels").unwrap();
            let (first, last) = (table.rows[0][k], table.rows.last().unwrap()[k]);
            assert!(last > first, "{mode}: {first} → {last} parcels");
        }
    }
}
