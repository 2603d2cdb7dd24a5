#!/usr/bin/env bash
# Builds the hmpc firmware (thumbv7em-none-eabihf, release), runs it under QEMU's mps2-an386
# (Cortex-M4F) with -icount shift=0, and writes reports/firmware.md and reports/firmware.json:
# flash, static RAM, peak stack, and instructions per step of each workload.
#
#   scripts/firmware-report.sh          # build, run, write the reports
#   scripts/firmware-report.sh --f64    # f64 on a Cortex-M7 with a double-precision FPU (built with
#                                       # target-cpu=cortex-m7, run on mps2-an500, which has the
#                                       # same memory map): reports/firmware-f64.{md,json}
#   scripts/firmware-report.sh --mpc    # include the MPC workload (cargo feature `mpc`)
#   scripts/firmware-report.sh --interior-point  # the MPC's solver without its active-set
#                                       # method (feature `interior-point-only`):
#                                       # reports/firmware-interior-point.{md,json}
#   scripts/firmware-report.sh --ci     # also lint the firmware; install QEMU/binutils with
#                                       # apt-get when missing; without QEMU only build
#   scripts/firmware-report.sh --mpc --scenario scenarios/paper-binding.toml
#                                       # the MPC of that scenario file (its task weights and
#                                       # hierarchy; build.rs refuses any other change):
#                                       # reports/firmware-paper-binding.{md,json}
#
# Exit code: non-zero when a build fails, the firmware fails (its exit code), the instruction
# counter calibration is inconsistent, or any step's status is not a success.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
fw="$root/firmware-example"
ci=0
mpc=0
interior_point=0
real=f32
scenario=""
while [ $# -gt 0 ]; do
  case "$1" in
    --ci) ci=1 ;;
    --f64) real=f64 ;;
    --mpc) mpc=1 ;;
    --interior-point) interior_point=1 ;;
    --scenario)
      [ $# -ge 2 ] || { echo "--scenario needs a file" >&2; exit 2; }
      [ -f "$2" ] || { echo "--scenario $2: no such file" >&2; exit 2; }
      scenario="$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"; shift ;;
    -h|--help) sed -n '2,22p' "$0"; exit 0 ;;
    *) echo "unknown argument: $1" >&2; exit 2 ;;
  esac
  shift
done
extra_features=""
suffix=""
build_config=()
qemu_args=()
board="Cortex-M4F, QEMU mps2-an386"
if [ "$real" = f64 ]; then
  extra_features=",f64" suffix="-f64" qemu_args=(--m7) board="Cortex-M7 (double-precision FPU), QEMU mps2-an500"
  build_config=(--config 'target.thumbv7em-none-eabihf.rustflags=["-C","target-cpu=cortex-m7"]')
fi

[ "$mpc" = 1 ] && extra_features="$extra_features,mpc"
if [ "$interior_point" = 1 ]; then
  extra_features="$extra_features,interior-point-only"
  suffix="$suffix-interior-point"
fi
if [ -n "$scenario" ]; then
  # build.rs reads it (HMPC_SCENARIO); the default build is the paper's.
  export HMPC_SCENARIO="$scenario"
  suffix="$suffix-$(basename "$scenario" .toml)"
else
  unset HMPC_SCENARIO
fi

log() { printf 'firmware-report: %s\n' "$*"; }

rustup target list --installed 2>/dev/null | grep -qx thumbv7em-none-eabihf \
  || rustup target add thumbv7em-none-eabihf

if [ "$ci" = 1 ] && ! command -v qemu-system-arm >/dev/null && command -v apt-get >/dev/null; then
  log "installing qemu-system-arm (Debian)"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends qemu-system-arm >/dev/null \
    || log "warning: qemu-system-arm did not install"
fi

# The firmware is its own workspace with its own target directory (a CARGO_TARGET_DIR from the
# environment would put the ELF elsewhere and leave a stale one at $elf).
export CARGO_TARGET_DIR="$fw/target"
out="$fw/target/report"
mkdir -p "$out"
elf="$fw/target/thumbv7em-none-eabihf/release/hmpc-firmware"
cd "$fw"

if [ "$ci" = 1 ]; then
  log "rustfmt and clippy (firmware crate)"
  cargo fmt --check
  # `control-loop` adds the RTIC control-loop binary (scripts/pil-report.sh runs it), which
  # is built for the paper's controller only: linted without HMPC_SCENARIO.
  env -u HMPC_SCENARIO cargo clippy --release --quiet --no-default-features --features "qemu$extra_features,control-loop" "${build_config[@]}" -- -D warnings
  env -u HMPC_SCENARIO cargo clippy --release --quiet --features "rtt$extra_features,control-loop" "${build_config[@]}" -- -D warnings
fi

start=$(date +%s)
log "building the board variant (defmt over RTT)"
cargo build --release --quiet --features "rtt$extra_features" "${build_config[@]}"
cp "$elf" "$out/hmpc-firmware-board$suffix.elf"
log "building the QEMU variant (semihosting)"
cargo build --release --quiet --no-default-features --features "qemu$extra_features" "${build_config[@]}"
cp "$elf" "$out/hmpc-firmware-qemu$suffix.elf"
log "builds took $(( $(date +%s) - start )) s"

if command -v arm-none-eabi-size >/dev/null; then
  arm-none-eabi-size -A "$out/hmpc-firmware-board$suffix.elf" | grep -Ev '^\.(debug|comment|ARM)' || true
fi

if ! command -v qemu-system-arm >/dev/null; then
  log "qemu-system-arm is not installed: built only, reports not updated"
  [ "$ci" = 1 ] && exit 0
  exit 1
fi

start=$(date +%s)
log "running under QEMU"
set +e
"$root/scripts/run-firmware-qemu.sh" "${qemu_args[@]}" "$out/hmpc-firmware-qemu$suffix.elf" >"$out/qemu$suffix.log" 2>&1
qemu_rc=$?
set -e
log "QEMU run took $(( $(date +%s) - start )) s, exit code $qemu_rc"

mkdir -p "$root/reports"
reference="$fw/data/host-reference.json"
commit=$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)
set +e
python3 "$root/scripts/firmware-report.py" \
  --log "$out/qemu$suffix.log" --qemu-rc "$qemu_rc" \
  --elf-board "$out/hmpc-firmware-board$suffix.elf" --elf-qemu "$out/hmpc-firmware-qemu$suffix.elf" \
  --reference "$reference" \
  --json "$root/reports/firmware$suffix.json" --md "$root/reports/firmware$suffix.md" \
  --meta "real=$real" --meta "commit=$commit" --meta "board=$board" \
  --meta "qemu=$(qemu-system-arm --version | head -1)" --meta "rustc=$(rustc --version)"
report_rc=$?
set -e
[ "$ci" = 1 ] && cat "$root/reports/firmware$suffix.md"
if [ "$report_rc" != 0 ]; then
  log "FAILED (QEMU log: $out/qemu$suffix.log)"
  tail -20 "$out/qemu$suffix.log" >&2
  exit 1
fi
log "wrote reports/firmware$suffix.md and reports/firmware$suffix.json"
