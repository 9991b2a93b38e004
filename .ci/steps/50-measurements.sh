#!/usr/bin/env bash
# The README's performance commands keep working (numbers are printed, not asserted: no timing
# checks in CI): every criterion benchmark runs once (`--test`: Rust, C and reference of every
# function of every bundled robot, and the controller steps), `armgen stats` of every bundled
# robot, the callgrind script (twice, to show its counts are deterministic), and the scaling
# study's quick mode without compilers.
set -euo pipefail
export CARGO_TERM_COLOR=never

cargo bench -q -p armgen-bench --bench dynamics -- --test 2>&1 | tail -n 3

for f in $(sed -n 's/^file = "\(.*\)"$/\1/p' bench/robots.toml); do
  cargo run -q --release -p armgen-cli -- stats "$f" --json >/dev/null
done
# Per function group: ops, lines of C and the Cortex-M4F .text (budgeting flash before choosing).
cargo run -q --release -p armgen-cli -- stats urdf/sagittarius.toml --functions all | sed -n '/^| group /,/^Cortex-M4F/p'
cargo run -q --release -p armgen-cli -- stats urdf/sagittarius.toml --controller urdf/sagittarius.control.toml

# The two runs side by side: callgrind counts instructions, which the other core's load does
# not change.
ta=$(mktemp); tb=$(mktemp); trap 'rm -f "$ta" "$tb"' EXIT
N=200 bash scripts/callgrind.sh > "$ta" 2>/dev/null & pa=$!
N=200 bash scripts/callgrind.sh > "$tb" 2>/dev/null & pb=$!
wait "$pa"; wait "$pb"
a=$(cat "$ta"); b=$(cat "$tb")
echo "$a"
[ "$a" = "$b" ] || { echo "callgrind counts differ between two runs:"; echo "$b"; exit 1; }

cargo run -q --release -p armgen-bench --bin scaling -- --quick --no-compile --out "$(mktemp -d)" >/dev/null
echo "measurements: ok"
