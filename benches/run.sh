#!/usr/bin/env bash
# Every benchmark of BENCHMARKS.md, once, full size; results in $OUT.
# Run on an otherwise idle machine: bash benches/run.sh
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}"
OUT="${OUT:-$CARGO_TARGET_DIR/bench-results}"
mkdir -p "$OUT"
{ nproc; grep -m1 "model name" /proc/cpuinfo; rustc --version; valgrind --version; git rev-parse HEAD 2>/dev/null || cat .source-commit 2>/dev/null || true; } > "$OUT/machine.txt"
cargo build -q --release -p benches --bin fxbench
B="$CARGO_TARGET_DIR/release/fxbench"
"$B" sizes > "$OUT/sizes.md"
"$B" callgrind > "$OUT/callgrind.md"
"$B" scaling > "$OUT/scaling.md"
"$B" throughput > "$OUT/throughput.md"
CARGO_TARGET_DIR="$CARGO_TARGET_DIR/firmware" benches/footprint-m4f/measure.sh > "$OUT/footprint-m4f.md"
# Table 8 (2000 seeds) beside the paper's loop in NumPy, vectorised over
# seeds, in one sitting; numpy in a virtual environment of its own.
cargo build -q --release -p flexid-cli
venv="$CARGO_TARGET_DIR/numpy-venv"
[ -x "$venv/bin/python" ] || { python3 -m venv "$venv" && "$venv/bin/pip" install -q "numpy>=1.21"; }
"$venv/bin/python" benches/numpy_table8.py --seeds 2000 --flexid "$CARGO_TARGET_DIR/release/flexid" > "$OUT/numpy-table8.md"
cargo bench -q -p benches --bench estimator > "$OUT/divan.txt"
echo "results in $OUT"
