//! Validation of the `[solids]` section and of the solids entering through patches.

use crate::boundary::{Boundaries, Side, SolidsInflow};
use crate::grid::Grid;
use crate::models::ddpm::SolidsSettings;

use super::*;
use super::{positive, side_of};

pub(super) fn validate_solids(
    sp: &SolidsSpec,
    patches: &[PatchSpec],
    grid: &Grid,
    boundaries: &mut Boundaries,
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
    for (k, p) in patches.iter().enumerate() {
        if let Some(inflow) = &p.solids {
            let solids = solids_inflow(k, inflow, side_of(p.side), sp.alpha_max)?;
            let patch = boundaries.patches[k]
                .as_mut()
                .expect("every patch is in the boundaries");
            patch.solids = Some(solids);
        }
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
    })
}

/// The solids entering through `boundaries.patch[k]`: a volume fraction below packing,
/// a velocity into the domain, Θ ≥ 0, a positive parcel count.
fn solids_inflow(
    k: usize,
    inflow: &SolidsInflowSpec,
    side: Side,
    alpha_max: f64,
) -> Result<SolidsInflow, Invalid> {
    let key = |sub: &str| format!("boundaries.patch[{k}].solids.{sub}");
    if !(inflow.volume_fraction > 0.0 && inflow.volume_fraction < alpha_max) {
        return bad(
            &key("volume_fraction"),
            format!(
                "must lie in (0, alpha_max = {alpha_max}), got {}",
                inflow.volume_fraction
            ),
        );
    }
    let n = side.inward();
    let v = inflow.velocity;
    if !(v.iter().all(|v| v.is_finite()) && v[0] * n[0] + v[1] * n[1] > 0.0) {
        return bad(
            &key("velocity"),
            format!(
                "must point into the domain through the {} side",
                side.name()
            ),
        );
    }
    if !(inflow.theta.is_finite() && inflow.theta >= 0.0) {
        return bad(
            &key("theta"),
            format!(
                "must be a granular temperature ≥ 0 (m²/s²), got {}",
                inflow.theta
            ),
        );
    }
    if !(inflow.parcels_per_cell.is_finite() && inflow.parcels_per_cell > 0.0) {
        return bad(
            &key("parcels_per_cell"),
            format!("must be a positive number, got {}", inflow.parcels_per_cell),
        );
    }
    Ok(SolidsInflow {
        volume_fraction: inflow.volume_fraction,
        velocity: v,
        theta: inflow.theta,
        parcels_per_cell: inflow.parcels_per_cell,
        tag: inflow.tag.unwrap_or(k as u32 + 1),
    })
}
