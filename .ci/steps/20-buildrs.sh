#!/usr/bin/env bash
# build.rs integration and `armgen check` with the emitted C compiled and run:
#  1. the example crate (examples/buildrs-demo): its build.rs generates the Panda's dynamics
#     and controllers from the URDF and a spec, its tests run the control loops; the build
#     script's recorded output has a rerun-if-changed line per input;
#  2. the README snippet (examples/buildrs-demo/README.md), copied unchanged into a fresh crate
#     next to this checkout, builds; touching the URDF re-runs the script without rewriting the
#     generated file, editing it rewrites the file, a broken URDF fails the build with a clean
#     message (file, element, fix; no panic), and the controller variant builds;
#  3. `armgen check --functions all` (every function group) on every bundled robot file, with
#     the emitted C compiled under the strict flags and run with gcc -O2 (31-sanitizers.sh runs
#     the same under ASan + UBSan).
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
t0=$(date +%s)
lap() { echo "   [$(( $(date +%s) - t0 )) s] $*"; }

echo "-- 1. example crate"
if ! log=$(cargo test --release -p buildrs-demo -- --nocapture 2>&1); then echo "$log"; exit 1; fi
grep -oE "(((hofa|ct): )?max \|q|V0 =|slowest linearised|steady-state).*" <<<"$log" | sed 's/^/   | /'
output=$(ls -t target/release/build/buildrs-demo-*/output | head -1)
for input in ../../urdf/panda.urdf panda.control.toml; do
  grep -qx "cargo:rerun-if-changed=$input" "$output" \
    || { echo "no rerun-if-changed line for $input in $output:"; cat "$output"; exit 1; }
done
test -s "$(dirname "$output")/out/panda.rs" && test -s "$(dirname "$output")/out/panda_control.rs"
lap "example crate built and tested; $output has a rerun-if-changed line per input"

echo "-- 2. README snippet in a fresh crate"
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
ln -s "$root" "$work/armgen"
crate="$work/myarm"
mkdir -p "$crate/src" "$crate/urdf"
snippet() { # the fenced block after <!-- snippet: $1 --> in the demo's README
  awk -v want="<!-- snippet: $1 -->" '
    $0 == want { found = 1; next }
    found && /^```/ { if (inside) exit; inside = 1; next }
    inside { print }' examples/buildrs-demo/README.md
}
{ printf '[package]\nname = "myarm"\nversion = "0.1.0"\nedition = "2021"\n\n'; snippet Cargo.toml; } > "$crate/Cargo.toml"
snippet build.rs > "$crate/build.rs"
snippet src/lib.rs > "$crate/src/lib.rs"
for f in build.rs src/lib.rs; do test -s "$crate/$f" || { echo "snippet $f not found in the README"; exit 1; }; done
cp urdf/panda.urdf "$crate/urdf/panda.urdf"
cp Cargo.lock "$crate/Cargo.lock"   # the workspace's versions, so this builds offline
# The workspace's target folder: the build dependencies (armgen and its dependencies, built with
# the build-override profile) are the ones the example crate already built.
export CARGO_TARGET_DIR="$root/target"
build() { (cd "$crate" && cargo build --offline --release "$@" 2>&1); }
build --quiet >/dev/null || { build; exit 1; }
gen=$(ls -t "$CARGO_TARGET_DIR"/release/build/myarm-*/out/panda.rs | head -1)
lap "fresh crate built from the README snippet"
stamp=$(stat -c %Y.%y "$gen")
sleep 1; touch "$crate/urdf/panda.urdf"
log=$(build -v)
grep -q "build-script-build" <<<"$log" || { echo "touching the URDF did not re-run the build script"; echo "$log"; exit 1; }
[ "$(stat -c %Y.%y "$gen")" = "$stamp" ] || { echo "unchanged output was rewritten: $gen"; exit 1; }
sed -i '0,/<mass value="[^"]*"/s//<mass value="3.5"/' "$crate/urdf/panda.urdf"
build --quiet >/dev/null
[ "$(stat -c %Y.%y "$gen")" != "$stamp" ] || { echo "an edited URDF did not rewrite $gen"; exit 1; }
lap "touch: script re-ran, $(basename "$gen") untouched; edit: rewritten"
sed -i '0,/type="revolute"/s//type="floating"/' "$crate/urdf/panda.urdf"
if log=$(build); then echo "a broken URDF built"; exit 1; fi
echo "$log" | grep -E "^error: myarm" | sed 's/^/   | /'
grep -qE "^error: myarm@0.1.0: armgen: urdf/panda.urdf[:0-9]*: joint \"panda_joint1\": .*floating" <<<"$log" \
  && grep -qE "^error: myarm@0.1.0: +fix: " <<<"$log" \
  && [ "$(grep -c "^error" <<<"$log")" = 3 ] \
  && ! grep -qiE "panicked|backtrace|failed to run" <<<"$log" \
  || { echo "unclean build-script error:"; echo "$log"; exit 1; }
lap "a broken URDF fails the build with the message above"
cp urdf/panda.urdf "$crate/urdf/panda.urdf"
cp examples/buildrs-demo/panda.control.toml "$crate/urdf/panda.control.toml"
snippet "build.rs with a controller" > "$crate/build.rs"
snippet "src/lib.rs with a controller" >> "$crate/src/lib.rs"
build --quiet >/dev/null || { build; exit 1; }
out=$(dirname "$(ls -t "$CARGO_TARGET_DIR"/release/build/myarm-*/out/panda_control.rs | head -1)")
grep -qx "cargo:rerun-if-changed=urdf/panda.control.toml" "$out/../output"
lap "the controller variant of the snippet builds (panda_control.rs included, spec tracked)"

echo "-- 3. armgen check with the emitted C compiled and run"
cargo build --release -p armgen-cli --quiet
robots=$( (ls urdf/*.urdf; grep -l '^\[\[link\]\]' urdf/*.toml) | sort -u)
# (the ASan + UBSan sweep under clang and gcc is .ci/steps/31-sanitizers.sh)
# Two robots at a time (one process each, two cores); the reports are checked in robot order.
cc="gcc -O2"
logs=$(mktemp -d)
i=0
for r in $robots; do
  (if target/release/armgen check "$r" --states 300 --cc "$cc" --functions all >"$logs/$i.log" 2>&1; then echo 0; else echo 1; fi >"$logs/$i.rc") &
  i=$((i + 1))
  if (( i % 2 == 0 )); then wait; fi
done
wait
i=0
for r in $robots; do
  report=$(cat "$logs/$i.log")
  if [ "$(cat "$logs/$i.rc")" != 0 ]; then
    echo "$report"; echo "armgen check $r --cc \"$cc\" failed"; exit 1
  fi
  c=$(grep -c "^  C .* ok$" <<<"$report" || true)
  [ "$c" -ge 6 ] || { echo "$report"; echo "$r: expected the C rows"; exit 1; }
  for row in "regressor: Y pi" "frame Jacobians" "forward_dynamics_derivatives vs central"; do
    grep -q "$row.* ok$" <<<"$report" || { echo "$report"; echo "$r: no passing row \"$row\""; exit 1; }
  done
  i=$((i + 1))
done
rm -rf "$logs"
lap "$cc: $(wc -w <<<"$robots") robots, every function group, every row ok (C rows included)"
echo "20-buildrs: all passed in $(( $(date +%s) - t0 )) s"
