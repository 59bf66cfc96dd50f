//! Counter-based random streams: every stream is keyed by (seed, purpose, counter), so
//! the numbers a parcel or a step draws do not depend on the order or the thread in
//! which other draws happen.

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::{Rng, SeedableRng};

/// What a stream is drawn for; part of its key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    InitialPositions = 1,
    Injection = 2,
}

/// A stream of uniform numbers in [0, 1).
pub struct Stream(Xoshiro256PlusPlus);

impl Stream {
    pub fn new(seed: u64, purpose: Purpose, counter: u64) -> Self {
        // SplitMix64-style mixing of the key into one 64-bit seed.
        let mut z = seed
            ^ (purpose as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ counter.wrapping_mul(0xD1B5_4A32_D192_ED03);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        Stream(Xoshiro256PlusPlus::seed_from_u64(z ^ (z >> 31)))
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_distinct_and_uniform() {
        let a: Vec<f64> = (0..5)
            .map({
                let mut s = Stream::new(7, Purpose::Injection, 3);
                move |_| s.uniform()
            })
            .collect();
        let b: Vec<f64> = (0..5)
            .map({
                let mut s = Stream::new(7, Purpose::Injection, 3);
                move |_| s.uniform()
            })
            .collect();
        assert_eq!(a, b);
        let mut c = Stream::new(7, Purpose::Injection, 4);
        assert_ne!(a[0], c.uniform());
        let mut s = Stream::new(1, Purpose::InitialPositions, 0);
        let n = 100_000;
        let mean = (0..n).map(|_| s.uniform()).sum::<f64>() / n as f64;
        // Standard error of the mean of U(0,1) over 1e5 draws: 0.29/316 = 9e-4.
        assert!((mean - 0.5).abs() < 4e-3, "{mean}");
    }
}
