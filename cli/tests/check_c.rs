//! `armgen check` with the emitted C compiled and run: its rows agree with the reference, and a
//! miscompiled, non-compiling or crashing C program fails the report instead of passing silently.
//! Needs a C compiler named `cc` (the workspace tests need one anyway, see tests/build.rs).

use armgen::check::Report;
use armgen::Config;
use armgen_cli::check_c::{check_with, CCompiler};
use std::path::Path;

fn run(robot: &str, cc: &str, states: usize) -> Report {
    let mut gen = Config::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf").join(robot));
    gen.functions(&["all"]);
    check_with(&gen, states, &CCompiler::Command(cc.into())).unwrap()
}

fn c_rows(r: &Report) -> Vec<&armgen::check::Row> {
    r.rows.iter().filter(|row| row.name.starts_with("C ")).collect()
}

#[test]
fn compiled_c_agrees_with_the_reference_and_the_interpreter() {
    let r = run("planar2.urdf", "cc -O2", 200);
    print!("{r}");
    assert!(r.passed(), "{r}");
    let names: Vec<&str> = c_rows(&r).iter().map(|row| row.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "C mass_matrix vs reference CRBA",
            "C coriolis_matrix vs reference Christoffel",
            "C gravity vs reference",
            "C inverse_dynamics vs reference RNEA",
            "C forward_dynamics vs reference ABA",
            "C nonlinear_effects vs reference bias + friction",
            "C = interpreter (15 functions)",
        ]
    );
    assert!(r.notes.iter().any(|n| n.contains("compiled with `cc -O2 -std=c99") && n.contains("-Werror")));
}

#[test]
fn a_miscompiled_c_fails_its_rows_only() {
    // A printer bug, simulated: the first `+` of the emitted mass matrix in planar2.c becomes
    // `-` before it is compiled. The C rows must fail, the interpreter rows not.
    let dir = tempfile::tempdir().unwrap();
    let edit = r"perl -0pi -e 's/(void planar2_mass_matrix\(.*?) \+ /$1 - /s' planar2.c";
    let r = run("planar2.urdf", &wrapped_cc(dir.path(), edit, None), 50);
    assert!(!r.passed(), "{r}");
    let failed: Vec<&str> = r.rows.iter().filter(|row| row.max_rel > row.tol).map(|row| row.name.as_str()).collect();
    assert!(failed.iter().all(|n| n.starts_with("C ")), "{failed:?}");
    assert!(failed.contains(&"C = interpreter (15 functions)"), "{failed:?}");
}

#[test]
fn a_compile_error_is_a_failed_row_with_the_compiler_message() {
    let r = run("planar2.urdf", "cc -include no_such_header.h", 5);
    assert!(!r.passed());
    assert_eq!(c_rows(&r).len(), 1, "{r}");
    assert!(c_rows(&r)[0].name.starts_with("C compiles"));
    assert!(r.notes.iter().any(|n| n.contains("no_such_header.h")), "{:?}", r.notes);
}

/// A compiler command that runs the shell command `before` in the build folder, builds the
/// harness with `cc`, and then (if `program` is given) replaces the harness by that shell
/// script: a printer bug, a crashing harness or one that prints nonsense, simulated.
fn wrapped_cc(dir: &Path, before: &str, program: Option<&str>) -> String {
    let script = dir.join("fake-cc.sh");
    let replace = program.map_or(String::new(), |p| {
        format!(
            "prev=\nfor a in \"$@\"; do [ \"$prev\" = -o ] && out=$a; prev=$a; done\n\
             printf '#!/bin/sh\\n{p}\\n' > \"$out\"\n"
        )
    });
    std::fs::write(&script, format!("#!/bin/sh\n{before}\ncc \"$@\" || exit 1\n{replace}")).unwrap();
    format!("sh {}", script.display())
}

#[test]
fn a_crashing_harness_is_a_failed_row_with_its_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let r = run("planar2.urdf", &wrapped_cc(dir.path(), ":", Some("echo runtime error: simulated >&2; exit 1")), 5);
    assert!(!r.passed(), "{r}");
    assert!(c_rows(&r).iter().any(|row| row.name.starts_with("C harness runs")), "{r}");
    assert!(r.notes.iter().any(|n| n.contains("runtime error: simulated")), "{r}");
}

#[test]
fn unreadable_harness_output_is_a_failed_row() {
    let dir = tempfile::tempdir().unwrap();
    let r = run("planar2.urdf", &wrapped_cc(dir.path(), ":", Some("echo 1 2 3")), 5);
    assert!(!r.passed(), "{r}");
    assert!(c_rows(&r).iter().any(|row| row.name.starts_with("C harness output")), "{r}");
}

#[test]
fn a_missing_compiler_that_was_asked_for_is_an_error() {
    let gen = Config::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf/planar2.urdf"));
    let err = check_with(&gen, 1, &CCompiler::Command("armgen-no-such-cc -O2".into())).unwrap_err().to_string();
    assert!(err.contains("armgen-no-such-cc") && err.contains("not found") && err.contains("fix:"), "{err}");
}
