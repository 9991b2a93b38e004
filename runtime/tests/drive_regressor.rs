//! The reference's drive train (armature, friction) and its numeric regressor
//! (`cargo test -p armgen-runtime --features reference --test drive_regressor`).
//!
//! * closed forms on a 1-DOF pendulum with armature and friction (M, ID, FD, energy, friction);
//! * on random trees (fixed joints in the middle and at the leaves, revolute and prismatic
//!   joints, random drives): `Y π = ID` with π the standard parameters, `with_parameters` of the
//!   model's own π reproduces it, of perturbed π it gives a model whose ID is `Y π'`, FD inverts
//!   ID, M, the kinetic energy and the rigid-body terms are consistent with the drive terms.
//!
//! Every comparison goes through `armgen_runtime::compare` (a NaN error stays NaN and fails).
#![cfg(feature = "reference")]

use armgen_runtime::compare::rel_err;
use armgen_runtime::reference::{Drive, Joint, JointKind, Link, Model, Tree};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        // SplitMix64
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn vec3(&mut self, lo: f64, hi: f64) -> Vector3<f64> {
        Vector3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }
    fn rotation(&mut self) -> Matrix3<f64> {
        Rotation3::from_euler_angles(self.range(-3.0, 3.0), self.range(-1.5, 1.5), self.range(-3.0, 3.0)).into_inner()
    }
    fn vector(&mut self, n: usize, scale: f64) -> DVector<f64> {
        DVector::from_fn(n, |_, _| self.range(-scale, scale))
    }
}

fn random_link(rng: &mut Rng, name: &str) -> Link {
    let mass = rng.range(0.3, 3.0);
    let s = rng.vec3(0.002, 0.04) * mass;
    let r = rng.rotation();
    let i = r * Matrix3::from_diagonal(&Vector3::new(s.y + s.z, s.x + s.z, s.x + s.y)) * r.transpose();
    Link { name: name.into(), mass, com: rng.vec3(-0.2, 0.2), inertia: (i + i.transpose()) * 0.5 }
}

fn random_drive(rng: &mut Rng) -> Drive {
    Drive {
        armature: rng.range(0.0, 0.05),
        viscous: rng.range(0.0, 0.5),
        coulomb: rng.range(0.0, 1.0),
        offset: rng.range(-0.3, 0.3),
        velocity_scale: rng.range(0.005, 0.5),
    }
}

/// A random tree of `edges` (joint name, kind, parent link, child link); links are named by the
/// edges, link 0 is the root.
fn random_tree(seed: u64, edges: &[(&str, JointKind, usize, usize)], drives: bool) -> Tree {
    let mut rng = Rng(seed);
    let n = 1 + edges.iter().map(|e| e.3).max().unwrap_or(0);
    let links = (0..n).map(|i| random_link(&mut rng, &format!("link{i}"))).collect();
    let joints = edges
        .iter()
        .map(|&(name, kind, parent, child)| Joint {
            name: name.into(),
            kind,
            parent,
            child,
            rotation: rng.rotation(),
            translation: rng.vec3(-0.3, 0.3),
            axis: rng.vec3(-1.0, 1.0).normalize(),
            drive: if drives { random_drive(&mut rng) } else { Drive::default() },
        })
        .collect();
    Tree { name: format!("random{seed}"), links, joints, gravity: Vector3::new(0.4, -0.6, -9.81) }
}

use JointKind::{Fixed, Prismatic, Revolute};

/// A chain with a fixed joint in the middle and two at the end, a branch starting at a link
/// fixed to the root, and a branch off the middle of the chain.
const EDGES: &[(&str, JointKind, usize, usize)] = &[
    ("j1", Revolute, 0, 1),
    ("j2", Revolute, 1, 2),
    ("f1", Fixed, 2, 3),
    ("j3", Prismatic, 3, 4),
    ("j4", Revolute, 4, 5),
    ("f2", Fixed, 5, 6),
    ("f3", Fixed, 6, 7),
    ("mount", Fixed, 0, 8),
    ("k1", Revolute, 8, 9),
    ("k2", Prismatic, 9, 10),
    ("b1", Revolute, 2, 11),
    ("f4", Fixed, 11, 12),
];

fn models(drives: bool) -> Vec<Model> {
    (0..6).map(|s| Model::new(&random_tree(100 + s, EDGES, drives)).expect("valid tree")).collect()
}

/// The scale of `Y π`: the largest row sum of |Y_kj π_j| (what the rounding is relative to).
fn scale(y: &DMatrix<f64>, pi: &DVector<f64>) -> f64 {
    armgen_runtime::compare::max_abs_of(
        (0..y.nrows()).map(|k| (0..y.ncols()).map(|j| (y[(k, j)] * pi[j]).abs()).sum::<f64>()),
    )
}

#[test]
fn regressor_times_standard_parameters_is_inverse_dynamics() {
    let mut worst = 0.0f64;
    for (s, model) in models(true).iter().enumerate() {
        let n = model.dof();
        assert_eq!(n, 7);
        let pi = model.standard_parameters();
        assert_eq!(pi.len(), 14 * n);
        let mut rng = Rng(7 + s as u64);
        for _ in 0..50 {
            let (q, qd, qdd) = (rng.vector(n, 3.0), rng.vector(n, 2.0), rng.vector(n, 5.0));
            let y = model.regressor(&q, &qd, &qdd);
            assert_eq!((y.nrows(), y.ncols()), (n, 14 * n));
            let tau = model.inverse_dynamics(&q, &qd, &qdd);
            let e = rel_err((&y * &pi).as_slice(), tau.as_slice(), scale(&y, &pi));
            worst = worst.max(e);
            assert!(e <= 1e-12, "Y pi vs ID: {e:e}");
        }
    }
    println!("worst |Y pi - ID| / scale = {worst:.2e}");
}

#[test]
fn with_parameters_of_its_own_parameters_reproduces_the_model() {
    for (s, model) in models(true).iter().enumerate() {
        let n = model.dof();
        let copy = model.with_parameters(&model.standard_parameters());
        assert!(rel_err(copy.standard_parameters().as_slice(), model.standard_parameters().as_slice(), 1e-12) <= 1e-14);
        let mut rng = Rng(40 + s as u64);
        for _ in 0..20 {
            let (q, qd, qdd) = (rng.vector(n, 3.0), rng.vector(n, 2.0), rng.vector(n, 5.0));
            let tau = model.inverse_dynamics(&q, &qd, &qdd);
            let pairs = [
                (copy.inverse_dynamics(&q, &qd, &qdd), tau.clone()),
                (copy.forward_dynamics(&q, &qd, &tau), qdd.clone()),
                (copy.bias_torque(&q, &qd), model.bias_torque(&q, &qd)),
            ];
            for (got, want) in pairs {
                let e = rel_err(got.as_slice(), want.as_slice(), 1e-9);
                assert!(e <= 1e-11, "seed {s}: {e:e}");
            }
            let e = rel_err(copy.mass_matrix(&q).as_slice(), model.mass_matrix(&q).as_slice(), 1e-9);
            assert!(e <= 1e-12, "M: {e:e}");
            let (a, b) = (copy.kinetic_energy(&q, &qd), model.kinetic_energy(&q, &qd));
            assert!(rel_err(&[a], &[b], 1e-9) <= 1e-12);
            let (a, b) = (copy.potential_energy(&q), model.potential_energy(&q));
            assert!(rel_err(&[a], &[b], 1.0) <= 1e-12, "V {a} vs {b}");
        }
    }
}

#[test]
fn with_parameters_of_other_parameters_gives_the_model_the_regressor_predicts() {
    for (s, model) in models(true).iter().enumerate() {
        let n = model.dof();
        let mut rng = Rng(70 + s as u64);
        // A perturbed π (not necessarily physical: the model stays linear in it).
        let pi: DVector<f64> = model.standard_parameters().map(|p| p * rng.range(0.5, 1.5) + rng.range(-0.01, 0.01));
        let other = model.with_parameters(&pi);
        assert!(rel_err(other.standard_parameters().as_slice(), pi.as_slice(), 1e-12) <= 1e-13);
        for _ in 0..20 {
            let (q, qd, qdd) = (rng.vector(n, 3.0), rng.vector(n, 2.0), rng.vector(n, 5.0));
            let y = model.regressor(&q, &qd, &qdd);
            let e = rel_err(other.inverse_dynamics(&q, &qd, &qdd).as_slice(), (&y * &pi).as_slice(), scale(&y, &pi));
            assert!(e <= 1e-12, "seed {s}: {e:e}");
        }
    }
}

#[test]
fn drive_terms_are_consistent_across_the_algorithms() {
    for (s, model) in models(true).iter().enumerate() {
        let n = model.dof();
        let drives = model.drives();
        let mut rng = Rng(90 + s as u64);
        for _ in 0..20 {
            let (q, qd, qdd) = (rng.vector(n, 3.0), rng.vector(n, 2.0), rng.vector(n, 5.0));
            let m = model.mass_matrix(&q);
            let friction = model.friction_torque(&qd);
            let tau = model.inverse_dynamics(&q, &qd, &qdd);
            // ID = M q̈ + (C q̇ + G) + τ_f, with C from the Christoffel symbols.
            let c = model.coriolis_matrix(&q, &qd);
            let rebuilt = &m * &qdd + &c * &qd + model.gravity_torque(&q) + &friction;
            assert!(rel_err(rebuilt.as_slice(), tau.as_slice(), 1e-9) <= 1e-11);
            let bias = model.bias_torque(&q, &qd);
            assert!(rel_err((&m * &qdd + &bias + &friction).as_slice(), tau.as_slice(), 1e-9) <= 1e-12);
            // FD inverts ID (ABA with the armature on the pivots, friction on the right side).
            let e = rel_err(model.forward_dynamics(&q, &qd, &tau).as_slice(), qdd.as_slice(), 1e-9);
            assert!(e <= 1e-10, "FD(ID) {e:e}");
            // The armature is M's diagonal on top of the rigid links: M − diag(I_a) is the rigid M.
            let rigid = Model::new(&{
                let mut t = random_tree(100 + s as u64, EDGES, true);
                t.joints.iter_mut().for_each(|j| j.drive = Drive::default());
                t
            })
            .unwrap();
            let mut m_rigid = model.mass_matrix(&q);
            for (k, d) in drives.iter().enumerate() {
                m_rigid[(k, k)] -= d.armature;
            }
            assert!(rel_err(m_rigid.as_slice(), rigid.mass_matrix(&q).as_slice(), 1e-9) <= 1e-13);
            // T = ½ q̇ᵀ M q̇ with the armature included.
            let t = 0.5 * qd.dot(&(&m * &qd));
            assert!(rel_err(&[model.kinetic_energy(&q, &qd)], &[t], 1e-9) <= 1e-12);
            // The friction is per joint, as written.
            for (k, d) in drives.iter().enumerate() {
                let want = d.viscous * qd[k] + d.coulomb * (qd[k] / d.velocity_scale).tanh() + d.offset;
                assert!(rel_err(&[friction[k]], &[want], 1e-12) <= 1e-15);
            }
        }
    }
}

#[test]
fn zero_drive_changes_nothing() {
    for model in models(false) {
        let n = model.dof();
        let mut rng = Rng(5);
        let (q, qd, qdd) = (rng.vector(n, 3.0), rng.vector(n, 2.0), rng.vector(n, 5.0));
        assert_eq!(model.inverse_dynamics(&q, &qd, &qdd), model.rigid_inverse_dynamics(&q, &qd, &qdd));
        assert_eq!(model.friction_torque(&qd), DVector::zeros(n));
        let pi = model.standard_parameters();
        assert!(pi.rows(10 * n, 4 * n).iter().all(|&p| p == 0.0));
    }
}

/// A pendulum about z: link of mass m with its centre of mass at (l, 0, 0) and inertia
/// diag(a, b, c) about it, gravity −g along y, drive (I_a, f_v, f_c, f_o, v_c).
fn pendulum(m: f64, l: f64, c: f64, g: f64, drive: Drive) -> Model {
    let base = Link { name: "base".into(), mass: 1.0, com: Vector3::zeros(), inertia: Matrix3::identity() };
    let arm = Link {
        name: "arm".into(),
        mass: m,
        com: Vector3::new(l, 0.0, 0.0),
        inertia: Matrix3::from_diagonal(&Vector3::new(0.01, 0.02, c)),
    };
    let joint = Joint {
        name: "hinge".into(),
        kind: Revolute,
        parent: 0,
        child: 1,
        rotation: Matrix3::identity(),
        translation: Vector3::new(0.0, 0.0, 0.5),
        axis: Vector3::z(),
        drive,
    };
    Model::new(&Tree {
        name: "pendulum".into(),
        links: vec![base, arm],
        joints: vec![joint],
        gravity: -g * Vector3::y(),
    })
    .unwrap()
}

#[test]
fn pendulum_with_armature_and_friction_matches_the_closed_form() {
    let (m, l, c, g) = (1.3, 0.4, 0.03, 9.81);
    let drive = Drive { armature: 0.12, viscous: 0.35, coulomb: 0.6, offset: 0.05, velocity_scale: 0.02 };
    let model = pendulum(m, l, c, g, drive);
    let inertia = c + m * l * l + drive.armature;
    for (q, qd, qdd) in [(0.3, 0.0, 1.0), (-1.2, 0.01, -2.0), (2.5, -3.0, 0.5), (0.0, 1e-4, 0.0)] {
        let (qv, qdv, qddv) =
            (DVector::from_element(1, q), DVector::from_element(1, qd), DVector::from_element(1, qdd));
        let gravity = m * g * l * f64::cos(q);
        let friction = drive.viscous * qd + drive.coulomb * (qd / drive.velocity_scale).tanh() + drive.offset;
        let tau = inertia * qdd + gravity + friction;
        let close = |got: f64, want: f64, what: &str| {
            assert!(rel_err(&[got], &[want], 1.0) <= 1e-13, "{what} at q={q}, qd={qd}: {got} vs {want}");
        };
        close(model.mass_matrix(&qv)[(0, 0)], inertia, "M");
        close(model.inverse_dynamics(&qv, &qdv, &qddv)[0], tau, "ID");
        close(model.forward_dynamics(&qv, &qdv, &DVector::from_element(1, tau))[0], qdd, "FD");
        close(model.friction_torque(&qdv)[0], friction, "friction");
        close(model.gravity_torque(&qv)[0], gravity, "G (no friction offset)");
        close(model.bias_torque(&qv, &qdv)[0], gravity, "bias (rigid: no friction)");
        close(model.kinetic_energy(&qv, &qdv), 0.5 * inertia * qd * qd, "T");
        // Standard parameters of the arm about the hinge's frame origin: m, m l along x, and
        // I_zz = c + m l², I_yy = 0.02 + m l².
        let names = model.parameter_names();
        assert_eq!(names.len(), 14);
        assert_eq!(
            (names[0].as_str(), names[9].as_str(), names[10].as_str()),
            ("hinge.m", "hinge.izz", "hinge.armature")
        );
        let pi = model.standard_parameters();
        let want = [m, m * l, 0.0, 0.0, 0.01, 0.0, 0.02 + m * l * l, 0.0, 0.0, c + m * l * l, 0.12, 0.35, 0.6, 0.05];
        assert!(rel_err(pi.as_slice(), &want, 1.0) <= 1e-15, "{pi} vs {want:?}");
        let y = model.regressor(&qv, &qdv, &qddv);
        close((&y * &pi)[0], tau, "Y pi");
    }
}
