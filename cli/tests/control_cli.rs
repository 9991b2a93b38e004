//! The `armgen` command line with controllers: a bad spec fails with the key named and writes
//! nothing; a spec next to the robot file is found; without one, the default is used and said so.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn armgen(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_armgen")).args(args).current_dir(root()).output().unwrap()
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("armgen-control-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn bad_spec_fails_and_writes_nothing() {
    let dir = temp("bad");
    let spec = dir.join("bad.control.toml");
    let text = std::fs::read_to_string(root().join("urdf/sagittarius.control.toml")).unwrap();
    std::fs::write(&spec, text.replace("c = 1.0", "c = -1.0")).unwrap();
    let out = dir.join("out");
    let o = armgen(&[
        "generate",
        "urdf/sagittarius.toml",
        "--controller",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        stderr.contains("bad.control.toml") && stderr.contains("key `observer.c`") && stderr.contains("fix:"),
        "{stderr}"
    );
    assert!(!out.exists(), "output was written despite the error");
}

#[test]
fn spec_next_to_the_robot_is_used_and_default_otherwise() {
    let dir = temp("ok");
    let out = dir.join("out");
    let o = armgen(&["generate", "urdf/sagittarius.toml", "--out", out.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("sagittarius.control.toml (found next to the robot file)"), "{stdout}");
    assert!(stdout.contains("hofa_step"), "{stdout}");
    for f in ["sagittarius_control.h", "sagittarius_control.c", "sagittarius_control.rs"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // A robot without a spec: the default, announced.
    let out2 = dir.join("out2");
    let o = armgen(&["generate", "urdf/panda.urdf", "--lang", "c", "--out", out2.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("using the default controller"), "{stdout}");
    assert!(stdout.contains("no controller spec: using the default"), "{stdout}");
    assert!(out2.join("panda_control.c").is_file());
    // --no-controller: dynamics only.
    let out3 = dir.join("out3");
    let o = armgen(&["generate", "urdf/panda.urdf", "--no-controller", "--out", out3.to_str().unwrap()]);
    assert!(o.status.success());
    assert!(out3.join("panda.rs").is_file() && !out3.join("panda_control.rs").exists());
}

#[test]
fn check_with_controller_validates_the_laws() {
    let o = armgen(&[
        "check",
        "urdf/sagittarius.toml",
        "--states",
        "50",
        "--no-c",
        "--controller",
        "urdf/sagittarius.control.toml",
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    for law in ["hofa command", "hofa observer", "ct command", "pd command", "backstepping command"] {
        assert!(stdout.contains(law), "{law} missing:\n{stdout}");
    }
}
