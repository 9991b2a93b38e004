//! Hardening of the printed C: fast-math builds, robots whose safe torque ignores q.

use super::*;

pub(crate) const STRICT: [&str; 9] = [
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Wconversion",
    "-Wdouble-promotion",
    "-Wshadow",
    "-Wcast-qual",
    "-Werror",
];

pub(crate) fn run_cmd(cmd: &mut std::process::Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{cmd:?} failed:\n{text}");
    text
}

pub(crate) fn have(compiler: &str) -> bool {
    std::process::Command::new(compiler).arg("--version").output().is_ok_and(|o| o.status.success())
}

/// A C harness (compiled without fast-math) that steps every sagittarius controller once with
/// finite inputs, then with a NaN in q, in q̇ and in the reference, and checks the status bit and
/// that tau is the safe torque: gravity compensation at the last finite q (the committed spec has
/// no torque limits), from the generated `sagittarius_gravity`.
pub(crate) const FAST_MATH_HARNESS: &str = r#"
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "sagittarius_control.h"

static int check(const char *law, const char *what, uint32_t st, const double tau[6], const double g[6])
{
    int i, bad = 0;
    if (!(st & SAGITTARIUS_STATUS_NONFINITE_INPUT)) {
        printf("%s, %s: status %u lacks NONFINITE_INPUT\n", law, what, (unsigned)st);
        bad = 1;
    }
    for (i = 0; i < 6; ++i) {
        double d = tau[i] - g[i];
        if (!(d <= 1e-9 * (1.0 + fabs(g[i])) && -d <= 1e-9 * (1.0 + fabs(g[i])))) {
            printf("%s, %s: tau[%d] = %g, safe torque %g\n", law, what, i, tau[i], g[i]);
            bad = 1;
        }
    }
    return bad;
}

#define WITH_D_HAT , dh
#define RUN(law, extra)                                                                      \
    do {                                                                                     \
        sagittarius_##law##_state s;                                                         \
        uint32_t st;                                                                         \
        int k;                                                                               \
        sagittarius_##law##_init(&s);                                                        \
        st = sagittarius_##law##_step(&s, q, qd, q_ref, qd, zero, tau extra);                \
        if (st & 6u) {                                                                       \
            printf(#law ": finite step rejected (%u)\n", (unsigned)st);                      \
            bad = 1;                                                                         \
        }                                                                                    \
        for (k = 0; k < 3; ++k) {                                                            \
            double bq[6], bqd[6], bref[6];                                                   \
            memcpy(bq, q, sizeof bq);                                                        \
            memcpy(bqd, qd, sizeof bqd);                                                     \
            memcpy(bref, q_ref, sizeof bref);                                                \
            if (k == 0) bq[1] = NAN;                                                         \
            if (k == 1) bqd[4] = INFINITY;                                                   \
            if (k == 2) bref[0] = NAN;                                                       \
            st = sagittarius_##law##_step(&s, bq, bqd, bref, qd, zero, tau extra);           \
            bad |= check(#law, k == 0 ? "NaN q" : k == 1 ? "inf qd" : "NaN q_ref", st, tau, g); \
        }                                                                                    \
    } while (0)

int main(void)
{
    const double q[6] = {0.3, -0.7, 1.1, 0.2, -0.4, 0.9};
    const double qd[6] = {0.1, 0.2, -0.3, 0.4, -0.5, 0.6};
    const double q_ref[6] = {0.2, -0.6, 1.0, 0.1, -0.3, 0.8};
    const double zero[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    double g[6], tau[6], dh[6];
    int bad = 0;
    sagittarius_gravity(q, g);
    RUN(hofa, WITH_D_HAT);
    RUN(ct, );
    RUN(pd, );
    RUN(backstepping, );
    printf(bad ? "FAILED\n" : "guards hold\n");
    return bad;
}
"#;

/// Built with `gcc -O2 -ffast-math` and `clang -Ofast`, the generated controllers still reject a
/// NaN or infinite input and output the safe torque: the finiteness guards test bit patterns,
/// which fast-math cannot assume away (it may fold `isfinite` to 1).
#[test]
fn fast_math_builds_keep_the_finiteness_guards() {
    let gen = root().join("generated/c");
    let tmp = tempdir();
    let dir = tmp.join("fast_math");
    std::fs::create_dir_all(&dir).unwrap();
    let harness = dir.join("harness.c");
    std::fs::write(&harness, FAST_MATH_HARNESS).unwrap();
    let mut ran = 0;
    for (cc, flags) in [("gcc", &["-O2", "-ffast-math"][..]), ("clang", &["-Ofast"][..])] {
        if !have(cc) {
            assert!(cc != "gcc", "gcc is needed for this test");
            println!("{cc} not installed: skipped");
            continue;
        }
        let mut objs = Vec::new();
        for src in ["sagittarius.c", "sagittarius_control.c"] {
            let obj = dir.join(format!("{cc}_{src}.o"));
            run_cmd(
                std::process::Command::new(cc)
                    .args(STRICT)
                    .args(flags)
                    .arg("-c")
                    .arg(gen.join(src))
                    .arg("-o")
                    .arg(&obj),
            );
            objs.push(obj);
        }
        let exe = dir.join(format!("{cc}_harness"));
        run_cmd(
            std::process::Command::new(cc)
                .args(["-std=c99", "-O0", "-I"])
                .arg(&gen)
                .arg(&harness)
                .args(&objs)
                .arg("-o")
                .arg(&exe)
                .arg("-lm"),
        );
        let out = run_cmd(&mut std::process::Command::new(&exe));
        println!("{cc} {}: {}", flags.join(" "), out.trim());
        assert!(out.contains("guards hold"), "{out}");
        ran += 1;
    }
    assert!(ran >= 1);
}

/// An all-prismatic robot's gravity does not depend on q, so its safe-torque kernel ignores q:
/// the default controller must still compile under the strict flags (gcc and clang) and its Rust
/// must mark the parameter unused.
#[test]
fn all_prismatic_default_controller_compiles_strict() {
    const URDF: &str = r#"<?xml version="1.0"?>
<robot name="gantry">
  <link name="base"/>
  <link name="carriage">
    <inertial><origin xyz="0 0 0"/><mass value="2.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="slide">
    <inertial><origin xyz="0.1 0 0"/><mass value="1.0"/><inertia ixx="0.005" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="x" type="prismatic">
    <parent link="base"/><child link="carriage"/><origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="100" velocity="1"/>
  </joint>
  <joint name="z" type="prismatic">
    <parent link="carriage"/><child link="slide"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="100" velocity="1"/>
  </joint>
</robot>
"#;
    let tmp = tempdir();
    let dir = tmp.join("prismatic");
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("gantry.urdf");
    std::fs::write(&urdf, URDF).unwrap();
    let mut gen = armgen::Config::new(&urdf);
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    gen.default_controller();
    let out = gen.generate().unwrap();
    out.write(&dir).unwrap();
    let c = out.files.iter().find(|f| f.name == "gantry_control.c").expect("controller C");
    assert!(c.contents.contains("(void)q;"), "the safe torque ignores q and should say so");
    let rs = out.files.iter().find(|f| f.name == "gantry_control.rs").expect("controller Rust");
    assert!(rs.contents.contains("fn safe_torque(\n        _q: &[f64; DOF]"), "{}", &rs.contents[..2000]);
    for cc in ["gcc", "clang"] {
        if !have(cc) {
            assert!(cc != "gcc", "gcc is needed for this test");
            continue;
        }
        for src in ["gantry.c", "gantry_control.c"] {
            run_cmd(
                std::process::Command::new(cc)
                    .args(STRICT)
                    .arg("-c")
                    .arg(dir.join(src))
                    .arg("-o")
                    .arg(dir.join(format!("{cc}_{src}.o"))),
            );
        }
    }
}

/// An f32 generation with a controller spec produces the f32 dynamics and the f32 controllers
/// (no warning), printed from the same kernels as the f64 ones; their numbers are checked in
/// tests/f32.rs (`f32_controllers_stay_within_the_running_error_bound_of_f64`).
#[test]
fn f32_generation_emits_f32_controllers() {
    let e = entry("sagittarius");
    let mut gen = armgen::Config::from_description(description(&e));
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    gen.controller(spec_path("sagittarius"));
    let f64_out = gen.generate().unwrap();
    gen.precision(armgen::back::Precision::F32);
    let out = gen.generate().unwrap();
    let (a, b) = (out.control.as_ref().unwrap(), f64_out.control.as_ref().unwrap());
    assert_eq!(a.precision, armgen::back::Precision::F32);
    for (x, y) in a.laws.iter().zip(&b.laws) {
        assert_eq!(x.kernel.body.len(), y.kernel.body.len(), "{}: the same kernel in both precisions", x.kind.id());
        assert_eq!(x.step, y.step);
    }
    let file = |name: &str| out.files.iter().find(|f| f.name == name).unwrap_or_else(|| panic!("no {name}"));
    assert!(file("sagittarius_control.h").contents.contains("float q_hold[SAGITTARIUS_DOF];"));
    assert!(file("sagittarius_control.c").contents.contains("const uint32_t exponent = UINT32_C(0x7f800000);"));
    assert!(file("sagittarius_control.rs").contents.contains("Controller<DOF, f32> for Hofa"));
    assert!(out.warnings.iter().all(|w| !w.contains("controller")), "{:?}", out.warnings);
}

/// Huge spec numbers are refused where they are read (dt beyond a second, gains beyond
/// `SPEC_MAX`), before a derived number could overflow; a ramp whose a + b overflows by itself
/// and malformed TOML give an error naming the file, the key and a fix. (Derived numbers are
/// still checked finite in the design, `derived_numbers`, behind the range check.)
#[test]
fn check_derived_numbers_finite_and_toml_errors() {
    // dt = 1e100 once gave a NaN spectral radius; now the range of dt refuses it.
    let t = with_line(&seed_spec(), "dt =", "dt = 1e100");
    expect(&spec_error(&t), &["bad.control.toml", "key `dt`", "1e100", "(0, 1] s"]);
    // Kp times its largest ramp factor would overflow: Kp itself is out of range.
    let t = with_line(&seed_spec(), "kp =", "kp = [1e200, 1600.0, 400.0, 100.0, 40.0, 20.0]");
    let t = with_line(&t, "kp_ramp", "kp_ramp = { a = 0.0, b = 1e200, rho = 0.2 }");
    expect(&spec_error(&t), &["key `pd.kp`", "entry 0 is 1e200", "1e9"]);
    // Backstepping's α̇ has c1²: 1e200² would overflow; c1 is out of range.
    let t = with_line(&seed_spec(), "c1 =", "c1 = [1e200, 300.0, 3.0, 0.03, 15.0, 0.3]");
    expect(&spec_error(&t), &["key `backstepping.c1`", "entry 0 is 1e200", "1e9"]);
    // a + b of a ramp overflows by itself.
    let t = with_line(&seed_spec(), "kd_ramp", "kd_ramp = { a = 1e308, b = 1e308, rho = 0.2 }");
    expect(&spec_error(&t), &["key `pd.kd_ramp`", "finite"]);
    // TOML syntax errors and schema errors name the position and carry a fix.
    expect(&spec_error("dt = 0.001\n[hofa\n"), &["bad.control.toml:2:", "not well-formed", "TOML syntax"]);
    expect(&spec_error("dt = \"fast\"\n"), &["bad.control.toml:1:", "invalid type"]);
    expect(&spec_error("torque_limits = false\n"), &["bad.control.toml", "missing field `dt`"]);
}

/// Gain ramps on computed torque (`[computed_torque] kp_ramp, kd_ramp`, added in law/ct.rs
/// only): the kernel matches the reference at random ramp phases, the generated C compiles under
/// the strict flags, the Rust carries the ramp rates, and at t = 0 the command is exactly that
/// of the gains scaled by the ramps' start factors a.
#[test]
fn computed_torque_gain_ramps() {
    let e = entry("sagittarius");
    let gains = "kp = [100.0, 100.0, 100.0, 100.0, 100.0, 100.0]\nkd = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]";
    let ramped = format!(
        "{}\n[computed_torque]\n{gains}\nkp_ramp = {{ a = 0.1, b = 0.9, rho = 0.2 }}\nkd_ramp = {{ a = 0.5, b = 0.5, rho = 0.5 }}\n",
        seed_spec()
    );
    let scaled = format!(
        "{}\n[computed_torque]\nkp = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0]\nkd = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0]\n",
        seed_spec()
    );
    let tmp = tempdir();
    let dir = tmp.join("ct_ramp");
    std::fs::create_dir_all(&dir).unwrap();
    let gen_for = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let mut gen = armgen::Config::from_description(description(&e));
        gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
        gen.controller(&p);
        gen
    };
    let gen = gen_for("ramped.control.toml", &ramped);
    let report = armgen::check::control::check(&gen.generate().unwrap(), 300).unwrap();
    for row in &report.rows {
        println!("ct ramps {:44} max rel {:.2e}", row.name, row.max_rel);
    }
    assert!(report.passed(), "{report}");
    let out = gen.generate().unwrap();
    let cu = out.control.as_ref().unwrap();
    let ct = cu.laws.iter().find(|l| l.kind == Kind::of("ct").unwrap()).unwrap();
    assert_eq!(ct.step.ramps.iter().map(|r| r.name.as_str()).collect::<Vec<_>>(), ["kp", "kd"]);
    assert!(ct.doc.contains("Kp(t)") && ct.doc.contains("ramps Kp(t)"), "{}", ct.doc);
    // t = 0 (ρ^t = 1): factors a = 0.1 and 0.5, i.e. Kp = 10, Kd = 10.
    let reference_gen = gen_for("scaled.control.toml", &scaled);
    let plain = reference_gen.generate().unwrap();
    let ct0 = plain.control.as_ref().unwrap().laws.iter().find(|l| l.kind == Kind::of("ct").unwrap()).unwrap();
    let model = armgen::model::Model::from_description(&description(&e)).unwrap();
    let mut samples = armgen::check::control::Samples::new(&model, 5, 20, 2);
    for _ in 0..20 {
        let mut s = samples.sample();
        s.ramp = vec![1.0, 1.0];
        let a = armgen::check::control::run_kernel(ct, &s, &[]).unwrap().tau;
        s.ramp = Vec::new();
        let b = armgen::check::control::run_kernel(ct0, &s, &[]).unwrap().tau;
        assert!(rel(&a, &b) <= 1e-12, "{a:?} vs {b:?}");
    }
    // The printed controllers: the C compiles strictly, the Rust has the rates.
    out.write(&dir).unwrap();
    let rs = out.files.iter().find(|f| f.name == "sagittarius_control.rs").unwrap();
    let ct_mod = &rs.contents[rs.contents.find("pub mod ct {").unwrap()..];
    assert!(ct_mod[..ct_mod.find("pub mod pd {").unwrap()].contains("RAMP_RATE"));
    run_cmd(
        std::process::Command::new("gcc")
            .args(STRICT)
            .arg("-c")
            .arg(dir.join("sagittarius_control.c"))
            .arg("-o")
            .arg(dir.join("ct.o")),
    );
}

/// Runs `harness` (compiled from [`MOMENTUM_HARNESS`]) on a samples file; returns r per sample.
pub(crate) fn momentum_c_run(exe: &std::path::Path, samples: &std::path::Path) -> Vec<Vec<f64>> {
    run_cmd(std::process::Command::new(exe).arg(samples))
        .lines()
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// The generated Rust `<name>_control::momentum_observer` of `config`, compiled with rustc
/// against the runtime, stepped over the samples file of [`MOMENTUM_HARNESS`]; returns r.
pub(crate) fn momentum_rust_run(
    config: &armgen::Config,
    name: &str,
    real: &str,
    dir: &std::path::Path,
    samples: &std::path::Path,
) -> Vec<Vec<f64>> {
    let mut config = config.clone();
    config.langs(&[armgen::Lang::Rust]);
    config.generate().unwrap().write(dir).unwrap();
    let ty = if real == "float" { "f32" } else { "f64" };
    let main = dir.join(format!("{name}_main.rs"));
    std::fs::write(
        &main,
        format!(
            "#![deny(warnings)]\n#![allow(dead_code)]\ninclude!({:?});\nfn main() {{\n    use {name}_control::momentum_observer as mo;\n    \
             let text = std::fs::read_to_string(std::env::args().nth(1).unwrap()).unwrap();\n    let mut w = text.split_whitespace();\n    \
             let steps: usize = w.next().unwrap().parse().unwrap();\n    let mut s = mo::init();\n    for _ in 0..steps {{\n        \
             let x: [[{ty}; 6]; 3] = core::array::from_fn(|_| core::array::from_fn(|_| w.next().unwrap().parse::<f64>().unwrap() as {ty}));\n        \
             let mut r = [0.0; 6];\n        assert!(mo::step(&mut s, &x[0], &x[1], &x[2], &mut r));\n        \
             println!(\"{{}}\", r.iter().map(|v| format!(\"{{:e}}\", *v as f64)).collect::<Vec<_>>().join(\" \"));\n    }}\n}}\n",
            dir.join(format!("{name}_control.rs"))
        ),
    )
    .unwrap();
    let (rlib, deps) = runtime_rlib();
    let bin = dir.join(format!("{name}_rust"));
    run_cmd(
        std::process::Command::new("rustc")
            .args(["--edition", "2021", "-O"])
            .arg("-L")
            .arg(format!("dependency={}", deps.display()))
            .arg("--extern")
            .arg(format!("armgen_runtime={}", rlib.display()))
            .arg("-o")
            .arg(&bin)
            .arg(&main),
    );
    run_cmd(std::process::Command::new(&bin).arg(samples))
        .lines()
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// Steps `<NAME>_momentum_observer` (`-DNAME=…`, `-DREAL=double|float`) over a samples file: the
/// sample count, then per sample q, q̇ and the torque applied over the last sample (6 each,
/// decimal, read as double and rounded to REAL); prints r per sample (`%.17g`).
pub(crate) const MOMENTUM_HARNESS: &str = r#"
#include <stdio.h>
#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define FN(f) CAT(NAME, CAT(_momentum_observer_, f))
int main(int argc, char **argv)
{
    CAT(NAME, _momentum_observer_state) s;
    FILE *f;
    int steps, k, i;
    if (argc != 2 || !(f = fopen(argv[1], "r")) || fscanf(f, "%d", &steps) != 1) {
        return 2;
    }
    FN(init)(&s);
    for (k = 0; k < steps; ++k) {
        REAL x[18], r[6];
        for (i = 0; i < 18; ++i) {
            double v;
            if (fscanf(f, "%lf", &v) != 1) {
                return 2;
            }
            x[i] = (REAL)v;
        }
        if (!FN(step)(&s, x, x + 6, x + 12, r)) {
            return 3;
        }
        for (i = 0; i < 6; ++i) {
            printf(i ? " %.17g" : "%.17g", (double)r[i]);
        }
        printf("\n");
    }
    return 0;
}
"#;

/// The momentum observer printed in C, f64 and f32, on the seed arm **with a drive train**
/// (armature, viscous and Coulomb friction from a drive file), compiled with gcc and clang under
/// the strict flags (f32: plus `-Wfloat-conversion`). The plant (the numeric reference with the
/// same drive train, RK4, zero-order hold) follows the seed reference under PD + gravity +
/// friction compensation; from t = 0.5 s a contact pushes on joint 2 with 5 N m. Fed only the
/// measured q, q̇ and the applied torque, the C observer (K_o = 50 1/s):
/// * f64: equals the interpreted kernel (`armgen::control::momentum::Observer`) to 1e-9;
/// * f64 and f32: follows the first-order lag r_2 = 5 (1 − e^{−K_o (t − 0.5)}) within 3 % of the
///   contact torque, the other joints stay below 2 % of it, no estimate crosses the 1 N m
///   threshold between 0.2 s and the contact, and the threshold detector fires within the
///   documented ln(τ_c / (τ_c − h)) / K_o + 2 dt of the contact (`control::momentum`).
#[test]
fn momentum_observer_in_c_estimates_a_contact() {
    use nalgebra::DVector;
    const K_O: f64 = 50.0;
    const DT: f64 = 1e-3;
    const STEPS: usize = 1000;
    const T_CONTACT: f64 = 0.5;
    const TAU_C: f64 = 5.0;
    const THRESHOLD: f64 = 1.0;
    const JOINT: usize = 1;
    let tmp = tempdir();
    let dir = tmp.join("momentum_c");
    std::fs::create_dir_all(&dir).unwrap();
    let robot_file = root().join("urdf/sagittarius.toml");
    let joints = armgen::Config::new(&robot_file).load().unwrap().model.joint_names();
    let drive = dir.join("arm.drive.toml");
    let mut text = String::new();
    for j in &joints {
        text += &format!("[joint.{j}]\narmature = 0.005\nviscous = 0.1\ncoulomb = 0.2\nvelocity_scale = 0.05\n");
    }
    std::fs::write(&drive, text).unwrap();
    let spec = dir.join("mo.control.toml");
    std::fs::write(&spec, format!("dt = {DT}\ntorque_limits = false\n[momentum_observer]\ngain = {K_O}\n")).unwrap();
    let config = |name: &str, p: armgen::back::Precision| {
        let mut c = armgen::Config::new(&robot_file);
        c.drive(&drive).controller(&spec).langs(&[armgen::Lang::C]).name(name).precision(p);
        c
    };
    // The plant: the reference with the drive train.
    let robot = config("mo", armgen::back::Precision::F64).load().unwrap();
    let reference = armgen_runtime::reference::Model::new(&robot.desc.to_reference()).unwrap();
    let v = |a: &[f64]| DVector::from_column_slice(a);
    assert!(reference.friction_torque(&v(&[0.3; 6])).amax() > 0.1, "the drive train has friction");
    let mut q = v(&armgen_tests::seed::reference(0.0)[0]);
    let mut qd = v(&armgen_tests::seed::reference(0.0)[1]);
    let mut applied = vec![0.0; 6];
    let mut lines = vec![STEPS.to_string()];
    let mut samples = Vec::new();
    for k in 0..STEPS {
        let t = k as f64 * DT;
        samples.push((q.as_slice().to_vec(), qd.as_slice().to_vec(), applied.clone()));
        let x: Vec<String> = q.iter().chain(qd.iter()).chain(&applied).map(|x| format!("{x:e}")).collect();
        lines.push(x.join(" "));
        let [r, rd, _] = armgen_tests::seed::reference(t);
        // (Gains low enough for the sampled loop of the light wrist joints.)
        let tau =
            reference.gravity_torque(&q) + reference.friction_torque(&qd) + (v(&r) - &q) * 50.0 + (v(&rd) - &qd) * 2.0;
        let ext = DVector::from_fn(6, |i, _| if i == JOINT && t >= T_CONTACT { TAU_C } else { 0.0 });
        let u = &tau + &ext;
        let h = DT / 4.0;
        for _ in 0..4 {
            let f = |q: &DVector<f64>, qd: &DVector<f64>| reference.forward_dynamics(q, qd, &u);
            let (k1q, k1v) = (qd.clone(), f(&q, &qd));
            let (k2q, k2v) = (&qd + &k1v * (h / 2.0), f(&(&q + &k1q * (h / 2.0)), &(&qd + &k1v * (h / 2.0))));
            let (k3q, k3v) = (&qd + &k2v * (h / 2.0), f(&(&q + &k2q * (h / 2.0)), &(&qd + &k2v * (h / 2.0))));
            let (k4q, k4v) = (&qd + &k3v * h, f(&(&q + &k3q * h), &(&qd + &k3v * h)));
            q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (h / 6.0);
            qd += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
        }
        applied = tau.as_slice().to_vec();
    }
    let samples_file = dir.join("samples.txt");
    std::fs::write(&samples_file, lines.join("\n") + "\n").unwrap();
    let harness = dir.join("harness.c");
    std::fs::write(&harness, MOMENTUM_HARNESS).unwrap();
    // The interpreted kernel on the same samples.
    let mut obs = armgen::control::momentum::Observer::new(&robot.model, &[K_O; 6], DT).unwrap();
    let interp: Vec<Vec<f64>> = samples.iter().map(|(q, qd, tau)| obs.step(q, qd, tau).to_vec()).collect();
    let bound = (TAU_C / (TAU_C - THRESHOLD)).ln() / K_O + 2.0 * DT;
    for (p, name, real) in
        [(armgen::back::Precision::F64, "mo", "double"), (armgen::back::Precision::F32, "mo_f32", "float")]
    {
        let out = config(name, p).generate().unwrap();
        assert!(out.control.as_ref().is_some_and(|c| c.momentum.is_some()), "{name}: no momentum observer");
        out.write(&dir).unwrap();
        let src = format!("{name}_control.c");
        for cc in ["gcc", "clang"] {
            if !have(cc) {
                assert!(cc != "gcc", "gcc is needed for this test");
                continue;
            }
            run_cmd(
                std::process::Command::new(cc)
                    .current_dir(&dir)
                    .args(STRICT)
                    .args(["-Wfloat-conversion", "-O2", "-c", &src, "-o"])
                    .arg(format!("{cc}_{name}.o")),
            );
        }
        let exe = dir.join(format!("{name}_harness"));
        run_cmd(
            std::process::Command::new("gcc")
                .current_dir(&dir)
                .args(["-std=c99", "-O2", "-I."])
                .arg(format!("-DNAME={name}"))
                .arg(format!("-DREAL={real}"))
                .args(["-include", &format!("{name}_control.h")])
                .arg(&harness)
                .arg(format!("gcc_{name}.o"))
                .arg("-o")
                .arg(&exe)
                .arg("-lm"),
        );
        let r = momentum_c_run(&exe, &samples_file);
        assert_eq!(r.len(), STEPS);
        // The generated Rust of the same precision gives the same estimates.
        let rust = momentum_rust_run(&config(name, p), name, real, &dir, &samples_file);
        let c_vs_rust = r
            .iter()
            .zip(&rust)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs() / y.abs().max(1.0)))
            .fold(0.0, nan_max);
        assert_eq!(rust.len(), STEPS);
        // (Both print the same program; libm's tanh/tanhf and the runtime's may differ in an ulp.)
        let tol = if real == "float" { 1e-5 } else { 1e-12 };
        assert!(c_vs_rust < tol, "{name}: C and Rust momentum observers differ by {c_vs_rust:e}");
        let vs_interp = r
            .iter()
            .zip(&interp)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs() / y.abs().max(1.0)))
            .fold(0.0, nan_max);
        let (mut worst_lag, mut worst_other, mut fired) = (0.0f64, 0.0f64, None);
        for (k, rk) in r.iter().enumerate() {
            let t = k as f64 * DT;
            if t > T_CONTACT {
                let lag = TAU_C * (1.0 - (-K_O * (t - T_CONTACT)).exp());
                worst_lag = armgen_runtime::compare::nan_max(worst_lag, (rk[JOINT] - lag).abs());
                for (_, x) in rk.iter().enumerate().filter(|(i, _)| *i != JOINT) {
                    worst_other = armgen_runtime::compare::nan_max(worst_other, x.abs());
                }
                if fired.is_none() && rk.iter().any(|x| x.abs() > THRESHOLD) {
                    fired = Some(t - T_CONTACT);
                }
            } else if t > 0.2 {
                assert!(rk.iter().all(|x| x.abs() < THRESHOLD), "{name}: false alarm at t = {t}: {rk:?}");
            }
        }
        let fired = fired.expect("the detector must fire");
        println!(
            "momentum observer C {real} (drive train, K_o = {K_O}): vs interpreted kernel {vs_interp:.1e}, vs Rust {c_vs_rust:.0e}; contact {TAU_C} N m on \
             joint 2: max |r_2 − lag| {worst_lag:.3e} N m, max |r_other| {worst_other:.3e} N m, detected after {:.1} ms \
             (bound {:.1} ms)",
            fired * 1e3,
            bound * 1e3
        );
        if p == armgen::back::Precision::F64 {
            assert!(vs_interp < 1e-9, "{name}: C vs interpreted kernel {vs_interp:e}");
        }
        assert!(worst_lag < 0.03 * TAU_C, "{name}: lag error {worst_lag}");
        assert!(worst_other < 0.02 * TAU_C, "{name}: other joints {worst_other}");
        assert!(fired <= bound, "{name}: detected after {fired} s, bound {bound} s");
    }
}
