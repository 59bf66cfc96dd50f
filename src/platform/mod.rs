//! The platform under the physics: what depends on the processor and the thread pool,
//! written once, so that a physics file shows only its physics.
//!
//! - [`simd`]: the vector width chosen when the program runs, the processor check at
//!   start-up, and [`crate::by_width!`], which compiles one loop body at every width
//!   (plain, AVX2, AVX-512) and dispatches to the widest the processor has.
//! - [`elementary`]: ln, exp and the cube root written as fixed sequences of IEEE
//!   operations, the same bits at every vector width.
//! - [`threads`]: a second worker of the pool kept awake through a step's serial
//!   stretches, and work run beside a serial stage.
//!
//! Threading and bit-reproducibility are described in `docs/THREADS.md`.

pub mod elementary;
pub mod simd;
pub mod threads;
