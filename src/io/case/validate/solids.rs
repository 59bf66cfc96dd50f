//! Validation of the `[solids]` section and its injection patches.

use crate::boundary::{Boundaries, Side};
use crate::grid::Grid;
use crate::models::ddpm::{InjectionPatch, SolidsSettings};

use super::positive;
use super::*;

pub(super) fn validate_solids(
    sp: &SolidsSpec,
    grid: &Grid,
    boundaries: &Boundaries,
) -> Result<Solids, Invalid> {
    positive("solids.density", sp.density, "kg/m³")?;
    positive("solids.diameter", sp.diameter, "metres")?;
    if sp.diameter >= grid.dx.min(grid.dy) {
        return bad(
            "solids.diameter",
            format!(
                "{} m particles do not fit in {:.4e} m cells",
                sp.diameter,
                grid.dx.min(grid.dy)
            ),
        );
    }
    if !(sp.alpha_max > 0.0 && sp.alpha_max < 1.0) {
        return bad(
            "solids.alpha_max",
            format!("must lie in (0, 1), got {}", sp.alpha_max),
        );
    }
    if !(sp.volume_fraction >= 0.0 && sp.volume_fraction < sp.alpha_max) {
        return bad(
            "solids.volume_fraction",
            format!(
                "must lie in [0, alpha_max = {}), got {}",
                sp.alpha_max, sp.volume_fraction
            ),
        );
    }
    if sp.volume_fraction > 0.0 && !(sp.parcels_per_cell.is_finite() && sp.parcels_per_cell > 0.0) {
        return bad(
            "solids.parcels_per_cell",
            format!("must be a positive number, got {}", sp.parcels_per_cell),
        );
    }
    if sp.volume_fraction > 0.0 && sp.parcels_per_cell * (grid.n_cells() as f64) > 5e7 {
        return bad(
            "solids.parcels_per_cell",
            format!(
                "{:.3e} parcels are more than a run may hold (5e7)",
                sp.parcels_per_cell * grid.n_cells() as f64
            ),
        );
    }
    if !(0.0..=1.0).contains(&sp.wall_restitution) {
        return bad(
            "solids.wall_restitution",
            format!("must lie in [0, 1], got {}", sp.wall_restitution),
        );
    }
    if sp.smoothing_min_parcels < 0 {
        return bad(
            "solids.smoothing_min_parcels",
            format!("must be 0 or more, got {}", sp.smoothing_min_parcels),
        );
    }
    if sp.sort_interval < 0 {
        return bad(
            "solids.sort_interval",
            format!("must be 0 (never) or more steps, got {}", sp.sort_interval),
        );
    }
    if !sp.velocity.iter().all(|v| v.is_finite()) {
        return bad("solids.velocity", "must be finite".into());
    }
    let mut injection = Vec::new();
    for (k, inj) in sp.injection.iter().enumerate() {
        let key = |sub: &str| format!("solids.injection[{k}].{sub}");
        let side = match inj.side {
            SideName::Left => Side::Left,
            SideName::Right => Side::Right,
            SideName::Bottom => Side::Bottom,
            SideName::Top => Side::Top,
        };
        if boundaries.side(side).is_periodic() {
            return bad(
                &key("side"),
                format!(
                    "parcels cannot be injected through the periodic side {}",
                    side.name()
                ),
            );
        }
        let length = if matches!(side, Side::Left | Side::Right) {
            grid.ly()
        } else {
            grid.lx()
        };
        if !(inj.start >= 0.0 && inj.end <= length && inj.start < inj.end) {
            return bad(
                &key("start"),
                format!(
                    "the patch [{}, {}] m must lie inside the {} side, [0, {length}] m, with start < end",
                    inj.start,
                    inj.end,
                    side.name()
                ),
            );
        }
        if !(inj.volume_fraction > 0.0 && inj.volume_fraction < sp.alpha_max) {
            return bad(
                &key("volume_fraction"),
                format!(
                    "must lie in (0, alpha_max = {}), got {}",
                    sp.alpha_max, inj.volume_fraction
                ),
            );
        }
        if !(inj.parcels_per_cell.is_finite() && inj.parcels_per_cell > 0.0) {
            return bad(
                &key("parcels_per_cell"),
                format!("must be a positive number, got {}", inj.parcels_per_cell),
            );
        }
        let patch = InjectionPatch {
            side,
            start: inj.start,
            end: inj.end,
            volume_fraction: inj.volume_fraction,
            velocity: inj.velocity,
            parcels_per_cell: inj.parcels_per_cell,
            tag: inj.tag.unwrap_or(k as u32 + 1),
        };
        let n = patch.inward();
        if !(inj.velocity.iter().all(|v| v.is_finite())
            && inj.velocity[0] * n[0] + inj.velocity[1] * n[1] > 0.0)
        {
            return bad(
                &key("velocity"),
                format!(
                    "must point into the domain through the {} side",
                    side.name()
                ),
            );
        }
        injection.push(patch);
    }
    Ok(Solids {
        settings: SolidsSettings {
            density: sp.density,
            diameter: sp.diameter,
            alpha_max: sp.alpha_max,
            wall_restitution: sp.wall_restitution,
            deposition: sp.deposition,
            smoothing_min_parcels: sp.smoothing_min_parcels as f64,
            drag: sp.drag,
            sort_interval: sp.sort_interval as u64,
            gas_alpha_at: sp.gas_alpha_at,
        },
        volume_fraction: sp.volume_fraction,
        parcels_per_cell: sp.parcels_per_cell,
        velocity: sp.velocity,
        injection,
    })
}
