//! The simulation: owns the clock, the time-step policy, the stop rule and the
//! monitor schedule, and drives a [`Model`]. It writes nothing itself: an
//! [`Observer`] (the command line's progress bar and writers) is told of every step
//! and every monitor row.

pub mod statistics;
pub mod verification;

use std::time::Instant;

use crate::fields::state::{StateError, StateReader, StateWriter};
use crate::models::stages::StageTimes;
use crate::models::{Model, ModelError, Monitor, StepReport};
use crate::platform::threads::awake;

/// When something happens during a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Schedule {
    /// Every n steps.
    EverySteps(u64),
    /// Every so many seconds of simulated time (rounded to whole steps).
    EveryTime(f64),
}

impl Schedule {
    /// The period in steps for a time step `dt` (at least 1).
    pub fn period_steps(&self, dt: f64) -> u64 {
        match *self {
            Schedule::EverySteps(n) => n.max(1),
            Schedule::EveryTime(t) => ((t / dt).round() as u64).max(1),
        }
    }
}

/// Told of the progress of a run.
pub trait Observer {
    /// After every step, with the model (for writers of fields).
    fn step(&mut self, _sim: &Progress, _model: &dyn Model) {}
    /// Asked after every step; `true` stops the run there (a clean stop, e.g. Ctrl-C).
    fn stop_requested(&self) -> bool {
        false
    }
    /// After a monitor row was added to `table`.
    fn monitor(&mut self, _sim: &Progress, _table: &MonitorTable) {}
}

/// Where a run is.
#[derive(Debug, Clone)]
pub struct Progress<'a> {
    pub step: u64,
    pub total_steps: u64,
    pub time: f64,
    pub latest: &'a [Monitor],
    /// The time of `latest` (the last monitor time), s.
    pub latest_time: f64,
}

/// A run that stopped on a failed step.
#[derive(Debug, thiserror::Error)]
#[error("step {step} (t = {time:.6} s): {source}")]
pub struct RunError {
    pub step: u64,
    pub time: f64,
    #[source]
    pub source: ModelError,
}

/// The totals of a run.
#[derive(Debug, Clone, Default)]
pub struct RunTotals {
    pub steps: u64,
    pub wall_seconds: f64,
    /// The wall time of each stage over the steps of this process (a resumed run's
    /// checkpoint does not carry them): `session_steps` steps in `session_seconds`.
    pub times: StageTimes,
    pub session_steps: u64,
    pub session_seconds: f64,
    /// Σ over steps of the parcels advanced.
    pub parcel_steps: u64,
    pub pressure_iterations: u64,
    pub momentum_iterations: u64,
}

/// A model, its clock and its monitors.
pub struct Simulation<M: Model> {
    pub model: M,
    pub time: f64,
    pub step: u64,
    pub dt: f64,
    pub end: f64,
    pub monitor_schedule: Schedule,
    pub monitors: MonitorTable,
    latest: Vec<Monitor>,
    pub totals: RunTotals,
    /// Simulated time in units of Δt / 2^MAX_HALVINGS.
    ticks: u64,
    /// The last step taken (s).
    pub last_dt: f64,
    /// The clock step (whole steps of the case's Δt) where [`Simulation::run`] stops if
    /// before the end ([`Simulation::next_checkpoint_step`]).
    pub stop_at_step: Option<u64>,
    /// The Δt a restored checkpoint was written with, when the case's is another (s).
    pub resumed_from_dt: Option<f64>,
}

/// How many times the time-step policy may halve the case's Δt.
pub const MAX_HALVINGS: u32 = 10;

impl<M: Model> Simulation<M> {
    pub fn new(model: M, dt: f64, end: f64, monitor_schedule: Schedule) -> Self {
        let latest = model.monitors();
        let mut header = vec!["time_s".to_string(), "dt_s".to_string()];
        header.extend(latest.iter().map(|m| m.name.to_string()));
        let mut sim = Simulation {
            model,
            time: 0.0,
            step: 0,
            dt,
            end,
            monitor_schedule,
            monitors: MonitorTable::new(header),
            latest,
            totals: RunTotals::default(),
            ticks: 0,
            last_dt: dt,
            stop_at_step: None,
            resumed_from_dt: None,
        };
        sim.record();
        sim
    }

    /// Number of steps from t = 0 to the end time: the nearest whole number, so the last
    /// step lands on it where Δt divides it and within half a step of it otherwise.
    pub fn total_steps(&self) -> u64 {
        (self.end / self.dt).round().max(1.0) as u64
    }

    /// The time of a clock of `ticks` (units of Δt / 2^MAX_HALVINGS), s: exact for a
    /// run whose steps were never shortened, t = n Δt.
    fn time_of(&self, ticks: u64) -> f64 {
        self.dt * (ticks >> MAX_HALVINGS) as f64
            + self.dt * (ticks & ((1 << MAX_HALVINGS) - 1)) as f64 / (1u64 << MAX_HALVINGS) as f64
    }

    /// Where the clock is, in whole steps of the case's Δt (what [`Progress::step`]
    /// counts; [`Simulation::step`] counts the steps taken, shortened ones too).
    pub fn clock_steps(&self) -> u64 {
        self.ticks >> MAX_HALVINGS
    }

    /// The clock step at which a run that writes a checkpoint every `interval` seconds
    /// writes its next one: the first whole step of Δt that ends at or after the next
    /// multiple of `interval` past the clock (a multiple met to round-off counts as met,
    /// so that t = n Δt stops at step n), always after the clock's step, at most the
    /// last step. Counted in steps, not in time, so that a Δt that does not divide the
    /// interval (0.5 s in steps of 3e-4 s) still moves on from one checkpoint to the
    /// next.
    pub fn next_checkpoint_step(&self, interval: f64) -> u64 {
        next_checkpoint_step(self.clock_steps(), self.dt, interval, self.total_steps())
    }

    /// True when the clock has reached the end time.
    pub fn finished(&self) -> bool {
        self.ticks >= self.total_steps() << MAX_HALVINGS
    }

    /// Writes the clock, the monitor rows and the model state (checkpoints).
    pub fn save_state(&self, w: &mut StateWriter) {
        w.u64s(&[
            self.step,
            self.ticks,
            self.totals.steps,
            self.totals.parcel_steps,
        ]);
        w.f64s(&[self.time, self.last_dt, self.totals.wall_seconds]);
        w.u64(self.monitors.rows.len() as u64);
        for row in &self.monitors.rows {
            w.f64s(row);
        }
        self.model.save_state(w);
    }

    /// Restores what [`Simulation::save_state`] wrote.
    pub fn load_state(&mut self, r: &mut StateReader) -> Result<(), StateError> {
        let mut u = Vec::new();
        r.u64s(&mut u)?;
        let mut f = Vec::new();
        r.f64s(&mut f, Some(3), "clock")?;
        let [step, ticks, steps, parcel_steps] =
            u.try_into().map_err(|_| StateError("clock".into()))?;
        (
            self.step,
            self.ticks,
            self.totals.steps,
            self.totals.parcel_steps,
        ) = (step, ticks, steps, parcel_steps);
        (self.time, self.last_dt, self.totals.wall_seconds) = (f[0], f[1], f[2]);
        let rows = r.u64()? as usize;
        self.monitors.rows.clear();
        for _ in 0..rows {
            let mut row = Vec::new();
            r.f64s(&mut row, Some(self.monitors.header.len()), "monitor row")?;
            self.monitors.rows.push(row);
        }
        self.model.load_state(r)?;
        // The latest monitors are those of the last row, as they were computed: the
        // restored model holds the state the next step starts from, not the fields of
        // the step that wrote the row (a resumed run that takes no step reports these).
        self.latest = self.model.monitors();
        if let Some(last) = self.monitors.rows.last()
            && last.len() == self.latest.len() + 2
        {
            for (m, &v) in self.latest.iter_mut().zip(&last[2..]) {
                m.value = v;
            }
        }
        // The ticks of a checkpoint count fractions of the Δt it was written with. If
        // the case's Δt has changed since (the step set anew before a resume), the
        // stored time is not the time of those ticks in this Δt: the clock is counted
        // again in this Δt from the stored time, snapped to the nearest tick (less than
        // Δt / 2^(MAX_HALVINGS+1) away).
        if self.time_of(self.ticks) != self.time {
            self.resumed_from_dt =
                Some(self.time / self.ticks as f64 * (1u64 << MAX_HALVINGS) as f64);
            self.ticks = (self.time / self.dt * (1u64 << MAX_HALVINGS) as f64).round() as u64;
            self.time = self.time_of(self.ticks);
        }
        Ok(())
    }

    pub fn latest(&self) -> &[Monitor] {
        &self.latest
    }

    fn record(&mut self) {
        let mut row = vec![self.time, self.last_dt];
        row.extend(self.latest.iter().map(|m| m.value));
        self.monitors.push(row);
    }

    /// Runs to the end time.
    pub fn run(&mut self, observer: &mut dyn Observer) -> Result<(), RunError> {
        let total = self.total_steps();
        let period = self.monitor_schedule.period_steps(self.dt);
        let start = Instant::now();
        let final_ticks = total << MAX_HALVINGS;
        // This call may stop early, at a checkpoint.
        let stop_steps = self.stop_at_step.map_or(total, |s| s.min(total));
        // Time is counted in units of the smallest step used (Δt / 2^k), so that it
        // stays exact: a run whose steps were never shortened has t = n Δt.
        let mut ticks: u64 = self.ticks;
        let end_ticks = stop_steps << MAX_HALVINGS;
        let mut next_monitor = (ticks / (period << MAX_HALVINGS) + 1) * (period << MAX_HALVINGS);
        while ticks < end_ticks {
            // The time-step policy: the case's Δt, halved while the model's stability
            // limit asks for it (a power of two keeps BDF2 on runs of equal steps).
            let mut halvings = 0;
            if let Some(limit) = self.model.max_dt() {
                while halvings < MAX_HALVINGS && self.dt / (1u64 << halvings) as f64 > limit {
                    halvings += 1;
                }
                if halvings > 0 {
                    self.model.note_reduced_step();
                }
            }
            let step_ticks = (1u64 << (MAX_HALVINGS - halvings)).min(end_ticks - ticks);
            let dt = self.dt * step_ticks as f64 / (1u64 << MAX_HALVINGS) as f64;
            let report = step_awake(&mut self.model, dt).map_err(|source| RunError {
                step: self.step + 1,
                time: self.time + dt,
                source,
            })?;
            self.step += 1;
            ticks += step_ticks;
            self.ticks = ticks;
            self.time = self.time_of(ticks);
            self.last_dt = dt;
            self.totals.steps += 1;
            self.totals.session_steps += 1;
            self.totals.times.add_all(&report.times);
            self.totals.parcel_steps += report.parcels as u64;
            self.totals.pressure_iterations += report.pressure_iterations as u64;
            self.totals.momentum_iterations += report.momentum_iterations as u64;
            let on_monitor = ticks >= next_monitor || ticks == final_ticks;
            if on_monitor {
                while next_monitor <= ticks {
                    next_monitor += period << MAX_HALVINGS;
                }
                self.latest = self.model.monitors();
                self.record();
            }
            let progress = Progress {
                step: self.clock_steps(),
                total_steps: total,
                time: self.time,
                latest: &self.latest,
                latest_time: self.monitors.rows.last().map_or(0.0, |r| r[0]),
            };
            observer.step(&progress, &self.model);
            if on_monitor {
                observer.monitor(&progress, &self.monitors);
            }
            if observer.stop_requested() {
                break;
            }
        }
        let elapsed = start.elapsed().as_secs_f64();
        self.totals.wall_seconds += elapsed;
        self.totals.session_seconds += elapsed;
        Ok(())
    }
}

/// [`Simulation::next_checkpoint_step`] of a clock at step `now` of `dt`, a run of
/// `total` steps.
fn next_checkpoint_step(now: u64, dt: f64, interval: f64, total: u64) -> u64 {
    // Relative to one step or one interval, far above the round-off of n Δt and k × the
    // interval, far below any step a case can ask for.
    const SLACK: f64 = 1e-9;
    let mut k = (now as f64 * dt / interval + SLACK).floor() + 1.0;
    loop {
        let s = (k * interval / dt - SLACK).ceil().max(0.0) as u64;
        if s > now {
            return s.min(total);
        }
        k += 1.0;
    }
}

/// A table of monitor rows, written as CSV with a header.
#[derive(Debug, Clone, Default)]
pub struct MonitorTable {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl MonitorTable {
    pub fn new(header: Vec<String>) -> Self {
        MonitorTable {
            header,
            rows: Vec::new(),
        }
    }

    pub fn push(&mut self, row: Vec<f64>) {
        debug_assert_eq!(row.len(), self.header.len());
        self.rows.push(row);
    }

    /// The CSV text; values in Rust's shortest round-trip form.
    pub fn to_csv(&self) -> String {
        let mut s = self.header.join(",");
        s.push('\n');
        for row in &self.rows {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:e}")).collect();
            s.push_str(&cells.join(","));
            s.push('\n');
        }
        s
    }

    /// Reads what [`MonitorTable::to_csv`] wrote, or says which line it cannot use: a
    /// header of distinct non-empty names starting with `time_s`, then rows of as many
    /// numbers (`NaN` included, as a failed run writes them).
    pub fn from_csv(text: &str) -> Result<Self, String> {
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .unwrap_or("")
            .split(',')
            .map(|h| h.trim().to_string())
            .collect();
        if header.first().map(String::as_str) != Some("time_s") {
            return Err("line 1: the header does not start with time_s".into());
        }
        if let Some(h) = header.iter().find(|h| h.is_empty()) {
            return Err(format!("line 1: an empty column name {h:?}"));
        }
        for (k, h) in header.iter().enumerate() {
            if header[..k].contains(h) {
                return Err(format!("line 1: the column {h} appears twice"));
            }
        }
        let mut rows = Vec::new();
        for (n, l) in lines.enumerate() {
            let line = n + 2;
            let row: Vec<f64> = l
                .split(',')
                .map(|v| v.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| format!("line {line}: a value that is not a number"))?;
            if row.len() != header.len() {
                return Err(format!(
                    "line {line}: {} values for {} columns",
                    row.len(),
                    header.len()
                ));
            }
            rows.push(row);
        }
        Ok(MonitorTable { header, rows })
    }

    /// [`MonitorTable::from_csv`] of the file at `path`; an error names the file (and
    /// the line).
    pub fn read(path: &std::path::Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Self::from_csv(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// The column of the monitor `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
}

/// One step of `model`, with a second thread of the pool kept awake through it
/// ([`awake`]).
pub fn step_awake<M: Model + ?Sized>(model: &mut M, dt: f64) -> Result<StepReport, ModelError> {
    awake(|| model.step(dt))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The checkpoints of a run, from step 0 to its end, by `next_checkpoint_step`.
    fn checkpoints(dt: f64, interval: f64, total: u64) -> Vec<u64> {
        let (mut now, mut out) = (0, Vec::new());
        while now < total {
            let s = next_checkpoint_step(now, dt, interval, total);
            assert!(s > now, "dt {dt}, interval {interval}: stuck at step {now}");
            out.push(s);
            now = s;
        }
        out
    }

    #[test]
    fn checkpoints_move_on_when_the_step_does_not_divide_the_interval() {
        // 0.5 s in steps of 3e-4 s: 1666.67 steps an interval. The first step at or after
        // each multiple; the time-based count stopped for ever at step 3333 (0.9999 s).
        assert_eq!(checkpoints(3e-4, 0.5, 6667), [1667, 3334, 5000, 6667]);
        // A step that divides it, with the round-off of 0.5 / 1e-4: every 5000 steps.
        assert_eq!(
            checkpoints(1e-4, 0.5, 20_000),
            [5000, 10_000, 15_000, 20_000]
        );
        // An interval shorter than the step: a checkpoint every step.
        assert_eq!(checkpoints(1e-3, 4e-4, 5), [1, 2, 3, 4, 5]);
        // The last checkpoint is the end.
        assert_eq!(checkpoints(2e-4, 0.5, 3000), [2500, 3000]);
    }

    #[test]
    fn each_checkpoint_is_the_first_step_past_a_multiple_of_the_interval() {
        for dt in [1e-4, 2e-4, 3e-4, 7e-5, 2.5e-5, 1.0f64 / 3.0 * 1e-3] {
            for interval in [0.5, 0.1, 0.03, 0.0123] {
                let total = (2.0 / dt).round() as u64;
                let cps = checkpoints(dt, interval, total);
                for (n, &s) in cps.iter().enumerate().take(cps.len() - 1) {
                    // The k-th multiple's step: its time reaches k × interval (to
                    // round-off), the step before does not.
                    let k = (n + 1) as f64;
                    let tol = 1e-9 * dt;
                    assert!(s as f64 * dt >= k * interval - tol, "{dt} {interval} {s}");
                    assert!(
                        ((s - 1) as f64) * dt < k * interval - tol,
                        "{dt} {interval} {s}"
                    );
                }
            }
        }
    }

    #[test]
    fn csv_round_trips_values_exactly() {
        let mut t = MonitorTable::new(vec!["time_s".into(), "x".into()]);
        t.push(vec![0.1, 1.0 / 3.0]);
        let text = t.to_csv();
        let line = text.lines().nth(1).unwrap();
        let vals: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(vals, vec![0.1, 1.0 / 3.0]);
    }
}
