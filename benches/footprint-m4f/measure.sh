#!/usr/bin/env bash
# Flash and RAM of a Cortex-M4F image with one estimator (BENCHMARKS.md).
# Usage: benches/footprint-m4f/measure.sh   (needs: rustup target add thumbv7em-none-eabihf; llvm-size)
set -euo pipefail
cd "$(dirname "$0")"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/../../target/firmware}"
size_tool=$(command -v llvm-size || true)
if [ -z "$size_tool" ]; then
  size_tool=$(ls "$(rustc --print sysroot)"/lib/rustlib/*/bin/llvm-size 2>/dev/null | head -1 || true)
fi
[ -n "$size_tool" ] || { echo "llvm-size not found (apt-get install llvm, or rustup component add llvm-tools)"; exit 1; }
elf="$CARGO_TARGET_DIR/thumbv7em-none-eabihf/release/footprint-m4f"
features=(none estimator-f32 adaptive-f32 estimator-f64 eight-mass-f32)
[ "${1:-}" = "--quick" ] && features=(none adaptive-f32)
echo "| image | .text | .rodata | .data | .bss | flash (vectors+text+rodata+data) | RAM (data+bss, no stack) | the static's size (llvm-nm) |"
echo "|---|---|---|---|---|---|---|---|"
for feat in "${features[@]}"; do
  if [ "$feat" = none ]; then args=(); else args=(--features "$feat"); fi
  cargo build -q --release --target thumbv7em-none-eabihf "${args[@]}"
  nm_tool="${size_tool%llvm-size}llvm-nm"
  est=$("$nm_tool" -S -C "$elf" 2>/dev/null | awk '/footprint_m4f::EST/{print $2}')
  [ -n "$est" ] && est=$((16#$est))
  "$size_tool" -A "$elf" | awk -v f="$feat" -v e="${est:-—}" '
    $1==".vector_table"{v=$2} $1==".text"{t=$2} $1==".rodata"{r=$2} $1==".data"{d=$2} $1==".bss"{b=$2}
    END{printf "| %s | %d | %d | %d | %d | %d | %d | %s |\n", f, t, r, d, b, v+t+r+d, d+b, e}'
  if "$nm_tool" -C "$elf" 2>/dev/null | grep -q "panic_fmt\|panic_bounds_check"; then
    echo "  ($feat: the image links a panic path:" $("$nm_tool" -C "$elf" | grep -o "core::panicking::[a-z_]*" | sort -u) ")"
    panics=1
  fi
done
# A panic path in the image is a defect (no panics on any input): fail, so
# CI sees it (it was only printed until the output-error bank's indexing
# linked panic_bounds_check unnoticed).
if [ "${panics:-0}" = 1 ]; then echo "error: a Cortex-M4F image links a panic path"; exit 1; fi
echo "Largest symbols of the adaptive-f32 image are listed by: $nm_tool -S -C --size-sort $elf"
