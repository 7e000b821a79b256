"""The package metadata keeps its promises: ``[all]`` installs every
extra a user runs the package with."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


def _requirement_name(req: str) -> str:
    return re.split(r"[<>=!~\[ ;]", req, maxsplit=1)[0].lower()


def test_all_extra_is_every_user_extra() -> None:
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    extras = tomllib.loads(PYPROJECT.read_text())["project"]["optional-dependencies"]
    everything = {_requirement_name(r) for name, reqs in extras.items() if name not in ("all", "test", "bench")
                  for r in reqs}
    assert everything <= {_requirement_name(r) for r in extras["all"]}
