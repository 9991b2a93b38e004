//! One test per row of the README's error table: the real `armgen` binary on a small bad input
//! (`tests/fixtures/bad/`, each a valid 2-DOF robot broken in one way). Every test checks that
//! the process exits non-zero without panicking, that the message names the file (with line and
//! column where the front end knows them), the element, the problem and a fix, and that no output
//! file is created or modified.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../codegen/tests/fixtures/bad").join(name)
}

/// A fresh scratch folder (removed when dropped).
fn scratch() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

struct Run {
    success: bool,
    stderr: String,
}

fn armgen(args: &[&std::ffi::OsStr]) -> Run {
    let out =
        Command::new(env!("CARGO_BIN_EXE_armgen")).args(args).env("RUST_BACKTRACE", "0").output().expect("run armgen");
    Run { success: out.status.success(), stderr: String::from_utf8_lossy(&out.stderr).into_owned() }
}

/// All files under `dir` with their contents and modification times.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>, std::time::SystemTime)> {
    let mut v: Vec<_> = fs::read_dir(dir)
        .map(|rd| {
            rd.map(|e| {
                let p = e.expect("entry").path();
                let meta = fs::metadata(&p).expect("metadata");
                let bytes = if meta.is_file() { fs::read(&p).expect("read") } else { Vec::new() };
                (p, bytes, meta.modified().expect("mtime"))
            })
            .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Runs `armgen generate <fixture> --out <fresh folder>` and checks the common contract; returns
/// the message. `at` is the expected `line:column` (None where the error has no position);
/// `element` the element the message must name right after it.
fn rejects(name: &str, at: Option<(u32, u32)>, element: &str, problem: &[&str]) -> String {
    let dir = scratch();
    let out = dir.path().join("out");
    let file = fixture(name);
    let r = armgen(&["generate".as_ref(), file.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert!(!r.success, "{name}: armgen accepted the bad input");
    assert!(!r.stderr.contains("panicked"), "{name}: armgen panicked:\n{}", r.stderr);
    let prefix = match at {
        Some((l, c)) => format!("error: {}:{l}:{c}: {element}: ", file.display()),
        None => format!("error: {}: {element}: ", file.display()),
    };
    assert!(
        r.stderr.starts_with(&prefix),
        "{name}: expected the message to start with\n  {prefix}\ngot\n  {}",
        r.stderr
    );
    for p in problem {
        assert!(r.stderr.contains(p), "{name}: message lacks {p:?}:\n{}", r.stderr);
    }
    assert!(r.stderr.contains("\n  fix: "), "{name}: message has no fix:\n{}", r.stderr);
    assert!(!out.exists(), "{name}: the output folder was created");
    r.stderr
}

// ---- URDF: syntax and structure ----

#[test]
fn urdf_malformed_xml() {
    rejects("malformed_xml.urdf", Some((24, 3)), "XML", &["not well-formed", "expected 'child' tag, not 'joint'"]);
}

#[test]
fn urdf_not_a_robot() {
    rejects("not_a_robot.urdf", Some((2, 1)), "<launch>", &["the root element is <launch>, not <robot>"]);
}

#[test]
fn urdf_unexpanded_xacro() {
    rejects(
        "xacro.urdf",
        Some((4, 3)),
        "<property>",
        &["unexpanded xacro file", "xacro robot.urdf.xacro > robot.urdf"],
    );
}

#[test]
fn urdf_missing_name() {
    rejects("missing_name.urdf", Some((12, 3)), "<link>", &["<link> without a name attribute"]);
}

#[test]
fn urdf_missing_attribute() {
    rejects("missing_attribute.urdf", Some((16, 7)), "link \"l2\" <inertia>", &["<inertia> has no izz attribute"]);
}

#[test]
fn urdf_missing_mass() {
    rejects("missing_mass.urdf", Some((13, 5)), "link \"l2\" <inertial>", &["<inertial> has no <mass>"]);
}

// ---- URDF: names and the tree ----

#[test]
fn urdf_unknown_link() {
    rejects("unknown_link.urdf", Some((28, 5)), "joint \"j2\"", &["<child link=\"l3\"> names no <link>"]);
}

#[test]
fn urdf_duplicate_link() {
    rejects("duplicate_link.urdf", Some((12, 3)), "link \"l1\"", &["duplicate link name (first declared at line 5)"]);
}

#[test]
fn urdf_duplicate_joint() {
    rejects(
        "duplicate_joint.urdf",
        Some((25, 3)),
        "joint \"j1\"",
        &["duplicate joint name (first declared at line 19)"],
    );
}

#[test]
fn urdf_two_parents() {
    rejects("two_parents.urdf", Some((12, 3)), "link \"l2\"", &["two parents", "\"j2\" and \"j3\""]);
}

#[test]
fn urdf_cycle() {
    rejects("cycle.urdf", Some((32, 3)), "link \"a\"", &["not connected to the root: its joints form a cycle"]);
}

#[test]
fn urdf_two_roots() {
    rejects("two_roots.urdf", None, "kinematic tree", &["more than one root link: base, loose"]);
}

#[test]
fn urdf_no_moving_joint() {
    rejects("no_moving_joint.urdf", None, "kinematic tree", &["no revolute, continuous or prismatic joint"]);
}

// ---- URDF: joints ----

#[test]
fn urdf_floating_joint() {
    rejects("floating_joint.urdf", Some((19, 3)), "joint \"j1\"", &["joint type \"floating\" is not supported"]);
}

#[test]
fn urdf_planar_joint() {
    rejects("planar_joint.urdf", Some((25, 3)), "joint \"j2\"", &["joint type \"planar\" is not supported"]);
}

#[test]
fn urdf_unknown_joint_type() {
    rejects("unknown_joint_type.urdf", Some((25, 3)), "joint \"j2\"", &["unknown joint type \"hinge\""]);
}

#[test]
fn urdf_zero_axis() {
    rejects("zero_axis.urdf", Some((29, 5)), "joint \"j2\" <axis>", &["has zero length"]);
}

#[test]
fn urdf_limits_reversed() {
    rejects(
        "limits_reversed.urdf",
        Some((25, 3)),
        "joint \"j2\"",
        &["lower position limit 2 is not below the upper limit -2"],
    );
}

#[test]
fn urdf_negative_effort() {
    rejects(
        "negative_effort.urdf",
        Some((30, 41)),
        "joint \"j2\" <limit>",
        &["effort=\"-5\" is negative", "0 means no limit"],
    );
}

#[test]
fn urdf_negative_velocity() {
    rejects("negative_velocity.urdf", Some((30, 54)), "joint \"j2\" <limit>", &["velocity=\"-2\" is negative"]);
}

// ---- URDF: masses, inertias, numbers ----

#[test]
fn urdf_moving_link_without_inertial() {
    rejects("no_inertial.urdf", Some((19, 3)), "joint \"j2\"", &["zero mass and inertia", "mass matrix is singular"]);
}

#[test]
fn urdf_negative_mass() {
    rejects("negative_mass.urdf", Some((13, 5)), "link \"l2\"", &["negative mass -0.5 kg"]);
}

#[test]
fn urdf_zero_mass_with_inertia() {
    rejects("zero_mass_with_inertia.urdf", Some((13, 5)), "link \"l2\"", &["zero mass with a nonzero inertia tensor"]);
}

#[test]
fn urdf_inertia_not_positive_semidefinite() {
    rejects("inertia_not_psd.urdf", Some((13, 5)), "link \"l2\"", &["not positive semidefinite", "-7.049876e-3"]);
}

#[test]
fn urdf_inertia_triangle_inequality() {
    let e = rejects("inertia_triangle.urdf", Some((13, 5)), "link \"l2\"", &["violates the triangle inequality"]);
    let fix = e.split("\n  fix: ").nth(1).expect("fix line");
    assert!(fix.contains("--inertia balance") && fix.contains("--inertia accept"), "{e}");
}

/// `--inertia balance` and `accept` load the large violation with a warning naming the link;
/// `strict` and an unknown value fail; a tensor that is not positive semidefinite fails even
/// under accept.
#[test]
fn urdf_inertia_policies() {
    let file = fixture("inertia_triangle.urdf");
    for (policy, says) in [("balance", "balanced to principal moments"), ("accept", "taken as written")] {
        let dir = scratch();
        let out = dir.path().join("out");
        let r = armgen(&[
            "generate".as_ref(),
            file.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
            "--no-controller".as_ref(),
            "--inertia".as_ref(),
            policy.as_ref(),
        ]);
        assert!(r.success, "--inertia {policy} failed:\n{}", r.stderr);
        assert!(
            r.stderr.lines().any(|l| l.starts_with("warning: ") && l.contains("link \"l2\"") && l.contains(says)),
            "--inertia {policy}: no warning saying {says:?}:\n{}",
            r.stderr
        );
        assert!(fs::read_dir(&out).map(|d| d.count() > 0).unwrap_or(false), "--inertia {policy}: nothing written");
    }
    let dir = scratch();
    let out = dir.path().join("out");
    for (policy, says) in [("strict", "triangle inequality"), ("loose", "unknown inertia policy")] {
        let r = armgen(&[
            "generate".as_ref(),
            file.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
            "--inertia".as_ref(),
            policy.as_ref(),
        ]);
        assert!(!r.success && r.stderr.contains(says) && r.stderr.contains("fix:"), "{policy}: {}", r.stderr);
        assert!(!out.exists(), "{policy}: output written");
    }
    let text = fs::read_to_string(&file).expect("fixture").replace("izz=\"0.004\"", "izz=\"-0.004\"");
    let psd = dir.path().join("not_psd.urdf");
    fs::write(&psd, text).expect("write");
    let r = armgen(&[
        "check".as_ref(),
        psd.as_os_str(),
        "--states".as_ref(),
        "10".as_ref(),
        "--inertia".as_ref(),
        "accept".as_ref(),
    ]);
    assert!(!r.success && r.stderr.contains("not positive semidefinite"), "{}", r.stderr);
    // excite (and identify, through the same loader) take the option and print what it did.
    let traj = dir.path().join("traj.csv");
    let excite = |extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> =
            vec!["excite".as_ref(), file.as_os_str(), "--out".as_ref(), traj.as_os_str(), "--evaluations".as_ref()];
        args.push("5".as_ref());
        args.extend(extra.iter().map(|a| std::ffi::OsStr::new(*a)));
        armgen(&args)
    };
    let r = excite(&[]);
    assert!(!r.success && r.stderr.contains("--inertia balance"), "{}", r.stderr);
    let r = excite(&["--inertia", "balance"]);
    assert!(r.success && r.stderr.contains("warning: ") && r.stderr.contains("balanced to"), "{}", r.stderr);
}

#[test]
fn urdf_nan() {
    rejects(
        "nan_mass.urdf",
        Some((15, 20)),
        "link \"l2\" <mass>",
        &["value=\"nan\" contains nan: not a finite number"],
    );
}

#[test]
fn urdf_infinity() {
    rejects("inf_origin.urdf", Some((26, 18)), "joint \"j2\" <origin>", &["xyz=\"0 0 inf\" contains inf"]);
}

#[test]
fn urdf_not_a_number() {
    rejects("not_a_number.urdf", Some((26, 32)), "joint \"j2\" <origin>", &["\"half_pi\" is not a number"]);
}

#[test]
fn urdf_wrong_count() {
    rejects("wrong_count.urdf", Some((29, 16)), "joint \"j2\" <axis>", &["xyz=\"0 1\" has 2 numbers, expected 3"]);
}

// ---- DH tables ----

#[test]
fn dh_malformed_toml() {
    rejects("dh_malformed.toml", Some((27, 1)), "TOML", &["not well-formed", "missing comma between array elements"]);
}

#[test]
fn dh_missing_column() {
    rejects("dh_missing_column.toml", Some((17, 1)), "[[link]] #2 (\"l2\") key \"alpha\"", &["missing key \"alpha\""]);
}

#[test]
fn dh_no_rows() {
    rejects("dh_no_rows.toml", Some((1, 1)), "key \"link\"", &["missing key \"link\""]);
}

#[test]
fn dh_unknown_convention() {
    rejects("dh_unknown_convention.toml", Some((3, 1)), "key \"convention\"", &["unknown DH convention \"hayati\""]);
}

#[test]
fn dh_unknown_key() {
    let msg =
        rejects("dh_unknown_key.toml", Some((22, 1)), "[[link]] #2 (\"l2\") key \"aplha\"", &["unknown key \"aplha\""]);
    assert!(msg.contains("did you mean \"alpha\"?"), "{msg}");
}

#[test]
fn dh_inconsistent_length() {
    rejects(
        "dh_wrong_length.toml",
        Some((26, 7)),
        "[[link]] #2 (\"l2\") key \"com\"",
        &["com has 2 numbers, expected 3"],
    );
    rejects("dh_gravity_length.toml", Some((4, 11)), "key \"gravity\"", &["gravity has 2 numbers, expected 3"]);
}

#[test]
fn dh_wrong_type() {
    rejects(
        "dh_wrong_type.toml",
        Some((21, 5)),
        "[[link]] #2 (\"l2\") key \"a\"",
        &["expected f64, found string \"0.2 m\""],
    );
}

#[test]
fn dh_nan() {
    rejects("dh_nan.toml", Some((23, 5)), "[[link]] #2 (\"l2\") key \"d\"", &["d contains NaN: not a finite number"]);
}

#[test]
fn dh_unknown_joint_type() {
    rejects(
        "dh_unknown_type.toml",
        Some((20, 8)),
        "[[link]] #2 (\"l2\") key \"type\"",
        &["unknown joint type \"spherical\""],
    );
}

#[test]
fn dh_duplicate_name() {
    rejects(
        "dh_duplicate_name.toml",
        Some((18, 8)),
        "[[link]] #2 (\"l1\") key \"name\"",
        &["duplicate link name \"l1\", also row #1"],
    );
}

#[test]
fn dh_negative_mass() {
    rejects("dh_negative_mass.toml", Some((25, 8)), "[[link]] #2 (\"l2\") key \"mass\"", &["negative mass -0.5 kg"]);
}

#[test]
fn dh_inertia_triangle_inequality() {
    rejects(
        "dh_inertia_triangle.toml",
        Some((27, 11)),
        "[[link]] #2 (\"l2\") key \"inertia\"",
        &["violates the triangle inequality"],
    );
}

#[test]
fn dh_limits() {
    rejects(
        "dh_limits.toml",
        Some((29, 9)),
        "[[link]] #2 (\"l2\") key \"lower\"",
        &["lower limit -2 is not below upper limit -3"],
    );
}

#[test]
fn dh_negative_effort() {
    rejects(
        "dh_negative_effort.toml",
        Some((28, 10)),
        "[[link]] #2 (\"l2\") key \"effort\"",
        &["effort limit -5 is not positive"],
    );
}

#[test]
fn dh_too_many_dof() {
    rejects(
        "dh_too_many_dof.toml",
        None,
        "kinematic tree",
        &["the robot has 65 degrees of freedom, more than the limit of 64", "--max-dof 65"],
    );
}

// ---- drive train: URDF <dynamics>, DH drive keys, drive files ----

#[test]
fn urdf_negative_damping() {
    rejects("negative_damping.urdf", Some((31, 24)), "joint \"j2\" <dynamics>", &["damping=\"-0.1\" is negative"]);
    rejects("negative_friction.urdf", Some((31, 39)), "joint \"j2\" <dynamics>", &["friction=\"-0.2\" is negative"]);
}

#[test]
fn dh_drive_keys() {
    rejects(
        "dh_drive_velocity_scale.toml",
        Some((32, 18)),
        "[[link]] #2 (\"l2\") key \"velocity_scale\"",
        &["velocity_scale = -0.01 is not positive"],
    );
    rejects(
        "dh_drive_negative.toml",
        Some((31, 12)),
        "[[link]] #2 (\"l2\") key \"armature\"",
        &["armature = -0.002 is negative", "gear ratio squared"],
    );
}

/// The robot the drive-file fixtures are written for: joints "weld" (fixed), "j1", "j2".
fn drive_robot() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../codegen/tests/fixtures/ok/fixed_root_inertia.urdf")
}

/// `armgen <command> <drive robot> --drive <fixture>` for `generate`, `check` and `stats`: each
/// must fail with a message that starts with the drive file, `line:column` and `element`.
fn rejects_drive(name: &str, at: (u32, u32), element: &str, problem: &[&str]) {
    let drive = fixture(name);
    let robot = drive_robot();
    for command in ["generate", "check", "stats"] {
        let dir = scratch();
        let out = dir.path().join("out");
        let mut args: Vec<&std::ffi::OsStr> =
            vec![command.as_ref(), robot.as_os_str(), "--drive".as_ref(), drive.as_os_str()];
        if command == "generate" {
            args.extend(["--out".as_ref(), out.as_os_str()]);
        }
        let r = armgen(&args);
        assert!(!r.success, "{name} ({command}): accepted");
        assert!(!r.stderr.contains("panicked"), "{name}: panicked:\n{}", r.stderr);
        // (check names what it was checking first)
        let context = if command == "check" { format!("checking {}: ", robot.display()) } else { String::new() };
        let prefix = format!("error: {context}{}:{}:{}: {element}: ", drive.display(), at.0, at.1);
        assert!(r.stderr.starts_with(&prefix), "{name} ({command}): expected\n  {prefix}\ngot\n  {}", r.stderr);
        for p in problem {
            assert!(r.stderr.contains(p), "{name}: message lacks {p:?}:\n{}", r.stderr);
        }
        assert!(r.stderr.contains("\n  fix: "), "{name}: no fix:\n{}", r.stderr);
        assert!(!out.exists(), "{name}: the output folder was created");
    }
}

#[test]
fn drive_unknown_key() {
    rejects_drive(
        "drive_unknown_key.drive.toml",
        (8, 1),
        "[joint.j2] key \"friction\"",
        &["unknown key \"friction\"", "armature, viscous, coulomb, offset, velocity_scale", "its friction is coulomb"],
    );
    rejects_drive("drive_unknown_table.drive.toml", (2, 1), "key \"robot\"", &["unknown key \"robot\""]);
}

#[test]
fn drive_unknown_joint() {
    rejects_drive(
        "drive_unknown_joint.drive.toml",
        (5, 8),
        "[joint.elbow]",
        &["the robot has no joint \"elbow\"", "moving joints: j1, j2"],
    );
}

#[test]
fn drive_fixed_joint() {
    rejects_drive(
        "drive_fixed_joint.drive.toml",
        (2, 8),
        "[joint.weld]",
        &["joint \"weld\" is fixed: it has no drive"],
    );
}

#[test]
fn drive_bad_values() {
    rejects_drive("drive_negative.drive.toml", (4, 11), "[joint.j2] key \"coulomb\"", &["coulomb = -0.6 is negative"]);
    rejects_drive(
        "drive_nan.drive.toml",
        (3, 11),
        "[joint.j2] key \"viscous\"",
        &["viscous = NaN is not a finite number"],
    );
    rejects_drive(
        "drive_velocity_scale.drive.toml",
        (4, 18),
        "[joint.j1] key \"velocity_scale\"",
        &["velocity_scale = 0 is not positive"],
    );
    rejects_drive(
        "drive_wrong_type.drive.toml",
        (3, 12),
        "[joint.j1] key \"armature\"",
        &["expected a number, found string \"0.01 kg m2\""],
    );
    rejects_drive("drive_malformed.drive.toml", (2, 10), "TOML", &["not well-formed", "unclosed table"]);
}

#[test]
fn drive_file_next_to_the_robot_is_read_by_default() {
    // A broken <stem>.drive.toml next to the robot: read without --drive, so its error shows.
    let dir = scratch();
    let robot = dir.path().join("arm.urdf");
    fs::copy(drive_robot(), &robot).expect("copy");
    let drive = dir.path().join("arm.drive.toml");
    fs::copy(fixture("drive_negative.drive.toml"), &drive).expect("copy");
    let out = dir.path().join("out");
    let r = generate(&robot, &out);
    assert!(!r.success, "the default drive file was not read");
    assert!(r.stderr.starts_with(&format!("error: {}:4:11: ", drive.display())), "{}", r.stderr);
    // Without it (or with a good one) the robot generates.
    fs::write(&drive, "[joint.j1]\narmature = 0.01\n").expect("write");
    let r = generate(&robot, &out);
    assert!(r.success, "{}", r.stderr);
}

#[test]
fn missing_drive_file() {
    let dir = scratch();
    let out = dir.path().join("out");
    let drive = dir.path().join("nonexistent.drive.toml");
    let robot = drive_robot();
    let r = armgen(&[
        "generate".as_ref(),
        robot.as_os_str(),
        "--drive".as_ref(),
        drive.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(!r.success);
    assert!(r.stderr.starts_with(&format!("error: {}: drive file: does not exist", drive.display())), "{}", r.stderr);
    assert!(r.stderr.contains("\n  fix: "), "{}", r.stderr);
    assert!(!out.exists());
}

// ---- files and options ----

#[test]
fn input_not_utf8() {
    rejects(
        "not_utf8.urdf",
        Some((3, 38)),
        "robot file",
        &["not UTF-8 text: byte 137 (0xe9) does not start a valid UTF-8 character", "save the file as UTF-8"],
    );
}

/// `armgen generate <file>` must refuse `file` before reading it: `problem` is in the message.
fn refuses_input(file: &Path, problem: &str) {
    let dir = scratch();
    let out = dir.path().join("out");
    let t0 = std::time::Instant::now();
    let r = armgen(&["generate".as_ref(), file.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    let secs = t0.elapsed().as_secs_f64();
    assert!(!r.success, "{}: accepted", file.display());
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    let prefix = format!("error: {}: robot file: {problem}", file.display());
    assert!(r.stderr.starts_with(&prefix), "expected\n  {prefix}\ngot\n  {}", r.stderr);
    assert!(r.stderr.contains("\n  fix: "), "{}", r.stderr);
    assert!(secs < 10.0, "{}: took {secs:.1} s to refuse", file.display());
    assert!(!out.exists());
}

#[test]
fn input_device() {
    // /dev/zero reads without end: it must be refused as a device, not read (through a link
    // with a robot file's name, so that the extension is not what refuses it).
    let dir = scratch();
    let link = dir.path().join("zero.urdf");
    std::os::unix::fs::symlink("/dev/zero", &link).expect("symlink");
    refuses_input(&link, "is a character device, not a regular file");
}

#[test]
fn input_folder() {
    let dir = scratch();
    let folder = dir.path().join("robot.urdf");
    fs::create_dir(&folder).expect("mkdir");
    refuses_input(&folder, "is a folder, not a regular file");
}

#[test]
fn input_fifo() {
    // Opening a FIFO for reading blocks until a writer appears; armgen must not wait for one.
    let dir = scratch();
    let fifo = dir.path().join("robot.urdf");
    let ok = Command::new("mkfifo").arg(&fifo).status().map(|s| s.success()).unwrap_or(false);
    if !ok {
        eprintln!("mkfifo not available: FIFO case not run");
        return;
    }
    refuses_input(&fifo, "is a FIFO (named pipe), not a regular file");
}

#[test]
fn input_too_large() {
    // A sparse file one byte over the limit: refused from its size, before reading.
    let dir = scratch();
    let big = dir.path().join("big.urdf");
    let f = fs::File::create(&big).expect("create");
    f.set_len(armgen::front::MAX_INPUT_BYTES + 1).expect("set_len");
    refuses_input(&big, "is 64.0 MiB, larger than the input limit of 64.0 MiB");
}

#[test]
fn unknown_file_type() {
    rejects("bad.xacro", None, "file name", &["unknown robot file type \".xacro\""]);
}

#[test]
fn missing_input_file() {
    let dir = scratch();
    let out = dir.path().join("out");
    let file = dir.path().join("nonexistent.urdf");
    let r = armgen(&["generate".as_ref(), file.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert!(!r.success);
    assert!(r.stderr.starts_with(&format!("error: {}: cannot read the file", file.display())), "{}", r.stderr);
    assert!(r.stderr.contains("\n  fix: "), "{}", r.stderr);
    assert!(!out.exists());
}

#[test]
fn bad_gravity_option() {
    let dir = scratch();
    let out = dir.path().join("out");
    let file = good_robot(dir.path());
    let r = armgen(&[
        "generate".as_ref(),
        file.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--gravity=0,nan,0".as_ref(),
    ]);
    assert!(!r.success);
    assert!(r.stderr.starts_with("error: --gravity: \"0,nan,0\" is not three finite numbers\n  fix: "), "{}", r.stderr);
    assert!(!out.exists());
}

// ---- output paths ----

/// A valid robot (the fixtures' base) in `dir`.
fn good_robot(dir: &Path) -> PathBuf {
    let text = fs::read_to_string(fixture("negative_mass.urdf")).expect("fixture").replace("-0.5", "0.5");
    let p = dir.join("two.urdf");
    fs::write(&p, text).expect("write");
    p
}

fn generate(robot: &Path, out: &Path) -> Run {
    armgen(&["generate".as_ref(), robot.as_os_str(), "--out".as_ref(), out.as_os_str()])
}

#[test]
fn output_folder_is_a_file() {
    let dir = scratch();
    let robot = good_robot(dir.path());
    let out = dir.path().join("out");
    fs::write(&out, "not a folder").expect("write");
    let r = generate(&robot, &out);
    assert!(!r.success);
    assert!(r.stderr.starts_with(&format!("error: {}: cannot write: ", out.display())), "{}", r.stderr);
    assert!(r.stderr.contains("\n  fix: "), "{}", r.stderr);
    assert_eq!(fs::read_to_string(&out).expect("read"), "not a folder");
}

#[test]
fn output_folder_below_a_file() {
    let dir = scratch();
    let robot = good_robot(dir.path());
    fs::write(dir.path().join("file"), "x").expect("write");
    let out = dir.path().join("file").join("gen");
    let r = generate(&robot, &out);
    assert!(!r.success);
    assert!(r.stderr.starts_with(&format!("error: {}: cannot write: ", out.display())), "{}", r.stderr);
}

#[test]
fn output_folder_in_the_way_of_a_file_writes_nothing() {
    // A folder where one output file should go: the write must fail before any file appears.
    let dir = scratch();
    let robot = good_robot(dir.path());
    let out = dir.path().join("out");
    fs::create_dir_all(out.join("two.rs")).expect("mkdir");
    let before = snapshot(&out);
    let r = generate(&robot, &out);
    assert!(!r.success);
    assert!(r.stderr.starts_with(&format!("error: {}: cannot write: ", out.join("two.rs").display())), "{}", r.stderr);
    assert_eq!(snapshot(&out), before, "files appeared or changed in {}", out.display());
}

#[test]
fn output_folder_not_writable() {
    let dir = scratch();
    let robot = good_robot(dir.path());
    let parent = dir.path().join("ro");
    fs::create_dir(&parent).expect("mkdir");
    let mut perms = fs::metadata(&parent).expect("meta").permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perms, 0o555);
    fs::set_permissions(&parent, perms).expect("chmod");
    // root ignores permission bits: then use a folder the kernel refuses (sysfs) instead.
    let probe = parent.join("probe");
    let out = if fs::create_dir(&probe).is_ok() {
        fs::remove_dir(&probe).expect("rmdir");
        PathBuf::from("/sys/armgen-test-not-writable")
    } else {
        parent.join("out")
    };
    let r = generate(&robot, &out);
    assert!(!r.success);
    assert!(r.stderr.starts_with(&format!("error: {}: cannot write: ", out.display())), "{}", r.stderr);
    assert!(!out.exists());
}

#[test]
fn bad_input_leaves_existing_output_untouched() {
    let dir = scratch();
    let robot = good_robot(dir.path());
    let out = dir.path().join("out");
    let r = generate(&robot, &out);
    assert!(r.success, "{}", r.stderr);
    let before = snapshot(&out);
    assert!(before.len() >= 3, "expected at least two.h, two.c, two.rs: {} files", before.len());
    // Same robot name, now broken: nothing may be rewritten.
    let text = fs::read_to_string(&robot).expect("read").replace("<mass value=\"0.5\"/>", "<mass value=\"-0.5\"/>");
    fs::write(&robot, text).expect("write");
    std::thread::sleep(std::time::Duration::from_millis(20));
    let r = generate(&robot, &out);
    assert!(!r.success);
    assert!(r.stderr.contains("negative mass"), "{}", r.stderr);
    assert_eq!(snapshot(&out), before);
}

#[test]
fn urdf_singular_mass_matrix() {
    // A point mass on the axis of the joint that moves it: mass, but no inertia about the axis.
    rejects(
        "point_mass_on_axis.urdf",
        Some((25, 3)),
        "joint \"j2\"",
        &["the mass matrix is singular", "no inertia about its axis"],
    );
}
