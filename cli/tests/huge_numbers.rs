//! Huge but finite numbers in every input are refused with the file, the element and the fix,
//! by every command, before anything is written: the bounds of `armgen::desc::bounds`, checked
//! once after the drive file is applied (docs/inputs.md). Small planar2 variants; seconds.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn armgen(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_armgen"))
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .current_dir(root())
        .output()
        .expect("run armgen")
}

/// planar2.urdf with `from` replaced by `to` (once), written into `dir`.
fn variant(dir: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("urdf/planar2.urdf")).expect("planar2");
    assert!(text.contains(from), "planar2.urdf has no {from:?}");
    let p = dir.join(name);
    std::fs::write(&p, text.replacen(from, to, 1)).expect("write");
    p
}

/// `armgen <args> ROBOT [--out DIR]` fails without a panic, with a message containing every
/// `want`, a fix, and no output folder.
fn refused(cmd: &str, robot: &Path, extra: &[&str], want: &[&str]) {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let mut args: Vec<&std::ffi::OsStr> = vec![cmd.as_ref(), robot.as_os_str()];
    args.extend(extra.iter().map(|a| std::ffi::OsStr::new(*a)));
    let out_file = out.join("x.csv");
    match cmd {
        "generate" => args.extend([std::ffi::OsStr::new("--out"), out.as_os_str()]),
        "excite" => args.extend([std::ffi::OsStr::new("--out"), out_file.as_os_str()]),
        _ => {}
    }
    let r = armgen(&args);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success(), "{cmd} {}: accepted", robot.display());
    assert_eq!(r.status.code(), Some(1), "{cmd} {}: exit status {:?}\n{err}", robot.display(), r.status);
    assert!(!err.contains("panicked"), "{cmd}: panicked:\n{err}");
    for w in want {
        assert!(err.contains(w), "{cmd} {}: message lacks {w:?}:\n{err}", robot.display());
    }
    assert!(err.contains("\n  fix: "), "{cmd}: no fix:\n{err}");
    assert!(!out.exists(), "{cmd}: output written");
}

/// A finite limit beyond the bounds constrains nothing: exporters write unlimited joints so
/// (SDF and Gazebo: ±1e16). It is taken as no limit with a warning naming the file and the joint,
/// in URDF, MJCF (a slide) and by every command that loads the robot.
#[test]
fn huge_joint_limits_are_taken_as_no_limit() {
    let dir = tempfile::tempdir().expect("temp dir");
    let p = variant(
        dir.path(),
        "limits.urdf",
        r#"lower="-3.1415926535897931" upper="3.1415926535897931""#,
        r#"lower="-1e308" upper="1e16""#,
    );
    let mjcf = root().join("codegen/tests/fixtures/mjcf/huge_slide_range.xml");
    for (robot, joint, want) in [
        (&p, "joint1", "lower position limit -1e308 rad, upper position limit 1e16 rad"),
        (&mjcf, "rail", "lower position limit -1e308 m, upper position limit 1e308 m"),
    ] {
        for cmd in ["generate", "check", "stats"] {
            let out = dir.path().join(format!("out-{cmd}"));
            let mut args: Vec<&std::ffi::OsStr> = vec![cmd.as_ref(), robot.as_os_str()];
            if cmd == "generate" {
                args.extend([std::ffi::OsStr::new("--no-controller"), "--out".as_ref(), out.as_os_str()]);
            }
            if cmd == "check" {
                args.extend(["--states", "20"].map(std::ffi::OsStr::new));
            }
            let r = armgen(&args);
            let err = String::from_utf8_lossy(&r.stderr);
            assert!(r.status.success(), "{cmd} {}: refused\n{err}", robot.display());
            let line = format!(
                "{}: joint \"{joint}\": {want} beyond what armgen takes as a limit: taken as no limit",
                robot.display()
            );
            assert!(err.contains(&line), "{cmd} {}: no warning {line:?}:\n{err}", robot.display());
        }
    }
}

#[test]
fn huge_masses_origins_and_damping_are_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let origin = variant(
        dir.path(),
        "origin.urdf",
        r#"<origin xyz="1.0 0 0" rpy="0 0 0"/>"#,
        r#"<origin xyz="1e308 0 0" rpy="0 0 0"/>"#,
    );
    refused(
        "generate",
        &origin,
        &[],
        &["origin.urdf:81:3: joint \"joint2\"", "origin coordinate 1e308 m is beyond the bound of 1e4 m"],
    );
    let damping = variant(
        dir.path(),
        "damping.urdf",
        r#"<origin xyz="1.0 0 0" rpy="0 0 0"/>"#,
        r#"<origin xyz="1.0 0 0" rpy="0 0 0"/><dynamics damping="1e308"/>"#,
    );
    refused(
        "generate",
        &damping,
        &[],
        &["damping.urdf:81:3: joint \"joint2\"", "viscous = 1e308 is beyond the bound of 1e9"],
    );
    refused("check", &damping, &[], &["viscous = 1e308"]);
    let rpy = variant(
        dir.path(),
        "rpy.urdf",
        r#"<origin xyz="1.0 0 0" rpy="0 0 0"/>"#,
        r#"<origin xyz="1.0 0 0" rpy="0 0 1e200"/>"#,
    );
    refused(
        "generate",
        &rpy,
        &[],
        &["rpy.urdf:81:3: joint \"joint2\": an angle of 1e200 rad is beyond the bound of 1e4 rad"],
    );
}

#[test]
fn huge_gravity_is_refused() {
    let p = root().join("urdf/planar2.urdf");
    for cmd in ["generate", "check"] {
        refused(
            cmd,
            &p,
            &["--gravity", "1e200,0,0"],
            &["--gravity: gravity [1e200, 0, 0] has a magnitude beyond 1e4 m/s²"],
        );
    }
}

/// A drive file's value passes the same bounds as the robot file's own, and the error names the
/// drive file, line:column, the joint and the key.
#[test]
fn a_huge_drive_value_is_refused_like_the_robot_files() {
    let dir = tempfile::tempdir().expect("temp dir");
    let drive = dir.path().join("big.drive.toml");
    std::fs::write(&drive, "[joint.joint1]\narmature = 1e308\n").expect("write");
    let p = root().join("urdf/planar2.urdf");
    let d = drive.to_str().expect("utf-8 path");
    let want = format!("{d}:2:12: [joint.joint1] key \"armature\": armature = 1e308 is beyond the bound of 1e9");
    for cmd in ["generate", "check", "excite"] {
        refused(cmd, &p, &["--drive", d], &[&want]);
    }
}
