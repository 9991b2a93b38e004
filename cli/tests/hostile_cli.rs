//! Hostile input to the newer commands (`excite`, `identify`, `simulate`, `check`, `bundle`) and
//! to the output writing: one case per class of failure. Every case must exit with status 1,
//! name the file or option and a fix, and leave no output file created or changed. Cheap: planar2,
//! tiny durations, bounds tested by their error.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn armgen(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_armgen")).args(args).current_dir(root()).output().unwrap()
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// Runs `args`, which must fail with status 1, a `fix:` line, no panic and every one of `names`
/// in the message; returns the message.
fn refused(args: &[&str], names: &[&str]) -> String {
    let o = armgen(args);
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(1), "{args:?}: {msg}");
    assert!(msg.contains("fix:") && !msg.contains("panicked"), "{args:?}: {msg}");
    for n in names {
        assert!(msg.contains(n), "{args:?}: the message does not name {n}: {msg}");
    }
    msg
}

/// Every path under `dir` (recursively), sorted.
fn tree(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(it) = std::fs::read_dir(dir) {
        for e in it {
            let p = e.unwrap().path();
            if p.is_dir() {
                out.extend(tree(&p));
            }
            out.push(p);
        }
    }
    out.sort();
    out
}

#[cfg(unix)]
fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
}

const PLANAR2: &str = "urdf/planar2.urdf";

/// A planar2 log of `rows` rows (joints joint1, joint2; q, qd, qdd given), row `i` from `f`.
fn log(rows: usize, f: impl Fn(usize) -> String) -> String {
    let mut s = String::from("t,q_joint1,q_joint2,qd_joint1,qd_joint2,qdd_joint1,qdd_joint2,tau_joint1,tau_joint2\n");
    for i in 0..rows {
        s.push_str(&f(i));
        s.push('\n');
    }
    s
}

fn row(i: usize) -> String {
    let t = i as f64 * 0.01;
    format!("{t},{},{},{},{},{},{},{},{}", t.sin(), t.cos(), t.cos(), -t.sin(), -t.sin(), -t.cos(), t.cos(), 1.0 + t)
}

/// `identify planar2 <csv> --out <tmp>/o` must fail naming `names`; nothing is written.
fn identify_refuses(csv: &str, names: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("log.csv");
    std::fs::write(&data, csv).unwrap();
    let out = dir.path().join("o");
    let mut all = vec!["log.csv"];
    all.extend_from_slice(names);
    let msg = refused(&["identify", PLANAR2, data.to_str().unwrap(), "--out", out.to_str().unwrap()], &all);
    assert!(!out.exists(), "identify wrote {:?}", tree(&out));
    assert!(!msg.contains("NaN"), "{msg}");
    msg
}

#[test]
fn unbounded_memory_is_refused_by_its_bound() {
    let dir = tempfile::tempdir().unwrap();
    refused(&["check", PLANAR2, "--states", "100000000", "--no-c"], &["--states", "100000"]);
    let out = dir.path().join("e.csv");
    refused(&["excite", PLANAR2, "--out", out.to_str().unwrap(), "--duration", "10000"], &["--duration", "rows"]);
    assert!(!out.exists());
    // A log past the size limit (a sparse file: nothing is really written).
    let big = dir.path().join("big.csv");
    std::fs::File::create(&big).unwrap().set_len(65 << 20).unwrap();
    let o = dir.path().join("o");
    refused(&["identify", PLANAR2, big.to_str().unwrap(), "--out", o.to_str().unwrap()], &["big.csv", "64.0 MiB"]);
    assert!(!o.exists());
}

#[cfg(unix)]
#[test]
fn special_files_are_neither_read_nor_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fifo = d.join("fifo.csv");
    mkfifo(&fifo);
    let o = d.join("o");
    refused(&["identify", PLANAR2, fifo.to_str().unwrap(), "--out", o.to_str().unwrap()], &["fifo.csv", "FIFO"]);
    assert!(!o.exists());
    refused(&["excite", PLANAR2, "--out", fifo.to_str().unwrap(), "--evaluations", "5"], &["fifo.csv", "FIFO"]);
    // A link to a device: refused, the link stays.
    let dev = d.join("dev.csv");
    std::os::unix::fs::symlink("/dev/null", &dev).unwrap();
    refused(&["excite", PLANAR2, "--out", dev.to_str().unwrap(), "--evaluations", "5"], &["dev.csv", "device"]);
    assert!(std::fs::symlink_metadata(&dev).unwrap().file_type().is_symlink());
    let sim = d.join("sim");
    std::fs::create_dir(&sim).unwrap();
    mkfifo(&sim.join("simulate.csv"));
    refused(&["simulate", PLANAR2, "--duration", "0.05", "--out", sim.to_str().unwrap()], &["simulate.csv", "FIFO"]);
    assert_eq!(tree(&sim), vec![sim.join("simulate.csv")]);
}

#[test]
fn settings_that_would_run_for_hours_are_refused_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("e.csv");
    let t0 = std::time::Instant::now();
    refused(
        &["excite", PLANAR2, "--out", out.to_str().unwrap(), "--points", "100000", "--evaluations", "1000000"],
        &["--evaluations", "--points", "limit"],
    );
    assert!(t0.elapsed().as_secs() < 20);
    assert!(!out.exists());
}

/// A bundle manifest in `<tmp>/m/bundle.toml` with `head` and the entries `entries` (name, extra).
fn manifest(dir: &Path, head: &str, entries: &[(&str, &str)]) -> PathBuf {
    let robot = root().join(PLANAR2).canonicalize().unwrap();
    let m = dir.join("m");
    std::fs::create_dir_all(&m).unwrap();
    let mut text = format!("{head}\n");
    for (name, extra) in entries {
        text.push_str(&format!("\n[[robot]]\nname = \"{name}\"\nfile = {:?}\n{extra}\n", robot.display().to_string()));
    }
    let path = m.join("bundle.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[cfg(unix)]
#[test]
fn no_half_written_output_after_an_error() {
    // bundle: the crate root is in the way (a FIFO), so the C files are not written either.
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "rust_dir = \"src\"\nc_dir = \"c\"", &[("p", "")]);
    let src = dir.path().join("m/src");
    std::fs::create_dir(&src).unwrap();
    mkfifo(&src.join("lib.rs"));
    let before = tree(dir.path());
    let msg = refused(&["bundle", m.to_str().unwrap()], &["lib.rs", "FIFO", "no output file was created or changed"]);
    assert_eq!(tree(dir.path()), before, "{msg}");
    // identify: identified.toml is a folder; neither the robot nor the drive file is written.
    let id = tempfile::tempdir().unwrap();
    let data = id.path().join("log.csv");
    std::fs::write(&data, log(300, row)).unwrap();
    let out = id.path().join("o");
    std::fs::create_dir_all(out.join("identified.toml")).unwrap();
    refused(&["identify", PLANAR2, data.to_str().unwrap(), "--out", out.to_str().unwrap()], &["identified.toml"]);
    assert_eq!(tree(&out), vec![out.join("identified.toml")]);
    // A 300-character --name: refused before anything, no folder left.
    let g = id.path().join("g");
    let long = "a".repeat(300);
    refused(&["generate", PLANAR2, "--out", g.to_str().unwrap(), "--name", &long], &["--name", "64"]);
    assert!(!g.exists());
}

#[test]
fn a_manifest_writes_only_inside_its_folder() {
    let dir = tempfile::tempdir().unwrap();
    let abs = dir.path().join("elsewhere");
    for head in [
        "rust_dir = \"../../elsewhere\"\nc_dir = \"c\"".to_string(),
        format!("rust_dir = \"src\"\nc_dir = {:?}", abs.display().to_string()),
    ] {
        let m = manifest(dir.path(), &head, &[("p", "")]);
        refused(&["bundle", m.to_str().unwrap()], &["bundle.toml", "_dir`", "inside the manifest's folder"]);
        assert!(!abs.exists() && !dir.path().join("m/c").exists() && !dir.path().join("m/src").exists());
    }
}

#[test]
fn colliding_bundle_names_are_refused_naming_both_entries() {
    let dir = tempfile::tempdir().unwrap();
    let head = "rust_dir = \"src\"\nc_dir = \"c\"";
    let m = manifest(dir.path(), head, &[("p2", ""), ("P2", "")]);
    refused(&["bundle", m.to_str().unwrap()], &["name = \"p2\"", "name = \"P2\"", "bundle.toml"]);
    let m = manifest(dir.path(), head, &[("lib", "")]);
    refused(&["bundle", m.to_str().unwrap()], &["name = \"lib\"", "lib.rs"]);
    // An entry and another's f32 variant.
    let m = manifest(dir.path(), head, &[("p", "precision = [\"f64\", \"f32\"]"), ("p_f32", "")]);
    refused(&["bundle", m.to_str().unwrap()], &["name = \"p\"", "name = \"p_f32\""]);
    assert!(!dir.path().join("m/src").exists() && !dir.path().join("m/c").exists());
}

/// `row(i)` with column `col` (0 t, 1–2 q, 3–4 qd, 5–6 qdd, 7–8 tau) set to `value`.
fn with(i: usize, col: usize, value: &str) -> String {
    let r = row(i);
    let mut f: Vec<&str> = r.split(',').collect();
    f[col] = value;
    f.join(",")
}

#[test]
fn identification_never_writes_nan() {
    // All-zero torques.
    identify_refuses(&log(300, |i| with(i, 7, "0")), &["tau_joint1", "zero in every row"]);
    // A huge acceleration.
    identify_refuses(
        &log(300, |i| if i == 40 { with(i, 5, "1e308") } else { row(i) }),
        &[":42", "qdd_joint1", "1e308"],
    );
    // q far outside the joint range (±π).
    identify_refuses(&log(300, |i| if i == 9 { with(i, 1, "40") } else { row(i) }), &[":11", "q_joint1", "range"]);
}

#[test]
fn an_excitation_that_cannot_identify_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("e.csv");
    let o = out.to_str().unwrap();
    for (args, names) in [
        (&["--max-acceleration", "1e-300"][..], &["--max-acceleration", "1e-300"][..]),
        (&["--base-frequency", "1e-300"], &["--base-frequency", "period"]),
        (&["--base-frequency", "1e300"], &["--base-frequency", "1e300"]),
        (&["--dt", "20"], &["--dt", "100 rows"]),
        (&["--max-velocity", "1e300", "--evaluations", "5"], &["--max-velocity", "1e300"]),
        (&["--max-condition", "1.5", "--evaluations", "5", "--dt", "0.01"], &["--max-condition", "condition number"]),
    ] {
        let mut all = vec!["excite", PLANAR2, "--out", o];
        all.extend_from_slice(args);
        let msg = refused(&all, names);
        // Numbers in messages are short (1e300, not 300 digits).
        assert!(!msg.contains("000000000000"), "{msg}");
        assert!(!out.exists(), "{args:?} wrote the CSV");
    }
    // A long duration (many periods) still excites: the regressor is stacked over one period.
    let run = armgen(&["excite", PLANAR2, "--out", o, "--duration", "1000", "--dt", "0.1", "--evaluations", "40"]);
    let msg = String::from_utf8_lossy(&run.stdout).into_owned();
    assert!(run.status.success(), "{}", text(&run));
    let cond: f64 = msg.split("condition number ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(cond < 1e3, "{msg}");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        assert_eq!(std::fs::metadata(&out).unwrap().permissions().mode() & 0o777, 0o644, "excite's CSV mode");
    }
}

#[test]
fn short_simulations_report_n_a_not_nan() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let o = armgen(&["simulate", PLANAR2, "--duration", "0.5", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let md = std::fs::read_to_string(out.join("simulate.md")).unwrap();
    assert!(!md.contains("NaN") && md.contains("n/a") && md.contains("shorter than 1 s"), "{md}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("simulate.json")).unwrap()).unwrap();
    for row in json.as_array().unwrap() {
        assert!(row["max_error_after_1s"].is_null() && row["rms_error_after_1s"].is_null(), "{row}");
    }
}

#[test]
fn a_name_is_not_replaced_silently() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["ロボット", ""] {
        let g = dir.path().join("g");
        refused(
            &["generate", PLANAR2, "--no-controller", "--out", g.to_str().unwrap(), "--name", name],
            &["--name", "ASCII"],
        );
        assert!(!g.exists());
    }
    let g = dir.path().join("h");
    let o = armgen(&["generate", PLANAR2, "--no-controller", "--out", g.to_str().unwrap(), "--name", "My-Arm"]);
    let msg = text(&o);
    assert!(o.status.success() && msg.contains("My-Arm") && msg.contains("`my_arm`"), "{msg}");
}

#[test]
fn a_byte_order_mark_is_accepted() {
    // The header is read past the mark: the error is about the missing torque column only.
    let csv = format!("\u{feff}t,q_joint1,q_joint2,tau_joint1\n{}", "0,0,0,0\n".repeat(3));
    let msg = identify_refuses(&csv, &["tau_joint2"]);
    assert!(!msg.contains("column(s) t,"), "{msg}");
}

/// Replays the seeds and findings of the `csv` fuzz target (`codegen/fuzz/fuzz_targets/csv.rs`)
/// through the same call: Ok or an error, never a panic.
#[test]
fn csv_fuzz_seeds_and_findings_do_not_panic() {
    let joints = ["joint1".to_string(), "joint2".to_string()];
    let mut n = 0;
    for d in ["codegen/fuzz/corpus/csv", "codegen/fuzz/regressions/csv"] {
        for e in std::fs::read_dir(root().join(d)).unwrap() {
            let p = e.unwrap().path();
            if p.file_name().is_some_and(|f| f == ".gitkeep") {
                continue;
            }
            if let Ok(text) = String::from_utf8(std::fs::read(&p).unwrap()) {
                let _ = armgen_cli::identify::data::parse(Path::new("fuzz.csv"), &text, &joints, 3, 5.0);
                n += 1;
            }
        }
    }
    assert!(n >= 3, "only {n} seeds");
}
