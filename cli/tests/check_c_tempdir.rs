//! `armgen check` with C leaves nothing in the temporary folder, whether the C compiles or not.
//! One test in its own binary: it points TMPDIR at a fresh folder for the whole process.

use armgen::Config;
use armgen_cli::check_c::{check_with, CCompiler};
use std::path::Path;

#[test]
fn temporary_files_are_removed() {
    let tmp = tempfile::tempdir().unwrap();
    // SAFETY of the environment change: this binary runs no other test concurrently.
    std::env::set_var("TMPDIR", tmp.path());
    assert_eq!(std::env::temp_dir(), tmp.path());
    let gen = Config::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf/planar2.urdf"));
    for cc in ["cc", "cc -include no_such_header.h"] {
        let report = check_with(&gen, 3, &CCompiler::Command(cc.into())).unwrap();
        assert!(report.rows.iter().any(|r| r.name.starts_with("C ")), "the C ran with {cc}");
        let left: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().map(|e| e.unwrap().path()).collect();
        assert!(left.is_empty(), "left behind with {cc}: {left:?}");
    }
}
