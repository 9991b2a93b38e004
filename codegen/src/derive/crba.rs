//! The composite-rigid-body mass matrix ([`crba`]).

use super::body_params::Params;
use super::spatial::{along_axis, origin, wrench_to_parent, Force, JointTrig, SymInertia};
use crate::ir::Scalar;
use crate::model::{Model, Motion};

/// The mass matrix with the armature, on the model's parameters.
pub fn mass_matrix<S: Scalar>(model: &Model, jt: &[JointTrig<S>]) -> Vec<Vec<S>> {
    mass_matrix_with(model, &Params::folded(model, &jt[0].q), jt)
}

/// Composite-rigid-body algorithm: the full symmetric mass matrix M(q) as rows.
pub fn crba<S: Scalar>(model: &Model, jt: &[JointTrig<S>]) -> Vec<Vec<S>> {
    crba_parts(model, jt).m
}

/// CRBA with its intermediate results.
pub struct CrbaParts<S> {
    /// The mass matrix.
    pub m: Vec<Vec<S>>,
    /// `cols[i]`: the force `F_i = I^C_i S_i` of column i expressed at joint i and at each of
    /// its ancestors j, as `(j, F_i in j's coordinates)`, nearest first.
    pub cols: Vec<Vec<(usize, Force<S>)>>,
    pub(super) composite: Vec<SymInertia<S>>,
}

/// [`crba`] with the propagated column forces and composite inertias.
pub fn crba_parts<S: Scalar>(model: &Model, jt: &[JointTrig<S>]) -> CrbaParts<S> {
    crba_parts_with(model, &Params::folded(model, &jt[0].q), jt)
}

/// The mass matrix with the drive train: [`crba`] on `params` plus the armature on the diagonal.
pub fn mass_matrix_with<S: Scalar>(model: &Model, params: &Params<S>, jt: &[JointTrig<S>]) -> Vec<Vec<S>> {
    let mut m = crba_parts_with(model, params, jt).m;
    for (k, p) in params.0.iter().enumerate() {
        m[k][k] += p.drive[0];
    }
    m
}

/// [`crba_parts`] on the parameters `params` (rigid bodies only: no armature).
pub fn crba_parts_with<S: Scalar>(model: &Model, params: &Params<S>, jt: &[JointTrig<S>]) -> CrbaParts<S> {
    let n = model.dof();
    let z = jt[0].q.zero();
    let ic = composites_with(model, params, jt);
    let mut mm = vec![vec![z; n]; n];
    let mut cols = Vec::with_capacity(n);
    for i in 0..n {
        let b = &model.bodies[i];
        let c = &ic[i];
        // Force and moment of the composite body for unit motion of joint i.
        let (f, nn) = match b.motion {
            Motion::Revolute => ([-c.h[1], c.h[0], z], c.full().map(|row| row[2])),
            Motion::Prismatic => ([z, z, c.m], [c.h[1], -c.h[0], z]),
        };
        let mut force = (nn, f);
        mm[i][i] = along_axis(b, &force);
        let mut col = vec![(i, force)];
        let mut k = i;
        while let Some(p) = model.bodies[k].parent {
            force = wrench_to_parent(&model.bodies[k], &jt[k], &force.0, &force.1);
            let v = along_axis(&model.bodies[p], &force);
            mm[i][p] = v;
            mm[p][i] = v;
            col.push((p, force));
            k = p;
        }
        cols.push(col);
    }
    CrbaParts { m: mm, cols, composite: ic }
}

/// The composite inertia I^C_b of every body's subtree in its own coordinates.
pub(super) fn composites_with<S: Scalar>(model: &Model, params: &Params<S>, jt: &[JointTrig<S>]) -> Vec<SymInertia<S>> {
    let mut ic: Vec<SymInertia<S>> = params.0.iter().map(SymInertia::of_params).collect();
    for i in (0..model.dof()).rev() {
        let b = &model.bodies[i];
        if let Some(p) = b.parent {
            let r = origin(b, &jt[i]);
            let moved = ic[i].in_parent(b, &jt[i], &r);
            ic[p].add(&moved);
        }
    }
    ic
}
