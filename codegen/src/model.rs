//! The derivation model: the description reduced to what the dynamics algorithms need.
//!
//! Built from a [`Description`] by one pass that
//! 1. checks the tree (one root, no cycles, one parent per link),
//! 2. orders the actuated joints depth-first from the root, children in document order,
//! 3. merges every fixed joint's child link into the body it is welded to,
//! 4. re-expresses every body in a frame whose z axis is its joint axis (`Q e_z = axis`), so that
//!    every joint is a rotation about, or a translation along, z — the joint transform then has
//!    exact zeros and ones, and one sine/cosine pair per joint,
//! 5. snaps numerical noise (|x| < 1e-13 relative to the largest entry of the same rotation,
//!    translation or inertia) to exact zero or ±1, so DH twists of 0, ±π/2, π give structural
//!    zeros instead of 6e-17.
//!
//! Body k's frame is `parent body frame · (rot, pos) · Rz(q_k)` (revolute) or `· Tz(q_k)`
//! (prismatic); body frames of children of the root are relative to the root link's frame.

use crate::desc::{Description, Drive, JointKind, Limits};
use crate::error::{Error, Result};
use nalgebra::{Matrix3, Vector3};

/// The motion a body's joint performs along its frame's z axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// Rotation about z by q.
    Revolute,
    /// Translation along z by q.
    Prismatic,
}

/// One moving body (one actuated joint).
#[derive(Clone, Debug)]
pub struct Body {
    /// Name of its joint.
    pub joint: String,
    /// Name of its (first) link.
    pub link: String,
    /// Parent body (`None` = the fixed root).
    pub parent: Option<usize>,
    /// Joint motion.
    pub motion: Motion,
    /// Joint frame axes in parent-body coordinates (before the motion).
    pub rot: [[f64; 3]; 3],
    /// Joint frame origin in parent-body coordinates (m).
    pub pos: [f64; 3],
    /// Mass of the body with every link welded to it (kg).
    pub mass: f64,
    /// First mass moment m·c in body coordinates (kg m).
    pub h: [f64; 3],
    /// Rotational inertia about the body-frame origin, body axes (kg m²), symmetric.
    pub inertia: [[f64; 3]; 3],
    /// Joint limits.
    pub limits: Limits,
    /// True when the joint is `continuous` (no position limits).
    pub continuous: bool,
    /// Constant angle added to q before the joint rotation (revolute joints): the body frame is
    /// `joint frame · Rz(q + offset)`. Chosen by the frame pass so that `rot` is sparse.
    pub offset: f64,
    /// Drive train of the joint (armature, friction).
    pub drive: Drive,
    /// The joint's child link frame (the URDF frame the standard parameters are expressed in),
    /// as seen from the body frame: its axes in body coordinates (columns).
    pub link_rot: [[f64; 3]; 3],
    /// Origin of the joint's child link frame in body coordinates (m).
    pub link_pos: [f64; 3],
    /// The body's standard inertial parameters before regrouping, in the child link frame:
    /// `[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]` with the inertia about the
    /// link-frame origin (the order and frame of Pinocchio's `Inertia::toDynamicParameters`).
    pub standard: [f64; 10],
}

/// Number of standard inertial parameters per body.
pub const BODY_PARAMS: usize = 10;

/// Number of drive-train parameters per joint: `[I_a, f_v, f_c, f_o]`.
pub const DRIVE_PARAMS: usize = 4;

/// Rigid-body parameters `(m, h, I about the origin)` of a body given in the child link frame by
/// its 10 standard parameters, re-expressed in a frame where the link frame has axes `r` and
/// origin `p`. Linear in the parameters.
pub fn link_to_body(std: &[f64; 10], r: &Matrix3<f64>, p: &Vector3<f64>) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let m = std[0];
    let hl = Vector3::new(std[1], std[2], std[3]);
    let il = Matrix3::new(std[4], std[5], std[7], std[5], std[6], std[8], std[7], std[8], std[9]);
    let hr = r * hl;
    let (px, hx) = (p.cross_matrix(), hr.cross_matrix());
    (m, hr + m * p, r * il * r.transpose() - m * px * px - px * hx - hx * px)
}

/// Inverse of [`link_to_body`]: the standard parameters in the link frame of `(m, h, I)` given in
/// the body frame.
fn body_to_link(m: f64, h: &Vector3<f64>, i: &Matrix3<f64>, r: &Matrix3<f64>, p: &Vector3<f64>) -> [f64; 10] {
    let (px, hx) = (p.cross_matrix(), h.cross_matrix());
    // About the link origin p: I_p = I_o + [h]×[p]× + [p]×[h]× − m [p]×², then link axes.
    let ip = i + hx * px + px * hx - m * px * px;
    let il = r.transpose() * ip * r;
    let hl = r.transpose() * (h - m * p);
    [m, hl.x, hl.y, hl.z, il[(0, 0)], il[(0, 1)], il[(1, 1)], il[(0, 2)], il[(1, 2)], il[(2, 2)]]
}

impl Body {
    /// Stores mass, first moment and inertia about the origin, with noise snapped to exact zero
    /// (relative 1e-13) and the inertia symmetrised.
    fn set_inertia(&mut self, mass: f64, mut h: Vector3<f64>, mut i: Matrix3<f64>) {
        snap(h.as_mut_slice(), SNAP);
        snap(i.as_mut_slice(), SNAP);
        self.mass = mass;
        self.h = [h.x, h.y, h.z];
        self.inertia = to_arr3(&(0.5 * (i + i.transpose())));
    }
}

/// Where one link of the description sits: its frame in the frame of the body it is welded to
/// (or of the fixed root), after the frame pass. Every link has one, including links merged into
/// a body by fixed joints and links fixed to the root; they are the frames of the task-space
/// functions ([`crate::derive::task`]).
#[derive(Clone, Debug)]
pub struct LinkPlacement {
    /// Link name, as written in the description.
    pub name: String,
    /// The body the link moves with (`None`: welded to the fixed root link).
    pub body: Option<usize>,
    /// The link frame's axes in body (or root) coordinates (columns).
    pub rot: [[f64; 3]; 3],
    /// The link frame's origin in body (or root) coordinates (m).
    pub pos: [f64; 3],
    /// True when no joint has this link as its parent (an end effector).
    pub leaf: bool,
}

/// The model the algorithms are traced on.
#[derive(Clone, Debug)]
pub struct Model {
    /// Robot name.
    pub name: String,
    /// Gravity in root coordinates (m/s²).
    pub gravity: [f64; 3],
    /// Bodies in joint order; a parent always precedes its children.
    pub bodies: Vec<Body>,
    /// Every link's placement, in depth-first order from the root (the root link first).
    pub links: Vec<LinkPlacement>,
}

impl Model {
    /// Degrees of freedom.
    pub fn dof(&self) -> usize {
        self.bodies.len()
    }
    /// Joint names in order.
    pub fn joint_names(&self) -> Vec<String> {
        self.bodies.iter().map(|b| b.joint.clone()).collect()
    }
    /// `parent(i)` for the tree-sparse algorithms.
    pub fn parent(&self, i: usize) -> Option<usize> {
        self.bodies[i].parent
    }
    /// The placement of the link named `name`.
    pub fn link(&self, name: &str) -> Option<&LinkPlacement> {
        self.links.iter().find(|l| l.name == name)
    }
}

/// Accumulated rigid-body inertia in some frame: mass, first moment, inertia about the origin.
#[derive(Clone, Copy)]
struct Inertia {
    m: f64,
    h: Vector3<f64>,
    i: Matrix3<f64>,
}

impl Inertia {
    fn zero() -> Self {
        Inertia { m: 0.0, h: Vector3::zeros(), i: Matrix3::zeros() }
    }
    /// A link's inertia (mass, CoM, inertia about CoM in link axes) placed in a frame where the
    /// link frame has rotation `r` and origin `p`.
    fn of_link(mass: f64, com: Vector3<f64>, ic: &Matrix3<f64>, r: &Matrix3<f64>, p: &Vector3<f64>) -> Self {
        let c = r * com + p;
        let skew = |v: &Vector3<f64>| v.cross_matrix();
        // Parallel axis: I_o = I_c − m [c]× [c]×
        let i = r * ic * r.transpose() - mass * skew(&c) * skew(&c);
        Inertia { m: mass, h: mass * c, i }
    }
    fn add(&mut self, o: &Inertia) {
        self.m += o.m;
        self.h += o.h;
        self.i += o.i;
    }
}

/// Rotation Q with Q e_z = a (a unit), exact for the coordinate axes.
fn align_z(a: &Vector3<f64>) -> Matrix3<f64> {
    let close = |v: Vector3<f64>| (a - v).norm() < 1e-12;
    if close(Vector3::z()) {
        return Matrix3::identity();
    }
    if close(-Vector3::z()) {
        return Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
    }
    if close(Vector3::x()) {
        return Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0); // Ry(+π/2)
    }
    if close(-Vector3::x()) {
        return Matrix3::new(0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0); // Ry(−π/2)
    }
    if close(Vector3::y()) {
        return Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0); // Rx(−π/2)
    }
    if close(-Vector3::y()) {
        return Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0); // Rx(+π/2)
    }
    // Rodrigues: rotate e_z onto a about k = e_z × a.
    let z = Vector3::z();
    let k = z.cross(a);
    let s = k.norm();
    let c = a.z;
    let k = k / s;
    let kx = k.cross_matrix();
    Matrix3::identity() + s * kx + (1.0 - c) * kx * kx
}

fn rz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

fn from_arr3(m: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::new(m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2])
}

/// The frame pass: re-chooses every body frame, keeping its z axis on the joint axis, so that
/// the constant joint transforms are as sparse as (modified) Denavit–Hartenberg frames, for any
/// URDF.
///
/// Body i's frame may rotate about and slide along its own z axis (angle β_i, shift δ_i) without
/// changing the physics. Going from the root outwards:
/// 1. the constant rotation of body i's joint is split as `rot = Rz(γ) Rx(α) Rz(φ)` (z-x-z
///    Euler angles) and `Rz(φ)` is folded into the joint angle (`offset += φ`), leaving
///    `rot = Rz(γ) Rx(α)` — third row `(0, sin α, cos α)`;
/// 2. β_i puts body i's x axis on the common normal between its joint axis and its first child's
///    joint axis, which makes γ = 0 for that child: its `rot` becomes `Rx(α)` exactly;
/// 3. a leaf (no child) turns its x axis towards its centre of mass, so `h_y = 0`;
/// 4. the first child slides along its own axis to the foot of that common normal, so its `pos`
///    is `(a, 0, d)` — the normal's length and the distance along body i's axis from body i's
///    origin to the normal (for parallel axes the child slides level with body i's origin:
///    `(a, 0, 0)`). A body whose parent is the fixed root also slides itself to the normal
///    (its own offset from the root costs nothing), giving its child `(a, 0, 0)`.
///
/// The origin acceleration `a_p + W_p pos` and the wrench transfer `pos × f` then cost two
/// products per component pair instead of three. Sines and cosines of the folded angles are
/// computed once per joint (`q + offset`); the inertias are re-expressed in the new frames.
fn optimise_frames(bodies: &mut [Body], inertias: &mut [Inertia], links: &mut [LinkPlacement]) {
    let n = bodies.len();
    for i in 0..n {
        // 1. Fold the z rotation on the joint side into the joint angle (revolute only).
        if bodies[i].motion == Motion::Revolute {
            let r = from_arr3(&bodies[i].rot);
            let phi = f64::atan2(-r[(0, 1)], r[(0, 0)]);
            let phi = {
                let s_alpha = (r[(2, 0)].powi(2) + r[(2, 1)].powi(2)).sqrt();
                if s_alpha > 1e-9 {
                    f64::atan2(r[(2, 0)], r[(2, 1)])
                } else {
                    phi
                }
            };
            let mut folded = r * rz(-phi);
            snap(folded.as_mut_slice(), SNAP);
            bodies[i].rot = to_arr3(&folded);
            bodies[i].offset += phi;
        }
        // 2. Choose β_i (and δ_i for children of the root), and the first child's slide t.
        let Some(c) = (i + 1..n).find(|&k| bodies[k].parent == Some(i)) else {
            // A leaf: no child transform to make sparse, so turn x towards the centre of mass
            // instead (h = (h_x, 0, h_z): the force W h needs one column of W, not two).
            let h = inertias[i].h;
            if bodies[i].motion == Motion::Revolute && h.x.hypot(h.y) > 1e-12 * h.norm() {
                move_frame(bodies, inertias, links, i, f64::atan2(h.y, h.x), 0.0);
            }
            continue;
        };
        let self_slide = bodies[i].parent.is_none();
        let p = Vector3::from(bodies[c].pos);
        let u = from_arr3(&bodies[c].rot) * Vector3::z();
        let zxu = Vector3::z().cross(&u);
        let (beta, delta, t) = if zxu.norm() < 1e-9 {
            // Parallel axes: x towards the child axis; the child slides level with this origin.
            let w = Vector3::new(p.x, p.y, 0.0);
            let beta = if w.norm() > 1e-12 { f64::atan2(w.y, w.x) } else { 0.0 };
            let delta = if self_slide { p.z } else { 0.0 };
            (beta, delta, (delta - p.z) / u.z)
        } else {
            // Closest points s e_z and p + t u of the two lines.
            let b = u.z;
            let d = p.z;
            let e = u.dot(&p);
            let den = 1.0 - b * b;
            let s = (d - b * e) / den;
            let t = (b * d - e) / den;
            let foot = p + t * u;
            let normal = foot - Vector3::new(0.0, 0.0, s);
            let x = if normal.norm() > 1e-12 { normal } else { zxu };
            (f64::atan2(x.y, x.x), if self_slide { s } else { 0.0 }, t)
        };
        if beta != 0.0 || delta != 0.0 {
            move_frame(bodies, inertias, links, i, beta, delta);
        }
        if t.abs() > 1e-13 * (1.0 + p.norm()) {
            move_frame(bodies, inertias, links, c, 0.0, t);
        }
    }
}

/// Re-expresses body `i` in the frame `B · Tz(δ) · Rz(β)`: its joint origin (and, for prismatic
/// joints, its joint rotation; for revolute joints, its angle offset), its inertia, and its
/// children's joint transforms, and the placements of the links welded to it.
fn move_frame(
    bodies: &mut [Body],
    inertias: &mut [Inertia],
    links: &mut [LinkPlacement],
    i: usize,
    beta: f64,
    delta: f64,
) {
    let r = rz(beta);
    let shift = Vector3::new(0.0, 0.0, delta);
    for l in links.iter_mut().filter(|l| l.body == Some(i)) {
        let lr = r.transpose() * from_arr3(&l.rot);
        let lp = r.transpose() * (Vector3::from(l.pos) - shift);
        l.rot = to_arr3(&lr);
        l.pos = [lp.x, lp.y, lp.z];
    }
    {
        let b = &mut bodies[i];
        let rot = from_arr3(&b.rot);
        let ez = rot * Vector3::z();
        let mut pos = Vector3::from(b.pos) + delta * ez;
        snap(pos.as_mut_slice(), SNAP);
        b.pos = [pos.x, pos.y, pos.z];
        let lr = r.transpose() * from_arr3(&b.link_rot);
        let lp = r.transpose() * (Vector3::from(b.link_pos) - shift);
        b.link_rot = to_arr3(&lr);
        b.link_pos = [lp.x, lp.y, lp.z];
        match b.motion {
            Motion::Revolute => b.offset += beta,
            Motion::Prismatic => {
                let mut nr = rot * r;
                snap(nr.as_mut_slice(), SNAP);
                b.rot = to_arr3(&nr);
            }
        }
    }
    // Inertia of body i in B': via the CoM.
    let inertia = inertias[i];
    if inertia.m > 0.0 {
        let com = inertia.h / inertia.m;
        let skew = com.cross_matrix();
        let ic = inertia.i + inertia.m * skew * skew;
        let com2 = r.transpose() * (com - shift);
        inertias[i] =
            Inertia::of_link(inertia.m, com2, &(r.transpose() * ic * r), &Matrix3::identity(), &Vector3::zeros());
    } else {
        inertias[i].i = r.transpose() * inertia.i * r;
    }
    // Children of i are expressed in B'.
    for child in bodies.iter_mut().skip(i + 1).filter(|b| b.parent == Some(i)) {
        let mut rot = r.transpose() * from_arr3(&child.rot);
        let mut pos = r.transpose() * (Vector3::from(child.pos) - shift);
        snap(rot.as_mut_slice(), SNAP);
        snap(pos.as_mut_slice(), SNAP);
        child.rot = to_arr3(&rot);
        child.pos = [pos.x, pos.y, pos.z];
    }
}

/// Moves the multiple of π/2 nearest to each revolute offset into the constant rotation (an
/// exact signed permutation, so no operations), leaving |offset| ≤ π/4; an offset within 1e-13
/// of a multiple of π/2 becomes exactly 0 and costs no addition.
fn normalise_offsets(bodies: &mut [Body]) {
    use std::f64::consts::FRAC_PI_2;
    for b in bodies.iter_mut().filter(|b| b.motion == Motion::Revolute) {
        let k = (b.offset / FRAC_PI_2).round();
        let rest = b.offset - k * FRAC_PI_2;
        let quarter = (k as i64).rem_euclid(4);
        // Rz(k π/2), exact.
        let (c, s) = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)][quarter as usize];
        let turn = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
        let mut rot = from_arr3(&b.rot) * turn;
        snap(rot.as_mut_slice(), SNAP);
        b.rot = to_arr3(&rot);
        b.offset = if rest.abs() < 1e-13 { 0.0 } else { rest };
    }
}

/// Inertia regrouping (Khalil–Gautier base parameters, done numerically): moves every part of a
/// body's inertia that its own joint cannot observe into its parent, leaving the Lagrangian — and
/// so M, C, G and τ — exactly unchanged while the traced algorithms see fewer nonzero constants.
///
/// * Revolute joint: the part `P = (m, h = (0, 0, h_z), I = diag(I_yy, I_yy, 0))` is invariant
///   under the joint rotation Rz(q), so it moves with the body exactly as if it were welded to the
///   parent. It is added to the parent (at the joint frame, `rot`, `pos`) — or dropped when the
///   parent is the fixed root — and the body keeps `m = 0`, `h = (h_x, h_y, 0)`, `I − P`.
/// * Prismatic joint: the body does not rotate relative to its parent, so its rotational inertia
///   about its centre of mass moves to the parent; the body keeps its mass as a point mass.
///
/// Bodies are visited leaves first, so what a parent receives is regrouped again with it.
/// Run after the mass-matrix singularity check, which needs the physical inertias.
fn regroup_inertia(bodies: &mut [Body]) {
    for i in (0..bodies.len()).rev() {
        let b = &bodies[i];
        let h = Vector3::from(b.h);
        let inertia = from_arr3(&b.inertia);
        let (moved_m, moved_h, moved_i) = match b.motion {
            Motion::Revolute => {
                let iyy = inertia[(1, 1)];
                (b.mass, Vector3::new(0.0, 0.0, h.z), Matrix3::from_diagonal(&Vector3::new(iyy, iyy, 0.0)))
            }
            Motion::Prismatic => {
                let point =
                    if b.mass > 0.0 { -(h.cross_matrix() * h.cross_matrix()) / b.mass } else { Matrix3::zeros() };
                (0.0, Vector3::zeros(), inertia - point)
            }
        };
        let (parent, rot, pos) = (b.parent, from_arr3(&b.rot), Vector3::from(b.pos));
        bodies[i].set_inertia(b.mass - moved_m, h - moved_h, inertia - moved_i);
        let Some(p) = parent else { continue };
        // The moved part in parent coordinates, about the parent origin:
        // I' = R I Rᵀ − m [p]×² − [p]×[h']× − [h']×[p]×, h' = R h.
        let hr = rot * moved_h;
        let (px, hx) = (pos.cross_matrix(), hr.cross_matrix());
        let di = rot * moved_i * rot.transpose() - moved_m * px * px - px * hx - hx * px;
        let dh = hr + moved_m * pos;
        let pb = &bodies[p];
        let (pm, ph, pi) = (pb.mass + moved_m, Vector3::from(pb.h) + dh, from_arr3(&pb.inertia) + di);
        bodies[p].set_inertia(pm, ph, pi);
    }
}

fn snap(values: &mut [f64], rel: f64) {
    let scale = armgen_runtime::compare::max_abs_of(values.iter());
    for v in values.iter_mut() {
        if v.abs() <= rel * scale {
            *v = 0.0;
        } else if (v.abs() - 1.0).abs() <= rel && scale <= 1.0 + rel {
            *v = v.signum();
        }
    }
}

fn to_arr3(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [[m[(0, 0)], m[(0, 1)], m[(0, 2)]], [m[(1, 0)], m[(1, 1)], m[(1, 2)]], [m[(2, 0)], m[(2, 1)], m[(2, 2)]]]
}

const SNAP: f64 = 1e-13;

impl Model {
    /// Builds the derivation model. Errors name the file and the offending link or joint.
    pub fn from_description(desc: &Description) -> Result<Model> {
        let path = &desc.source;
        let nl = desc.links.len();
        if let Some(j) = desc.joints.iter().find(|j| j.parent >= nl || j.child >= nl) {
            return Err(Error::robot(
                path,
                format!("joint \"{}\"", j.name),
                format!("parent or child link index out of range ({nl} links)"),
                "index Description::links (a bug in the code that built the description)",
            ));
        }
        // Parent joint of each link.
        let mut parent_joint: Vec<Option<usize>> = vec![None; nl];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); nl];
        for (ji, j) in desc.joints.iter().enumerate() {
            if let Some(prev) = parent_joint[j.child] {
                return Err(Error::robot(
                    path,
                    format!("link \"{}\"", desc.links[j.child].name),
                    format!(
                        "link has two parents: joints \"{}\" and \"{}\" both name it as child",
                        desc.joints[prev].name, j.name
                    ),
                    "a URDF must be a tree: give each link exactly one parent joint (closed chains are not supported)",
                ));
            }
            parent_joint[j.child] = Some(ji);
            children[j.parent].push(ji);
        }
        let roots: Vec<usize> = (0..nl).filter(|&l| parent_joint[l].is_none()).collect();
        let root = match roots.as_slice() {
            [r] => *r,
            [] => {
                return Err(Error::robot(
                    path,
                    "kinematic tree",
                    "every link has a parent joint, so the joints form a cycle",
                    "remove the joint that closes the loop; a URDF must be a tree with one root link",
                ))
            }
            many => {
                let names: Vec<&str> = many.iter().map(|&l| desc.links[l].name.as_str()).collect();
                return Err(Error::robot(
                    path,
                    "kinematic tree",
                    format!("more than one root link: {}", names.join(", ")),
                    "connect every link to the tree with a joint (only the base link may have no parent)",
                ));
            }
        };
        // Depth-first walk; each link is welded to a body (None = the fixed root) at a transform.
        enum Attach {
            Fixed { body: Option<usize>, r: Matrix3<f64>, p: Vector3<f64> },
            Moving { joint: usize, parent: Option<usize>, r: Matrix3<f64>, p: Vector3<f64> },
        }
        let mut bodies: Vec<Body> = Vec::new();
        let mut inertias: Vec<Inertia> = Vec::new();
        let mut visited = vec![false; nl];
        let mut links: Vec<LinkPlacement> = Vec::with_capacity(nl);
        let mut stack = vec![(root, Attach::Fixed { body: None, r: Matrix3::identity(), p: Vector3::zeros() })];
        while let Some((link, attach)) = stack.pop() {
            visited[link] = true;
            let l = &desc.links[link];
            let (body, r, p) = match attach {
                Attach::Fixed { body, r, p } => (body, r, p),
                Attach::Moving { joint, parent, r, p } => {
                    let j = &desc.joints[joint];
                    let q = align_z(&j.axis);
                    let mut rot = r * q;
                    let mut pos = p;
                    snap(rot.as_mut_slice(), SNAP);
                    snap(pos.as_mut_slice(), SNAP);
                    bodies.push(Body {
                        joint: j.name.clone(),
                        link: l.name.clone(),
                        parent,
                        motion: if j.kind == JointKind::Prismatic { Motion::Prismatic } else { Motion::Revolute },
                        rot: to_arr3(&rot),
                        pos: [pos.x, pos.y, pos.z],
                        mass: 0.0,
                        h: [0.0; 3],
                        inertia: [[0.0; 3]; 3],
                        limits: j.limits,
                        continuous: j.kind == JointKind::Continuous,
                        offset: 0.0,
                        drive: j.drive,
                        link_rot: to_arr3(&q.transpose()),
                        link_pos: [0.0; 3],
                        standard: [0.0; 10],
                    });
                    inertias.push(Inertia::zero());
                    // The link frame is the body frame rotated by Qᵀ (Rot(a, q) = Q Rz(q) Qᵀ).
                    (Some(bodies.len() - 1), q.transpose(), Vector3::zeros())
                }
            };
            links.push(LinkPlacement {
                name: l.name.clone(),
                body,
                rot: to_arr3(&r),
                pos: [p.x, p.y, p.z],
                leaf: children[link].is_empty(),
            });
            if let Some(b) = body {
                inertias[b].add(&Inertia::of_link(l.mass, l.com, &l.inertia, &r, &p));
            }
            for &ji in children[link].iter().rev() {
                let j = &desc.joints[ji];
                let rj = r * j.rotation;
                let pj = r * j.translation + p;
                let next = if j.kind == JointKind::Fixed {
                    Attach::Fixed { body, r: rj, p: pj }
                } else {
                    Attach::Moving { joint: ji, parent: body, r: rj, p: pj }
                };
                stack.push((j.child, next));
            }
        }
        if let Some(l) = (0..nl).find(|&l| !visited[l]) {
            return Err(Error::robot(
                path,
                format!("link \"{}\"", desc.links[l].name),
                "the link is not connected to the root: its joints form a cycle",
                "remove the joint that closes the loop; a URDF must be a tree with one root link",
            ));
        }
        if bodies.is_empty() {
            return Err(Error::robot(
                path,
                "kinematic tree",
                "the robot has no revolute, continuous or prismatic joint",
                "add at least one moving joint",
            ));
        }
        optimise_frames(&mut bodies, &mut inertias, &mut links);
        normalise_offsets(&mut bodies);
        for (b, inertia) in bodies.iter_mut().zip(&inertias) {
            b.set_inertia(inertia.m, inertia.h, inertia.i);
            let (r, p) = (from_arr3(&b.link_rot), Vector3::from(b.link_pos));
            b.standard = body_to_link(inertia.m, &inertia.h, &inertia.i, &r, &p);
        }
        // A subtree without mass and inertia makes M singular.
        let n = bodies.len();
        let mut weight: Vec<f64> =
            bodies.iter().map(|b| b.mass + b.inertia.iter().flatten().map(|x| x.abs()).sum::<f64>()).collect();
        for k in (0..n).rev() {
            if let Some(p) = bodies[k].parent {
                weight[p] += weight[k];
            }
        }
        if let Some(k) = (0..n).find(|&k| weight[k] == 0.0) {
            return Err(Error::robot(
                path,
                format!("joint \"{}\"", bodies[k].joint),
                "everything this joint moves has zero mass and inertia (no <inertial>, or mass 0), so the mass matrix is singular",
                "add an <inertial> to the link(s) it moves, or make the joint fixed",
            ));
        }
        regroup_inertia(&mut bodies);
        Ok(Model { name: desc.name.clone(), gravity: [desc.gravity.x, desc.gravity.y, desc.gravity.z], bodies, links })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The standard parameters of a body whose child link has no fixed descendants are the
    /// link's own inertial, moved to the link origin; and [`link_to_body`] inverts
    /// [`body_to_link`].
    #[test]
    fn standard_parameters_are_the_links_inertial_in_its_frame() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../urdf/panda.urdf"));
        let desc = crate::front::load(path).unwrap();
        let model = Model::from_description(&desc).unwrap();
        let mut checked = 0;
        for b in &model.bodies {
            let j = desc.joints.iter().find(|j| j.name == b.joint).unwrap();
            if desc.joints.iter().any(|k| k.parent == j.child && k.kind == JointKind::Fixed) {
                continue; // fixed descendants may be merged in
            }
            let l = &desc.links[j.child];
            let c = l.com;
            let io = l.inertia - l.mass * c.cross_matrix() * c.cross_matrix();
            let want = [
                l.mass,
                l.mass * c.x,
                l.mass * c.y,
                l.mass * c.z,
                io[(0, 0)],
                io[(0, 1)],
                io[(1, 1)],
                io[(0, 2)],
                io[(1, 2)],
                io[(2, 2)],
            ];
            for (k, (got, want)) in b.standard.iter().zip(&want).enumerate() {
                assert!((got - want).abs() < 1e-12, "{} param {k}: {got} vs {want}", b.joint);
            }
            checked += 1;
        }
        assert!(checked >= 6, "only {checked} bodies checked");
        let r = rz(0.3) * align_z(&Vector3::new(0.2, -0.5, 0.7).normalize());
        let p = Vector3::new(0.1, -0.2, 0.3);
        let std = model.bodies[2].standard;
        let (m, h, i) = link_to_body(&std, &r, &p);
        let back = body_to_link(m, &h, &i, &r, &p);
        for k in 0..10 {
            assert!((back[k] - std[k]).abs() < 1e-12 * (1.0 + std[k].abs()));
        }
    }
}
