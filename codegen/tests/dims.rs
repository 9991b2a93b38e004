//! Array sizes in the generated signatures come from what each dimension counts, never from its
//! value: on a unit whose number of base parameters is 6 a Jacobian keeps its literal 6 rows,
//! and on a 4-DOF unit a pose stays 4 x 4 (not DOF x DOF).

use armgen::{Config, Lang, Output};

/// A serial chain of `n` revolute joints about horizontal axes (gravity acts on every joint),
/// with generic inertias, as a URDF written to a temporary file.
fn chain(name: &str, n: usize) -> std::path::PathBuf {
    let mut s = format!("<?xml version=\"1.0\"?>\n<robot name=\"{name}\">\n<link name=\"l0\"/>\n");
    for i in 1..=n {
        let axis = if i % 2 == 1 { "0 1 0" } else { "1 0 0" };
        let m = 1.0 + 0.25 * i as f64;
        s += &format!(
            "<link name=\"l{i}\"><inertial><origin xyz=\"0.05 0.02 0.3\" rpy=\"0 0 0\"/><mass value=\"{m}\"/>\
             <inertia ixx=\"0.03\" ixy=\"0.001\" ixz=\"0.002\" iyy=\"0.04\" iyz=\"0.003\" izz=\"0.02\"/></inertial></link>\n\
             <joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{}\"/><child link=\"l{i}\"/>\
             <origin xyz=\"0 0 0.4\" rpy=\"0 0 0\"/><axis xyz=\"{axis}\"/>\
             <limit lower=\"-2\" upper=\"2\" effort=\"50\" velocity=\"3\"/></joint>\n",
            i - 1
        );
    }
    s += "</robot>\n";
    let dir = std::env::temp_dir().join(format!("armgen-dims-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join(format!("{name}.urdf"));
    std::fs::write(&path, s).expect("write the URDF");
    path
}

/// Every group (the derivatives are left out with run-time parameters), θ as an input.
fn gen(name: &str, n: usize) -> Output {
    let urdf = chain(name, n);
    let mut config = Config::new(&urdf);
    config.langs(&[Lang::C, Lang::Rust]).functions(&["all"]).runtime_params(true);
    let o = config.generate().unwrap_or_else(|e| panic!("{name}: {e}"));
    let _ = std::fs::remove_file(&urdf);
    o
}

fn file<'a>(o: &'a Output, suffix: &str) -> &'a str {
    &o.files.iter().find(|f| f.name.ends_with(suffix)).unwrap_or_else(|| panic!("no {suffix} file")).contents
}

fn size(o: &Output, name: &str) -> usize {
    o.unit.sizes.iter().find(|z| z.name == name).unwrap_or_else(|| panic!("no size {name}")).value
}

/// Asserts `text` holds `want`, showing the lines that declare the same array otherwise.
fn has(text: &str, want: &str, array: &str) {
    let seen: Vec<&str> = text.lines().filter(|l| l.contains(array)).take(3).collect();
    assert!(text.contains(want), "want `{want}`; the declarations of {array}: {seen:#?}");
}

/// The declarations every unit of [`gen`] makes, in C (`<NAME>_…` macros) and Rust.
fn common(o: &Output, name: &str) {
    let up = name.to_ascii_uppercase();
    let h = file(o, &format!("{name}.h"));
    has(h, &format!("double jac[6 * {up}_DOF]"), "jac[");
    has(h, "double acc[6]", "acc[");
    has(h, "double pose[16]", "pose[");
    has(h, &format!("const double theta[{up}_NBASE]"), "theta[");
    has(h, &format!("double y[{up}_DOF * {up}_NPARAMS]"), " y[");
    has(h, &format!("double yb[{up}_DOF * {up}_NBASE]"), "yb[");
    has(h, &format!("double m[{up}_DOF * {up}_DOF]"), " m[");
    let rs = file(o, ".rs");
    has(rs, "jac: &mut [[f64; DOF]; 6]", "jac:");
    has(rs, "acc: &mut [f64; 6]", "acc:");
    has(rs, "pose: &mut [[f64; 4]; 4]", "pose:");
    has(rs, "theta: &[f64; NBASE]", "theta:");
    has(rs, "y: &mut [[f64; NPARAMS]; DOF]", "y:");
    has(rs, "yb: &mut [[f64; NBASE]; DOF]", "yb:");
    has(rs, "m: &mut [[f64; DOF]; DOF]", "m:");
}

#[test]
fn a_base_parameter_count_of_6_does_not_size_the_jacobian_or_the_twist() {
    let o = gen("pendulum", 1);
    // The coincidence this test is about: NBASE equals the 6 rows of a twist.
    assert_eq!(size(&o, "NBASE"), 6, "the fixture no longer has 6 base parameters");
    common(&o, "pendulum");
}

#[test]
fn a_4_dof_unit_declares_its_poses_4_by_4_not_dof_by_dof() {
    let o = gen("chain4", 4);
    assert_eq!(o.unit.joints.len(), 4);
    common(&o, "chain4");
}
