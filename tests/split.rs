//! A robot large enough that its generated C is printed in parts (`Function::split`: helpers of
//! bounded size passing the values that cross a cut through a carry array), compiled with
//! `gcc -O1` and strict warnings as errors, against the independent numeric reference on random
//! states: every output of every function, to [`TOL`] of its quantity's scale. NaN fails.

use armgen::ir::schedule::SplitLimits;
use armgen_cli::random::{random_robot, RandomRobot};
use armgen_runtime::reference::Model as Reference;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use std::process::Command;

/// A random serial chain with generic axes (the scaling study's kind of robot), large enough
/// that M, C, FD and the fused M, C, G are split (a 24-DOF chain works the same, in twice the
/// compile time).
const DOF: usize = 16;
const STATES: usize = 50;
const TOL: f64 = 1e-9;

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

fn run(cmd: &mut Command) -> Vec<u8> {
    let out = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(out.status.success(), "{cmd:?} failed:\n{}", String::from_utf8_lossy(&out.stderr));
    out.stdout
}

/// max |a − b| over the scale of `b`; NaN on any NaN (the shared NaN-safe comparison).
fn err(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    armgen_runtime::compare::rel_err(a, b, 1e-12)
}

#[test]
fn a_split_16_dof_chain_compiles_and_matches_the_reference() {
    let desc = random_robot(DOF as u64, RandomRobot { dof: DOF, ..Default::default() });
    let reference = Reference::new(&desc.to_reference()).unwrap();
    let out = armgen::Config::from_description(desc)
        .langs(&[armgen::Lang::C, armgen::Lang::Rust])
        .functions(&["dynamics", "fused"])
        .generate()
        .unwrap();
    let split: Vec<(&str, usize)> =
        out.unit.functions.iter().filter_map(|f| f.split().map(|s| (f.name.as_str(), s.parts.len()))).collect();
    println!("parts: {split:?}");
    // The large functions are split, and the default limits are what the C shows.
    for name in ["mass_matrix", "coriolis_matrix", "forward_dynamics", "mass_coriolis_gravity"] {
        assert!(split.iter().any(|(n, p)| *n == name && *p >= 2), "{name} is not split: {split:?}");
    }
    assert!(out.unit.functions.iter().all(|f| f.split() == f.split_with(SplitLimits::default())));
    let name = &out.unit.name;
    let dir = std::env::temp_dir().join(format!("armgen-split-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    out.write(&dir).unwrap();
    let c_text = std::fs::read_to_string(dir.join(format!("{name}.c"))).unwrap();
    assert!(c_text.contains("_part1("), "no part helpers in the C");
    let up = name.to_ascii_uppercase();
    let harness = format!(
        r#"#include <stdio.h>
#include "{name}.h"
#define N {up}_DOF
int main(void)
{{
    static double q[N], qd[N], qdd[N], tau[N], m[N * N], c[N * N], g[N], id[N], fd[N], m2[N * N], c2[N * N], g2[N];
    while (fread(q, sizeof q, 1, stdin) == 1 && fread(qd, sizeof qd, 1, stdin) == 1
           && fread(qdd, sizeof qdd, 1, stdin) == 1 && fread(tau, sizeof tau, 1, stdin) == 1) {{
        {name}_mass_matrix(q, m);
        {name}_coriolis_matrix(q, qd, c);
        {name}_gravity(q, g);
        {name}_inverse_dynamics(q, qd, qdd, id);
        {name}_forward_dynamics(q, qd, tau, fd);
        {name}_mass_coriolis_gravity(q, qd, m2, c2, g2);
        fwrite(m, sizeof m, 1, stdout); fwrite(c, sizeof c, 1, stdout); fwrite(g, sizeof g, 1, stdout);
        fwrite(id, sizeof id, 1, stdout); fwrite(fd, sizeof fd, 1, stdout);
        fwrite(m2, sizeof m2, 1, stdout); fwrite(c2, sizeof c2, 1, stdout); fwrite(g2, sizeof g2, 1, stdout);
    }}
    return 0;
}}
"#
    );
    std::fs::write(dir.join("harness.c"), harness).unwrap();
    run(Command::new("gcc")
        .args(["-O1", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wdouble-promotion"])
        .args(["-Wshadow", "-Wcast-qual", "-Werror", "-I"])
        .arg(&dir)
        .arg(dir.join("harness.c"))
        .arg(dir.join(format!("{name}.c")))
        .args(["-lm", "-o"])
        .arg(dir.join("harness")));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut states = Vec::new();
    let mut input = Vec::new();
    for _ in 0..STATES {
        let v =
            |rng: &mut rand_chacha::ChaCha8Rng, a: f64| (0..DOF).map(|_| rng.random_range(-a..a)).collect::<Vec<_>>();
        let (q, qd, qdd) = (v(&mut rng, std::f64::consts::PI), v(&mut rng, 2.0), v(&mut rng, 5.0));
        let tau = reference.inverse_dynamics(
            &DVector::from_vec(q.clone()),
            &DVector::from_vec(qd.clone()),
            &DVector::from_vec(qdd.clone()),
        );
        for x in q.iter().chain(&qd).chain(&qdd).chain(tau.iter()) {
            input.extend(x.to_le_bytes());
        }
        states.push((q, qd, qdd, tau.as_slice().to_vec()));
    }
    let child = Command::new(dir.join("harness"))
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write;
    child.stdin.as_ref().unwrap().write_all(&input).unwrap();
    let output = child.wait_with_output().unwrap();
    assert!(output.status.success());
    let values: Vec<f64> = output.stdout.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().unwrap())).collect();
    let n = DOF;
    let sizes = [n * n, n * n, n, n, n, n * n, n * n, n];
    let per: usize = sizes.iter().sum();
    assert_eq!(values.len(), per * STATES);
    let mut worst = [0.0f64; 8];
    for (k, (q, qd, _qdd, tau)) in states.iter().enumerate() {
        let (vq, vqd) = (DVector::from_vec(q.clone()), DVector::from_vec(qd.clone()));
        let m = row_major(&reference.mass_matrix(&vq));
        let c = row_major(&reference.coriolis_matrix(&vq, &vqd));
        let g = reference.gravity_torque(&vq).as_slice().to_vec();
        let fd = reference.forward_dynamics(&vq, &vqd, &DVector::from_vec(tau.clone())).as_slice().to_vec();
        let want = [&m, &c, &g, tau, &fd, &m, &c, &g];
        let mut at = k * per;
        for (j, &s) in sizes.iter().enumerate() {
            worst[j] = worst[j].max(err(&values[at..at + s], want[j]));
            at += s;
        }
    }
    let names = ["M", "C", "G", "ID", "FD", "fused M", "fused C", "fused G"];
    println!("{}", names.iter().zip(worst).map(|(n, w)| format!("{n} {w:.1e}")).collect::<Vec<_>>().join(", "));
    let _ = std::fs::remove_dir_all(&dir);
    for (n, w) in names.iter().zip(worst) {
        assert!(w <= TOL, "split {DOF}-DOF chain: {n} off by {w:.3e} of its scale");
    }
}

/// Functions split into parts print as Rust that parses: one `fn` per part, the carry array.
#[test]
fn split_functions_print_as_parts_that_parse() {
    let desc = random_robot(12, RandomRobot { dof: 12, ..Default::default() });
    let out = armgen::Config::from_description(desc).generate().unwrap();
    let f = out.unit.functions.iter().find(|f| f.name == "coriolis_matrix").unwrap();
    let parts = f.split().expect("a 12-DOF chain's Coriolis matrix is split").parts.len();
    let text = &armgen::back::rust::emit(&out.unit, &armgen::back::rust::RustOptions::default()).unwrap()[0].1;
    let file = syn::parse_file(text).expect("the split Rust parses");
    let syn::Item::Mod(m) = &file.items[0] else { panic!("one module") };
    let items = &m.content.as_ref().unwrap().1;
    let names: Vec<String> = items
        .iter()
        .filter_map(|i| if let syn::Item::Fn(f) = i { Some(f.sig.ident.to_string()) } else { None })
        .collect();
    for k in 0..parts {
        assert!(names.contains(&format!("coriolis_matrix_part{k}")), "part {k} missing");
    }
    assert!(!names.contains(&format!("coriolis_matrix_part{parts}")));
    assert!(text.contains("let mut w = [0.0; "), "the carry array");
}
