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
CARGO_TARGET_DIR="$CARGO_TARGET_DIR/footprint-m4f" benches/footprint-m4f/measure.sh > "$OUT/footprint-m4f.md"
cargo bench -q -p benches --bench estimator > "$OUT/divan.txt"
echo "results in $OUT"
