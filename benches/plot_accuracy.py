#!/usr/bin/env python3
"""PNG per walk from the traces `rorag evaluate --traces-dir DIR` writes
(one per walk and speed variant, and one per walk and scenario:
`<walk>_stop-and-go.csv`, ...; a scenario trace has no paper-shape column
values, NaN, which are not drawn).

Each figure: wearer vs reference thigh, wearer knee vs the calibrated
template and the paper's eq. 7 shape, for the default mode, over the
evaluated part (after the 15 s calibration window).

    python benches/plot_accuracy.py DIR OUT_DIR
"""
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _plot import load, setup  # noqa: E402


# The scenario names of `rorag_cli::evaluate::scenarios::SCENARIOS`.
SCENARIOS = ("stop-and-go", "start-standing", "cadence-1-0.6-1.5", "swing-offset-drift")


def main(argv):
    started = setup(argv, __doc__, "plot_accuracy")
    if isinstance(started, int):
        return started
    plt, src, out = started
    # The closed-loop traces beside these are benches/plot_closed_loop.py's.
    traces = sorted(p for p in src.glob("*.csv") if "_closed-loop_" not in p.name)
    if not traces:
        print(f"plot_accuracy: no traces in {src}", file=sys.stderr)
        return 1
    for i, path in enumerate(traces, 1):
        d = load(path)
        # Scenarios: their first 40 s (the stands and restarts are there);
        # speed variants: 15-30 s, after the calibration window.
        scenario = any(path.stem.endswith(s) for s in SCENARIOS)
        lo, hi = (0.0, 40.0) if scenario else (15.0, 30.0)
        keep = [j for j, t in enumerate(d["t_s"]) if lo <= t < hi]
        t = [d["t_s"][j] for j in keep]
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
        ax1.plot(t, [d["thigh_deg"][j] for j in keep], label="wearer thigh", lw=1.2)
        ax1.plot(t, [d["thigh_ref_deg"][j] for j in keep], label="thigh reference", lw=1.2)
        ax1.set_ylabel("thigh (deg)")
        ax1.legend(loc="upper right")
        knee = [d["knee_deg"][j] for j in keep]
        if not all(math.isnan(k) for k in knee):
            ax2.plot(t, knee, label="wearer knee", lw=1.2)
        ax2.plot(t, [d["knee_ref_deg"][j] for j in keep], label="knee reference (template)", lw=1.2)
        paper = [d["knee_ref_paper_deg"][j] for j in keep]
        if not all(math.isnan(k) for k in paper):
            ax2.plot(t, paper, label="knee reference (paper eq. 7)", lw=0.8, ls="--")
        ax2.set_ylabel("knee (deg)")
        ax2.set_xlabel("time (s)")
        ax2.legend(loc="upper right")
        fig.suptitle(f"{path.stem}: default mode (phase-lock), {lo:.0f}-{hi:.0f} s")
        fig.tight_layout()
        png = out / f"{path.stem}.png"
        fig.savefig(png, dpi=90)
        plt.close(fig)
        print(f"[{i}/{len(traces)}] {png}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
