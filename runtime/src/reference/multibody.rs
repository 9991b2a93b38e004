//! The compiled multibody [`Model`] and the dynamics algorithms on it.
//!
//! Drive train ([`Drive`]): each actuated joint's armature `I_a` adds to its diagonal entry of
//! M (so to [`Model::mass_matrix`], [`Model::inverse_dynamics`], [`Model::forward_dynamics`] and
//! [`Model::kinetic_energy`]), and its friction torque `τ_f = f_v q̇ + f_c tanh(q̇ / v_c) + f_o`
//! ([`Model::friction_torque`]) adds to inverse dynamics: `τ = M q̈ + C q̇ + G + τ_f`, and forward
//! dynamics solves `M q̈ = τ − C q̇ − G − τ_f`. [`Model::coriolis_matrix`],
//! [`Model::gravity_torque`], [`Model::bias_torque`] and [`Model::potential_energy`] stay the
//! rigid-body terms (the armature is constant, so it adds nothing to C). With a zero drive every
//! method gives the rigid-body numbers (the drive terms add exact zeros).

use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Vector3, Vector6};

use super::model::{Drive, JointKind, Tree};
use super::spatial::{axis_angle, crf, crm, plucker, spatial_inertia, vec6};
use super::ReferenceError;

/// The joint that connects a body to its parent body.
#[derive(Clone, Debug)]
pub(super) struct BodyJoint {
    /// Joint name.
    name: String,
    /// Joint type.
    kind: JointKind,
    /// Joint-frame axes in parent link coordinates.
    rotation: Matrix3<f64>,
    /// Joint-frame origin in parent link coordinates (m).
    translation: Vector3<f64>,
    /// Normalised joint axis in joint-frame (= child-frame) coordinates.
    axis: Vector3<f64>,
    /// Index into q of this joint's coordinate (`None` for fixed joints).
    pub(super) dof: Option<usize>,
    /// Drive train (zero for fixed joints).
    pub(super) drive: Drive,
}

/// One link of the tree, as a body of the recursion.
#[derive(Clone, Debug)]
pub(super) struct Body {
    /// Link name.
    pub(super) name: String,
    /// Parent body index (always smaller than this body's index); `None` for the root.
    pub(super) parent: Option<usize>,
    /// Joint to the parent; `None` for the root.
    pub(super) joint: Option<BodyJoint>,
    /// Mass (kg).
    pub(super) mass: f64,
    /// First moment of mass `m c` (c the centre of mass) in the link frame (kg m).
    pub(super) first_moment: Vector3<f64>,
    /// Spatial inertia about the link-frame origin, link coordinates (the only inertia the
    /// algorithms read, besides `mass` and `first_moment` for the potential energy).
    pub(super) inertia: Matrix6<f64>,
    /// One past the last body of this body's subtree (bodies are in pre-order, so the subtree of
    /// body `i` is `i..subtree_end`).
    pub(super) subtree_end: usize,
}

/// Position-dependent kinematic quantities of every body.
pub(super) struct Kinematics {
    /// `i_X_λ(i)`: motion transform from the parent body's frame to body `i`'s frame (identity
    /// for the root).
    pub(super) x_up: Vec<Matrix6<f64>>,
    /// World (root-link) orientation of each body frame: columns are the body axes in world
    /// coordinates.
    pub(super) rot: Vec<Matrix3<f64>>,
    /// World position of each body-frame origin (m).
    pub(super) pos: Vec<Vector3<f64>>,
}

/// A kinematic tree compiled for the dynamics algorithms.
///
/// Bodies are the tree's links in depth-first pre-order from the root (children in joint document
/// order); the root link is fixed to the world, and "world coordinates" below are root-link
/// coordinates. Fixed joints are zero-DOF joints of the recursion. Every `q`, `q̇`, `q̈`, `τ`
/// vector has length [`Model::dof`] and is ordered like [`Model::joint_names`]; revolute
/// coordinates are angles (rad, rad/s, rad/s², torques N m), prismatic coordinates are
/// displacements (m, m/s, m/s², forces N).
///
/// # Panics
///
/// Every method that takes state vectors panics if a vector's length differs from
/// [`Model::dof`].
#[derive(Clone, Debug)]
pub struct Model {
    /// Bodies in pre-order; body 0 is the root.
    pub(super) bodies: Vec<Body>,
    /// `dof_body[k]`: body whose joint carries coordinate `k`.
    pub(super) dof_body: Vec<usize>,
    /// Gravitational acceleration in world coordinates (m/s²).
    pub(super) gravity: Vector3<f64>,
}

impl Model {
    /// Compiles `tree`: finds the root, orders the links depth-first, and checks the structure.
    ///
    /// Joint axes of revolute and prismatic joints are normalised.
    ///
    /// # Errors
    ///
    /// [`ReferenceError`] if the tree is empty, a joint refers to an unknown link, a link has two
    /// parents, there is no root or more than one root, the joints contain a cycle, an actuated
    /// joint's axis is zero or non-finite, or a mass is negative or non-finite.
    pub fn new(tree: &Tree) -> Result<Model, ReferenceError> {
        let n = tree.links.len();
        if n == 0 {
            return Err(ReferenceError::NoLinks);
        }
        for link in &tree.links {
            if !(link.mass.is_finite() && link.mass >= 0.0) {
                return Err(ReferenceError::InvalidMass { link: link.name.clone() });
            }
        }
        // Parent joint of every link, and child joints of every link in document order.
        let mut parent_joint: Vec<Option<usize>> = vec![None; n];
        let mut child_joints: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (j, joint) in tree.joints.iter().enumerate() {
            for index in [joint.parent, joint.child] {
                if index >= n {
                    return Err(ReferenceError::UnknownLink { joint: joint.name.clone(), index });
                }
            }
            if parent_joint[joint.child].is_some() {
                return Err(ReferenceError::MultipleParents { link: tree.links[joint.child].name.clone() });
            }
            parent_joint[joint.child] = Some(j);
            child_joints[joint.parent].push(j);
            if joint.kind != JointKind::Fixed {
                let norm = joint.axis.norm();
                if !(norm.is_finite() && norm > 0.0) {
                    return Err(ReferenceError::InvalidAxis { joint: joint.name.clone() });
                }
            }
        }
        let roots: Vec<usize> = (0..n).filter(|&l| parent_joint[l].is_none()).collect();
        let root = match roots.as_slice() {
            [] => return Err(ReferenceError::NoRoot),
            [r] => *r,
            _ => {
                return Err(ReferenceError::MultipleRoots {
                    links: roots.iter().map(|&l| tree.links[l].name.clone()).collect(),
                })
            }
        };

        // Depth-first pre-order. Each stack entry is (link, parent body index).
        let mut bodies: Vec<Body> = Vec::with_capacity(n);
        let mut dof_body = Vec::new();
        let mut visited = vec![false; n];
        let mut stack: Vec<(usize, Option<usize>)> = vec![(root, None)];
        while let Some((l, parent)) = stack.pop() {
            if visited[l] {
                // Unreachable with one parent per link, kept as a guard against infinite loops.
                return Err(ReferenceError::Cycle { link: tree.links[l].name.clone() });
            }
            visited[l] = true;
            let index = bodies.len();
            let joint = match (parent, parent_joint[l]) {
                (Some(_), Some(j)) => {
                    let joint = &tree.joints[j];
                    let dof = if joint.kind == JointKind::Fixed {
                        None
                    } else {
                        dof_body.push(index);
                        Some(dof_body.len() - 1)
                    };
                    let axis =
                        if joint.kind == JointKind::Fixed { Vector3::zeros() } else { joint.axis / joint.axis.norm() };
                    Some(BodyJoint {
                        name: joint.name.clone(),
                        kind: joint.kind,
                        rotation: joint.rotation,
                        translation: joint.translation,
                        axis,
                        dof,
                        drive: if joint.kind == JointKind::Fixed { Drive::default() } else { joint.drive },
                    })
                }
                _ => None,
            };
            let link = &tree.links[l];
            bodies.push(Body {
                name: link.name.clone(),
                parent,
                joint,
                mass: link.mass,
                first_moment: link.com * link.mass,
                inertia: spatial_inertia(link.mass, &link.com, &link.inertia),
                subtree_end: index + 1,
            });
            // Push children in reverse so that the first joint in document order pops first.
            for &j in child_joints[l].iter().rev() {
                stack.push((tree.joints[j].child, Some(index)));
            }
        }
        if let Some(l) = (0..n).find(|&l| !visited[l]) {
            return Err(ReferenceError::Cycle { link: tree.links[l].name.clone() });
        }
        // Subtree ranges: in pre-order a subtree is contiguous; extend each ancestor's end.
        for i in (1..bodies.len()).rev() {
            let end = bodies[i].subtree_end;
            if let Some(p) = bodies[i].parent {
                bodies[p].subtree_end = bodies[p].subtree_end.max(end);
            }
        }
        Ok(Model { bodies, dof_body, gravity: tree.gravity })
    }

    /// Number of actuated (revolute or prismatic) joints: the length of q, q̇, q̈ and τ.
    pub fn dof(&self) -> usize {
        self.dof_body.len()
    }

    /// Names of the actuated joints in coordinate order: depth-first pre-order of the link tree
    /// from the root, the child joints of each link in document order (fixed joints are traversed
    /// but omitted).
    pub fn joint_names(&self) -> Vec<String> {
        self.dof_body.iter().filter_map(|&b| self.bodies[b].joint.as_ref().map(|j| j.name.clone())).collect()
    }

    /// Gravitational acceleration in root-link coordinates (m/s²).
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Sets the gravitational acceleration, in root-link coordinates (m/s²).
    pub fn set_gravity(&mut self, g: Vector3<f64>) {
        self.gravity = g;
    }

    // ---------------------------------------------------------------------------------------
    // Kinematics helpers
    // ---------------------------------------------------------------------------------------

    pub(super) fn check_len(&self, v: &DVector<f64>, what: &str) {
        assert_eq!(
            v.len(),
            self.dof(),
            "reference: `{what}` has length {} but the model has {} degrees of freedom",
            v.len(),
            self.dof()
        );
    }

    /// Coordinate of joint `joint` taken from `v` (0 for a fixed joint).
    pub(super) fn coord(joint: &BodyJoint, v: &DVector<f64>) -> f64 {
        joint.dof.map_or(0.0, |k| v[k])
    }

    /// Motion subspace of a joint in child-link coordinates (`None` for fixed joints).
    pub(super) fn subspace(joint: &BodyJoint) -> Option<Vector6<f64>> {
        match joint.kind {
            JointKind::Revolute => Some(vec6(&joint.axis, &Vector3::zeros())),
            JointKind::Prismatic => Some(vec6(&Vector3::zeros(), &joint.axis)),
            JointKind::Fixed => None,
        }
    }

    /// Pose of the child link frame in the parent link frame at joint coordinate `q`:
    /// `parent_T_child = Transform(rotation, translation) · Motion(axis, q)`.
    fn joint_pose(joint: &BodyJoint, q: f64) -> (Matrix3<f64>, Vector3<f64>) {
        match joint.kind {
            JointKind::Revolute => (joint.rotation * axis_angle(&joint.axis, q), joint.translation),
            JointKind::Prismatic => (joint.rotation, joint.translation + joint.rotation * (joint.axis * q)),
            JointKind::Fixed => (joint.rotation, joint.translation),
        }
    }

    pub(super) fn kinematics(&self, q: &DVector<f64>) -> Kinematics {
        let n = self.bodies.len();
        let mut k = Kinematics {
            x_up: vec![Matrix6::identity(); n],
            rot: vec![Matrix3::identity(); n],
            pos: vec![Vector3::zeros(); n],
        };
        for (i, body) in self.bodies.iter().enumerate() {
            if let (Some(p), Some(joint)) = (body.parent, body.joint.as_ref()) {
                let (r, t) = Self::joint_pose(joint, Self::coord(joint, q));
                k.x_up[i] = plucker(&r.transpose(), &t);
                k.rot[i] = k.rot[p] * r;
                k.pos[i] = k.pos[p] + k.rot[p] * t;
            }
        }
        k
    }

    /// Spatial velocities of all bodies in their own link coordinates.
    fn body_velocities(&self, kin: &Kinematics, qd: &DVector<f64>) -> Vec<Vector6<f64>> {
        let mut v = vec![Vector6::zeros(); self.bodies.len()];
        for (i, body) in self.bodies.iter().enumerate() {
            if let (Some(p), Some(joint)) = (body.parent, body.joint.as_ref()) {
                let vj = Self::subspace(joint).map_or(Vector6::zeros(), |s| s * Self::coord(joint, qd));
                v[i] = kin.x_up[i] * v[p] + vj;
            }
        }
        v
    }

    /// Spatial acceleration of the root that stands in for gravity: `[0; −g]`.
    pub(super) fn root_acceleration(&self) -> Vector6<f64> {
        vec6(&Vector3::zeros(), &(-self.gravity))
    }

    // ---------------------------------------------------------------------------------------
    // Dynamics
    // ---------------------------------------------------------------------------------------

    /// Drive train of every actuated joint, in coordinate order.
    pub fn drives(&self) -> Vec<Drive> {
        self.dof_body.iter().filter_map(|&b| self.bodies[b].joint.as_ref().map(|j| j.drive)).collect()
    }

    /// Sets the drive train of every actuated joint (`drives` in coordinate order, length
    /// [`Model::dof`]).
    ///
    /// # Panics
    ///
    /// If `drives.len()` differs from [`Model::dof`].
    pub fn set_drives(&mut self, drives: &[Drive]) {
        assert_eq!(drives.len(), self.dof(), "reference: set_drives needs one drive per actuated joint");
        for (&b, d) in self.dof_body.iter().zip(drives) {
            if let Some(j) = self.bodies[b].joint.as_mut() {
                j.drive = *d;
            }
        }
    }

    /// Joint friction torque `τ_f,k = f_v q̇_k + f_c tanh(q̇_k / v_c) + f_o` of every actuated
    /// joint (length [`Model::dof`]; zero when the drives have no friction).
    pub fn friction_torque(&self, qd: &DVector<f64>) -> DVector<f64> {
        self.check_len(qd, "qd");
        let drives = self.drives();
        DVector::from_fn(self.dof(), |k, _| {
            let d = &drives[k];
            // (no Coulomb term when there is none, so a zero velocity scale cannot make 0 · NaN)
            let coulomb = if d.coulomb == 0.0 { 0.0 } else { d.coulomb * (qd[k] / d.velocity_scale).tanh() };
            d.viscous * qd[k] + coulomb + d.offset
        })
    }

    /// Inverse dynamics: τ = M(q) q̈ + C(q, q̇) q̇ + G(q) + τ_f(q̇), all vectors of length
    /// [`Model::dof`]: the recursive Newton–Euler algorithm for the links, plus each joint's
    /// armature times q̈ and its friction torque ([`Model::friction_torque`]).
    pub fn inverse_dynamics(&self, q: &DVector<f64>, qd: &DVector<f64>, qdd: &DVector<f64>) -> DVector<f64> {
        let mut tau = self.rigid_inverse_dynamics(q, qd, qdd);
        let friction = self.friction_torque(qd);
        for (k, d) in self.drives().iter().enumerate() {
            tau[k] += d.armature * qdd[k] + friction[k];
        }
        tau
    }

    /// The rigid links' part of [`Model::inverse_dynamics`] (no armature, no friction), by the
    /// recursive Newton–Euler algorithm.
    pub fn rigid_inverse_dynamics(&self, q: &DVector<f64>, qd: &DVector<f64>, qdd: &DVector<f64>) -> DVector<f64> {
        self.check_len(q, "q");
        self.check_len(qd, "qd");
        self.check_len(qdd, "qdd");
        let n = self.bodies.len();
        let kin = self.kinematics(q);
        let mut v = vec![Vector6::zeros(); n];
        let mut a = vec![Vector6::zeros(); n];
        let mut f = vec![Vector6::zeros(); n];
        a[0] = self.root_acceleration();
        for (i, body) in self.bodies.iter().enumerate() {
            if let (Some(p), Some(joint)) = (body.parent, body.joint.as_ref()) {
                let x = &kin.x_up[i];
                match Self::subspace(joint) {
                    Some(s) => {
                        let vj = s * Self::coord(joint, qd);
                        v[i] = x * v[p] + vj;
                        a[i] = x * a[p] + s * Self::coord(joint, qdd) + crm(&v[i]) * vj;
                    }
                    None => {
                        v[i] = x * v[p];
                        a[i] = x * a[p];
                    }
                }
            }
            f[i] = body.inertia * a[i] + crf(&v[i]) * (body.inertia * v[i]);
        }
        let mut tau = DVector::zeros(self.dof());
        for i in (1..n).rev() {
            let body = &self.bodies[i];
            if let (Some(p), Some(joint)) = (body.parent, body.joint.as_ref()) {
                if let (Some(s), Some(k)) = (Self::subspace(joint), joint.dof) {
                    tau[k] = s.dot(&f[i]);
                }
                let fp = kin.x_up[i].transpose() * f[i];
                f[p] += fp;
            }
        }
        tau
    }

    /// Joint-space mass matrix M(q) (dof × dof, symmetric positive semi-definite; definite unless
    /// some joint moves only massless links) by the composite-rigid-body algorithm, with each
    /// joint's armature added to its diagonal entry.
    pub fn mass_matrix(&self, q: &DVector<f64>) -> DMatrix<f64> {
        self.check_len(q, "q");
        let n = self.bodies.len();
        let kin = self.kinematics(q);
        // Composite inertias in each body's own coordinates.
        let mut ic: Vec<Matrix6<f64>> = self.bodies.iter().map(|b| b.inertia).collect();
        for i in (1..n).rev() {
            if let Some(p) = self.bodies[i].parent {
                let x = &kin.x_up[i];
                let add = x.transpose() * ic[i] * x;
                ic[p] += add;
            }
        }
        let nd = self.dof();
        let mut m = DMatrix::zeros(nd, nd);
        for (a, &i) in self.dof_body.iter().enumerate() {
            let Some(s_i) = self.bodies[i].joint.as_ref().and_then(Self::subspace) else {
                continue;
            };
            // Force needed to accelerate the subtree of i with unit q̈_a, carried up the tree.
            let mut force = ic[i] * s_i;
            m[(a, a)] = s_i.dot(&force) + self.bodies[i].joint.as_ref().map_or(0.0, |j| j.drive.armature);
            let mut j = i;
            while let Some(p) = self.bodies[j].parent {
                force = kin.x_up[j].transpose() * force;
                j = p;
                if let Some(joint) = self.bodies[j].joint.as_ref() {
                    if let (Some(s_j), Some(b)) = (Self::subspace(joint), joint.dof) {
                        let value = s_j.dot(&force);
                        m[(a, b)] = value;
                        m[(b, a)] = value;
                    }
                }
            }
        }
        m
    }

    /// Gravity torque G(q) = ∂V/∂q (length [`Model::dof`]); equals the rigid-body inverse
    /// dynamics at q̇ = q̈ = 0 (no friction offset: [`Model::inverse_dynamics`] at rest is
    /// G + τ_f(0)).
    pub fn gravity_torque(&self, q: &DVector<f64>) -> DVector<f64> {
        let zero = DVector::zeros(self.dof());
        self.rigid_inverse_dynamics(q, &zero, &zero)
    }

    /// Bias torque C(q, q̇) q̇ + G(q) (length [`Model::dof`]), the rigid-body terms only; equals
    /// the inverse dynamics at q̈ = 0 minus the friction torque.
    pub fn bias_torque(&self, q: &DVector<f64>, qd: &DVector<f64>) -> DVector<f64> {
        let zero = DVector::zeros(self.dof());
        self.rigid_inverse_dynamics(q, qd, &zero)
    }

    /// Exact partial derivatives of the mass matrix: element `k` of the result is ∂M/∂q_k
    /// (dof × dof each), `dof` matrices in all.
    ///
    /// Method: with world-frame (root-frame) joint motion vectors S_j and world-frame composite
    /// inertias Ic_b of the subtree below body b, M_ab = S_aᵀ Ic_d S_b where d is the deeper of
    /// the two joints when one is an ancestor of the other (else M_ab = 0). Then
    /// ∂S_j/∂q_k = S_k × S_j if joint k is a strict ancestor of joint j (else 0), and
    /// ∂Ic_d/∂q_k = crf(S_k) Ic_e − Ic_e crm(S_k) where e is the deeper of d and k if one
    /// contains the other (else 0), by the product rule.
    pub fn mass_matrix_derivatives(&self, q: &DVector<f64>) -> Vec<DMatrix<f64>> {
        self.check_len(q, "q");
        let n = self.bodies.len();
        let nd = self.dof();
        let kin = self.kinematics(q);
        // World-frame spatial inertias, accumulated into composite inertias (all in one frame,
        // so no transforms are needed while summing).
        let mut icw: Vec<Matrix6<f64>> = self
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| {
                // World → body motion transform X; a body inertia in world coordinates is Xᵀ I X.
                let x = plucker(&kin.rot[i].transpose(), &kin.pos[i]);
                x.transpose() * b.inertia * x
            })
            .collect();
        for i in (1..n).rev() {
            if let Some(p) = self.bodies[i].parent {
                let add = icw[i];
                icw[p] += add;
            }
        }
        // World-frame motion subspaces (Plücker coordinates about the world origin).
        let sw: Vec<Vector6<f64>> = self
            .dof_body
            .iter()
            .map(|&b| {
                let (r, p) = (&kin.rot[b], &kin.pos[b]);
                match self.bodies[b].joint.as_ref() {
                    Some(j) if j.kind == JointKind::Revolute => {
                        let w = r * j.axis;
                        vec6(&w, &p.cross(&w))
                    }
                    Some(j) if j.kind == JointKind::Prismatic => vec6(&Vector3::zeros(), &(r * j.axis)),
                    _ => Vector6::zeros(),
                }
            })
            .collect();
        let contains =
            |outer: usize, inner: usize| -> bool { outer <= inner && inner < self.bodies[outer].subtree_end };
        // The deeper of two bodies if one contains the other.
        let deeper = |x: usize, y: usize| -> Option<usize> {
            if contains(x, y) {
                Some(y)
            } else if contains(y, x) {
                Some(x)
            } else {
                None
            }
        };
        let mut dm = vec![DMatrix::zeros(nd, nd); nd];
        for (k, dm_k) in dm.iter_mut().enumerate() {
            let bk = self.dof_body[k];
            let sk = &sw[k];
            let crm_k = crm(sk);
            let crf_k = crf(sk);
            let ds = |j: usize| -> Vector6<f64> {
                let bj = self.dof_body[j];
                if bj != bk && contains(bk, bj) {
                    crm_k * sw[j]
                } else {
                    Vector6::zeros()
                }
            };
            for a in 0..nd {
                for b in a..nd {
                    let (ba, bb) = (self.dof_body[a], self.dof_body[b]);
                    let Some(d) = deeper(ba, bb) else {
                        continue;
                    };
                    let ic = &icw[d];
                    let dic = match deeper(d, bk) {
                        Some(e) => crf_k * icw[e] - icw[e] * crm_k,
                        None => Matrix6::zeros(),
                    };
                    let value = ds(a).dot(&(ic * sw[b])) + sw[a].dot(&(dic * sw[b])) + sw[a].dot(&(ic * ds(b)));
                    dm_k[(a, b)] = value;
                    dm_k[(b, a)] = value;
                }
            }
        }
        dm
    }

    /// Christoffel-consistent Coriolis matrix (dof × dof):
    /// C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k, so that C q̇ is the Coriolis and
    /// centrifugal torque and Ṁ − 2C is skew-symmetric.
    pub fn coriolis_matrix(&self, q: &DVector<f64>, qd: &DVector<f64>) -> DMatrix<f64> {
        self.check_len(qd, "qd");
        let dm = self.mass_matrix_derivatives(q);
        let nd = self.dof();
        DMatrix::from_fn(nd, nd, |i, j| {
            (0..nd).map(|k| 0.5 * (dm[k][(i, j)] + dm[j][(i, k)] - dm[i][(j, k)]) * qd[k]).sum()
        })
    }

    /// Forward dynamics by the articulated-body algorithm: q̈ with M(q) q̈ + C q̇ + G = τ − τ_f
    /// (vectors of length [`Model::dof`]; τ in N m or N; M includes the armature, which adds to
    /// each joint's articulated pivot `D = Sᵀ Iᴬ S + I_a`). No matrix is inverted; if M(q) is
    /// singular (a joint that moves only massless links) the result contains non-finite values.
    pub fn forward_dynamics(&self, q: &DVector<f64>, qd: &DVector<f64>, tau: &DVector<f64>) -> DVector<f64> {
        self.check_len(q, "q");
        self.check_len(qd, "qd");
        self.check_len(tau, "tau");
        let friction = self.friction_torque(qd);
        let n = self.bodies.len();
        let kin = self.kinematics(q);
        let v = self.body_velocities(&kin, qd);
        // Pass 1: velocity-product accelerations c, articulated inertias and bias forces.
        let mut c = vec![Vector6::zeros(); n];
        let mut ia: Vec<Matrix6<f64>> = self.bodies.iter().map(|b| b.inertia).collect();
        let mut pa: Vec<Vector6<f64>> = Vec::with_capacity(n);
        for (i, body) in self.bodies.iter().enumerate() {
            if let Some(joint) = body.joint.as_ref() {
                if let Some(s) = Self::subspace(joint) {
                    c[i] = crm(&v[i]) * (s * Self::coord(joint, qd));
                }
            }
            pa.push(crf(&v[i]) * (body.inertia * v[i]));
        }
        // Pass 2 (leaves to root): project out each joint's freedom.
        let mut u_vec = vec![Vector6::zeros(); n];
        let mut d = vec![0.0; n];
        let mut u = vec![0.0; n];
        for i in (1..n).rev() {
            let body = &self.bodies[i];
            let (Some(p), Some(joint)) = (body.parent, body.joint.as_ref()) else {
                continue;
            };
            let (ia_art, pa_art) = match Self::subspace(joint) {
                Some(s) => {
                    u_vec[i] = ia[i] * s;
                    d[i] = s.dot(&u_vec[i]) + joint.drive.armature;
                    u[i] = Self::coord(joint, tau) - Self::coord(joint, &friction) - s.dot(&pa[i]);
                    let ia_art = ia[i] - u_vec[i] * u_vec[i].transpose() / d[i];
                    let pa_art = pa[i] + ia_art * c[i] + u_vec[i] * (u[i] / d[i]);
                    (ia_art, pa_art)
                }
                None => (ia[i], pa[i] + ia[i] * c[i]),
            };
            let x = &kin.x_up[i];
            let add_i = x.transpose() * ia_art * x;
            let add_p = x.transpose() * pa_art;
            ia[p] += add_i;
            pa[p] += add_p;
        }
        // Pass 3 (root to leaves): accelerations.
        let mut a = vec![Vector6::zeros(); n];
        a[0] = self.root_acceleration();
        let mut qdd = DVector::zeros(self.dof());
        for (i, body) in self.bodies.iter().enumerate() {
            let (Some(p), Some(joint)) = (body.parent, body.joint.as_ref()) else {
                continue;
            };
            let a_prime = kin.x_up[i] * a[p] + c[i];
            a[i] = match (Self::subspace(joint), joint.dof) {
                (Some(s), Some(k)) => {
                    qdd[k] = (u[i] - u_vec[i].dot(&a_prime)) / d[i];
                    a_prime + s * qdd[k]
                }
                _ => a_prime,
            };
        }
        qdd
    }

    /// Potential energy V(q) = Σ_i −m_i g · c_i (J), with c_i the world position of link i's
    /// centre of mass (zero level through the root origin). Its gradient is [`Model::gravity_torque`].
    pub fn potential_energy(&self, q: &DVector<f64>) -> f64 {
        self.check_len(q, "q");
        let kin = self.kinematics(q);
        self.bodies
            .iter()
            .enumerate()
            .map(|(i, b)| -self.gravity.dot(&(kin.pos[i] * b.mass + kin.rot[i] * b.first_moment)))
            .sum()
    }

    /// Kinetic energy T = ½ Σ_i v_iᵀ I_i v_i + ½ Σ_k I_a,k q̇_k² (J) from the spatial velocities
    /// v_i and spatial inertias I_i of all links in link coordinates and the joints' armatures
    /// (equals ½ q̇ᵀ M(q) q̇).
    pub fn kinetic_energy(&self, q: &DVector<f64>, qd: &DVector<f64>) -> f64 {
        self.check_len(q, "q");
        self.check_len(qd, "qd");
        let kin = self.kinematics(q);
        let v = self.body_velocities(&kin, qd);
        let links: f64 = self.bodies.iter().zip(&v).map(|(b, v)| 0.5 * v.dot(&(b.inertia * v))).sum();
        let rotors: f64 = self.drives().iter().zip(qd.iter()).map(|(d, w)| 0.5 * d.armature * w * w).sum();
        links + rotors
    }

    /// World (root-link) pose of the frame of the link named `link_name` at configuration `q`:
    /// `(R, p)` with R's columns the link axes in root coordinates and p the link-frame origin in
    /// root coordinates (m). `None` if there is no such link (the first match is used if names
    /// repeat).
    pub fn link_pose(&self, q: &DVector<f64>, link_name: &str) -> Option<(Matrix3<f64>, Vector3<f64>)> {
        self.check_len(q, "q");
        let i = self.bodies.iter().position(|b| b.name == link_name)?;
        let kin = self.kinematics(q);
        Some((kin.rot[i], kin.pos[i]))
    }
}
