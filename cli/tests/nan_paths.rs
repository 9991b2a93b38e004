//! A generated function that returns NaN fails every comparison path: `armgen check` (the
//! interpreter rows and the C rows), `armgen check --controller`, and the shared comparison
//! helpers the workspace tests use ([`armgen_runtime::compare`]).

use armgen::ir::schedule::{Function, Operand};
use armgen::{Config, Lang};
use armgen_cli::check_c::{c_check, emitted_c, CCompiler};
use std::path::Path;

fn planar2() -> Config {
    let mut c = Config::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf/planar2.urdf"));
    c.langs(&[Lang::C, Lang::Rust]);
    c
}

/// Makes the first stored value of `f` NaN.
fn poison(f: &mut Function) {
    f.stores[0].value = Operand::Const(f64::NAN);
}

#[test]
fn check_fails_on_nan_in_any_function() {
    let clean = planar2().generate().unwrap();
    let (report, _) = armgen::check::check(&clean, 5).unwrap();
    assert!(report.passed(), "{report}");
    for k in 0..clean.unit.functions.len() {
        let mut out = clean.clone();
        let name = out.unit.functions[k].name.clone();
        poison(&mut out.unit.functions[k]);
        let (report, _) = armgen::check::check(&out, 5).unwrap();
        assert!(!report.passed(), "{name} returning NaN passed:\n{report}");
    }
}

/// The C rows compare the compiled C with the interpreter of the (here poisoned) unit: a NaN on
/// either side fails the row.
#[test]
fn c_rows_fail_on_nan() {
    let mut out = planar2().generate().unwrap();
    let (_, samples) = armgen::check::check(&out, 3).unwrap();
    let gravity = out.unit.functions.iter_mut().find(|f| f.name == "gravity").unwrap();
    poison(gravity);
    let (mut report, _) = armgen::check::check(&out, 3).unwrap();
    report.rows.clear();
    c_check(&out, &emitted_c(&out), &CCompiler::Command("cc".into()), &samples, &mut report).unwrap();
    let row = report.rows.iter().find(|r| r.name.starts_with("C = interpreter")).expect("the C ran");
    assert!(!row.passed(), "{report}");
}

#[test]
fn controller_check_fails_on_nan() {
    let mut config = planar2();
    config.default_controller();
    let clean = config.generate().unwrap();
    let report = armgen::check::control::check(&clean, 5).unwrap();
    assert!(report.passed(), "{report}");
    let laws = clean.control.as_ref().unwrap().laws.len();
    for k in 0..laws {
        let mut out = clean.clone();
        let law = &mut out.control.as_mut().unwrap().laws[k];
        poison(&mut law.kernel);
        let report = armgen::check::control::check(&out, 5).unwrap();
        assert!(!report.passed(), "law {k} returning NaN passed:\n{report}");
    }
}

#[test]
fn shared_helpers_fail_on_nan() {
    use armgen_runtime::compare::{abs_err, rel_err, MaxError};
    assert!(rel_err(&[f64::NAN], &[1.0], 1e-12).is_nan());
    assert!(abs_err(&[1.0], &[f64::NAN]).is_nan());
    assert!(rel_err(&[1.0], &[1.0, 2.0], 1e-12).is_infinite());
    let mut e = MaxError::new();
    e.add(&[0.0, f64::NAN], &[0.0, 0.0]);
    assert!(!e.within(1.0));
}
