//! Time averages of the monitors with an honest standard error for correlated data.
//!
//! - The start of the quasi-steady state is found by the marginal standard error rule
//!   (MSER, White 1997) on a reference series (the solids flux, or the first monitor):
//!   the truncation d ≤ n/2 that minimises Σ_{i≥d} (x_i − x̄_d)² / (n − d)². A case may
//!   give the start time instead.
//! - The standard error of the mean is found by blocking (Flyvbjerg & Petersen 1989):
//!   neighbouring samples are averaged in pairs again and again; the naive standard
//!   error of the block means grows while the blocks are shorter than the correlation
//!   time and levels off once they are longer. The estimate is the largest value over
//!   the levels that still hold at least 16 blocks.

use super::MonitorTable;

/// The mean of a series with its standard error and the averaged time range.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Average {
    pub mean: f64,
    pub stderr: f64,
    pub from_s: f64,
    pub to_s: f64,
}

/// How much a cumulative monitor ([`crate::models::CUMULATIVE_MONITORS`]) grew within
/// a window: from the first monitor row at or after its start to the last at or before
/// its end.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Growth {
    pub in_window: f64,
    /// `in_window` over the steps of the case's Δt between those two rows' times (a
    /// step taken at a reduced Δt counts as a fraction of one).
    pub per_step: f64,
    pub from_s: f64,
    pub to_s: f64,
}

/// The growth of the monitor `name` of `table` within `[from, to]`, per step of `dt`;
/// `None` where the table has no such column or the window no two rows apart in time.
pub fn growth(table: &MonitorTable, name: &str, from: f64, to: f64, dt: f64) -> Option<Growth> {
    let (t, k) = (table.column("time_s")?, table.column(name)?);
    // The rows' times are multiples of the monitor interval as the clock adds them up;
    // 1e-9 s keeps the window's own end rows in.
    let mut inside = table
        .rows
        .iter()
        .filter(|r| r.len() == table.header.len() && r[t] >= from - 1e-9 && r[t] <= to + 1e-9);
    let a = inside.next()?;
    let b = inside.next_back()?;
    let steps = ((b[t] - a[t]) / dt).round();
    (steps > 0.0).then(|| Growth {
        in_window: b[k] - a[k],
        per_step: (b[k] - a[k]) / steps,
        from_s: a[t],
        to_s: b[t],
    })
}

/// Mean and blocking standard error of a series (at least 2 samples).
pub fn mean_and_stderr(x: &[f64]) -> (f64, f64) {
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, f64::NAN);
    }
    let mut blocks: Vec<f64> = x.to_vec();
    let mut best = 0.0f64;
    while blocks.len() >= 16 {
        let m = blocks.len();
        let bm = blocks.iter().sum::<f64>() / m as f64;
        let var = blocks.iter().map(|b| (b - bm).powi(2)).sum::<f64>() / (m - 1) as f64;
        best = best.max((var / m as f64).sqrt());
        blocks = blocks
            .chunks_exact(2)
            .map(|p| 0.5 * (p[0] + p[1]))
            .collect();
    }
    if best == 0.0 && n >= 2 {
        // Too short for blocking: the naive estimate (an underestimate if correlated).
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        best = (var / n as f64).sqrt();
    }
    (mean, best)
}

/// The MSER truncation index of a series.
pub fn mser_start(x: &[f64]) -> usize {
    let n = x.len();
    if n < 4 {
        return 0;
    }
    // Suffix sums for O(n).
    let (mut s, mut s2) = (0.0, 0.0);
    let mut best = (f64::INFINITY, 0);
    let mut suffix = vec![(0.0, 0.0); n + 1];
    for i in (0..n).rev() {
        s += x[i];
        s2 += x[i] * x[i];
        suffix[i] = (s, s2);
    }
    for d in 0..=n / 2 {
        let m = (n - d) as f64;
        let (s, s2) = suffix[d];
        let ss = s2 - s * s / m;
        let score = ss.max(0.0) / (m * m);
        if score < best.0 {
            best = (score, d);
        }
    }
    best.1
}

/// Averages of every column of a monitor table from the start time (or from the
/// MSER point of the `reference` column when `start` is `None`).
pub fn averages(
    time: &[f64],
    columns: &[(&str, Vec<f64>)],
    reference: usize,
    start: Option<f64>,
) -> Vec<(String, Average)> {
    if time.is_empty() {
        return Vec::new();
    }
    let first = match start {
        Some(t0) => time.iter().position(|&t| t >= t0).unwrap_or(time.len() - 1),
        None => mser_start(&columns[reference].1),
    };
    let to = *time.last().unwrap();
    columns
        .iter()
        .map(|(name, x)| {
            let (mean, stderr) = mean_and_stderr(&x[first..]);
            (
                name.to_string(),
                Average {
                    mean,
                    stderr,
                    from_s: time[first],
                    to_s: to,
                },
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parcels::random::{Purpose, Stream};

    /// By hand: within [0.5, 3] the rows at 1, 2 and 3 s count; the counter rose
    /// 700 − 100 = 600 over 2 s, 20,000 steps of 1e-4 s, so 0.03 a step. A window with
    /// one row, or a column that is not there, gives nothing.
    #[test]
    fn growth_of_a_counter_in_a_window() {
        let table = MonitorTable::from_csv(
            "time_s,dt_s,theta_clip_count\n0,1e-4,0\n1,1e-4,100\n2,1e-4,300\n3,1e-4,700\n4,1e-4,9000\n",
        )
        .unwrap();
        let g = growth(&table, "theta_clip_count", 0.5, 3.0, 1e-4).unwrap();
        assert_eq!(
            g,
            Growth {
                in_window: 600.0,
                per_step: 0.03,
                from_s: 1.0,
                to_s: 3.0
            }
        );
        assert_eq!(growth(&table, "theta_clip_count", 3.5, 4.5, 1e-4), None);
        assert_eq!(growth(&table, "g0_cap_count", 0.0, 4.0, 1e-4), None);
    }

    /// An AR(1) series x_{i+1} = φ x_i + σ ε with known variance of its mean:
    /// var(x̄) ≈ σ²/(1−φ²) · (1+φ)/(1−φ) / N for N ≫ the correlation time.
    #[test]
    fn blocking_standard_error_of_an_ar1_series() {
        let mut rng = Stream::new(11, Purpose::Injection, 99);
        let mut normal = || {
            let (u1, u2) = (rng.uniform().max(1e-300), rng.uniform());
            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        };
        for phi in [0.0, 0.9, 0.98] {
            let n = 1 << 18;
            let mut x = Vec::with_capacity(n);
            let mut v = 0.0;
            for _ in 0..n {
                v = phi * v + normal();
                x.push(3.0 + v);
            }
            let (mean, se) = mean_and_stderr(&x);
            let exact = ((1.0 / (1.0 - phi * phi)) * (1.0 + phi) / (1.0 - phi) / n as f64).sqrt();
            // Blocking's own uncertainty at ≥ 16 blocks is about 1/√(2·16) ≈ 18 %.
            assert!(
                (se / exact - 1.0).abs() < 0.3,
                "φ = {phi}: stderr {se:.4e} vs {exact:.4e}"
            );
            assert!((mean - 3.0).abs() < 4.0 * exact, "φ = {phi}: mean {mean}");
            // The naive estimate would be too small by √((1+φ)/(1−φ)).
            if phi > 0.5 {
                let var = x.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
                assert!((var / n as f64).sqrt() < 0.5 * se);
            }
        }
    }

    #[test]
    fn mser_finds_the_end_of_a_transient() {
        // 300 samples of an exponential transient, then 700 of noise about 1.
        let mut rng = Stream::new(2, Purpose::Injection, 5);
        let x: Vec<f64> = (0..1000)
            .map(|i| 1.0 + 5.0 * (-(i as f64) / 40.0).exp() + 0.05 * (rng.uniform() - 0.5))
            .collect();
        let d = mser_start(&x);
        assert!((100..=300).contains(&d), "truncation at {d}");
    }
}
