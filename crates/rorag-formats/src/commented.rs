//! The commented TOML writer: the file `rorag calibrate` writes, the one
//! Python `rorag.save_config` writes and the sample
//! `packaging/etc/rorag/rorag.toml`, every key with its unit and its paper
//! symbol. Numbers are in shortest round-trip form, so the file parses back
//! to exactly the config it came from.
//!
//! [`CORE_TABLES`] and [`DAEMON_TABLES`] are the one place the file's keys
//! are documented: the writer takes the order, the table comments and the
//! key comments from them and the values from the config's serde form. A
//! key the tables do not name is still written (after the documented ones,
//! without a comment), so the file always round-trips; a test requires
//! every key to be documented.

use std::fmt::Write as _;

use rorag_core::Config;

use crate::daemon::DaemonTables;

/// One table of the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TableDoc {
    /// The table's name (`gait`, `loop` ...).
    pub name: &'static str,
    /// The comment above `[name]`; each line becomes a `# ` line.
    pub doc: &'static str,
    /// Its keys, in file order.
    pub keys: &'static [KeyDoc],
}

/// One key of a table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KeyDoc {
    /// The key.
    pub name: &'static str,
    /// The comment after `key = value`: meaning, unit, paper symbol.
    pub doc: &'static str,
    /// For a key that may be left out (an optional value, unset): the
    /// comment line written in its place, saying what applies instead.
    /// `{derived}` is replaced by the value that applies, when the writer
    /// knows it ([`derived_value`]).
    pub absent: Option<&'static str>,
}

pub(crate) const fn key(name: &'static str, doc: &'static str) -> KeyDoc {
    KeyDoc {
        name,
        doc,
        absent: None,
    }
}

const fn optional(name: &'static str, doc: &'static str, absent: &'static str) -> KeyDoc {
    KeyDoc {
        name,
        doc,
        absent: Some(absent),
    }
}

/// The core's tables ([`rorag_core::Config`]), in file order.
pub const CORE_TABLES: &[TableDoc] = &[
    TableDoc {
        name: "gait",
        doc: "MODEL.md §1: gait parameters (paper Figure 4). Angles in degrees,\n\
              flexion positive; times in seconds.",
        keys: &[
            key("thigh_amplitude_deg", "At: thigh peak-to-peak swing"),
            key("thigh_offset_deg", "ht: thigh minimum is -ht"),
            key("knee_stance_flexion_deg", "Ak1: knee flexion in stance"),
            key(
                "knee_stance_extension_deg",
                "Ak2: knee extension in late stance",
            ),
            key("knee_swing_flexion_deg", "Ak3: knee flexion in swing"),
            // A stated Ak4 is kept (it must agree; validation checks it).
            optional(
                "knee_swing_extension_deg",
                "Ak4: knee extension in swing, = Ak3 + Ak1 - Ak2",
                "Ak4 = Ak3 + Ak1 - Ak2 = {derived} is derived (knee_swing_extension_deg may state it).",
            ),
            key("cycle_time_s", "T: gait cycle time, 0.3..5 s"),
            key(
                "stance_time_s",
                "T2: stance half (peak flexion -> peak extension), 0 < T2 < T",
            ),
            key(
                "knee_offset_deg",
                "knee angle of the reference's zero (beyond the paper)",
            ),
        ],
    },
    TableDoc {
        name: "cpg",
        doc: "MODEL.md §2: coupled Rayleigh oscillators, RK4 integration.",
        keys: &[
            key("damping_1", "d1 (paper 0.1)"),
            key("damping_2", "d2 (paper 0.1)"),
            key("coupling_1", "c1 (paper 0.0001)"),
            key("coupling_2", "c2 (paper 0.0001)"),
            key("max_step_s", "longest integration sub-step"),
        ],
    },
    TableDoc {
        name: "sync",
        doc: "MODEL.md §4: frequency control unit.",
        keys: &[
            // The names of `SyncMode::ALL` (a test keeps them in step).
            key("mode", "phase-lock | paper | previous-cycle | open-loop"),
            key(
                "tick_period_s",
                "Ts: increment sampling of eq. 8 (paper 0.05)",
            ),
            key("kp_per_deg", "KP of eq. 8, 1/deg"),
            key("kd_s_per_deg", "KD of eq. 8, s/deg"),
            key("kt_rad_per_s2", "Kt of eq. 10, rad/s per s of dt"),
            key("hysteresis_deg", "turning-point hysteresis of flag A"),
            key(
                "max_frequency_ratio",
                "paper, previous-cycle: W1 within [w/r, w*r] of nominal",
            ),
            key("lock_damping", "phase-lock: loop damping ratio"),
            key(
                "heel_strike_phase",
                "stride fraction from peak thigh flexion to heel strike",
            ),
        ],
    },
    TableDoc {
        name: "filter",
        doc: "MODEL.md §5: first-order Butterworth low-pass, input rejection.",
        keys: &[
            key("thigh_cutoff_hz", "thigh low-pass cutoff"),
            key("knee_cutoff_hz", "knee low-pass cutoff"),
            key("angle_limit_deg", "samples beyond +-this are rejected"),
            key(
                "max_gap_s",
                "longest interval integrated as one; longer is a gap",
            ),
            key(
                "reject_burst_limit",
                "this many rejected samples in a row -> safe state",
            ),
            key(
                "clock_restart_samples",
                "agreeing samples that restart a stepped sensor clock",
            ),
        ],
    },
    TableDoc {
        name: "damper",
        doc: "MODEL.md §6: the damper law, the currents, the coil and the MR damper's Bingham model.",
        keys: &[
            key(
                "law",
                "rorag (held loaded, tracking knee_ref) | passive | fsm",
            ),
            key("i_min_a", "smallest coil current, A"),
            key(
                "i_max_a",
                "largest coil current, A (the model's yield_torque_max_nm there)",
            ),
            key("i_safe_a", "safe-state current, A"),
            optional(
                "i_stand_a",
                "current while standing, A (>= i_safe_a)",
                "i_stand_a: current while standing, A (absent: i_safe_a).",
            ),
            key(
                "coil_time_constant_s",
                "coil L/R: a falling command's slew limit, the rorag law's bandwidth; 0 = none",
            ),
            key("yield_torque_off_nm", "Bingham tau_y at 0 A, N m"),
            key("yield_torque_max_nm", "Bingham tau_y at i_max_a, N m"),
            key("saturation_current_a", "i_s of tau_y's tanh saturation, A"),
            key("viscous_off_nm_s_per_rad", "c0, N m s/rad"),
            key("viscous_per_amp_nm_s_per_rad_a", "c1, N m s/(rad A)"),
            key(
                "shank_inertia_kg_m2",
                "rorag law: shank and foot inertia about the knee",
            ),
            key(
                "shank_moment_kg_m",
                "rorag law: shank and foot first moment m r about the knee",
            ),
            key("thigh_length_m", "rorag law: hip to knee, m"),
            optional(
                "stance_current_a",
                "rorag law: current while loaded, A",
                "stance_current_a: rorag law, current while loaded, A (absent: i_max_a).",
            ),
            key(
                "load_on_n",
                "axial load above which the leg is loaded, N (off below half)",
            ),
            key(
                "release_phase",
                "thigh only: gait phase from which a forward thigh releases",
            ),
            key("passive_current_a", "passive law: the constant current, A"),
            key("fsm_stance_current_a", "fsm law: stance current, A"),
            key(
                "fsm_flexion_target_deg",
                "fsm law: swing flexion damped above, deg",
            ),
            key("fsm_flexion_current_a", "fsm law: current above it, A"),
            key(
                "fsm_extension_target_deg",
                "fsm law: swing extension damped below, deg",
            ),
            key("fsm_extension_current_a", "fsm law: current below it, A"),
        ],
    },
    TableDoc {
        name: "knee",
        doc: "Knee reference shape: \"paper\" = eq. 7 from Ak1..Ak4 (MODEL.md §3); \"template\" =\n\
              the calibrated Fourier series a_0 + sum a_h cos(2 pi h p) + b_h sin(2 pi h p) in the\n\
              oscillator's stride fraction p (beyond the paper; see rorag_core::knee_shape).",
        keys: &[
            key("shape", "paper | template"),
            key("template_cos_deg", "a_0, a_1, ... deg"),
            key("template_sin_deg", "b_0 (0), b_1, ... deg"),
        ],
    },
    TableDoc {
        name: "gait_state",
        doc: "Standing / walking from the thigh (beyond the paper; rorag_core::gait_state).",
        keys: &[
            key("enabled", "false: always walking (the paper's behaviour)"),
            optional(
                "standing_knee_deg",
                "knee reference while standing without a knee angle",
                "standing_knee_deg: knee reference while standing without a knee angle (absent: gait.knee_offset_deg).",
            ),
        ],
    },
];

/// The daemon's tables ([`DaemonTables`]; `rorag replay` ignores them), in
/// file order.
pub const DAEMON_TABLES: &[TableDoc] = &[
    TableDoc {
        name: "ipc",
        doc: "Daemon: iceoryx2 services <instance>/sensor, /wake, /command, /command/event,\n\
              /params, /params/ack, /status (docs/PROTOCOL.md).",
        keys: &[
            key(
                "instance",
                "service-name prefix; e.g. \"knee_left\" / \"knee_right\" for a bilateral wearer",
            ),
            key(
                "sensor_buffer_samples",
                "samples kept while the loop is late, 1..1024; the oldest beyond are lost",
            ),
            key(
                "root_dir",
                "the service user's own directory (0700): iceoryx2 files, instance locks; every client names the same",
            ),
        ],
    },
    TableDoc {
        name: "loop",
        doc: "Daemon: the control loop.",
        keys: &[
            key(
                "deadline_ms",
                "no valid sample for this long -> safe state (i_safe_a), 0.1..100 ms",
            ),
            key(
                "wait",
                "event (sleep on <instance>/wake) | busy (spin; needs a core of its own)",
            ),
            key(
                "status_interval_ms",
                "<instance>/status, STATUS= line, WATCHDOG=1 period",
            ),
        ],
    },
    TableDoc {
        name: "recorder",
        doc: "Daemon: MCAP recording, off the real-time thread.",
        keys: &[
            key(
                "enabled",
                "record (`rorag run --record FILE` also switches it on)",
            ),
            key(
                "path",
                "directory and stem: each run writes <stem>-<UTC start>-<boot>-<NNN>-<SSSS>.mcap",
            ),
            key(
                "naming",
                "run (new files per run, never overwritten) | exact (path is the file; refused if it exists)",
            ),
            key(
                "queue_capacity_records",
                "lock-free queue loop -> recorder, one record per step; full: dropped, counted",
            ),
            key(
                "chunk_size_bytes",
                "zstd chunk (uncompressed, 1024..8388608); a crash loses at most the open chunk",
            ),
            key(
                "flush_interval_ms",
                "... and at most this much time (0: only by size)",
            ),
            key("rotate_size_bytes", "bytes per file (0: never)"),
            key("rotate_duration_s", "seconds per file (0: never)"),
            key(
                "full_rate_commands",
                "every command as sent (lab, ~650 MB/h at 1 kHz) | false: samples full rate, commands 1 in 40 + digests (~73 MB/h)",
            ),
            key(
                "max_total_bytes",
                "the runs together at most this (oldest closed runs deleted; 0: no limit)",
            ),
            key(
                "min_free_bytes",
                "keep this much free on the disk (oldest closed runs deleted, else recording paused; 0: off)",
            ),
        ],
    },
    TableDoc {
        name: "realtime",
        doc: "Daemon: real-time set-up of the control thread; a step the system refuses\n\
              logs a warning and the daemon goes on.",
        keys: &[
            key(
                "lock_memory",
                "mlockall (needs LimitMEMLOCK / CAP_IPC_LOCK)",
            ),
            key(
                "fifo_priority",
                "SCHED_FIFO priority of the control thread, 1..99 (0: off)",
            ),
            key("cpu_affinity", "CPUs for the control thread ([]: any)"),
        ],
    },
    TableDoc {
        name: "live",
        doc: "Daemon: the live view, a Foxglove WebSocket server fed by the recorder thread\n\
              (never the control thread); open ws://<bind> in Foxglove, docs/foxglove/rorag-layout.json.",
        keys: &[
            key(
                "enabled",
                "serve the live view (`rorag demo --live` switches it on)",
            ),
            key(
                "bind",
                "IP:port to listen on (Foxglove's default 127.0.0.1:8765)",
            ),
            key(
                "allow_remote",
                "allow a non-loopback bind: the stream reveals the wearer's gait to anyone who connects",
            ),
        ],
    },
];

/// Which daemon tables [`file_to_commented_toml`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DaemonTablesWritten {
    /// Only those that differ from their defaults: a file of defaults is
    /// exactly what `rorag calibrate` writes.
    Changed,
    /// Every one (the sample config, which shows them all).
    All,
}

/// A complete config file as commented TOML: every core key, its unit and
/// its paper symbol. Parses back to `cfg` exactly (numbers in shortest
/// round-trip form).
pub fn to_commented_toml(cfg: &Config, header: &str) -> String {
    let mut s = String::new();
    for line in header.lines() {
        let _ = writeln!(s, "# {line}");
    }
    let values = table_of(cfg);
    write_tables(&mut s, CORE_TABLES, &values, |table, key| {
        derived_value(cfg, table, key)
    });
    s
}

/// A whole file as commented TOML: the core tables as [`to_commented_toml`]
/// writes them, then the daemon tables `which` selects, each key commented.
pub fn file_to_commented_toml(
    cfg: &Config,
    daemon: &DaemonTables,
    which: DaemonTablesWritten,
    header: &str,
) -> String {
    let mut s = to_commented_toml(cfg, header);
    let values = table_of(daemon);
    let values = match which {
        DaemonTablesWritten::All => values,
        DaemonTablesWritten::Changed => {
            let defaults = table_of(&DaemonTables::default());
            values
                .into_iter()
                .filter(|(name, v)| defaults.get(name) != Some(v))
                .collect()
        }
    };
    if !values.is_empty() {
        let _ = writeln!(
            s,
            "\n# ---- daemon-only tables (ignored by `rorag replay`) ----"
        );
        write_tables(&mut s, DAEMON_TABLES, &values, |_, _| None);
    }
    s
}

/// `value`'s serde form as a TOML table of tables (empty if it has none).
pub(crate) fn table_of<T: serde::Serialize>(value: &T) -> toml::Table {
    match toml::Value::try_from(value) {
        Ok(toml::Value::Table(t)) => t,
        _ => toml::Table::new(),
    }
}

/// The value that applies to an absent optional key, as the file would
/// state it (Ak4 is derived from Ak1..Ak3).
pub fn derived_value(cfg: &Config, table: &str, key: &str) -> Option<String> {
    match (table, key) {
        ("gait", "knee_swing_extension_deg") => {
            Some(format!("{:?}", cfg.gait.knee_swing_extension()))
        }
        _ => None,
    }
}

/// Writes the tables of `docs` that `values` has, in `docs`' order, then
/// any table of `values` that `docs` does not name.
pub(crate) fn write_tables(
    s: &mut String,
    docs: &[TableDoc],
    values: &toml::Table,
    derived: impl Fn(&str, &str) -> Option<String>,
) {
    for table in docs {
        let Some(toml::Value::Table(keys)) = values.get(table.name) else {
            continue;
        };
        let _ = writeln!(s);
        for line in table.doc.lines() {
            let _ = writeln!(s, "# {line}");
        }
        let _ = writeln!(s, "[{}]", table.name);
        for k in table.keys {
            match (keys.get(k.name), k.absent) {
                (Some(v), _) => write_key(s, k.name, v, Some(k.doc)),
                (None, Some(absent)) => {
                    let line = match derived(table.name, k.name) {
                        Some(v) => absent.replace("{derived}", &v),
                        None => absent.to_string(),
                    };
                    let _ = writeln!(s, "# {line}");
                }
                (None, None) => {}
            }
        }
        for (name, v) in keys {
            if !table.keys.iter().any(|k| k.name == name) {
                write_key(s, name, v, None);
            }
        }
    }
    for (name, v) in values {
        if !docs.iter().any(|t| t.name == name) {
            let mut one = toml::Table::new();
            one.insert(name.clone(), v.clone());
            if let Ok(text) = toml::to_string(&one) {
                let _ = write!(s, "\n{text}");
            }
        }
    }
}

/// `key = value`, then the comment aligned at column 46 (at least two
/// spaces after the value); an array's comment follows it after two.
fn write_key(s: &mut String, key: &str, v: &toml::Value, doc: Option<&str>) {
    let text = value_text(v);
    let Some(doc) = doc else {
        let _ = writeln!(s, "{key} = {text}");
        return;
    };
    let pad = match v {
        toml::Value::Array(_) => "  ".to_string(),
        // Aligned by the text within the quotes (as the file always was).
        toml::Value::String(inner) => pad_str(key, inner),
        _ => pad_str(key, &text),
    };
    let _ = writeln!(s, "{key} = {text}{pad}# {doc}");
}

/// A value as the file states it: floats in shortest round-trip form.
fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => format!("{f:?}"),
        toml::Value::Array(items) => format!(
            "[{}]",
            items.iter().map(value_text).collect::<Vec<_>>().join(", ")
        ),
        other => other.to_string(),
    }
}

fn pad_str(key: &str, v: &str) -> String {
    let used = key.len() + 3 + v.len();
    " ".repeat(46usize.saturating_sub(used).max(2))
}

#[cfg(test)]
#[path = "commented_tests.rs"]
mod tests;
