//! Compiles the committed generated C (generated/c/*.c) with the system C compiler, with strict
//! warnings as errors, into a static library the tests call over FFI.

fn main() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../generated/c");
    let mut build = cc::Build::new();
    build.opt_level(2).warnings_into_errors(true);
    // The one list of strict flags (also used by `armgen check` and the CI scripts).
    let flags_file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cli/strict-c-flags.txt");
    println!("cargo:rerun-if-changed={}", flags_file.display());
    let flags = std::fs::read_to_string(&flags_file).expect("cli/strict-c-flags.txt exists");
    for flag in flags.split_whitespace() {
        build.flag(flag);
    }
    let mut sources: Vec<_> = std::fs::read_dir(&dir)
        .expect("generated/c exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "c") || p.extension().is_some_and(|e| e == "h"))
        .collect();
    sources.sort();
    // The folder itself, so that a robot added to the bundle is compiled in.
    println!("cargo:rerun-if-changed={}", dir.display());
    for p in &sources {
        println!("cargo:rerun-if-changed={}", p.display());
        if p.extension().is_some_and(|e| e == "c") {
            build.file(p);
        }
    }
    build.compile("armgen_generated_c");
    println!("cargo:rustc-link-lib=m");
}
