"""Reading ``rorag`` MCAP recordings into numpy arrays (needs the ``mcap``
package: ``pip install rorag[mcap]``).

The daemon records JSON-encoded channels (sensor, command, status, timing)
with scalar fields and log time = sample time. :func:`read_mcap` returns one
dict of arrays per topic; it reads the file in one forward pass, so a file
cut short by a crash (no summary section) still yields every complete
message before the damage (``recovered`` in :func:`read_mcap_info`).
"""

from __future__ import annotations

import json
import os
import warnings
from typing import IO, Any, Dict, Iterable, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

__all__ = ["read_mcap", "read_mcap_info"]

PathLike = Union[str, "os.PathLike[str]"]
Records = Tuple[Dict[str, List[Dict[str, Any]]], Dict[str, List[int]], Dict[str, Dict[str, str]], bool, str]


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


def _scan(stream: IO[bytes], topics: Optional[Iterable[str]]) -> Records:
    StreamReader = _import_mcap()
    from mcap.records import Channel, Message, Metadata

    wanted = None if topics is None else set(topics)
    channels: Dict[int, Any] = {}
    rows: Dict[str, List[Dict[str, Any]]] = {}
    times: Dict[str, List[int]] = {}
    metadata: Dict[str, Dict[str, str]] = {}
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
                if channel is None or (wanted is not None and channel.topic not in wanted):
                    continue
                if channel.message_encoding != "json":
                    continue
                flat: Dict[str, Any] = {}
                _flatten("", json.loads(record.data), flat)
                rows.setdefault(channel.topic, []).append(flat)
                times.setdefault(channel.topic, []).append(record.log_time)
    except Exception as e:  # a truncated or damaged tail: keep what was read
        recovered = True
        problem = f"{type(e).__name__}: {e}"
    return rows, times, metadata, recovered, problem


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


def read_mcap(path: PathLike, topics: Optional[Iterable[str]] = None) -> Dict[str, Dict[str, npt.NDArray[Any]]]:
    """Reads a ``rorag`` MCAP recording: ``{topic: {field: array}}``.

    Every topic also gets ``log_time_ns`` (uint64). Nested JSON objects are
    flattened with dots (``"flags.a"``). Integer fields become int64, floats
    float64 (JSON numbers are parsed by Python's correctly rounded parser:
    bit-exact for the round-trip form the recorder writes), booleans bool,
    anything else an object array; a field missing from some messages is NaN
    (numeric) or None. Messages of a topic are sorted by log time (stable).
    Only JSON channels are read. A truncated file yields what precedes the
    damage, with a ``RuntimeWarning``.
    """
    with open(path, "rb") as f:
        rows, times, _, recovered, problem = _scan(f, topics)
    if recovered:
        warnings.warn(f"{os.fspath(path)}: recording is damaged or unfinished ({problem}); "
                      "returning the messages before the damage", RuntimeWarning, stacklevel=2)
    result: Dict[str, Dict[str, npt.NDArray[Any]]] = {}
    for topic, messages in rows.items():
        order = np.argsort(np.asarray(times[topic], dtype=np.uint64), kind="stable")
        names: List[str] = []
        for m in messages:
            for k in m:
                if k not in names:
                    names.append(k)
        cols: Dict[str, npt.NDArray[Any]] = {"log_time_ns": np.asarray(times[topic], dtype=np.uint64)[order]}
        for name in names:
            cols[name] = _column([m.get(name) for m in messages])[order]
        result[topic] = cols
    return result


def read_mcap_info(path: PathLike) -> Dict[str, Any]:
    """Metadata records (``{name: {key: value}}``, e.g. the config and the
    version the daemon wrote), message counts per topic, and whether the file
    had to be recovered (``recovered``, ``problem``)."""
    with open(path, "rb") as f:
        rows, _, metadata, recovered, problem = _scan(f, None)
    return {
        "metadata": metadata,
        "message_counts": {k: len(v) for k, v in rows.items()},
        "recovered": recovered,
        "problem": problem,
    }
