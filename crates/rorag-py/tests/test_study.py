"""rorag.study: walks x configs x modes -> one tidy DataFrame, on threads
and on a real Dask LocalCluster (2 worker processes), with equal results."""

from __future__ import annotations

import math
import pickle
from pathlib import Path
from typing import Dict, List

import numpy as np
import pytest

import rorag
METRIC_COLUMNS = rorag.study.METRIC_COLUMNS  # type: ignore[attr-defined]
PARAMETER_COLUMNS = rorag.study.PARAMETER_COLUMNS  # type: ignore[attr-defined]

pd = pytest.importorskip("pandas")


@pytest.fixture(scope="module")
def configs(walks: Dict[str, Dict[str, np.ndarray]]) -> Dict[str, rorag.Config]:
    return {name: rorag.calibrate(w) for name, w in list(walks.items())[:2]}


@pytest.fixture(scope="module")
def threaded(walk_paths: List[Path], configs: Dict[str, rorag.Config]) -> "pd.DataFrame":
    return rorag.study(walk_paths, configs, progress=False)


def test_tidy_table_of_every_run(threaded: "pd.DataFrame", walk_paths: List[Path],
                                 configs: Dict[str, rorag.Config]) -> None:
    n = len(walk_paths) * len(configs) * len(rorag.MODES)
    assert len(threaded) == n
    assert list(threaded.columns) == ["walk", "config", "mode", *PARAMETER_COLUMNS, *METRIC_COLUMNS,
                                      "input_warnings", "error"]
    assert threaded["input_warnings"].isna().all()
    assert threaded["error"].isna().all() and all(e is None for e in threaded["error"])
    assert set(threaded["mode"]) == set(rorag.MODES) == {"phase-lock", "paper", "previous-cycle", "open-loop"}
    assert set(threaded["walk"]) == {p.stem for p in walk_paths}
    assert set(threaded["config"]) == set(configs)
    for name, cfg in configs.items():
        rows = threaded[threaded["config"] == name]
        assert (rows["cycle_time_s"] == cfg.cycle_time_s).all() and (rows["stance_time_s"] == cfg["T2"]).all()
    # Every walk has knee and events: everything scored, nothing NaN.
    for col in ("cycle_rmse_s", "baseline_rmse_s", "knee_rmse_deg", "phase_rms_pct"):
        assert threaded[col].notna().all(), col
    own = threaded[(threaded["walk"] == threaded["config"]) & (threaded["mode"] == "phase-lock")]
    assert len(own) == len(configs) and own["time_to_lock_s"].notna().all()
    assert threaded["cycle_reason"].isna().all() and threaded["knee_reason"].isna().all()
    assert all(r is None for r in threaded["cycle_reason"])  # None, not NaN: one convention
    assert threaded["phase_reason"].isna().all()


def test_a_row_is_the_single_run(threaded: "pd.DataFrame", walk_paths: List[Path],
                                 configs: Dict[str, rorag.Config]) -> None:
    """A study row is exactly Generator.process + metrics.evaluate of that run."""
    path = walk_paths[0]
    name, cfg = next(iter(configs.items()))
    w = rorag.read_walk(path)
    events = rorag.read_events(path.with_name(path.stem + "_events.csv"))
    out = rorag.Generator(cfg, "paper").process(w)
    m = rorag.metrics.evaluate(w["t_s"], w["thigh_deg"], w["knee_deg"], out,
                               heel_strikes_s=events["heel_strike"], quiet=True)
    row = threaded[(threaded["walk"] == path.stem) & (threaded["config"] == name) & (threaded["mode"] == "paper")]
    assert len(row) == 1
    r = row.iloc[0]
    assert r["cycle_rmse_s"] == m["cycle"]["reference"]["rmse"]
    assert r["baseline_max_abs_s"] == m["cycle"]["baseline"]["max_abs"]
    assert r["knee_rmse_deg"] == m["knee"]["rmse_deg"]  # type: ignore[index]
    assert r["phase_rms_pct"] == m["gait_phase"]["rms_pct"]  # type: ignore[index]
    assert r["samples"] == len(w["t_s"])


def test_study_on_a_dask_local_cluster_equals_threads(threaded: "pd.DataFrame", walk_paths: List[Path],
                                                      configs: Dict[str, rorag.Config]) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:
        on_dask = rorag.study(walk_paths, configs, client=client, progress=False)
        workers = client.run(lambda: __import__("os").getpid())
    assert len(set(workers.values())) == 2
    pd.testing.assert_frame_equal(on_dask, threaded)


def test_a_bad_walk_on_dask_fails_its_rows_alone_or_raises_naming_the_run(
        walks: Dict[str, Dict[str, np.ndarray]], configs: Dict[str, rorag.Config]) -> None:
    distributed = pytest.importorskip("distributed")
    names = list(walks)[:2]
    good = {k: v[:4000] if getattr(v, "shape", None) else v for k, v in walks[names[0]].items()}
    bad = {k: np.array(v[:4000], copy=True) for k, v in walks[names[1]].items() if getattr(v, "shape", None)}
    bad["thigh_deg"][500] = np.nan
    two = dict(list(configs.items())[:2])
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:
        table = rorag.study({"good": good, "bad": bad}, two, client=client, progress=False)
        with pytest.raises(rorag.InputError, match="walk 'bad', config"):
            rorag.study({"good": good, "bad": bad}, two, client=client, progress=False, errors="raise")
    threaded = rorag.study({"good": good, "bad": bad}, two, progress=False)
    pd.testing.assert_frame_equal(table, threaded)
    assert table[table["walk"] == "bad"]["error"].str.contains("thigh\\[500\\]").all()
    assert table[table["walk"] == "good"]["error"].isna().all()


def test_dask_batches_hold_one_walk_each_cover_every_run_and_come_costliest_first() -> None:
    from rorag._study import _batches

    jobs = [(w, c, m) for w in range(3) for c in range(5) for m in range(4)]
    rows = [4500, 10000, 10000]
    for tasks in (1, 2, 8, 16, 1000):
        batches = _batches(jobs, rows, tasks)
        assert sorted(j for b in batches for j in b) == jobs
        assert all(len({w for w, _, _ in b}) == 1 for b in batches)
        cost = [rows[b[0][0]] * len(b) for b in batches]
        assert cost == sorted(cost, reverse=True)
        # No batch much over its share (one run's cost at most).
        assert max(cost) <= max(max(rows), sum(rows) * 20 / tasks) + max(rows)
    assert len(_batches(jobs, rows, 1)) == 3  # one a walk at least
    # Asked for more tasks than runs: a batch is at most one costliest run's work.
    assert all(rows[b[0][0]] * len(b) <= max(rows) for b in _batches(jobs, rows, 1000))


def test_tables_config_paths_and_mode_subset(walks: Dict[str, Dict[str, np.ndarray]], tmp_path: Path,
                                             configs: Dict[str, rorag.Config]) -> None:
    name, w = next(iter(walks.items()))
    df = pd.DataFrame(w)
    df.attrs["name"] = "mine"
    cfg_path = tmp_path / "calibrated.toml"
    rorag.save_config(configs[name], cfg_path)
    table = rorag.study([df], [cfg_path], modes=["open-loop", "phase-lock"], progress=False)
    assert list(table["mode"]) == ["open-loop", "phase-lock"]
    assert set(table["walk"]) == {"mine"} and set(table["config"]) == {"calibrated"}
    assert table["phase_rms_pct"].isna().all()  # no heel strikes given for a table
    with pytest.raises(ValueError, match="unknown mode 'fast'.*phase-lock"):
        rorag.study([df], [cfg_path], modes=["fast"], progress=False)  # type: ignore[list-item]


def test_nothing_scored_is_nan_with_a_reason(walks: Dict[str, Dict[str, np.ndarray]],
                                              configs: Dict[str, rorag.Config]) -> None:
    name, w = next(iter(walks.items()))
    short = {k: v[:2000] for k, v in w.items()}  # 10 s
    table = rorag.study({"short": short}, {name: configs[name]}, modes=["paper"], from_s=100.0, progress=False)
    r = table.iloc[0]
    assert math.isnan(r["cycle_rmse_s"]) and r["cycle_count"] == 0
    assert r["cycle_reason"] == "from_s_after_end" and r["knee_reason"] == "from_s_after_end"
    assert math.isnan(r["knee_rmse_deg"]) and r["knee_lag_at_limit"] is pd.NA
    for reason in table.filter(like="_reason").iloc[0]:
        assert reason is None or reason in rorag.study.REASONS, reason  # type: ignore[attr-defined]


def test_configs_and_generator_state_pickle(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    assert pickle.loads(pickle.dumps(walk_config)) == walk_config
    n = len(walk["t_s"]) // 2
    whole = rorag.Generator(walk_config).process(walk)
    g = rorag.Generator(walk_config, "paper")
    g.mode = "phase-lock"
    g.process(walk["t_s"][:n], walk["thigh_deg"][:n], walk["knee_deg"][:n])
    copy = pickle.loads(pickle.dumps(g))
    assert copy.counters == g.counters and copy.mode == g.mode
    rest = copy.process(walk["t_s"][n:], walk["thigh_deg"][n:], walk["knee_deg"][n:])
    for col in rorag.COLUMNS:
        assert np.array_equal(rest[col], whole[col][n:], equal_nan=col not in ("phase_a", "phase_b")), col
    # Later changes to the caller's arrays do not reach the pickled state.
    t = walk["t_s"][:n].copy()
    g2 = rorag.Generator(walk_config)
    g2.process(t, walk["thigh_deg"][:n], walk["knee_deg"][:n])
    t[:] = 0.0
    c2 = pickle.loads(pickle.dumps(g2))
    assert c2.counters == g2.counters


def test_a_study_closes_the_loop_with_plant(walk_paths: List[Path], configs: Dict[str, rorag.Config]) -> None:
    CLOSED_LOOP_COLUMNS = rorag.study.CLOSED_LOOP_COLUMNS  # type: ignore[attr-defined]

    path = walk_paths[0]
    name, cfg = next(iter(configs.items()))
    table = rorag.study([path], {name: cfg}, modes=["phase-lock"], progress=False, plant="walk")
    assert list(table.columns) == ["walk", "config", "mode", *PARAMETER_COLUMNS, *METRIC_COLUMNS,
                                   *CLOSED_LOOP_COLUMNS, "input_warnings", "error"]
    row = table.iloc[0]
    # The same figures as rorag.simulate on the walk with its own events.
    events = rorag.read_events(path.with_name(path.stem + "_events.csv"))
    direct = rorag.simulate(rorag.read_walk(path), cfg, plant="walk", events=events)["metrics"]
    for key, value in direct.items():
        got = row["closed_loop_" + key]
        assert (math.isnan(got) and math.isnan(value)) or got == value, key
    assert row["closed_loop_strides"] > 10
    with pytest.raises(ValueError, match="plant"):
        rorag.study([path], {name: cfg}, modes=["phase-lock"], progress=False, plant="moon")


def test_modes_as_one_name_or_with_underscores(walk_paths: List[Path], configs: Dict[str, rorag.Config]) -> None:
    path = walk_paths[0]
    name, cfg = next(iter(configs.items()))
    one = rorag.study([path], {name: cfg}, modes="paper", progress=False)
    assert list(one["mode"]) == ["paper"]
    alias = rorag.study([path], {name: cfg}, modes=["previous_cycle"], progress=False)
    assert list(alias["mode"]) == ["previous-cycle"]
    with pytest.raises(ValueError, match="unknown mode 'p'"):
        rorag.study([path], {name: cfg}, modes=["p"], progress=False)


def test_one_bad_walk_fails_its_rows_alone(walks: Dict[str, Dict[str, np.ndarray]],
                                          configs: Dict[str, rorag.Config]) -> None:
    names = list(walks)[:2]
    good = {k: v[:6000] if getattr(v, "shape", None) else v for k, v in walks[names[0]].items()}
    bad = {k: np.array(v[:6000], copy=True) for k, v in walks[names[1]].items() if getattr(v, "shape", None)}
    bad["thigh_deg"][500] = np.nan
    name, cfg = next(iter(configs.items()))
    table = rorag.study({"good": good, "bad": bad}, {name: cfg}, modes=["phase-lock"], progress=False)
    assert table.columns[-1] == "error"
    by = table.set_index("walk")
    assert by.loc["good", "error"] is None and math.isfinite(by.loc["good", "cycle_rmse_s"])
    assert "InputError" in by.loc["bad", "error"] and "thigh[500]" in by.loc["bad", "error"]
    assert math.isnan(by.loc["bad", "cycle_rmse_s"])
    with pytest.raises(rorag.InputError, match="walk 'bad', config"):
        rorag.study({"good": good, "bad": bad}, {name: cfg}, modes=["phase-lock"], progress=False,
                    errors="raise")


def test_rorag_study_is_only_the_function() -> None:
    import importlib
    import sys

    assert callable(rorag.study) and "rorag.study" not in sys.modules
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("rorag.study")


def test_each_walk_with_its_own_calibration(walk_paths: List[Path]) -> None:
    # The longest walk (50 s) scores 35 strides after its first 15 s; a
    # 30 s walk would hold too few (too_short, tested apart).
    path = max(walk_paths, key=lambda p: len(rorag.read_walk(p)["t_s"]))
    table = rorag.study([path, *[p for p in walk_paths if p != path][:1]], "calibrate", modes="phase-lock",
                        progress=False)
    assert len(table) == 2 and (table["walk"] == table["config"]).all()
    # The same as calibrating on the first 15 s by hand and scoring the rest.
    w = rorag.read_walk(path)
    n = int(np.searchsorted(w["t_s"], w["t_s"][0] + 15.0))
    heel = rorag.read_events(path.with_name(path.stem + "_events.csv"))["heel_strike"]
    cfg = rorag.calibrate(w["t_s"][:n], w["thigh_deg"][:n], w["knee_deg"][:n],
                          heel_strikes_s=heel[heel < w["t_s"][0] + 15.0])
    by_hand = rorag.study([path], {path.stem: cfg}, modes="phase-lock", progress=False, from_s=15.0)
    row, hand = table.iloc[0], by_hand.iloc[0]
    assert row["cycle_reason"] is None and row["input_warnings"] is None
    for col in ("cycle_rmse_s", "knee_rmse_deg", "cycle_count"):
        assert row[col] == hand[col], col
