//! The control loop never allocates: the daemon runs in-process on a thread
//! marked for counting, a counting global allocator counts that thread's
//! allocations while samples, sensor timeouts, status publications and a
//! parameter change go through the loop (after its set-up). This binary
//! holds only this test.
//!
//! The one exception is inside iceoryx2 0.10: `Publisher::loan_uninit`
//! allocates an `Rc` for the loan's shared state (freed when the sample is
//! sent). Those are counted apart (`ipc::in_iceoryx2_send`) and bounded by
//! one per published sample; everything else must be zero.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use rorag_core::SyncMode;
use rorag_daemon::daemon_config::RunConfig;
use rorag_daemon::protocol::{ACK_APPLIED, ParamsRequest, STATUS_TIMEOUT_COMMAND};
use rorag_daemon::run::{RunOptions, run};
use rorag_suite::daemon::{Client, GAIT_TOML, instance, send_walk};

struct Counting;

static WINDOW: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
static IN_SEND: AtomicUsize = AtomicUsize::new(0);
static TRACE: AtomicBool = AtomicBool::new(false);

thread_local! {
    static CONTROL_THREAD: Cell<bool> = const { Cell::new(false) };
    static IN_TRACE: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if WINDOW.load(Ordering::Relaxed) && CONTROL_THREAD.try_with(Cell::get).unwrap_or(false) {
        if rorag_daemon::ipc::in_iceoryx2_send() {
            IN_SEND.fetch_add(1, Ordering::Relaxed);
            return;
        }
        if IN_TRACE.with(Cell::get) {
            return;
        }
        let n = ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // RORAG_ALLOC_TRACE=1: print where the first allocations come from.
        if n < 3 && TRACE.load(Ordering::Relaxed) {
            IN_TRACE.with(|t| t.set(true));
            eprintln!(
                "allocation {n} on the control thread:\n{}",
                std::backtrace::Backtrace::force_capture()
            );
            IN_TRACE.with(|t| t.set(false));
        }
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
fn control_loop_does_not_allocate() {
    TRACE.store(
        std::env::var_os("RORAG_ALLOC_TRACE").is_some(),
        Ordering::Relaxed,
    );
    let inst = instance("alloc");
    let text = format!(
        "{GAIT_TOML}[ipc]\ninstance = \"{inst}\"\n[loop]\ndeadline_ms = 30.0\nstatus_interval_ms = 10.0\n"
    );
    let mut options = RunOptions::new(RunConfig::from_toml(&text).unwrap());
    options.handle_signals = false;
    let ready = Arc::new(AtomicBool::new(false));
    options.ready = Some(ready.clone());
    let stop = options.stop.clone();
    let daemon = std::thread::spawn(move || {
        CONTROL_THREAD.with(|c| c.set(true));
        run(options)
    });
    while !ready.load(Ordering::Acquire) {
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut client = Client::new(&inst);
    // Warm-up: first samples, first timeout, first status (lazy set-up inside iceoryx2).
    send_walk(&mut client, 0, 100);
    std::thread::sleep(Duration::from_millis(100));
    let _ = client.commands();

    WINDOW.store(true, Ordering::SeqCst);
    let window_start = std::time::Instant::now();
    send_walk(&mut client, 100, 1500);
    std::thread::sleep(Duration::from_millis(120)); // sensor timeouts
    let mut commands = client.commands();
    let mut gait = RunConfig::from_toml(GAIT_TOML).unwrap().core.gait;
    gait.cycle_time_s = 1.3;
    client.request(ParamsRequest::new(1, Some(&gait), Some(SyncMode::OpenLoop)));
    gait.stance_time_s = 9.0; // refused: the error message is formatted without allocation
    client.request(ParamsRequest::new(2, Some(&gait), None));
    assert_eq!(
        client.ack(1, Duration::from_secs(2)).unwrap().result,
        ACK_APPLIED
    );
    assert_ne!(
        client.ack(2, Duration::from_secs(2)).unwrap().result,
        ACK_APPLIED
    );
    send_walk(&mut client, 1600, 300);
    std::thread::sleep(Duration::from_millis(50));
    WINDOW.store(false, Ordering::SeqCst);
    let window_ms = window_start.elapsed().as_millis() as usize;

    let status_in_window = client.status(Duration::from_millis(100)).unwrap();
    commands.extend(client.commands());
    stop.store(true, Ordering::Release);
    let summary = daemon.join().unwrap().unwrap();
    assert!(summary.status.samples >= 1900, "{:?}", summary.status);
    assert!(
        commands
            .iter()
            .any(|c| c.status & STATUS_TIMEOUT_COMMAND != 0),
        "timeouts exercised"
    );
    assert_eq!(summary.status.params_applied, 1);
    assert_eq!(
        ALLOCATIONS.load(Ordering::SeqCst),
        0,
        "allocations of ours on the control thread in steady state"
    );
    // iceoryx2's own: at most one per sample sent (commands, statuses at
    // 100 Hz over the window, two acks).
    let sends = status_in_window.commands as usize + window_ms / 10 + 10 + 2;
    let in_send = IN_SEND.load(Ordering::SeqCst);
    assert!(
        in_send > 0 && in_send <= sends,
        "iceoryx2 loans: {in_send} allocations for <= {sends} sends"
    );
}
