//! Single precision: the f32 variants of every bundled robot (generated Rust in
//! `armgen_generated::<name>_f32`, generated C `generated/c/<name>_f32.c` compiled by build.rs and
//! called over FFI) against the f64 numeric reference, on random states, **element by element
//! against an error bound computed for that state**.
//!
//! The bound is the running error bound of [`f32_bound`] (see there): per element, per state.
//!
//! The test asserts `|y_f32 − y_ref| ≤ E + 1e-10 · scale` for every element of every output on
//! every state (`y_ref`: the independent numeric reference at the f32-rounded inputs; the slack
//! covers the f64 code's own error, measured at 1e-13 in generated_vs_reference), and that the
//! bound is informative (relative to each quantity's scale it stays below [`MAX_BOUND`]). It
//! prints, per robot and function: the max relative error of Rust and C, the bound, and the
//! largest ratio error / bound (how tight the bound is).

use crate::f32_bound;

use armgen::back::Precision;
use armgen::ir::schedule::Function;
use armgen_tests::*;
use f32_bound::{running_error, U};
use nalgebra::{DMatrix, DVector};

const STATES: usize = 1000;
/// Error of the f64 reference, relative to each quantity's scale (generous: measured 1.9e-13).
const REF_SLACK: f64 = 1e-10;
/// The bound itself stays below this, relative to each quantity's scale: f32 stays useful.
const MAX_BOUND: f64 = 1e-3;
/// Forward dynamics solves M q̈ = τ − C q̇ − G: its bound, relative to max |q̈|, stays below this
/// many κ₂(M) u (κ₂: the condition number of M on that state; measured up to ~600, the classic
/// c(n) for a tree LᵀDL of depth ≤ 7 with accumulated right-hand side).
const FD_BOUND_PER_KAPPA_U: f64 = 2000.0;

/// One f32 implementation of the five functions behind flat f32 slices (row-major matrices).
struct Dyn32 {
    m: F1,
    c: F2,
    g: F1,
    id: F3,
    fd: F3,
}

/// f(q) → flat f32 output.
type F1 = Box<dyn Fn(&[f32]) -> Vec<f32>>;
/// f(q, q̇) → flat f32 output.
type F2 = Box<dyn Fn(&[f32], &[f32]) -> Vec<f32>>;
/// f(q, q̇, x) → flat f32 output.
type F3 = Box<dyn Fn(&[f32], &[f32], &[f32]) -> Vec<f32>>;

/// The generated f32 Rust module `$m`.
macro_rules! rust32 {
    ($($m:ident)::+) => {{
        use $($m)::+ as r;
        const N: usize = r::DOF;
        fn a(v: &[f32]) -> [f32; N] {
            v.try_into().unwrap()
        }
        Dyn32 {
            m: Box::new(|q| {
                let mut o = [[0.0; N]; N];
                r::mass_matrix(&a(q), &mut o);
                o.iter().flatten().copied().collect()
            }),
            c: Box::new(|q, qd| {
                let mut o = [[0.0; N]; N];
                r::coriolis_matrix(&a(q), &a(qd), &mut o);
                o.iter().flatten().copied().collect()
            }),
            g: Box::new(|q| {
                let mut o = [0.0; N];
                r::gravity(&a(q), &mut o);
                o.to_vec()
            }),
            id: Box::new(|q, qd, x| {
                let mut o = [0.0; N];
                r::inverse_dynamics(&a(q), &a(qd), &a(x), &mut o);
                o.to_vec()
            }),
            fd: Box::new(|q, qd, x| {
                let mut o = [0.0; N];
                r::forward_dynamics(&a(q), &a(qd), &a(x), &mut o);
                o.to_vec()
            }),
        }
    }};
}

/// The generated f32 C functions (`$mm` … `$fd`) of a robot with `$n` joints, over FFI.
macro_rules! c32 {
    ($n:expr, $mm:ident, $cm:ident, $g:ident, $id:ident, $fd:ident) => {{
        unsafe extern "C" {
            fn $mm(q: *const f32, m: *mut f32);
            fn $cm(q: *const f32, qd: *const f32, c: *mut f32);
            fn $g(q: *const f32, g: *mut f32);
            fn $id(q: *const f32, qd: *const f32, qdd: *const f32, tau: *mut f32);
            fn $fd(q: *const f32, qd: *const f32, tau: *const f32, qdd: *mut f32);
        }
        const N: usize = $n;
        Dyn32 {
            m: Box::new(|q| {
                assert_eq!(q.len(), N);
                let mut o = vec![0.0; N * N];
                unsafe { $mm(q.as_ptr(), o.as_mut_ptr()) };
                o
            }),
            c: Box::new(|q, qd| {
                assert!(q.len() == N && qd.len() == N);
                let mut o = vec![0.0; N * N];
                unsafe { $cm(q.as_ptr(), qd.as_ptr(), o.as_mut_ptr()) };
                o
            }),
            g: Box::new(|q| {
                assert_eq!(q.len(), N);
                let mut o = vec![0.0; N];
                unsafe { $g(q.as_ptr(), o.as_mut_ptr()) };
                o
            }),
            id: Box::new(|q, qd, x| {
                assert!(q.len() == N && qd.len() == N && x.len() == N);
                let mut o = vec![0.0; N];
                unsafe { $id(q.as_ptr(), qd.as_ptr(), x.as_ptr(), o.as_mut_ptr()) };
                o
            }),
            fd: Box::new(|q, qd, x| {
                assert!(q.len() == N && qd.len() == N && x.len() == N);
                let mut o = vec![0.0; N];
                unsafe { $fd(q.as_ptr(), qd.as_ptr(), x.as_ptr(), o.as_mut_ptr()) };
                o
            }),
        }
    }};
}

/// (Rust, C) f32 implementations of a bundled robot.
fn implementations32(name: &str) -> (Dyn32, Dyn32) {
    match name {
        "sagittarius" => (
            rust32!(armgen_generated::sagittarius_f32),
            c32!(
                6,
                sagittarius_f32_mass_matrix,
                sagittarius_f32_coriolis_matrix,
                sagittarius_f32_gravity,
                sagittarius_f32_inverse_dynamics,
                sagittarius_f32_forward_dynamics
            ),
        ),
        "sagittarius_urdf" => (
            rust32!(armgen_tests::gen::sagittarius_urdf_f32),
            c32!(
                6,
                sagittarius_urdf_f32_mass_matrix,
                sagittarius_urdf_f32_coriolis_matrix,
                sagittarius_urdf_f32_gravity,
                sagittarius_urdf_f32_inverse_dynamics,
                sagittarius_urdf_f32_forward_dynamics
            ),
        ),
        "planar2" => (
            rust32!(armgen_generated::planar2_f32),
            c32!(
                2,
                planar2_f32_mass_matrix,
                planar2_f32_coriolis_matrix,
                planar2_f32_gravity,
                planar2_f32_inverse_dynamics,
                planar2_f32_forward_dynamics
            ),
        ),
        "panda" => (
            rust32!(armgen_tests::gen::panda_f32),
            c32!(
                7,
                panda_f32_mass_matrix,
                panda_f32_coriolis_matrix,
                panda_f32_gravity,
                panda_f32_inverse_dynamics,
                panda_f32_forward_dynamics
            ),
        ),
        "a1" => (
            rust32!(armgen_tests::gen::a1_f32),
            c32!(
                12,
                a1_f32_mass_matrix,
                a1_f32_coriolis_matrix,
                a1_f32_gravity,
                a1_f32_inverse_dynamics,
                a1_f32_forward_dynamics
            ),
        ),
        "features_demo" => (
            rust32!(armgen_tests::gen::features_demo_f32),
            c32!(
                7,
                features_demo_f32_mass_matrix,
                features_demo_f32_coriolis_matrix,
                features_demo_f32_gravity,
                features_demo_f32_inverse_dynamics,
                features_demo_f32_forward_dynamics
            ),
        ),
        "ur5" => (
            rust32!(armgen_tests::gen::ur5_f32),
            c32!(
                6,
                ur5_f32_mass_matrix,
                ur5_f32_coriolis_matrix,
                ur5_f32_gravity,
                ur5_f32_inverse_dynamics,
                ur5_f32_forward_dynamics
            ),
        ),
        other => panic!("no f32 implementations registered for bundled robot {other}; add it to tests/f32.rs"),
    }
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

fn round32(v: &[f64]) -> (Vec<f32>, Vec<f64>) {
    let a: Vec<f32> = v.iter().map(|&x| x as f32).collect();
    let b = a.iter().map(|&x| x as f64).collect();
    (a, b)
}

/// Per function: [max rel err Rust, max rel err C, max bound / scale, max err / bound,
/// max (bound / scale) / (κ₂(M) u)].
type Stats = [[f64; 5]; 5];

const NAMES: [&str; 5] = ["mass_matrix", "coriolis_matrix", "gravity", "inverse_dynamics", "forward_dynamics"];

fn study(e: &Entry) -> Stats {
    let reference = reference(e);
    let mut gen = armgen::Config::from_description(description(e));
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    gen.name(&format!("{}_f32", e.name)).precision(Precision::F32);
    let out = gen.generate().unwrap();
    let fun = |n: &str| out.unit.functions.iter().find(|f| f.name == n).unwrap();
    let fns: Vec<&Function> = NAMES.iter().map(|n| fun(n)).collect();
    let (rust, c) = implementations32(&e.name);
    let mut states = States::new(e, 2024);
    let mut stats = [[0.0f64; 5]; 5];
    for _ in 0..STATES {
        let (q, qd, qdd) = states.sample();
        let ((q32, q), (qd32, qd), (qdd32, qdd)) = (round32(&q), round32(&qd), round32(&qdd));
        let (vq, vqd, vqdd) =
            (DVector::from_vec(q.clone()), DVector::from_vec(qd.clone()), DVector::from_vec(qdd.clone()));
        let tau64 = reference.inverse_dynamics(&vq, &vqd, &vqdd);
        let (tau32, tau) = round32(tau64.as_slice());
        let mass = reference.mass_matrix(&vq);
        let eig = mass.clone().symmetric_eigen().eigenvalues;
        let kappa = eig.max() / eig.min();
        let want = [
            row_major(&mass),
            row_major(&reference.coriolis_matrix(&vq, &vqd)),
            reference.gravity_torque(&vq).as_slice().to_vec(),
            tau64.as_slice().to_vec(),
            reference.forward_dynamics(&vq, &vqd, &DVector::from_vec(tau.clone())).as_slice().to_vec(),
        ];
        let args: [Vec<&[f64]>; 5] = [vec![&q], vec![&q, &qd], vec![&q], vec![&q, &qd, &qdd], vec![&q, &qd, &tau]];
        let got = |d: &Dyn32| -> [Vec<f32>; 5] {
            [(d.m)(&q32), (d.c)(&q32, &qd32), (d.g)(&q32), (d.id)(&q32, &qd32, &qdd32), (d.fd)(&q32, &qd32, &tau32)]
        };
        let (gr, gc) = (got(&rust), got(&c));
        for k in 0..5 {
            let (v64, bound) = running_error(fns[k], &args[k]);
            let scale = armgen_runtime::compare::nan_max(1e-12, armgen_runtime::compare::max_abs_of(want[k].iter()));
            // The interpreter of the schedule agrees with the reference in f64: the bound is
            // computed for the program that was printed.
            let interp = rel_err(&v64, &want[k], 1e-12);
            assert!(interp < 1e-10, "{}: {}: f64 run of the schedule differs from the reference", e.name, NAMES[k]);
            for (lang, (y, col)) in [("Rust", (&gr[k], 0)), ("C", (&gc[k], 1))] {
                let mut worst = 0.0f64;
                for i in 0..y.len() {
                    let err = (y[i] as f64 - want[k][i]).abs();
                    let allowed = bound[i] + REF_SLACK * scale;
                    assert!(
                        err <= allowed,
                        "{}: f32 {lang} {} element {i}: error {err:.3e} exceeds the bound {:.3e} \
                         (value {:.6e}; q = {q:?}, qd = {qd:?})",
                        e.name,
                        NAMES[k],
                        bound[i],
                        want[k][i]
                    );
                    worst = worst.max(err);
                    if bound[i] > 0.0 {
                        stats[k][3] = stats[k][3].max(err / bound[i]);
                    }
                }
                stats[k][col] = stats[k][col].max(worst / scale);
            }
            let b = armgen_runtime::compare::nan_max(0.0, armgen_runtime::compare::max_of(bound.iter())) / scale;
            stats[k][2] = stats[k][2].max(b);
            stats[k][4] = stats[k][4].max(b / (kappa * U));
        }
    }
    stats
}

#[test]
fn f32_variants_stay_within_the_running_error_bound() {
    let robots = bundled();
    assert!(robots.len() >= 6);
    println!("f32 vs f64 reference, {STATES} random states per robot (relative to each quantity's max |value|)");
    println!(
        "{:18} {:18} {:>10} {:>10} {:>10} {:>9} {:>12}",
        "robot", "function", "Rust", "C", "bound", "err/bound", "bound/(κu)"
    );
    let mut failures = Vec::new();
    for e in &robots {
        let stats = study(e);
        for (name, s) in NAMES.iter().zip(stats) {
            let per_kappa = if name == &"forward_dynamics" { format!("{:.0}", s[4]) } else { "-".into() };
            println!(
                "{:18} {name:18} {:>10.2e} {:>10.2e} {:>10.2e} {:>9.3} {per_kappa:>12}",
                e.name, s[0], s[1], s[2], s[3]
            );
            if name == &"forward_dynamics" {
                // A solve: its error scales with the condition of M (backward-stable LᵀDL:
                // relative error ≲ c(n) κ₂(M) u).
                if s[4] >= FD_BOUND_PER_KAPPA_U {
                    failures.push(format!("{}: forward dynamics bound {:.0} κ u", e.name, s[4]));
                }
            } else if s[2] >= MAX_BOUND {
                failures.push(format!("{}: {name}: the f32 error bound reaches {:.2e} of its scale", e.name, s[2]));
            }
            // The bound is not vacuous: it is within a factor 1000 of the error actually seen.
            if s[3] < 1e-3 {
                failures.push(format!("{}: {name}: bound {:.0}x the largest error: too loose", e.name, 1.0 / s[3]));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn running_error_bound_is_exact_on_a_known_case() {
    // 0.1 is not representable: the bound of a literal is its exact rounding error, and the sum
    // 0.1 + q (q = 1, exact) carries it plus one rounding.
    let e = bundled().into_iter().find(|e| e.name == "planar2").unwrap();
    let out = armgen::Config::from_description(description(&e)).generate().unwrap();
    let m = out.unit.functions.iter().find(|f| f.name == "mass_matrix").unwrap();
    let (v, b) = running_error(m, &[&[0.0, 0.0]]);
    // planar2: M = [[3.74, 0.94], [0.94, 0.34]] at q2 = 0 (closed form in urdf/planar2.urdf).
    let expect = [3.74, 0.94, 0.94, 0.34];
    for i in 0..4 {
        assert!((v[i] - expect[i]).abs() < 1e-12, "M[{i}] = {}", v[i]);
        // Every literal and every rounding is below 2u |value| here; a few operations each.
        assert!(b[i] > 0.0 && b[i] < 20.0 * U * expect[i], "bound of M[{i}] = {:e}", b[i]);
        // ... and at least the rounding of the value itself (the literal of M[1][1] is exactly
        // that; 1e-15 covers the closed form's last digit).
        let f32_value = (v[i] as f32) as f64;
        assert!((f32_value - v[i]).abs() <= b[i] + 1e-15, "the rounding of M[{i}] alone exceeds its bound");
    }
}

#[path = "mcu/control32.rs"]
#[allow(dead_code)]
mod control32;

fn run_checked(cmd: &mut std::process::Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Worst relative torque difference of a free-running f32 controller against f64 along the seed
/// experiment, relative to the run's torque scale max |τ_f64| (measured: see the printed table).
const FREE_RUN_MAX: f64 = 1e-3;

/// Every sagittarius controller generated in f32 (`--precision f32`, C and Rust from the same
/// plans as the f64 ones):
/// * the C compiles warning-free under `cli/strict-c-flags.txt` plus `-Wfloat-conversion` (which
///   includes `-Wdouble-promotion`) with gcc and clang, and contains no `double`;
/// * along the f64 seed experiment (5 s at 1 kHz, each law in its own closed loop), the f32 step
///   is given the f64 controller's state rounded to f32 before every sample ("injected"): every
///   kernel output it commits (the command, the observer state) is within the running error
///   bound of the f32 program at those inputs, element by element, for C and Rust;
/// * stepped freely (its own f32 state) along the same measured trajectory, its torque stays
///   within [`FREE_RUN_MAX`] of the f64 torque, relative to the torque scale; the worst
///   difference is printed per law.
#[test]
fn f32_controllers_stay_within_the_running_error_bound_of_f64() {
    let e = bundled().into_iter().find(|e| e.name == "sagittarius").unwrap();
    let dir = scratch("f32-control");
    let mut gen = armgen::Config::from_description(description(&e));
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    gen.name("sagittarius_f32").precision(Precision::F32).controller(root().join("urdf/sagittarius.control.toml"));
    let out = gen.generate().unwrap();
    out.write(&dir).unwrap();
    assert!(out.warnings.iter().all(|w| !w.contains("controller")), "{:?}", out.warnings);
    let cu = out.control.as_ref().expect("f32 output has controllers");
    assert_eq!(cu.laws.len(), 4, "every law of the seed spec");
    let c_src = out.files.iter().find(|f| f.name == "sagittarius_f32_control.c").unwrap();
    let h_src = out.files.iter().find(|f| f.name == "sagittarius_f32_control.h").unwrap();
    for (what, text) in [("C source", &c_src.contents), ("header", &h_src.contents)] {
        let code: Vec<&str> = text.lines().filter(|l| !l.trim_start().starts_with('*')).collect();
        assert!(code.iter().all(|l| !l.contains("double")), "the f32 controller {what} uses double");
    }
    let strict = std::fs::read_to_string(root().join("cli/strict-c-flags.txt")).unwrap();
    let strict: Vec<&str> = strict.split_whitespace().collect();
    for cc in ["gcc", "clang"] {
        let have = std::process::Command::new(cc).arg("--version").output().is_ok_and(|o| o.status.success());
        if !have {
            assert!(cc != "gcc", "gcc is needed for this test");
            continue;
        }
        run_checked(
            std::process::Command::new(cc)
                .current_dir(&dir)
                .args(&strict)
                .args(["-Wfloat-conversion", "-O2", "-c", "sagittarius_f32_control.c", "-o"])
                .arg(format!("{cc}_control.o")),
        );
    }
    // The Rust: one program for every law, compiled against the runtime.
    let main = dir.join("harness.rs");
    std::fs::write(
        &main,
        control32::rust_harness(&cu.laws, "sagittarius_f32", &dir.join("sagittarius_f32_control.rs"), 6),
    )
    .unwrap();
    let (rlib, deps) = runtime_rlib();
    run_checked(
        std::process::Command::new("rustc")
            .args(["--edition", "2021", "-O"])
            .arg("-L")
            .arg(format!("dependency={}", deps.display()))
            .arg("--extern")
            .arg(format!("armgen_runtime={}", rlib.display()))
            .arg("-o")
            .arg(dir.join("rust_harness"))
            .arg(&main),
    );
    println!("f32 controllers vs f64 along the seed experiment (sagittarius, 5 s at 1 kHz):");
    println!(
        "  {:14} {:>7} {:>13} {:>13} {:>10} {:>14} {:>12}",
        "law", "samples", "inj err/scale", "bound/scale", "err/bound", "free |Δτ|/scale", "C vs Rust"
    );
    for law in &cu.laws {
        let id = law.kind.id();
        let samples = control32::f64_closed_loop(law, cu.dt);
        let traj = dir.join(format!("{id}.traj"));
        std::fs::write(&traj, control32::trajectory_file(law, &samples)).unwrap();
        let harness = dir.join(format!("{id}.c"));
        std::fs::write(&harness, control32::c_harness(law, "sagittarius_f32", 6)).unwrap();
        let exe = dir.join(format!("{id}_c"));
        run_checked(
            std::process::Command::new("gcc")
                .current_dir(&dir)
                .args(["-std=c99", "-O2", "-I."])
                .arg(&harness)
                .arg("gcc_control.o")
                .arg("-o")
                .arg(&exe)
                .arg("-lm"),
        );
        let runs = |mode: &str| {
            let c = control32::parse(law, &run_checked(std::process::Command::new(&exe).arg(mode).arg(&traj)), 6);
            let r = control32::parse(
                law,
                &run_checked(std::process::Command::new(dir.join("rust_harness")).arg(id).arg(mode).arg(&traj)),
                6,
            );
            assert_eq!((c.len(), r.len()), (samples.len(), samples.len()), "{id} {mode}: sample count");
            (c, r)
        };
        let (ci, ri) = runs("inject");
        let (cf, rf) = runs("free");
        // Injected: every step's committed outputs within the running bound.
        let fields: Vec<_> = law.step.joint_fields().map(|(id, _)| id).collect();
        let (mut worst_rel, mut worst_bound, mut worst_ratio) = (0.0f64, 0.0f64, 0.0f64);
        for (k, smp) in samples.iter().enumerate() {
            let signals: [Vec<f64>; 5] = std::array::from_fn(|i| control32::round(&smp.signals[i]));
            let state = control32::round_state(&smp.state);
            let inputs = control32::PlanStep::inputs(law, &state, &signals);
            let refs: Vec<&[f64]> = inputs.iter().map(Vec::as_slice).collect();
            let (v, bound) = running_error(&law.kernel, &refs);
            let mut offset = 0;
            for sink in &law.step.outputs {
                let (want, err) = (&v[offset..offset + 6], &bound[offset..offset + 6]);
                offset += 6;
                let got: [&[f64]; 2] = match *sink {
                    armgen::control::plan::Sink::Command => [&ci[k].tau, &ri[k].tau],
                    armgen::control::plan::Sink::Commit { field, .. } => {
                        let j = fields.iter().position(|f| *f == field).unwrap();
                        [&ci[k].fields[j], &ri[k].fields[j]]
                    }
                    armgen::control::plan::Sink::Raw => continue,
                };
                let scale = armgen_runtime::compare::nan_max(1e-12, armgen_runtime::compare::max_abs_of(want.iter()));
                for (lang, g) in ["C", "Rust"].iter().zip(got) {
                    assert!(ci[k].status & 6 == 0, "{id}: sample {k}: status {}", ci[k].status);
                    for i in 0..6 {
                        let d = (g[i] - want[i]).abs();
                        assert!(
                            d <= err[i] + REF_SLACK * scale,
                            "{id} ({lang}, injected): sample {k} output {sink:?} [{i}]: {} vs f64 {}: error {d:.3e} > bound {:.3e}",
                            g[i],
                            want[i],
                            err[i]
                        );
                        worst_rel = worst_rel.max(d / scale);
                        worst_bound = worst_bound.max(err[i] / scale);
                        if err[i] > 0.0 {
                            worst_ratio = worst_ratio.max(d / err[i]);
                        }
                    }
                }
            }
        }
        // Free running: the f32 controller's own state along the f64 trajectory.
        let scale = armgen_runtime::compare::nan_max(
            1e-12,
            armgen_runtime::compare::max_abs_of(samples.iter().flat_map(|s| &s.tau)),
        );
        let mut worst_free = 0.0f64;
        let mut c_vs_rust = 0.0f64;
        for (k, smp) in samples.iter().enumerate() {
            for i in 0..6 {
                let d = (cf[k].tau[i] - smp.tau[i]).abs() / scale;
                worst_free = armgen_runtime::compare::nan_max(worst_free, d);
                c_vs_rust = armgen_runtime::compare::nan_max(c_vs_rust, (cf[k].tau[i] - rf[k].tau[i]).abs() / scale);
            }
        }
        println!(
            "  {:14} {:>7} {:>13.2e} {:>13.2e} {:>10.3} {:>14.2e} {:>12.1e}",
            id,
            samples.len(),
            worst_rel,
            worst_bound,
            worst_ratio,
            worst_free,
            c_vs_rust
        );
        assert!(samples.len() >= 1000, "{id}: the f64 seed run diverged after {} samples", samples.len());
        assert!(worst_free <= FREE_RUN_MAX, "{id}: the free-running f32 torque is {worst_free:.2e} of scale from f64");
        assert!(c_vs_rust <= FREE_RUN_MAX, "{id}: C and Rust f32 differ by {c_vs_rust:.2e} of scale");
    }
}
