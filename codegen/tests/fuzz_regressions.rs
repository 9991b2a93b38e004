//! Replays the fuzz seeds and every finding kept in `codegen/fuzz/regressions/` through the same
//! entry points the fuzz targets call (`codegen/fuzz/fuzz_targets/`): each must return Ok or an
//! error, never panic. Also checks that the bundled robots and the bad fixtures are seeds the
//! front ends handle either way, and replays the controller-spec seeds.

use std::path::Path;

fn inputs(dirs: &[&str]) -> Vec<(String, Vec<u8>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut v = Vec::new();
    for d in dirs {
        let dir = root.join(d);
        let Ok(rd) = std::fs::read_dir(&dir) else { continue };
        for e in rd {
            let p = e.expect("entry").path();
            if p.is_file() && p.file_name().is_some_and(|n| n != ".gitkeep") {
                v.push((p.display().to_string(), std::fs::read(&p).expect("read")));
            }
        }
    }
    v.sort();
    v
}

/// What `fuzz_targets/urdf.rs` does.
fn urdf(data: &[u8]) -> bool {
    std::str::from_utf8(data).is_ok_and(|t| armgen::front::urdf::parse(Path::new("fuzz.urdf"), t).is_ok())
}

/// What `fuzz_targets/dh.rs` does.
fn dh(data: &[u8]) -> bool {
    std::str::from_utf8(data).is_ok_and(|t| {
        armgen::front::dh::parse(Path::new("fuzz.toml"), t)
            .is_ok_and(|d| armgen::model::Model::from_description(&d).is_ok())
    })
}

#[test]
fn urdf_seeds_and_findings_do_not_panic() {
    let all = inputs(&["fuzz/corpus/urdf", "fuzz/regressions/urdf", "tests/fixtures/bad", "../urdf"]);
    assert!(all.len() > 30, "seed folders missing");
    let accepted = all.iter().filter(|(_, d)| urdf(d)).count();
    // The bundled URDFs and the valid seeds parse; the bad fixtures do not.
    assert!(accepted >= 7, "only {accepted} inputs accepted");
    for (name, d) in &all {
        if name.contains("fixtures/bad") && name.ends_with(".urdf") {
            assert!(!urdf(d), "{name} was accepted");
        }
    }
}

#[test]
fn dh_seeds_and_findings_do_not_panic() {
    let all = inputs(&["fuzz/corpus/dh", "fuzz/regressions/dh", "tests/fixtures/bad", "../urdf"]);
    let accepted = all.iter().filter(|(_, d)| dh(d)).count();
    assert!(accepted >= 4, "only {accepted} inputs accepted");
    for (name, d) in &all {
        if name.contains("fixtures/bad") && name.ends_with(".toml") {
            assert!(!dh(d), "{name} was accepted");
        }
    }
}

/// A one-line URDF chain of `n` links (welded by fixed joints, so it is rejected at the end, after
/// every pass has run).
fn one_line_chain(n: usize) -> String {
    let mut s = String::from("<robot name=\"w\"><link name=\"l0\"/>");
    for i in 1..n {
        s.push_str(&format!(
            "<link name=\"l{i}\"><inertial><mass value=\"1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" \
             iyz=\"0\" izz=\"1\"/></inertial></link><joint name=\"j{i}\" type=\"fixed\"><parent link=\"l{}\"/>\
             <child link=\"l{i}\"/></joint>",
            i - 1
        ));
    }
    s + "</robot>"
}

/// Finding (stress test, not libFuzzer: its inputs stay below 13 kB): positions were computed
/// for every element by counting columns from the line start, which is quadratic on a file
/// written on one line (20,000 links took 100 s). Now they are computed only for an error. Best
/// of three timings; linear time gives a ratio near 8, the old code near 64.
#[test]
#[ignore = "timing-based (no timing assertions in the suite); run by hand with --ignored on an idle machine"]
fn time_is_linear_in_the_number_of_links() {
    let time = |n: usize| {
        let text = one_line_chain(n);
        (0..3)
            .map(|_| {
                let t = std::time::Instant::now();
                assert!(!urdf(text.as_bytes()));
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, armgen_runtime::compare::nan_min)
    };
    let (small, large) = (time(1_000), time(8_000));
    assert!(large < 24.0 * small, "8x the links took {:.1}x the time ({small:.3} s vs {large:.3} s)", large / small);
}

/// The same finding as a work count instead of a timing: turning byte offsets into line:column
/// scans the text, so doing it for every element of a one-line file scans O(n²) bytes. Parsing
/// and rejecting a 4,000-link one-line file may scan the text a few times (for its one error),
/// not once per element.
#[test]
fn locations_are_computed_for_errors_only() {
    for n in [500, 4_000] {
        let text = one_line_chain(n);
        let before = armgen::error::location_bytes_scanned();
        assert!(!urdf(text.as_bytes()));
        let scanned = armgen::error::location_bytes_scanned() - before;
        assert!(
            scanned <= 4 * text.len(),
            "{n} links: {scanned} bytes scanned for locations in a {}-byte file ({:.0} passes)",
            text.len(),
            scanned as f64 / text.len() as f64
        );
    }
}

/// Deep nesting is rejected before urdf-rs (which recurses once per level) sees it.
#[test]
fn deep_nesting_is_rejected_without_recursion() {
    let n = 200_000;
    let text =
        format!("<robot name=\"d\"><link name=\"a\">{}{}</link></robot>", "<visual>".repeat(n), "</visual>".repeat(n));
    let e = armgen::front::urdf::parse(Path::new("deep.urdf"), &text).expect_err("deep nesting accepted");
    assert!(e.to_string().contains("nested more than 64 deep"), "{e}");
}

/// Entity expansion ("billion laughs") cannot happen: a DTD is refused.
#[test]
fn dtd_is_refused() {
    let text = "<?xml version=\"1.0\"?><!DOCTYPE r [<!ENTITY a \"aaaaaaaaaa\"><!ENTITY b \"&a;&a;&a;&a;&a;\">]><robot name=\"&b;\"/>";
    let e = armgen::front::urdf::parse(Path::new("dtd.urdf"), text).expect_err("DTD accepted");
    assert!(e.to_string().contains("DTD"), "{e}");
}

/// What `fuzz_targets/control.rs` does: the controller-spec parser for the bundled sagittarius.
fn control(data: &[u8]) -> bool {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf/sagittarius.toml");
    let desc = armgen::front::load(&root).expect("bundled robot");
    let model = armgen::model::Model::from_description(&desc).expect("bundled robot");
    std::str::from_utf8(data)
        .is_ok_and(|t| armgen::control::spec::Spec::parse(t, Path::new("fuzz.control.toml"), &model).is_ok())
}

#[test]
fn control_spec_seeds_and_findings_do_not_panic() {
    let all = inputs(&["fuzz/corpus/control", "fuzz/regressions/control", "tests/fixtures/bad", "../urdf"]);
    let specs = all.iter().filter(|(name, _)| name.ends_with(".control.toml")).count();
    assert!(specs >= 1, "no controller spec among the seeds");
    let accepted = all.iter().filter(|(_, d)| control(d)).count();
    // Most seeds are not specs; the property is that none of them panics.
    assert!(accepted < all.len(), "{accepted} of {} accepted", all.len());
}

/// What `fuzz_targets/drive.rs` does: a drive file applied to planar2, with the checks it re-runs.
fn drive(data: &[u8]) -> bool {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf/planar2.urdf");
    let text = std::fs::read_to_string(&root).expect("planar2");
    let mut desc = armgen::front::urdf::parse(Path::new("planar2.urdf"), &text).expect("planar2 loads");
    std::str::from_utf8(data)
        .is_ok_and(|t| armgen::front::apply_drive(&mut desc, Path::new("fuzz.drive.toml"), t).is_ok())
}

#[test]
fn drive_seeds_and_findings_do_not_panic() {
    let all = inputs(&["fuzz/corpus/drive", "fuzz/regressions/drive", "tests/fixtures/bad"]);
    assert!(all.iter().any(|(n, d)| n.ends_with("planar2.drive.toml") && drive(d)), "the valid seed was refused");
    for (name, d) in &all {
        if name.contains("fixtures/bad/drive_") {
            assert!(!drive(d), "{name} was accepted");
        }
    }
    // Past the bounds, or overflowing: refused, never NaN in the description.
    for bad in ["[joint.joint1]\narmature = 1e308\n", "[joint.joint2]\ncoulomb = 1.7976931348623157e308\n"] {
        assert!(!drive(bad.as_bytes()), "{bad:?} was accepted");
    }
}
