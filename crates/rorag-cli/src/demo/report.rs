//! The demo's report: synchronization metrics (MODEL.md §8) of the recorded run
//! against the previous-cycle baseline re-run on the same input, knee RMSE,
//! loop latency, rejected samples, recorder drops and the replay check;
//! with a stop in the walk, the cycle and knee figures are those of the
//! walking periods (from their 3rd stride) and the standing figures of MODEL.md §8
//! (knee_ref deviation, thigh_ref range, share at `i_safe_a`, from 1 s after
//! the last motion) and the time from the first motion to lock are added.

use std::collections::HashMap;

use rorag_analysis::metrics::{
    ClosedLoopMetrics, CycleMetrics, KneeMetrics, StandingMetrics, WARMUP_CYCLES, knee_metrics,
    standing_metrics, time_to_lock_s, walking_cycle_metrics,
};
use rorag_analysis::scenario::StandingInterval;
use rorag_core::{Generator, Status, SyncMode};
use rorag_record::Recording;
use rorag_record::messages::CommandMsg;

use super::{DEMO_MAX_LAG_S, failed};
use crate::error::CliError;
use crate::verify;

/// Latency statistics, ns.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Latency {
    /// Median.
    pub p50_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// Maximum.
    pub max_ns: u64,
}

impl Latency {
    /// Exact quantiles of `v` (ns).
    pub fn of(mut v: Vec<u64>) -> Self {
        if v.is_empty() {
            return Self::default();
        }
        v.sort_unstable();
        let q = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Self {
            p50_ns: q(0.5),
            p99_ns: q(0.99),
            max_ns: v[v.len() - 1],
        }
    }
}

/// What the demo measured.
#[derive(Debug, Clone)]
pub struct DemoReport {
    /// The run's synchronization mode.
    pub mode: SyncMode,
    /// Cycle metrics of the run.
    pub run_cycles: CycleMetrics,
    /// Cycle metrics of the previous-cycle baseline on the same input.
    pub baseline_cycles: CycleMetrics,
    /// Knee metrics of the run (None without knee).
    pub knee: Option<KneeMetrics>,
    /// Sample received -> command sent.
    pub loop_latency: Latency,
    /// Sensor timestamp -> command sent (includes the iceoryx2 hop).
    pub e2e_latency: Latency,
    /// Samples recorded.
    pub samples: usize,
    /// Samples the core rejected.
    pub rejected: usize,
    /// Sequence numbers missing in the recording.
    pub sequence_lost: u64,
    /// Recorder drops (daemon counter).
    pub recorder_drops: u64,
    /// Deadline misses (daemon counter).
    pub deadline_misses: u64,
    /// Replay check.
    pub replay: verify::Verification,
    /// The stands of the walk, in the recording's time (seconds from its
    /// first sample).
    pub standing_intervals: Vec<StandingInterval>,
    /// Standing figures of the run (None without a stand).
    pub standing: Option<StandingMetrics>,
    /// First motion after the first stand -> lock, seconds (None: no stand
    /// or never).
    pub time_to_lock_s: Option<f64>,
    /// The run's `i_safe_a`, A.
    pub i_safe_a: f64,
    /// Closed-loop figures (docs/MODEL.md §8, "Closed loop") of the
    /// simulated knee against `knee_ref` and the wearer's knee; None in open
    /// loop (no simulator recording).
    pub closed_loop: Option<ClosedLoopMetrics>,
}

/// `intervals` (in the played walk's time, sample `k` at `k / rate_hz`)
/// moved onto the recording's time base: each bound becomes the recorded
/// time (`t_s`) of the first kept sample whose walk time (`walk_t_s`)
/// reaches it.
pub fn to_recording_time(
    intervals: &[StandingInterval],
    walk_t_s: &[f64],
    t_s: &[f64],
) -> Vec<StandingInterval> {
    let at = |x: f64| {
        let i = walk_t_s.partition_point(|&w| w < x);
        t_s.get(i)
            .copied()
            .unwrap_or_else(|| t_s.last().copied().unwrap_or(x))
    };
    intervals
        .iter()
        .map(|iv| StandingInterval {
            last_motion_s: at(iv.last_motion_s),
            next_motion_s: at(iv.next_motion_s),
        })
        .collect()
}

/// Computes the report of a recording made with `core`; `standing` are the
/// played walk's stands in its own time (sample sequence `k` at
/// `k / rate_hz`).
pub fn analyse(
    rec: &Recording,
    core: &rorag_core::Config,
    recorder_drops: u64,
    standing: &[StandingInterval],
    rate_hz: f64,
) -> Result<DemoReport, CliError> {
    // A default recording holds 1 command in 20 steps: the figures are
    // computed on every step's, replayed and proved against the recorded
    // commands and digests.
    let filled;
    let (replay, rec) = if rec.decimation() > 1 {
        let mut all = rec.clone();
        let v = verify::fill_commands(&mut all).map_err(failed)?;
        filled = all;
        (v, &filled)
    } else {
        (verify::verify(rec).map_err(failed)?, rec)
    };
    let deadline_misses = deadline_misses(rec);
    let by_step: HashMap<u64, &CommandMsg> = rec
        .command
        .iter()
        .filter(|c| !c.timeout)
        .map(|c| (c.step, c))
        .collect();
    let run = Answered::of(rec, &by_step, rate_hz);
    let intervals = to_recording_time(standing, &run.walk_t_s, &run.t_s);
    let run_cycles = walking_cycle_metrics(&run.t_s, &run.thigh, &run.thigh_ref, &intervals, 0.0);
    let knee_m = walking_knee_metrics(&run, &intervals, core.gait.cycle_time_s);
    let (standing_m, lock) = standing_figures(&run, &intervals, core.damper.i_safe_a);
    let baseline_cycles = baseline_cycles(rec, core, &by_step, &run, &intervals)?;
    let closed_loop = (!rec.plant.is_empty()).then(|| {
        super::closed_loop::metrics(
            &super::closed_loop::rows(rec, &by_step),
            core.damper.i_max_a,
        )
    });
    Ok(DemoReport {
        mode: core.sync.mode,
        run_cycles,
        baseline_cycles,
        knee: knee_m,
        loop_latency: Latency::of(rec.timing.iter().map(|t| t.loop_ns).collect()),
        e2e_latency: Latency::of(rec.timing.iter().map(|t| t.e2e_ns).collect()),
        samples: rec.sensor.len(),
        rejected: run.rejected,
        sequence_lost: sequence_lost(rec),
        recorder_drops,
        deadline_misses,
        replay,
        standing_intervals: intervals,
        standing: standing_m,
        time_to_lock_s: lock,
        i_safe_a: core.damper.i_safe_a,
        closed_loop,
    })
}

/// Deadline misses while the walk lasted: transitions from answering
/// samples to safe-state timeouts that samples followed again (the silence
/// after the last sample is the end of the walk, not a miss).
fn deadline_misses(rec: &Recording) -> u64 {
    let mut deadline_misses = 0;
    let mut by_step_order: Vec<(u64, bool)> =
        rec.command.iter().map(|c| (c.step, c.timeout)).collect();
    by_step_order.sort_unstable();
    let mut pending = false;
    let mut seen_sample = false;
    for &(_, timeout) in &by_step_order {
        if timeout {
            pending = seen_sample;
        } else {
            if pending {
                deadline_misses += 1;
            }
            pending = false;
            seen_sample = true;
        }
    }
    deadline_misses
}

/// The samples the run answered and the core accepted, as columns, with
/// their commands' references and current: what every figure is computed
/// on.
struct Answered {
    /// Seconds from the recording's first sample.
    t_s: Vec<f64>,
    thigh: Vec<f64>,
    knee: Vec<f64>,
    thigh_ref: Vec<f64>,
    knee_ref: Vec<f64>,
    current: Vec<f64>,
    /// The played walk's time of each sample (its sequence over the rate).
    walk_t_s: Vec<f64>,
    /// Answered samples the core rejected (left out of the columns).
    rejected: usize,
}

impl Answered {
    /// The columns of `rec`'s sensor samples that have a command in
    /// `by_step`.
    fn of(rec: &Recording, by_step: &HashMap<u64, &CommandMsg>, rate_hz: f64) -> Self {
        let t_first = rec.sensor.first().map_or(0, |s| s.t_ns);
        let mut a = Self {
            t_s: Vec::new(),
            thigh: Vec::new(),
            knee: Vec::new(),
            thigh_ref: Vec::new(),
            knee_ref: Vec::new(),
            current: Vec::new(),
            walk_t_s: Vec::new(),
            rejected: 0,
        };
        for s in &rec.sensor {
            let Some(c) = by_step.get(&s.step) else {
                continue;
            };
            if c.status & Status::REJECTED != 0 {
                a.rejected += 1;
                continue;
            }
            a.t_s.push((s.t_ns - t_first) as f64 * 1e-9);
            a.thigh.push(s.thigh_deg);
            a.knee.push(s.knee_deg);
            a.thigh_ref.push(c.thigh_ref_deg);
            a.knee_ref.push(c.knee_ref_deg);
            a.current.push(c.damper_current_a);
            a.walk_t_s.push(s.sequence as f64 / rate_hz);
        }
        a
    }
}

/// Knee metrics while walking: each stand and the two strides after it
/// masked (MODEL.md §8: a walking period counts from its 3rd stride); None
/// without a knee angle.
fn walking_knee_metrics(
    run: &Answered,
    intervals: &[StandingInterval],
    stride_s: f64,
) -> Option<KneeMetrics> {
    let walking_knee: Vec<f64> = run
        .knee
        .iter()
        .zip(&run.t_s)
        .map(|(&k, &t)| {
            let standing = intervals
                .iter()
                .any(|iv| t >= iv.last_motion_s && t < iv.next_motion_s + 2.0 * stride_s);
            if standing { f64::NAN } else { k }
        })
        .collect();
    if run.knee.iter().any(|k| k.is_finite()) {
        knee_metrics(&run.t_s, &walking_knee, &run.knee_ref, 0.0, DEMO_MAX_LAG_S)
    } else {
        None
    }
}

/// The standing figures and the time from the first motion after the first
/// stand to lock; both None without a stand.
fn standing_figures(
    run: &Answered,
    intervals: &[StandingInterval],
    i_safe_a: f64,
) -> (Option<StandingMetrics>, Option<f64>) {
    if intervals.is_empty() {
        return (None, None);
    }
    (
        Some(standing_metrics(
            &run.t_s,
            &run.knee,
            &run.knee_ref,
            &run.thigh_ref,
            &run.current,
            intervals,
            i_safe_a,
        )),
        time_to_lock_s(
            &run.t_s,
            &run.thigh,
            &run.thigh_ref,
            intervals[0].next_motion_s,
        ),
    )
}

/// The previous-cycle baseline re-run on the same recorded samples (same
/// timestamps), scored on the same samples as the run.
fn baseline_cycles(
    rec: &Recording,
    core: &rorag_core::Config,
    by_step: &HashMap<u64, &CommandMsg>,
    run: &Answered,
    intervals: &[StandingInterval],
) -> Result<CycleMetrics, CliError> {
    let mut base_cfg = core.clone();
    base_cfg.sync.mode = SyncMode::PreviousCycle;
    let mut g = Generator::new(&base_cfg).map_err(failed)?;
    let mut base_ref = Vec::with_capacity(run.t_s.len());
    for s in &rec.sensor {
        let sample = s.sample();
        let o = g.process(sample.to_core());
        if !o.status.has(Status::REJECTED) && by_step.contains_key(&s.step) {
            base_ref.push(o.thigh_ref_deg);
        }
    }
    base_ref.truncate(run.t_s.len());
    Ok(walking_cycle_metrics(
        &run.t_s[..base_ref.len()],
        &run.thigh[..base_ref.len()],
        &base_ref,
        intervals,
        0.0,
    ))
}

/// Sequence numbers missing between consecutive recorded samples.
fn sequence_lost(rec: &Recording) -> u64 {
    let mut lost = 0;
    for w in rec.sensor.windows(2) {
        if w[1].sequence > w[0].sequence + 1 {
            lost += w[1].sequence - w[0].sequence - 1;
        }
    }
    lost
}

fn us(ns: u64) -> String {
    format!("{:.1} us", ns as f64 / 1e3)
}

/// Prints the report.
pub fn print_report(r: &DemoReport) {
    println!();
    println!(
        "synchronization (MODEL.md §8: reference cycle time - wearer cycle time, after {WARMUP_CYCLES} warm-up cycles)"
    );
    println!(
        "  {:<26} {:>8} {:>8} {:>12} {:>7} {:>6}",
        "reference", "RMSE s", "max s", "cumulative s", "cycles", "lost"
    );
    let row = |name: String, m: &CycleMetrics| {
        println!(
            "  {:<26} {:>8.4} {:>8.4} {:>12.4} {:>7} {:>6}",
            name,
            m.reference.rmse,
            m.reference.max_abs,
            m.reference.cumulative,
            m.wearer_cycles,
            m.lost_cycles
        );
    };
    row(format!("{} (this run)", r.mode.name()), &r.run_cycles);
    row("previous-cycle (baseline)".into(), &r.baseline_cycles);
    match &r.knee {
        Some(k) => println!(
            "knee shape{}: RMSE {:.2} deg, max {:.2} deg ({:.1} % of range), delay {:.0} ms removed",
            if r.closed_loop.is_some() {
                " (knee_ref against the sensor's knee, the simulated one)"
            } else {
                ""
            },
            k.rmse_deg,
            k.max_abs_deg,
            k.max_relative_pct,
            k.lag_s * 1e3
        ),
        None => println!("knee shape: no knee angle in the input"),
    }
    if let Some(m) = &r.closed_loop {
        println!("{}", crate::closed_loop::describe(m));
    }
    if let Some(st) = &r.standing {
        let spans: Vec<String> = r
            .standing_intervals
            .iter()
            .map(|iv| format!("{:.2}-{:.2} s", iv.last_motion_s, iv.next_motion_s))
            .collect();
        println!(
            "standing ({}; MODEL.md §8, from 1 s after the last motion, {} samples): knee_ref within {:.2} deg of the knee, \
             thigh_ref range {:.2} deg, {:.1} % of samples at >= i_safe_a ({:.2} A); first motion -> lock {}",
            spans.join(", "),
            st.samples,
            st.max_knee_deviation_deg,
            st.max_thigh_ref_range_deg,
            100.0 * st.share_at_safe_current,
            r.i_safe_a,
            r.time_to_lock_s
                .map_or_else(|| "never".to_string(), |l| format!("{l:.2} s"))
        );
    }
    println!(
        "loop latency (sample received -> command sent): p50 {}, p99 {}, max {}",
        us(r.loop_latency.p50_ns),
        us(r.loop_latency.p99_ns),
        us(r.loop_latency.max_ns)
    );
    println!(
        "sensor stamp -> command sent (incl. iceoryx2 hop): p50 {}, p99 {}, max {}",
        us(r.e2e_latency.p50_ns),
        us(r.e2e_latency.p99_ns),
        us(r.e2e_latency.max_ns)
    );
    println!(
        "samples: {} recorded, {} rejected, {} lost in transit; deadline misses: {}; recorder drops: {}",
        r.samples, r.rejected, r.sequence_lost, r.deadline_misses, r.recorder_drops
    );
    let digests = if r.replay.digests > 0 {
        format!(
            " and {} of {} digests ({} commands) match",
            r.replay.digests - r.replay.digest_mismatches,
            r.replay.digests,
            r.replay.digested_commands
        )
    } else {
        String::new()
    };
    if r.replay.identical() && r.replay.missing == 0 {
        println!(
            "replay of the recording: all {} recorded commands bit-identical{digests}",
            r.replay.compared
        );
    } else {
        println!(
            "replay of the recording: {} of {} commands DIFFER, {} missing (first at step {:?}), \
             {} of {} digests differ (first over steps {:?})",
            r.replay.mismatches,
            r.replay.compared,
            r.replay.missing,
            r.replay.first_mismatch_step,
            r.replay.digest_mismatches,
            r.replay.digests,
            r.replay.first_digest_mismatch
        );
    }
}
