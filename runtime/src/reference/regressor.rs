//! The numeric dynamic regressor: inverse dynamics written as `τ = Y(q, q̇, q̈) π`, linear in
//! the standard parameters π.
//!
//! Standard parameters ([`Model::standard_parameters`], length [`Model::parameter_count`] =
//! 14 · dof): first, per actuated joint in coordinate order ([`Model::joint_names`]), the 10
//! inertial parameters `[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]` of the
//! joint's child link with every link welded to it by fixed joints merged in, about the origin of
//! the child link frame and in its axes (`I` the rotational inertia about that origin, not about
//! the centre of mass); then, per actuated joint, the 4 drive parameters `[I_a, f_v, f_c, f_o]`
//! (armature, viscous, Coulomb, offset; the Coulomb term's velocity scale is a fixed shape, not a
//! parameter). This is the order and frame of Pinocchio's `Inertia::toDynamicParameters` for a
//! joint whose frame is the URDF child link frame.
//!
//! Method, independent of the code generator's symbolic path: one forward pass gives every
//! body's spatial velocity `v` and acceleration `a` (gravity as a root acceleration), in link
//! coordinates. The spatial force `I a + v ×* I v` a body needs is linear in its spatial inertia
//! `I`, and `I` is linear in the 10 parameters, so the body's 6 × 10 force matrix is built column
//! by column from the 10 unit parameter vectors. Each such matrix is carried up the tree with the
//! force transforms `Xᵀ`, and every joint it passes projects it on its motion subspace `S`:
//! `Y[k, body j] = S_kᵀ X…ᵀ A_j` for every joint k on the path from body j to the root. The drive
//! columns are `q̈_k`, `q̇_k`, `tanh(q̇_k / v_c)` and 1.

use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, SMatrix, Vector3, Vector6};

use super::multibody::Model;
use super::spatial::{crf, crm, skew};

/// Inertial parameters per moving body: `[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz,
/// I_zz]`.
pub const BODY_PARAMETERS: usize = 10;
/// Drive parameters per actuated joint: `[I_a, f_v, f_c, f_o]`.
pub const DRIVE_PARAMETERS: usize = 4;

/// The spatial inertia about a frame origin of the 10 parameters `p` (about that origin):
/// `[I_O, h×; h×ᵀ, m 1]` with `h = m c`.
pub fn inertia_from_parameters(p: &[f64]) -> Matrix6<f64> {
    let (m, h) = (p[0], Vector3::new(p[1], p[2], p[3]));
    let io = Matrix3::new(p[4], p[5], p[7], p[5], p[6], p[8], p[7], p[8], p[9]);
    let hx = skew(&h);
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&io);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&hx);
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&hx.transpose());
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&(Matrix3::identity() * m));
    out
}

/// The 10 parameters of a spatial inertia about a frame origin (the inverse of
/// [`inertia_from_parameters`]; reads the blocks, symmetrising the rotational one).
pub fn parameters_from_inertia(i: &Matrix6<f64>) -> [f64; BODY_PARAMETERS] {
    let sym = |a: usize, b: usize| 0.5 * (i[(a, b)] + i[(b, a)]);
    // top-right block = h×: h_x = (h×)[2][1], h_y = (h×)[0][2], h_z = (h×)[1][0]
    [i[(5, 5)], i[(2, 4)], i[(0, 5)], i[(1, 3)], i[(0, 0)], sym(0, 1), i[(1, 1)], sym(0, 2), sym(1, 2), i[(2, 2)]]
}

impl Model {
    /// Number of standard parameters: 14 · [`Model::dof`] (10 inertial per moving body, then 4
    /// drive per joint).
    pub fn parameter_count(&self) -> usize {
        (BODY_PARAMETERS + DRIVE_PARAMETERS) * self.dof()
    }

    /// Names of the standard parameters in their order: `<joint>.<parameter>` with the
    /// parameters `m, mcx, mcy, mcz, ixx, ixy, iyy, ixz, iyz, izz` (of the joint's child link)
    /// and `armature, viscous, coulomb, offset`.
    pub fn parameter_names(&self) -> Vec<String> {
        const BODY: [&str; BODY_PARAMETERS] = ["m", "mcx", "mcy", "mcz", "ixx", "ixy", "iyy", "ixz", "iyz", "izz"];
        const DRIVE: [&str; DRIVE_PARAMETERS] = ["armature", "viscous", "coulomb", "offset"];
        let joints = self.joint_names();
        let body = joints.iter().flat_map(|j| BODY.iter().map(move |p| format!("{j}.{p}")));
        let drive = joints.iter().flat_map(|j| DRIVE.iter().map(move |p| format!("{j}.{p}")));
        body.chain(drive).collect()
    }

    /// For every body, the body that carries its inertia in the parameters: itself when its joint
    /// is actuated, its parent's carrier when its joint is fixed, `None` for the root and the
    /// bodies welded to it (fixed to the world: they never move). Also the motion transform from
    /// the carrier's frame to the body's (constant: only fixed joints lie between them).
    fn carriers(&self) -> Vec<Option<(usize, Matrix6<f64>)>> {
        let kin = self.kinematics(&DVector::zeros(self.dof()));
        let mut out: Vec<Option<(usize, Matrix6<f64>)>> = vec![None; self.bodies.len()];
        for (i, body) in self.bodies.iter().enumerate() {
            let (Some(p), Some(joint)) = (body.parent, body.joint.as_ref()) else { continue };
            out[i] = if joint.dof.is_some() {
                Some((i, Matrix6::identity()))
            } else {
                out[p].map(|(c, x)| (c, kin.x_up[i] * x))
            };
        }
        out
    }

    /// The merged spatial inertia of every actuated joint's child link (with the links welded to
    /// it), about its link-frame origin, in coordinate order.
    fn merged_inertias(&self) -> Vec<Matrix6<f64>> {
        let carriers = self.carriers();
        let mut merged = vec![Matrix6::zeros(); self.bodies.len()];
        for (i, c) in carriers.iter().enumerate() {
            if let Some((c, x)) = c {
                merged[*c] += x.transpose() * self.bodies[i].inertia * x;
            }
        }
        self.dof_body.iter().map(|&b| merged[b]).collect()
    }

    /// The standard parameters π (length [`Model::parameter_count`]; layout in the module
    /// documentation of `reference::regressor`), such that
    /// `regressor(q, q̇, q̈) · π = inverse_dynamics(q, q̇, q̈)`.
    pub fn standard_parameters(&self) -> DVector<f64> {
        let nd = self.dof();
        let mut pi = DVector::zeros(self.parameter_count());
        for (k, i) in self.merged_inertias().iter().enumerate() {
            let p = parameters_from_inertia(i);
            pi.rows_mut(BODY_PARAMETERS * k, BODY_PARAMETERS).copy_from_slice(&p);
        }
        for (k, d) in self.drives().iter().enumerate() {
            let at = BODY_PARAMETERS * nd + DRIVE_PARAMETERS * k;
            pi.rows_mut(at, DRIVE_PARAMETERS).copy_from_slice(&[d.armature, d.viscous, d.coulomb, d.offset]);
        }
        pi
    }

    /// The regressor Y(q, q̇, q̈) (dof × [`Model::parameter_count`]) with `Y π = τ` for the
    /// standard parameters π of [`Model::standard_parameters`] and the inverse dynamics τ,
    /// friction and armature included. Method in the module documentation.
    pub fn regressor(&self, q: &DVector<f64>, qd: &DVector<f64>, qdd: &DVector<f64>) -> DMatrix<f64> {
        self.check_len(q, "q");
        self.check_len(qd, "qd");
        self.check_len(qdd, "qdd");
        let nd = self.dof();
        let n = self.bodies.len();
        let kin = self.kinematics(q);
        // Forward pass: spatial velocities and accelerations (gravity as the root's acceleration).
        let mut v = vec![Vector6::zeros(); n];
        let mut a = vec![Vector6::zeros(); n];
        a[0] = self.root_acceleration();
        for (i, body) in self.bodies.iter().enumerate() {
            let (Some(p), Some(joint)) = (body.parent, body.joint.as_ref()) else { continue };
            let x = &kin.x_up[i];
            v[i] = x * v[p];
            a[i] = x * a[p];
            if let Some(s) = Self::subspace(joint) {
                let vj = s * Self::coord(joint, qd);
                v[i] += vj;
                a[i] += s * Self::coord(joint, qdd) + crm(&v[i]) * vj;
            }
        }
        let mut y = DMatrix::zeros(nd, self.parameter_count());
        for (j, &b) in self.dof_body.iter().enumerate() {
            // The body's force matrix: column c is the force of the unit parameter vector e_c.
            let mut force = SMatrix::<f64, 6, BODY_PARAMETERS>::zeros();
            for c in 0..BODY_PARAMETERS {
                let mut e = [0.0; BODY_PARAMETERS];
                e[c] = 1.0;
                let inertia = inertia_from_parameters(&e);
                force.set_column(c, &(inertia * a[b] + crf(&v[b]) * (inertia * v[b])));
            }
            let mut cur = b;
            loop {
                let body = &self.bodies[cur];
                let Some(joint) = body.joint.as_ref() else { break };
                if let (Some(s), Some(k)) = (Self::subspace(joint), joint.dof) {
                    let row = s.transpose() * force;
                    y.view_mut((k, BODY_PARAMETERS * j), (1, BODY_PARAMETERS)).copy_from(&row);
                }
                let Some(p) = body.parent else { break };
                force = kin.x_up[cur].transpose() * force;
                cur = p;
            }
        }
        for (k, d) in self.drives().iter().enumerate() {
            let at = BODY_PARAMETERS * nd + DRIVE_PARAMETERS * k;
            y[(k, at)] = qdd[k];
            y[(k, at + 1)] = qd[k];
            y[(k, at + 2)] = (qd[k] / d.velocity_scale).tanh();
            y[(k, at + 3)] = 1.0;
        }
        y
    }

    /// A model with the standard parameters `pi` (layout of [`Model::standard_parameters`]) and
    /// this model's kinematics, gravity and velocity scales: each actuated joint's child link
    /// gets its 10 inertial parameters (the links welded to it get zero inertia), each joint its
    /// drive parameters. Bodies fixed to the world keep theirs (they never enter the dynamics).
    /// The parameters need not be physically consistent (a zero mass with a nonzero first moment
    /// is kept as given), as identification may produce them.
    ///
    /// # Panics
    ///
    /// If `pi.len()` differs from [`Model::parameter_count`].
    pub fn with_parameters(&self, pi: &DVector<f64>) -> Model {
        assert_eq!(
            pi.len(),
            self.parameter_count(),
            "reference: with_parameters needs {} standard parameters (14 per joint), got {}",
            self.parameter_count(),
            pi.len()
        );
        let nd = self.dof();
        let mut out = self.clone();
        for (i, c) in self.carriers().iter().enumerate() {
            if c.is_some() {
                let body = &mut out.bodies[i];
                body.mass = 0.0;
                body.first_moment = Vector3::zeros();
                body.inertia = Matrix6::zeros();
            }
        }
        for (k, &b) in self.dof_body.iter().enumerate() {
            let p = pi.rows(BODY_PARAMETERS * k, BODY_PARAMETERS);
            let body = &mut out.bodies[b];
            body.mass = p[0];
            body.first_moment = Vector3::new(p[1], p[2], p[3]);
            body.inertia = inertia_from_parameters(p.as_slice());
        }
        let mut drives = self.drives();
        for (k, d) in drives.iter_mut().enumerate() {
            let p = pi.rows(BODY_PARAMETERS * nd + DRIVE_PARAMETERS * k, DRIVE_PARAMETERS);
            (d.armature, d.viscous, d.coulomb, d.offset) = (p[0], p[1], p[2], p[3]);
        }
        out.set_drives(&drives);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_round_trip_through_the_spatial_inertia() {
        let p = [1.5, 0.1, -0.2, 0.3, 0.9, 0.01, 0.8, -0.02, 0.03, 0.7];
        let back = parameters_from_inertia(&inertia_from_parameters(&p));
        assert_eq!(back, p);
        // And the spatial inertia of (m, c, I_c) has the first moment m c and I_O = I_c + m c×c×ᵀ.
        let c = Vector3::new(0.1, -0.3, 0.2);
        let ic = Matrix3::new(0.5, 0.01, 0.02, 0.01, 0.4, 0.03, 0.02, 0.03, 0.3);
        let p = parameters_from_inertia(&super::super::spatial::spatial_inertia(2.0, &c, &ic));
        let io = ic + skew(&c) * skew(&c).transpose() * 2.0;
        let want = [2.0, 0.2, -0.6, 0.4, io[(0, 0)], io[(0, 1)], io[(1, 1)], io[(0, 2)], io[(1, 2)], io[(2, 2)]];
        for (a, b) in p.iter().zip(want) {
            assert!((a - b).abs() < 1e-15, "{p:?} vs {want:?}");
        }
    }
}
