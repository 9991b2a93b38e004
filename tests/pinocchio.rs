//! The numeric reference against Pinocchio (`tests/pinocchio/cross_check.py`, pin as pinned in
//! `.ci/pip-requirements.txt`) on every bundled URDF (generated/bundled.toml), each loaded as
//! written by both:
//!
//! * the mass matrix with a random armature (`model.armature`, crba) and forward dynamics (aba)
//!   and inverse dynamics (rnea) with the same armature, friction zero (Pinocchio's algorithms
//!   have none);
//! * the reference's regressor against `computeJointTorqueRegressor`, and its standard
//!   parameters against `inertias[j].toDynamicParameters()`: Pinocchio's joint frame of a URDF
//!   joint is the URDF child link frame (the joint origin, axes not re-aligned), and its body is
//!   the child link with the links welded to it by fixed joints, as in the reference, so the two
//!   compare column for column once Pinocchio's joints are matched to ours by name;
//! * what Pinocchio and MuJoCo do with a URDF's `<dynamics damping friction>` (the README's
//!   drive-train notes): Pinocchio's parser reads them into `model.damping` and
//!   `model.friction`, which its rnea and aba ignore; MuJoCo reads damping as a passive force
//!   −damping·q̇ and friction as `frictionloss`, a dry-friction constraint row per joint.
//!
//! Needs python3 with pinocchio and mujoco (`pip install -r .ci/pip-requirements.txt`): the test
//! fails, saying so, when they are missing. A robot Pinocchio cannot load is skipped with a note
//! (at least the arms must load).

use armgen_runtime::compare::rel_err;
use armgen_runtime::reference::Model as Reference;
use armgen_tests::{bundled, root};
use nalgebra::DVector;
use rand::{Rng, SeedableRng};
use std::collections::HashMap;
use std::io::Write;
use std::process::{Command, Stdio};

const TOL: f64 = 1e-10;
const STATES: usize = 20;

/// Runs the Python side on `job` (JSON) and returns its output lines, split into tag and numbers.
fn python(job: &str) -> Vec<(String, Vec<f64>, String)> {
    let script = root().join("tests/pinocchio/cross_check.py");
    let mut child = match Command::new("python3")
        .arg(&script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
    {
        Ok(c) => c,
        Err(e) => panic!(
            "cannot run python3 ({e}): this test needs Python 3 with pinocchio and mujoco \
             (`pip install -r .ci/pip-requirements.txt`; CI installs them)"
        ),
    };
    child.stdin.take().expect("stdin").write_all(job.as_bytes()).expect("write the job");
    let out = child.wait_with_output().expect("python3 output");
    assert!(
        out.status.success(),
        "{} failed ({}):\n{}",
        script.display(),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| {
            let (tag, rest) = l.split_once(' ').unwrap_or((l, ""));
            let numbers = rest.split_whitespace().map(|t| t.parse::<f64>().unwrap_or(f64::NAN)).collect();
            (tag.to_string(), numbers, rest.to_string())
        })
        .collect()
}

fn json_numbers(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", items.join(","))
}

#[test]
fn reference_matches_pinocchio_on_the_bundled_urdfs() {
    let mut compared = Vec::new();
    let mut skipped = Vec::new();
    let mut worst: HashMap<&str, f64> = HashMap::new();
    for entry in bundled().into_iter().filter(|e| e.file.ends_with(".urdf")) {
        let path = root().join(&entry.file);
        let opts = armgen::front::LoadOptions::default();
        let mut model = Reference::new(&armgen::front::as_written_reference(&path, &opts).expect("bundled robot"))
            .expect("reference");
        let n = model.dof();
        let names = model.joint_names();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(14);
        // Armature on, friction off (Pinocchio's algorithms have no friction).
        let mut drives = model.drives();
        for d in &mut drives {
            *d = armgen_runtime::reference::Drive { armature: rng.random_range(0.0..0.1), ..Default::default() };
        }
        model.set_drives(&drives);
        let armature: Vec<f64> = drives.iter().map(|d| d.armature).collect();
        let mut states = Vec::new();
        for _ in 0..STATES {
            let mut v = |s: f64| DVector::from_fn(n, |_, _| rng.random_range(-s..s));
            states.push((v(3.0), v(2.0), v(5.0), v(10.0)));
        }
        let state_json: Vec<String> = states
            .iter()
            .map(|(q, qd, qdd, tau)| {
                format!(
                    "{{\"q\":{},\"qd\":{},\"qdd\":{},\"tau\":{}}}",
                    json_numbers(q.as_slice()),
                    json_numbers(qd.as_slice()),
                    json_numbers(qdd.as_slice()),
                    json_numbers(tau.as_slice())
                )
            })
            .collect();
        let quoted: Vec<String> = names.iter().map(|s| format!("{s:?}")).collect();
        let job = format!(
            "{{\"urdf\":{:?},\"gravity\":{},\"joints\":[{}],\"armature\":{},\"states\":[{}]}}",
            path.display().to_string(),
            json_numbers(model.gravity().as_slice()),
            quoted.join(","),
            json_numbers(&armature),
            state_json.join(",")
        );
        let lines = python(&job);
        if let Some((_, _, why)) = lines.iter().find(|(t, _, _)| t == "SKIP") {
            skipped.push(format!("{}: {why}", entry.file));
            continue;
        }
        let get =
            |tag: &str| -> Vec<&Vec<f64>> { lines.iter().filter(|(t, _, _)| t == tag).map(|(_, v, _)| v).collect() };
        let mut note = |what: &'static str, e: f64| {
            assert!(e <= TOL, "{}: {what} differs from Pinocchio by {e:e} (relative)", entry.file);
            let w = worst.entry(what).or_insert(0.0);
            *w = w.max(e);
        };
        let pi = model.standard_parameters();
        let params = get("PARAMS");
        assert_eq!(params.len(), 1, "{}: no PARAMS line", entry.file);
        note("standard parameters", rel_err(&pi.as_slice()[..10 * n], params[0], 1e-12));
        let (m, aba, rnea, y) = (get("M"), get("ABA"), get("RNEA"), get("Y"));
        assert_eq!((m.len(), aba.len(), rnea.len(), y.len()), (STATES, STATES, STATES, STATES), "{}", entry.file);
        for (s, (q, qd, qdd, tau)) in states.iter().enumerate() {
            // nalgebra is column-major; Pinocchio's lines are row-major (M is symmetric anyway).
            let ours_m = model.mass_matrix(q).transpose();
            note("M with armature (crba)", rel_err(ours_m.as_slice(), m[s], 1e-12));
            note("FD with armature (aba)", rel_err(model.forward_dynamics(q, qd, tau).as_slice(), aba[s], 1e-12));
            note("ID with armature (rnea)", rel_err(model.inverse_dynamics(q, qd, qdd).as_slice(), rnea[s], 1e-12));
            let ours_y = model.regressor(q, qd, qdd).columns(0, 10 * n).transpose();
            note("regressor (computeJointTorqueRegressor)", rel_err(ours_y.as_slice(), y[s], 1e-12));
        }
        compared.push(format!("{} ({n} DOF)", entry.file));
    }
    println!("compared with Pinocchio: {}", compared.join(", "));
    for s in &skipped {
        println!("skipped (Pinocchio cannot load it): {s}");
    }
    let mut rows: Vec<_> = worst.into_iter().collect();
    rows.sort_by(|a, b| a.0.cmp(b.0));
    for (what, e) in rows {
        println!("  worst {what:42} {e:.1e}");
    }
    for arm in ["panda.urdf", "ur5.urdf", "sagittarius.urdf"] {
        assert!(compared.iter().any(|c| c.contains(arm)), "{arm} was not compared (skipped: {skipped:?})");
    }
}

#[test]
fn what_pinocchio_and_mujoco_do_with_urdf_dynamics() {
    // features.urdf has <dynamics> with damping only, friction only and both.
    let path = root().join("urdf/features.urdf");
    let lines = python(&format!("{{\"mode\":\"behaviour\",\"urdf\":{:?}}}", path.display().to_string()));
    let get = |tag: &str| lines.iter().find(|(t, _, _)| t == tag).map(|(_, v, _)| v.clone()).expect(tag);
    // Pinocchio stores damping and friction but its rnea and aba do not use them.
    assert_eq!(get("PIN_DAMPING_IGNORED"), vec![0.0]);
    // Both read the numbers armgen reads (damping = viscous, friction = Coulomb).
    let desc = armgen::front::load(&path).expect("features");
    let reference = Reference::new(&desc.to_reference()).expect("reference");
    let viscous: Vec<f64> = reference.drives().iter().map(|d| d.viscous).collect();
    let coulomb: Vec<f64> = reference.drives().iter().map(|d| d.coulomb).collect();
    // (their dof order may differ from ours: compare as sorted lists)
    let sorted = |mut v: Vec<f64>| {
        v.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        v
    };
    let (viscous, coulomb) = (sorted(viscous), sorted(coulomb));
    assert!(viscous.iter().any(|&v| v > 0.0) && coulomb.iter().any(|&v| v > 0.0));
    // Pinocchio's URDF parser reads the same numbers into model.damping and model.friction.
    assert_eq!(sorted(get("PIN_DAMPING")), viscous, "Pinocchio's model.damping");
    assert_eq!(sorted(get("PIN_FRICTION")), coulomb, "Pinocchio's model.friction");
    assert_eq!(sorted(get("MJ_DAMPING")), viscous, "MuJoCo's dof_damping");
    assert_eq!(sorted(get("MJ_FRICTIONLOSS")), coulomb, "MuJoCo's dof_frictionloss");
    // Damping is a passive force −damping·q̇; frictionloss one dry-friction constraint row per dof.
    assert!(get("MJ_PASSIVE")[0] <= 1e-12, "qfrc_passive is not -damping * qvel");
    let rows = get("MJ_FRICTION_ROWS");
    assert!(rows[1] > 0.0 && rows[0] == rows[1], "friction rows {rows:?}");
    // Both add the armature to M's diagonal, as armgen does; Pinocchio's crba ignores damping and
    // friction.
    assert!(get("MJ_ARMATURE")[0] <= 1e-12, "MuJoCo's armature is not M's diagonal");
    assert_eq!(get("PIN_CRBA_IGNORES"), vec![0.0]);
}
