#!/usr/bin/env python3
"""Pinocchio side of tests/pinocchio.rs (the Rust test writes the job to stdin as JSON).

Mode `dynamics` (default): loads the URDF with Pinocchio (fixed base), sets `model.armature`,
and prints, in the joint order the job gives (matched to Pinocchio's joints by name):
  PARAMS <10 n>          inertias[j].toDynamicParameters() of every joint's body
  per state:
  M <n*n>                crba with the armature (upper triangle filled by symmetry), row-major
  ABA <n>                aba(q, qd, tau) with the armature
  RNEA <n>               rnea(q, qd, qdd) with the armature
  Y <n*10n>              computeJointTorqueRegressor(q, qd, qdd), row-major, column blocks of 10
                         in the job's joint order
or `SKIP <reason>` when Pinocchio cannot load the file.

Mode `behaviour`: what Pinocchio and MuJoCo do with a URDF's <dynamics damping friction>, on the
given URDF: prints `PIN_DAMPING <model.damping>`, `PIN_FRICTION <model.friction>` (what the
parser read), `PIN_DAMPING_IGNORED <max change of rnea and aba>` after setting
model.damping and model.friction, and `MJ_DAMPING <dof_damping...>`, `MJ_FRICTIONLOSS
<dof_frictionloss...>`, `MJ_PASSIVE <max |qfrc_passive + damping * qvel|>`,
`MJ_FRICTION_ROWS <number of dry-friction constraint rows> <dofs with frictionloss>`,
`MJ_ARMATURE <max |M(armature) - M(0) - diag(armature)|>`, `PIN_CRBA_IGNORES <max change of
crba when damping and friction are cleared>`.
"""
import json
import sys

import numpy as np


def fail(msg):
    print(msg, file=sys.stderr)
    sys.exit(2)


try:
    import pinocchio as pin
except ImportError as e:
    fail(f"cannot import pinocchio ({e}): pip install -r .ci/pip-requirements.txt")


def pin_q(model, ids, q):
    """Pinocchio's configuration of our joint angles (continuous joints: cos, sin)."""
    out = pin.neutral(model)
    for k, jid in enumerate(ids):
        j = model.joints[jid]
        if j.nq == 2:
            out[j.idx_q] = np.cos(q[k])
            out[j.idx_q + 1] = np.sin(q[k])
        else:
            out[j.idx_q] = q[k]
    return out


def line(tag, values):
    print(tag, " ".join(repr(float(v)) for v in np.asarray(values).ravel()))


def dynamics(job):
    try:
        model = pin.buildModelFromUrdf(job["urdf"])
    except Exception as e:  # noqa: BLE001 - any loading failure is a skip with its reason
        print("SKIP", str(e).replace("\n", " "))
        return
    model.gravity.linear = np.array(job["gravity"])
    names = job["joints"]
    ids = [model.getJointId(n) for n in names]
    missing = [n for n, i in zip(names, ids) if i >= model.njoints]
    if missing or model.nv != len(names):
        print("SKIP joints differ: ours", names, "Pinocchio's", list(model.names)[1:])
        return
    vidx = [model.joints[i].idx_v for i in ids]
    for k, i in enumerate(vidx):
        model.armature[i] = job["armature"][k]
    data = model.createData()
    line("PARAMS", np.concatenate([model.inertias[i].toDynamicParameters() for i in ids]))
    n = len(names)
    for s in job["states"]:
        q = pin_q(model, ids, s["q"])
        # our velocity order -> Pinocchio's
        def to_pin(x):
            out = np.zeros(model.nv)
            out[vidx] = x
            return out
        qd, qdd, tau = to_pin(s["qd"]), to_pin(s["qdd"]), to_pin(s["tau"])
        m = pin.crba(model, data, q).copy()
        m = np.triu(m) + np.triu(m, 1).T
        line("M", m[np.ix_(vidx, vidx)])
        line("ABA", pin.aba(model, data, q, qd, tau)[vidx])
        line("RNEA", pin.rnea(model, data, q, qd, qdd)[vidx])
        y = pin.computeJointTorqueRegressor(model, data, q, qd, qdd)
        cols = np.concatenate([np.arange(10 * (i - 1), 10 * i) for i in ids])
        line("Y", y[np.ix_(vidx, cols)])
        assert y.shape == (model.nv, 10 * (model.njoints - 1)) and len(cols) == 10 * n


def behaviour(job):
    model = pin.buildModelFromUrdf(job["urdf"])
    data = model.createData()
    rng = np.random.default_rng(1)
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    v, a, tau = (rng.uniform(-1, 1, model.nv) for _ in range(3))
    line("PIN_DAMPING", model.damping)
    line("PIN_FRICTION", model.friction)
    before = (pin.rnea(model, data, q, v, a).copy(), pin.aba(model, data, q, v, tau).copy())
    model.damping[:] = 3.0
    model.friction[:] = 2.0
    after = (pin.rnea(model, data, q, v, a).copy(), pin.aba(model, data, q, v, tau).copy())
    line("PIN_DAMPING_IGNORED", [max(np.abs(x - y).max() for x, y in zip(before, after))])
    try:
        import mujoco
    except ImportError as e:
        fail(f"cannot import mujoco ({e}): pip install -r .ci/pip-requirements.txt")
    m = mujoco.MjModel.from_xml_path(job["urdf"])
    d = mujoco.MjData(m)
    d.qvel[:] = rng.uniform(-1, 1, m.nv)
    mujoco.mj_forward(m, d)
    line("MJ_DAMPING", m.dof_damping)
    line("MJ_FRICTIONLOSS", m.dof_frictionloss)
    line("MJ_PASSIVE", [np.abs(d.qfrc_passive + m.dof_damping * d.qvel).max()])
    rows = int(np.sum(d.efc_type[: d.nefc] == int(mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF)))
    line("MJ_FRICTION_ROWS", [rows, int(np.sum(m.dof_frictionloss > 0))])
    # armature: M with dof_armature minus M without it
    full = []
    for armature in (np.zeros(m.nv), np.linspace(0.1, 0.7, m.nv)):
        m.dof_armature[:] = armature
        mujoco.mj_forward(m, d)
        dense = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, dense)
        full.append(dense)
    line("MJ_ARMATURE", [np.abs(full[1] - full[0] - np.diag(armature)).max()])
    # Pinocchio's crba ignores damping and friction too (model.damping, model.friction still set)
    m0 = pin.crba(model, data, q).copy()
    model.damping[:] = 0.0
    model.friction[:] = 0.0
    line("PIN_CRBA_IGNORES", [np.abs(pin.crba(model, data, q) - m0).max()])


if __name__ == "__main__":
    job = json.load(sys.stdin)
    {"dynamics": dynamics, "behaviour": behaviour}[job.get("mode", "dynamics")](job)
