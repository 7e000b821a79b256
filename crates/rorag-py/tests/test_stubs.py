"""The ``.pyi`` stubs match the native module (mypy stubtest) and the package
type-checks strictly (mypy --strict, configured in pyproject.toml)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

CRATE = Path(__file__).resolve().parents[1]


def _mypy_available() -> bool:
    try:
        import mypy  # noqa: F401
    except ImportError:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("mypy is not installed (pip install rorag[test])")
        return False
    return True


def test_stubtest_native_module() -> None:
    if not _mypy_available():
        pytest.skip("mypy not installed")
    res = subprocess.run([sys.executable, "-m", "mypy.stubtest", "rorag._rorag"],
                         capture_output=True, text=True, cwd=CRATE / "tests")
    assert res.returncode == 0, res.stdout + res.stderr


def test_package_type_checks() -> None:
    if not _mypy_available():
        pytest.skip("mypy not installed")
    res = subprocess.run([sys.executable, "-m", "mypy", "--config-file", str(CRATE / "pyproject.toml"),
                          str(CRATE / "python" / "rorag")], capture_output=True, text=True, cwd=CRATE)
    assert res.returncode == 0, res.stdout + res.stderr


def test_public_api_is_exported() -> None:
    import rorag

    for name in ("load_config", "Config", "calibrate", "Generator", "metrics", "read_mcap", "plot_walk",
                 "ConfigError", "InputError", "CalibrationError"):
        assert hasattr(rorag, name), name
    for name in rorag.__all__:
        assert hasattr(rorag, name), name
