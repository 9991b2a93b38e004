//! Forward kinematics written once over [`Scalar`]: body and link poses in the root link frame,
//! and the geometric Jacobian of a link frame (Pinocchio's `LOCAL_WORLD_ALIGNED`: the linear
//! velocity of the frame origin and the angular velocity, both in root-frame axes).
//!
//! Body k's frame in the root is `R_k = R_p · rot · Rz(q_k + offset)`, `p_k = p_p + R_p · origin`
//! (the joint trigonometry of [`super::joint_trig`], so a graph that holds the dynamics too
//! shares its sines and cosines). A link frame is its body's frame times its constant
//! [`LinkPlacement`].

use super::{add, cmul, cross, lit3, origin, JointTrig, V3};
use crate::ir::Scalar;
use crate::model::{LinkPlacement, Model, Motion};

/// A rigid transform in root-link coordinates: `rot` has the frame's axes as columns.
#[derive(Clone, Copy)]
pub struct Pose<S> {
    /// Rotation, row-major.
    pub rot: [V3<S>; 3],
    /// Origin (m).
    pub pos: V3<S>,
}

impl<S: Scalar> Pose<S> {
    /// The constant pose `(rot, pos)`.
    fn constant(ctx: &S, rot: &[[f64; 3]; 3], pos: &[f64; 3]) -> Self {
        Pose { rot: [lit3(ctx, &rot[0]), lit3(ctx, &rot[1]), lit3(ctx, &rot[2])], pos: lit3(ctx, pos) }
    }
    /// `self · (rot, pos)` with a constant right factor.
    fn then_constant(&self, rot: &[[f64; 3]; 3], pos: &[f64; 3]) -> Self {
        let ctx = self.pos[0];
        let r = self.rot.map(|row| right_constant(&row, rot));
        Pose { rot: r, pos: add(&self.pos, &mat_vec(&self.rot, &lit3(&ctx, pos))) }
    }
    /// Column `k` of the rotation (frame axis k in root coordinates).
    pub fn axis(&self, k: usize) -> V3<S> {
        [self.rot[0][k], self.rot[1][k], self.rot[2][k]]
    }
}

/// Row vector times a constant matrix.
fn right_constant<S: Scalar>(row: &V3<S>, m: &[[f64; 3]; 3]) -> V3<S> {
    let t = [[m[0][0], m[1][0], m[2][0]], [m[0][1], m[1][1], m[2][1]], [m[0][2], m[1][2], m[2][2]]];
    cmul(&t, row)
}

fn mat_vec<S: Scalar>(m: &[V3<S>; 3], v: &V3<S>) -> V3<S> {
    let ctx = v[0];
    let row = |r: &V3<S>| {
        let mut acc = ctx.zero();
        for k in 0..3 {
            acc += r[k] * v[k];
        }
        acc
    };
    [row(&m[0]), row(&m[1]), row(&m[2])]
}

/// The pose of every body frame in root-link coordinates, in body order.
pub fn body_poses<S: Scalar>(model: &Model, jt: &[JointTrig<S>]) -> Vec<Pose<S>> {
    let ctx = jt[0].q;
    let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let root = Pose::constant(&ctx, &identity, &[0.0; 3]);
    let mut poses: Vec<Pose<S>> = Vec::with_capacity(model.dof());
    for (i, b) in model.bodies.iter().enumerate() {
        let parent = b.parent.map_or(root, |p| poses[p]);
        let j = &jt[i];
        // R_p · rot, then each row times Rz(θ) (the row map of Rz is Rz's transpose on vectors).
        let joint = parent.rot.map(|row| right_constant(&row, &b.rot));
        let rot = joint.map(|row| j.rz_t(&row));
        let pos = add(&parent.pos, &mat_vec(&parent.rot, &origin(b, j)));
        poses.push(Pose { rot, pos });
    }
    poses
}

/// The pose of link `link` in root-link coordinates.
pub fn link_pose<S: Scalar>(ctx: &S, bodies: &[Pose<S>], link: &LinkPlacement) -> Pose<S> {
    match link.body {
        None => Pose::constant(ctx, &link.rot, &link.pos),
        Some(b) => bodies[b].then_constant(&link.rot, &link.pos),
    }
}

/// The 6 × DOF geometric Jacobian of the frame at `frame` (moving with body `link.body`) as
/// rows: rows 0–2 the linear velocity of the frame origin, rows 3–5 the angular velocity, in
/// root-frame axes. Column k is zero unless joint k moves the frame; a revolute joint's column
/// is `(z_k × (p − p_k), z_k)`, a prismatic joint's `(z_k, 0)`, with z_k the joint axis and p_k
/// the body origin (on the axis) in root coordinates.
pub fn jacobian<S: Scalar>(model: &Model, bodies: &[Pose<S>], link: &LinkPlacement, frame: &Pose<S>) -> Vec<Vec<S>> {
    let ctx = frame.pos[0];
    let n = model.dof();
    let mut jac = vec![vec![ctx.zero(); n]; 6];
    let mut k = link.body;
    while let Some(b) = k {
        let z = bodies[b].axis(2);
        let (lin, ang) = match model.bodies[b].motion {
            Motion::Revolute => {
                let r =
                    [frame.pos[0] - bodies[b].pos[0], frame.pos[1] - bodies[b].pos[1], frame.pos[2] - bodies[b].pos[2]];
                (cross(&z, &r), z)
            }
            Motion::Prismatic => (z, [ctx.zero(); 3]),
        };
        for r in 0..3 {
            jac[r][b] = lin[r];
            jac[3 + r][b] = ang[r];
        }
        k = model.bodies[b].parent;
    }
    jac
}

/// J̇ q̇ of the frame at `frame` (moving with body `link.body`): the classical acceleration of the
/// frame origin (rows 0–2) and the angular acceleration (rows 3–5) at q̈ = 0, root-frame axes,
/// by the outward recursion along the frame's chain (ω, ω̇ and the origin acceleration a of each
/// body; r the body origin relative to its parent's):
/// revolute `ω̇ = ω̇_p + ω_p × z q̇`, `a = a_p + ω̇_p × r + ω_p × (ω_p × r)`; prismatic
/// `ω̇ = ω̇_p`, `a = a_p + ω̇_p × r + ω_p × (ω_p × r) + 2 ω_p × z q̇`; then the frame origin
/// moves rigidly with its body.
pub fn jdot_qd<S: Scalar>(
    model: &Model,
    bodies: &[Pose<S>],
    link: &LinkPlacement,
    frame: &Pose<S>,
    qd: &[S],
) -> [S; 6] {
    let ctx = frame.pos[0];
    let zero = [ctx.zero(); 3];
    let mut chain = Vec::new();
    let mut k = link.body;
    while let Some(b) = k {
        chain.push(b);
        k = model.bodies[b].parent;
    }
    chain.reverse();
    let sub = |a: &V3<S>, b: &V3<S>| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    // Angular velocity, angular acceleration and origin acceleration of the previous body, and
    // its origin (the root's: zero).
    let (mut w, mut wd, mut acc, mut origin_p) = (zero, zero, zero, zero);
    for &b in &chain {
        let z = bodies[b].axis(2);
        let zq = [z[0] * qd[b], z[1] * qd[b], z[2] * qd[b]];
        let r = sub(&bodies[b].pos, &origin_p);
        acc = add(&add(&acc, &cross(&wd, &r)), &cross(&w, &cross(&w, &r)));
        match model.bodies[b].motion {
            Motion::Revolute => {
                wd = add(&wd, &cross(&w, &zq));
                w = add(&w, &zq);
            }
            Motion::Prismatic => {
                let c = cross(&w, &zq);
                acc = add(&acc, &add(&c, &c));
            }
        }
        origin_p = bodies[b].pos;
    }
    let r = sub(&frame.pos, &origin_p);
    let a = add(&add(&acc, &cross(&wd, &r)), &cross(&w, &cross(&w, &r)));
    [a[0], a[1], a[2], wd[0], wd[1], wd[2]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::derive::joint_trig;

    /// On f64: the pose of a leaf link agrees with the reference's own forward walk, and the
    /// Jacobian's columns with central differences of the pose.
    #[test]
    fn poses_and_jacobian_on_f64() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../urdf/panda.urdf"));
        let desc = crate::front::load(path).unwrap();
        let model = Model::from_description(&desc).unwrap();
        let reference = armgen_runtime::reference::Model::new(&desc.to_reference()).unwrap();
        let q: Vec<f64> = (0..model.dof()).map(|i| 0.3 + 0.2 * i as f64).collect();
        let pose_at = |q: &[f64], name: &str| {
            let jt = joint_trig(&model, q);
            let bodies = body_poses(&model, &jt);
            link_pose(&q[0], &bodies, model.link(name).unwrap())
        };
        for link in model.links.iter() {
            let p = pose_at(&q, &link.name);
            let (rr, rp) = reference.link_pose(&nalgebra::DVector::from_vec(q.clone()), &link.name).unwrap();
            for r in 0..3 {
                assert!((p.pos[r] - rp[r]).abs() < 1e-12, "{}: {:?} vs {rp}", link.name, p.pos);
                for c in 0..3 {
                    assert!((p.rot[r][c] - rr[(r, c)]).abs() < 1e-12, "{}", link.name);
                }
            }
        }
        let link = model.links.iter().rfind(|l| l.leaf).unwrap();
        let jt = joint_trig(&model, &q);
        let bodies = body_poses(&model, &jt);
        let frame = link_pose(&q[0], &bodies, link);
        let jac = jacobian(&model, &bodies, link, &frame);
        let h = 1e-6;
        for k in 0..model.dof() {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[k] += h;
            qm[k] -= h;
            let (a, b) = (pose_at(&qp, &link.name), pose_at(&qm, &link.name));
            for (r, row) in jac.iter().take(3).enumerate() {
                let d = (a.pos[r] - b.pos[r]) / (2.0 * h);
                assert!((d - row[k]).abs() < 1e-8, "column {k} row {r}: {d} vs {}", row[k]);
            }
        }
    }
}
