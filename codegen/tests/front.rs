//! Front-end behaviour on real-world URDF habits (`tests/fixtures/ok/`): rounded right angles
//! snapped and reported, or taken as written with `exact`; malformed visual, collision and
//! material elements ignored; impossible inertias of links fixed to the world ignored; inertias a
//! rounding error outside the physical range accepted; the DOF and input-size limits.

// The rounded right angles below (1.5708, 1.57079) are the point: they are what real files write.
#![allow(clippy::approx_constant)]

use armgen::desc::{balance_moments, triangle_violation, InertiaPolicy, INERTIA_TOLERANCE};
use armgen::front::{self, LoadOptions};
use armgen_runtime::compare::{max_abs_of, max_of, nan_max};
use armgen_runtime::reference::Model as Reference;
use nalgebra::{DMatrix, DVector, Rotation3, Vector3};
use std::path::{Path, PathBuf};

fn ok(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ok").join(name)
}

fn bad(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bad").join(name)
}

/// The valid 2-DOF arm every fixture is derived from, written to `dir`.
fn base_arm(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(bad("negative_mass.urdf")).expect("fixture").replace("-0.5", "0.5");
    let p = dir.join("two.urdf");
    std::fs::write(&p, text).expect("write");
    p
}

fn states(n: usize) -> Vec<DVector<f64>> {
    [0.0, 0.4, -1.3, 2.2].iter().map(|&s| DVector::from_fn(n, |i, _| s * (1.0 + 0.61 * i as f64))).collect()
}

/// The largest relative difference of the mass matrices, Coriolis matrices and gravity torques of
/// two references over a few states, each quantity relative to its own largest entry in `a`
/// (NaN propagates, and fails every comparison the callers make).
fn rel_diff(a: &Reference, b: &Reference) -> f64 {
    let n = a.joint_names().len();
    assert_eq!(b.joint_names().len(), n);
    let max = |m: &DMatrix<f64>| max_abs_of(m.iter());
    let mut diff = [0.0f64; 3];
    let mut scale = [0.0f64; 3];
    for q in states(n) {
        let qd = DVector::from_fn(n, |i, _| 0.8 - 0.5 * i as f64);
        let column = |v: DVector<f64>| DMatrix::from_column_slice(n, 1, v.as_slice());
        let pairs: [(DMatrix<f64>, DMatrix<f64>); 3] = [
            (a.mass_matrix(&q), b.mass_matrix(&q)),
            (a.coriolis_matrix(&q, &qd), b.coriolis_matrix(&q, &qd)),
            (column(a.gravity_torque(&q)), column(b.gravity_torque(&q))),
        ];
        for (k, (x, y)) in pairs.iter().enumerate() {
            diff[k] = nan_max(diff[k], max(&(x - y)));
            scale[k] = nan_max(scale[k], max(x));
        }
    }
    max_of((0..3).map(|k| {
        assert!(scale[k] > 0.0 && scale[k].is_finite(), "quantity {k} is zero or not finite at every state");
        diff[k] / scale[k]
    }))
}

fn reference(desc: &armgen::desc::Description) -> Reference {
    Reference::new(&desc.to_reference()).expect("reference")
}

// ---- rounded right angles ----

#[test]
fn rounded_right_angles_are_snapped_recorded_and_warned() {
    let path = ok("rounded_right_angles.urdf");
    let desc = front::load(&path).expect("loads");
    let s = &desc.snapped;
    // rpy="1.5708 0.4 -1.57079" (two angles) and axis xyz="1e-7 1 0" (one component).
    assert_eq!((s.angles, s.axis_components), (2, 1), "{s:?}");
    let largest = std::f64::consts::FRAC_PI_2 - 1.57079;
    assert!((s.largest - largest).abs() < 1e-12, "largest change {} rad, expected {largest}", s.largest);
    assert_eq!(s.elements, ["joint \"j2\""]);
    let w = desc.warnings.iter().find(|w| w.contains("snapped to it")).expect("a snapping warning");
    assert!(w.contains("2 angles and 1 axis component") && !w.contains("  "), "{w}");
    assert!(w.contains("6.33e-6 rad") && w.contains("joint \"j2\"") && w.contains("--exact"), "{w}");
}

#[test]
fn exact_loading_takes_the_file_as_written() {
    let path = ok("rounded_right_angles.urdf");
    let snapped = front::load(&path).expect("loads");
    let exact = front::load_with(&path, &LoadOptions::default().exact(true)).expect("loads exactly");
    assert!(exact.snapped.is_empty(), "{:?}", exact.snapped);
    assert!(!exact.warnings.iter().any(|w| w.contains("snapped to it")), "{:?}", exact.warnings);

    // An independent computation on the raw numbers: nalgebra's Euler angles (URDF's
    // R = Rz(yaw) Ry(pitch) Rx(roll)) and the axis normalised as written.
    let mut tree = exact.to_reference();
    let j2 = tree.joints.iter_mut().find(|j| j.name == "j2").expect("j2");
    j2.rotation = *Rotation3::from_euler_angles(1.5708, 0.4, -1.57079).matrix();
    j2.axis = Vector3::new(1e-7, 1.0, 0.0).normalize();
    let independent = Reference::new(&tree).expect("reference");
    let exact_vs_raw = rel_diff(&reference(&exact), &independent);
    assert!(exact_vs_raw < 1e-13, "exact load differs from the raw numbers by {exact_vs_raw:e} (relative)");

    // Snapping moves the model by about the snapped amount (6e-6 rad), relative.
    let snapped_vs_raw = rel_diff(&reference(&snapped), &independent);
    eprintln!("exact vs raw numbers: {exact_vs_raw:.2e}; snapped vs raw numbers: {snapped_vs_raw:.2e} (relative)");
    assert!(
        (1e-6..3e-5).contains(&snapped_vs_raw),
        "snapped and as-written models differ by {snapped_vs_raw:e} (relative); expected about 1e-6 to 1e-5"
    );
}

#[test]
fn as_written_is_loaded_only_when_something_was_snapped() {
    let (desc, as_written) =
        front::load_with_as_written(&ok("rounded_right_angles.urdf"), &LoadOptions::default()).expect("loads");
    let as_written = as_written.expect("the as-written description");
    assert!(!desc.snapped.is_empty() && as_written.snapped.is_empty());
    let tree = front::as_written_reference(&ok("rounded_right_angles.urdf"), &LoadOptions::default()).expect("tree");
    let d = rel_diff(&reference(&as_written), &Reference::new(&tree).expect("reference"));
    assert!(d == 0.0, "two as-written loads differ by {d:e}");

    let dir = tempfile::tempdir().expect("tempdir");
    let (desc, as_written) =
        front::load_with_as_written(&base_arm(dir.path()), &LoadOptions::default()).expect("loads");
    assert!(desc.snapped.is_empty() && as_written.is_none());
}

#[test]
fn dh_angles_are_snapped_and_recorded() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(bad("dh_limits.toml"))
        .expect("fixture")
        .replace("upper = -3.0", "upper = 3.0")
        .replace("alpha = 1.5707963267948966", "alpha = 1.5708");
    let p = dir.path().join("two.toml");
    std::fs::write(&p, text).expect("write");
    let desc = front::load(&p).expect("loads");
    assert_eq!((desc.snapped.angles, desc.snapped.elements.as_slice()), (1, &["joint \"j2\"".to_string()][..]));
    let exact = front::load_with(&p, &LoadOptions::default().exact(true)).expect("loads");
    assert!(exact.snapped.is_empty());
    let d = rel_diff(&reference(&desc), &reference(&exact));
    // 1.5708 is 3.7e-6 rad off π/2.
    eprintln!("DH alpha = 1.5708: snapped vs exact {d:.2e} (relative)");
    assert!((1e-6..3e-5).contains(&d), "snapped and exact DH models differ by {d:e}");
}

#[test]
fn bundled_robots_snap_at_most_a_nanoradian() {
    // The bundled files write π/2 to 9 or more digits (ur5.urdf: 1.570796325, 1.8e-9 rad off):
    // their generated code is the files as written to that precision.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf");
    for name in ["sagittarius.toml", "sagittarius.urdf", "panda.urdf", "ur5.urdf", "quadruped_a1.urdf"] {
        let desc = front::load(&root.join(name)).expect("bundled robot");
        assert!(desc.snapped.largest < 2e-9, "{name}: {:?}", desc.snapped);
        assert_eq!(desc.snapped.is_empty(), !desc.warnings.iter().any(|w| w.contains("snapped to it")), "{name}");
    }
}

// ---- ignored elements ----

#[test]
fn malformed_visual_collision_and_material_are_ignored() {
    let dir = tempfile::tempdir().expect("tempdir");
    let plain = front::load(&base_arm(dir.path())).expect("base arm");
    let decorated = front::load(&ok("ignored_elements.urdf")).expect("malformed ignored elements must not matter");
    let d = rel_diff(&reference(&plain), &reference(&decorated));
    assert!(d == 0.0, "ignored elements changed the dynamics by {d:e}");
}

// ---- inertias ----

#[test]
fn inertia_of_links_fixed_to_the_world_is_not_checked() {
    let desc = front::load(&ok("fixed_root_inertia.urdf")).expect("a fixed root's inertia never matters");
    for link in ["base", "mount"] {
        assert!(
            desc.warnings.iter().any(|w| w.contains(&format!("link \"{link}\"")) && w.contains("fixed to the world")),
            "no warning about link {link}: {:?}",
            desc.warnings
        );
    }
    // The weld and the root's inertia change nothing.
    let dir = tempfile::tempdir().expect("tempdir");
    let plain = front::load(&base_arm(dir.path())).expect("base arm");
    let d = rel_diff(&reference(&plain), &reference(&desc));
    assert!(d == 0.0, "the fixed links changed the dynamics by {d:e}");
}

#[test]
fn inertia_within_rounding_of_the_physical_range_is_accepted() {
    let urdf = front::load(&ok("inertia_rounding.urdf")).expect("URDF rod within tolerance");
    let dh = front::load(&ok("dh_inertia_rounding.toml")).expect("DH disc within tolerance");
    for d in [&urdf, &dh] {
        assert!(d.warnings.is_empty(), "{:?}", d.warnings);
    }
}

#[test]
fn inertia_beyond_the_tolerance_is_rejected() {
    // The same rod with the triangle inequality off by 1e-6 relative (1000 × the tolerance).
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(ok("inertia_rounding.urdf"))
        .expect("fixture")
        .replace("izz=\"0.004000000000004\"", "izz=\"0.004000004\"");
    let p = dir.path().join("rod.urdf");
    std::fs::write(&p, text).expect("write");
    let strict = LoadOptions::default().inertia(InertiaPolicy::Strict);
    let e = front::load_with(&p, &strict).expect_err("outside the tolerance").to_string();
    assert!(e.contains("link \"l2\"") && e.contains("triangle inequality"), "{e}");
    // A moving link with the fixed root's impossible tensor is still rejected.
    let text = std::fs::read_to_string(bad("negative_mass.urdf")).expect("fixture").replace(
        "<mass value=\"-0.5\"/>\n      <inertia ixx=\"0.002\" ixy=\"0\" ixz=\"0\" iyy=\"0.004\" iyz=\"0\" izz=\"0.004\"/>",
        "<mass value=\"0.5\"/>\n      <inertia ixx=\"3e-6\" ixy=\"0\" ixz=\"0\" iyy=\"-2.2e-22\" iyz=\"0\" izz=\"0\"/>",
    );
    assert!(text.contains("3e-6"), "fixture changed");
    std::fs::write(&p, text).expect("write");
    let e = front::load(&p).expect_err("a moving link's inertia is checked").to_string();
    assert!(e.contains("link \"l2\"") && e.contains("triangle inequality"), "{e}");
}

/// The 2-DOF arm (largest principal moment 0.01 kg m², the base's) with link l2's inertial
/// replaced: `inertia` is the `<inertia .../>` attributes, `rpy` the inertial origin's.
fn arm_with_l2_inertia(dir: &Path, inertia: &str, rpy: &str) -> PathBuf {
    let text = std::fs::read_to_string(bad("negative_mass.urdf")).expect("fixture").replace(
        "<origin xyz=\"0.1 0 0\"/>\n      <mass value=\"-0.5\"/>\n      <inertia ixx=\"0.002\" ixy=\"0\" ixz=\"0\" iyy=\"0.004\" iyz=\"0\" izz=\"0.004\"/>",
        &format!("<origin xyz=\"0.1 0 0\" rpy=\"{rpy}\"/>\n      <mass value=\"0.5\"/>\n      <inertia {inertia}/>"),
    );
    assert!(text.contains(inertia), "fixture changed");
    let p = dir.join("arm.urdf");
    std::fs::write(&p, text).expect("write");
    p
}

fn l2(desc: &armgen::desc::Description) -> &armgen::desc::LinkDesc {
    desc.links.iter().find(|l| l.name == "l2").expect("link l2")
}

fn sorted_moments(i: &nalgebra::Matrix3<f64>) -> [f64; 3] {
    let mut m: Vec<f64> = i.symmetric_eigenvalues().iter().copied().collect();
    m.sort_by(f64::total_cmp);
    [m[0], m[1], m[2]]
}

fn load_policy(p: &Path, policy: InertiaPolicy) -> armgen::Result<armgen::desc::Description> {
    front::load_with(p, &LoadOptions::default().inertia(policy))
}

#[test]
fn tiny_triangle_violation_is_balanced_by_default_with_a_warning() {
    // Violation 4e-9 kg m²: 4e-7 of the robot's largest principal moment (0.01), below 1e-6.
    let dir = tempfile::tempdir().expect("tempdir");
    let p = arm_with_l2_inertia(
        dir.path(),
        "ixx=\"1e-12\" ixy=\"0\" ixz=\"0\" iyy=\"0.004\" iyz=\"0\" izz=\"0.004000004\"",
        "0 0 0",
    );
    let desc = front::load(&p).expect("a negligible violation loads by default");
    let w: Vec<_> = desc.warnings.iter().filter(|w| w.contains("link \"l2\"")).collect();
    assert_eq!(w.len(), 1, "{:?}", desc.warnings);
    assert!(
        w[0].contains("triangle inequality") && w[0].contains("balanced to") && w[0].contains("4.000004e-3"),
        "{}",
        w[0]
    );
    let m = sorted_moments(&l2(&desc).inertia);
    assert!(m[0] + m[1] >= m[2] * (1.0 - 1e-12), "{m:?}");
    // Strict refuses the same file; so does the default once the rest of the robot is as light.
    let e = load_policy(&p, InertiaPolicy::Strict).expect_err("strict").to_string();
    assert!(e.contains("link \"l2\"") && e.contains("triangle inequality"), "{e}");
    let heavier = arm_with_l2_inertia(
        dir.path(),
        "ixx=\"1e-12\" ixy=\"0\" ixz=\"0\" iyy=\"0.004\" iyz=\"0\" izz=\"0.004001\"",
        "0 0 0",
    );
    let e = front::load(&heavier).expect_err("1e-4 of the largest moment is refused by default").to_string();
    assert!(e.contains("triangle inequality"), "{e}");
}

#[test]
fn round_off_below_zero_is_raised_by_default_and_a_real_negative_moment_is_refused() {
    // iCub's head writes a zero tensor as principal moments (2.4e-35, -2.4e-35, 0): negligible
    // against the robot's largest moment (0.01 kg m² here), raised to zero and balanced.
    let dir = tempfile::tempdir().expect("tempdir");
    let p = arm_with_l2_inertia(
        dir.path(),
        "ixx=\"2e-20\" ixy=\"0\" ixz=\"0\" iyy=\"-2e-20\" iyz=\"0\" izz=\"0\"",
        "0 0 0",
    );
    let desc = front::load(&p).expect("round-off below zero loads by default");
    assert!(
        desc.warnings.iter().any(|w| w.contains("link \"l2\"") && w.contains("raised to zero")),
        "{:?}",
        desc.warnings
    );
    let m = sorted_moments(&l2(&desc).inertia);
    assert!(m[0] >= 0.0 && m[0] + m[1] >= m[2] * (1.0 - 1e-12), "{m:?}");
    let e = load_policy(&p, InertiaPolicy::Strict).expect_err("strict refuses").to_string();
    assert!(e.contains("not positive semidefinite"), "{e}");
    // A negative moment of 1e-3 kg m² is a mistake whatever the policy.
    let p = arm_with_l2_inertia(
        dir.path(),
        "ixx=\"0.002\" ixy=\"0\" ixz=\"0\" iyy=\"-0.001\" iyz=\"0\" izz=\"0.002\"",
        "0 0 0",
    );
    for policy in [InertiaPolicy::Auto, InertiaPolicy::Balance, InertiaPolicy::Accept] {
        let e = load_policy(&p, policy).expect_err("a negative moment").to_string();
        assert!(e.contains("link \"l2\"") && e.contains("not positive semidefinite"), "{policy:?}: {e}");
    }
}

#[test]
fn massless_link_with_inertia_follows_the_policy_and_fixed_joint_limits_are_ignored() {
    let dir = tempfile::tempdir().expect("tempdir");
    let massless = |inertia: &str| {
        let p = arm_with_l2_inertia(dir.path(), inertia, "0 0 0");
        // (a massive tip welded to l2, so that j2 still moves mass)
        let text =
            std::fs::read_to_string(&p).unwrap().replacen("<mass value=\"0.5\"/>", "<mass value=\"0\"/>", 1).replacen(
                "</robot>",
                "  <link name=\"tip\"><inertial><origin xyz=\"0.1 0 0\"/><mass value=\"0.2\"/>\
             <inertia ixx=\"1e-4\" ixy=\"0\" ixz=\"0\" iyy=\"1e-4\" iyz=\"0\" izz=\"1e-4\"/></inertial></link>\n  \
             <joint name=\"tip_weld\" type=\"fixed\"><parent link=\"l2\"/><child link=\"tip\"/></joint>\n</robot>",
                1,
            );
        std::fs::write(&p, text).unwrap();
        p
    };
    // Negligible (1e-9 against 0.01 kg m²): dropped by default, with a warning.
    let p = massless("ixx=\"1e-9\" ixy=\"0\" ixz=\"0\" iyy=\"1e-9\" iyz=\"0\" izz=\"1e-9\"");
    let desc = front::load(&p).expect("a negligible tensor on a massless link loads by default");
    assert!(l2(&desc).inertia.iter().all(|&x| x == 0.0), "{}", l2(&desc).inertia);
    assert!(desc.warnings.iter().any(|w| w.contains("link \"l2\"") && w.contains("dropped")), "{:?}", desc.warnings);
    // Larger (1e-3): an error naming the options; accept takes it as written, balance drops it.
    let p = massless("ixx=\"0.001\" ixy=\"0\" ixz=\"0\" iyy=\"0.001\" iyz=\"0\" izz=\"0.001\"");
    let e = front::load(&p).expect_err("a real tensor on a massless link").to_string();
    assert!(e.contains("zero mass") && e.contains("--inertia accept"), "{e}");
    let accepted = load_policy(&p, InertiaPolicy::Accept).expect("accept");
    assert_eq!(l2(&accepted).inertia[(0, 0)], 0.001);
    let balanced = load_policy(&p, InertiaPolicy::Balance).expect("balance");
    assert!(l2(&balanced).inertia.iter().all(|&x| x == 0.0));
    assert!(load_policy(&p, InertiaPolicy::Strict).is_err());
    // A fixed joint's <limit> describes no motion (iris_simple.urdf: lower="-1e16").
    let text = std::fs::read_to_string(ok("fixed_root_inertia.urdf")).unwrap();
    assert!(text.contains("</robot>"));
    let text = text.replacen(
        "</robot>",
        "  <link name=\"extra\"/>\n  <joint name=\"extra_weld\" type=\"fixed\"><parent link=\"l2\"/><child link=\"extra\"/>\
         <limit lower=\"-1e16\" upper=\"1e16\" effort=\"0\" velocity=\"0\"/></joint>\n</robot>",
        1,
    );
    let p = dir.path().join("weld.urdf");
    std::fs::write(&p, text).unwrap();
    front::load(&p).expect("a fixed joint's limits are not checked");
}

#[test]
fn large_triangle_violation_is_an_error_naming_both_options() {
    let e = front::load(&bad("inertia_triangle.urdf")).expect_err("0.02 > 0.004 + 0.004").to_string();
    assert!(e.contains("link \"l2\"") && e.contains("violates the triangle inequality"), "{e}");
    let fix = e.split("fix:").nth(1).unwrap_or_else(|| panic!("no fix line: {e}"));
    assert!(fix.contains("--inertia balance") && fix.contains("--inertia accept"), "{e}");
}

#[test]
fn balance_raises_the_two_smaller_moments_by_the_least_and_rotates_back() {
    // Principal moments (0.02, 0.004, 0.003) about axes rotated by rpy: balanced, the two smaller
    // become 0.004 + 0.0065 and 0.003 + 0.0065 (sum 0.02), the largest and the axes unchanged.
    let dir = tempfile::tempdir().expect("tempdir");
    let rpy = [0.3, -0.7, 1.1];
    let p = arm_with_l2_inertia(
        dir.path(),
        "ixx=\"0.02\" ixy=\"0\" ixz=\"0\" iyy=\"0.004\" iyz=\"0\" izz=\"0.003\"",
        &format!("{} {} {}", rpy[0], rpy[1], rpy[2]),
    );
    let desc = load_policy(&p, InertiaPolicy::Balance).expect("balance loads it");
    let r = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner();
    let want = r * nalgebra::Matrix3::from_diagonal(&Vector3::new(0.02, 0.0105, 0.0095)) * r.transpose();
    let got = l2(&desc).inertia;
    assert!((got - want).abs().max() < 1e-15, "balanced inertia\n{got}\nwanted\n{want}");
    let m = sorted_moments(&got);
    assert!((m[0] + m[1] - m[2]).abs() < 1e-15 && triangle_violation(m) <= INERTIA_TOLERANCE * m[2], "{m:?}");
    let w = desc.warnings.iter().find(|w| w.contains("link \"l2\"")).expect("a warning about l2");
    assert!(
        w.contains("--inertia balance")
            && w.contains("2.000000e-2, 4.000000e-3, 3.000000e-3")
            && w.contains("1.050000e-2"),
        "{w}"
    );
    // The same rule in closed form, whatever the order, and nothing changes when it holds.
    let b = balance_moments([0.004, 0.02, 0.003]);
    assert!(b.iter().zip([0.0105, 0.02, 0.0095]).all(|(x, y)| (x - y).abs() < 1e-17), "{b:?}");
    let valid = [0.01, 0.02, 0.015];
    assert_eq!(balance_moments(valid), valid);
    // The least total raise: any raise-only fix adds at least c − a − b; this one adds exactly that.
    let (old, new) = ([1e-6, 0.0, 3e-6], balance_moments([1e-6, 0.0, 3e-6]));
    let raised: f64 = old.iter().zip(new).map(|(o, n)| n - o).sum();
    assert!(new.iter().zip(old).all(|(n, o)| *n >= o), "{new:?}");
    assert!(
        (raised - (3e-6 - 1e-6)).abs() < 1e-20
            && new[2] == 3e-6
            && (new[0] - 2e-6).abs() < 1e-20
            && (new[1] - 1e-6).abs() < 1e-20,
        "{new:?}"
    );
    assert!(front::load(&p).is_err(), "by default the large violation is refused");
}

#[test]
fn accept_takes_the_inertia_as_written_with_a_warning() {
    let p = bad("inertia_triangle.urdf");
    let desc = load_policy(&p, InertiaPolicy::Accept).expect("accept loads it");
    let w = desc.warnings.iter().find(|w| w.contains("link \"l2\"")).expect("a warning about l2");
    assert!(w.contains("taken as written") && w.contains("--inertia accept"), "{w}");
    let i = l2(&desc).inertia;
    assert_eq!(i, nalgebra::Matrix3::from_diagonal(&Vector3::new(0.02, 0.004, 0.004)));
    // Generation takes it through too (the description remembers the rule).
    let mut config = armgen::Config::new(&p);
    config.inertia(InertiaPolicy::Accept);
    config.load().expect("Config::inertia(Accept) loads it");
    config.inertia(InertiaPolicy::Strict);
    assert!(config.load().is_err());
}

#[test]
fn an_inertia_that_is_not_positive_semidefinite_fails_under_every_policy() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = arm_with_l2_inertia(
        dir.path(),
        "ixx=\"0.004\" ixy=\"0\" ixz=\"0\" iyy=\"0.004\" iyz=\"0\" izz=\"-0.001\"",
        "0 0 0",
    );
    for policy in [InertiaPolicy::Auto, InertiaPolicy::Strict, InertiaPolicy::Balance, InertiaPolicy::Accept] {
        let e = load_policy(&p, policy).expect_err("not PSD").to_string();
        assert!(e.contains("link \"l2\"") && e.contains("not positive semidefinite"), "{policy:?}: {e}");
    }
}

#[test]
fn principal_moments_tolerance_is_relative_to_the_largest() {
    // A tiny body (moments 1e-12) is judged on its own scale, not an absolute one.
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(bad("negative_mass.urdf")).expect("fixture").replace(
        "<mass value=\"-0.5\"/>\n      <inertia ixx=\"0.002\" ixy=\"0\" ixz=\"0\" iyy=\"0.004\" iyz=\"0\" izz=\"0.004\"/>",
        "<mass value=\"0.5\"/>\n      <inertia ixx=\"1e-12\" ixy=\"0\" ixz=\"0\" iyy=\"1e-12\" iyz=\"0\" izz=\"-1e-18\"/>",
    );
    let p = dir.path().join("tiny.urdf");
    std::fs::write(&p, &text).expect("write");
    // (Strict: by default a negative moment negligible against the whole robot is raised to zero.)
    let e = load_policy(&p, InertiaPolicy::Strict).expect_err("-1e-6 relative is outside the tolerance").to_string();
    assert!(e.contains("not positive semidefinite"), "{e}");
    std::fs::write(&p, text.replace("izz=\"-1e-18\"", "izz=\"-1e-22\"")).expect("write");
    load_policy(&p, InertiaPolicy::Strict).expect("-1e-10 relative is inside the tolerance");
}

// ---- limits ----

#[test]
fn dof_limit_is_checked_and_can_be_raised() {
    let long = bad("dh_too_many_dof.toml");
    let e = front::load(&long).expect_err("over the default limit").to_string();
    assert!(e.contains("65 degrees of freedom") && e.contains("limit of 64"), "{e}");
    let desc = front::load_with(&long, &LoadOptions::default().max_dof(65)).expect("limit raised");
    assert_eq!(desc.joints.len(), 65);
    let dir = tempfile::tempdir().expect("tempdir");
    let e = front::load_with(&base_arm(dir.path()), &LoadOptions::default().max_dof(1)).expect_err("URDF over 1");
    assert!(e.to_string().contains("2 degrees of freedom, more than the limit of 1"), "{e}");
}

#[test]
fn read_input_names_what_it_reads_and_bounds_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("spec.toml");
    std::fs::write(&p, "x".repeat(200)).expect("write");
    let e = front::read_input_limited(&p, "controller spec", 100).expect_err("over the limit").to_string();
    assert!(
        e.starts_with(&format!(
            "{}: controller spec: is 200 bytes, larger than the input limit of 100 bytes",
            p.display()
        )),
        "{e}"
    );
    assert_eq!(front::read_input_limited(&p, "controller spec", 200).expect("at the limit").len(), 200);
    std::fs::write(&p, b"a = 1\nb = \"\xff\"\n").expect("write");
    let e = front::read_input(&p, "controller spec").expect_err("not UTF-8").to_string();
    assert!(e.starts_with(&format!("{}:2:6: controller spec: not UTF-8 text: byte 11 (0xff)", p.display())), "{e}");
}

#[test]
fn large_attribute_within_the_limit_is_handled_in_reasonable_time() {
    // A 32 MiB attribute in an ignored element: read, checked and ignored without quadratic work.
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(base_arm(dir.path())).expect("read").replace(
        "<link name=\"base\"/>",
        &format!(
            "<link name=\"base\"><visual><geometry><mesh filename=\"{}\"/></geometry></visual></link>",
            "a".repeat(32 << 20)
        ),
    );
    let p = dir.path().join("big.urdf");
    std::fs::write(&p, text).expect("write");
    let t0 = std::time::Instant::now();
    front::load(&p).expect("loads");
    let secs = t0.elapsed().as_secs_f64();
    eprintln!("32 MiB attribute: loaded in {secs:.2} s");
    assert!(secs < 20.0, "a 32 MiB attribute took {secs:.1} s");
}

// ---- drive train: URDF <dynamics>, DH drive keys, drive files ----

fn drive_of<'a>(desc: &'a armgen::desc::Description, joint: &str) -> &'a armgen::desc::Drive {
    &desc.joints.iter().find(|j| j.name == joint).expect("joint").drive
}

#[test]
fn urdf_dynamics_are_viscous_and_coulomb_friction() {
    let desc = front::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf/features.urdf")).expect("bundled");
    let d = drive_of(&desc, "a_j1");
    assert_eq!((d.viscous, d.coulomb, d.armature, d.offset), (0.1, 0.05, 0.0, 0.0));
    assert_eq!(d.velocity_scale, armgen::desc::DEFAULT_VELOCITY_SCALE);
    // damping only: no Coulomb friction
    assert_eq!((drive_of(&desc, "a_j2").viscous, drive_of(&desc, "a_j2").coulomb), (0.05, 0.0));
    assert!(desc.drive_source.is_none());
    // A joint without <dynamics> has no drive.
    let plain = front::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf/planar2.urdf")).expect("bundled");
    assert!(plain.joints.iter().all(|j| j.drive.is_zero()));
}

#[test]
fn drive_file_overrides_per_key_and_is_recorded() {
    let dir = tempfile::tempdir().expect("tmp");
    let text = std::fs::read_to_string(bad("negative_mass.urdf")).expect("fixture").replace("-0.5", "0.5").replace(
        "effort=\"5\" velocity=\"2\"/>",
        "effort=\"5\" velocity=\"2\"/>\n    <dynamics damping=\"0.2\" friction=\"0.4\"/>",
    );
    let robot = dir.path().join("two.urdf");
    std::fs::write(&robot, text).expect("write");
    let from_urdf = front::load(&robot).expect("robot");
    assert_eq!((drive_of(&from_urdf, "j2").viscous, drive_of(&from_urdf, "j2").coulomb), (0.2, 0.4));
    // The default drive file next to it overrides the keys it gives and keeps the others.
    let drive = dir.path().join("two.drive.toml");
    std::fs::write(
        &drive,
        "[joint.j2]\narmature = 0.012\ncoulomb = 0.6\nvelocity_scale = 0.02\n\n[joint.j1]\noffset = -0.1\n",
    )
    .expect("write");
    let desc = front::load(&robot).expect("robot");
    let d = drive_of(&desc, "j2");
    assert_eq!((d.armature, d.viscous, d.coulomb, d.offset, d.velocity_scale), (0.012, 0.2, 0.6, 0.0, 0.02));
    assert_eq!(drive_of(&desc, "j1").offset, -0.1);
    assert_eq!(desc.drive_source.as_deref(), Some(drive.as_path()));
    // The reference gets the same numbers.
    let reference = Reference::new(&desc.to_reference()).expect("reference");
    assert_eq!(reference.drives()[1].armature, 0.012);
    // An explicit file replaces the default one; both loaders apply it.
    let other = dir.path().join("other.toml");
    std::fs::write(&other, "[joint.j1]\narmature = 0.5\n").expect("write");
    let opts = LoadOptions::default().drive(&other);
    let desc = front::load_with(&robot, &opts).expect("robot");
    assert_eq!((drive_of(&desc, "j1").armature, drive_of(&desc, "j2").armature), (0.5, 0.0));
    assert_eq!(desc.drive_source.as_deref(), Some(other.as_path()));
    let (snapped, _) = front::load_with_as_written(&robot, &opts).expect("robot");
    assert_eq!(drive_of(&snapped, "j1").armature, 0.5);
    // Config::drive and Config::inputs (for cargo:rerun-if-changed).
    let mut config = armgen::Config::new(&robot);
    config.drive(&other);
    assert!(config.inputs().contains(&other));
    assert_eq!(drive_of(&config.load().expect("load").desc, "j1").armature, 0.5);
    let config = armgen::Config::new(&robot);
    assert!(config.inputs().contains(&drive), "the default drive file is an input");
    // A robot given as a description takes an explicit drive file, and no default one.
    let plain = front::parse_with(&robot, &std::fs::read_to_string(&robot).expect("read"), &LoadOptions::default())
        .expect("robot");
    assert_eq!(drive_of(&plain, "j2").armature, 0.0);
    let loaded = armgen::Config::from_description(plain.clone()).load().expect("load").desc;
    assert_eq!((drive_of(&loaded, "j2").armature, loaded.drive_source.clone()), (0.0, None));
    let mut config = armgen::Config::from_description(plain);
    config.drive(&other);
    assert_eq!(drive_of(&config.load().expect("load").desc, "j1").armature, 0.5);
}

#[test]
fn dh_rows_take_drive_keys() {
    let text = std::fs::read_to_string(bad("dh_negative_mass.toml")).expect("fixture").replace(
        "mass = -0.5",
        "mass = 0.5\narmature = 0.01\nviscous = 0.3\ncoulomb = 0.2\noffset = 0.05\nvelocity_scale = 0.1",
    );
    let desc = armgen::front::dh::parse(Path::new("two.toml"), &text).expect("table");
    let d = drive_of(&desc, "j2");
    assert_eq!((d.armature, d.viscous, d.coulomb, d.offset, d.velocity_scale), (0.01, 0.3, 0.2, 0.05, 0.1));
    assert!(drive_of(&desc, "j1").is_zero());
}

#[test]
fn drive_files_never_panic_and_errors_have_positions() {
    // Every prefix of a good drive file and every fixture of the bad folder: a clear error or a
    // description, never a panic; TOML-level errors carry line:column.
    let robot = front::load(&ok("fixed_root_inertia.urdf")).expect("robot");
    let good =
        "# drive\n[joint.j1]\narmature = 0.01\nviscous = 0.3\n\n[joint.\"j2\"]\ncoulomb = 0.6\nvelocity_scale = 2e-2\n";
    let mut inputs: Vec<String> =
        (0..=good.len()).filter(|&i| good.is_char_boundary(i)).map(|i| good[..i].to_string()).collect();
    for entry in std::fs::read_dir(bad("")).expect("fixtures") {
        let p = entry.expect("entry").path();
        if let Ok(t) = std::fs::read_to_string(&p) {
            inputs.push(t);
        }
    }
    let (mut accepted, mut rejected) = (0, 0);
    for text in &inputs {
        let mut desc = robot.clone();
        match front::drive::apply(&mut desc, Path::new("x.drive.toml"), text) {
            Ok(()) => {
                accepted += 1;
                assert!(desc.validate().is_ok(), "an applied drive file left invalid numbers:\n{text}");
            }
            Err(e) => {
                rejected += 1;
                let msg = e.to_string();
                assert!(msg.starts_with("x.drive.toml:") && msg.contains("\n  fix: "), "{msg}");
            }
        }
    }
    assert!(accepted > 5 && rejected > 5, "{accepted} accepted, {rejected} rejected");
    // The whole good file applies.
    let mut desc = robot.clone();
    front::drive::apply(&mut desc, Path::new("x.drive.toml"), good).expect("good file");
    assert_eq!(drive_of(&desc, "j2").velocity_scale, 0.02);
}
