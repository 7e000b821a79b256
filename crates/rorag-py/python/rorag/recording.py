"""Reading ``rorag`` MCAP recordings into numpy arrays (needs the ``mcap``
package: ``pip install rorag[mcap]``).

The daemon records channels with scalar fields and log time = sample time
(the daemon's ``CLOCK_MONOTONIC``). A default recording holds the sensor
samples at full rate in CDR batches (``/rorag/sensor/batch``, read here into
the ``/rorag/sensor`` topic, bit for bit), the commands of every 40th step
and every timeout in CDR (``/rorag/command``), and SHA-256 digests of every
command (``/rorag/command/digest``); a recording with ``[recorder]
full_rate_commands`` holds every sample and command as JSON. The other
channels (status, timing, params) are JSON. :func:`read_mcap` returns a
:class:`Recording`: one dict of arrays per topic, times also relative to the
first sample, the columns of ``Generator.process`` in its dtypes, the
recorded configuration as a :class:`rorag.Config`, and
:meth:`Recording.verify` to replay the recording through the core and
compare every recorded command. The digests of the commands a default
recording leaves out are checked by ``rorag replay`` and ``rorag
verify-recording``, not here (:attr:`Recording.digest_only`). It reads the
file in one forward pass, so a file cut short by a crash (no summary
section) still yields every complete message before the damage
(``recovered``).
"""

from __future__ import annotations

import json
import os
import struct
import warnings
from typing import IO, Any, Dict, Iterable, List, Optional, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

from . import _rorag
from ._checks import input_error

__all__ = ["MCAP_MAGIC", "Recording", "Verification", "read_mcap", "read_mcap_info"]

PathLike = Union[str, "os.PathLike[str]"]
Records = Tuple[Dict[str, List[Dict[str, Any]]], Dict[str, List[int]], Dict[str, Dict[str, str]], bool, str,
                Dict[str, List[npt.NDArray[Any]]]]

#: The first bytes of every MCAP file.
MCAP_MAGIC = b"\x89MCAP0\r\n"
#: ``rorag_protocol::SENSOR_FLAG_NO_KNEE``: the sample carries no knee angle
#: (the control loop then feeds the core NaN). :meth:`Recording.verify`
#: would report every such sample as a mismatch if this ever disagreed.
SENSOR_FLAG_NO_KNEE = 1

#: Topics of a daemon recording (``rorag_record::topic``).
SENSOR, COMMAND, STATUS, TIMING, PARAMS = (
    "/rorag/sensor", "/rorag/command", "/rorag/status", "/rorag/timing", "/rorag/params")
#: The full-rate sensor batches of a default recording, and the command digests.
SENSOR_BATCH, COMMAND_DIGEST = "/rorag/sensor/batch", "/rorag/command/digest"

#: The columns of a sensor batch (``rorag_record::batch``): name, bytes,
#: dtype, and whether stored as differences to the previous row.
_BATCH_COLUMNS = (("step", 8, "<u8", True), ("sequence", 8, "<u8", True), ("t_ns", 8, "<u8", True),
                  ("thigh_deg", 8, "<f8", False), ("knee_deg", 8, "<f8", False),
                  ("axial_load_n", 8, "<f8", False), ("flags", 4, "<u4", False), ("dropped", 1, "u1", False))
#: A CDR command (``rorag_record::messages::command_cdr``): its fields after
#: the 4-byte encapsulation header.
_COMMAND_CDR = struct.Struct("<4xQQQdddddBBBBIdQ?")
_COMMAND_CDR_FIELDS = ("step", "sequence", "t_ns", "knee_ref_deg", "thigh_ref_deg", "damper_current_a",
                       "omega_rad_s", "thigh_filtered_deg", "mode", "phase_a", "phase_b", "gait_state",
                       "status", "gait_phase", "params_revision", "timeout")


def _decode_batch(data: bytes, out: Dict[str, List[npt.NDArray[Any]]]) -> None:
    """Appends the columns of one ``/rorag/sensor/batch`` message to ``out``."""
    if data[:4] != b"\x00\x01\x00\x00" or len(data) < 12:
        raise ValueError("not a little-endian CDR sensor batch")
    n, length = struct.unpack_from("<II", data, 4)
    raw = np.frombuffer(data, dtype=np.uint8, offset=12)
    if length != n * 53 or raw.size != length:
        raise ValueError(f"a sensor batch of {n} samples declares {length} bytes and holds {raw.size}")
    at = 0
    for name, width, dtype, delta in _BATCH_COLUMNS:
        planes = raw[at:at + width * n].reshape(width, n)
        col = np.ascontiguousarray(planes.T).view(dtype).reshape(n)
        if delta:
            col = np.cumsum(col, dtype=np.uint64)  # wraps modulo 2**64, as the writer's differences
        out.setdefault(name, []).append(col.copy())
        at += width * n


def _decode_command(data: bytes) -> Dict[str, Any]:
    """The fields of one CDR ``/rorag/command`` message."""
    if len(data) != _COMMAND_CDR.size or data[:4] != b"\x00\x01\x00\x00":
        raise ValueError(f"{len(data)} bytes, not a {_COMMAND_CDR.size}-byte CDR command")
    return dict(zip(_COMMAND_CDR_FIELDS, _COMMAND_CDR.unpack(data)))

#: Dtypes of the ``Generator.process`` columns a command carries.
_PROCESS_DTYPES = {"phase_a": np.bool_, "phase_b": np.bool_, "status": np.uint32, "gait_state": np.uint8}


class Verification(TypedDict):
    """:meth:`Recording.verify`: the replayed commands against the recorded
    ones (``rorag verify-recording``'s figures)."""

    steps: int
    compared: int
    mismatches: int
    missing: int
    first_mismatch_step: Optional[int]
    #: Columns that differ somewhere (empty when ``mismatches`` is 0).
    differing_columns: List[str]
    #: One sample command in how many steps was recorded (1: all).
    decimation: int
    #: Digest blocks of the commands, checked by ``rorag replay``, not here.
    digests_unchecked: int


def _import_mcap() -> Any:
    try:
        from mcap.stream_reader import StreamReader
    except ImportError as e:  # pragma: no cover - exercised only without mcap
        raise ImportError(
            "rorag.read_mcap needs the 'mcap' package: pip install mcap  (or pip install rorag[mcap])"
        ) from e
    return StreamReader


def _flatten(prefix: str, value: Any, out: Dict[str, Any]) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    else:
        out[prefix] = value


def _check_magic(stream: IO[bytes], name: str) -> None:
    head = stream.read(len(MCAP_MAGIC))
    stream.seek(0)
    if head != MCAP_MAGIC:
        raise input_error(f"{name}: not an MCAP file (it starts with {head!r}, an MCAP file with {MCAP_MAGIC!r})")


def _scan(stream: IO[bytes], topics: Optional[Iterable[str]], name: str) -> Records:
    StreamReader = _import_mcap()
    from mcap.records import Channel, Message, Metadata

    _check_magic(stream, name)
    wanted = None if topics is None else set(topics)
    channels: Dict[int, Any] = {}
    rows: Dict[str, List[Dict[str, Any]]] = {}
    times: Dict[str, List[int]] = {}
    metadata: Dict[str, Dict[str, str]] = {}
    batches: Dict[str, List[npt.NDArray[Any]]] = {}
    recovered = False
    problem = ""
    reader = StreamReader(stream, validate_crcs=False)
    try:
        for record in reader.records:
            if isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Metadata):
                metadata[record.name] = dict(record.metadata)
            elif isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is None:
                    continue
                topic = SENSOR if channel.topic == SENSOR_BATCH else channel.topic
                if wanted is not None and topic not in wanted:
                    continue
                if channel.message_encoding == "cdr" and channel.topic == SENSOR_BATCH:
                    _decode_batch(record.data, batches)
                    continue
                flat: Dict[str, Any] = {}
                if channel.message_encoding == "cdr" and channel.topic == COMMAND:
                    flat = _decode_command(record.data)
                elif channel.message_encoding == "json":
                    _flatten("", json.loads(record.data), flat)
                else:
                    continue
                rows.setdefault(topic, []).append(flat)
                times.setdefault(topic, []).append(record.log_time)
    except Exception as e:  # a truncated or damaged tail: keep what was read
        recovered = True
        problem = f"{type(e).__name__}: {e}"
    return rows, times, metadata, recovered, problem, batches


def _column(values: List[Any]) -> npt.NDArray[Any]:
    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present) and len(present) == len(values):
        return np.asarray(values, dtype=bool)
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present) and len(present) == len(values):
        try:
            return np.asarray(values, dtype=np.int64)
        except OverflowError:
            return np.asarray(values, dtype=np.uint64)
    if all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in values):
        return np.asarray([np.nan if v is None else float(v) for v in values], dtype=np.float64)
    return np.asarray(values, dtype=object)


def _typed(name: str, col: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """The dtype ``process`` gives a column of that name; nanosecond stamps,
    steps and sequence numbers as uint64 (they never go negative)."""
    if name in _PROCESS_DTYPES and col.dtype.kind in "biu":
        return col.astype(_PROCESS_DTYPES[name])
    if (name.endswith("_ns") or name in ("step", "sequence", "flags")) and col.dtype.kind in "iu" \
            and (col.size == 0 or col.min() >= 0):
        return col.astype(np.uint32 if name == "flags" else np.uint64)
    return col


class Recording(Dict[str, Dict[str, npt.NDArray[Any]]]):
    """A ``rorag`` recording: ``{topic: {field: array}}`` plus what the
    daemon wrote about it.

    Every topic has ``log_time_ns`` (uint64, the raw stamp) and
    ``log_time_s`` (float64, seconds since :attr:`t0_ns`); a topic with
    ``t_ns`` (sensor, command) also gets ``t_s`` (seconds since
    :attr:`t0_ns`, the first sensor sample), so plots start at 0 whatever
    the daemon's clock read. The ``Generator.process`` columns of a command
    have its dtypes (``phase_a``/``phase_b`` bool, ``status`` uint32,
    ``gait_state`` uint8, the rest float64); ``step``, ``sequence`` and
    ``*_ns`` are uint64.
    """

    def __init__(self, topics: Dict[str, Dict[str, npt.NDArray[Any]]], metadata: Dict[str, Dict[str, str]],
                 t0_ns: int, recovered: bool, problem: str, path: str) -> None:
        super().__init__(topics)
        #: Metadata records, ``{name: {key: value}}`` (``config``, ``rorag``).
        self.metadata = metadata
        #: The raw stamp that relative times count from, ns.
        self.t0_ns = t0_ns
        #: The file was damaged or unfinished; ``problem`` says how.
        self.recovered = recovered
        self.problem = problem
        self.path = path

    @property
    def decimation(self) -> int:
        """One sample command in how many steps the file holds (1: every
        command; a default recording: 20, and every timeout)."""
        return int(self.metadata.get("rorag", {}).get("command_decimation", "1") or 1)

    @property
    def digest_only(self) -> bool:
        """Whether the commands between the recorded ones exist only as
        SHA-256 digests (``/rorag/command/digest``): :meth:`replay`
        regenerates them, :meth:`verify` compares the recorded ones, and
        ``rorag replay --input FILE`` (or ``rorag verify-recording``) checks
        the digests too."""
        return self.decimation > 1

    @property
    def config(self) -> _rorag.Config:
        """The configuration the daemon ran with, as a :class:`rorag.Config`
        (its whole file when recorded, else the core tables). Raises
        :class:`rorag.InputError` for a file without the ``config`` metadata
        (not written by ``rorag run``, or cut short before its metadata)."""
        meta = self.metadata.get("config")
        if not meta or not (meta.get("file_toml") or meta.get("core_toml")):
            raise input_error(f"{self.path}: no `config` metadata (not written by `rorag run`, or cut short "
                              "before its metadata was written: `rorag recover` completes a cut file)")
        text = meta.get("file_toml") or meta["core_toml"]
        try:
            return _rorag.Config.from_toml(text)
        except _rorag.ConfigError:
            if meta.get("core_toml") and text != meta["core_toml"]:
                return _rorag.Config.from_toml(meta["core_toml"])
            raise

    def status_flags(self, topic: str = COMMAND) -> Dict[str, npt.NDArray[np.bool_]]:
        """One bool array per status bit of ``topic``'s ``status`` column,
        named from the extension's table (:data:`rorag.STATUS_BITS`, the
        core's ``Status::NAMES``)."""
        status = self[topic]["status"].astype(np.uint32)
        return {name: (status & np.uint32(bit)) != 0 for name, bit in _rorag.STATUS_BITS.items()}

    def frame(self, topic: str = COMMAND) -> Any:
        """``topic``'s columns as a ``pandas.DataFrame`` (needs pandas)."""
        from ._frames import import_pandas

        return import_pandas().DataFrame(self[topic])

    def _steps(self) -> Tuple[npt.NDArray[np.uint64], npt.NDArray[np.uint8], npt.NDArray[np.uint64],
                              npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        if PARAMS in self and len(self[PARAMS].get("step", ())):
            raise NotImplementedError(f"{self.path}: the recording changes parameters; replay it with "
                                      "`rorag verify-recording` (the daemon's control loop)")
        s = self.get(SENSOR)
        c = self.get(COMMAND, {})
        if s is None or "step" not in s:
            raise input_error(f"{self.path}: no {SENSOR} messages to replay (read with topics= that leave it out? "
                              f"read_mcap(path) reads every topic; replay needs {SENSOR} and {COMMAND})")
        answered = ~s["dropped"].astype(bool) if "dropped" in s else np.ones(len(s["step"]), dtype=bool)
        timeouts = c["timeout"].astype(bool) if "timeout" in c else np.zeros(0, dtype=bool)
        steps = np.concatenate([s["step"][answered], c["step"][timeouts] if timeouts.size else np.zeros(0, np.uint64)])
        kinds = np.concatenate([np.zeros(int(answered.sum()), np.uint8), np.ones(int(timeouts.sum()), np.uint8)])
        knee = s["knee_deg"].astype(np.float64)
        if "flags" in s:
            knee = np.where((s["flags"] & SENSOR_FLAG_NO_KNEE) != 0, np.nan, knee)
        pad = np.zeros(int(timeouts.sum()))
        t_ns = np.concatenate([s["t_ns"][answered], pad.astype(np.uint64)])
        thigh = np.concatenate([s["thigh_deg"][answered].astype(np.float64), pad])
        knee = np.concatenate([knee[answered], pad])
        # Layout-2 recordings have no axial_load_n: no load cell (NaN).
        load = s["axial_load_n"].astype(np.float64) if "axial_load_n" in s else np.full(len(s["step"]), np.nan)
        load = np.concatenate([load[answered], pad])
        order = np.argsort(steps, kind="stable")
        return (steps[order].astype(np.uint64), kinds[order], t_ns[order], thigh[order], knee[order], load[order])

    def replay(self) -> Dict[str, npt.NDArray[Any]]:
        """Replays the recorded samples and sensor timeouts, in step order,
        through a fresh core generator built from :attr:`config` (what the
        daemon's control loop does with them): the :data:`rorag.COLUMNS`
        arrays plus ``step``, one row per replayed step. Raises
        ``NotImplementedError`` for a recording with parameter changes."""
        from . import Generator

        steps, kinds, t_ns, thigh, knee, load = self._steps()
        out = Generator(self.config).replay_steps(kinds, t_ns, thigh, knee, load)
        out["step"] = steps
        out["t_s"] = np.asarray(out["t_s"], dtype=np.float64) - self.t0_ns * 1e-9  # relative, as the topics' t_s
        return out

    def verify(self) -> Verification:
        """Replays the recording (:meth:`replay`) and compares every command
        with the recorded one, bit for bit (NaN equals NaN; status on the
        core's bits, ``rorag.CORE_STATUS_MASK``): ``{"steps", "compared",
        "mismatches", "missing", "first_mismatch_step",
        "differing_columns", "decimation", "digests_unchecked"}``. A
        faithful recording gives 0 mismatches. In a default recording
        (:attr:`digest_only`) only the recorded commands (1 in
        ``decimation`` steps and every timeout) are compared, ``missing``
        counts only those, and ``digests_unchecked`` says how many digest
        blocks cover the rest: ``rorag replay`` checks them."""
        if COMMAND not in self or "step" not in self[COMMAND]:
            raise input_error(f"{self.path}: no {COMMAND} messages to compare with (read with topics= that leave "
                              f"it out? read_mcap(path) reads every topic; verify needs {SENSOR} and {COMMAND})")
        out = self.replay()
        c = self[COMMAND]
        index = {int(step): i for i, step in enumerate(c["step"])}
        rows = np.array([index.get(int(s), -1) for s in out["step"]], dtype=np.int64)
        have = rows >= 0
        timeouts = set(int(s) for s, t in zip(c["step"], c.get("timeout", np.zeros(0, bool))) if t)
        expected = np.array([int(s) % self.decimation == 0 or int(s) in timeouts for s in out["step"]], dtype=bool)
        r = rows[have]
        bad = np.zeros(int(have.sum()), dtype=bool)
        differing = []
        mask = np.uint32(_rorag.CORE_STATUS_MASK)
        for col in ("thigh_ref_deg", "knee_ref_deg", "damper_current_a", "omega_rad_s", "thigh_filtered_deg",
                    "gait_phase"):
            a = out[col][have].view(np.uint64)
            b = c[col][r].astype(np.float64)
            b_bits = b.view(np.uint64)
            both_nan = np.isnan(out[col][have]) & np.isnan(b)
            d = (a != b_bits) & ~both_nan
            if d.any():
                differing.append(col)
            bad |= d
        for col in ("phase_a", "phase_b", "gait_state"):
            d = out[col][have].astype(np.int64) != c[col][r].astype(np.int64)
            if d.any():
                differing.append(col)
            bad |= d
        d = (out["status"][have] & mask) != (c["status"][r].astype(np.uint32) & mask)
        if d.any():
            differing.append("status")
        bad |= d
        first = int(out["step"][have][bad][0]) if bad.any() else None
        return {
            "steps": int(len(out["step"])),
            "compared": int(have.sum()),
            "mismatches": int(bad.sum()),
            "missing": int((~have & expected).sum()),
            "first_mismatch_step": first,
            "differing_columns": differing,
            "decimation": self.decimation,
            "digests_unchecked": len(self.get(COMMAND_DIGEST, {}).get("sha256", ())),
        }


def read_mcap(path: PathLike, topics: Optional[Iterable[str]] = None) -> Recording:
    """Reads a ``rorag`` MCAP recording into a :class:`Recording`
    (``{topic: {field: array}}`` with ``.config``, ``.metadata``,
    ``.verify()``).

    Nested JSON objects are flattened with dots (``"flags.a"``). Integer
    fields become int64 (uint64/uint32/uint8/bool for the stamps, counters
    and ``process`` columns, see :class:`Recording`), floats float64 (JSON
    numbers are parsed by Python's correctly rounded parser: bit-exact for
    the round-trip form the recorder writes), booleans bool, anything else
    an object array; a field missing from some messages is NaN (numeric) or
    None. Messages of a topic are sorted by log time (stable). Only JSON
    channels are read. A truncated file yields what precedes the damage,
    with a ``RuntimeWarning``. A file that is not MCAP raises
    :class:`rorag.InputError`; one that cannot be read ``OSError``.
    """
    name = os.fspath(path)
    with open(path, "rb") as f:
        rows, times, metadata, recovered, problem, batches = _scan(f, topics, name)
    if recovered:
        warnings.warn(f"{name}: recording is damaged or unfinished ({problem}); "
                      "returning the messages before the damage", RuntimeWarning, stacklevel=2)
    result: Dict[str, Dict[str, npt.NDArray[Any]]] = {}
    for topic, messages in rows.items():
        stamps = np.asarray(times[topic], dtype=np.uint64)
        order = np.argsort(stamps, kind="stable")
        names: List[str] = []
        for m in messages:
            for k in m:
                if k not in names:
                    names.append(k)
        cols: Dict[str, npt.NDArray[Any]] = {"log_time_ns": stamps[order]}
        for field in names:
            cols[field] = _typed(field, _column([m.get(field) for m in messages])[order])
        result[topic] = cols
    if batches:
        cols = {k: np.concatenate(v) for k, v in batches.items()}
        cols["dropped"] = cols["dropped"].astype(bool)
        order = np.argsort(cols["t_ns"], kind="stable")
        result[SENSOR] = {"log_time_ns": cols["t_ns"][order], **{k: v[order] for k, v in cols.items()}}
    t0 = _first_stamp(result)
    for cols in result.values():
        cols["log_time_s"] = _relative(cols["log_time_ns"], t0)
        if "t_ns" in cols and cols["t_ns"].dtype.kind in "iu":
            cols["t_s"] = _relative(cols["t_ns"], t0)
    return Recording(result, metadata, t0, recovered, problem, name)


def _first_stamp(topics: Dict[str, Dict[str, npt.NDArray[Any]]]) -> int:
    """The first sensor sample's ``t_ns`` (else the earliest log time)."""
    s = topics.get(SENSOR)
    if s is not None and "t_ns" in s and len(s["t_ns"]) and s["t_ns"].dtype.kind in "iu":
        return int(s["t_ns"].min())
    firsts = [int(c["log_time_ns"].min()) for c in topics.values() if len(c["log_time_ns"])]
    return min(firsts) if firsts else 0


def _relative(ns: npt.NDArray[Any], t0: int) -> npt.NDArray[np.float64]:
    """Seconds since ``t0`` (exact integer difference, then one rounding)."""
    return (ns.astype(np.int64) - np.int64(t0)).astype(np.float64) * 1e-9 if len(ns) else np.zeros(0)


def read_mcap_info(path: PathLike) -> Dict[str, Any]:
    """Metadata records (``{name: {key: value}}``, e.g. the config and the
    version the daemon wrote), message counts per topic, and whether the file
    had to be recovered (``recovered``, ``problem``). :func:`read_mcap`
    gives the same on its :class:`Recording`."""
    name = os.fspath(path)
    with open(path, "rb") as f:
        rows, _, metadata, recovered, problem, batches = _scan(f, None, name)
    counts = {k: len(v) for k, v in rows.items()}
    if batches:
        counts[SENSOR] = int(sum(len(b) for b in batches["step"]))
    return {
        "metadata": metadata,
        "message_counts": counts,
        "recovered": recovered,
        "problem": problem,
    }

