//! Integration tests of the numeric reference (`cargo test -p armgen-runtime --features reference`).
//!
//! Three kinds of checks:
//! 1. closed forms (planar two-link arm after Spong, cart–pole);
//! 2. checks against an independent test-side forward kinematics built on `nalgebra::Isometry3`
//!    (link poses, kinetic energy from finite-difference link velocities, hence M by
//!    polarisation, and the potential energy whose gradient must be G);
//! 3. internal identities on random trees with generic axes, origins and inertias (RNEA vs
//!    CRBA + Christoffel C + G, ABA vs RNEA, ∂M vs finite differences, skew-symmetry of Ṁ − 2C,
//!    energy conservation under RK4, fixed joints vs hand-merged inertias).
//!
//! Run with `-- --nocapture` to see the measured worst errors.
#![cfg(feature = "reference")]

use armgen_runtime::reference::{Joint, JointKind, Link, Model, ReferenceError, Tree};
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3, Vector4};
use std::collections::HashMap;
use std::f64::consts::PI;

// ------------------------------------------------------------------------------------------------
// Small deterministic PRNG (SplitMix64) so the tests need no extra dependency.
// ------------------------------------------------------------------------------------------------

struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    fn vec3(&mut self, lo: f64, hi: f64) -> Vector3<f64> {
        Vector3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }
    fn unit_vector(&mut self) -> Vector3<f64> {
        loop {
            let v = self.vec3(-1.0, 1.0);
            let n = v.norm();
            if n > 0.2 && n <= 1.0 {
                return v / n;
            }
        }
    }
    fn rotation(&mut self) -> Matrix3<f64> {
        loop {
            let v = Vector4::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            if v.norm() > 0.2 {
                let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::from(v));
                return q.to_rotation_matrix().into_inner();
            }
        }
    }
    fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            let j = self.below(i + 1);
            v.swap(i, j);
        }
    }
}

// ------------------------------------------------------------------------------------------------
// Tree construction helpers
// ------------------------------------------------------------------------------------------------

/// URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll) (nalgebra's Euler convention is the same).
fn rpy(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    Rotation3::from_euler_angles(roll, pitch, yaw).into_inner()
}

fn link(name: &str, mass: f64, com: Vector3<f64>, inertia: Matrix3<f64>) -> Link {
    Link { name: name.to_string(), mass, com, inertia }
}

fn massless(name: &str) -> Link {
    link(name, 0.0, Vector3::zeros(), Matrix3::zeros())
}

#[allow(clippy::too_many_arguments)]
fn joint(
    name: &str,
    kind: JointKind,
    parent: usize,
    child: usize,
    rotation: Matrix3<f64>,
    translation: Vector3<f64>,
    axis: Vector3<f64>,
) -> Joint {
    Joint { name: name.to_string(), kind, parent, child, rotation, translation, axis, drive: Default::default() }
}

/// A random physically valid inertia about the CoM: R diag(σy+σz, σx+σz, σx+σy) Rᵀ with σ > 0
/// (principal second moments), so it is SPD and satisfies the triangle inequality.
fn random_inertia(rng: &mut Rng, mass: f64) -> Matrix3<f64> {
    let s = rng.vec3(0.002, 0.04) * mass;
    let d = Matrix3::from_diagonal(&Vector3::new(s.y + s.z, s.x + s.z, s.x + s.y));
    let r = rng.rotation();
    let i = r * d * r.transpose();
    (i + i.transpose()) * 0.5
}

fn random_link(rng: &mut Rng, name: &str) -> Link {
    let mass = rng.range(0.5, 3.0);
    let com = rng.vec3(-0.2, 0.2);
    let inertia = random_inertia(rng, mass);
    link(name, mass, com, inertia)
}

fn random_joint(rng: &mut Rng, name: &str, kind: JointKind, parent: usize, child: usize) -> Joint {
    let r = rpy(rng.range(-PI, PI), rng.range(-PI / 2.0, PI / 2.0), rng.range(-PI, PI));
    joint(name, kind, parent, child, r, rng.vec3(-0.3, 0.3), rng.unit_vector())
}

/// Builds a tree from (name, kind, parent name, child name) edges and a link list, then shuffles
/// the link indices (joints keep their document order) so nothing depends on link numbering.
fn assemble(rng: &mut Rng, name: &str, mut links: Vec<Link>, edges: &[(&str, JointKind, &str, &str)]) -> Tree {
    rng.shuffle(&mut links);
    let index: HashMap<String, usize> = links.iter().enumerate().map(|(i, l)| (l.name.clone(), i)).collect();
    let joints = edges.iter().map(|&(jn, kind, p, c)| random_joint(rng, jn, kind, index[p], index[c])).collect();
    Tree { name: name.to_string(), links, joints, gravity: Vector3::new(0.3, -0.7, -9.81) }
}

use JointKind::{Fixed, Prismatic, Revolute};

/// Random 7-DOF chain: generic axes/origins/inertias, mixed revolute/prismatic, one fixed joint in
/// the middle (after the third actuated joint) and two consecutive fixed joints near the end.
fn random_chain(seed: u64) -> Tree {
    let mut rng = Rng(seed);
    let names = ["base", "l1", "l2", "l3", "f1", "l4", "l5", "f2", "f3", "l6", "l7"];
    let mut links: Vec<Link> = names.iter().map(|n| random_link(&mut rng, n)).collect();
    links[0].mass = 5.0;
    let edges = [
        ("j1", Revolute, "base", "l1"),
        ("j2", Revolute, "l1", "l2"),
        ("j3", Prismatic, "l2", "l3"),
        ("fix_a", Fixed, "l3", "f1"),
        ("j4", Revolute, "f1", "l4"),
        ("j5", Prismatic, "l4", "l5"),
        ("fix_b", Fixed, "l5", "f2"),
        ("fix_c", Fixed, "f2", "f3"),
        ("j6", Revolute, "f3", "l6"),
        ("j7", Revolute, "l6", "l7"),
    ];
    assemble(&mut rng, "chain7", links, &edges)
}

/// Random branching tree: 11 actuated joints on 4 branches (one of them from a fixed-mounted
/// massless bracket, one branching again at a massless link), fixed joints in the middle and at
/// leaves, a chain of two fixed joints, and a massless fixed leaf.
fn random_branching(seed: u64) -> Tree {
    let mut rng = Rng(seed);
    let mut links: Vec<Link> = [
        "base", "torso", "a1", "a2", "a3", "tool", "b1", "b2", "bracket", "c1", "c2", "c3", "c4", "hub", "d1", "d2",
        "cam", "marker", "e1",
    ]
    .iter()
    .map(|n| random_link(&mut rng, n))
    .collect();
    for l in &mut links {
        if l.name == "bracket" || l.name == "hub" {
            *l = massless(&l.name);
        }
        if l.name == "marker" {
            *l = massless("marker");
        }
    }
    let edges = [
        ("torso_j", Revolute, "base", "torso"),
        // Branch A on the torso.
        ("a1_j", Revolute, "torso", "a1"),
        ("a2_j", Prismatic, "a1", "a2"),
        ("a_fix", Fixed, "a2", "a3"),
        ("a3_j", Revolute, "a3", "tool"),
        // Branch B on the torso.
        ("b1_j", Revolute, "torso", "b1"),
        ("b2_j", Revolute, "b1", "b2"),
        ("cam_fix", Fixed, "b2", "cam"),
        ("marker_fix", Fixed, "cam", "marker"),
        // Branch C from a fixed massless bracket on the base, branching at a massless hub.
        ("bracket_fix", Fixed, "base", "bracket"),
        ("c1_j", Revolute, "bracket", "c1"),
        ("c2_j", Prismatic, "c1", "c2"),
        ("hub_fix", Fixed, "c2", "hub"),
        ("c3_j", Revolute, "hub", "c3"),
        ("c4_j", Revolute, "c3", "c4"),
        ("d1_j", Revolute, "hub", "d1"),
        ("d2_j", Revolute, "d1", "d2"),
        // Branch E directly on the base.
        ("e1_j", Prismatic, "base", "e1"),
    ];
    assemble(&mut rng, "branching", links, &edges)
}

const G: f64 = 9.81;

/// Planar two-link arm in the x–y plane, joints about z, gravity −y. Link i's frame sits at
/// joint i with the link along its x axis.
fn two_link(m1: f64, m2: f64, l1: f64, lc1: f64, lc2: f64, i1: f64, i2: f64) -> Tree {
    let diag = |izz: f64| Matrix3::from_diagonal(&Vector3::new(0.01, 0.02, izz));
    Tree {
        name: "two_link".into(),
        links: vec![
            link("base", 10.0, Vector3::new(0.1, 0.2, 0.3), diag(1.0)),
            link("link1", m1, Vector3::new(lc1, 0.0, 0.0), diag(i1)),
            link("link2", m2, Vector3::new(lc2, 0.0, 0.0), diag(i2)),
        ],
        joints: vec![
            joint("q1", Revolute, 0, 1, Matrix3::identity(), Vector3::zeros(), Vector3::z()),
            joint("q2", Revolute, 1, 2, Matrix3::identity(), Vector3::new(l1, 0.0, 0.0), Vector3::z()),
        ],
        gravity: Vector3::new(0.0, -G, 0.0),
    }
}

// ------------------------------------------------------------------------------------------------
// Numeric helpers
// ------------------------------------------------------------------------------------------------

fn dv(x: &[f64]) -> DVector<f64> {
    DVector::from_column_slice(x)
}

fn inf_norm_m(a: &DMatrix<f64>) -> f64 {
    armgen_runtime::compare::max_abs_of(a.iter())
}

fn inf_norm_v(a: &DVector<f64>) -> f64 {
    armgen_runtime::compare::max_abs_of(a.iter())
}

/// max |a − b| / max(|a|, |b|, floor) over all entries.
fn rel_m(a: &DMatrix<f64>, b: &DMatrix<f64>, floor: f64) -> f64 {
    assert_eq!(a.shape(), b.shape());
    inf_norm_m(&(a - b)) / inf_norm_m(a).max(inf_norm_m(b)).max(floor)
}

fn rel_v(a: &DVector<f64>, b: &DVector<f64>, floor: f64) -> f64 {
    assert_eq!(a.len(), b.len());
    inf_norm_v(&(a - b)) / inf_norm_v(a).max(inf_norm_v(b)).max(floor)
}

fn kinds(tree: &Tree, model: &Model) -> Vec<JointKind> {
    model.joint_names().iter().map(|n| tree.joints.iter().find(|j| &j.name == n).unwrap().kind).collect()
}

fn random_q(rng: &mut Rng, kinds: &[JointKind]) -> DVector<f64> {
    DVector::from_iterator(
        kinds.len(),
        kinds.iter().map(|k| match k {
            Prismatic => rng.range(-0.5, 0.5),
            _ => rng.range(-PI, PI),
        }),
    )
}

fn random_vec(rng: &mut Rng, n: usize, scale: f64) -> DVector<f64> {
    DVector::from_iterator(n, (0..n).map(|_| rng.range(-scale, scale)))
}

fn unit_dir(n: usize, k: usize) -> DVector<f64> {
    let mut e = DVector::zeros(n);
    e[k] = 1.0;
    e
}

// ------------------------------------------------------------------------------------------------
// Independent test-side kinematics on nalgebra isometries
// ------------------------------------------------------------------------------------------------

/// World poses of all links (indexed like `tree.links`), computed recursively through parent
/// joints with `Isometry3` and quaternion axis–angle rotations; `q` ordered like `names`.
fn fk_isometry(tree: &Tree, names: &[String], q: &DVector<f64>) -> Vec<Isometry3<f64>> {
    let qi: HashMap<&str, usize> = names.iter().enumerate().map(|(i, n)| (n.as_str(), i)).collect();
    let parent_joint: HashMap<usize, &Joint> = tree.joints.iter().map(|j| (j.child, j)).collect();
    fn pose(l: usize, pj: &HashMap<usize, &Joint>, qi: &HashMap<&str, usize>, q: &DVector<f64>) -> Isometry3<f64> {
        match pj.get(&l) {
            None => Isometry3::identity(),
            Some(j) => {
                let parent = pose(j.parent, pj, qi, q);
                let origin =
                    Isometry3::from_parts(Translation3::from(j.translation), UnitQuaternion::from_matrix(&j.rotation));
                let axis = Unit::new_normalize(j.axis);
                let motion = match j.kind {
                    Revolute => Isometry3::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_axis_angle(&axis, q[qi[j.name.as_str()]]),
                    ),
                    Prismatic => Isometry3::from_parts(
                        Translation3::from(axis.into_inner() * q[qi[j.name.as_str()]]),
                        UnitQuaternion::identity(),
                    ),
                    Fixed => Isometry3::identity(),
                };
                parent * origin * motion
            }
        }
    }
    (0..tree.links.len()).map(|l| pose(l, &parent_joint, &qi, q)).collect()
}

/// Potential energy from the test-side kinematics.
fn pe_isometry(tree: &Tree, names: &[String], q: &DVector<f64>) -> f64 {
    let poses = fk_isometry(tree, names, q);
    tree.links
        .iter()
        .zip(&poses)
        .map(|(l, p)| -l.mass * tree.gravity.dot(&(p * nalgebra::Point3::from(l.com)).coords))
        .sum()
}

/// Kinetic energy from test-side link poses differentiated along q̇ by central differences
/// (T = ½ Σ m |ċ|² + ½ ωᵀ R Ī Rᵀ ω).
fn ke_isometry(tree: &Tree, names: &[String], q: &DVector<f64>, qd: &DVector<f64>) -> f64 {
    let h = 1e-6;
    let p0 = fk_isometry(tree, names, q);
    let pp = fk_isometry(tree, names, &(q + qd * h));
    let pm = fk_isometry(tree, names, &(q - qd * h));
    let mut t = 0.0;
    for (l, link) in tree.links.iter().enumerate() {
        let com = nalgebra::Point3::from(link.com);
        let cdot = ((pp[l] * com) - (pm[l] * com)) / (2.0 * h);
        let r = p0[l].rotation.to_rotation_matrix().into_inner();
        let rdot = (pp[l].rotation.to_rotation_matrix().into_inner()
            - pm[l].rotation.to_rotation_matrix().into_inner())
            / (2.0 * h);
        let w = rdot * r.transpose();
        let omega = Vector3::new(w[(2, 1)] - w[(1, 2)], w[(0, 2)] - w[(2, 0)], w[(1, 0)] - w[(0, 1)]) * 0.5;
        t += 0.5 * link.mass * cdot.norm_squared() + 0.5 * omega.dot(&(r * link.inertia * r.transpose() * omega));
    }
    t
}

// ------------------------------------------------------------------------------------------------
// Hand merge of fixed joints (test-side, for the equivalence test)
// ------------------------------------------------------------------------------------------------

/// Merges the child of every fixed joint into its parent (mass, CoM, inertia by the parallel-axis
/// theorem), re-attaching the child's joints to the parent with composed origins.
fn merge_fixed(tree: &Tree) -> Tree {
    let mut t = tree.clone();
    while let Some(fj) = t.joints.iter().position(|j| j.kind == Fixed) {
        let f = t.joints.remove(fj);
        let (p, c) = (f.parent, f.child);
        let (lp, lc) = (t.links[p].clone(), t.links[c].clone());
        let m = lp.mass + lc.mass;
        let cp = lp.com;
        let cc = f.translation + f.rotation * lc.com;
        let com = if m > 0.0 { (cp * lp.mass + cc * lc.mass) / m } else { Vector3::zeros() };
        let shift = |mass: f64, d: Vector3<f64>| (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mass;
        let inertia = lp.inertia
            + shift(lp.mass, cp - com)
            + f.rotation * lc.inertia * f.rotation.transpose()
            + shift(lc.mass, cc - com);
        t.links[p] = Link { name: lp.name.clone(), mass: m, com, inertia };
        for j in &mut t.joints {
            if j.parent == c {
                j.parent = p;
                j.translation = f.translation + f.rotation * j.translation;
                j.rotation = f.rotation * j.rotation;
            }
        }
        t.links.remove(c);
        for j in &mut t.joints {
            if j.parent > c {
                j.parent -= 1;
            }
            if j.child > c {
                j.child -= 1;
            }
        }
    }
    t
}

// ------------------------------------------------------------------------------------------------
// The generic battery of checks
// ------------------------------------------------------------------------------------------------

#[derive(Default, Debug)]
struct Worst {
    symmetry: f64,
    min_eig_ratio: f64,
    id_vs_mcg: f64,
    fd_vs_qdd: f64,
    fd_vs_cholesky: f64,
    skew: f64,
    cqd_vs_bias: f64,
    dm_vs_fd: f64,
    g_vs_grad_v: f64,
    g_vs_grad_v_test_fk: f64,
    pe_vs_test_fk: f64,
    ke_vs_qmq: f64,
    m_vs_test_ke: f64,
    pose_vs_test_fk: f64,
}

fn battery(tree: &Tree, seed: u64, states: usize) -> Worst {
    let model = Model::new(tree).unwrap();
    let names = model.joint_names();
    let kinds = kinds(tree, &model);
    let n = model.dof();
    let mut rng = Rng(seed);
    let mut w = Worst { min_eig_ratio: f64::INFINITY, ..Default::default() };
    for _ in 0..states {
        let q = random_q(&mut rng, &kinds);
        let qd = random_vec(&mut rng, n, 2.0);
        let qdd = random_vec(&mut rng, n, 3.0);

        let m = model.mass_matrix(&q);
        let c = model.coriolis_matrix(&q, &qd);
        let g = model.gravity_torque(&q);
        let bias = model.bias_torque(&q, &qd);
        let tau = model.inverse_dynamics(&q, &qd, &qdd);
        let dm = model.mass_matrix_derivatives(&q);

        // M symmetric positive definite.
        w.symmetry = w.symmetry.max(rel_m(&m, &m.transpose(), 1e-300));
        let eig = m.clone().symmetric_eigen().eigenvalues;
        let (lo, hi) = (eig.min(), eig.max());
        assert!(lo > 0.0, "M not positive definite: eigenvalues {eig}");
        w.min_eig_ratio = w.min_eig_ratio.min(lo / hi);

        // RNEA = CRBA q̈ + Christoffel C q̇ + G.
        let mcg = &m * &qdd + &c * &qd + &g;
        w.id_vs_mcg = w.id_vs_mcg.max(rel_v(&tau, &mcg, 1e-300));

        // ABA inverts RNEA; and agrees with a Cholesky solve of the CRBA matrix.
        let fd = model.forward_dynamics(&q, &qd, &tau);
        w.fd_vs_qdd = w.fd_vs_qdd.max(rel_v(&fd, &qdd, 1e-300));
        let tau2 = random_vec(&mut rng, n, 5.0);
        let fd2 = model.forward_dynamics(&q, &qd, &tau2);
        let chol = m.clone().cholesky().unwrap().solve(&(&tau2 - &bias));
        w.fd_vs_cholesky = w.fd_vs_cholesky.max(rel_v(&fd2, &chol, 1e-300));

        // Ṁ − 2C skew-symmetric.
        let mdot = dm.iter().enumerate().fold(DMatrix::zeros(n, n), |acc, (k, d)| acc + d * qd[k]);
        let nmat = &mdot - &c * 2.0;
        w.skew = w.skew.max(inf_norm_m(&(&nmat + nmat.transpose())) / inf_norm_m(&mdot).max(1e-300));

        // C q̇ = bias − G.
        w.cqd_vs_bias = w.cqd_vs_bias.max(rel_v(&(&c * &qd), &(&bias - &g), 1e-300));

        // ∂M/∂q_k vs central differences of the CRBA matrix.
        let h = 1e-5;
        for (k, dmk) in dm.iter().enumerate() {
            let e = unit_dir(n, k);
            let num = (model.mass_matrix(&(&q + &e * h)) - model.mass_matrix(&(&q - &e * h))) / (2.0 * h);
            w.dm_vs_fd = w.dm_vs_fd.max(rel_m(dmk, &num, inf_norm_m(&m)));
        }

        // G = ∇V (the model's V and the test-side V).
        let grad = |v: &dyn Fn(&DVector<f64>) -> f64| {
            DVector::from_iterator(
                n,
                (0..n).map(|k| {
                    let e = unit_dir(n, k);
                    (v(&(&q + &e * h)) - v(&(&q - &e * h))) / (2.0 * h)
                }),
            )
        };
        let scale_g = inf_norm_v(&g).max(1.0);
        w.g_vs_grad_v = w.g_vs_grad_v.max(rel_v(&g, &grad(&|x| model.potential_energy(x)), scale_g));
        w.g_vs_grad_v_test_fk = w.g_vs_grad_v_test_fk.max(rel_v(&g, &grad(&|x| pe_isometry(tree, &names, x)), scale_g));
        let (pe, pe_t) = (model.potential_energy(&q), pe_isometry(tree, &names, &q));
        w.pe_vs_test_fk = w.pe_vs_test_fk.max((pe - pe_t).abs() / pe.abs().max(1.0));

        // Kinetic energy: body velocities vs ½ q̇ᵀ M q̇.
        let ke = model.kinetic_energy(&q, &qd);
        let qmq = 0.5 * qd.dot(&(&m * &qd));
        w.ke_vs_qmq = w.ke_vs_qmq.max((ke - qmq).abs() / qmq.abs());

        // M by polarisation of the test-side kinetic energy.
        let t = |v: &DVector<f64>| ke_isometry(tree, &names, &q, v);
        let m_test = DMatrix::from_fn(n, n, |i, j| {
            let (ei, ej) = (unit_dir(n, i), unit_dir(n, j));
            if i == j {
                2.0 * t(&ei)
            } else {
                t(&(&ei + &ej)) - t(&ei) - t(&ej)
            }
        });
        w.m_vs_test_ke = w.m_vs_test_ke.max(rel_m(&m, &m_test, 1e-300));

        // Link poses vs test-side kinematics.
        let poses = fk_isometry(tree, &names, &q);
        for (l, link) in tree.links.iter().enumerate() {
            let (r, p) = model.link_pose(&q, &link.name).unwrap();
            let r_t = poses[l].rotation.to_rotation_matrix().into_inner();
            let p_t = poses[l].translation.vector;
            w.pose_vs_test_fk = w.pose_vs_test_fk.max((r - r_t).abs().max()).max((p - p_t).abs().max());
        }
    }
    w
}

fn assert_battery(label: &str, w: &Worst) {
    eprintln!("{label}: {w:#?}");
    assert!(w.symmetry < 1e-14, "{label}: M asymmetric {}", w.symmetry);
    assert!(w.id_vs_mcg < 1e-10, "{label}: ID vs Mq̈+Cq̇+G {}", w.id_vs_mcg);
    assert!(w.fd_vs_qdd < 1e-8, "{label}: FD(ID) vs q̈ {}", w.fd_vs_qdd);
    assert!(w.fd_vs_cholesky < 1e-8, "{label}: ABA vs Cholesky {}", w.fd_vs_cholesky);
    assert!(w.skew < 1e-12, "{label}: Ṁ − 2C not skew {}", w.skew);
    assert!(w.cqd_vs_bias < 1e-10, "{label}: Cq̇ vs bias − G {}", w.cqd_vs_bias);
    assert!(w.dm_vs_fd < 1e-6, "{label}: ∂M vs finite differences {}", w.dm_vs_fd);
    assert!(w.g_vs_grad_v < 1e-7, "{label}: G vs ∇V {}", w.g_vs_grad_v);
    assert!(w.g_vs_grad_v_test_fk < 1e-7, "{label}: G vs ∇V (test FK) {}", w.g_vs_grad_v_test_fk);
    assert!(w.pe_vs_test_fk < 1e-12, "{label}: V vs test FK {}", w.pe_vs_test_fk);
    assert!(w.ke_vs_qmq < 1e-12, "{label}: T vs ½q̇ᵀMq̇ {}", w.ke_vs_qmq);
    assert!(w.m_vs_test_ke < 1e-6, "{label}: M vs test-side T {}", w.m_vs_test_ke);
    assert!(w.pose_vs_test_fk < 1e-12, "{label}: link poses {}", w.pose_vs_test_fk);
}

/// RK4 integration of the unforced system; returns max |E(t) − E(0)| / max(T) over the run.
fn energy_drift(tree: &Tree, seed: u64, dt: f64, steps: usize) -> f64 {
    let model = Model::new(tree).unwrap();
    let kinds = kinds(tree, &model);
    let n = model.dof();
    let mut rng = Rng(seed);
    let mut q = random_q(&mut rng, &kinds);
    let mut qd = random_vec(&mut rng, n, 1.0);
    let zero = DVector::zeros(n);
    let energy = |q: &DVector<f64>, qd: &DVector<f64>| model.kinetic_energy(q, qd) + model.potential_energy(q);
    let f = |q: &DVector<f64>, qd: &DVector<f64>| (qd.clone(), model.forward_dynamics(q, qd, &zero));
    let e0 = energy(&q, &qd);
    let mut t_max = model.kinetic_energy(&q, &qd);
    let mut drift: f64 = 0.0;
    for _ in 0..steps {
        let (k1q, k1v) = f(&q, &qd);
        let (k2q, k2v) = f(&(&q + &k1q * (dt / 2.0)), &(&qd + &k1v * (dt / 2.0)));
        let (k3q, k3v) = f(&(&q + &k2q * (dt / 2.0)), &(&qd + &k2v * (dt / 2.0)));
        let (k4q, k4v) = f(&(&q + &k3q * dt), &(&qd + &k3v * dt));
        q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (dt / 6.0);
        qd += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
        t_max = t_max.max(model.kinetic_energy(&q, &qd));
        drift = drift.max((energy(&q, &qd) - e0).abs());
    }
    drift / t_max
}

// ------------------------------------------------------------------------------------------------
// Closed forms
// ------------------------------------------------------------------------------------------------

#[test]
fn two_link_planar_matches_spong_closed_form() {
    let (m1, m2, l1, lc1, lc2, i1, i2) = (1.3, 0.8, 0.9, 0.4, 0.35, 0.07, 0.05);
    let model = Model::new(&two_link(m1, m2, l1, lc1, lc2, i1, i2)).unwrap();
    assert_eq!(model.dof(), 2);
    assert_eq!(model.joint_names(), vec!["q1".to_string(), "q2".to_string()]);
    let mut rng = Rng(11);
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        let q = random_vec(&mut rng, 2, PI);
        let qd = random_vec(&mut rng, 2, 3.0);
        let qdd = random_vec(&mut rng, 2, 3.0);
        let (c1, c2, c12, s2) = (q[0].cos(), q[1].cos(), (q[0] + q[1]).cos(), q[1].sin());
        let m11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i1 + i2;
        let m12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
        let m22 = m2 * lc2 * lc2 + i2;
        let m_ref = DMatrix::from_row_slice(2, 2, &[m11, m12, m12, m22]);
        let h = -m2 * l1 * lc2 * s2;
        let c_ref = DMatrix::from_row_slice(2, 2, &[h * qd[1], h * (qd[0] + qd[1]), -h * qd[0], 0.0]);
        let g_ref = dv(&[(m1 * lc1 + m2 * l1) * G * c1 + m2 * lc2 * G * c12, m2 * lc2 * G * c12]);
        let tau_ref = &m_ref * &qdd + &c_ref * &qd + &g_ref;

        let c = model.coriolis_matrix(&q, &qd);
        let errs = [
            rel_m(&model.mass_matrix(&q), &m_ref, 1.0),
            rel_m(&c, &c_ref, 1.0),
            rel_v(&(&c * &qd), &(&c_ref * &qd), 1.0),
            rel_v(&model.gravity_torque(&q), &g_ref, 1.0),
            rel_v(&(model.bias_torque(&q, &qd) - model.gravity_torque(&q)), &(&c_ref * &qd), 1.0),
            rel_v(&model.inverse_dynamics(&q, &qd, &qdd), &tau_ref, 1.0),
            rel_v(&model.forward_dynamics(&q, &qd, &tau_ref), &qdd, 1.0),
        ];
        worst = armgen_runtime::compare::nan_max(worst, armgen_runtime::compare::max_of(errs.iter()));
        // Tip of link 2's frame.
        let (_, p2) = model.link_pose(&q, "link2").unwrap();
        worst = worst.max((p2 - Vector3::new(l1 * c1, l1 * q[0].sin(), 0.0)).norm());
    }
    eprintln!("two-link closed form: worst relative error {worst:e}");
    assert!(worst < 1e-13, "two-link closed form error {worst}");
}

#[test]
fn cart_pole_matches_closed_form() {
    // Cart along x (prismatic), pole about z with CoM at distance l along the pole's x axis.
    let (mc, mp, l, ip) = (2.0, 0.6, 0.45, 0.02);
    let tree = Tree {
        name: "cart_pole".into(),
        links: vec![
            link("rail", 0.0, Vector3::zeros(), Matrix3::zeros()),
            link("cart", mc, Vector3::new(0.05, -0.02, 0.01), Matrix3::from_diagonal(&Vector3::new(0.1, 0.2, 0.3))),
            link("pole", mp, Vector3::new(l, 0.0, 0.0), Matrix3::from_diagonal(&Vector3::new(0.001, ip, ip))),
        ],
        joints: vec![
            joint("x", Prismatic, 0, 1, Matrix3::identity(), Vector3::zeros(), Vector3::x()),
            joint("theta", Revolute, 1, 2, Matrix3::identity(), Vector3::zeros(), Vector3::z()),
        ],
        gravity: Vector3::new(0.0, -G, 0.0),
    };
    let model = Model::new(&tree).unwrap();
    let mut rng = Rng(5);
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        let q = dv(&[rng.range(-1.0, 1.0), rng.range(-PI, PI)]);
        let qd = random_vec(&mut rng, 2, 3.0);
        let qdd = random_vec(&mut rng, 2, 3.0);
        let (s, c) = (q[1].sin(), q[1].cos());
        let m_ref = DMatrix::from_row_slice(2, 2, &[mc + mp, -mp * l * s, -mp * l * s, mp * l * l + ip]);
        let c_ref = DMatrix::from_row_slice(2, 2, &[0.0, -mp * l * c * qd[1], 0.0, 0.0]);
        let g_ref = dv(&[0.0, mp * G * l * c]);
        let tau_ref = &m_ref * &qdd + &c_ref * &qd + &g_ref;
        let errs = [
            rel_m(&model.mass_matrix(&q), &m_ref, 1.0),
            rel_m(&model.coriolis_matrix(&q, &qd), &c_ref, 1.0),
            rel_v(&model.gravity_torque(&q), &g_ref, 1.0),
            rel_v(&model.inverse_dynamics(&q, &qd, &qdd), &tau_ref, 1.0),
            rel_v(&model.forward_dynamics(&q, &qd, &tau_ref), &qdd, 1.0),
        ];
        worst = armgen_runtime::compare::nan_max(worst, armgen_runtime::compare::max_of(errs.iter()));
    }
    eprintln!("cart-pole closed form: worst relative error {worst:e}");
    assert!(worst < 1e-13, "cart-pole closed form error {worst}");
}

// ------------------------------------------------------------------------------------------------
// Random trees
// ------------------------------------------------------------------------------------------------

#[test]
fn random_chain_identities() {
    for seed in [1, 2, 3] {
        let tree = random_chain(seed);
        let model = Model::new(&tree).unwrap();
        assert_eq!(model.dof(), 7);
        assert_eq!(model.joint_names(), ["j1", "j2", "j3", "j4", "j5", "j6", "j7"].map(String::from));
        let w = battery(&tree, 100 + seed, 20);
        assert_battery(&format!("chain seed {seed}"), &w);
    }
}

#[test]
fn random_branching_tree_identities() {
    for seed in [7, 8] {
        let tree = random_branching(seed);
        let model = Model::new(&tree).unwrap();
        assert_eq!(model.dof(), 13);
        let w = battery(&tree, 200 + seed, 15);
        assert_battery(&format!("branching seed {seed}"), &w);
    }
}

#[test]
fn branching_tree_joint_order_is_depth_first_document_order() {
    let model = Model::new(&random_branching(7)).unwrap();
    let expected =
        ["torso_j", "a1_j", "a2_j", "a3_j", "b1_j", "b2_j", "c1_j", "c2_j", "c3_j", "c4_j", "d1_j", "d2_j", "e1_j"];
    assert_eq!(model.joint_names(), expected.map(String::from));
}

#[test]
fn joint_order_follows_tree_not_document_position() {
    // Document order lists a deep joint first and reaches the fixed-mounted subtree last.
    let mut rng = Rng(3);
    let links: Vec<Link> = ["base", "a", "b", "c", "d", "e"].iter().map(|n| random_link(&mut rng, n)).collect();
    let edges = [
        ("r4", Revolute, "c", "d"),
        ("r2", Revolute, "base", "b"),
        ("r3", Prismatic, "a", "c"),
        ("f1", Fixed, "base", "a"),
        ("r5", Revolute, "base", "e"),
    ];
    let tree = assemble(&mut rng, "order", links, &edges);
    let model = Model::new(&tree).unwrap();
    assert_eq!(model.joint_names(), ["r2", "r3", "r4", "r5"].map(String::from));
    // Siblings in document order, fixed joint traversed in place.
    let links: Vec<Link> = ["base", "a", "b", "c", "d", "e"].iter().map(|n| random_link(&mut rng, n)).collect();
    let edges = [
        ("f1", Fixed, "base", "a"),
        ("r2", Revolute, "base", "b"),
        ("r3", Prismatic, "a", "c"),
        ("r4", Revolute, "c", "d"),
        ("r5", Revolute, "base", "e"),
    ];
    let tree = assemble(&mut rng, "order2", links, &edges);
    let model = Model::new(&tree).unwrap();
    assert_eq!(model.joint_names(), ["r3", "r4", "r2", "r5"].map(String::from));
}

#[test]
fn energy_is_conserved_under_rk4() {
    let dt = 1e-3;
    let steps = 1000;
    let d_chain = energy_drift(&random_chain(1), 42, dt, steps);
    let d_tree = energy_drift(&random_branching(7), 43, dt, steps);
    let d_two = energy_drift(&two_link(1.0, 1.0, 1.0, 0.5, 0.5, 0.1, 0.1), 44, dt, steps);
    eprintln!("RK4 energy drift / max T (1 s, dt 1 ms): chain {d_chain:e}, tree {d_tree:e}, two-link {d_two:e}");
    // A wrong Coriolis term or ABA/energy mismatch gives drift of order 1.
    assert!(d_chain < 1e-7, "chain drift {d_chain}");
    assert!(d_tree < 1e-7, "tree drift {d_tree}");
    assert!(d_two < 1e-9, "two-link drift {d_two}");
}

/// Compares a model with fixed joints against the hand-merged tree, matching coordinates by name.
fn fixed_vs_merged(tree: &Tree, seed: u64) -> f64 {
    let merged_tree = merge_fixed(tree);
    assert!(merged_tree.joints.iter().all(|j| j.kind != Fixed));
    assert!(merged_tree.links.len() < tree.links.len());
    let a = Model::new(tree).unwrap();
    let b = Model::new(&merged_tree).unwrap();
    assert_eq!(a.dof(), b.dof());
    let names_a = a.joint_names();
    // perm[i]: index in `a` of b's coordinate i.
    let perm: Vec<usize> = b.joint_names().iter().map(|n| names_a.iter().position(|m| m == n).unwrap()).collect();
    let n = a.dof();
    let to_a = |x: &DVector<f64>| {
        let mut y = DVector::zeros(n);
        for (i, &p) in perm.iter().enumerate() {
            y[p] = x[i];
        }
        y
    };
    let from_a = |x: &DVector<f64>| DVector::from_iterator(n, perm.iter().map(|&p| x[p]));
    let m_from_a = |m: &DMatrix<f64>| DMatrix::from_fn(n, n, |i, j| m[(perm[i], perm[j])]);
    let kinds = kinds(&merged_tree, &b);
    let mut rng = Rng(seed);
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let q = random_q(&mut rng, &kinds);
        let qd = random_vec(&mut rng, n, 2.0);
        let qdd = random_vec(&mut rng, n, 3.0);
        let (qa, qda, qdda) = (to_a(&q), to_a(&qd), to_a(&qdd));
        let tau = b.inverse_dynamics(&q, &qd, &qdd);
        let errs = [
            rel_m(&m_from_a(&a.mass_matrix(&qa)), &b.mass_matrix(&q), 1e-300),
            rel_m(&m_from_a(&a.coriolis_matrix(&qa, &qda)), &b.coriolis_matrix(&q, &qd), 1e-300),
            rel_v(&from_a(&a.gravity_torque(&qa)), &b.gravity_torque(&q), 1e-300),
            rel_v(&from_a(&a.bias_torque(&qa, &qda)), &b.bias_torque(&q, &qd), 1e-300),
            rel_v(&from_a(&a.inverse_dynamics(&qa, &qda, &qdda)), &tau, 1e-300),
            rel_v(&from_a(&a.forward_dynamics(&qa, &qda, &to_a(&tau))), &qdd, 1e-300),
            (a.kinetic_energy(&qa, &qda) - b.kinetic_energy(&q, &qd)).abs() / b.kinetic_energy(&q, &qd),
            (a.potential_energy(&qa) - b.potential_energy(&q)).abs() / b.potential_energy(&q).abs().max(1.0),
        ];
        worst = armgen_runtime::compare::nan_max(worst, armgen_runtime::compare::max_of(errs.iter()));
        let (dma, dmb) = (a.mass_matrix_derivatives(&qa), b.mass_matrix_derivatives(&q));
        let scale = inf_norm_m(&b.mass_matrix(&q));
        for (i, &p) in perm.iter().enumerate() {
            worst = worst.max(rel_m(&m_from_a(&dma[p]), &dmb[i], scale));
        }
        // Links surviving the merge have identical world poses.
        for l in &merged_tree.links {
            let (ra, pa) = a.link_pose(&qa, &l.name).unwrap();
            let (rb, pb) = b.link_pose(&q, &l.name).unwrap();
            worst = worst.max((ra - rb).abs().max()).max((pa - pb).abs().max());
        }
    }
    worst
}

#[test]
fn fixed_joints_equal_hand_merged_inertias() {
    let w_chain = fixed_vs_merged(&random_chain(2), 300);
    let w_tree = fixed_vs_merged(&random_branching(8), 301);
    eprintln!("fixed vs merged: chain {w_chain:e}, tree {w_tree:e}");
    assert!(w_chain < 1e-11, "chain fixed vs merged {w_chain}");
    assert!(w_tree < 1e-11, "tree fixed vs merged {w_tree}");
}

#[test]
fn gravity_setter_and_linearity() {
    let tree = random_branching(7);
    let mut model = Model::new(&tree).unwrap();
    assert_eq!(model.gravity(), tree.gravity);
    let kinds = kinds(&tree, &model);
    let mut rng = Rng(9);
    let q = random_q(&mut rng, &kinds);
    let g1 = model.gravity_torque(&q);
    model.set_gravity(Vector3::zeros());
    assert_eq!(model.gravity(), Vector3::zeros());
    assert!(inf_norm_v(&model.gravity_torque(&q)) == 0.0);
    assert!(model.potential_energy(&q) == 0.0);
    model.set_gravity(tree.gravity * -2.5);
    let g2 = model.gravity_torque(&q);
    assert!(rel_v(&g2, &(&g1 * -2.5), 1e-300) < 1e-14);
    assert!(inf_norm_v(&g1) > 1.0);
}

#[test]
fn link_pose_of_unknown_link_is_none() {
    let model = Model::new(&two_link(1.0, 1.0, 1.0, 0.5, 0.5, 0.1, 0.1)).unwrap();
    assert!(model.link_pose(&dv(&[0.1, 0.2]), "nope").is_none());
    let (r, p) = model.link_pose(&dv(&[0.1, 0.2]), "base").unwrap();
    assert_eq!((r, p), (Matrix3::identity(), Vector3::zeros()));
}

// ------------------------------------------------------------------------------------------------
// Structural errors
// ------------------------------------------------------------------------------------------------

fn structural(links: &[&str], joints: &[(usize, usize)]) -> Tree {
    Tree {
        name: "bad".into(),
        links: links.iter().map(|n| link(n, 1.0, Vector3::zeros(), Matrix3::identity())).collect(),
        joints: joints
            .iter()
            .enumerate()
            .map(|(k, &(p, c))| {
                joint(&format!("j{k}"), Revolute, p, c, Matrix3::identity(), Vector3::zeros(), Vector3::z())
            })
            .collect(),
        gravity: Vector3::zeros(),
    }
}

#[test]
fn structural_errors_are_reported() {
    let err = |t: Tree| Model::new(&t).unwrap_err();
    assert_eq!(err(structural(&[], &[])), ReferenceError::NoLinks);
    assert_eq!(err(structural(&["r", "a"], &[(0, 5)])), ReferenceError::UnknownLink { joint: "j0".into(), index: 5 });
    assert_eq!(
        err(structural(&["r", "a", "b"], &[(0, 2), (1, 2)])),
        ReferenceError::MultipleParents { link: "b".into() }
    );
    assert_eq!(
        err(structural(&["r", "a", "b"], &[(0, 1)])),
        ReferenceError::MultipleRoots { links: vec!["r".into(), "b".into()] }
    );
    assert_eq!(err(structural(&["a", "b"], &[(0, 1), (1, 0)])), ReferenceError::NoRoot);
    // A cycle beside a valid root: a → b → c → a with the root r alone.
    assert!(matches!(err(structural(&["r", "a", "b", "c"], &[(1, 2), (2, 3), (3, 1)])), ReferenceError::Cycle { .. }));
    // Self loop.
    assert_eq!(err(structural(&["r", "a"], &[(1, 1)])), ReferenceError::Cycle { link: "a".into() });
    let mut t = structural(&["r", "a"], &[(0, 1)]);
    t.joints[0].axis = Vector3::zeros();
    assert_eq!(err(t), ReferenceError::InvalidAxis { joint: "j0".into() });
    let mut t = structural(&["r", "a"], &[(0, 1)]);
    t.links[1].mass = -1.0;
    assert_eq!(err(t), ReferenceError::InvalidMass { link: "a".into() });
    // Errors display something meaningful.
    assert!(ReferenceError::NoRoot.to_string().contains("root"));
    // A valid tree with a zero-length-irrelevant fixed axis is accepted.
    let mut t = structural(&["r", "a"], &[(0, 1)]);
    t.joints[0].kind = Fixed;
    t.joints[0].axis = Vector3::zeros();
    assert_eq!(Model::new(&t).unwrap().dof(), 0);
}
