//! The recorder thread: everything the control loop does goes, as
//! fixed-size [`Record`]s, through a bounded lock-free SPSC queue (`rtrb`)
//! to an auxiliary thread that writes MCAP through
//! [`rorag_record::SegmentWriter`] (channels and schemas:
//! [`rorag_record::messages`]), sends systemd `STATUS=` lines and logs state
//! changes. The loop's side, [`RecorderHandle::push`], never blocks and
//! never allocates; a full queue drops the record and counts it.
//!
//! Crash bound: a zstd chunk is written when it reaches
//! `recorder.chunk_size_bytes` (uncompressed) or `recorder.flush_interval_ms`
//! has passed; a crash loses at most the open chunk plus what is still in
//! the queue. SIGTERM drains the queue and finishes the file (summary and
//! index), so a clean stop loses nothing.
//!
//! The knee before the log: the recording is opened by the recorder thread,
//! not at start-up, and a file that cannot be created or written (full or
//! failing disk, a directory without write permission) only stops the
//! recording: logged once, `recorder_state` failed in `P/status` and on
//! the STATUS= line, the loop goes on. On start the thread also completes
//! what a crash left unfinished ([`recover_unfinished`]), off the loop and
//! after its own first file exists, so neither READY nor the first command
//! waits for it.
//!
//! The retention budget (`[recorder] max_total_bytes`, `min_free_bytes`;
//! [`rorag_record::retention`]) is kept by this thread too, never by the
//! loop: a pass at start (before the first file, so a full disk of old
//! runs makes room for the new one), after every segment rotation and
//! every [`RETENTION_INTERVAL_S`]. It deletes the oldest closed runs,
//! never this run's files nor those of a run another process still writes;
//! every deletion is logged and counted (`recorder_deleted_files` in
//! `P/status`). When even that leaves less than `min_free_bytes` free, the
//! recording stops cleanly (the open file finished, `recorder_state`
//! failed), and a pass every [`RETRY_INTERVAL_S`] starts a new run once the
//! space is back (`recording_resumed`). After a write error (a full disk
//! below a `min_free_bytes` of 0, an I/O error) the same happens once a pass
//! has deleted an old run. A run that alone exceeds `max_total_bytes` goes
//! on: only closed runs are deleted.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Instant;

use rorag_protocol::{RECORDER_FAILED, RECORDER_OFF, RECORDER_RECORDING};
use rorag_record::retention::Budget;
use rorag_record::{Naming, SegmentWriter, WriteError, WriterOptions};
pub use rorag_record::{Record, RecordingInfo};

use crate::control::RecorderReport;
use crate::daemon_config::{RecorderConfig, RecorderNaming};
use crate::live::{LiveFeed, LiveHealth};
use crate::notify::Notifier;

/// The recorder's health, shared with the control loop (atomics only: the
/// loop reads them into `P/status` without a lock).
#[derive(Debug, Default)]
pub struct Health {
    state: AtomicU32,
    bytes: AtomicU64,
    lost: AtomicU64,
    deleted_files: AtomicU64,
    /// The live view's, when it is on.
    live: Option<Arc<LiveHealth>>,
}

impl Health {
    fn report(&self, drops: u64) -> RecorderReport {
        RecorderReport {
            drops,
            state: self.state.load(Ordering::Relaxed),
            bytes: self.bytes.load(Ordering::Relaxed),
            lost: self.lost.load(Ordering::Relaxed),
            deleted_files: self.deleted_files.load(Ordering::Relaxed),
            live_state: self.live.as_ref().map_or(0, |l| l.state()),
        }
    }
}

/// Seconds between two retention passes while recording: 60 s at about
/// 73 MB an hour is about 1.2 MB of overshoot, far below any budget worth
/// setting; a directory listing and a `statvfs` a minute cost nothing.
pub const RETENTION_INTERVAL_S: u64 = 60;

/// Seconds between two attempts to free space and resume a stopped
/// recording: soon enough that little is lost once space is back, seldom
/// enough that a disk that stays full costs one directory listing per
/// interval.
pub const RETRY_INTERVAL_S: u64 = 5;

/// The retention budget of a `[recorder]` table.
pub fn budget(config: &RecorderConfig) -> Budget {
    Budget {
        max_total_bytes: config.max_total_bytes,
        min_free_bytes: config.min_free_bytes,
    }
}

/// The writer options of a `[recorder]` table.
pub fn writer_options(config: &RecorderConfig) -> WriterOptions {
    WriterOptions {
        path: PathBuf::from(&config.path),
        naming: match config.naming {
            RecorderNaming::Run => Naming::Run,
            RecorderNaming::Exact => Naming::Exact,
        },
        chunk_size_bytes: config.chunk_size_bytes,
        rotate_size_bytes: config.rotate_size_bytes,
        rotate_duration_s: config.rotate_duration_s,
        full_rate_commands: config.full_rate_commands,
    }
}

/// The loop's end of the queue.
pub struct RecorderHandle {
    producer: rtrb::Producer<Record>,
    drops: u64,
    health: Arc<Health>,
}

impl RecorderHandle {
    /// Queues `record`; `false` (and counted) when the queue is full.
    /// Never blocks, never allocates.
    #[inline]
    pub fn push(&mut self, record: Record) -> bool {
        match self.producer.push(record) {
            Ok(()) => true,
            Err(_) => {
                self.drops += 1;
                false
            }
        }
    }

    /// Records dropped so far.
    pub fn drops(&self) -> u64 {
        self.drops
    }

    /// The recorder's account for `P/status` (lock-free reads).
    pub fn report(&self) -> RecorderReport {
        self.health.report(self.drops)
    }
}

/// What the recorder thread did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecorderSummary {
    /// Records taken from the queue.
    pub records: u64,
    /// MCAP messages written.
    pub messages: u64,
    /// Files written (first one first).
    pub files: Vec<PathBuf>,
    /// Write errors (recording stops at the first one; the loop goes on).
    pub error: Option<String>,
}

/// The auxiliary thread (`None`: it could not be started, and the daemon
/// runs without it).
pub struct RecorderThread {
    stop: Arc<AtomicBool>,
    join: Option<JoinHandle<RecorderSummary>>,
}

impl RecorderThread {
    /// Asks the thread to drain the queue, finish the file and stop; waits.
    pub fn finish(self) -> RecorderSummary {
        self.stop.store(true, Ordering::Release);
        match self.join {
            Some(join) => join.join().unwrap_or_else(|_| RecorderSummary {
                error: Some("recorder thread panicked".into()),
                ..Default::default()
            }),
            None => RecorderSummary {
                error: Some("the recorder thread could not be started".into()),
                ..Default::default()
            },
        }
    }
}

/// Where to write, or nothing (status lines and logs only).
#[derive(Debug, Clone)]
pub struct RecorderSetup {
    /// Recorder settings; `enabled` decides whether a file is written.
    pub config: RecorderConfig,
    /// Metadata.
    pub info: RecordingInfo,
}

/// Starts the recorder thread, which opens the recording itself: nothing
/// here can fail the daemon. Returns the loop's handle and the thread (a
/// thread the system refuses is logged, and the daemon runs unrecorded).
pub fn spawn(setup: RecorderSetup, notifier: Notifier) -> (RecorderHandle, RecorderThread) {
    spawn_with_live(setup, notifier, None)
}

/// [`spawn`], the thread also feeding the live view ([`crate::live`]):
/// every record it takes is offered to `live`, after the log and before
/// the file.
pub fn spawn_with_live(
    setup: RecorderSetup,
    notifier: Notifier,
    live: Option<LiveFeed>,
) -> (RecorderHandle, RecorderThread) {
    let (producer, consumer) = rtrb::RingBuffer::new(setup.config.queue_capacity_records);
    let health = Arc::new(Health {
        live: live.as_ref().map(|l| l.health().clone()),
        ..Health::default()
    });
    health.state.store(
        if setup.config.enabled {
            RECORDER_RECORDING
        } else {
            RECORDER_OFF
        },
        Ordering::Relaxed,
    );
    let health2 = health.clone();
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = stop.clone();
    let join = std::thread::Builder::new()
        .name("rorag-recorder".into())
        .spawn(move || recorder_main(consumer, setup, notifier, live, stop2, &health2));
    let join = match join {
        Ok(j) => Some(j),
        Err(e) => {
            tracing::error!(
                event = "recorder_failed",
                error = %e,
                "cannot start the recorder thread; the control loop continues unrecorded"
            );
            health.state.store(RECORDER_FAILED, Ordering::Relaxed);
            None
        }
    };
    (
        RecorderHandle {
            producer,
            drops: 0,
            health,
        },
        RecorderThread { stop, join },
    )
}

/// The recorder thread: opens the recording (after a retention pass),
/// completes a crash's unfinished files in a helper thread, drains the
/// queue into the file, flushes it on time, keeps the retention budget, and
/// on the stop request drains what is left and finishes the file.
fn recorder_main(
    mut consumer: rtrb::Consumer<Record>,
    setup: RecorderSetup,
    notifier: Notifier,
    live: Option<LiveFeed>,
    stop: Arc<AtomicBool>,
    health: &Health,
) -> RecorderSummary {
    let options = writer_options(&setup.config);
    let retention = (setup.config.enabled && options.naming == Naming::Run)
        .then(|| budget(&setup.config))
        .filter(Budget::is_set);
    let mut writing = Writing {
        writer: None,
        summary: RecorderSummary::default(),
        health,
        notifier,
        flush_interval_ms: setup.config.flush_interval_ms,
        last_flush: Instant::now(),
        stale: true,
        seen_sample: false,
        options,
        info: setup.info,
        retention,
        last_pass: Instant::now(),
        segments: 0,
        below_minimum: false,
        warnings: crate::warnings::Warnings::default(),
        live,
        recovery: None,
        gap: (0, 0),
    };
    if setup.config.enabled {
        writing.start(true);
    }
    loop {
        let stopping = stop.load(Ordering::Acquire);
        let n = writing.drain(&mut consumer);
        writing.flush_if_due();
        writing.retention_if_due();
        if stopping && consumer.is_empty() {
            break;
        }
        if n == 0 {
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
    }
    writing.finish()
}

/// Starts [`recover_unfinished`] in a thread of its own, so that the queue
/// keeps draining while a large file is copied. A clean stop joins it (the
/// work is bounded: one pass over files no larger than a segment), so a
/// daemon stopped soon after a crash-restart still leaves the crash's run
/// completed; a process killed meanwhile leaves only the `.part` file,
/// which the next start replaces.
fn spawn_recovery(options: &WriterOptions, own_run: &str) -> Option<JoinHandle<Vec<PathBuf>>> {
    let dir = rorag_record::naming::dir_of(&options.path);
    let stem = rorag_record::naming::stem_of(&options.path);
    let own = own_run.to_string();
    std::thread::Builder::new()
        .name("rorag-recover".into())
        .spawn(move || recover_unfinished(&dir, &stem, &own))
        .map_err(
            |e| tracing::warn!(error = %e, "cannot start the recovery of unfinished recordings"),
        )
        .ok()
}

/// Completes every segment of an earlier run of `stem` in `dir` that has no
/// summary (a crash, `kill -9`) into `<segment>.recovered.mcap` next to it,
/// the original left as it was. Skips `own_run`, files another process
/// holds locked (a daemon still writing them) and segments already
/// recovered. Returns the files written.
pub fn recover_unfinished(dir: &std::path::Path, stem: &str, own_run: &str) -> Vec<PathBuf> {
    let mut written = Vec::new();
    for run in rorag_record::naming::runs_in(dir, stem) {
        if run.id == own_run {
            continue;
        }
        for file in &run.unfinished {
            let in_use = std::fs::File::open(file)
                .map(|f| f.try_lock_shared().is_err())
                .unwrap_or(true);
            if in_use {
                continue;
            }
            let out = rorag_record::naming::recovered_path(file);
            let mut part = out.clone().into_os_string();
            part.push(".part");
            let part = PathBuf::from(part);
            // Our own leftover of an interrupted recovery, never a recording.
            let _ = std::fs::remove_file(&part);
            let done = rorag_record::recover(file, &part).and_then(|r| {
                // Linked, not renamed: a file that appeared meanwhile is
                // not replaced.
                std::fs::hard_link(&part, &out)
                    .map(|()| r)
                    .map_err(|source| rorag_record::RecoverError::Io {
                        path: out.clone(),
                        source,
                    })
            });
            let _ = std::fs::remove_file(&part);
            match done {
                Ok(r) => {
                    tracing::info!(
                        event = "recording_recovered",
                        file = %file.display(),
                        recovered = %out.display(),
                        messages = r.messages,
                        lost = r.damage.as_deref().unwrap_or("nothing"),
                        "completed a recording a crash left unfinished"
                    );
                    written.push(out);
                }
                Err(e) => tracing::warn!(
                    event = "recovery_failed",
                    file = %file.display(),
                    error = %e,
                    "cannot complete an unfinished recording; left as it is"
                ),
            }
        }
    }
    written
}

/// What the recorder thread holds between two passes over the queue.
struct Writing<'a> {
    /// The file; `None` when not recording, or since a write failed.
    writer: Option<SegmentWriter>,
    summary: RecorderSummary,
    health: &'a Health,
    notifier: Notifier,
    flush_interval_ms: u64,
    last_flush: Instant,
    /// Whether the log last said the sensor is stale. Starts true: the
    /// timeouts before the first sample are no news.
    stale: bool,
    seen_sample: bool,
    /// Where and how to write (a resumed recording is a new run of these).
    options: WriterOptions,
    info: RecordingInfo,
    /// The budget, when one is set and the files are named per run.
    retention: Option<Budget>,
    last_pass: Instant,
    /// Segments of the open run when the last pass ran.
    segments: usize,
    /// Whether the recording stopped for want of free space (logged once).
    below_minimum: bool,
    /// The rate-limited warnings (`crate::warnings`).
    warnings: crate::warnings::Warnings,
    /// The live view's end of its hand-off, when it is on.
    live: Option<LiveFeed>,
    /// The recovery of an earlier run's unfinished files, while it runs.
    recovery: Option<JoinHandle<Vec<PathBuf>>>,
    /// Records, and sensor samples among them, lost since the last file
    /// closed (or since start): noted in the next run's `gap` metadata.
    gap: (u64, u64),
}

impl Writing<'_> {
    /// Opens a new run after a retention pass; `first`: at start (a
    /// failure is then the recording's first error; later ones are retries,
    /// logged only when they succeed).
    fn start(&mut self, first: bool) {
        if let Some(pass) = self.retention_pass(None)
            && !pass.met
            && pass.free_bytes < self.retention.map_or(0, |b| b.min_free_bytes)
        {
            self.stop_below_minimum(pass.free_bytes);
            return;
        }
        match SegmentWriter::open(&self.options, &self.info) {
            Ok(mut w) => {
                if first && self.options.naming == Naming::Run {
                    self.recovery = spawn_recovery(&self.options, w.run_id());
                }
                if !first {
                    let (records, samples) = std::mem::take(&mut self.gap);
                    if let Err(e) = w.write_gap(records, samples) {
                        tracing::warn!(error = %e, "cannot note the gap in the new run");
                    }
                    tracing::info!(
                        event = "recording_resumed",
                        run = w.run_id(),
                        lost = self.health.lost.load(Ordering::Relaxed),
                        gap_records = records,
                        gap_samples = samples,
                        "recording again, into a new run"
                    );
                }
                self.segments = w.files().len();
                self.below_minimum = false;
                self.health
                    .state
                    .store(RECORDER_RECORDING, Ordering::Relaxed);
                self.writer = Some(w);
            }
            Err(e) if first => {
                tracing::error!(
                    event = "recorder_failed",
                    error = %e,
                    "cannot start the recording; the control loop continues unrecorded"
                );
                self.health.state.store(RECORDER_FAILED, Ordering::Relaxed);
                self.summary.error = Some(e.to_string());
            }
            Err(_) => {}
        }
    }

    /// One retention pass (when a budget is set), protecting `own` run;
    /// deletions counted in the health. `None`: no budget, or the pass could
    /// not read the file system (logged).
    fn retention_pass(&mut self, own: Option<&str>) -> Option<rorag_record::retention::Pass> {
        let budget = self.retention?;
        self.last_pass = Instant::now();
        let dir = rorag_record::naming::dir_of(&self.options.path);
        let stem = rorag_record::naming::stem_of(&self.options.path);
        let protect: Vec<&str> = own.into_iter().collect();
        match rorag_record::retention::enforce(&dir, &stem, &budget, &protect, false) {
            Ok(pass) => {
                let files: usize = pass.deleted.iter().map(|d| d.files.len()).sum();
                self.health
                    .deleted_files
                    .fetch_add(files as u64, Ordering::Relaxed);
                for (file, error) in &pass.failures {
                    tracing::warn!(file = %file.display(), %error, "cannot delete an old recording");
                }
                Some(pass)
            }
            Err(e) => {
                tracing::warn!(error = %e, "retention pass failed");
                None
            }
        }
    }

    /// Stops recording for want of free space: the open file finished, the
    /// state failed, logged once.
    fn stop_below_minimum(&mut self, free_bytes: u64) {
        let min = self.retention.map_or(0, |b| b.min_free_bytes);
        let reason = format!(
            "{} bytes free, below recorder.min_free_bytes ({min}), and no closed run left to delete",
            free_bytes
        );
        if let Some(w) = self.writer.take() {
            self.summary.files.extend_from_slice(w.files());
            if let Err(e) = w.finish() {
                tracing::warn!(error = %e, "finishing the recording failed");
            }
        }
        if !self.below_minimum {
            tracing::error!(
                event = "recorder_failed",
                error = %reason,
                "recording paused; the control loop continues unrecorded"
            );
        }
        self.below_minimum = true;
        self.health.state.store(RECORDER_FAILED, Ordering::Relaxed);
        self.summary.error.get_or_insert(reason);
    }

    /// The periodic pass (and the pass after a rotation); while the
    /// recording is stopped, the attempt to resume it.
    fn retention_if_due(&mut self) {
        let Some(budget) = self.retention else { return };
        let elapsed = self.last_pass.elapsed().as_secs();
        if let Some(w) = &self.writer {
            let rotated = w.files().len() != self.segments;
            if !rotated && elapsed < RETENTION_INTERVAL_S {
                return;
            }
            self.segments = w.files().len();
            let own = w.run_id().to_string();
            if let Some(pass) = self.retention_pass(Some(&own))
                && pass.free_bytes < budget.min_free_bytes
            {
                self.stop_below_minimum(pass.free_bytes);
            }
            return;
        }
        if self.summary.error.is_none() || elapsed < RETRY_INTERVAL_S {
            return;
        }
        if self.below_minimum {
            // Paused for want of space: try again once the pass finds it.
            self.start(false);
        } else if self
            .retention_pass(None)
            .is_some_and(|pass| !pass.deleted.is_empty())
        {
            // A write error (a full disk): a new run only after a pass
            // freed space, so that a disk that stays full does not get a
            // new, at once failing file every interval.
            self.start(false);
        }
    }

    /// Takes up to 4096 records from the queue (then lets the flush have
    /// its turn), logs and writes each; returns how many it took.
    fn drain(&mut self, consumer: &mut rtrb::Consumer<Record>) -> usize {
        let mut n = 0;
        while let Ok(record) = consumer.pop() {
            n += 1;
            self.summary.records += 1;
            observe(
                &record,
                &mut self.stale,
                &mut self.seen_sample,
                &mut self.warnings,
                &self.notifier,
                self.health,
                &self.summary,
            );
            if let Some(live) = self.live.as_mut() {
                live.offer(&record);
                if matches!(record, Record::Status(_)) {
                    let now_ns = rorag_protocol::clock::monotonic_ns();
                    let _ = self.warnings.live_drops(live.health().drops(), now_ns);
                }
            }
            self.write(&record);
            if n >= 4096 {
                break;
            }
        }
        n
    }

    /// Writes one record; the first failure ends the recording, and every
    /// record after it is counted lost.
    fn write(&mut self, record: &Record) {
        match self.writer.as_mut() {
            Some(w) => match w.write(record) {
                Ok(k) => {
                    self.summary.messages += k;
                    self.health
                        .bytes
                        .store(w.bytes_written(), Ordering::Relaxed);
                }
                Err(e) => {
                    fail(&mut self.summary, self.health, w, e);
                    self.lose(record);
                    self.writer = None;
                    self.last_pass = Instant::now();
                }
            },
            None if self.summary.error.is_some() => self.lose(record),
            None => {}
        }
    }

    /// Counts a record that reached no file (`recorder_lost`, and the gap
    /// the next run notes).
    fn lose(&mut self, record: &Record) {
        self.health.lost.fetch_add(1, Ordering::Relaxed);
        self.gap.0 += 1;
        if matches!(record, Record::Step { .. } | Record::Dropped { .. }) {
            self.gap.1 += 1;
        }
    }

    /// Writes the open chunk once `flush_interval_ms` has passed: what
    /// bounds the loss of a crash in time, not only in chunk size.
    fn flush_if_due(&mut self) {
        if let Some(w) = self.writer.as_mut()
            && self.flush_interval_ms > 0
            && self.last_flush.elapsed().as_millis() as u64 >= self.flush_interval_ms
        {
            self.last_flush = Instant::now();
            match w.flush() {
                Ok(()) => self
                    .health
                    .bytes
                    .store(w.bytes_written(), Ordering::Relaxed),
                Err(e) => {
                    fail(&mut self.summary, self.health, w, e);
                    self.writer = None;
                }
            }
        }
    }

    /// Finishes the file (summary and index) and returns the account.
    fn finish(self) -> RecorderSummary {
        if let Some(recovery) = self.recovery
            && recovery.join().is_err()
        {
            tracing::warn!("the recovery of unfinished recordings panicked");
        }
        let mut summary = self.summary;
        if let Some(w) = self.writer {
            summary.files.extend_from_slice(w.files());
            if let Err(e) = w.finish() {
                tracing::error!(event = "recorder_failed", error = %e, "finishing the recording failed");
                self.health.state.store(RECORDER_FAILED, Ordering::Relaxed);
                summary.error = Some(e.to_string());
            }
        }
        summary
    }
}

/// A write failed: logged, the state set to failed, the error and the
/// files so far kept for the summary (the loop goes on unrecorded).
fn fail(summary: &mut RecorderSummary, health: &Health, w: &SegmentWriter, e: WriteError) {
    tracing::error!(
        event = "recorder_failed",
        error = %e,
        "recording failed; the control loop continues unrecorded"
    );
    health.state.store(RECORDER_FAILED, Ordering::Relaxed);
    summary.error = Some(e.to_string());
    summary.files.extend_from_slice(w.files());
}

/// Logs stale/recovered transitions and the rate-limited warnings
/// ([`crate::warnings`]) and sends `STATUS=` lines (off the loop).
fn observe(
    record: &Record,
    stale: &mut bool,
    seen_sample: &mut bool,
    warnings: &mut crate::warnings::Warnings,
    notifier: &Notifier,
    health: &Health,
    summary: &RecorderSummary,
) {
    let now_ns = rorag_protocol::clock::monotonic_ns();
    match record {
        Record::Timeout { command, .. } => {
            if !*stale && *seen_sample {
                *stale = true;
                warnings.stale(command.sequence, now_ns);
            }
        }
        Record::Step {
            sample, command, ..
        } => {
            warnings.step(sample, command, now_ns);
            let accepted = command.status & rorag_core::Status::REJECTED == 0;
            if !*seen_sample {
                *seen_sample = true;
                tracing::info!(sequence = sample.sequence, "first sensor sample");
            } else if *stale && accepted {
                tracing::info!(
                    sequence = sample.sequence,
                    "sensor back: leaving safe state"
                );
            }
            if accepted {
                *stale = false;
            }
        }
        Record::Dropped { .. } => {}
        Record::Params { request, ack, .. } => warnings.params(request, ack, now_ns),
        Record::Status(s) => {
            warnings.flush(now_ns);
            if notifier.is_active() {
                notifier.status(&status_line(s, health, summary));
            }
        }
    }
}

/// The systemd `STATUS=` line of a status: the loop's counters and the
/// recorder's state, so `systemctl status` shows both.
fn status_line(
    s: &rorag_protocol::DaemonStatus,
    health: &Health,
    summary: &RecorderSummary,
) -> String {
    let recorder = match health.state.load(Ordering::Relaxed) {
        RECORDER_RECORDING => format!(
            "recording {:.1} MB",
            health.bytes.load(Ordering::Relaxed) as f64 / 1e6
        ),
        RECORDER_FAILED => format!(
            "RECORDER FAILED ({}), {} records lost",
            summary.error.as_deref().unwrap_or("?"),
            health.lost.load(Ordering::Relaxed) + s.recorder_drops
        ),
        _ => "not recording".to_string(),
    };
    let recorder = match &health.live {
        Some(l) if l.state() == rorag_protocol::LIVE_FAILED => {
            format!("{recorder}, LIVE VIEW FAILED")
        }
        Some(l) if l.drops() > 0 => format!("{recorder}, live view {} dropped", l.drops()),
        _ => recorder,
    };
    let deleted = health.deleted_files.load(Ordering::Relaxed);
    let recorder = if deleted > 0 {
        format!("{recorder}, {deleted} old recording files deleted by the budget")
    } else {
        recorder
    };
    format!(
        "{} samples, {} rejected, {} deadline misses, {} backlog dropped, {} recorder drops, loop p99 {} us, {recorder}{}",
        s.samples,
        s.rejected,
        s.deadline_misses,
        s.backlog_dropped,
        s.recorder_drops,
        s.loop_p99_ns / 1000,
        if s.sensor_stale != 0 {
            ", SENSOR STALE (safe state)"
        } else {
            ""
        }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_queue_drops_and_counts_without_blocking() {
        let (producer, _consumer) = rtrb::RingBuffer::new(2);
        let mut h = RecorderHandle {
            producer,
            drops: 0,
            health: Arc::default(),
        };
        let r = Record::Status(rorag_protocol::DaemonStatus::default());
        assert!(h.push(r) && h.push(r));
        assert!(!h.push(r));
        assert_eq!(h.drops(), 1);
    }
}
