//! Schiller & Naumann (1933), a single sphere without hindrance:
//!
//! ```text
//! F_D = 18 μ_g / (ρ_p d²) · (1 + 0.15 Re^0.687)    (C_D = 0.44 above Re = 1000)
//! ```

use super::{DragState, reynolds_correction, stokes_rate};

#[inline(always)]
pub fn f_d(s: &DragState) -> f64 {
    stokes_rate(s) * reynolds_correction(s.rho_g * s.d * s.slip / s.mu_g)
}
