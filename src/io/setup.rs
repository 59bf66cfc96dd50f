//! From a validated [`Case`] to a runnable model with its initial state.

use crate::fields::CellField;
use crate::fields::{XFaceField, YFaceField};
use crate::io::case::{Case, InitialVelocity, ModelKind};
use crate::models::gas::{GasSolver, MeanPressureGradient};
use crate::models::gas_only::GasOnly;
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

/// The model of a case and the analytic solution it is compared with, if any.
pub fn model(case: &Case) -> (GasOnly, Analytic) {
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
    match case.model {
        ModelKind::Gas => (GasOnly::new(gas), analytic),
    }
}
