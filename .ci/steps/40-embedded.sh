#!/usr/bin/env bash
# Embedded targets (issue 5):
#  1. the runtime and the generated crate build as no_std for thumbv7em-none-eabihf (Cortex-M4F);
#  2. the example firmware (firmware/) builds for it and runs under QEMU (mps2-an386, Cortex-M4
#     with FPU): 1000 samples of the generated controller around the f32 plant, its verdict is
#     the exit status;
#  3. the generated C (f32 dynamics + f64 controller) cross-compiled with arm-none-eabi-gcc
#     (-mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2 -Werror -Wdouble-promotion), run
#     under QEMU and compared with the host reference within the f32 bound; image checks (no
#     malloc, no libc, no recursion) and the size / stack / instruction table (tests/mcu.rs).
set -euo pipefail
cd "$(dirname "$0")/../.."
t0=$(date +%s)
lap() { echo "   [$(( $(date +%s) - t0 )) s] $*"; }
target=thumbv7em-none-eabihf
for tool in arm-none-eabi-gcc qemu-system-arm; do
  command -v "$tool" >/dev/null || { echo "$tool missing: install .ci/apt-packages"; exit 1; }
done
rustup target list --installed | grep -qx "$target" || { echo "rustup target $target missing (.ci/rustup-targets)"; exit 1; }

echo "-- 1. no_std crates for $target"
cargo build --quiet --release --target "$target" -p armgen-runtime -p armgen-generated
lap "armgen-runtime and armgen-generated built for $target"

elf=target/$target/release/armgen-firmware
# Builds the firmware with the given cargo features, runs it under QEMU and checks its verdict.
firmware() {
  local what=$1; shift
  cargo build --quiet --release --target "$target" -p armgen-firmware "$@"
  arm-none-eabi-size "$elf" | sed 's/^/   | /'
  if ! out=$(timeout 300 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none \
        -semihosting-config enable=on,target=native -icount shift=7 -kernel "$elf" </dev/null 2>&1); then
    echo "$out"; echo "the firmware ($what) failed under QEMU"; exit 1
  fi
  echo "$out" | sed 's/^/   | /'
  grep -q "^armgen-firmware: 1000 steps, status 0" <<<"$out" || { echo "unexpected firmware output ($what)"; exit 1; }
  lap "firmware ($what) ran under qemu-system-arm and passed"
}

echo "-- 2. example firmware on the emulated Cortex-M4F: the f64 controller, then the f32 one"
firmware "f64 controller"
firmware "f32 controller" --features f32-controller

echo "-- 3. generated C on the emulated Cortex-M4F"
if ! log=$(cargo test --release -p armgen-tests --test all -- --ignored mcu:: --nocapture 2>&1); then echo "$log"; exit 1; fi
sed -n '/^Cortex-M4F/,/^test generated_c_runs/p' <<<"$log" | sed 's/^/   | /'
lap "generated C ran on the emulated Cortex-M4F within the f32 bound"
