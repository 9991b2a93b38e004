//! `armgen identify --payload`: the payload loop on simulated data. The truth is a URDF written
//! here as text (the bundled sagittarius arm, or the Panda, with the payload as a fixed child link of the flange,
//! its inertial rotated off the link's axes), its torques from the numeric reference's inverse
//! dynamics along an `armgen excite --payload` trajectory (1 kHz, 20 s), with Gaussian noise of
//! 1% of each joint's peak torque (seeded). The fitted mass, centre of mass and principal moments
//! are compared with the numbers written into that URDF, never with the code's own output.
//! `cargo test --release -p armgen-cli --test cli payload:: -- --nocapture` prints the table.

use armgen_runtime::reference::Model;
use nalgebra::{DVector, Matrix3};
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

/// Runs armgen expecting failure; returns stderr, checked for a fix line and no panic.
fn fails(args: &[&str]) -> String {
    let out = armgen(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "armgen {args:?} succeeded:\n{err}");
    assert!(err.contains("fix"), "no fix in: {err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

fn reference(path: &Path) -> Model {
    armgen::Config::new(path).load().expect("load").reference().expect("reference")
}

type Traj = Vec<(f64, [DVector<f64>; 3])>;

/// A trajectory CSV of `armgen excite`.
fn read_traj(path: &Path, n: usize) -> Traj {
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

fn gauss(rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// The log CSV (t, q, qd, qdd, tau) of `truth` along `traj`, noise `noise` × each joint's peak torque.
fn log(truth: &Model, traj: &Traj, seed: u64, noise: f64) -> String {
    let joints = truth.joint_names();
    let n = joints.len();
    let tau: Vec<DVector<f64>> = traj.iter().map(|(_, [q, qd, qdd])| truth.inverse_dynamics(q, qd, qdd)).collect();
    let peak: Vec<f64> = (0..n).map(|j| armgen_runtime::compare::max_abs_of(tau.iter().map(|t| t[j]))).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = String::from("t");
    for k in ["q", "qd", "qdd", "tau"] {
        for j in &joints {
            let _ = write!(out, ",{k}_{j}");
        }
    }
    out.push('\n');
    for ((t, s), tau) in traj.iter().zip(&tau) {
        let _ = write!(out, "{t}");
        for v in s {
            for x in v.iter() {
                let _ = write!(out, ",{x}");
            }
        }
        for j in 0..n {
            let _ = write!(out, ",{}", tau[j] + noise * peak[j] * gauss(&mut rng));
        }
        out.push('\n');
    }
    out
}

/// The payload of the truth: mass, centre of mass (parent link frame), principal moments about it
/// and the rpy of its principal axes.
struct Payload {
    mass: f64,
    com: [f64; 3],
    moments: [f64; 3],
    rpy: [f64; 3],
}

const PAYLOAD: Payload =
    Payload { mass: 1.5, com: [0.06, -0.04, 0.03], moments: [0.004, 0.006, 0.008], rpy: [0.4, -0.3, 0.6] };

/// `urdf` with `extra` inserted before `</robot>`.
fn insert(urdf: &str, extra: &str) -> String {
    let at = urdf.rfind("</robot>").unwrap();
    format!("{}{extra}{}", &urdf[..at], &urdf[at..])
}

/// `urdf` with `p` as a fixed child link of `parent`.
fn with_payload(urdf: &str, parent: &str, p: &Payload) -> String {
    let [x, y, z] = p.com;
    let [a, b, c] = p.moments;
    let [r, pi, yw] = p.rpy;
    insert(
        urdf,
        &format!(
            "  <joint name=\"truth_payload_fix\" type=\"fixed\">\n    <parent link=\"{parent}\"/>\n    <child link=\"truth_payload\"/>\n    <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n  </joint>\n  <link name=\"truth_payload\">\n    <inertial>\n      <origin xyz=\"{x} {y} {z}\" rpy=\"{r} {pi} {yw}\"/>\n      <mass value=\"{}\"/>\n      <inertia ixx=\"{a}\" ixy=\"0\" ixz=\"0\" iyy=\"{b}\" iyz=\"0\" izz=\"{c}\"/>\n    </inertial>\n  </link>\n",
            p.mass
        ),
    )
}

/// The sagittarius URDF with a massless tool frame `tool0` welded to link6, moved and turned.
fn with_tool_frame(urdf: &str) -> String {
    insert(
        urdf,
        "  <joint name=\"tool0_fix\" type=\"fixed\">\n    <parent link=\"link6\"/>\n    <child link=\"tool0\"/>\n    <origin xyz=\"0.01 0.02 0.08\" rpy=\"0.2 0.1 -0.4\"/>\n  </joint>\n  <link name=\"tool0\"/>\n",
    )
}

/// Every `<mass value="x"/>` of `urdf` times `f`.
fn scale_masses(urdf: &str, f: f64) -> String {
    let mut out = String::new();
    let mut rest = urdf;
    while let Some(i) = rest.find("<mass value=\"") {
        let start = i + "<mass value=\"".len();
        let end = start + rest[start..].find('"').unwrap();
        let m: f64 = rest[start..end].parse().unwrap();
        out.push_str(&rest[..start]);
        let _ = write!(out, "{}", m * f);
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

/// What payload.toml says, and its errors against `p`.
struct Fitted {
    mass: f64,
    com: [f64; 3],
    inertia: Matrix3<f64>,
}

fn read_payload(path: &Path) -> (Fitted, toml::Table) {
    let t: toml::Table = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let f = |v: &toml::Value| v.as_float().unwrap();
    let com: Vec<f64> = t["com"].as_array().unwrap().iter().map(f).collect();
    let i = t["inertia"].as_table().unwrap();
    let g = |k: &str| f(&i[k]);
    let inertia =
        Matrix3::new(g("ixx"), g("ixy"), g("ixz"), g("ixy"), g("iyy"), g("iyz"), g("ixz"), g("iyz"), g("izz"));
    (Fitted { mass: f(&t["mass"]), com: [com[0], com[1], com[2]], inertia }, t)
}

/// Errors: mass (relative), CoM (m), each sorted principal moment (relative); and whether the
/// fitted inertia is physical (positive principal moments with the triangle inequalities).
struct Errors {
    mass: f64,
    com: f64,
    moments: [f64; 3],
    valid: bool,
}

fn errors(fit: &Fitted, p: &Payload) -> Errors {
    let mut e: Vec<f64> = fit.inertia.symmetric_eigenvalues().iter().copied().collect();
    e.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let com =
        ((fit.com[0] - p.com[0]).powi(2) + (fit.com[1] - p.com[1]).powi(2) + (fit.com[2] - p.com[2]).powi(2)).sqrt();
    let valid = fit.mass > 0.0 && e[0] > 0.0 && e[0] + e[1] > e[2];
    Errors {
        mass: (fit.mass - p.mass).abs() / p.mass,
        com,
        moments: std::array::from_fn(|k| (e[k] - p.moments[k]).abs() / p.moments[k]),
        valid,
    }
}

fn row(case: &str, e: &Errors) -> String {
    format!(
        "| {case} | {:.3}% | {:.3} mm | {:.2}% | {:.2}% | {:.2}% | {} |",
        100.0 * e.mass,
        1000.0 * e.com,
        100.0 * e.moments[0],
        100.0 * e.moments[1],
        100.0 * e.moments[2],
        e.valid
    )
}

fn table(rows: &[String]) {
    println!("| case | mass error | CoM error | principal moment errors (ascending) | | | consistent valid |");
    println!("|---|---:|---:|---:|---:|---:|---|");
    for r in rows {
        println!("{r}");
    }
}

fn within_targets(case: &str, e: &Errors) {
    // NaN fails every one of these.
    assert!(e.mass < 0.01, "{case}: mass error {:.3}% ≥ 1%", 100.0 * e.mass);
    assert!(e.com < 0.002, "{case}: CoM error {:.3} mm ≥ 2 mm", 1000.0 * e.com);
    for (k, m) in e.moments.iter().enumerate() {
        assert!(*m < 0.10, "{case}: principal moment {k} error {:.2}% ≥ 10%", 100.0 * m);
    }
    assert!(e.valid, "{case}: the fitted inertia is not physical");
}

/// `excite --payload LINK` of `robot` (20 s at 1 kHz) into `dir`/traj.csv.
fn excite(robot: &Path, link: &str, dir: &Path, seed: &str) -> (PathBuf, String) {
    let traj = dir.join(format!("traj{seed}.csv"));
    let out = ok(&[
        "excite",
        robot.to_str().unwrap(),
        "--payload",
        link,
        "--out",
        traj.to_str().unwrap(),
        "--duration",
        "20",
        "--seed",
        seed,
        "--evaluations",
        "1000",
    ]);
    (traj, out)
}

/// The loop: excite, simulate the truth, identify the payload (writing the URDF), compare.
fn payload_loop(case: &str, robot_text: &str, link: &str) -> Errors {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let robot = d.join("arm.urdf");
    std::fs::write(&robot, robot_text).unwrap();
    let truth_path = d.join("truth.urdf");
    std::fs::write(&truth_path, with_payload(robot_text, link, &PAYLOAD)).unwrap();
    let truth = reference(&truth_path);
    let (traj_path, excite_out) = excite(&robot, link, d, "3");
    print!("{case}: {excite_out}");
    let traj = read_traj(&traj_path, truth.dof());
    let data = d.join("loaded.csv");
    std::fs::write(&data, log(&truth, &traj, 5, 0.01)).unwrap();
    let out = d.join("out");
    let r = robot.to_str().unwrap();
    print!(
        "{case}: {}",
        ok(&["identify", r, data.to_str().unwrap(), "--payload", link, "--out", out.to_str().unwrap(), "--write-urdf"])
    );
    let (fit, t) = read_payload(&out.join("payload.toml"));
    let e = errors(&fit, &PAYLOAD);
    assert_eq!(t["link"].as_str(), Some(link));
    // The standard errors describe the noise: the mass and every CoM coordinate within 5 of them
    // of the truth, and they are not vacuous (below 1% of the mass, 1 mm).
    let se = t["std_error"].as_table().unwrap();
    let se_mass = se["mass"].as_float().unwrap();
    let se_com: Vec<f64> = se["com"].as_array().unwrap().iter().map(|v| v.as_float().unwrap()).collect();
    println!(
        "{case}: mass error {:.2e} kg, std. error {se_mass:.2e} kg; CoM errors {:?} m, std. errors {se_com:?} m",
        fit.mass - PAYLOAD.mass,
        [fit.com[0] - PAYLOAD.com[0], fit.com[1] - PAYLOAD.com[1], fit.com[2] - PAYLOAD.com[2]]
    );
    assert!(se_mass > 0.0 && se_mass < 0.01 * PAYLOAD.mass, "{case}: mass std. error {se_mass}");
    assert!((fit.mass - PAYLOAD.mass).abs() < 5.0 * se_mass, "{case}: mass error beyond 5 standard errors {se_mass}");
    for (k, se) in se_com.iter().enumerate() {
        assert!(*se > 0.0 && *se < 1e-3, "{case}: com std. error {k}: {se}");
        assert!((fit.com[k] - PAYLOAD.com[k]).abs() < 5.0 * se, "{case}: com {k} beyond 5 standard errors");
    }
    let report = std::fs::read_to_string(out.join("payload_report.md")).unwrap();
    assert!(report.contains("arm model fixed"), "{report}");
    // The written URDF loads, and its dynamics are the truth's (to the fit's accuracy).
    let written = out.join("arm.payload.urdf");
    let model = reference(&written);
    let (mut num, mut den) = (0.0, 0.0);
    for (_, [q, qd, qdd]) in traj.iter().step_by(20) {
        let a = model.inverse_dynamics(q, qd, qdd);
        let b = truth.inverse_dynamics(q, qd, qdd);
        num += (a - &b).norm_squared();
        den += b.norm_squared();
    }
    let id_error = (num / den).sqrt();
    println!("{case}: the written URDF's inverse dynamics against the truth: {:.4}% RMS", 100.0 * id_error);
    assert!(id_error < 0.005, "{case}: written URDF off the truth by {:.3}%", 100.0 * id_error);
    // `generate` takes it as it is, and its base parameters are payload.toml's θ with the payload.
    let gen = out.join("gen");
    ok(&[
        "generate",
        written.to_str().unwrap(),
        "--no-controller",
        "--functions",
        "dynamics,regressor",
        "--lang",
        "rust",
        "--name",
        "loaded",
        "--out",
        gen.to_str().unwrap(),
    ]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(gen.join("loaded_params.json")).unwrap()).unwrap();
    let got: Vec<f64> = json["base"].as_array().unwrap().iter().map(|b| b["value"].as_f64().unwrap()).collect();
    let want: Vec<f64> =
        t["base_parameters"]["with_payload"].as_array().unwrap().iter().map(|v| v.as_float().unwrap()).collect();
    assert_eq!(got.len(), want.len());
    let scale = armgen_runtime::compare::max_abs(&want);
    for (b, (g, w)) in got.iter().zip(&want).enumerate() {
        assert!((g - w).abs() <= 1e-9 * scale, "{case}: base parameter {b}: generated {g}, payload.toml {w}");
    }
    // `armgen payload apply`: the same θ from payload.toml's mass, com and inertia, and close to
    // the truth's base parameters (the code generator's own path from the truth URDF).
    let printed = ok(&["payload", "apply", r, out.join("payload.toml").to_str().unwrap()]);
    let line = printed.lines().find(|l| l.starts_with("theta = [")).expect("a theta line");
    let applied: Vec<f64> = line["theta = [".len()..line.len() - 1].split(", ").map(|x| x.parse().unwrap()).collect();
    assert_eq!(applied.len(), want.len());
    for (b, (a, w)) in applied.iter().zip(&want).enumerate() {
        assert!((a - w).abs() <= 1e-9 * scale, "{case}: base parameter {b}: payload apply {a}, payload.toml {w}");
    }
    let truth_theta = armgen_cli::identify::base_values(&truth_path, None).unwrap();
    assert_eq!(truth_theta.len(), applied.len());
    let worst = armgen_runtime::compare::max_abs_of(applied.iter().zip(&truth_theta).map(|(a, t)| a - t)) / scale;
    println!("{case}: payload apply against the truth's base parameters: largest error {worst:.2e} of the largest |θ|");
    assert!(worst < 1e-3, "{case}: payload apply off the truth's θ by {worst:.2e} of the largest |θ|");
    e
}

#[test]
fn payload_on_the_flange_is_recovered() {
    let urdf = std::fs::read_to_string(root().join("urdf/sagittarius.urdf")).unwrap();
    let mut rows = Vec::new();
    let flange = payload_loop("sagittarius, payload on link6", &urdf, "link6");
    rows.push(row("sagittarius, on link6", &flange));
    // A tool frame welded to the flange, moved and turned: the payload is given in its frame.
    let tool = payload_loop("sagittarius, payload on a welded tool0", &with_tool_frame(&urdf), "tool0");
    rows.push(row("sagittarius, on tool0 (welded to link6, moved and turned)", &tool));
    // The Panda: its flange panda_link8 is welded to panda_link7.
    let panda = std::fs::read_to_string(root().join("urdf/panda.urdf")).unwrap();
    let on_panda = payload_loop("panda, payload on panda_link8", &panda, "panda_link8");
    rows.push(row("panda, on panda_link8 (welded to panda_link7)", &on_panda));
    table(&rows);
    within_targets("link6", &flange);
    within_targets("tool0", &tool);
    within_targets("panda_link8", &on_panda);
}

#[test]
fn unloaded_log_cancels_a_wrong_arm_model() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let urdf = std::fs::read_to_string(root().join("urdf/sagittarius.urdf")).unwrap();
    // The true arm is the bundled one; the model given to identify has every link 5% heavier.
    let wrong = d.join("wrong.urdf");
    std::fs::write(&wrong, scale_masses(&urdf, 1.05)).unwrap();
    let truth_path = d.join("truth.urdf");
    std::fs::write(&truth_path, with_payload(&urdf, "link6", &PAYLOAD)).unwrap();
    let truth = reference(&truth_path);
    let arm = reference(&root().join("urdf/sagittarius.urdf"));
    let (traj_path, _) = excite(&wrong, "link6", d, "4");
    let traj = read_traj(&traj_path, truth.dof());
    let (loaded, unloaded) = (d.join("loaded.csv"), d.join("unloaded.csv"));
    std::fs::write(&loaded, log(&truth, &traj, 7, 0.01)).unwrap();
    std::fs::write(&unloaded, log(&arm, &traj, 8, 0.01)).unwrap();
    let w = wrong.to_str().unwrap();
    let (with, without) = (d.join("with"), d.join("without"));
    print!(
        "{}",
        ok(&[
            "identify",
            w,
            loaded.to_str().unwrap(),
            "--payload",
            "link6",
            "--unloaded",
            unloaded.to_str().unwrap(),
            "--out",
            with.to_str().unwrap()
        ])
    );
    print!(
        "{}",
        ok(&["identify", w, loaded.to_str().unwrap(), "--payload", "link6", "--out", without.to_str().unwrap()])
    );
    let (fit_with, t_with) = read_payload(&with.join("payload.toml"));
    let (fit_without, t_without) = read_payload(&without.join("payload.toml"));
    let (e_with, e_without) = (errors(&fit_with, &PAYLOAD), errors(&fit_without, &PAYLOAD));
    table(&[
        row("arm model 5% heavier, --unloaded", &e_with),
        row("arm model 5% heavier, loaded log alone", &e_without),
    ]);
    assert_eq!(t_with["fit"]["mode"].as_str(), Some("difference"));
    assert_eq!(t_without["fit"]["mode"].as_str(), Some("arm_model"));
    within_targets("--unloaded against a 5% wrong arm", &e_with);
    assert!(
        e_without.mass > 0.03,
        "without --unloaded the wrong arm should bias the mass, but its error is only {:.2}%",
        100.0 * e_without.mass
    );
    let report = std::fs::read_to_string(without.join("payload_report.md")).unwrap();
    println!("{report}");
    assert!(report.contains("arm model's own errors"), "{report}");
    assert!(report.contains("--unloaded"), "{report}");
    let report = std::fs::read_to_string(with.join("payload_report.md")).unwrap();
    assert!(report.contains("difference of a loaded and an unloaded log"), "{report}");
    // Several logs: the two halves of each log, paired in order, give the fit of the whole (each
    // half read on its own; with q̇ and q̈ given nothing is filtered, so the stacked equations are
    // the same).
    let halves = |path: &Path, stem: &str| -> [PathBuf; 2] {
        let text = std::fs::read_to_string(path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let half = 1 + (lines.len() - 1) / 2;
        let a = d.join(format!("{stem}_a.csv"));
        let b = d.join(format!("{stem}_b.csv"));
        std::fs::write(&a, format!("{}\n", lines[..half].join("\n"))).unwrap();
        std::fs::write(&b, format!("{}\n{}\n", lines[0], lines[half..].join("\n"))).unwrap();
        [a, b]
    };
    let [la, lb] = halves(&loaded, "loaded");
    let [ua, ub] = halves(&unloaded, "unloaded");
    let split = d.join("split");
    ok(&[
        "identify",
        w,
        la.to_str().unwrap(),
        lb.to_str().unwrap(),
        "--payload",
        "link6",
        "--unloaded",
        ua.to_str().unwrap(),
        ub.to_str().unwrap(),
        "--out",
        split.to_str().unwrap(),
    ]);
    let (fit_split, _) = read_payload(&split.join("payload.toml"));
    assert!((fit_split.mass - fit_with.mass).abs() < 1e-9 * fit_with.mass, "{} vs {}", fit_split.mass, fit_with.mass);
    for (k, (a, b)) in fit_split.com.iter().zip(fit_with.com).enumerate() {
        assert!((a - b).abs() < 1e-9, "com {k}: {a} vs {b}");
    }
    assert!((fit_split.inertia - fit_with.inertia).norm() < 1e-6 * fit_with.inertia.norm());
    // Pairs in the wrong order are refused (another motion), as is a missing one.
    let e = fails(&[
        "identify",
        w,
        la.to_str().unwrap(),
        lb.to_str().unwrap(),
        "--payload",
        "link6",
        "--unloaded",
        ub.to_str().unwrap(),
        ua.to_str().unwrap(),
        "--out",
        d.join("swapped").to_str().unwrap(),
    ]);
    assert!(e.contains("unloaded_b.csv"), "{e}");
    let e = fails(&[
        "identify",
        w,
        la.to_str().unwrap(),
        lb.to_str().unwrap(),
        "--payload",
        "link6",
        "--unloaded",
        ua.to_str().unwrap(),
        "--out",
        d.join("one").to_str().unwrap(),
    ]);
    assert!(e.contains("1 unloaded log(s) for 2 loaded log(s)"), "{e}");
}

/// True when `dir` does not exist or is empty.
fn nothing_in(dir: &Path) -> bool {
    !std::fs::read_dir(dir).is_ok_and(|mut r| r.next().is_some())
}

#[test]
fn payload_refuses_bad_input_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let robot = root().join("urdf/sagittarius.urdf");
    let r = robot.to_str().unwrap();
    let arm = reference(&robot);
    let n = arm.dof();
    let truth_path = d.join("truth.urdf");
    std::fs::write(&truth_path, with_payload(&std::fs::read_to_string(&robot).unwrap(), "link6", &PAYLOAD)).unwrap();
    let truth = reference(&truth_path);
    // A short rich motion (5 s at 10 ms) by hand: every joint a sum of two sines.
    let traj = |rows: usize, phase: f64, only: Option<usize>| -> Traj {
        (0..rows)
            .map(|i| {
                let t = i as f64 * 0.01;
                let joint = |j: usize, k: usize| {
                    let (w1, w2) = (0.7 + 0.31 * j as f64, 1.9 + 0.17 * j as f64);
                    let amp = if only.is_none_or(|o| o == j) { 0.6 } else { 0.0 };
                    let q0 = if j == 1 { 0.5 } else { 0.1 };
                    match k {
                        0 => q0 + amp * ((w1 * t + phase).sin() + 0.5 * (w2 * t).sin()),
                        1 => amp * (w1 * (w1 * t + phase).cos() + 0.5 * w2 * (w2 * t).cos()),
                        _ => -amp * (w1 * w1 * (w1 * t + phase).sin() + 0.5 * w2 * w2 * (w2 * t).sin()),
                    }
                };
                let s: [DVector<f64>; 3] = std::array::from_fn(|k| DVector::from_fn(n, |j, _| joint(j, k)));
                (t, s)
            })
            .collect()
    };
    let good = d.join("good.csv");
    std::fs::write(&good, log(&truth, &traj(500, 0.0, None), 1, 0.01)).unwrap();
    let g = good.to_str().unwrap();
    let out = d.join("out");
    let o = out.to_str().unwrap();
    // The good motion is fine (so the failures below are the inputs' fault).
    ok(&["identify", r, g, "--payload", "link6", "--out", d.join("fine").to_str().unwrap()]);
    // A link that does not exist: named, with the links and a did-you-mean.
    let e = fails(&["identify", r, g, "--payload", "lnk6", "--out", o]);
    print!("{e}");
    assert!(e.contains("--payload") && e.contains("\"lnk6\"") && e.contains("did you mean \"link6\""), "{e}");
    assert!(e.contains("sagittarius.urdf"), "{e}");
    let e = fails(&["excite", r, "--payload", "lnk6", "--out", d.join("t.csv").to_str().unwrap()]);
    assert!(e.contains("did you mean \"link6\""), "{e}");
    // The fixed base.
    let e = fails(&["identify", r, g, "--payload", "base_link", "--out", o]);
    print!("{e}");
    assert!(e.contains("fixed to the world"), "{e}");
    // Only joint 6 moves: the payload's ixx, iyy, ixy about link6 never act.
    let poor = d.join("poor.csv");
    std::fs::write(&poor, log(&truth, &traj(500, 0.0, Some(n - 1)), 2, 0.01)).unwrap();
    let e = fails(&["identify", r, poor.to_str().unwrap(), "--payload", "link6", "--out", o]);
    print!("{e}");
    assert!(e.contains("does not excite the payload's ten parameters"), "{e}");
    assert!(e.contains("ixx") && e.contains("iyy") && e.contains("ixy"), "{e}");
    assert!(e.contains("poor.csv") && e.contains("armgen excite"), "{e}");
    // Unloaded logs: another motion, fewer rows, another time base.
    let other = d.join("other.csv");
    std::fs::write(&other, log(&arm, &traj(500, 1.0, None), 3, 0.01)).unwrap();
    let e = fails(&["identify", r, g, "--payload", "link6", "--unloaded", other.to_str().unwrap(), "--out", o]);
    print!("{e}");
    assert!(e.contains("other.csv") && e.contains("not the motion of the loaded log"), "{e}");
    let short = d.join("short.csv");
    std::fs::write(&short, log(&arm, &traj(400, 0.0, None), 3, 0.01)).unwrap();
    let e = fails(&["identify", r, g, "--payload", "link6", "--unloaded", short.to_str().unwrap(), "--out", o]);
    assert!(e.contains("short.csv") && e.contains("400 samples") && e.contains("500"), "{e}");
    let slow = d.join("slow.csv");
    let text = log(&arm, &traj(500, 0.0, None), 3, 0.01);
    let mut shifted = String::new();
    for (i, l) in text.lines().enumerate() {
        if i == 0 {
            shifted.push_str(l);
        } else {
            let (t, rest) = l.split_once(',').unwrap();
            let _ = write!(shifted, "{},{rest}", 1.5 * t.parse::<f64>().unwrap());
        }
        shifted.push('\n');
    }
    std::fs::write(&slow, shifted).unwrap();
    let e = fails(&["identify", r, g, "--payload", "link6", "--unloaded", slow.to_str().unwrap(), "--out", o]);
    assert!(e.contains("slow.csv") && e.contains("time base"), "{e}");
    // The payload flags without --payload; --write-urdf on a DH table.
    let e = fails(&["identify", r, g, "--unloaded", g, "--out", o]);
    assert!(e.contains("--unloaded") && e.contains("--payload"), "{e}");
    let dh = root().join("urdf/sagittarius.toml");
    let e = fails(&["identify", dh.to_str().unwrap(), g, "--payload", "link6", "--write-urdf", "--out", o]);
    assert!(e.contains("--write-urdf"), "{e}");
    // payload apply: a payload.toml that is no physical body, one without a key, an unknown link.
    let bad = d.join("bad.toml");
    std::fs::write(&bad, "link = \"link6\"\nmass = -1.0\ncom = [0, 0, 0]\ninertia = { ixx = 1e-3, ixy = 0, ixz = 0, iyy = 1e-3, iyz = 0, izz = 1e-3 }\n").unwrap();
    let e = fails(&["payload", "apply", r, bad.to_str().unwrap()]);
    assert!(e.contains("bad.toml") && e.contains("not a physical body"), "{e}");
    std::fs::write(&bad, "link = \"link6\"\nmass = 1.0\ncom = [0, 0, 0]\n").unwrap();
    let e = fails(&["payload", "apply", r, bad.to_str().unwrap()]);
    assert!(e.contains("bad.toml") && e.contains("\"inertia\""), "{e}");
    std::fs::write(&bad, "link = \"flange\"\nmass = 1.0\ncom = [0, 0, 0]\ninertia = { ixx = 1e-3, ixy = 0, ixz = 0, iyy = 1e-3, iyz = 0, izz = 1e-3 }\n").unwrap();
    let e = fails(&["payload", "apply", r, bad.to_str().unwrap()]);
    assert!(e.contains("no link \"flange\""), "{e}");
    assert!(nothing_in(&out), "something was written into {}", out.display());
}
