//! SPEC 7: `Generator::process` never allocates. A counting global allocator
//! watches 10^5 calls in every mode. Only allocations made on the measuring
//! thread while it measures are counted: the test harness's own threads
//! allocate at moments of their choosing.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use rorag_core::{Config, Generator, Sample, SyncMode};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static MEASURING: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if MEASURING.with(Cell::get) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn process_never_allocates() {
    for mode in SyncMode::ALL {
        let mut cfg = Config::default();
        cfg.sync.mode = mode;
        let mut g = Generator::new(&cfg).unwrap();
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        MEASURING.with(|m| m.set(true));
        let mut sum = 0.0;
        for k in 0..100_000u64 {
            let t = k as f64 * 1e-3;
            let thigh = if k % 997 == 0 {
                f64::NAN
            } else {
                20.0 * (5.7 * t).cos() + 5.0
            };
            let o = g.process(Sample {
                t_ns: k * 1_000_000,
                thigh_deg: thigh,
                knee_deg: 30.0 * (5.7 * t).sin().abs(),
            });
            sum += o.knee_ref_deg;
        }
        let _ = g.sensor_timeout();
        MEASURING.with(|m| m.set(false));
        let after = ALLOCATIONS.load(Ordering::Relaxed);
        assert_eq!(
            after - before,
            0,
            "{mode:?}: {} allocations",
            after - before
        );
        assert!(sum.is_finite());
    }
}
