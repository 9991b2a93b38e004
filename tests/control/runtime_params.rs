//! Controllers generated with run-time parameters (`generate --runtime-params`): the generated C
//! and Rust, told a perturbed θ by `set_params`, step like the reference controllers built on the
//! reference model of the perturbed standard parameters; `check --controller` checks every kernel
//! at the robot file's θ and at the perturbed one; a non-finite θ is refused.

use super::*;

/// planar2's spec with every law, the momentum observer and the gravity safe torque.
fn spec(dir: &std::path::Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(spec_path("planar2"))
        .unwrap()
        .replace("safe_torque = \"zero\"", "safe_torque = \"gravity\"")
        + "\n[pd_feedforward]\nkp = [50.0, 30.0]\nkd = [5.0, 3.0]\n\n[momentum_observer]\ngain = 50.0\n";
    let p = dir.join("planar2_rt.control.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn config(dir: &std::path::Path, real: &str) -> armgen::Config {
    let mut gen = armgen::Config::from_description(description(&entry("planar2")));
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]).runtime_params(true).controller(spec(dir));
    if real == "float" {
        gen.precision(armgen::back::Precision::F32);
    }
    gen
}

const LAWS: [&str; 5] = ["hofa", "ct", "pd", "backstepping", "pd_ff"];

/// Steps every law of planar2 (`-DREAL=double|float`) from init after `set_params`: reads
/// NBASE θ values, the step count, then per step q, q̇, q_ref, q̇_ref, q̈_ref (2 each); prints,
/// per step, each law's tau in `LAWS` order. Exit status 3 if set_params refuses θ or accepts a NaN.
const HARNESS: &str = r#"
#include <math.h>
#include <stdio.h>
#include "planar2_control.h"
#define LAW(l) planar2_##l##_state s_##l; planar2_##l##_init(&s_##l); \
    if (!planar2_##l##_set_params(&s_##l, theta) || planar2_##l##_set_params(&s_##l, bad)) return 3;
int main(int argc, char **argv)
{
    REAL theta[PLANAR2_NBASE], bad[PLANAR2_NBASE];
    FILE *f;
    int steps, k, i;
    if (argc != 2 || !(f = fopen(argv[1], "r"))) {
        return 2;
    }
    for (i = 0; i < PLANAR2_NBASE; ++i) {
        double v;
        if (fscanf(f, "%lf", &v) != 1) {
            return 2;
        }
        theta[i] = (REAL)v;
        bad[i] = (REAL)v;
    }
    bad[PLANAR2_NBASE - 1] = (REAL)NAN;
    if (fscanf(f, "%d", &steps) != 1) {
        return 2;
    }
    LAW(hofa) LAW(ct) LAW(pd) LAW(backstepping) LAW(pd_ff)
    for (k = 0; k < steps; ++k) {
        REAL x[10], tau[5][2];
        for (i = 0; i < 10; ++i) {
            double v;
            if (fscanf(f, "%lf", &v) != 1) {
                return 2;
            }
            x[i] = (REAL)v;
        }
        planar2_hofa_step(&s_hofa, x, x + 2, x + 4, x + 6, x + 8, tau[0], NULL);
        planar2_ct_step(&s_ct, x, x + 2, x + 4, x + 6, x + 8, tau[1]);
        planar2_pd_step(&s_pd, x, x + 2, x + 4, x + 6, x + 8, tau[2]);
        planar2_backstepping_step(&s_backstepping, x, x + 2, x + 4, x + 6, x + 8, tau[3]);
        planar2_pd_ff_step(&s_pd_ff, x, x + 2, x + 4, x + 6, x + 8, tau[4]);
        for (i = 0; i < 10; ++i) {
            printf(i ? " %.17g" : "%.17g", (double)tau[i / 2][i % 2]);
        }
        printf("\n");
    }
    return 0;
}
"#;

/// The same harness in Rust, `include!`ing `planar2_control.rs` (scalar `REAL`).
fn rust_harness(control: &std::path::Path, real: &str) -> String {
    format!(
        r#"#![deny(warnings)]
include!({control:?});
use planar2_control as pc;
fn main() {{
    let text = std::fs::read_to_string(std::env::args().nth(1).unwrap()).unwrap();
    let mut w = text.split_whitespace().map(|x| x.parse::<f64>().unwrap());
    let theta: [{real}; pc::NBASE] = core::array::from_fn(|_| w.next().unwrap() as {real});
    let mut bad = theta;
    bad[pc::NBASE - 1] = {real}::NAN;
    let steps = w.next().unwrap() as usize;
    macro_rules! law {{ ($m:ident) => {{{{
        let mut s = pc::$m::init();
        assert!(pc::$m::set_params(&mut s, &theta) && !pc::$m::set_params(&mut s, &bad));
        s
    }}}} }}
    let (mut h, mut c, mut p, mut b, mut f) = (law!(hofa), law!(ct), law!(pd), law!(backstepping), law!(pd_ff));
    for _ in 0..steps {{
        let x: [[{real}; 2]; 5] = core::array::from_fn(|_| core::array::from_fn(|_| w.next().unwrap() as {real}));
        let mut tau = [[0.0; 2]; 5];
        let _ = pc::hofa::step(&mut h, &x[0], &x[1], &x[2], &x[3], &x[4], &mut tau[0], &mut [0.0; 2]);
        let _ = pc::ct::step(&mut c, &x[0], &x[1], &x[2], &x[3], &x[4], &mut tau[1]);
        let _ = pc::pd::step(&mut p, &x[0], &x[1], &x[2], &x[3], &x[4], &mut tau[2]);
        let _ = pc::backstepping::step(&mut b, &x[0], &x[1], &x[2], &x[3], &x[4], &mut tau[3]);
        let _ = pc::pd_ff::step(&mut f, &x[0], &x[1], &x[2], &x[3], &x[4], &mut tau[4]);
        let line: Vec<String> = tau.iter().flatten().map(|v| format!("{{:e}}", *v as f64)).collect();
        println!("{{}}", line.join(" "));
    }}
}}
"#
    )
}

/// A slowly moving reference and a measured state near it: (q, q̇, q_ref, q̇_ref, q̈_ref) per step.
fn trajectory(steps: usize) -> Vec<[Vec<f64>; 5]> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x7e7a);
    (0..steps)
        .map(|k| {
            let t = k as f64 * 0.002;
            let q_ref = vec![0.5 * (3.0 * t).sin(), -0.4 + 0.3 * (2.0 * t).cos()];
            let qd_ref = vec![1.5 * (3.0 * t).cos(), -0.6 * (2.0 * t).sin()];
            let qdd_ref = vec![-4.5 * (3.0 * t).sin(), -1.2 * (2.0 * t).cos()];
            let q: Vec<f64> = q_ref.iter().map(|v| v + rng.random_range(-0.05..0.05)).collect();
            let qd: Vec<f64> = qd_ref.iter().map(|v| v + rng.random_range(-0.2..0.2)).collect();
            [q, qd, q_ref, qd_ref, qdd_ref]
        })
        .collect()
}

/// Each law's reference torques along `traj`, stepped by the reference controller of `model`.
fn reference_torques(
    design: &Design,
    model: &armgen_runtime::reference::Model,
    traj: &[[Vec<f64>; 5]],
) -> Vec<Vec<f64>> {
    use armgen_runtime::reference::control::Controller;
    let ctls: Vec<Controller> = LAWS
        .iter()
        .map(|l| Controller::new(model, design.reference_common(), design.reference_law(kind(l)).unwrap()))
        .collect();
    let mut states: Vec<_> = ctls.iter().map(|c| c.init()).collect();
    traj.iter()
        .map(|x| {
            let v = |a: &[f64]| DVector::from_vec(a.to_vec());
            ctls.iter()
                .zip(&mut states)
                .flat_map(|(c, s)| {
                    c.step(s, &v(&x[0]), &v(&x[1]), &v(&x[2]), &v(&x[3]), &v(&x[4])).tau.as_slice().to_vec()
                })
                .collect()
        })
        .collect()
}

fn samples_file(dir: &std::path::Path, theta: &[f64], traj: &[[Vec<f64>; 5]]) -> std::path::PathBuf {
    let mut text: String = theta.iter().map(|v| format!("{v:e} ")).collect();
    text.push_str(&format!("\n{}\n", traj.len()));
    for x in traj {
        text.push_str(&x.iter().flatten().map(|v| format!("{v:e}")).collect::<Vec<_>>().join(" "));
        text.push('\n');
    }
    let p = dir.join("samples.txt");
    std::fs::write(&p, text).unwrap();
    p
}

fn parse(out: &str) -> Vec<Vec<f64>> {
    out.lines().map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect()).collect()
}

/// The largest relative difference of two torque sequences (NaN-propagating).
fn worst(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    assert_eq!(a.len(), b.len(), "step counts");
    max_of(a.iter().zip(b).map(|(x, y)| rel(x, y)))
}

#[test]
fn runtime_params_controllers_follow_set_params() {
    let t0 = std::time::Instant::now();
    let tmp = tempdir();
    let dir = tmp.join("runtime_params");
    std::fs::create_dir_all(&dir).unwrap();
    let out = config(&dir, "double").generate().unwrap();
    let design = out.design.as_ref().unwrap();
    let params = out.params.as_ref().unwrap();
    // check --controller: every kernel at the robot file's θ and at a perturbed θ.
    let report = armgen::check::control::check(&out, 200).unwrap();
    for r in &report.rows {
        println!("  {:55} {:.2e}  {}", r.name, r.max_abs, if r.passed() { "ok" } else { "FAILED" });
    }
    assert!(report.rows.iter().all(|r| r.passed()), "check --controller failed");
    let perturbed_rows = report.rows.iter().filter(|r| r.name.ends_with("(perturbed θ)")).count();
    // Five laws, the HOFA observer, the safe torque and the momentum observer.
    assert_eq!(perturbed_rows, 8, "rows: {:?}", report.rows.iter().map(|r| &r.name).collect::<Vec<_>>());

    // The perturbed model, as check builds it, and its θ.
    let nominal = reference(&entry("planar2"));
    let pi0: Vec<f64> = nominal.standard_parameters().iter().copied().collect();
    let pi = armgen::check::control::perturbed_parameters(&pi0, 2, 0x7e7a);
    let theta = params.base_of(&pi);
    let perturbed = nominal.with_parameters(&DVector::from_vec(pi));
    let traj = trajectory(60);
    let want = reference_torques(design, &perturbed, &traj);
    // The perturbation is large enough to see: the robot file's model commands differently.
    let gap = worst(&reference_torques(design, &nominal, &traj), &want);
    println!("reference at the file's θ vs at the perturbed θ: {gap:.3e}");
    assert!(gap > 1e-3, "the perturbation changes the commands by only {gap:.3e}");

    // Generated C, after set_params(θ).
    out.write(&dir).unwrap();
    let samples = samples_file(&dir, &theta, &traj);
    let exe = dir.join("harness_c");
    std::fs::write(dir.join("harness.c"), HARNESS).unwrap();
    run_cmd(
        std::process::Command::new("gcc")
            .args(STRICT)
            .args(["-O1", "-DREAL=double", "-I"])
            .arg(&dir)
            .arg(dir.join("harness.c"))
            .arg(dir.join("planar2_control.c"))
            .args(["-lm", "-o"])
            .arg(&exe),
    );
    let c = parse(&run_cmd(std::process::Command::new(&exe).arg(&samples)));
    let e_c = worst(&c, &want);
    println!("C after set_params vs reference at the perturbed θ: {e_c:.3e} over {} steps", traj.len());
    assert!(e_c <= 1e-10, "C: {e_c:.3e}");

    // Generated Rust, after set_params(θ).
    let main = dir.join("harness.rs");
    std::fs::write(&main, rust_harness(&dir.join("planar2_control.rs"), "f64")).unwrap();
    let (rlib, deps) = runtime_rlib();
    let bin = dir.join("harness_rust");
    run_cmd(
        std::process::Command::new("rustc")
            .args(["--edition", "2021", "-O", "-L"])
            .arg(format!("dependency={}", deps.display()))
            .arg("--extern")
            .arg(format!("armgen_runtime={}", rlib.display()))
            .arg("-o")
            .arg(&bin)
            .arg(&main),
    );
    let r = parse(&run_cmd(std::process::Command::new(&bin).arg(&samples)));
    let e_r = worst(&r, &want);
    println!("Rust after set_params vs reference at the perturbed θ: {e_r:.3e}");
    assert!(e_r <= 1e-10, "Rust: {e_r:.3e}");

    // f32: the same laws in single precision, C and Rust, within f32 rounding of the reference.
    let dir32 = dir.join("f32");
    std::fs::create_dir_all(&dir32).unwrap();
    config(&dir32, "float").generate().unwrap().write(&dir32).unwrap();
    std::fs::write(dir32.join("harness.c"), HARNESS).unwrap();
    let exe32 = dir32.join("harness_c");
    run_cmd(
        std::process::Command::new("gcc")
            .args(STRICT)
            .args(["-O1", "-DREAL=float", "-I"])
            .arg(&dir32)
            .arg(dir32.join("harness.c"))
            .arg(dir32.join("planar2_control.c"))
            .args(["-lm", "-o"])
            .arg(&exe32),
    );
    let c32 = parse(&run_cmd(std::process::Command::new(&exe32).arg(&samples)));
    let main32 = dir32.join("harness.rs");
    std::fs::write(&main32, rust_harness(&dir32.join("planar2_control.rs"), "f32")).unwrap();
    let bin32 = dir32.join("harness_rust");
    run_cmd(
        std::process::Command::new("rustc")
            .args(["--edition", "2021", "-O", "-L"])
            .arg(format!("dependency={}", deps.display()))
            .arg("--extern")
            .arg(format!("armgen_runtime={}", rlib.display()))
            .arg("-o")
            .arg(&bin32)
            .arg(&main32),
    );
    let r32 = parse(&run_cmd(std::process::Command::new(&bin32).arg(&samples)));
    let (e_c32, e_r32) = (worst(&c32, &want), worst(&r32, &want));
    println!("f32 C, Rust vs reference at the perturbed θ: {e_c32:.3e}, {e_r32:.3e}");
    assert!(e_c32 <= 1e-5 && e_r32 <= 1e-5, "f32: C {e_c32:.3e}, Rust {e_r32:.3e}");
    println!("runtime_params_controllers_follow_set_params: {:.1} s", t0.elapsed().as_secs_f64());
}
