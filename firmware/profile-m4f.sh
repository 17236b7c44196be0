#!/usr/bin/env bash
# Where a Cortex-M4F image's instructions go (BENCHMARKS.md §8, "Where the
# time goes"): runs ELF on QEMU mps2-an386 one instruction per translation
# block (as firmware/c-m4f/run.sh counts), takes the instructions between
# the first block of BEGIN's function and the first of END's, and
# attributes each to its source through the ELF's debug information
# (addr2line -i: the inlined function it belongs to).
#
# Usage: firmware/profile-m4f.sh ELF BEGIN END [DIR]
#   Rust firmware: firmware/profile-m4f.sh target/firmware/thumbv7em-none-eabihf/release/flexid-qemu-m4f paint_stack stack_low_water
#   C bench (built with -g by firmware/c-m4f/run.sh's commands): ... bench.elf bench_begin bench_end DIR_WITH_trace.csv
# Needs qemu-system-arm, python3 and llvm-addr2line (or arm-none-eabi-addr2line).
set -euo pipefail
elf="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
begin="$2"
end="$3"
dir="${4:-.}"
a2l=$(command -v llvm-addr2line || command -v arm-none-eabi-addr2line || true)
[ -n "$a2l" ] || { echo "needs llvm-addr2line or arm-none-eabi-addr2line"; exit 1; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
major=$(qemu-system-arm --version | sed -n 's/.*version \([0-9]*\)\..*/\1/p')
if [ "${major:-0}" -ge 9 ]; then one=(-accel tcg,one-insn-per-tb=on); else one=(-singlestep); fi
mkfifo "$work/exec.log"
# PC histogram of the blocks between the markers (a block's line names its
# function last; the PC is the second field of the bracket).
awk -v b="$begin" -v e="$end" '
  index($NF, b) {on = 1; delete h; next}
  index($NF, e) {if (on) {for (k in h) print k, h[k]; exit}}
  on {split($4, a, "/"); h[a[2]]++}' "$work/exec.log" >"$work/pcs.txt" &
counter=$!
(cd "$dir" && timeout -k 10 900 qemu-system-arm "${one[@]}" -cpu cortex-m4 -machine mps2-an386 \
  -display none -serial none -monitor none -semihosting-config enable=on,target=native \
  -d exec,nochain -D "$work/exec.log" -kernel "$elf" >"$work/out.txt") || true
wait "$counter" || true
python3 - "$a2l" "$elf" "$work/pcs.txt" <<'PY'
import collections, subprocess, sys
a2l, elf, path = sys.argv[1:4]
pcs = [(int(p, 16), int(c)) for p, c in (l.split() for l in open(path))]
if not pcs:
    sys.exit("no instructions between the markers (are the symbols in the ELF?)")
out = subprocess.run([a2l, "-e", elf, "-f", "-C", "-i", "-a"] + [hex(p) for p, _ in pcs],
                     capture_output=True, text=True, check=True).stdout.splitlines()
frames, cur = {}, None
for line in out:
    if line.startswith("0x"):
        cur = int(line, 16)
        frames[cur] = []
    else:
        frames[cur].append(line)
total = sum(c for _, c in pcs)
# The innermost frame that is the runtime's (Rust) or the export's (C)
# function, else the innermost: the component an instruction belongs to.
by = collections.Counter()
for p, c in pcs:
    names = [n.split("::h")[0] for n in frames.get(p, [])[0::2]] or ["?"]
    own = [n for n in names if "flexid_runtime" in n or n.startswith(("fx_", "flexid_"))]
    name = own[0] if own else names[0]
    for k, v in (("$LT$", "<"), ("$GT$", ">"), ("$C$", ","), ("$u20$", " "), ("$u7b$", "{"),
                 ("$u7d$", "}"), ("$BP$", "*"), ("$RF$", "&"), ("_$", ""), ("..", "::")):
        name = name.replace(k, v)
    by[name[:100]] += c
samples = 1001
print(f"{total} instructions, {total / samples:.0f} per sample ({samples} samples)")
print("| per sample | share | function (with what is inlined into it) |")
print("|---:|---:|---|")
for name, c in by.most_common(25):
    print(f"| {c / samples:.0f} | {100 * c / total:.1f} % | `{name}` |")
PY
