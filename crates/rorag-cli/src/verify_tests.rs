//! A recording written in-process by the recorder thread, from commands the
//! control loop computed, replays bit-identically; a dropped record is
//! counted, not hidden.

use super::*;
use rorag_daemon::daemon_config::RecorderConfig;
use rorag_daemon::recorder::{Record, RecorderSetup, RecordingInfo, spawn};

use rorag_daemon::testing::core_config as core;

/// Records 3000 samples (one NaN) and one timeout; `drop_step` is left out.
/// The samples carry an axial load (none for the first 1000: a sensor
/// without a load cell, whose NaN must replay as such).
fn record(dir: &std::path::Path, drop_step: Option<u64>) -> Vec<PathBuf> {
    record_as(dir, drop_step, None, false)
}

/// [`record`], the command of `flip_step` sent with the lowest bit of its
/// current flipped (as a live loop that computed otherwise would have
/// sent it), in the default (decimated) or full-rate recording.
fn record_as(
    dir: &std::path::Path,
    drop_step: Option<u64>,
    flip_step: Option<u64>,
    full_rate_commands: bool,
) -> Vec<PathBuf> {
    let path = dir.join("unit.mcap");
    let setup = RecorderSetup {
        config: RecorderConfig {
            enabled: true,
            path: path.to_string_lossy().into_owned(),
            naming: rorag_daemon::daemon_config::RecorderNaming::Exact,
            full_rate_commands,
            ..Default::default()
        },
        info: RecordingInfo {
            core_toml: toml::to_string(&core()).unwrap(),
            file_toml: String::new(),
            instance: "unit".into(),
        },
    };
    let (mut handle, thread) = spawn(setup, rorag_daemon::notify::Notifier::default());
    let mut lp = ControlLoop::new(Generator::new(&core()).unwrap(), u64::MAX, 0);
    for k in 0..3000u64 {
        let t_ns = 1_000_000_000 + k * 1_000_000;
        let phase = k as f64 * 1e-3 * 2.0 * core::f64::consts::PI / 1.1;
        // Irrational-looking values exercise the float round trip.
        let thigh = if k == 1500 {
            f64::NAN
        } else {
            10.0 + 20.0 * phase.cos() + 1e-7 * (k as f64).sqrt()
        };
        let load_n = if k < 1000 {
            f64::NAN
        } else {
            (700.0 * phase.sin()).max(0.0) + 1e-6 * (k as f64).sqrt()
        };
        let sample =
            rorag_protocol::SensorSample::new(k, t_ns, thigh, 30.0 - 30.0 * phase.cos(), 0)
                .with_axial_load_n(load_n);
        let mut command = lp.on_sample(&sample, t_ns).unwrap();
        if flip_step == Some(command.step) {
            command.damper_current_a = f64::from_bits(command.damper_current_a.to_bits() ^ 1);
        }
        if drop_step != Some(command.step) {
            while !handle.push(Record::Step {
                sample,
                command,
                recv_ns: t_ns + 10,
                sent_ns: t_ns + 20,
            }) {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
        if k == 2000 {
            let command = lp.on_deadline(t_ns + 30);
            assert!(handle.push(Record::Timeout {
                command,
                at_ns: t_ns + 30
            }));
        }
    }
    let summary = thread.finish();
    assert_eq!(summary.error, None);
    summary.files
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rorag-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_recording_written_in_process_replays_bit_identically() {
    let dir = temp_dir("verify-unit");
    let files = record(&dir, None);
    let rec = rorag_record::read(&files).unwrap();
    assert_eq!(rec.sensor.len(), 3000);
    let v = verify(&rec).unwrap();
    // 1 in 40 sample commands (steps 40, 80, ... 3000; the timeout took
    // step 2002) and the timeout; the digests cover all 3001.
    assert_eq!(rec.decimation(), 40);
    assert_eq!(
        (v.compared, v.mismatches, v.missing, v.dropped_steps),
        (75 + 1, 0, 0, 0)
    );
    assert_eq!(
        (
            v.digests,
            v.digested_commands,
            v.digest_mismatches,
            v.undigested
        ),
        (4, 3001, 0, 0)
    );
    let (t, thigh, outs) = recomputed_rows(&rec).unwrap();
    assert_eq!((t.len(), thigh.len(), outs.len()), (3000, 3000, 3000));
    assert!(thigh[1500].is_nan());
    let csv = dir.join("unit.csv");
    let (summary, damage) = recording_to_replay_csv(&files, &csv, false).unwrap();
    assert_eq!(damage, None);
    assert_eq!(summary.rows, 3000);
    assert_eq!(summary.rejected, 1, "the NaN sample");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 3001, "header + one row per sample");
    assert!(text.starts_with(crate::offline::REPLAY_COLUMNS));
    // The streamed replay writes what the replay of the run in memory does.
    let whole = dir.join("whole.csv");
    crate::offline::write_replay_csv(&whole, &t, &thigh, &outs).unwrap();
    assert_eq!(text, std::fs::read_to_string(&whole).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The replay as the file is read gives the verification of the replay of
/// the whole run in memory, figure for figure: decimated or full rate,
/// with a dropped record, with a flipped bit.
#[test]
fn the_streamed_replay_verifies_as_the_replay_in_memory() {
    for (k, (drop_step, flip_step, full)) in [
        (None, None, false),
        (None, None, true),
        (Some(2500), None, false),
        (Some(2500), None, true),
        (None, Some(1234), false),
        (None, Some(1234), true),
    ]
    .into_iter()
    .enumerate()
    {
        let dir = temp_dir(&format!("verify-stream-unit-{k}"));
        let files = record_as(&dir, drop_step, flip_step, full);
        let whole = verify(&rorag_record::read(&files).unwrap()).unwrap();
        let mut steps = Vec::new();
        let (streamed, summary) = crate::verify_stream::replay_stream(&files, &mut |r, _| {
            steps.push(r.step);
            Ok(())
        })
        .unwrap();
        assert_eq!(streamed, whole, "case {k}");
        assert!(steps.windows(2).all(|w| w[0] < w[1]), "in step order");
        assert_eq!(steps.len(), whole.steps);
        assert_eq!(summary.samples, 3000 - u64::from(drop_step.is_some()));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn a_full_rate_recording_compares_every_command_and_its_digests() {
    let dir = temp_dir("verify-full-unit");
    let files = record_as(&dir, None, None, true);
    let rec = rorag_record::read(&files).unwrap();
    assert_eq!(rec.decimation(), 1);
    let v = verify(&rec).unwrap();
    assert_eq!((v.compared, v.mismatches, v.missing), (3001, 0, 0));
    assert_eq!((v.digested_commands, v.digest_mismatches), (3001, 0));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A command the daemon sent that the replay does not compute, in a step
/// the decimated stream leaves out: only its digest can tell, and it does,
/// naming the block's steps.
#[test]
fn a_flipped_bit_in_an_unrecorded_command_fails_the_digest_of_its_block() {
    let dir = temp_dir("verify-flip-unit");
    let files = record_as(&dir, None, Some(1234), false);
    let rec = rorag_record::read(&files).unwrap();
    assert!(
        rec.command.iter().all(|c| c.step != 1234),
        "step 1234 is not one of the recorded 1 in 40"
    );
    let v = verify(&rec).unwrap();
    assert_eq!(v.mismatches, 0, "every recorded command is right");
    assert_eq!(v.digest_mismatches, 1);
    let (first, last) = v.first_digest_mismatch.unwrap();
    assert!(
        first <= 1234 && 1234 <= last && last - first < 1000,
        "{first}..={last}"
    );
    assert!(!v.identical());
    let csv = dir.join("flip.csv");
    let e = recording_to_replay_csv(&files, &csv, false).unwrap_err();
    assert!(e.contains(&format!("steps {first}..={last}")), "{e}");
    assert!(
        !csv.exists(),
        "nothing written for a recording that does not replay"
    );
    // The same flip in a full-rate recording is the command itself.
    let full = temp_dir("verify-flip-full-unit");
    let files = record_as(&full, None, Some(1234), true);
    let v = verify(&rorag_record::read(&files).unwrap()).unwrap();
    assert_eq!((v.mismatches, v.first_mismatch_step), (1, Some(1234)));
    assert_eq!(v.digest_mismatches, 1);
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&full);
}

#[test]
fn a_dropped_record_is_counted_as_a_dropped_step() {
    let dir = temp_dir("verify-drop-unit");
    let files = record_as(&dir, Some(2500), None, true);
    let rec = rorag_record::read(&files).unwrap();
    let v = verify(&rec).unwrap();
    assert_eq!(v.dropped_steps, 1);
    assert_eq!(v.compared, 3000);
    // Decimated, the same drop is the same missing step.
    let dir2 = temp_dir("verify-drop-dec-unit");
    let files = record(&dir2, Some(2500));
    let v = verify(&rorag_record::read(&files).unwrap()).unwrap();
    assert_eq!(v.dropped_steps, 1);
    assert_eq!(v.compared, 76, "75 of the 1 in 40 and the timeout");
    let _ = std::fs::remove_dir_all(&dir2);
    // The loop never saw sample 2500 in replay: what follows may differ,
    // and it is reported, not hidden.
    assert_eq!(v.first_mismatch_step.is_some(), v.mismatches > 0);
    let _ = std::fs::remove_dir_all(&dir);
}
