#!/usr/bin/env python3
"""PNG per walk from the closed-loop traces `rorag evaluate --plant
--traces-dir DIR` writes (`<walk>_closed-loop_<plant>_<run>.csv`, the
default law with a load cell), in the manner of the paper's Figure 15: the
wearer's knee, the knee reference and the simulated knee the damper current
moved, on the bench (fixed hip) and walking, over a few strides of each of
1x, 0.6x and 1.5x of the walk's cadence and the stop-and-go scenario. While
standing the reference holds the measured knee, the plant's: the bench
run's is drawn.

    python benches/plot_closed_loop.py DIR OUT_DIR
"""
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _plot import load, setup  # noqa: E402

# Rows of each figure: (run, a title, the window's start in strides after
# the calibration window's end, its length in strides).
RUNS = (
    ("1.0x", "constant cadence", 0.0, 4.0),
    ("0.6x", "0.6x cadence", 0.0, 3.0),
    ("1.5x", "1.5x cadence", 0.0, 5.0),
    ("stop-and-go", "stop and go (a 4 s stand)", None, None),
)
PLANTS = (("bench", "knee_plant, bench", "tab:green"), ("walk", "knee_plant, walk", "tab:red"))
CALIBRATION_S = 15.0


def stride_s(trace):
    """The median interval between the heel strikes of a trace (the load
    fraction rising through a half)."""
    t, f = trace["t_s"], trace["load_fraction"]
    hs = [t[k] for k in range(1, len(t)) if f[k] >= 0.5 > f[k - 1]]
    gaps = sorted(b - a for a, b in zip(hs, hs[1:]))
    return gaps[len(gaps) // 2] if gaps else 1.0


def window(trace, run, start, strides):
    if start is None:
        # The stand and a little around it: the first stretch of standing
        # (gait state 0) after the calibration window.
        t, g = trace["t_s"], trace["gait_state"]
        stand = [t[k] for k in range(len(t)) if t[k] > CALIBRATION_S and g[k] == 0.0]
        if not stand:
            return CALIBRATION_S, CALIBRATION_S + 6.0
        return stand[0] - 3.0, stand[0] + 7.5
    cadence = float(run.rstrip("x"))
    t0 = CALIBRATION_S / cadence + 2.0
    return t0, t0 + strides * stride_s(trace)


def main(argv):
    started = setup(argv, __doc__, "plot_closed_loop")
    if isinstance(started, int):
        return started
    plt, src, out = started
    walks = sorted({p.name.split("_closed-loop_")[0] for p in src.glob("*_closed-loop_*.csv")})
    if not walks:
        print(f"plot_closed_loop: no closed-loop traces in {src}", file=sys.stderr)
        return 1
    for walk in walks:
        fig, axes = plt.subplots(len(RUNS), 1, figsize=(10, 2.6 * len(RUNS)), squeeze=False)
        for ax, (run, title, start, strides) in zip(axes[:, 0], RUNS):
            traces = {}
            for plant, _, _ in PLANTS:
                p = src / f"{walk}_closed-loop_{plant}_{run}.csv"
                if p.exists():
                    traces[plant] = load(p)
            if not traces:
                ax.set_visible(False)
                continue
            first = next(iter(traces.values()))
            a, b = window(first, run, start, strides)
            sel = [k for k, t in enumerate(first["t_s"]) if a <= t <= b]
            t = [first["t_s"][k] for k in sel]
            ax.plot(t, [first["wearer_knee_deg"][k] for k in sel], color="0.5", lw=2.5, label="wearer's knee")
            ax.plot(t, [first["knee_ref_deg"][k] for k in sel], color="tab:blue", lw=1.2,
                    label="knee_ref (bench run)")
            for plant, label, color in PLANTS:
                tr = traces.get(plant)
                if tr is None:
                    continue
                ks = [k for k, x in enumerate(tr["t_s"]) if a <= x <= b]
                ax.plot([tr["t_s"][k] for k in ks], [tr["knee_plant_deg"][k] for k in ks],
                        color=color, lw=1.2, label=label)
            ax.set_title(f"{walk}: {title}", fontsize=9)
            ax.set_ylabel("knee, deg")
            ax.grid(True, alpha=0.3)
            if not math.isnan(sum(t)):
                ax.set_xlim(a, b)
        axes[-1, 0].set_xlabel("time, s")
        axes[0, 0].legend(loc="upper right", fontsize=8, ncol=4)
        fig.tight_layout()
        path = out / f"{walk}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
