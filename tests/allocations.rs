//! A DDPM step allocates no memory once its buffers have grown to size: every work
//! array of the parcel passes, the gas solver, the KTGF fields and the re-sort is
//! reused from step to step. Checked with a counting allocator around the system one,
//! on two threads, over steps that include a re-sort of the parcels.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

mod common;

use ddpm::io::case::{Case, find_builtin};
use ddpm::io::setup;
use ddpm::simulation::step_awake;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_ddpm_step_allocates_nothing() {
    // Both instants the gas may see the solids at (the second deposits the parcels half
    // a step ahead as well), and the viscous stress implicit (its solves keep their
    // vectors).
    for (at, viscous) in common::STEP_VARIANTS {
        steps_allocate_nothing(at, viscous);
    }
}

fn steps_allocate_nothing(at: &str, viscous: &str) {
    // The study's full-physics case on a 24 × 48 section (11,520 parcels: six chunks).
    let b = find_builtin("study-a-ddpm-0.01").unwrap();
    let at = format!("solids.gas_alpha_at={at}");
    let viscous = format!("ktgf.viscous_stress={viscous}");
    let overrides: Vec<String> = [
        "grid.lx=0.036",
        "grid.ly=0.072",
        "ktgf.hot_square={center=[0.018,0.036],size=0.009,theta=1.0}",
        &at,
        &viscous,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let case = Case::from_str(b.text, b.name, &overrides).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| {
        let mut m = setup::ddpm(&case, None);
        // Grow every buffer: the first steps, and the first re-sort (every 20 steps).
        // Stepped as the runs step (`step_awake`, the second thread kept awake).
        for _ in 0..25 {
            step_awake(&mut m, case.dt).unwrap();
        }
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        // 25 more steps, with the re-sort at step 40.
        for _ in 0..25 {
            step_awake(&mut m, case.dt).unwrap();
        }
        let allocated = ALLOCATIONS.load(Ordering::Relaxed) - before;
        assert_eq!(
            allocated, 0,
            "{at}, {viscous}: {allocated} allocations in 25 steps"
        );
    });
}
