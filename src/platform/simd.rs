//! The vector width of the few loops compiled more than once, chosen when the program
//! runs: AVX-512 where the processor has it, else AVX2, else the build's baseline.
//!
//! Each such loop is one `#[inline(always)]` body compiled into a function per width
//! (`#[target_feature]`) by [`crate::by_width!`], and every width performs the same IEEE
//! operations in the same order (`docs/THREADS.md`, "The same numbers on any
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

/// Whether this processor has each of `extra` (the features a kernel needs beyond its
/// width, as [`crate::by_width!`] names them). Known names only: any other is a
/// programming error.
#[inline]
pub fn has_all(extra: &[&str]) -> bool {
    extra.iter().all(|&f| match f {
        #[cfg(target_arch = "x86_64")]
        "fma" => std::arch::is_x86_feature_detected!("fma"),
        #[cfg(not(target_arch = "x86_64"))]
        "fma" => false,
        other => panic!("by_width!: no detection for the feature {other}"),
    })
}

/// One loop body compiled at every vector width, and the function that runs the widest
/// the processor has. Given the body `plain` (an `#[inline(always)]` function or
/// method, written for the build's baseline), it defines `name` (the dispatcher, with
/// the doc comment given) and `name_avx2`, `name_avx512` (the body compiled with
/// `#[target_feature]`, private, so that the module's tests can run every width the
/// processor has against `plain`). `extra "fma"` adds a feature to both wide versions and takes
/// them only where the processor has those too; `else` names the body the baseline and
/// the processors without the extras run, if not `plain`.
///
/// ```ignore
/// by_width! {
///     /// Advances the batch by one step.
///     pub fn advance(b: &Batch, theta: &mut [f64]) -> u64 = advance_plain;
///     advance_avx2, advance_avx512
/// }
/// ```
///
/// Methods take `&self` or `self` as the first parameter, written as such.
#[macro_export]
macro_rules! by_width {
    // A free function.
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $plain:ident;
        $avx2:ident, $avx512:ident $(; extra $feat:literal)? $(; else $base:ident)?
    ) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            if $crate::platform::simd::has_all(&[$($feat)?]) {
                match $crate::platform::simd::width() {
                    // SAFETY: `width` gives the widths the processor supports, and
                    // `has_all` the extra features.
                    $crate::platform::simd::Width::Avx512 => return unsafe { $avx512($($arg),*) },
                    $crate::platform::simd::Width::Avx2 => return unsafe { $avx2($($arg),*) },
                    $crate::platform::simd::Width::Plain => {}
                }
            }
            $crate::by_width!(@call $plain $($base)?; $($arg),*)
        }
        /// The dispatcher's body compiled for AVX-512 (F, DQ, VL).
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f,avx512dq,avx512vl")]
        $(#[target_feature(enable = $feat)])?
        fn $avx512($($arg: $ty),*) $(-> $ret)? {
            $plain($($arg),*)
        }
        /// The dispatcher's body compiled for AVX2 (without FMA unless named: Rust fuses
        /// no multiply and add by itself).
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        $(#[target_feature(enable = $feat)])?
        fn $avx2($($arg: $ty),*) $(-> $ret)? {
            $plain($($arg),*)
        }
    };
    // A method taking `&self`.
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident(&self $(, $arg:ident: $ty:ty)* $(,)?) $(-> $ret:ty)? = $plain:ident;
        $avx2:ident, $avx512:ident $(; extra $feat:literal)? $(; else $base:ident)?
    ) => {
        $(#[$meta])*
        $vis fn $name(&self $(, $arg: $ty)*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            if $crate::platform::simd::has_all(&[$($feat)?]) {
                match $crate::platform::simd::width() {
                    // SAFETY: as for a free function.
                    $crate::platform::simd::Width::Avx512 => return unsafe { self.$avx512($($arg),*) },
                    $crate::platform::simd::Width::Avx2 => return unsafe { self.$avx2($($arg),*) },
                    $crate::platform::simd::Width::Plain => {}
                }
            }
            $crate::by_width!(@call_method self, $plain $($base)?; $($arg),*)
        }
        /// The dispatcher's body compiled for AVX-512 (F, DQ, VL).
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f,avx512dq,avx512vl")]
        $(#[target_feature(enable = $feat)])?
        fn $avx512(&self $(, $arg: $ty)*) $(-> $ret)? {
            self.$plain($($arg),*)
        }
        /// The dispatcher's body compiled for AVX2.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        $(#[target_feature(enable = $feat)])?
        fn $avx2(&self $(, $arg: $ty)*) $(-> $ret)? {
            self.$plain($($arg),*)
        }
    };
    (@call $plain:ident; $($arg:ident),*) => { $plain($($arg),*) };
    (@call $plain:ident $base:ident; $($arg:ident),*) => { $base($($arg),*) };
    (@call_method $s:tt, $plain:ident; $($arg:ident),*) => { $s.$plain($($arg),*) };
    (@call_method $s:tt, $plain:ident $base:ident; $($arg:ident),*) => { $s.$base($($arg),*) };
}

/// An instruction-set extension this build may have been compiled to use beyond
/// x86-64's baseline: its `target_feature` name, whether the build uses it, whether the
/// processor running the program has it.
#[derive(Debug, Clone, Copy)]
pub struct BuildFeature {
    pub name: &'static str,
    pub built: bool,
    pub present: bool,
}

/// The extensions the default build can be compiled to use (it is compiled for the
/// processor it is built on, `.cargo/config.toml`), each with whether the build uses it
/// and whether this processor has it. A binary taken to a processor without one of
/// them would die of an illegal instruction at its first use.
///
/// Read from `cpuid` (and, for the AVX registers, whether the operating system saves
/// them, `xgetbv`) rather than with `is_x86_feature_detected!`, which a build with the
/// feature answers at compile time.
#[cfg(target_arch = "x86_64")]
pub fn build_features() -> [BuildFeature; 18] {
    use std::arch::x86_64::{__cpuid, __cpuid_count};
    let bit = |reg: u32, b: u32| reg >> b & 1 == 1;
    let l1 = __cpuid(1);
    let l7 = if __cpuid(0).eax >= 7 {
        __cpuid_count(7, 0).ebx
    } else {
        0
    };
    let ext = if __cpuid(0x8000_0000).eax >= 0x8000_0001 {
        __cpuid(0x8000_0001).ecx
    } else {
        0
    };
    // The registers the operating system saves: SSE and AVX state (bits 1, 2), and the
    // AVX-512 state (bits 5–7).
    let xcr0 = if bit(l1.ecx, 27) {
        // SAFETY: `xgetbv` exists where cpuid's OSXSAVE bit is set, as it is here.
        unsafe { xgetbv0() }
    } else {
        0
    };
    let avx = xcr0 & 0b110 == 0b110;
    let avx512 = avx && xcr0 & 0b1110_0000 == 0b1110_0000;
    // A row: the feature's name, the register and bit of `cpuid` that say the processor
    // has it, and whether the operating system saves the registers it needs.
    macro_rules! row {
        ($name:literal, $reg:expr, $bit:literal, $os:expr) => {
            BuildFeature {
                name: $name,
                built: cfg!(target_feature = $name),
                present: bit($reg, $bit) && $os,
            }
        };
    }
    [
        row!("sse3", l1.ecx, 0, true),
        row!("ssse3", l1.ecx, 9, true),
        row!("sse4.1", l1.ecx, 19, true),
        row!("sse4.2", l1.ecx, 20, true),
        row!("popcnt", l1.ecx, 23, true),
        row!("movbe", l1.ecx, 22, true),
        row!("lzcnt", ext, 5, true),
        row!("bmi1", l7, 3, true),
        row!("bmi2", l7, 8, true),
        row!("avx", l1.ecx, 28, avx),
        row!("f16c", l1.ecx, 29, avx),
        row!("fma", l1.ecx, 12, avx),
        row!("avx2", l7, 5, avx),
        row!("avx512f", l7, 16, avx512),
        row!("avx512dq", l7, 17, avx512),
        row!("avx512cd", l7, 28, avx512),
        row!("avx512bw", l7, 30, avx512),
        row!("avx512vl", l7, 31, avx512),
    ]
}

/// XCR0, the register states the operating system saves.
///
/// # Safety
/// Only where cpuid's OSXSAVE bit is set.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "xsave")]
unsafe fn xgetbv0() -> u64 {
    // SAFETY: the caller's condition.
    unsafe { std::arch::x86_64::_xgetbv(0) }
}

/// Whether this processor runs this build; where it does not, writes to `err` which
/// extensions it lacks and how to build a binary it runs. Called first thing, and
/// kept to byte writes (no formatting or collection code of this crate, which the
/// compiler may give the very instructions missing).
pub fn check_processor(err: &mut dyn std::io::Write) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        report_missing(&build_features(), err)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = err;
        true
    }
}

/// Whether every feature the build uses is present; where not, the error message.
fn report_missing(features: &[BuildFeature], err: &mut dyn std::io::Write) -> bool {
    if features.iter().all(|f| !f.built || f.present) {
        return true;
    }
    let _ = err.write_all(b"error: this ddpm was built for a processor with");
    let mut sep: &[u8] = b" ";
    for f in features.iter().filter(|f| f.built && !f.present) {
        let _ = err.write_all(sep);
        let _ = err.write_all(f.name.as_bytes());
        sep = b", ";
    }
    let _ = err.write_all(
        b", which this one lacks (the default build is compiled for the processor it is \
          built on). Build it on this machine (cargo build --release), or build a binary \
          for any x86-64 processor from 2009 on: \
          RUSTFLAGS=\"-C target-cpu=x86-64-v2\" cargo build --release\n",
    );
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The processor the tests run on is the one the build is for, so it has every
    /// extension the build uses: a wrong `cpuid` bit for one it has fails here.
    #[test]
    fn this_processor_runs_this_build() {
        let mut err = Vec::new();
        assert!(
            check_processor(&mut err),
            "{}",
            String::from_utf8_lossy(&err)
        );
        assert!(err.is_empty());
    }

    /// Where the build does not use an extension, `is_x86_feature_detected!` asks the
    /// processor when the program runs: the two readings agree.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn detection_agrees_with_std_where_std_asks_the_processor() {
        for f in build_features().iter().filter(|f| !f.built) {
            macro_rules! detected {
                ($($name:tt),*) => {
                    match f.name {
                        $($name => std::arch::is_x86_feature_detected!($name),)*
                        other => panic!("no detection for {other}"),
                    }
                };
            }
            let std = detected!(
                "sse3", "ssse3", "sse4.1", "sse4.2", "popcnt", "movbe", "lzcnt", "bmi1", "bmi2",
                "avx", "f16c", "fma", "avx2", "avx512f", "avx512dq", "avx512cd", "avx512bw",
                "avx512vl"
            );
            assert_eq!(f.present, std, "{}", f.name);
        }
    }

    /// The message names the extensions the build uses and the processor lacks, and no
    /// other, and says how to build a binary that runs.
    #[test]
    fn the_message_names_what_is_missing() {
        let f = |name, built, present| BuildFeature {
            name,
            built,
            present,
        };
        let mut err = Vec::new();
        let table = [
            f("avx2", true, false),
            f("sse4.2", true, true),
            f("avx512f", false, false),
            f("fma", true, false),
        ];
        assert!(!report_missing(&table, &mut err));
        let text = String::from_utf8(err).unwrap();
        assert!(
            text.starts_with("error: this ddpm was built for a processor with avx2, fma, which"),
            "{text}"
        );
        assert!(
            !text.contains("sse4.2") && !text.contains("avx512f"),
            "{text}"
        );
        assert!(text.contains("RUSTFLAGS=\"-C target-cpu=x86-64-v2\" cargo build --release\n"));
        let mut err = Vec::new();
        assert!(report_missing(&table[1..3], &mut err));
        assert!(err.is_empty());
    }
}
