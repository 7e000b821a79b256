//! `cargo bench --bench bridge_latency`: what the damper bridge adds, on a
//! fake PWM sysfs tree in `/dev/shm` (in memory, as sysfs is), with real
//! `rorag run` and `rorag bridge damper` processes over real iceoryx2.
//!
//! 1. **Bridge alone**: this process plays the daemon, publishing a
//!    [`Command`] at 1 kHz stamped (`t_ns`) just before the publish; the
//!    bridge's `e2e` quantiles are then exactly *command publish -> PWM
//!    write* (`duty_cycle` written), its `apply` quantiles *command taken
//!    -> written*.
//! 2. **Chain**: this process is the sensor (1 kHz, `CLOCK_MONOTONIC`
//!    stamps) of a `rorag run` daemon (event mode) whose commands the
//!    bridge writes. Side by side: the daemon's `e2e` (sample stamp ->
//!    command sent, `P/status`) and the bridge's (sample stamp -> PWM
//!    written, the commands it wrote).
//! 3. **IIO chain**: a fake IIO device (a sysfs tree and a FIFO for the
//!    buffer, BMI160 layout) written by this process at 1 kHz, each scan
//!    stamped with `CLOCK_MONOTONIC` in its timestamp channel just before
//!    the write; `rorag bridge imu` -> `rorag run` -> `rorag bridge
//!    damper`. The damper bridge's `e2e` is then *FIFO write -> PWM
//!    write*, the whole chain; the daemon's the same up to its command
//!    (the IMU bridge's read, estimate and publish included), the IMU
//!    bridge's own *read -> published*. Side by side with row 2's daemon
//!    fed directly.
//! 4. **Timeout**: commands at 1 kHz for 50 ms, then silence; the bridge's
//!    `timeout_after_ns` (last valid command taken -> `i_safe_a` written)
//!    minus `command_timeout_ms` is the lateness, per round. Goal: within
//!    the timeout + 2 ms.
//!
//! `RORAG_BENCH_QUICK=1`: 5 000 commands/samples and 10 rounds (30 000 and
//! 40 rounds otherwise). `RORAG_BENCH_FIFO_PRIORITY=P` runs daemon and
//! bridge with `SCHED_FIFO` priority P (`[realtime] fifo_priority`).
//! Output: a table on stdout. `RORAG_MACHINE` names the machine.

use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

use rorag_protocol::clock::{monotonic_ns, sleep_until_ns};
use rorag_protocol::{DaemonStatus, DamperBridgeStatus, ImuBridgeStatus};
use rorag_suite::bridge::{BridgeClient, FakePwm, command, start_bridge, write_bridge_config};
use rorag_suite::daemon::{Client, instance, send_walk, start_daemon, write_config};
use rorag_suite::iio::{
    FakeIio, FakeLayout, ImuBridgeClient, play_log_live, start_imu_bridge, swing_log,
    write_imu_bridge_config, write_imu_config,
};

/// Command period, ns (1 kHz).
const PERIOD_NS: u64 = 1_000_000;

fn main() -> ExitCode {
    if std::env::args().any(|a| a == "--list") {
        return ExitCode::SUCCESS;
    }
    let quick = std::env::var_os("RORAG_BENCH_QUICK").is_some();
    let fifo: i32 = rorag_suite::env_setting("RORAG_BENCH_FIFO_PRIORITY", 0);
    let (n, rounds) = if quick { (5_000, 10) } else { (30_000, 40) };
    let root = Path::new("/dev/shm").join(format!("rorag-bench-bridge-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).expect("bench dir");
    let realtime = if fifo > 0 {
        format!("[realtime]\nfifo_priority = {fifo}\n")
    } else {
        String::new()
    };
    println!("machine: {}", rorag_suite::machine());
    println!(
        "scheduler: {}",
        if fifo > 0 {
            format!("SCHED_FIFO {fifo} (daemon and bridge)")
        } else {
            "default".into()
        }
    );

    let alone = bridge_alone(&root.join("alone"), &realtime, n);
    let (daemon, chain) = chain(&root.join("chain"), &realtime, n);
    let (iio_imu, iio_daemon, iio_chain) = iio_chain(&root.join("iio"), &realtime, n);
    let lateness = timeouts(&root.join("timeout"), &realtime, rounds);
    let _ = std::fs::remove_dir_all(&root);

    let us = |ns: u64| format!("{:.1}", ns as f64 / 1e3);
    println!("\n| measured ({n} commands at 1 kHz) | p50 us | p99 us | max us |");
    println!("|---|---:|---:|---:|");
    println!(
        "| bridge alone: command publish -> PWM write | {} | {} | {} |",
        us(alone.e2e_p50_ns),
        us(alone.e2e_p99_ns),
        us(alone.e2e_max_ns)
    );
    println!(
        "| bridge alone: command taken -> PWM write | {} | {} | {} |",
        us(alone.apply_p50_ns),
        us(alone.apply_p99_ns),
        us(alone.apply_max_ns)
    );
    println!(
        "| daemon alone: sample stamp -> command sent | {} | {} | {} |",
        us(daemon.e2e_p50_ns),
        us(daemon.e2e_p99_ns),
        us(daemon.e2e_max_ns)
    );
    println!(
        "| chain: sample stamp -> PWM write | {} | {} | {} |",
        us(chain.e2e_p50_ns),
        us(chain.e2e_p99_ns),
        us(chain.e2e_max_ns)
    );
    println!(
        "| IIO chain: IMU bridge scan read -> sample published | {} | {} | {} |",
        us(iio_imu.publish_p50_ns),
        us(iio_imu.publish_p99_ns),
        us(iio_imu.publish_max_ns)
    );
    println!(
        "| IIO chain: FIFO write -> daemon command sent | {} | {} | {} |",
        us(iio_daemon.e2e_p50_ns),
        us(iio_daemon.e2e_p99_ns),
        us(iio_daemon.e2e_max_ns)
    );
    println!(
        "| IIO chain: FIFO write -> PWM write | {} | {} | {} |",
        us(iio_chain.e2e_p50_ns),
        us(iio_chain.e2e_p99_ns),
        us(iio_chain.e2e_max_ns)
    );
    println!(
        "\nIIO chain: {} scans read, {} published; the damper bridge wrote {} ({} superseded). \
         What the sensor side adds: the IIO chain's FIFO write -> PWM write against the direct \
         chain's sample stamp -> PWM write (p50 {} -> {} us, p99 {} -> {} us).",
        iio_imu.scans,
        iio_imu.published,
        iio_chain.applied,
        iio_chain.superseded,
        us(chain.e2e_p50_ns),
        us(iio_chain.e2e_p50_ns),
        us(chain.e2e_p99_ns),
        us(iio_chain.e2e_p99_ns)
    );
    println!(
        "\nThe bridge's addition is the first row (publish -> write per command). The \
         chain's quantiles are not the daemon's plus it: the bridge counts only the commands \
         it wrote ({} written, {} superseded by a newer one in the same wake-up), the daemon \
         every command it sent.",
        chain.applied, chain.superseded
    );
    let mut sorted = lateness.clone();
    sorted.sort_unstable();
    let q = |f: f64| sorted[((f * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1];
    println!(
        "\ntimeout ({} rounds, command_timeout_ms 30): i_safe_a written after the timeout + \
         p50 {} us, p99 {} us, max {} us (goal: <= 2000 us); {} of {} within 2 ms",
        sorted.len(),
        us(q(0.5)),
        us(q(0.99)),
        us(sorted[sorted.len() - 1]),
        sorted.iter().filter(|&&l| l <= 2_000_000).count(),
        sorted.len()
    );
    ExitCode::SUCCESS
}

/// A fake tree, a daemon config (for the bridge's defaults) and the bridge.
fn setup(dir: &Path, name: &str, realtime: &str) -> (String, std::path::PathBuf, FakePwm) {
    std::fs::create_dir_all(dir).expect("dir");
    let inst = instance(name);
    let daemon_config = write_config(dir, &inst, realtime);
    let pwm = FakePwm::new(dir);
    let bridge_config = write_bridge_config(dir, &inst, &daemon_config, &pwm, "");
    let mut text = std::fs::read_to_string(&bridge_config).expect("bridge config");
    text.push_str(realtime);
    std::fs::write(&bridge_config, text).expect("bridge config");
    (inst, bridge_config, pwm)
}

/// Plays the daemon: `n` commands at 1 kHz, currents sweeping 0-2 A.
fn publish_commands(client: &mut BridgeClient, first_step: u64, n: u64) {
    let t0 = monotonic_ns();
    for k in 0..n {
        sleep_until_ns(t0 + k * PERIOD_NS);
        let current_a = 1.0 + (k as f64 * 0.01).sin();
        client.publish(command(first_step + k, current_a));
    }
}

fn bridge_alone(dir: &Path, realtime: &str, n: u64) -> DamperBridgeStatus {
    let (inst, config, _pwm) = setup(dir, "bench-alone", realtime);
    let mut client = BridgeClient::new(&inst);
    let mut bridge = start_bridge(&config, dir.join("bridge.log"), &client);
    publish_commands(&mut client, 1, n);
    let status = client
        .status_until(Duration::from_secs(2), |s| s.applied + s.superseded >= n)
        .expect("bridge status");
    bridge.stop();
    status
}

fn chain(dir: &Path, realtime: &str, n: u64) -> (DaemonStatus, DamperBridgeStatus) {
    let (inst, config, _pwm) = setup(dir, "bench-chain", realtime);
    let daemon_config = dir.join("rorag.toml");
    let mut daemon = start_daemon(&daemon_config, &[], &[], dir.join("daemon.log"), &inst);
    let monitor = BridgeClient::new(&inst);
    let mut bridge = start_bridge(&config, dir.join("bridge.log"), &monitor);
    let mut sensor = Client::new(&inst);
    send_walk(&mut sensor, 0, n);
    let d = sensor
        .status_until(Duration::from_secs(2), |s| s.samples >= n)
        .expect("daemon status");
    let b = monitor
        .status_until(Duration::from_secs(2), |s| s.applied + s.superseded >= n)
        .expect("bridge status");
    bridge.stop();
    daemon.stop();
    (d, b)
}

/// The IIO chain: the fake device written at 1 kHz, the IMU bridge, the
/// daemon and the damper bridge; their statuses at the end.
fn iio_chain(
    dir: &Path,
    realtime: &str,
    n: u64,
) -> (ImuBridgeStatus, DaemonStatus, DamperBridgeStatus) {
    let (inst, config, _pwm) = setup(dir, "bench-iio", realtime);
    let daemon_config = dir.join("rorag.toml");
    let iio = FakeIio::new(dir, FakeLayout::S16Le { timestamp: true }, 1000.0);
    let (log, imu) = swing_log(n as usize, 1000.0);
    let imu_path = write_imu_config(dir, &imu);
    let imu_config = write_imu_bridge_config(dir, &inst, &daemon_config, &imu_path, &iio, "");
    let mut text = std::fs::read_to_string(&imu_config).expect("imu bridge config");
    text.push_str(realtime);
    std::fs::write(&imu_config, text).expect("imu bridge config");
    let mut daemon = start_daemon(&daemon_config, &[], &[], dir.join("daemon.log"), &inst);
    let monitor = BridgeClient::new(&inst);
    let mut bridge = start_bridge(&config, dir.join("bridge.log"), &monitor);
    let imu_monitor = ImuBridgeClient::new(&inst);
    let mut imu_bridge = start_imu_bridge(&imu_config, dir.join("bridge-imu.log"), &imu_monitor);
    let sensor = Client::new(&inst);
    let mut writer = iio.open_writer(Duration::from_secs(5));
    let written = play_log_live(&mut writer, iio.layout, &log).len() as u64;
    let i = imu_monitor
        .status_until(Duration::from_secs(2), |s| s.scans >= written)
        .expect("imu bridge status");
    let d = sensor
        .status_until(Duration::from_secs(2), |s| s.samples >= i.published)
        .expect("daemon status");
    let b = monitor
        .status_until(Duration::from_secs(2), |s| {
            s.applied + s.superseded >= d.commands.min(i.published)
        })
        .expect("bridge status");
    imu_bridge.stop();
    drop(writer);
    bridge.stop();
    daemon.stop();
    (i, d, b)
}

/// Lateness of each timeout beyond `command_timeout_ms` (30 ms), ns.
fn timeouts(dir: &Path, realtime: &str, rounds: u64) -> Vec<u64> {
    let (inst, config, _pwm) = setup(dir, "bench-timeout", realtime);
    let mut client = BridgeClient::new(&inst);
    let mut bridge = start_bridge(&config, dir.join("bridge.log"), &client);
    let mut lateness = Vec::new();
    for r in 0..rounds {
        publish_commands(&mut client, 1 + r * 100, 50);
        if let Some(s) = client.status_until(Duration::from_secs(1), |s| s.timeouts > r)
            && s.timeouts > r
        {
            lateness.push(s.timeout_after_ns.saturating_sub(30_000_000));
        }
    }
    bridge.stop();
    lateness
}
