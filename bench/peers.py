#!/usr/bin/env python3
"""The CasADi side of bench/peers.sh: builds the dynamics of one URDF with urdf2casadi and ADAM
as CasADi SX expressions, has CasADi generate C for them, and writes a harness that calls them.

    python peers.py URDF OUT_DIR JOINT[,JOINT...] GX GY GZ

For each peer (`u2c`: urdf2casadi, serial chains only: the chain from the root link to the last
joint's child, skipped when the joints are not that chain; `adam`: ADAM, any tree) it writes OUT_DIR/<peer>.c and
.h (functions <peer>_id, _m, _c, _g, _fd, _nle) and OUT_DIR/<peer>_harness.c. The joints are
in armgen's order (ADAM takes that list; urdf2casadi's chain order must equal it).

Neither peer has a Coriolis matrix: C = 1/2 (Mdot + N - N^T) with Mdot = dM/dq qd and
N = d(M qd)/dq, CasADi's forward and reverse mode on the peer's own M (the Christoffel matrix,
what armgen computes). ADAM is a floating-base library: the base is fixed by substituting the
identity pose and zero base velocity as constants, and the joint block is taken; its ID is
M qdd + h (ADAM's RNEA takes no acceleration) and its FD is CasADi's symbolic solve of M.
urdf2casadi has RNEA, CRBA, ABA and gravity of its own; its nonlinear effects are its RNEA with
qdd = 0 as constants.
"""
import sys

import casadi as cs
import numpy as np

FUNCTIONS = ["id", "m", "c", "g", "fd", "nle"]


def christoffel(m, q, qd):
    mdot = cs.jtimes(m, q, qd)
    nm = cs.jacobian(cs.mtimes(m, qd), q)
    return 0.5 * (mdot + nm - nm.T)


def u2c_exprs(urdf, joints, gravity):
    from urdf2casadi import urdfparser

    robot = urdfparser.URDFparser()
    robot.from_file(urdf)
    desc = robot.robot_desc
    root = desc.get_root()
    tip = desc.joint_map[joints[-1]].child
    _, names, _, _ = robot.get_joint_info(root, tip)
    if list(names) != joints:
        return None, f"the chain {root} -> {tip} has joints {names}, not armgen's {joints}"
    n = len(joints)
    q, qd, x = cs.SX.sym("q", n), cs.SX.sym("qd", n), cs.SX.sym("x", n)
    m = robot.get_inertia_matrix_crba(root, tip)(q)
    rnea = robot.get_inverse_dynamics_rnea(root, tip, gravity=gravity)
    exprs = {
        "id": rnea(q, qd, x),
        "m": m,
        "c": christoffel(m, q, qd),
        "g": robot.get_gravity_rnea(root, tip, gravity)(q),
        "fd": robot.get_forward_dynamics_aba(root, tip, gravity=gravity)(q, qd, x),
        "nle": rnea(q, qd, cs.SX.zeros(n)),
    }
    return (q, qd, x, exprs), None


def adam_exprs(urdf, joints, gravity):
    from adam.casadi import KinDynComputations

    kd = KinDynComputations(urdf, joints, gravity=np.array(list(gravity) + [0.0, 0.0, 0.0]))
    n = len(joints)
    q, qd, x = cs.SX.sym("q", n), cs.SX.sym("qd", n), cs.SX.sym("x", n)
    base, vb = cs.SX.eye(4), cs.SX.zeros(6)
    m = cs.SX(kd.mass_matrix(base, q))[6:, 6:]
    h = cs.SX(kd.bias_force(base, q, vb, qd))[6:]
    exprs = {
        "id": cs.mtimes(m, x) + h,
        "m": m,
        "c": christoffel(m, q, qd),
        "g": cs.SX(kd.gravity_term(base, q))[6:],
        "fd": cs.solve(m, x - h),
        "nle": h,
    }
    return (q, qd, x, exprs), None


HARNESS = r"""/* bench/peers.sh: harness for the CasADi-generated {peer}.c, written for one run. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "{peer}.h"
#define DOF {n}
static const casadi_real *arg[{sz_arg}];
static casadi_real *res[{sz_res}];
static casadi_int iw[{sz_iw}];
static casadi_real w[{sz_w}];
static double q[16][DOF], qd[16][DOF], x[16][DOF], out[DOF * DOF];
typedef int (*fn)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);
static const fn fns[6] = {{{fns}}};
static const int sizes[6] = {{DOF, DOF * DOF, DOF * DOF, DOF, DOF, DOF}};
static double sink;
static void call(int f, int k) {{
    /* every function takes (q, qd, x); the unused ones are ignored by CasADi */
    arg[0] = q[k]; arg[1] = qd[k]; arg[2] = x[k];
    res[0] = out;
    fns[f](arg, res, iw, w, 0);
    sink += out[0];
}}
int main(int argc, char **argv) {{
    for (int k = 0; k < 16; ++k)
        for (int i = 0; i < DOF; ++i) {{
            q[k][i] = 0.3 * sin(1.0 + k + 2.0 * i);
            qd[k][i] = 0.5 * cos(2.0 + k + 3.0 * i);
            x[k][i] = 0.7 * sin(3.0 + k + 5.0 * i);
        }}
    if (strcmp(argv[1], "print") == 0) {{
        for (int f = 0; f < 6; ++f) {{
            call(f, 0);
            for (int i = 0; i < sizes[f]; ++i) printf("%.17g ", out[i]);
            printf("\n");
        }}
        return 0;
    }}
    int f = atoi(argv[1]);
    long calls = atol(argv[2]);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long c = 0; c < calls; ++c) call(f, (int)(c & 15));
    clock_gettime(CLOCK_MONOTONIC, &t1);
    if (argc > 3) printf("%.1f\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / calls);
    else printf("%g\n", sink);
    return 0;
}}
"""


def write_peer(peer, built, out_dir, n):
    q, qd, x, exprs = built
    fns = []
    for f in FUNCTIONS:
        e = cs.densify(cs.reshape(exprs[f].T, -1, 1)) if f in ("m", "c") else cs.densify(exprs[f])
        fns.append(cs.Function(f"{peer}_{f}", [q, qd, x], [e], {"cse": True}))
    cg = cs.CodeGenerator(f"{peer}.c", {"with_header": True})
    for fn in fns:
        cg.add(fn)
    cg.generate(out_dir + "/")
    sizes = {k: max(max(getattr(fn, "sz_" + k)() for fn in fns), 1) for k in ("arg", "res", "iw", "w")}
    with open(f"{out_dir}/{peer}_harness.c", "w") as h:
        h.write(
            HARNESS.format(
                peer=peer,
                n=n,
                fns=", ".join(f"{peer}_{f}" for f in FUNCTIONS),
                **{"sz_" + k: v for k, v in sizes.items()},
            )
        )
    ops = {f: fn.n_instructions() for f, fn in zip(FUNCTIONS, fns)}
    print(f"{peer}: CasADi instructions per function {ops}", file=sys.stderr)


def main():
    urdf, out_dir, joints = sys.argv[1:4]
    gravity = [float(v) for v in sys.argv[4:7]]
    joints = joints.split(",")
    n = len(joints)
    made = []
    peers = [("u2c", lambda: u2c_exprs(urdf, joints, gravity)), ("adam", lambda: adam_exprs(urdf, joints, gravity))]
    for peer, build in peers:
        try:
            built, why = build()
        except Exception as e:  # a peer that cannot model this robot is reported, not fatal
            built, why = None, f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
        if built is None:
            print(f"{peer}: skipped: {why}", file=sys.stderr)
            continue
        write_peer(peer, built, out_dir, n)
        made.append(peer)
    print(" ".join(made))


if __name__ == "__main__":
    main()
