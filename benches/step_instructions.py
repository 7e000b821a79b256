#!/usr/bin/env python3
"""One measured run of the Python ``rorag.Generator`` for
``cargo bench --bench step_instructions``, which runs it under callgrind
twice with two sample counts and reports the difference per sample (the
interpreter's start, numpy's import and the warm-up cancel out).

    python benches/step_instructions.py CONFIG WALK RATE_HZ MODE METHOD N

The walk is resampled to RATE_HZ (``rorag.warp``), its first 10 s go through
``Generator.process`` as warm-up, then the next N samples through METHOD:
``process`` (one call on arrays of N samples) or ``step`` (N calls, one
sample each). Exits 1 if any measured sample was not accepted.
"""

from __future__ import annotations

import sys

import rorag

WARMUP_S = 10.0


def main() -> int:
    config_path, walk_path, rate, mode, method, n = sys.argv[1:7]
    rate_hz, count = float(rate), int(n)
    walk = rorag.read_walk(walk_path)
    w = rorag.warp(walk["t_s"], walk["thigh_deg"], walk["knee_deg"], rate_hz=rate_hz)
    t, thigh, knee = w["t_s"], w["thigh_deg"], w["knee_deg"]
    g = rorag.Generator(rorag.load_config(config_path), mode)
    warm = int(WARMUP_S * rate_hz)
    if warm + count > len(t):
        print(f"step_instructions.py: walk has {len(t)} samples, needs {warm + count}", file=sys.stderr)
        return 1
    g.process(t[:warm], thigh[:warm], knee[:warm])
    end = warm + count
    if method == "process":
        out = g.process(t[warm:end], thigh[warm:end], knee[warm:end])
        rejected = int((out["status"] & rorag.STATUS_BITS["REJECTED"] != 0).sum())
    elif method == "step":
        rejected = 0
        bit = rorag.STATUS_BITS["REJECTED"]
        for i in range(warm, end):
            row = g.step(float(t[i]), float(thigh[i]), float(knee[i]))
            rejected += (row["status"] & bit) != 0
    else:
        print(f"step_instructions.py: unknown method {method}", file=sys.stderr)
        return 2
    if rejected:
        print(f"step_instructions.py: {rejected} of {count} samples rejected", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
