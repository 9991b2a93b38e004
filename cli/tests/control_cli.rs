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

/// A fresh temporary folder (removed when dropped) named after the test.
fn temp(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("armgen-control-cli-{name}-")).tempdir().unwrap()
}

#[test]
fn bad_spec_fails_and_writes_nothing() {
    let tmp = temp("bad");
    let dir = tmp.path();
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
    let tmp = temp("ok");
    let dir = tmp.path();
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

/// `generate --runtime-params` writes the controllers (it used to drop them without a word), with
/// θ in their state and `set_params`, and `--check` validates them at the file's and a perturbed θ.
#[test]
fn runtime_params_generates_and_checks_the_controllers() {
    let tmp = temp("rtparams");
    let dir = tmp.path();
    let o = armgen(&[
        "generate",
        "urdf/planar2.toml",
        "--runtime-params",
        "--lang",
        "c",
        "--check",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    let h = std::fs::read_to_string(dir.join("planar2_control.h")).unwrap();
    assert!(h.contains("int planar2_hofa_set_params(planar2_hofa_state *state, const double theta[PLANAR2_NBASE]);"));
    for row in ["hofa command vs reference law (perturbed θ)", "ct command vs reference law (perturbed θ)"] {
        assert!(stdout.contains(row), "{row} missing:\n{stdout}");
    }
}

/// The runtime's rlib and the folder of its dependencies, from this test binary's build.
fn runtime_rlib() -> (PathBuf, PathBuf) {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap().to_path_buf();
    let mut rlibs: Vec<PathBuf> = std::fs::read_dir(&deps)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.starts_with("libarmgen_runtime-") && n.ends_with(".rlib")
        })
        .collect();
    rlibs.sort_by_key(|p| std::fs::metadata(p).and_then(|m| m.modified()).ok());
    (rlibs.pop().expect("the runtime rlib is built with this test"), deps)
}

/// `[momentum_observer] gain` emits `<name>_control::momentum_observer` in the generated Rust:
/// it compiles under rustc with warnings as errors and, stepped over a sequence of states and
/// torques, gives the estimate of the interpreted kernel (armgen::control::momentum::Observer,
/// itself checked against the reference dynamics in tests/simulate.rs) to 1e-12 relative.
#[test]
fn momentum_observer_is_generated_in_rust() {
    let tmp = temp("momentum");
    let dir = tmp.path();
    let spec = dir.join("mo.control.toml");
    std::fs::write(
        &spec,
        "dt = 0.001\ntorque_limits = false\n[momentum_observer]\ngain = [50.0, 40.0, 30.0, 60.0, 20.0, 10.0]\n",
    )
    .unwrap();
    let out = dir.join("out");
    let o = armgen(&[
        "generate",
        "urdf/sagittarius.toml",
        "--controller",
        spec.to_str().unwrap(),
        "--lang",
        "rust",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(said.contains("momentum observer: K_o"), "{said}");
    let state = |k: usize| {
        let t = k as f64 * 0.013;
        let q: [f64; 6] = std::array::from_fn(|i| 0.3 * (t + i as f64).sin() + 0.1 * i as f64);
        let qd: [f64; 6] = std::array::from_fn(|i| 0.3 * (t + i as f64).cos());
        let tau: [f64; 6] = std::array::from_fn(|i| (2.0 * t + 0.5 * i as f64).sin() * (6 - i) as f64);
        (q, qd, tau)
    };
    let main = dir.join("main.rs");
    std::fs::write(
        &main,
        format!(
            "#![deny(warnings)]\n#![allow(dead_code)]\ninclude!({:?});\nfn main() {{\n    use sagittarius_control::momentum_observer as mo;\n    \
             let mut s = mo::init();\n    for k in 0..40usize {{\n        let t = k as f64 * 0.013;\n        \
             let q: [f64; 6] = core::array::from_fn(|i| 0.3 * (t + i as f64).sin() + 0.1 * i as f64);\n        \
             let qd: [f64; 6] = core::array::from_fn(|i| 0.3 * (t + i as f64).cos());\n        \
             let tau: [f64; 6] = core::array::from_fn(|i| (2.0 * t + 0.5 * i as f64).sin() * (6 - i) as f64);\n        \
             let mut r = [0.0; 6];\n        assert!(mo::step(&mut s, &q, &qd, &tau, &mut r));\n        \
             println!(\"{{}}\", r.iter().map(|x| format!(\"{{x:e}}\")).collect::<Vec<_>>().join(\" \"));\n    }}\n}}\n",
            out.join("sagittarius_control.rs").to_str().unwrap()
        ),
    )
    .unwrap();
    let (rlib, deps) = runtime_rlib();
    let bin = dir.join("mo");
    let c = Command::new("rustc")
        .args(["--edition", "2021", "-O"])
        .arg("-L")
        .arg(format!("dependency={}", deps.display()))
        .arg("--extern")
        .arg(format!("armgen_runtime={}", rlib.display()))
        .arg("-o")
        .arg(&bin)
        .arg(&main)
        .output()
        .unwrap();
    assert!(c.status.success(), "rustc: {}", String::from_utf8_lossy(&c.stderr));
    let run = Command::new(&bin).output().unwrap();
    assert!(run.status.success());
    let text = String::from_utf8(run.stdout).unwrap();
    let robot = armgen::Config::new(root().join("urdf/sagittarius.toml")).load().unwrap();
    let mut obs =
        armgen::control::momentum::Observer::new(&robot.model, &[50.0, 40.0, 30.0, 60.0, 20.0, 10.0], 1e-3).unwrap();
    let mut worst: f64 = 0.0;
    let mut lines = 0;
    for (k, line) in text.lines().enumerate() {
        let (q, qd, tau) = state(k);
        let want = obs.step(&q, &qd, &tau).to_vec();
        let got: Vec<f64> = line.split(' ').map(|x| x.parse().unwrap()).collect();
        for (g, w) in got.iter().zip(&want) {
            worst = armgen_runtime::compare::nan_max(worst, (g - w).abs() / w.abs().max(1.0));
        }
        lines += 1;
    }
    eprintln!("generated Rust momentum observer vs interpreted kernel: worst relative difference {worst:.2e}");
    assert_eq!(lines, 40);
    assert!(worst < 1e-12, "{worst:e}");
}
