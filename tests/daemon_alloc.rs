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

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use rorag_core::SyncMode;
use rorag_daemon::daemon_config::RunConfig;
use rorag_daemon::run::{RunOptions, run_daemon};
use rorag_protocol::{ACK_APPLIED, ParamsRequest, STATUS_TIMEOUT_COMMAND};
use rorag_suite::alloc_count::{self, CountingAllocator};
use rorag_suite::daemon::{Client, GAIT_TOML, instance, ipc_table, send_walk};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn control_loop_does_not_allocate() {
    let inst = instance("alloc");
    let text = format!(
        "{GAIT_TOML}{}[loop]\ndeadline_ms = 30.0\nstatus_interval_ms = 10.0\n",
        ipc_table(&inst)
    );
    let mut options = RunOptions::new(RunConfig::from_toml(&text).unwrap());
    options.handle_signals = false;
    let ready = Arc::new(AtomicBool::new(false));
    options.ready = Some(ready.clone());
    let stop = options.stop.clone();
    let daemon = std::thread::spawn(move || {
        alloc_count::watch_this_thread(true);
        run_daemon(options)
    });
    while !ready.load(Ordering::Acquire) {
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut client = Client::new(&inst);
    // Warm-up: first samples, first timeout, first status (lazy set-up inside iceoryx2).
    send_walk(&mut client, 0, 100);
    std::thread::sleep(Duration::from_millis(100));
    let _ = client.commands();

    alloc_count::set_window(true);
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
    alloc_count::set_window(false);
    let window_ms = window_start.elapsed().as_millis() as u64;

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
        alloc_count::allocations(),
        0,
        "allocations of ours on the control thread in steady state"
    );
    // iceoryx2's own: at most one per sample sent (commands, statuses at
    // 100 Hz over the window, two acks).
    let sends = status_in_window.commands + window_ms / 10 + 10 + 2;
    let in_send = alloc_count::in_send();
    assert!(
        in_send > 0 && in_send <= sends,
        "iceoryx2 loans: {in_send} allocations for <= {sends} sends"
    );
}
