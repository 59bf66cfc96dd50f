//! From a validated [`Case`] to a runnable model with its initial state.

use crate::fields::CellField;
use crate::fields::{XFaceField, YFaceField};
use crate::io::case::{Case, InitialVelocity, ModelKind, Solids};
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
        (ModelKind::Ddpm, Some(solids)) => {
            let mut parcels = uniform_parcels(case, solids);
            parcels.sort_by_cell(&case.grid, &mut SortScratch::default());
            let model = Ddpm::new(
                gas,
                parcels,
                solids.settings.clone(),
                solids.injection.clone(),
                case.seed,
            );
            (Box::new(model), Analytic::None)
        }
        _ => (Box::new(GasOnly::new(gas)), analytic),
    }
}
