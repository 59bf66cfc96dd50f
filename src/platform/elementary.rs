//! ln and exp written out as fixed sequences of IEEE-754 operations with no branch:
//! the same bits on every processor and at every vector width, so that a loop of
//! them can be compiled for wide vector units (chosen when the program runs) and
//! still give the results of the plain build, bit for bit.
//!
//! The algorithms and coefficients are fdlibm's (`e_log.c`, `e_exp.c`, as in musl and
//! the `libm` crate), both accurate to below one ulp. [`ln`] performs the operations
//! of fdlibm's log for positive normal numbers in the same order, so it returns the
//! same bits (a test checks this against the `libm` crate); the special inputs
//! (0, subnormal, ∞, negative, NaN) are handled by selects at the end rather than by
//! early returns. [`exp`] reduces by the nearest multiple of ln 2 in every case (fdlibm
//! skips the reduction for |x| < ln 2 / 2), so it may differ from fdlibm's by an ulp.
//!
//! Rust never fuses a multiply and an add on its own, so a build with FMA enabled
//! performs the same roundings as one without.
//!
//! [`cbrt_fast`] is the fast path of CORE-MATH's correctly rounded cube root (as in the
//! `libm` crate and Rust's own `f64::cbrt`), with its two fused multiply-adds: where it
//! says it is sure, it returns the correctly rounded cube root, so the bits of
//! `f64::cbrt`; the rare inputs it is not sure of are left to `f64::cbrt`. Compiled
//! for a processor with FMA, a loop of it runs four or eight wide.

// fdlibm's coefficients, as bit patterns (its decimal forms carry more digits than
// a double holds).
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
const LG1: f64 = f64::from_bits(0x3fe5_5555_5555_5593);
const LG2: f64 = f64::from_bits(0x3fd9_9999_9997_fa04);
const LG3: f64 = f64::from_bits(0x3fd2_4924_9422_9359);
const LG4: f64 = f64::from_bits(0x3fcc_71c5_1d8e_78af);
const LG5: f64 = f64::from_bits(0x3fc7_4664_96cb_03de);
const LG6: f64 = f64::from_bits(0x3fc3_9a09_d078_c69f);
const LG7: f64 = f64::from_bits(0x3fc2_f112_df3e_5244);

const INV_LN2: f64 = f64::from_bits(0x3ff7_1547_652b_82fe);
const P1: f64 = f64::from_bits(0x3fc5_5555_5555_553e);
const P2: f64 = f64::from_bits(0xbf66_c16c_16be_bd93);
const P3: f64 = f64::from_bits(0x3f11_566a_af25_de2c);
const P4: f64 = f64::from_bits(0xbebb_bd41_c5d2_6bf1);
const P5: f64 = f64::from_bits(0x3e66_3769_72be_a4d0);

/// 2⁵², whose ulp is 1: adding it to a small integer-valued double puts the integer
/// in the low bits of the mantissa.
const TWO52: f64 = 4_503_599_627_370_496.0;
const TWO54: f64 = 18_014_398_509_481_984.0;

/// Natural logarithm, below one ulp of error; ln 0 = −∞, ln x = NaN for x < 0 or NaN,
/// ln ∞ = ∞, subnormals included.
#[inline(always)]
pub fn ln(x: f64) -> f64 {
    // A subnormal is scaled into the normal range first (as fdlibm does).
    let subnormal = x < f64::MIN_POSITIVE;
    let xs = if subnormal { x * TWO54 } else { x };
    // x = 2^k (1 + f) with 1 + f in [√2/2, √2): the mantissa's high word is offset so
    // that the exponent field carries into k exactly where 1 + f passes √2.
    let bits = xs.to_bits().wrapping_add((0x3ff0_0000 - 0x3fe6_a09e) << 32);
    let kbiased = bits >> 52; // k + 1023
    // k as a double without an integer-to-float conversion (which wide vector units
    // lack for 64-bit integers): the integer placed in the mantissa of 2⁵².
    let k = f64::from_bits(kbiased | TWO52.to_bits())
        - TWO52
        - 1023.0
        - if subnormal { 54.0 } else { 0.0 };
    let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) + (0x3fe6_a09e << 32));
    let f = m - 1.0;
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let r = t2 + t1;
    let y = s * (hfsq + r) + k * LN2_LO - hfsq + f + k * LN2_HI;
    if x == 0.0 {
        f64::NEG_INFINITY
    } else if x < 0.0 || x.is_nan() {
        f64::NAN
    } else if x == f64::INFINITY {
        x
    } else {
        y
    }
}

/// e^x, below one ulp of error for x in [−708, 709]; 0 below −708.39 (where e^x
/// would be subnormal), ∞ above 709.78, NaN for NaN.
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    // x = k ln 2 + r with k the nearest integer to x / ln 2, |r| ≤ ln 2 / 2; k ln2_hi
    // is exact for |k| < 2¹¹.
    let xc = x.clamp(-745.0, 710.0);
    let kf = (xc * INV_LN2).round_ties_even();
    let hi = xc - kf * LN2_HI;
    let lo = kf * LN2_LO;
    let r = hi - lo;
    let rr = r * r;
    let c = r - rr * (P1 + rr * (P2 + rr * (P3 + rr * (P4 + rr * P5))));
    let y = 1.0 + (r * c / (2.0 - c) - lo + hi);
    // 2^k in two factors, each a normal power of two for k in [−1074, 1024].
    let k1 = (kf * 0.5).round_ties_even();
    let two_k1 = f64::from_bits((k1 + (TWO52 + 1023.0)).to_bits() << 52);
    let two_k2 = f64::from_bits((kf - k1 + (TWO52 + 1023.0)).to_bits() << 52);
    let e = y * two_k1 * two_k2;
    if x < -708.396_418_532_264 {
        0.0
    } else if x > 709.782_712_893_384 {
        f64::INFINITY
    } else if x.is_nan() {
        x
    } else {
        e
    }
}

// CORE-MATH's cube root (`cbrt.c`, Alexei Sibidanov; as ported to the `libm` crate):
// 2^(1/3), 2^(2/3); the cubic c0 + c1 z + c2 z² + c3 z³ near z^(1/3) on [1, 2];
// 1/3 and 2/9 of the cubic Newton correction.
const CBRT_2: f64 = f64::from_bits(0x3ff4_28a2_f98d_728b);
const CBRT_4: f64 = f64::from_bits(0x3ff9_65fe_a53d_6e3d);
const CB0: f64 = f64::from_bits(0x3fe1_b0ba_bccf_ef9c);
const CB1: f64 = f64::from_bits(0x3fe2_c9a3_e94d_1da5);
const CB2: f64 = f64::from_bits(0xbfc4_dc30_b1a1_ddba);
const CB3: f64 = f64::from_bits(0x3f97_a8d3_e4ec_9b07);
const CU0: f64 = f64::from_bits(0x3fd5_5555_5555_5555);
const CU1: f64 = f64::from_bits(0x3fcc_71c7_1c71_c71c);
/// 2⁻⁵³, 2⁻⁵², 2⁻⁷⁵.
const TWO_M53: f64 = f64::from_bits(0x3ca0_0000_0000_0000);
const TWO_M52: f64 = f64::from_bits(0x3cb0_0000_0000_0000);
const TWO_M75: f64 = f64::from_bits(0x3b40_0000_0000_0000);

/// The cube root of `x` and whether it is sure: where the flag is true the value is
/// the correctly rounded cube root (what `f64::cbrt` returns, bit for bit); where it
/// is false (x subnormal, ∞ or NaN, an exact cube, or a cube root within 2⁻⁷⁵ of a
/// rounding boundary) the value is to be thrown away. ±0 are sure. No branch: the
/// operations of CORE-MATH's fast path in its order, then selects.
#[inline(always)]
pub fn cbrt_fast(x: f64) -> (f64, bool) {
    let hx = x.to_bits();
    let mant = hx & 0x000f_ffff_ffff_ffff;
    let sign = hx >> 63;
    let e = (hx >> 52) & 0x7ff;
    // Zero, subnormal, ∞ and NaN: e = 0 or e = 0x7ff.
    let special = ((e + 1) & 0x7ff) < 2;
    // x = 2^(3 et + it − 4095) × 1.mant, 0 ≤ it < 3: e + 3072 < 2¹⁶, where its
    // quotient by 3 is (e × 43691) >> 17, exactly.
    let eb = e + 3072;
    let et = (eb * 43_691) >> 17;
    let it = eb - 3 * et;
    let cvt1 = mant | (0x3ff << 52);
    // zz = ±2^it × 1.mant in [1, 8), z = 1.mant in [1, 2).
    let zz = f64::from_bits((cvt1 + (it << 52)) | (sign << 63));
    let scale = if it == 0 {
        1.0
    } else if it == 1 {
        CBRT_2
    } else {
        CBRT_4
    };
    let isc = f64::from_bits(scale.to_bits() | (sign << 63));
    let z = f64::from_bits(cvt1);
    let r = 1.0 / z;
    // r / 2^it with the sign of x: 1/zz.
    let inv = if it == 0 {
        1.0
    } else if it == 1 {
        0.5
    } else {
        0.25
    };
    let rr = r * f64::from_bits(f64::to_bits(inv) | (sign << 63));
    let z2 = z * z;
    let c0 = CB0 + z * CB1;
    let c2 = CB2 + z * CB3;
    let mut y = c0 + z2 * c2;
    let y2 = y * y;
    let h = y2 * (y * r) - 1.0;
    y -= (h * y) * (CU0 - CU1 * h);
    y *= isc;
    // One Newton step with y³ to about 106 bits (two fused multiply-adds).
    let y2 = y * y;
    let y2l = y.mul_add(y, -y2);
    let y3 = y2 * y;
    let y3l = y.mul_add(y2, -y3) + y * y2l;
    let h = ((y3 - zz) + y3l) * rr;
    let dy = h * (y * CU0);
    let y1 = y - dy;
    let dy = (y - y1) - dy;
    let ady = dy.abs();
    let near_boundary =
        (ady - TWO_M53).abs() < TWO_M75 || (ady - (TWO_M52 + TWO_M53)).abs() < TWO_M75;
    let cvt3 = y1
        .to_bits()
        .wrapping_add(((et as u32).wrapping_sub(342).wrapping_sub(1023) as u64) << 52);
    // An exact or nearly exact cube: CORE-MATH's last, rare, check.
    let m0 = cvt3 << 30;
    let exact = (m0 ^ (m0 >> 63)) <= 1 << 30;
    let zero = x == 0.0;
    let sure = zero || !(special || near_boundary || exact);
    (if zero { x } else { f64::from_bits(cvt3) }, sure)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between two finite doubles of one sign.
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    /// Log-spaced points over [10^lo, 10^hi], and a deterministic scatter between.
    fn points(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
        (0..n).map(move |k| {
            let t = (k as f64 + 0.5 * ((k * 7919 % 1000) as f64 / 1000.0)) / n as f64;
            10f64.powf(lo + (hi - lo) * t)
        })
    }

    /// ln is fdlibm's log bit for bit on positive numbers, normal and subnormal
    /// (the `libm` crate is an independent Rust port of it), so below one ulp.
    #[test]
    fn ln_is_fdlibm_log() {
        let mut n = 0;
        for x in points(-320.0, 308.0, 400_000)
            .chain([
                1.0,
                2.0,
                0.5,
                std::f64::consts::SQRT_2,
                std::f64::consts::FRAC_1_SQRT_2,
            ])
            .chain([f64::MIN_POSITIVE, 5e-324, f64::MAX, 1.0 - f64::EPSILON])
        {
            assert_eq!(ln(x).to_bits(), libm::log(x).to_bits(), "ln {x:e}");
            n += 1;
        }
        assert!(n > 400_000);
        assert_eq!(ln(0.0), f64::NEG_INFINITY);
        assert_eq!(ln(-0.0), f64::NEG_INFINITY);
        assert_eq!(ln(f64::INFINITY), f64::INFINITY);
        assert!(ln(-1.0).is_nan() && ln(f64::NAN).is_nan() && ln(f64::NEG_INFINITY).is_nan());
    }

    /// cbrt_fast, where it is sure, is the correctly rounded cube root: the bits of
    /// the `libm` crate's (CORE-MATH's) and of `f64::cbrt`, over every exponent, both
    /// signs, and a deterministic scatter of mantissas; the inputs it is not sure of are
    /// few (a failure to be sure costs only speed, a wrong sure value fails here).
    #[test]
    fn cbrt_fast_is_the_correctly_rounded_cube_root() {
        let (mut sure, mut unsure) = (0u64, 0u64);
        let mut check = |x: f64| {
            let (c, ok) = cbrt_fast(x);
            if ok {
                assert_eq!(c.to_bits(), libm::cbrt(x).to_bits(), "cbrt {x:e}");
                assert_eq!(c.to_bits(), x.cbrt().to_bits(), "cbrt {x:e}");
                sure += 1;
            } else {
                unsure += 1;
            }
        };
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for e in 1..0x7ffu64 {
            for _ in 0..400 {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let bits = (e << 52) | (state >> 12);
                check(f64::from_bits(bits));
                check(-f64::from_bits(bits));
            }
        }
        // The volume fractions over α_max that g0 takes, densely.
        for x in points(-12.0, 0.0, 400_000) {
            check(x);
        }
        for x in [1.0, 8.0, 0.125, 27.0, 2.0, 0.5, f64::MIN_POSITIVE, f64::MAX] {
            check(x);
        }
        eprintln!("cbrt_fast: {sure} sure, {unsure} left to f64::cbrt");
        assert!(unsure * 1000 < sure, "{unsure} unsure of {sure}");
        assert_eq!(cbrt_fast(0.0), (0.0, true));
        assert_eq!(cbrt_fast(-0.0).0.to_bits(), (-0.0f64).to_bits());
        for x in [5e-324, 1e-310, f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            assert!(!cbrt_fast(x).1, "{x:e} is not for the fast path");
        }
        // Exact cubes go to the slow path, which rounds them exactly.
        assert!(!cbrt_fast(8.0).1 && !cbrt_fast(0.125).1);
    }

    /// exp within one ulp of the platform's (correctly rounded in nearly all cases)
    /// exp over its whole normal range, and within one ulp of fdlibm's (libm crate).
    #[test]
    fn exp_is_within_an_ulp() {
        let mut worst = (0, 0);
        let n = 200_000;
        for k in 0..n {
            let x = -708.0 + 1417.0 * (k as f64 + 0.37) / n as f64;
            let e = exp(x);
            worst.0 = worst.0.max(ulps(e, x.exp()));
            worst.1 = worst.1.max(ulps(e, libm::exp(x)));
        }
        for x in points(-300.0, 0.0, 100_000) {
            for x in [x, -x] {
                worst.0 = worst.0.max(ulps(exp(x), x.exp()));
                worst.1 = worst.1.max(ulps(exp(x), libm::exp(x)));
            }
        }
        eprintln!("exp: worst {worst:?} ulps against std and libm");
        assert!(worst.0 <= 1 && worst.1 <= 1, "worst ulps {worst:?}");
        assert_eq!(exp(0.0), 1.0);
        assert!(ulps(exp(1.0), std::f64::consts::E) <= 1);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp(-800.0), 0.0);
        assert_eq!(exp(710.0), f64::INFINITY);
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert!(exp(f64::NAN).is_nan());
        // The edges of the normal range.
        assert!(ulps(exp(709.78), 709.78f64.exp()) <= 1);
        assert!(ulps(exp(-708.39), (-708.39f64).exp()) <= 1);
    }
}
