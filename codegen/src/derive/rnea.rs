//! Recursive Newton–Euler inverse dynamics ([`rnea`]) and the drive train's torque.

use super::body_params::Params;
use super::spatial::{accel_matrix, add, cross, lit3, mat_vec, origin, scale, to_body, wrench_to_parent, JointTrig};
use crate::ir::Scalar;
use crate::model::{Model, Motion};

/// Recursive Newton–Euler: τ = M(q) q̈ + C(q, q̇) q̇ + G(q) of the rigid bodies (G dropped when
/// `with_gravity` is false; no drive train: see [`drive_torque`]). `qd`/`qdd` may be structural
/// zeros (gravity, bias terms) and fold away.
pub fn rnea<S: Scalar>(model: &Model, jt: &[JointTrig<S>], qd: &[S], qdd: &[S], with_gravity: bool) -> Vec<S> {
    let params = Params::folded(model, &jt[0].q);
    rnea_with(model, &params, jt, qd, qdd, with_gravity)
}

/// The drive train's torque `I_a q̈ + f_v q̇ + f_c tanh(q̇ / v_c) + f_o` per joint (`qdd` may be
/// structural zeros: then it is the friction torque alone).
pub fn drive_torque<S: Scalar>(model: &Model, params: &Params<S>, qd: &[S], qdd: &[S]) -> Vec<S> {
    model
        .bodies
        .iter()
        .zip(&params.0)
        .enumerate()
        .map(|(k, (b, p))| {
            let [ia, fv, fc, fo] = p.drive;
            let coulomb = if fc.is_zero() { fc } else { fc * (qd[k] * qd[k].lit(1.0 / b.drive.velocity_scale)).tanh() };
            ia * qdd[k] + fv * qd[k] + coulomb + fo
        })
        .collect()
}

/// Inverse dynamics with the drive train, on the model's parameters: [`rnea`] plus
/// [`drive_torque`] (armature and friction), what a model-based controller compensates.
pub fn inverse_dynamics<S: Scalar>(
    model: &Model,
    jt: &[JointTrig<S>],
    qd: &[S],
    qdd: &[S],
    with_gravity: bool,
) -> Vec<S> {
    let params = Params::folded(model, &jt[0].q);
    let drive = drive_torque(model, &params, qd, qdd);
    rnea_with(model, &params, jt, qd, qdd, with_gravity).into_iter().zip(drive).map(|(r, d)| r + d).collect()
}

/// M(q) v with the armature, on the model's parameters (no friction, no gravity).
pub fn mass_times<S: Scalar>(model: &Model, jt: &[JointTrig<S>], v: &[S]) -> Vec<S> {
    let z = vec![jt[0].q.zero(); v.len()];
    let rigid = rnea(model, jt, &z, v, false);
    rigid.into_iter().zip(&model.bodies).zip(v).map(|((r, b), &x)| r + x * x.lit(b.drive.armature)).collect()
}

/// The drive train's friction `f_v q̇ + f_c tanh(q̇ / v_c) + f_o` on the model's parameters.
pub fn friction<S: Scalar>(model: &Model, qd: &[S]) -> Vec<S> {
    let z = vec![qd[0].zero(); qd.len()];
    drive_torque(model, &Params::folded(model, &qd[0]), qd, &z)
}

/// [`inverse_dynamics`] on the parameters `params`.
pub fn inverse_dynamics_with<S: Scalar>(
    model: &Model,
    params: &Params<S>,
    jt: &[JointTrig<S>],
    qd: &[S],
    qdd: &[S],
    with_gravity: bool,
) -> Vec<S> {
    let drive = drive_torque(model, params, qd, qdd);
    rnea_with(model, params, jt, qd, qdd, with_gravity).into_iter().zip(drive).map(|(r, d)| r + d).collect()
}

/// [`mass_times`] on the parameters `params` (the armature is `params`' too).
pub fn mass_times_with<S: Scalar>(model: &Model, params: &Params<S>, jt: &[JointTrig<S>], v: &[S]) -> Vec<S> {
    let z = vec![jt[0].q.zero(); v.len()];
    let rigid = rnea_with(model, params, jt, &z, v, false);
    rigid.into_iter().zip(&params.0).zip(v).map(|((r, p), &x)| r + x * p.drive[0]).collect()
}

/// [`friction`] on the parameters `params`.
pub fn friction_with<S: Scalar>(model: &Model, params: &Params<S>, qd: &[S]) -> Vec<S> {
    let z = vec![qd[0].zero(); qd.len()];
    drive_torque(model, params, qd, &z)
}

/// [`rnea`] on the parameters `params`.
pub fn rnea_with<S: Scalar>(
    model: &Model,
    params: &Params<S>,
    jt: &[JointTrig<S>],
    qd: &[S],
    qdd: &[S],
    with_gravity: bool,
) -> Vec<S> {
    let n = model.dof();
    let z = jt[0].q.zero();
    let zero3 = [z, z, z];
    let g = if with_gravity { lit3(&z, &model.gravity) } else { zero3 };
    let base_acc = [-g[0], -g[1], -g[2]];
    let mut w = vec![zero3; n];
    let mut wd = vec![zero3; n];
    let mut acc_m = vec![[zero3; 3]; n];
    let mut a = vec![zero3; n];
    let mut f = vec![zero3; n];
    let mut m = vec![zero3; n];
    for (i, b) in model.bodies.iter().enumerate() {
        let j = &jt[i];
        let r = origin(b, j);
        // Acceleration of this body's origin, in parent coordinates: a_p + W_p r.
        let (wp, wdp, ao) = match b.parent {
            Some(p) => (w[p], wd[p], add(&a[p], &mat_vec(&acc_m[p], &r))),
            None => (zero3, zero3, base_acc),
        };
        let ez_qd = [z, z, qd[i]];
        match b.motion {
            Motion::Revolute => {
                let wp_b = to_body(b, j, &wp);
                w[i] = add(&wp_b, &ez_qd);
                wd[i] = add(&add(&to_body(b, j, &wdp), &[z, z, qdd[i]]), &cross(&wp_b, &ez_qd));
                a[i] = to_body(b, j, &ao);
            }
            Motion::Prismatic => {
                w[i] = to_body(b, j, &wp);
                wd[i] = to_body(b, j, &wdp);
                let coriolis = cross(&w[i], &ez_qd);
                a[i] = add(&add(&to_body(b, j, &ao), &[z, z, qdd[i]]), &add(&coriolis, &coriolis));
            }
        }
        acc_m[i] = accel_matrix(&w[i], &wd[i]);
        let bp = &params.0[i];
        let (h, mass) = (bp.h, bp.m);
        // f = m a + ω̇ × h + ω × (ω × h) = m a + W h.
        f[i] = add(&scale(mass, &a[i]), &mat_vec(&acc_m[i], &h));
        let iw = mat_vec(&bp.i, &w[i]);
        m[i] = add(&add(&mat_vec(&bp.i, &wd[i]), &cross(&w[i], &iw)), &cross(&h, &a[i]));
    }
    let mut tau = vec![z; n];
    for i in (0..n).rev() {
        let b = &model.bodies[i];
        tau[i] = match b.motion {
            Motion::Revolute => m[i][2],
            Motion::Prismatic => f[i][2],
        };
        if let Some(p) = b.parent {
            let j = &jt[i];
            let (mp, fp) = wrench_to_parent(b, j, &m[i], &f[i]);
            f[p] = add(&f[p], &fp);
            m[p] = add(&m[p], &mp);
        }
    }
    tau
}
