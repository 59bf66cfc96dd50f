//! The gas phase alone: α_g = 1 and no solids. Used for the verification cases of the
//! gas solver and for single-phase flows.

use super::gas::{Coupling, GasSolver};
use super::{Model, ModelError, Monitor, OutputField, StepReport};
use crate::fields::CellField;
use crate::fields::state::{StateError, StateReader, StateWriter};

/// Single-phase gas flow.
#[derive(Debug, Clone)]
pub struct GasOnly {
    pub gas: GasSolver,
    alpha: CellField,
    coupling: Coupling,
    last: StepReport,
    continuity_residual: f64,
}

impl GasOnly {
    pub fn new(gas: GasSolver) -> Self {
        let alpha = CellField::new(&gas.grid, 1.0);
        let coupling = Coupling::none(&gas.grid);
        GasOnly {
            gas,
            alpha,
            coupling,
            last: StepReport::default(),
            continuity_residual: 0.0,
        }
    }
}

impl Model for GasOnly {
    fn step(&mut self, dt: f64) -> Result<StepReport, ModelError> {
        let r = self.gas.step(dt, &self.alpha, &self.coupling)?;
        self.continuity_residual = r.continuity_residual;
        self.last = StepReport {
            pressure_iterations: r.pressure_iterations,
            momentum_iterations: r.momentum_iterations[0] + r.momentum_iterations[1],
            times: r.times,
            ..StepReport::default()
        };
        Ok(self.last)
    }

    fn monitors(&self) -> Vec<Monitor> {
        gas_monitors(&self.gas, self.continuity_residual, &self.last)
    }

    fn gas(&self) -> &GasSolver {
        &self.gas
    }

    fn save_state(&self, w: &mut StateWriter) {
        self.gas.save_state(w);
    }

    fn load_state(&mut self, r: &mut StateReader) -> Result<(), StateError> {
        self.gas.load_state(r)
    }
}

/// The gas monitors shared by every model.
pub fn gas_monitors(gas: &GasSolver, continuity_residual: f64, last: &StepReport) -> Vec<Monitor> {
    let g = &gas.grid;
    let rho = gas.settings.density;
    let vol = g.cell_volume();
    // Kinetic energy per unit depth: ½ ρ α |u|² with u² and v² on their own faces.
    let nxu = if gas.boundaries.periodic_x() {
        g.nx
    } else {
        g.nx + 1
    };
    let nyv = if gas.boundaries.periodic_y() {
        g.ny
    } else {
        g.ny + 1
    };
    let mut ke = 0.0;
    for j in 0..g.ny {
        for i in 0..nxu {
            ke += 0.5 * rho * gas.u.at(i, j).powi(2) * vol;
        }
    }
    for j in 0..nyv {
        for i in 0..g.nx {
            ke += 0.5 * rho * gas.v.at(i, j).powi(2) * vol;
        }
    }
    let vmax = gas.v.data.iter().fold(f64::NEG_INFINITY, |m, v| m.max(*v));
    let vmin = gas.v.data.iter().fold(f64::INFINITY, |m, v| m.min(*v));
    vec![
        Monitor::value("mean_pressure_gradient_pa_m", gas.g_mean),
        Monitor::value("superficial_velocity_m_s", gas.superficial_velocity()),
        Monitor::value("gas_kinetic_energy_j_m", ke),
        Monitor::value("gas_v_max_m_s", vmax),
        Monitor::value("gas_v_min_m_s", vmin),
        Monitor::value("gas_u_max_abs_m_s", gas.u.max_abs()),
        Monitor::value("continuity_residual_1_s", continuity_residual),
        Monitor::value("pressure_iterations", last.pressure_iterations as f64),
        Monitor::value("momentum_iterations", last.momentum_iterations as f64),
    ]
}

/// The gas fields at the cell centres: the full pressure p′ − G y, the velocity (mean
/// of the two faces of each component) and α_g.
pub fn gas_output_fields(gas: &GasSolver) -> Vec<OutputField> {
    let g = &gas.grid;
    let mut p = Vec::with_capacity(g.n_cells());
    let mut u = Vec::with_capacity(g.n_cells());
    for j in 0..g.ny {
        for i in 0..g.nx {
            let y = g.cell_center(i, j).1;
            p.push(gas.p.at(i, j) - gas.g_mean * y);
            u.push([
                0.5 * (gas.u.at(i, j) + gas.u.at(i + 1, j)),
                0.5 * (gas.v.at(i, j) + gas.v.at(i, j + 1)),
            ]);
        }
    }
    vec![
        OutputField::Scalar("gas_pressure_pa", p),
        OutputField::Vector("gas_velocity_m_s", u),
        OutputField::Scalar("alpha_g", gas.alpha().data.clone()),
    ]
}
