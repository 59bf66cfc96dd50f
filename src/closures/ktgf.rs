//! Kinetic theory of granular flow: the closures of MODEL.md Section 4, pointwise.
//!
//! Convention: the viscosities μ_s and λ_s are "per unit volume fraction", as in the
//! ANSYS Fluent theory guide; the solids stress is
//!
//! ```text
//! τ_s = −p_s I + α_s μ_s (∇u_s + ∇u_sᵀ) + α_s (λ_s − ⅔ μ_s)(∇·u_s) I
//! ```
//!
//! so α_s appears exactly once, in the stress. Gidaspow's book, MFiX and OpenFOAM
//! write the same stress with the totals α_s μ_s and α_s λ_s; [`Ktgf::mu_total`] gives
//! those, and the tests check both forms against the books' formulas.
//!
//! Near α_max the radial distribution diverges; every closure evaluates g0 at
//! α_s ≤ `g0_alpha_cap` (a named limiter, counted by the caller when it acts).
//!
//! [`Ktgf`] puts together one law of each kind a case selects (the folders beside
//! this file: [`super::radial`], [`super::pressure`], [`super::viscosity`],
//! [`super::conductivity`], [`super::dissipation`]) and evaluates g0 once for all of
//! them at a volume fraction ([`AtAlpha`]); the algebraic granular temperature of
//! MODEL.md 3b is the balance of those closures.

pub use super::conductivity::Conductivity;
pub use super::radial::RadialDistribution;
pub use super::viscosity::Viscosity;
use super::{dissipation, pressure, viscosity};
use crate::platform::elementary;

/// The KTGF closures of one case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ktgf {
    /// Particle–particle restitution coefficient e.
    pub restitution: f64,
    pub alpha_max: f64,
    /// g0 is evaluated at min(α_s, g0_alpha_cap).
    pub g0_alpha_cap: f64,
    pub radial: RadialDistribution,
    pub viscosity: Viscosity,
    pub conductivity: Conductivity,
    /// ρ_s, kg/m³, and d, m.
    pub rho: f64,
    pub d: f64,
}

impl Ktgf {
    /// g0(α_s), with α_s capped at `g0_alpha_cap`.
    #[inline(always)]
    pub fn g0(&self, alpha: f64) -> f64 {
        self.radial
            .g0(alpha.clamp(0.0, self.g0_alpha_cap), self.alpha_max)
    }

    /// dg0/dα, analytic, at α_s capped at `g0_alpha_cap` as g0 is (so the left
    /// derivative at the cap, and beyond it).
    pub fn dg0(&self, alpha: f64) -> f64 {
        self.dg0_with(alpha.clamp(0.0, self.g0_alpha_cap), self.g0(alpha))
    }

    /// dg0/dα at the capped α `a`, given g0 there.
    #[inline(always)]
    fn dg0_with(&self, a: f64, g0: f64) -> f64 {
        self.radial.dg0(a, g0, self.alpha_max)
    }

    /// The closures at one α_s, with g0 evaluated once for all of them.
    #[inline(always)]
    pub fn at(&self, alpha: f64) -> AtAlpha<'_> {
        self.at_g0(alpha, self.g0(alpha))
    }

    /// [`Ktgf::at`] with g0 given: `g0` must be [`Ktgf::g0`] of `alpha` (as
    /// [`Ktgf::g0_into`] finds it).
    #[inline(always)]
    pub fn at_g0(&self, alpha: f64, g0: f64) -> AtAlpha<'_> {
        debug_assert!(g0.to_bits() == self.g0(alpha).to_bits());
        AtAlpha { k: self, alpha, g0 }
    }

    crate::by_width! {
        /// [`Ktgf::g0`] of each α_s of `alpha`, into `out` (of its length), bit for bit.
        /// Lun et al.'s cube root goes four or eight wide where the processor has FMA and
        /// AVX2 or AVX-512 ([`elementary::cbrt_fast`], the correctly rounded root as
        /// `f64::cbrt` gives it, which takes a cell at a time longer than the rest of the
        /// cell's closures together); the other distributions, and the few roots the fast
        /// path is not sure of, one by one.
        pub fn g0_into(&self, alpha: &[f64], out: &mut [f64]) = g0_into_wide;
        g0_lun_avx2, g0_lun_avx512; extra "fma"; else g0_each
    }

    /// [`Ktgf::g0`] one cell at a time.
    #[inline(always)]
    fn g0_each(&self, alpha: &[f64], out: &mut [f64]) {
        for (o, &a) in out.iter_mut().zip(alpha) {
            *o = self.g0(a);
        }
    }

    /// The body the wide versions of [`Ktgf::g0_into`] run: Lun et al.'s through the
    /// fast cube root, any other distribution one cell at a time.
    #[inline(always)]
    fn g0_into_wide(&self, alpha: &[f64], out: &mut [f64]) {
        if self.radial == RadialDistribution::LunEtAl {
            self.g0_lun_fma(alpha, out)
        } else {
            self.g0_each(alpha, out)
        }
    }

    /// Lun et al.'s g0 with the fast cube root, for a caller compiled with FMA (without
    /// it each fused multiply-add would be a library call). The cells whose root it is
    /// not sure of are marked NaN and found again one by one.
    #[inline(always)]
    fn g0_lun_fma(&self, alpha: &[f64], out: &mut [f64]) {
        let (cap, am) = (self.g0_alpha_cap, self.alpha_max);
        let alpha = &alpha[..out.len()];
        for (o, &a) in out.iter_mut().zip(alpha) {
            let (c, sure) = elementary::cbrt_fast(a.clamp(0.0, cap) / am);
            *o = if sure { 1.0 / (1.0 - c) } else { f64::NAN };
        }
        for (o, &a) in out.iter_mut().zip(alpha) {
            if o.is_nan() {
                *o = self.g0(a);
            }
        }
    }

    /// Solids pressure, Lun et al.: p_s = α ρ Θ + 2 ρ (1+e) α² g0 Θ (Pa).
    #[inline(always)]
    pub fn pressure(&self, alpha: f64, theta: f64) -> f64 {
        self.at(alpha).pressure_coefficient() * theta
    }

    /// p_s / Θ.
    #[inline(always)]
    pub fn pressure_coefficient(&self, alpha: f64) -> f64 {
        self.at(alpha).pressure_coefficient()
    }

    /// The granular sound speed squared, c² = (1/ρ) ∂p_s/∂α at fixed Θ (m²/s²).
    pub fn sound_speed_squared(&self, alpha: f64, theta: f64) -> f64 {
        self.at(alpha).sound_speed_squared(theta)
    }

    /// Shear viscosity per unit volume fraction μ_s (Pa·s).
    #[inline(always)]
    pub fn mu(&self, alpha: f64, theta: f64) -> f64 {
        self.mu_coefficient(alpha) * theta.max(0.0).sqrt()
    }

    /// μ_s / √Θ.
    #[inline(always)]
    pub fn mu_coefficient(&self, alpha: f64) -> f64 {
        self.at(alpha).mu_coefficient()
    }

    /// The total shear viscosity α_s μ_s of Gidaspow's book and of MFiX/OpenFOAM.
    pub fn mu_total(&self, alpha: f64, theta: f64) -> f64 {
        alpha * self.mu(alpha, theta)
    }

    /// Bulk viscosity per unit volume fraction, Lun et al.:
    /// λ_s = (4/3) α ρ d g0 (1+e) √(Θ/π) (Pa·s).
    #[inline(always)]
    pub fn lambda(&self, alpha: f64, theta: f64) -> f64 {
        self.lambda_coefficient(alpha) * theta.max(0.0).sqrt()
    }

    #[inline(always)]
    pub fn lambda_coefficient(&self, alpha: f64) -> f64 {
        self.at(alpha).lambda_coefficient()
    }

    /// Granular conductivity k_Θ (kg/(m·s)), used as it stands in ∇·(k_Θ ∇Θ).
    #[inline(always)]
    pub fn conductivity(&self, alpha: f64, theta: f64) -> f64 {
        self.at(alpha).conductivity(theta)
    }

    /// Collisional dissipation, Lun et al.: γ_Θ = 12(1−e²) g0 / (d√π) ρ α² Θ^{3/2}
    /// (W/m³).
    #[inline(always)]
    pub fn dissipation(&self, alpha: f64, theta: f64) -> f64 {
        self.dissipation_coefficient(alpha) * theta.max(0.0).powf(1.5)
    }

    /// γ_Θ / Θ^{3/2}.
    #[inline(always)]
    pub fn dissipation_coefficient(&self, alpha: f64) -> f64 {
        self.at(alpha).dissipation_coefficient()
    }

    /// The algebraic granular temperature of MODEL.md 3b: the non-negative root of
    /// 0 = −p_s ∇·u + τ′:∇u − γ_Θ − 3KΘ (the last term only with `damping`), in
    /// x = √Θ: γ̂ x² + (p̂ ∇·u + 3K) x − V̂ = 0, where p_s = p̂ x², γ_Θ = γ̂ x³ and
    /// τ′:∇u = V̂ x with V̂ = α μ̂ (∇u + ∇uᵀ):∇u + α(λ̂ − ⅔μ̂)(∇·u)².
    /// `shear` is (∇u + ∇uᵀ):∇u, `div` is ∇·u.
    pub fn algebraic_theta(
        &self,
        alpha: f64,
        shear: f64,
        div: f64,
        k_gs: f64,
        damping: bool,
    ) -> f64 {
        if alpha <= 0.0 {
            return 0.0;
        }
        let at = self.at(alpha);
        let mu = at.mu_coefficient();
        let lambda = at.lambda_coefficient();
        let v = (alpha * mu * shear + alpha * (lambda - 2.0 / 3.0 * mu) * div * div).max(0.0);
        let g = at.dissipation_coefficient();
        let b = at.pressure_coefficient() * div + if damping { 3.0 * k_gs } else { 0.0 };
        let x = if g > 0.0 {
            let disc = (b * b + 4.0 * g * v).sqrt();
            // The form without cancellation for b > 0.
            if b > 0.0 {
                2.0 * v / (b + disc)
            } else {
                (disc - b) / (2.0 * g)
            }
        } else if b > 0.0 {
            v / b
        } else {
            0.0
        };
        x * x
    }
}

/// The closures of a [`Ktgf`] at one α_s, g0(α_s) evaluated once ([`Ktgf::at`]); the
/// formulas are those documented on the [`Ktgf`] methods of the same names.
#[derive(Debug, Clone, Copy)]
pub struct AtAlpha<'a> {
    k: &'a Ktgf,
    alpha: f64,
    g0: f64,
}

impl AtAlpha<'_> {
    pub fn g0(&self) -> f64 {
        self.g0
    }

    /// dg0/dα (as [`Ktgf::dg0`]).
    #[inline(always)]
    pub fn dg0(&self) -> f64 {
        let k = self.k;
        k.dg0_with(self.alpha.clamp(0.0, k.g0_alpha_cap), self.g0)
    }

    /// p_s / Θ.
    #[inline(always)]
    pub fn pressure_coefficient(&self) -> f64 {
        pressure::lun::coefficient(self.alpha, self.g0, self.k.restitution, self.k.rho)
    }

    /// c² = (1/ρ) ∂p_s/∂α at fixed Θ.
    #[inline(always)]
    pub fn sound_speed_squared(&self, theta: f64) -> f64 {
        pressure::lun::sound_speed_squared(
            self.alpha,
            self.g0,
            self.dg0(),
            self.k.restitution,
            theta,
        )
    }

    /// μ_s / √Θ.
    #[inline(always)]
    pub fn mu_coefficient(&self) -> f64 {
        let k = self.k;
        k.viscosity
            .coefficient(self.alpha, self.g0, k.restitution, k.rho, k.d)
    }

    /// λ_s / √Θ.
    #[inline(always)]
    pub fn lambda_coefficient(&self) -> f64 {
        let k = self.k;
        viscosity::bulk_lun::coefficient(self.alpha, self.g0, k.restitution, k.rho, k.d)
    }

    /// k_Θ.
    #[inline(always)]
    pub fn conductivity(&self, theta: f64) -> f64 {
        let k = self.k;
        let sqrt_theta = theta.max(0.0).sqrt();
        k.conductivity
            .conductivity(self.alpha, self.g0, k.restitution, k.rho, k.d, sqrt_theta)
    }

    /// γ_Θ / Θ^{3/2}.
    #[inline(always)]
    pub fn dissipation_coefficient(&self) -> f64 {
        let k = self.k;
        dissipation::lun::coefficient(self.alpha, self.g0, k.restitution, k.rho, k.d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn ktgf(radial: RadialDistribution, viscosity: Viscosity, conductivity: Conductivity) -> Ktgf {
        Ktgf {
            restitution: 0.9,
            alpha_max: 0.63,
            g0_alpha_cap: 0.62,
            radial,
            viscosity,
            conductivity,
            rho: 1500.0,
            d: 100e-6,
        }
    }

    /// Values computed independently by `validation/ktgf_values.py` from the formulas
    /// of MODEL.md Section 4 and the papers (dilute, medium, near packing).
    #[test]
    fn closures_match_independent_values() {
        use Conductivity as C;
        use RadialDistribution as R;
        use Viscosity as V;
        let theta = 0.05;
        let cases: &[(R, V, C, f64, [f64; 6])] = &include!("../../validation/ktgf_values.in");
        for &(r, v, c, alpha, expected) in cases {
            let k = ktgf(r, v, c);
            let got = [
                k.g0(alpha),
                k.pressure(alpha, theta),
                k.mu(alpha, theta),
                k.lambda(alpha, theta),
                k.conductivity(alpha, theta),
                k.dissipation(alpha, theta),
            ];
            for (n, (g, x)) in got.iter().zip(expected).enumerate() {
                assert!(
                    (g - x).abs() <= 1e-9 * x.abs(),
                    "{r:?} {v:?} {c:?} α={alpha} quantity {n}: {g} vs {x}"
                );
            }
        }
    }

    /// Both conventions: the total viscosity α_s μ_s equals the books' total form, e.g.
    /// Gidaspow (1994, eq. 9.2 with 9.30): μ_total = ⅘ α² ρ d g0 (1+e) √(Θ/π)
    /// + 10 ρ d √(Θπ) / (96 (1+e) g0) · [1 + ⅘ g0 α (1+e)]².
    #[test]
    fn alpha_factor_is_applied_once() {
        let k = ktgf(
            RadialDistribution::LunEtAl,
            Viscosity::Gidaspow,
            Conductivity::Gidaspow,
        );
        for &(alpha, theta) in &[(0.01, 0.1), (0.3, 0.02), (0.6, 0.001)] {
            let (rho, d, e, g0) = (1500.0f64, 100e-6f64, 0.9f64, k.g0(alpha));
            let book = 0.8 * alpha * alpha * rho * d * g0 * (1.0 + e) * (theta / PI).sqrt()
                + 10.0 * rho * d * (theta * PI).sqrt() / (96.0 * (1.0 + e) * g0)
                    * (1.0 + 0.8 * g0 * alpha * (1.0 + e)).powi(2);
            assert!((k.mu_total(alpha, theta) - book).abs() < 1e-12 * book);
            // And not twice: the per-unit-volume-fraction μ_s is the total over α_s.
            assert!((k.mu(alpha, theta) * alpha - book).abs() < 1e-12 * book);
        }
    }

    /// The algebraic Θ in a uniform simple shear u = γ̇ y without damping: ∇·u = 0 and
    /// (∇u+∇uᵀ):∇u = γ̇², so Θ = α μ̂ γ̇² / γ̂ in closed form.
    #[test]
    fn algebraic_theta_in_simple_shear() {
        let k = ktgf(
            RadialDistribution::LunEtAl,
            Viscosity::Gidaspow,
            Conductivity::Gidaspow,
        );
        for &(alpha, rate) in &[(0.05, 10.0), (0.3, 50.0), (0.55, 5.0)] {
            let theta = k.algebraic_theta(alpha, rate * rate, 0.0, 0.0, false);
            let closed =
                alpha * k.mu_coefficient(alpha) * rate * rate / k.dissipation_coefficient(alpha);
            assert!(
                (theta - closed).abs() < 1e-12 * closed,
                "{theta} vs {closed}"
            );
            // It balances: generation = dissipation.
            let production = alpha * k.mu(alpha, theta) * rate * rate;
            assert!((production - k.dissipation(alpha, theta)).abs() < 1e-10 * production);
        }
        // With damping and compression the root still balances the full equation.
        let (alpha, shear, div, kgs) = (0.2, 400.0, -3.0, 800.0);
        let th = k.algebraic_theta(alpha, shear, div, kgs, true);
        let mu = k.mu(alpha, th);
        let lam = k.lambda(alpha, th);
        let residual = -k.pressure(alpha, th) * div
            + alpha * mu * shear
            + alpha * (lam - 2.0 / 3.0 * mu) * div * div
            - k.dissipation(alpha, th)
            - 3.0 * kgs * th;
        assert!(
            th > 0.0 && residual.abs() < 1e-9 * k.dissipation(alpha, th),
            "Θ {th}, residual {residual}"
        );
    }

    const RADIAL: [RadialDistribution; 5] = RadialDistribution::ALL;

    /// g0_into gives g0 of each α_s bit for bit, for every radial distribution (Lun et
    /// al.'s through the fast cube root where the processor has FMA): empty cells, α_s
    /// at and beyond the cap, and a dense scatter between, in slices of every length
    /// up to past a vector's width.
    #[test]
    fn g0_into_is_g0_of_each() {
        let mut alphas: Vec<f64> = (0..20_000)
            .map(|k| 0.64 * ((k * 7919) % 20_000) as f64 / 20_000.0)
            .collect();
        alphas.extend([0.0, 1e-300, 0.62, 0.6237, 0.63, 0.7, 1.0]);
        for r in RADIAL {
            let k = ktgf(r, Viscosity::Gidaspow, Conductivity::Gidaspow);
            for len in (0..20).chain([alphas.len()]) {
                let mut out = vec![0.0; len];
                k.g0_into(&alphas[alphas.len() - len..], &mut out);
                for (g, &a) in out.iter().zip(&alphas[alphas.len() - len..]) {
                    assert_eq!(g.to_bits(), k.g0(a).to_bits(), "{r:?} at α_s = {a:e}");
                }
            }
            let mut out = [0.0];
            k.g0_into(&[f64::NAN], &mut out);
            assert!(out[0].is_nan());
        }
    }

    #[test]
    fn g0_is_finite_at_and_beyond_packing() {
        for r in RADIAL {
            let k = ktgf(r, Viscosity::Gidaspow, Conductivity::Gidaspow);
            for a in [0.0, 0.3, 0.62, 0.63, 0.7, 1.0] {
                assert!(k.g0(a).is_finite() && k.g0(a) >= 1.0, "{r:?} at {a}");
                assert!(k.sound_speed_squared(a, 1.0).is_finite());
            }
        }
    }

    /// The analytic dg0/dα against a central difference of g0 (step h = 1e-5 α:
    /// truncation error ~(h/α)² = 1e-10 relative, round-off ~1e-16 g0/(h g0') ≤ 1e-8
    /// from α = 1e-3 on, so 1e-6 is a clear margin), up to the cap, for every radial
    /// distribution; and through AtAlpha the same bits as Ktgf::dg0.
    #[test]
    fn dg0_is_the_derivative_of_g0() {
        for r in RADIAL {
            let k = ktgf(r, Viscosity::Gidaspow, Conductivity::Gidaspow);
            for a in [1e-3, 0.01, 0.1, 0.3, 0.5, 0.6, 0.619] {
                let h = 1e-5 * a;
                let fd = (k.g0(a + h) - k.g0(a - h)) / (2.0 * h);
                let an = k.dg0(a);
                assert!(
                    (an - fd).abs() < 1e-6 * fd.abs(),
                    "{r:?} at α = {a}: {an} vs {fd}"
                );
                assert_eq!(k.at(a).dg0().to_bits(), an.to_bits());
            }
            // Beyond the cap g0 is constant at g0(cap); dg0 is the left derivative there.
            assert_eq!(k.dg0(0.7), k.dg0(0.62));
            for a in [0.0, 1e-14, 1e-9] {
                assert!(k.dg0(a).is_finite() && k.dg0(a) > 0.0, "{r:?} at α = {a}");
            }
        }
    }
}
