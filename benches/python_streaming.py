#!/usr/bin/env python3
"""Streaming, recording and study speed of the ``rorag`` Python package.
Not a test (timing goals live in benches): it prints one markdown table for
BENCHMARKS.md's Python section.

    pip install ./crates/rorag-py[test]         # a release build (the default of pip)
    python benches/python_streaming.py [--walk WALK.csv] [--mcap DEMO.mcap | --rorag target/release/rorag]
                                       [--repeats 3] [--no-study] [--no-dask]

Measured, each the best of ``--repeats`` runs (the machine is shared: the
best run is the one least disturbed; the load average is printed):

* ``process`` fed one sample per call, as Python floats (the streaming
  path: a row of Python scalars back) and as one-row float64 arrays;
* ``step`` fed Python floats;
* ``process`` on chunks of 100 samples and on the whole walk at once (the
  batch figure, which must not get slower);
* ``read_mcap`` of a ``rorag demo --duration-s 24`` recording (made with
  ``--rorag`` when ``--mcap`` is not given; skipped without either);
* a 60-run ``study`` (3 walks x 5 configs x 4 modes) on 1 and 2 threads,
  and on a Dask ``LocalCluster`` of 1 and 2 single-threaded worker
  processes, timed after the cluster started.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any, Callable, Dict, List

import numpy as np

import rorag

REPO = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("RORAG_DATA_DIR", REPO.parent / "shared" / "data"))


def best(fn: Callable[[], Any], repeats: int) -> float:
    """The shortest wall time of ``repeats`` calls, seconds."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def streaming(walk: Dict[str, np.ndarray], cfg: rorag.Config, repeats: int) -> List[List[str]]:
    t, th, kn = walk["t_s"], walk["thigh_deg"], walk["knee_deg"]
    n = len(t)
    tl, thl, knl = t.tolist(), th.tolist(), kn.tolist()
    rows = []

    def process_floats() -> None:
        p = rorag.Generator(cfg).process
        for i in range(n):
            p(tl[i], thl[i], knl[i])

    def process_rows() -> None:
        p = rorag.Generator(cfg).process
        for i in range(n):
            p(t[i:i + 1], th[i:i + 1], kn[i:i + 1])

    def step_floats() -> None:
        s = rorag.Generator(cfg).step
        for i in range(n):
            s(tl[i], thl[i], knl[i])

    def chunks() -> None:
        p = rorag.Generator(cfg).process
        for a in range(0, n, 100):
            p(t[a:a + 100], th[a:a + 100], kn[a:a + 100])

    # The batch over 20 repetitions of the walk (200 000 samples).
    reps = 20
    span = float(t[-1] - t[0]) + float(np.median(np.diff(t)))
    big_t = np.concatenate([t + k * span for k in range(reps)])
    big_th, big_kn = np.tile(th, reps), np.tile(kn, reps)

    def batch() -> None:
        rorag.Generator(cfg).process(big_t, big_th, big_kn)

    for name, fn, samples, target in (
        ("`process`, one sample a call (Python floats)", process_floats, n, ">= 500 k/s"),
        ("`process`, one sample a call (1-row float64 arrays)", process_rows, n, "-"),
        ("`step` (Python floats)", step_floats, n, ">= 1 M/s"),
        ("`process`, 100-sample chunks", chunks, n, "-"),
        ("`process`, one batch of 200 000 samples", batch, len(big_t), "no slower than before"),
    ):
        s = best(fn, repeats)
        rows.append([name, f"{samples / s / 1e3:,.0f} k samples/s", f"{1e6 * s / samples:.2f} us", target])
    return rows


def make_demo_recording(rorag_bin: str, out: Path) -> None:
    subprocess.run([rorag_bin, "demo", "--output", str(out), "--duration-s", "24"], check=True,
                   capture_output=True, text=True, timeout=300)


def recording(mcap: Path, repeats: int) -> List[List[str]]:
    info = rorag.recording.read_mcap_info(mcap)  # type: ignore[attr-defined]
    counts = sum(info["message_counts"].values())
    s = best(lambda: rorag.read_mcap(mcap), repeats)
    return [[f"`read_mcap`, `rorag demo --duration-s 24` ({mcap.stat().st_size / 1e6:.1f} MB, {counts:,} messages)",
             f"{s:.2f} s", "-", "<= 0.3 s"]]


def study_jobs(walk_paths: List[Path]) -> Dict[str, Any]:
    walks = walk_paths[:3]
    configs: Dict[str, rorag.Config] = {}
    for p in walks:
        w = rorag.read_walk(p)
        configs[p.stem] = rorag.calibrate(w)
    for p in walks[:2]:
        w = rorag.read_walk(p)
        half = w["t_s"] < w["t_s"][0] + 0.5 * (w["t_s"][-1] - w["t_s"][0])
        configs[p.stem + "_half"] = rorag.calibrate(w["t_s"][half], w["thigh_deg"][half], w["knee_deg"][half])
    return {"walks": walks, "configs": configs}


def gil_free_share(job: Dict[str, Any]) -> float:
    """The share of a study's run time spent inside the native module's
    calls, which release the GIL (``py.detach``): a profile of every run
    on this thread. What the rest costs, Python holding the GIL, is what
    threads cannot overlap (Amdahl's bound: ``1 / (1 - s + s / n)``)."""
    import cProfile
    import pstats

    from rorag import _study

    walks = [_study._load_walk(p) for p in job["walks"]]
    options = {"from_s": 0.0, "warmup": 3, "max_lag_s": 0.3, "on_invalid": "raise", "plant": None,
               "load_cell": True, "errors": "row"}
    prof = cProfile.Profile()
    prof.enable()
    for w in walks:
        for c in job["configs"].values():
            for m in rorag.MODES:
                _study.run_one(w, c, m, options)
    prof.disable()
    st = pstats.Stats(prof)
    native = sum(v[2] for k, v in st.stats.items()  # type: ignore[attr-defined]
                 if k[0] == "~" and "rorag._rorag" in k[2])
    return float(native / st.total_tt)  # type: ignore[attr-defined]


def scale(walk_paths: List[Path], repeats: int, dask: bool) -> List[List[str]]:
    job = study_jobs(walk_paths)
    runs = len(job["walks"]) * len(job["configs"]) * len(rorag.MODES)
    rows = []
    times: Dict[str, float] = {}
    cpu: Dict[int, float] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for threads in (1, 2):
            c0 = os.times()
            times[f"threads{threads}"] = best(lambda: rorag.study(job["walks"], job["configs"], progress=False,
                                                                  max_workers=threads), repeats)
            c1 = os.times()
            cpu[threads] = (c1.user - c0.user + c1.system - c0.system) / repeats
        if dask:
            import distributed

            for workers in (1, 2):
                with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                              dashboard_address=None, silence_logs=40) as cluster, \
                        distributed.Client(cluster) as client:
                    rorag.study(job["walks"], job["configs"], client=client, progress=False)  # warm the workers
                    times[f"dask{workers}"] = best(lambda: rorag.study(job["walks"], job["configs"], client=client,
                                                                       progress=False), repeats)
    share = gil_free_share(job)
    rows.append([f"`study` runs: share of the time in native calls with the GIL released", f"{100 * share:.0f} %",
                 f"Amdahl bound for 2: {1 / (1 - share + share / 2):.2f}x", "-"])
    rows.append([f"`study`, {runs} runs, 1 thread", f"{times['threads1']:.2f} s", "1.00x", "-"])
    rows.append([f"`study`, {runs} runs, 2 threads", f"{times['threads2']:.2f} s",
                 f"{times['threads1'] / times['threads2']:.2f}x", ">= 1.8x"])
    rows.append(["`study`: CPU seconds a study, 1 / 2 threads (what this process got of the machine)",
                 f"{cpu[1]:.2f} / {cpu[2]:.2f} s", f"CPU/wall {cpu[1] / times['threads1']:.2f} / "
                 f"{cpu[2] / times['threads2']:.2f}", "-"])
    if dask:
        rows.append([f"`study`, {runs} runs, Dask 1 worker", f"{times['dask1']:.2f} s", "1.00x", "-"])
        rows.append([f"`study`, {runs} runs, Dask 2 workers", f"{times['dask2']:.2f} s",
                     f"{times['dask1'] / times['dask2']:.2f}x", ">= 1.6x"])
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--walk", type=Path, default=DATA / "nonan_gaitprint_middle_right.csv")
    ap.add_argument("--mcap", type=Path, help="a `rorag demo --duration-s 24` recording")
    ap.add_argument("--rorag", help="the rorag binary, to make the recording when --mcap is not given")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-study", action="store_true")
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()
    walk = rorag.read_walk(args.walk)
    cfg = rorag.calibrate(walk)
    load = os.getloadavg()
    print(f"rorag {rorag.__version__}, Python {sys.version.split()[0]}, {os.cpu_count()} CPUs, "
          f"load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} (1 / 5 / 15 min)\n")
    rows = streaming(walk, cfg, args.repeats)
    with tempfile.TemporaryDirectory() as tmp:
        mcap = args.mcap
        if mcap is None and args.rorag:
            mcap = Path(tmp) / "demo.mcap"
            make_demo_recording(args.rorag, mcap)
        if mcap is not None:
            rows += recording(mcap, args.repeats)
    if not args.no_study:
        rows += scale(sorted(DATA.glob("*_right.csv")), args.repeats, not args.no_dask)
    print("| what | rate / time | per sample / speed-up | target |")
    print("|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    load = os.getloadavg()
    print(f"\nload average after: {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
