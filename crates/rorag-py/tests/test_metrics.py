"""MODEL.md §8 metrics agree with cases computed by hand."""

from __future__ import annotations

import math
from typing import Dict

import numpy as np
import pytest

import rorag
from rorag import metrics


def test_cycle_events_of_a_square_walk() -> None:
    # 10 samples per 1 s cycle: five at +10 deg, five at -10 deg. The 5th and
    # 95th percentiles are -10 and +10, so the level is 0 and the re-arm level
    # 3; each fall from +10 (t = k + 0.4) to -10 (t = k + 0.5) crosses 0 half-way.
    t = np.arange(40) * 0.1
    x = np.tile([10.0] * 5 + [-10.0] * 5, 4)
    assert metrics.cycle_events(t, x) == pytest.approx([0.45, 1.45, 2.45, 3.45], abs=1e-12)


def test_cycle_events_need_rearming() -> None:
    # A dip that does not rise 15 % of the range above the level again gives one event.
    t = np.arange(12) * 0.1
    x = np.array([10, 10, -10, -10, 1, -10, -10, 10, 10, -10, -10, -10], dtype=float)
    # falls at 0.1->0.2 (event 0.15), 0.4->0.5 (not re-armed: 1 < 3), 0.8->0.9 (event 0.85)
    assert metrics.cycle_events(t, x) == pytest.approx([0.15, 0.85], abs=1e-12)


def test_cycle_metrics_hand_case() -> None:
    w = [0.0, 1.0, 2.0, 3.1, 4.0, 5.0]
    r = [0.05, 1.02, 2.0, 3.0, 4.1, 5.05]
    m = metrics.cycle_metrics_from_events(w, r, warmup=1, min_cycles=1)
    # cycle i (from w[i], length w[i+1]-w[i]) vs the reference cycle starting
    # at the nearest reference event:
    #   i=1: (2.00-1.02) - 1.0 = -0.02   baseline (1.0-0.0) - 1.0 =  0.0
    #   i=2: (3.00-2.00) - 1.1 = -0.10   baseline (2.0-1.0) - 1.1 = -0.1
    #   i=3: (4.10-3.00) - 0.9 = +0.20   baseline (3.1-2.0) - 0.9 = +0.2
    #   i=4: (5.05-4.10) - 1.0 = -0.05   baseline (4.0-3.1) - 1.0 = -0.1
    assert m["errors_s"] == pytest.approx([-0.02, -0.1, 0.2, -0.05], abs=1e-12)
    ref = m["reference"]
    assert ref["count"] == 4
    assert ref["rmse"] == pytest.approx(math.sqrt((0.02**2 + 0.1**2 + 0.2**2 + 0.05**2) / 4), abs=1e-12)  # 0.115
    assert ref["max_abs"] == pytest.approx(0.2, abs=1e-12)
    assert ref["cumulative"] == pytest.approx(0.03, abs=1e-12)
    base = m["baseline"]
    assert base["rmse"] == pytest.approx(math.sqrt((0.0 + 0.01 + 0.04 + 0.01) / 4), abs=1e-12)
    assert base["max_abs"] == pytest.approx(0.2, abs=1e-12)
    assert base["cumulative"] == pytest.approx(0.0, abs=1e-12)
    assert m["wearer_cycles"] == 4 and m["lost_cycles"] == 0
    assert m["cycle_start_s"] == pytest.approx([1.0, 2.0, 3.1, 4.0])


def test_cycle_metrics_lost_cycle_and_warmup() -> None:
    # No reference event within half a cycle of w[2] = 2 (nearest are 1 and 3,
    # both 1 s away; the tie goes to the earlier one): that cycle is lost.
    m = metrics.cycle_metrics_from_events([0, 1, 2, 3, 4], [0, 1, 3, 4], warmup=1, min_cycles=1)
    assert m["wearer_cycles"] == 3 and m["lost_cycles"] == 1
    assert m["errors_s"] == pytest.approx([1.0, 0.0])  # i=1: (3-1)-1; i=3: (4-3)-1
    assert m["reference"]["rmse"] == pytest.approx(math.sqrt(0.5))
    # Default warm-up (MODEL.md: 3 cycles): of 9 cycles between 10 events, 6 count
    # (cycles 3..8; the last event only closes a cycle).
    ev = np.arange(10.0)
    m = metrics.cycle_metrics_from_events(ev, ev + 0.1)
    assert metrics.WARMUP_CYCLES == 3
    assert m["wearer_cycles"] == 6 and m["reference"]["count"] == 6
    assert m["reference"]["rmse"] == pytest.approx(0.0, abs=1e-12)


def test_cycle_metrics_on_signals_equals_events_route() -> None:
    t = np.arange(80) * 0.1
    wearer = np.tile([10.0] * 5 + [-10.0] * 5, 8)
    reference = np.roll(wearer, 1)  # one sample later: same cycle times
    m = metrics.cycle_metrics(t, wearer, reference, warmup=1)
    assert m["lost_cycles"] == 0 and m["reference"]["rmse"] == pytest.approx(0.0, abs=1e-12)
    m2 = metrics.cycle_metrics_from_events(metrics.cycle_events(t, wearer), metrics.cycle_events(t, reference), warmup=1)
    assert m["errors_s"].tolist() == m2["errors_s"].tolist()
    # from_s drops the cycles before it
    later = metrics.cycle_metrics(t, wearer, reference, from_s=4.0, warmup=1)
    assert later["wearer_cycles"] < m["wearer_cycles"]


def test_knee_metrics_hand_case() -> None:
    # Reference = knee delayed by 5 samples (0.05 s) plus 1 deg. With the
    # delay removed every error is +1 deg: RMSE = max = 1, relative =
    # 100 * 1 / 40 (knee range 0..40) = 2.5 %, lag +0.05 s (reference lags).
    n, dt = 500, 0.01
    t = np.arange(n) * dt
    knee = 20.0 + 20.0 * np.sin(2 * np.pi * t)
    ref = np.full(n, np.nan)
    ref[5:] = knee[:-5] + 1.0
    m = metrics.knee_metrics(t, knee, ref, max_lag_s=0.2)
    assert m is not None
    assert m["lag_s"] == pytest.approx(0.05, abs=1e-12)
    assert m["rmse_deg"] == pytest.approx(1.0, abs=1e-12)
    assert m["max_abs_deg"] == pytest.approx(1.0, abs=1e-12)
    assert m["max_relative_pct"] == pytest.approx(2.5, abs=1e-9)
    assert m["samples"] == n - 5
    # Leading reference (negative lag).
    lead = np.full(n, np.nan)
    lead[:-3] = knee[3:]
    m = metrics.knee_metrics(t, knee, lead, max_lag_s=0.2)
    assert m is not None and m["lag_s"] == pytest.approx(-0.03, abs=1e-12) and m["rmse_deg"] == pytest.approx(0.0, abs=1e-12)
    # Too few pairs -> None.
    assert metrics.knee_metrics(t[:5], knee[:5], knee[:5]) is None


def test_evaluate_on_a_real_walk(walk: Dict[str, np.ndarray], walk_config: rorag.Config) -> None:
    out = rorag.Generator(walk_config).process(walk["t_s"], walk["thigh_deg"], walk["knee_deg"])
    e = metrics.evaluate(walk["t_s"], walk["thigh_deg"], walk["knee_deg"], out)
    assert e["cycle"]["wearer_cycles"] > 20
    # The documented targets of the default mode at constant speed
    # (BENCHMARKS.md): cycle RMSE at most 0.7 of the previous-cycle
    # baseline's, knee RMSE at most 3 deg with the lag within 40 ms.
    ref, base = e["cycle"]["reference"]["rmse"], e["cycle"]["baseline"]["rmse"]
    assert 0 <= ref <= 0.7 * base, (ref, base)
    assert e["cycle"]["lost_cycles"] == 0
    assert e["knee"] is not None and 0 < e["knee"]["rmse_deg"] <= 3.0, e["knee"]
    assert abs(e["knee"]["lag_s"]) <= 0.04, e["knee"]
    # The same numbers as calling the parts.
    c = metrics.cycle_metrics(walk["t_s"], walk["thigh_deg"], out["thigh_ref_deg"])
    assert c["reference"] == e["cycle"]["reference"]
    assert metrics.evaluate(walk["t_s"], walk["thigh_deg"], None, out)["knee"] is None
