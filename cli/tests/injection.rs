//! No input text can change the meaning of a generated file. A property test over hostile
//! robot, link and joint names and robot file names (comment terminators, newlines, quotes,
//! backslashes, trigraphs, Unicode bidi controls, non-ASCII, keywords): either the input is
//! refused with a clean error, or
//! - every generated file (dynamics and controllers, C and Rust) is free of bidi controls and
//!   of control characters other than newlines,
//! - the C compiles under the strict flags (plus `-Werror=bidi-chars`) and defines exactly the
//!   global symbols of a robot with plain names (the same set, renamed by prefix),
//! - the Rust compiles (rustc, warnings are errors, against the runtime crate) and declares
//!   exactly the items of that plain-named robot.

use proptest::prelude::*;
use proptest::test_runner::{Config as PtConfig, RngAlgorithm, TestRng, TestRunner};
use std::path::{Path, PathBuf};
use std::process::Command;

const FRAGMENTS: &[&str] = &[
    "*/",
    "/*",
    "//",
    "\"",
    "'",
    "\\",
    "??/",
    "??=",
    "\u{202e}",
    "\u{2066}",
    "\u{200f}",
    "é",
    "日本",
    ";",
    "{",
    "}",
    "#define X",
    "int x = 7;",
    "self",
    "Self",
    "crate",
    "0",
    "-",
    ".",
    " ",
    "$",
    "`",
    "</doc>",
    "[link]",
    "<b>",
    "%s",
    "\u{feff}",
    "a",
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Fragments that only file names get: names with control characters are refused (a clean
/// error, tested below), file names with them are legal on Linux.
const FILE_FRAGMENTS: &[&str] = &["\n", "\r\n", "\t"];

fn hostile() -> impl Strategy<Value = String> {
    proptest::collection::vec(proptest::sample::select(FRAGMENTS), 1..5).prop_map(|v| v.concat())
}

fn hostile_file() -> impl Strategy<Value = String> {
    let all: Vec<&'static str> = FRAGMENTS.iter().chain(FILE_FRAGMENTS).copied().collect();
    proptest::collection::vec(proptest::sample::select(all), 1..5).prop_map(|v| v.concat())
}

/// XML attribute text for `s` (the URDF parser reads it back as `s`, newlines normalised).
fn xml_attr(s: &str) -> String {
    s.replace('&', "&amp;").replace('"', "&quot;").replace('<', "&lt;").replace('>', "&gt;")
}

fn urdf(robot: &str, links: [&str; 3], joints: [&str; 2]) -> String {
    let base = std::fs::read_to_string(root().join("urdf/planar2.urdf")).unwrap();
    // planar2's names: robot "planar2", links base_link/link1/link2, joints joint1/joint2.
    let mut t = base.replace("name=\"planar2\"", &format!("name=\"{}\"", xml_attr(robot)));
    for (old, new) in ["base_link", "link1", "link2"].iter().zip(links) {
        t = t.replace(&format!("\"{old}\""), &format!("\"{}\"", xml_attr(new)));
    }
    for (old, new) in ["joint1", "joint2"].iter().zip(joints) {
        t = t.replace(&format!("\"{old}\""), &format!("\"{}\"", xml_attr(new)));
    }
    t
}

fn cc_symbols(dir: &Path, c_files: &[PathBuf]) -> Result<Vec<String>, String> {
    let mut flags: Vec<String> = armgen_cli::check_c::strict_c_flags().iter().map(|s| s.to_string()).collect();
    flags.push("-Werror=bidi-chars=any".into());
    let mut syms = Vec::new();
    for c in c_files {
        let obj = dir.join(format!("{}.o", c.file_stem().unwrap().to_string_lossy()));
        let o = Command::new("gcc").args(&flags).arg("-c").arg(c).arg("-o").arg(&obj).output().unwrap();
        if !o.status.success() {
            return Err(format!("gcc {}: {}", c.display(), String::from_utf8_lossy(&o.stderr)));
        }
        let nm = Command::new("nm").args(["-g", "--defined-only", "-P"]).arg(&obj).output().unwrap();
        syms.extend(String::from_utf8_lossy(&nm.stdout).lines().map(|l| l.split(' ').next().unwrap().to_string()));
    }
    syms.sort();
    Ok(syms)
}

/// The runtime's rlib and the folder of its dependencies, from this test binary's build.
fn runtime_rlib() -> (PathBuf, PathBuf) {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap().to_path_buf();
    let mut rlibs: Vec<PathBuf> = std::fs::read_dir(&deps)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.starts_with("libarmgen_runtime-") && n.ends_with(".rlib")
        })
        .collect();
    rlibs.sort_by_key(|p| std::fs::metadata(p).and_then(|m| m.modified()).ok());
    (rlibs.pop().expect("the runtime rlib is built with this test"), deps)
}

/// rustc on the generated module (with `include!`), warnings as errors; the item names it
/// declares (syn).
fn rust_items(dir: &Path, rs: &[PathBuf]) -> Result<Vec<String>, String> {
    let (rlib, deps) = runtime_rlib();
    let lib = dir.join("lib.rs");
    let mut text = String::from("#![no_std]\n#![deny(warnings)]\n");
    for f in rs {
        text.push_str(&format!("include!({:?});\n", f.to_str().unwrap()));
    }
    std::fs::write(&lib, text).unwrap();
    let o = Command::new("rustc")
        .args(["--edition", "2021", "--crate-type", "rlib", "--crate-name", "injection"])
        .arg("-L")
        .arg(format!("dependency={}", deps.display()))
        .arg("--extern")
        .arg(format!("armgen_runtime={}", rlib.display()))
        .arg("--out-dir")
        .arg(dir)
        .arg(&lib)
        .output()
        .unwrap();
    if !o.status.success() {
        return Err(format!("rustc: {}", String::from_utf8_lossy(&o.stderr)));
    }
    let mut items = Vec::new();
    for f in rs {
        let file = syn::parse_file(&std::fs::read_to_string(f).unwrap()).map_err(|e| e.to_string())?;
        for item in &file.items {
            collect_items(item, &mut items);
        }
    }
    Ok(items)
}

fn collect_items(item: &syn::Item, out: &mut Vec<String>) {
    let kind = match item {
        syn::Item::Mod(m) => {
            for i in m.content.iter().flat_map(|(_, v)| v) {
                collect_items(i, out);
            }
            "mod"
        }
        syn::Item::Fn(_) => "fn",
        syn::Item::Const(_) => "const",
        syn::Item::Static(_) => "static",
        syn::Item::Struct(_) => "struct",
        syn::Item::Impl(_) => "impl",
        syn::Item::Use(_) => "use",
        syn::Item::Enum(_) => "enum",
        syn::Item::Type(_) => "type",
        syn::Item::Macro(_) => "macro",
        _ => "other",
    };
    out.push(kind.to_string());
}

struct Generated {
    c: Vec<String>,
    rust: Vec<String>,
}

/// Generates the robot at `path` (C, Rust, default controller) into `out`; checks the text of
/// every file; compiles it.
fn generate(path: &Path, out: &Path) -> Result<Option<Generated>, String> {
    let o =
        Command::new(env!("CARGO_BIN_EXE_armgen")).arg("generate").arg(path).arg("--out").arg(out).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    if !o.status.success() {
        // Refused: a clean error (no panic, the fix named), and nothing written.
        if stderr.contains("panicked") || !stderr.contains("fix:") || out.exists() {
            return Err(format!("unclean refusal: {stderr}"));
        }
        return Ok(None);
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(out).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    for f in &files {
        let t = std::fs::read_to_string(f).unwrap();
        let bad = t.chars().find(|&c| {
            (c.is_control() && c != '\n') || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}' | '\u{200e}' | '\u{200f}' | '\u{061c}' | '\u{feff}')
        });
        if let Some(c) = bad {
            return Err(format!("{} contains {:?}", f.display(), c));
        }
    }
    let ext = |e: &str| files.iter().filter(|p| p.extension().is_some_and(|x| x == e)).cloned().collect::<Vec<_>>();
    let work = out.join("build");
    std::fs::create_dir_all(&work).unwrap();
    let c = cc_symbols(&work, &ext("c"))?;
    let rust = rust_items(&work, &ext("rs"))?;
    Ok(Some(Generated { c, rust }))
}

#[test]
fn hostile_names_and_paths_cannot_inject_code() {
    let dir = tempfile::tempdir().unwrap();
    // The plain-named twin: the symbols and items every accepted robot must have.
    let plain_path = dir.path().join("plain.urdf");
    std::fs::write(&plain_path, urdf("plainbot", ["base_link", "link1", "link2"], ["joint1", "joint2"])).unwrap();
    let plain = generate(&plain_path, &dir.path().join("plain")).unwrap().expect("the plain robot generates");
    // Frame functions are named after their link (escaped): compared by kind, not by name.
    let frame_kind = |s: &String| -> String {
        ["_pose", "_jacobian", "_jdot_qd"].iter().find(|k| s.ends_with(*k)).map_or(s.clone(), |k| format!("<frame>{k}"))
    };
    let kinds = |v: &[String]| -> Vec<String> {
        let mut k: Vec<String> = v.iter().map(frame_kind).collect();
        k.sort();
        k
    };
    let plain_c: Vec<String> = kinds(&plain.c.iter().map(|s| s.replacen("plainbot", "@", 1)).collect::<Vec<_>>());
    let plain_rust = kinds(&plain.rust);

    let mut runner = TestRunner::new_with_rng(
        PtConfig { cases: 24, failure_persistence: None, ..PtConfig::default() },
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    );
    use std::cell::Cell;
    let case = Cell::new(0usize);
    let strategy = (hostile(), hostile(), hostile(), hostile(), hostile(), hostile(), hostile_file());
    let (accepted, refused) = (Cell::new(0usize), Cell::new(0usize));
    runner
        .run(&strategy, |(robot, l0, l1, l2, j0, j1, file)| {
            case.set(case.get() + 1);
            let sub = dir.path().join(format!("case{}", case.get()));
            std::fs::create_dir_all(&sub).unwrap();
            let file = file.replace(['/', '\0'], "_");
            let path = sub.join(format!("{file}.urdf"));
            std::fs::write(&path, urdf(&robot, [&l0, &l1, &l2], [&j0, &j1])).unwrap();
            let out = sub.join("out");
            match generate(&path, &out).map_err(TestCaseError::fail)? {
                None => refused.set(refused.get() + 1),
                Some(g) => {
                    accepted.set(accepted.get() + 1);
                    let prefix = armgen::back::names::snake(&robot);
                    let c = kinds(&g.c.iter().map(|s| s.replacen(&prefix, "@", 1)).collect::<Vec<_>>());
                    prop_assert_eq!(&c, &plain_c, "C symbols of robot {:?}", robot);
                    prop_assert_eq!(&kinds(&g.rust), &plain_rust, "Rust items of robot {:?}", robot);
                }
            }
            Ok(())
        })
        .unwrap();
    let (accepted, refused) = (accepted.get(), refused.get());
    println!("hostile names: {accepted} accepted and compiled, {refused} refused cleanly");
    // A name with a control character is refused with a clean error, nothing written.
    let bad = dir.path().join("bad.urdf");
    std::fs::write(&bad, urdf("bad", ["base_link", "l\u{1}1", "link2"], ["joint1", "joint2"])).unwrap();
    assert!(generate(&bad, &dir.path().join("bad")).unwrap().is_none());
    assert!(accepted >= 12, "most hostile names must be accepted (escaped), not refused: {accepted} accepted");
}

/// A two-body MJCF model with the given model, body, joint and site names, and its drive file
/// (`<stem>.drive.toml`, read by default) naming the joints.
fn mjcf(model: &str, bodies: [&str; 2], joints: [&str; 2], site: &str) -> (String, String) {
    let a = xml_attr;
    let xml = format!(
        "<mujoco model=\"{}\">\n<compiler angle=\"radian\"/>\n<worldbody>\n<body name=\"{}\">\n\
         <joint name=\"{}\" axis=\"0 1 0\" range=\"-1 1\"/>\n\
         <inertial pos=\"0.1 0 0\" mass=\"1\" diaginertia=\"0.01 0.02 0.02\"/>\n<site name=\"{}\"/>\n\
         <body name=\"{}\" pos=\"0.3 0 0\">\n<joint name=\"{}\" axis=\"0 1 0\"/>\n\
         <inertial pos=\"0.1 0 0\" mass=\"0.5\" diaginertia=\"0.005 0.01 0.01\"/>\n</body>\n</body>\n\
         </worldbody>\n<actuator><motor joint=\"{}\" forcerange=\"-5 5\"/></actuator>\n</mujoco>\n",
        a(model),
        a(bodies[0]),
        a(joints[0]),
        a(site),
        a(bodies[1]),
        a(joints[1]),
        a(joints[0]),
    );
    let key = |s: &str| format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""));
    let drive = format!(
        "[joint.{}]\narmature = 0.01\n\n[joint.{}]\nviscous = 0.2\ncoulomb = 0.1\n",
        key(joints[0]),
        key(joints[1])
    );
    (xml, drive)
}

/// The same property for every name that reaches generated code from an MJCF model (model,
/// body and joint names; site names, which armgen ignores) and from its drive file (the joint
/// keys and the drive file's own name).
#[test]
fn hostile_mjcf_and_drive_names_cannot_inject_code() {
    let dir = tempfile::tempdir().unwrap();
    let write = |sub: &Path, stem: &str, (xml, drive): (String, String)| -> PathBuf {
        let p = sub.join(format!("{stem}.xml"));
        std::fs::write(&p, xml).unwrap();
        std::fs::write(sub.join(format!("{stem}.drive.toml")), drive).unwrap();
        p
    };
    let plain_path = write(dir.path(), "plain", mjcf("plainbot", ["upper", "fore"], ["shoulder", "elbow"], "tip"));
    let plain = generate(&plain_path, &dir.path().join("plain")).unwrap().expect("the plain model generates");
    let frame_kind = |s: &String| -> String {
        ["_pose", "_jacobian", "_jdot_qd"].iter().find(|k| s.ends_with(*k)).map_or(s.clone(), |k| format!("<frame>{k}"))
    };
    let kinds = |v: &[String]| -> Vec<String> {
        let mut k: Vec<String> = v.iter().map(frame_kind).collect();
        k.sort();
        k
    };
    let plain_c = kinds(&plain.c.iter().map(|s| s.replacen("plainbot", "@", 1)).collect::<Vec<_>>());
    let plain_rust = kinds(&plain.rust);
    let mut runner = TestRunner::new_with_rng(
        PtConfig { cases: 8, failure_persistence: None, ..PtConfig::default() },
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    );
    use std::cell::Cell;
    let (case, accepted) = (Cell::new(0usize), Cell::new(0usize));
    let strategy = (hostile(), hostile(), hostile(), hostile(), hostile(), hostile(), hostile_file());
    runner
        .run(&strategy, |(model, b0, b1, j0, j1, site, file)| {
            case.set(case.get() + 1);
            let sub = dir.path().join(format!("mjcf{}", case.get()));
            std::fs::create_dir_all(&sub).unwrap();
            let stem = file.replace(['/', '\0'], "_");
            let path = write(&sub, &stem, mjcf(&model, [&b0, &b1], [&j0, &j1], &site));
            let out = sub.join("out");
            if let Some(g) = generate(&path, &out).map_err(TestCaseError::fail)? {
                accepted.set(accepted.get() + 1);
                // (an MJCF model name that is blank falls back to the file stem)
                let name = if model.trim().is_empty() { stem.clone() } else { model.clone() };
                let prefix = armgen::back::names::snake(&name);
                let c = kinds(&g.c.iter().map(|s| s.replacen(&prefix, "@", 1)).collect::<Vec<_>>());
                prop_assert_eq!(&c, &plain_c, "C symbols of model {:?}", model);
                prop_assert_eq!(&kinds(&g.rust), &plain_rust, "Rust items of model {:?}", model);
            }
            Ok(())
        })
        .unwrap();
    println!(
        "hostile MJCF and drive names: {} of {} accepted and compiled, the rest refused cleanly",
        accepted.get(),
        case.get()
    );
    assert!(accepted.get() >= 4, "most hostile names must be accepted (escaped): {} accepted", accepted.get());
}
