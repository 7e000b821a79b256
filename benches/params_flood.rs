//! What a flood of refused parameter requests costs the control loop: the
//! daemon's sensor-to-command latency (`DaemonStatus.e2e_p99_ns`, sensor
//! stamp -> command sent, iceoryx2 hop included) and loop latency
//! (`loop_p99_ns`) over a 1 kHz sensor stream, without and with a client
//! that publishes refused requests (`cycle_time_s = -1`) and notifies
//! `P/wake` as fast as it can, and the daemon's log size. One fresh
//! daemon (the release `rorag`, or `RORAG_BIN`) per phase, so each
//! phase's quantiles are its own.
//!
//! `cargo bench --bench params_flood` (`RORAG_BENCH_SECONDS`, default 5 s
//! per phase; `RORAG_BENCH_ROUNDS`, default 2; `RORAG_BENCH_FIFO_PRIORITY`
//! runs the control thread at that `SCHED_FIFO` priority, as the service
//! may). The machine is named by `RORAG_MACHINE`; the figures of a shared
//! machine are noisy.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use rorag_core::GaitParams;
use rorag_protocol::services as ipc;
use rorag_protocol::{EVENT_PARAMS, ParamsRequest, Services};
use rorag_suite::daemon::{Client, domain, instance, send_walk, start_daemon, write_config};

/// One phase's figures.
struct Phase {
    e2e_p99_us: f64,
    e2e_max_us: f64,
    loop_p99_us: f64,
    samples: u64,
    refused: u64,
    requests_sent: u64,
    log_bytes: u64,
}

fn phase(seconds: u64, flood: bool, round: usize) -> Phase {
    let dir = rorag_suite::temp_dir(&format!("params-flood-{round}-{flood}"));
    let inst = instance(if flood { "flood" } else { "calm" });
    let fifo = std::env::var("RORAG_BENCH_FIFO_PRIORITY").unwrap_or_default();
    let realtime = if fifo.is_empty() {
        String::new()
    } else {
        format!("[realtime]\nfifo_priority = {fifo}\n")
    };
    let cfg = write_config(
        &dir,
        &inst,
        &format!("[loop]\nstatus_interval_ms = 100.0\n{realtime}"),
    );
    let log = dir.join("daemon.log");
    let mut daemon = start_daemon(&cfg, &[], &[], log.clone(), &inst);
    let mut client = Client::new(&inst);
    let stop = Arc::new(AtomicBool::new(false));
    let sent = Arc::new(AtomicU64::new(0));
    let flooder = flood.then(|| {
        let (stop, sent, inst) = (stop.clone(), sent.clone(), inst.clone());
        std::thread::spawn(move || {
            let (node, _) = ipc::create_node_in("rorag-flood", &domain()).expect("node");
            let services = Services::open(&node, &inst).expect("services");
            let publisher = ipc::publisher(&services.params).expect("params publisher");
            let wake = ipc::notifier(&services.wake).expect("wake notifier");
            let bad = GaitParams {
                cycle_time_s: -1.0,
                ..GaitParams::default()
            };
            let mut id = 0;
            while !stop.load(Ordering::Relaxed) {
                id += 1;
                if ipc::send(&publisher, ParamsRequest::new(id, Some(&bad), None)) {
                    sent.fetch_add(1, Ordering::Relaxed);
                }
                ipc::notify(&wake, EVENT_PARAMS);
            }
        })
    });
    send_walk(&mut client, 0, seconds * 1000);
    stop.store(true, Ordering::Relaxed);
    if let Some(f) = flooder {
        let _ = f.join();
    }
    std::thread::sleep(Duration::from_millis(300));
    let status = client
        .status_until(Duration::from_secs(3), |s| s.samples >= seconds * 1000)
        .expect("a status");
    daemon.terminate();
    let log_bytes = std::fs::metadata(&log).map_or(0, |m| m.len());
    let _ = std::fs::remove_dir_all(&dir);
    Phase {
        e2e_p99_us: status.e2e_p99_ns as f64 / 1e3,
        e2e_max_us: status.e2e_max_ns as f64 / 1e3,
        loop_p99_us: status.loop_p99_ns as f64 / 1e3,
        samples: status.samples,
        refused: status.params_refused,
        requests_sent: sent.load(Ordering::Relaxed),
        log_bytes,
    }
}

fn main() {
    let seconds: u64 = rorag_suite::env_setting("RORAG_BENCH_SECONDS", 5);
    let rounds: usize = rorag_suite::env_setting("RORAG_BENCH_ROUNDS", 2);
    println!(
        "params_flood: {seconds} s at 1 kHz per phase, {rounds} rounds; {}; rorag = {}",
        rorag_suite::machine(),
        rorag_suite::rorag_bin().display()
    );
    println!(
        "| round | flood | requests sent | refused (daemon) | samples | e2e p99 us | e2e max us | loop p99 us | log bytes |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|");
    for round in 0..rounds {
        for flood in [false, true] {
            let p = phase(seconds, flood, round);
            println!(
                "| {round} | {} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {} |",
                if flood { "yes" } else { "no" },
                p.requests_sent,
                p.refused,
                p.samples,
                p.e2e_p99_us,
                p.e2e_max_us,
                p.loop_p99_us,
                p.log_bytes
            );
        }
    }
}
