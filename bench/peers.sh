#!/usr/bin/env bash
# armgen's generated C against its peers, measured in one run: Pinocchio (the C++ library of the
# Python package of .ci/pip-requirements.txt, headers from its cmeel prefix, as
# bench/derivatives.sh) and the C that CasADi generates from urdf2casadi and ADAM models of the
# same URDF (bench/peers.py). Functions: inverse dynamics, mass matrix, Coriolis matrix, gravity,
# forward dynamics and the nonlinear effects C q̇ + G.
#
#   bash bench/peers.sh                         # every robot below
#   ROBOTS="ur5 xarm7" bash bench/peers.sh      # some of them
#   N=1024 TIME_CALLS=1000000 bash bench/peers.sh
#
# Instructions per call are (I(2N) - I(N)) / N of the whole program, counted by callgrind, as
# scripts/callgrind.sh does (start-up, model loading and the first N calls cancel), over 16
# fixed states q_i = 0.3 sin(1 + k + 2i), q̇_i = 0.5 cos(2 + k + 3i), x_i = 0.7 sin(3 + k + 5i)
# (x is q̈ or τ). Every side is compiled with $FLAGS (default -O3 -march=native -mno-avx512f:
# valgrind 3.19 cannot run AVX-512 code). armgen is generated as its users get it by default:
# angles within 1e-5 rad of a right angle snapped to it (it warns), which makes the constant
# rotations sparse; the peers take every angle as written. For a robot where armgen snapped
# something, a second row "(exact)" gives armgen generated with --exact (every angle as
# written) against the same peer counts. The peers' Coriolis matrices are CasADi's derivatives of their
# own M (neither offers one); see bench/peers.py.
#
# The AVX-512 table times armgen and Pinocchio (wall clock, ns per call, TIME_CALLS calls, best
# of 3) built with $FLAGS and with $FLAGS512 (default -O3 -march=native), in the same run.
#
# Before measuring, the outputs of every implementation on one state are compared with those of
# armgen --exact (stderr; a difference above 1e-6 relative is marked in the table with *), and
# the snapped armgen with the exact one (stderr). The Pinocchio harness takes armgen's joint
# order and states (mapped onto Pinocchio's order, a continuous joint's angle as its cos and sin),
# so every robot is compared, trees and continuous joints included. Every side reads the URDF
# without its joints' <dynamics> (damping, friction): the peers' functions are rigid-body only.
#
# The peers are installed in a virtual environment ($BENCH_VENV, default
# ~/.cache/armgen-bench-venv): casadi, urdf_parser_py, adam-robotics 0.5 and urdf2casadi 1.2
# (the last without its pinned dependencies, casadi 3.5.5 and numpy < 2, which do not install
# beside the others; it runs on the current casadi).
#
# Output: Markdown tables on stdout (progress on stderr). Not run in CI.
set -euo pipefail
cd "$(dirname "$0")/.."
N=${N:-512}
N=$(( (N + 15) / 16 * 16 ))
TIME_CALLS=${TIME_CALLS:-200000}
CC=${CC:-gcc}
CXX=${CXX:-g++}
FLAGS=${FLAGS:--O3 -march=native -mno-avx512f}
FLAGS512=${FLAGS512:--O3 -march=native}
GRAVITY="0 0 -9.81"
ROBOTS=${ROBOTS:-"ur5 so100 xarm7 panda9 planar2 sagittarius_urdf panda a1 features"}
urdf_of() {
  case $1 in
    ur5) echo urdf/ur5.urdf ;;
    so100) echo bench/urdf/so100.urdf ;;
    xarm7) echo bench/urdf/xarm7.urdf ;;
    panda9) echo bench/urdf/panda9.urdf ;;
    planar2) echo urdf/planar2.urdf ;;
    sagittarius_urdf) echo urdf/sagittarius.urdf ;;
    panda) echo urdf/panda.urdf ;;
    a1) echo urdf/quadruped_a1.urdf ;;
    features) echo urdf/features.urdf ;;
    *) echo "error: unknown robot '$1' (known: ur5 so100 xarm7 panda9 planar2 sagittarius_urdf panda a1 features)" >&2; exit 1 ;;
  esac
}
command -v valgrind >/dev/null || { echo "error: valgrind is not installed (apt-get install valgrind)" >&2; exit 1; }
command -v "$CC" >/dev/null || { echo "error: C compiler '$CC' not found (set CC=...)" >&2; exit 1; }
command -v "$CXX" >/dev/null || { echo "error: C++ compiler '$CXX' not found (set CXX=...)" >&2; exit 1; }
PREFIX=$(python3 -c 'import os, pinocchio; print(os.path.realpath(os.path.join(os.path.dirname(pinocchio.__file__), "../../../..")))') \
  || { echo "error: python3 cannot import pinocchio (pip install -r .ci/pip-requirements.txt)" >&2; exit 1; }
[ -f "$PREFIX/include/pinocchio/algorithm/rnea.hpp" ] || { echo "error: no Pinocchio headers under $PREFIX/include" >&2; exit 1; }
EIGEN=${EIGEN_INCLUDE:-/usr/include/eigen3}
[ -f "$EIGEN/Eigen/Core" ] || { echo "error: Eigen headers not found in $EIGEN (apt-get install libeigen3-dev, or set EIGEN_INCLUDE)" >&2; exit 1; }

VENV=${BENCH_VENV:-$HOME/.cache/armgen-bench-venv}
if ! "$VENV/bin/python" -c 'import casadi, adam, urdf2casadi' 2>/dev/null; then
  echo "installing the CasADi peers into $VENV..." >&2
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q casadi urdf_parser_py "adam-robotics[casadi]==0.5.0" >&2
  "$VENV/bin/pip" install -q --no-deps urdf2casadi==1.2.0 >&2
fi
PY="$VENV/bin/python"

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# ARMGEN=path uses that armgen binary instead of building this checkout's.
if [ -n "${ARMGEN:-}" ]; then
  armgen=$ARMGEN
else
  echo "building armgen..." >&2
  cargo build --release -q -p armgen-cli
  armgen=target/release/armgen
fi

instructions() {
  valgrind --tool=callgrind --callgrind-out-file="$work/cg.out" "$@" 2>&1 >/dev/null \
    | sed -n 's/^==[0-9]*== Collected : \([0-9]*\)$/\1/p'
}
per_call() { # BIN ARGS...: instructions per call of function ARGS
  local a b
  a=$(instructions "$@" "$N")
  b=$(instructions "$@" $((2 * N)))
  [ -n "$a" ] && [ -n "$b" ] || { echo "error: no callgrind count for $*" >&2; exit 1; }
  echo $(( (b - a + N / 2) / N ))
}
best_time() { # BIN F: ns per call, best of 3
  local best="" t
  for _ in 1 2 3; do
    t=$("$@" "$TIME_CALLS" time)
    best=$(python3 -c "print(min(float('$t'), float('${best:-inf}')))")
  done
  echo "$best"
}

# The Pinocchio harness: argv = model file, function (0-5) or "print", calls. The model is built
# from the URDF by Pinocchio's Python parser and saved with its own serialization (the pip
# package ships no urdfdom headers for the C++ parser).
cat > "$work/pin.cpp" <<'EOF'
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>
int main(int argc, char **argv) {
  pinocchio::Model model;
  model.loadFromBinary(argv[1]);
  pinocchio::Data data(model);
  // argv[1].map: for armgen's joint i (line i), Pinocchio's idx_q, idx_v and nq. The states are
  // armgen's, joint by joint; a continuous joint's angle becomes (cos, sin).
  std::vector<int> iq(model.nv), iv(model.nv), nq(model.nv);
  FILE *map = std::fopen((std::string(argv[1]) + ".map").c_str(), "r");
  for (int i = 0; i < model.nv; ++i)
    if (!map || std::fscanf(map, "%d %d %d", &iq[i], &iv[i], &nq[i]) != 3) { std::fprintf(stderr, "bad joint map\n"); return 1; }
  std::fclose(map);
  std::vector<Eigen::VectorXd> q, v, a;
  for (int k = 0; k < 16; ++k) {
    Eigen::VectorXd x(model.nq), y(model.nv), z(model.nv);
    for (int i = 0; i < model.nv; ++i) {
      const double th = 0.3 * std::sin(1.0 + k + 2.0 * i);
      if (nq[i] == 2) { x[iq[i]] = std::cos(th); x[iq[i] + 1] = std::sin(th); }
      else x[iq[i]] = th;
      y[iv[i]] = 0.5 * std::cos(2.0 + k + 3.0 * i);
      z[iv[i]] = 0.7 * std::sin(3.0 + k + 5.0 * i);
    }
    q.push_back(x); v.push_back(y); a.push_back(z);
  }
  auto call = [&](int f, int k) -> double {
    switch (f) {
    case 0: return pinocchio::rnea(model, data, q[k], v[k], a[k])[0];
    case 1: return pinocchio::crba(model, data, q[k])(0, 0);
    case 2: return pinocchio::computeCoriolisMatrix(model, data, q[k], v[k])(0, 0);
    case 3: return pinocchio::computeGeneralizedGravity(model, data, q[k])[0];
    case 4: return pinocchio::aba(model, data, q[k], v[k], a[k])[0];
    default: return pinocchio::nonLinearEffects(model, data, q[k], v[k])[0];
    }
  };
  if (std::strcmp(argv[2], "print") == 0) {
    for (int f = 0; f < 6; ++f) {
      call(f, 0);
      Eigen::MatrixXd out;
      switch (f) {
      case 0: out = data.tau; break;
      case 1: out = data.M; out.triangularView<Eigen::StrictlyLower>() = out.transpose(); break;
      case 2: out = data.C; break;
      case 3: out = data.g; break;
      case 4: out = data.ddq; break;
      default: out = data.nle; break;
      }
      // In armgen's joint order, matrices row-major.
      for (int i = 0; i < model.nv; ++i)
        if (out.cols() == 1) std::printf("%.17g ", out(iv[i], 0));
        else for (int j = 0; j < model.nv; ++j) std::printf("%.17g ", out(iv[i], iv[j]));
      std::printf("\n");
    }
    return 0;
  }
  const int f = std::atoi(argv[2]);
  const long calls = std::atol(argv[3]);
  double sink = 0.0;
  std::timespec t0, t1;
  std::timespec_get(&t0, TIME_UTC);
  for (long c = 0; c < calls; ++c) sink += call(f, (int)(c & 15));
  std::timespec_get(&t1, TIME_UTC);
  if (argc > 4) std::printf("%.1f\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / calls);
  else std::printf("%g\n", sink);
  return 0;
}
EOF
# The definitions Pinocchio's CMake config exports to its users; without
# PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION the algorithms are instantiated in the harness, so both
# sides are compiled with the same compiler and flags.
PIN_DEFS="-DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 -DNDEBUG"
for v in avx2 avx512; do
  if [ $v = avx2 ]; then fl=$FLAGS; else fl=$FLAGS512; fi
  echo "compiling the Pinocchio harness ($fl)..." >&2
  # shellcheck disable=SC2086
  "$CXX" -std=c++17 $fl $PIN_DEFS -I"$PREFIX/include" -I"$EIGEN" "$work/pin.cpp" -o "$work/pin-$v" \
    -L"$PREFIX/lib" -Wl,-rpath,"$PREFIX/lib" -lpinocchio_default -lboost_serialization 2>"$work/pin.log" \
    || { cat "$work/pin.log" >&2; echo "error: the Pinocchio harness did not compile" >&2; exit 1; }
done

# Compares the "print" outputs (one line per function) of $2 with armgen's $1; prints the
# largest relative difference (relative to each output's largest entry).
compare() {
  python3 - "$1" "$2" <<'EOF'
import sys
a = [list(map(float, l.split())) for l in open(sys.argv[1]) if l.strip()]
b = [list(map(float, l.split())) for l in open(sys.argv[2]) if l.strip()]
worst = 0.0
for x, y in zip(a, b):
    if len(x) != len(y):
        worst = float("inf"); break
    scale = max(1e-300, max(abs(v) for v in x))
    worst = max(worst, max(abs(u - v) for u, v in zip(x, y)) / scale)
print(f"{worst:.1e}" if len(a) == len(b) == 6 else "inf")
EOF
}

names=(ID M "C matrix" G FD "C qd + G")
echo "Instructions per call (callgrind, $CC/$CXX $FLAGS, (I(2N) - I(N)) / N with N = $N); functions: ID / M / C matrix / G / FD / nonlinear effects C q̇ + G:"
echo
echo "| robot | DOF | armgen | CasADi (best of urdf2casadi, ADAM) | Pinocchio | Pinocchio / armgen | CasADi / armgen |"
echo "|---|---:|---:|---:|---:|---:|---:|"
timing_rows=()
for r in $ROBOTS; do
  urdf=$(urdf_of "$r")
  # The peers' functions are rigid-body dynamics only (Pinocchio's rnea, aba and nonLinearEffects
  # and the CasADi models ignore a joint's <dynamics>); armgen adds the damping and Coulomb
  # friction they declare to ID, FD and C q̇ + G. Every side reads a copy without them, so all
  # compute the same functions.
  if grep -q "<dynamics" "$urdf"; then
    python3 - "$urdf" "$work/$r.urdf" <<'EOF2'
import re, sys
text = open(sys.argv[1]).read()
open(sys.argv[2], "w").write(re.sub(r"<dynamics\b[^>]*/>", "", text))
EOF2
    echo "$r: <dynamics> (damping, friction) removed from $urdf for every side" >&2
    urdf=$work/$r.urdf
  fi
  echo "$r: generating ($urdf)..." >&2
  rm -rf "$work/gen" "$work/gen-exact"
  "$armgen" generate "$urdf" --lang c --no-controller --out "$work/gen" >/dev/null 2>"$work/gen.log" \
    || { cat "$work/gen.log" >&2; exit 1; }
  "$armgen" generate "$urdf" --lang c --no-controller --exact --out "$work/gen-exact" >/dev/null 2>"$work/gen-exact.log" \
    || { cat "$work/gen-exact.log" >&2; exit 1; }
  snapped=0
  if grep -q "snapped" "$work/gen.log"; then snapped=1; sed 's/^/  /' "$work/gen.log" >&2; fi
  h=$(ls "$work/gen"/*.h | grep -v '_f32\.h$' | head -1)
  unit=$(basename "$h" .h)
  up=$(echo "$unit" | tr '[:lower:]' '[:upper:]')
  dof=$(sed -n "s/^#define ${up}_DOF \([0-9]*\).*/\1/p" "$h")
  cat > "$work/armgen.c" <<EOF
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "$unit.h"
#define DOF $dof
static double q[16][DOF], qd[16][DOF], x[16][DOF], out[DOF * DOF];
static void call(int f, int k) {
    switch (f) {
    case 0: ${unit}_inverse_dynamics(q[k], qd[k], x[k], out); break;
    case 1: ${unit}_mass_matrix(q[k], out); break;
    case 2: ${unit}_coriolis_matrix(q[k], qd[k], out); break;
    case 3: ${unit}_gravity(q[k], out); break;
    case 4: ${unit}_forward_dynamics(q[k], qd[k], x[k], out); break;
    default: ${unit}_nonlinear_effects(q[k], qd[k], out); break;
    }
}
int main(int argc, char **argv) {
    static const int sizes[6] = {DOF, DOF * DOF, DOF * DOF, DOF, DOF, DOF};
    for (int k = 0; k < 16; ++k)
        for (int i = 0; i < DOF; ++i) {
            q[k][i] = 0.3 * sin(1.0 + k + 2.0 * i);
            qd[k][i] = 0.5 * cos(2.0 + k + 3.0 * i);
            x[k][i] = 0.7 * sin(3.0 + k + 5.0 * i);
        }
    if (strcmp(argv[1], "names") == 0) {
        for (int i = 0; i < DOF; ++i) printf(i ? ",%s" : "%s", ${unit}_joint_names[i]);
        printf("\n");
        return 0;
    }
    if (strcmp(argv[1], "print") == 0) {
        for (int f = 0; f < 6; ++f) {
            call(f, 0);
            for (int i = 0; i < sizes[f]; ++i) printf("%.17g ", out[i]);
            printf("\n");
        }
        return 0;
    }
    int f = atoi(argv[1]);
    long calls = atol(argv[2]);
    double sink = 0.0;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long c = 0; c < calls; ++c) { call(f, (int)(c & 15)); sink += out[0]; }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    if (argc > 3) printf("%.1f\n", ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) / (double)calls);
    else printf("%g\n", sink);
    return 0;
}
EOF
  for v in avx2 avx512; do
    if [ $v = avx2 ]; then fl=$FLAGS; else fl=$FLAGS512; fi
    # shellcheck disable=SC2086
    "$CC" $fl -I"$work/gen" "$work/armgen.c" "$work/gen/$unit.c" -o "$work/armgen-$v" -lm
  done
  # shellcheck disable=SC2086
  "$CC" $FLAGS -I"$work/gen-exact" "$work/armgen.c" "$work/gen-exact/$unit.c" -o "$work/armgen-exact" -lm
  joints=$("$work/armgen-avx2" names)
  python3 - "$urdf" "$work/$r.pin" "$joints" $GRAVITY <<'EOF'
import sys, pinocchio as pin
m = pin.buildModelFromUrdf(sys.argv[1])
m.gravity.linear[:] = [float(v) for v in sys.argv[4:7]]
m.saveToBinary(sys.argv[2])
# For each of armgen's joints, in its order: Pinocchio's idx_q, idx_v and nq (2 for a continuous
# joint, whose configuration is (cos θ, sin θ)).
names = list(m.names)
rows = []
for j in sys.argv[3].split(","):
    if j not in names or m.joints[names.index(j)].nv != 1:
        sys.exit(f"error: {sys.argv[1]}: joint {j} is not a 1-DOF joint of Pinocchio's model")
    jm = m.joints[names.index(j)]
    rows.append(f"{jm.idx_q} {jm.idx_v} {jm.nq}")
if len(rows) != m.nv:
    sys.exit(f"error: {sys.argv[1]}: Pinocchio's model has nv = {m.nv}, armgen {len(rows)} joints")
if names[1:] != sys.argv[3].split(","):
    print(f"note: Pinocchio orders the joints {names[1:]}; the harness maps armgen's order onto it", file=sys.stderr)
if m.nq != m.nv:
    print(f"note: Pinocchio's model has nq = {m.nq} (continuous joints as cos, sin); the harness maps angles onto it", file=sys.stderr)
open(sys.argv[2] + ".map", "w").write("\n".join(rows) + "\n")
EOF
  rm -rf "$work/peers" && mkdir -p "$work/peers"
  # shellcheck disable=SC2086
  peers=$("$PY" bench/peers.py "$urdf" "$work/peers" "$joints" $GRAVITY)
  "$work/armgen-exact" print > "$work/armgen.out"
  if [ $snapped = 1 ]; then
    "$work/armgen-avx2" print > "$work/armgen-snapped.out"
    echo "$r: armgen (snapped) vs armgen --exact, largest relative difference $(compare "$work/armgen.out" "$work/armgen-snapped.out")" >&2
  fi
  "$work/pin-avx2" "$work/$r.pin" print > "$work/pin.out"
  mark_pin=""
  d=$(compare "$work/armgen.out" "$work/pin.out")
  echo "$r: Pinocchio vs armgen, largest relative difference $d" >&2
  python3 -c "import sys; sys.exit(0 if float('$d') <= 1e-6 else 1)" || mark_pin="*"
  for p in $peers; do
    # shellcheck disable=SC2086
    "$CC" $FLAGS -I"$work/peers" "$work/peers/${p}_harness.c" "$work/peers/$p.c" -o "$work/$p" -lm
    "$work/$p" print > "$work/$p.out"
    d=$(compare "$work/armgen.out" "$work/$p.out")
    echo "$r: $p vs armgen, largest relative difference $d" >&2
    python3 -c "import sys; sys.exit(0 if float('$d') <= 1e-6 else 1)" || echo "*" > "$work/$p.mark"
  done
  ours=() exact=() theirs=() cas=() cas_who=()
  for f in 0 1 2 3 4 5; do
    echo "  $r: ${names[$f]}" >&2
    ours+=("$(per_call "$work/armgen-avx2" $f)")
    if [ $snapped = 1 ]; then exact+=("$(per_call "$work/armgen-exact" $f)"); fi
    theirs+=("$(per_call "$work/pin-avx2" "$work/$r.pin" $f)")
    best="" who="–"
    for p in $peers; do
      c=$(per_call "$work/$p" $f)
      if [ -z "$best" ] || [ "$c" -lt "$best" ]; then best=$c; who=$p; fi
    done
    cas+=("${best:-–}") cas_who+=("$who")
  done
  join() { local IFS=/; echo "$*" | sed 's|/| / |g'; }
  ratio() { # A B...: A_i / B_i
    python3 -c "
import sys
a, b = sys.argv[1].split(), sys.argv[2].split()
print(' / '.join('–' if x == '–' or y == '–' else f'{float(x) / float(y):.1f}' for x, y in zip(a, b)))" "$1" "$2"
  }
  cmark=""
  for p in $peers; do [ -f "$work/$p.mark" ] && cmark="*"; done
  casadi_col="–"
  [ -n "$peers" ] && casadi_col="$(join "${cas[@]}")$cmark ($(join "${cas_who[@]}"))"
  echo "| $r | $dof | $(join "${ours[@]}") | $casadi_col | $(join "${theirs[@]}")$mark_pin | $(ratio "${theirs[*]}" "${ours[*]}") | $(ratio "${cas[*]}" "${ours[*]}") |"
  if [ $snapped = 1 ]; then
    echo "| $r (exact) | $dof | $(join "${exact[@]}") | same | same | $(ratio "${theirs[*]}" "${exact[*]}") | $(ratio "${cas[*]}" "${exact[*]}") |"
  fi
  # Wall-clock timing, AVX2 and AVX-512 builds of both, in this run.
  row="| $r |"
  for f in 0 1 2 3 4 5; do
    a2=$(best_time "$work/armgen-avx2" $f)
    a5=$(best_time "$work/armgen-avx512" $f)
    p2=$(best_time "$work/pin-avx2" "$work/$r.pin" $f)
    p5=$(best_time "$work/pin-avx512" "$work/$r.pin" $f)
    row="$row $a2 / $a5 | $p2 / $p5 |"
  done
  timing_rows+=("$row")
  rm -f "$work"/*.mark
done
echo
echo "(* : outputs differ from armgen's by more than 1e-6 relative on the printed state; see stderr.)"
echo
echo "Wall clock, ns per call, best of 3 runs of $TIME_CALLS calls: AVX2 build ($FLAGS) / AVX-512 build ($FLAGS512):"
echo
echo "| robot | ID armgen | ID Pinocchio | M armgen | M Pinocchio | C armgen | C Pinocchio | G armgen | G Pinocchio | FD armgen | FD Pinocchio | C qd + G armgen | C qd + G Pinocchio |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
for row in "${timing_rows[@]}"; do echo "$row"; done
