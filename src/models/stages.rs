//! The wall time of a step's stages, named by the model that runs them, so that the
//! run's summary and `ddpm bench` print and write any model's split without knowing
//! its stages.
//!
//! A model declares its stages as [`Stage`] constants (a group such as "gas" or
//! "solids", a label for the printed split and a key for the JSON files) and times
//! them with a [`Stopwatch`]; a stage that runs beside another (on a thread the other
//! leaves idle) is marked `beside` and left out of the step's total. [`StageTimes`]
//! holds at most [`MAX_STAGES`] stages in a fixed array: a step allocates nothing.

use std::time::Instant;

/// The most stages one [`StageTimes`] holds (those of the gas and of a solids model).
pub const MAX_STAGES: usize = 16;

/// A named stage of a model's step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stage {
    /// The part of the model it belongs to ("gas", "solids"): the printed split has a
    /// line a group.
    pub group: &'static str,
    /// Its name in the printed split.
    pub label: &'static str,
    /// Its key in `summary.json` and in `ddpm bench`'s JSON line.
    pub key: &'static str,
    /// It runs beside other stages, so its time is not part of the step's.
    pub beside: bool,
}

impl Stage {
    pub const fn new(group: &'static str, label: &'static str, key: &'static str) -> Self {
        Stage {
            group,
            label,
            key,
            beside: false,
        }
    }

    /// A stage run beside others (its time overlaps theirs).
    pub const fn beside(group: &'static str, label: &'static str, key: &'static str) -> Self {
        Stage {
            group,
            label,
            key,
            beside: true,
        }
    }
}

/// The wall time (s) of each stage, in the order the stages were first timed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageTimes {
    stages: [(Stage, f64); MAX_STAGES],
    len: usize,
}

impl Default for StageTimes {
    fn default() -> Self {
        StageTimes {
            stages: [(Stage::new("", "", ""), 0.0); MAX_STAGES],
            len: 0,
        }
    }
}

impl StageTimes {
    /// Adds `seconds` to `stage` (appended the first time). Panics past
    /// [`MAX_STAGES`] distinct stages, a programming error.
    pub fn add(&mut self, stage: Stage, seconds: f64) {
        if let Some(e) = self.stages[..self.len].iter_mut().find(|e| e.0 == stage) {
            e.1 += seconds;
            return;
        }
        assert!(self.len < MAX_STAGES, "more than {MAX_STAGES} stages");
        self.stages[self.len] = (stage, seconds);
        self.len += 1;
    }

    /// Adds every stage of `other`.
    pub fn add_all(&mut self, other: &StageTimes) {
        for &(s, t) in other.iter() {
            self.add(s, t);
        }
    }

    /// The stages and their times.
    pub fn iter(&self) -> std::slice::Iter<'_, (Stage, f64)> {
        self.stages[..self.len].iter()
    }

    /// The time of the stage with key `key` (0 if it was never timed).
    pub fn get(&self, key: &str) -> f64 {
        self.iter().find(|e| e.0.key == key).map_or(0.0, |e| e.1)
    }

    /// The groups, in the order of their first stage.
    pub fn groups(&self) -> Vec<&'static str> {
        let mut out: Vec<&'static str> = Vec::new();
        for (s, _) in self.iter() {
            if !out.contains(&s.group) {
                out.push(s.group);
            }
        }
        out
    }

    /// The time of the stages of `group` that are part of the step (not beside).
    pub fn total_of(&self, group: &str) -> f64 {
        self.iter()
            .filter(|e| e.0.group == group && !e.0.beside)
            .map(|e| e.1)
            .sum()
    }

    /// `group`'s split as printed: "label t, label t, … (label t beside)", each time
    /// scaled by `scale` (to ms a step, say).
    pub fn describe(&self, group: &str, scale: f64) -> String {
        let part = |beside: bool| {
            self.iter()
                .filter(|e| e.0.group == group && e.0.beside == beside)
                .map(|e| format!("{} {:.3}", e.0.label, scale * e.1))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let (main, beside) = (part(false), part(true));
        if beside.is_empty() {
            main
        } else {
            format!("{main} ({beside} beside)")
        }
    }
}

/// Laps of wall time, each charged to a stage.
#[derive(Debug)]
pub struct Stopwatch {
    last: Instant,
}

impl Default for Stopwatch {
    fn default() -> Self {
        Self::start()
    }
}

impl Stopwatch {
    pub fn start() -> Self {
        Stopwatch {
            last: Instant::now(),
        }
    }

    /// Charges the time since the last lap to `stage` in `times`.
    pub fn lap(&mut self, times: &mut StageTimes, stage: Stage) {
        times.add(stage, self.take());
    }

    /// The time since the last lap (a lap charged to no stage, or split among several).
    pub fn take(&mut self) -> f64 {
        let now = Instant::now();
        let s = (now - self.last).as_secs_f64();
        self.last = now;
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const A: Stage = Stage::new("gas", "momentum", "gas_momentum");
    const B: Stage = Stage::new("solids", "push", "push");
    const C: Stage = Stage::beside("solids", "Θ_p", "theta_p");

    /// Times add by stage, in the order first timed; a beside stage is listed but not
    /// in its group's total; the printed split names each.
    #[test]
    fn stages_add_by_name_and_beside_is_apart() {
        let mut t = StageTimes::default();
        t.add(A, 1.0);
        t.add(B, 2.0);
        t.add(C, 4.0);
        t.add(A, 0.5);
        let mut u = StageTimes::default();
        u.add(B, 1.0);
        t.add_all(&u);
        assert_eq!(
            t.iter().map(|e| e.0.key).collect::<Vec<_>>(),
            ["gas_momentum", "push", "theta_p"]
        );
        assert_eq!(
            (
                t.get("gas_momentum"),
                t.get("push"),
                t.get("theta_p"),
                t.get("none")
            ),
            (1.5, 3.0, 4.0, 0.0)
        );
        assert_eq!(t.groups(), ["gas", "solids"]);
        assert_eq!((t.total_of("gas"), t.total_of("solids")), (1.5, 3.0));
        assert_eq!(
            t.describe("solids", 1e3),
            "push 3000.000 (Θ_p 4000.000 beside)"
        );
        assert_eq!(t.describe("gas", 1.0), "momentum 1.500");
    }
}
