//! `ddpm study`: a campaign of cases, each into its own folder, runs side by side,
//! resumed where a run stopped, and the combined report.

use super::limits;
use super::run::{
    Console, ResumeArgs, STOP, execute, on_pool_of, resume, start_folder, stop_status,
};
use super::{BAD_INPUT, load, refuse};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use indicatif::MultiProgress;

use crate::io::case::{self, Case};
use crate::io::output::write_atomic;
use crate::io::report;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Runs a campaign: each case into its own folder, then the combined report.
pub(crate) fn study(
    dir: PathBuf,
    cases: Vec<String>,
    jobs: usize,
    threads: Option<usize>,
) -> ExitCode {
    let checked = limits::count("--jobs", jobs as u64, 1, limits::max_threads() as u64)
        .and_then(|_| limits::threads(threads));
    if let Err(e) = checked {
        eprintln!("error: {e}");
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
            Ok(c) => {
                if let Err(e) = crate::io::memory::check(&c) {
                    eprintln!("error: {e}");
                    return ExitCode::from(BAD_INPUT);
                }
                loaded.push(c)
            }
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
        return ExitCode::from(stop_status());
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
pub(crate) fn finished_runs(dir: &Path, mut listed: Vec<PathBuf>) -> Vec<PathBuf> {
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
pub(crate) fn study_run(
    case: &Case,
    out: &Path,
    console: Console,
    pool: Option<&rayon::ThreadPool>,
) -> ExitCode {
    if out.join("checkpoint.bin").is_file() {
        console.say(&format!("study: resuming {}", case.name));
        let args = ResumeArgs {
            dir: out.to_path_buf(),
            ..ResumeArgs::default()
        };
        return resume(args, console, pool);
    }
    if let Err(code) = start_folder(out, case, true) {
        return code;
    }
    console.say(&format!("study: running {}", case.name));
    on_pool_of(pool, || execute(case, out, None, console))
}
