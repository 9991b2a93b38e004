#!/usr/bin/env bash
# Derivatives of the dynamics: armgen's generated C against Pinocchio's analytical derivatives
# (Carpentier & Mansard, RSS 2018: computeRNEADerivatives, computeABADerivatives), measured in
# one run on UR5 and Panda: operation counts of the generated functions (armgen stats) and
# instructions per call counted by callgrind for both.
#
#   bash bench/derivatives.sh                 # N = 512 calls (and 2N), 16 states cycled
#   CC=clang CXX=clang++ bash bench/derivatives.sh
#
# Instructions per call are (I(2N) - I(N)) / N of the whole program, as scripts/callgrind.sh
# does: start-up, model loading and the first N calls cancel. Both sides are compiled at $FLAGS
# (default -O3 -march=x86-64-v3 -DNDEBUG). Pinocchio is the C++ library of the Python package
# of .ci/pip-requirements.txt (its headers and libraries live in the cmeel prefix); Eigen's
# headers come from the system (libeigen3-dev) or EIGEN_INCLUDE. The armgen functions are the
# generated `<robot>_inverse_dynamics_derivatives` (dtau/dq, dtau/dqd) and
# `<robot>_forward_dynamics_derivatives` (dqdd/dq, dqdd/dqd and M^-1); Pinocchio's
# computeABADerivatives also returns all three.
#
# Output: a Markdown table on stdout (progress on stderr).
set -euo pipefail
cd "$(dirname "$0")/.."
N=${N:-512}
N=$(( (N + 15) / 16 * 16 ))
CC=${CC:-gcc}
CXX=${CXX:-g++}
FLAGS=${FLAGS:--O3 -march=x86-64-v3 -DNDEBUG}
command -v valgrind >/dev/null || { echo "error: valgrind is not installed (apt-get install valgrind)" >&2; exit 1; }
command -v "$CC" >/dev/null || { echo "error: C compiler '$CC' not found (set CC=...)" >&2; exit 1; }
command -v "$CXX" >/dev/null || { echo "error: C++ compiler '$CXX' not found (set CXX=...)" >&2; exit 1; }
PREFIX=$(python3 -c 'import os, pinocchio; print(os.path.realpath(os.path.join(os.path.dirname(pinocchio.__file__), "../../../..")))') \
  || { echo "error: python3 cannot import pinocchio (pip install -r .ci/pip-requirements.txt)" >&2; exit 1; }
[ -f "$PREFIX/include/pinocchio/algorithm/rnea-derivatives.hpp" ] \
  || { echo "error: no Pinocchio headers under $PREFIX/include" >&2; exit 1; }
EIGEN=${EIGEN_INCLUDE:-/usr/include/eigen3}
[ -f "$EIGEN/Eigen/Core" ] || { echo "error: Eigen headers not found in $EIGEN (apt-get install libeigen3-dev, or set EIGEN_INCLUDE)" >&2; exit 1; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "building armgen..." >&2
cargo build --release -q -p armgen-cli
armgen=target/release/armgen

instructions() {
  valgrind --tool=callgrind --callgrind-out-file="$work/cg.out" "$@" 2>&1 >/dev/null \
    | sed -n 's/^==[0-9]*== Collected : \([0-9]*\)$/\1/p'
}
per_call() { # BIN ARGS...: instructions per call
  local a b
  a=$(instructions "$@" "$N")
  b=$(instructions "$@" $((2 * N)))
  echo $(( (b - a) / N ))
}

# The Pinocchio harness: argv = model file, rnea|aba, calls. The model is built from the URDF by
# Pinocchio's Python parser and saved with its own serialization (the pip package ships no
# urdfdom headers for the C++ parser).
cat > "$work/pin.cpp" <<'EOF'
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/aba-derivatives.hpp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>
int main(int argc, char **argv) {
  pinocchio::Model model;
  model.loadFromBinary(argv[1]);
  pinocchio::Data data(model);
  const bool rnea = std::strcmp(argv[2], "rnea") == 0;
  const long calls = std::atol(argv[3]);
  std::vector<Eigen::VectorXd> q, v, a;
  for (int k = 0; k < 16; ++k) {
    Eigen::VectorXd x(model.nv), y(model.nv), z(model.nv);
    for (int i = 0; i < model.nv; ++i) {
      x[i] = 0.3 * std::sin(1.0 + k + 2.0 * i);
      y[i] = 0.5 * std::cos(2.0 + k + 3.0 * i);
      z[i] = 0.7 * std::sin(3.0 + k + 5.0 * i);
    }
    q.push_back(x); v.push_back(y); a.push_back(z);
  }
  double sink = 0.0;
  for (long c = 0; c < calls; ++c) {
    const int k = (int)(c & 15);
    if (rnea) {
      pinocchio::computeRNEADerivatives(model, data, q[k], v[k], a[k]);
      sink += data.dtau_dq(0, 0) + data.dtau_dv(0, 0);
    } else {
      pinocchio::computeABADerivatives(model, data, q[k], v[k], a[k]);
      sink += data.ddq_dq(0, 0) + data.ddq_dv(0, 0) + data.Minv(0, 0);
    }
  }
  std::printf("%g\n", sink);
  return 0;
}
EOF
# The definitions Pinocchio's CMake config exports to its users. Without
# PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION the algorithms are instantiated in the harness, so both
# sides are compiled with the same compiler and flags.
PIN_DEFS="-DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12"
echo "compiling the Pinocchio harness..." >&2
# shellcheck disable=SC2086
"$CXX" -std=c++17 $FLAGS $PIN_DEFS -I"$PREFIX/include" -I"$EIGEN" "$work/pin.cpp" -o "$work/pin" \
  -L"$PREFIX/lib" -Wl,-rpath,"$PREFIX/lib" -lpinocchio_default -lboost_serialization 2>"$work/pin.log" \
  || { cat "$work/pin.log" >&2; echo "error: the Pinocchio harness did not compile" >&2; exit 1; }

echo "| robot | DOF | function | armgen ops | armgen instr/call | Pinocchio instr/call | Pinocchio / armgen |"
echo "|---|---:|---|---:|---:|---:|---:|"
for urdf in urdf/ur5.urdf urdf/panda.urdf; do
  r=$(basename "$urdf" .urdf)
  echo "$r: generating and compiling..." >&2
  "$armgen" generate "$urdf" --lang c --no-controller --functions dynamics,derivatives --exact --out "$work/$r" >/dev/null 2>&1
  "$armgen" stats "$urdf" --exact --json > "$work/$r.json" 2>/dev/null
  python3 -c "import pinocchio as pin; pin.buildModelFromUrdf('$urdf').saveToBinary('$work/$r.pin')"
  dof=$(sed -n "s/^#define $(echo "$r" | tr '[:lower:]' '[:upper:]')_DOF \([0-9]*\).*/\1/p" "$work/$r/$r.h")
  for f in inverse_dynamics_derivatives forward_dynamics_derivatives; do
    if [ $f = inverse_dynamics_derivatives ]; then outs="double o1[$dof * $dof], o2[$dof * $dof];"; args="o1, o2"; in3=qdd; pin=rnea; label="RNEA derivatives"
    else outs="double o1[$dof * $dof], o2[$dof * $dof], o3[$dof * $dof];"; args="o1, o2, o3"; in3=tau; pin=aba; label="ABA derivatives"; fi
    cat > "$work/h.c" <<EOF
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "$r.h"
int main(int argc, char **argv) {
    long calls = atol(argv[argc - 1]);
    double q[16][$dof], qd[16][$dof], x[16][$dof];
    for (int k = 0; k < 16; ++k)
        for (int i = 0; i < $dof; ++i) {
            q[k][i] = 0.3 * sin(1.0 + k + 2.0 * i);
            qd[k][i] = 0.5 * cos(2.0 + k + 3.0 * i);
            x[k][i] = 0.7 * sin(3.0 + k + 5.0 * i);
        }
    $outs
    double sink = 0.0;
    for (long c = 0; c < calls; ++c) {
        int k = (int)(c & 15);
        ${r}_$f(q[k], qd[k], x[k], $args);
        sink += o1[0] + o2[0];
    }
    printf("%g\n", sink);
    return 0;
}
EOF
    # shellcheck disable=SC2086
    "$CC" $FLAGS -I"$work/$r" "$work/h.c" "$work/$r/$r.c" -o "$work/$r-$f" -lm
    ours=$(per_call "$work/$r-$f")
    theirs=$(per_call "$work/pin" "$work/$r.pin" "$pin")
    ops=$(python3 -c "import json,sys; s=json.load(open('$work/$r.json')); print(next(f['total'] for f in s['functions'] if f['name']=='$f'))")
    ratio=$(python3 -c "print(f'{$theirs / $ours:.2f}')")
    echo "| $r | $dof | $f vs $label | $ops | $ours | $theirs | $ratio |"
  done
done
