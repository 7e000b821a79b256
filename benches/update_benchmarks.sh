#!/usr/bin/env bash
# Regenerates BENCHMARKS.md (and the accuracy PNGs in docs/accuracy/) from
# this machine: one command for every number the README quotes.
#   accuracy, scenarios, closed_loop -> rorag evaluate --plant (MODEL.md §8
#                on the real walks: speed variants, the real-life scenarios
#                and the simulated knee in closed loop; traces of all three
#                for the PNGs in docs/accuracy/ and docs/closed_loop/)
#   core_step -> cargo bench --bench core_step
#   step_instructions -> cargo bench --bench step_instructions (valgrind;
#                the Python figures with RORAG_PYTHON or target/py-venv)
#   latency   -> cargo bench --bench loop_latency (when present)
# Set RORAG_MACHINE to name the machine in the sections (e.g. "polyglot VM").
# Needs RORAG_DATA_DIR (default ../shared/data), valgrind and, for the PNGs, matplotlib
# (the venv of crates/rorag-py/ci.sh if present, else $PYTHON or python3).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
export RORAG_DATA_DIR="${RORAG_DATA_DIR:-$root/../shared/data}"
traces="$root/target/accuracy-traces"
echo "== accuracy and scenarios (rorag evaluate)" >&2
cargo run --release --locked -q -p rorag-cli -- evaluate --plant --output BENCHMARKS.md --traces-dir "$traces" > /dev/null
py="${PYTHON:-python3}"; [ -x target/py-venv/bin/python ] && py=target/py-venv/bin/python
"$py" benches/plot_accuracy.py "$traces" docs/accuracy || echo "update_benchmarks: PNGs skipped" >&2
"$py" benches/plot_closed_loop.py "$traces" docs/closed_loop || echo "update_benchmarks: closed-loop PNGs skipped" >&2
echo "== core step (cargo bench --bench core_step)" >&2
RORAG_BENCHMARKS_MD="$root/BENCHMARKS.md" cargo bench --locked --bench core_step
echo "== step instructions (cargo bench --bench step_instructions, callgrind)" >&2
RORAG_BENCHMARKS_MD="$root/BENCHMARKS.md" cargo bench --locked --bench step_instructions
if [ -f benches/loop_latency.rs ]; then
    echo "== loop latency (cargo bench --bench loop_latency)" >&2
    RORAG_BENCHMARKS_MD="$root/BENCHMARKS.md" cargo bench --locked --bench loop_latency
fi
echo "BENCHMARKS.md updated" >&2
