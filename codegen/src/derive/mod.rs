//! Recursive dynamics algorithms written once over [`Scalar`], traced with [`crate::ir::Sym`]
//! to build the IR (and runnable on `f64` for quick checks).
//!
//! All quantities are 3-vectors in body coordinates (body frames as defined in
//! [`crate::model`]): ω angular velocity, a linear acceleration of the body origin, f/n force and
//! moment about the body origin. Every joint is a rotation about or a translation along its body
//! z axis, so joint transforms are `rot · Rz(q)` with `rot` constant.
//!
//! * [`rnea`] — recursive Newton–Euler inverse dynamics, O(n).
//! * [`crba`] — composite-rigid-body mass matrix, O(n·depth).
//! * [`momentum`] — generalized momentum p = M(q) q̇ in O(n), used to build the
//!   Christoffel-consistent Coriolis matrix by differentiation (see [`functions`]).
//! * [`ltdl_solve`] — Featherstone's sparse LᵀDL factorisation and solve of M x = b, which
//!   exploits branch-induced sparsity: no fill-in, one division per joint.
//! * [`linear`] — the dense LDLᵀ solve and C(q, q̇) v by polarisation (used by the controllers).

pub mod functions;
pub mod kinematics;
pub mod linear;
pub mod task;

pub use linear::{coriolis_times, ldlt_solve};

use crate::ir::Scalar;
use crate::model::{Body, Model, Motion};

/// A 3-vector.
pub type V3<S> = [S; 3];

fn add<S: Scalar>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale<S: Scalar>(k: S, a: &V3<S>) -> V3<S> {
    [k * a[0], k * a[1], k * a[2]]
}
fn cross<S: Scalar>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn lit3<S: Scalar>(ctx: &S, v: &[f64; 3]) -> V3<S> {
    [ctx.lit(v[0]), ctx.lit(v[1]), ctx.lit(v[2])]
}
/// Constant matrix times vector.
fn cmul<S: Scalar>(m: &[[f64; 3]; 3], v: &V3<S>) -> V3<S> {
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
fn cmul_t<S: Scalar>(m: &[[f64; 3]; 3], v: &V3<S>) -> V3<S> {
    let t = [[m[0][0], m[1][0], m[2][0]], [m[0][1], m[1][1], m[2][1]], [m[0][2], m[1][2], m[2][2]]];
    cmul(&t, v)
}

/// The joint state of one body as scalars: q, and sin q, cos q for revolute joints.
#[derive(Clone, Copy)]
pub struct JointTrig<S> {
    q: S,
    s: S,
    c: S,
}

impl<S: Scalar> JointTrig<S> {
    fn new(b: &Body, q: S) -> Self {
        match b.motion {
            Motion::Revolute => {
                let angle = if b.offset == 0.0 { q } else { q + q.lit(b.offset) };
                JointTrig { q, s: angle.sin(), c: angle.cos() }
            }
            Motion::Prismatic => JointTrig { q, s: q.zero(), c: q.lit(1.0) },
        }
    }
    /// Rz(q)ᵀ v (parent-joint-frame vector into body coordinates); identity for prismatic.
    fn rz_t(&self, v: &V3<S>) -> V3<S> {
        [self.c * v[0] + self.s * v[1], self.c * v[1] - self.s * v[0], v[2]]
    }
    /// Rz(q) v.
    fn rz(&self, v: &V3<S>) -> V3<S> {
        [self.c * v[0] - self.s * v[1], self.s * v[0] + self.c * v[1], v[2]]
    }
}

/// Per-body joint trigonometry, shared by every algorithm traced in one graph.
pub fn joint_trig<S: Scalar>(model: &Model, q: &[S]) -> Vec<JointTrig<S>> {
    model.bodies.iter().zip(q).map(|(b, &qi)| JointTrig::new(b, qi)).collect()
}

/// Origin of body `b` in its parent's coordinates: `pos`, plus `q·rot e_z` for prismatic joints.
fn origin<S: Scalar>(b: &Body, j: &JointTrig<S>) -> V3<S> {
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
fn to_body<S: Scalar>(b: &Body, j: &JointTrig<S>, v: &V3<S>) -> V3<S> {
    j.rz_t(&cmul_t(&b.rot, v))
}
/// Body-coordinates vector into parent coordinates: rot Rz(q) v.
fn to_parent<S: Scalar>(b: &Body, j: &JointTrig<S>, v: &V3<S>) -> V3<S> {
    cmul(&b.rot, &j.rz(v))
}

/// Body `b`'s joint origin split along its joint axis: `pos = slide · rot e_z + normal`, with
/// `slide = (rotᵀ pos)_z`. For DH-like frames `normal = (a, 0, 0)`. `None` when the split would
/// not make the constant offset sparser (then the plain cross product with `pos` is cheaper).
fn split_origin(b: &Body) -> Option<(f64, [f64; 3])> {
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
fn wrench_to_parent<S: Scalar>(b: &Body, j: &JointTrig<S>, n: &V3<S>, f: &V3<S>) -> (V3<S>, V3<S>) {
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
fn accel_matrix<S: Scalar>(w: &V3<S>, wd: &V3<S>) -> [[S; 3]; 3] {
    let (xx, yy, zz) = (w[0] * w[0], w[1] * w[1], w[2] * w[2]);
    let (xy, xz, yz) = (w[0] * w[1], w[0] * w[2], w[1] * w[2]);
    [[-(yy + zz), xy - wd[2], xz + wd[1]], [xy + wd[2], -(xx + zz), yz - wd[0]], [xz - wd[1], yz + wd[0], -(xx + yy)]]
}

fn mat_vec<S: Scalar>(m: &[[S; 3]; 3], v: &V3<S>) -> V3<S> {
    let row = |r: &[S; 3]| r[0] * v[0] + r[1] * v[1] + r[2] * v[2];
    [row(&m[0]), row(&m[1]), row(&m[2])]
}

/// The parameters the dynamics algorithms multiply by, per body in body coordinates: the rigid
/// body's mass, first moment and inertia about the body origin, and the joint's drive train.
/// Constants for the folded code ([`Params::folded`]), or expressions of input parameters
/// ([`Params::from_standard`]) for the regressor and the run-time-parameter variants.
#[derive(Clone, Copy)]
pub struct BodyParams<S> {
    /// Mass.
    pub m: S,
    /// First mass moment m·c.
    pub h: V3<S>,
    /// Rotational inertia about the body-frame origin (symmetric).
    pub i: [[S; 3]; 3],
    /// Drive train `[I_a, f_v, f_c, f_o]`.
    pub drive: [S; 4],
}

/// [`BodyParams`] of every body, in joint order.
#[derive(Clone)]
pub struct Params<S>(pub Vec<BodyParams<S>>);

impl<S: Scalar> Params<S> {
    /// The model's own parameters (after its regrouping) as constants in `ctx`'s context.
    pub fn folded(model: &Model, ctx: &S) -> Self {
        Params(
            model
                .bodies
                .iter()
                .map(|b| {
                    let d = &b.drive;
                    BodyParams {
                        m: ctx.lit(b.mass),
                        h: lit3(ctx, &b.h),
                        i: b.inertia.map(|row| lit3(ctx, &row)),
                        drive: [ctx.lit(d.armature), ctx.lit(d.viscous), ctx.lit(d.coulomb), ctx.lit(d.offset)],
                    }
                })
                .collect(),
        )
    }

    /// Parameters from a vector of standard parameters `pi` (length
    /// [`crate::model::BODY_PARAMS`] · n + [`crate::model::DRIVE_PARAMS`] · n, the order of
    /// [`crate::params`]): per body 10 values in its child link frame, mapped linearly into the
    /// body frame ([`crate::model::link_to_body`], symbolically), then per joint the drive train.
    pub fn from_standard(model: &Model, pi: &[S]) -> Self {
        use crate::model::{BODY_PARAMS, DRIVE_PARAMS};
        let n = model.dof();
        assert_eq!(pi.len(), (BODY_PARAMS + DRIVE_PARAMS) * n, "standard parameter vector length");
        Params(
            model
                .bodies
                .iter()
                .enumerate()
                .map(|(k, b)| {
                    let p = &pi[BODY_PARAMS * k..BODY_PARAMS * (k + 1)];
                    let m = p[0];
                    let hl = [p[1], p[2], p[3]];
                    let il = [[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]];
                    let r = &b.link_rot;
                    let pos = lit3(&m, &b.link_pos);
                    let hr = cmul(r, &hl);
                    // r · il · rᵀ with r constant.
                    let ri: [V3<S>; 3] = [0, 1, 2].map(|c| cmul(r, &[il[0][c], il[1][c], il[2][c]]));
                    let rirt: [[S; 3]; 3] = [0, 1, 2].map(|a| {
                        let row = [ri[0][a], ri[1][a], ri[2][a]];
                        cmul(r, &row)
                    });
                    // − m [p]×² − [p]×[hr]× − [hr]×[p]×: for vectors a, b,
                    // ([a]×[b]×)_ij = b_i a_j − (a·b) δ_ij.
                    let dot = |a: &V3<S>, c: &V3<S>| a[0] * c[0] + a[1] * c[1] + a[2] * c[2];
                    let (pp, ph) = (dot(&pos, &pos), dot(&pos, &hr));
                    let i: [[S; 3]; 3] = [0, 1, 2].map(|a| {
                        [0, 1, 2].map(|c| {
                            let mut v = rirt[a][c] - m * (pos[a] * pos[c]) - (hr[a] * pos[c] + pos[a] * hr[c]);
                            if a == c {
                                v += m * pp + (ph + ph);
                            }
                            v
                        })
                    });
                    let h = add(&hr, &scale(m, &pos));
                    let d = &pi[BODY_PARAMS * n + DRIVE_PARAMS * k..BODY_PARAMS * n + DRIVE_PARAMS * (k + 1)];
                    BodyParams { m, h, i, drive: [d[0], d[1], d[2], d[3]] }
                })
                .collect(),
        )
    }
}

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

/// The mass matrix with the armature, on the model's parameters.
pub fn mass_matrix<S: Scalar>(model: &Model, jt: &[JointTrig<S>]) -> Vec<Vec<S>> {
    mass_matrix_with(model, &Params::folded(model, &jt[0].q), jt)
}

/// The drive train's friction `f_v q̇ + f_c tanh(q̇ / v_c) + f_o` on the model's parameters.
pub fn friction<S: Scalar>(model: &Model, qd: &[S]) -> Vec<S> {
    let z = vec![qd[0].zero(); qd.len()];
    drive_torque(model, &Params::folded(model, &qd[0]), qd, &z)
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
fn forward_momenta<S: Scalar>(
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

/// A symmetric rigid-body inertia in some frame: mass, first moment, inertia about the origin
/// stored as [xx, yy, zz, xy, xz, yz].
#[derive(Clone, Copy)]
struct SymInertia<S> {
    m: S,
    h: V3<S>,
    i: [S; 6],
}

impl<S: Scalar> SymInertia<S> {
    fn of_params(p: &BodyParams<S>) -> Self {
        let i = &p.i;
        SymInertia { m: p.m, h: p.h, i: [i[0][0], i[1][1], i[2][2], i[0][1], i[0][2], i[1][2]] }
    }
    fn full(&self) -> [[S; 3]; 3] {
        let i = &self.i;
        [[i[0], i[3], i[4]], [i[3], i[1], i[5]], [i[4], i[5], i[2]]]
    }
    fn add(&mut self, o: &Self) {
        self.m += o.m;
        for k in 0..3 {
            self.h[k] += o.h[k];
        }
        for k in 0..6 {
            self.i[k] += o.i[k];
        }
    }
    /// The moment part of the force of this inertia moving with (ω, v): I ω + h × v.
    fn times_ang(&self, (w, v): &Motion6<S>) -> V3<S> {
        add(&mat_vec(&self.full(), w), &cross(&self.h, v))
    }
    /// The force part of the same: m v + ω × h.
    fn times_lin(&self, (w, v): &Motion6<S>) -> V3<S> {
        add(&scale(self.m, v), &cross(w, &self.h))
    }
    /// Expressed in the parent body's frame (rotation `rot · Rz(q)`, origin `r`).
    fn in_parent(&self, b: &Body, j: &JointTrig<S>, r: &V3<S>) -> Self {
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

/// Composite-rigid-body algorithm: the full symmetric mass matrix M(q) as rows.
pub fn crba<S: Scalar>(model: &Model, jt: &[JointTrig<S>]) -> Vec<Vec<S>> {
    crba_parts(model, jt).m
}

/// A force (moment about the frame origin, force) in some body's coordinates.
pub type Force<S> = (V3<S>, V3<S>);

/// CRBA with its intermediate results.
pub struct CrbaParts<S> {
    /// The mass matrix.
    pub m: Vec<Vec<S>>,
    /// `cols[i]`: the force `F_i = I^C_i S_i` of column i expressed at joint i and at each of
    /// its ancestors j, as `(j, F_i in j's coordinates)`, nearest first.
    pub cols: Vec<Vec<(usize, Force<S>)>>,
    composite: Vec<SymInertia<S>>,
}

/// The component of a force along body `b`'s joint axis S (S · f).
fn along_axis<S: Scalar>(b: &Body, f: &Force<S>) -> S {
    match b.motion {
        Motion::Revolute => f.0[2],
        Motion::Prismatic => f.1[2],
    }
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
fn composites_with<S: Scalar>(model: &Model, params: &Params<S>, jt: &[JointTrig<S>]) -> Vec<SymInertia<S>> {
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

/// A motion vector (angular, linear) in some body's coordinates.
type Motion6<S> = (V3<S>, V3<S>);

/// Ṡ_j = v_j × S_j of every joint in its body's coordinates, from the body velocities (ω, v).
fn axis_rates<S: Scalar>(model: &Model, w: &[V3<S>], v: &[V3<S>]) -> Vec<Motion6<S>> {
    let z = w[0][0].zero();
    (0..model.dof())
        .map(|j| match model.bodies[j].motion {
            Motion::Revolute => ([w[j][1], -w[j][0], z], [v[j][1], -v[j][0], z]),
            Motion::Prismatic => ([z, z, z], [w[j][1], -w[j][0], z]),
        })
        .collect()
}

/// The pairing of a motion and a force.
fn dot6<S: Scalar>(a: &Motion6<S>, f: &Force<S>) -> S {
    let mut acc = a.0[0].zero();
    for k in 0..3 {
        acc += a.0[k] * f.0[k] + a.1[k] * f.1[k];
    }
    acc
}

/// `S_b ×* h` for body b's joint axis S_b and a momentum h = (angular, linear).
fn axis_cross<S: Scalar>(b: &Body, ang: &V3<S>, lin: &V3<S>) -> Force<S> {
    let z = ang[0].zero();
    match b.motion {
        Motion::Revolute => ([-ang[1], ang[0], z], [-lin[1], lin[0], z]),
        Motion::Prismatic => ([-lin[1], lin[0], z], [z, z, z]),
    }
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

/// How [`coriolis_matrix_with`] forms the time derivative of each column force `F_b = I^C_b S_b`
/// (both give the same matrix; which costs fewer operations depends on the tree).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InertiaRate {
    /// From `D^C_b`, the time derivative of the composite inertia in the world (every body's
    /// own motion adds to it): cheaper on long chains, where each body's term is shared by all
    /// of its ancestors.
    World,
    /// From `E_b`, the time derivative of the composite inertia in body b's own moving
    /// coordinates (only the joints inside the subtree add to it, and a leaf's is zero), plus
    /// `v_b ×* F_b`: cheaper on short branches.
    Body,
}

/// The Christoffel-consistent Coriolis matrix `C = ½ (Ṁ + N − Nᵀ)` in closed form, with
/// O(n·depth) force transforms and no differentiation of the traced code.
///
/// In world coordinates, with `F_b = I^C_b S_b` CRBA's column force, `K_b = I^C_b Ṡ_b`, `h^C_b`
/// the subtree momentum and `G_b = Ḟ_b = İ^C_b S_b + K_b` its time derivative:
/// `Ṁ_ab = Ṡ_a · F_b + S_a · G_b` and, from [`momentum_jacobian`],
/// `N_ab = Ṡ_b · F_a` (b ⪯ a), `N_ab = S_a · H_b` with `H_b = S_b ×* h^C_b + K_b` (a ≺ b). So for
/// a a strict ancestor of b:
/// * `C_ab = S_a · P_b` with `P_b = ½ (G_b + H_b)`;
/// * `C_ba = Ṡ_a · F_b + S_a · Q_b` with `Q_b = ½ (G_b − H_b)`;
/// * and `C_bb = ½ Ṁ_bb`.
///
/// İ^C_b is accumulated from the leaves like a composite inertia: the rate of an inertia moving
/// with spatial velocity (ω, v), `v ×* I − I v×`, has the shape of an inertia of zero mass (first
/// moment `ω × h + m v`, rotational part `[ω]× Ī − Ī [ω]× − ([v]×[h]× + [h]×[v]×)`); `form`
/// says in which coordinates ([`InertiaRate`]). Each pair then costs three force transforms
/// (F_b's are CRBA's own, shared with the mass matrix) and one dot product. Everything is traced
/// in one pass from the leaves, each column as soon as its subtree is complete, so that the
/// values a pair needs are computed close together (shorter live ranges in the emitted code).
pub fn coriolis_matrix_with<S: Scalar>(
    model: &Model,
    params: &Params<S>,
    jt: &[JointTrig<S>],
    qd: &[S],
    form: InertiaRate,
) -> Vec<Vec<S>> {
    let n = model.dof();
    let z = jt[0].q.zero();
    let half = z.lit(0.5);
    let (w, v, mut lin, mut ang) = forward_momenta(model, params, jt, qd);
    // v ×* I − I v× for a spatial velocity (ω, v) and an inertia I.
    let rate = |w: &V3<S>, v: &V3<S>, p: &SymInertia<S>| -> SymInertia<S> {
        let full = p.full();
        let hd = add(&cross(w, &p.h), &scale(p.m, v));
        let wx = [[z, -w[2], w[1]], [w[2], z, -w[0]], [-w[1], w[0], z]];
        // ([ω]× Ī)_ac; [ω]× Ī − Ī [ω]× is its symmetric part, doubled.
        let wi = |a: usize, c: usize| {
            let mut acc = z;
            for k in 0..3 {
                if a != k {
                    acc += wx[a][k] * full[k][c];
                }
            }
            acc
        };
        let vh = v[0] * p.h[0] + v[1] * p.h[1] + v[2] * p.h[2];
        let two_vh = vh + vh;
        let ent = |a: usize, c: usize| {
            let mut e = wi(a, c) + wi(c, a) - (p.h[a] * v[c] + v[a] * p.h[c]);
            if a == c {
                e += two_vh;
            }
            e
        };
        SymInertia { m: z, h: hd, i: [ent(0, 0), ent(1, 1), ent(2, 2), ent(0, 1), ent(0, 2), ent(1, 2)] }
    };
    let sdot = axis_rates(model, &w, &v);
    // Force and moment of a (composite) inertia for unit motion of joint `b`: I S.
    let times_axis = |b: &Body, c: &SymInertia<S>| -> Force<S> {
        match b.motion {
            Motion::Revolute => (c.full().map(|row| row[2]), [-c.h[1], c.h[0], z]),
            Motion::Prismatic => ([c.h[1], -c.h[0], z], [z, z, c.m]),
        }
    };
    let zero_inertia = SymInertia { m: z, h: [z, z, z], i: [z; 6] };
    // One pass from the leaves: when body b is reached, its subtree's composite inertia I^C_b,
    // rate and momentum are complete; its column is formed at once (so that each pair's terms
    // are computed together) and then the three are moved into the parent.
    let mut ic: Vec<SymInertia<S>> = params.0.iter().map(SymInertia::of_params).collect();
    // World: D^C_b = Σ_{k ⪰ b} rate(v_k, I_k). Body: E_b = Σ over the joints c inside the
    // subtree of rate(S_c q̇_c, I^C_c), each moved into b's coordinates.
    // (World: each body's own term is formed when first needed, and first in its sum.)
    let mut dc: Vec<Option<SymInertia<S>>> = vec![None; n];
    let start = |k: usize| match form {
        InertiaRate::World => rate(&w[k], &v[k], &SymInertia::of_params(&params.0[k])),
        InertiaRate::Body => zero_inertia,
    };
    let mut cm = vec![vec![z; n]; n];
    for b in (0..n).rev() {
        let body = &model.bodies[b];
        let c = ic[b];
        let dcb = *dc[b].get_or_insert_with(|| start(b));
        let fb = times_axis(body, &c);
        let ds = times_axis(body, &dcb);
        match body.parent {
            None => {
                // ½ Ṁ_bb = ½ S_b · E_b S_b = ½ S_b · D^C_b S_b + Ṡ_b · F_b.
                cm[b][b] = match form {
                    InertiaRate::Body => half * along_axis(body, &ds),
                    InertiaRate::World => half * along_axis(body, &ds) + dot6(&sdot[b], &fb),
                };
            }
            Some(parent) => {
                // S_b ×* h^C_b and K_b = I^C_b Ṡ_b
                let (sn, sf) = axis_cross(body, &ang[b], &lin[b]);
                let (kn, kf) = (c.times_ang(&sdot[b]), c.times_lin(&sdot[b]));
                let (mut pf, mut qf) = match form {
                    InertiaRate::World => {
                        // G ± H = D^C S + K ± (S ×* h^C + K)
                        let p = |d: &V3<S>, s: &V3<S>, k: &V3<S>| [0, 1, 2].map(|i| half * (d[i] + s[i]) + k[i]);
                        let m = |d: &V3<S>, s: &V3<S>| [0, 1, 2].map(|i| half * (d[i] - s[i]));
                        ((p(&ds.0, &sn, &kn), p(&ds.1, &sf, &kf)), (m(&ds.0, &sn), m(&ds.1, &sf)))
                    }
                    InertiaRate::Body => {
                        // G = E S + v ×* F, with v ×* (n, f) = (ω × n + v × f, ω × f).
                        let (wb, vb) = (&w[b], &v[b]);
                        let gn = add(&ds.0, &add(&cross(wb, &fb.0), &cross(vb, &fb.1)));
                        let gf = add(&ds.1, &cross(wb, &fb.1));
                        let (hn, hf) = (add(&sn, &kn), add(&sf, &kf));
                        let p = |a: &V3<S>, c: &V3<S>| [0, 1, 2].map(|k| half * (a[k] + c[k]));
                        let m = |a: &V3<S>, c: &V3<S>| [0, 1, 2].map(|k| half * (a[k] - c[k]));
                        ((p(&gn, &hn), p(&gf, &hf)), (m(&gn, &hn), m(&gf, &hf)))
                    }
                };
                cm[b][b] = match form {
                    InertiaRate::Body => half * along_axis(body, &ds),
                    InertiaRate::World => along_axis(body, &pf),
                };
                // F_b, P_b and Q_b carried up together.
                let mut fa = fb;
                let mut k = b;
                while let Some(a) = model.bodies[k].parent {
                    let kb = &model.bodies[k];
                    fa = wrench_to_parent(kb, &jt[k], &fa.0, &fa.1);
                    pf = wrench_to_parent(kb, &jt[k], &pf.0, &pf.1);
                    qf = wrench_to_parent(kb, &jt[k], &qf.0, &qf.1);
                    let ab = &model.bodies[a];
                    cm[a][b] = along_axis(ab, &pf);
                    cm[b][a] = dot6(&sdot[a], &fa) + along_axis(ab, &qf);
                    k = a;
                }
                // Into the parent: the composite inertia, its rate and the momentum.
                let (jtb, r) = (&jt[b], origin(body, &jt[b]));
                let mut e = dcb;
                if form == InertiaRate::Body {
                    let (jw, jv) = match body.motion {
                        Motion::Revolute => ([z, z, qd[b]], [z, z, z]),
                        Motion::Prismatic => ([z, z, z], [z, z, qd[b]]),
                    };
                    e.add(&rate(&jw, &jv, &c));
                }
                let moved = e.in_parent(body, jtb, &r);
                dc[parent].get_or_insert_with(|| start(parent)).add(&moved);
                let moved = c.in_parent(body, jtb, &r);
                ic[parent].add(&moved);
                let (ap, lp) = wrench_to_parent(body, jtb, &ang[b], &lin[b]);
                lin[parent] = add(&lin[parent], &lp);
                ang[parent] = add(&ang[parent], &ap);
            }
        }
    }
    cm
}

/// Solves M x = b by Featherstone's LᵀDL factorisation, which follows the tree: entries M_ij
/// with neither joint an ancestor of the other are structurally zero and stay zero (no fill-in).
/// One reciprocal per joint; no other division.
pub fn ltdl_solve<S: Scalar>(model: &Model, m: &[Vec<S>], b: &[S]) -> Vec<S> {
    let n = model.dof();
    let mut h: Vec<Vec<S>> = m.to_vec();
    let mut inv_d = vec![b[0].zero(); n];
    for k in (0..n).rev() {
        let inv = h[k][k].lit(1.0) / h[k][k];
        inv_d[k] = inv;
        let mut i = model.parent(k);
        while let Some(ii) = i {
            let a = h[k][ii] * inv;
            let mut j = Some(ii);
            while let Some(jj) = j {
                let upd = a * h[k][jj];
                h[ii][jj] -= upd;
                j = model.parent(jj);
            }
            h[k][ii] = a;
            i = model.parent(ii);
        }
    }
    // M = Lᵀ D L with L_ki = h[k][i] for ancestors i of k (unit diagonal).
    let mut x = b.to_vec();
    for k in (0..n).rev() {
        let mut j = model.parent(k);
        while let Some(jj) = j {
            let upd = h[k][jj] * x[k];
            x[jj] -= upd;
            j = model.parent(jj);
        }
    }
    for k in 0..n {
        x[k] *= inv_d[k];
    }
    for k in 0..n {
        let mut j = model.parent(k);
        while let Some(jj) = j {
            let upd = h[k][jj] * x[jj];
            x[k] -= upd;
            j = model.parent(jj);
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Both closed forms of [`coriolis_matrix_with`] against the Coriolis matrix of the
    /// independent numeric reference, on a serial arm, a tree of short legs and a tree with
    /// prismatic joints (only one form is compiled into each robot's code, so both are checked
    /// here).
    #[test]
    fn both_closed_forms_match_the_reference() {
        for file in ["sagittarius.toml", "quadruped_a1.urdf", "features.urdf", "ur5.urdf"] {
            let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../urdf")).join(file);
            let desc = crate::front::load(&path).unwrap();
            let model = Model::from_description(&desc).unwrap();
            let reference = armgen_runtime::reference::Model::new(&desc.to_reference()).unwrap();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
            let n = model.dof();
            for _ in 0..10 {
                let v = |rng: &mut rand_chacha::ChaCha8Rng| -> Vec<f64> {
                    (0..n).map(|_| rng.random_range(-2.0..2.0)).collect()
                };
                let (q, qd) = (v(&mut rng), v(&mut rng));
                let jt = joint_trig(&model, &q);
                let params = Params::folded(&model, &0.0);
                let want = reference
                    .coriolis_matrix(&nalgebra::DVector::from_vec(q), &nalgebra::DVector::from_vec(qd.clone()));
                for form in [InertiaRate::World, InertiaRate::Body] {
                    let got = coriolis_matrix_with(&model, &params, &jt, &qd, form);
                    let mut err = 0.0f64;
                    for i in 0..n {
                        for j in 0..n {
                            let e = (got[i][j] - want[(i, j)]).abs();
                            err = if e.is_nan() { f64::INFINITY } else { err.max(e) };
                        }
                    }
                    assert!(err <= 1e-10 * want.amax().max(1.0), "{file} {form:?}: {err:e}");
                }
            }
        }
    }
}
