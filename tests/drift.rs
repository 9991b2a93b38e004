//! The committed generated/ folder equals what the generator produces now (byte for byte), holds
//! no file the manifest does not produce, and generation is deterministic.

use armgen_tests::root;

#[test]
fn committed_generated_code_is_up_to_date() {
    let bundle = armgen_cli::bundle::generate(&root().join("generated/bundled.toml")).unwrap();
    let mut stale = Vec::new();
    for (rel, f) in &bundle.files {
        let path = bundle.dir.join(rel);
        let old = std::fs::read_to_string(&path).unwrap_or_default();
        if old != f.contents {
            let diff = similar::TextDiff::from_lines(&old, &f.contents);
            let text: String = diff.unified_diff().context_radius(2).header("committed", "regenerated").to_string();
            let text: String = text.lines().take(40).collect::<Vec<_>>().join("\n");
            stale.push(format!("{}:\n{text}", path.display()));
        }
    }
    assert!(
        stale.is_empty(),
        "generated/ is stale; run `cargo run -p armgen-cli -- bundle generated/bundled.toml` and commit.\n{}",
        stale.join("\n\n")
    );
    // Every file in the generated folders is one the manifest produces: an orphan (a robot
    // dropped from the manifest, a group no longer asked for) would stay committed and compiled.
    let produced: Vec<std::path::PathBuf> = bundle.files.iter().map(|(rel, _)| bundle.dir.join(rel)).collect();
    let mut orphans = Vec::new();
    let mut seen = 0;
    for sub in ["src", "c"] {
        for entry in std::fs::read_dir(bundle.dir.join(sub)).unwrap() {
            let path = entry.unwrap().path();
            seen += 1;
            if !produced.contains(&path) {
                orphans.push(path.display().to_string());
            }
        }
    }
    assert!(seen >= produced.len(), "read {seen} files, the manifest produces {}", produced.len());
    assert!(
        orphans.is_empty(),
        "files in generated/ that no entry of generated/bundled.toml produces (delete them, or add their entry):\n{}",
        orphans.join("\n")
    );
}

#[test]
fn generation_is_deterministic() {
    let a = armgen_cli::bundle::generate(&root().join("generated/bundled.toml")).unwrap();
    let b = armgen_cli::bundle::generate(&root().join("generated/bundled.toml")).unwrap();
    assert_eq!(a.files.len(), b.files.len());
    for ((_, x), (_, y)) in a.files.iter().zip(&b.files) {
        assert_eq!(x.contents, y.contents, "{} differs between two runs", x.name);
    }
}
