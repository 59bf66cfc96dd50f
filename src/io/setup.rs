//! From a validated [`Case`] to a runnable model with its initial state.

use crate::fields::CellField;
use crate::fields::{XFaceField, YFaceField};
use crate::io::case::{Case, InitialVelocity, KtgfCase, ModelKind, Solids};
use crate::models::Model;
use crate::models::ddpm::Ddpm;
use crate::models::gas::{GasSolver, MeanPressureGradient};
use crate::models::gas_only::GasOnly;
use crate::parcels::random::{Purpose, Stream};
use crate::parcels::{NewParcel, Parcels, SortScratch};
use crate::simulation::verification::{self, Analytic};
use std::f64::consts::PI;

/// The gas solver of a case, at its initial state.
pub fn gas_solver(case: &Case) -> GasSolver {
    let grid = case.grid.clone();
    let alpha = CellField::new(&grid, 1.0);
    let mut gas = GasSolver::new(grid.clone(), case.boundaries, case.gas.clone(), alpha);
    let (lx, ly) = (grid.lx(), grid.ly());
    match case.initial.gas {
        InitialVelocity::Uniform => {
            let held = match case.gas.mean_pressure_gradient {
                MeanPressureGradient::SuperficialVelocity(u) => u,
                _ => 0.0,
            };
            let [u0, v0] = case.initial.velocity.unwrap_or([0.0, held]);
            gas.set_velocity(XFaceField::new(&grid, u0), YFaceField::new(&grid, v0));
        }
        InitialVelocity::TaylorGreen => {
            let amp = case.initial.velocity.map_or(1.0, |v| v[0]);
            let (kx, ky) = (2.0 * PI / lx, 2.0 * PI / ly);
            gas.set_velocity(
                XFaceField::from_fn(&grid, |x, y| amp * (kx * x).sin() * (ky * y).cos()),
                YFaceField::from_fn(&grid, |x, y| {
                    -amp * (kx / ky) * (kx * x).cos() * (ky * y).sin()
                }),
            );
        }
    }
    gas
}

/// Parcels spread uniformly at random over the domain: `parcels_per_cell` per cell on
/// average, together holding the volume fraction `alpha` (CASES.md A).
pub fn uniform_parcels(case: &Case, solids: &Solids) -> Parcels {
    let g = &case.grid;
    let mut parcels = Parcels::default();
    if solids.volume_fraction <= 0.0 {
        return parcels;
    }
    let n = (solids.parcels_per_cell * g.n_cells() as f64)
        .round()
        .max(1.0) as u64;
    let d = solids.settings.diameter;
    let v_particle = PI / 6.0 * d.powi(3);
    let weight = solids.volume_fraction * g.lx() * g.ly() / (n as f64 * v_particle);
    let mut rng = Stream::new(case.seed, Purpose::InitialPositions, 0);
    for id in 0..n {
        let (x, y) = (g.lx() * rng.uniform(), g.ly() * rng.uniform());
        parcels.push(NewParcel {
            x,
            y,
            u: solids.velocity[0],
            v: solids.velocity[1],
            d,
            rho: solids.settings.density,
            weight,
            theta: 0.0,
            tag: 0,
            id,
        });
    }
    parcels
}

/// The initial granular temperature of the parcels: uniform, with the hot square.
pub fn initial_theta(parcels: &mut Parcels, k: &KtgfCase) {
    for i in 0..parcels.len() {
        parcels.theta[i] = k.initial_theta;
        if let Some((c, size, theta)) = k.hot_square
            && (parcels.x[i] - c[0]).abs() <= 0.5 * size
            && (parcels.y[i] - c[1]).abs() <= 0.5 * size
        {
            parcels.theta[i] = theta;
        }
    }
}

/// The DDPM of a case: its gas, and `parcels` or (`None`) the case's initial parcels
/// with their initial granular temperature.
pub fn ddpm(case: &Case, parcels: Option<Parcels>) -> Ddpm {
    let solids = case.solids.as_ref().expect("a DDPM case has solids");
    let parcels = parcels.unwrap_or_else(|| {
        let mut p = uniform_parcels(case, solids);
        if let Some(k) = &case.ktgf {
            initial_theta(&mut p, k);
        }
        p.sort_by_cell(&case.grid, &mut SortScratch::default());
        p
    });
    let mut model = Ddpm::new(
        gas_solver(case),
        parcels,
        solids.settings.clone(),
        case.ktgf.as_ref().map(|k| k.settings),
        case.seed,
    );
    if let Some(k) = &case.ktgf {
        model.granular_cfl = k.granular_cfl;
    }
    model
}

/// The model of a case and the analytic solution it is compared with, if any.
pub fn model(case: &Case) -> (Box<dyn Model>, Analytic) {
    let gas = gas_solver(case);
    let analytic = match (case.initial.gas, case.gas.mean_pressure_gradient) {
        (InitialVelocity::TaylorGreen, _) => Analytic::TaylorGreen {
            e0: verification::face_energy(&gas),
        },
        (_, MeanPressureGradient::SuperficialVelocity(u))
            if verification::is_vertical_channel(&gas) =>
        {
            Analytic::Poiseuille { u_mean: u }
        }
        _ => Analytic::None,
    };
    match (case.model, &case.solids) {
        (ModelKind::Ddpm, Some(_)) => (Box::new(ddpm(case, None)), Analytic::None),
        _ => (Box::new(GasOnly::new(gas)), analytic),
    }
}
