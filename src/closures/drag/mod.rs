//! Gas–solid drag: the interphase momentum exchange coefficient K_gs (kg/m³s) and its
//! per-particle form F_D = K_gs / (α_s ρ_p) (1/s), MODEL.md Section 2. One file a law
//! (its equation in its header); [`DragLaw`] selects one by the name a case gives, and
//! [`DragLaw::f_d_batch`] evaluates a batch of parcels at every vector width.
//!
//! A parcel feels F_D (u_g − u_p) per unit mass; the gas K_gs (u_s − u_g) per unit
//! volume. F_D is written without α_s so that it stays finite for an isolated parcel.

use serde::Deserialize;

use crate::platform::elementary;

mod gidaspow;
mod schiller_naumann;
mod syamlal_obrien;
mod wen_yu;

/// The drag laws a case can choose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DragLaw {
    /// Wen & Yu (1966) in the exchange-coefficient form shared with the TFM
    /// (ANSYS Fluent theory guide, eq. 14-106):
    /// C_D = 24/(α_g Re_s)·[1 + 0.15 (α_g Re_s)^0.687] (0.44 above α_g Re_s = 1000),
    /// K_gs = ¾ C_D α_s α_g ρ_g |u_g − u_s| / d · α_g^−2.65,
    /// F_D = ¾ C_D ρ_g |u_g − u_p| / (ρ_p d) · α_g^−1.65, Re_s = ρ_g d |u_g − u_p| / μ_g.
    WenYu,
    /// The study's literal reading: the hindered-settling factor α_g^−3.65 on the
    /// single-particle force, F_D = ¾ C_D ρ_g |u_g − u_p| / (ρ_p d) · α_g^−3.65 with the
    /// same C_D, i.e. α_g^−2 times [`DragLaw::WenYu`]. For sensitivity studies.
    WenYuLiteral,
    /// Gidaspow (1994): Ergun below α_g = 0.8,
    /// K = 150 α_s² μ/(α_g d²) + 1.75 ρ_g α_s |slip|/d, and Wen–Yu above.
    Gidaspow,
    /// Syamlal & O'Brien (1989): K = ¾ α_s α_g ρ_g C_D(Re/v_r) |slip| / (v_r² d),
    /// C_D = (0.63 + 4.8 (Re/v_r)^−½)², v_r = ½(A − 0.06Re + √((0.06Re)² + 0.12Re(2B−A) + A²)),
    /// A = α_g^4.14, B = 0.8 α_g^1.28 (α_g ≤ 0.85) or α_g^2.65.
    #[serde(rename = "syamlal-obrien")]
    SyamlalOBrien,
    /// Schiller & Naumann (1933), no hindrance: F_D = 18μ/(ρ_p d²)(1 + 0.15 Re^0.687)
    /// (C_D = 0.44 above Re = 1000).
    SchillerNaumann,
    /// No drag (for flows coupled only by the particle interactions).
    None,
}

/// The state a drag law is evaluated at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DragState {
    /// Gas volume fraction α_g (taken ≥ [`ALPHA_G_MIN`]).
    pub alpha_g: f64,
    /// |u_g − u_p|, m/s.
    pub slip: f64,
    /// Particle diameter, m.
    pub d: f64,
    /// Particle density, kg/m³.
    pub rho_p: f64,
    pub rho_g: f64,
    pub mu_g: f64,
}

/// A batch of parcels for [`DragLaw::f_d_batch`]: per parcel α_g, |u_g − u_p|² (its
/// square root is taken with the law), d and ρ_p, and the hindrance factor where the
/// caller has it ([`DragLaw::hindrance`] of the parcel's α_g); one gas.
#[derive(Debug, Clone, Copy)]
pub struct DragBatch<'a> {
    pub alpha_g: &'a [f64],
    pub slip2: &'a [f64],
    pub d: &'a [f64],
    pub rho_p: &'a [f64],
    pub hindrance: Option<&'a [f64]>,
    pub rho_g: f64,
    pub mu_g: f64,
}

/// The smallest α_g the drag laws are evaluated at (α_g^−2.65 diverges at 0).
pub const ALPHA_G_MIN: f64 = 0.05;

/// 18 μ / (ρ_p d²): the inverse Stokes relaxation time.
#[inline(always)]
fn stokes_rate(s: &DragState) -> f64 {
    18.0 * s.mu_g / (s.rho_p * s.d * s.d)
}

/// C_D Re / 24 of a single sphere: 1 + 0.15 Re^0.687, or 0.44 Re/24 above Re = 1000.
/// Both are evaluated and one is selected, so that a loop of it has no branch.
#[inline(always)]
fn reynolds_correction(re: f64) -> f64 {
    reynolds_correction_of(re, re_power(re))
}

/// [`reynolds_correction`] with Re^0.687 given.
#[inline(always)]
fn reynolds_correction_of(re: f64, re_power: f64) -> f64 {
    let low = 1.0 + 0.15 * re_power;
    let high = 0.44 * re / 24.0;
    if re < 1000.0 { low } else { high }
}

/// Re^0.687 as exp(0.687 ln Re) with the branch-free ln and exp of
/// [`crate::platform::elementary`] (fdlibm's, below one ulp each): the same bits on every
/// processor and vector width, within a few ulp of `powf` for 0 ≤ Re < 1000 (the
/// error of ln is multiplied by 0.687 |ln Re| ≤ 4.8), far below the correlation's own
/// accuracy. Re = 0 gives 0, as `powf` does.
#[inline(always)]
fn re_power(re: f64) -> f64 {
    exp_power(elementary::ln(re))
}

/// Re^0.687 from ln Re.
#[inline(always)]
fn exp_power(ln_re: f64) -> f64 {
    elementary::exp(0.687 * ln_re)
}

impl DragLaw {
    /// F_D, 1/s.
    #[inline(always)]
    pub fn f_d(self, s: &DragState) -> f64 {
        let ag = s.alpha_g.max(ALPHA_G_MIN);
        match self {
            DragLaw::WenYu | DragLaw::WenYuLiteral => {
                wen_yu::unhindered(s) * self.hindrance(ag).expect("a Wen–Yu law")
            }
            DragLaw::Gidaspow => gidaspow::f_d(s, ag),
            DragLaw::SyamlalOBrien => syamlal_obrien::f_d(s, ag),
            DragLaw::SchillerNaumann => schiller_naumann::f_d(s),
            DragLaw::None => 0.0,
        }
    }

    /// The hindrance factor α_g^−1.65 (Wen–Yu) or α_g^−3.65 (literal), for laws whose
    /// F_D separates as F_D = F̂_D(slip, α_g) · hindrance(α_g) with the power alone in
    /// the hindrance; a caller that evaluates many parcels in one cell computes it
    /// once per cell. `None` for the other laws.
    #[inline(always)]
    pub fn hindrance(self, alpha_g: f64) -> Option<f64> {
        let ag = alpha_g.max(ALPHA_G_MIN);
        match self {
            DragLaw::WenYu => Some(ag.powf(wen_yu::HINDRANCE_EXPONENT)),
            DragLaw::WenYuLiteral => Some(ag.powf(wen_yu::LITERAL_HINDRANCE_EXPONENT)),
            _ => None,
        }
    }

    /// F_D with the hindrance factor given (as [`DragLaw::hindrance`] computes it for
    /// `s.alpha_g`); bit for bit the same as [`DragLaw::f_d`].
    #[inline(always)]
    pub fn f_d_hindered(self, s: &DragState, hindrance: f64) -> f64 {
        match self {
            DragLaw::WenYu | DragLaw::WenYuLiteral => wen_yu::unhindered(s) * hindrance,
            _ => self.f_d(s),
        }
    }

    crate::by_width! {
        /// F_D of a batch of parcels in one gas, into `out` (of the batch's length): bit for
        /// bit [`DragLaw::f_d_hindered`] (with the batch's hindrance) or [`DragLaw::f_d`]
        /// (without) of each. The loop has no branch for the Wen–Yu laws with the hindrance
        /// given, so that it runs four parcels wide on a processor with AVX2 and eight with
        /// AVX-512 (detected when the program runs, [`crate::platform::simd`]; the same operations, so
        /// the same bits, as the plain loop).
        pub fn f_d_batch(&self, b: &DragBatch, out: &mut [f64]) = f_d_batch_plain;
        f_d_batch_avx2, f_d_batch_avx512
    }

    /// [`DragLaw::f_d_batch`] compiled for the build's own target only (what
    /// runs where the processor lacks AVX2; public for the benchmarks).
    #[inline(always)]
    pub fn f_d_batch_plain(&self, b: &DragBatch, out: &mut [f64]) {
        let n = out.len();
        let (ag, slip2, d, rho_p) = (&b.alpha_g[..n], &b.slip2[..n], &b.d[..n], &b.rho_p[..n]);
        let state = |k: usize| DragState {
            alpha_g: ag[k],
            slip: slip2[k].sqrt(),
            d: d[k],
            rho_p: rho_p[k],
            rho_g: b.rho_g,
            mu_g: b.mu_g,
        };
        match (self, b.hindrance) {
            (DragLaw::WenYu | DragLaw::WenYuLiteral, Some(h)) => {
                // [`wen_yu::unhindered`] in two loops, split at ln Re: each loop body
                // is then short enough for the processor to overlap the long latency
                // chains (a root, a logarithm, an exponential, divisions) of
                // successive iterations. The same operations, so the same bits.
                let h = &h[..n];
                const BLOCK: usize = 64;
                let (mut re, mut ln_re) = ([0.0; BLOCK], [0.0; BLOCK]);
                for start in (0..n).step_by(BLOCK) {
                    let m = (n - start).min(BLOCK);
                    for k in 0..m {
                        let s = state(start + k);
                        re[k] = wen_yu::reynolds(&s);
                        ln_re[k] = elementary::ln(re[k]);
                    }
                    for k in 0..m {
                        let s = state(start + k);
                        out[start + k] = wen_yu::unhindered_of(&s, re[k], ln_re[k]) * h[start + k];
                    }
                }
            }
            _ => {
                for k in 0..n {
                    out[k] = self.f_d(&state(k));
                }
            }
        }
    }

    /// K_gs = α_s ρ_p F_D, kg/m³s.
    #[inline(always)]
    pub fn k_gs(self, s: &DragState) -> f64 {
        (1.0 - s.alpha_g) * s.rho_p * self.f_d(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(alpha_g: f64, slip: f64) -> DragState {
        DragState {
            alpha_g,
            slip,
            d: 100e-6,
            rho_p: 1500.0,
            rho_g: 1.225,
            mu_g: 1.7894e-5,
        }
    }

    /// Values computed by hand from the formulas of MODEL.md (kept in
    /// `validation/drag_values.py`): K_gs = ¾ C_D α_s α_g ρ_g |slip| / d · α_g^−2.65.
    #[test]
    fn wen_yu_matches_independent_values() {
        for (alpha_g, slip, k_ref) in [
            (0.99, 0.5, 445.5405458),
            (0.9, 0.3, 5232.4356960),
            (0.6, 1.0, 69631.1220217),
        ] {
            let k = DragLaw::WenYu.k_gs(&state(alpha_g, slip));
            assert!(
                (k - k_ref).abs() < 1e-6 * k_ref,
                "α_g {alpha_g}: {k} vs {k_ref}"
            );
        }
    }

    /// The other laws against values from `validation/drag_values.py`, and the Gidaspow
    /// switch: Wen–Yu above α_g = 0.8, Ergun below.
    #[test]
    fn other_laws_match_independent_values() {
        let expected = [
            (DragLaw::Gidaspow, 0.9, 0.3, 5232.4356960),
            (DragLaw::Gidaspow, 0.6, 1.0, 80151.0000000),
            (DragLaw::SyamlalOBrien, 0.9, 0.3, 6352.6233109),
            (DragLaw::SyamlalOBrien, 0.6, 1.0, 67645.1366607),
            (DragLaw::SchillerNaumann, 0.9, 0.3, 4013.0436603),
        ];
        for (law, alpha_g, slip, k_ref) in expected {
            let k = law.k_gs(&state(alpha_g, slip));
            assert!(
                (k - k_ref).abs() < 1e-6 * k_ref,
                "{law:?} α_g {alpha_g}: {k} vs {k_ref}"
            );
        }
        assert_eq!(DragLaw::None.k_gs(&state(0.7, 1.0)), 0.0);
        // The hoisted hindrance gives the same bits.
        for law in [DragLaw::WenYu, DragLaw::WenYuLiteral] {
            for (ag, slip) in [(0.99, 0.5), (0.6, 1.0), (0.02, 0.3)] {
                let st = state(ag, slip);
                assert_eq!(
                    law.f_d_hindered(&st, law.hindrance(ag).unwrap()).to_bits(),
                    law.f_d(&st).to_bits()
                );
            }
        }
    }

    /// The batch gives each parcel's F_D bit for bit, on the plain and the AVX2 path
    /// alike, for every law, with and without the hindrance given; slips from rest
    /// (Re = 0) through Re > 1000 (the switch of C_D), α_g below the floor to 1.
    #[test]
    fn batch_is_the_pointwise_law() {
        let n = 203;
        let ag: Vec<f64> = (0..n)
            .map(|k| 0.01 + 0.99 * ((k * 37 % 101) as f64 / 100.0))
            .collect();
        let slip2: Vec<f64> = (0..n)
            .map(|k| {
                if k % 17 == 0 {
                    0.0
                } else {
                    10f64.powf(-8.0 + 14.0 * (k * 53 % 97) as f64 / 96.0)
                }
            })
            .collect();
        let d: Vec<f64> = (0..n).map(|k| 50e-6 + 1e-6 * (k % 13) as f64).collect();
        let rho_p: Vec<f64> = (0..n).map(|k| 1500.0 + (k % 7) as f64 * 100.0).collect();
        let (rho_g, mu_g) = (1.225, 1.7894e-5);
        let re_max = (0..n)
            .map(|k| ag[k].max(ALPHA_G_MIN) * rho_g * d[k] * slip2[k].sqrt() / mu_g)
            .fold(0.0, f64::max);
        assert!(
            re_max > 1000.0,
            "the batch reaches the C_D switch: {re_max}"
        );
        for law in [
            DragLaw::WenYu,
            DragLaw::WenYuLiteral,
            DragLaw::Gidaspow,
            DragLaw::SyamlalOBrien,
            DragLaw::SchillerNaumann,
            DragLaw::None,
        ] {
            let hind: Vec<f64> = ag
                .iter()
                .map(|&a| law.hindrance(a).unwrap_or(1.0))
                .collect();
            for hindrance in [None, Some(&hind[..])] {
                let b = DragBatch {
                    alpha_g: &ag,
                    slip2: &slip2,
                    d: &d,
                    rho_p: &rho_p,
                    hindrance,
                    rho_g,
                    mu_g,
                };
                let mut out = vec![f64::NAN; n];
                law.f_d_batch(&b, &mut out);
                let mut plain = vec![f64::NAN; n];
                law.f_d_batch_plain(&b, &mut plain);
                for k in 0..n {
                    let st = DragState {
                        alpha_g: ag[k],
                        slip: slip2[k].sqrt(),
                        d: d[k],
                        rho_p: rho_p[k],
                        rho_g,
                        mu_g,
                    };
                    let want = match hindrance {
                        Some(h) => law.f_d_hindered(&st, h[k]),
                        None => law.f_d(&st),
                    };
                    assert!(want.is_finite(), "{law:?} {k}");
                    assert_eq!(out[k].to_bits(), want.to_bits(), "{law:?} parcel {k}");
                    assert_eq!(plain[k].to_bits(), want.to_bits(), "{law:?} parcel {k}");
                }
                // Every width this processor has, not only the one dispatched.
                #[cfg(target_arch = "x86_64")]
                type Wide = unsafe fn(&DragLaw, &DragBatch, &mut [f64]);
                #[cfg(target_arch = "x86_64")]
                for (w, wide) in [
                    (
                        crate::platform::simd::Width::Avx2,
                        DragLaw::f_d_batch_avx2 as Wide,
                    ),
                    (
                        crate::platform::simd::Width::Avx512,
                        DragLaw::f_d_batch_avx512,
                    ),
                ] {
                    if crate::platform::simd::supports(w) {
                        let mut out = vec![f64::NAN; n];
                        // SAFETY: the processor supports the width (checked).
                        unsafe { wide(&law, &b, &mut out) };
                        let same = out
                            .iter()
                            .zip(&plain)
                            .all(|(a, c)| a.to_bits() == c.to_bits());
                        assert!(same, "{law:?}: the {w:?} loop differs from the plain one");
                    }
                }
            }
        }
    }

    #[test]
    fn reynolds_power_agrees_with_powf() {
        assert_eq!(re_power(0.0), 0.0);
        let mut worst = 0.0f64;
        for k in 0..=2000 {
            // Re from 1e-10 to 1000, log-spaced.
            let re = 10f64.powf(-10.0 + 13.0 * k as f64 / 2000.0);
            let (a, b) = (re_power(re), re.powf(0.687));
            worst = worst.max((a - b).abs() / b);
        }
        // A few ulp (ε = 2.2e-16) times at most 0.687 |ln Re| ≈ 16 at Re = 1e-10.
        assert!(worst < 4e-15, "Re^0.687 off by {worst:e} (relative)");
    }

    #[test]
    fn stokes_limit_and_literal_ratio() {
        // Isolated particle at vanishing slip: F_D → 18 μ / (ρ_p d²), the inverse of
        // the Stokes relaxation time (0.0466 s for the study's particles).
        let s = state(1.0, 1e-12);
        let f = DragLaw::WenYu.f_d(&s);
        assert!((1.0 / f - 1500.0 * 1e-8 / (18.0 * 1.7894e-5)).abs() < 1e-9);
        let s = state(0.7, 0.4);
        let ratio = DragLaw::WenYuLiteral.f_d(&s) / DragLaw::WenYu.f_d(&s);
        assert!((ratio - 0.7f64.powi(-2)).abs() < 1e-12);
    }
}
