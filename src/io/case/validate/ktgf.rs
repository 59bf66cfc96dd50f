//! Validation of the `[ktgf]` section.

use crate::closures::ktgf::Ktgf;
use crate::grid::Grid;
use crate::models::granular::{KtgfSettings, ViscousStress};

use super::*;

pub(super) fn validate_ktgf(k: &KtgfSpec, s: &Solids, grid: &Grid) -> Result<KtgfCase, Invalid> {
    if !(k.restitution > 0.0 && k.restitution <= 1.0) {
        return bad(
            "ktgf.restitution",
            format!("must lie in (0, 1], got {}", k.restitution),
        );
    }
    if k.viscous_stress == ViscousStress::Implicit && !k.variant.full_stress() {
        return bad(
            "ktgf.viscous_stress",
            "\"implicit\" needs the full solids stress of variant \"transport-full\": the \
             pressure-only variants have no viscous stress"
                .to_string(),
        );
    }
    if !(k.theta_max.is_finite() && k.theta_max > 0.0) {
        return bad(
            "ktgf.theta_max",
            format!("must be a positive number of m²/s², got {}", k.theta_max),
        );
    }
    let amax = s.settings.alpha_max;
    let cap = k.g0_alpha_cap.unwrap_or(0.99 * amax);
    if !(cap > 0.0 && cap < amax) {
        return bad(
            "ktgf.g0_alpha_cap",
            format!("must lie in (0, alpha_max = {amax}), got {cap}"),
        );
    }
    if !(k.initial_theta.is_finite() && k.initial_theta >= 0.0) {
        return bad(
            "ktgf.initial_theta",
            format!(
                "must be 0 or a positive number of m²/s², got {}",
                k.initial_theta
            ),
        );
    }
    if !(k.granular_cfl > 0.0 && k.granular_cfl <= 1.0) {
        return bad(
            "ktgf.granular_cfl",
            format!("must lie in (0, 1], got {}", k.granular_cfl),
        );
    }
    let hot_square = match &k.hot_square {
        None => None,
        Some(h) => {
            let inside = h.size > 0.0
                && h.center[0] - 0.5 * h.size >= 0.0
                && h.center[0] + 0.5 * h.size <= grid.lx()
                && h.center[1] - 0.5 * h.size >= 0.0
                && h.center[1] + 0.5 * h.size <= grid.ly();
            if !inside {
                return bad(
                    "ktgf.hot_square.center",
                    format!(
                        "the square of side {} m at {:?} m must lie inside the domain",
                        h.size, h.center
                    ),
                );
            }
            if !(h.theta.is_finite() && h.theta >= 0.0) {
                return bad(
                    "ktgf.hot_square.theta",
                    format!("must be 0 or a positive number of m²/s², got {}", h.theta),
                );
            }
            Some((h.center, h.size, h.theta))
        }
    };
    let closures = Ktgf {
        restitution: k.restitution,
        alpha_max: amax,
        g0_alpha_cap: cap,
        radial: k.radial_distribution,
        viscosity: k.viscosity,
        conductivity: k.conductivity,
        rho: s.settings.density,
        d: s.settings.diameter,
    };
    Ok(KtgfCase {
        settings: KtgfSettings {
            theta: k.variant.theta_model(),
            force: k.variant.force(),
            closures,
            algebraic_damping: k.algebraic_damping,
            theta_max: k.theta_max,
            viscous_stress: k.viscous_stress,
        },
        initial_theta: k.initial_theta,
        granular_cfl: k.granular_cfl,
        hot_square,
    })
}
