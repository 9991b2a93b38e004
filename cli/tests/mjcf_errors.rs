//! The bad-input table's MJCF rows: the real `armgen` binary on small bad MJCF files
//! (`codegen/tests/fixtures/mjcf/bad/`). Every test checks that the process exits non-zero
//! without panicking, that the message starts with `error: FILE:LINE:COLUMN: ELEMENT: `, names
//! the problem and gives a fix, and that no output folder is created. Also: the MJCF arms go
//! through `generate`, `check` and `stats`.

use std::path::{Path, PathBuf};
use std::process::Command;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../codegen/tests/fixtures/mjcf/bad").join(name)
}

struct Run {
    success: bool,
    stdout: String,
    stderr: String,
}

fn armgen(args: &[&std::ffi::OsStr]) -> Run {
    let out =
        Command::new(env!("CARGO_BIN_EXE_armgen")).args(args).env("RUST_BACKTRACE", "0").output().expect("run armgen");
    Run {
        success: out.status.success(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

fn rejects(name: &str, at: (u32, u32), element: &str, problem: &[&str]) {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let file = fixture(name);
    let r = armgen(&["generate".as_ref(), file.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert!(!r.success, "{name}: armgen accepted the bad input");
    assert!(!r.stderr.contains("panicked"), "{name}: armgen panicked:\n{}", r.stderr);
    let prefix = format!("error: {}:{}:{}: {element}: ", file.display(), at.0, at.1);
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
}

#[test]
fn mjcf_malformed_xml() {
    rejects("not_xml.xml", (4, 3), "XML", &["not well-formed", "expected 'body' tag, not 'worldbody'"]);
}

#[test]
fn mjcf_bad_number() {
    rejects("bad_number.xml", (3, 27), "body \"arm\"", &["pos=\"0 0 O.1\"", "\"O.1\" is not a number"]);
}

#[test]
fn mjcf_free_joint() {
    rejects("free_joint.xml", (4, 7), "joint \"float\"", &["free joints are not supported", "remove the free joint"]);
}

#[test]
fn mjcf_ball_joint() {
    rejects("ball_joint.xml", (4, 7), "joint \"shoulder\"", &["ball joints are not supported", "three hinges"]);
}

#[test]
fn mjcf_mesh_geom_inertia() {
    rejects("mesh_inertia.xml", (8, 19), "body \"arm\" <geom>", &["mesh geom's inertia is not computed", "<inertial"]);
}

#[test]
fn mjcf_unknown_class() {
    rejects("unknown_class.xml", (9, 37), "joint \"shoulder\"", &["class \"amr\" is not defined"]);
}

#[test]
fn mjcf_include_cycle() {
    rejects("include_cycle.xml", (2, 18), "<include file=\"include_cycle.xml\">", &["includes itself"]);
}

#[test]
fn mjcf_include_missing() {
    rejects(
        "include_missing.xml",
        (2, 18),
        "<include file=\"no_such_file.xml\">",
        &["cannot read", "no_such_file.xml"],
    );
}

#[test]
fn mjcf_negative_mass() {
    rejects("negative_mass.xml", (5, 7), "link \"arm\"", &["negative mass -1 kg"]);
}

#[test]
fn mjcf_bad_range() {
    rejects(
        "bad_range.xml",
        (4, 37),
        "joint \"shoulder\"",
        &["range=\"90 -90\"", "lower limit is not below the upper"],
    );
}

#[test]
fn mjcf_no_inertia() {
    rejects("no_inertia.xml", (5, 7), "joint \"shoulder\"", &["zero mass and inertia"]);
}

#[test]
fn mjcf_misspelt_attribute() {
    rejects("misspelt_attribute.xml", (4, 37), "<joint>", &["unknown attribute rnage=\"-1 1\"", "did you mean range="]);
}

#[test]
fn mjcf_unknown_element() {
    rejects("unknown_element.xml", (6, 7), "<bodyy>", &["unknown element <bodyy> in <body>", "did you mean <body>?"]);
}

#[test]
fn mjcf_motor_unknown_joint() {
    rejects("motor_unknown_joint.xml", (9, 19), "<motor>", &["joint=\"nope\" names no joint", "shoulder"]);
}

#[test]
fn mjcf_huge_mass() {
    rejects("huge_mass.xml", (5, 7), "link \"arm\"", &["mass 1e308 kg is beyond the bound of 1e6 kg", "in kg"]);
}

#[test]
fn mjcf_doctype() {
    rejects("doctype.xml", (1, 1), "XML", &["not well-formed", "MJCF files do not use one"]);
}

/// Every bad MJCF fixture has a row above (a new fixture without one fails here).
#[test]
fn every_bad_mjcf_fixture_has_a_row() {
    let this = include_str!("mjcf_errors.rs");
    for e in std::fs::read_dir(fixture("")).expect("bad fixtures") {
        let name = e.expect("entry").file_name().to_string_lossy().into_owned();
        assert!(this.contains(&format!("\"{name}\",")), "{name} has no row in cli/tests/mjcf_errors.rs");
    }
}

/// The Menagerie arms go through the commands: generate (C and Rust), check, stats.
#[test]
fn mjcf_arms_generate_check_and_stats() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = tempfile::tempdir().expect("temp dir");
    for (file, name) in [("mjcf/panda.xml", "panda"), ("mjcf/ur5e.xml", "ur5e"), ("mjcf/xarm7.xml", "xarm7_nohand")] {
        let path = root.join(file);
        let out = dir.path().join(name);
        let r = armgen(&["generate".as_ref(), path.as_os_str(), "--out".as_ref(), out.as_os_str()]);
        assert!(r.success, "{file}: generate failed:\n{}", r.stderr);
        for ext in ["h", "c", "rs"] {
            assert!(
                out.join(format!("{name}.{ext}")).is_file(),
                "{file}: no {name}.{ext} in {:?}",
                std::fs::read_dir(&out).map(|d| d.count())
            );
        }
        let r = armgen(&["check".as_ref(), path.as_os_str(), "--states".as_ref(), "100".as_ref()]);
        assert!(r.success, "{file}: check failed:\n{}\n{}", r.stdout, r.stderr);
        let r = armgen(&["stats".as_ref(), path.as_os_str()]);
        assert!(r.success, "{file}: stats failed:\n{}", r.stderr);
    }
}
