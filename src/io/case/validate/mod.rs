//! Validation of a parsed case file into a [`Case`], section by section; a refusal
//! names the dotted key ([`Invalid`]), which the caller turns into the file and line.

use crate::boundary::{Boundaries, Boundary, Side};
use crate::grid::Grid;
use crate::models::gas::{GasSettings, MeanPressureGradient};

use super::*;
mod ktgf;
mod solids;
use ktgf::validate_ktgf;
use solids::validate_solids;

/// A validation failure: the dotted key and the message.
pub(super) type Invalid = (String, String);

pub(super) fn bad<T>(key: &str, msg: String) -> Result<T, Invalid> {
    Err((key.to_string(), msg))
}

/// `v` is a finite positive number (of `unit`).
pub(super) fn positive(key: &str, v: f64, unit: &str) -> Result<(), Invalid> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        bad(key, format!("must be a positive number of {unit}, got {v}"))
    }
}

/// `v` is finite.
pub(super) fn finite(key: &str, v: f64) -> Result<(), Invalid> {
    if v.is_finite() {
        Ok(())
    } else {
        bad(key, format!("must be finite, got {v}"))
    }
}

pub(super) fn validate(raw: CaseFile, text: &str) -> Result<Case, Invalid> {
    if raw.case.name.trim().is_empty() {
        return bad("case.name", "must not be empty".into());
    }
    if raw.case.name.starts_with('.') {
        return bad(
            "case.name",
            format!(
                "`{}` is not a plain file name (it names the output folder): it may not start with '.'",
                raw.case.name
            ),
        );
    }
    if !raw
        .case
        .name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
    {
        return bad(
            "case.name",
            format!(
                "`{}` may hold only letters, digits, '-', '_' and '.' (it names the output folder)",
                raw.case.name
            ),
        );
    }

    let grid = grid(&raw.grid)?;

    let mut boundaries = boundaries(&raw.boundaries, &grid)?;

    finite("physics.gravity", raw.physics.gravity[0])?;
    finite("physics.gravity", raw.physics.gravity[1])?;
    let g = &raw.gas;
    let mean = gas(g, &boundaries)?;

    let (t, s) = (&raw.time, &raw.solver);
    run_control(&raw, &boundaries)?;

    let solids = match (raw.case.model, &raw.solids) {
        (ModelKind::Gas, Some(_)) => {
            return bad(
                "solids",
                "the gas model has no solids; use model = \"ddpm\"".into(),
            );
        }
        (ModelKind::Gas, None) => {
            if let Some(k) = raw.boundaries.patch.iter().position(|p| p.solids.is_some()) {
                return bad(
                    &format!("boundaries.patch[{k}].solids"),
                    "the gas model has no solids to let in; use model = \"ddpm\"".into(),
                );
            }
            None
        }
        (ModelKind::Ddpm, None) => {
            return bad(
                "case.model",
                "the ddpm model needs a [solids] section".into(),
            );
        }
        (ModelKind::Ddpm, Some(sp)) => Some(validate_solids(
            sp,
            &raw.boundaries.patch,
            &grid,
            &mut boundaries,
        )?),
    };

    let ktgf = match (&raw.ktgf, &solids) {
        (None, _) => None,
        (Some(_), None) => {
            return bad(
                "ktgf",
                "the KTGF acts on solids; it needs model = \"ddpm\" and [solids]".into(),
            );
        }
        (Some(k), Some(s)) => Some(validate_ktgf(k, s, &grid)?),
    };

    let gas = GasSettings {
        density: g.density,
        viscosity: g.viscosity,
        gravity: raw.physics.gravity,
        convection: g.convection,
        time_scheme: t.scheme,
        mean_pressure_gradient: mean,
        momentum_tolerance: s.momentum_tolerance,
        pressure_tolerance: s.pressure_tolerance,
        max_iterations: s.max_iterations as usize,
    };
    Ok(Case {
        name: raw.case.name,
        description: raw.case.description,
        model: raw.case.model,
        seed: raw.case.seed,
        grid,
        boundaries,
        gas,
        initial: raw.initial,
        dt: t.dt,
        end: t.end,
        monitor_interval: raw.output.monitor_interval,
        statistics_start: raw.output.statistics_start,
        fields_interval: raw.output.fields_interval,
        parcels_every: raw.output.parcels_every.max(0) as usize,
        checkpoint_interval: raw.output.checkpoint_interval,
        ktgf,
        solids,
        source: text.to_string(),
    })
}

/// `[grid]`: the domain and its cells, by count or by cell size.
fn grid(gs: &GridSpec) -> Result<Grid, Invalid> {
    positive("grid.lx", gs.lx, "metres")?;
    positive("grid.ly", gs.ly, "metres")?;
    let count = |key: &str, n: Option<i64>, length: f64| -> Result<usize, Invalid> {
        match (n, gs.cell_size) {
            (Some(_), Some(_)) => bad(
                key,
                "give either grid.nx and grid.ny or grid.cell_size, not both".into(),
            ),
            (Some(n), None) => {
                if n < 2 {
                    bad(key, format!("must be at least 2 cells, got {n}"))
                } else if n > 100_000 {
                    bad(
                        key,
                        format!("{n} cells is more than this 2D grid supports (100000)"),
                    )
                } else {
                    Ok(n as usize)
                }
            }
            (None, Some(h)) => {
                positive("grid.cell_size", h, "metres")?;
                let cells = length / h;
                let n = cells.round();
                if (cells - n).abs() > 1e-6 * cells.max(1.0) {
                    bad(
                        "grid.cell_size",
                        format!(
                            "a domain of {length} m is not a whole number of {h} m cells ({cells:.4}); adjust the domain or give nx and ny"
                        ),
                    )
                } else if n < 2.0 {
                    bad(
                        "grid.cell_size",
                        format!("{h} m cells give fewer than 2 cells across {length} m"),
                    )
                } else {
                    Ok(n as usize)
                }
            }
            (None, None) => bad(key, "is missing (or give grid.cell_size)".into()),
        }
    };
    let nx = count("grid.nx", gs.nx, gs.lx)?;
    let ny = count("grid.ny", gs.ny, gs.ly)?;
    Ok(Grid::new(nx, ny, gs.lx, gs.ly))
}

/// `[boundaries]`: each side's kind and values, the pairing of periodic sides, and an
/// outlet wherever the gas enters.
fn boundaries(b: &BoundarySpecs, grid: &Grid) -> Result<Boundaries, Invalid> {
    let mut sides = [Boundary::Periodic; 4];
    for (k, (side, spec)) in [
        (Side::Left, &b.left),
        (Side::Right, &b.right),
        (Side::Bottom, &b.bottom),
        (Side::Top, &b.top),
    ]
    .into_iter()
    .enumerate()
    {
        let key = |sub: &str| format!("boundaries.{}{}", side.name(), sub);
        sides[k] = condition(&key, spec.kind, spec.velocity, spec.pressure)?;
    }
    let boundaries = Boundaries {
        left: sides[0],
        right: sides[1],
        bottom: sides[2],
        top: sides[3],
        ..Boundaries::periodic()
    };
    if let Err(side) = boundaries.check_pairing() {
        let other = match side {
            Side::Left => "right",
            Side::Right => "left",
            Side::Bottom => "top",
            Side::Top => "bottom",
        };
        return bad(
            &format!("boundaries.{}", side.name()),
            format!("must be periodic because boundaries.{other} is"),
        );
    }
    let boundaries = patches(b, grid, boundaries)?;
    if boundaries.has_inlet() && !boundaries.fixes_pressure() {
        return bad(
            "boundaries",
            "a velocity inlet needs a pressure outlet for the gas to leave by".into(),
        );
    }
    Ok(boundaries)
}

/// `[[boundaries.patch]]`: each patch on a non-periodic side, inside it, overlapping no
/// other patch of that side, with a gas condition that is no periodic one (the side's
/// own where the patch names none). Its solids inflow is checked with `[solids]`.
fn patches(b: &BoundarySpecs, grid: &Grid, mut bc: Boundaries) -> Result<Boundaries, Invalid> {
    if b.patch.len() > crate::boundary::MAX_PATCHES {
        return bad(
            "boundaries.patch",
            format!(
                "{} patches are more than a case may have ({})",
                b.patch.len(),
                crate::boundary::MAX_PATCHES
            ),
        );
    }
    for (k, p) in b.patch.iter().enumerate() {
        let key = |sub: &str| format!("boundaries.patch[{k}]{sub}");
        let side = side_of(p.side);
        if bc.side(side).is_periodic() {
            return bad(
                &key(".side"),
                format!("the side {} is periodic: it has no patches", side.name()),
            );
        }
        let length = side_length(grid, side);
        if !(p.start >= 0.0 && p.end <= length && p.start < p.end) {
            return bad(
                &key(".start"),
                format!(
                    "the patch [{}, {}] m must lie inside the {} side, [0, {length}] m, with start < end",
                    p.start,
                    p.end,
                    side.name()
                ),
            );
        }
        if let Some(other) = bc
            .patches()
            .position(|q| q.side == side && p.start < q.end && q.start < p.end)
        {
            return bad(
                &key(".start"),
                format!(
                    "the patch overlaps boundaries.patch[{other}] on the {} side",
                    side.name()
                ),
            );
        }
        let gas = match p.kind {
            Some(BoundaryKind::Periodic) => {
                return bad(&key(".type"), "a patch cannot be periodic".into());
            }
            Some(kind) => condition(&key, kind, p.velocity, p.pressure)?,
            None => {
                if p.velocity.is_some() || p.pressure.is_some() {
                    return bad(
                        &key(".type"),
                        "a patch with a velocity or a pressure needs its `type`".into(),
                    );
                }
                *bc.side(side)
            }
        };
        bc = bc.with_patch(crate::boundary::Patch {
            side,
            start: p.start,
            end: p.end,
            gas,
            solids: None,
        });
    }
    Ok(bc)
}

/// The side a case names.
pub(super) fn side_of(name: SideName) -> Side {
    match name {
        SideName::Left => Side::Left,
        SideName::Right => Side::Right,
        SideName::Bottom => Side::Bottom,
        SideName::Top => Side::Top,
    }
}

/// The length of `side`, m.
pub(super) fn side_length(grid: &Grid, side: Side) -> f64 {
    if matches!(side, Side::Left | Side::Right) {
        grid.ly()
    } else {
        grid.lx()
    }
}

/// The condition of a side or patch of kind `kind` with its values; `key` names the
/// side's or patch's keys.
fn condition(
    key: &dyn Fn(&str) -> String,
    kind: BoundaryKind,
    velocity: Option<[f64; 2]>,
    pressure: Option<f64>,
) -> Result<Boundary, Invalid> {
    let kind_name = match kind {
        BoundaryKind::Periodic => "periodic",
        BoundaryKind::NoSlipWall => "no-slip-wall",
        BoundaryKind::FreeSlipWall => "free-slip-wall",
        BoundaryKind::VelocityInlet => "velocity-inlet",
        BoundaryKind::PressureOutlet => "pressure-outlet",
    };
    if velocity.is_some() && kind != BoundaryKind::VelocityInlet {
        return bad(
            &key(".velocity"),
            format!("only a velocity-inlet takes a velocity (this side is {kind_name})"),
        );
    }
    if pressure.is_some() && kind != BoundaryKind::PressureOutlet {
        return bad(
            &key(".pressure"),
            format!("only a pressure-outlet takes a pressure (this side is {kind_name})"),
        );
    }
    Ok(match kind {
        BoundaryKind::Periodic => Boundary::Periodic,
        BoundaryKind::NoSlipWall => Boundary::NoSlipWall,
        BoundaryKind::FreeSlipWall => Boundary::FreeSlipWall,
        BoundaryKind::VelocityInlet => {
            let Some(v) = velocity else {
                return bad(
                    &key(""),
                    "a velocity-inlet needs `velocity = [u, v]` (m/s)".into(),
                );
            };
            finite(&key(".velocity"), v[0])?;
            finite(&key(".velocity"), v[1])?;
            Boundary::VelocityInlet { velocity: v }
        }
        BoundaryKind::PressureOutlet => {
            let p = pressure.unwrap_or(0.0);
            finite(&key(".pressure"), p)?;
            Boundary::PressureOutlet { pressure: p }
        }
    })
}

/// `[gas]`: its properties and how the mean pressure gradient of a periodic domain is
/// set.
fn gas(g: &GasSpec, boundaries: &Boundaries) -> Result<MeanPressureGradient, Invalid> {
    positive("gas.density", g.density, "kg/m³")?;
    positive("gas.viscosity", g.viscosity, "Pa·s")?;
    let mean = match (g.superficial_velocity, g.mean_pressure_gradient) {
        (Some(_), Some(_)) => {
            return bad(
                "gas.mean_pressure_gradient",
                "give either gas.superficial_velocity or gas.mean_pressure_gradient, not both"
                    .into(),
            );
        }
        (Some(u), None) => {
            finite("gas.superficial_velocity", u)?;
            MeanPressureGradient::SuperficialVelocity(u)
        }
        (None, Some(gm)) => {
            finite("gas.mean_pressure_gradient", gm)?;
            MeanPressureGradient::Fixed(gm)
        }
        (None, None) => MeanPressureGradient::Off,
    };
    if mean != MeanPressureGradient::Off && !boundaries.periodic_y() {
        let key = if g.superficial_velocity.is_some() {
            "gas.superficial_velocity"
        } else {
            "gas.mean_pressure_gradient"
        };
        return bad(
            key,
            "a mean pressure gradient needs a domain periodic in y (bottom and top periodic)"
                .into(),
        );
    }
    Ok(mean)
}

/// `[time]`, `[solver]`, `[output]` and `[initial]`: the run's control.
fn run_control(raw: &CaseFile, boundaries: &Boundaries) -> Result<(), Invalid> {
    let (t, s) = (&raw.time, &raw.solver);
    positive("time.dt", t.dt, "seconds")?;
    positive("time.end", t.end, "seconds")?;
    if t.end < t.dt {
        return bad(
            "time.end",
            format!("{} s is shorter than one time step ({} s)", t.end, t.dt),
        );
    }
    if t.end / t.dt > 1e9 {
        return bad(
            "time.end",
            format!(
                "{:.3e} steps are more than a run may take (1e9)",
                t.end / t.dt
            ),
        );
    }
    for (key, v) in [
        ("solver.momentum_tolerance", s.momentum_tolerance),
        ("solver.pressure_tolerance", s.pressure_tolerance),
    ] {
        if !(v > 0.0 && v < 1.0) {
            return bad(key, format!("must lie in (0, 1), got {v}"));
        }
    }
    if s.max_iterations < 1 {
        return bad(
            "solver.max_iterations",
            format!("must be at least 1, got {}", s.max_iterations),
        );
    }
    positive(
        "output.monitor_interval",
        raw.output.monitor_interval,
        "seconds",
    )?;
    if let Some(t0) = raw.output.statistics_start
        && !(t0 >= 0.0 && t0 < t.end)
    {
        return bad(
            "output.statistics_start",
            format!("must lie in [0, time.end = {}) s, got {t0}", t.end),
        );
    }
    if let Some(dt_out) = raw.output.fields_interval {
        positive("output.fields_interval", dt_out, "seconds")?;
    }
    if let Some(dt_ck) = raw.output.checkpoint_interval {
        positive("output.checkpoint_interval", dt_ck, "seconds")?;
    }
    if raw.output.parcels_every < 0 {
        return bad(
            "output.parcels_every",
            format!(
                "must be 0 (no parcel files) or more, got {}",
                raw.output.parcels_every
            ),
        );
    }
    if let Some(v) = raw.initial.velocity {
        finite("initial.velocity", v[0])?;
        finite("initial.velocity", v[1])?;
    }
    if raw.initial.gas == InitialVelocity::TaylorGreen
        && !(boundaries.periodic_x() && boundaries.periodic_y())
    {
        return bad(
            "initial.gas",
            "the taylor-green initial field needs a fully periodic domain".into(),
        );
    }
    Ok(())
}
