"""A Python client of the RORAG daemon over iceoryx2 0.10 (``pip install
iceoryx2==0.10.0``), written from docs/PROTOCOL.md alone: it plays the
sensor for a few hundred samples, reads the commands back, changes the gait
parameters live and reads the acknowledgement and the status.

    python docs/protocol_client.py [INSTANCE] [SAMPLES] [ROOT_DIR]

ROOT_DIR is the daemon's `[ipc] root_dir` (default /run/rorag): the
client joins the daemon's iceoryx2 domain (PROTOCOL.md, "The iceoryx2
domain") and must run as that directory's owner.

Prints one line per check and exits 0 when the daemon answered every
sample with its sequence number, applied the change and counted the
samples; 1 otherwise. `tests/daemon_python_client.rs` runs it against a
real `rorag run`.
"""

import ctypes
import math
import os
import stat
import sys
import time

import iceoryx2 as iox2

LAYOUT_VERSION = 4
EVENT_SAMPLE, EVENT_PARAMS = 1, 2
STATUS_TIMEOUT_COMMAND = 1 << 16
PARAMS_SET_GAIT, PARAMS_SET_MODE = 1 << 0, 1 << 1
MODE_OPEN_LOOP = 2
ACK_APPLIED = 0


def fnv1a64(data: bytes) -> int:
    """FNV-1a, 64 bit, as PROTOCOL.md gives it."""
    h = 0xCBF29CE484222325
    for b in data:
        h ^= b
        h = (h * 0x100000001B3) % (1 << 64)
    return h


def domain_config(root_dir: str):
    """The iceoryx2 config of the domain of `root_dir`, after the checks
    every party makes: the directory is ours and not group/other-writable."""
    st = os.lstat(root_dir)
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.geteuid() or st.st_mode & 0o022:
        raise SystemExit(f"{root_dir}: not a private directory of uid {os.geteuid()}")
    config = iox2.config.default()
    config.global_cfg.root_path = iox2.Path.new(root_dir.rstrip("/") + "/iceoryx2/")
    config.global_cfg.prefix = iox2.FileName.new(f"rorag_{fnv1a64(root_dir.encode()):016x}_")
    return config


class SensorSample(ctypes.Structure):
    """`rorag::SensorSample`, 48 bytes."""

    _fields_ = [
        ("layout_version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
        ("t_ns", ctypes.c_uint64),
        ("thigh_deg", ctypes.c_double),
        ("knee_deg", ctypes.c_double),
        ("axial_load_n", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "rorag::SensorSample"


class Command(ctypes.Structure):
    """`rorag::Command`, 96 bytes."""

    _fields_ = [
        ("layout_version", ctypes.c_uint32),
        ("status", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
        ("t_ns", ctypes.c_uint64),
        ("step", ctypes.c_uint64),
        ("knee_ref_deg", ctypes.c_double),
        ("thigh_ref_deg", ctypes.c_double),
        ("damper_current_a", ctypes.c_double),
        ("omega_rad_s", ctypes.c_double),
        ("thigh_filtered_deg", ctypes.c_double),
        ("mode", ctypes.c_uint8),
        ("phase_a", ctypes.c_uint8),
        ("phase_b", ctypes.c_uint8),
        ("gait_state", ctypes.c_uint8),
        ("reserved", ctypes.c_uint8 * 4),
        ("params_revision", ctypes.c_uint64),
        ("gait_phase", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "rorag::Command"


class ParamsRequest(ctypes.Structure):
    """`rorag::ParamsRequest`, 88 bytes."""

    _fields_ = [
        ("layout_version", ctypes.c_uint32),
        ("fields", ctypes.c_uint32),
        ("request_id", ctypes.c_uint64),
        ("thigh_amplitude_deg", ctypes.c_double),
        ("thigh_offset_deg", ctypes.c_double),
        ("knee_stance_flexion_deg", ctypes.c_double),
        ("knee_stance_extension_deg", ctypes.c_double),
        ("knee_swing_flexion_deg", ctypes.c_double),
        ("cycle_time_s", ctypes.c_double),
        ("stance_time_s", ctypes.c_double),
        ("knee_offset_deg", ctypes.c_double),
        ("mode", ctypes.c_uint8),
        ("reserved", ctypes.c_uint8 * 7),
    ]

    @staticmethod
    def type_name() -> str:
        return "rorag::ParamsRequest"


class ParamsAck(ctypes.Structure):
    """`rorag::ParamsAck`, 128 bytes."""

    _fields_ = [
        ("layout_version", ctypes.c_uint32),
        ("result", ctypes.c_uint32),
        ("request_id", ctypes.c_uint64),
        ("params_revision", ctypes.c_uint64),
        ("step", ctypes.c_uint64),
        ("message", ctypes.c_char * 96),
    ]

    @staticmethod
    def type_name() -> str:
        return "rorag::ParamsAck"


class DaemonStatus(ctypes.Structure):
    """`rorag::DaemonStatus`, 208 bytes (layout 4)."""

    _fields_ = [("layout_version", ctypes.c_uint32), ("sensor_stale", ctypes.c_uint32)] + [
        (name, ctypes.c_uint64)
        for name in (
            "t_ns samples rejected malformed sequence_lost deadline_misses commands command_failures "
            "recorder_drops params_applied params_refused params_revision loop_p50_ns loop_p99_ns "
            "loop_max_ns e2e_p50_ns e2e_p99_ns e2e_max_ns last_sequence backlog_dropped deadline_late_max_ns"
        ).split()
    ] + [
        ("recorder_state", ctypes.c_uint32),
        ("live_state", ctypes.c_uint32),
        ("recorder_bytes", ctypes.c_uint64),
        ("recorder_lost", ctypes.c_uint64),
        ("recorder_deleted_files", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "rorag::DaemonStatus"


def pubsub(node, name, payload, max_publishers, history):
    """Opens or creates a service with the settings every party uses."""
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .publish_subscribe(payload)
        .max_publishers(max_publishers)
        .max_subscribers(8)
        .max_nodes(32)
        .subscriber_max_buffer_size(1024)
        .history_size(history)
        .enable_safe_overflow(True)
        .open_or_create()
    )


def event(node, name):
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .event()
        .max_notifiers(16)
        .max_listeners(16)
        .max_nodes(32)
        .open_or_create()
    )


def main() -> int:
    instance = sys.argv[1] if len(sys.argv) > 1 else "rorag"
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 300
    root_dir = sys.argv[3] if len(sys.argv) > 3 else "/run/rorag"
    assert ctypes.sizeof(SensorSample) == 48 and ctypes.sizeof(Command) == 96
    assert ctypes.sizeof(ParamsRequest) == 88 and ctypes.sizeof(ParamsAck) == 128
    assert ctypes.sizeof(DaemonStatus) == 208

    node = iox2.NodeBuilder.new().config(domain_config(root_dir)).create(iox2.ServiceType.Ipc)
    # One sensor per instance: the sensor service admits one publisher.
    sensor = pubsub(node, f"{instance}/sensor", SensorSample, 1, 0).publisher_builder().create()
    wake = event(node, f"{instance}/wake").notifier_builder().create()
    commands = pubsub(node, f"{instance}/command", Command, 2, 0).subscriber_builder().buffer_size(1024).create()
    params = pubsub(node, f"{instance}/params", ParamsRequest, 8, 0).publisher_builder().create()
    acks = pubsub(node, f"{instance}/params/ack", ParamsAck, 2, 16).subscriber_builder().buffer_size(16).create()
    status = pubsub(node, f"{instance}/status", DaemonStatus, 2, 1).subscriber_builder().buffer_size(4).create()

    ok = True
    answered = []

    def drain():
        while True:
            s = commands.receive()
            if s is None:
                return
            c = s.payload().contents
            if c.status & STATUS_TIMEOUT_COMMAND == 0:
                answered.append((c.sequence, c.params_revision, c.mode))

    t0 = time.monotonic_ns()
    for k in range(n):
        while time.monotonic_ns() < t0 + k * 1_000_000:
            pass
        phase = 2 * math.pi * k * 1e-3 / 1.1
        # No load cell in this client: axial_load_n NaN.
        sample = SensorSample(
            LAYOUT_VERSION, 0, k, time.monotonic_ns(), 10 + 20 * math.cos(phase), 30 - 30 * math.cos(phase), math.nan
        )
        sensor.send_copy(sample)
        wake.notify_with_custom_event_id(iox2.EventId.new(EVENT_SAMPLE))
        drain()
    deadline = time.monotonic() + 2
    while len(answered) < n and time.monotonic() < deadline:
        time.sleep(0.005)
        drain()
    seqs = [a[0] for a in answered]
    good = seqs == list(range(n))
    ok &= good
    print(f"commands: {len(seqs)} of {n} samples answered in order: {'ok' if good else 'FAILED'}")

    req = ParamsRequest(LAYOUT_VERSION, PARAMS_SET_GAIT | PARAMS_SET_MODE, 42, 40.0, 10.0, 10.5, 2.5, 36.0, 1.3, 0.75, 0.0, MODE_OPEN_LOOP)
    params.send_copy(req)
    wake.notify_with_custom_event_id(iox2.EventId.new(EVENT_PARAMS))
    ack = None
    deadline = time.monotonic() + 2
    while ack is None and time.monotonic() < deadline:
        s = acks.receive()
        if s is not None and s.payload().contents.request_id == 42:
            ack = (s.payload().contents.result, s.payload().contents.params_revision)
        time.sleep(0.002)
    good = ack == (ACK_APPLIED, 1)
    ok &= good
    print(f"params: ack {ack}: {'ok' if good else 'FAILED'}")

    sample = SensorSample(LAYOUT_VERSION, 0, n, time.monotonic_ns(), 10.0, 0.0, math.nan)
    sensor.send_copy(sample)
    wake.notify_with_custom_event_id(iox2.EventId.new(EVENT_SAMPLE))
    deadline = time.monotonic() + 2
    while (not answered or answered[-1][0] != n) and time.monotonic() < deadline:
        time.sleep(0.005)
        drain()
    good = bool(answered) and answered[-1] == (n, 1, MODE_OPEN_LOOP)
    ok &= good
    print(f"after the change: last command {answered[-1] if answered else None}: {'ok' if good else 'FAILED'}")

    last = None
    deadline = time.monotonic() + 2
    while time.monotonic() < deadline:
        s = status.receive()
        if s is not None:
            last = s.payload().contents
            if last.samples == n + 1:
                break
        time.sleep(0.01)
    good = last is not None and last.samples == n + 1 and last.params_applied == 1
    ok &= good
    print(f"status: {last.samples if last else None} samples, {last.params_applied if last else None} change: {'ok' if good else 'FAILED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
