//! The live view with real processes: a real daemon with `[live]` on, a
//! real WebSocket client speaking the Foxglove protocol (`serverInfo`,
//! `advertise`, `subscribe`, binary message data; subprotocol
//! `foxglove.sdk.v1`, the Foxglove SDK's name of `foxglove.websocket.v1`,
//! the same messages) receives the decimated commands, samples and
//! status while the daemon controls; a client that never reads does not
//! stop the knee's commands; a port in use leaves the daemon controlling,
//! the failure in its log and in `P/status`.

use std::collections::HashMap;
use std::net::TcpStream;
use std::path::Path;
use std::time::{Duration, Instant};

use rorag_protocol::{LIVE_FAILED, LIVE_SERVING};
use rorag_record::messages::command_cdr;
use rorag_suite::daemon::{Client, instance, send_walk, start_daemon, write_config};
use rorag_suite::temp_dir;
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket, stream::MaybeTlsStream};

type Socket = WebSocket<MaybeTlsStream<TcpStream>>;

/// A free loopback port (bound and released: another process could take
/// it in between, which the tests would report as a bind failure).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

fn live_config(dir: &Path, inst: &str, port: u16) -> std::path::PathBuf {
    write_config(
        dir,
        inst,
        &format!(
            "[loop]\ndeadline_ms = 100.0\n[live]\nenabled = true\nbind = \"127.0.0.1:{port}\"\n"
        ),
    )
}

/// The subprotocol the Foxglove SDK's server accepts: the
/// `foxglove.websocket.v1` protocol under its SDK name (current Foxglove
/// and Lichtblick offer both names).
const SUBPROTOCOL: &str = "foxglove.sdk.v1";

/// Connects with the Foxglove subprotocol, retrying while the server
/// thread binds.
fn connect(port: u16) -> Socket {
    let until = Instant::now() + Duration::from_secs(10);
    loop {
        let mut request = format!("ws://127.0.0.1:{port}")
            .into_client_request()
            .expect("request");
        request.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            SUBPROTOCOL.parse().expect("header"),
        );
        match tungstenite::connect(request) {
            Ok((socket, response)) => {
                assert_eq!(
                    response
                        .headers()
                        .get("Sec-WebSocket-Protocol")
                        .and_then(|v| v.to_str().ok()),
                    Some(SUBPROTOCOL)
                );
                if let MaybeTlsStream::Plain(s) = socket.get_ref() {
                    s.set_read_timeout(Some(Duration::from_millis(200)))
                        .expect("timeout");
                }
                return socket;
            }
            Err(e) => {
                assert!(Instant::now() < until, "no live view on {port}: {e}");
                std::thread::sleep(Duration::from_millis(50));
            }
        }
    }
}

/// What the client saw: the server's name, the advertised channels (topic
/// -> (id, encoding, schema name)) and the messages by topic.
#[derive(Default)]
struct Seen {
    server_name: String,
    channels: HashMap<String, (u64, String, String)>,
    messages: HashMap<String, Vec<Vec<u8>>>,
}

/// Reads `serverInfo` and the advertisements of the three topics,
/// subscribes to them, then collects message data for `listen`.
fn watch(port: u16, listen: Duration) -> Seen {
    let mut socket = connect(port);
    let mut seen = Seen::default();
    let until = Instant::now() + Duration::from_secs(10);
    while seen.channels.len() < 3 || seen.server_name.is_empty() {
        assert!(Instant::now() < until, "advertised: {:?}", seen.channels);
        let Ok(Message::Text(text)) = socket.read() else {
            continue;
        };
        let v: serde_json::Value = serde_json::from_str(&text).expect("json");
        match v["op"].as_str() {
            Some("serverInfo") => seen.server_name = v["name"].as_str().unwrap_or("").into(),
            Some("advertise") => {
                for c in v["channels"].as_array().expect("channels") {
                    seen.channels.insert(
                        c["topic"].as_str().expect("topic").into(),
                        (
                            c["id"].as_u64().expect("id"),
                            c["encoding"].as_str().unwrap_or("").into(),
                            c["schemaName"].as_str().unwrap_or("").into(),
                        ),
                    );
                }
            }
            _ => {}
        }
    }
    let topics: Vec<String> = seen.channels.keys().cloned().collect();
    let subscriptions: Vec<serde_json::Value> = topics
        .iter()
        .enumerate()
        .map(|(k, t)| serde_json::json!({"id": k, "channelId": seen.channels[t].0}))
        .collect();
    socket
        .send(Message::text(
            serde_json::json!({"op": "subscribe", "subscriptions": subscriptions}).to_string(),
        ))
        .expect("subscribe");
    let until = Instant::now() + listen;
    while Instant::now() < until {
        match socket.read() {
            Ok(Message::Binary(data)) => {
                // Message data: opcode 1, u32 subscription id, u64 log time, payload.
                assert!(data.len() >= 13 && data[0] == 1, "{:?}", &data[..]);
                let sub = u32::from_le_bytes([data[1], data[2], data[3], data[4]]) as usize;
                seen.messages
                    .entry(topics[sub].clone())
                    .or_default()
                    .push(data[13..].to_vec());
            }
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) => panic!("live view connection: {e}"),
        }
    }
    let _ = socket.close(None);
    seen
}

#[test]
fn a_foxglove_client_receives_the_decimated_commands_samples_and_status() {
    let dir = temp_dir("live-client");
    let inst = instance("live-client");
    let port = free_port();
    let cfg = live_config(&dir, &inst, port);
    let i_max_a = rorag_daemon::daemon_config::RunConfig::load(&cfg)
        .expect("config")
        .core
        .damper
        .i_max_a;
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let watcher = std::thread::spawn(move || watch(port, Duration::from_millis(3500)));
    // The client subscribes within the first second; the walk goes on after.
    std::thread::sleep(Duration::from_millis(500));
    let mut client = Client::new(&inst);
    send_walk(&mut client, 0, 3000);
    let seen = watcher.join().expect("client thread");
    let status = client.status(Duration::from_secs(2)).expect("a status");
    daemon.terminate();
    let log = daemon.log_text();

    assert!(
        seen.server_name.starts_with("rorag"),
        "{}",
        seen.server_name
    );
    assert_eq!(seen.channels["/rorag/command"].1, "cdr");
    assert_eq!(seen.channels["/rorag/command"].2, command_cdr::SCHEMA_NAME);
    assert_eq!(seen.channels["/rorag/sensor"].1, "json");
    assert_eq!(seen.channels["/rorag/status"].1, "json");

    // Commands: 1 in 20 of the (at most) 3000 steps, each a sent command
    // with a current the damper can take.
    let commands: Vec<_> = seen.messages["/rorag/command"]
        .iter()
        .map(|m| command_cdr::decode(m).expect("a CDR command"))
        .collect();
    let answers: Vec<_> = commands.iter().filter(|c| !c.timeout).collect();
    assert!(
        (50..=151).contains(&answers.len()),
        "{} commands; log:\n{log}",
        answers.len()
    );
    for c in &answers {
        assert_eq!(c.step % 20, 0, "decimated by step: {}", c.step);
        assert!(
            c.damper_current_a >= 0.0 && c.damper_current_a <= i_max_a,
            "current {} outside [0, {i_max_a}]",
            c.damper_current_a
        );
        assert!(c.knee_ref_deg.abs() <= 120.0, "{}", c.knee_ref_deg);
        assert!(
            c.gait_phase >= 0.0 && c.gait_phase < 1.0,
            "{}",
            c.gait_phase
        );
        assert!(c.gait_state <= 2, "{}", c.gait_state);
    }
    // Samples: the walk's thigh (10 +- 20 deg) and knee (0..60 deg), at
    // the commands' steps.
    let samples: Vec<serde_json::Value> = seen.messages["/rorag/sensor"]
        .iter()
        .map(|m| serde_json::from_slice(m).expect("sensor JSON"))
        .collect();
    assert!(samples.len() >= 50, "{} samples", samples.len());
    for s in &samples {
        let thigh = s["thigh_deg"].as_f64().expect("thigh");
        let knee = s["knee_deg"].as_f64().expect("knee");
        assert!((-10.0..=30.0).contains(&thigh), "thigh {thigh}");
        assert!((0.0..=60.0).contains(&knee), "knee {knee}");
        assert_eq!(s["step"].as_u64().expect("step") % 20, 0);
    }
    // Status: the daemon says it serves the live view.
    let statuses: Vec<serde_json::Value> = seen.messages["/rorag/status"]
        .iter()
        .map(|m| serde_json::from_slice(m).expect("status JSON"))
        .collect();
    assert!(statuses.len() >= 10, "{} statuses", statuses.len());
    assert!(
        statuses
            .iter()
            .any(|s| s["live_state"].as_u64() == Some(u64::from(LIVE_SERVING)))
    );
    assert_eq!(status.live_state, LIVE_SERVING);
    assert!(log.contains("ws://127.0.0.1:"), "{log}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A client that connects, subscribes and then never reads: the knee's
/// commands go on for every sample (the server drops for that client, the
/// recorder's hand-off drops and counts, nothing waits).
#[test]
fn a_client_that_never_reads_does_not_stop_the_commands() {
    let dir = temp_dir("live-stalled");
    let inst = instance("live-stalled");
    let port = free_port();
    let cfg = live_config(&dir, &inst, port);
    let i_max_a = rorag_daemon::daemon_config::RunConfig::load(&cfg)
        .expect("config")
        .core
        .damper
        .i_max_a;
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut stalled = connect(port);
    let subscribe: Vec<serde_json::Value> = (1..=3)
        .map(|id| serde_json::json!({"id": id, "channelId": id}))
        .collect();
    stalled
        .send(Message::text(
            serde_json::json!({"op": "subscribe", "subscriptions": subscribe}).to_string(),
        ))
        .expect("subscribe");
    let mut client = Client::new(&inst);
    // In blocks the client's command buffer holds, read between them.
    let mut commands = Vec::new();
    for block in 0..6 {
        send_walk(&mut client, block * 500, 500);
        commands.extend(client.commands());
    }
    commands.extend(client.commands_until(Duration::from_secs(3), |c| {
        c.iter().any(|c| c.sequence == 2999)
    }));
    daemon.terminate();
    let answered: std::collections::BTreeSet<u64> = commands.iter().map(|c| c.sequence).collect();
    assert_eq!(answered.len(), 3000, "every sample answered");
    for c in &commands {
        assert!(
            c.damper_current_a >= 0.0 && c.damper_current_a <= i_max_a,
            "{}",
            c.damper_current_a
        );
    }
    drop(stalled);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The port in use: the daemon controls on, says so in its log and in
/// `P/status` (`live_state` failed), and exits as usual.
#[test]
fn a_port_in_use_leaves_the_daemon_controlling_and_reports_it() {
    let dir = temp_dir("live-busy");
    let inst = instance("live-busy");
    let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let port = taken.local_addr().expect("addr").port();
    let cfg = live_config(&dir, &inst, port);
    let mut daemon = start_daemon(&cfg, &[], &[], dir.join("daemon.log"), &inst);
    let mut client = Client::new(&inst);
    send_walk(&mut client, 0, 500);
    let commands = client.commands_until(Duration::from_secs(3), |c| {
        c.iter().any(|c| c.sequence == 499)
    });
    assert!(commands.iter().any(|c| c.sequence == 499), "controlling");
    let status = client
        .status_until(Duration::from_secs(3), |s| s.live_state == LIVE_FAILED)
        .expect("a status");
    assert_eq!(status.live_state, LIVE_FAILED);
    assert!(
        daemon.running(),
        "the daemon must not exit for its live view"
    );
    let exit = daemon.stop();
    let log = daemon.log_text();
    assert!(exit, "clean exit; log:\n{log}");
    assert!(log.contains("live_failed"), "{log}");
    drop(taken);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The layout in the repository (`docs/foxglove/rorag-layout.json`) plots
/// only fields the live view's channels carry, by the paths of the
/// recording's channels: every `/topic.field` names a field of that
/// topic's schema (the CDR command's `ros2msg`, the JSON messages' keys).
#[test]
fn the_foxglove_layout_plots_fields_the_live_channels_carry() {
    let path = rorag_suite::repo_root().join("docs/foxglove/rorag-layout.json");
    let layout: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("layout")).expect("json");
    let command: Vec<&str> = rorag_record::messages::COMMAND_CDR_SCHEMA
        .lines()
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| l.split_whitespace().nth(1))
        .collect();
    let keys = |v: serde_json::Value| -> Vec<String> {
        v.as_object().expect("object").keys().cloned().collect()
    };
    let sensor = keys(serde_json::to_value(rorag_record::messages::SensorMsg::default()).unwrap());
    let status = keys(serde_json::to_value(rorag_protocol::DaemonStatus::default()).unwrap());
    let mut plotted = 0;
    for (id, panel) in layout["configById"].as_object().expect("panels") {
        for p in panel["paths"].as_array().expect("paths") {
            let value = p["value"].as_str().expect("path");
            let (topic, field) = value.rsplit_once('.').expect("topic.field");
            let known = match topic {
                "/rorag/command" => command.contains(&field),
                "/rorag/sensor" => sensor.iter().any(|k| k == field),
                "/rorag/status" => status.iter().any(|k| k == field),
                _ => false,
            };
            assert!(known, "{id}: `{value}` is no field of a live channel");
            plotted += 1;
        }
    }
    for needed in [
        "/rorag/sensor.thigh_deg",
        "/rorag/command.thigh_ref_deg",
        "/rorag/sensor.knee_deg",
        "/rorag/command.knee_ref_deg",
        "/rorag/command.damper_current_a",
        "/rorag/command.gait_phase",
        "/rorag/command.gait_state",
    ] {
        assert!(
            layout["configById"]
                .as_object()
                .unwrap()
                .values()
                .flat_map(|p| p["paths"].as_array().unwrap())
                .any(|p| p["value"] == needed),
            "the layout plots {needed}"
        );
    }
    assert!(plotted >= 7);
}
