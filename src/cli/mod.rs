//! The `ddpm` command line.

mod bench;
mod figure;
mod limits;
mod plot;
mod run;
mod study;
mod summary;

pub use bench::sorted_timings;

use plot::plot;
use run::{Console, ResumeArgs, resume, run};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use study::study;
use summary::summarize;

use clap::{Parser, Subcommand};

use crate::io::case::{self, Case, CaseError};
use crate::io::{compare, memory, report};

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
        /// Worker threads (default: all cores); results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Go on although the folder's case.toml changes the model the checkpoint was
        /// made with (only the end, the step and the outputs may change otherwise).
        #[arg(long)]
        force: bool,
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
    /// Draw the monitor time series of a run (DIR/monitors.png): a panel a monitor
    /// with its unit, the averaging window and its mean ± standard error.
    Plot {
        /// The run's output folder.
        dir: PathBuf,
        /// Monitors to draw (default: the study's measures and G, or the gas monitors).
        #[arg(long = "monitor")]
        monitors: Vec<String>,
        /// The file to write (PNG, or SVG for `.svg`; default DIR/monitors.png).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Figures of several runs: snapshots of a field side by side, or the study's
    /// measures against a key with error bars (PNG, or SVG for `.svg`).
    Figure {
        #[command(subcommand)]
        kind: FigureKind,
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

#[derive(Debug, Subcommand)]
enum FigureKind {
    /// One field of each run at its last output (or the one nearest --time), side by
    /// side in rows and columns by two keys of the runs' cases, one colour bar for all.
    Snapshots {
        /// Run output folders (with their VTK series).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The field: alpha_s, theta_m2_s2, gas_speed, solids_speed, … (a cell array of
        /// the runs' .vti files).
        #[arg(long, default_value = "alpha_s")]
        field: String,
        /// The time of the snapshots, s (default: each run's last output).
        #[arg(long)]
        time: Option<f64>,
        /// The case key the rows differ in.
        #[arg(long, default_value = "case.model")]
        rows: String,
        /// The case key the columns differ in.
        #[arg(long, default_value = "solids.volume_fraction")]
        columns: String,
        /// The colour scale.
        #[arg(long, value_enum, default_value = "log")]
        scale: figure::ScaleArg,
        /// The file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// The study's three measures (flux, std of α_s, Θ) against a case key, with their
    /// standard errors, one series per value of another key.
    Measures {
        /// Run output folders (with their summaries).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The case key on the horizontal axis (a number).
        #[arg(long, default_value = "solids.volume_fraction")]
        against: String,
        /// The case key whose values make the series.
        #[arg(long, default_value = "case.model")]
        series: String,
        /// The file to write.
        #[arg(long)]
        out: PathBuf,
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
                if let Err(e) = memory::check(&c) {
                    eprintln!("error: {}: {e}", source_name(&case));
                    return ExitCode::from(BAD_INPUT);
                }
                println!(
                    "{}: ok — case `{}`, {} × {} cells, {} steps of {} s; {}",
                    source_name(&case),
                    c.name,
                    c.grid.nx,
                    c.grid.ny,
                    (c.end / c.dt).round(),
                    c.dt,
                    memory::describe(&c)
                );
                ExitCode::SUCCESS
            }
            Err(e) => refuse(&e),
        },
        Command::Resume {
            dir,
            until,
            threads,
            force,
        } => resume(
            ResumeArgs {
                dir,
                until,
                threads,
                force,
            },
            Console::Alone,
            None,
        ),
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
        Command::Plot { dir, monitors, out } => plot(&dir, &monitors, out.as_deref()),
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
        Command::Figure { kind } => match kind {
            FigureKind::Snapshots {
                dirs,
                field,
                time,
                rows,
                columns,
                scale,
                out,
            } => figure::snapshots(&dirs, &field, time, (&rows, &columns), scale, &out),
            FigureKind::Measures {
                dirs,
                against,
                series,
                out,
            } => figure::measures(&dirs, &against, &series, &out),
        },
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
