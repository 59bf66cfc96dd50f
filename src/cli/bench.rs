//! `ddpm bench`: timed steps of a case with the split between the stages, and the
//! machine's copy bandwidth measured in the same run, as text and JSON.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use rayon::prelude::*;
use serde_json::json;

use super::limits;
use super::run::on_pool;
use super::{BAD_INPUT, load, refuse};
use crate::io::case::{self, Case};
use crate::io::writers::restore;
use crate::io::{checkpoint, setup};
use crate::models::ddpm::PARCEL_BYTES_PER_STEP;
use crate::models::stages::StageTimes;
use crate::simulation::{Schedule, Simulation, step_awake};

/// Where the timed steps start.
pub enum Start {
    /// A case (file or built-in name; the default case if none) from its initial state.
    Case(Option<String>),
    /// A run's output folder: its case, from its last checkpoint.
    Checkpoint(PathBuf),
}

impl Start {
    pub fn new(case: Option<String>, from: Option<PathBuf>) -> Start {
        match from {
            Some(dir) => Start::Checkpoint(dir),
            None => Start::Case(case),
        }
    }
}

/// Times `steps` steps of a case after `warmup` steps; prints text and JSON.
pub fn bench(
    start: Start,
    steps: u64,
    warmup: u64,
    threads: Option<usize>,
    set: &[String],
    copy: bool,
) -> ExitCode {
    let checked = (|| {
        limits::count("--steps", steps, 1, limits::MAX_BENCH_STEPS)?;
        limits::count("--warmup", warmup, 0, limits::MAX_BENCH_STEPS)?;
        limits::threads(threads)
    })();
    let threads = match checked {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(BAD_INPUT);
        }
    };
    let (case, checkpoint) = match start {
        Start::Case(arg) => {
            let arg = arg.unwrap_or_else(|| case::builtin()[0].name.to_string());
            match load(&arg, set) {
                Ok(c) => (c, None),
                Err(e) => return refuse(&e),
            }
        }
        Start::Checkpoint(dir) => {
            let case = match Case::from_file(&dir.join("case.toml"), set) {
                Ok(c) => c,
                Err(e) => return refuse(&e),
            };
            let path = dir.join("checkpoint.bin");
            match checkpoint::read(&path) {
                Ok(c) => (case, Some((path, c))),
                Err(e) => {
                    eprintln!("error: cannot read the checkpoint: {e}");
                    return ExitCode::from(BAD_INPUT);
                }
            }
        }
    };
    if let Err(e) = crate::io::memory::check(&case) {
        eprintln!("error: {e}");
        return ExitCode::from(BAD_INPUT);
    }
    limits::global_pool(threads);
    on_pool(|| time_steps(&case, checkpoint, steps, warmup, copy))
}

type Checkpoint = (PathBuf, (serde_json::Value, Vec<u8>));

fn time_steps(
    case: &Case,
    checkpoint: Option<Checkpoint>,
    steps: u64,
    warmup: u64,
    copy: bool,
) -> ExitCode {
    let (mut model, _) = setup::model(case);
    let mut from_time = 0.0;
    if let Some((path, (header, payload))) = checkpoint {
        let mut sim = Simulation::new(
            model,
            case.dt,
            case.end,
            Schedule::EveryTime(case.monitor_interval),
        );
        if let Err(e) = restore(case, &header, &payload, &mut sim) {
            eprintln!("error: {}: {e}", path.display());
            return ExitCode::from(BAD_INPUT);
        }
        from_time = sim.time;
        model = sim.model;
    }
    for _ in 0..warmup {
        if let Err(e) = step_awake(&mut model, case.dt) {
            eprintln!("error: warm-up step failed: {e}");
            return ExitCode::FAILURE;
        }
    }
    let (mut times, mut parcel_steps) = (StageTimes::default(), 0u64);
    let mut per_step = Vec::with_capacity(steps as usize);
    for _ in 0..steps {
        let t0 = Instant::now();
        match step_awake(&mut model, case.dt) {
            Ok(r) => {
                per_step.push(t0.elapsed().as_secs_f64());
                times.add_all(&r.times);
                parcel_steps += r.parcels as u64;
            }
            Err(e) => {
                eprintln!("error: step failed: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    let total: f64 = per_step.iter().sum();
    let mut sorted = per_step.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN);
    let ms = |x: f64| 1e3 * x / steps.max(1) as f64;
    println!(
        "ddpm bench: case `{}` from t = {} s, {} steps after {} warm-up, {} threads",
        case.name,
        from_time,
        steps,
        warmup,
        rayon::current_num_threads()
    );
    println!(
        "  ms per step: median {:.3}, mean {:.3}; {:.3e} parcel steps/s",
        1e3 * median,
        ms(total),
        parcel_steps as f64 / total
    );
    for group in times.groups() {
        println!(
            "  {group}: {} ms",
            times.describe(group, 1e3 / steps.max(1) as f64)
        );
    }
    let parcels = parcel_steps as f64 / steps.max(1) as f64;
    let memory = (copy && parcels > 0.0).then(|| memory_report(parcels, &times, steps));
    if let Some(m) = &memory {
        println!(
            "  memory: copy {:.1} GB/s on 1 thread, {:.1} GB/s on {} (buffers of {:.0} MB); \
             {:.1} / {:.1} GB/s for the parcels' own {:.1} MB",
            m.dram_1,
            m.dram_n,
            rayon::current_num_threads(),
            m.dram_bytes / 1e6,
            m.cached_1,
            m.cached_n,
            m.cached_bytes / 1e6
        );
        println!(
            "  parcel passes: {} bytes a parcel step, {:.2} GB/s moved = {:.0} % of the \
             cache-resident copy rate on these threads",
            PARCEL_BYTES_PER_STEP,
            m.passes_rate,
            100.0 * m.passes_rate / m.cached_n
        );
    }
    let report = json!({
        "case": case.name, "from_time_s": from_time, "steps": steps, "warmup": warmup, "threads": rayon::current_num_threads(),
        "ms_per_step_median": 1e3 * median, "ms_per_step_mean": ms(total),
        "parcel_steps_per_second": parcel_steps as f64 / total,
        "stages_ms": stage_map(&times, false, ms),
        // Not stages of the split: they run beside others.
        "beside_ms": stage_map(&times, true, ms),
        "memory": memory.as_ref().map(|m| json!({
            "copy_gb_s_1_thread": m.dram_1, "copy_gb_s_all_threads": m.dram_n, "copy_bytes": m.dram_bytes,
            "cached_copy_gb_s_1_thread": m.cached_1, "cached_copy_gb_s_all_threads": m.cached_n,
            "cached_copy_bytes": m.cached_bytes,
            "parcel_bytes_per_step": PARCEL_BYTES_PER_STEP, "parcel_passes_gb_s": m.passes_rate,
        })),
    });
    println!("{}", serde_json::to_string(&report).expect("serialisable"));
    ExitCode::SUCCESS
}

/// Copy rates (bytes read + bytes written per second, GB/s) and what the parcel passes
/// moved.
struct Memory {
    dram_1: f64,
    dram_n: f64,
    dram_bytes: f64,
    cached_1: f64,
    cached_n: f64,
    cached_bytes: f64,
    passes_rate: f64,
}

fn memory_report(parcels: f64, times: &StageTimes, steps: u64) -> Memory {
    // Buffers well beyond any cache for main memory (the last-level cache of a server
    // can hold a few hundred MB); the parcels' own footprint (ten arrays of 8 bytes and
    // the four per-parcel values of the chunks) for the cache-resident rate.
    let dram_bytes = 2.0 * 1024.0 * 1024.0 * 1024.0;
    let cached_bytes = parcels * 14.0 * 8.0;
    let (dram_1, dram_n) = (copy_rate(dram_bytes, 3), parallel_copy_rate(dram_bytes, 3));
    let (cached_1, cached_n) = (
        copy_rate(cached_bytes, 50),
        parallel_copy_rate(cached_bytes, 50),
    );
    let pass_seconds =
        (times.get("deposit") + times.get("drag") + times.get("theta_p") + times.get("push"))
            / steps.max(1) as f64;
    Memory {
        dram_1,
        dram_n,
        dram_bytes,
        cached_1,
        cached_n,
        cached_bytes,
        passes_rate: parcels * PARCEL_BYTES_PER_STEP as f64 / pass_seconds / 1e9,
    }
}

fn buffers(bytes: f64) -> (Vec<f64>, Vec<f64>) {
    let n = (bytes / 16.0).max(1.0) as usize;
    ((0..n).map(|k| k as f64).collect(), vec![0.0; n])
}

/// Median over `reps` copies of a buffer (half of `bytes` each way) on this thread.
fn copy_rate(bytes: f64, reps: usize) -> f64 {
    let (src, mut dst) = buffers(bytes);
    median_rate(bytes, reps, || dst.copy_from_slice(&src))
}

/// The same copy split over the threads of the pool.
fn parallel_copy_rate(bytes: f64, reps: usize) -> f64 {
    let (src, mut dst) = buffers(bytes);
    let chunk = src.len().div_ceil(4 * rayon::current_num_threads()).max(1);
    median_rate(bytes, reps, || {
        dst.par_chunks_mut(chunk)
            .zip(src.par_chunks(chunk))
            .for_each(|(d, s)| d.copy_from_slice(s))
    })
}

fn median_rate(bytes: f64, reps: usize, mut copy: impl FnMut()) -> f64 {
    copy();
    let t = sorted_timings(reps, copy);
    let n = (bytes / 16.0).max(1.0).floor() * 16.0;
    n / t[t.len() / 2] / 1e9
}

/// `reps` wall times of `f`, in seconds, shortest first (for the minima, percentiles
/// and medians of the benches: a slower phase of the machine only adds time).
pub fn sorted_timings(reps: usize, mut f: impl FnMut()) -> Vec<f64> {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t
}

/// The stages of `times` (those beside others, or those of the split) by key, each
/// through `ms`.
fn stage_map(times: &StageTimes, beside: bool, ms: impl Fn(f64) -> f64) -> serde_json::Value {
    times
        .iter()
        .filter(|e| e.0.beside == beside)
        .map(|e| (e.0.key.to_string(), json!(ms(e.1))))
        .collect::<serde_json::Map<_, _>>()
        .into()
}
