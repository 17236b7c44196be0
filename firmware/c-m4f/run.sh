#!/usr/bin/env bash
# The C export on an emulated Cortex-M4F (README.md, "From C"; BENCHMARKS.md,
# "C export"). For the shipped lab_arm in f32:
#  1. `flexid export-c`, compiled strictly (-std=c99 -Wall -Wextra -Werror
#     -pedantic) for the host and, with arm-none-eabi-gcc, for the
#     Cortex-M4F (-mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard);
#  2. the replay and control examples on the committed Table 8 trace
#     (firmware/qemu-m4f/trace), on the host and on QEMU mps2-an386 (the
#     trace read through semihosting);
#  3. the host's results compared with `flexid estimate` and `flexid
#     control` (bit for bit), and QEMU's with the host's (bit for bit);
#  4. the sizes (arm-none-eabi-size) and the instructions per sample on the
#     Cortex-M4F (QEMU, one instruction per translation block, -d exec).
# Usage: firmware/c-m4f/run.sh [FLEXID]   (FLEXID: the flexid binary; default: on PATH)
# Needs gcc, gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm, python3.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
flexid="${1:-flexid}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
trace="$here/../qemu-m4f/trace/lab_arm_table8_99g_seed1.csv"
model=lab_arm
x="$work/export"
"$flexid" export-c "$model" --out "$x" --float f32 --json >"$work/export.json"
strict=(-std=c99 -Wall -Wextra -Werror -pedantic)
cp "$trace" "$work/trace.csv"
# The control protocol's input: theta_t_ref,theta_m,gamma_c.
python3 - "$work/trace.csv" "$work/control.txt" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
with open(sys.argv[2], "w") as f:
    for r in rows:
        f.write(f"{r['theta_t_ref']},{r['theta_m']},{r['gamma_c']}\n")
PY

arm=(arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2)
echo "-- every shipped model, f32 and f64: arm-none-eabi-gcc ${strict[*]} (the library and its examples)"
for m in $("$flexid" models | awk '{print $1}'); do
  for fl in f32 f64; do
    "$flexid" export-c "$m" --out "$work/all-$m-$fl" --float "$fl" >/dev/null
    for src in "$work/all-$m-$fl"/*.c "$work/all-$m-$fl"/examples/*.c; do
      "${arm[@]}" "${strict[@]}" -I"$work/all-$m-$fl" -c "$src" -o "$work/all.o"
    done
    echo "$m $fl: compiled"
  done
done

echo "-- host: cc ${strict[*]}"
for ex in replay control; do
  cc "${strict[@]}" -O2 "$x"/*.c "$x/examples/$ex.c" -I"$x" -lm -o "$work/host-$ex"
done
"$work/host-replay" <"$work/trace.csv" >"$work/host-replay.txt"
"$work/host-control" <"$work/control.txt" >"$work/host-control.txt"
"$flexid" estimate "$model" --trace "$work/trace.csv" --f32 --json >"$work/rust-estimate.json"
"$flexid" control "$model" --f32 <"$work/control.txt" >"$work/rust-control.txt" 2>/dev/null
cat "$work/host-replay.txt"

echo "-- Cortex-M4F: arm-none-eabi-gcc ${strict[*]} -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard"
"${arm[@]}" "${strict[@]}" -c "$x/flexid_$model.c" -I"$x" -o "$work/flexid_$model.o"
for ex in replay control; do
  "${arm[@]}" "${strict[@]}" -Dmain=flexid_example_main -c "$x/examples/$ex.c" -I"$x" -o "$work/$ex.o"
  input=trace.csv; [ "$ex" = control ] && input=control.txt
  "${arm[@]}" -std=c99 -Wall -Wextra -Werror -DINPUT_FILE="\"$input\"" -c "$here/qemu_main.c" -o "$work/qemu_main_$ex.o"
  "${arm[@]}" -std=c99 -Wall -Wextra -Werror -c "$here/startup.c" -o "$work/startup.o"
  "${arm[@]}" --specs=rdimon.specs -nostartfiles -T "$here/link.ld" \
    "$work/startup.o" "$work/qemu_main_$ex.o" "$work/$ex.o" "$work/flexid_$model.o" -lm -o "$work/$ex.elf"
  (cd "$work" && timeout -k 10 600 qemu-system-arm -cpu cortex-m4 -machine mps2-an386 \
    -display none -serial none -monitor none \
    -semihosting-config enable=on,target=native -kernel "$ex.elf" >"$work/qemu-$ex.txt")
done
cat "$work/qemu-replay.txt"

python3 - "$work" <<'PY'
import json, sys
w = sys.argv[1]
def rows(path, skip_header):
    out = []
    for i, l in enumerate(open(path).read().splitlines()):
        if skip_header and i == 0:
            continue
        f = l.split(",")
        out.append(tuple(float(v) for v in f[:3]) + (f[3],))
    return out
def same(a, b):
    return all((x == y) or (x != x and y != y) for x, y in zip(a, b)) and len(a) == len(b)
r = json.load(open(f"{w}/rust-estimate.json"))
host = open(f"{w}/host-replay.txt").read().strip()
qemu = open(f"{w}/qemu-replay.txt").read().strip()
want = (f"estimate_kg={r['estimate_kg']!r} converged_sample={r['sample']}" if r["converged"] else "not converged")
def parse(s):
    if s == "not converged":
        return s
    a, b = s.split()
    return (float(a.split("=")[1]), int(b.split("=")[1]))
ok = True
if parse(host) != parse(want):
    print(f"MISMATCH host replay `{host}` against flexid estimate `{want}`"); ok = False
if parse(qemu) != parse(host):
    print(f"MISMATCH QEMU replay `{qemu}` against the host `{host}`"); ok = False
hc, qc, rc = (rows(f"{w}/{n}", True) for n in ("host-control.txt", "qemu-control.txt", "rust-control.txt"))
for name, a, b in (("host control / flexid control", hc, rc), ("QEMU control / host control", qc, hc)):
    if len(a) != len(b) or not all(same(x, y) for x, y in zip(a, b)):
        bad = next((i for i, (x, y) in enumerate(zip(a, b)) if not same(x, y)), min(len(a), len(b)))
        print(f"MISMATCH {name} at sample {bad}"); ok = False
print(f"replay: host = flexid estimate = QEMU: {ok}; control: {len(hc)} samples, host = flexid control = QEMU: {ok}")
sys.exit(0 if ok else 1)
PY

echo "-- f64 (soft double on the single-precision FPU): the replay on QEMU and the host against flexid estimate"
x64="$work/export64"
"$flexid" export-c "$model" --out "$x64" --float f64 >/dev/null
cc "${strict[@]}" -O2 "$x64"/*.c "$x64/examples/replay.c" -I"$x64" -lm -o "$work/host-replay64"
"$work/host-replay64" <"$work/trace.csv" >"$work/host-replay64.txt"
"${arm[@]}" "${strict[@]}" -c "$x64/flexid_$model.c" -I"$x64" -o "$work/flexid64.o"
"${arm[@]}" "${strict[@]}" -Dmain=flexid_example_main -c "$x64/examples/replay.c" -I"$x64" -o "$work/replay64.o"
"${arm[@]}" --specs=rdimon.specs -nostartfiles -T "$here/link.ld" \
  "$work/startup.o" "$work/qemu_main_replay.o" "$work/replay64.o" "$work/flexid64.o" -lm -o "$work/replay64.elf"
(cd "$work" && timeout -k 10 600 qemu-system-arm -cpu cortex-m4 -machine mps2-an386 \
  -display none -serial none -monitor none \
  -semihosting-config enable=on,target=native -kernel replay64.elf >"$work/qemu-replay64.txt")
"$flexid" estimate "$model" --trace "$work/trace.csv" --json >"$work/rust-estimate64.json"
python3 - "$work" <<'PY'
import json, sys
w = sys.argv[1]
r = json.load(open(f"{w}/rust-estimate64.json"))
def parse(s):
    s = s.strip()
    if s == "not converged":
        return s
    a, b = s.split()
    return (float(a.split("=")[1]), int(b.split("=")[1]))
want = (r["estimate_kg"], r["sample"]) if r["converged"] else "not converged"
host, qemu = (parse(open(f"{w}/{n}").read()) for n in ("host-replay64.txt", "qemu-replay64.txt"))
print(f"f64 replay: flexid estimate {want}, host {host}, QEMU {qemu}")
sys.exit(0 if host == want and qemu == want else 1)
PY

echo "-- the Rust firmware's digest and the instructions per sample on the Cortex-M4F"
# bench.c replays the trace as firmware/qemu-m4f/src/check.rs does and
# folds the same FNV-1a digest: it must equal the Rust firmware's
# (firmware/qemu-m4f/expected.txt).
want=$(awk '$1=="digest"{print $3}' "$here/../qemu-m4f/expected.txt")
# (-singlestep until QEMU 8.1, -accel tcg,one-insn-per-tb=on since.)
major=$(qemu-system-arm --version | sed -n 's/.*version \([0-9]*\)\..*/\1/p')
if [ "${major:-0}" -ge 9 ]; then one=(-accel tcg,one-insn-per-tb=on); else one=(-singlestep); fi
# -Os (size), -O2, and -O3 as the Rust firmware's opt-level 3.
for opt in -Os -O2 -O3; do
  "${arm[@]}" "$opt" -std=c99 -Wall -Wextra -Werror -I"$x" -c "$here/bench.c" -o "$work/bench.o"
  "${arm[@]}" "$opt" -std=c99 -Wall -Wextra -Werror -pedantic -I"$x" -c "$x/flexid_$model.c" -o "$work/bench_lib.o"
  "${arm[@]}" --specs=rdimon.specs -nostartfiles -T "$here/link.ld" \
    "$work/startup.o" "$work/bench.o" "$work/bench_lib.o" -lm -o "$work/bench.elf"
  # One instruction per translation block, every block logged with its
  # function's name: the lines between bench_begin and bench_end are the
  # instructions of the replay.
  rm -f "$work/exec.log"
  mkfifo "$work/exec.log"
  awk '/ bench_begin$/{on=1; next} / bench_end$/{if(on){print n; exit}} on{n++}' "$work/exec.log" >"$work/count.txt" &
  counter=$!
  (cd "$work" && timeout -k 10 900 qemu-system-arm "${one[@]}" -cpu cortex-m4 -machine mps2-an386 \
    -display none -serial none -monitor none -semihosting-config enable=on,target=native \
    -d exec,nochain -D "$work/exec.log" -kernel bench.elf >"$work/bench.txt")
  wait "$counter" || true
  cat "$work/bench.txt"
  got=$(sed -n 's/.*digest=\(0x[0-9a-f]*\).*/\1/p' "$work/bench.txt")
  samples=$(sed -n 's/^samples=\([0-9]*\).*/\1/p' "$work/bench.txt")
  instr=$(cat "$work/count.txt")
  [ "$got" = "$want" ] || { echo "MISMATCH ($opt): digest $got, the Rust firmware's $want"; exit 1; }
  echo "$opt: digest $got = the Rust firmware's (firmware/qemu-m4f/expected.txt)"
  python3 - "$work/export.json" "$work/bench.txt" <<'PY'
import json, re, sys
rep = json.load(open(sys.argv[1]))
got = open(sys.argv[2]).read()
e = int(re.search(r"state_bytes=(\d+)", got).group(1))
c = int(re.search(r"controller_bytes=(\d+)", got).group(1))
if (e, c) != (rep["estimator_bytes"], rep["controller_bytes"]):
    sys.exit(f"MISMATCH: sizeof on the Cortex-M4F {e}, {c}; the export reports {rep['estimator_bytes']}, {rep['controller_bytes']}")
print(f"sizeof on the Cortex-M4F = the export's report: estimator {e} B, controller {c} B")
PY
  echo "$opt: instructions in the replay: $instr for $samples samples, $((instr / samples)) per sample (with the digest)"
done

# The Rust firmware's replay (firmware/qemu-m4f, built by `cargo build
# --release` there, into target/firmware or CARGO_TARGET_DIR), counted
# the same way: from paint_stack's return to stack_low_water (check::run is
# inlined into main between them).
rust_elf="${CARGO_TARGET_DIR:-$here/../../target/firmware}/thumbv7em-none-eabihf/release/flexid-qemu-m4f"
if [ -f "$rust_elf" ]; then
  rm -f "$work/exec.log"
  mkfifo "$work/exec.log"
  awk '/paint_stack/{on=1; n=0; next} /stack_low_water/{if(on){print n; exit}} on{n++}' "$work/exec.log" >"$work/count.txt" &
  counter=$!
  timeout -k 10 900 qemu-system-arm "${one[@]}" -cpu cortex-m4 -machine mps2-an386 \
    -display none -serial none -monitor none -semihosting-config enable=on,target=native \
    -d exec,nochain -D "$work/exec.log" -kernel "$rust_elf" >"$work/rust.txt" || true
  wait "$counter" || true
  instr=$(cat "$work/count.txt")
  echo "Rust firmware (firmware/qemu-m4f, opt-level 3): $instr instructions for 1001 samples, $((instr / 1001)) per sample (with its digest and checks)"
else
  echo "(firmware/qemu-m4f not built: the Rust firmware's count is skipped)"
fi

echo "-- sizes: the footprint image (as benches/footprint-m4f), -Os"
"${arm[@]}" -Os -std=c99 -Wall -Wextra -Werror -ffunction-sections -fdata-sections -I"$x" \
  -nostartfiles --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections -T "$here/link.ld" \
  "$here/footprint.c" "$x/flexid_$model.c" -lm -o "$work/footprint.elf"
arm-none-eabi-size -A "$work/footprint.elf" | awk '$1==".isr_vector"{v=$2} $1==".text"{t=$2} $1==".data"{d=$2} $1==".bss"{b=$2}
  END{printf "| C export, adaptive f32 | .text+.rodata %d | .data %d | .bss %d | flash %d | RAM %d |\n", t, d, b, v+t+d, d+b}'
ctl=$(arm-none-eabi-nm -S "$work/footprint.elf" | awk '$4=="ctl"{print $2}')
echo "controller state (ctl): $((16#$ctl)) bytes"
if arm-none-eabi-nm "$work/footprint.elf" | grep -q " malloc$\| free$"; then echo "error: the image links malloc"; exit 1; fi
echo "C export on the Cortex-M4F: all checks passed"
