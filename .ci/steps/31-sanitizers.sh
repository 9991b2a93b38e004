#!/usr/bin/env bash
# The emitted C of every bundled robot runs clean under AddressSanitizer + UndefinedBehaviorSanitizer
# (clang, plus float division by zero; and gcc's ASan + UBSan), on the validation states of
# `armgen check`: `--cc` compiles the C with the given command plus the strict warning flags,
# runs it on the same random states and compares it with the reference and the interpreter.
# Any sanitizer report aborts the harness (-fno-sanitize-recover=all), which fails the check.
set -euo pipefail
cd "$(dirname "$0")/../.."
states=${SANITIZER_STATES:-300}
cargo build --release --quiet -p armgen-cli
armgen=target/release/armgen
compilers=(
  "clang -fsanitize=address,undefined,float-divide-by-zero -fno-sanitize-recover=all -fno-omit-frame-pointer -g -O1"
  "gcc -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g -O1"
)
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
log=$(mktemp); trap 'rm -f "$log" "$log".*' EXIT
n=0
# A chain (planar2, ur5, panda), the DH table of the seed arm, and the URDF with every feature
# (branches, prismatic and fixed joints, friction): the other bundled files add compile time,
# not code paths. clang checks every function group of each; gcc, whose instrumented -O1 build
# of the largest functions takes minutes (panda's derivatives: 156 s of 160), every group of
# the two small ones and the groups below of the others (the same printer, the same kinds of
# statement).
gcc_groups() {
  case "$1" in
    urdf/planar2.urdf | urdf/sagittarius.toml) echo all ;;
    urdf/features.urdf) echo dynamics,fused,regressor,task ;;
    *) echo dynamics,fused ;;
  esac
}
for robot in urdf/planar2.urdf urdf/ur5.urdf urdf/panda.urdf urdf/sagittarius.toml urdf/features.urdf; do
  case "$robot" in *.control.toml) continue ;; esac
  # With SANITIZE_CONTROLLERS=1, a robot's bundled controller spec (urdf/NAME.control.toml) is
  # checked with it (its emitted C included).
  extra=()
  spec="${robot%.*}.control.toml"
  [ "${SANITIZE_CONTROLLERS:-0}" = 1 ] && [ -f "$spec" ] && extra=(--controller "$spec")
  # The two compilers' checks run side by side (each is one process: compile, then run).
  pids=()
  for k in "${!compilers[@]}"; do
    cc=${compilers[$k]}
    groups=all
    [ "${cc%% *}" = gcc ] && groups=$(gcc_groups "$robot")
    "$armgen" check "$robot" --states "$states" --cc "$cc" --functions "$groups" "${extra[@]}" > "$log.$k" 2>&1 &
    pids+=($!)
  done
  for k in "${!compilers[@]}"; do
    cc=${compilers[$k]}
    if ! wait "${pids[$k]}"; then
      cat "$log.$k"; echo "FAIL: $robot under $cc"; exit 1
    fi
    # The C must really have run (not skipped) and printed no sanitizer report.
    grep -q "C = interpreter" "$log.$k" || { cat "$log.$k"; echo "FAIL: $robot: no C rows (C not run?)"; exit 1; }
    if grep -Eq "runtime error|AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer" "$log.$k"; then
      cat "$log.$k"; echo "FAIL: $robot: sanitizer report under $cc"; exit 1
    fi
    n=$((n + 1))
  done
  echo "$robot${extra[1]:+ + ${extra[1]}}: ASan+UBSan clean under clang (all groups) and gcc ($(gcc_groups "$robot")), $states states"
done
echo "sanitizers: $n robot × compiler runs clean"
