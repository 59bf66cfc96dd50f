//! The built-in cases, embedded in the binary.

/// A case shipped with the binary (and as `cases/NAME/case.toml`).
#[derive(Debug, Clone, Copy)]
pub struct Builtin {
    pub name: &'static str,
    pub summary: &'static str,
    pub text: &'static str,
}

macro_rules! builtin {
    ($name:literal, $summary:literal) => {
        Builtin {
            name: $name,
            summary: $summary,
            text: include_str!(concat!("../../../cases/", $name, "/case.toml")),
        }
    };
}

/// The built-in cases; the first is the default of `ddpm run`.
pub fn builtin() -> &'static [Builtin] {
    const CASES: &[Builtin] = &[
        builtin!(
            "riser-short",
            "CASES.md C: the short riser (DDPM transport-full at 0.01, 1 s), prints the three measures"
        ),
        builtin!(
            "taylor-green",
            "Taylor–Green vortex decay on a periodic square; compares with the analytic decay"
        ),
        builtin!(
            "poiseuille",
            "plane Poiseuille flow between walls held at a superficial velocity; analytic profile and G"
        ),
        builtin!(
            "channel-inlet-outlet",
            "developing laminar flow from a velocity inlet to a pressure outlet"
        ),
        builtin!(
            "riser-drag-only",
            "DDPM periodic riser (CASES.md A at 0.01) with drag only: clusters form without KTGF"
        ),
        builtin!(
            "study-a-ddpm-0.01",
            "study run: the improved DDPM (transport-full, second-order time stepping) at an overall solids volume fraction of 0.01"
        ),
        builtin!(
            "study-a-ddpm-0.02",
            "study run: the improved DDPM (transport-full, second-order time stepping) at an overall solids volume fraction of 0.02"
        ),
        builtin!(
            "study-a-ddpm-0.03",
            "study run: the improved DDPM (transport-full, second-order time stepping) at an overall solids volume fraction of 0.03"
        ),
        builtin!(
            "study-a-ddpm-0.04",
            "study run: the improved DDPM (transport-full, second-order time stepping) at an overall solids volume fraction of 0.04"
        ),
        builtin!(
            "study-a-ddpm-0.05",
            "study run: the improved DDPM (transport-full, second-order time stepping) at an overall solids volume fraction of 0.05"
        ),
        builtin!(
            "study-a-ddpm-0.01-algebraic-pressure",
            "study run: the DDPM variant algebraic-pressure at an overall solids volume fraction of 0.01"
        ),
        builtin!(
            "study-a-ddpm-0.01-transport-pressure",
            "study run: the DDPM variant transport-pressure at an overall solids volume fraction of 0.01"
        ),
        builtin!(
            "study-a-ddpm-0.01-first-order",
            "study run: the improved DDPM at 0.01 with first-order (BDF1) time stepping, against study-a-ddpm-0.01 (second order)"
        ),
        builtin!(
            "riser-ktgf",
            "the improved DDPM (transported Θ, full KTGF stress) on the periodic riser of CASES.md A at 0.01"
        ),
        builtin!(
            "riser-0.01-long-step",
            "CASES.md A at 0.01 (DDPM transport-full, 20 s) at its longest converged step: 3e-4 s, the gas seeing the parcels half a step ahead"
        ),
    ];
    CASES
}

/// Finds a built-in case by name.
pub fn find_builtin(name: &str) -> Option<&'static Builtin> {
    builtin().iter().find(|b| b.name == name)
}
