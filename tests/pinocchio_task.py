#!/usr/bin/env python3
"""Pinocchio's task-space kinematics and dynamics derivatives, for tests/task_space.rs.

Usage: pinocchio_task.py ROBOT.urdf FRAME < states
Each input line holds 4*n numbers: q, qd, qdd, tau. Each output line holds, row-major:
pose (16), LOCAL_WORLD_ALIGNED frame Jacobian (6 n), classical frame acceleration at qdd = 0
(6: linear, angular), dtau_dq, dtau_dqd (computeRNEADerivatives at q, qd, qdd), dqdd_dq,
dqdd_dqd, Minv (computeABADerivatives at q, qd, tau; Minv symmetrised from its upper triangle).
The first line printed is the joint names, space-separated.
"""
import sys

try:
    import numpy as np
    import pinocchio as pin
except ImportError as e:  # the caller fails with this message
    sys.exit(f"pinocchio_task.py: cannot import pinocchio/numpy ({e}); pip install -r .ci/pip-requirements.txt")


def main():
    urdf, frame = sys.argv[1], sys.argv[2]
    model = pin.buildModelFromUrdf(urdf)
    if model.nq != model.nv:
        sys.exit("pinocchio_task.py: continuous joints (nq != nv) are not supported by this script")
    data = model.createData()
    n = model.nv
    fid = model.getFrameId(frame)
    if fid >= model.nframes:
        sys.exit(f"pinocchio_task.py: no frame {frame}")
    print(" ".join(model.names[1:]))
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for line in sys.stdin:
        x = np.array([float(t) for t in line.split()])
        if x.size == 0:
            continue
        q, qd, qdd, tau = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:4 * n]
        pin.forwardKinematics(model, data, q, qd, np.zeros(n))
        pin.updateFramePlacements(model, data)
        pose = data.oMf[fid].homogeneous
        acc = pin.getFrameClassicalAcceleration(model, data, fid, lwa)
        pin.computeJointJacobians(model, data, q)
        jac = pin.getFrameJacobian(model, data, fid, lwa)
        pin.computeRNEADerivatives(model, data, q, qd, qdd)
        dtau_dq, dtau_dv = data.dtau_dq.copy(), data.dtau_dv.copy()
        pin.computeABADerivatives(model, data, q, qd, tau)
        minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
        parts = [pose, jac, np.concatenate([acc.linear, acc.angular]), dtau_dq, dtau_dv, data.ddq_dq, data.ddq_dv, minv]
        print(" ".join(repr(float(v)) for p in parts for v in np.asarray(p).reshape(-1)))


main()
