//! The committed generated C under the flags users build it with: `-O2`, `-O2 -ffast-math` and
//! `-Ofast`, with gcc and clang, in double and single precision, against the independent numeric
//! reference on random states, half of them with joint angles up to ±1e4 rad (far outside the
//! joint range: the `sincos` helpers' range reduction is what fast-math used to break, by
//! folding the rounding trick `(y + 1.5·2⁵²) − 1.5·2⁵²` to `y`, which put sagittarius' G and M
//! off by O(1)).
//!
//! Double precision: every element of every output within [`F64_TOL`] of its quantity's scale.
//! Single precision: the running error bound of [`f32_bound`] (the f32 test's criterion), with
//! [`F32_FAST_MATH_FACTOR`] times the bound for the fast-math builds, since reassociation sums in
//! an order the bound was not computed for. A NaN or infinity anywhere fails.
//!
//! Each robot's C is compiled by the system's `gcc` and `clang` (installed by `.ci/run`) with a
//! harness that reads states from a file and writes every output; the test fails, naming the
//! compiler, if one is missing.

use crate::f32_bound;

use armgen::back::Precision;
use armgen::ir::schedule::Function;
use armgen_tests::*;
use f32_bound::running_error;
use nalgebra::DVector;
use rand::{Rng, SeedableRng};
use std::cmp::Ordering;
use std::path::{Path, PathBuf};
use std::process::Command;

const ROBOTS: [&str; 3] = ["sagittarius_urdf", "panda", "ur5"];
const COMPILERS: [&str; 2] = ["gcc", "clang"];
const FLAGS: [&[&str]; 3] = [&["-O2"], &["-O2", "-ffast-math"], &["-Ofast"]];
const STATES: usize = 200;
/// Double precision: error relative to each quantity's scale.
const F64_TOL: f64 = 1e-9;
/// Single precision under fast-math: allowed multiple of the running error bound.
const F32_FAST_MATH_FACTOR: f64 = 2.0;
/// Error of the f64 reference, relative to each quantity's scale (as in tests/f32.rs).
const REF_SLACK: f64 = 1e-10;

const NAMES: [&str; 6] =
    ["mass_matrix", "coriolis_matrix", "gravity", "inverse_dynamics", "forward_dynamics", "mass_coriolis_gravity"];

/// A harness that reads (q, q̇, q̈, τ) records and writes M, C, G, ID(q, q̇, q̈), FD(q, q̇, τ) and
/// the fused M, C, G for each.
fn harness(robot: &str, real: &str) -> String {
    let up = robot.to_ascii_uppercase();
    format!(
        r#"#include <stdio.h>
#include "{robot}.h"
#define N {up}_DOF
int main(int argc, char **argv)
{{
    static {real} q[N], qd[N], qdd[N], tau[N], m[N * N], c[N * N], g[N], id[N], fd[N], m2[N * N], c2[N * N], g2[N];
    FILE *in, *out;
    if (argc != 3 || !(in = fopen(argv[1], "rb")) || !(out = fopen(argv[2], "wb"))) return 2;
    while (fread(q, sizeof q, 1, in) == 1 && fread(qd, sizeof qd, 1, in) == 1 && fread(qdd, sizeof qdd, 1, in) == 1
           && fread(tau, sizeof tau, 1, in) == 1) {{
        {robot}_mass_matrix(q, m);
        {robot}_coriolis_matrix(q, qd, c);
        {robot}_gravity(q, g);
        {robot}_inverse_dynamics(q, qd, qdd, id);
        {robot}_forward_dynamics(q, qd, tau, fd);
        {robot}_mass_coriolis_gravity(q, qd, m2, c2, g2);
        fwrite(m, sizeof m, 1, out); fwrite(c, sizeof c, 1, out); fwrite(g, sizeof g, 1, out);
        fwrite(id, sizeof id, 1, out); fwrite(fd, sizeof fd, 1, out);
        fwrite(m2, sizeof m2, 1, out); fwrite(c2, sizeof c2, 1, out); fwrite(g2, sizeof g2, 1, out);
    }}
    return fclose(out) == 0 ? 0 : 3;
}}
"#
    )
}

fn run(cmd: &mut Command) {
    let out = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e} (install gcc and clang: see .ci/run)"));
    assert!(out.status.success(), "{cmd:?} failed:\n{}", String::from_utf8_lossy(&out.stderr));
}

/// One state and what the reference says for it (inputs already rounded for f32).
struct Case {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    tau: Vec<f64>,
    /// M, C, G, ID, FD (row-major matrices).
    want: [Vec<f64>; 5],
}

fn row_major(m: &nalgebra::DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

fn cases(e: &Entry, f32: bool) -> Vec<Case> {
    let reference = reference(e);
    let mut states = States::new(e, 1313);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(99);
    let round = |v: Vec<f64>| if f32 { v.into_iter().map(|x| x as f32 as f64).collect() } else { v };
    (0..STATES)
        .map(|k| {
            let (mut q, qd, qdd) = states.sample();
            if k % 2 == 1 {
                q.iter_mut().for_each(|x| *x = rng.random_range(-1e4..1e4));
            }
            let (q, qd, qdd) = (round(q), round(qd), round(qdd));
            let (vq, vqd) = (DVector::from_vec(q.clone()), DVector::from_vec(qd.clone()));
            let id = reference.inverse_dynamics(&vq, &vqd, &DVector::from_vec(qdd.clone()));
            let tau = round(id.as_slice().to_vec());
            let fd = reference.forward_dynamics(&vq, &vqd, &DVector::from_vec(tau.clone()));
            let want = [
                row_major(&reference.mass_matrix(&vq)),
                row_major(&reference.coriolis_matrix(&vq, &vqd)),
                reference.gravity_torque(&vq).as_slice().to_vec(),
                id.as_slice().to_vec(),
                fd.as_slice().to_vec(),
            ];
            Case { q, qd, qdd, tau, want }
        })
        .collect()
}

/// Compiles `robot`'s committed C with `cc flags`, runs it on `cases`, returns per case the six
/// outputs (M, C, G, ID, FD, then the fused M, C, G concatenated) as f64.
fn outputs(dir: &Path, robot: &str, f32: bool, cc: &str, flags: &[&str], cases: &[Case]) -> Vec<Vec<Vec<f64>>> {
    let gen_c = c_dir(robot);
    let real = if f32 { "float" } else { "double" };
    std::fs::write(dir.join("harness.c"), harness(robot, real)).unwrap();
    let exe = dir.join(format!("{robot}-{cc}-{}", flags.join("")));
    run(Command::new(cc)
        .args(flags)
        .args(["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-I"])
        .arg(&gen_c)
        .arg(dir.join("harness.c"))
        .arg(gen_c.join(format!("{robot}.c")))
        .arg("-lm")
        .arg("-o")
        .arg(&exe));
    let mut bytes = Vec::new();
    for c in cases {
        for v in [&c.q, &c.qd, &c.qdd, &c.tau] {
            for &x in v.iter() {
                if f32 {
                    bytes.extend((x as f32).to_le_bytes());
                } else {
                    bytes.extend(x.to_le_bytes());
                }
            }
        }
    }
    let (input, output) = (dir.join("in.bin"), dir.join("out.bin"));
    std::fs::write(&input, bytes).unwrap();
    run(Command::new(&exe).arg(&input).arg(&output));
    let raw = std::fs::read(&output).unwrap();
    let values: Vec<f64> = if f32 {
        raw.chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().unwrap()) as f64).collect()
    } else {
        raw.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().unwrap())).collect()
    };
    let n = cases[0].q.len();
    let sizes = [n * n, n * n, n, n, n, n * n + n * n + n];
    let per_case: usize = sizes.iter().sum();
    assert_eq!(values.len(), per_case * cases.len(), "{robot} {cc} {flags:?}: short output");
    values
        .chunks_exact(per_case)
        .map(|chunk| {
            let mut at = 0;
            sizes
                .iter()
                .map(|&s| {
                    at += s;
                    chunk[at - s..at].to_vec()
                })
                .collect()
        })
        .collect()
}

/// max |a − b| over the scale of `b`; NaN on any NaN (the shared NaN-safe comparison).
fn err(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    armgen_runtime::compare::rel_err(a, b, 1e-12)
}

fn want_fused(c: &Case) -> Vec<f64> {
    [c.want[0].clone(), c.want[1].clone(), c.want[2].clone()].concat()
}

/// A folder of the test's own: the two tests run in parallel threads, and one removing a shared
/// folder would pull it from under the other.
fn work_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("armgen-fast-math-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn f64_c_is_right_under_fast_math() {
    let dir = work_dir("f64");
    let mut failures = Vec::new();
    for e in bundled().iter().filter(|e| ROBOTS.contains(&e.name.as_str())) {
        let cases = cases(e, false);
        for cc in COMPILERS {
            for flags in FLAGS {
                let got = outputs(&dir, &e.name, false, cc, flags, &cases);
                let mut worst = [0.0f64; 6];
                for (c, g) in cases.iter().zip(&got) {
                    for k in 0..5 {
                        worst[k] = worst[k].max(err(&g[k], &c.want[k]));
                    }
                    worst[5] = worst[5].max(err(&g[5], &want_fused(c)));
                }
                let line = NAMES.iter().zip(worst).map(|(n, w)| format!("{n} {w:.1e}")).collect::<Vec<_>>();
                println!("{:12} {cc:5} {:16} {}", e.name, flags.join(" "), line.join(", "));
                for (n, w) in NAMES.iter().zip(worst) {
                    // Not `w > F64_TOL`: a NaN must fail.
                    if !matches!(w.partial_cmp(&F64_TOL), Some(Ordering::Less | Ordering::Equal)) {
                        failures.push(format!("{} {cc} {}: {n} off by {w:.3e} of its scale", e.name, flags.join(" ")));
                    }
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn f32_c_is_within_its_error_bound_under_fast_math() {
    let dir = work_dir("f32");
    let mut failures = Vec::new();
    for e in bundled().iter().filter(|e| ROBOTS.contains(&e.name.as_str())) {
        let mut gen = armgen::Config::from_description(description(e));
        gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
        gen.name(&format!("{}_f32", e.name)).precision(Precision::F32);
        let out = gen.generate().unwrap();
        let fns: Vec<&Function> =
            NAMES[..5].iter().map(|n| out.unit.functions.iter().find(|f| f.name == *n).unwrap()).collect();
        let cases = cases(e, true);
        // Bounds per case and function, for the printed schedule.
        let bounds: Vec<Vec<Vec<f64>>> = cases
            .iter()
            .map(|c| {
                let args: [Vec<&[f64]>; 5] =
                    [vec![&c.q], vec![&c.q, &c.qd], vec![&c.q], vec![&c.q, &c.qd, &c.qdd], vec![&c.q, &c.qd, &c.tau]];
                (0..5).map(|k| running_error(fns[k], &args[k]).1).collect()
            })
            .collect();
        for cc in COMPILERS {
            for flags in FLAGS {
                let factor = if flags == ["-O2"] { 1.0 } else { F32_FAST_MATH_FACTOR };
                let got = outputs(&dir, &format!("{}_f32", e.name), true, cc, flags, &cases);
                let mut ratio = 0.0f64;
                for ((c, g), b) in cases.iter().zip(&got).zip(&bounds) {
                    for k in 0..5 {
                        let scale = armgen_runtime::compare::nan_max(
                            1e-12,
                            armgen_runtime::compare::max_abs_of(c.want[k].iter()),
                        );
                        for i in 0..g[k].len() {
                            let e_abs = (g[k][i] - c.want[k][i]).abs();
                            ratio = ratio.max(e_abs / (b[k][i] + REF_SLACK * scale));
                            let allowed = factor * b[k][i] + REF_SLACK * scale;
                            if !matches!(e_abs.partial_cmp(&allowed), Some(Ordering::Less | Ordering::Equal)) {
                                failures.push(format!(
                                    "{}_f32 {cc} {}: {} element {i}: error {e_abs:.3e} over {factor} x the bound {:.3e}",
                                    e.name,
                                    flags.join(" "),
                                    NAMES[k],
                                    b[k][i]
                                ));
                            }
                        }
                    }
                }
                println!("{:12} f32 {cc:5} {:16} max error / bound {ratio:.3}", e.name, flags.join(" "));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    failures.truncate(20);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
