//! Random but physically valid robots, for property tests and the scaling study.

use armgen::desc::{rpy_to_matrix, Description, Drive, JointDesc, JointKind, Limits, LinkDesc};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Options of [`random_robot`].
#[derive(Clone, Copy, Debug)]
pub struct RandomRobot {
    /// Number of actuated joints.
    pub dof: usize,
    /// Probability that a new joint starts a branch at a random earlier link instead of
    /// continuing the chain (0 = serial chain).
    pub branching: f64,
    /// Probability that a joint is prismatic.
    pub prismatic: f64,
    /// Probability of inserting a fixed joint (with a massive link) before a moving joint.
    pub fixed: f64,
    /// Use generic (non-aligned) joint axes and rotated joint origins.
    pub generic_axes: bool,
}

impl Default for RandomRobot {
    fn default() -> Self {
        RandomRobot { dof: 6, branching: 0.0, prismatic: 0.0, fixed: 0.0, generic_axes: true }
    }
}

fn random_inertia(rng: &mut ChaCha8Rng) -> (f64, Matrix3<f64>) {
    let mass = rng.random_range(0.2..3.0);
    // Principal moments satisfying the triangle inequality: from a random box.
    let (a, b, c): (f64, f64, f64) =
        (rng.random_range(0.05..0.4), rng.random_range(0.05..0.4), rng.random_range(0.05..0.4));
    let d = Vector3::new(mass * (b * b + c * c) / 12.0, mass * (a * a + c * c) / 12.0, mass * (a * a + b * b) / 12.0);
    let r = rpy_to_matrix([rng.random_range(-3.0..3.0), rng.random_range(-1.5..1.5), rng.random_range(-3.0..3.0)]);
    (mass, r * Matrix3::from_diagonal(&d) * r.transpose())
}

/// A random kinematic tree with the given options, reproducible from `seed`.
pub fn random_robot(seed: u64, opt: RandomRobot) -> Description {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut links = vec![LinkDesc { name: "base".into(), mass: 0.0, com: Vector3::zeros(), inertia: Matrix3::zeros() }];
    let mut joints = Vec::new();
    let mut last = 0usize;
    let mut k = 0;
    while joints.iter().filter(|j: &&JointDesc| j.kind.is_actuated()).count() < opt.dof {
        let parent =
            if links.len() > 1 && rng.random_bool(opt.branching) { rng.random_range(0..links.len()) } else { last };
        let fixed = rng.random_bool(opt.fixed);
        let kind = if fixed {
            JointKind::Fixed
        } else if rng.random_bool(opt.prismatic) {
            JointKind::Prismatic
        } else {
            JointKind::Revolute
        };
        let (rotation, axis) = if opt.generic_axes {
            let rpy = [rng.random_range(-3.0..3.0), rng.random_range(-1.5..1.5), rng.random_range(-3.0..3.0)];
            let ax =
                Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            (rpy_to_matrix(rpy), ax.normalize())
        } else {
            let choices = [Vector3::x(), Vector3::y(), Vector3::z()];
            (Matrix3::identity(), choices[rng.random_range(0..3)])
        };
        let (mass, inertia) = random_inertia(&mut rng);
        let child = links.len();
        links.push(LinkDesc {
            name: format!("link{k}"),
            mass,
            com: Vector3::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2)),
            inertia,
        });
        joints.push(JointDesc {
            name: format!("joint{k}"),
            kind,
            parent,
            child,
            rotation,
            translation: Vector3::new(
                rng.random_range(-0.4..0.4),
                rng.random_range(-0.4..0.4),
                rng.random_range(-0.4..0.4),
            ),
            axis,
            limits: Limits { effort: Some(50.0), ..Limits::default() },
            drive: Drive::default(),
        });
        last = child;
        k += 1;
    }
    Description {
        name: format!("random{seed}"),
        source: format!("<random robot {seed}>").into(),
        links,
        joints,
        gravity: Vector3::new(0.0, 0.0, -9.81),
        warnings: Vec::new(),
        snapped: Default::default(),
        drive_source: None,
        inertia_policy: Default::default(),
        included: Vec::new(),
    }
}
