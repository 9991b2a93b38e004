#!/usr/bin/env bash
# Where the instructions of one robot's generated C go, per function: instructions per call
# (callgrind, one function per run, 16 fixed states cycled as bench/peers.sh), split into the
# function body and the sincos kernel it calls; and, from the object code (objdump), the body's
# arithmetic instructions (an FMA counts once), its stack accesses (spills and reloads of
# temporaries that did not fit in the 16 vector registers) and its stores, against the
# operation count of `armgen stats`.
#
#   bash scripts/breakdown.sh bench/urdf/xarm7.urdf            # armgen's default (snapped)
#   EXACT=1 bash scripts/breakdown.sh bench/urdf/so100.urdf    # every angle as written
#
# Output: a Markdown table on stdout.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# = 1 ] || { echo "usage: $0 ROBOT_FILE" >&2; exit 2; }
CC=${CC:-gcc}
FLAGS=${FLAGS:--O3 -march=native -mno-avx512f}
CALLS=${CALLS:-16000}
command -v valgrind >/dev/null || { echo "error: valgrind is not installed (apt-get install valgrind)" >&2; exit 1; }
command -v objdump >/dev/null || { echo "error: objdump is not installed (apt-get install binutils)" >&2; exit 1; }
exact=()
[ "${EXACT:-0}" = 1 ] && exact=(--exact)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cargo build --release -q -p armgen-cli
armgen=target/release/armgen
"$armgen" generate "$1" --lang c --no-controller "${exact[@]}" --out "$work/gen" >/dev/null 2>&1
"$armgen" stats "$1" "${exact[@]}" --json > "$work/stats.json" 2>/dev/null
h=$(ls "$work/gen"/*.h | grep -v '_f32\.h$' | head -1)
unit=$(basename "$h" .h)
up=$(echo "$unit" | tr '[:lower:]' '[:upper:]')
dof=$(sed -n "s/^#define ${up}_DOF \([0-9]*\).*/\1/p" "$h")
fns=(inverse_dynamics mass_matrix coriolis_matrix gravity forward_dynamics nonlinear_effects)
cat > "$work/h.c" <<EOF
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "$unit.h"
#define DOF $dof
static double q[16][DOF], qd[16][DOF], x[16][DOF], out[DOF * DOF];
int main(int argc, char **argv) {
    int f = atoi(argv[1]);
    long calls = atol(argv[2]);
    double sink = 0.0;
    (void)argc;
    for (int k = 0; k < 16; ++k)
        for (int i = 0; i < DOF; ++i) {
            q[k][i] = 0.3 * sin(1.0 + k + 2.0 * i);
            qd[k][i] = 0.5 * cos(2.0 + k + 3.0 * i);
            x[k][i] = 0.7 * sin(3.0 + k + 5.0 * i);
        }
    for (long c = 0; c < calls; ++c) {
        int k = (int)(c & 15);
        switch (f) {
        case 0: ${unit}_inverse_dynamics(q[k], qd[k], x[k], out); break;
        case 1: ${unit}_mass_matrix(q[k], out); break;
        case 2: ${unit}_coriolis_matrix(q[k], qd[k], out); break;
        case 3: ${unit}_gravity(q[k], out); break;
        case 4: ${unit}_forward_dynamics(q[k], qd[k], x[k], out); break;
        default: ${unit}_nonlinear_effects(q[k], qd[k], out); break;
        }
        sink += out[0];
    }
    printf("%g\n", sink);
    return 0;
}
EOF
# shellcheck disable=SC2086
"$CC" -g $FLAGS -I"$work/gen" "$work/h.c" "$work/gen/$unit.c" -o "$work/h" -lm
objdump -d --no-show-raw-insn "$work/h" > "$work/h.s"
echo "$unit ($dof DOF, $1${exact:+ --exact}), $CC $FLAGS; instructions per call by callgrind ($CALLS calls), static counts of the body's object code:"
echo
echo "| function | ops (armgen stats) | instructions/call | body | sincos kernel | body arithmetic instr. | body stack accesses | body stores |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|"
for i in "${!fns[@]}"; do
  f=${fns[$i]}
  valgrind --tool=callgrind --callgrind-out-file="$work/cg.out" "$work/h" "$i" "$CALLS" >/dev/null 2>&1
  callgrind_annotate "$work/cg.out" > "$work/cg.txt" 2>/dev/null
  total=$(sed -n 's/^ *\([0-9,]*\) .*PROGRAM TOTALS.*/\1/p' "$work/cg.txt" | tr -d ,)
  # Function lines of the profile: "N (P%)  file:function [binary]".
  body=$(grep -E "^ *[0-9,]+ \([ 0-9.]+%\)  [^ ]*:${unit}_${f}(\.[a-z0-9.]*)? \[" "$work/cg.txt" | head -1 | awk '{print $1}' | tr -d ,)
  trig=$(grep -E "^ *[0-9,]+ \([ 0-9.]+%\)  [^ ]*:${unit}_sincos[a-z0-9_.]* \[" "$work/cg.txt" | awk '{gsub(",", "", $1); s += $1} END {print s + 0}')
  ops=$(python3 -c "import json; print(next(x['total'] for x in json.load(open('$work/stats.json'))['functions'] if x['name'] == '$f'))")
  awk "/<${unit}_${f}>:/,/^\$/" "$work/h.s" > "$work/f.s"
  arith=$(grep -cE $'\t''v(add|sub|mul|div|fmadd|fmsub|fnmadd|fnmsub|sqrt)[0-9]*[sp]d' "$work/f.s" || true)
  stack=$(grep -cE '\((%rsp|%rbp)\)' "$work/f.s" || true)
  stores=$(grep -cE $'\t''v?mov[a-z]*[ \t]+%[xy]mm[0-9]+,.*\(' "$work/f.s" || true)
  per() { python3 -c "print(round($1 / $CALLS))"; }
  echo "| $f | $ops | $(per "$total") | $(per "${body:-0}") | $(per "$trig") | $arith | $stack | $stores |"
done
