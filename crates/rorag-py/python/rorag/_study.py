"""Studies: walks x configs x modes in one call, as a tidy table
(``pip install rorag[study]``: pandas and tqdm; Dask optional).

Every run is ``Generator(config, mode).process(walk)`` from a fresh
generator and the MODEL.md §8 metrics of :func:`rorag.metrics.evaluate`, all
computed by the Rust core. Runs go to a thread pool by default (the core
releases the GIL, so threads use every core) or, given a
``dask.distributed.Client``, to its workers -- the same study on a laptop
(``LocalCluster``) or on a cluster (``dask_jobqueue.SLURMCluster``).
"""

from __future__ import annotations

import math
import os
import warnings
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import TYPE_CHECKING, Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _rorag

if TYPE_CHECKING:  # pandas is an optional extra, imported when a study runs
    import pandas
from ._checks import INPUT_PROBLEMS, InputProblem, input_error, unit_problems
from ._frames import import_pandas, is_table, knee_lookalike, split_walk, table_columns
from ._reasons import MIN_CYCLES, REASONS
from ._types import MODE_NAMES, ColumnWarning, LockWarning, MetricWarning, Mode, UnitWarning

__all__ = ["CLOSED_LOOP_COLUMNS", "METRIC_COLUMNS", "METRIC_GROUPS", "PARAMETER_COLUMNS", "REASONS", "REASON_OF", "study"]

#: Gait parameters copied into every row (MODEL.md §1): the keys of
#: ``Config.gait_params()``, from the native module's one list of fields.
PARAMETER_COLUMNS = tuple(_rorag.Config().gait_params())

#: The closed-loop columns a study with ``plant=`` adds (MODEL.md §8, "Closed
#: loop"; :func:`rorag.simulate`'s ``metrics``, each prefixed ``closed_loop_``).
CLOSED_LOOP_COLUMNS = tuple(
    "closed_loop_" + k
    for k in (
        "strides",
        "delay_s",
        "tracking_rmse_deg",
        "swing_rmse_deg",
        "wearer_rmse_deg",
        "peak_flexion_error_deg",
        "plant_peak_flexion_deg",
        "wearer_peak_flexion_deg",
        "max_impact_deg_s",
        "max_stance_flexion_deg",
        "buckles",
        "reversals_per_stride",
        "coil_energy_per_stride_j",
        "share_at_i_max",
    )
)

#: The metric columns of a study row, in order (MODEL.md §8), by group:
#: each group's metrics share its ``*_reason`` column (:data:`REASON_OF`).
METRIC_GROUPS: Dict[str, Tuple[str, ...]] = {
    "cycle": ("cycle_rmse_s", "cycle_max_abs_s", "cycle_cumulative_s", "cycle_count", "baseline_rmse_s",
              "baseline_max_abs_s", "baseline_cumulative_s", "wearer_cycles", "lost_cycles"),
    "knee": ("knee_rmse_deg", "knee_max_abs_deg", "knee_max_relative_pct", "knee_lag_s", "knee_lag_at_limit",
             "knee_samples"),
    "phase": ("phase_rms_pct", "phase_max_abs_pct", "phase_offset_cycles", "phase_strides"),
    "lock": ("time_to_lock_s",),
    "restart": ("restart_s", "restart_to_lock_s"),
    "standing": ("standing_periods", "standing_max_knee_deviation_deg", "standing_max_thigh_ref_range_deg",
                 "standing_share_at_safe_current"),
    "walking": ("walking_rmse_s", "walking_max_abs_s", "walking_cumulative_s", "walking_count",
                "walking_lost_cycles"),
    "nominal": ("nominal_share", "held_at_nominal"),
}

#: The reason column of every metric column.
REASON_OF: Dict[str, str] = {c: f"{g}_reason" for g, cols in METRIC_GROUPS.items() for c in cols}

#: Columns that hold counts (pandas ``Int64``: NA where not computed) and
#: flags (pandas ``boolean``: NA where they do not apply).
COUNT_COLUMNS = ("cycle_count", "wearer_cycles", "lost_cycles", "knee_samples", "phase_strides",
                 "standing_periods", "walking_count", "walking_lost_cycles")
FLAG_COLUMNS = ("knee_lag_at_limit", "held_at_nominal")

#: The metric columns of a study row, in order: each group's metrics, then
#: its reason; then the run's samples and rejected rows.
METRIC_COLUMNS = tuple(
    c for g, cols in METRIC_GROUPS.items() for c in (*cols, f"{g}_reason")
) + ("samples", "rejected")

#: Groups of metrics each plausibility finding invalidates (by code).
_INVALIDATES: Dict[str, Tuple[str, ...]] = {
    "all": tuple(METRIC_GROUPS),
    "knee": ("knee", "standing"),
    "knee_only": ("knee",),
    "cycle": ("cycle", "walking"),
}

WalkSpec = Union[str, "os.PathLike[str]", Any]
ConfigSpec = Union[str, "os.PathLike[str]", _rorag.Config]


def _named(items: Any, kind: str, name_of: Any) -> List[Tuple[str, Any]]:
    """``[(name, item)]`` of a mapping (its keys) or a sequence (names from
    ``name_of``, made unique with ``#i``)."""
    if isinstance(items, Mapping) and not (kind == "walk" and is_table(items) and "t_s" in items):
        pairs = [(str(k), v) for k, v in items.items()]
    else:
        if isinstance(items, (str, os.PathLike)) or is_table(items) or isinstance(items, _rorag.Config):
            items = [items]
        pairs = [(name_of(i, v), v) for i, v in enumerate(items)]
    seen: Dict[str, int] = {}
    unique = []
    for name, v in pairs:
        if name in seen:
            seen[name] += 1
            name = f"{name}#{seen[name]}"
        else:
            seen[name] = 0
        unique.append((name, v))
    if not unique:
        raise ValueError(f"study: no {kind}s given")
    return unique


def _walk_name(i: int, w: Any) -> str:
    if isinstance(w, (str, os.PathLike)):
        return Path(w).stem
    attrs = getattr(w, "attrs", None)
    if isinstance(attrs, Mapping) and "name" in attrs:
        return str(attrs["name"])
    return f"walk{i}"


def _config_name(i: int, c: Any) -> str:
    return Path(c).stem if isinstance(c, (str, os.PathLike)) else f"config{i}"


def _load_walk(spec: Any) -> Dict[str, Any]:
    """A walk as ``{"t_s", "thigh_deg", "knee_deg" (or None), "heel_strikes_s"
    (or None)}`` float64 arrays. A CSV's heel strikes come from its
    ``<stem>_events.csv`` sibling when there is one; a table may carry
    them in ``attrs["heel_strikes_s"]`` (or a dict key)."""
    from . import as_column, read_events, read_walk

    heel = None
    toe = None
    if isinstance(spec, (str, os.PathLike)):
        path = Path(spec)
        table: Any = read_walk(path)
        events = path.with_name(path.stem + "_events.csv")
        if events.is_file():
            ev = read_events(events)
            heel = ev["heel_strike"]
            toe = ev.get("toe_off")
    elif is_table(spec):
        table = spec
        attrs = getattr(spec, "attrs", None)
        if isinstance(spec, Mapping) and "heel_strikes_s" in spec:
            heel = spec["heel_strikes_s"]
            toe = spec.get("toe_offs_s")
        elif isinstance(attrs, Mapping) and "heel_strikes_s" in attrs:
            heel = attrs["heel_strikes_s"]
            toe = attrs.get("toe_offs_s")
    else:
        raise TypeError(f"a walk must be a CSV path or a table with t_s, thigh_deg[, knee_deg], got {type(spec).__name__}")
    t, thigh, knee = split_walk(table, None, None, warn=False)
    return {
        "columns_warning": knee_lookalike(table_columns(table)),
        "t_s": as_column("t_s", t),
        "thigh_deg": as_column("thigh_deg", thigh),
        "knee_deg": None if knee is None else as_column("knee_deg", knee),
        "heel_strikes_s": None if heel is None else as_column("heel_strikes_s", heel),
        "toe_offs_s": None if toe is None else as_column("toe_offs_s", toe),
    }


def _load_config(spec: Any) -> _rorag.Config:
    if isinstance(spec, _rorag.Config):
        return spec
    if isinstance(spec, (str, os.PathLike)):
        return _rorag.load_config(os.fspath(spec))
    raise TypeError(f"a config must be a rorag.Config or a TOML path, got {type(spec).__name__}")


def _nan_if_none(x: Optional[float]) -> float:
    return math.nan if x is None else float(x)


def run_one(walk: Mapping[str, Any], config: _rorag.Config, mode: str, options: Mapping[str, Any]) -> Dict[str, Any]:
    """One run of a study: the metric columns (:data:`METRIC_COLUMNS`), or,
    with ``options["errors"] == "row"``, ``{"error": "Type: message"}`` when
    the run fails. Module-level and pure, so Dask can ship it to a worker."""
    if options.get("errors") != "row":
        return _run_one(walk, config, mode, options)
    try:
        return _run_one(walk, config, mode, options)
    except Exception as e:  # a row's failure is that row's: reported, not raised
        failed: Dict[str, Any] = {f"{g}_reason": "run_error" for g in METRIC_GROUPS}
        failed["error"] = f"{type(e).__name__}: {e}"
        return failed


def run_batch(walk: Mapping[str, Any], runs: Sequence[Tuple[_rorag.Config, str]],
              options: Mapping[str, Any]) -> List[Tuple[bool, Any]]:
    """Several runs of one walk in one task: ``(True, columns)`` per run, or
    ``(False, exception)`` for a run that raised (``errors="raise"``), the
    last of the list. A Dask task costs the scheduler about a millisecond
    and a round trip, on the client's thread that also gathers the results;
    a run costs about ten, so one task a run spends a third of a 2-worker
    study's time where only one core works. Module-level and pure."""
    out: List[Tuple[bool, Any]] = []
    for config, mode in runs:
        try:
            out.append((True, run_one(walk, config, mode, options)))
        except Exception as e:  # raised again on the client, naming the run
            out.append((False, e))
            break
    return out


def _batches(jobs: Sequence[Tuple[int, int, int]], rows: Sequence[int],
             tasks: int) -> List[List[Tuple[int, int, int]]]:
    """``jobs`` cut into about ``tasks`` lists of about equal cost, each of
    one walk (a task gets one scattered walk), the costliest first. A run
    costs about as many core steps as its walk has rows (``rows[walk]``);
    given the costliest first, the scheduler's first-come order is the
    longest-processing-time rule, whose finishing times are within a third
    of the best (Graham 1969), and the last tasks are the small ones."""
    cost = [max(1, rows[wi]) for wi, _, _ in jobs]
    cap = max(max(cost, default=1), sum(cost) / max(1, tasks))
    out: List[List[Tuple[int, int, int]]] = []
    load: List[float] = []
    for job, c in zip(jobs, cost):
        if out and out[-1][0][0] == job[0] and load[-1] + c <= cap:
            out[-1].append(job)
            load[-1] += c
        else:
            out.append([job])
            load.append(c)
    order = sorted(range(len(out)), key=lambda i: -load[i])
    return [out[i] for i in order]


def _raiser(e: BaseException) -> Any:
    def result() -> Any:
        raise e

    return result


def _run_one(walk: Mapping[str, Any], config: _rorag.Config, mode: str, options: Mapping[str, Any]) -> Dict[str, Any]:
    from . import Generator, as_column
    from .metrics import evaluate

    g = Generator(config, mode)  # type: ignore[arg-type]
    # The walk's columns are float64 already and were checked once by
    # study() (warned naming the walk): the native call, not process(),
    # which would check and warn again in every run.
    # as_column: arrays unpickled on a Dask worker may be unaligned (no copy otherwise).
    knee = walk["knee_deg"]
    out = g._native.process(as_column("t_s", walk["t_s"]), as_column("thigh_deg", walk["thigh_deg"]),
                            None if knee is None else as_column("knee_deg", knee), options["on_invalid"] == "raise",
                            None)
    i_safe_a = float(config.to_dict()["damper"]["i_safe_a"])
    m = evaluate(walk["t_s"], walk["thigh_deg"], walk["knee_deg"], out, from_s=options["from_s"],
                 warmup=options["warmup"], max_lag_s=options["max_lag_s"],
                 heel_strikes_s=walk["heel_strikes_s"], i_safe_a=i_safe_a, quiet=True)
    c, k, p, life = m["cycle"], m["knee"], m["gait_phase"], m["real_life"]
    assert life is not None  # process() returns gait_state and the current
    nan = math.nan
    closed: Dict[str, Any] = {}
    if options.get("plant") is not None:
        from . import simulate

        cfg = config.copy()
        cfg.mode = mode  # type: ignore[assignment]
        hs, to = walk["heel_strikes_s"], walk.get("toe_offs_s")
        events = None if hs is None or to is None else {"heel_strike": hs, "toe_off": to}
        sim = simulate(walk, cfg, plant=options["plant"], load_cell=options["load_cell"], events=events)
        closed = {"closed_loop_" + key: value for key, value in sim["metrics"].items()}
    st, wk = life["standing"], life["walking"]
    share, held, nominal_reason = _nominal(out, config, mode)
    return {
        "cycle_rmse_s": c["reference"]["rmse"],
        "cycle_max_abs_s": c["reference"]["max_abs"],
        "cycle_cumulative_s": c["reference"]["cumulative"],
        "cycle_count": c["reference"]["count"],
        "baseline_rmse_s": c["baseline"]["rmse"],
        "baseline_max_abs_s": c["baseline"]["max_abs"],
        "baseline_cumulative_s": c["baseline"]["cumulative"],
        "wearer_cycles": c["wearer_cycles"],
        "lost_cycles": c["lost_cycles"],
        "cycle_reason": c["reason"],
        "knee_rmse_deg": nan if k is None else k["rmse_deg"],
        "knee_max_abs_deg": nan if k is None else k["max_abs_deg"],
        "knee_max_relative_pct": nan if k is None else k["max_relative_pct"],
        "knee_lag_s": nan if k is None else k["lag_s"],
        "knee_lag_at_limit": None if k is None else k["lag_at_limit"],
        "knee_samples": None if k is None else k["samples"],
        "knee_reason": m["knee_reason"],
        "phase_rms_pct": nan if p is None else p["rms_pct"],
        "phase_max_abs_pct": nan if p is None else p["max_abs_pct"],
        "phase_offset_cycles": nan if p is None else p["offset_cycles"],
        "phase_strides": None if p is None else p["strides"],
        "phase_reason": m["phase_reason"],
        "time_to_lock_s": _nan_if_none(m["time_to_lock_s"]),
        "lock_reason": m["lock_reason"],
        "restart_s": _nan_if_none(life["restart_s"]),
        "restart_to_lock_s": _nan_if_none(life["time_to_lock_s"]),
        "restart_reason": life["lock_reason"],
        "standing_periods": None if st is None else st["periods"],
        "standing_max_knee_deviation_deg": nan if st is None else st["max_knee_deviation_deg"],
        "standing_max_thigh_ref_range_deg": nan if st is None else st["max_thigh_ref_range_deg"],
        "standing_share_at_safe_current": nan if st is None else st["share_at_safe_current"],
        "standing_reason": life["standing_reason"],
        "walking_rmse_s": wk["reference"]["rmse"],
        "walking_max_abs_s": wk["reference"]["max_abs"],
        "walking_cumulative_s": wk["reference"]["cumulative"],
        "walking_count": wk["reference"]["count"],
        "walking_lost_cycles": wk["lost_cycles"],
        "walking_reason": wk["reason"],
        "nominal_share": share,
        "held_at_nominal": held,
        "nominal_reason": nominal_reason,
        "samples": len(walk["t_s"]),
        "rejected": g.counters["rejected"],
        **closed,
    }


def _nominal(out: Mapping[str, Any], config: _rorag.Config, mode: str) -> Tuple[float, Optional[bool], Optional[str]]:
    """``(nominal_share, held_at_nominal, reason)`` of one run: the share of
    the accepted samples after the first complete gait (``BEFORE_FIRST_GAIT``
    clear) whose oscillator frequency in use (``omega_rad_s``) is exactly
    one of the nominal half frequencies ``pi / T2`` and ``pi / (T - T2)``
    (``rorag_core::HalfFrequencies::from_times``: the same division, so
    the same float), and whether that is every one of them. In
    previous-cycle mode a share of 1 means every gait was outside the
    plausibility band (``[w / r, w r]`` of the nominal, docs/MODEL.md §4)
    and the nominal ``T, T2`` were held: the run is then open-loop's, bit
    for bit. NA with reason ``open_loop`` in open-loop mode (nominal by
    design), ``no_gait`` when no sample came after a complete gait."""
    if mode == "open-loop":
        return math.nan, None, "open_loop"
    status = out["status"]
    synced = (status & (_BEFORE_FIRST_GAIT | _REJECTED)) == 0
    omega = out["omega_rad_s"][synced]
    if omega.size == 0:
        return math.nan, None, "no_gait"
    t, t2 = config.cycle_time_s, config.stance_time_s
    on_nominal = (omega == math.pi / t2) | (omega == math.pi / (t - t2))
    share = float(np.mean(on_nominal))
    return share, bool(share == 1.0), None


_BEFORE_FIRST_GAIT = _rorag.STATUS_BITS["BEFORE_FIRST_GAIT"]
_REJECTED = _rorag.STATUS_BITS["REJECTED"]


def _invalidate(row: Dict[str, Any], problems: Sequence[InputProblem]) -> None:
    """Every metric a plausibility finding invalidates NaN (NA for counts
    and flags), its group's reason the finding's code (the first finding
    per group wins: the order of :func:`_walk_problems`)."""
    done = set()
    for problem in problems:
        for group in _INVALIDATES[INPUT_PROBLEMS[problem.code]]:
            if group in done:
                continue
            done.add(group)
            for col in METRIC_GROUPS[group]:
                row[col] = None if col in COUNT_COLUMNS or col in FLAG_COLUMNS else math.nan
            row[f"{group}_reason"] = problem.code


def _walk_problems(walk: Mapping[str, Any], columns_warning: Optional[str], from_s: float,
                   warmup: int) -> List[InputProblem]:
    """The plausibility findings of one walk: the units and sign
    (:func:`rorag._checks.unit_problems`), a knee column under another name,
    and too few strides to score (the wearer's cycle events from ``from_s``
    on leave fewer than :data:`MIN_CYCLES` cycles after the warm-up)."""
    found = list(unit_problems(walk["t_s"], walk["thigh_deg"], walk["knee_deg"]))
    if columns_warning is not None:
        found.append(InputProblem("knee_column", "knee_deg", columns_warning))
    t = walk["t_s"]
    # (from_s after the end is the metrics' own reason, from_s_after_end.)
    if not any(p.code in ("time_units", "thigh_units") for p in found) and len(t) >= 2 and from_s <= t[-1]:
        lo = int(np.searchsorted(t, from_s))
        events = _rorag.cycle_events(t[lo:], walk["thigh_deg"][lo:]) if len(t) - lo >= 2 else np.empty(0)
        cycles = max(0, len(events) - 1 - max(warmup, 1))
        if cycles < MIN_CYCLES:
            found.append(InputProblem("too_short", "t_s", (
                f"{float(t[-1] - t[0]):.3g} s of walk hold {max(0, len(events) - 1)} strides from {from_s:g} s on: "
                f"{cycles} after the {warmup} warm-up cycles, fewer than the {MIN_CYCLES} a cycle metric needs")))
    return found


def _column(pd: Any, name: str, values: List[Any]) -> Any:
    """One column of the study table in its documented dtype: reasons,
    warnings and errors ``object`` (str or None), counts ``Int64`` and
    flags ``boolean`` (NA where not computed or not applicable), the walk,
    config and mode names ``object`` str, the rest float64 (NaN)."""
    if name.endswith("_reason") or name in ("input_warnings", "error", "walk", "config", "mode"):
        return pd.Series(values, dtype=object)
    if name in COUNT_COLUMNS or name in ("samples", "rejected"):
        return pd.array([None if v is None or (isinstance(v, float) and math.isnan(v)) else int(v)
                         for v in values], dtype="Int64")
    if name in FLAG_COLUMNS:
        return pd.array([None if v is None else bool(v) for v in values], dtype="boolean")
    if name.startswith("closed_loop_") and any(isinstance(v, (int, np.integer)) and not isinstance(v, bool)
                                               for v in values):
        return pd.array([None if v is None else int(v) for v in values], dtype="Int64")
    return pd.Series([math.nan if v is None else float(v) for v in values], dtype="float64")


def _named_result(result: Any, job: Tuple[int, int, int], walks: Sequence[Tuple[str, Any]],
                  configs: Sequence[Tuple[str, Any]], modes: Sequence[str]) -> Dict[str, Any]:
    """A finished run's columns; a failure raised (``errors="raise"``) is
    raised again naming the run."""
    wi, ci, mi = job
    try:
        out: Dict[str, Any] = result()
        return out
    except _rorag.InputError as e:
        raise input_error(f"walk {walks[wi][0]!r}, config {configs[ci][0]!r}, mode {modes[mi]!r}: {e}") from e
    except Exception as e:
        if hasattr(e, "add_note"):  # Python 3.11+: the run named under the traceback
            e.add_note(f"in the run of walk {walks[wi][0]!r}, config {configs[ci][0]!r}, mode {modes[mi]!r}")
        raise


def _calibrate_start(name: str, walk: Mapping[str, Any], calibrate_s: float) -> _rorag.Config:
    """The config of ``walk`` calibrated on its first ``calibrate_s`` seconds
    (its heel strikes there, when it has them); the error names the walk."""
    from . import calibrate

    t = walk["t_s"]
    n = int(np.searchsorted(t, t[0] + calibrate_s)) if len(t) else 0
    knee = walk["knee_deg"]
    heel = walk["heel_strikes_s"]
    try:
        return calibrate(t[:n], walk["thigh_deg"][:n], None if knee is None else knee[:n],
                         heel_strikes_s=None if heel is None else heel[heel < t[0] + calibrate_s])
    except Exception as e:
        if hasattr(e, "add_note"):
            e.add_note(f"calibrating walk {name!r} on its first {calibrate_s} s")
        raise


def _mode_list(modes: Union[None, str, Iterable[str]]) -> List[str]:
    """The modes of a study, by their canonical names: all four for None, one
    for a single name, else each of a list; names as :class:`rorag.Generator`
    takes them (``previous_cycle`` for ``previous-cycle``)."""
    if modes is None:
        return list(MODE_NAMES)
    names = [modes] if isinstance(modes, str) else list(modes)
    out = []
    for m in names:
        canonical = str(m).replace("_", "-")
        if canonical not in _rorag.MODES:
            raise ValueError(f"unknown mode {m!r}; valid modes: {', '.join(_rorag.MODES)}")
        out.append(canonical)
    return out


def _progress(total: int, enabled: bool) -> Any:
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # documented: no bar without tqdm
        return None
    return tqdm(total=total, desc="rorag.study", unit="run")


def study(
    walks: Union[WalkSpec, Sequence[WalkSpec], Mapping[str, WalkSpec]],
    configs: Union[str, ConfigSpec, Sequence[ConfigSpec], Mapping[str, ConfigSpec]],
    modes: Union[None, Mode, str, Iterable[Union[Mode, str]]] = None,
    *,
    client: Any = None,
    progress: bool = True,
    from_s: Optional[float] = None,
    calibrate_s: float = 15.0,
    warmup: int = 3,
    max_lag_s: float = 0.3,
    on_invalid: str = "raise",
    strict: bool = False,
    max_workers: Optional[int] = None,
    plant: Optional[str] = None,
    load_cell: bool = True,
    errors: str = "row",
) -> "pandas.DataFrame":
    """Runs every walk x config x mode and returns a tidy ``pandas.DataFrame``,
    one row per run.

    ``walks``: CSV paths or tables (``pandas.DataFrame`` / dicts with
    ``t_s``, ``thigh_deg`` and optionally ``knee_deg``), a single one, or a
    mapping ``{name: walk}``. A path's name is its stem, and its heel strikes
    come from ``<stem>_events.csv`` next to it (for the gait-phase metric);
    a DataFrame is named by ``df.attrs["name"]`` and may carry
    ``attrs["heel_strikes_s"]``. ``configs``: :class:`rorag.Config`\\ s or
    TOML paths (or ``{name: config}``), every walk run with every config; or
    ``"calibrate"``: each walk calibrated on its own first ``calibrate_s``
    seconds (with its heel strikes when it has them) and run with that
    config only (named as the walk), scored from ``calibrate_s`` on unless
    ``from_s`` says otherwise -- what a study of a controller on unseen
    strides means. ``modes``: one mode name or a list,
    default all four (``phase-lock``, ``paper``, ``previous-cycle``,
    ``open-loop``; ``previous_cycle`` and the like as :class:`rorag.Generator`
    takes them).

    Columns: ``walk``, ``config``, ``mode``, the gait parameters of the
    config (:data:`PARAMETER_COLUMNS`), then every MODEL.md §8 metric
    (:data:`METRIC_COLUMNS`), by group, each group followed by its
    ``*_reason`` column (:data:`METRIC_GROUPS`, :data:`REASON_OF`):

    * ``cycle_*`` -- cycle-time RMSE / max / cumulative and count, the
      previous-cycle baseline, wearer and lost cycles (``cycle_reason``);
    * ``knee_*`` -- knee RMSE / max / relative max / lag, ``knee_lag_at_limit``
      and the samples (``knee_reason``);
    * ``phase_*`` -- the gait phase against the walk's heel strikes
      (``phase_reason``). The gait phase is estimated by the core from the
      wearer's thigh, not from the reference: it is the same in every mode;
    * ``time_to_lock_s`` -- from the first sample, as the paper counts
      (``lock_reason``);
    * ``restart_s``, ``restart_to_lock_s`` -- the walk's first motion after
      standing and the time from it to lock, what ``rorag demo`` reports as
      "first motion -> lock" (``restart_reason``);
    * ``standing_*`` -- the standing figures (periods, the largest
      knee-reference deviation and thigh-reference range, the share of
      samples at ``>= damper.i_safe_a``) (``standing_reason``);
    * ``walking_*`` -- cycle-time errors of the walking periods only, each
      from its 3rd stride (``walking_reason``);
    * ``nominal_share``, ``held_at_nominal`` -- the share of samples after
      the first gait on the nominal ``T, T2``, and whether that is all of
      them: in previous-cycle mode every gait was then outside the
      plausibility band and the run equals open-loop's (warned,
      :class:`rorag.MetricWarning`) (``nominal_reason``);

    the stands are the core's own ``gait_state`` (see
    :func:`rorag.metrics.real_life_metrics`); then ``samples`` and
    ``rejected`` rows, ``input_warnings`` and ``error``.

    Missing values follow one convention. A float metric that was not
    computed is NaN, a count (``Int64``) or a flag (``boolean``, e.g.
    ``knee_lag_at_limit`` on a thigh-only walk) is ``pandas.NA``, and the
    group's ``*_reason`` (str, else None) is one of :data:`REASONS`:

    * ``from_s_after_end``: ``from_s`` is after the end of the walk;
    * ``too_few_cycles``: fewer than 5 wearer cycles (strides, counted after
      the ``warmup`` cycles, not cycle events) were scored;
    * ``all_cycles_lost``: no wearer cycle had a reference cycle within half
      a cycle;
    * ``no_knee``: a thigh-only walk;
    * ``too_few_knee_samples``: fewer than 10 (knee, reference) pairs;
    * ``no_heel_strikes``: the walk has no heel-strike events;
    * ``no_phase_strides``: no stride between heel strikes could be scored;
    * ``never_locked``: no stride locked (after ``restart_s`` for
      ``restart_reason``);
    * ``no_standing``: no stand lasted past its first second;
    * ``open_loop``: open-loop mode holds the nominal ``T, T2`` by design;
    * ``no_gait``: no sample came after a complete wearer gait;
    * ``time_units``, ``thigh_units``, ``thigh_sign``: the walk's time
      looks like milliseconds, its thigh like radians or flipped: every
      metric is invalid;
    * ``knee_units``: the knee looks like radians: the knee and standing
      metrics are invalid;
    * ``knee_column``: a column looks like the knee but is not named
      ``knee_deg``: the walk ran thigh only, the knee and standing metrics
      are NA;
    * ``too_short``: the walk holds fewer than 5 strides after the warm-up:
      the cycle and walking metrics are NaN;
    * ``run_error``: the run failed (``error`` says why).

    The plausibility findings (the last six input codes) are also in the
    row's ``input_warnings`` (``"column: message; ..."``, None when the walk
    passed) and warned once per walk, naming it and the column
    (:class:`rorag.UnitWarning`, :class:`rorag.ColumnWarning`); with
    ``strict=True`` the first one raises :class:`rorag.InputError` instead.

    With ``plant`` (``"bench"``
    or ``"walk"``) every run is also closed on the simulated knee
    (:func:`rorag.simulate`, ``load_cell`` as there, contact from the walk's
    heel strikes and toe-offs when it has both) and its figures follow, as
    :data:`CLOSED_LOOP_COLUMNS`. ``errors``: ``"row"`` (the default) makes a
    run that fails (a NaN in a walk with ``on_invalid="raise"``, a config the
    generator refuses, a walk that cannot be calibrated with
    ``configs="calibrate"``) that row's ``error`` (``"Type: message"``, the
    walk and config in the row), its metrics NaN with reason ``run_error``,
    and the other rows computed; ``"raise"`` raises the first failure,
    naming its walk, config and mode. ``error`` is None on a row that ran.
    Metrics score ``t >= from_s`` after ``warmup`` cycles; the knee lag is
    searched within ``+-max_lag_s``. Rows are sorted by walk, config and
    mode order.

    ``client`` None: a thread pool of ``max_workers`` (default: the CPU
    count) threads. A ``dask.distributed.Client``: the walks are scattered
    to its workers once and the runs go in tasks of a few runs of one walk
    each, about four tasks a worker thread (configs pickle); the results
    equal the threaded ones bit for bit. ``progress``: a tqdm bar
    (when tqdm is installed). Runs that never lock
    are summed up in one :class:`rorag.LockWarning`.
    """
    pd = import_pandas()
    mode_list = _mode_list(modes)
    if not mode_list:
        raise ValueError("study: no modes given")
    if errors not in ("row", "raise"):
        raise ValueError(f"errors must be 'row' or 'raise', got {errors!r}")
    if on_invalid not in ("raise", "flag"):
        raise ValueError(f"on_invalid must be 'raise' or 'flag', got {on_invalid!r}")
    walk_items = [(name, _load_walk(w)) for name, w in _named(walks, "walk", _walk_name)]
    own = isinstance(configs, str) and configs == "calibrate"
    if own and from_s is None:
        from_s = float(calibrate_s)
    if from_s is None:
        from_s = 0.0
    problems: List[List[InputProblem]] = []
    for name, w in walk_items:
        found = _walk_problems(w, w["columns_warning"], float(from_s), int(warmup))
        for problem in found:
            message = f"walk {name!r}, column {problem.column}: {problem.message}"
            if strict:
                raise input_error(message)
            category = ColumnWarning if problem.code == "knee_column" else UnitWarning
            warnings.warn(message, category, stacklevel=2)
        problems.append(found)
    # A walk whose own calibration fails is that walk's rows' error (with errors="row").
    failed_config: Dict[int, str] = {}
    if own:
        config_items = []
        for wi, (name, w) in enumerate(walk_items):
            try:
                config_items.append((name, _calibrate_start(name, w, float(calibrate_s))))
            except Exception as e:
                if errors == "raise":
                    raise
                failed_config[wi] = f"{type(e).__name__}: calibrating on the first {float(calibrate_s):g} s: {e}"
                config_items.append((name, _rorag.Config()))
    else:
        config_items = [(name, _load_config(c)) for name, c in _named(configs, "config", _config_name)]
    if plant is not None and plant not in ("bench", "walk"):
        raise ValueError(f"unknown plant {plant!r}; valid plants: bench, walk")
    options = {"from_s": float(from_s), "warmup": int(warmup), "max_lag_s": float(max_lag_s),
               "on_invalid": on_invalid, "plant": plant, "load_cell": bool(load_cell), "errors": errors}
    every = [(wi, ci, mi) for wi in range(len(walk_items)) for ci in range(len(config_items))
             for mi in range(len(mode_list)) if not own or ci == wi]
    results: Dict[Tuple[int, int, int], Dict[str, Any]] = {}
    for job in every:
        if job[1] in failed_config:
            results[job] = {f"{g}_reason": "run_error" for g in METRIC_GROUPS}
            results[job]["error"] = failed_config[job[1]]
    jobs = [job for job in every if job not in results]
    bar = _progress(len(jobs), progress)
    try:
        if client is None:
            with ThreadPoolExecutor(max_workers=max_workers or os.cpu_count() or 1) as pool:
                futures = {pool.submit(run_one, walk_items[wi][1], config_items[ci][1], mode_list[mi], options):
                           (wi, ci, mi) for wi, ci, mi in jobs}
                for f in as_completed(futures):
                    results[futures[f]] = _named_result(f.result, futures[f], walk_items, config_items, mode_list)
                    if bar is not None:
                        bar.update(1)
        else:
            import importlib

            distributed: Any = importlib.import_module("distributed")  # the [dask] extra

            # One future per walk (a dict given to scatter directly would be
            # scattered per key, under the same names for every walk).
            scattered = client.scatter([w for _, w in walk_items], hash=False)
            # Four tasks a worker thread: few enough that the scheduler's
            # cost per task is small beside the runs, enough that the last
            # tasks even out the workers' finishing times.
            threads = sum(client.nthreads().values()) or 1
            submitted = []
            batch_of: Dict[Any, List[Tuple[int, int, int]]] = {}
            walk_rows = [len(w["t_s"]) for _, w in walk_items]
            for batch in _batches(jobs, walk_rows, 4 * threads):
                runs = [(config_items[ci][1], mode_list[mi]) for _, ci, mi in batch]
                fut = client.submit(run_batch, scattered[batch[0][0]], runs, options, pure=False)
                submitted.append(fut)
                batch_of[fut.key] = batch
            for fut in distributed.as_completed(submitted):
                batch = batch_of[fut.key]
                for job, (ok, value) in zip(batch, fut.result()):
                    results[job] = _named_result((lambda v=value: v) if ok else _raiser(value), job, walk_items,
                                                 config_items, mode_list)
                if bar is not None:
                    bar.update(len(batch))
    finally:
        if bar is not None:
            bar.close()
    rows = []
    for wi, ci, mi in every:
        params = config_items[ci][1].gait_params()
        row: Dict[str, Any] = {"walk": walk_items[wi][0], "config": config_items[ci][0], "mode": mode_list[mi]}
        row.update({p: (math.nan if ci in failed_config else float(params[p])) for p in PARAMETER_COLUMNS})
        result = results[(wi, ci, mi)]
        row.update(result)
        if result.get("error") is None:
            _invalidate(row, problems[wi])
        row["input_warnings"] = ("; ".join(f"{p.column}: {p.message}" for p in problems[wi])
                                 if problems[wi] else None)
        row.setdefault("error", None)
        rows.append(row)
    closed_columns = CLOSED_LOOP_COLUMNS if plant is not None else ()
    columns = ["walk", "config", "mode", *PARAMETER_COLUMNS, *METRIC_COLUMNS, *closed_columns,
               "input_warnings", "error"]
    table = pd.DataFrame({c: _column(pd, c, [row.get(c) for row in rows]) for c in columns})
    held = table[table["held_at_nominal"].fillna(False).astype(bool)]
    if len(held):
        shown = ", ".join(f"{r.walk}/{r.config}/{r.mode}" for r in held.head(5).itertuples())
        warnings.warn(f"{len(held)} of {len(table)} runs held the nominal T, T2 throughout (held_at_nominal: every "
                      f"gait outside the plausibility band, as open-loop): {shown}{' ...' if len(held) > 5 else ''}",
                      MetricWarning, stacklevel=2)
    never = table[table["lock_reason"] == "never_locked"]
    if len(never):
        shown = ", ".join(f"{r.walk}/{r.config}/{r.mode}" for r in never.head(5).itertuples())
        warnings.warn(f"{len(never)} of {len(table)} runs never locked (time_to_lock_s NaN): {shown}"
                      f"{' ...' if len(never) > 5 else ''}", LockWarning, stacklevel=2)
    out: "pandas.DataFrame" = table
    return out


# The column lists travel with the function (``rorag.study.METRIC_COLUMNS``):
# ``rorag.study`` is only the function, no submodule of the same name.
study.PARAMETER_COLUMNS = PARAMETER_COLUMNS  # type: ignore[attr-defined]
study.METRIC_COLUMNS = METRIC_COLUMNS  # type: ignore[attr-defined]
study.CLOSED_LOOP_COLUMNS = CLOSED_LOOP_COLUMNS  # type: ignore[attr-defined]
study.METRIC_GROUPS = METRIC_GROUPS  # type: ignore[attr-defined]
study.REASON_OF = REASON_OF  # type: ignore[attr-defined]
study.REASONS = REASONS  # type: ignore[attr-defined]
