//! Names from the robot file reach generated string literals unchanged: a joint name with
//! non-ASCII letters, quotes, a backslash and a trigraph (`??/`) compiles as C99 under strict
//! warnings and reads back byte for byte. (Before the fix the C back end used Rust's
//! `escape_default`, whose `\u{e4}` is not C.)

use std::process::Command;

#[test]
fn hostile_joint_name_round_trips_through_c() {
    let name = "gelenk_ä\\x??/\"q 日本";
    let dir = tempfile::tempdir().expect("temp dir");
    let fixture = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../codegen/tests/fixtures/bad/negative_mass.urdf"
    ))
    .expect("fixture")
    .replace("-0.5", "0.5")
    .replace("name=\"j2\"", "name=\"gelenk_ä\\x??/&quot;q 日本\"");
    let robot = dir.path().join("two.urdf");
    std::fs::write(&robot, fixture).expect("write");
    let out = dir.path().join("out");
    let gen = Command::new(env!("CARGO_BIN_EXE_armgen"))
        .args([
            "generate".as_ref(),
            robot.as_os_str(),
            "--lang".as_ref(),
            "c".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ])
        .output()
        .expect("run armgen");
    assert!(gen.status.success(), "{}", String::from_utf8_lossy(&gen.stderr));
    let main = dir.path().join("main.c");
    std::fs::write(
        &main,
        "#include <stdio.h>\n#include \"two.h\"\nint main(void) { fputs(two_joint_names[1], stdout); return 0; }\n",
    )
    .expect("write");
    let exe = dir.path().join("names");
    let flags = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror"];
    let cc = Command::new("cc")
        .args(flags)
        .arg("-I")
        .arg(&out)
        .arg(&main)
        .arg(out.join("two.c"))
        .arg("-lm")
        .arg("-o")
        .arg(&exe)
        .output()
        .expect("run cc");
    assert!(cc.status.success(), "{}", String::from_utf8_lossy(&cc.stderr));
    let run = Command::new(&exe).output().expect("run");
    assert_eq!(String::from_utf8(run.stdout).expect("utf-8"), name);
}

/// A robot called "features" must not shadow glibc's <features.h> (which <stdint.h> includes) when
/// the output folder is on the include path; and the files are readable by others (0644), not the
/// temporary files' private 0600.
#[test]
fn robot_named_like_a_system_header_compiles() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let robot = concat!(env!("CARGO_MANIFEST_DIR"), "/../urdf/planar2.urdf");
    let gen = Command::new(env!("CARGO_BIN_EXE_armgen"))
        .args(["generate", robot, "--name", "features", "--lang", "c", "--out"])
        .arg(&out)
        .output()
        .expect("run armgen");
    assert!(gen.status.success(), "{}", String::from_utf8_lossy(&gen.stderr));
    let c = out.join("features_robot.c");
    assert!(c.exists(), "the prefix gets a suffix: {:?}", std::fs::read_dir(&out).unwrap().collect::<Vec<_>>());
    assert!(!out.join("features.h").exists());
    let cc = Command::new("cc")
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-c", "-I"])
        .arg(&out)
        .arg(&c)
        .arg("-o")
        .arg(dir.path().join("f.o"))
        .output()
        .expect("run cc");
    assert!(cc.status.success(), "{}", String::from_utf8_lossy(&cc.stderr));
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&c).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o644, "generated file mode {mode:o}");
    }
}
