//! Carnahan & Starling (1969), the hard-sphere fluid's contact value; it diverges at
//! α_s = 1, not at α_max:
//!
//! ```text
//! g0 = 1/(1−α) + 3α/(2(1−α)²) + α²/(2(1−α)³)
//! ```

#[inline(always)]
pub fn g0(a: f64) -> f64 {
    let g = 1.0 - a;
    1.0 / g + 3.0 * a / (2.0 * g * g) + a * a / (2.0 * g * g * g)
}

/// dg0/dα, term by term.
#[inline(always)]
pub fn dg0(a: f64) -> f64 {
    let g = 1.0 - a;
    1.0 / (g * g)
        + 1.5 / (g * g)
        + 3.0 * a / (g * g * g)
        + a / (g * g * g)
        + 1.5 * a * a / (g * g * g * g)
}
