#!/usr/bin/env bash
# Coverage-guided fuzzing of the URDF, DH and MJCF front ends, the drive-file reader, the
# identification log reader (csv) and the controller-spec parser (every [[bin]] of
# codegen/fuzz/Cargo.toml): libFuzzer (libfuzzer-sys) built on STABLE Rust with the SanitizerCoverage flags that cargo-fuzz passes (cargo-fuzz itself is only
# a wrapper; what needs nightly is -Zsanitizer=address, which safe Rust code does not need).
# FUZZ_SECONDS per target (default: a fixed wall-time budget of FUZZ_BUDGET = 60 s shared by the
# targets, one per core at a time, so a new target does not lengthen the step). Properties: no
# panic (a panic aborts = crash), no hang (-timeout), bounded memory (-rss_limit_mb). A crash fails the step and prints
# the input; add it to codegen/fuzz/regressions/<target>/ (tests/fuzz_regressions.rs replays it).
set -euo pipefail
cd "$(dirname "$0")/../.."
targets=($(sed -n 's/^name = "\(.*\)"$/\1/p' codegen/fuzz/Cargo.toml | grep -vx armgen-fuzz))
njobs=$(nproc 2>/dev/null || echo 1)
rounds=$(( (${#targets[@]} + njobs - 1) / njobs ))
secs=${FUZZ_SECONDS:-$(( ${FUZZ_BUDGET:-60} / rounds ))}
fuzz=codegen/fuzz
triple=$(rustc -vV | sed -n 's/^host: //p')
export CARGO_TARGET_DIR="$PWD/target/fuzz"
# --target keeps these flags off build scripts (which are not linked with libFuzzer).
export RUSTFLAGS="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
 -Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
 -Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Cdebug-assertions -Coverflow-checks"
t0=$(date +%s)
cargo build --release --quiet --manifest-path "$fuzz/Cargo.toml" --target "$triple" --bins
echo "fuzzers built in $(( $(date +%s) - t0 )) s"
bin="$CARGO_TARGET_DIR/$triple/release"
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
# One fuzzer per core at a time (libFuzzer runs single-threaded): each target still gets its
# FUZZ_SECONDS, the step takes half the wall time.
fuzz_one() {
  local t=$1
  mkdir -p "$work/$t" "$work/$t-artifacts"
  # Seeds: the bundled robots, the bad-input fixtures, the fuzz corpus and past crashes.
  local seeds=(urdf codegen/tests/fixtures/bad "$fuzz/corpus/$t" "$fuzz/regressions/$t")
  [ "$t" = mjcf ] && seeds+=(mjcf codegen/tests/fixtures/mjcf)
  local dict=(); [ -f "$fuzz/$t.dict" ] && dict=(-dict="$fuzz/$t.dict")
  "$bin/$t" "$work/$t" "${seeds[@]}" "${dict[@]}" -max_total_time="$secs" -timeout=5 \
    -rss_limit_mb=2048 -artifact_prefix="$work/$t-artifacts/" -print_final_stats=1 \
    > "$work/$t.log" 2>&1
}
report() {
  local t=$1 status=$2
  if [ "$status" != 0 ]; then
    tail -n 60 "$work/$t.log"
    for a in "$work/$t-artifacts"/*; do
      [ -e "$a" ] || continue
      echo "== $t finding $(basename "$a") (base64; save it under $fuzz/regressions/$t/):"
      base64 -w 0 "$a"; echo
    done
    exit 1
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/$t.log")
  rss=$(sed -n 's/^stat::peak_rss_mb: *//p' "$work/$t.log")
  cov=$(grep -E '^#[0-9]+[[:space:]]+DONE' "$work/$t.log" | sed -n 's/.*\(cov: [0-9]*\) \(ft: [0-9]*\).*/\1 \2/p' | tail -n 1)
  echo "fuzz $t: $runs executions in $secs s, no crash, no hang (timeout 5 s), peak RSS $rss MB, $cov"
}
for ((k = 0; k < ${#targets[@]}; k += njobs)); do
  batch=("${targets[@]:k:njobs}")
  pids=()
  for t in "${batch[@]}"; do fuzz_one "$t" & pids+=($!); done
  for i in "${!batch[@]}"; do
    status=0; wait "${pids[$i]}" || status=$?
    report "${batch[$i]}" "$status"
  done
done
