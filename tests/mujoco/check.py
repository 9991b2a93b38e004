"""MuJoCo as an outside reference for armgen's MJCF front end (run by tests/mujoco.rs).

Usage: python3 check.py MODEL.xml STATES.txt

STATES.txt holds one state per line: q, qdot, qddot (3 nv numbers, MuJoCo's qpos, qvel, qacc).
Prints, one item per line (numbers in repr form, exact round trip):
  names <joint names in dof order, ? for an unnamed joint>
  armature|damping|frictionloss <per dof>
  mass <total mass of the moving bodies>
and per state:
  M <nv*nv, row-major>   mj_fullM after mj_forward: the joint-space inertia, armature included
  bias <nv>              qfrc_bias after mj_forward: C(q, qdot) qdot + G(q)
  gravity <nv>           qfrc_bias with qvel = 0: G(q)
  id <nv>                qfrc_inverse of mj_inverse with constraints (so frictionloss and
                         limits), springs and dampers disabled: M qddot + C qdot + G, with M
                         including the armature
Exits 2 with a message when the model has a joint that is not a hinge or slide.
"""

import sys

import mujoco
import numpy as np


def row(key, values):
    print(key, " ".join(repr(float(v)) for v in values))


def main():
    model_path, states_path = sys.argv[1], sys.argv[2]
    m = mujoco.MjModel.from_xml_path(model_path)
    if m.nq != m.nv or any(int(t) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)) for t in m.jnt_type):
        print("the model has joints other than hinge and slide", file=sys.stderr)
        sys.exit(2)
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, m.dof_jntid[i]) or "?" for i in range(m.nv)]
    print("names", " ".join(names))
    row("armature", m.dof_armature)
    row("damping", m.dof_damping)
    row("frictionloss", m.dof_frictionloss)
    moving = [b for b in range(1, m.nbody) if m.body_weldid[b] != 0]
    row("mass", [sum(m.body_mass[b] for b in moving)])
    d = mujoco.MjData(m)
    # The inverse dynamics without what armgen's rigid-body functions leave out.
    m_inv = mujoco.MjModel.from_xml_path(model_path)
    m_inv.opt.disableflags |= (
        int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        | int(mujoco.mjtDisableBit.mjDSBL_SPRING)
        | int(mujoco.mjtDisableBit.mjDSBL_DAMPER)
    )
    d_inv = mujoco.MjData(m_inv)
    n = m.nv
    with open(states_path) as f:
        for line in f:
            x = [float(t) for t in line.split()]
            if not x:
                continue
            q, qd, qdd = np.array(x[:n]), np.array(x[n:2 * n]), np.array(x[2 * n:3 * n])
            d.qpos[:], d.qvel[:] = q, qd
            mujoco.mj_forward(m, d)
            full = np.zeros((n, n))
            mujoco.mj_fullM(m, d, full)
            row("M", full.reshape(-1))
            row("bias", d.qfrc_bias)
            d.qvel[:] = 0
            mujoco.mj_forward(m, d)
            row("gravity", d.qfrc_bias)
            d_inv.qpos[:], d_inv.qvel[:], d_inv.qacc[:] = q, qd, qdd
            mujoco.mj_inverse(m_inv, d_inv)
            row("id", d_inv.qfrc_inverse)


if __name__ == "__main__":
    main()
