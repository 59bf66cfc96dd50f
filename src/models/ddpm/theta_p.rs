//! The transported parcel granular temperature, MODEL.md equation (11), one step for a
//! batch of parcels: sources explicit from the grid, the sinks γ ∝ Θ^{3/2} and
//! φ_gs = −3K_gsΘ (per unit 1.5 α ρ: −2 F_D Θ) implicit in Θ_p, and a negative net
//! source implicit too, so that Θ_p stays ≥ 0:
//!
//! ```text
//! C = 1.5 max(α_s, 1e-12) ρ_p
//! S = c_γ √Θ / C + 2 F_D + max(−q, 0) / (C max(Θ, 1e-12))
//! Θ ← min((Θ + Δt max(q, 0) / C) / (1 + Δt S), Θ_max)
//! ```
//!
//! with q = production + conduction and c_γ the dissipation coefficient of the parcel's
//! cell. Five divisions and a square root a parcel, independent from parcel to parcel:
//! where the processor has AVX2 the loop runs four parcels wide (the same IEEE
//! operations in the same order, so the same bits, as the plain loop).

/// What the update of a batch reads, per parcel (the grid values gathered at the
/// parcel's cell stencil).
pub struct ThetaBatch<'a> {
    pub alpha_s: &'a [f64],
    /// q: the production and the conduction, W/m³.
    pub source: &'a [f64],
    pub dissipation_coefficient: &'a [f64],
    pub rho_p: &'a [f64],
    pub f_d: &'a [f64],
    pub dt: f64,
    pub theta_max: f64,
}

/// Advances the batch's Θ_p by one step; returns how many reached Θ_max (clipped).
pub fn advance(b: &ThetaBatch, theta: &mut [f64]) -> u64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports AVX2, checked just above.
        return unsafe { advance_avx2(b, theta) };
    }
    advance_plain(b, theta)
}

/// [`advance`] compiled for AVX2 (no FMA: Rust fuses no multiply and add by itself).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn advance_avx2(b: &ThetaBatch, theta: &mut [f64]) -> u64 {
    advance_plain(b, theta)
}

/// [`advance`] for the build's baseline target.
#[inline(always)]
fn advance_plain(b: &ThetaBatch, theta: &mut [f64]) -> u64 {
    let n = theta.len();
    let (alpha_s, source, diss, rho, f_d) = (
        &b.alpha_s[..n],
        &b.source[..n],
        &b.dissipation_coefficient[..n],
        &b.rho_p[..n],
        &b.f_d[..n],
    );
    let (dt, theta_max) = (b.dt, b.theta_max);
    let mut clips = 0;
    for k in 0..n {
        let cap = 1.5 * alpha_s[k].max(1e-12) * rho[k];
        let (q, th) = (source[k], theta[k]);
        let sink = diss[k] * th.sqrt() / cap + 2.0 * f_d[k] + (-q).max(0.0) / (cap * th.max(1e-12));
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
    }
}
