//! `armgen stats`: the JSON parses and agrees with the library's own counts; the table prints.

use std::path::Path;
use std::process::Command;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

fn armgen(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_armgen")).args(args).current_dir(root()).output().unwrap();
    assert!(out.status.success(), "armgen {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn stats_json_matches_the_generator() {
    let json = armgen(&["stats", "urdf/sagittarius.toml", "--controller", "urdf/sagittarius.control.toml", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json).expect("stats --json is JSON");
    assert_eq!(v["dof"], 6);
    // Table 10.1 at n = 6.
    assert_eq!(v["featherstone"]["rnea"]["total"], 450 + 386);
    assert_eq!(v["featherstone"]["crba"]["total"], 460 + 395);

    let mut gen = armgen::Config::new(root().join("urdf/sagittarius.toml"));
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    gen.controller(root().join("urdf/sagittarius.control.toml"));
    let out = gen.generate().unwrap();
    let functions = v["functions"].as_array().unwrap();
    for f in &out.unit.functions {
        let s = functions.iter().find(|s| s["name"] == f.name.as_str()).unwrap_or_else(|| panic!("{} missing", f.name));
        let c = f.op_count();
        assert_eq!(s["ops"]["mul"], c.mul, "{}", f.name);
        assert_eq!(s["ops"]["add"], c.add, "{}", f.name);
        assert_eq!(s["total"], c.total(), "{}", f.name);
        assert_eq!(s["temps"], f.temps.len());
        assert!(s["c_lines"].as_u64().unwrap() > f.body.len() as u64 / 2, "{}", f.name);
        assert!(s["rust_lines"].as_u64().unwrap() > f.body.len() as u64 / 2, "{}", f.name);
    }
    let hofa = functions.iter().find(|s| s["name"] == "hofa_kernel").expect("the HOFA kernel is measured");
    let id = functions.iter().find(|s| s["name"] == "inverse_dynamics").unwrap();
    let ratio = v["ratios"].as_array().unwrap().iter().find(|r| r["what"] == "hofa_kernel / inverse_dynamics").unwrap();
    let expect = hofa["total"].as_f64().unwrap() / id["total"].as_f64().unwrap();
    assert!((ratio["total"].as_f64().unwrap() - expect).abs() < 1e-12);
}

#[test]
fn stats_table_has_a_row_per_function() {
    let md = armgen(&["stats", "urdf/planar2.urdf"]);
    for f in ["mass_matrix", "coriolis_matrix", "gravity", "inverse_dynamics", "forward_dynamics"] {
        assert!(md.contains(&format!("| {f} |")), "{md}");
    }
    assert!(md.contains("| inverse_dynamics / RNEA |") && md.contains("n = 2: RNEA 78 mul + 62 add = 140"), "{md}");
}

/// A reader that goes away (`armgen stats ... | head -c 10`) ends armgen quietly, like other Unix
/// filters, instead of a "failed printing to stdout" panic.
#[cfg(unix)]
#[test]
fn closed_stdout_is_not_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_armgen"))
        .args(["stats", "urdf/quadruped_a1.urdf", "--json"])
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // close the read end before armgen writes
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    const SIGPIPE: i32 = 13; // on Linux and the BSDs
    assert_eq!(out.status.signal(), Some(SIGPIPE), "status {:?}, stderr {stderr}", out.status);
}
