//! Comparisons with analytic solutions, for the cases that have one. Each check is
//! reported in the run summary beside the measured value.

use std::f64::consts::PI;

use crate::boundary::Boundary;
use crate::models::gas::GasSolver;

/// Which analytic solution a case has.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Analytic {
    None,
    /// Decaying Taylor–Green vortex on a fully periodic box, initial kinetic energy e0.
    TaylorGreen {
        e0: f64,
    },
    /// Plane Poiseuille flow between no-slip walls at x = 0 and lx, periodic in y, held
    /// at a superficial velocity.
    Poiseuille {
        u_mean: f64,
    },
}

/// One comparison.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Check {
    pub quantity: String,
    pub measured: f64,
    pub analytic: f64,
}

impl Check {
    pub fn relative_error(&self) -> f64 {
        (self.measured - self.analytic).abs() / self.analytic.abs().max(f64::MIN_POSITIVE)
    }
}

/// Kinetic energy ½ Σ u² + v² over the faces of a periodic grid (ρ and the cell
/// volume left out; only ratios are used).
pub fn face_energy(gas: &GasSolver) -> f64 {
    let g = &gas.grid;
    let mut e = 0.0;
    for j in 0..g.ny {
        for i in 0..g.nx {
            e += 0.5 * (gas.u.at(i, j).powi(2) + gas.v.at(i, j).powi(2));
        }
    }
    e
}

/// The checks of `analytic` for the gas state at time t.
pub fn checks(analytic: Analytic, gas: &GasSolver, t: f64) -> Vec<Check> {
    let g = &gas.grid;
    let nu = gas.settings.viscosity / gas.settings.density;
    match analytic {
        Analytic::None => Vec::new(),
        Analytic::TaylorGreen { e0 } => {
            if t <= 0.0 {
                return Vec::new();
            }
            let k2 = (2.0 * PI / g.lx()).powi(2) + (2.0 * PI / g.ly()).powi(2);
            let rate = -(face_energy(gas) / e0).ln() / t;
            vec![Check {
                quantity: "kinetic-energy decay rate (1/s)".into(),
                measured: rate,
                analytic: 2.0 * nu * k2,
            }]
        }
        Analytic::Poiseuille { u_mean } => {
            let w = g.lx();
            let mu = gas.settings.viscosity;
            let g_exact =
                12.0 * mu * u_mean / (w * w) - gas.settings.density * gas.settings.gravity[1];
            let mut peak = f64::NEG_INFINITY;
            let mut worst = 0.0f64;
            for i in 0..g.nx {
                let xi = (i as f64 + 0.5) / g.nx as f64;
                let exact = 6.0 * u_mean * xi * (1.0 - xi);
                for j in 0..g.ny {
                    worst = worst.max((gas.v.at(i, j) - exact).abs());
                    peak = peak.max(gas.v.at(i, j));
                }
            }
            vec![
                Check {
                    quantity: "mean pressure gradient G (Pa/m)".into(),
                    measured: gas.g_mean,
                    analytic: g_exact,
                },
                Check {
                    quantity: "peak velocity (m/s)".into(),
                    measured: peak,
                    analytic: 1.5 * u_mean,
                },
                Check {
                    quantity: "max profile deviation / peak".into(),
                    measured: worst / (1.5 * u_mean),
                    analytic: 0.0,
                },
            ]
        }
    }
}

/// Whether the boundaries are no-slip walls left and right and periodic in y.
pub fn is_vertical_channel(gas: &GasSolver) -> bool {
    let b = &gas.boundaries;
    b.left == Boundary::NoSlipWall && b.right == Boundary::NoSlipWall && b.periodic_y()
}
