//! The command line fails cleanly and bounds its resources: special files in the output folder,
//! concurrent runs into one folder, interrupts while writing, usage errors, and arguments whose
//! cost has no bound.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn armgen(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_armgen")).args(args).current_dir(root()).output().unwrap()
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

fn temporaries(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|it| it.map(|e| e.unwrap().path()).filter(|p| p.to_string_lossy().contains("armgen-tmp")).collect())
        .unwrap_or_default()
}

#[cfg(unix)]
#[test]
fn a_fifo_in_the_output_folder_is_refused_not_waited_on() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("planar2.h");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    let t0 = Instant::now();
    let o = armgen(&["generate", "urdf/planar2.urdf", "--no-controller", "--out", dir.path().to_str().unwrap()]);
    assert!(t0.elapsed() < Duration::from_secs(60));
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(1), "{msg}");
    assert!(msg.contains("planar2.h") && msg.contains("special file"), "{msg}");
    assert!(!dir.path().join("planar2.c").exists(), "nothing is written when one file cannot be");
    assert!(temporaries(dir.path()).is_empty());
}

/// Runs into one folder at the same time, with different gravity (so their files differ): the
/// folder always holds the complete set of one run (header, source and Rust of the same gravity).
#[test]
fn concurrent_runs_into_one_folder_leave_one_complete_set() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    for round in 0..4 {
        let children: Vec<_> = ["0,0,-9.81", "0,0,-1.5", "0,-2,0"]
            .iter()
            .map(|g| {
                Command::new(env!("CARGO_BIN_EXE_armgen"))
                    .args(["generate", "urdf/panda.urdf", "--no-controller", "--gravity", g, "--out", out])
                    .current_dir(root())
                    .stdout(Stdio::null())
                    .stderr(Stdio::null())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for mut c in children {
            assert!(c.wait().unwrap().success());
        }
        let banner = |name: &str| {
            let t = std::fs::read_to_string(dir.path().join(name)).unwrap();
            t.lines().find(|l| l.contains("@generated")).unwrap().split("gravity").nth(1).unwrap().to_string()
        };
        let (h, c, rs) = (banner("panda.h"), banner("panda.c"), banner("panda.rs"));
        assert!(h == c && c == rs, "round {round}: a mixed set: {h} / {c} / {rs}");
        assert!(temporaries(dir.path()).is_empty(), "round {round}: {:?}", temporaries(dir.path()));
    }
}

/// SIGTERM or SIGINT at any moment of a run leaves no temporary file, and the folder holds the
/// old set or the new one.
#[cfg(unix)]
#[test]
fn an_interrupted_run_leaves_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    // A first, complete run.
    assert!(armgen(&["generate", "urdf/quadruped_a1.urdf", "--no-controller", "--out", out]).status.success());
    let before = std::fs::read_to_string(dir.path().join("a1.c")).ok();
    let mut delays_ms = vec![0u64, 2, 5, 10, 20, 40, 60, 80, 100, 150, 200, 300];
    delays_ms.extend((0..12).map(|k| 320 + 40 * k));
    for (k, &ms) in delays_ms.iter().enumerate() {
        let g = if k % 2 == 0 { "0,0,-9.81" } else { "0,0,-3" };
        let mut child = Command::new(env!("CARGO_BIN_EXE_armgen"))
            .args(["generate", "urdf/quadruped_a1.urdf", "--no-controller", "--gravity", g, "--out", out])
            .current_dir(root())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(ms));
        let sig = if k % 2 == 0 { libc::SIGTERM } else { libc::SIGINT };
        // SAFETY: signalling our own child.
        unsafe { libc::kill(child.id() as i32, sig) };
        let _ = child.wait().unwrap();
        assert!(temporaries(dir.path()).is_empty(), "signal after {ms} ms: {:?}", temporaries(dir.path()));
        let (h, c) = (
            std::fs::read_to_string(dir.path().join("a1.h")).unwrap(),
            std::fs::read_to_string(dir.path().join("a1.c")).unwrap(),
        );
        let gravity = |t: &str| t.lines().find(|l| l.contains("@generated")).map(str::to_string);
        assert_eq!(gravity(&h), gravity(&c), "signal after {ms} ms: mixed set");
    }
    assert!(before.is_some());
}

#[test]
fn usage_errors_exit_with_status_1() {
    let o = armgen(&["generate"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let o = armgen(&["no-such-command"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let o = armgen(&["--help"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
}

#[test]
fn check_on_zero_states_is_an_error() {
    let o = armgen(&["check", "urdf/planar2.urdf", "--states", "0", "--no-c"]);
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(1), "{msg}");
    assert!(msg.contains("--states") && msg.contains("fix:"), "{msg}");
}

#[cfg(feature = "simulate")]
#[test]
fn simulate_bounds_its_arguments() {
    for args in [&["--dt", "1e-12"][..], &["--duration", "600", "--dt", "0.0001"], &["--dt", "nan"]] {
        let dir = tempfile::tempdir().unwrap();
        let mut all = vec!["simulate", "--out", dir.path().to_str().unwrap()];
        all.extend_from_slice(args);
        let t0 = Instant::now();
        let o = armgen(&all);
        let msg = text(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {msg}");
        assert!(msg.contains("fix:"), "{args:?}: {msg}");
        assert!(t0.elapsed() < Duration::from_secs(30), "{args:?} was not refused up front");
    }
}

/// The finite-difference rows of `check` (Ṁ = C + Cᵀ, G = ∇V) allow for the finite
/// differences' own error, which grows with the number of terms summed: a valid robot with 200
/// fixed links hanging off each moving body passes.
#[test]
fn finite_difference_rows_scale_with_the_robot() {
    let base = std::fs::read_to_string(root().join("urdf/planar2.urdf")).unwrap();
    let mut extra = String::new();
    for body in ["link1", "link2"] {
        for k in 0..200 {
            let x = 0.01 * k as f64;
            extra.push_str(&format!(
                "  <link name=\"{body}_f{k}\">\n    <inertial>\n      <origin xyz=\"{x} 0.03 -0.02\"/>\n      \
                 <mass value=\"0.013\"/>\n      <inertia ixx=\"1e-5\" ixy=\"0\" ixz=\"0\" iyy=\"1e-5\" iyz=\"0\" izz=\"1e-5\"/>\n    \
                 </inertial>\n  </link>\n  <joint name=\"{body}_fix{k}\" type=\"fixed\">\n    <parent link=\"{body}\"/>\n    \
                 <child link=\"{body}_f{k}\"/>\n    <origin xyz=\"0.1 0.2 {x}\" rpy=\"0.3 0.1 {x}\"/>\n  </joint>\n"
            ));
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let robot = dir.path().join("many_fixed.urdf");
    std::fs::write(&robot, base.replace("</robot>", &format!("{extra}</robot>"))).unwrap();
    let o = armgen(&["check", robot.to_str().unwrap(), "--states", "200", "--no-c"]);
    let msg = text(&o);
    assert!(o.status.success(), "{msg}");
    assert!(msg.contains("G = grad V (finite differences)") && msg.contains("Mdot = C + C^T"), "{msg}");
}
