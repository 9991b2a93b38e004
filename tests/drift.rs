//! The committed generated/ folder equals what the generator produces now (byte for byte), and
//! generation is deterministic.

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
