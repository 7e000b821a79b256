//! The IMU's files (docs/IMU.md): the raw log CSV `rorag calibrate-imu` and
//! `rorag imu` read (and `rorag synth-imu` writes), the IMU config TOML
//! (`[mounting]`, `[estimator]`, `[sensor]`: written commented by
//! `rorag calibrate-imu` and Python `rorag.calibrate_imu`, read with
//! `file:line:column` errors like the gait config), and the thigh CSV
//! `rorag imu` writes (a walk CSV: `t_s,thigh_deg,imu_flags`).
//!
//! Log rules (beyond [`crate::table`]'s): header [`IMU_HEADER`], columns
//! in any order, others ignored; every cell of those seven columns a number
//! (an empty or non-numeric cell is an error with `file:line`); `NaN`/`inf`
//! spelled out are kept, and time order is not checked here: the estimator
//! flags and counts those rows, as it would live.

use std::io::Write as _;
use std::path::Path;

use rorag_imu::{ImuConfig, ImuSample};

use crate::commented::{TableDoc, key, table_of, write_tables};
use crate::config_file::{ConfigFileError, key_at, line_column};
use crate::table::{CsvError, Table, open};

/// The header a raw IMU log needs (for messages).
pub const IMU_HEADER: &str =
    "t_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s";

const ACC: [&str; 3] = ["acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2"];
const GYRO: [&str; 3] = ["gyro_x_rad_s", "gyro_y_rad_s", "gyro_z_rad_s"];

/// A raw IMU log, rows as written.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImuLog {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Specific force, m/s^2, sensor axes.
    pub acc_m_s2: Vec<[f64; 3]>,
    /// Angular rate, rad/s, sensor axes.
    pub gyro_rad_s: Vec<[f64; 3]>,
}

impl ImuLog {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether the log has no rows.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The rows as estimator samples.
    pub fn samples(&self) -> impl Iterator<Item = ImuSample> + Clone + '_ {
        (0..self.len()).map(|i| ImuSample {
            t_s: self.t_s[i],
            acc_m_s2: self.acc_m_s2[i],
            gyro_rad_s: self.gyro_rad_s[i],
        })
    }
}

/// Reads a raw IMU log CSV file.
pub fn load_imu_csv(path: &Path) -> Result<ImuLog, CsvError> {
    let file = open(path)?;
    read_imu_csv(std::io::BufReader::with_capacity(1 << 16, file), path)
}

/// Reads a raw IMU log from `input`; `path` names it in errors.
pub fn read_imu_csv<R: std::io::Read>(input: R, path: &Path) -> Result<ImuLog, CsvError> {
    let mut table = Table::new(input, path, IMU_HEADER)?;
    let t_col = table.require("t_s")?;
    let mut acc_cols = [0; 3];
    let mut gyro_cols = [0; 3];
    for i in 0..3 {
        acc_cols[i] = table.require(ACC[i])?;
        gyro_cols[i] = table.require(GYRO[i])?;
    }
    let mut log = ImuLog::default();
    while let Some(row) = table.next_row()? {
        log.t_s.push(row.number(t_col, "t_s")?);
        let mut acc = [0.0; 3];
        let mut gyro = [0.0; 3];
        for i in 0..3 {
            acc[i] = row.number(acc_cols[i], ACC[i])?;
            gyro[i] = row.number(gyro_cols[i], GYRO[i])?;
        }
        log.acc_m_s2.push(acc);
        log.gyro_rad_s.push(gyro);
    }
    if log.is_empty() {
        return Err(table.empty());
    }
    Ok(log)
}

/// Writes a raw IMU log ([`IMU_HEADER`]), numbers in shortest round-trip
/// form.
pub fn write_imu_csv(path: &Path, log: &ImuLog) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "{IMU_HEADER}")?;
    for i in 0..log.len() {
        let (a, g) = (log.acc_m_s2[i], log.gyro_rad_s[i]);
        writeln!(
            out,
            "{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
            log.t_s[i], a[0], a[1], a[2], g[0], g[1], g[2]
        )?;
    }
    out.flush()
}

/// Writes the thigh CSV of `rorag imu`: `t_s,thigh_deg,imu_flags`, a walk
/// CSV the other tools read (they ignore `imu_flags`, the estimator's
/// [`rorag_imu::ImuFlags`] bits).
pub fn write_thigh_csv(
    path: &Path,
    t_s: &[f64],
    thigh_deg: &[f64],
    flags: &[u16],
) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "t_s,thigh_deg,imu_flags")?;
    for ((t, th), f) in t_s.iter().zip(thigh_deg).zip(flags) {
        writeln!(out, "{t:?},{th:?},{f}")?;
    }
    out.flush()
}

/// The IMU config file's tables, in file order (the one place its keys are
/// documented; a test requires every key to be).
pub const IMU_TABLES: &[TableDoc] = &[
    TableDoc {
        name: "mounting",
        doc: "docs/IMU.md §3: how the IMU sits on the thigh, found by `rorag calibrate-imu`.\n\
              Thigh frame: x forward, y left, z up along the thigh (the world's axes when the\n\
              thigh hangs vertical); flexion is a rotation about -y.",
        keys: &[
            key("thigh_x_in_sensor", "thigh x axis in sensor axes"),
            key("thigh_y_in_sensor", "thigh y axis (left) in sensor axes"),
            key(
                "thigh_z_in_sensor",
                "thigh z axis (up the thigh) in sensor axes",
            ),
            key("gyro_bias_rad_s", "gyro bias at rest, rad/s, sensor axes"),
            key("gravity_m_s2", "|acc| in the still pose, m/s^2"),
            key(
                "sensor_position_m",
                "[x forward, z up] from the hip joint centre, m",
            ),
            key(
                "standing_thigh_deg",
                "thigh angle of the still pose (flexion positive), deg",
            ),
        ],
    },
    TableDoc {
        name: "estimator",
        doc: "docs/IMU.md §2: third-order complementary filter with online gyro bias.",
        keys: &[
            key("crossover_hz", "fc: the filter's triple pole at 2 pi fc"),
            key(
                "init_crossover_hz",
                "f0: crossover right after a (re)start, ramping to fc",
            ),
            key("init_s", "length of that ramp, s"),
            key(
                "max_gap_s",
                "longest interval integrated; longer restarts the estimate",
            ),
            key(
                "accel_gate_fraction",
                "the accelerometer corrects while | |f| - g | <= this * g",
            ),
            key(
                "bias_limit_rad_s",
                "largest online change of the stored bias, rad/s",
            ),
        ],
    },
    TableDoc {
        name: "sensor",
        doc: "docs/IMU.md §4: the sensor's limits, for the bad-input checks.",
        keys: &[
            key("acc_full_scale_m_s2", "accelerometer full scale, m/s^2"),
            key("gyro_full_scale_rad_s", "gyro full scale, rad/s"),
            key(
                "dead_axis_samples",
                "bit-identical readings in a row that make an axis dead",
            ),
        ],
    },
];

/// The IMU config as commented TOML; parses back to exactly `cfg`.
pub fn imu_config_to_commented_toml(cfg: &ImuConfig, header: &str) -> String {
    let mut s = String::new();
    for line in header.lines() {
        s.push_str("# ");
        s.push_str(line);
        s.push('\n');
    }
    write_tables(&mut s, IMU_TABLES, &table_of(cfg), |_, _| None);
    s
}

/// Parses and validates IMU config TOML; `path` names it in errors
/// (`file:line:column` for syntax, unknown tables or keys and wrong types;
/// the field for a value that breaks a rule).
pub fn parse_imu_config(text: &str, path: &Path) -> Result<ImuConfig, ConfigFileError> {
    if let Err(e) = text.parse::<toml::Table>() {
        return Err(ConfigFileError::Syntax {
            path: path.into(),
            location: e.span().map(|s| line_column(text, s.start)),
            message: e.message().trim().to_owned(),
        });
    }
    let cfg: ImuConfig = toml::from_str(text).map_err(|e| {
        let location = e.span().map(|s| line_column(text, s.start));
        let mut message = e.message().trim().to_owned();
        if let Some(key) = location.and_then(|(line, _)| key_at(text, line))
            && !message.contains(&format!("`{}`", key.rsplit('.').next().unwrap_or(&key)))
        {
            message = format!("`{key}`: {message}");
        }
        ConfigFileError::Refused {
            path: path.into(),
            location,
            message,
        }
    })?;
    cfg.validate().map_err(|source| ConfigFileError::Imu {
        path: path.into(),
        source,
    })?;
    Ok(cfg)
}

/// Reads, parses and validates an IMU config file.
pub fn load_imu_config(path: &Path) -> Result<ImuConfig, ConfigFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigFileError::Io {
        path: path.into(),
        source,
    })?;
    parse_imu_config(&text, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<ImuLog, CsvError> {
        read_imu_csv(text.as_bytes(), Path::new("imu.csv"))
    }

    const HEADER: &str =
        "t_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s";

    #[test]
    fn reads_a_log_and_names_bad_rows_by_line() {
        let log = read(&format!("{HEADER}\n0,1,2,3,4,5,6\n0.01,NaN,0,9.8,0,0,0\n")).unwrap();
        assert_eq!(log.len(), 2);
        assert_eq!(log.gyro_rad_s[0], [4.0, 5.0, 6.0]);
        assert!(log.acc_m_s2[1][0].is_nan(), "NaN spelled out is kept");
        let e = read(&format!("{HEADER}\n0,1,2,3,4,5,6\n0.01,1,x,3,4,5,6\n")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "imu.csv:3: column `acc_y_m_s2`: `x` is not a number"
        );
        let e = read(&format!("{HEADER}\n0,1,2,3,4,5,\n")).unwrap_err();
        assert_eq!(e.to_string(), "imu.csv:2: column `gyro_z_rad_s` is empty");
        let e = read("t_s,acc_x_m_s2\n0,1\n").unwrap_err();
        assert!(
            e.to_string().starts_with("imu.csv:1: missing column"),
            "{e}"
        );
        let e = read(&format!("{HEADER}\n0,1,2,3,4,5\n")).unwrap_err();
        assert_eq!(e.to_string(), "imu.csv:2: 6 cells, the header has 7");
    }

    #[test]
    fn the_commented_config_round_trips_and_documents_every_key() {
        let mut cfg = ImuConfig::default();
        cfg.mounting.gyro_bias_rad_s = [1e-3, -0.1 + 0.2 - 0.1, 1.0 / 3.0 * 1e-2];
        cfg.mounting.sensor_position_m = [0.06, -0.22];
        let text = imu_config_to_commented_toml(&cfg, "test");
        assert_eq!(parse_imu_config(&text, Path::new("i.toml")).unwrap(), cfg);
        let values = table_of(&cfg);
        for (table, keys) in &values {
            let doc = IMU_TABLES.iter().find(|t| t.name == table).unwrap();
            for k in keys.as_table().unwrap().keys() {
                assert!(doc.keys.iter().any(|d| d.name == k), "[{table}] {k}");
            }
        }
    }

    #[test]
    fn unknown_keys_and_bad_values_name_the_place() {
        let text = imu_config_to_commented_toml(&ImuConfig::default(), "t");
        let bad = text.replace("[sensor]\n", "[sensor]\nfull_scale = 1\n");
        let line = bad
            .lines()
            .position(|l| l.starts_with("full_scale"))
            .unwrap()
            + 1;
        let e = parse_imu_config(&bad, Path::new("i.toml")).unwrap_err();
        assert!(e.to_string().starts_with(&format!("i.toml:{line}:")), "{e}");
        let bad = text.replace("max_gap_s = 0.025", "max_gap_s = 0.5");
        let e = parse_imu_config(&bad, Path::new("i.toml")).unwrap_err();
        assert!(
            matches!(&e, ConfigFileError::Imu { source, .. } if source.field() == "estimator.max_gap_s"),
            "{e}"
        );
        let e = parse_imu_config("[estimator]\ncrossover_hz = 0.05\n", Path::new("i.toml"))
            .unwrap_err();
        assert!(e.to_string().contains("mounting"), "{e}");
    }
}
