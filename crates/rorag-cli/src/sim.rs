//! `rorag sim`: publishes a walk as sensor samples over iceoryx2 in real
//! time, at a chosen rate (default 1 kHz, resampled by linear
//! interpolation), optionally time-warped by a speed profile, with optional
//! noise, random drops, silences (sensor dropouts) and NaN bursts for fault
//! tests.
//!
//! Each sample is stamped with `CLOCK_MONOTONIC` at the moment it is
//! published (as a real sensor would), sent on `P/sensor`, then announced on
//! `P/wake` ([`EVENT_SAMPLE`]). Ticks are scheduled on an absolute grid
//! (`clock_nanosleep(TIMER_ABSTIME)`), so the rate does not drift.
//!
//! The axial load of each sample: with a simulated knee (`--plant`), the
//! plant's (0 on the bench, which carries no weight); without one, the
//! walk's `axial_load_n` column, resampled like the angles; NaN (no load
//! cell) without either, or with `--no-load-cell`.
//!
//! With a simulated knee, `--record FILE` writes the knee's own recording
//! when the walk ends ([`rorag_record::plant`]): per tick the sample
//! published, the wearer's recorded knee and the plant's step, which the
//! daemon's recording cannot hold (its sensor knee is the plant's).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use iceoryx2::node::Node;
use iceoryx2::port::notifier::Notifier as EventNotifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::PortFactory;
use rorag_analysis::warp::{SpeedProfile, warp};

use rorag_formats::walk::Walk;
use rorag_protocol::clock::{monotonic_ns, sleep_until_ns};
use rorag_protocol::services::{self as ipc, Ipc, IpcError, Services};
use rorag_protocol::{EVENT_SAMPLE, SENSOR_FLAG_INJECTED_FAULT, SENSOR_FLAG_NO_KNEE, SensorSample};
use rorag_record::plant::PlantMsg;

mod command;

pub use command::{SimArgs, sim_command};

/// Kinds of injected faults.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// Publish nothing (the sensor is silent; sequence numbers still advance).
    Silence,
    /// Publish NaN thigh and knee angles.
    Nan,
}

/// A fault over `[start_s, start_s + duration_s)` of playback time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// What happens.
    pub kind: FaultKind,
    /// Start, seconds from the first sample.
    pub start_s: f64,
    /// Length, seconds.
    pub duration_s: f64,
}

impl Fault {
    /// Parses `START_S:DURATION_S`.
    pub fn parse(kind: FaultKind, text: &str) -> Result<Self, String> {
        let (a, b) = text
            .split_once(':')
            .ok_or_else(|| format!("fault `{text}`: expected START_S:DURATION_S"))?;
        let start_s: f64 = a
            .trim()
            .parse()
            .map_err(|_| format!("fault `{text}`: bad start"))?;
        let duration_s: f64 = b
            .trim()
            .parse()
            .map_err(|_| format!("fault `{text}`: bad duration"))?;
        if !(start_s.is_finite() && start_s >= 0.0 && duration_s.is_finite() && duration_s > 0.0) {
            return Err(format!(
                "fault `{text}`: start must be >= 0 and duration > 0"
            ));
        }
        Ok(Self {
            kind,
            start_s,
            duration_s,
        })
    }

    fn covers(&self, t_s: f64) -> bool {
        t_s >= self.start_s && t_s < self.start_s + self.duration_s
    }
}

/// Everything `rorag sim` needs.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Instance prefix of the services.
    pub instance: String,
    /// The iceoryx2 domain's directory (`[ipc] root_dir` of the daemon).
    pub root_dir: PathBuf,
    /// Publication rate, Hz.
    pub rate_hz: f64,
    /// Playback speed profile applied to the walk (1 = as recorded).
    pub profile: SpeedProfile,
    /// Stop after this much playback time, s (None: at the walk's end).
    pub duration_s: Option<f64>,
    /// White noise added to both angles, standard deviation, degrees.
    pub noise_deg: f64,
    /// Probability that any one sample is dropped (not published).
    pub drop_probability: f64,
    /// Silences and NaN bursts.
    pub faults: Vec<Fault>,
    /// Random seed (noise, drops).
    pub seed: u64,
    /// Sequence number of the first sample.
    pub first_sequence: u64,
    /// Wait this long for a subscriber (the daemon) before publishing, s.
    pub wait_for_subscriber_s: f64,
    /// Stop request (SIGTERM/SIGINT set it when the CLI installs handlers).
    pub stop: Arc<AtomicBool>,
    /// Samples published so far (for progress displays).
    pub published: Arc<AtomicU64>,
    /// Close the loop on a simulated knee: the daemon's commands move
    /// `rorag-plant`'s knee, which is the knee angle published (None: the
    /// walk's recorded knee).
    pub plant: Option<rorag_plant::PlantVariant>,
    /// The sensor has a load cell: samples carry the plant's axial load
    /// (with a plant) or the walk's `axial_load_n` column; false: NaN.
    pub load_cell: bool,
    /// Write the simulated knee's recording here when the walk ends (needs
    /// [`Self::plant`]).
    pub record: Option<PathBuf>,
}

impl SimOptions {
    /// Defaults: 1 kHz, as recorded, no faults, on `instance`.
    pub fn new(instance: &str) -> Self {
        Self {
            instance: instance.to_string(),
            root_dir: PathBuf::from(rorag_protocol::DEFAULT_ROOT_DIR),
            rate_hz: 1000.0,
            profile: SpeedProfile::Constant(1.0),
            duration_s: None,
            noise_deg: 0.0,
            drop_probability: 0.0,
            faults: Vec::new(),
            seed: 1,
            first_sequence: 0,
            wait_for_subscriber_s: 5.0,
            stop: Arc::new(AtomicBool::new(false)),
            published: Arc::new(AtomicU64::new(0)),
            plant: None,
            load_cell: true,
            record: None,
        }
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), String> {
        rorag_protocol::validate_instance(&self.instance).map_err(|e| e.to_string())?;
        if !(self.rate_hz.is_finite() && (1.0..=20_000.0).contains(&self.rate_hz)) {
            return Err(format!(
                "rate {} Hz must be within [1, 20000]",
                self.rate_hz
            ));
        }
        if !self.profile.is_valid() {
            return Err("speed profile rates must be within [0.2, 5]".into());
        }
        if !(self.noise_deg.is_finite() && (0.0..=20.0).contains(&self.noise_deg)) {
            return Err("noise must be within [0, 20] deg".into());
        }
        if !(0.0..=1.0).contains(&self.drop_probability) {
            return Err("drop probability must be within [0, 1]".into());
        }
        if let Some(d) = self.duration_s
            && !(d.is_finite() && d > 0.0)
        {
            return Err("duration must be > 0".into());
        }
        if self.record.is_some() && self.plant.is_none() {
            return Err("--record records the simulated knee: it needs --plant".into());
        }
        Ok(())
    }
}

/// What a simulation did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SimSummary {
    /// Samples published.
    pub published: u64,
    /// Samples not published (drops and silences).
    pub skipped: u64,
    /// Samples published with NaN angles.
    pub nan: u64,
    /// Ticks that started late by more than one period.
    pub late_ticks: u64,
    /// Last sequence number used.
    pub last_sequence: u64,
    /// Commands the simulated knee took (with a plant).
    pub commands: u64,
}

/// The resampled stream: one row per tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Stream {
    /// Playback time of each tick, s.
    pub t_s: Vec<f64>,
    /// Thigh, degrees.
    pub thigh_deg: Vec<f64>,
    /// Knee, degrees (NaN: none).
    pub knee_deg: Vec<f64>,
    /// Axial load, N (NaN: the walk has no `axial_load_n` column).
    pub axial_load_n: Vec<f64>,
}

/// Resamples `walk` at `rate_hz` through `profile`, cut at `duration_s`.
pub fn resample(
    walk: &Walk,
    rate_hz: f64,
    profile: &SpeedProfile,
    duration_s: Option<f64>,
) -> Stream {
    let knee = walk.knee_deg.as_deref().unwrap_or(&[]);
    let w = warp(&walk.t_s, &walk.thigh_deg, knee, profile, rate_hz);
    let n = match duration_s {
        Some(d) => w.t_s.partition_point(|&t| t < d),
        None => w.t_s.len(),
    };
    let axial_load_n = match walk.axial_load_at_times(&w.source_t_s[..n]) {
        Some(load) => load,
        None => vec![f64::NAN; n],
    };
    Stream {
        t_s: w.t_s[..n].to_vec(),
        thigh_deg: w.thigh_deg[..n].to_vec(),
        knee_deg: w.knee_deg[..n].to_vec(),
        axial_load_n,
    }
}

/// xorshift64* (deterministic; statistics need no more).
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        // Box-Muller.
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * core::f64::consts::PI * u2).cos()
    }
}

/// Why `rorag sim` could not publish.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A setting is out of range (exit code 2).
    #[error("{0}")]
    Settings(String),
    /// The walk is too short to resample.
    #[error("the walk yields no samples (fewer than 2 rows?)")]
    EmptyWalk,
    /// iceoryx2 failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The simulated knee's recording could not be written.
    #[error("the simulated knee's recording: {0}")]
    Record(#[from] rorag_record::WriteError),
}

/// Publishes `walk` on `options.instance` until it ends, `duration_s`
/// passes or `stop` is set.
pub fn run_sim(walk: &Walk, options: &SimOptions) -> Result<SimSummary, SimError> {
    options.validate().map_err(SimError::Settings)?;
    let stream = resample(walk, options.rate_hz, &options.profile, options.duration_s);
    if stream.t_s.is_empty() {
        return Err(SimError::EmptyWalk);
    }
    let sensor = Sensor::open(
        &options.instance,
        &options.root_dir,
        options.plant.is_some(),
    )?;
    sensor.wait_for_subscriber(options);
    tracing::info!(
        sensor = %sensor.services.names.sensor,
        samples = stream.t_s.len(),
        rate_hz = options.rate_hz,
        seconds = stream.t_s.last().copied().unwrap_or(0.0),
        "simulating"
    );
    let knee_plant = match options.plant {
        Some(variant) => {
            Some(KneePlant::new(variant, &stream.thigh_deg).map_err(SimError::Settings)?)
        }
        None => None,
    };
    let player = Player {
        stream: &stream,
        options,
        has_knee: walk.knee_deg.is_some() || knee_plant.is_some(),
        knee_plant,
        rng: Rng(options.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1),
        summary: SimSummary::default(),
        // Reserved before the first tick: the loop only fills it.
        plant_rows: options
            .record
            .as_ref()
            .map(|_| Vec::with_capacity(stream.t_s.len())),
    };
    let (summary, plant_rows) = player.play(&sensor);
    if let (Some(path), Some(rows)) = (&options.record, plant_rows) {
        rorag_record::plant::write_plant_recording(path, &options.instance, &rows)?;
        tracing::info!(file = %path.display(), rows = rows.len(), "simulated knee recorded");
    }
    tracing::info!(
        published = summary.published,
        skipped = summary.skipped,
        nan = summary.nan,
        late_ticks = summary.late_ticks,
        "simulation done"
    );
    Ok(summary)
}

/// The sensor's end of the instance: where samples go and how the daemon
/// is woken up. The ports come first, so that they are dropped before the
/// services and the node.
struct Sensor {
    publisher: Publisher<Ipc, SensorSample, ()>,
    /// The daemon's commands, when a simulated knee answers them.
    commands: Option<iceoryx2::port::subscriber::Subscriber<Ipc, rorag_protocol::Command, ()>>,
    wake: EventNotifier<Ipc>,
    services: Services,
    _node: Node<Ipc>,
}

impl Sensor {
    /// Opens the instance's services (after cleaning up dead nodes) and
    /// creates the sensor publisher and the wake-up notifier.
    fn open(instance: &str, root_dir: &Path, with_commands: bool) -> Result<Self, SimError> {
        let domain = rorag_protocol::Domain::new(root_dir).map_err(|e| {
            SimError::Ipc(rorag_protocol::IpcError {
                what: "invalid --root-dir",
                name: None,
                detail: e.to_string(),
            })
        })?;
        let (node, cleaned) = ipc::create_node_in("rorag-sim", &domain)?;
        if cleaned > 0 {
            tracing::info!(
                count = cleaned,
                "removed stale resources of dead iceoryx2 nodes"
            );
        }
        let services = Services::open(&node, instance)?;
        let commands = if with_commands {
            Some(ipc::subscriber(&services.command, 64)?)
        } else {
            None
        };
        // One sensor per instance (the service admits one publisher): say
        // so rather than iceoryx2's error name.
        let publisher = ipc::publisher(&services.sensor).map_err(|e| {
            if services.sensor.dynamic_config().number_of_publishers() >= ipc::SENSOR_MAX_PUBLISHERS
            {
                rorag_protocol::IpcError {
                    what: "another sensor already publishes",
                    name: Some(services.names.sensor.clone()),
                    detail: "one sensor per instance: stop it first".into(),
                }
            } else {
                e
            }
        })?;
        Ok(Self {
            publisher,
            commands,
            wake: ipc::notifier(&services.wake)?,
            services,
            _node: node,
        })
    }

    /// Gives the daemon a moment to connect, so the first samples are not
    /// lost.
    fn wait_for_subscriber(&self, options: &SimOptions) {
        let wait_until = monotonic_ns() + (options.wait_for_subscriber_s.max(0.0) * 1e9) as u64;
        while self
            .services
            .sensor
            .dynamic_config()
            .number_of_subscribers()
            == 0
            && monotonic_ns() < wait_until
            && !options.stop.load(Ordering::Relaxed)
        {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    }
}

/// The publishing loop's state: the stream, the settings, the random
/// source of noise and drops, and the account so far.
struct Player<'a> {
    stream: &'a Stream,
    options: &'a SimOptions,
    has_knee: bool,
    knee_plant: Option<KneePlant>,
    rng: Rng,
    summary: SimSummary,
    /// The simulated knee's recording, one row per tick, when asked for.
    plant_rows: Option<Vec<PlantMsg>>,
}

impl Player<'_> {
    /// Publishes one sample per tick of an absolute grid (starting 1 ms
    /// from now), so the rate does not drift, until the stream ends or
    /// `stop` is set. Returns the account and the simulated knee's rows
    /// (when recorded).
    fn play(mut self, sensor: &Sensor) -> (SimSummary, Option<Vec<PlantMsg>>) {
        let period_ns = (1e9 / self.options.rate_hz) as u64;
        let t0 = monotonic_ns() + 1_000_000;
        for (k, &t_s) in self.stream.t_s.iter().enumerate() {
            if self.options.stop.load(Ordering::Relaxed) {
                break;
            }
            let due = t0 + k as u64 * period_ns;
            let now = monotonic_ns();
            if now < due {
                sleep_until_ns(due);
            } else if now > due + period_ns {
                self.summary.late_ticks += 1;
            }
            let sequence = self.options.first_sequence + k as u64;
            self.summary.last_sequence = sequence;
            let step = match &mut self.knee_plant {
                Some(plant) => {
                    let step =
                        plant.step(sensor, self.stream.thigh_deg[k], period_ns as f64 * 1e-9);
                    self.summary.commands = plant.commands;
                    Some(step)
                }
                None => None,
            };
            let t_ns = monotonic_ns();
            let sample = self.sample(k, t_s, sequence, t_ns);
            self.record_tick(k, sequence, t_ns, sample.is_some(), step);
            let Some(sample) = sample else {
                continue;
            };
            if ipc::send(&sensor.publisher, sample) {
                self.summary.published += 1;
                self.options
                    .published
                    .store(self.summary.published, Ordering::Relaxed);
            }
            ipc::notify(&sensor.wake, EVENT_SAMPLE);
        }
        (self.summary, self.plant_rows)
    }

    /// Adds tick `k` to the simulated knee's recording: `step` (this tick's
    /// plant step, which used the newest command, the answer to the last
    /// sample) completes the last row, then the row of this tick's sample.
    /// Within the capacity reserved: no allocation.
    fn record_tick(
        &mut self,
        k: usize,
        sequence: u64,
        t_ns: u64,
        published: bool,
        step: Option<knee_plant::PlantStep>,
    ) {
        let (Some(rows), Some(plant), Some(step)) =
            (self.plant_rows.as_mut(), &self.knee_plant, step)
        else {
            return;
        };
        if let Some(last) = rows.last_mut() {
            last.load_fraction = step.load_fraction;
            last.pre_swing = step.pre_swing;
            last.current_a = step.current_a;
            last.effective_current_a = step.output.effective_current_a;
            last.contact = step.output.contact;
            last.extension_impact_deg_s = step.output.extension_impact_deg_s;
            last.damper_torque_nm = step.output.damper_torque_nm;
            last.stuck = step.output.stuck;
        }
        let reading = plant.reading();
        if rows.len() < rows.capacity() {
            rows.push(PlantMsg {
                sequence,
                t_ns,
                published,
                thigh_deg: self.stream.thigh_deg[k],
                wearer_knee_deg: self.stream.knee_deg[k],
                knee_plant_deg: reading.knee_deg,
                knee_plant_rate_deg_s: reading.knee_rate_deg_s,
                axial_load_n: reading.axial_load_n,
                // The step after this sample comes with the next tick.
                load_fraction: f64::NAN,
                pre_swing: false,
                current_a: f64::NAN,
                effective_current_a: f64::NAN,
                contact: false,
                extension_impact_deg_s: 0.0,
                damper_torque_nm: f64::NAN,
                stuck: false,
                commands: plant.commands,
            });
        }
    }

    /// Tick `k`'s sample, stamped `t_ns` (now, as a real sensor would): the
    /// stream's angles with noise, or NaN in a NaN burst, and the axial load
    /// (module docs); None (counted skipped) in a silence or when randomly
    /// dropped.
    fn sample(&mut self, k: usize, t_s: f64, sequence: u64, t_ns: u64) -> Option<SensorSample> {
        let options = self.options;
        let silent = options
            .faults
            .iter()
            .any(|f| f.kind == FaultKind::Silence && f.covers(t_s));
        let dropped =
            options.drop_probability > 0.0 && self.rng.uniform() < options.drop_probability;
        if silent || dropped {
            self.summary.skipped += 1;
            return None;
        }
        let nan = options
            .faults
            .iter()
            .any(|f| f.kind == FaultKind::Nan && f.covers(t_s));
        let mut flags = if self.has_knee {
            0
        } else {
            SENSOR_FLAG_NO_KNEE
        };
        let (mut thigh, mut knee) = (self.stream.thigh_deg[k], self.stream.knee_deg[k]);
        let mut load_n = self.stream.axial_load_n[k];
        if let Some(plant) = &self.knee_plant {
            let reading = plant.reading();
            knee = reading.knee_deg;
            load_n = reading.axial_load_n;
        }
        if !options.load_cell {
            load_n = f64::NAN;
        }
        if options.noise_deg > 0.0 {
            thigh += options.noise_deg * self.rng.normal();
            knee += options.noise_deg * self.rng.normal();
        }
        if nan {
            thigh = f64::NAN;
            knee = f64::NAN;
            flags |= SENSOR_FLAG_INJECTED_FAULT;
            self.summary.nan += 1;
        }
        Some(SensorSample::new(sequence, t_ns, thigh, knee, flags).with_axial_load_n(load_n))
    }
}

mod knee_plant;
use knee_plant::KneePlant;

#[cfg(test)]
mod tests {
    use super::*;

    fn walk() -> Walk {
        let t_s: Vec<f64> = (0..=100).map(|i| i as f64 * 0.01).collect();
        let thigh_deg = t_s.iter().map(|t| 10.0 * t).collect();
        Walk {
            t_s,
            thigh_deg,
            knee_deg: None,
            axial_load_n: None,
        }
    }

    #[test]
    fn resampling_interpolates_and_cuts() {
        let s = resample(&walk(), 1000.0, &SpeedProfile::Constant(1.0), Some(0.5));
        assert_eq!(s.t_s.len(), 500);
        assert!((s.thigh_deg[250] - 2.5).abs() < 1e-9);
        assert!(s.knee_deg.iter().all(|k| k.is_nan()));
        assert!(
            s.axial_load_n.iter().all(|l| l.is_nan()),
            "no column: no load"
        );
        let mut loaded = walk();
        loaded.axial_load_n = Some(loaded.t_s.iter().map(|t| 100.0 * t).collect());
        let l = resample(&loaded, 1000.0, &SpeedProfile::Constant(2.0), Some(0.25));
        assert_eq!(l.axial_load_n.len(), l.t_s.len());
        // At twice the speed, playback 0.2 s is the walk's 0.4 s.
        assert!(
            (l.axial_load_n[200] - 40.0).abs() < 1e-6,
            "{}",
            l.axial_load_n[200]
        );
        // Twice as fast: the 1 s walk lasts 0.5 s.
        let fast = resample(&walk(), 1000.0, &SpeedProfile::Constant(2.0), None);
        assert!(
            (fast.t_s.len() as i64 - 501).abs() <= 1,
            "{}",
            fast.t_s.len()
        );
    }

    #[test]
    fn fault_parsing() {
        let f = Fault::parse(FaultKind::Nan, "2.5:0.1").unwrap();
        assert!(f.covers(2.55) && !f.covers(2.6) && !f.covers(2.4));
        assert!(Fault::parse(FaultKind::Nan, "2.5").is_err());
        assert!(Fault::parse(FaultKind::Nan, "-1:1").is_err());
        assert!(Fault::parse(FaultKind::Nan, "1:0").is_err());
    }

    #[test]
    fn noise_is_standard_normal() {
        let mut r = Rng(12345);
        let n = 20000;
        let xs: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }
}
