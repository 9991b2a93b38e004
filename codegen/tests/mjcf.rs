//! The MJCF front end on the feature fixtures (`tests/fixtures/mjcf/`) and the Menagerie arms
//! (`mjcf/`): units, default classes, several joints in one body, `ref` and joint `pos`,
//! includes, effort limits, snapping, warnings, and errors with file and line:column. The
//! dynamics are checked against MuJoCo itself in `tests/mujoco.rs`.

use armgen::desc::{Description, JointKind};
use armgen::front::{self, mjcf, LoadOptions};
use armgen_runtime::reference::Model as Reference;
use nalgebra::{DVector, Matrix3, Vector3};
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/mjcf").join(name)
}

fn arm(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../mjcf").join(name)
}

fn load(path: &Path) -> Description {
    front::load_with(path, &LoadOptions::default().exact(true)).unwrap_or_else(|e| panic!("{e}"))
}

fn joint<'a>(d: &'a Description, name: &str) -> &'a armgen::desc::JointDesc {
    d.joints.iter().find(|j| j.name == name).unwrap_or_else(|| panic!("no joint {name}"))
}

/// Parses MJCF text written to a scratch folder (so that includes and line numbers are real).
fn parse(text: &str) -> Result<Description, String> {
    let dir = tempfile::tempdir().expect("temp dir");
    let p = dir.path().join("model.xml");
    std::fs::write(&p, text).expect("write");
    front::load(&p).map_err(|e| e.to_string().replace(&p.display().to_string(), "model.xml"))
}

fn wrap(body: &str) -> String {
    format!("<mujoco model=\"t\">\n<compiler angle=\"radian\"/>\n<worldbody>\n{body}\n</worldbody>\n</mujoco>\n")
}

const INERTIAL: &str = r#"<inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.02 0.03"/>"#;

/// Largest relative difference of M, G and the bias of two references on a few states.
fn dynamics_diff(a: &Description, b: &Description) -> f64 {
    let (ra, rb) = (Reference::new(&a.to_reference()).unwrap(), Reference::new(&b.to_reference()).unwrap());
    let n = ra.dof();
    assert_eq!(rb.dof(), n);
    let mut worst = 0.0f64;
    for s in [0.0, 0.3, -1.1, 2.0] {
        let q = DVector::from_fn(n, |i, _| s * (1.0 + 0.4 * i as f64));
        let qd = DVector::from_fn(n, |i, _| 0.5 - 0.3 * i as f64);
        let pairs = [
            (ra.mass_matrix(&q).as_slice().to_vec(), rb.mass_matrix(&q).as_slice().to_vec()),
            (ra.gravity_torque(&q).as_slice().to_vec(), rb.gravity_torque(&q).as_slice().to_vec()),
            (ra.bias_torque(&q, &qd).as_slice().to_vec(), rb.bias_torque(&q, &qd).as_slice().to_vec()),
        ];
        for (x, y) in pairs {
            worst = armgen_runtime::compare::nan_max(worst, armgen_runtime::compare::rel_err(&x, &y, 1e-12));
        }
    }
    worst
}

#[test]
fn dispatch_by_root_element() {
    // .xml with a <mujoco> root is MJCF; with a <robot> root it is still read as URDF.
    assert_eq!(load(&fixture("classes.xml")).name, "classes");
    let urdf = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf/planar2.urdf")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("planar2.xml");
    std::fs::write(&p, urdf).unwrap();
    assert_eq!(front::load(&p).unwrap().joints.iter().filter(|j| j.kind.is_actuated()).count(), 2);
}

#[test]
fn degrees_are_the_default_unit() {
    let (deg, rad) = (load(&fixture("degrees.xml")), load(&fixture("radians.xml")));
    let d = dynamics_diff(&deg, &rad);
    assert!(d < 1e-12, "degrees and radians differ by {d:e}");
    let j = joint(&deg, "shoulder");
    assert!((j.limits.lower.unwrap() + std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    assert!((j.limits.upper.unwrap() - 120f64.to_radians()).abs() < 1e-15);
    // A hinge without range has no limits (continuous).
    assert_eq!(joint(&deg, "wrist").kind, JointKind::Continuous);
    assert_eq!(joint(&deg, "elbow").kind, JointKind::Revolute);
}

#[test]
fn default_classes_nest_and_childclass_applies() {
    let d = load(&fixture("classes.xml"));
    let lift = joint(&d, "lift");
    assert_eq!(lift.kind, JointKind::Prismatic);
    assert_eq!((lift.drive.armature, lift.drive.viscous), (1.5, 20.0));
    assert_eq!((lift.limits.lower, lift.limits.upper), (Some(-0.1), Some(0.3)));
    // j1: class arm (childclass), damping inherited from main, own axis.
    let j1 = joint(&d, "j1");
    assert_eq!((j1.drive.armature, j1.drive.viscous, j1.drive.coulomb), (0.02, 0.5, 0.3));
    assert_eq!(j1.axis, Vector3::z());
    // j2: axis from main (arm does not set one).
    assert_eq!(joint(&d, "j2").axis, Vector3::y());
    // j3: class wrist overrides the childclass; frictionloss inherited from arm.
    let j3 = joint(&d, "j3");
    assert_eq!((j3.drive.armature, j3.drive.viscous, j3.drive.coulomb), (0.005, 0.1, 0.3));
    assert_eq!(j3.axis, Vector3::x());
    // carriage: a main-class box (density 500) of half-sizes 0.1 0.1 0.05.
    let carriage = d.links.iter().find(|l| l.name == "carriage").unwrap();
    assert!((carriage.mass - 500.0 * 8.0 * 0.1 * 0.1 * 0.05).abs() < 1e-12);
}

#[test]
fn several_joints_in_one_body_become_a_chain_of_massless_links() {
    let d = load(&fixture("multijoint.xml"));
    let names: Vec<&str> = d.joints.iter().filter(|j| j.kind.is_actuated()).map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["yaw", "pitch", "extend", "tip_joint", "tip_joint2"]);
    for l in ["arm/yaw", "arm/pitch", "tip/tip_joint"] {
        let link = d.links.iter().find(|k| k.name == l).unwrap_or_else(|| panic!("no link {l}"));
        assert_eq!(link.mass, 0.0, "{l}");
    }
    assert_eq!(d.links.iter().find(|k| k.name == "arm").unwrap().mass, 2.0);
    assert_eq!(joint(&d, "extend").kind, JointKind::Prismatic);
}

/// MuJoCo's qpos is armgen's q: at q = ref the body is where the file puts it (the joint pos is
/// the point the hinge turns about).
#[test]
fn q_is_qpos_and_the_body_is_as_written_at_ref() {
    let text = wrap(&format!(
        r#"<body name="a" pos="0.1 0.2 0.3" euler="0.2 0.4 0.6">
             <joint name="h" axis="0 1 1" pos="0.05 0 0" ref="0.7"/>
             {INERTIAL}
           </body>"#
    ));
    let d = parse(&text).unwrap();
    let r = Reference::new(&d.to_reference()).unwrap();
    let (rot, p) = r.link_pose(&DVector::from_element(1, 0.7), "a").unwrap();
    // The link frame is the body frame moved to the joint's pos.
    let rx = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), 0.2);
    let ry = nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), 0.4);
    let rz = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 0.6);
    let want: Matrix3<f64> = (rx * ry * rz).into_inner(); // eulerseq "xyz": axes move with the frame
    assert!((rot - want).abs().max() < 1e-14, "{rot} vs {want}");
    let want_p = Vector3::new(0.1, 0.2, 0.3) + want * Vector3::new(0.05, 0.0, 0.0);
    assert!((p - want_p).norm() < 1e-14, "{p} vs {want_p}");
    // The hinge turns about its pos: the joint point does not move with q.
    let (_, p2) = r.link_pose(&DVector::from_element(1, -1.3), "a").unwrap();
    assert!((p2 - want_p).norm() < 1e-14);
}

#[test]
fn includes_are_spliced_relative_to_the_including_file() {
    let d = load(&fixture("include.xml"));
    let names: Vec<&str> = d.joints.iter().filter(|j| j.kind.is_actuated()).map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["shoulder", "elbow", "wrist"]);
    // The childclass of the including body reaches the included bodies.
    assert_eq!(joint(&d, "elbow").drive.armature, 0.01);
    assert_eq!(joint(&d, "wrist").axis, Vector3::x());
}

#[test]
fn include_chains_are_bounded_and_errors_name_the_included_file() {
    let dir = tempfile::tempdir().unwrap();
    // A chain of includes deeper than the limit.
    for k in 0..=mjcf::MAX_INCLUDE_DEPTH + 1 {
        std::fs::write(
            dir.path().join(format!("f{k}.xml")),
            format!("<mujoco><include file=\"f{}.xml\"/></mujoco>", k + 1),
        )
        .unwrap();
    }
    let e = front::load(&dir.path().join("f0.xml")).unwrap_err().to_string();
    assert!(e.contains("includes nested more than"), "{e}");
    // A bad number in an included file: the error names that file and its line.
    std::fs::write(dir.path().join("part.xml"), "<mujoco>\n  <body name=\"b\" pos=\"0 x 0\"/>\n</mujoco>\n").unwrap();
    std::fs::write(
        dir.path().join("main.xml"),
        "<mujoco>\n<worldbody>\n<include file=\"part.xml\"/>\n</worldbody>\n</mujoco>\n",
    )
    .unwrap();
    let e = front::load(&dir.path().join("main.xml")).unwrap_err().to_string();
    assert!(e.contains(&format!("{}:2:23: body \"b\"", dir.path().join("part.xml").display())), "{e}");
    // An included file must be MJCF too.
    std::fs::write(dir.path().join("main.xml"), "<mujoco>\n<include file=\"robot.xml\"/>\n</mujoco>\n").unwrap();
    std::fs::write(dir.path().join("robot.xml"), "<robot name=\"r\"/>\n").unwrap();
    let e = front::load(&dir.path().join("main.xml")).unwrap_err().to_string();
    assert!(e.contains("not <mujoco>"), "{e}");
}

#[test]
fn the_input_budget_counts_every_included_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("big.xml"), format!("<mujoco><!-- {} --></mujoco>", "x".repeat(4000))).unwrap();
    let main = dir.path().join("main.xml");
    std::fs::write(&main, "<mujoco><include file=\"big.xml\"/></mujoco>").unwrap();
    let opts = LoadOptions { max_input_bytes: 2000, ..LoadOptions::default() };
    let e = front::load_with(&main, &opts).unwrap_err().to_string();
    assert!(
        e.contains("with the 42 bytes of the files read before it")
            && e.contains("input limit of 2.0 KiB for all of them"),
        "{e}"
    );
}

#[test]
fn deep_nesting_is_an_error_not_a_stack_overflow() {
    let n = mjcf::MAX_DEPTH + 10;
    let body = format!("{}{}", "<body>".repeat(n), "</body>".repeat(n));
    let e = parse(&wrap(&body)).unwrap_err();
    assert!(e.contains("nested more than"), "{e}");
}

#[test]
fn effort_limits_come_from_actuators_and_actuatorfrcrange() {
    let p = load(&arm("panda.xml"));
    let efforts: Vec<f64> =
        p.joints.iter().filter(|j| j.kind.is_actuated()).map(|j| j.limits.effort.unwrap()).collect();
    assert_eq!(efforts, [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]);
    let u = load(&arm("ur5e.xml"));
    assert_eq!(joint(&u, "elbow_joint").limits.effort, Some(150.0));
    assert_eq!(joint(&u, "wrist_3_joint").limits.effort, Some(28.0));
    // actuatorfrcrange on the joint wins; gear scales an actuator's force range.
    let text = wrap(&format!(
        r#"<body name="a"><joint name="j" actuatorfrcrange="-5 4"/>{INERTIAL}
             <body name="b" pos="0.2 0 0"><joint name="k" axis="0 1 0"/>{INERTIAL}</body></body>"#
    ))
    .replace("</mujoco>", "<actuator><motor joint=\"j\" forcerange=\"-1 1\"/><motor joint=\"k\" gear=\"50\" forcerange=\"-2 2\"/></actuator></mujoco>");
    let d = parse(&text).unwrap();
    assert_eq!(joint(&d, "j").limits.effort, Some(5.0));
    assert_eq!(joint(&d, "k").limits.effort, Some(100.0));
    assert!(d.warnings.iter().any(|w| w.contains("<actuator>")), "{:?}", d.warnings);
}

#[test]
fn menagerie_drive_trains_are_read() {
    let x = load(&arm("xarm7.xml"));
    let j = joint(&x, "joint1");
    assert_eq!((j.drive.viscous, j.drive.coulomb), (10.0, 1.0));
    let u = load(&arm("ur5e.xml"));
    let j = joint(&u, "shoulder_pan_joint");
    assert_eq!((j.drive.armature, j.drive.viscous), (0.1, 200.0));
    assert_eq!(x.name, "xarm7 nohand");
}

#[test]
fn rounded_quaternions_are_snapped_unless_exact() {
    // (A quaternion is normalised, so equal rounded components are exact; unequal ones are not.)
    let text = wrap(&format!(r#"<body name="a" quat="0.707107 0 0 0.707106"><joint name="j"/>{INERTIAL}</body>"#));
    let d = parse(&text).unwrap();
    assert_eq!(d.snapped.angles, 1);
    assert!(d.warnings.iter().any(|w| w.contains("snapped")), "{:?}", d.warnings);
    let j = joint(&d, "j");
    assert_eq!(j.rotation, Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0));
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.xml");
    std::fs::write(&p, &text).unwrap();
    let exact = front::load_with(&p, &LoadOptions::default().exact(true)).unwrap();
    assert!(exact.snapped.is_empty());
    assert!(joint(&exact, "j").rotation[(0, 0)].abs() > 0.0);
}

#[test]
fn ignored_parts_are_reported() {
    let text = wrap(&format!(r#"<body name="a" gravcomp="1"><joint name="j" stiffness="10"/>{INERTIAL}</body>"#))
        .replace("</mujoco>", "<equality><weld body1=\"a\"/></equality><tendon><fixed><joint joint=\"j\" coef=\"1\"/></fixed></tendon></mujoco>");
    let d = parse(&text).unwrap();
    for what in ["gravcomp", "stiffness", "<equality>", "<tendon>"] {
        assert!(d.warnings.iter().any(|w| w.contains(what)), "no warning about {what}: {:?}", d.warnings);
    }
}

#[test]
fn errors_name_file_line_column_element_and_fix() {
    let cases: &[(&str, &str)] = &[
        (
            r#"<body name="a"><joint name="j" type="ball"/></body>"#,
            "model.xml:4:16: joint \"j\": ball joints are not supported",
        ),
        (
            r#"<body name="a"><joint name="j" type="screw"/></body>"#,
            "model.xml:4:38: joint \"j\": unknown joint type \"screw\"",
        ),
        (
            r#"<body name="a" quat="0 0 0 0"><joint/></body>"#,
            "model.xml:4:22: body \"a\": quat=\"0 0 0 0\" has zero length",
        ),
        (
            r#"<body name="a" quat="1 0 0 0" euler="0 0 1"><joint/></body>"#,
            "model.xml:4:38: body \"a\": both quat and euler",
        ),
        (
            r#"<body name="a"><joint name="j" axis="0 0 0"/></body>"#,
            "model.xml:4:38: joint \"j\" <axis>: axis [0, 0, 0] has zero length",
        ),
        (
            r#"<body name="a"><joint/><inertial mass="1" diaginertia="1 1 1"/></body>"#,
            "model.xml:4:24: body \"a\" <inertial>: <inertial> has no pos attribute",
        ),
        (
            r#"<body name="a"><joint/><inertial pos="0 0 0" mass="1" diaginertia="1 1 3"/></body>"#,
            "model.xml:4:24: link \"a\": inertia violates the triangle inequality",
        ),
        (
            r#"<body name="a"><joint/><geom type="box" size="0.1 0.1"/></body>"#,
            "model.xml:4:47: body \"a\" <geom>: a box geom needs 3 size numbers here, found 2",
        ),
        (
            r#"<body name="a"><joint name="j" limited="true"/></body>"#,
            "model.xml:4:16: joint \"j\": limited=\"true\" without a range",
        ),
        (r#"<body name="a"><body name="a"/></body>"#, "model.xml:4:16: body \"a\": duplicate body name"),
        (r#"<joint name="j"/>"#, "model.xml:4:1: <joint>: a joint directly in <worldbody>"),
        (
            r#"<body name="a"><joint damping="-1"/></body>"#,
            "model.xml:4:32: joint \"a_joint\": damping=\"-1\" is negative",
        ),
    ];
    for (body, want) in cases {
        let e = parse(&wrap(body)).unwrap_err();
        assert!(e.starts_with(want), "{body}\n  expected: {want}\n  got:      {e}");
        assert!(e.contains("\n  fix: "), "{e}");
    }
    // Compiler settings armgen does not implement are refused, not ignored.
    let e = parse("<mujoco>\n<compiler settotalmass=\"5\"/>\n</mujoco>").unwrap_err();
    assert!(e.starts_with("model.xml:2:25: <compiler>: settotalmass=\"5\" is not supported"), "{e}");
    let e = parse("<mujoco>\n<compiler angle=\"grad\"/>\n</mujoco>").unwrap_err();
    assert!(e.starts_with("model.xml:2:18: <compiler>: angle=\"grad\" is not one of radian degree"), "{e}");
}

/// What `fuzz/fuzz_targets/mjcf.rs` does, on its seeds and every finding kept in
/// `fuzz/regressions/mjcf/`, on the bad fixtures and on the fixtures: Ok or Err, never a panic.
#[test]
fn fuzz_seeds_and_findings_do_not_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut seen = 0;
    let mut accepted = 0;
    for dir in
        ["fuzz/corpus/mjcf", "fuzz/regressions/mjcf", "tests/fixtures/mjcf", "tests/fixtures/mjcf/bad", "../mjcf"]
    {
        for e in std::fs::read_dir(root.join(dir)).expect("seed folder") {
            let p = e.expect("entry").path();
            if !p.is_file() || p.file_name().is_some_and(|n| n == ".gitkeep") {
                continue;
            }
            let bytes = std::fs::read(&p).unwrap();
            seen += 1;
            if let Ok(text) = std::str::from_utf8(&bytes) {
                accepted += usize::from(mjcf::parse(Path::new("fuzz.xml"), text).is_ok());
            }
        }
    }
    assert!(seen >= 20 && accepted >= 8, "{seen} seeds, {accepted} accepted");
}

/// The MJCF and URDF descriptions of the arms bundled in both forms (the README's comparison):
/// moving mass, drive train, effort limits, and how far the rigid-body M and G are apart on random
/// states.
/// Run with `--nocapture` for the table; the assertions pin the numbers the README states.
#[test]
fn mjcf_and_urdf_arms_compared() {
    use rand::{Rng, SeedableRng};
    let urdf = |name: &str| Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf").join(name);
    let moving_mass = |d: &Description| -> f64 {
        d.links.iter().zip(d.fixed_to_world()).filter(|(_, f)| !*f).map(|(l, _)| l.mass).sum()
    };
    let mut rows = Vec::new();
    for (mj, ur) in [("panda.xml", "panda.urdf"), ("ur5e.xml", "ur5.urdf")] {
        let (a, b) = (load(&arm(mj)), load(&urdf(ur)));
        // The rigid bodies are compared: the drive trains (armature) are listed separately below.
        let rigid = |d: &Description| {
            let mut r = Reference::new(&d.to_reference()).unwrap();
            let n = r.dof();
            r.set_drives(&vec![Default::default(); n]);
            r
        };
        let (ra, rb) = (rigid(&a), rigid(&b));
        assert_eq!(ra.dof(), rb.dof());
        let n = ra.dof();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut dm, mut dg) = (0.0f64, 0.0f64);
        for _ in 0..200 {
            let q = DVector::from_fn(n, |_, _| rng.random_range(-std::f64::consts::PI..std::f64::consts::PI));
            let rel = |x: &[f64], y: &[f64]| armgen_runtime::compare::rel_err(x, y, 1e-12);
            dm =
                armgen_runtime::compare::nan_max(dm, rel(ra.mass_matrix(&q).as_slice(), rb.mass_matrix(&q).as_slice()));
            dg = armgen_runtime::compare::nan_max(
                dg,
                rel(ra.gravity_torque(&q).as_slice(), rb.gravity_torque(&q).as_slice()),
            );
        }
        let drive = |d: &Description| {
            let j: Vec<_> = d.joints.iter().filter(|j| j.kind.is_actuated()).collect();
            let list = |f: &dyn Fn(&armgen::desc::JointDesc) -> f64| {
                j.iter().map(|j| format!("{}", f(j))).collect::<Vec<_>>().join("/")
            };
            (
                list(&|j| j.drive.armature),
                list(&|j| j.drive.viscous),
                list(&|j| j.drive.coulomb),
                list(&|j| j.limits.effort.unwrap_or(0.0)),
            )
        };
        let (da, db) = (drive(&a), drive(&b));
        println!(
            "{mj} vs {ur}: moving mass {:.4} vs {:.4} kg; max rel diff M {dm:.3e}, G {dg:.3e}",
            moving_mass(&a),
            moving_mass(&b)
        );
        println!(
            "  armature {} vs {}\n  damping {} vs {}\n  frictionloss {} vs {}\n  effort {} vs {}",
            da.0, db.0, da.1, db.1, da.2, db.2, da.3, db.3
        );
        rows.push((moving_mass(&a), moving_mass(&b), dm, dg));
    }
    // Panda: the same inertials (both from Franka's inertial.yaml) and kinematics.
    let (ma, mb, dm, dg) = rows[0];
    assert!((ma - mb).abs() < 1e-12 && dm < 1e-9 && dg < 1e-9, "Panda MJCF and URDF differ: {rows:?}");
    // UR5e (MJCF) and UR5 (URDF) are different arms: other link lengths and inertias.
    let (ma, mb, dm, dg) = rows[1];
    assert!((ma - 16.9949).abs() < 1e-9 && (mb - 16.9939).abs() < 1e-9 && dm > 0.1 && dg > 0.1, "{rows:?}");
}

#[test]
fn files_lists_the_model_and_its_includes() {
    let files = mjcf::files(&fixture("include.xml"), &LoadOptions::default()).unwrap();
    let names: Vec<String> = files.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["include.xml", "defaults.xml", "forearm.xml", "hand.xml"]);
    assert!(files.iter().all(|p| p.is_file()), "{files:?}");
}

/// The front end reports the files it read: the description lists the model's includes (each
/// once), and generation tracks them as inputs (build.rs reruns when one changes).
#[test]
fn the_description_lists_the_included_files_and_generation_tracks_them() {
    let path = fixture("include.xml");
    let desc = front::load(&path).unwrap();
    let names: Vec<String> =
        desc.included.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["defaults.xml", "forearm.xml", "hand.xml"]);
    let mut config = armgen::Config::new(&path);
    config.no_controller();
    let out = config.generate().unwrap();
    assert_eq!(out.inputs[0], path);
    for f in &desc.included {
        assert_eq!(out.inputs.iter().filter(|i| *i == f).count(), 1, "{f:?} not tracked once: {:?}", out.inputs);
    }
    let urdf = front::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf/planar2.urdf")).unwrap();
    assert!(urdf.included.is_empty());
}

#[test]
fn inertia_triangle_violations_follow_the_urdf_rule() {
    // A diaginertia 4e-8 off the triangle inequality in a robot whose largest moment is 0.3:
    // balanced by default; 0.003 off: refused, with both options in the fix, and each option works.
    let dir = tempfile::tempdir().expect("temp dir");
    let p = dir.path().join("model.xml");
    let model = |l2: &str| {
        wrap(&format!(
            "<body name=\"l1\"><joint name=\"j1\" axis=\"0 0 1\"/>\
             <inertial pos=\"0.1 0 0\" mass=\"1\" diaginertia=\"0.1 0.2 0.3\"/>\
             <body name=\"l2\" pos=\"0.3 0 0\"><joint name=\"j2\" axis=\"0 1 0\"/>\
             <inertial pos=\"0.1 0 0\" mass=\"0.5\" quat=\"0.9 0.1 0.3 -0.2\" diaginertia=\"{l2}\"/></body></body>"
        ))
    };
    std::fs::write(&p, model("0.001 0.002 0.00300004")).expect("write");
    let d = front::load(&p).expect("a negligible violation is balanced");
    assert!(d.warnings.iter().any(|w| w.contains("link \"l2\"") && w.contains("balanced to")), "{:?}", d.warnings);
    let l2 = d.links.iter().find(|l| l.name == "l2").expect("l2");
    let mut m: Vec<f64> = l2.inertia.symmetric_eigenvalues().iter().copied().collect();
    m.sort_by(f64::total_cmp);
    assert!((m[0] - 0.00100002).abs() < 1e-14 && (m[1] - 0.00200002).abs() < 1e-14, "{m:?}");
    std::fs::write(&p, model("0.001 0.002 0.006")).expect("write");
    let e = front::load(&p).expect_err("a large violation is refused").to_string();
    assert!(e.contains("link \"l2\"") && e.contains("--inertia balance") && e.contains("--inertia accept"), "{e}");
    for policy in [armgen::desc::InertiaPolicy::Balance, armgen::desc::InertiaPolicy::Accept] {
        let d = front::load_with(&p, &LoadOptions::default().inertia(policy)).unwrap_or_else(|e| panic!("{e}"));
        assert!(d.warnings.iter().any(|w| w.contains("link \"l2\"") && w.contains("triangle")), "{:?}", d.warnings);
    }
}

/// Finite but huge orientation numbers give the rotation of the same direction scaled down
/// (normalised without overflow), never a zero block, a half turn or the identity.
#[test]
fn huge_orientation_numbers_give_the_scaled_rotation() {
    let rot = |orient: &str| {
        let d = parse(&wrap(&format!("<body name=\"a\" {orient}><joint name=\"j\" axis=\"0 1 0\"/>{INERTIAL}</body>")))
            .unwrap_or_else(|e| panic!("{orient}: {e}"));
        joint(&d, "j").rotation
    };
    for (huge, small) in [
        ("quat=\"1e200 1e200 0 0\"", "quat=\"1 1 0 0\""),
        ("zaxis=\"1e200 0 1e200\"", "zaxis=\"1 0 1\""),
        ("axisangle=\"1e200 0 0 0.5\"", "axisangle=\"1 0 0 0.5\""),
        ("xyaxes=\"1e200 1e200 0 -1e300 1e300 0\"", "xyaxes=\"1 1 0 -1 1 0\""),
    ] {
        let (a, b) = (rot(huge), rot(small));
        // Both are rotations, and the same one (to rounding).
        let diff = armgen_runtime::compare::max_abs_of((a - b).iter());
        assert!(diff < 1e-12, "{huge} vs {small}: differ by {diff:e}\n{a}{b}");
        let orth = armgen_runtime::compare::max_abs_of((a * a.transpose() - Matrix3::identity()).iter());
        assert!(orth < 1e-12 && (a.determinant() - 1.0).abs() < 1e-12, "{huge}: not a rotation\n{a}");
    }
    // An angle past the bound is refused, not turned into rounding noise.
    let e = parse(&wrap(&format!("<body name=\"a\" euler=\"0 0 1e200\"><joint name=\"j\"/>{INERTIAL}</body>")))
        .unwrap_err();
    assert!(e.contains("model.xml:4:") && e.contains("euler=\"0 0 1e200\" has an angle beyond 1e4 rad"), "{e}");
}

/// Every element and attribute of the bundled arms and the feature fixtures is one MuJoCo knows
/// (the schema check refuses only names MuJoCo refuses), and a misspelt one is refused with a
/// "did you mean".
#[test]
fn unknown_names_are_refused_known_ones_kept() {
    for f in ["panda.xml", "ur5e.xml", "gen3.xml", "xarm7.xml"] {
        load(&arm(f));
    }
    let e = parse(&wrap(&format!("<body name=\"a\"><joint name=\"j\" dampign=\"1\"/>{INERTIAL}</body>"))).unwrap_err();
    assert!(
        e.contains("model.xml:4:")
            && e.contains("<joint>: unknown attribute dampign")
            && e.contains("did you mean damping="),
        "{e}"
    );
    // Sections armgen ignores are not checked (MuJoCo's own validation covers them).
    let ok = format!(
        "<mujoco model=\"t\"><visual><anything foo=\"1\"/></visual><worldbody><body name=\"a\"><joint name=\"j\"/>{INERTIAL}<site name=\"s\" rgba=\"1 0 0 1\"/></body></worldbody></mujoco>"
    );
    parse(&ok).unwrap_or_else(|e| panic!("{e}"));
}

/// A body with more children than the link bound is refused before the work grows with them.
#[test]
fn the_number_of_bodies_is_bounded() {
    let n = armgen::desc::bounds::LINKS + 1;
    let kids: String = (0..n).map(|k| format!("<body name=\"f{k}\"/>")).collect();
    let t = std::time::Instant::now();
    let e = parse(&wrap(&format!("<body name=\"a\"><joint name=\"j\"/>{INERTIAL}{kids}</body>"))).unwrap_err();
    assert!(e.contains("more than 4096 bodies") && e.contains("fix:"), "{e}");
    assert!(t.elapsed().as_secs_f64() < 10.0, "took {:?}", t.elapsed());
}
