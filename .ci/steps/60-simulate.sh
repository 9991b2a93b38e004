#!/usr/bin/env bash
# `armgen simulate` (default: the seed experiment) runs and writes its files: CSV, Markdown
# table with one row per controller, and every plot as SVG and PNG.
set -euo pipefail
out=target/ci-simulate
rm -rf "$out"
# Release: the test step already built the release armgen, so nothing is recompiled here.
cargo run -q --release -p armgen-cli -- simulate --out "$out" > /dev/null
for f in simulate.csv simulate.md; do test -s "$out/$f"; done
for p in tracking error error-norm disturbance observer-error torques; do
  test -s "$out/$p.svg"
  test -s "$out/$p.png"
done
test "$(grep -cE '^\| (HOFA\+NDO|computed torque|PD|backstepping) \|' "$out/simulate.md")" -eq 4
test "$(wc -l < "$out/simulate.csv")" -eq $((4 * 5001 + 1))
echo "simulate: ok"
