//! The identification loop on data no one tuned: a "true" arm (the bundled sagittarius URDF with
//! every body's mass, centre of mass and inertia perturbed by up to ±30%, physically valid, plus
//! armature, viscous and Coulomb friction) simulated by the numeric reference along an
//! `armgen excite` trajectory, 1% RMS torque noise (seeded); `armgen identify` from the nominal
//! robot file; the robot file it writes, loaded again through the library's front end, must
//! reproduce the true arm's inverse dynamics on a *different* trajectory. Also the error paths of
//! the CSV reader.

use armgen_runtime::reference::Model;
use nalgebra::{DVector, Matrix3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn armgen(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_armgen")).args(args).output().expect("run armgen")
}

fn ok(args: &[&str]) -> String {
    let out = armgen(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "armgen {args:?} failed:\n{stderr}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn reference(path: &Path) -> Model {
    armgen::Config::new(path).load().expect("load").reference().expect("reference")
}

/// A trajectory CSV of `armgen excite`: times and per sample q, q̇, q̈.
fn read_traj(path: &Path, n: usize) -> Vec<(f64, [DVector<f64>; 3])> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            assert_eq!(v.len(), 1 + 3 * n);
            let s = |k: usize| DVector::from_column_slice(&v[1 + k * n..1 + (k + 1) * n]);
            (v[0], [s(0), s(1), s(2)])
        })
        .collect()
}

/// The true arm: every body perturbed (mass ×[0.7, 1.3], each CoM coordinate by up to ±30% of
/// max(|c|, 2 cm), principal moments ×[0.7, 1.3] kept physical, principal axes turned by up to
/// 0.3 rad) and a drive train per joint.
fn true_arm(nominal: &Model, seed: u64) -> (Model, DVector<f64>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut pi = nominal.standard_parameters();
    let n = nominal.dof();
    for k in 0..n {
        let p: Vec<f64> = pi.rows(10 * k, 10).iter().copied().collect();
        let m = p[0];
        if m <= 0.0 {
            continue; // a massless body stays massless
        }
        let c = Vector3::new(p[1], p[2], p[3]) / m;
        let io = Matrix3::new(p[4], p[5], p[7], p[5], p[6], p[8], p[7], p[8], p[9]);
        let ic = io - (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
        let m2 = m * rng.random_range(0.7..1.3);
        let c2 = c.map(|x| x + 0.3 * x.abs().max(0.02) * rng.random_range(-1.0..1.0));
        let eig = ic.symmetric_eigen();
        let ev = loop {
            let e = eig.eigenvalues.map(|v| v * rng.random_range(0.7..1.3));
            if e[0] + e[1] > e[2] && e[1] + e[2] > e[0] && e[0] + e[2] > e[1] {
                break e;
            }
        };
        let turn = Rotation3::new(Vector3::new(
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.3..0.3),
        ));
        let axes = turn.matrix() * eig.eigenvectors;
        let ic2 = axes * Matrix3::from_diagonal(&ev) * axes.transpose();
        let io2 = ic2 + (Matrix3::identity() * c2.norm_squared() - c2 * c2.transpose()) * m2;
        let h = c2 * m2;
        let q = [m2, h.x, h.y, h.z, io2[(0, 0)], io2[(0, 1)], io2[(1, 1)], io2[(0, 2)], io2[(1, 2)], io2[(2, 2)]];
        pi.rows_mut(10 * k, 10).copy_from_slice(&q);
    }
    for k in 0..n {
        let at = 10 * n + 4 * k;
        pi[at] = rng.random_range(0.002..0.01); // armature, kg m²
        pi[at + 1] = rng.random_range(0.05..0.3); // viscous, N m s/rad
        pi[at + 2] = rng.random_range(0.05..0.3); // Coulomb, N m
        pi[at + 3] = 0.0;
    }
    (nominal.with_parameters(&pi), pi)
}

/// Gaussian samples (Box–Muller) from a seeded generator.
fn gauss(rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Relative RMS error of `model`'s inverse dynamics against `truth` along `traj` (all joints).
fn id_error(model: &Model, truth: &Model, traj: &[(f64, [DVector<f64>; 3])]) -> f64 {
    let (mut e, mut s) = (0.0, 0.0);
    for (_, [q, qd, qdd]) in traj {
        let a = model.inverse_dynamics(q, qd, qdd);
        let b = truth.inverse_dynamics(q, qd, qdd);
        e += (a - &b).norm_squared();
        s += b.norm_squared();
    }
    (e / s).sqrt()
}

/// The measurement CSV of `truth` along `traj` with 1% RMS noise per joint; `derivatives`
/// keeps the qd_ and qdd_ columns.
fn measurements(truth: &Model, traj: &[(f64, [DVector<f64>; 3])], seed: u64, derivatives: bool) -> String {
    measurements_with_noise(truth, traj, seed, derivatives, 0.01)
}

/// [`measurements`] with noise `noise` × RMS.
fn measurements_with_noise(
    truth: &Model,
    traj: &[(f64, [DVector<f64>; 3])],
    seed: u64,
    derivatives: bool,
    noise: f64,
) -> String {
    let joints = truth.joint_names();
    let n = joints.len();
    let tau: Vec<DVector<f64>> = traj.iter().map(|(_, [q, qd, qdd])| truth.inverse_dynamics(q, qd, qdd)).collect();
    let rms: Vec<f64> =
        (0..n).map(|j| (tau.iter().map(|t| t[j] * t[j]).sum::<f64>() / tau.len() as f64).sqrt()).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = String::from("t");
    let kinds: &[&str] = if derivatives { &["q", "qd", "qdd", "tau"] } else { &["q", "tau"] };
    for k in kinds {
        for j in &joints {
            let _ = write!(out, ",{k}_{j}");
        }
    }
    out.push('\n');
    for ((t, s), tau) in traj.iter().zip(&tau) {
        let _ = write!(out, "{t}");
        for k in kinds {
            for j in 0..n {
                let v = match *k {
                    "q" => s[0][j],
                    "qd" => s[1][j],
                    "qdd" => s[2][j],
                    _ => tau[j] + noise * rms[j] * gauss(&mut rng),
                };
                let _ = write!(out, ",{v}");
            }
        }
        out.push('\n');
    }
    out
}

/// `[[base]]` value and std_error of identified.toml.
fn base_table(path: &Path) -> Vec<(f64, f64)> {
    let t: toml::Table = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    t["base"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| (b["value"].as_float().unwrap(), b["std_error"].as_float().unwrap()))
        .collect()
}

/// What one loop gave.
struct Loop {
    dof: usize,
    nbase: usize,
    /// Relative RMS inverse-dynamics error on the validation trajectory: identified, nominal.
    e_id: f64,
    e_nom: f64,
    within1: usize,
    within3: usize,
    excite: String,
    identify: String,
}

/// The whole loop on `robot`; `evaluations` of the excitation optimiser.
fn identification_loop(robot: &Path, evaluations: usize) -> Loop {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let r = robot.to_str().unwrap();
    let stem = robot.file_stem().unwrap().to_str().unwrap().to_string();
    let traj_path = d.join("traj.csv");
    let val_path = d.join("val.csv");
    let ev = evaluations.to_string();
    let excite = ok(&["excite", r, "--out", traj_path.to_str().unwrap(), "--seed", "7", "--evaluations", &ev]);
    // The validation trajectory: another seed, another fundamental and harmonic count.
    ok(&[
        "excite",
        r,
        "--out",
        val_path.to_str().unwrap(),
        "--seed",
        "99",
        "--harmonics",
        "3",
        "--base-frequency",
        "0.2",
        "--duration",
        "5",
        "--dt",
        "0.01",
        "--evaluations",
        "100",
    ]);
    let nominal = reference(robot);
    let n = nominal.dof();
    let (truth, pi_true) = true_arm(&nominal, 2026);
    let traj = read_traj(&traj_path, n);
    let val = read_traj(&val_path, n);
    let data = d.join("data.csv");
    std::fs::write(&data, measurements(&truth, &traj, 5, true)).unwrap();
    let out_dir = d.join("id");
    let identify = ok(&["identify", r, data.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
    for f in ["identified.toml".to_string(), format!("{stem}.identified.drive.toml"), "report.md".into()] {
        assert!(out_dir.join(&f).is_file(), "{f} not written");
    }
    // ARMGEN_IDENTIFY_KEEP=DIR keeps the outputs (for the README's numbers and plot).
    if let Some(keep) = std::env::var_os("ARMGEN_IDENTIFY_KEEP") {
        let keep = PathBuf::from(keep).join(&stem);
        std::fs::create_dir_all(&keep).unwrap();
        for e in std::fs::read_dir(&out_dir).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), keep.join(e.file_name())).unwrap();
        }
        for f in [&data, &traj_path, &val_path] {
            std::fs::copy(f, keep.join(f.file_name().unwrap())).unwrap();
        }
    }
    // The identified robot file (its drive file found beside it, as `generate` finds it); an
    // input without write-back (MJCF) through the consistent standard parameters.
    let ext = robot.extension().unwrap().to_str().unwrap();
    let written = out_dir.join(format!("{stem}.identified.{ext}"));
    let identified = if ext == "xml" {
        let t: toml::Table =
            toml::from_str(&std::fs::read_to_string(out_dir.join("identified.toml")).unwrap()).unwrap();
        let pi: Vec<f64> =
            t["standard"].as_array().unwrap().iter().map(|s| s["consistent"].as_float().unwrap()).collect();
        nominal.with_parameters(&DVector::from_vec(pi))
    } else {
        reference(&written)
    };
    let e_id = id_error(&identified, &truth, &val);
    let e_nom = id_error(&nominal, &truth, &val);
    if ext != "xml" {
        generated_base_parameters_are_the_consistent_ones(&written, &out_dir, &stem);
    }
    // Base parameters against the truth, in units of their reported standard errors.
    let robot_lib = armgen_cli::identify::robot::Robot::load(robot, None).unwrap();
    let theta_true = robot_lib.params.base_of(pi_true.as_slice());
    let base = base_table(&out_dir.join("identified.toml"));
    assert_eq!(base.len(), theta_true.len());
    let z: Vec<f64> = base.iter().zip(&theta_true).map(|((v, s), t)| (v - t).abs() / s).collect();
    let count = |k: f64| z.iter().filter(|z| (**z).partial_cmp(&k) == Some(std::cmp::Ordering::Less)).count();
    // The identified drive train is nonnegative where it must be (written by the consistent fit).
    assert!(identified.drives().iter().all(|d| d.armature >= 0.0 && d.viscous >= 0.0 && d.coulomb >= 0.0));
    Loop { dof: n, nbase: z.len(), e_id, e_nom, within1: count(1.0), within3: count(3.0), excite, identify }
}

/// `armgen generate <stem>.identified.<ext> --drive <stem>.identified.drive.toml` (the code
/// generator's own path from the file to π and θ) gives the consistent set's base parameters.
fn generated_base_parameters_are_the_consistent_ones(written: &Path, out_dir: &Path, stem: &str) {
    let gen = out_dir.join("gen");
    let drive = out_dir.join(format!("{stem}.identified.drive.toml"));
    ok(&[
        "generate",
        written.to_str().unwrap(),
        "--drive",
        drive.to_str().unwrap(),
        "--no-controller",
        "--functions",
        "dynamics,regressor",
        "--lang",
        "rust",
        "--name",
        "fitted",
        "--out",
        gen.to_str().unwrap(),
    ]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(gen.join("fitted_params.json")).unwrap()).unwrap();
    let t: toml::Table = toml::from_str(&std::fs::read_to_string(out_dir.join("identified.toml")).unwrap()).unwrap();
    let want: Vec<f64> = t["base"].as_array().unwrap().iter().map(|b| b["consistent"].as_float().unwrap()).collect();
    let got: Vec<f64> = json["base"].as_array().unwrap().iter().map(|b| b["value"].as_f64().unwrap()).collect();
    assert_eq!(got.len(), want.len());
    let scale = armgen_runtime::compare::max_abs(&want);
    for (b, (g, w)) in got.iter().zip(&want).enumerate() {
        assert!((g - w).abs() <= 1e-9 * scale, "base parameter {b}: generated {g}, identified {w}");
    }
}

#[test]
fn identification_loop_recovers_a_perturbed_arm() {
    let l = identification_loop(&root().join("urdf/sagittarius.urdf"), 5000);
    println!("{}{}", l.excite, l.identify);
    println!(
        "validation trajectory: inverse-dynamics error, identified {:.3}% of RMS torque, nominal {:.2}%",
        100.0 * l.e_id,
        100.0 * l.e_nom
    );
    println!("base parameters within 1 standard error: {}/{}, within 3: {}/{}", l.within1, l.nbase, l.within3, l.nbase);
    assert!(l.e_id < 0.02, "identified model error {:.3}% ≥ 2%", 100.0 * l.e_id);
    assert!(
        l.e_nom > 5.0 * l.e_id,
        "the nominal model ({}) is not clearly worse than the identified one ({})",
        l.e_nom,
        l.e_id
    );
    assert!(l.within3 as f64 >= 0.9 * l.nbase as f64, "only {} of {} within 3 standard errors", l.within3, l.nbase);
}

/// The loop on every bundled robot (`cargo test --release -p armgen-cli --test cli -- --ignored identify::identification_loop`):
/// prints the README's table.
#[test]
#[ignore = "minutes: every bundled robot"]
fn identification_loop_on_every_bundled_robot() {
    let only = std::env::var("ARMGEN_IDENTIFY_ONLY").ok();
    let robots = [
        "urdf/planar2.urdf",
        "urdf/planar2.toml",
        "urdf/sagittarius.toml",
        "urdf/sagittarius.urdf",
        "urdf/ur5.urdf",
        "urdf/panda.urdf",
        "urdf/panda.toml",
        "urdf/features.urdf",
        "urdf/quadruped_a1.urdf",
        "mjcf/ur5e.xml",
    ];
    let mut rows = Vec::new();
    for r in robots.into_iter().filter(|r| only.as_deref().is_none_or(|o| r.contains(o))) {
        let t0 = std::time::Instant::now();
        let l = identification_loop(&root().join(r), 5000);
        let cond =
            |s: &str| s.split("condition number ").nth(1).and_then(|x| x.split(' ').next()).unwrap_or("?").to_string();
        let start =
            l.excite.split("unoptimised start ").nth(1).and_then(|x| x.split(')').next()).unwrap_or("?").to_string();
        let row = format!(
            "| {r} | {} | {} | {} (start {start}) | {:.3}% | {:.2}% | {}/{} | {}/{} | {:.0} s |",
            l.dof,
            l.nbase,
            cond(&l.excite),
            100.0 * l.e_id,
            100.0 * l.e_nom,
            l.within1,
            l.nbase,
            l.within3,
            l.nbase,
            t0.elapsed().as_secs_f64()
        );
        println!("{row}");
        rows.push(row);
        assert!(l.e_id < 0.02, "{r}: identified model error {:.3}% ≥ 2%", 100.0 * l.e_id);
    }
    println!("| robot | DOF | base params | cond (excite) | ID error, identified | nominal | within 1 se | within 3 se | time |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        println!("{r}");
    }
}

#[test]
fn identification_without_velocities_filters_and_still_fits() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let robot = root().join("urdf/sagittarius.toml");
    let r = robot.to_str().unwrap();
    let traj_path = d.join("traj.csv");
    ok(&["excite", r, "--out", traj_path.to_str().unwrap(), "--seed", "3", "--evaluations", "300"]);
    let nominal = reference(&robot);
    let (truth, _) = true_arm(&nominal, 11);
    let traj = read_traj(&traj_path, nominal.dof());
    let data = d.join("data.csv");
    std::fs::write(&data, measurements(&truth, &traj, 6, false)).unwrap();
    let out_dir = d.join("id");
    println!("{}", ok(&["identify", r, data.to_str().unwrap(), "--out", out_dir.to_str().unwrap(), "--cutoff", "3"]));
    // A DH input gives a DH table, which loads with its drive file.
    let identified = reference(&out_dir.join("sagittarius.identified.toml"));
    let e_id = id_error(&identified, &truth, &traj);
    let e_nom = id_error(&nominal, &truth, &traj);
    println!("q only (filtered derivatives): identified {:.3}%, nominal {:.2}%", 100.0 * e_id, 100.0 * e_nom);
    assert!(e_id < 0.05, "identified model error {:.3}% ≥ 5% with filtered derivatives", 100.0 * e_id);
    assert!(e_nom > 2.0 * e_id);
}

/// Runs identify on `csv` and returns its stderr, asserting failure.
fn fails(csv: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("bad.csv");
    std::fs::write(&data, csv).unwrap();
    let robot = root().join("urdf/planar2.urdf");
    let out = armgen(&[
        "identify",
        robot.to_str().unwrap(),
        data.to_str().unwrap(),
        "--out",
        dir.path().join("o").to_str().unwrap(),
    ]);
    assert!(!out.status.success(), "identify accepted:\n{csv}");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(err.contains("bad.csv"), "error does not name the file: {err}");
    assert!(err.contains("fix"), "error gives no fix: {err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

fn planar_rows(rows: usize, f: impl Fn(usize) -> String) -> String {
    let joints = reference(&root().join("urdf/planar2.urdf")).joint_names();
    let mut s = format!("t,q_{0},q_{1},qd_{0},qd_{1},qdd_{0},qdd_{1},tau_{0},tau_{1}\n", joints[0], joints[1]);
    for i in 0..rows {
        s.push_str(&f(i));
        s.push('\n');
    }
    s
}

fn row(i: usize) -> String {
    let t = i as f64 * 0.01;
    format!("{t},{},{},{},{},{},{},1,2", t.sin(), t.cos(), t.cos(), -t.sin(), -t.sin(), -t.cos())
}

#[test]
fn identify_refuses_bad_data_with_row_column_and_fix() {
    let joints = reference(&root().join("urdf/planar2.urdf")).joint_names();
    // Missing joint column.
    let e = fails(&format!("t,q_{0},tau_{0}\n0,0,0\n", joints[0]));
    assert!(e.contains(&format!("q_{}", joints[1])) && e.contains("missing"), "{e}");
    // Non-monotonic time.
    let e = fails(&planar_rows(100, |i| if i == 50 { row(49) } else { row(i) }));
    assert!(e.contains("does not increase") && e.contains(":52:"), "{e}");
    // NaN rows are refused (and counted).
    let e =
        fails(&planar_rows(100, |i| if i == 10 || i == 20 { row(i).replacen(",1,2", ",nan,2", 1) } else { row(i) }));
    assert!(e.contains("NaN") && e.contains("2 row(s)") && e.contains(":12:"), "{e}");
    // An empty field too.
    let e = fails(&planar_rows(100, |i| if i == 30 { row(i).replacen(",1,2", ",,2", 1) } else { row(i) }));
    assert!(e.contains("tau_"), "{e}");
    // Too few samples for the base parameters.
    let e = fails(&planar_rows(3, row));
    assert!(e.contains("too few"), "{e}");
    // Not a number.
    let e = fails(&planar_rows(100, |i| if i == 5 { row(i).replacen(",1,2", ",one,2", 1) } else { row(i) }));
    assert!(e.contains("\"one\" is not a number"), "{e}");
    // A row with a missing field.
    let e = fails(&planar_rows(100, |i| if i == 7 { "0.07,1,2".into() } else { row(i) }));
    assert!(e.contains("3 fields"), "{e}");
    // Data that excite nothing (the arm at rest): the fit says so.
    let e = fails(&planar_rows(200, |i| format!("{},0,0,0,0,0,0,1,2", i as f64 * 0.01)));
    assert!(e.contains("do not excite"), "{e}");
}

#[test]
fn excite_is_deterministic_for_a_seed_and_within_the_limits() {
    for robot in
        ["urdf/ur5.urdf", "urdf/panda.urdf", "urdf/features.urdf", "urdf/quadruped_a1.urdf", "urdf/sagittarius.toml"]
    {
        let dir = tempfile::tempdir().unwrap();
        let robot = root().join(robot);
        let r = robot.to_str().unwrap();
        let a = dir.path().join("a.csv");
        let b = dir.path().join("b.csv");
        let run = |p: &Path| ok(&["excite", r, "--out", p.to_str().unwrap(), "--evaluations", "150", "--dt", "0.01"]);
        let sa = run(&a);
        run(&b);
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "{r}: same seed, different trajectory");
        assert!(sa.contains("condition number"), "{sa}");
        let checked = armgen::Config::new(&robot).load().unwrap();
        let n = checked.model.dof();
        let traj = read_traj(&a, n);
        for (k, body) in checked.model.bodies.iter().enumerate() {
            let (lo, hi, v) = (body.limits.lower, body.limits.upper, body.limits.velocity);
            let v = v.filter(|v| *v > 0.0).unwrap_or(2.0); // --max-velocity's default where none is given
            for (t, [q, qd, qdd]) in &traj {
                if let (Some(lo), Some(hi)) = (lo, hi) {
                    if lo < hi && !body.continuous {
                        assert!(
                            q[k] >= lo && q[k] <= hi,
                            "{r} joint {k} at t = {t}: q = {} outside [{lo}, {hi}]",
                            q[k]
                        );
                    }
                }
                assert!(qd[k].abs() <= v, "{r} joint {k} at t = {t}: |qd| = {} > {v}", qd[k]);
                assert!(qdd[k].abs() <= 10.0 + 1e-9, "{r} joint {k} at t = {t}: |qdd| = {}", qdd[k]);
            }
            // At rest at both ends (the default duration is one period).
            for s in [&traj[0].1, &traj[traj.len() - 1].1] {
                assert!(
                    s[1][k].abs() < 1e-9 && s[2][k].abs() < 1e-9,
                    "{r} joint {k} not at rest at an end: {:?}",
                    (s[1][k], s[2][k])
                );
            }
        }
    }
}

#[test]
fn excite_and_identify_bound_their_arguments() {
    let dir = tempfile::tempdir().unwrap();
    let robot = root().join("urdf/planar2.urdf");
    let out = dir.path().join("t.csv");
    let (r, o) = (robot.to_str().unwrap(), out.to_str().unwrap());
    for args in [
        &["--dt", "1e-12"][..],
        &["--duration", "1e9"],
        &["--dt", "nan"],
        &["--harmonics", "0"],
        &["--evaluations", "0"],
        &["--points", "1"],
        &["--base-frequency=-1"],
        &["--max-acceleration", "0"],
    ] {
        let mut all = vec!["excite", r, "--out", o];
        all.extend_from_slice(args);
        let t0 = std::time::Instant::now();
        let res = armgen(&all);
        let msg = String::from_utf8_lossy(&res.stderr).into_owned();
        assert_eq!(res.status.code(), Some(1), "{args:?}: {msg}");
        assert!(msg.contains("fix:") && !msg.contains("panicked"), "{args:?}: {msg}");
        assert!(t0.elapsed().as_secs() < 30, "{args:?} was not refused up front");
        assert!(!out.exists(), "{args:?} wrote a file");
    }
    let res = armgen(&["identify", r, o, "--out", dir.path().to_str().unwrap(), "--iterations", "0"]);
    assert_eq!(res.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&res.stderr).contains("--iterations"));
}

/// Noise-free data: the base parameters come out exact (to rounding), the consistent set too
/// (the true arm is consistent), with no numerical trouble from the vanishing residual.
#[test]
fn noise_free_data_give_the_true_base_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let robot = root().join("urdf/ur5.urdf");
    let r = robot.to_str().unwrap();
    let traj_path = d.join("traj.csv");
    ok(&["excite", r, "--out", traj_path.to_str().unwrap(), "--evaluations", "300", "--dt", "0.005"]);
    let nominal = reference(&robot);
    let (truth, pi_true) = true_arm(&nominal, 77);
    let traj = read_traj(&traj_path, nominal.dof());
    let data = d.join("data.csv");
    std::fs::write(&data, measurements_with_noise(&truth, &traj, 1, true, 0.0)).unwrap();
    let out_dir = d.join("id");
    println!("{}", ok(&["identify", r, data.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]));
    let robot_lib = armgen_cli::identify::robot::Robot::load(&robot, None).unwrap();
    let theta_true = robot_lib.params.base_of(pi_true.as_slice());
    let scale = armgen_runtime::compare::max_abs(&theta_true);
    let t: toml::Table = toml::from_str(&std::fs::read_to_string(out_dir.join("identified.toml")).unwrap()).unwrap();
    println!("{:?}", t["fit"]);
    assert!(t["fit"]["consistent_fit_weight"].as_float().unwrap() < 1.0, "the misfit weight was not capped");
    for (b, row) in t["base"].as_array().unwrap().iter().enumerate() {
        let (v, c) = (row["value"].as_float().unwrap(), row["consistent"].as_float().unwrap());
        assert!((v - theta_true[b]).abs() <= 1e-8 * scale, "base {b}: {v} vs true {}", theta_true[b]);
        assert!((c - theta_true[b]).abs() <= 1e-6 * scale, "base {b}: consistent {c} vs true {}", theta_true[b]);
    }
    let e = id_error(&reference(&out_dir.join("ur5.identified.urdf")), &truth, &traj);
    assert!(e < 1e-6, "identified model error {e}");
}

/// The seed experiment (`armgen simulate`'s default scenario) on the true arm, with the
/// controllers generated from the nominal and from the identified model
/// (`cargo test --release -p armgen-cli --test cli -- --ignored identify::simulate`): prints the
/// tracking table.
#[cfg(feature = "simulate")]
#[test]
#[ignore = "a minute: controllers generated twice and run on the true arm"]
fn simulate_nominal_and_identified_controllers_on_the_true_arm() {
    use armgen_cli::simulate::{run, Law, Metrics, Scenario, Setup};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let robot = root().join("urdf/sagittarius.toml");
    let r = robot.to_str().unwrap();
    let traj_path = d.join("traj.csv");
    ok(&["excite", r, "--out", traj_path.to_str().unwrap(), "--seed", "7"]);
    let nominal = reference(&robot);
    let joints = nominal.joint_names();
    let (truth, pi_true) = true_arm(&nominal, 2026);
    let traj = read_traj(&traj_path, nominal.dof());
    let data = d.join("data.csv");
    std::fs::write(&data, measurements(&truth, &traj, 5, true)).unwrap();
    let out_dir = d.join("id");
    println!("{}", ok(&["identify", r, data.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]));
    // The true arm as a robot file (DH table and drive file), for the plant.
    let text = std::fs::read_to_string(&robot).unwrap();
    let true_path = d.join("true.toml");
    std::fs::write(&true_path, armgen_cli::identify::write::dh(&robot, &text, &joints, pi_true.as_slice()).unwrap())
        .unwrap();
    let scales: Vec<f64> = nominal.drives().iter().map(|d| d.velocity_scale).collect();
    std::fs::write(
        d.join("true.drive.toml"),
        armgen_cli::identify::write::drive(&joints, pi_true.as_slice(), &scales, "the test's true arm"),
    )
    .unwrap();
    let true_checked = armgen::Config::new(&true_path).load().unwrap();
    let plant_error = id_error(&true_checked.reference().unwrap(), &truth, &traj);
    assert!(plant_error < 1e-9, "the true arm's robot file differs from the true arm: {plant_error}");
    let spec_path = root().join("urdf/sagittarius.control.toml");
    let mut rows = Vec::new();
    for (label, file) in [("nominal", robot.clone()), ("identified", out_dir.join("sagittarius.identified.toml"))] {
        let checked = armgen::Config::new(&file).load().unwrap();
        let spec = armgen::control::spec::Spec::load(&spec_path, &checked.model).unwrap();
        let mut setup = Setup::new(checked, spec, false).unwrap();
        setup.tree = true_checked.desc.to_reference();
        for (scenario, disturbance) in [("seed", true), ("seed, no disturbance", false)] {
            let mut sc = Scenario::seed();
            if !disturbance {
                sc.no_disturbance();
            }
            for law in Law::all().filter(|&l| setup.law(l).is_some()) {
                let trace = run(&setup, &sc, law, &mut |_| {}).unwrap();
                let m = Metrics::of(&trace);
                rows.push(format!(
                    "| {scenario} | {} | {label} | {:.3e} | {:.3e} | {:.3e} | {:.1} | {} |",
                    law.label(),
                    m.rms_e,
                    m.rms_e_1s,
                    m.max_e_1s,
                    m.peak_u,
                    m.diverged.map_or("no".to_string(), |t| format!("at {t:.2} s"))
                ));
            }
        }
    }
    rows.sort();
    println!("| scenario | controller | model | RMS ‖e‖ (rad) | RMS ‖e‖ after 1 s | max ‖e‖ after 1 s | peak |u| (N m) | diverged |");
    println!("|---|---|---|---:|---:|---:|---:|---|");
    for r in rows {
        println!("{r}");
    }
}

/// The consistent fit on base parameters no physical arm has (the nominal ones with ±50% noise
/// on every entry): every body's pseudo-inertia comes out positive definite, the friction and
/// armature nonnegative, and no feasible random perturbation lowers the cost (the problem is
/// convex, so this is the optimum), and the solution fits better than the description does.
#[test]
fn consistent_fit_of_inconsistent_base_parameters_is_feasible_and_optimal() {
    use armgen_cli::identify::fit::{consistent_body, Consistent};
    let robot = armgen_cli::identify::robot::Robot::load(&root().join("urdf/ur5.urdf"), None).unwrap();
    let (nb, np, n) = (robot.params.base_count(), robot.params.count(), robot.dof());
    let k = nalgebra::DMatrix::from_row_slice(nb, np, &robot.params.map);
    let pi0 = robot.reference.standard_parameters();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let theta0 = &k * &pi0;
    let theta = theta0.map(|v| v * (1.0 + rng.random_range(-0.5..0.5)) + rng.random_range(-0.01..0.01));
    let se = theta0.map(|v| 1e-3 * v.abs().max(1e-3));
    let information = nalgebra::DMatrix::from_diagonal(&se.map(|s| 1.0 / (s * s)));
    let problem = Consistent::new(&k, &theta, &information, &pi0, n);
    let (pi, steps) = problem.solve(500, |_, _| {});
    println!("{steps} Newton steps, misfit {:.4e} (description {:.4e})", problem.misfit(&pi), problem.misfit(&pi0));
    for b in 0..n {
        assert!(consistent_body(&pi.as_slice()[10 * b..10 * b + 10]), "body {b} not physically consistent");
    }
    for j in 0..n {
        for q in 0..3 {
            assert!(pi[10 * n + 4 * j + q] >= 0.0, "joint {j} drive parameter {q} negative");
        }
    }
    assert!(problem.misfit(&pi) < problem.misfit(&pi0), "worse than the description");
    // Convexity: the segment toward any feasible point is feasible, and the cost may not
    // decrease along it. Feasible points: the description with every body's mass and inertia
    // scaled, and random drive values.
    let c = problem.cost(&pi);
    let mut tried = 0;
    for _ in 0..300 {
        let mut f = pi0.clone();
        for b in 0..n {
            let s = rng.random_range(0.5..2.0);
            for q in 0..10 {
                f[10 * b + q] *= s;
            }
        }
        for j in 0..n {
            for q in 0..4 {
                f[10 * n + 4 * j + q] = rng.random_range(0.0..0.5);
            }
        }
        if !(0..n).all(|b| consistent_body(&f.as_slice()[10 * b..10 * b + 10])) {
            continue;
        }
        tried += 1;
        for eps in [1e-4, 1e-2, 0.3] {
            let cand = &pi + (&f - &pi) * eps;
            let cc = problem.cost(&cand);
            assert!(
                cc.partial_cmp(&(c * (1.0 - 1e-9))) != Some(std::cmp::Ordering::Less),
                "toward a feasible point the cost drops: {cc} < {c} at {eps}"
            );
        }
    }
    assert!(tried > 100, "only {tried} feasible neighbours");
}

/// `armgen identify` in this process (for its [`armgen_cli::identify::Summary`]).
fn identify_lib(
    robot: &Path,
    data: &[&Path],
    validate: &[&Path],
    out: &Path,
    cutoff: f64,
) -> armgen_cli::identify::Summary {
    armgen_cli::identify::run(&armgen_cli::identify::Options {
        robot: robot.to_path_buf(),
        data: data.iter().map(|p| p.to_path_buf()).collect(),
        validate: validate.iter().map(|p| p.to_path_buf()).collect(),
        out: out.to_path_buf(),
        cutoff,
        iterations: 500,
        drive: None,
        inertia: None,
    })
    .unwrap_or_else(|e| panic!("identify {data:?} failed: {e:#}"))
}

/// An `armgen excite` trajectory of planar2 (10 s at 10 ms: 1000 rows), seed `seed`.
fn planar_traj(dir: &Path, seed: u64) -> Vec<(f64, [DVector<f64>; 3])> {
    let robot = root().join("urdf/planar2.urdf");
    let path = dir.join(format!("traj{seed}.csv"));
    let s = seed.to_string();
    ok(&[
        "excite",
        robot.to_str().unwrap(),
        "--out",
        path.to_str().unwrap(),
        "--seed",
        &s,
        "--evaluations",
        "200",
        "--dt",
        "0.01",
    ]);
    read_traj(&path, 2)
}

/// The CSV `a` followed by the rows of `b`, b's times shifted to follow a's by one step.
fn joined_csv(a: &str, b: &str) -> String {
    let last_t = |s: &str| -> (f64, f64) {
        let t: Vec<f64> = s.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
        (t[t.len() - 1], t[1] - t[0])
    };
    let (end, step) = last_t(a);
    let first: f64 = b.lines().nth(1).unwrap().split(',').next().unwrap().parse().unwrap();
    let shift = end + step - first;
    let mut out = a.to_string();
    for l in b.lines().skip(1) {
        let (t, rest) = l.split_once(',').unwrap();
        let _ = writeln!(out, "{},{rest}", t.parse::<f64>().unwrap() + shift);
    }
    out
}

/// Several logs are stacked for the fit: two logs (two excitation runs, q̇ and q̈ given) give the
/// θ̂ of one log holding both (the stacked normal equations are the same, to rounding); one
/// filtered run cut in two halves, each half filtered and differentiated on its own, gives the
/// θ̂ of the whole run to within its standard errors (only the filter's ends at the cut differ).
#[test]
fn two_logs_fit_as_one_log_holding_both_motions() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let robot = root().join("urdf/planar2.urdf");
    let nominal = reference(&robot);
    let (truth, _) = true_arm(&nominal, 2026);
    let (t1, t2) = (planar_traj(d, 1), planar_traj(d, 2));
    let (a, b) = (measurements(&truth, &t1, 5, true), measurements(&truth, &t2, 6, true));
    let (pa, pb, pab) = (d.join("a.csv"), d.join("b.csv"), d.join("ab.csv"));
    std::fs::write(&pa, &a).unwrap();
    std::fs::write(&pb, &b).unwrap();
    std::fs::write(&pab, joined_csv(&a, &b)).unwrap();
    let t0 = std::time::Instant::now();
    let two = identify_lib(&robot, &[&pa, &pb], &[], &d.join("two"), 5.0);
    let one = identify_lib(&robot, &[&pab], &[], &d.join("one"), 5.0);
    assert_eq!(two.samples, one.samples);
    assert_eq!(two.logs.iter().map(|l| l.samples).collect::<Vec<_>>(), vec![t1.len(), t2.len()]);
    let scale = armgen_runtime::compare::max_abs(&one.theta);
    let worst = armgen_runtime::compare::max_abs_of(two.theta.iter().zip(&one.theta).map(|(x, y)| (x - y) / scale));
    let worst_se =
        armgen_runtime::compare::max_abs_of(two.std_error.iter().zip(&one.std_error).map(|(x, y)| (x - y) / y));
    println!("two logs vs one (q̇, q̈ given): θ̂ differs by {worst:.2e} of the largest, std errors by {worst_se:.2e} relative ({:.1} s)", t0.elapsed().as_secs_f64());
    assert!(worst < 1e-8, "two logs and one log holding both differ by {worst:e} of the largest θ");
    assert!(worst_se < 1e-6, "standard errors differ by {worst_se:e}");
    // identified.toml lists both logs with their sample counts.
    let t: toml::Table = toml::from_str(&std::fs::read_to_string(d.join("two/identified.toml")).unwrap()).unwrap();
    let data: Vec<&str> = t["data"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert_eq!(data, vec![pa.to_str().unwrap(), pb.to_str().unwrap()]);
    let counts: Vec<i64> = t["data_samples"].as_array().unwrap().iter().map(|v| v.as_integer().unwrap()).collect();
    assert_eq!(counts, vec![t1.len() as i64, t2.len() as i64]);
    let rep = std::fs::read_to_string(d.join("two/report.md")).unwrap();
    assert!(rep.contains("a.csv") && rep.contains("b.csv") && rep.contains("2 logs fitted together"), "{rep}");
    // One log keeps `data` a string.
    let t: toml::Table = toml::from_str(&std::fs::read_to_string(d.join("one/identified.toml")).unwrap()).unwrap();
    assert_eq!(t["data"].as_str(), Some(pab.to_str().unwrap()));
    // q only: the whole run against its two halves, each filtered on its own.
    let q = measurements(&truth, &t1, 7, false);
    let lines: Vec<&str> = q.lines().collect();
    let half = lines.len() / 2;
    let (ph1, ph2, pw) = (d.join("h1.csv"), d.join("h2.csv"), d.join("whole.csv"));
    std::fs::write(&ph1, format!("{}\n", lines[..half].join("\n"))).unwrap();
    std::fs::write(&ph2, format!("{}\n{}\n", lines[0], lines[half..].join("\n"))).unwrap();
    std::fs::write(&pw, &q).unwrap();
    let t0 = std::time::Instant::now();
    let halves = identify_lib(&robot, &[&ph1, &ph2], &[], &d.join("halves"), 3.0);
    let whole = identify_lib(&robot, &[&pw], &[], &d.join("whole"), 3.0);
    assert_eq!(halves.samples, whole.samples);
    let z: Vec<f64> =
        halves.theta.iter().zip(&whole.theta).zip(&whole.std_error).map(|((x, y), s)| (x - y).abs() / s).collect();
    let worst_z = armgen_runtime::compare::max_abs(&z);
    // And the halves are held to the whole run's accuracy: the inverse dynamics of both against
    // the true arm on the other run (t2).
    let model = |dir: &str| reference(&d.join(dir).join("planar2.identified.urdf"));
    let (e_halves, e_whole) = (id_error(&model("halves"), &truth, &t2), id_error(&model("whole"), &truth, &t2));
    let e_nominal = id_error(&nominal, &truth, &t2);
    println!(
        "two filtered halves vs the whole run: θ̂ differs by at most {worst_z:.2} standard errors; inverse-dynamics error on another run {:.3}% (halves) vs {:.3}% (whole), nominal {:.2}% ({:.1} s)",
        100.0 * e_halves,
        100.0 * e_whole,
        100.0 * e_nominal,
        t0.elapsed().as_secs_f64()
    );
    assert!(worst_z < 3.0, "halves and whole run differ by {worst_z} standard errors: {z:?}");
    assert!(e_halves < 1.25 * e_whole, "the cut costs accuracy: {e_halves} (halves) vs {e_whole} (whole)");
    assert!(e_whole < 0.2 * e_nominal, "the filtered fit is not clearly better than the nominal model");
}

/// A held-out log (a third excitation run of the same true arm, the same noise): the consistent
/// set's residual on it is the noise level, as on the fit logs, and far below the nominal
/// model's; the report and validate.png show it.
#[test]
fn held_out_log_residual_is_the_noise_level() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let robot = root().join("urdf/planar2.urdf");
    let nominal = reference(&robot);
    let (truth, _) = true_arm(&nominal, 2026);
    let paths: Vec<PathBuf> = [(1u64, 5u64), (2, 6), (3, 8)]
        .iter()
        .map(|&(seed, noise)| {
            let p = d.join(format!("log{seed}.csv"));
            std::fs::write(&p, measurements(&truth, &planar_traj(d, seed), noise, true)).unwrap();
            p
        })
        .collect();
    let t0 = std::time::Instant::now();
    let out = d.join("id");
    let s = identify_lib(&robot, &[&paths[0], &paths[1]], &[&paths[2]], &out, 5.0);
    let (fit, held, held_nominal) = (
        s.residual_consistent,
        s.held_out_residual_consistent.expect("held-out residual"),
        s.held_out_residual_nominal.expect("held-out nominal residual"),
    );
    println!(
        "held-out residual (consistent set) {:.3}% vs fit {:.3}%; nominal on the held-out log {:.2}% ({:.1} s)",
        100.0 * held,
        100.0 * fit,
        100.0 * held_nominal,
        t0.elapsed().as_secs_f64()
    );
    assert!((held / fit - 1.0).abs() < 0.2, "held-out residual {held} not within 20% of the fit's {fit}");
    assert!(held_nominal > 3.0 * held, "nominal model {held_nominal} not far above the identified {held}");
    assert_eq!(s.held_out.len(), 1);
    let rows = std::fs::read_to_string(&paths[2]).unwrap().lines().count() - 1;
    assert_eq!(s.held_out[0].samples, rows);
    let rel = s.held_out[0].relative();
    assert!((rel[2] - held).abs() <= 1e-12 * held, "one held-out log: its residual is the pooled one");
    let rep = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(rep.contains("## Held-out logs") && rep.contains("log3.csv") && rep.contains("| all joints |"), "{rep}");
    assert_eq!(out.join("validate.png").is_file(), out.join("torque.png").is_file(), "validate.png and torque.png");
    // The command line prints the held-out residual; the two --validate spellings agree.
    let r = robot.to_str().unwrap();
    let (l1, l2, l3) = (paths[0].to_str().unwrap(), paths[1].to_str().unwrap(), paths[2].to_str().unwrap());
    let o2 = d.join("cli");
    let printed = ok(&["identify", r, l1, "--validate", l3, "--out", o2.to_str().unwrap(), l2]);
    let pct: f64 = printed
        .split("held-out residual ")
        .nth(1)
        .and_then(|x| x.split('%').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no held-out residual printed: {printed}"));
    assert!((pct - 100.0 * held).abs() < 0.006, "printed {pct}% vs Summary {}%", 100.0 * held);
    let o3 = d.join("cli2");
    let both = ok(&["identify", r, l1, "--validate", l3, l2, "--out", o3.to_str().unwrap()]);
    assert!(both.contains("held-out residual"), "{both}");
    let t: toml::Table = toml::from_str(&std::fs::read_to_string(o3.join("identified.toml")).unwrap()).unwrap();
    assert_eq!(t["held_out"].as_array().unwrap().len(), 2, "--validate a b takes both");
    assert_eq!(t["samples"].as_integer(), Some(s.logs[0].samples as i64));
}

/// The same planar2 rows as [`planar_rows`] without the qd_/qdd_ columns.
fn planar_rows_q_only(rows: usize) -> String {
    let joints = reference(&root().join("urdf/planar2.urdf")).joint_names();
    let mut s = format!("t,q_{0},q_{1},tau_{0},tau_{1}\n", joints[0], joints[1]);
    for i in 0..rows {
        let t = i as f64 * 0.01;
        let _ = writeln!(s, "{t},{},{},1,2", t.sin(), t.cos());
    }
    s
}

/// Bad sets of logs: refused with the file(s), the element and a fix, nothing written.
#[test]
fn identify_refuses_bad_sets_of_logs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let robot = root().join("urdf/planar2.urdf");
    let r = robot.to_str().unwrap();
    let write = |name: &str, text: String| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let good = write("good.csv", planar_rows(300, row));
    let other = write("other.csv", planar_rows(300, |i| row(i + 300)));
    let q_only = write("qonly.csv", planar_rows_q_only(300));
    let short = write("short.csv", planar_rows(2, row));
    let out_of_range = write(
        "range.csv",
        planar_rows(300, |i| {
            let r = row(i);
            if i == 40 {
                // q of the first joint 1000 rad: far outside [-π, π].
                let (t, rest) = r.split_once(',').unwrap();
                format!("{t},1000,{}", rest.split_once(',').unwrap().1)
            } else {
                r
            }
        }),
    );
    let out = d.join("o");
    let o = out.to_str().unwrap().to_string();
    let same_spelled_otherwise = format!("{}/./good.csv", d.display());
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (vec![&good, &q_only], vec!["good.csv", "qonly.csv", "qd_", "columns"]),
        (vec![&q_only, &good], vec!["good.csv", "qonly.csv", "qd_", "columns"]),
        (vec![&good, &other, "--validate", &q_only], vec!["good.csv", "qonly.csv", "qd_"]),
        (vec![&good, &good], vec!["good.csv", "given twice"]),
        (vec![&good, &same_spelled_otherwise], vec!["good.csv", "given twice"]),
        (vec![&good, "--validate", &good], vec!["good.csv", "held-out", "--validate"]),
        (vec![&good, &other, "--validate", &same_spelled_otherwise], vec!["good.csv", "--validate"]),
        (vec![&good, &short, &other], vec!["short.csv", "2 sample(s)", "at least 3"]),
        (vec![&good, "--validate", &short], vec!["short.csv", "at least 3"]),
        (vec![&good, &out_of_range], vec!["range.csv", "row 42", "outside the joint's range"]),
        (vec![&good, "--validate", &out_of_range], vec!["range.csv", "row 42"]),
    ];
    for (logs, want) in cases {
        let mut args = vec!["identify", r];
        args.extend(&logs);
        args.extend(["--out", &o]);
        let res = armgen(&args);
        let err = String::from_utf8_lossy(&res.stderr).into_owned();
        assert_eq!(res.status.code(), Some(1), "{logs:?} accepted or crashed:\n{err}");
        for w in &want {
            assert!(err.contains(w), "{logs:?}: the error does not say {w:?}:\n{err}");
        }
        assert!(err.contains("fix:") && !err.contains("panicked"), "{logs:?}:\n{err}");
        assert!(!out.exists(), "{logs:?}: the output folder was created");
    }
}
