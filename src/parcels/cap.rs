//! The packing-limit cap on the α_s the gas sees (MODEL.md Section 4: the gas never sees
//! more solids than α_max).
//!
//! Where the domain fixes the pressure somewhere (an outlet), the cap clips:
//! α_c = min(a_c, α_max). In a closed domain that is not enough. The incompressible gas
//! cannot change its total volume there, but a clip removes solids volume from what the
//! gas sees: whenever the clipped excess changes from one step to the next, Σ ∂α_g/∂t is
//! not zero, the pressure equation has no solution, and its projection leaves the
//! difference as a continuity defect. So in a closed domain the cap also keeps the
//! total, with one factor s on every cell below the cap:
//!
//! ```text
//! α_c = min(s a_c, α_max),   Σ α_c = V   (V the parcels' total volume over a cell's)
//! ```
//!
//! f(s) = Σ min(s a_c, α_max) is concave, piecewise linear and increasing, so Newton's
//! method from s₀ = V / Σ a_c (where f(s₀) ≤ V) climbs to the root without passing it
//! and is exact once the set of capped cells stops growing:
//! s ← (V − n α_max) / Σ_{free} a_c, n the cells at the cap. A field with no cell above
//! the cap is left at s₀ a_c after one pass, the bits of the plain rescaling.
//!
//! The excess goes to every cell below the cap in proportion to its solids, as the
//! smoothing's error does (a relative rise of the excess over the free cells' total),
//! not a spill to the neighbours. A cell without
//! solids takes none, so where every cell with solids is at the cap (a field no
//! suspension reaches) the excess has nowhere to go and is clipped as in an open
//! domain.

/// The factor applied to each cell, α_c / a_c, is written to `factor`, so that what
/// the gas sees stays a diagonal linear map of the smoothed field for the pressure
/// force's transpose. Returns how many cells are at the cap.
///
/// `closed = Some((V, Σ a_c))` keeps Σ α_c = V (V < n_cells α_max), given the field's
/// sum as the caller has it; `None` only clips.
pub fn cap(
    alpha: &mut [f64],
    factor: &mut [f64],
    alpha_max: f64,
    closed: Option<(f64, f64)>,
) -> u64 {
    debug_assert_eq!(alpha.len(), factor.len());
    let mut s = 1.0;
    if let Some((total, sum)) = closed {
        debug_assert_eq!(sum, alpha.iter().sum::<f64>());
        if sum > 0.0 {
            s = total / sum;
        }
        // Newton's steps; the capped set only grows, so there are at most as many
        // as cells; the bound stops a set that round-off made flicker. Where no cell
        // reaches the cap at s₀ (its largest a, found in any order, times s₀: the
        // product is monotonic in a), the first step would count none and stop: it is
        // skipped.
        let mut n_prev = 0u64;
        let steps = if largest(alpha) * s > alpha_max {
            64
        } else {
            0
        };
        for _ in 0..steps {
            let (mut free, mut n) = (0.0, 0u64);
            for &a in alpha.iter() {
                if a * s > alpha_max {
                    n += 1;
                } else {
                    free += a;
                }
            }
            if n == n_prev || free <= 0.0 {
                break;
            }
            n_prev = n;
            s = (total - n as f64 * alpha_max) / free;
        }
    }
    let mut n = 0;
    for (a, f) in alpha.iter_mut().zip(factor.iter_mut()) {
        let scaled = *a * s;
        if scaled > alpha_max {
            *f = alpha_max / *a;
            *a = alpha_max;
            n += 1;
        } else {
            *f = s;
            *a = scaled;
        }
    }
    n
}

/// The largest value of `a` (−∞ for none; a NaN is passed over, as the cap's
/// comparisons pass it), four lanes of selects, which the compiler runs vector-wide.
fn largest(a: &[f64]) -> f64 {
    let pick = |m: f64, x: f64| if x > m { x } else { m };
    let mut m = [f64::NEG_INFINITY; 4];
    let blocks = a.chunks_exact(4);
    let rest = blocks.remainder();
    for b in blocks {
        for l in 0..4 {
            m[l] = pick(m[l], b[l]);
        }
    }
    rest.iter()
        .fold(m.into_iter().fold(f64::NEG_INFINITY, pick), |m, &x| {
            pick(m, x)
        })
}

#[cfg(test)]
mod tests {
    use super::cap;

    /// Worked by hand: a = (0.9, 0.5, 0.1, 0.1), α_max = 0.6, V = 1.6. s₀ = 1 caps the
    /// first cell: s₁ = (1.6 − 0.6)/0.7 = 10/7, which caps the second (0.714):
    /// s₂ = (1.6 − 1.2)/0.2 = 2, which caps no more: (0.6, 0.6, 0.2, 0.2).
    #[test]
    fn hand_example() {
        let mut a = [0.9, 0.5, 0.1, 0.1];
        let mut f = [0.0; 4];
        let sum = a.iter().sum();
        let n = cap(&mut a, &mut f, 0.6, Some((1.6, sum)));
        assert_eq!(n, 2);
        let want = [0.6, 0.6, 0.2, 0.2];
        for c in 0..4 {
            assert!((a[c] - want[c]).abs() < 1e-15, "{a:?}");
        }
        assert!((f[0] - 0.6 / 0.9).abs() < 1e-15 && (f[1] - 1.2).abs() < 1e-15);
        assert!((f[2] - 2.0).abs() < 1e-15 && f[2] == f[3]);
        // Open: a clip, and the total is lost.
        let mut a = [0.9, 0.5, 0.1, 0.1];
        assert_eq!(cap(&mut a, &mut f, 0.6, None), 1);
        assert_eq!(a, [0.6, 0.5, 0.1, 0.1]);
        assert_eq!(f, [0.6 / 0.9, 1.0, 1.0, 1.0]);
    }

    /// The largest value, whatever the length and wherever it sits, NaN passed over.
    #[test]
    fn largest_is_the_maximum() {
        assert_eq!(super::largest(&[]), f64::NEG_INFINITY);
        for n in 1..11 {
            for at in 0..n {
                let mut a: Vec<f64> = (0..n).map(|k| 0.1 * k as f64 - 0.5).collect();
                a[at] = 2.0;
                if n > 2 {
                    a[(at + 1) % n] = f64::NAN;
                }
                assert_eq!(super::largest(&a), 2.0, "{n} {at}");
            }
        }
    }

    /// Below the cap the closed-domain cap is the plain rescaling, bit for bit.
    #[test]
    fn no_cell_above_the_cap_is_the_plain_rescaling() {
        let raw: Vec<f64> = (0..500)
            .map(|k| 0.3 * ((k as f64) * 0.37).sin().abs())
            .collect();
        let total = 1.0001 * raw.iter().sum::<f64>();
        let mut a = raw.clone();
        let mut f = vec![0.0; a.len()];
        assert_eq!(
            cap(&mut a, &mut f, 0.63, Some((total, raw.iter().sum()))),
            0
        );
        let s = total / raw.iter().sum::<f64>();
        for c in 0..a.len() {
            assert_eq!(a[c], raw[c] * s);
            assert_eq!(f[c], s);
        }
    }

    /// A dense field with many cells above the cap: nothing above α_max, the total kept
    /// to round-off (≈ n ε of the sum), one factor on every free cell, and each cell's
    /// factor times its input giving its output.
    #[test]
    fn keeps_the_total_and_the_cap() {
        let raw: Vec<f64> = (0..4000)
            .map(|k| 0.05 + 0.8 * ((k as f64) * 0.913).sin().powi(8))
            .collect();
        let total: f64 = raw.iter().sum();
        let mut a = raw.clone();
        let mut f = vec![0.0; a.len()];
        let n = cap(&mut a, &mut f, 0.63, Some((total, raw.iter().sum())));
        let above = raw.iter().filter(|&&x| x > 0.63).count() as u64;
        assert!(
            n > above,
            "the rescaling should cap more cells ({n}, {above} above)"
        );
        let sum: f64 = a.iter().sum();
        assert!((sum - total).abs() < 1e-13 * total, "{sum} vs {total}");
        let s = f.iter().copied().fold(0.0, f64::max);
        assert!(s > 1.0);
        for c in 0..a.len() {
            assert!(a[c] <= 0.63);
            // Two roundings (α_max / a, then × a): within one ulp of α_max.
            assert!((f[c] * raw[c] - a[c]).abs() <= 0.63 * f64::EPSILON);
            if a[c] < 0.63 {
                assert_eq!(f[c], s);
            }
        }
    }
}
