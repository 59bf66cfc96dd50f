//! The vector width of the few loops compiled more than once, chosen when the program
//! runs: AVX-512 where the processor has it, else AVX2, else the build's baseline.
//!
//! Each such loop is one `#[inline(always)]` body compiled into a function per width
//! (`#[target_feature]`), and every width performs the same IEEE operations in the same
//! order (ARCHITECTURE.md, "Processor features, and the same numbers on any
//! processor"), so the choice changes the speed and not a bit of the results.

/// A vector width the processor supports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Width {
    /// The build's own target: the processor it was built on by default, two f64 a
    /// register for a portable build (`x86-64-v2`, `.cargo/config.toml`).
    Plain,
    /// Four f64 a register.
    Avx2,
    /// Eight f64 a register (AVX-512 F, DQ and VL).
    Avx512,
}

/// Whether this processor supports `w` (the detection is cached by `std`).
#[inline]
pub fn supports(w: Width) -> bool {
    match w {
        Width::Plain => true,
        #[cfg(target_arch = "x86_64")]
        Width::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
        #[cfg(target_arch = "x86_64")]
        Width::Avx512 => {
            std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512dq")
                && std::arch::is_x86_feature_detected!("avx512vl")
        }
        #[cfg(not(target_arch = "x86_64"))]
        _ => false,
    }
}

/// The widest [`Width`] this processor supports, found once (the loops ask for it a
/// batch of parcels at a time).
#[inline]
pub fn width() -> Width {
    static WIDTH: std::sync::OnceLock<Width> = std::sync::OnceLock::new();
    *WIDTH.get_or_init(|| {
        [Width::Avx512, Width::Avx2]
            .into_iter()
            .find(|&w| supports(w))
            .unwrap_or(Width::Plain)
    })
}
