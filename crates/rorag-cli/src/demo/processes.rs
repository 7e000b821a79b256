//! The demo's two processes: the daemon (`rorag run`) and the simulated
//! sensor (`rorag sim`), started from this executable, watched through the
//! daemon's own status service while the walk plays, and stopped so that
//! the daemon finishes its recording.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::node::Node;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::PortFactory;
use rorag_analysis::warp::SpeedProfile;
use rorag_protocol::DaemonStatus;
use rorag_protocol::services::Ipc;

use super::{DEMO_LOOP_PRIORITY, Played, WorkFiles, failed};
use crate::error::CliError;

/// How both processes are started: this executable, its log level, the
/// demo's instance, and whether FIFO scheduling is permitted.
pub(super) struct Launch {
    pub(super) exe: PathBuf,
    pub(super) log_level: String,
    pub(super) instance: String,
    /// The demo's iceoryx2 domain (`[ipc] root_dir`, `rorag sim --root-dir`).
    pub(super) root_dir: PathBuf,
    pub(super) fifo: bool,
}

/// The daemon process and the demo's subscription to its status. The
/// fields are in the order they are dropped: the subscription before the
/// services and the node it needs, the process last.
pub(super) struct Daemon {
    status: Subscriber<Ipc, DaemonStatus, ()>,
    _services: rorag_protocol::Services,
    _node: Node<Ipc>,
    child: Child,
}

impl Daemon {
    /// Starts a real `rorag run` process on `config` and waits (up to 10 s)
    /// until it publishes commands, so that the simulator's first samples
    /// are answered.
    pub(super) fn start(launch: &Launch, config: &Path) -> Result<Self, CliError> {
        let mut child = Child::spawn(
            std::process::Command::new(&launch.exe)
                .args(["run", "--config"])
                .arg(config)
                .env("RORAG_LOG", &launch.log_level)
                .stdin(std::process::Stdio::null())
                .stdout(std::process::Stdio::null()),
        )?;
        let domain = rorag_protocol::Domain::new(&launch.root_dir).map_err(failed)?;
        let (node, _) =
            rorag_protocol::services::create_node_in("rorag-demo", &domain).map_err(failed)?;
        let services = rorag_protocol::Services::open(&node, &launch.instance).map_err(failed)?;
        let status = rorag_protocol::services::subscriber(&services.status, 4).map_err(failed)?;
        let started = Instant::now();
        while services.command.dynamic_config().number_of_publishers() == 0 {
            if let Some(code) = child.exited() {
                return Err(failed(format!("the daemon exited at start-up ({code})")));
            }
            if started.elapsed() > Duration::from_secs(10) {
                child.stop();
                return Err(failed("the daemon did not become ready within 10 s"));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        Ok(Self {
            status,
            _services: services,
            _node: node,
            child,
        })
    }
}

/// The simulated knee of a closed-loop demo: which plant, whether it has a
/// load cell, and where the simulator records it.
pub(super) struct SimPlant {
    pub(super) variant: rorag_plant::PlantVariant,
    pub(super) load_cell: bool,
    pub(super) record: PathBuf,
}

/// Starts the simulated sensor, a real `rorag sim` process playing the
/// work walk at constant speed for `play_s` (the profile is already in the
/// walk), one FIFO priority above the control loop when permitted; with
/// `plant`, closing the loop on the simulated knee and recording it.
pub(super) fn start_sim(
    launch: &Launch,
    work: &WorkFiles,
    rate_hz: f64,
    play_s: f64,
    plant: Option<&SimPlant>,
) -> Result<Child, CliError> {
    let mut sim_cmd = std::process::Command::new(&launch.exe);
    sim_cmd
        .args(["sim", "--instance", &launch.instance, "--root-dir"])
        .arg(&launch.root_dir)
        .arg("--input")
        .arg(&work.walk)
        .args(["--rate-hz", &rate_hz.to_string(), "--speed", "constant:1"])
        .args(["--duration-s", &play_s.to_string()])
        .env("RORAG_LOG", &launch.log_level)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(&work.sim_log).map_err(failed)?);
    if launch.fifo {
        sim_cmd.args(["--fifo-priority", &(DEMO_LOOP_PRIORITY + 1).to_string()]);
    }
    if let Some(p) = plant {
        sim_cmd
            .args(["--plant", crate::closed_loop::variant_name(p.variant)])
            .arg("--record")
            .arg(&p.record);
        if !p.load_cell {
            sim_cmd.arg("--no-load-cell");
        }
    }
    Child::spawn(&mut sim_cmd)
}

/// What plays the walk to the daemon: the simulator, or the chain's fake
/// IIO device.
pub(super) trait Player {
    /// Whether it has played everything.
    fn finished(&mut self) -> bool;
    /// A signal came: stop playing.
    fn interrupt(&mut self);
}

impl Player for Child {
    fn finished(&mut self) -> bool {
        self.exited().is_some()
    }
    fn interrupt(&mut self) {
        self.stop();
    }
}

impl Daemon {
    /// Stops the daemon (SIGTERM: it finishes its recording); its exit status.
    pub(super) fn stop(&mut self) -> String {
        self.child.stop()
    }
}

/// Progress, from the daemon's own status service, every 2 s until the
/// player is done (or a signal stops it).
pub(super) fn watch(
    sim: &mut dyn Player,
    daemon: &Daemon,
    interrupted: &AtomicBool,
    played: &Played,
    profile: &SpeedProfile,
) {
    let t0 = Instant::now();
    let mut next = 2.0;
    let mut last_status = None;
    while !sim.finished() {
        if interrupted.load(Ordering::Relaxed) {
            sim.interrupt();
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
        while let Ok(Some(s)) = daemon.status.receive() {
            last_status = Some(*s.payload());
        }
        let t = t0.elapsed().as_secs_f64();
        if t >= next {
            next += 2.0;
            let bar_len = ((t / played.play_s).min(1.0) * 30.0) as usize;
            let st = last_status.unwrap_or_default();
            print!(
                "\r  [{:<30}] {:>5.1} s  speed x{:.2}  {:>6} samples  {} rejected  loop p99 {:.0} us{}   ",
                "#".repeat(bar_len),
                t,
                played_rate(profile, &played.standing, t),
                st.samples,
                st.rejected,
                st.loop_p99_ns as f64 / 1e3,
                if st.sensor_stale != 0 { "  STALE" } else { "" }
            );
            let _ = std::io::stdout().flush();
        }
    }
    println!();
}

/// Once the simulator is done: lets the last commands and records through,
/// then stops the daemon (SIGTERM: it drains the recorder and finishes the
/// file); an error when either failed (the simulator's only when not
/// interrupted). Returns the simulator's log.
pub(super) fn stop_both(
    mut sim: Child,
    daemon: &mut Daemon,
    sim_log: &Path,
    interrupted: &AtomicBool,
) -> Result<String, CliError> {
    let sim_ok = sim.exited().is_some_and(|c| c == "exit status: 0");
    std::thread::sleep(Duration::from_millis(100));
    let daemon_exit = daemon.child.stop();
    let sim_text = std::fs::read_to_string(sim_log).unwrap_or_default();
    if !sim_ok && !interrupted.load(Ordering::Relaxed) {
        return Err(failed(format!("the simulator failed:\n{sim_text}")));
    }
    if daemon_exit != "exit status: 0" {
        return Err(failed(format!(
            "the daemon did not stop cleanly ({daemon_exit})"
        )));
    }
    if interrupted.load(Ordering::Relaxed) {
        println!("interrupted: reporting on what was recorded");
    }
    Ok(sim_text)
}

/// A child process that is stopped (SIGTERM, then SIGKILL) when dropped.
pub(super) struct Child(std::process::Child);

impl Child {
    /// Starts `cmd`.
    pub(super) fn spawn(cmd: &mut std::process::Command) -> Result<Self, CliError> {
        cmd.spawn()
            .map(Child)
            .map_err(|e| failed(format!("cannot start {:?}: {e}", cmd.get_program())))
    }

    /// The exit status once it has exited.
    pub(super) fn exited(&mut self) -> Option<String> {
        self.0.try_wait().ok().flatten().map(|s| s.to_string())
    }

    /// SIGTERM, up to 10 s for a clean exit, then SIGKILL; the exit status.
    pub(super) fn stop(&mut self) -> String {
        if let Some(s) = self.exited() {
            return s;
        }
        // SAFETY: kill(2) of our own child.
        unsafe { libc::kill(self.0.id() as i32, libc::SIGTERM) };
        let until = Instant::now() + Duration::from_secs(10);
        while Instant::now() < until {
            if let Some(s) = self.exited() {
                return s;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.0.kill();
        self.0
            .wait()
            .map_or_else(|e| e.to_string(), |s| s.to_string())
    }
}

impl Drop for Child {
    fn drop(&mut self) {
        if self.exited().is_none() {
            self.stop();
        }
    }
}

/// The playback speed shown at walk time `t`: 0 while standing, else the
/// profile's rate at the walking time (stands before `t` taken out).
fn played_rate(
    profile: &SpeedProfile,
    standing: &[rorag_analysis::scenario::StandingInterval],
    t: f64,
) -> f64 {
    let mut walking_t = t;
    for iv in standing {
        if t > iv.last_motion_s && t <= iv.next_motion_s {
            return 0.0;
        }
        if t > iv.next_motion_s {
            walking_t -= iv.next_motion_s - iv.last_motion_s;
        }
    }
    profile.rate(walking_t)
}
