//! The replay of a recording as it is read ([`replay_stream`]): the same
//! steps, commands and checks as [`crate::verify::verify`] on the whole
//! recording in memory, in bounded memory however long the run
//! (`rorag replay --input run.mcap`, `rorag recordings export`).
//!
//! Why a window is enough: the recorder writes every record when the loop
//! hands it over, in step order, except the samples, which wait in the
//! open batch ([`rorag_record::batch`]) until it is full or flushed. A
//! batch whose last sample has step W is written while the recorder handles
//! step W, before that step's command, so once it is read every record of
//! a step below W has been read too: the steps below W are released to the
//! control loop, and what is held is at most one batch (one flush interval)
//! of inputs and recorded commands. A digest of a block of steps is written
//! before the first command after the block, so it too comes before the
//! batch that releases the block's last step. A record of a step already
//! released is not how the recorder writes: the read stops with an error.

use std::collections::{BTreeMap, VecDeque};
use std::path::PathBuf;

use rorag_protocol::{ACK_APPLIED, Command};
use rorag_record::digest::{DIGEST_STEPS, DigestMsg};
use rorag_record::messages::{CommandMsg, ParamsMsg, SensorMsg, StatusMsg, TimingMsg};
use rorag_record::plant::PlantMsg;
use rorag_record::reader::{RecordSink, Streamed};
use rorag_record::steps;

use rorag_daemon::control::ControlLoop;

use crate::verify::{ReplayedStep, Verification, VerifyError};

/// One input held until its step is released.
enum Pending {
    Sample(SensorMsg),
    Dropped(SensorMsg),
    /// A sensor timeout (its recorded command is compared as any other).
    Timeout,
    Params(ParamsMsg),
}

impl Pending {
    /// Which input of one step wins when two claim it (as
    /// [`steps::inputs`] orders them: parameters over timeouts over samples).
    fn rank(&self) -> u8 {
        match self {
            Pending::Sample(_) | Pending::Dropped(_) => 0,
            Pending::Timeout => 1,
            Pending::Params(_) => 2,
        }
    }
}

/// What a replayed step gives the consumer: the step, and the sample it
/// answered (`None` for a timeout).
pub type OnStep<'a> = dyn FnMut(&ReplayedStep, Option<&SensorMsg>) -> Result<(), String> + 'a;

/// The replay as a [`RecordSink`].
struct StreamReplay<'a> {
    lp: Option<ControlLoop>,
    layout: u32,
    decimation: u64,
    /// The batch being decoded.
    batch: Vec<SensorMsg>,
    pending: BTreeMap<u64, Pending>,
    /// Recorded commands not yet compared, by step.
    recorded: BTreeMap<u64, CommandMsg>,
    digests: VecDeque<DigestMsg>,
    /// Replayed commands (as sent: with the recording's layout) no digest
    /// has been checked against yet.
    unchecked: VecDeque<Command>,
    /// Every step below this one has been released.
    released_below: u64,
    /// Samples read.
    samples: u64,
    /// The first sample's stamp (not a dropped one), ns.
    first_t_ns: Option<u64>,
    v: Verification,
    error: Option<VerifyError>,
    on_step: &'a mut OnStep<'a>,
}

impl StreamReplay<'_> {
    fn stop(&mut self, e: VerifyError) -> String {
        let text = e.to_string();
        self.error.get_or_insert(e);
        text
    }

    /// An error when `step` has been released already.
    fn in_order(&self, step: u64) -> Result<(), String> {
        if step < self.released_below {
            return Err(format!(
                "a record of step {step} after the steps up to {} were complete: \
                 not in the order the recorder writes",
                self.released_below - 1
            ));
        }
        Ok(())
    }

    fn hold(&mut self, step: u64, input: Pending) -> Result<(), String> {
        self.in_order(step)?;
        match self.pending.get(&step) {
            Some(held) if held.rank() > input.rank() => {}
            _ => {
                self.pending.insert(step, input);
            }
        }
        Ok(())
    }

    /// Feeds every held input below `below` to the loop, in step order.
    fn release(&mut self, below: u64) -> Result<(), String> {
        let Some(mut lp) = self.lp.take() else {
            return Err(self.stop(VerifyError::Config(
                "no core config in the recording".into(),
            )));
        };
        let result = self.release_with(&mut lp, below);
        self.lp = Some(lp);
        result
    }

    fn release_with(&mut self, lp: &mut ControlLoop, below: u64) -> Result<(), String> {
        while let Some(entry) = self.pending.first_entry() {
            let step = *entry.key();
            if step >= below {
                break;
            }
            let input = entry.remove();
            let expected = lp.step() + 1;
            if step > expected {
                self.v.dropped_steps += step - expected;
                lp.skip_steps(step - expected);
            }
            match input {
                Pending::Sample(s) => {
                    if let Some(command) = lp.on_sample(&s.sample(), s.t_ns) {
                        let r = ReplayedStep {
                            step,
                            command,
                            sample: true,
                        };
                        self.replayed(&r, Some(&s))?;
                    }
                }
                Pending::Dropped(s) => {
                    lp.on_dropped(&s.sample());
                }
                Pending::Timeout => {
                    let r = ReplayedStep {
                        step,
                        command: lp.on_deadline(0),
                        sample: false,
                    };
                    self.replayed(&r, None)?;
                }
                Pending::Params(p) => {
                    let ack = lp.on_params(&p.request());
                    if (ack.result == ACK_APPLIED) != (p.result == ACK_APPLIED) {
                        return Err(self.stop(VerifyError::ParamsDiffer {
                            request_id: p.request_id,
                            step,
                            recorded: p.result,
                            replayed: ack.result,
                        }));
                    }
                }
            }
        }
        self.released_below = self.released_below.max(below);
        self.settle_digests(false);
        Ok(())
    }

    /// Compares one replayed command with the recorded one (as
    /// [`crate::verify::verify`]) and hands it on.
    fn replayed(&mut self, r: &ReplayedStep, sample: Option<&SensorMsg>) -> Result<(), String> {
        self.v.steps += 1;
        // Recorded commands of earlier steps that no replayed step met.
        while self
            .recorded
            .first_key_value()
            .is_some_and(|(&s, _)| s < r.step)
        {
            self.recorded.pop_first();
        }
        match self.recorded.remove(&r.step) {
            Some(c) => {
                self.v.compared += 1;
                if !steps::command_matches(&r.command, &c) {
                    self.v.mismatches += 1;
                    self.v.first_mismatch_step.get_or_insert(r.step);
                }
            }
            None if !r.sample || r.step.is_multiple_of(self.decimation.max(1)) => {
                self.v.missing += 1
            }
            None => {}
        }
        self.unchecked.push_back(Command {
            layout_version: if self.layout == 0 {
                r.command.layout_version
            } else {
                self.layout
            },
            ..r.command
        });
        (self.on_step)(r, sample)
    }

    /// Checks every digest whose steps are all released (all of them at
    /// the `end`), and lets go of replayed commands no digest can cover
    /// any more (counted undigested).
    fn settle_digests(&mut self, end: bool) {
        while let Some(d) = self.digests.front() {
            if !end && d.last_step >= self.released_below {
                break;
            }
            let d = self.digests.pop_front().unwrap_or_default();
            while self
                .unchecked
                .front()
                .is_some_and(|c| c.step < d.first_step)
            {
                self.unchecked.pop_front();
                self.v.undigested += 1;
            }
            let n = self
                .unchecked
                .iter()
                .take_while(|c| c.step <= d.last_step)
                .count();
            let block: Vec<Command> = self.unchecked.drain(..n).collect();
            self.v.digests += 1;
            self.v.digested_commands += d.commands as usize;
            if rorag_record::digest::digest_of(&block).as_ref() != Some(&d) {
                self.v.digest_mismatches += 1;
                self.v
                    .first_digest_mismatch
                    .get_or_insert((d.first_step, d.last_step));
            }
        }
        // A digest comes before the batch that completes its block, so a
        // command two blocks behind the released steps with no digest
        // waiting has none (a crash lost it, or the recording has none).
        let horizon = self.released_below.saturating_sub(2 * DIGEST_STEPS);
        let waiting = self.digests.front().map_or(u64::MAX, |d| d.first_step);
        while self
            .unchecked
            .front()
            .is_some_and(|c| c.step < horizon.min(waiting) || (end && self.digests.is_empty()))
        {
            self.unchecked.pop_front();
            self.v.undigested += 1;
        }
    }
}

impl RecordSink for StreamReplay<'_> {
    fn config(&mut self, core_toml: String, _file_toml: String) {
        match crate::verify::control_loop_of(&core_toml) {
            Ok(lp) => self.lp = Some(lp),
            Err(e) => {
                self.stop(e);
            }
        }
    }
    fn layout(&mut self, layout_version: u32, command_decimation: u64) {
        self.layout = layout_version;
        self.decimation = command_decimation;
    }
    fn sensor_rows(&mut self) -> &mut Vec<SensorMsg> {
        &mut self.batch
    }
    fn sensor_done(&mut self) -> Result<(), String> {
        let mut rows = std::mem::take(&mut self.batch);
        let mut last = None;
        for s in rows.drain(..) {
            self.samples += 1;
            if !s.dropped {
                self.first_t_ns.get_or_insert(s.t_ns);
            }
            last = Some(last.map_or(s.step, |l: u64| l.max(s.step)));
            let step = s.step;
            let input = if s.dropped {
                Pending::Dropped(s)
            } else {
                Pending::Sample(s)
            };
            self.hold(step, input)?;
        }
        self.batch = rows;
        match last {
            Some(w) => self.release(w),
            None => Ok(()),
        }
    }
    fn command(&mut self, c: CommandMsg) -> Result<(), String> {
        self.in_order(c.step)?;
        if c.timeout {
            self.hold(c.step, Pending::Timeout)?;
        }
        self.recorded.insert(c.step, c);
        Ok(())
    }
    fn params(&mut self, p: ParamsMsg) -> Result<(), String> {
        self.hold(p.step, Pending::Params(p))
    }
    fn digest(&mut self, d: DigestMsg) -> Result<(), String> {
        self.digests.push_back(d);
        Ok(())
    }
    fn timing(&mut self, _: TimingMsg) {}
    fn status(&mut self, _: StatusMsg) {}
    fn plant(&mut self, _: PlantMsg) {}
}

/// What [`replay_stream`] found besides the [`Verification`].
#[derive(Debug, Clone, Default)]
pub struct StreamSummary {
    /// The files and the damage of a run cut short.
    pub streamed: Streamed,
    /// Sensor samples read.
    pub samples: u64,
    /// The first (not dropped) sample's stamp, ns.
    pub first_t_ns: Option<u64>,
}

/// Reads the segments of one run and replays them as they are read: every
/// replayed step goes to `on_step` in step order (with the sample it
/// answered), and the recorded commands and digests are checked on the way
/// (the same [`Verification`] as [`crate::verify::verify`] on the run in
/// memory). Memory: one chunk and one batch of steps, whatever the length.
pub fn replay_stream(
    inputs: &[PathBuf],
    on_step: &mut OnStep<'_>,
) -> Result<(Verification, StreamSummary), VerifyError> {
    let mut replay = StreamReplay {
        lp: None,
        layout: 0,
        decimation: 1,
        batch: Vec::new(),
        pending: BTreeMap::new(),
        recorded: BTreeMap::new(),
        digests: VecDeque::new(),
        unchecked: VecDeque::new(),
        released_below: 0,
        samples: 0,
        first_t_ns: None,
        v: Verification::default(),
        error: None,
        on_step,
    };
    let streamed = rorag_record::reader::stream(inputs, &mut replay);
    if let Some(e) = replay.error.take() {
        return Err(e);
    }
    let streamed = streamed?;
    replay
        .release(u64::MAX)
        .map_err(|why| replay.error.take().unwrap_or(VerifyError::Config(why)))?;
    replay.settle_digests(true);
    Ok((
        replay.v,
        StreamSummary {
            streamed,
            samples: replay.samples,
            first_t_ns: replay.first_t_ns,
        },
    ))
}
