#!/usr/bin/env bash
# Instructions per call of the generated C of every bundled robot, counted by callgrind
# (deterministic: the same binary on the same inputs gives the same count on any load). The
# robots are those of bench/robots.toml (dynamics, the fused M, C, G, the seed arms'
# controllers), generated into a temporary folder; GEN=DIR measures a folder of that layout
# (src/, c/, bundled.toml) instead.
#
#   bash scripts/callgrind.sh            # N = 1008 (63 passes over the 16 states)
#   N=2000 bash scripts/callgrind.sh     # more calls: the same counts (N is rounded up to a multiple of 16)
#   CC=clang bash scripts/callgrind.sh   # another compiler
#
# Per robot, a harness (written here, compiled with the generated C at $FLAGS, default
# -O3 -march=x86-64-v3; valgrind 3.19 cannot run AVX-512 code, so not -march=native on this
# machine) calls one function N times and then 2N times, cycling over 16 fixed states; the
# instruction count of the whole program (`Collected`) differs by exactly N calls plus N loop
# iterations (about 10 instructions each for loading the state and the loop), so
# (I(2N) - I(N)) / N is the instructions per call. The fused M, C, G entry point is measured for every robot; the full HOFA controller step
# (<name>_hofa_step: input checks, observer, law, saturation, state update) is measured for
# robots whose controller is generated. Without -std=..., gcc compiles in its GNU mode, which
# contracts a*b + c into FMA instructions at x86-64-v3.
#
# Output: a Markdown table on stdout (progress on stderr).
set -euo pipefail
cd "$(dirname "$0")/.."
N=${N:-1008}
# A whole number of passes over the 16 states, so the N extra calls visit each state equally
# often and the result does not depend on N.
N=$(( (N + 15) / 16 * 16 ))
CC=${CC:-gcc}
FLAGS=${FLAGS:--O3 -march=x86-64-v3}
command -v valgrind >/dev/null || { echo "error: valgrind is not installed (apt-get install valgrind)" >&2; exit 1; }
command -v "$CC" >/dev/null || { echo "error: C compiler '$CC' not found (set CC=...)" >&2; exit 1; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
if [ -z "${GEN:-}" ]; then
  GEN=$work/gen
  cargo run -q --release -p armgen-cli -- bundle bench/robots.toml --out "$GEN" >/dev/null
  cp bench/robots.toml "$GEN/bundled.toml"
fi

robots=$(sed -n 's/^name = "\(.*\)"$/\1/p' "$GEN/bundled.toml")
[ -n "$robots" ] || { echo "error: no [[robot]] name in $GEN/bundled.toml" >&2; exit 1; }

# Instructions executed by `valgrind --tool=callgrind BIN ARGS...`.
instructions() {
  valgrind --tool=callgrind --callgrind-out-file="$work/cg.out" "$@" 2>&1 >/dev/null \
    | sed -n 's/^==[0-9]*== Collected : \([0-9]*\)$/\1/p'
}

echo "Instructions per call (callgrind, $CC $FLAGS, (I(2N) - I(N)) / N with N = $N):"
echo
echo "| robot | DOF | ID | M | C | G | FD | M, C, G fused | HOFA step |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|"
for r in $robots; do
  up=$(echo "$r" | tr '[:lower:]' '[:upper:]')
  [ -f "$GEN/c/$r.c" ] || { echo "error: $GEN/c/$r.c is missing" >&2; exit 1; }
  dof=$(sed -n "s/^#define ${up}_DOF \([0-9]*\).*/\1/p" "$GEN/c/$r.h")
  control=0
  dhat=""
  if [ -f "$GEN/c/${r}_control.h" ] && grep -q "${r}_hofa_step(" "$GEN/c/${r}_control.h"; then
    control=1
    # The step's prototype (up to its ';'): does it have the optional d_hat output?
    if sed -n "/${r}_hofa_step(/,/;/p" "$GEN/c/${r}_control.h" | grep -q "d_hat"; then dhat=", d_hat"; fi
  fi
  cat > "$work/harness.c" <<EOF
#include <stdio.h>
#include <stdlib.h>
#include "$r.h"
#if $control
#include "${r}_control.h"
#endif
#define DOF ${up}_DOF
#define K 16
static double q[K][DOF], qd[K][DOF], x[K][DOF];
static double out[DOF * DOF], out_c[DOF * DOF], out_g[DOF];
static double next(unsigned long long *s) {
  *s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
  return (double)(*s >> 11) / 9007199254740992.0 * 2.0 - 1.0; /* [-1, 1) */
}
int main(int argc, char **argv) {
  int f = atoi(argv[1]);
  long n = atol(argv[2]);
  unsigned long long s = 12345;
  for (int k = 0; k < K; k++)
    for (int i = 0; i < DOF; i++) { q[k][i] = 3.0 * next(&s); qd[k][i] = 2.0 * next(&s); x[k][i] = 5.0 * next(&s); }
#if $control
  ${r}_hofa_state st;
  ${r}_hofa_init(&st);
  double d_hat[DOF] = {0.0};
  unsigned status = 0;
#endif
  for (long c = 0; c < n; c++) {
    int k = (int)(c % K);
    switch (f) {
    case 0: ${r}_inverse_dynamics(q[k], qd[k], x[k], out); break;
    case 1: ${r}_mass_matrix(q[k], out); break;
    case 2: ${r}_coriolis_matrix(q[k], qd[k], out); break;
    case 3: ${r}_gravity(q[k], out); break;
    case 4: ${r}_forward_dynamics(q[k], qd[k], x[k], out); break;
    case 5: ${r}_mass_coriolis_gravity(q[k], qd[k], out, out_c, out_g); break;
#if $control
    case 6: status |= ${r}_hofa_step(&st, q[k], qd[k], x[k], qd[k], x[k], out${dhat}); break;
#endif
    default: return 2;
    }
  }
  double sum = 0.0;
  for (int i = 0; i < DOF * DOF; i++) sum += out[i] + out_c[i];
  for (int i = 0; i < DOF; i++) sum += out_g[i];
#if $control
  printf("%g %u %g\n", sum, status, d_hat[0]);
#else
  printf("%g\n", sum);
#endif
  return 0;
}
EOF
  srcs=("$GEN/c/$r.c")
  [ $control = 1 ] && srcs+=("$GEN/c/${r}_control.c")
  # shellcheck disable=SC2086
  "$CC" $FLAGS -I"$GEN/c" "$work/harness.c" "${srcs[@]}" -o "$work/harness" -lm
  row="| $r | $dof |"
  last=5
  [ $control = 1 ] && last=6
  for f in 0 1 2 3 4 5 6; do
    if [ $f -gt $last ]; then row="$row – |"; continue; fi
    echo "  $r: function $f" >&2
    a=$(instructions "$work/harness" $f "$N")
    b=$(instructions "$work/harness" $f $((2 * N)))
    [ -n "$a" ] && [ -n "$b" ] || { echo "error: no callgrind count for $r function $f" >&2; exit 1; }
    row="$row $(( (b - a + N / 2) / N )) |"
  done
  echo "$row"
done
