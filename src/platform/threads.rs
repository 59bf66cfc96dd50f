//! The thread tricks of a step, in one place: a second worker of the rayon pool kept
//! awake through the step ([`awake`]), so that the step's parallel loops do not wait
//! for a sleeping worker to be woken after each serial stretch; and work run beside a
//! serial stage on a thread it would leave idle ([`beside`]).

/// Runs `f` with a second thread of the pool kept awake until it returns.
///
/// A step has serial stretches between its parallel loops (the pressure solve, the
/// smoothing, the grid loops of the gas) long enough for an idle rayon worker to go to
/// sleep, which it does after some 32 fruitless looks for work; the next loop then
/// waits until the worker is woken, and under a hypervisor a sleeping virtual processor
/// takes tens of microseconds to wake. The study's riser on two threads (`perf stat`
/// of `ddpm bench`) switched its threads out 14 times a step, 3 times with this. Here a job beside `f` takes whatever work `f`'s
/// loops offer (`rayon::yield_now`) and otherwise yields the processor to any other
/// runnable thread, until `f` is done. With one thread it runs after `f` and returns
/// at once; with more than two, the others sleep as before.
///
/// The results do not depend on it where no result depends on which thread runs a
/// chunk, as in the models. It cannot deadlock `f`: the job is the oldest in its
/// worker's queue, and a thief takes the oldest first, so it is taken before any of
/// `f`'s own jobs can be stolen, and `f`'s worker never finds it in its queue while
/// waiting for one of those. A panic in `f` is passed on.
pub fn awake<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    use std::sync::atomic::{AtomicBool, Ordering};
    /// Marks `f` done when dropped, also by a panic (which `join` passes on once both
    /// sides have returned).
    struct Done<'a>(&'a AtomicBool);
    impl Drop for Done<'_> {
        fn drop(&mut self) {
            self.0.store(true, Ordering::Release);
        }
    }
    let done = AtomicBool::new(false);
    let (r, ()) = rayon::join(
        || {
            let _done = Done(&done);
            f()
        },
        || {
            while !done.load(Ordering::Acquire) {
                if rayon::yield_now() != Some(rayon::Yield::Executed) {
                    std::thread::yield_now();
                }
            }
        },
    );
    r
}

/// Runs `serial` and, beside it, `other` (on another worker where one is free; after
/// `serial` on one thread), and returns both results. For work that does not depend on
/// a serial stage (the pressure solve) and so can use the thread it leaves idle; where
/// neither's result depends on which thread runs what, the results are the same on
/// any number of threads.
pub fn beside<A: Send, B: Send>(
    serial: impl FnOnce() -> A + Send,
    other: impl FnOnce() -> B + Send,
) -> (A, B) {
    rayon::join(serial, other)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `awake` gives what `f` gives, with `f`'s parallel loops (nested joins and
    /// iterators, split among the threads) and serial stretches between them, on pools
    /// of one to four threads; and it passes a panic in `f` on instead of waiting for
    /// ever.
    #[test]
    fn awake_returns_what_f_does_and_passes_a_panic_on() {
        use rayon::prelude::*;
        let work = || {
            let mut total = 0u64;
            for round in 0..200u64 {
                let v: Vec<u64> = (0..10_000u64)
                    .into_par_iter()
                    .map(|k| k * k + round)
                    .collect();
                // A serial stretch, longer than the worker's looks for work.
                let serial: u64 = v.iter().fold(0, |a, &b| a.wrapping_add(b ^ (a >> 3)));
                let (a, b) = rayon::join(
                    || v[..5000].iter().sum::<u64>(),
                    || v[5000..].iter().sum::<u64>(),
                );
                total = total.wrapping_add(serial).wrapping_add(a ^ b);
            }
            total
        };
        let want = work();
        for threads in 1..=4 {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            assert_eq!(pool.install(|| awake(work)), want, "{threads} threads");
            let panicked = pool.install(|| {
                std::panic::catch_unwind(|| {
                    awake(|| {
                        let _: u64 = (0..1000u64).into_par_iter().sum();
                        panic!("a failing step")
                    })
                })
            });
            assert!(panicked.is_err(), "{threads} threads");
        }
    }
}
