//! The `ddpm` command line.

mod bench;

pub use bench::sorted_timings;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use serde_json::json;

use crate::fields::state::{StateError, StateReader, StateWriter};
use crate::io::case::{self, Case, CaseError};
use crate::io::checkpoint;
use crate::io::output::{prepare_folder, write_atomic};
use crate::io::setup;
use crate::io::{compare, picture, report, vtk};
use crate::models::Monitor;
use crate::models::OutputField;
use crate::simulation::statistics;
use crate::simulation::verification::{self, Check};
use crate::simulation::{MonitorTable, Observer, Progress, Schedule, Simulation};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Gas–solid flow simulation: the improved dense discrete phase model and the
/// two-fluid model.
#[derive(Debug, Parser)]
#[command(name = "ddpm", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a case (a case file, or the name of a built-in case; default: the default case).
    Run(RunArgs),
    /// Validate a case file without running it.
    Check {
        /// Case file or built-in case name.
        case: String,
        /// Override a key of the case: --set time.end=0.5 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Continue a stopped or killed run from its last checkpoint.
    Resume {
        /// The run's output folder.
        dir: PathBuf,
        /// A new end time, s (default: the case's).
        #[arg(long)]
        until: Option<f64>,
    },
    /// Print the study's measures of several runs side by side.
    Report {
        /// Run output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Table format.
        #[arg(long, value_enum, default_value = "markdown")]
        format: ReportFormat,
    },
    /// Compare groups of runs on the study's measures: the runs are grouped by their
    /// case, seeds apart (replicas of one setting), and each group is tested against
    /// the first on the scatter of the run means (Student's t; on the blocking errors
    /// where no setting has two runs).
    Compare {
        /// Run output folders; the first one's group is the reference.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Table format.
        #[arg(long, value_enum, default_value = "markdown")]
        format: ReportFormat,
    },
    /// Average a finished run's monitors again and rewrite its summary.json: over the
    /// case's averaging window (bringing a summary of an older version up to date), or
    /// from another start (how the averages depend on the window). The run's cost and
    /// final values are kept; `ddpm report` then shows the new averages.
    Summarize {
        /// Run output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Start of the averaging window, s (default: the case's
        /// `output.statistics_start`, or the detected end of the transient).
        #[arg(long, value_name = "SECONDS")]
        from: Option<f64>,
    },
    /// Run a list of cases one after another into DIR/<case> (finished runs are
    /// skipped, interrupted ones resumed), then write DIR/report.md of every finished run
    /// in DIR.
    Study {
        /// Folder of the study.
        dir: PathBuf,
        /// Case files or built-in names (default: every built-in `study-a-*` case).
        cases: Vec<String>,
        /// Runs at once, each on its own worker threads. On few cores several runs side
        /// by side finish a campaign sooner than one run at a time on all of them (the
        /// kernels scale below the cores; BENCHMARKS.md); the results are the same.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Worker threads of each run (default: all cores for one job, the cores
        /// divided among the jobs for several).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Draw the monitor time series of a run (DIR/monitors.png).
    Plot {
        /// The run's output folder.
        dir: PathBuf,
        /// Monitors to draw (default: the study's measures and G, or the gas monitors).
        #[arg(long = "monitor")]
        monitors: Vec<String>,
    },
    /// Time a case: N steps after a warm-up, with the split between the stages (text and
    /// JSON).
    Bench {
        /// Case file or built-in case name (default: the default case).
        #[arg(conflicts_with = "from")]
        case: Option<String>,
        /// Start from the last checkpoint of a run's output folder (its case and its
        /// state: a developed flow rather than the initial one).
        #[arg(long, value_name = "DIR")]
        from: Option<PathBuf>,
        /// Timed steps.
        #[arg(long, default_value_t = 100)]
        steps: u64,
        /// Untimed steps first.
        #[arg(long, default_value_t = 20)]
        warmup: u64,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Override a key of the case (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Leave out the copy-bandwidth measurement (a few seconds, 2 GiB of memory).
        #[arg(long)]
        no_copy: bool,
    },
    /// List the built-in cases.
    Cases,
    /// Print a built-in case file (to start a new case from).
    Case {
        /// Built-in case name.
        name: String,
    },
}

#[derive(Debug, Default, clap::Args)]
struct RunArgs {
    /// Case file or built-in case name.
    case: Option<String>,
    /// Output folder (default: runs/<case name>, or runs/<case name>-2, -3, … if taken).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an existing output folder of an earlier run.
    #[arg(long)]
    force: bool,
    /// Override a key of the case: --set time.end=0.5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Worker threads (default: all cores); results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ReportFormat {
    Markdown,
    Csv,
}

/// Exit status of refused input (case files, arguments, output folders).
const BAD_INPUT: u8 = 2;

pub fn main() -> ExitCode {
    // Rust ignores SIGPIPE, so a table printed into a pipe that has closed (`ddpm report
    // … | head`) would end in a panic at the next line; with the default action the
    // program ends there quietly, as other command-line tools do.
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to its default, before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    match cli.command.unwrap_or(Command::Run(RunArgs::default())) {
        Command::Run(args) => run(args),
        Command::Check { case, set } => match load(&case, &set) {
            Ok(c) => {
                println!(
                    "{}: ok — case `{}`, {} × {} cells, {} steps of {} s",
                    source_name(&case),
                    c.name,
                    c.grid.nx,
                    c.grid.ny,
                    (c.end / c.dt).round(),
                    c.dt
                );
                ExitCode::SUCCESS
            }
            Err(e) => refuse(&e),
        },
        Command::Resume { dir, until } => resume(dir, until, Console::Alone, None),
        Command::Report { dirs, format } => match report::load(&dirs) {
            Ok(rows) => {
                print!(
                    "{}",
                    if format == ReportFormat::Csv {
                        report::csv(&rows)
                    } else {
                        report::markdown(&rows)
                    }
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(BAD_INPUT)
            }
        },
        Command::Compare { dirs, format } => match compare::compare(&dirs) {
            Ok(c) => {
                print!(
                    "{}",
                    if format == ReportFormat::Csv {
                        c.csv()
                    } else {
                        c.markdown()
                    }
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(BAD_INPUT)
            }
        },
        Command::Summarize { dirs, from } => summarize(&dirs, from),
        Command::Study {
            dir,
            cases,
            jobs,
            threads,
        } => study(dir, cases, jobs, threads),
        Command::Plot { dir, monitors } => plot(&dir, &monitors),
        Command::Bench {
            case,
            from,
            steps,
            warmup,
            threads,
            set,
            no_copy,
        } => bench::bench(
            bench::Start::new(case, from),
            steps,
            warmup,
            threads,
            &set,
            !no_copy,
        ),
        Command::Cases => {
            for b in case::builtin() {
                println!("{:<38} {}", b.name, b.summary);
            }
            ExitCode::SUCCESS
        }
        Command::Case { name } => match case::find_builtin(&name) {
            Some(b) => {
                print!("{}", b.text);
                ExitCode::SUCCESS
            }
            None => {
                eprintln!("error: no built-in case `{name}`; `ddpm cases` lists them");
                ExitCode::from(BAD_INPUT)
            }
        },
    }
}

fn refuse(e: &CaseError) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(BAD_INPUT)
}

fn source_name(arg: &str) -> String {
    if Path::new(arg).exists() || case::find_builtin(arg).is_none() {
        arg.to_string()
    } else {
        format!("built-in case {arg}")
    }
}

/// Reads a case from a file, or a built-in case by name.
fn load(arg: &str, set: &[String]) -> Result<Case, CaseError> {
    let path = Path::new(arg);
    if path.exists() {
        return Case::from_file(path, set);
    }
    match case::find_builtin(arg) {
        Some(b) => Case::from_str(b.text, &format!("{}.toml (built-in)", b.name), set),
        None => Err(CaseError {
            file: arg.to_string(),
            line: None,
            column: None,
            key: None,
            message:
                "no such case file, and no built-in case of that name (`ddpm cases` lists them)"
                    .into(),
        }),
    }
}

/// The progress bar and the periodic monitor file.
struct Terminal {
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
struct ProgressLog {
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
fn clock(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "?".into();
    }
    let s = seconds.round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// Writes VTK fields, parcels and PNG pictures on a schedule of simulated time.
struct FieldWriter {
    out: PathBuf,
    grid: crate::grid::Grid,
    interval: Option<f64>,
    next: f64,
    parcels_every: usize,
    count: usize,
    fields_pvd: vtk::PvdSeries,
    parcels_pvd: vtk::PvdSeries,
    error: Option<String>,
}

impl FieldWriter {
    fn write(&mut self, time: f64, model: &dyn crate::models::Model) -> std::io::Result<()> {
        self.count += 1;
        let n = self.count;
        let fields = model.output_fields();
        let vti = format!("vtk/fields_{n:06}.vti");
        vtk::write_vti(&self.out.join(&vti), &self.grid, &fields, time)?;
        self.fields_pvd.add(time, &vti)?;
        if let (Some(p), true) = (model.parcels(), self.parcels_every > 0) {
            let vtp = format!("vtk/parcels_{n:06}.vtp");
            vtk::write_vtp(&self.out.join(&vtp), p, self.parcels_every, time)?;
            self.parcels_pvd.add(time, &vtp)?;
        }
        // The picture: α_s where there are solids, else the gas speed.
        let alpha = fields.iter().find_map(|f| match f {
            OutputField::Scalar("alpha_s", v) => Some(("alpha_s", v.clone())),
            _ => None,
        });
        let speed = || {
            fields.iter().find_map(|f| match f {
                OutputField::Vector("gas_velocity_m_s", v) => {
                    Some(("gas_speed", v.iter().map(|a| a[0].hypot(a[1])).collect()))
                }
                _ => None,
            })
        };
        if let Some((name, values)) = alpha.or_else(speed) {
            let png = self.out.join(format!("pictures/{name}_{n:06}.png"));
            picture::write_png(&png, &self.grid, &values, name, time)?;
        }
        Ok(())
    }

    /// Copies the latest picture in `pictures/` (by its zero-padded number: that of the
    /// end time, once a run has finished, also for a run resumed at its end time, which
    /// writes none) into the run folder itself as `{field}_final.png`, beside
    /// `summary.json`: the snapshot that is kept when the bulky outputs are not (a run
    /// extended with `ddpm resume --until` replaces it). Returns the copy's file name.
    fn keep_last_picture(&self) -> std::io::Result<Option<String>> {
        let dir = self.out.join("pictures");
        let file = std::fs::read_dir(&dir)?
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter(|f| f.ends_with(".png"))
            .max_by(|a, b| a.rsplit('_').next().cmp(&b.rsplit('_').next()));
        let Some(file) = file else {
            return Ok(None);
        };
        let field = file.rsplit_once('_').map_or(file.as_str(), |(f, _)| f);
        let kept = format!("{field}_final.png");
        let bytes = std::fs::read(dir.join(&file))?;
        write_atomic(&self.out.join(&kept), &bytes)?;
        Ok(Some(kept))
    }
}

impl Observer for Terminal {
    fn step(&mut self, p: &Progress, model: &dyn crate::models::Model) {
        self.bar.set_position(p.step);
        if let Some(line) = self.log.as_mut().and_then(|l| l.line(p)) {
            eprintln!("{line}");
        }
        let f = &mut self.fields;
        // The final state is the run's last step, which a Δt that does not divide the
        // end time puts short of it (20 s in steps of 1.5e-4 s ends at 19.99995 s).
        let due =
            f.interval.is_some_and(|dt| p.time >= f.next - 1e-9 * dt) || p.step >= p.total_steps;
        if due && f.error.is_none() {
            if let Err(e) = f.write(p.time, model) {
                f.error = Some(e.to_string());
            }
            if let Some(dt) = f.interval {
                while f.next <= p.time + 1e-9 * dt {
                    f.next += dt;
                }
            }
        }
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

fn monitor_line(t: f64, m: &[Monitor]) -> String {
    let get = |n: &str| m.iter().find(|x| x.name == n).map_or(f64::NAN, |x| x.value);
    format!(
        "t = {t:.4} s  G = {:.4} Pa/m  <αv> = {:.4} m/s",
        get("mean_pressure_gradient_pa_m"),
        get("superficial_velocity_m_s")
    )
}

/// `base` if it is free (or `force` is given), else the first free `base-N`.
fn free_folder(base: &Path, force: bool) -> PathBuf {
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

fn run(args: RunArgs) -> ExitCode {
    let arg = args
        .case
        .clone()
        .unwrap_or_else(|| case::builtin()[0].name.to_string());
    let case = match load(&arg, &args.set) {
        Ok(c) => c,
        Err(e) => return refuse(&e),
    };
    if let Some(n) = args.threads {
        if n == 0 {
            eprintln!("error: --threads must be at least 1");
            return ExitCode::from(BAD_INPUT);
        }
        // Only fails if a pool exists already, which it cannot here.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global();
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
fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    rayon::scope(|_| f())
}

/// [`on_pool`] on `pool`, or on the global pool.
fn on_pool_of<R: Send>(pool: Option<&rayon::ThreadPool>, f: impl FnOnce() -> R + Send) -> R {
    match pool {
        Some(p) => p.install(f),
        None => on_pool(f),
    }
}

/// Where a run reports: alone on the terminal, or as one of a study's runs going at
/// once (its progress bar among theirs, its summary table left to the study's report).
#[derive(Clone, Copy)]
enum Console<'a> {
    Alone,
    Among(&'a MultiProgress),
}

impl Console<'_> {
    /// A line of text: above the progress bars when there are several.
    fn say(self, text: &str) {
        match self {
            Console::Among(m) if std::io::stderr().is_terminal() => {
                let _ = m.println(text);
            }
            _ => println!("{text}"),
        }
    }
}

/// Prepares a run's output folder and writes the case into it.
fn start_folder(out: &Path, case: &Case, force: bool) -> Result<(), ExitCode> {
    if let Err(e) = prepare_folder(out, force) {
        eprintln!("error: {e}");
        return Err(ExitCode::from(BAD_INPUT));
    }
    if let Err(e) = write_atomic(&out.join("case.toml"), case.source.as_bytes()) {
        eprintln!(
            "error: cannot write {}: {e}",
            out.join("case.toml").display()
        );
        return Err(ExitCode::FAILURE);
    }
    Ok(())
}

/// Runs a campaign: each case into its own folder, then the combined report.
fn study(dir: PathBuf, cases: Vec<String>, jobs: usize, threads: Option<usize>) -> ExitCode {
    if jobs == 0 || threads == Some(0) {
        eprintln!("error: --jobs and --threads must be at least 1");
        return ExitCode::from(BAD_INPUT);
    }
    let cases: Vec<String> = if cases.is_empty() {
        case::builtin()
            .iter()
            .filter(|b| b.name.starts_with("study-a-"))
            .map(|b| b.name.to_string())
            .collect()
    } else {
        cases
    };
    let mut loaded = Vec::new();
    for arg in &cases {
        match load(arg, &[]) {
            Ok(c) => loaded.push(c),
            Err(e) => return refuse(&e),
        }
    }
    let mut dirs = Vec::new();
    let mut pending = Vec::new();
    for case in &loaded {
        let out = dir.join(&case.name);
        dirs.push(out.clone());
        if out.join("summary.json").is_file() {
            println!("study: {} is finished, skipped", case.name);
        } else {
            pending.push((case, out));
        }
    }
    let threads = threads.or_else(|| {
        (jobs > 1).then(|| {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            (cores / jobs).max(1)
        })
    });
    let multi = MultiProgress::new();
    let console = if jobs > 1 {
        Console::Among(&multi)
    } else {
        Console::Alone
    };
    // Each worker takes the next pending run until none is left or one has failed.
    let next = AtomicUsize::new(0);
    let failed: Mutex<Option<ExitCode>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(pending.len()) {
            scope.spawn(|| {
                let pool =
                    match threads.map(|n| rayon::ThreadPoolBuilder::new().num_threads(n).build()) {
                        Some(Ok(p)) => Some(p),
                        Some(Err(e)) => {
                            eprintln!("error: cannot start the worker threads: {e}");
                            *failed.lock().unwrap() = Some(ExitCode::FAILURE);
                            return;
                        }
                        None => None,
                    };
                loop {
                    if failed.lock().unwrap().is_some() || STOP.load(Ordering::SeqCst) {
                        return;
                    }
                    let Some((case, out)) = pending.get(next.fetch_add(1, Ordering::SeqCst)) else {
                        return;
                    };
                    let code = study_run(case, out, console, pool.as_ref());
                    if code != ExitCode::SUCCESS {
                        eprintln!(
                            "study: {} did not finish; `ddpm study` again continues it",
                            case.name
                        );
                        failed.lock().unwrap().get_or_insert(code);
                    }
                }
            });
        }
    });
    if let Some(code) = failed.into_inner().unwrap() {
        return code;
    }
    if STOP.load(Ordering::SeqCst) {
        return ExitCode::from(130);
    }
    let dirs = finished_runs(&dir, dirs);
    match report::load(&dirs) {
        Ok(rows) => {
            let notes = if dir.join("README.md").is_file() {
                " How the runs were made and what they show: README.md."
            } else {
                ""
            };
            let text = format!(
                "# Study report\n\nEvery finished run in this folder (written by `ddpm study`).{notes}\n\n{}",
                report::markdown(&rows)
            );
            if let Err(e) = write_atomic(&dir.join("report.md"), text.as_bytes()) {
                eprintln!("error: cannot write the report: {e}");
                return ExitCode::FAILURE;
            }
            print!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The runs the report of a study covers: those of this call (all finished) and every
/// other folder in `dir` with a `summary.json`, from an earlier call, so that a
/// campaign run in parts gets one table; sorted by name.
fn finished_runs(dir: &Path, mut listed: Vec<PathBuf>) -> Vec<PathBuf> {
    if let Ok(entries) = std::fs::read_dir(dir) {
        listed.extend(
            entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.join("summary.json").is_file()),
        );
    }
    listed.sort();
    listed.dedup();
    listed
}

/// One run of a study: continued from its checkpoint, or started in its folder.
fn study_run(
    case: &Case,
    out: &Path,
    console: Console,
    pool: Option<&rayon::ThreadPool>,
) -> ExitCode {
    if out.join("checkpoint.bin").is_file() {
        console.say(&format!("study: resuming {}", case.name));
        return resume(out.to_path_buf(), None, console, pool);
    }
    if let Err(code) = start_folder(out, case, true) {
        return code;
    }
    console.say(&format!("study: running {}", case.name));
    on_pool_of(pool, || execute(case, out, None, console))
}

/// Draws monitors.csv of a run folder into monitors.png.
fn plot(dir: &Path, wanted: &[String]) -> ExitCode {
    let path = dir.join("monitors.csv");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {}: {e}", path.display());
            return ExitCode::from(BAD_INPUT);
        }
    };
    let table = crate::simulation::MonitorTable::from_csv(&text);
    let (header, rows) = (&table.header, &table.rows);
    let default: &[&str] = if table.column("solids_flux_kg_m2s").is_some() {
        &[
            "solids_flux_kg_m2s",
            "alpha_std",
            "theta_mass_avg_m2_s2",
            "mean_pressure_gradient_pa_m",
        ]
    } else {
        &[
            "mean_pressure_gradient_pa_m",
            "superficial_velocity_m_s",
            "gas_kinetic_energy_j_m",
            "continuity_residual_1_s",
        ]
    };
    let names: Vec<&str> = if wanted.is_empty() {
        default.to_vec()
    } else {
        wanted.iter().map(String::as_str).collect()
    };
    let mut series = Vec::new();
    for n in &names {
        let Some(k) = table.column(n) else {
            eprintln!(
                "error: {} has no monitor `{n}`; it has: {}",
                path.display(),
                header[2..].join(", ")
            );
            return ExitCode::from(BAD_INPUT);
        };
        series.push((
            *n,
            rows.iter()
                .map(|r| r.get(k).copied().unwrap_or(f64::NAN))
                .collect::<Vec<f64>>(),
        ));
    }
    let time: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let out = dir.join("monitors.png");
    match picture::write_time_series(&out, &time, &series) {
        Ok(()) => {
            println!("wrote {}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: cannot write {}: {e}", out.display());
            ExitCode::FAILURE
        }
    }
}

/// Set by Ctrl-C: the run stops after the current step and writes a checkpoint.
static STOP: AtomicBool = AtomicBool::new(false);

/// Continues a stopped or killed run from its last checkpoint.
fn resume(
    dir: PathBuf,
    until: Option<f64>,
    console: Console,
    pool: Option<&rayon::ThreadPool>,
) -> ExitCode {
    let set: Vec<String> = until
        .map(|t| vec![format!("time.end={t}")])
        .unwrap_or_default();
    let case = match Case::from_file(&dir.join("case.toml"), &set) {
        Ok(c) => c,
        Err(e) => return refuse(&e),
    };
    let ckpt = dir.join("checkpoint.bin");
    // The folder's case file records the end time the run now goes to.
    if until.is_some()
        && let Err(e) = write_atomic(&dir.join("case.toml"), case.source.as_bytes())
    {
        eprintln!(
            "error: cannot update {}: {e}",
            dir.join("case.toml").display()
        );
        return ExitCode::FAILURE;
    }
    match checkpoint::read(&ckpt) {
        Ok(c) => on_pool_of(pool, || execute(&case, &dir, Some(c), console)),
        Err(e) => {
            eprintln!("error: cannot resume from {}: {e}", ckpt.display());
            ExitCode::from(BAD_INPUT)
        }
    }
}

/// Puts a checkpoint's state into `sim`, after checking that it is of this case and
/// grid and that the payload holds exactly the state.
fn restore<M: crate::models::Model>(
    case: &Case,
    header: &serde_json::Value,
    payload: &[u8],
    sim: &mut Simulation<M>,
) -> Result<(), String> {
    let cells = json!([case.grid.nx, case.grid.ny]);
    if header["case"] != json!(case.name) || header["cells"] != cells {
        return Err(format!(
            "the checkpoint is of case {} on {} cells, not of this case",
            header["case"], header["cells"]
        ));
    }
    let mut r = StateReader::new(payload);
    sim.load_state(&mut r)
        .and_then(|_| {
            if r.finished() {
                Ok(())
            } else {
                Err(StateError("it has data left over".into()))
            }
        })
        .map_err(|e| e.to_string())
}

/// Writes a checkpoint of the simulation and the field series.
fn write_checkpoint<M: crate::models::Model>(
    out: &Path,
    case: &Case,
    sim: &Simulation<M>,
    f: &FieldWriter,
) -> std::io::Result<()> {
    let mut w = StateWriter::default();
    sim.save_state(&mut w);
    let header = json!({
        "case": case.name,
        "cells": [case.grid.nx, case.grid.ny],
        "step": sim.step,
        "time_s": sim.time,
        "code_version": env!("CARGO_PKG_VERSION"),
        "field_outputs": f.count,
        "next_field_s": f.next,
        "fields_pvd": f.fields_pvd.entries(),
        "parcels_pvd": f.parcels_pvd.entries(),
    });
    checkpoint::write(&out.join("checkpoint.bin"), &header, &w.buf)
}

/// Runs (or, with a checkpoint, continues) a case into its output folder.
fn execute(
    case: &Case,
    out: &Path,
    resume: Option<(serde_json::Value, Vec<u8>)>,
    console: Console,
) -> ExitCode {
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
    // Ctrl-C stops the run cleanly after the current step (a second one kills it).
    let _ = ctrlc::set_handler(|| {
        if STOP.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    let mut result = Ok(());
    while !sim.finished() && !STOP.load(Ordering::SeqCst) && result.is_ok() {
        // Run to the next checkpoint (or the end), then write one.
        sim.stop_at_step = case
            .checkpoint_interval
            .map(|interval| sim.next_checkpoint_step(interval));
        result = sim.run(&mut term);
        if result.is_ok()
            && let Err(e) = write_checkpoint(out, case, &sim, &term.fields)
        {
            eprintln!("error: cannot write the checkpoint: {e}");
            return ExitCode::FAILURE;
        }
    }
    term.bar.finish_and_clear();
    if let Err(e) = write_atomic(&monitors_path, sim.monitors.to_csv().as_bytes()) {
        eprintln!("error: cannot write {}: {e}", monitors_path.display());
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
        return ExitCode::from(130);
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
    summary["picture"] = json!(picture);
    let text = serde_json::to_string_pretty(&summary).expect("serialisable") + "\n";
    if let Err(e) = write_atomic(&out.join("summary.json"), text.as_bytes()) {
        eprintln!("error: cannot write summary.json: {e}");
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

/// Time averages of every monitor column, from the statistics start (or the detected
/// end of the transient of the solids flux, or of the first monitor).
fn time_averages(table: &MonitorTable, start: Option<f64>) -> Vec<(String, statistics::Average)> {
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
fn summarize(dirs: &[PathBuf], from: Option<f64>) -> ExitCode {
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
            eprintln!("error: cannot write {}: {e}", path.display());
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
struct Summarized {
    dir: PathBuf,
    summary: serde_json::Value,
    /// Each monitor's last value, in the order of `av.stats`.
    finals: Vec<(String, f64)>,
    av: Averaged,
}

/// A run folder's summary with its monitors averaged again from `from` (the case's
/// window when `None`), and the monitors' final values.
fn summarized(dir: &Path, from: Option<f64>) -> Result<Summarized, String> {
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
    let table = MonitorTable::from_csv(&read("monitors.csv")?);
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
struct Averaged {
    /// The time average of every monitor column.
    stats: Vec<(String, statistics::Average)>,
    /// The growth of each cumulative monitor in the window.
    growths: Vec<(String, statistics::Growth)>,
    /// The limiters that acted on a large share of the domain in the window.
    warnings: Vec<String>,
}

/// The averages of a run's monitor table from `start` (the detected end of the
/// transient when `None`) to its end.
fn averaged(case: &Case, table: &MonitorTable, start: Option<f64>) -> Averaged {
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
    fn put(&self, summary: &mut serde_json::Value) {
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
fn window_counts(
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

fn print_summary<M: crate::models::Model>(sim: &Simulation<M>, checks: &[Check], av: &Averaged) {
    let t = &sim.totals;
    let per = |x: f64| 1e3 * x / t.steps.max(1) as f64;
    println!(
        "\n  {} steps to t = {:.6} s in {:.2} s of wall time ({:.3} ms/step: momentum {:.3} + {:.3} solve, pressure {:.3} + {:.3} solve, correction {:.3})",
        t.steps,
        sim.time,
        t.wall_seconds,
        per(t.wall_seconds),
        per(t.gas.momentum_assembly),
        per(t.gas.momentum_solve),
        per(t.gas.pressure_setup),
        per(t.gas.pressure_solve),
        per(t.gas.correction)
    );
    if t.parcel_steps > 0 {
        println!(
            "  solids {:.3} ms/step: deposit {:.3}, smoothing {:.3}, KTGF {:.3}, drag {:.3}, push {:.3} (Θ_p {:.3} beside the pressure solve); {:.3e} parcel steps/s",
            per(t.solids.total()),
            per(t.solids.deposit),
            per(t.solids.smoothing),
            per(t.solids.ktgf),
            per(t.solids.drag),
            per(t.solids.push),
            per(t.solids.theta_p),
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
fn print_averages(finals: &[(&str, f64)], av: &Averaged) {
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
