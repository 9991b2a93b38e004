//! MuJoCo as a second outside reference for the MJCF front end: for every MJCF fixture (the
//! Menagerie arms in `mjcf/` and the feature files in `codegen/tests/fixtures/mjcf/`), MuJoCo's
//! own joint-space inertia (`mj_fullM`, armature included), bias forces (`qfrc_bias` = C q̇ + G),
//! gravity forces and inverse dynamics (`mj_inverse` with constraints, springs and dampers
//! disabled) on random states, computed by `tests/mujoco/check.py` with the `mujoco` Python
//! package, against
//! - the numeric reference (`Description::to_reference`) of what armgen read, and
//! - the functions armgen generated for it (the printed unit, interpreted as `armgen check`
//!   does),
//!
//! to 1e-9 of each quantity's scale. MuJoCo's `qpos` is armgen's q (`ref` folded into the joint
//! origins), so the states are passed unchanged. The drive train is compared as data (armature,
//! damping, frictionloss per joint); the armature is added to the reference's and the generated
//! M here (the rigid-body functions leave it out); `armature_in_generated_functions` compares
//! the generated M with the armature built in once the generator adds it.
//!
//! python3 with `mujoco` is required (CI installs it, `.ci/pip-requirements.txt`): without it the
//! tests fail with a message saying so.

use armgen::desc::{Description, Drive};
use armgen::front::LoadOptions;
use armgen::ir::schedule::Function;
use armgen_runtime::compare::MaxError;
use armgen_runtime::reference::Model as Reference;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Tolerance relative to each quantity's scale (its largest entry on the state).
const TOL: f64 = 1e-9;
/// Random states per fixture.
const STATES: usize = 40;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every MJCF fixture: the Menagerie arms and the feature files (not the included parts).
fn fixtures() -> Vec<PathBuf> {
    let mut v = Vec::new();
    for dir in ["mjcf", "codegen/tests/fixtures/mjcf"] {
        for e in std::fs::read_dir(root().join(dir)).expect("fixture folder") {
            let p = e.expect("entry").path();
            if p.extension().is_some_and(|x| x == "xml") {
                v.push(p);
            }
        }
    }
    v.sort();
    assert!(v.len() >= 10, "MJCF fixtures missing: {v:?}");
    v
}

struct State {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

/// MuJoCo's numbers for one model.
#[derive(Default)]
struct MuJoCo {
    names: Vec<String>,
    armature: Vec<f64>,
    damping: Vec<f64>,
    frictionloss: Vec<f64>,
    mass: f64,
    m: Vec<Vec<f64>>,
    bias: Vec<Vec<f64>>,
    gravity: Vec<Vec<f64>>,
    id: Vec<Vec<f64>>,
}

fn mujoco(model: &Path, states: &[State]) -> MuJoCo {
    // One file per call: the tests run in parallel threads on the same models.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let file = std::env::temp_dir().join(format!(
        "armgen-mujoco-{}-{}-{}.txt",
        std::process::id(),
        CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        model.file_stem().and_then(|s| s.to_str()).unwrap_or("model")
    ));
    let text: String = states
        .iter()
        .map(|s| {
            let all: Vec<String> = s.q.iter().chain(&s.qd).chain(&s.qdd).map(|x| format!("{x:?}")).collect();
            all.join(" ") + "\n"
        })
        .collect();
    std::fs::write(&file, text).expect("write states");
    let script = root().join("tests/mujoco/check.py");
    let out = Command::new("python3").arg(&script).arg(model).arg(&file).output();
    let _ = std::fs::remove_file(&file);
    let out = out.unwrap_or_else(|e| {
        panic!("cannot run python3 ({e}): the MuJoCo cross-check needs python3 with the mujoco package (pip install -r .ci/pip-requirements.txt)")
    });
    let stderr = String::from_utf8_lossy(&out.stderr);
    if stderr.contains("No module named") {
        panic!("python3 has no mujoco module: pip install -r .ci/pip-requirements.txt\n{stderr}");
    }
    assert!(out.status.success(), "{} failed on {}:\n{stderr}", script.display(), model.display());
    let mut r = MuJoCo::default();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let mut it = line.split_whitespace();
        let key = it.next().unwrap_or("");
        let rest: Vec<&str> = it.collect();
        let nums = || rest.iter().map(|t| t.parse::<f64>().expect("number")).collect::<Vec<f64>>();
        match key {
            "names" => r.names = rest.iter().map(|s| s.to_string()).collect(),
            "armature" => r.armature = nums(),
            "damping" => r.damping = nums(),
            "frictionloss" => r.frictionloss = nums(),
            "mass" => r.mass = nums()[0],
            "M" => r.m.push(nums()),
            "bias" => r.bias.push(nums()),
            "gravity" => r.gravity.push(nums()),
            "id" => r.id.push(nums()),
            _ => panic!("unexpected line from check.py: {line}"),
        }
    }
    assert_eq!(r.m.len(), states.len(), "check.py returned {} states of {}", r.m.len(), states.len());
    r
}

/// Random states: q inside the limits (else in [−π, π]), q̇ in [−2, 2], q̈ in [−5, 5].
fn states(desc: &Description, seed: u64) -> Vec<State> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let moving: Vec<_> = desc.joints.iter().filter(|j| j.kind.is_actuated()).collect();
    (0..STATES)
        .map(|_| {
            let q = moving
                .iter()
                .map(|j| match (j.limits.lower, j.limits.upper) {
                    (Some(lo), Some(hi)) => rng.random_range(lo..hi),
                    _ => rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
                })
                .collect();
            let qd = moving.iter().map(|_| rng.random_range(-2.0..2.0)).collect();
            let qdd = moving.iter().map(|_| rng.random_range(-5.0..5.0)).collect();
            State { q, qd, qdd }
        })
        .collect()
}

fn load(path: &Path) -> Description {
    armgen::front::load_with(path, &LoadOptions::default().exact(true))
        .unwrap_or_else(|e| panic!("armgen cannot read {}:\n{e}", path.display()))
}

fn without_drive(desc: &Description) -> Description {
    let mut d = desc.clone();
    for j in &mut d.joints {
        j.drive = Drive::default();
    }
    d
}

fn armature(desc: &Description) -> Vec<f64> {
    desc.joints.iter().filter(|j| j.kind.is_actuated()).map(|j| j.drive.armature).collect()
}

/// Row-major M plus diag(armature).
fn plus_armature(m: &[f64], arm: &[f64]) -> Vec<f64> {
    let n = arm.len();
    let mut m = m.to_vec();
    for (i, a) in arm.iter().enumerate() {
        m[i * n + i] += a;
    }
    m
}

fn row_major(a: &DMatrix<f64>) -> Vec<f64> {
    a.transpose().as_slice().to_vec()
}

fn function<'a>(out: &'a armgen::Output, name: &str) -> &'a Function {
    out.unit.functions.iter().find(|f| f.name == name).unwrap_or_else(|| panic!("no generated {name}"))
}

/// Largest relative errors of M, bias, gravity and ID against MuJoCo, and a line for the log.
struct Errors {
    rows: [(&'static str, MaxError); 4],
}

impl Errors {
    fn new() -> Self {
        Errors {
            rows: [
                ("M", MaxError::new()),
                ("bias", MaxError::new()),
                ("gravity", MaxError::new()),
                ("ID", MaxError::new()),
            ],
        }
    }
    fn assert(&self, what: &str, file: &Path) {
        let line: Vec<String> = self.rows.iter().map(|(n, e)| format!("{n} {:.1e}", e.rel)).collect();
        println!("{:<18} {what:<10} {}", file.file_name().unwrap().to_string_lossy(), line.join("  "));
        for (n, e) in &self.rows {
            assert!(
                e.within(TOL),
                "{}: {what} {n} differs from MuJoCo by {:.3e} relative (abs {:.3e})",
                file.display(),
                e.rel,
                e.abs
            );
        }
    }
}

#[test]
fn reference_and_generated_functions_match_mujoco() {
    for (k, path) in fixtures().iter().enumerate() {
        let desc = load(path);
        let arm = armature(&desc);
        let st = states(&desc, 0x6d6a6366 + k as u64);
        let mj = mujoco(path, &st);

        // The same joints in the same order, and the same drive-train data.
        let bare = without_drive(&desc);
        let reference = Reference::new(&bare.to_reference()).expect("reference");
        let names = reference.joint_names();
        let same_order = names.len() == mj.names.len() && names.iter().zip(&mj.names).all(|(a, b)| b == "?" || a == b);
        assert!(same_order, "{}: joint order {names:?} against MuJoCo's {:?}", path.display(), mj.names);
        let moving: Vec<_> = desc.joints.iter().filter(|j| j.kind.is_actuated()).collect();
        for (i, j) in moving.iter().enumerate() {
            let same = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
            assert!(same(j.drive.armature, mj.armature[i]), "{}: {} armature", path.display(), j.name);
            assert!(same(j.drive.viscous, mj.damping[i]), "{}: {} damping", path.display(), j.name);
            assert!(same(j.drive.coulomb, mj.frictionloss[i]), "{}: {} frictionloss", path.display(), j.name);
        }
        let fixed = desc.fixed_to_world();
        let mass: f64 = desc.links.iter().zip(&fixed).filter(|(_, f)| !**f).map(|(l, _)| l.mass).sum();
        assert!(
            (mass - mj.mass).abs() <= 1e-12 * mj.mass,
            "{}: moving mass {mass} against MuJoCo's {}",
            path.display(),
            mj.mass
        );

        // The numeric reference of what armgen read (drive zeroed: the armature is added here).
        let mut e = Errors::new();
        for (s, i) in st.iter().zip(0..) {
            let (q, qd, qdd) =
                (DVector::from_vec(s.q.clone()), DVector::from_vec(s.qd.clone()), DVector::from_vec(s.qdd.clone()));
            e.rows[0].1.add(&plus_armature(&row_major(&reference.mass_matrix(&q)), &arm), &mj.m[i]);
            e.rows[1].1.add(reference.bias_torque(&q, &qd).as_slice(), &mj.bias[i]);
            e.rows[2].1.add(reference.gravity_torque(&q).as_slice(), &mj.gravity[i]);
            let tau = reference.inverse_dynamics(&q, &qd, &qdd)
                + DVector::from_iterator(arm.len(), arm.iter().zip(&s.qdd).map(|(a, x)| a * x));
            e.rows[3].1.add(tau.as_slice(), &mj.id[i]);
        }
        e.assert("reference", path);

        // The generated functions (from the drive-free description, so the armature is added
        // once, here, whatever the generator does with the drive train).
        let out = armgen::Config::from_description(bare).exact(true).generate().expect("generate");
        let (fm, fc, fg, fid) = (
            function(&out, "mass_matrix"),
            function(&out, "coriolis_matrix"),
            function(&out, "gravity"),
            function(&out, "inverse_dynamics"),
        );
        let n = arm.len();
        let mut e = Errors::new();
        for (s, i) in st.iter().zip(0..) {
            e.rows[0].1.add(&plus_armature(&fm.run(&[&s.q])[0], &arm), &mj.m[i]);
            let c = DMatrix::from_row_slice(n, n, &fc.run(&[&s.q, &s.qd])[0]);
            let g = DVector::from_vec(fg.run(&[&s.q])[0].clone());
            e.rows[1].1.add((c * DVector::from_vec(s.qd.clone()) + &g).as_slice(), &mj.bias[i]);
            e.rows[2].1.add(g.as_slice(), &mj.gravity[i]);
            let tau: Vec<f64> = fid.run(&[&s.q, &s.qd, &s.qdd])[0]
                .iter()
                .zip(arm.iter().zip(&s.qdd))
                .map(|(t, (a, x))| t + a * x)
                .collect();
            e.rows[3].1.add(&tau, &mj.id[i]);
        }
        e.assert("generated", path);
    }
}

/// `armgen check` (the identities and the reference agreement of the emitted unit) passes on
/// every MJCF fixture, loaded as the CLI loads it (snapping on).
#[test]
fn armgen_check_passes_on_every_mjcf_fixture() {
    for path in fixtures() {
        let out = armgen::Config::new(&path).generate().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let (report, _) = armgen::check::check(&out, 200).expect("check");
        assert!(report.passed(), "{}:\n{report}", path.display());
    }
}

/// The drive train's armature in the generated M and in the reference's M, against MuJoCo's
/// M (which includes it), and the inverse dynamics at zero velocity (where no friction model
/// acts): M(q) q̈ + G(q) with the armature in M.
#[test]
fn armature_in_generated_functions() {
    for (k, path) in fixtures().iter().enumerate() {
        let desc = load(path);
        let mut st = states(&desc, 0x61726d + k as u64);
        for s in &mut st {
            s.qd.iter_mut().for_each(|x| *x = 0.0);
        }
        let mj = mujoco(path, &st);
        let reference = Reference::new(&desc.to_reference()).expect("reference");
        let out = armgen::Config::new(path).exact(true).generate().expect("generate");
        let (fm, fid) = (function(&out, "mass_matrix"), function(&out, "inverse_dynamics"));
        let (mut em, mut eid, mut erm) = (MaxError::new(), MaxError::new(), MaxError::new());
        for (s, i) in st.iter().zip(0..) {
            em.add(&fm.run(&[&s.q])[0], &mj.m[i]);
            eid.add(&fid.run(&[&s.q, &s.qd, &s.qdd])[0], &mj.id[i]);
            erm.add(&row_major(&reference.mass_matrix(&DVector::from_vec(s.q.clone()))), &mj.m[i]);
        }
        println!(
            "{}: generated M {:.1e}, ID at rest {:.1e}, reference M {:.1e}",
            path.display(),
            em.rel,
            eid.rel,
            erm.rel
        );
        assert!(em.within(TOL) && eid.within(TOL) && erm.within(TOL), "{}: armature not in M", path.display());
    }
}
