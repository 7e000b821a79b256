"""The IMU estimator from Python (docs/IMU.md): a synthetic log of a walk
(the generator of ``rorag synth-imu``) calibrated and turned back into the
thigh angle; bad input flagged, never a NaN; the config file round-trips;
refusals as the package's errors."""

from __future__ import annotations

from pathlib import Path
from typing import Dict

import numpy as np
import pytest

import rorag


def _walk(seconds: float = 40.0) -> Dict[str, np.ndarray]:
    t = np.arange(0.0, seconds, 0.005)
    p = 2 * np.pi * t / 1.1
    return {"t_s": t, "thigh_deg": 8.0 + 20.0 * np.sin(p) + 4.0 * np.sin(2 * p)}


@pytest.fixture(scope="module")
def log() -> Dict[str, np.ndarray]:
    w = _walk()
    return rorag.synth_imu(w["t_s"], w["thigh_deg"], seed=5, mounting_deg=(120.0, -30.0, 60.0))


def test_calibrate_then_estimate_recovers_the_angle(log: Dict[str, np.ndarray]) -> None:
    cfg, report = rorag.calibrate_imu(log["t_s"], log["acc"], log["gyro"])
    assert report["walking_samples"] > 1000
    out = rorag.imu_to_thigh(log["t_s"], log["acc"], log["gyro"], config=cfg)
    walk = slice(log["walk_from"], None)
    err = out["thigh_deg"][walk] - log["thigh_deg"][walk]
    rms = float(np.sqrt(np.mean(err**2)))
    assert rms <= 1.0, rms
    assert out["flags"].dtype == np.uint16
    assert (out["flags"][walk] & rorag.IMU_FLAG_BITS["INVALID"] == 0).all()
    assert out["counters"]["samples"] == len(log["t_s"])


def test_a_table_of_the_log_columns_is_accepted(log: Dict[str, np.ndarray]) -> None:
    table = {"t_s": log["t_s"]}
    for i, axis in enumerate("xyz"):
        table[f"acc_{axis}_m_s2"] = log["acc"][:, i]
        table[f"gyro_{axis}_rad_s"] = log["gyro"][:, i]
    cfg, _ = rorag.calibrate_imu(table)
    a = rorag.imu_to_thigh(table, config=cfg)["thigh_deg"]
    b = rorag.imu_to_thigh(log["t_s"], log["acc"], log["gyro"], config=cfg)["thigh_deg"]
    assert np.array_equal(a, b)


def test_bad_rows_are_flagged_and_the_angle_stays_finite(log: Dict[str, np.ndarray]) -> None:
    cfg, _ = rorag.calibrate_imu(log["t_s"], log["acc"], log["gyro"])
    acc, gyro, t = log["acc"].copy(), log["gyro"].copy(), log["t_s"].copy()
    acc[3000, 1] = np.nan
    gyro[3001, 0] = np.inf
    acc[3002, 2] = 1e6  # beyond full scale
    t[3003] = t[3002]  # a repeated time
    out = rorag.imu_to_thigh(t, acc, gyro, config=cfg)
    assert np.isfinite(out["thigh_deg"]).all()
    bits = rorag.IMU_FLAG_BITS
    assert out["flags"][3000] & bits["NON_FINITE"] and out["flags"][3000] & bits["ACC_UNUSED"]
    assert out["flags"][3001] & bits["GYRO_HELD"]
    assert out["flags"][3002] & bits["ACC_SATURATED"]
    assert out["flags"][3003] & bits["TIME_REFUSED"]
    assert out["thigh_deg"][3003] == out["thigh_deg"][3002]
    assert out["counters"]["non_finite"] == 2 and out["counters"]["time_refused"] == 1


def test_the_config_file_round_trips(log: Dict[str, np.ndarray], tmp_path: Path) -> None:
    cfg, _ = rorag.calibrate_imu(log["t_s"], log["acc"], log["gyro"])
    path = tmp_path / "imu.toml"
    rorag.save_imu_config(cfg, path)
    assert rorag.load_imu_config(path) == cfg
    out = rorag.imu_to_thigh(log["t_s"], log["acc"], log["gyro"], config=path)
    assert np.isfinite(out["thigh_deg"]).all()


def test_refusals_are_the_package_errors(log: Dict[str, np.ndarray], tmp_path: Path) -> None:
    with pytest.raises(rorag.InputError):
        rorag.imu_to_thigh(log["t_s"], log["acc"][:-1], log["gyro"], config={})
    cfg, _ = rorag.calibrate_imu(log["t_s"], log["acc"], log["gyro"])
    bad = {**cfg, "estimator": {**cfg["estimator"], "max_gap_s": 0.5}}
    with pytest.raises(rorag.ConfigError) as e:
        rorag.imu_to_thigh(log["t_s"], log["acc"], log["gyro"], config=bad)
    assert e.value.field == "estimator.max_gap_s"
    still = slice(0, 800)  # standing only: no walking to calibrate on
    with pytest.raises(rorag.CalibrationError):
        rorag.calibrate_imu(log["t_s"][still], log["acc"][still], log["gyro"][still])
    path = tmp_path / "bad.toml"
    path.write_text("[mounting]\nthigh_x_in_sensor = [1.0, 0.0, 0.0]\nnot_a_key = 1\n")
    with pytest.raises(rorag.ConfigError) as e2:
        rorag.load_imu_config(path)
    assert "bad.toml:" in str(e2.value)
