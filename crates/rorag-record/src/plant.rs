//! The simulated knee's own recording: what `rorag sim --plant --record
//! FILE` writes beside the daemon's recording, so that the closed loop can
//! be scored and plotted. In closed loop the sensor's `knee_deg` is the
//! plant's knee; the wearer's recorded knee is not sensor data, so it lives
//! here, with the plant's state, and never in the daemon's file.
//!
//! One MCAP file (zstd chunks), one channel [`topic::PLANT`] of
//! [`PlantMsg`] (JSON, schema derived like the daemon's channels), log time =
//! the timestamp of the sample published at that tick, so Foxglove lays
//! `knee_plant_deg` and `wearer_knee_deg` on the same time axis as the
//! daemon's `/rorag/command` `knee_ref_deg`. Metadata `rorag` (`version`,
//! `layout_version`, `instance`, `source = "rorag sim"`). Read back with
//! [`crate::reader::read_into`] (into [`crate::Recording::plant`]).
//!
//! The file is written when the simulation ends, from rows the simulator
//! collected in memory it reserved before the first tick: no file I/O and
//! no allocation on its publishing loop.

use std::collections::BTreeMap;
use std::io::{BufWriter, Write};
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::messages::{nan_if_null, schema_of, topic};
use crate::writer::WriteError;

/// `/rorag/sim/plant` message: one simulator tick, the sample it published
/// and the plant step that followed it (docs/PLANT.md), so that a row
/// matches `rorag_analysis::closed_loop::ClosedLoopRow` field for field.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantMsg {
    /// Sequence number of the sample of this tick (also when it was not
    /// published: a silence or a drop).
    pub sequence: u64,
    /// Timestamp of the sample, ns (the sensor's `CLOCK_MONOTONIC`).
    pub t_ns: u64,
    /// Whether the sample was published.
    pub published: bool,
    /// The wearer's thigh played at this tick, deg.
    #[serde(deserialize_with = "nan_if_null")]
    pub thigh_deg: f64,
    /// The wearer's recorded knee at this tick, deg (null: none in the walk).
    #[serde(deserialize_with = "nan_if_null")]
    pub wearer_knee_deg: f64,
    /// The plant's knee published at this tick, deg.
    #[serde(deserialize_with = "nan_if_null")]
    pub knee_plant_deg: f64,
    /// Its rate, deg/s.
    #[serde(deserialize_with = "nan_if_null")]
    pub knee_plant_rate_deg_s: f64,
    /// The plant's axial load at this tick, N (0 in swing and on the
    /// bench); published only with a load cell.
    #[serde(deserialize_with = "nan_if_null")]
    pub axial_load_n: f64,
    /// Ground reaction / body weight over the step that follows (the contact
    /// the plant was given).
    #[serde(deserialize_with = "nan_if_null")]
    pub load_fraction: f64,
    /// That contact was pre-swing, the foot on its forefoot (docs/PLANT.md
    /// §8a).
    #[serde(default)]
    pub pre_swing: bool,
    /// Coil current commanded over that step (the newest command's), A.
    #[serde(deserialize_with = "nan_if_null")]
    pub current_a: f64,
    /// Coil current after the coil's lag at the step's end, A.
    #[serde(deserialize_with = "nan_if_null")]
    pub effective_current_a: f64,
    /// The foot carried load at the step's end.
    pub contact: bool,
    /// Knee speed at the extension stop during the step, deg/s (0: none).
    #[serde(deserialize_with = "nan_if_null")]
    pub extension_impact_deg_s: f64,
    /// Damper torque at the step's end, N m, flexion positive.
    #[serde(deserialize_with = "nan_if_null")]
    pub damper_torque_nm: f64,
    /// The damper held the knee (static friction) at the step's end.
    pub stuck: bool,
    /// Commands the simulated knee had taken by this tick.
    pub commands: u64,
}

/// Writes `rows` to `path` as the simulated knee's recording (module docs);
/// `instance` names the daemon's instance in the metadata.
pub fn write_plant_recording(
    path: &Path,
    instance: &str,
    rows: &[PlantMsg],
) -> Result<(), WriteError> {
    let io = |source| WriteError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mcap_err = |source| WriteError::Mcap {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut writer = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .library(format!("rorag {}", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::with_capacity(256 * 1024, file))
        .map_err(mcap_err)?;
    let mut meta = BTreeMap::new();
    meta.insert("version".to_string(), env!("CARGO_PKG_VERSION").to_string());
    meta.insert(
        "layout_version".to_string(),
        rorag_protocol::LAYOUT_VERSION.to_string(),
    );
    meta.insert("instance".to_string(), instance.to_string());
    meta.insert("source".to_string(), "rorag sim".to_string());
    writer
        .write_metadata(&mcap::records::Metadata {
            name: "rorag".into(),
            metadata: meta,
        })
        .map_err(mcap_err)?;
    let schema = writer
        .add_schema(
            "rorag.SimPlant",
            "jsonschema",
            &schema_of::<PlantMsg>("rorag.SimPlant"),
        )
        .map_err(mcap_err)?;
    let channel = writer
        .add_channel(schema, topic::PLANT, "json", &BTreeMap::new())
        .map_err(mcap_err)?;
    let mut buf = Vec::with_capacity(512);
    for (k, row) in rows.iter().enumerate() {
        buf.clear();
        serde_json::to_writer(&mut buf, row)?;
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: k as u32,
            log_time: row.t_ns,
            publish_time: row.t_ns,
        };
        writer
            .write_to_known_channel(&header, &buf)
            .map_err(mcap_err)?;
    }
    writer.finish().map_err(mcap_err)?;
    let mut sink = writer.into_inner();
    sink.flush().map_err(io)?;
    sink.get_ref().sync_data().map_err(io)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reader::{Recording, read_into};

    #[test]
    fn plant_rows_round_trip_and_nan_reads_back() {
        let dir = std::env::temp_dir().join(format!("rorag-plant-rec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("demo.sim.mcap");
        let rows: Vec<PlantMsg> = (0..500u64)
            .map(|k| PlantMsg {
                sequence: k,
                t_ns: 1_000_000 * (k + 1),
                published: k != 7,
                thigh_deg: 0.1 * k as f64,
                wearer_knee_deg: if k == 3 { f64::NAN } else { 1.0 / 3.0 },
                knee_plant_deg: 2.5,
                axial_load_n: 640.0,
                load_fraction: 0.5,
                contact: true,
                commands: k,
                ..Default::default()
            })
            .collect();
        write_plant_recording(&path, "unit", &rows).unwrap();
        let mut rec = Recording::default();
        read_into(&path, &mut rec, true).unwrap();
        assert_eq!(rec.plant.len(), rows.len());
        assert!(rec.plant[3].wearer_knee_deg.is_nan());
        for (a, b) in rec.plant.iter().zip(&rows).filter(|(a, _)| a.sequence != 3) {
            assert_eq!(a, b);
        }
        assert!(rec.sensor.is_empty() && rec.damage.is_none());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
