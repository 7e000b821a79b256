//! The UDP baseline: the same 48-byte sample and 96-byte command over a
//! connected loopback socket pair; the answering side is this binary
//! re-executed ([`udp_child`]) running the same `Generator::process`.

use std::io::{BufRead, BufReader, ErrorKind};
use std::net::UdpSocket;
use std::path::Path;
use std::process::{Child, Command as Process, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use rorag_core::Generator;
use rorag_daemon::control::ControlLoop;
use rorag_daemon::daemon_config::RunConfig;
use rorag_daemon::realtime;
use rorag_protocol::{Command, SensorSample};

use crate::iceoryx::write_config;
use crate::{
    ANSWER_TIMEOUT_NS, CHILD_CONFIG_ENV, CHILD_CPU_ENV, CHILD_ENV, CHILD_PEER_ENV, INTERRUPTED,
    Link, STOP_DATAGRAM, Settings, Stats, Variant, make_realtime, measure,
};

const SAMPLE_BYTES: usize = core::mem::size_of::<SensorSample>();
const COMMAND_BYTES: usize = core::mem::size_of::<Command>();
const _: () = assert!(SAMPLE_BYTES == 48 && COMMAND_BYTES == 96);

/// The sample's wire bytes: its `#[repr(C)]` layout, as iceoryx2 carries it.
fn sample_bytes(s: &SensorSample) -> [u8; SAMPLE_BYTES] {
    // SAFETY: SensorSample is `#[repr(C)]`, 48 bytes, without padding
    // (u32, u32, u64, u64, f64, f64, f64), so all its bytes are initialized.
    unsafe { core::mem::transmute_copy(s) }
}

/// A sample from its wire bytes (`None` for another size).
fn sample_from_bytes(b: &[u8]) -> Option<SensorSample> {
    let b: &[u8; SAMPLE_BYTES] = b.try_into().ok()?;
    // SAFETY: 48 bytes; every bit pattern is a valid u32/u64/f64.
    Some(unsafe { core::ptr::read_unaligned(b.as_ptr().cast::<SensorSample>()) })
}

/// The command's wire bytes.
fn command_bytes(c: &Command) -> [u8; COMMAND_BYTES] {
    // SAFETY: Command is `#[repr(C)]`, 96 bytes, its only gap is the
    // explicit `reserved` field, so all its bytes are initialized.
    unsafe { core::mem::transmute_copy(c) }
}

/// A command from its wire bytes (`None` for another size).
fn command_from_bytes(b: &[u8]) -> Option<Command> {
    let b: &[u8; COMMAND_BYTES] = b.try_into().ok()?;
    // SAFETY: 96 bytes; every bit pattern is a valid u32/u64/f64/u8.
    Some(unsafe { core::ptr::read_unaligned(b.as_ptr().cast::<Command>()) })
}

/// The UDP answering child; stopped by [`STOP_DATAGRAM`], killed on drop.
struct UdpChild {
    child: Child,
}

impl Drop for UdpChild {
    fn drop(&mut self) {
        let until = Instant::now() + Duration::from_secs(2);
        while Instant::now() < until {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The sensor's UDP socket, connected to the child.
struct UdpLink {
    socket: UdpSocket,
    buf: [u8; 256],
    busy: bool,
    /// Reaped after the socket (and its stop datagram) are gone.
    _child: UdpChild,
}

impl Link for UdpLink {
    fn publish(&mut self, sample: &SensorSample) {
        let _ = self.socket.send(&sample_bytes(sample));
    }

    fn answer(&mut self, sequence: u64, until_ns: u64) -> Option<u64> {
        loop {
            match self.socket.recv(&mut self.buf) {
                Ok(n) => {
                    let t = rorag_protocol::clock::monotonic_ns();
                    if command_from_bytes(&self.buf[..n]).is_some_and(|c| c.sequence == sequence) {
                        return Some(t);
                    }
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock && self.busy => {
                    core::hint::spin_loop();
                }
                Err(_) => {} // timeout or EINTR: check the time below
            }
            if rorag_protocol::clock::monotonic_ns() >= until_ns
                || INTERRUPTED.load(Ordering::Relaxed)
            {
                return None;
            }
        }
    }
}

impl Drop for UdpLink {
    fn drop(&mut self) {
        // The child exits on this; `_child` reaps (or kills) it next.
        let _ = self.socket.send(STOP_DATAGRAM);
    }
}

/// Measures the UDP baseline (busy or blocking) against a child process.
pub(crate) fn run_udp(
    variant: Variant,
    walk: &[(f64, f64)],
    settings: &Settings,
) -> Result<Stats, String> {
    let busy = variant.busy();
    let tmp = rorag_suite::temp_dir(&format!("loop-latency-{}", variant.key()));
    let config = write_config(
        &tmp,
        &rorag_suite::daemon::instance("udp"),
        "event",
        settings,
    )?;
    let socket = UdpSocket::bind("127.0.0.1:0").map_err(|e| format!("udp bind: {e}"))?;
    let port = socket.local_addr().map_err(|e| e.to_string())?.port();
    let exe = std::env::current_exe().map_err(|e| format!("current exe: {e}"))?;
    let mut cmd = Process::new(exe);
    cmd.env(CHILD_ENV, if busy { "busy" } else { "blocking" })
        .env(CHILD_PEER_ENV, port.to_string())
        .env(CHILD_CONFIG_ENV, &config)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit());
    if let Some(cpu) = settings.answer_cpu {
        cmd.env(CHILD_CPU_ENV, cpu.to_string());
    }
    rorag_suite::daemon::die_with_parent(&mut cmd, libc::SIGKILL);
    let mut child = cmd
        .spawn()
        .map_err(|e| format!("cannot start the UDP child: {e}"))?;
    let stdout = child.stdout.take().ok_or("child stdout")?;
    let child = UdpChild { child };
    let mut line = String::new();
    BufReader::new(stdout)
        .read_line(&mut line)
        .map_err(|e| format!("UDP child: {e}"))?;
    let child_port: u16 = line
        .trim()
        .parse()
        .map_err(|_| format!("UDP child did not report its port (got {line:?})"))?;
    socket
        .connect(("127.0.0.1", child_port))
        .map_err(|e| format!("udp connect: {e}"))?;
    if busy {
        socket.set_nonblocking(true).map_err(|e| e.to_string())?;
    } else {
        socket
            .set_read_timeout(Some(Duration::from_nanos(ANSWER_TIMEOUT_NS)))
            .map_err(|e| e.to_string())?;
    }
    let mut link = UdpLink {
        socket,
        buf: [0; 256],
        busy,
        _child: child,
    };
    let stats = measure(&mut link, walk, settings);
    drop(link);
    stats
}

/// The UDP child: answers every sample with `Generator::process`, like the
/// daemon's loop (layout check, sequence-gap flag, step counter).
pub(crate) fn udp_child(mode: &str) -> Result<(), String> {
    // Die with the benchmark (no orphan spinner).
    // SAFETY: plain prctl with an integer argument.
    unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong) };
    let busy = mode == "busy";
    let var = |name: &str| std::env::var(name).map_err(|_| format!("{name} not set"));
    let peer: u16 = var(CHILD_PEER_ENV)?
        .parse()
        .map_err(|_| "bad peer port".to_string())?;
    let config = RunConfig::load(Path::new(&var(CHILD_CONFIG_ENV)?))?;
    if let Ok(cpu) = var(CHILD_CPU_ENV) {
        let cpu: usize = cpu.parse().map_err(|_| "bad CPU".to_string())?;
        realtime::pin_current_thread(&[cpu])
            .map_err(|e| format!("cannot pin to CPU {cpu}: {e}"))?;
    }
    let rt = &config.daemon.realtime;
    if rt.fifo_priority > 0 {
        make_realtime(rt.fifo_priority)?;
    }
    let generator = Generator::new(&config.core).map_err(|e| e.to_string())?;
    // The daemon's own loop value; the UDP child only replaces its I/O.
    let mut lp = ControlLoop::new(generator, u64::MAX, 0);
    let socket = UdpSocket::bind("127.0.0.1:0").map_err(|e| format!("udp bind: {e}"))?;
    socket
        .connect(("127.0.0.1", peer))
        .map_err(|e| format!("udp connect: {e}"))?;
    socket.set_nonblocking(busy).map_err(|e| e.to_string())?;
    println!("{}", socket.local_addr().map_err(|e| e.to_string())?.port());
    let mut buf = [0u8; 256];
    loop {
        let n = match socket.recv(&mut buf) {
            Ok(n) => n,
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                core::hint::spin_loop();
                continue;
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            // The parent's socket is gone (ECONNREFUSED on a connected UDP socket).
            Err(_) => return Ok(()),
        };
        if &buf[..n] == STOP_DATAGRAM {
            return Ok(());
        }
        let Some(s) = sample_from_bytes(&buf[..n]) else {
            continue;
        };
        let Some(command) = lp.on_sample(&s, 0) else {
            continue;
        };
        let _ = socket.send(&command_bytes(&command));
    }
}
