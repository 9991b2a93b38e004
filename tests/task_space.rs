//! Task-space functions (frame poses, Jacobians, J̇ q̇) and the derivatives of inverse and
//! forward dynamics: the check's rows on every bundled robot and on random trees, identities
//! along trajectories, the emitted C compiled with the strict flags, frame selection and
//! escaping, and Pinocchio (`tests/pinocchio_task.py`) on UR5 and Panda.

use armgen::check::{check, Report};
use armgen::ir::schedule::Function;
use armgen::{Config, Output};
use armgen_cli::random::{random_robot, RandomRobot};
use armgen_runtime::compare::MaxError;
use armgen_tests::root;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};

/// The rows of the task-space checks (see `armgen::check`).
const TASK_ROWS: [&str; 8] = [
    "frame poses vs reference forward walk",
    "frame Jacobians vs reference velocity recursion",
    "J qd = reference frame velocity",
    "J qdd + Jdot qd = reference frame acceleration",
    "inverse_dynamics_derivatives vs central differences",
    "forward_dynamics_derivatives vs central differences",
    "M dqdd/dx = -dtau/dx at qdd = FD",
    "minv M = I",
];

fn assert_task_rows(report: &Report, what: &str) {
    for name in TASK_ROWS {
        let row = report.rows.iter().find(|r| r.name == name).unwrap_or_else(|| panic!("{what}: no row \"{name}\""));
        assert!(row.passed(), "{what}: {name}: {:e} > {:e}\n{report}", row.max_rel, row.tol);
    }
    assert!(report.passed(), "{what}:\n{report}");
}

fn func<'a>(out: &'a Output, name: &str) -> &'a Function {
    out.unit.functions.iter().find(|f| f.name == name).unwrap_or_else(|| panic!("no function {name}"))
}

/// Every robot of generated/bundled.toml and tests/robots.toml (each file once), with its
/// gravity, as the bundle generates it.
fn bundled() -> Vec<(String, Config)> {
    let mut robots: Vec<toml::Value> = Vec::new();
    for manifest in ["generated/bundled.toml", "tests/robots.toml"] {
        let text = std::fs::read_to_string(root().join(manifest)).unwrap();
        let manifest: toml::Value = toml::from_str(&text).unwrap();
        for r in manifest["robot"].as_array().unwrap() {
            if !robots.iter().any(|x| x["file"] == r["file"]) {
                robots.push(r.clone());
            }
        }
    }
    assert!(robots.len() >= 5, "the manifests list {} robots", robots.len());
    robots
        .iter()
        .map(|r| {
            let file = r["file"].as_str().unwrap();
            let mut config = Config::new(root().join(file));
            if let Some(g) = r.get("gravity").and_then(|g| g.as_array()) {
                let g: Vec<f64> = g.iter().map(|x| x.as_float().unwrap()).collect();
                config.gravity([g[0], g[1], g[2]]);
            }
            (file.to_string(), config)
        })
        .collect()
}

#[test]
fn bundled_robots_pass_every_task_row() {
    for (file, mut config) in bundled() {
        let out = config.functions(&["all"]).generate().unwrap();
        assert!(!out.unit.frames.is_empty(), "{file}: no default frame");
        let (report, _) = check(&out, 60).unwrap();
        assert_task_rows(&report, &file);
    }
}

fn random_trees() -> Vec<(String, Config)> {
    let opts = [
        RandomRobot { dof: 5, ..Default::default() },
        RandomRobot { dof: 7, branching: 0.4, prismatic: 0.3, fixed: 0.3, generic_axes: true },
        RandomRobot { dof: 9, branching: 0.5, prismatic: 0.2, fixed: 0.2, generic_axes: false },
        RandomRobot { dof: 4, branching: 0.0, prismatic: 0.5, fixed: 0.5, generic_axes: true },
    ];
    let mut v = Vec::new();
    for (k, opt) in opts.iter().enumerate() {
        for seed in 0..3u64 {
            let desc = random_robot(100 * k as u64 + seed, *opt);
            v.push((format!("random tree {opt:?} seed {seed}"), Config::from_description(desc)));
        }
    }
    v
}

#[test]
fn random_trees_pass_every_task_row() {
    for (what, mut config) in random_trees() {
        let out = config.functions(&["all"]).generate().unwrap();
        let (report, _) = check(&out, 30).unwrap();
        assert_task_rows(&report, &what);
    }
}

fn random_state(rng: &mut rand_chacha::ChaCha8Rng, n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut v = |s: f64| (0..n).map(|_| rng.random_range(-s..s)).collect::<Vec<f64>>();
    (v(3.0), v(2.0), v(5.0))
}

/// Along q(t) = q + q̇ t + q̈ t²/2: d/dt (J(q(t)) q̇(t)) at t = 0 by a central difference in
/// time equals J q̈ + J̇ q̇. The difference's truncation error is h² times third derivatives of
/// the motion (about 1e-8 of the scale at h = 1e-4 with these speeds) and its rounding about
/// 1e-16 / h = 1e-12: a tolerance of 1e-6 relative is two orders above both.
#[test]
fn jdot_qd_is_the_time_derivative_of_j_qd() {
    let mut configs = vec![("panda".to_string(), Config::new(root().join("urdf/panda.urdf")))];
    configs.extend(random_trees().into_iter().skip(3).take(3));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for (what, mut config) in configs {
        let out = config.functions(&["all"]).generate().unwrap();
        let n = out.robot.model.dof();
        let ids = armgen::derive::task::frame_identifiers(&out.unit.frames);
        let mut err = MaxError::new();
        for id in &ids {
            let (fj, fa) = (func(&out, &format!("{id}_jacobian")), func(&out, &format!("{id}_jdot_qd")));
            for _ in 0..20 {
                let (q, qd, qdd) = random_state(&mut rng, n);
                let v_at = |t: f64| -> DVector<f64> {
                    let qt: Vec<f64> = (0..n).map(|i| q[i] + qd[i] * t + 0.5 * qdd[i] * t * t).collect();
                    let qdt: Vec<f64> = (0..n).map(|i| qd[i] + qdd[i] * t).collect();
                    DMatrix::from_row_slice(6, n, &fj.run(&[&qt])[0]) * DVector::from_vec(qdt)
                };
                let h = 1e-4;
                let fd = (v_at(h) - v_at(-h)) / (2.0 * h);
                let j = DMatrix::from_row_slice(6, n, &fj.run(&[&q])[0]);
                let got = j * DVector::from_vec(qdd.clone()) + DVector::from_vec(fa.run(&[&q, &qd])[0].clone());
                let scale = fd.amax().max(1.0);
                err.add_scaled(got.as_slice(), fd.as_slice(), scale);
            }
        }
        assert!(err.within(1e-6), "{what}: d/dt (J qd) vs J qdd + Jdot qd: {err:?}");
    }
}

/// τ = M q̈ + C(q, q̇) q̇ + G with C linear in q̇, so column j of ∂τ/∂q̇ is
/// `C(q, q̇) e_j + C(q, e_j) q̇` — with the generated Coriolis matrix, to rounding.
#[test]
fn dtau_dqd_is_c_plus_dc_dqd_times_qd() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut configs: Vec<(String, Config)> = bundled().into_iter().take(4).collect();
    configs.extend(random_trees().into_iter().skip(4).take(2));
    for (what, mut config) in configs {
        let out = config.functions(&["all"]).generate().unwrap();
        let n = out.robot.model.dof();
        let (fc, fd) = (func(&out, "coriolis_matrix"), func(&out, "inverse_dynamics_derivatives"));
        let mut err = MaxError::new();
        for _ in 0..20 {
            let (q, qd, qdd) = random_state(&mut rng, n);
            let dtau_dqd = DMatrix::from_row_slice(n, n, &fd.run(&[&q, &qd, &qdd])[1]);
            let c = DMatrix::from_row_slice(n, n, &fc.run(&[&q, &qd])[0]);
            let mut want = c.clone();
            for j in 0..n {
                let mut e = vec![0.0; n];
                e[j] = 1.0;
                let cj = DMatrix::from_row_slice(n, n, &fc.run(&[&q, &e])[0]);
                let col = &cj * DVector::from_vec(qd.clone());
                for i in 0..n {
                    want[(i, j)] += col[i];
                }
            }
            err.add(dtau_dqd.as_slice(), want.as_slice());
        }
        assert!(err.within(1e-10), "{what}: dtau/dqd vs C + (dC/dqd) qd: {err:?}");
    }
}

/// The emitted C of the new functions, compiled with the strict flags and run on the check's
/// states, equals the interpreted unit (the `C = interpreter` row covers every function).
#[test]
fn emitted_c_compiles_strictly_and_matches() {
    for file in ["urdf/panda.urdf", "urdf/quadruped_a1.urdf"] {
        let mut config = Config::new(root().join(file));
        config.langs(&[armgen::Lang::C]);
        let report =
            armgen_cli::check_c::check_with(&config, 20, &armgen_cli::check_c::CCompiler::Command("cc".into()))
                .unwrap();
        let row = report.rows.iter().find(|r| r.name.starts_with("C = interpreter")).expect("a C row");
        assert!(row.passed() && report.passed(), "{file}:\n{report}");
        let out = config.functions(&["all"]).generate().unwrap();
        let h = &out.files.iter().find(|f| f.name.ends_with(".h")).unwrap().contents;
        let upper = out.unit.name.to_ascii_uppercase();
        assert!(h.contains(&format!("#define {upper}_FRAMES {}", out.unit.frames.len())), "{file}");
        assert!(h.contains(&format!("double jac[6 * {upper}_DOF]")), "{file}");
        assert!(h.contains("double pose[16]") && h.contains("double acc[6]"), "{file}");
    }
}

#[test]
fn frames_are_selected_in_order_and_unknown_names_list_the_links() {
    let mut config = Config::new(root().join("urdf/panda.urdf"));
    config.frames(&["panda_link4", "panda_link0", "panda_link4"]);
    let out = config.functions(&["all"]).generate().unwrap();
    assert_eq!(out.unit.frames, ["panda_link4", "panda_link0"]);
    let (report, _) = check(&out, 20).unwrap();
    assert_task_rows(&report, "panda with chosen frames");
    // The root link: identity pose, zero Jacobian.
    let pose = &func(&out, "panda_link0_pose").run(&[&[0.3; 7]])[0];
    assert_eq!(pose, &[1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let err = Config::new(root().join("urdf/panda.urdf")).frames(&["tool0"]).generate().unwrap_err().to_string();
    assert!(err.contains("tool0") && err.contains("panda_link8") && err.contains("--frames"), "{err}");
}

/// A hostile link name reaches the generated files only escaped: identifiers legal, strings
/// and comments escaped; the C compiles with the strict flags and the Rust parses.
#[test]
fn hostile_link_names_are_escaped() {
    let mut desc = random_robot(5, RandomRobot { dof: 3, ..Default::default() });
    let last = desc.links.len() - 1;
    desc.links[last].name = "tool */ \"x\" ??= \\ \u{202e}ok".into();
    desc.links[last - 1].name = "tool-x".into();
    let mut config = Config::from_description(desc);
    config.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    config.frames(&["tool */ \"x\" ??= \\ \u{202e}ok", "tool-x"]);
    let out = config.functions(&["all"]).generate().unwrap();
    let names: Vec<&str> = out.unit.functions.iter().map(|f| f.name.as_str()).collect();
    assert!(names.contains(&"tool_x_ok_pose") && names.contains(&"tool_x_pose"), "{names:?}");
    for f in &out.files {
        assert!(!f.contents.contains('\u{202e}') && !f.contents.contains("*/ \"x\""), "{}", f.name);
    }
    let report =
        armgen_cli::check_c::check_with(&config, 5, &armgen_cli::check_c::CCompiler::Command("cc".into())).unwrap();
    assert!(report.passed(), "{report}");
}

/// q, q̇, q̈ and τ = ID(q, q̇, q̈).
type State = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

/// Pinocchio on the same URDF (taken exactly as written): poses, LOCAL_WORLD_ALIGNED Jacobians,
/// classical accelerations at q̈ = 0 (J̇ q̇), computeRNEADerivatives and computeABADerivatives.
#[test]
fn pinocchio_agrees_on_ur5_and_panda() {
    for (file, frame) in [("urdf/ur5.urdf", "ee_link"), ("urdf/panda.urdf", "panda_link8")] {
        let path = root().join(file);
        let mut config = Config::new(&path);
        config.exact(true).frames(&[frame]);
        let out = config.functions(&["all"]).generate().unwrap();
        let n = out.robot.model.dof();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let states: Vec<State> = (0..30)
            .map(|_| {
                let (q, qd, qdd) = random_state(&mut rng, n);
                let tau = func(&out, "inverse_dynamics").run(&[&q, &qd, &qdd])[0].clone();
                (q, qd, qdd, tau)
            })
            .collect();
        let input: String = states
            .iter()
            .map(|(a, b, c, d)| {
                a.iter().chain(b).chain(c).chain(d).map(|x| format!("{x:?}")).collect::<Vec<_>>().join(" ") + "\n"
            })
            .collect();
        let script = root().join("tests/pinocchio_task.py");
        let mut child = std::process::Command::new("python3")
            .arg(&script)
            .arg(&path)
            .arg(frame)
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("python3 is needed for the Pinocchio comparison (CI installs it with .ci/pip-requirements.txt)");
        std::io::Write::write_all(child.stdin.as_mut().unwrap(), input.as_bytes()).unwrap();
        let result = child.wait_with_output().unwrap();
        assert!(
            result.status.success(),
            "{} failed (pinocchio missing? pip install -r .ci/pip-requirements.txt): {}",
            script.display(),
            String::from_utf8_lossy(&result.stderr)
        );
        let text = String::from_utf8(result.stdout).unwrap();
        let mut lines = text.lines();
        let joints: Vec<String> = lines.next().unwrap().split(' ').map(String::from).collect();
        assert_eq!(joints, out.robot.model.joint_names(), "{file}: joint order");
        let id = armgen::derive::task::frame_identifiers(&out.unit.frames)[0].clone();
        let labels = ["pose", "jacobian", "jdot_qd", "dtau_dq", "dtau_dqd", "dqdd_dq", "dqdd_dqd", "minv"];
        let mut errs = vec![MaxError::new(); labels.len()];
        for ((q, qd, qdd, tau), line) in states.iter().zip(lines) {
            let want: Vec<f64> = line.split(' ').map(|t| t.parse().unwrap()).collect();
            let mut got: Vec<Vec<f64>> = Vec::new();
            got.push(func(&out, &format!("{id}_pose")).run(&[q])[0].clone());
            got.push(func(&out, &format!("{id}_jacobian")).run(&[q])[0].clone());
            got.push(func(&out, &format!("{id}_jdot_qd")).run(&[q, qd])[0].clone());
            got.extend(func(&out, "inverse_dynamics_derivatives").run(&[q, qd, qdd]));
            got.extend(func(&out, "forward_dynamics_derivatives").run(&[q, qd, tau]));
            let mut at = 0;
            for (k, g) in got.iter().enumerate() {
                errs[k].add(g, &want[at..at + g.len()]);
                at += g.len();
            }
            assert_eq!(at, want.len(), "{file}: output sizes");
        }
        for (label, e) in labels.iter().zip(&errs) {
            println!("{file} {label} vs Pinocchio: max rel {:.2e}", e.rel);
            assert!(e.within(1e-9), "{file}: {label} vs Pinocchio: {e:?}");
        }
    }
}

use crate::f32_bound;

/// The f32 C of the task-space functions, compiled with the strict flags and run, within the
/// running error bound of the same program (tests/f32_bound.rs, as for the dynamics in
/// tests/f32.rs) of the f64 value at the f32-rounded inputs, plus 1e-10 of the scale for the f64
/// program's own error; and the bound stays below 1e-3 of the scale (f32 stays useful). The
/// forward-dynamics derivatives solve with M twice (q̈ = FD inside ∂τ/∂x, then −M⁻¹ ∂τ/∂x), so
/// their bound is held, per state, to 2000 κ₂(M)² u, the square of tests/f32.rs's bound for
/// forward dynamics.
#[test]
fn f32_c_of_the_task_functions_is_within_its_error_bound() {
    let dir = tempfile_dir("f32_task");
    for file in ["urdf/panda.urdf", "urdf/quadruped_a1.urdf"] {
        let mut config = Config::new(root().join(file));
        config.langs(&[armgen::Lang::C]).precision(armgen::back::Precision::F32);
        let out = config.functions(&["all"]).generate().unwrap();
        let name = &out.unit.name;
        let n = out.robot.model.dof();
        for f in &out.files {
            std::fs::write(dir.join(&f.name), &f.contents).unwrap();
        }
        let task = armgen::check::task_function_names(&out);
        let fs: Vec<&Function> = task.iter().map(|t| func(&out, t)).collect();
        // A harness: reads q, qd, x (qdd or tau) per line, prints every output of every function.
        let mut c = format!(
            "#include <stdio.h>\n#include \"{name}.h\"\nint main(void) {{\n    float q[{n}], qd[{n}], x[{n}];\n"
        );
        c.push_str("    float o0[4096], o1[4096], o2[4096];\n");
        c.push_str(&format!(
            "    for (;;) {{\n        for (int i = 0; i < {n}; ++i) if (scanf(\"%f\", &q[i]) != 1) return 0;\n        for (int i = 0; i < {n}; ++i) if (scanf(\"%f\", &qd[i]) != 1) return 1;\n        for (int i = 0; i < {n}; ++i) if (scanf(\"%f\", &x[i]) != 1) return 1;\n"
        ));
        for f in &fs {
            let args: Vec<&str> = ["q", "qd", "x"][..f.inputs.len()].to_vec();
            let outs: Vec<&str> = ["o0", "o1", "o2"][..f.outputs.len()].to_vec();
            c.push_str(&format!("        {name}_{}({}, {});\n", f.name, args.join(", "), outs.join(", ")));
            for (o, p) in outs.iter().zip(&f.outputs) {
                c.push_str(&format!(
                    "        for (int i = 0; i < {}; ++i) printf(\"%.17g \", (double){o}[i]);\n",
                    p.shape.len()
                ));
            }
        }
        c.push_str("        printf(\"\\n\");\n    }\n}\n");
        std::fs::write(dir.join("harness.c"), c).unwrap();
        let exe = dir.join(format!("{name}_harness"));
        let status = std::process::Command::new("cc")
            .args(armgen_cli::check_c::strict_c_flags())
            .arg("-O2")
            .arg(dir.join("harness.c"))
            .arg(dir.join(format!("{name}.c")))
            .arg("-o")
            .arg(&exe)
            .arg("-lm")
            .output()
            .expect("a C compiler named cc");
        assert!(status.status.success(), "{file}: {}", String::from_utf8_lossy(&status.stderr));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let states: Vec<[Vec<f64>; 3]> = (0..100)
            .map(|_| {
                let (q, qd, qdd) = random_state(&mut rng, n);
                let r = |v: Vec<f64>| v.iter().map(|x| *x as f32 as f64).collect::<Vec<f64>>();
                [r(q), r(qd), r(qdd)]
            })
            .collect();
        let input: String = states
            .iter()
            .map(|s| s.iter().flatten().map(|x| format!("{:.9e}", x)).collect::<Vec<_>>().join(" ") + "\n")
            .collect();
        let mut child = std::process::Command::new(&exe)
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::io::Write::write_all(child.stdin.as_mut().unwrap(), input.as_bytes()).unwrap();
        let result = child.wait_with_output().unwrap();
        assert!(result.status.success(), "{file}: the f32 harness failed");
        let text = String::from_utf8(result.stdout).unwrap();
        let mut worst = vec![(0.0f64, 0.0f64); fs.len()];
        let fm = func(&out, "mass_matrix");
        for (s, line) in states.iter().zip(text.lines()) {
            let eig = DMatrix::from_row_slice(n, n, &fm.run(&[&s[0]])[0]).symmetric_eigenvalues();
            let kappa = eig.max() / eig.min();
            let got: Vec<f64> = line.split_whitespace().map(|t| t.parse().unwrap()).collect();
            let mut at = 0;
            for (k, f) in fs.iter().enumerate() {
                let inputs: Vec<&[f64]> = s[..f.inputs.len()].iter().map(|v| v.as_slice()).collect();
                let (values, bounds) = f32_bound::running_error(f, &inputs);
                let scale = armgen_runtime::compare::nan_max(armgen_runtime::compare::max_abs_of(values.iter()), 1e-30);
                for (i, (v, e)) in values.iter().zip(&bounds).enumerate() {
                    let g = got[at + i];
                    assert!(
                        (g - v).abs() <= e + 1e-10 * scale,
                        "{file} {}: element {i}: f32 {g} vs {v} beyond the bound {e:e}",
                        f.name
                    );
                    worst[k].0 = worst[k].0.max((g - v).abs() / scale);
                    let limit = if f.name == "forward_dynamics_derivatives" { 2000.0 * kappa * kappa } else { 1.0 };
                    worst[k].1 = worst[k].1.max(e / scale / limit);
                }
                at += values.len();
            }
            assert_eq!(at, got.len(), "{file}: output count");
        }
        for (f, (err, bound)) in fs.iter().zip(&worst) {
            let per = if f.name == "forward_dynamics_derivatives" { " / (2000 kappa^2)" } else { "" };
            println!("{file} {}: f32 error {err:.1e}, bound{per} {bound:.1e} (relative to the scale)", f.name);
            let max = if f.name == "forward_dynamics_derivatives" { f32_bound::U } else { 1e-3 };
            assert!(*bound < max, "{file} {}: bound{per} {bound:e} is not informative", f.name);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A fresh temporary folder of this test (removed by the test when it passes).
fn tempfile_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("armgen-task-space-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
