#!/usr/bin/env bash
# Runs the hmpc firmware on QEMU's mps2-an386 (Cortex-M4F) with deterministic instruction
# counting (-icount shift=0: 1 ns of virtual time per instruction) and semihosting for output
# and the exit code. The exit code is the firmware's: 0 = pass, 1 = fail, 124 = timed out.
#
#   scripts/run-firmware-qemu.sh            # build the QEMU variant (release) and run it
#   scripts/run-firmware-qemu.sh FILE.elf   # run an ELF built with `--features qemu`
#   scripts/run-firmware-qemu.sh --f64      # build the f64 variant for a Cortex-M7 (double-precision
#                                           # FPU) and run it on mps2-an500 (same memory map)
#   scripts/run-firmware-qemu.sh --m7 FILE  # run an ELF on mps2-an500 (Cortex-M7)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"

features=qemu
machine=mps2-an386
cpu=cortex-m4
build_config=()
elf=""
for arg in "$@"; do
  case "$arg" in
    --f64)
      features=qemu,f64 machine=mps2-an500 cpu=cortex-m7
      build_config=(--config 'target.thumbv7em-none-eabihf.rustflags=["-C","target-cpu=cortex-m7"]') ;;
    --m7) machine=mps2-an500 cpu=cortex-m7 ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *) elf="$arg" ;;
  esac
done

command -v qemu-system-arm >/dev/null || {
  echo "qemu-system-arm not found (Debian: apt-get install qemu-system-arm)" >&2
  exit 2
}

if [ -z "$elf" ]; then
  export CARGO_TARGET_DIR="$root/firmware-example/target"
  (cd "$root/firmware-example" && cargo build --release --quiet --no-default-features --features "$features" "${build_config[@]}")
  elf="$root/firmware-example/target/thumbv7em-none-eabihf/release/hmpc-firmware"
fi

exec timeout "${HMPC_QEMU_TIMEOUT:-900}" qemu-system-arm \
  -machine "$machine" -cpu "$cpu" -nographic -monitor none -serial none \
  -semihosting-config enable=on,target=native -icount shift=0 \
  -kernel "$elf"
