//! `Config::derivatives(false)` (CLI `--no-derivatives`) leaves out exactly the two derivative
//! functions: every other function is traced as it is with them, and the C compiles under the strict flags.

use armgen::{Config, Lang};

#[test]
fn without_derivatives_only_the_derivative_functions_are_left_out() {
    let path = format!("{}/../urdf/panda.urdf", env!("CARGO_MANIFEST_DIR"));
    let gen = |on: bool| {
        Config::new(&path).langs(&[Lang::C, Lang::Rust]).derivatives(on).generate().unwrap_or_else(|e| panic!("{e}"))
    };
    let (with, without) = (gen(true), gen(false));
    let names = |o: &armgen::Output| o.unit.functions.iter().map(|f| f.name.clone()).collect::<Vec<_>>();
    let kept: Vec<String> = names(&with).into_iter().filter(|n| !n.ends_with("_derivatives")).collect();
    assert_eq!(names(&without), kept);
    assert_eq!(names(&with).len(), kept.len() + 2, "the unit has inverse and forward dynamics derivatives");
    for f in &without.unit.functions {
        let g = with.unit.functions.iter().find(|g| g.name == f.name).expect("kept function");
        assert_eq!(f.op_count().total(), g.op_count().total(), "{}", f.name);
        assert_eq!(f.body.len(), g.body.len(), "{}", f.name);
    }
    let c = |o: &armgen::Output| {
        o.files.iter().find(|f| f.name.ends_with(".c")).map(|f| f.contents.clone()).expect("a C file")
    };
    let (c_with, c_without) = (c(&with), c(&without));
    assert!(
        c_with.contains("panda_inverse_dynamics_derivatives(")
            && c_with.contains("panda_forward_dynamics_derivatives(")
    );
    assert!(!c_without.contains("_dynamics_derivatives"), "no derivative function or helper is printed");
    assert!(
        c_without.len() * 2 < c_with.len(),
        "the derivatives are most of the unit: {} vs {} bytes",
        c_without.len(),
        c_with.len()
    );

    // The header and source without them compile under the strict flags.
    let dir = std::env::temp_dir().join(format!("armgen-no-derivatives-{}", std::process::id()));
    without.write(&dir).unwrap_or_else(|e| panic!("{e}"));
    let flags = std::fs::read_to_string(format!("{}/../cli/strict-c-flags.txt", env!("CARGO_MANIFEST_DIR")))
        .expect("cli/strict-c-flags.txt");
    let out = std::process::Command::new("gcc")
        .args(flags.split_whitespace())
        .args(["-fsyntax-only", "-I"])
        .arg(&dir)
        .arg(dir.join("panda.c"))
        .output()
        .expect("gcc (install it: see .ci/run)");
    let _ = std::fs::remove_dir_all(&dir);
    assert!(out.status.success(), "gcc:\n{}", String::from_utf8_lossy(&out.stderr));
}
