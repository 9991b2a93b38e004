//! Every design check rejects a bad spec with a message naming the file, the key, the value and a fix.

use super::*;

pub(crate) fn seed_spec() -> String {
    std::fs::read_to_string(spec_path("sagittarius")).unwrap()
}

/// Replaces the line starting with `key` (or appends `line` to `section` when absent).
pub(crate) fn with_line(text: &str, key: &str, line: &str) -> String {
    let mut found = false;
    let mut out: Vec<String> = text
        .lines()
        .map(|l| {
            if !found && l.trim_start().starts_with(key) {
                found = true;
                line.to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    if !found {
        out.insert(0, line.to_string());
    }
    out.join("\n")
}

/// Loads `robot_file` (workspace-relative or absolute) with the spec `text`; the error message.
pub(crate) fn spec_error_for(robot_file: &std::path::Path, text: &str) -> String {
    let dir = tempdir();
    let p = dir.join("bad.control.toml");
    std::fs::write(&p, text).unwrap();
    let mut gen = armgen::Config::new(robot_file);
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    match gen.controller(&p).controller_design() {
        Ok(_) => panic!("the spec was accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

pub(crate) fn spec_error(text: &str) -> String {
    spec_error_for(&root().join("urdf/sagittarius.toml"), text)
}

pub(crate) fn expect(msg: &str, parts: &[&str]) {
    println!("{msg}\n");
    for p in parts {
        assert!(msg.contains(p), "message lacks `{p}`:\n{msg}");
    }
    assert!(msg.contains("fix:"), "message has no fix:\n{msg}");
}

#[test]
fn check_eigenvalues_in_the_open_left_half_plane() {
    let t = with_line(
        &seed_spec(),
        "eigenvalues",
        "eigenvalues = [-5.0, -5.0, 0.5, -5.0, -5.0, -5.0, -30.0, -30.0, -30.0, -15.0, -35.0, -35.0]",
    );
    expect(&spec_error(&t), &["bad.control.toml", "key `hofa.eigenvalues`", "eigenvalue 0.5", "left half plane"]);
    let t = with_line(
        &seed_spec(),
        "eigenvalues",
        "eigenvalues = [-5.0, -5.0, 0.0, -5.0, -5.0, -5.0, -30.0, -30.0, -30.0, -15.0, -35.0, -35.0]",
    );
    expect(&spec_error(&t), &["key `hofa.eigenvalues`", "eigenvalue 0 "]);
    // A full F with a complex pair in the right half plane.
    let f = "F = [[0.5, 2.0], [-2.0, 0.5]]\n";
    let p2 = root().join("urdf/planar2.urdf");
    let text = format!(
        "dt = 0.001\ntorque_limits = false\n[hofa]\n{}",
        f.replace(
            "[[0.5, 2.0], [-2.0, 0.5]]",
            "[[0.5, 2.0, 0.0, 0.0], [-2.0, 0.5, 0.0, 0.0], [0.0, 0.0, -3.0, 0.0], [0.0, 0.0, 0.0, -4.0]]"
        )
    );
    expect(&spec_error_for(&p2, &text), &["key `hofa.F`", "0.5-2i", "left half plane"]);
}

#[test]
fn check_v_nonsingular_and_conditioned() {
    // Joint 0 with a repeated pair: [Z; Z F] is singular for a block-diagonal Z.
    let t = with_line(
        &seed_spec(),
        "eigenvalues",
        "eigenvalues = [-30.0, -5.0, -5.0, -5.0, -5.0, -5.0, -30.0, -30.0, -30.0, -15.0, -35.0, -35.0]",
    );
    expect(&spec_error(&t), &["key `hofa.Z`", "singular", "joint 0: F[0] = F[6] = -30"]);
    // The seed's V has condition number 33: a limit of 10 refuses it.
    let t = with_line(&seed_spec(), "[hofa]", "[hofa]\nmax_condition = 10.0");
    expect(&spec_error(&t), &["key `hofa.Z`", "ill-conditioned", "3.303e1", "limit 1.0e1"]);
}

#[test]
fn check_abar_reproduces_the_eigenvalues() {
    // Nearly repeated eigenvalues of one joint and the condition limit lifted: V is so close to
    // singular that Ā = Z F² V⁻¹ loses the eigenvalues; the check catches it.
    let t = with_line(
        &seed_spec(),
        "eigenvalues",
        "eigenvalues = [-5.0, -5.0, -5.0, -5.0, -5.0, -5.0, -5.000000000001, -30.0, -30.0, -15.0, -35.0, -35.0]",
    );
    let t = with_line(&t, "[hofa]", "[hofa]\nmax_condition = 1e18");
    expect(&spec_error(&t), &["key `hofa.eigenvalues`", "does not reproduce the eigenvalues of F", "tolerance 1e-9"]);
}

#[test]
fn check_sampled_loop_stable() {
    let t = with_line(
        &seed_spec(),
        "eigenvalues",
        "eigenvalues = [-5.0, -5.0, -5.0, -5.0, -5.0, -5.0, -3000.0, -30.0, -30.0, -15.0, -35.0, -35.0]",
    );
    expect(&spec_error(&t), &["key `dt`", "unstable", "|λ| dt = 3.000"]);
}

#[test]
fn check_input_matrix_nonsingular() {
    let t = with_line(
        &seed_spec(),
        "torque_limits",
        "torque_limits = false\ninput_matrix = [1.0, 1.0, 0.0, 1.0, 1.0, 1.0]",
    );
    expect(&spec_error(&t), &["key `input_matrix`", "singular", "constraint 2"]);
    // With B the efforts of the robot file do not apply to u.
    let t = with_line(&seed_spec(), "torque_limits", "input_matrix = [2.0, 2.0, 2.0, 2.0, 2.0, 2.0]");
    expect(&spec_error(&t), &["key `torque_limits`", "actuator command"]);
}

#[test]
fn check_mp_symmetric_positive_definite() {
    // The matrix printed in the paper's section 4.2 (a stray 20 below the diagonal).
    let paper =
        "mp = [[25.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 20.0, 0.0, 0.0, 0.0, 0.0], [0.0, 20.0, 15.0, 0.0, 0.0, 0.0], \
                 [0.0, 0.0, 0.0, 5.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 0.1]]";
    expect(&spec_error(&with_line(&seed_spec(), "mp =", paper)), &["key `observer.mp`", "not symmetric", "2.000e1"]);
    let t = with_line(&seed_spec(), "mp =", "mp = [25.0, 20.0, -15.0, 5.0, 1.0, 0.1]");
    expect(&spec_error(&t), &["key `observer.mp`", "not positive definite", "-1.5"]);
    let t = with_line(&seed_spec(), "c =", "c = 0.0");
    expect(&spec_error(&t), &["key `observer.c`", "c = 0", "not positive"]);
}

#[test]
fn check_observer_stability_condition() {
    let t = with_line(&seed_spec(), "mp =", "mp = [1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3]");
    expect(&spec_error(&t), &["key `observer.mp`", "2 c m_p − Ṁ(q, q̇) ≻ 0 fails", "q̇ = [", "raise c or m_p"]);
    // The same gains pass when the arm is known to move slowly.
    let t = with_line(&t, "[observer]", "[observer]\nmax_velocity = 1e-4");
    let dir = tempdir();
    let p = dir.join("slow.control.toml");
    std::fs::write(&p, t).unwrap();
    armgen::Config::new(root().join("urdf/sagittarius.toml")).controller(&p).controller_design().unwrap();
}

/// Constraint 3, |M| ≠ 0: a robot with a joint that moves no inertia about its axis (here
/// planar2's second link made a point mass on joint 2's axis) is refused with a message naming
/// the joint. The front end's own check finds it first when it loads the robot; the controller
/// design checks M(q) at its sampled states again (for descriptions built in code).
#[test]
fn check_mass_matrix_nonsingular() {
    let urdf = std::fs::read_to_string(root().join("urdf/planar2.urdf")).unwrap();
    let old = r#"<origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.102"/>"#;
    let new = r#"<origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>"#;
    assert!(urdf.contains(old), "planar2.urdf changed; update this test");
    let dir = tempdir();
    let robot = dir.join("point_mass.urdf");
    std::fs::write(&robot, urdf.replace(old, new)).unwrap();
    let spec = dir.join("ok.control.toml");
    std::fs::write(&spec, "dt = 0.001\ntorque_limits = false\n").unwrap();
    let msg = armgen::Config::new(&robot)
        .controller(&spec)
        .controller_design()
        .expect_err("a singular M must be refused")
        .to_string();
    expect(&msg, &["point_mass.urdf", "joint2", "singular"]);
}

#[test]
fn check_dimensions_against_the_dof() {
    let t = with_line(
        &seed_spec(),
        "eigenvalues",
        "eigenvalues = [-5.0, -5.0, -5.0, -5.0, -5.0, -30.0, -30.0, -30.0, -15.0, -35.0]",
    );
    expect(&spec_error(&t), &["key `hofa.eigenvalues`", "has 10 entries", "2 × DOF = 12"]);
    let s = seed_spec();
    let a = s.find("\nZ = [").unwrap() + 1;
    let b = s[a..].find("\n]\n").unwrap() + a + 3;
    let t = format!("{}Z = [[2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]]{}", &s[..a], &s[b..]);
    expect(&spec_error(&t), &["key `hofa.Z`", "has 1 rows, 6 are needed"]);
    let t = with_line(&seed_spec(), "mp =", "mp = [25.0, 20.0, 15.0]");
    expect(&spec_error(&t), &["key `observer.mp`", "has 3 entries", "DOF 6"]);
    let t = with_line(&seed_spec(), "torque_limits", "torque_limits = [1.0, 2.0]");
    expect(&spec_error(&t), &["key `torque_limits`", "has 2 entries"]);
    let t = with_line(&seed_spec(), "kp =", "kp = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]");
    expect(&spec_error(&t), &["key `pd.kp`", "has 7 entries"]);
}

#[test]
fn check_limits_gains_ramps_and_syntax() {
    // torque_limits = true needs every joint's <limit effort>.
    let toml = std::fs::read_to_string(root().join("urdf/sagittarius.toml")).unwrap();
    let no_effort: String = toml.lines().filter(|l| !l.starts_with("effort")).collect::<Vec<_>>().join("\n");
    let dir = tempdir();
    let robot = dir.join("no_effort.toml");
    std::fs::write(&robot, &no_effort).unwrap();
    let t = with_line(&seed_spec(), "torque_limits", "torque_limits = true");
    expect(&spec_error_for(&robot, &t), &["key `torque_limits`", "joint \"joint1\" has no <limit effort>"]);
    // The observer check needs a speed bound.
    let no_vel: String = toml.lines().filter(|l| !l.starts_with("velocity")).collect::<Vec<_>>().join("\n");
    let robot = dir.join("no_velocity.toml");
    std::fs::write(&robot, &no_vel).unwrap();
    expect(&spec_error_for(&robot, &seed_spec()), &["key `observer.max_velocity`", "no <limit velocity>"]);
    let t = with_line(&seed_spec(), "dt =", "dt = -0.001");
    expect(&spec_error(&t), &["key `dt`", "-0.001"]);
    let t = with_line(&seed_spec(), "kp_ramp", "kp_ramp = { a = 0.01, b = 0.99, rho = 1.5 }");
    expect(&spec_error(&t), &["key `pd.kp_ramp`", "rho = 1.5"]);
    let t = with_line(&seed_spec(), "c1 =", "c1 = [1200.0, 300.0, 3.0, 0.0, 15.0, 0.3]");
    expect(&spec_error(&t), &["key `backstepping.c1`", "entry 3", "is 0"]);
    let t = with_line(&seed_spec(), "[hofa]", "[hofa]\nF = [[-1.0]]");
    expect(&spec_error(&t), &["key `hofa.F`", "both hofa.eigenvalues and hofa.F"]);
    let t = with_line(&seed_spec(), "safe_torque", "safe_torque = \"hold\"");
    expect(&spec_error(&t), &["key `safe_torque`", "\"hold\""]);
    let t = format!(
        "{}\n[computed_torque]\nkp = [-1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\nkd = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n",
        seed_spec()
    );
    expect(&spec_error(&t), &["key `computed_torque.kp`", "not in the open left half plane"]);
    // Unknown keys are errors (serde, with the position).
    let t = with_line(&seed_spec(), "[observer]", "[observer]\nbandwith = 3.0");
    let msg = spec_error(&t);
    println!("{msg}");
    assert!(msg.contains("bad.control.toml") && msg.contains("unknown field `bandwith`"), "{msg}");
    // c and the bandwidth it would be chosen from are exclusive.
    let t = with_line(&seed_spec(), "[observer]", "[observer]\nbandwidth = 3.0");
    expect(&spec_error(&t), &["key `observer.bandwidth`", "both observer.c and observer.bandwidth"]);
}

/// A robot without a spec gets a documented default that passes every check, and says so.
#[test]
fn default_controller_for_every_robot() {
    for e in bundled() {
        let mut gen = armgen::Config::from_description(description(&e));
        gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
        gen.default_controller();
        let d = gen.controller_design().unwrap().unwrap();
        assert!(d.notes[0].contains("no controller spec: using the default"), "{:?}", d.notes);
        assert_eq!(d.dt, 1e-3);
        assert!(armgen_tests::hofa(&d).feedback.eigenvalues.iter().all(|l| l.re == -10.0 || l.re == -20.0));
        assert!(armgen_tests::hofa(&d).observer.lyapunov_margin > 0.0);
        let out = gen.generate().unwrap();
        assert!(out.files.iter().any(|f| f.name.ends_with("_control.rs")), "{}", e.name);
        println!(
            "{:18} default: {}",
            e.name,
            d.notes.iter().filter(|n| n.contains("observer: default")).cloned().collect::<Vec<_>>().join("")
        );
    }
}

/// Huge but finite numbers never panic and never print NaN: every finite spec number beyond
/// `SPEC_MAX` is refused with the file, the key and the entry; so is a dt beyond a second.
#[test]
fn check_huge_finite_numbers() {
    let seed = seed_spec();
    let cases: [(&str, &str, &[&str]); 6] = [
        ("kp =", "kp = [1e308, 1600.0, 400.0, 100.0, 40.0, 20.0]", &["key `pd.kp`", "entry 0 is 1e308", "1e9"]),
        ("c0 =", "c0 = [1e10, 4000.0, 1000.0, 200.0, 10.0, 10.0]", &["key `backstepping.c0`", "entry 0 is 1e10"]),
        (
            "eigenvalues",
            "eigenvalues = [-1e300, -5.0, -5.0, -5.0, -5.0, -5.0, -30.0, -30.0, -30.0, -15.0, -35.0, -35.0]",
            &["key `hofa.eigenvalues`", "entry 0 is -1e300"],
        ),
        ("mp =", "mp = [25.0, 20.0, 15.0, 5.0, 1.0, 1e200]", &["key `observer.mp`", "entry 5 is 1e200"]),
        ("kp_ramp", "kp_ramp = { a = 1e300, b = 0.99, rho = 0.2 }", &["key `pd.kp_ramp`", "a is 1e300"]),
        ("dt =", "dt = 1e300", &["key `dt`", "1e300", "(0, 1] s"]),
    ];
    for (key, line, parts) in cases {
        let msg = spec_error(&with_line(&seed, key, line));
        expect(&msg, parts);
        assert!(msg.contains("bad.control.toml") && !msg.contains("NaN"), "{msg}");
    }
}
