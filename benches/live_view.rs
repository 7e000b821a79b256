//! What the live view costs the control loop: the daemon's loop latency
//! (`DaemonStatus.loop_p99_ns`, sample taken -> command sent) and
//! sensor-to-command latency (`e2e_p99_ns`) over a 1 kHz sensor stream of a
//! recording daemon, with the live view off, on without a client, and on
//! with a Foxglove WebSocket client subscribed to every channel and
//! reading all of it. One fresh daemon (the release `rorag`, or
//! `RORAG_BIN`) per phase, so each phase's quantiles are its own; the
//! phases alternate within a round, so a shared machine's load shows in
//! all of them alike.
//!
//! `cargo bench --bench live_view` (`RORAG_BENCH_SECONDS`, default 10 s
//! per phase; `RORAG_BENCH_ROUNDS`, default 3; `RORAG_BENCH_FIFO_PRIORITY`
//! runs the control thread at that `SCHED_FIFO` priority). Hand-run, not
//! in `update_benchmarks.sh`; BENCHMARKS.md "Live view".

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use rorag_suite::daemon::{Client, instance, send_walk, start_daemon, write_config};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, stream::MaybeTlsStream};

#[derive(Clone, Copy, PartialEq, Eq)]
enum Live {
    Off,
    NoClient,
    Client,
}

impl Live {
    fn name(self) -> &'static str {
        match self {
            Live::Off => "off",
            Live::NoClient => "on, no client",
            Live::Client => "on, 1 client",
        }
    }
}

struct Phase {
    loop_p99_us: f64,
    loop_max_us: f64,
    e2e_p99_us: f64,
    samples: u64,
    messages: u64,
}

/// A Foxglove client (subprotocol `foxglove.sdk.v1`) that subscribes to
/// the three channels and counts the message data it reads until `stop`.
fn client(port: u16, stop: Arc<AtomicBool>, messages: Arc<AtomicU64>) {
    let until = Instant::now() + Duration::from_secs(10);
    let mut socket = loop {
        let mut request = format!("ws://127.0.0.1:{port}")
            .into_client_request()
            .expect("request");
        request.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            "foxglove.sdk.v1".parse().expect("header"),
        );
        match tungstenite::connect(request) {
            Ok((s, _)) => break s,
            Err(e) => {
                assert!(Instant::now() < until, "no live view: {e}");
                std::thread::sleep(Duration::from_millis(50));
            }
        }
    };
    if let MaybeTlsStream::Plain(s) = socket.get_ref() {
        let _ = s.set_read_timeout(Some(Duration::from_millis(100)));
    }
    let subscriptions: Vec<serde_json::Value> = (1..=3)
        .map(|id| serde_json::json!({"id": id, "channelId": id}))
        .collect();
    socket
        .send(Message::text(
            serde_json::json!({"op": "subscribe", "subscriptions": subscriptions}).to_string(),
        ))
        .expect("subscribe");
    while !stop.load(Ordering::Relaxed) {
        if let Ok(Message::Binary(_)) = socket.read() {
            messages.fetch_add(1, Ordering::Relaxed);
        }
    }
    let _ = socket.close(None);
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

fn phase(seconds: u64, live: Live, round: usize) -> Phase {
    let dir = rorag_suite::temp_dir(&format!("live-bench-{round}-{}", live as u8));
    let inst = instance("live-bench");
    let port = free_port();
    let fifo = std::env::var("RORAG_BENCH_FIFO_PRIORITY").unwrap_or_default();
    let realtime = if fifo.is_empty() {
        String::new()
    } else {
        format!("[realtime]\nfifo_priority = {fifo}\n")
    };
    let cfg = write_config(
        &dir,
        &inst,
        &format!(
            "[loop]\nstatus_interval_ms = 100.0\n{realtime}[recorder]\nenabled = true\npath = \"{}\"\n[live]\nenabled = {}\nbind = \"127.0.0.1:{port}\"\n",
            dir.join("r.mcap").display(),
            live != Live::Off
        ),
    );
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let stop = Arc::new(AtomicBool::new(false));
    let messages = Arc::new(AtomicU64::new(0));
    let reader = (live == Live::Client).then(|| {
        let (stop, messages) = (stop.clone(), messages.clone());
        std::thread::spawn(move || client(port, stop, messages))
    });
    std::thread::sleep(Duration::from_millis(300));
    let mut sensor = Client::new(&inst);
    send_walk(&mut sensor, 0, seconds * 1000);
    std::thread::sleep(Duration::from_millis(300));
    let status = sensor
        .status_until(Duration::from_secs(3), |s| s.samples >= seconds * 1000)
        .expect("a status");
    stop.store(true, Ordering::Relaxed);
    if let Some(r) = reader {
        let _ = r.join();
    }
    daemon.terminate();
    let _ = std::fs::remove_dir_all(&dir);
    Phase {
        loop_p99_us: status.loop_p99_ns as f64 / 1e3,
        loop_max_us: status.loop_max_ns as f64 / 1e3,
        e2e_p99_us: status.e2e_p99_ns as f64 / 1e3,
        samples: status.samples,
        messages: messages.load(Ordering::Relaxed),
    }
}

fn main() {
    let seconds: u64 = rorag_suite::env_setting("RORAG_BENCH_SECONDS", 10);
    let rounds: usize = rorag_suite::env_setting("RORAG_BENCH_ROUNDS", 3);
    println!(
        "live_view: {seconds} s at 1 kHz per phase, {rounds} rounds; {}; rorag = {}",
        rorag_suite::machine(),
        rorag_suite::rorag_bin().display()
    );
    println!(
        "| round | live view | samples | loop p99 us | loop max us | e2e p99 us | messages read |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|");
    let mut p99 = [Vec::new(), Vec::new(), Vec::new()];
    for round in 0..rounds {
        for live in [Live::Off, Live::NoClient, Live::Client] {
            let p = phase(seconds, live, round);
            p99[live as usize].push(p.loop_p99_us);
            println!(
                "| {round} | {} | {} | {:.1} | {:.1} | {:.1} | {} |",
                live.name(),
                p.samples,
                p.loop_p99_us,
                p.loop_max_us,
                p.e2e_p99_us,
                p.messages
            );
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (off, none, one) = (
        median(&mut p99[0]),
        median(&mut p99[1]),
        median(&mut p99[2]),
    );
    println!(
        "median loop p99: off {off:.1} us, on without a client {none:.1} us, with a client {one:.1} us: \
         client / no client {:.2}x (target <= 1.1x), client / off {:.2}x",
        one / none,
        one / off
    );
}
