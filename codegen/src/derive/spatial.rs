//! 3-vectors, joint transforms and the spatial helpers every algorithm of [`super`] shares:
//! joint trigonometry, origins, wrench and inertia transforms, motion/force pairings.

use super::body_params::BodyParams;
use crate::ir::Scalar;
use crate::model::{Body, Model, Motion};

/// A 3-vector.
pub type V3<S> = [S; 3];

pub(super) fn add<S: Scalar>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub(super) fn scale<S: Scalar>(k: S, a: &V3<S>) -> V3<S> {
    [k * a[0], k * a[1], k * a[2]]
}
pub(super) fn cross<S: Scalar>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
pub(super) fn lit3<S: Scalar>(ctx: &S, v: &[f64; 3]) -> V3<S> {
    [ctx.lit(v[0]), ctx.lit(v[1]), ctx.lit(v[2])]
}
/// Constant matrix times vector.
pub(super) fn cmul<S: Scalar>(m: &[[f64; 3]; 3], v: &V3<S>) -> V3<S> {
    let ctx = v[0];
    let row = |r: &[f64; 3]| {
        let mut acc = ctx.zero();
        for k in 0..3 {
            if r[k] != 0.0 {
                acc += ctx.lit(r[k]) * v[k];
            }
        }
        acc
    };
    [row(&m[0]), row(&m[1]), row(&m[2])]
}
/// Transposed constant matrix times vector.
pub(super) fn cmul_t<S: Scalar>(m: &[[f64; 3]; 3], v: &V3<S>) -> V3<S> {
    let t = [[m[0][0], m[1][0], m[2][0]], [m[0][1], m[1][1], m[2][1]], [m[0][2], m[1][2], m[2][2]]];
    cmul(&t, v)
}

/// The joint state of one body as scalars: q, and sin q, cos q for revolute joints.
#[derive(Clone, Copy)]
pub struct JointTrig<S> {
    pub(super) q: S,
    pub(super) s: S,
    pub(super) c: S,
}

impl<S: Scalar> JointTrig<S> {
    pub(super) fn new(b: &Body, q: S) -> Self {
        match b.motion {
            Motion::Revolute => {
                let angle = if b.offset == 0.0 { q } else { q + q.lit(b.offset) };
                JointTrig { q, s: angle.sin(), c: angle.cos() }
            }
            Motion::Prismatic => JointTrig { q, s: q.zero(), c: q.lit(1.0) },
        }
    }
    /// Rz(q)ᵀ v (parent-joint-frame vector into body coordinates); identity for prismatic.
    pub(super) fn rz_t(&self, v: &V3<S>) -> V3<S> {
        [self.c * v[0] + self.s * v[1], self.c * v[1] - self.s * v[0], v[2]]
    }
    /// Rz(q) v.
    pub(super) fn rz(&self, v: &V3<S>) -> V3<S> {
        [self.c * v[0] - self.s * v[1], self.s * v[0] + self.c * v[1], v[2]]
    }
}

/// Per-body joint trigonometry, shared by every algorithm traced in one graph.
pub fn joint_trig<S: Scalar>(model: &Model, q: &[S]) -> Vec<JointTrig<S>> {
    model.bodies.iter().zip(q).map(|(b, &qi)| JointTrig::new(b, qi)).collect()
}

/// Origin of body `b` in its parent's coordinates: `pos`, plus `q·rot e_z` for prismatic joints.
pub(super) fn origin<S: Scalar>(b: &Body, j: &JointTrig<S>) -> V3<S> {
    let p = lit3(&j.q, &b.pos);
    match b.motion {
        Motion::Revolute => p,
        Motion::Prismatic => {
            let z = [j.q.lit(b.rot[0][2]), j.q.lit(b.rot[1][2]), j.q.lit(b.rot[2][2])];
            add(&p, &scale(j.q, &z))
        }
    }
}

/// Parent-coordinates vector into body coordinates: (rot Rz(q))ᵀ v.
pub(super) fn to_body<S: Scalar>(b: &Body, j: &JointTrig<S>, v: &V3<S>) -> V3<S> {
    j.rz_t(&cmul_t(&b.rot, v))
}
/// Body-coordinates vector into parent coordinates: rot Rz(q) v.
pub(super) fn to_parent<S: Scalar>(b: &Body, j: &JointTrig<S>, v: &V3<S>) -> V3<S> {
    cmul(&b.rot, &j.rz(v))
}

/// Body `b`'s joint origin split along its joint axis: `pos = slide · rot e_z + normal`, with
/// `slide = (rotᵀ pos)_z`. For DH-like frames `normal = (a, 0, 0)`. `None` when the split would
/// not make the constant offset sparser (then the plain cross product with `pos` is cheaper).
pub(super) fn split_origin(b: &Body) -> Option<(f64, [f64; 3])> {
    let axis = [b.rot[0][2], b.rot[1][2], b.rot[2][2]];
    let slide = axis[0] * b.pos[0] + axis[1] * b.pos[1] + axis[2] * b.pos[2];
    let scale = armgen_runtime::compare::max_abs_of(b.pos);
    let mut normal = [0.0; 3];
    for k in 0..3 {
        let v = b.pos[k] - slide * axis[k];
        normal[k] = if v.abs() <= 1e-13 * scale { 0.0 } else { v };
    }
    let nnz = |v: &[f64; 3]| v.iter().filter(|x| **x != 0.0).count();
    let prismatic = b.motion == Motion::Prismatic;
    (prismatic || (slide != 0.0 && nnz(&normal) < nnz(&b.pos))).then_some((slide, normal))
}

/// Moves a wrench (moment about the body origin, force), body coordinates, into the parent's
/// coordinates about the parent origin: `f_p = rot Rz f`, `n_p = rot Rz n + origin × f_p`.
///
/// The translation is applied in two parts where that is cheaper: the slide along the joint axis
/// in the joint frame (`(d + q) e_z × f`, 2 products) and the common normal in the parent frame
/// (1 nonzero for DH-like frames) — 14 instead of 18 operations for the moment of a DH link.
pub(super) fn wrench_to_parent<S: Scalar>(b: &Body, j: &JointTrig<S>, n: &V3<S>, f: &V3<S>) -> (V3<S>, V3<S>) {
    match split_origin(b) {
        Some((slide, normal)) => {
            let (fj, nj) = (j.rz(f), j.rz(n));
            let d = match b.motion {
                Motion::Revolute => j.q.lit(slide),
                Motion::Prismatic => j.q + j.q.lit(slide),
            };
            let nj = [nj[0] - d * fj[1], nj[1] + d * fj[0], nj[2]];
            let fp = cmul(&b.rot, &fj);
            let np = add(&cmul(&b.rot, &nj), &cross(&lit3(&j.q, &normal), &fp));
            (np, fp)
        }
        None => {
            let fp = to_parent(b, j, f);
            (add(&to_parent(b, j, n), &cross(&origin(b, j), &fp)), fp)
        }
    }
}

/// `W = [ω̇]× + [ω]×[ω]×`, so that `ω̇ × r + ω × (ω × r) = W r` for any r: built once per body
/// (6 products), then applied to every child origin and to the body's first moment.
pub(super) fn accel_matrix<S: Scalar>(w: &V3<S>, wd: &V3<S>) -> [[S; 3]; 3] {
    let (xx, yy, zz) = (w[0] * w[0], w[1] * w[1], w[2] * w[2]);
    let (xy, xz, yz) = (w[0] * w[1], w[0] * w[2], w[1] * w[2]);
    [[-(yy + zz), xy - wd[2], xz + wd[1]], [xy + wd[2], -(xx + zz), yz - wd[0]], [xz - wd[1], yz + wd[0], -(xx + yy)]]
}

pub(super) fn mat_vec<S: Scalar>(m: &[[S; 3]; 3], v: &V3<S>) -> V3<S> {
    let row = |r: &[S; 3]| r[0] * v[0] + r[1] * v[1] + r[2] * v[2];
    [row(&m[0]), row(&m[1]), row(&m[2])]
}

/// A symmetric rigid-body inertia in some frame: mass, first moment, inertia about the origin
/// stored as [xx, yy, zz, xy, xz, yz].
#[derive(Clone, Copy)]
pub(super) struct SymInertia<S> {
    pub(super) m: S,
    pub(super) h: V3<S>,
    pub(super) i: [S; 6],
}

impl<S: Scalar> SymInertia<S> {
    pub(super) fn of_params(p: &BodyParams<S>) -> Self {
        let i = &p.i;
        SymInertia { m: p.m, h: p.h, i: [i[0][0], i[1][1], i[2][2], i[0][1], i[0][2], i[1][2]] }
    }
    pub(super) fn full(&self) -> [[S; 3]; 3] {
        let i = &self.i;
        [[i[0], i[3], i[4]], [i[3], i[1], i[5]], [i[4], i[5], i[2]]]
    }
    pub(super) fn add(&mut self, o: &Self) {
        self.m += o.m;
        for k in 0..3 {
            self.h[k] += o.h[k];
        }
        for k in 0..6 {
            self.i[k] += o.i[k];
        }
    }
    /// The moment part of the force of this inertia moving with (ω, v): I ω + h × v.
    pub(super) fn times_ang(&self, (w, v): &Motion6<S>) -> V3<S> {
        add(&mat_vec(&self.full(), w), &cross(&self.h, v))
    }
    /// The force part of the same: m v + ω × h.
    pub(super) fn times_lin(&self, (w, v): &Motion6<S>) -> V3<S> {
        add(&scale(self.m, v), &cross(w, &self.h))
    }
    /// Expressed in the parent body's frame (rotation `rot · Rz(q)`, origin `r`).
    pub(super) fn in_parent(&self, b: &Body, j: &JointTrig<S>, r: &V3<S>) -> Self {
        // 1. Rz(q) I Rz(q)ᵀ in closed form (identity for prismatic joints).
        let i = &self.i;
        let (xx, yy, zz, xy, xz, yz) = (i[0], i[1], i[2], i[3], i[4], i[5]);
        let rz_i = match b.motion {
            Motion::Prismatic => *i,
            Motion::Revolute => {
                let (c, s) = (j.c, j.s);
                let cc = c * c;
                let ss = s * s;
                let cs = c * s;
                let two_cs_xy = (cs + cs) * xy;
                let nxx = cc * xx + ss * yy - two_cs_xy;
                let nyy = xx + yy - nxx;
                let nxy = cs * (xx - yy) + (cc - ss) * xy;
                [nxx, nyy, zz, nxy, c * xz - s * yz, s * xz + c * yz]
            }
        };
        let hz = j.rz(&self.h);
        // 2. rot · J · rotᵀ with rot constant.
        let full = [[rz_i[0], rz_i[3], rz_i[4]], [rz_i[3], rz_i[1], rz_i[5]], [rz_i[4], rz_i[5], rz_i[2]]];
        let rot = &b.rot;
        let ctx = self.m;
        let is_identity = (0..3).all(|a| (0..3).all(|c| rot[a][c] == if a == c { 1.0 } else { 0.0 }));
        let jr = if is_identity {
            rz_i
        } else {
            // T = rot · full
            let mut t = [[ctx.zero(); 3]; 3];
            for a in 0..3 {
                for c in 0..3 {
                    let mut acc = ctx.zero();
                    for k in 0..3 {
                        if rot[a][k] != 0.0 {
                            acc += ctx.lit(rot[a][k]) * full[k][c];
                        }
                    }
                    t[a][c] = acc;
                }
            }
            let entry = |a: usize, c: usize| {
                let mut acc = ctx.zero();
                for k in 0..3 {
                    if rot[c][k] != 0.0 {
                        acc += t[a][k] * ctx.lit(rot[c][k]);
                    }
                }
                acc
            };
            [entry(0, 0), entry(1, 1), entry(2, 2), entry(0, 1), entry(0, 2), entry(1, 2)]
        };
        let h = cmul(rot, &hz);
        // 3. Shift the origin by r: I_P = J + 2(h·r)1 − h rᵀ − r hᵀ + m (r·r 1 − r rᵀ).
        let m = self.m;
        let hr = h[0] * r[0] + h[1] * r[1] + h[2] * r[2];
        let mr = scale(m, r);
        let rr = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        let diag = |k: usize| jr[k] + (hr + hr) - (h[k] * r[k] + h[k] * r[k]) + m * rr - mr[k] * r[k];
        let off = |a: usize, c: usize, k: usize| jr[k] - h[a] * r[c] - r[a] * h[c] - mr[a] * r[c];
        SymInertia { m, h: add(&h, &mr), i: [diag(0), diag(1), diag(2), off(0, 1, 3), off(0, 2, 4), off(1, 2, 5)] }
    }
}

/// A force (moment about the frame origin, force) in some body's coordinates.
pub type Force<S> = (V3<S>, V3<S>);

/// The component of a force along body `b`'s joint axis S (S · f).
pub(super) fn along_axis<S: Scalar>(b: &Body, f: &Force<S>) -> S {
    match b.motion {
        Motion::Revolute => f.0[2],
        Motion::Prismatic => f.1[2],
    }
}

/// A motion vector (angular, linear) in some body's coordinates.
pub(super) type Motion6<S> = (V3<S>, V3<S>);

/// Ṡ_j = v_j × S_j of every joint in its body's coordinates, from the body velocities (ω, v).
pub(super) fn axis_rates<S: Scalar>(model: &Model, w: &[V3<S>], v: &[V3<S>]) -> Vec<Motion6<S>> {
    let z = w[0][0].zero();
    (0..model.dof())
        .map(|j| match model.bodies[j].motion {
            Motion::Revolute => ([w[j][1], -w[j][0], z], [v[j][1], -v[j][0], z]),
            Motion::Prismatic => ([z, z, z], [w[j][1], -w[j][0], z]),
        })
        .collect()
}

/// The pairing of a motion and a force.
pub(super) fn dot6<S: Scalar>(a: &Motion6<S>, f: &Force<S>) -> S {
    let mut acc = a.0[0].zero();
    for k in 0..3 {
        acc += a.0[k] * f.0[k] + a.1[k] * f.1[k];
    }
    acc
}

/// `S_b ×* h` for body b's joint axis S_b and a momentum h = (angular, linear).
pub(super) fn axis_cross<S: Scalar>(b: &Body, ang: &V3<S>, lin: &V3<S>) -> Force<S> {
    let z = ang[0].zero();
    match b.motion {
        Motion::Revolute => ([-ang[1], ang[0], z], [-lin[1], lin[0], z]),
        Motion::Prismatic => ([-lin[1], lin[0], z], [z, z, z]),
    }
}
