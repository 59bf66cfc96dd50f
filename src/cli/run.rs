//! `ddpm run` and `ddpm resume`: a case run (or continued from its checkpoint) into its
//! output folder, with the progress on the terminal, the field outputs, checkpoints on
//! a schedule and at Ctrl-C, and the summary at the end.

use super::limits;
use super::summary::{averaged, print_summary};
use super::{BAD_INPUT, RunArgs, load, refuse};
use crate::io::writers::{FieldWriter, restore, write_checkpoint};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use serde_json::json;

use crate::io::case::{self, Case};
use crate::io::output::{prepare_folder, write_atomic};
use crate::io::vtk;
use crate::io::{checkpoint, compare};
use crate::io::{memory, setup};
use crate::models::Monitor;
use crate::simulation::verification;
use crate::simulation::{MonitorTable, Observer, Progress, Schedule, Simulation};
use std::sync::atomic::{AtomicBool, Ordering};

/// The progress bar and the periodic monitor file.
pub(crate) struct Terminal {
    bar: ProgressBar,
    /// Progress as lines where stderr is not a terminal (no bar is drawn there).
    log: Option<ProgressLog>,
    monitors_path: PathBuf,
    last_write: Instant,
    fields: FieldWriter,
}

/// Progress as lines of text on stderr, for a run whose stderr is a file (a batch job,
/// `nohup`): a line at every 5 % of the run's steps, and at least every
/// [`ProgressLog::EVERY`] in between, with the rate and the time left.
pub(crate) struct ProgressLog {
    name: String,
    started: Instant,
    /// The step this process started from (0, or where a resumed run picked up).
    first_step: u64,
    last_line: Instant,
    /// The last 5 % mark reported.
    mark: u64,
}

impl ProgressLog {
    const EVERY: std::time::Duration = std::time::Duration::from_secs(600);
    const MARKS: u64 = 20;

    fn new(name: &str, step: u64, total: u64) -> ProgressLog {
        let now = Instant::now();
        ProgressLog {
            name: name.to_string(),
            started: now,
            first_step: step,
            last_line: now,
            mark: step * Self::MARKS / total.max(1),
        }
    }

    /// The line for this step, if one is due.
    fn line(&mut self, p: &Progress) -> Option<String> {
        let mark = p.step * Self::MARKS / p.total_steps.max(1);
        if mark == self.mark && self.last_line.elapsed() < Self::EVERY {
            return None;
        }
        self.mark = mark;
        self.last_line = Instant::now();
        let elapsed = self.started.elapsed().as_secs_f64();
        let rate = (p.step - self.first_step) as f64 / elapsed.max(1e-9);
        let left = p.total_steps.saturating_sub(p.step) as f64 / rate;
        Some(format!(
            "{}: step {}/{} ({:.0} %), t = {:.4} s, {:.1} steps/s, ETA {}; monitors at {}",
            self.name,
            p.step,
            p.total_steps,
            100.0 * p.step as f64 / p.total_steps.max(1) as f64,
            p.time,
            rate,
            clock(left),
            monitor_line(p.latest_time, p.latest)
        ))
    }
}

/// Seconds as h:mm:ss (or "?" when not finite).
pub(crate) fn clock(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "?".into();
    }
    let s = seconds.round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

impl Observer for Terminal {
    fn step(&mut self, p: &Progress, model: &dyn crate::models::Model) {
        self.bar.set_position(p.step);
        if let Some(line) = self.log.as_mut().and_then(|l| l.line(p)) {
            eprintln!("{line}");
        }
        self.fields.at_step(p, model);
    }

    /// Ctrl-C ends the run after the step it is in; [`execute`] then writes the
    /// checkpoint.
    fn stop_requested(&self) -> bool {
        STOP.load(Ordering::SeqCst)
    }

    fn monitor(&mut self, p: &Progress, table: &MonitorTable) {
        self.bar.set_message(monitor_line(p.time, p.latest));
        if self.last_write.elapsed().as_secs_f64() > 5.0 {
            // A failed interim write is not fatal; the final write reports errors.
            let _ = write_atomic(&self.monitors_path, table.to_csv().as_bytes());
            self.last_write = Instant::now();
        }
    }
}

pub(crate) fn monitor_line(t: f64, m: &[Monitor]) -> String {
    let get = |n: &str| m.iter().find(|x| x.name == n).map_or(f64::NAN, |x| x.value);
    format!(
        "t = {t:.4} s  G = {:.4} Pa/m  <αv> = {:.4} m/s",
        get("mean_pressure_gradient_pa_m"),
        get("superficial_velocity_m_s")
    )
}

/// `base` if it is free (or `force` is given), else the first free `base-N`.
pub(crate) fn free_folder(base: &Path, force: bool) -> PathBuf {
    if force || !base.exists() {
        return base.to_path_buf();
    }
    let name = base
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    (2..)
        .map(|k| base.with_file_name(format!("{name}-{k}")))
        .find(|p| !p.exists())
        .expect("some name is free")
}

pub(crate) fn run(args: RunArgs) -> ExitCode {
    let arg = args
        .case
        .clone()
        .unwrap_or_else(|| case::builtin()[0].name.to_string());
    let case = match load(&arg, &args.set) {
        Ok(c) => c,
        Err(e) => return refuse(&e),
    };
    if let Err(e) = memory::check(&case) {
        eprintln!("error: {e}");
        return ExitCode::from(BAD_INPUT);
    }
    match limits::threads(args.threads) {
        Ok(n) => limits::global_pool(n),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(BAD_INPUT);
        }
    }
    // An explicit --out is used as given (refused if it exists, unless --force); the
    // default runs/<name> moves on to runs/<name>-2, -3, … rather than touch an
    // earlier run.
    let out = match &args.out {
        Some(dir) => dir.clone(),
        None => free_folder(&Path::new("runs").join(&case.name), args.force),
    };
    if let Err(code) = start_folder(&out, &case, args.force) {
        return code;
    }
    println!(
        "ddpm {}: case `{}` — {}",
        env!("CARGO_PKG_VERSION"),
        case.name,
        case.description
    );
    println!(
        "  {} × {} cells of {:.4e} × {:.4e} m, Δt = {} s to t = {} s; output in {}",
        case.grid.nx,
        case.grid.ny,
        case.grid.dx,
        case.grid.dy,
        case.dt,
        case.end,
        out.display()
    );

    on_pool(|| execute(&case, &out, None, Console::Alone))
}

/// Runs `f` on a worker of the global thread pool, so that the parallel kernels it
/// calls split their chunks among the workers directly: called from outside the pool,
/// every kernel would hand its work over to the pool and wait for it.
pub(crate) fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    rayon::scope(|_| f())
}

/// [`on_pool`] on `pool`, or on the global pool.
pub(crate) fn on_pool_of<R: Send>(
    pool: Option<&rayon::ThreadPool>,
    f: impl FnOnce() -> R + Send,
) -> R {
    match pool {
        Some(p) => p.install(f),
        None => on_pool(f),
    }
}

/// Where a run reports: alone on the terminal, or as one of a study's runs going at
/// once (its progress bar among theirs, its summary table left to the study's report).
#[derive(Clone, Copy)]
pub(crate) enum Console<'a> {
    Alone,
    Among(&'a MultiProgress),
}

impl Console<'_> {
    /// A line of text: above the progress bars when there are several.
    pub(crate) fn say(self, text: &str) {
        match self {
            Console::Among(m) if std::io::stderr().is_terminal() => {
                let _ = m.println(text);
            }
            _ => println!("{text}"),
        }
    }
}

/// Prepares a run's output folder and writes the case into it.
pub(crate) fn start_folder(out: &Path, case: &Case, force: bool) -> Result<(), ExitCode> {
    if let Err(e) = prepare_folder(out, force) {
        eprintln!("error: {e}");
        return Err(ExitCode::from(BAD_INPUT));
    }
    if let Err(e) = write_atomic(&out.join("case.toml"), case.source.as_bytes()) {
        eprintln!("error: {e}");
        return Err(ExitCode::FAILURE);
    }
    Ok(())
}

/// Set by Ctrl-C or SIGTERM: the run stops after the current step and writes a
/// checkpoint.
pub(crate) static STOP: AtomicBool = AtomicBool::new(false);
/// Set by SIGTERM (a batch scheduler's end of a job), for the exit status.
static TERMINATED: AtomicBool = AtomicBool::new(false);

/// The conventional exit status of a run stopped by a signal: 128 + its number (130
/// for Ctrl-C, 143 for SIGTERM).
pub(crate) fn stop_status() -> u8 {
    if TERMINATED.load(Ordering::SeqCst) {
        143
    } else {
        130
    }
}

/// Ctrl-C (SIGINT) and SIGTERM stop the run after the step it is in, with a checkpoint
/// ([`STOP`]); a second signal, while the first one's step and checkpoint are under way,
/// ends the process at once with its conventional status (the last good checkpoint is
/// kept: every file is written atomically).
fn stop_on_signals() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        #[cfg(unix)]
        for (signal, status) in [
            (signal_hook::consts::SIGINT, 130),
            (signal_hook::consts::SIGTERM, 143),
        ] {
            let action = move || {
                if signal == signal_hook::consts::SIGTERM {
                    TERMINATED.store(true, Ordering::SeqCst);
                }
                if STOP.swap(true, Ordering::SeqCst) {
                    signal_hook::low_level::exit(status);
                }
            };
            // SAFETY: the action only stores to atomics and calls `_exit`, both
            // async-signal-safe.
            let _ = unsafe { signal_hook::low_level::register(signal, action) };
        }
    });
}

/// What `ddpm resume` is asked.
#[derive(Debug, Clone, Default)]
pub(crate) struct ResumeArgs {
    pub dir: PathBuf,
    /// A new end time, s.
    pub until: Option<f64>,
    pub threads: Option<usize>,
    /// Go on although the folder's case changes the model the checkpoint was made with.
    pub force: bool,
}

/// The case keys a resumed run may change: its end, its step (both documented uses)
/// and its outputs.
fn may_change_on_resume(key: &str) -> bool {
    matches!(key, "time.end" | "time.dt" | "case.description") || key.starts_with("output.")
}

/// Continues a stopped or killed run from its last checkpoint. Everything is checked
/// before anything is written: the folder's case, the checkpoint, the new end (later
/// than the checkpoint; a finished run without one is refused) and that the case is the
/// one the checkpoint was made with (but for its end, step and outputs; `force` goes on
/// and the summary records the change). Only then is the new end written to the
/// folder's `case.toml`.
pub(crate) fn resume(
    args: ResumeArgs,
    console: Console,
    pool: Option<&rayon::ThreadPool>,
) -> ExitCode {
    let refused = |e: String| {
        eprintln!("error: {e}");
        ExitCode::from(BAD_INPUT)
    };
    let dir = &args.dir;
    let threads = match limits::threads(args.threads) {
        Ok(t) => t,
        Err(e) => return refused(e),
    };
    if let Some(t) = args.until
        && let Err(e) = limits::time("--until", t)
    {
        return refused(e);
    }
    let ckpt = dir.join("checkpoint.bin");
    let (header, payload) = match checkpoint::read(&ckpt) {
        Ok(c) => c,
        Err(e) => return refused(format!("cannot resume: {e}")),
    };
    let Some(at) = header["time_s"].as_f64().filter(|t| t.is_finite()) else {
        return refused(format!("{}: its header has no time", ckpt.display()));
    };
    // The new end as an override of the folder's case (Rust's shortest round-trip form,
    // which TOML reads back as the same number).
    let set: Vec<String> = args
        .until
        .map(|t| vec![format!("time.end={t:?}")])
        .unwrap_or_default();
    let case = match Case::from_file(&dir.join("case.toml"), &set) {
        Ok(c) => c,
        Err(mut e) => {
            if let Some(t) = args.until.filter(|_| e.file.starts_with("--set ")) {
                e.file = format!("--until {t:?}");
            }
            return refuse(&e);
        }
    };
    if let Some(t) = args.until
        && t <= at
    {
        return refused(format!(
            "--until {t} s is not after the checkpoint's time, {at} s: the run is there already"
        ));
    }
    let changed = match header["case_file"].as_str() {
        Some(then) => match (compare::flattened(then), compare::flattened(&case.source)) {
            (Ok(a), Ok(b)) => a
                .keys()
                .chain(b.keys())
                .filter(|k| !may_change_on_resume(k) && a.get(*k) != b.get(*k))
                .cloned()
                .collect::<std::collections::BTreeSet<String>>(),
            _ => Default::default(),
        },
        // A checkpoint of an older version, which did not record its case.
        None => Default::default(),
    };
    if !changed.is_empty() && !args.force {
        let keys: Vec<String> = changed.iter().cloned().collect();
        return refused(format!(
            "{}: the case differs from the one the checkpoint was made with in {}; a resumed \
             run may change only its end, its step and its outputs (pass --force to go on with \
             the changed case; the summary records it)",
            dir.join("case.toml").display(),
            keys.join(", ")
        ));
    }
    let changed: Vec<String> = changed.into_iter().collect();
    limits::global_pool(threads);
    let update = args.until.is_some().then(|| dir.join("case.toml"));
    on_pool_of(pool, || {
        execute_with(
            &case,
            dir,
            Some((header, payload)),
            console,
            Resumed {
                case_update: update,
                changed,
            },
        )
    })
}

/// What a resumed run does besides a fresh one: the case file to rewrite once the state
/// is restored (with a new end), and the case keys changed since the checkpoint (for the
/// summary).
#[derive(Debug, Default)]
pub(crate) struct Resumed {
    case_update: Option<PathBuf>,
    changed: Vec<String>,
}

/// Runs (or, with a checkpoint, continues) a case into its output folder.
pub(crate) fn execute(
    case: &Case,
    out: &Path,
    resume: Option<(serde_json::Value, Vec<u8>)>,
    console: Console,
) -> ExitCode {
    execute_with(case, out, resume, console, Resumed::default())
}

/// [`execute`], with what a resumed run does besides.
fn execute_with(
    case: &Case,
    out: &Path,
    resume: Option<(serde_json::Value, Vec<u8>)>,
    console: Console,
    resumed_with: Resumed,
) -> ExitCode {
    // From here on Ctrl-C and SIGTERM stop the run after its step with a checkpoint.
    stop_on_signals();
    let (model, analytic) = setup::model(case);
    let mut sim = Simulation::new(
        model,
        case.dt,
        case.end,
        Schedule::EveryTime(case.monitor_interval),
    );
    let mut fields = FieldWriter {
        out: out.to_path_buf(),
        grid: case.grid.clone(),
        interval: case.fields_interval,
        next: case.fields_interval.unwrap_or(f64::INFINITY),
        parcels_every: case.parcels_every,
        count: 0,
        fields_pvd: vtk::PvdSeries::new(out.join("fields.pvd")),
        parcels_pvd: vtk::PvdSeries::new(out.join("parcels.pvd")),
        error: None,
    };
    for sub in ["vtk", "pictures"] {
        if let Err(e) = std::fs::create_dir_all(out.join(sub)) {
            eprintln!("error: cannot create {}: {e}", out.join(sub).display());
            return ExitCode::FAILURE;
        }
    }
    let resumed = resume.is_some();
    if let Some((header, payload)) = resume {
        if let Err(e) = restore(case, &header, &payload, &mut sim) {
            eprintln!("error: {e}");
            return ExitCode::from(BAD_INPUT);
        }
        // A finished run (its summary written) is not run again: its summary stays
        // the one its steps computed. One killed after its last checkpoint but before
        // its summary takes no step and writes the summary of its monitors.
        if sim.finished() && out.join("summary.json").is_file() {
            eprintln!(
                "error: the run in {} is finished (step {}, t = {} s, the case's end); give \
                 --until a later end to take it further",
                out.display(),
                sim.step,
                sim.time
            );
            return ExitCode::from(BAD_INPUT);
        }
        // The folder's case file records the end time the run now goes to, once the
        // state it continues is known to be good.
        if let Some(path) = &resumed_with.case_update
            && let Err(e) = write_atomic(path, case.source.as_bytes())
        {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
        fields.count = header["field_outputs"].as_u64().unwrap_or(0) as usize;
        fields.next = header["next_field_s"].as_f64().unwrap_or(f64::INFINITY);
        fields.fields_pvd.restore(&header["fields_pvd"]);
        fields.parcels_pvd.restore(&header["parcels_pvd"]);
        console.say(&format!(
            "  {}: resuming at step {} (t = {:.6} s) towards t = {} s",
            case.name, sim.step, sim.time, case.end
        ));
        if let Some(old) = sim.resumed_from_dt {
            let bdf2 = case.gas.time_scheme == crate::models::gas::TimeScheme::SecondOrder;
            console.say(&format!(
                "  {}: the checkpoint was written with Δt = {old:e} s; the run goes on in \
                 steps of the case's Δt = {:e} s{}",
                case.name,
                case.dt,
                if bdf2 {
                    " (BDF2 starts again with one first-order step)"
                } else {
                    ""
                }
            ));
        }
    }
    let bar = match console {
        _ if !std::io::stderr().is_terminal() => ProgressBar::hidden(),
        Console::Alone => ProgressBar::new(sim.total_steps()),
        Console::Among(m) => m.add(ProgressBar::new(sim.total_steps())),
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix}{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} steps, ETA {eta}  {msg}",
        )
        .expect("valid template"),
    );
    if let Console::Among(_) = console {
        bar.set_prefix(format!("{} ", case.name));
    }
    bar.set_position(sim.clock_steps());
    let monitors_path = out.join("monitors.csv");
    let log = (!std::io::stderr().is_terminal())
        .then(|| ProgressLog::new(&case.name, sim.clock_steps(), sim.total_steps()));
    let mut term = Terminal {
        bar,
        log,
        monitors_path: monitors_path.clone(),
        last_write: Instant::now(),
        fields,
    };
    if !resumed && let Err(e) = term.fields.write(0.0, &sim.model) {
        eprintln!("error: cannot write the initial fields: {e}");
        return ExitCode::FAILURE;
    }
    let mut result = Ok(());
    let mut checkpointed = false;
    while !sim.finished() && !STOP.load(Ordering::SeqCst) && result.is_ok() {
        // Run to the next checkpoint (or the end), then write one.
        sim.stop_at_step = case
            .checkpoint_interval
            .map(|interval| sim.next_checkpoint_step(interval));
        result = sim.run(&mut term);
        if result.is_ok() {
            if let Err(e) = write_checkpoint(out, case, &sim, &term.fields) {
                eprintln!("error: the checkpoint: {e}");
                return ExitCode::FAILURE;
            }
            checkpointed = true;
        }
    }
    // A signal before the first step: the state to continue from is the start's.
    if !checkpointed
        && !sim.finished()
        && result.is_ok()
        && let Err(e) = write_checkpoint(out, case, &sim, &term.fields)
    {
        eprintln!("error: the checkpoint: {e}");
        return ExitCode::FAILURE;
    }
    term.bar.finish_and_clear();
    if let Err(e) = write_atomic(&monitors_path, sim.monitors.to_csv().as_bytes()) {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    if let Some(e) = &term.fields.error {
        eprintln!("error: writing the fields failed: {e}");
        return ExitCode::FAILURE;
    }
    if let Err(e) = result {
        eprintln!("error: the run stopped at {e}");
        eprintln!(
            "  monitors up to the failure are in {}; the last good checkpoint is kept",
            monitors_path.display()
        );
        return ExitCode::FAILURE;
    }
    if !sim.finished() {
        console.say(&format!(
            "\n  stopped at step {} (t = {:.6} s); checkpoint written. Continue with: ddpm resume {}",
            sim.step,
            sim.time,
            out.display()
        ));
        return ExitCode::from(stop_status());
    }

    let picture = match term.fields.keep_last_picture() {
        Ok(p) => p,
        Err(e) => {
            eprintln!(
                "error: cannot copy the last picture into {}: {e}",
                out.display()
            );
            return ExitCode::FAILURE;
        }
    };
    let checks = verification::checks(analytic, sim.model.gas(), sim.time);
    let averages = averaged(case, &sim.monitors, case.statistics_start);
    match console {
        Console::Alone => print_summary(&sim, &checks, &averages),
        Console::Among(_) => {
            for w in &averages.warnings {
                console.say(&format!("study: {}: warning: {w}", case.name));
            }
        }
    }
    let t = &sim.totals;
    let finals: serde_json::Map<String, serde_json::Value> = sim
        .latest()
        .iter()
        .map(|m| (m.name.to_string(), json!(m.value)))
        .collect();
    let mut summary = json!({
        "case": case.name,
        "description": case.description,
        "code_version": env!("CARGO_PKG_VERSION"),
        "steps": t.steps,
        "simulated_seconds": sim.time,
        "wall_seconds": t.wall_seconds,
        "ms_per_step": 1e3 * t.wall_seconds / t.steps.max(1) as f64,
        "parcel_steps_per_second": t.parcel_steps as f64 / t.wall_seconds.max(1e-300),
        // The worker threads of the run's last stretch (a resumed run may have used
        // others before).
        "threads": rayon::current_num_threads(),
        "final": finals,
        "checks": checks.iter().map(|c| json!({
            "quantity": c.quantity, "measured": c.measured, "analytic": c.analytic, "relative_error": c.relative_error()
        })).collect::<Vec<_>>(),
    });
    averages.put(&mut summary);
    summary["case_file"] = json!(case.source);
    if !resumed_with.changed.is_empty() {
        summary["changed_on_resume"] = json!(resumed_with.changed);
    }
    summary["picture"] = json!(picture);
    let text = serde_json::to_string_pretty(&summary).expect("serialisable") + "\n";
    if let Err(e) = write_atomic(&out.join("summary.json"), text.as_bytes()) {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    // The monitors with the window and means of the summary just written.
    if let Err(e) = super::plot::draw_monitors(out, &[], &out.join("monitors.png")) {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    if let Console::Among(_) = console {
        console.say(&format!(
            "study: {} finished, {} steps in {:.0} s ({:.2} ms a step on {})",
            case.name,
            t.steps,
            t.wall_seconds,
            1e3 * t.wall_seconds / t.steps.max(1) as f64,
            match rayon::current_num_threads() {
                1 => "1 thread".to_string(),
                n => format!("{n} threads"),
            }
        ));
    }
    console.say(&format!(
        "  wrote {}/{{case.toml, monitors.csv, summary.json, checkpoint.bin, fields.pvd{}{}}}; {} field outputs in vtk/ and pictures/",
        out.display(),
        if term.fields.parcels_pvd.is_empty() {
            ""
        } else {
            ", parcels.pvd"
        },
        picture.map_or(String::new(), |p| format!(", {p}")),
        term.fields.fields_pvd.len()
    ));
    ExitCode::SUCCESS
}
