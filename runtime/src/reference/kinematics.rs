//! Reference task-space kinematics and dynamics derivatives, independent of the code generator.
//!
//! [`Frames`] walks the raw [`Tree`] (fixed joints kept, no merging, the URDF frames as
//! written) from the root outwards once per call and carries, for every link, its pose and the
//! classical velocity and acceleration of its origin in root coordinates:
//! `ω_c = ω_p + a q̇`, `ω̇_c = ω̇_p + ω_p × a q̇ + a q̈` (revolute, world axis `a`);
//! `v_c = v_p + ω_p × r (+ a q̇)`, `p̈_c = p̈_p + ω̇_p × r + ω_p × (ω_p × r) (+ 2 ω_p × a q̇ + a q̈)`
//! with `r` the child origin relative to the parent's (the bracketed terms for prismatic joints).
//! The geometric Jacobian (`LOCAL_WORLD_ALIGNED`: linear velocity of the origin, then angular
//! velocity, root-frame axes) is that velocity recursion run with q̇ = e_k for each column k —
//! another method than the generator's `z × (p − p_k)` columns.
//!
//! The derivatives of inverse and forward dynamics are central finite differences of
//! [`Model::inverse_dynamics`] and [`Model::forward_dynamics`] ([`id_derivatives`],
//! [`fd_derivatives`]); their error is `h² |f'''| / 6` (truncation) plus about `ε |f| / h`
//! (rounding), so the caller picks `h` and can estimate the error from two steps.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::model::{JointKind, Tree};
use super::spatial::axis_angle;
use super::{Model, ReferenceError};

/// One link of the walk.
#[derive(Clone, Debug)]
struct WalkLink {
    name: String,
    parent: Option<usize>,
    kind: JointKind,
    rotation: Matrix3<f64>,
    translation: Vector3<f64>,
    axis: Vector3<f64>,
    dof: Option<usize>,
}

/// Pose, velocity and classical acceleration of a link frame in root coordinates.
#[derive(Clone, Copy, Debug)]
pub struct FrameState {
    /// Link axes in root coordinates (columns).
    pub rot: Matrix3<f64>,
    /// Origin (m).
    pub pos: Vector3<f64>,
    /// Linear velocity of the origin (m/s).
    pub v: Vector3<f64>,
    /// Angular velocity (rad/s).
    pub w: Vector3<f64>,
    /// Classical linear acceleration of the origin (m/s²).
    pub a: Vector3<f64>,
    /// Angular acceleration (rad/s²).
    pub wd: Vector3<f64>,
}

/// The links of a tree in depth-first pre-order, for task-space kinematics.
#[derive(Clone, Debug)]
pub struct Frames {
    links: Vec<WalkLink>,
    dof: usize,
}

impl Frames {
    /// Compiles `tree` (checked by [`Model::new`] first; the same joint order).
    ///
    /// # Errors
    ///
    /// Whatever [`Model::new`] refuses.
    pub fn new(tree: &Tree) -> Result<Frames, ReferenceError> {
        Model::new(tree)?;
        let n = tree.links.len();
        let mut parent_joint = vec![None; n];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (j, joint) in tree.joints.iter().enumerate() {
            parent_joint[joint.child] = Some(j);
            children[joint.parent].push(j);
        }
        let root = (0..n).find(|&l| parent_joint[l].is_none()).ok_or(ReferenceError::NoRoot)?;
        let mut links = Vec::with_capacity(n);
        let mut dof = 0;
        let mut stack = vec![(root, None)];
        while let Some((l, parent)) = stack.pop() {
            let index = links.len();
            let mut link = WalkLink {
                name: tree.links[l].name.clone(),
                parent,
                kind: JointKind::Fixed,
                rotation: Matrix3::identity(),
                translation: Vector3::zeros(),
                axis: Vector3::zeros(),
                dof: None,
            };
            if let (Some(_), Some(j)) = (parent, parent_joint[l]) {
                let joint = &tree.joints[j];
                link.kind = joint.kind;
                link.rotation = joint.rotation;
                link.translation = joint.translation;
                if joint.kind != JointKind::Fixed {
                    link.axis = joint.axis / joint.axis.norm();
                    link.dof = Some(dof);
                    dof += 1;
                }
            }
            links.push(link);
            for &j in children[l].iter().rev() {
                stack.push((tree.joints[j].child, Some(index)));
            }
        }
        Ok(Frames { links, dof })
    }

    /// Number of actuated joints.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Link names in walk order.
    pub fn link_names(&self) -> Vec<String> {
        self.links.iter().map(|l| l.name.clone()).collect()
    }

    /// Pose, velocity and classical acceleration of every link (walk order).
    ///
    /// # Panics
    ///
    /// If a vector's length differs from [`Frames::dof`].
    pub fn states(&self, q: &DVector<f64>, qd: &DVector<f64>, qdd: &DVector<f64>) -> Vec<FrameState> {
        assert!(q.len() == self.dof && qd.len() == self.dof && qdd.len() == self.dof, "state length");
        let z = Vector3::zeros();
        let mut out: Vec<FrameState> = Vec::with_capacity(self.links.len());
        for l in &self.links {
            let Some(p) = l.parent else {
                out.push(FrameState { rot: Matrix3::identity(), pos: z, v: z, w: z, a: z, wd: z });
                continue;
            };
            let s = out[p];
            let (x, xd, xdd) = l.dof.map_or((0.0, 0.0, 0.0), |k| (q[k], qd[k], qdd[k]));
            let joint_rot = s.rot * l.rotation;
            let a = joint_rot * l.axis;
            let (rot, pos) = match l.kind {
                JointKind::Revolute => (joint_rot * axis_angle(&l.axis, x), s.pos + s.rot * l.translation),
                JointKind::Prismatic => (joint_rot, s.pos + s.rot * l.translation + a * x),
                JointKind::Fixed => (joint_rot, s.pos + s.rot * l.translation),
            };
            let r = pos - s.pos;
            let mut st = FrameState {
                rot,
                pos,
                v: s.v + s.w.cross(&r),
                w: s.w,
                a: s.a + s.wd.cross(&r) + s.w.cross(&s.w.cross(&r)),
                wd: s.wd,
            };
            match l.kind {
                JointKind::Revolute => {
                    st.w += a * xd;
                    st.wd += s.w.cross(&(a * xd)) + a * xdd;
                }
                JointKind::Prismatic => {
                    st.v += a * xd;
                    st.a += 2.0 * s.w.cross(&(a * xd)) + a * xdd;
                }
                JointKind::Fixed => {}
            }
            out.push(st);
        }
        out
    }

    /// The state of link `link` (`None` if there is no such link).
    pub fn state(&self, q: &DVector<f64>, qd: &DVector<f64>, qdd: &DVector<f64>, link: &str) -> Option<FrameState> {
        let i = self.links.iter().position(|l| l.name == link)?;
        Some(self.states(q, qd, qdd)[i])
    }

    /// The 6 × DOF geometric Jacobian of link `link` (rows: linear velocity of the origin, then
    /// angular velocity, root-frame axes), column k the velocity at q̇ = e_k.
    pub fn jacobian(&self, q: &DVector<f64>, link: &str) -> Option<DMatrix<f64>> {
        let i = self.links.iter().position(|l| l.name == link)?;
        let n = self.dof;
        let zero = DVector::zeros(n);
        let mut jac = DMatrix::zeros(6, n);
        for k in 0..n {
            let mut e = DVector::zeros(n);
            e[k] = 1.0;
            let s = self.states(q, &e, &zero)[i];
            for r in 0..3 {
                jac[(r, k)] = s.v[r];
                jac[(3 + r, k)] = s.w[r];
            }
        }
        Some(jac)
    }
}

/// Central differences of `f` along each coordinate of `x` with step `h`, as the columns of a
/// matrix.
fn central_columns(x: &DVector<f64>, h: f64, f: impl Fn(&DVector<f64>) -> DVector<f64>) -> DMatrix<f64> {
    let n = x.len();
    let mut cols = Vec::with_capacity(n);
    for k in 0..n {
        let (mut p, mut m) = (x.clone(), x.clone());
        p[k] += h;
        m[k] -= h;
        cols.push((f(&p) - f(&m)) / (2.0 * h));
    }
    DMatrix::from_columns(&cols)
}

/// `(∂τ/∂q, ∂τ/∂q̇)` of [`Model::inverse_dynamics`] by central differences with step `h`.
pub fn id_derivatives(
    model: &Model,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    qdd: &DVector<f64>,
    h: f64,
) -> (DMatrix<f64>, DMatrix<f64>) {
    (
        central_columns(q, h, |x| model.inverse_dynamics(x, qd, qdd)),
        central_columns(qd, h, |x| model.inverse_dynamics(q, x, qdd)),
    )
}

/// `(∂q̈/∂q, ∂q̈/∂q̇, ∂q̈/∂τ)` of [`Model::forward_dynamics`] by central differences with step `h`.
pub fn fd_derivatives(
    model: &Model,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    tau: &DVector<f64>,
    h: f64,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    (
        central_columns(q, h, |x| model.forward_dynamics(x, qd, tau)),
        central_columns(qd, h, |x| model.forward_dynamics(q, x, tau)),
        central_columns(tau, h, |x| model.forward_dynamics(q, qd, x)),
    )
}
