//! Property tests on random VALID robots written as URDF text: random trees (random parents,
//! shuffled document order), random joint types (revolute, continuous, prismatic, fixed), random
//! origins and axes (coordinate axes of either sign and generic unnormalised ones), random masses
//! from 1 g to 10 kg and random inertias, including the semidefinite ones real files contain
//! (thin rods with a zero principal moment, point masses) and links without `<inertial>`.
//!
//! Properties, each against something independent of the code under test:
//! 1. the URDF front end accepts the file and reads back exactly what was written (inertias and
//!    origins compared with nalgebra's own Euler-angle rotation, not armgen's);
//! 2. generation succeeds, and the generated functions (`Function::run`, the program the back
//!    ends print) agree with the numeric reference (`armgen_runtime::reference`): M, C, G and
//!    inverse dynamics directly; forward dynamics through the residual M q̈ + C q̇ + G − τ,
//!    which does not depend on how well M is conditioned.
//!
//! proptest shrinks a failing robot to a small one; `PROPTEST_CASES` sets the number of robots.

use armgen::ir::schedule::Function;
use armgen_runtime::reference::Model as Reference;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use std::fmt::Write as _;

#[derive(Clone, Debug)]
enum Moments {
    /// A solid box with these edge lengths (m).
    Box([f64; 3]),
    /// A thin rod of this length along the inertial x axis: principal moments (0, I, I).
    Rod(f64),
    /// A point mass: zero inertia about the CoM.
    Point,
}

#[derive(Clone, Debug)]
struct LinkSpec {
    /// Picks the parent among the links before this one (0 = base).
    parent: f64,
    /// 0 revolute, 1 continuous, 2 prismatic, 3 fixed.
    kind: u8,
    xyz: [f64; 3],
    rpy: [f64; 3],
    /// 0..6: ±x, ±y, ±z; 6: `generic`.
    axis_kind: u8,
    generic: [f64; 3],
    /// `None` = no `<inertial>` (only kept on links that have children).
    inertial: Option<Inertial>,
}

#[derive(Clone, Debug)]
struct Inertial {
    mass: f64,
    com: [f64; 3],
    rpy: [f64; 3],
    moments: Moments,
}

fn arr3(lo: f64, hi: f64) -> impl Strategy<Value = [f64; 3]> {
    [lo..hi, lo..hi, lo..hi]
}

fn inertial() -> impl Strategy<Value = Inertial> {
    let moments = prop_oneof![
        6 => arr3(0.02, 0.5).prop_map(Moments::Box),
        1 => (0.05..0.8f64).prop_map(Moments::Rod),
        1 => Just(Moments::Point),
    ];
    // Masses log-uniform in [1 g, 10 kg].
    (-3.0..1.0f64, arr3(-0.2, 0.2), arr3(-3.1, 3.1), moments).prop_map(|(lg, com, rpy, moments)| Inertial {
        mass: 10f64.powf(lg),
        com,
        rpy,
        moments,
    })
}

fn link() -> impl Strategy<Value = LinkSpec> {
    (
        0.0..1.0f64,
        prop_oneof![3 => Just(0u8), 1 => Just(1u8), 2 => Just(2u8), 2 => Just(3u8)],
        arr3(-0.5, 0.5),
        arr3(-3.1, 3.1),
        0u8..7,
        arr3(-2.0, 2.0),
        prop::option::weighted(0.85, inertial()),
    )
        .prop_map(|(parent, kind, xyz, rpy, axis_kind, generic, inertial)| LinkSpec {
            parent,
            kind,
            xyz,
            rpy,
            axis_kind,
            generic,
            inertial,
        })
}

#[derive(Clone, Debug)]
struct Robot {
    links: Vec<LinkSpec>,
    parents: Vec<usize>,
    names: Vec<String>,
    order_seed: u64,
}

fn robot() -> impl Strategy<Value = Robot> {
    (prop::collection::vec(link(), 1..7), 0u8..3, any::<u64>()).prop_map(|(mut links, style, order_seed)| {
        let parents: Vec<usize> = links.iter().enumerate().map(|(i, l)| (l.parent * (i + 1) as f64) as usize).collect();
        // Validity: a leaf always has a full-rank inertial (a point mass or rod on a leaf can
        // make M singular); some joint moves; no axis is too short to normalise.
        for (i, l) in links.iter_mut().enumerate() {
            let leaf = !parents.contains(&(i + 1));
            if leaf && !matches!(l.inertial, Some(Inertial { moments: Moments::Box(_), .. })) {
                let mut fixed = l.inertial.clone().unwrap_or(Inertial {
                    mass: 0.3,
                    com: [0.05, -0.02, 0.1],
                    rpy: [0.0; 3],
                    moments: Moments::Box([0.1, 0.2, 0.3]),
                });
                fixed.moments = Moments::Box([0.1, 0.2, 0.3]);
                l.inertial = Some(fixed);
            }
            if l.axis_kind == 6 && Vector3::from(l.generic).norm() < 0.1 {
                l.generic = [0.3, -0.4, 1.2];
            }
        }
        if links.iter().all(|l| l.kind == 3) {
            links[0].kind = 0;
        }
        let names = (0..=links.len())
            .map(|i| match (style, i) {
                (_, 0) => "base".to_string(),
                (0, i) => format!("link{i}"),
                (1, i) => format!("arm-{i}.segment"),
                (_, i) => format!("L {i}_x"),
            })
            .collect();
        Robot { links, parents, names, order_seed }
    })
}

fn axis(l: &LinkSpec) -> [f64; 3] {
    match l.axis_kind {
        0 => [1.0, 0.0, 0.0],
        1 => [-1.0, 0.0, 0.0],
        2 => [0.0, 1.0, 0.0],
        3 => [0.0, -1.0, 0.0],
        4 => [0.0, 0.0, 1.0],
        5 => [0.0, 0.0, -1.0],
        _ => l.generic,
    }
}

/// Principal moments about the CoM (inertial-frame diagonal).
fn principal(i: &Inertial) -> [f64; 3] {
    let m = i.mass;
    match i.moments {
        Moments::Box([a, b, c]) => [m * (b * b + c * c) / 12.0, m * (a * a + c * c) / 12.0, m * (a * a + b * b) / 12.0],
        Moments::Rod(l) => [0.0, m * l * l / 12.0, m * l * l / 12.0],
        Moments::Point => [0.0; 3],
    }
}

/// R = Rz(yaw) Ry(pitch) Rx(roll), by nalgebra (independent of armgen's rpy_to_matrix).
fn rot(rpy: [f64; 3]) -> Matrix3<f64> {
    Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner()
}

/// The inertia tensor written to the file: the diagonal rotated by the inertial rpy, given in
/// the link frame as URDF requires; `(tensor in link axes, what the file says)`.
fn inertia_in_link(i: &Inertial) -> Matrix3<f64> {
    let r = rot(i.rpy);
    r * Matrix3::from_diagonal(&Vector3::from(principal(i))) * r.transpose()
}

fn v3(a: [f64; 3]) -> String {
    format!("{:?} {:?} {:?}", a[0], a[1], a[2])
}

fn render(r: &Robot) -> String {
    let mut links = Vec::new();
    for (i, name) in r.names.iter().enumerate() {
        let mut s = format!("  <link name=\"{name}\">\n");
        if let Some(inr) = i.checked_sub(1).and_then(|k| r.links[k].inertial.as_ref()) {
            // Written in the link frame (origin rpy 0) half of the time, rotated otherwise.
            let (rpy, t) = if inr.mass > 0.1 {
                (inr.rpy, Matrix3::from_diagonal(&Vector3::from(principal(inr))))
            } else {
                ([0.0; 3], inertia_in_link(inr))
            };
            let _ = write!(
                s,
                "    <inertial>\n      <origin xyz=\"{}\" rpy=\"{}\"/>\n      <mass value=\"{:?}\"/>\n      \
                 <inertia ixx=\"{:?}\" ixy=\"{:?}\" ixz=\"{:?}\" iyy=\"{:?}\" iyz=\"{:?}\" izz=\"{:?}\"/>\n    </inertial>\n",
                v3(inr.com),
                v3(rpy),
                inr.mass,
                t[(0, 0)],
                t[(0, 1)],
                t[(0, 2)],
                t[(1, 1)],
                t[(1, 2)],
                t[(2, 2)]
            );
        }
        s.push_str("  </link>\n");
        links.push(s);
    }
    let mut joints = Vec::new();
    for (k, l) in r.links.iter().enumerate() {
        let ty = ["revolute", "continuous", "prismatic", "fixed"][usize::from(l.kind)];
        let mut s = format!(
            "  <joint name=\"j{k} {}\" type=\"{ty}\">\n    <origin xyz=\"{}\" rpy=\"{}\"/>\n    \
             <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    <axis xyz=\"{}\"/>\n",
            r.names[k + 1],
            v3(l.xyz),
            v3(l.rpy),
            r.names[r.parents[k]],
            r.names[k + 1],
            v3(axis(l))
        );
        if l.kind == 0 || l.kind == 2 {
            s.push_str("    <limit lower=\"-1.5\" upper=\"1.5\" effort=\"20\" velocity=\"2\"/>\n");
        }
        s.push_str("  </joint>\n");
        joints.push(s);
    }
    // Shuffled document order: the front end and the model must not depend on it.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(r.order_seed);
    let mut items: Vec<String> = links.into_iter().chain(joints).collect();
    for i in (1..items.len()).rev() {
        items.swap(i, rng.random_range(0..=i));
    }
    format!("<?xml version=\"1.0\"?>\n<robot name=\"random robot\">\n{}</robot>\n", items.concat())
}

use armgen_runtime::compare::{abs_err, max_abs, nan_max};

/// `got` ≈ `want` to `tol` relative to the larger of `want`'s magnitude and `floor` (for
/// quantities that are near zero by structure, e.g. C of a single joint).
fn close(got: &[f64], want: &[f64], tol: f64, floor: f64) -> Result<(), String> {
    let scale = nan_max(nan_max(max_abs(want), floor), 1e-12);
    let err = abs_err(got, want);
    if err <= tol * scale {
        Ok(())
    } else {
        Err(format!("error {err:.3e} > {tol:.0e} × scale {scale:.3e}"))
    }
}

fn get<'a>(fs: &'a [Function], name: &str) -> &'a Function {
    fs.iter().find(|f| f.name == name).unwrap_or_else(|| panic!("no function {name}"))
}

fn check(r: &Robot) -> Result<(), TestCaseError> {
    let text = render(r);
    let path = std::path::Path::new("random.urdf");
    // Exact: a random angle within ANGLE_SNAP of a right angle (or a shrunk one near 0) would
    // otherwise be snapped, and the description would differ from the file by design.
    let exact = armgen::front::LoadOptions::default().exact(true);
    let desc = armgen::front::urdf::parse_with(path, &text, &exact)
        .map_err(|e| TestCaseError::fail(format!("valid robot rejected: {e}\n{text}")))?;

    // 1. The description is what the file says.
    prop_assert_eq!(desc.links.len(), r.names.len());
    prop_assert_eq!(desc.joints.len(), r.links.len());
    for (k, l) in r.links.iter().enumerate() {
        let name = &r.names[k + 1];
        let dl = desc.links.iter().find(|x| &x.name == name).expect("link by name");
        match &l.inertial {
            Some(inr) => {
                prop_assert_eq!(dl.mass, inr.mass);
                prop_assert_eq!(dl.com, Vector3::from(inr.com));
                let want = inertia_in_link(inr);
                prop_assert!(
                    (dl.inertia - want).abs().max() <= 1e-12 * want.abs().max().max(1e-12),
                    "inertia of {name}"
                );
            }
            None => prop_assert_eq!(dl.mass, 0.0),
        }
        let dj = desc.joints.iter().find(|x| x.name == format!("j{k} {name}")).expect("joint by name");
        prop_assert_eq!(&desc.links[dj.child].name, name);
        prop_assert_eq!(&desc.links[dj.parent].name, &r.names[r.parents[k]]);
        prop_assert_eq!(dj.translation, Vector3::from(l.xyz));
        prop_assert!((dj.rotation - rot(l.rpy)).abs().max() <= 1e-14, "origin rotation of {name}");
        if l.kind != 3 {
            let a = Vector3::from(axis(l)).normalize();
            prop_assert!((dj.axis - a).norm() <= 1e-15, "axis of {name}");
        }
    }

    // 2. Generation succeeds and agrees with the reference.
    let mut gen = armgen::Config::from_description(desc.clone());
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    let out = gen.generate().map_err(|e| TestCaseError::fail(format!("generation failed: {e}\n{text}")))?;
    let reference = Reference::new(&desc.to_reference()).map_err(|e| TestCaseError::fail(e.to_string()))?;
    prop_assert_eq!(reference.joint_names(), out.robot.model.joint_names());
    let n = out.robot.model.dof();
    let fs = &out.unit.functions;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(r.order_seed ^ 0x5eed);
    let row_major = |m: &DMatrix<f64>| m.transpose().as_slice().to_vec();
    for _ in 0..4 {
        let mut v = || (0..n).map(|_| rng.random_range(-2.0..2.0)).collect::<Vec<f64>>();
        let (q, qd, qdd) = (v(), v(), v());
        let (vq, vqd, vqdd) =
            (DVector::from_vec(q.clone()), DVector::from_vec(qd.clone()), DVector::from_vec(qdd.clone()));
        let m = &get(fs, "mass_matrix").run(&[&q])[0];
        let c = &get(fs, "coriolis_matrix").run(&[&q, &qd])[0];
        let g = &get(fs, "gravity").run(&[&q])[0];
        let tau = &get(fs, "inverse_dynamics").run(&[&q, &qd, &qdd])[0];
        let fail = |what: &str, e: String| TestCaseError::fail(format!("{what}: {e}\n{text}"));
        let rm = reference.mass_matrix(&vq);
        // Torque scale of this robot at |q̇|, |q̈| ≤ 2: ‖M‖ · 4 (floor for near-zero quantities).
        let floor = 4.0 * rm.abs().max();
        close(m, &row_major(&rm), 1e-10, 0.0).map_err(|e| fail("M", e))?;
        close(c, &row_major(&reference.coriolis_matrix(&vq, &vqd)), 1e-10, floor).map_err(|e| fail("C", e))?;
        close(g, reference.gravity_torque(&vq).as_slice(), 1e-10, floor).map_err(|e| fail("G", e))?;
        let rtau = reference.inverse_dynamics(&vq, &vqd, &vqdd);
        close(tau, rtau.as_slice(), 1e-10, floor).map_err(|e| fail("ID", e))?;
        // FD: the reference's M, C, G must map the generated q̈ back to τ.
        let fd = &get(fs, "forward_dynamics").run(&[&q, &qd, rtau.as_slice()])[0];
        let bias = reference.inverse_dynamics(&vq, &vqd, &DVector::zeros(n));
        let back = &rm * DVector::from_vec(fd.clone()) + bias;
        close(back.as_slice(), rtau.as_slice(), 1e-8, floor).map_err(|e| fail("FD residual", e))?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(48),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_valid_urdf_robots_parse_generate_and_match_the_reference(r in robot()) {
        check(&r)?;
    }
}

/// The generator itself: every robot it makes is a tree with a moving joint (so that the
/// property above is not vacuous), and the shapes it covers all occur.
#[test]
fn generator_covers_branches_fixed_joints_and_degenerate_inertias() {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let (mut branched, mut fixed, mut rods, mut points, mut no_inertial) = (0, 0, 0, 0, 0);
    for _ in 0..200 {
        let r = robot().new_tree(&mut runner).expect("tree").current();
        assert!(r.links.iter().any(|l| l.kind != 3));
        assert!(r.parents.iter().enumerate().all(|(k, &p)| p <= k));
        branched += usize::from((1..=r.links.len()).any(|i| r.parents.iter().filter(|&&p| p == i).count() > 1));
        fixed += usize::from(r.links.iter().any(|l| l.kind == 3));
        for l in &r.links {
            match &l.inertial {
                Some(Inertial { moments: Moments::Rod(_), .. }) => rods += 1,
                Some(Inertial { moments: Moments::Point, .. }) => points += 1,
                None => no_inertial += 1,
                _ => {}
            }
        }
    }
    assert!(
        branched > 10 && fixed > 10 && rods > 5 && points > 5 && no_inertial > 5,
        "{branched} {fixed} {rods} {points} {no_inertial}"
    );
}
