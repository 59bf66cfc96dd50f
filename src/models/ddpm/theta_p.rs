//! The transported parcel granular temperature, MODEL.md equation (11), one step for a
//! batch of parcels: sources explicit from the grid, the sinks γ ∝ Θ^{3/2} and
//! φ_gs = −3K_gsΘ (per unit 1.5 α ρ: −2 F_D Θ) implicit in Θ_p, the conduction's
//! outflow too, and a negative net source implicit, so that Θ_p stays ≥ 0:
//!
//! ```text
//! C = 1.5 max(α_s, α_min) ρ_p
//! S = c_γ √Θ / C + 2 F_D + b / C + max(−q, 0) / (C max(Θ, Θ_min))
//! Θ ← min((Θ + Δt max(q, 0) / C) / (1 + Δt S), Θ_max)
//! ```
//!
//! with q = production + a, the conduction ∇·(k_Θ∇Θ) = a − b Θ split into the inflow a
//! from the neighbouring cells and the outflow b Θ taken at Θ_p^{n+1}, and c_γ the
//! dissipation coefficient of the parcel's cell. Conduction alone then moves Θ_p
//! towards the neighbours' a/b and never past it, however small the heat capacity C:
//! taken explicitly, b Δt / C exceeds 1 wherever α_s < b Δt / (1.5 ρ_p) (about 1e-3
//! in the riser at Δt = 1e-4 s), and Θ_p there overshot until the limiter Θ_max held it.
//! Five divisions and a square root a parcel, independent from parcel to parcel: where
//! the processor has AVX2 the loop runs four parcels wide (the same IEEE operations in
//! the same order, so the same bits, as the plain loop).

/// α_min: the volume fraction the heat capacity C is taken at where the grid gives a
/// parcel's cell none (a cell the smoothing leaves empty).
pub const ALPHA_S_FLOOR: f64 = 1e-12;
/// Θ_min, m²/s²: the temperature a negative source is divided by at Θ_p = 0 (it is
/// then taken implicitly in full).
pub const THETA_FLOOR: f64 = 1e-12;

/// What the update of a batch reads, per parcel (the grid values gathered at the
/// parcel's cell stencil).
pub struct ThetaBatch<'a> {
    pub alpha_s: &'a [f64],
    /// q: the production and the conduction's inflow a, W/m³.
    pub source: &'a [f64],
    /// b: the conduction's coefficient of the parcel's Θ, W/m³ per m²/s².
    pub conduction_coefficient: &'a [f64],
    pub dissipation_coefficient: &'a [f64],
    pub rho_p: &'a [f64],
    pub f_d: &'a [f64],
    pub dt: f64,
    pub theta_max: f64,
}

crate::by_width! {
    /// Advances the batch's Θ_p by one step; returns how many reached Θ_max (clipped).
    pub fn advance(b: &ThetaBatch, theta: &mut [f64]) -> u64 = advance_plain;
    advance_avx2, advance_avx512
}

/// [`advance`] for the build's baseline target.
#[inline(always)]
fn advance_plain(b: &ThetaBatch, theta: &mut [f64]) -> u64 {
    let n = theta.len();
    let (alpha_s, source, cond, diss, rho, f_d) = (
        &b.alpha_s[..n],
        &b.source[..n],
        &b.conduction_coefficient[..n],
        &b.dissipation_coefficient[..n],
        &b.rho_p[..n],
        &b.f_d[..n],
    );
    let (dt, theta_max) = (b.dt, b.theta_max);
    let mut clips = 0;
    for k in 0..n {
        let cap = 1.5 * alpha_s[k].max(ALPHA_S_FLOOR) * rho[k];
        let (q, th) = (source[k], theta[k]);
        let sink = diss[k] * th.sqrt() / cap
            + 2.0 * f_d[k]
            + cond[k] / cap
            + (-q).max(0.0) / (cap * th.max(THETA_FLOOR));
        let next = (th + dt * q.max(0.0) / cap) / (1.0 + dt * sink);
        let clip = next > theta_max;
        clips += clip as u64;
        theta[k] = if clip { theta_max } else { next };
    }
    clips
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The update of one parcel as MODEL.md (11) is written above, branch by branch.
    fn reference(b: &ThetaBatch, k: usize, th: f64) -> (f64, bool) {
        let alpha = if b.alpha_s[k] > 1e-12 {
            b.alpha_s[k]
        } else {
            1e-12
        };
        let cap = 1.5 * alpha * b.rho_p[k];
        let q = b.source[k];
        let gain = if q > 0.0 { q } else { 0.0 };
        let loss = if q < 0.0 { -q } else { 0.0 };
        let th_floor = if th > 1e-12 { th } else { 1e-12 };
        let sink = b.dissipation_coefficient[k] * th.sqrt() / cap
            + 2.0 * b.f_d[k]
            + b.conduction_coefficient[k] / cap
            + loss / (cap * th_floor);
        let next = (th + b.dt * gain / cap) / (1.0 + b.dt * sink);
        if next > b.theta_max {
            (b.theta_max, true)
        } else {
            (next, false)
        }
    }

    /// The batch (on the AVX2 path where the processor has it, and on the plain one) is
    /// the reference bit for bit: sources of both signs, Θ from 0 past Θ_max, α_s from
    /// 0 (the floor) to dense, some parcels clipped.
    #[test]
    fn batch_is_the_pointwise_update() {
        let n = 1000;
        let f = |k: usize, a: f64| ((k as f64) * a).sin();
        let alpha_s: Vec<f64> = (0..n)
            .map(|k| {
                if k % 17 == 0 {
                    0.0
                } else {
                    0.3 * f(k, 0.7).abs()
                }
            })
            .collect();
        let source: Vec<f64> = (0..n).map(|k| 5e4 * f(k, 1.3)).collect();
        let diss: Vec<f64> = (0..n).map(|k| 3e3 * f(k, 0.41).abs()).collect();
        let cond: Vec<f64> = (0..n).map(|k| 4e4 * f(k, 0.93).abs()).collect();
        let rho_p = vec![1500.0; n];
        let f_d: Vec<f64> = (0..n).map(|k| 20.0 * (1.0 + f(k, 2.9))).collect();
        let theta0: Vec<f64> = (0..n)
            .map(|k| {
                if k % 23 == 0 {
                    0.0
                } else {
                    1.2 * f(k, 0.17).abs()
                }
            })
            .collect();
        let b = ThetaBatch {
            alpha_s: &alpha_s,
            source: &source,
            conduction_coefficient: &cond,
            dissipation_coefficient: &diss,
            rho_p: &rho_p,
            f_d: &f_d,
            dt: 1e-4,
            theta_max: 1.0,
        };
        let (mut want, mut want_clips) = (theta0.clone(), 0);
        for k in 0..n {
            let (t, c) = reference(&b, k, theta0[k]);
            want[k] = t;
            want_clips += c as u64;
        }
        assert!(
            want_clips > 10 && want_clips < n as u64 / 2,
            "{want_clips} clipped"
        );
        let mut plain = theta0.clone();
        assert_eq!(advance_plain(&b, &mut plain), want_clips);
        let mut dispatched = theta0.clone();
        assert_eq!(advance(&b, &mut dispatched), want_clips);
        for k in 0..n {
            assert_eq!(plain[k].to_bits(), want[k].to_bits(), "parcel {k}");
            assert_eq!(dispatched[k].to_bits(), want[k].to_bits(), "parcel {k}");
        }
        // Every width this processor has, not only the one `advance` takes.
        #[cfg(target_arch = "x86_64")]
        for (w, wide) in [
            (
                crate::platform::simd::Width::Avx2,
                advance_avx2 as unsafe fn(&ThetaBatch, &mut [f64]) -> u64,
            ),
            (crate::platform::simd::Width::Avx512, advance_avx512),
        ] {
            if crate::platform::simd::supports(w) {
                let mut theta = theta0.clone();
                // SAFETY: the processor supports the width (checked).
                assert_eq!(unsafe { wide(&b, &mut theta) }, want_clips, "{w:?}");
                for k in 0..n {
                    assert_eq!(theta[k].to_bits(), want[k].to_bits(), "{w:?}, parcel {k}");
                }
            }
        }
    }

    /// Conduction alone (no production, dissipation or drag) with the neighbours at Θ_nb:
    /// a = b Θ_nb. At any α_s, however small the heat capacity, Θ_p moves towards Θ_nb
    /// and not past it, and at the rate b/C where that is slow: Θ_p − Θ_nb falls by
    /// 1/(1 + Δt b/C) a step. (Taken explicitly the outflow overshoots by Δt b/C − 1,
    /// 4e4 times Θ_nb − Θ_p at α_s = 1e-9 here.)
    #[test]
    fn conduction_relaxes_towards_the_neighbours_without_overshoot() {
        let (theta_nb, b_cond, rho, dt) = (0.3, 5.0, 1500.0, 1e-4);
        for (alpha, theta0) in [
            (1e-9, 0.01),
            (1e-9, 0.9),
            (1e-4, 0.01),
            (0.2, 0.01),
            (0.2, 0.9),
        ] {
            let cap = 1.5 * alpha * rho;
            let b = ThetaBatch {
                alpha_s: &[alpha],
                source: &[b_cond * theta_nb],
                conduction_coefficient: &[b_cond],
                dissipation_coefficient: &[0.0],
                rho_p: &[rho],
                f_d: &[0.0],
                dt,
                theta_max: 1.0,
            };
            let mut theta = [theta0];
            assert_eq!(advance(&b, &mut theta), 0);
            let want = theta_nb + (theta0 - theta_nb) / (1.0 + dt * b_cond / cap);
            assert!(
                (theta[0] - want).abs() <= 1e-15,
                "α {alpha}: {} against {want}",
                theta[0]
            );
            let (lo, hi) = (theta0.min(theta_nb), theta0.max(theta_nb));
            assert!(
                theta[0] >= lo && theta[0] <= hi,
                "α {alpha}: {} outside",
                theta[0]
            );
        }
    }
}
