#!/usr/bin/env bash
# Processor in the loop: builds the firmware's control loop (RTIC, f32, QEMU variant) and the
# host, runs the paper scenario closed loop with the firmware under QEMU mps2-an386 at
# 125 M instructions/s (`hmpc pil`), and writes reports/pil.md, reports/pil.json and the
# figures in reports/pil/. Three more runs check what CI must see:
#   - the same run again gives the same JSON (determinism);
#   - five link faults (corrupted CRC, dropped frame, out-of-order sequence number, garbage
#     bytes, corrupted reply) are each detected and counted once by the side that should see
#     them, and the loop holds;
#   - at a quarter of the CPU speed (31.25 M instructions/s) the re-plans miss their deadlines:
#     the deadline monitor counts the misses and every torque stays finite and within limits.
#
#   scripts/pil-report.sh        # build, run, write the reports
#   scripts/pil-report.sh --ci   # also install qemu-system-arm (apt-get) when missing
#
# Exit code: non-zero when a build fails or any check fails.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
fw="$root/firmware-example"
ci=0
for arg in "$@"; do
  case "$arg" in
    --ci) ci=1 ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) echo "unknown argument: $arg" >&2; exit 2 ;;
  esac
done
log() { printf 'pil-report: %s\n' "$*"; }

if [ "$ci" = 1 ] && ! command -v qemu-system-arm >/dev/null && command -v apt-get >/dev/null; then
  log "installing qemu-system-arm (Debian)"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends qemu-system-arm >/dev/null
fi
command -v qemu-system-arm >/dev/null || { log "qemu-system-arm is not installed"; exit 1; }

log "building the control loop (QEMU variant) and the host"
(cd "$fw" && CARGO_TARGET_DIR="$fw/target" cargo build --release --quiet --bin control-loop \
  --no-default-features --features qemu,control-loop)
elf="$fw/target/thumbv7em-none-eabihf/release/control-loop"
(cd "$root" && cargo build --release --quiet -p hmpc)
hmpc="$root/target/release/hmpc"
out="$root/target/pil"
rm -rf "$out"
mkdir -p "$out"

log "paper scenario, closed loop"
"$hmpc" pil --firmware "$elf" --out "$out/paper" --json --quiet >"$out/paper.json"
log "the same run again (determinism)"
"$hmpc" pil --firmware "$elf" --json --quiet >"$out/again.json"
log "link faults"
"$hmpc" pil --firmware "$elf" --json --quiet \
  --link-fault crc@10 --link-fault drop@20 --link-fault sequence@30 \
  --link-fault garbage@40 --link-fault reply@50 >"$out/faults.json"
log "a CPU too slow for the re-plan (icount shift 5: 31.25 M instructions/s)"
set +e
"$hmpc" pil --firmware "$elf" --json --quiet --icount-shift 5 >"$out/slow.json" 2>"$out/slow.err"
slow_rc=$?
set -e

mkdir -p "$root/reports/pil"
cp "$out/paper/"task_errors.png "$out/paper/"task_errors.svg "$out/paper/"error_norms.png \
  "$out/paper/"task_positions.png "$out/paper/periods.csv" "$root/reports/pil/"
python3 "$root/scripts/pil-report.py" --out "$out" --slow-rc "$slow_rc" --elf "$elf" \
  --json "$root/reports/pil.json" --md "$root/reports/pil.md" \
  --meta "commit=$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)" \
  --meta "qemu=$(qemu-system-arm --version | head -1)" --meta "rustc=$(rustc --version)"
