"""What the plot scripts of `benches/` share: reading a trace CSV, and the
argument check and the headless matplotlib every one of them needs."""
import csv
import sys
from pathlib import Path


def load(path):
    """A trace CSV as a dict of float columns."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) for r in rows] for k in rows[0]}


def setup(argv, doc, name):
    """`(pyplot, source dir, output dir)` for `SCRIPT DIR OUT_DIR`, the
    output directory created; or the exit status (2: usage, printing
    `doc`; 1: no matplotlib)."""
    if len(argv) != 3:
        print(doc, file=sys.stderr)
        return 2
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print(f"{name}: matplotlib is required (pip install matplotlib)", file=sys.stderr)
        return 1
    src, out = Path(argv[1]), Path(argv[2])
    out.mkdir(parents=True, exist_ok=True)
    return plt, src, out
