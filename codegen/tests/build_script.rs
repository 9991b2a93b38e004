//! The build.rs API: cargo directives for every input, writes only what changed (mtimes kept),
//! clean errors that name the file, the element and the fix, and nothing written on failure.

use armgen::build_script::{Config, Generated};
use armgen::Lang;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

fn urdf(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf").join(name)
}

/// Runs `compile_to` and returns the result with the directives it printed.
fn compile(config: &Config) -> (Result<Generated, armgen::build_script::Error>, Vec<String>) {
    let mut cargo = Vec::new();
    let result = config.compile_to(&mut cargo);
    let lines = String::from_utf8(cargo).unwrap().lines().map(str::to_string).collect();
    (result, lines)
}

fn mtime(p: &Path) -> SystemTime {
    std::fs::metadata(p).unwrap().modified().unwrap()
}

fn set_mtime(p: &Path, t: SystemTime) {
    std::fs::File::options().write(true).open(p).unwrap().set_modified(t).unwrap();
}

const TWO_LINKS: &str = r#"<robot name="two-links">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit effort="10" velocity="1" lower="-1" upper="1"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0.1 0 0"/><mass value="MASS"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="0.2 0 0"/><axis xyz="0 1 0"/>
    MIMIC
    <limit effort="10" velocity="1" lower="-1" upper="1"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
</robot>
"#;

fn two_links(dir: &Path, mass: &str, mimic: bool) -> PathBuf {
    let path = dir.join("two_links.urdf");
    let text = TWO_LINKS.replace("MASS", mass).replace("MIMIC", if mimic { r#"<mimic joint="j1"/>"# } else { "" });
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn prints_rerun_if_changed_for_every_input_and_writes_the_rust_module() {
    let out = tempfile::tempdir().unwrap();
    let robot = urdf("planar2.urdf");
    let (result, lines) = compile(Config::new(&robot).out_dir(out.path()));
    let generated = result.unwrap();
    assert_eq!(lines, [format!("cargo:rerun-if-changed={}", robot.display())]);
    assert_eq!(generated.inputs, std::slice::from_ref(&robot));
    assert_eq!(generated.name, "planar2");
    let rs = out.path().join("planar2.rs");
    assert_eq!(generated.rust_file(), Some(rs.as_path()));
    assert_eq!(generated.c_sources().count(), 0, "Rust only by default");
    let names: Vec<_> = std::fs::read_dir(out.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, ["planar2.rs"], "nothing else (no temporary file) is left in OUT_DIR");
    // The same bytes as the library's generator with the same options.
    let direct = Config::new(&robot).generate().unwrap();
    let direct_rs = direct.files.iter().find(|f| f.name == "planar2.rs").unwrap();
    assert_eq!(std::fs::read_to_string(&rs).unwrap(), direct_rs.contents);
}

#[test]
fn rerun_if_changed_is_printed_before_a_failing_input_is_read() {
    let out = tempfile::tempdir().unwrap();
    let (result, lines) = compile(Config::new("no/such/robot.urdf").out_dir(out.path()));
    assert!(result.is_err());
    assert_eq!(lines, ["cargo:rerun-if-changed=no/such/robot.urdf"]);
}

#[test]
fn compiling_twice_leaves_unchanged_files_and_their_mtimes_alone() {
    let out = tempfile::tempdir().unwrap();
    let mut config = Config::new(urdf("planar2.urdf"));
    config.out_dir(out.path()).langs(&[Lang::Rust, Lang::C]);
    let first = compile(&config).0.unwrap();
    assert_eq!(first.files.len(), 3);
    assert!(first.files.iter().all(|w| w.changed));
    // Back-date every file, so that a rewrite would show even on a coarse-grained clock.
    let old = SystemTime::UNIX_EPOCH + Duration::from_secs(1_000_000_000);
    for w in &first.files {
        set_mtime(&w.path, old);
    }
    let second = compile(&config).0.unwrap();
    assert!(second.files.iter().all(|w| !w.changed), "{:?}", second.files);
    for w in &second.files {
        assert_eq!(mtime(&w.path), old, "{} was rewritten", w.path.display());
    }
}

#[test]
fn a_changed_input_rewrites_only_the_output_whose_content_changed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let robot = two_links(dir.path(), "1.0", false);
    let mut config = Config::new(&robot);
    config.out_dir(&out).name("arm");
    let first = compile(&config).0.unwrap();
    let before = std::fs::read_to_string(out.join("arm.rs")).unwrap();
    two_links(dir.path(), "1.5", false);
    let second = compile(&config).0.unwrap();
    assert!(first.files[0].changed && second.files[0].changed);
    let after = std::fs::read_to_string(out.join("arm.rs")).unwrap();
    assert_ne!(before, after, "the heavier link changes the dynamics");
}

#[test]
fn front_end_warnings_become_cargo_warnings() {
    let dir = tempfile::tempdir().unwrap();
    let robot = two_links(dir.path(), "1.0", true);
    let (result, lines) = compile(Config::new(&robot).out_dir(dir.path().join("out")));
    result.unwrap();
    let warnings: Vec<_> = lines.iter().filter(|l| l.starts_with("cargo:warning=")).collect();
    assert_eq!(warnings.len(), 1, "{lines:?}");
    assert!(warnings[0].contains("j2") && warnings[0].contains("mimic"), "{}", warnings[0]);
}

#[test]
fn errors_name_the_file_the_element_and_the_fix_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let robot = dir.path().join("floating.urdf");
    std::fs::write(
        &robot,
        TWO_LINKS.replace("MASS", "1").replace("MIMIC", "").replace(r#"type="revolute""#, r#"type="floating""#),
    )
    .unwrap();
    let err = compile(Config::new(&robot).out_dir(&out)).0.unwrap_err();
    let text = err.to_string();
    assert!(text.starts_with(&format!("armgen: {}", robot.display())), "{text}");
    assert!(text.contains("\"j1\"") && text.contains("floating") && text.contains("fix:"), "{text}");
    assert_eq!(format!("{err:?}"), text, "Debug is the clean message (fn main() -> Result prints it)");
    assert!(!out.exists(), "nothing is written when generation fails");
}

#[test]
fn a_missing_relative_path_explains_what_it_is_relative_to() {
    let err = compile(Config::new("urdf/missing.urdf").out_dir(std::env::temp_dir())).0.unwrap_err();
    let text = err.to_string();
    assert!(text.contains("urdf/missing.urdf") && text.contains("cannot read"), "{text}");
    assert!(text.contains("fix: relative paths are relative to the package root"), "{text}");
}

#[test]
fn bad_options_are_errors_not_panics() {
    let robot = urdf("planar2.urdf");
    let no_lang = Config::new(&robot).langs(&[]).generate().unwrap_err().to_string();
    assert!(no_lang.contains("Config::langs") && no_lang.contains("fix:"), "{no_lang}");
    let gravity = Config::new(&robot).gravity([0.0, f64::NAN, -9.81]).generate().unwrap_err().to_string();
    assert!(gravity.contains("Config::gravity") && gravity.contains("fix:"), "{gravity}");
    if std::env::var_os("OUT_DIR").is_none() {
        let (result, _) = compile(&Config::new(&robot));
        let text = result.unwrap_err().to_string();
        assert!(text.contains("OUT_DIR") && text.contains("Config::out_dir"), "{text}");
    }
}

#[test]
fn options_reach_the_output() {
    let out = Config::new(urdf("planar2.urdf"))
        .name("my arm")
        .langs(&[Lang::C, Lang::Rust])
        .gravity([0.0, 0.0, -1.0])
        .runtime_path("crate::rt")
        .generate()
        .unwrap();
    let names: Vec<&str> = out.files.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["my_arm.h", "my_arm.c", "my_arm.rs"]);
    let rs = &out.files[2].contents;
    assert!(rs.contains("pub mod my_arm") && rs.contains("crate::rt"), "name and runtime path");
    assert!(rs.contains("[0.0, 0.0, -1.0]"), "gravity is recorded in the banner");
}

#[test]
fn a_controller_spec_is_an_input_and_adds_the_control_module() {
    let out = tempfile::tempdir().unwrap();
    let (robot, spec) = (urdf("sagittarius.toml"), urdf("sagittarius.control.toml"));
    let (result, lines) = compile(Config::new(&robot).controller(&spec).out_dir(out.path()));
    let generated = result.unwrap();
    assert_eq!(
        lines,
        [format!("cargo:rerun-if-changed={}", robot.display()), format!("cargo:rerun-if-changed={}", spec.display())]
    );
    assert_eq!(generated.inputs, [robot, spec]);
    let names: Vec<_> = generated.output.files.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["sagittarius.rs", "sagittarius_control.rs"]);
    let control = std::fs::read_to_string(out.path().join("sagittarius_control.rs")).unwrap();
    assert!(control.contains("pub mod sagittarius_control") && control.contains("pub mod hofa"));
}

#[test]
fn a_bad_controller_spec_names_the_spec_and_the_key_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let text = std::fs::read_to_string(urdf("sagittarius.control.toml")).unwrap();
    let spec = dir.path().join("unstable.control.toml");
    // One eigenvalue of F in the right half plane.
    std::fs::write(&spec, text.replacen("eigenvalues = [-5.0,", "eigenvalues = [5.0,", 1)).unwrap();
    let (result, lines) = compile(Config::new(urdf("sagittarius.toml")).controller(&spec).out_dir(&out));
    let text = result.unwrap_err().to_string();
    assert!(
        text.contains(&spec.display().to_string()) && text.contains("eigenvalues") && text.contains("fix:"),
        "{text}"
    );
    assert_eq!(lines.len(), 2, "both inputs are tracked even when the spec is bad: {lines:?}");
    assert!(!out.exists(), "nothing is written when the design fails");
}

#[test]
fn the_default_controller_needs_no_spec_file() {
    let out = tempfile::tempdir().unwrap();
    let robot = urdf("planar2.urdf");
    let (result, lines) = compile(Config::new(&robot).default_controller().out_dir(out.path()));
    let generated = result.unwrap();
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert_eq!(generated.inputs, [robot]);
    assert!(out.path().join("planar2_control.rs").is_file());
}
