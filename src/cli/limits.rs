//! The bounds every command holds its numeric options to, checked before anything runs
//! (exit 2 with the option named).

/// The most worker threads a command takes: a few times the processor's (more gain
/// nothing and start thousands of threads that a Ctrl-C cannot stop in time).
pub(crate) fn max_threads() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    (4 * cores).max(8)
}

/// `--threads`: at least 1, at most [`max_threads`].
pub(crate) fn threads(n: Option<usize>) -> Result<Option<usize>, String> {
    match n {
        Some(0) => Err("--threads must be at least 1".into()),
        Some(n) if n > max_threads() => Err(format!(
            "--threads {n} is more than this machine runs usefully ({} logical processors; at most {})",
            std::thread::available_parallelism().map_or(1, |n| n.get()),
            max_threads()
        )),
        other => Ok(other),
    }
}

/// Sets the global pool to `n` threads (if given), after [`threads`] checked it.
pub(crate) fn global_pool(n: Option<usize>) {
    if let Some(n) = n {
        // Only fails if a pool exists already, which it cannot before the first use.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global();
    }
}

/// The most steps `ddpm bench` times or warms up (a benchmark of more is a run).
pub const MAX_BENCH_STEPS: u64 = 10_000_000;

/// A count option (`--steps`, `--warmup`, `--jobs`) within `[min, max]`.
pub(crate) fn count(option: &str, n: u64, min: u64, max: u64) -> Result<u64, String> {
    if n < min || n > max {
        Err(format!("{option} must lie in [{min}, {max}], got {n}"))
    } else {
        Ok(n)
    }
}

/// A time option (`--until`, `--from`), s: finite and ≥ 0.
pub(crate) fn time(option: &str, t: f64) -> Result<f64, String> {
    if t.is_finite() && t >= 0.0 {
        Ok(t)
    } else {
        Err(format!(
            "{option} must be a finite time ≥ 0 in seconds, got {t}"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_refuse_what_they_must() {
        assert!(threads(Some(0)).is_err());
        assert!(threads(Some(100_000)).unwrap_err().contains("at most"));
        assert_eq!(threads(Some(1)), Ok(Some(1)));
        assert_eq!(threads(None), Ok(None));
        assert!(count("--steps", 0, 1, 5).unwrap_err().contains("--steps"));
        assert_eq!(count("--steps", 5, 1, 5), Ok(5));
        assert!(time("--until", f64::NAN).is_err());
        assert!(time("--until", f64::INFINITY).is_err());
        assert!(time("--until", -1.0).is_err());
        assert_eq!(time("--until", 2.5), Ok(2.5));
    }
}
