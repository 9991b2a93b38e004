//! Generalized momentum p = M(q) q̇ ([`momentum`]) and its Jacobian N = ∂p/∂q in closed form.

use super::body_params::Params;
use super::crba::crba_parts_with;
use super::spatial::{
    add, along_axis, axis_cross, axis_rates, cross, dot6, mat_vec, origin, scale, to_body, wrench_to_parent, JointTrig,
    V3,
};
use crate::ir::Scalar;
use crate::model::{Model, Motion};

/// Generalized momentum p = M(q) q̇ = ∂T/∂q̇, in O(n).
pub fn momentum<S: Scalar>(model: &Model, jt: &[JointTrig<S>], qd: &[S]) -> Vec<S> {
    momentum_parts(model, jt, qd).p
}

/// The momentum pass with its intermediate results, all in body coordinates.
pub struct MomentumParts<S> {
    /// Generalized momentum p = M q̇.
    pub p: Vec<S>,
    /// Angular velocity of each body.
    pub w: Vec<V3<S>>,
    /// Linear velocity of each body's origin.
    pub v: Vec<V3<S>>,
    /// Angular momentum of each body's subtree about the body origin.
    pub ang: Vec<V3<S>>,
    /// Linear momentum of each body's subtree.
    pub lin: Vec<V3<S>>,
}

/// Body velocities (ω, v of the origin) and each body's own momentum (angular about its origin,
/// linear), in body coordinates: the forward pass of [`momentum_parts_with`].
#[allow(clippy::type_complexity)]
pub(super) fn forward_momenta<S: Scalar>(
    model: &Model,
    params: &Params<S>,
    jt: &[JointTrig<S>],
    qd: &[S],
) -> (Vec<V3<S>>, Vec<V3<S>>, Vec<V3<S>>, Vec<V3<S>>) {
    let n = model.dof();
    let z = jt[0].q.zero();
    let zero3 = [z, z, z];
    let mut w = vec![zero3; n];
    let mut v = vec![zero3; n];
    let mut lin = vec![zero3; n];
    let mut ang = vec![zero3; n];
    for (i, b) in model.bodies.iter().enumerate() {
        let j = &jt[i];
        let (wp, vp) = match b.parent {
            Some(p) => (w[p], v[p]),
            None => (zero3, zero3),
        };
        let vo = add(&vp, &cross(&wp, &origin(b, j)));
        let ez_qd = [z, z, qd[i]];
        match b.motion {
            Motion::Revolute => {
                w[i] = add(&to_body(b, j, &wp), &ez_qd);
                v[i] = to_body(b, j, &vo);
            }
            Motion::Prismatic => {
                w[i] = to_body(b, j, &wp);
                v[i] = add(&to_body(b, j, &vo), &ez_qd);
            }
        }
        let bp = &params.0[i];
        let h = bp.h;
        lin[i] = add(&scale(bp.m, &v[i]), &cross(&w[i], &h));
        ang[i] = add(&mat_vec(&bp.i, &w[i]), &cross(&h, &v[i]));
    }
    (w, v, lin, ang)
}

/// [`momentum`] with velocities and subtree momenta.
pub fn momentum_parts<S: Scalar>(model: &Model, jt: &[JointTrig<S>], qd: &[S]) -> MomentumParts<S> {
    momentum_parts_with(model, &Params::folded(model, &jt[0].q), jt, qd)
}

/// [`momentum_parts`] on the parameters `params` (rigid bodies only).
pub fn momentum_parts_with<S: Scalar>(
    model: &Model,
    params: &Params<S>,
    jt: &[JointTrig<S>],
    qd: &[S],
) -> MomentumParts<S> {
    let n = model.dof();
    let z = jt[0].q.zero();
    let (w, v, mut lin, mut ang) = forward_momenta(model, params, jt, qd);
    let mut p = vec![z; n];
    for i in (0..n).rev() {
        let b = &model.bodies[i];
        p[i] = match b.motion {
            Motion::Revolute => ang[i][2],
            Motion::Prismatic => lin[i][2],
        };
        if let Some(par) = b.parent {
            let j = &jt[i];
            let (ap, lp) = wrench_to_parent(b, j, &ang[i], &lin[i]);
            lin[par] = add(&lin[par], &lp);
            ang[par] = add(&ang[par], &ap);
        }
    }
    MomentumParts { p, w, v, ang, lin }
}

/// N = ∂(M(q) q̇)/∂q, the Jacobian of the generalized momentum, in closed form.
///
/// With world-frame joint motion vectors S, body velocities v, Ṡ_j = v_j × S_j, composite
/// inertias I^C and subtree momenta h^C (derivatives of S and I under joint motions:
/// ∂S_k/∂q_j = S_j × S_k, ∂I_b/∂q_j = S_j ×* I_b − I_b S_j×):
/// * for j an ancestor of i or j = i: `N_ij = Ṡ_j · F_i` with `F_i = I^C_i S_i` (CRBA's column
///   force, already propagated to j — about 7 operations per pair);
/// * for j a strict descendant of i: `N_ij = S_i · H_j` with `H_j = S_j ×* h^C_j + I^C_j Ṡ_j`,
///   propagated to i like a CRBA column;
/// * otherwise 0.
///
/// This is what forward-mode differentiation of [`momentum`] would give, at a fraction of the
/// operations.
pub fn momentum_jacobian<S: Scalar>(model: &Model, jt: &[JointTrig<S>], qd: &[S]) -> Vec<Vec<S>> {
    momentum_jacobian_with(model, &Params::folded(model, &jt[0].q), jt, qd)
}

/// [`momentum_jacobian`] on the parameters `params` (the armature is constant and adds nothing).
pub fn momentum_jacobian_with<S: Scalar>(
    model: &Model,
    params: &Params<S>,
    jt: &[JointTrig<S>],
    qd: &[S],
) -> Vec<Vec<S>> {
    let n = model.dof();
    let z = jt[0].q.zero();
    let crba = crba_parts_with(model, params, jt);
    let mom = momentum_parts_with(model, params, jt, qd);
    // Ṡ_j in body j coordinates.
    let sdot = axis_rates(model, &mom.w, &mom.v);
    let mut nm = vec![vec![z; n]; n];
    for (i, col) in crba.cols.iter().enumerate() {
        for (j, force) in col {
            nm[i][*j] = dot6(&sdot[*j], force);
        }
    }
    for i in 0..n {
        let b = &model.bodies[i];
        let c = &crba.composite[i];
        // S_i ×* h^C_i + I^C_i Ṡ_i
        let (sn, sf) = axis_cross(b, &mom.ang[i], &mom.lin[i]);
        let hn = add(&sn, &c.times_ang(&sdot[i]));
        let hf = add(&sf, &c.times_lin(&sdot[i]));
        let mut force = (hn, hf);
        let mut k = i;
        while let Some(p) = model.bodies[k].parent {
            force = wrench_to_parent(&model.bodies[k], &jt[k], &force.0, &force.1);
            nm[p][i] = along_axis(&model.bodies[p], &force);
            k = p;
        }
    }
    nm
}
