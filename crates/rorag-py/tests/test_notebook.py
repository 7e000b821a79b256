"""The example notebook runs top to bottom (nbclient) and is stored without
outputs."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import List

import pytest

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "study.ipynb"


def test_notebook_is_stored_without_outputs() -> None:
    nb = json.loads(NOTEBOOK.read_text())
    for cell in nb["cells"]:
        if cell["cell_type"] == "code":
            assert cell["outputs"] == [] and cell["execution_count"] is None


def test_notebook_executes(walk_paths: List[Path], tmp_path: Path) -> None:
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    pytest.importorskip("matplotlib")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    os.environ.setdefault("RORAG_DATA_DIR", str(walk_paths[0].parent))
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(NOTEBOOK.parent)}})
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert any("image/png" in o.get("data", {}) for o in outputs)  # the plots rendered
    text = "".join(str(o.get("data", {}).get("text/plain", "")) + str(o.get("text", "")) for o in outputs)
    assert "phase-lock" in text and "cycle_rmse_s" in text
    assert sorted(p.name for p in NOTEBOOK.parent.iterdir()) == ["study.ipynb"]  # wrote nothing


def test_notebook_code_type_checks_strictly(tmp_path: Path) -> None:
    """The notebook's code passes ``mypy --strict`` against the package's
    types (pandas through pandas-stubs, matplotlib's own): a mistyped mode
    or a wrong column type is caught before a study runs."""
    import subprocess
    import sys

    try:
        import mypy  # noqa: F401
    except ImportError:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("mypy is not installed (pip install rorag[test])")
        pytest.skip("mypy not installed")
    nb = json.loads(NOTEBOOK.read_text())
    code = "\n\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")
    script = tmp_path / "study_notebook.py"
    script.write_text(code + "\n")
    crate = NOTEBOOK.parents[1]
    res = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--config-file", str(crate / "pyproject.toml"),
                          str(script)], capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 0, res.stdout + res.stderr
