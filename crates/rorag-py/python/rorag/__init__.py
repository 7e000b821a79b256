"""RORAG from Python: the Rayleigh-oscillator reference-angle generator of the
prosthetic knee, on numpy arrays (or pandas DataFrames), computed by the same
Rust core as the ``rorag`` command (bit-identical to ``rorag replay``).

Quick start::

    import rorag
    walk = rorag.read_walk("walk.csv")                  # t_s, thigh_deg, knee_deg
    cfg = rorag.calibrate(walk)                         # what `rorag calibrate` writes
    out = rorag.Generator(cfg).process(walk)            # mode "phase-lock" (the default)
    m = rorag.metrics.evaluate(walk["t_s"], walk["thigh_deg"], walk["knee_deg"], out)
    table = rorag.study(["a.csv", "b.csv"], "calibrate")  # each walk with its own calibration x modes

Modes (:data:`MODES`, :data:`Mode`): ``"phase-lock"`` (default; continuous
phase lock to the wearer's thigh), ``"paper"`` (the paper's frequency
control, eqs. 8-10), ``"previous-cycle"`` (the last gait's ``T, T2``: the
paper's baseline) and ``"open-loop"`` (nominal ``T, T2``).

Errors (all ``ValueError`` subclasses unless noted):

* :class:`ConfigError` -- a configuration value broke a rule; ``.field`` names
  it (``"gait.stance_time_s"``), ``.value`` and ``.reason`` say why.
* :class:`InputError` -- arrays of different lengths, not 1-D, or (with
  ``on_invalid="raise"``, the default) a row the core would reject: NaN or
  infinite values, a time that does not increase, an angle beyond
  ``filter.angle_limit_deg``. ``.index`` is the first offending row. With
  ``strict=True`` also input that looks like the wrong unit or precision.
* :class:`CalibrationError` -- the walk cannot be calibrated (too few strides).
* ``TypeError`` -- an array of a non-numeric dtype (str, object, complex, bool).

Warnings (:class:`RoragWarning` subclasses): :class:`UnitWarning` (time in
ms? angles in radians? the thigh's sign flipped? a walk too short to
score?), :class:`ColumnWarning` (a ``knee`` column where ``knee_deg`` is
read), :class:`PrecisionWarning` (float32 input), :class:`LockWarning` (a
run never locked), :class:`MetricWarning` (a metric scored nothing, the
knee lag hit its search limit, a run held the nominal ``T, T2``). In
:func:`study` each finding about a walk also makes the metrics it
invalidates NaN with a reason code (:data:`rorag.metrics.REASONS`).
"""

from __future__ import annotations

import collections.abc as _collections_abc
import os as _os
from typing import TYPE_CHECKING as _TYPE_CHECKING
from typing import Any as _Any
from typing import Dict as _Dict
from typing import List as _List
from typing import Literal as _Literal
from typing import Optional as _Optional
from typing import Sequence as _Sequence
from typing import Tuple as _Tuple
from typing import Union as _Union
from typing import cast as _cast
from typing import overload as _overload

import numpy as _np
import numpy.typing as _npt

if _TYPE_CHECKING:  # optional extras, imported only where used
    import pandas

from . import _rorag
from ._checks import as_column, check_units as _check_units, scalar as _scalar
from ._frames import is_table as _is_table, split_walk as _split_walk, table_load as _table_load, to_frame as _to_frame
from ._rorag import (
    COLUMNS,
    MODES,
    STATUS_BITS,
    CalibrationError,
    Config,
    ConfigError,
    IMU_FLAG_BITS,
    InputError,
    Row,
    __version__,
)
from ._types import MODE_NAMES as _MODE_NAMES
from ._types import (
    CalibrationInfo,
    ColumnWarning,
    Counters,
    Evaluation,
    LockWarning,
    MetricWarning,
    Mode,
    Output,
    PrecisionWarning,
    RoragWarning,
    UnitWarning,
)
from . import metrics
from .plotting import plot_walk
from .recording import Recording, read_mcap
from ._study import study

__all__ = [
    "COLUMNS",
    "MODES",
    "STATUS_BITS",
    "CalibrationError",
    "CalibrationInfo",
    "Config",
    "ConfigError",
    "Counters",
    "Evaluation",
    "Generator",
    "InputError",
    "LockWarning",
    "MetricWarning",
    "Mode",
    "Output",
    "PrecisionWarning",
    "Recording",
    "RoragWarning",
    "Row",
    "UnitWarning",
    "ColumnWarning",
    "__version__",
    "as_column",
    "IMU_FLAG_BITS",
    "calibrate",
    "calibrate_imu",
    "imu_to_thigh",
    "load_config",
    "load_imu_config",
    "metrics",
    "plot_walk",
    "read_events",
    "read_mcap",
    "read_walk",
    "run_modes",
    "save_config",
    "save_imu_config",
    "simulate",
    "status_names",
    "study",
    "synth_imu",
    "warp",
]

ArrayLike = _npt.ArrayLike
OnInvalid = _Literal["raise", "flag"]
PathLike = _Union[str, "_os.PathLike[str]"]
#: A walk: a table with columns ``t_s``, ``thigh_deg`` and optionally
#: ``knee_deg`` (a ``pandas.DataFrame`` or a dict of arrays, as
#: :func:`read_walk` returns), or the ``t`` array of ``(t, thigh, knee)``.
WalkLike = _Any


def __dir__() -> _List[str]:
    return sorted(__all__)


# A Row reads as a dict of the row's columns (isinstance(row, Mapping),
# and the mixin methods pandas and the typing of callers expect).
_collections_abc.Mapping.register(Row)


def _on_invalid(on_invalid: str) -> bool:
    if on_invalid not in ("raise", "flag"):
        raise ValueError(f"on_invalid must be 'raise' or 'flag', got {on_invalid!r}")
    return on_invalid == "raise"


def _as_walk(t: _Any) -> _Any:
    """A walk CSV's table (:func:`read_walk`) for a path; anything else as
    given."""
    if isinstance(t, (str, _os.PathLike)):
        return read_walk(t)
    return t


def _walk_arrays(
    t: WalkLike, thigh: _Optional[ArrayLike], knee: _Optional[ArrayLike]
) -> _Tuple[ArrayLike, ArrayLike, _Optional[ArrayLike]]:
    """The three columns of a table (or of a walk CSV's, for a path), or the
    arrays as given."""
    t = _as_walk(t)
    if _is_table(t):
        return _split_walk(t, thigh, knee)
    if thigh is None:
        raise TypeError("thigh is missing: pass t, thigh[, knee] arrays or one table with t_s, thigh_deg[, knee_deg]")
    return t, thigh, knee


def _columns(
    t: WalkLike, thigh: _Optional[ArrayLike], knee: _Optional[ArrayLike], strict: bool
) -> _Tuple[_npt.NDArray[_np.float64], _npt.NDArray[_np.float64], _Optional[_npt.NDArray[_np.float64]]]:
    t, thigh, knee = _walk_arrays(t, thigh, knee)
    tt = as_column("t", t, strict=strict)
    th = as_column("thigh", thigh, strict=strict)
    kn = None if knee is None else as_column("knee", knee, strict=strict)
    _check_units(tt, th, kn, strict=strict)
    return tt, th, kn


def load_config(path: PathLike) -> Config:
    """Reads a RORAG TOML config file (as ``rorag calibrate`` writes it and the
    daemon reads it) with the same parser as the ``rorag`` command: the core
    tables are validated, the daemon tables (``[ipc]``, ``[loop]``,
    ``[recorder]``, ``[realtime]``) are typed and kept in ``Config.extra``.

    Raises ``OSError`` if the file cannot be read and :class:`ConfigError` if
    it is refused: an unknown table or key, a wrong type or a syntax error
    names ``file:line:column`` (``field`` None, ``reason`` ``"parse"``); a
    value that breaks a rule names the field.
    """
    return _rorag.load_config(_os.fspath(path))


def save_config(config: Config, path: PathLike) -> None:
    """Writes ``config`` as the commented TOML file ``rorag calibrate`` writes
    (``config.to_toml()``), readable by ``load_config``, ``rorag replay
    --config`` and the daemon."""
    _rorag.save_config(config, _os.fspath(path))


def read_walk(path: PathLike) -> _Dict[str, _npt.NDArray[_np.float64]]:
    """Reads a walk CSV with the same reader as ``rorag replay``: header
    ``t_s,thigh_deg[,knee_deg]`` (any order, other columns ignored), one row a
    line. Returns float64 arrays ``t_s``, ``thigh_deg`` and, when the file has
    that column, ``knee_deg`` (an empty knee cell is NaN: not measured).
    ``pandas.DataFrame(rorag.read_walk(p))`` makes it a table.

    Raises :class:`InputError` naming ``file:line`` for a missing column, a
    row with another number of cells than the header, an empty or
    non-numeric ``t_s``/``thigh_deg`` cell, or a file without data rows;
    ``OSError`` if the file cannot be read.
    """
    return _rorag.read_walk(_os.fspath(path))


def read_events(path: PathLike) -> _Dict[str, _npt.NDArray[_np.float64]]:
    """Reads a gait-event CSV (``t_s,event``; events ``heel_strike`` and
    ``toe_off`` in time order) into ``{"heel_strike": t_s, "toe_off": t_s}``
    float64 arrays. Errors as :func:`read_walk`."""
    return _rorag.read_events(_os.fspath(path))


@_overload
def calibrate(
    t: WalkLike,
    thigh: _Optional[ArrayLike] = ...,
    knee: _Optional[ArrayLike] = ...,
    *,
    knee_from: _Optional[_Any] = ...,
    heel_strikes_s: _Optional[ArrayLike] = ...,
    return_info: _Literal[False] = ...,
    strict: bool = ...,
) -> Config: ...
@_overload
def calibrate(
    t: WalkLike,
    thigh: _Optional[ArrayLike] = ...,
    knee: _Optional[ArrayLike] = ...,
    *,
    knee_from: _Optional[_Any] = ...,
    heel_strikes_s: _Optional[ArrayLike] = ...,
    return_info: _Literal[True],
    strict: bool = ...,
) -> _Tuple[Config, CalibrationInfo]: ...
def calibrate(
    t: WalkLike,
    thigh: _Optional[ArrayLike] = None,
    knee: _Optional[ArrayLike] = None,
    *,
    knee_from: _Optional[_Any] = None,
    heel_strikes_s: _Optional[ArrayLike] = None,
    return_info: bool = False,
    strict: bool = False,
) -> _Union[Config, _Tuple[Config, CalibrationInfo]]:
    """Calibrates gait parameters on a recorded walk (MODEL.md §1) and
    returns the complete :class:`Config` that ``rorag calibrate`` writes.

    The walk is ``t, thigh[, knee]`` arrays, one table (DataFrame or dict)
    with columns ``t_s``, ``thigh_deg`` and optionally ``knee_deg``, or a walk
    CSV's path.
    Without a knee the knee shape comes from ``knee_from`` (a ``(t, thigh,
    knee)`` tuple or a table of the sound leg or another person) or else
    from the population defaults. Rows with NaN are dropped by the core;
    ``t`` must increase (:class:`InputError` otherwise). Standing, starting
    and stopping are found and skipped. ``heel_strikes_s`` (the walk's
    heel-strike times, e.g. ``rorag.read_events(path)["heel_strike"]``)
    calibrates the gait phase's heel-strike offset, as ``rorag calibrate``
    does with an events file. With ``return_info`` also returns
    :class:`CalibrationInfo`. Unit and precision checks as
    :meth:`Generator.process` (``strict`` raises).

    Raises :class:`CalibrationError` for too few strides (< 5) or no motion.
    """
    tt, th, kn = _columns(t, thigh, knee, strict)
    other = None
    if knee_from is not None:
        if _is_table(knee_from):
            ot, oth, okn = _split_walk(knee_from, None, None)
            if okn is None:
                raise InputError("knee_from: the table has no knee_deg column")
            knee_from = (ot, oth, okn)
        if len(knee_from) != 3:
            raise TypeError("knee_from must be a (t, thigh, knee) tuple or a table with a knee_deg column")
        other = (
            as_column("knee_from t", knee_from[0], strict=strict),
            as_column("knee_from thigh", knee_from[1], strict=strict),
            as_column("knee_from knee", knee_from[2], strict=strict),
        )
    hs = None if heel_strikes_s is None else as_column("heel_strikes_s", heel_strikes_s)
    config, info = _rorag.calibrate(tt, th, kn, other, hs)
    return (config, info) if return_info else config  # type: ignore[return-value]


def warp(
    t: ArrayLike,
    thigh: ArrayLike,
    knee: _Optional[ArrayLike] = None,
    *,
    profile: str = "constant:1",
    rate_hz: _Optional[float] = None,
) -> _Dict[str, _npt.NDArray[_np.float64]]:
    """Time-warps a walk to test speed changes on real strides (the core's
    ``warp``, as ``rorag sim --speed`` uses it): the walk resampled at
    ``rate_hz`` (None: the walk's own rate, 1 / its median sample interval,
    as ``rorag evaluate`` resamples) while its playback rate follows ``profile`` --
    ``"constant:RATE"``, ``"ramp:FROM:TO:START_S:END_S"`` or
    ``"step:BEFORE:AFTER:AT_S"`` (rate 1.2 = 20 % faster; rates 0.2..5).

    Returns ``t_s`` (from 0), ``thigh_deg``, ``knee_deg`` (NaN without a knee)
    and ``source_t_s``. A bad profile or rate raises ``ValueError``;
    non-increasing ``t`` raises :class:`InputError`.
    """
    kn = None if knee is None else as_column("knee", knee)
    rate = None if rate_hz is None else float(rate_hz)
    return _rorag.warp(as_column("t", t), as_column("thigh", thigh), kn, str(profile), rate)


def simulate(
    walk: WalkLike,
    config: Config,
    *,
    plant: _Literal["bench", "walk"] = "bench",
    load_cell: bool = True,
    events: _Optional[_Dict[str, ArrayLike]] = None,
) -> _Dict[str, _Any]:
    """Closes the loop on a simulated prosthetic knee, as ``rorag replay
    --plant`` does (docs/MODEL.md §17): the generator of ``config`` and the
    ``plant`` (``"bench"``: a fixed hip, the paper's thigh simulator;
    ``"walk"``: the hip moving and body weight on the foot in stance) run
    together over ``walk`` (a table with ``t_s``, ``thigh_deg`` and
    optionally ``knee_deg``, as :func:`read_walk` returns), the knee fed back
    being the plant's (and its axial load when ``load_cell``). Contact comes
    from ``events`` (``{"heel_strike": ..., "toe_off": ...}``, as
    :func:`read_events` returns) when given, else from the thigh's motion.

    Returns the columns ``t_s``, ``thigh_deg``, ``thigh_ref_deg``,
    ``knee_ref_deg``, ``damper_current_a``, ``knee_plant_deg``,
    ``knee_plant_rate_deg_s``, ``axial_load_n``, ``gait_phase``, ``status``
    and ``metrics``, a dict of the closed-loop figures (delay, RMSEs, swing
    peak, impact, stance flexion, buckles, reversals, coil energy), the same
    numbers as the CLI's. Deterministic, bit for bit.
    """
    t, thigh, knee = _walk_arrays(walk, None, None)
    hs = None if events is None else as_column("heel_strike", events.get("heel_strike", []))
    to = None if events is None else as_column("toe_off", events.get("toe_off", []))
    kn = None if knee is None else as_column("knee", knee)
    return _rorag.simulate(
        config, as_column("t", t), as_column("thigh", thigh), kn, str(plant), bool(load_cell), hs, to
    )


#: One entry of a generator's input log (what it needs to pickle its state).
_LogEntry = _Tuple[_Any, ...]


class Generator:
    """The RORAG reference generator (the core's ``Generator``) on numpy arrays.

    ``Generator(config, mode=None)``: ``mode`` overrides ``config.mode``; one
    of ``"phase-lock"`` (the default of a calibrated config: continuous phase
    lock to the wearer's thigh), ``"paper"`` (the paper's frequency control,
    eqs. 8-10), ``"previous-cycle"`` (the last measured gait's ``T, T2``; the
    paper's baseline) or ``"open-loop"`` (nominal ``T, T2``). The generator
    is stateful: successive ``process``/``step`` calls continue one walk
    (``reset()`` starts over).

    A generator pickles with its state (so it can travel to a worker
    process): the pickle holds the configuration and the inputs since the
    last ``reset()``, and unpickling replays them through the core, which is
    deterministic, so the copy continues bit-identically. The inputs are
    kept as float64 copies (24 bytes a sample); ``reset()`` frees them.
    """

    def __init__(self, config: Config, mode: _Optional[Mode] = None) -> None:
        if not isinstance(config, Config):
            raise TypeError(f"config must be a rorag.Config, got {type(config).__name__}")
        self._native = _rorag.Generator(config, mode)
        self._start: _Tuple[Config, str] = (config.copy(), self._native.mode)
        self._log: _List[_LogEntry] = []

    @_overload
    def process(
        self,
        t: float,
        thigh: float,
        knee: _Optional[float] = ...,
        *,
        axial_load: _Optional[float] = ...,
        on_invalid: OnInvalid = ...,
        as_frame: _Literal[False] = ...,
        strict: bool = ...,
    ) -> Row: ...
    @_overload
    def process(
        self,
        t: WalkLike,
        thigh: _Optional[ArrayLike] = ...,
        knee: _Optional[ArrayLike] = ...,
        *,
        axial_load: _Optional[ArrayLike] = ...,
        on_invalid: OnInvalid = ...,
        as_frame: _Literal[False] = ...,
        strict: bool = ...,
    ) -> Output: ...
    @_overload
    def process(
        self,
        t: WalkLike,
        thigh: _Optional[ArrayLike] = ...,
        knee: _Optional[ArrayLike] = ...,
        *,
        axial_load: _Optional[ArrayLike] = ...,
        on_invalid: OnInvalid = ...,
        as_frame: _Literal[True],
        strict: bool = ...,
    ) -> "pandas.DataFrame": ...
    def process(
        self,
        t: WalkLike,
        thigh: _Optional[ArrayLike] = None,
        knee: _Optional[ArrayLike] = None,
        *,
        axial_load: _Optional[ArrayLike] = None,
        on_invalid: OnInvalid = "raise",
        as_frame: bool = False,
        strict: bool = False,
    ) -> _Any:
        """Runs every row through the core, exactly as ``rorag replay`` does,
        with the GIL released, into numpy arrays allocated once.

        Input: ``t, thigh[, knee]`` arrays (``t`` in seconds, converted to
        integer ns as the CLI does; angles in degrees; ``knee`` None for a
        thigh-only walk), or one table (``pandas.DataFrame`` or dict) with
        columns ``t_s``, ``thigh_deg`` and optionally ``knee_deg`` and
        ``axial_load_n``. ``axial_load``: the pylon's load cell, N,
        compression positive, one per row (NaN entries, or None: no load
        cell; the damper law then decides stance from the thigh); a table's
        ``axial_load_n`` column is taken when ``axial_load`` is not given.
        The load is never a reason to refuse a row: one that is not finite
        or beyond 10 kN counts as absent, as in the core.

        Returns one array per ``rorag replay`` column (:data:`COLUMNS`), one
        entry per input row: float64 except ``phase_a``/``phase_b`` (bool),
        ``status`` (uint32, bits in :data:`STATUS_BITS`) and ``gait_state``
        (uint8: 0 standing, 1 starting, 2 walking); ``gait_phase`` is the
        continuous gait phase in ``[0, 1)``, 0 at the wearer's heel strike.
        ``as_frame=True`` returns a ``pandas.DataFrame`` of the same columns
        and dtypes (needs pandas).

        Streaming: ``t, thigh[, knee]`` given as numbers (Python or numpy
        scalars) are one sample, returned as one :class:`Row` exactly as
        :meth:`step` does, with no array made. Arrays that are
        float64, 1-D and C-contiguous already (a chunk of a stream) go to
        the core without a conversion. Both paths give the same numbers as
        one call over the whole walk (the generator is stateful).

        ``on_invalid="raise"`` (default): if any row would be rejected by the
        core's input check (non-finite or out-of-range angle, NaN/negative
        time, time not after the previous accepted sample) or has a NaN knee
        angle, :class:`InputError` is raised naming the first such row and
        nothing is processed. ``on_invalid="flag"``: such rows are handled as
        the CLI and the daemon handle them -- rejected rows repeat the last
        output with the ``REJECTED`` status bit, a missing knee angle gives
        ``KNEE_MISSING`` and the safe current.

        Input checks: a median time step >= 0.5 s (milliseconds?) or angles
        that look like radians give a :class:`UnitWarning`; float32/float16
        input is converted exactly to float64 with a
        :class:`PrecisionWarning`. ``strict=True`` raises :class:`InputError`
        for both instead.
        """
        if (type(t) is float and type(thigh) is float and axial_load is None and on_invalid == "raise"
                and not as_frame and (knee is None or type(knee) is float)):
            # One sample as Python floats: step()'s fast path, inlined (one
            # Python call less a sample).
            row: Row = self._native.step(t, thigh, knee, True, None)
            self._log.append(("step", t, thigh, knee, True, None))
            return row
        if _is_number(t):
            # One sample as Python (or numpy) numbers: the streaming path,
            # one Row, as step() returns.
            if as_frame:
                raise TypeError("as_frame needs arrays or a table, not one sample's numbers")
            if thigh is None:
                raise TypeError("thigh is missing: pass t, thigh[, knee] numbers, arrays or one table")
            return self.step(t, thigh, knee, axial_load_n=axial_load, on_invalid=on_invalid)  # type: ignore[arg-type]
        raise_invalid = _on_invalid(on_invalid)
        if (axial_load is None and not strict and _ready(t) and _ready(thigh)
                and (knee is None or _ready(knee))):
            # float64 1-D contiguous arrays (a chunk of a stream, typically):
            # nothing to convert, the checks as below, the log's copies made
            # here (the caller may reuse its buffers).
            # (casts through module-level aliases: subscripting a generic
            # costs microseconds a call at run time)
            ft = _cast(_F64Array, t)
            fth = _cast(_F64Array, thigh)
            fkn = _cast(_OptF64Array, knee)
            if len(ft) >= 3:
                _check_units(ft, fth, fkn, strict=False)
            fast: Output = self._native.process(ft, fth, fkn, raise_invalid, None)
            self._log.append(("process", ft.copy(), fth.copy(), None if fkn is None else fkn.copy(),
                              raise_invalid, None))
            return _to_frame(fast) if as_frame else fast
        t = _as_walk(t)
        source = _walk_arrays(t, thigh, knee)
        if axial_load is None and _is_table(t):
            axial_load = _table_load(t)
        tt, th, kn = _columns(*source, strict)
        ld = None if axial_load is None else as_column("axial_load", axial_load, strict=strict)
        out: Output = self._native.process(tt, th, kn, raise_invalid, ld)
        self._log.append(("process", _private(tt, source), _private(th, source),
                          None if kn is None else _private(kn, source), raise_invalid,
                          None if ld is None else _private(ld, (*source, axial_load))))
        return _to_frame(out) if as_frame else out

    def step(
        self,
        t_s: float,
        thigh_deg: float,
        knee_deg: _Optional[float] = None,
        *,
        axial_load_n: _Optional[float] = None,
        on_invalid: OnInvalid = "raise",
    ) -> Row:
        """One sample (``knee_deg`` None = not measured; ``axial_load_n`` the
        load cell's reading, N, None = no load cell); returns the row, a
        :class:`Row`: a read-only mapping with the keys of :data:`COLUMNS`
        whose values are Python scalars (``row["knee_ref_deg"]``,
        ``dict(row)``, ``row.to_dict()``; it compares equal to the dict). ``on_invalid``
        as for :meth:`process` (with "raise", a bad sample changes nothing).
        Python floats go to the core as they are (the fastest per-sample
        path); for the highest rate, feed :meth:`process` chunks of samples
        (float64 arrays): one call per chunk, no Python object per sample."""
        if (type(t_s) is float and type(thigh_deg) is float and axial_load_n is None and on_invalid == "raise"
                and (knee_deg is None or type(knee_deg) is float)):
            # The streaming path: Python floats need no conversion.
            fast: Row = self._native.step(t_s, thigh_deg, knee_deg, True, None)
            self._log.append(("step", t_s, thigh_deg, knee_deg, True, None))
            return fast
        raise_invalid = _on_invalid(on_invalid)
        knee = None if knee_deg is None else _scalar("knee_deg", knee_deg)
        load = None if axial_load_n is None else _scalar("axial_load_n", axial_load_n)
        t, th = _scalar("t_s", t_s), _scalar("thigh_deg", thigh_deg)
        row: Row = self._native.step(t, th, knee, raise_invalid, load)
        self._log.append(("step", t, th, knee, raise_invalid, load))
        return row

    def reset(self) -> None:
        """Back to the state of a new generator (same configuration and mode)."""
        self._native.reset()
        self._start = (self._native.config, self._native.mode)
        self._log = []

    def sensor_timeout(self) -> Row:
        """Tells the generator the sensor went stale: returns the last
        references with the safe-state current (``SAFE_STATE | SENSOR_STALE``)."""
        self._log.append(("timeout",))
        row: Row = self._native.sensor_timeout()
        return row

    @property
    def mode(self) -> Mode:
        """Synchronization mode in force (one of :data:`MODES`); assign to
        switch between two steps (the frequency unit keeps what it learned)."""
        return self._native.mode

    @mode.setter
    def mode(self, mode: Mode) -> None:
        self._native.mode = mode
        self._log.append(("mode", self._native.mode))

    @property
    def config(self) -> Config:
        """A copy of the configuration in force."""
        return self._native.config

    def set_config(self, config: Config) -> None:
        """Replaces the configuration between two steps (validated; state kept)."""
        self._native.set_config(config)
        self._log.append(("config", config.copy()))

    @property
    def counters(self) -> Counters:
        """``accepted``, ``rejected``, ``consecutive_rejected``, ``gaits``."""
        return _cast(Counters, self._native.counters)

    def replay_steps(
        self,
        kinds: ArrayLike,
        t_ns: ArrayLike,
        thigh: ArrayLike,
        knee: ArrayLike,
        axial_load: _Optional[ArrayLike] = None,
    ) -> Output:
        """Replays recorded control-loop steps in order (what
        :meth:`Recording.replay` uses): ``kinds`` 0 = the sample ``(t_ns,
        thigh, knee, axial_load)`` with its time in integer nanoseconds as
        recorded (``axial_load`` None: no load cell), 1 = a sensor timeout.
        Rejected samples are flagged, never raised. Returns the
        :data:`COLUMNS` arrays, one row per step."""
        k = _np.require(kinds, dtype=_np.uint8, requirements=["C_CONTIGUOUS", "ALIGNED"])
        tn = _np.require(t_ns, dtype=_np.uint64, requirements=["C_CONTIGUOUS", "ALIGNED"])
        th, kn = as_column("thigh", thigh), as_column("knee", knee)
        ld = None if axial_load is None else as_column("axial_load", axial_load)
        out: Output = self._native.replay_steps(k, tn, th, kn, ld)
        self._log.append(("steps", k.copy(), tn.copy(), th.copy(), kn.copy(),
                          None if ld is None else ld.copy()))
        return out

    def __getstate__(self) -> _Dict[str, _Any]:
        return {"start": self._start, "log": self._log}

    def __setstate__(self, state: _Dict[str, _Any]) -> None:
        config, mode = state["start"]
        self._native = _rorag.Generator(config, mode)
        self._start = (config, mode)
        self._log = []
        for entry in state["log"]:
            kind = entry[0]
            # Entries of pickles made before the axial load end at index 4.
            load = entry[5] if len(entry) > 5 else None
            if kind == "process":
                self._native.process(entry[1], entry[2], entry[3], entry[4], load)
            elif kind == "step":
                self._native.step(entry[1], entry[2], entry[3], entry[4], load)
            elif kind == "timeout":
                self._native.sensor_timeout()
            elif kind == "mode":
                self._native.mode = entry[1]
            elif kind == "config":
                self._native.set_config(entry[1])
            elif kind == "steps":
                self._native.replay_steps(entry[1], entry[2], entry[3], entry[4], load)
            else:  # pragma: no cover - a pickle of another version
                raise ValueError(f"unknown generator log entry {kind!r}")
        self._log = list(state["log"])

    def __repr__(self) -> str:
        return repr(self._native)


_F64 = _np.dtype(_np.float64)
_F64Array = _npt.NDArray[_np.float64]
_OptF64Array = _Optional[_F64Array]


def _ready(a: _Any) -> bool:
    """A 1-D, C-contiguous, aligned float64 ndarray: what the native
    module takes as it is."""
    if type(a) is not _np.ndarray or a.dtype != _F64 or a.ndim != 1:
        return False
    flags = a.flags
    return bool(flags.c_contiguous and flags.aligned)


def _is_number(x: _Any) -> bool:
    """A real number (Python or numpy scalar), not a bool, str or array."""
    return (type(x) is float or isinstance(x, (int, _np.integer, _np.floating))) and not isinstance(x, (bool, _np.bool_))


def _private(a: _npt.NDArray[_np.float64], source: _Tuple[_Any, ...]) -> _npt.NDArray[_np.float64]:
    """``a`` itself when it is a fresh conversion, else a copy (the log must
    not see later changes to the caller's arrays)."""
    for s in source:
        if isinstance(s, (list, tuple)) or s is None:
            continue  # converted into a new array
        if _np.may_share_memory(a, s):
            return a.copy()
    return a


def status_names(status: int) -> _Sequence[str]:
    """Names of the bits set in one ``status`` value (core and daemon bits,
    from the core's one table of names), in bit order."""
    return [name for name, bit in STATUS_BITS.items() if status & bit]


def run_modes(
    config: Config,
    t: WalkLike,
    thigh: _Optional[ArrayLike] = None,
    knee: _Optional[ArrayLike] = None,
    *,
    modes: _Union[None, Mode, _Sequence[Mode]] = None,
    on_invalid: OnInvalid = "raise",
) -> _Dict[str, Output]:
    """``Generator(config, mode).process(t, thigh, knee)`` for every mode
    (default :data:`MODES`: phase-lock, paper, previous-cycle, open-loop;
    one name or a list, aliases such as ``previous_cycle`` as everywhere),
    each from a fresh generator, keyed by the canonical mode name."""
    out: _Dict[str, Output] = {}
    for m in ([modes] if isinstance(modes, str) else (modes or _MODE_NAMES)):
        g = Generator(config, m)
        out[g.mode] = g.process(t, thigh, knee, on_invalid=on_invalid)  # by the canonical name
    return out


ImuConfig = _Dict[str, _Any]


def _imu_arrays(
    t: ArrayLike, acc: ArrayLike, gyro: ArrayLike
) -> _Tuple[_npt.NDArray[_np.float64], _npt.NDArray[_np.float64], _npt.NDArray[_np.float64]]:
    tt = as_column("t", t)
    out = []
    for name, a in (("acc", acc), ("gyro", gyro)):
        arr = _np.asarray(a)
        if arr.dtype.kind not in "fiu":
            raise TypeError(f"{name} must be numeric, got dtype {arr.dtype}")
        arr = _np.ascontiguousarray(arr, dtype=_np.float64)
        if arr.ndim != 2 or arr.shape != (tt.shape[0], 3):
            err = InputError(f"{name} must have shape ({tt.shape[0]}, 3) (one row per time), got {arr.shape}")
            err.index = None
            raise err
        out.append(arr)
    return tt, out[0], out[1]


def _imu_log(log: _Any, acc: _Optional[ArrayLike], gyro: _Optional[ArrayLike]) -> _Tuple[_Any, _Any, _Any]:
    """``t, acc, gyro`` as given, or from a table with the raw log's columns
    (``t_s, acc_x_m_s2 .. gyro_z_rad_s``: a DataFrame or dict)."""
    if acc is not None and gyro is not None:
        return log, acc, gyro
    if _is_table(log) or isinstance(log, dict):
        cols = [log[c] for c in ("acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2")]
        gcols = [log[c] for c in ("gyro_x_rad_s", "gyro_y_rad_s", "gyro_z_rad_s")]
        return log["t_s"], _np.column_stack(cols), _np.column_stack(gcols)
    raise TypeError("pass t, acc (n, 3), gyro (n, 3) arrays or one table with the raw IMU log's columns")


def calibrate_imu(
    t: _Any, acc: _Optional[ArrayLike] = None, gyro: _Optional[ArrayLike] = None, *, standing_thigh_deg: float = 0.0
) -> _Tuple[ImuConfig, _Dict[str, _Any]]:
    """How a raw 6-axis IMU sits on the thigh (docs/IMU.md §3), from a log
    that starts with at least 2 s of standing still, then walks: the same
    code as ``rorag calibrate-imu``. ``t`` (s), ``acc`` (m/s^2) and ``gyro``
    (rad/s) are arrays of ``n`` and ``(n, 3)`` sensor-axis rows, or ``t`` is
    one table with the log's columns. Returns ``(config, report)``: the IMU
    config as a dict of its tables (``save_imu_config`` writes it) and what
    the calibration saw. Raises :class:`CalibrationError` when there is no
    still pose, no walking, or the walking has no dominant axis or
    direction; :class:`InputError` for arrays of the wrong shape."""
    tt, a, g = _imu_arrays(*_imu_log(t, acc, gyro))
    return _rorag.calibrate_imu(tt, a, g, float(standing_thigh_deg))


def imu_to_thigh(
    t: _Any, acc: _Optional[ArrayLike] = None, gyro: _Optional[ArrayLike] = None, *, config: _Union[ImuConfig, PathLike]
) -> _Dict[str, _Any]:
    """The thigh angle from a raw IMU log (docs/IMU.md §2), the same
    estimator as ``rorag imu``: ``{"thigh_deg", "thigh_rate_deg_s",
    "gyro_bias_deg_s", "flags", "counters"}``, one row per sample.
    ``thigh_deg`` is always finite; ``flags`` holds the
    :data:`IMU_FLAG_BITS` of each row (``INVALID``: no estimate, the last
    one held; ``TIME_REFUSED``: the row was ignored ...). ``config`` is a
    dict (``calibrate_imu``, ``load_imu_config``) or a path to an IMU
    config file. Raises :class:`ConfigError` for a refused config."""
    cfg = load_imu_config(config) if isinstance(config, (str, _os.PathLike)) else config
    tt, a, g = _imu_arrays(*_imu_log(t, acc, gyro))
    return _rorag.imu_to_thigh(tt, a, g, cfg)


def load_imu_config(path: PathLike) -> ImuConfig:
    """Reads an IMU config file (as ``rorag calibrate-imu`` writes it) with
    the parser of ``rorag imu``: errors name ``file:line:column``
    (:class:`ConfigError`), ``OSError`` if it cannot be read."""
    return _rorag.load_imu_config(_os.fspath(path))


def save_imu_config(config: ImuConfig, path: PathLike) -> None:
    """Writes ``config`` as the commented IMU config file ``rorag
    calibrate-imu`` writes (validated first: :class:`ConfigError`)."""
    _rorag.save_imu_config(config, _os.fspath(path))


def synth_imu(
    t: ArrayLike,
    thigh: ArrayLike,
    *,
    seed: int = 1,
    mounting_deg: _Tuple[float, float, float] = (35.0, -60.0, 140.0),
    sensor_position_m: _Tuple[float, float] = (0.06, -0.22),
    gyro_bias_deg_s: float = 0.5,
    stand_s: float = 5.0,
) -> _Dict[str, _Any]:
    """A synthetic raw IMU log of a walk's thigh angle (docs/IMU.md §5; the
    generator of ``rorag synth-imu`` and the Rust tests): a still pose of
    ``stand_s``, a ramp, then the walk, with BMI160 noise, a gyro bias and
    the sensor at ``mounting_deg`` (roll, pitch, yaw) and
    ``sensor_position_m`` (forward, up from the hip). Returns ``{"t_s",
    "acc", "gyro", "thigh_deg" (the truth), "walk_from"}``."""
    tt = as_column("t", t)
    th = as_column("thigh", thigh)
    return _rorag.synth_imu(
        tt,
        th,
        int(seed),
        (float(mounting_deg[0]), float(mounting_deg[1]), float(mounting_deg[2])),
        (float(sensor_position_m[0]), float(sensor_position_m[1])),
        float(gyro_bias_deg_s),
        float(stand_s),
    )
