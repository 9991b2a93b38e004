//! Function groups (`Config::functions`, `armgen generate --functions`): a unit holds exactly
//! what was asked for, each function as the `all` unit has it, with the identity of the robot
//! (DOF, joint names, gravity) and a header line naming the groups; the C compiles under the
//! strict flags whatever the selection.

use armgen::functions::{Group, Selection};
use armgen::{Config, Lang, Output};

fn panda() -> String {
    format!("{}/../urdf/panda.urdf", env!("CARGO_MANIFEST_DIR"))
}

fn gen(functions: Option<&[&str]>) -> Output {
    let mut config = Config::new(panda());
    config.langs(&[Lang::C, Lang::Rust]);
    if let Some(f) = functions {
        config.functions(f);
    }
    config.generate().unwrap_or_else(|e| panic!("{functions:?}: {e}"))
}

fn names(o: &Output) -> Vec<String> {
    o.unit.functions.iter().map(|f| f.name.clone()).collect()
}

fn file<'a>(o: &'a Output, suffix: &str) -> &'a str {
    &o.files.iter().find(|f| f.name.ends_with(suffix)).unwrap_or_else(|| panic!("no {suffix} file")).contents
}

/// Compiles the C of `o` under the strict flags (syntax and types only).
fn strict_c(o: &Output, tag: &str) {
    let dir = std::env::temp_dir().join(format!("armgen-groups-{tag}-{}", std::process::id()));
    o.write(&dir).unwrap_or_else(|e| panic!("{e}"));
    let flags = std::fs::read_to_string(format!("{}/../cli/strict-c-flags.txt", env!("CARGO_MANIFEST_DIR")))
        .expect("cli/strict-c-flags.txt");
    let out = std::process::Command::new("gcc")
        .args(flags.split_whitespace())
        .args(["-fsyntax-only", "-I"])
        .arg(&dir)
        .arg(dir.join("panda.c"))
        .output()
        .expect("gcc (install it: see .ci/run)");
    let _ = std::fs::remove_dir_all(&dir);
    assert!(out.status.success(), "{tag}: gcc:\n{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn the_default_unit_is_the_dynamics_group_and_each_group_is_what_all_has() {
    let all = gen(Some(&["all"]));
    let default = gen(None);
    let dynamics = Group::Dynamics.functions();
    let mut want: Vec<&str> = vec![
        "mass_matrix",
        "coriolis_matrix",
        "gravity",
        "inverse_dynamics",
        "nonlinear_effects",
        "forward_dynamics",
        "friction",
    ];
    assert_eq!(names(&default), want, "the default unit, in print order");
    want.sort();
    let mut d: Vec<&str> = dynamics.to_vec();
    d.sort();
    assert_eq!(d, want);
    // Every function of a single-group unit is the one of the `all` unit, operation for
    // operation (the derivatives are traced without the frames when alone, so only their names
    // are compared).
    for group in [Group::Dynamics, Group::Fused, Group::Regressor, Group::Task] {
        let one = gen(Some(&[group.id()]));
        assert!(!one.unit.functions.is_empty(), "{group:?}");
        for f in &one.unit.functions {
            assert_eq!(armgen::functions::group_of(&f.name), Some(group), "{} in {group:?}", f.name);
            let g = all.unit.functions.iter().find(|g| g.name == f.name).expect("in `all`");
            assert_eq!(f.body, g.body, "{} differs from the `all` unit's", f.name);
        }
    }
    let derivatives = gen(Some(&["derivatives"]));
    assert_eq!(names(&derivatives), ["inverse_dynamics_derivatives", "forward_dynamics_derivatives"]);
    // `all` is every group, and only the union of the groups.
    let union: usize = [Group::Dynamics, Group::Fused, Group::Regressor, Group::Task, Group::Derivatives]
        .iter()
        .map(|g| gen(Some(&[g.id()])).unit.functions.len())
        .sum();
    assert_eq!(all.unit.functions.len(), union);
    // The regressor's tables go with it; the identity stays.
    assert!(default.params.is_none() && all.params.is_some());
    let (h_default, h_all) = (file(&default, ".h"), file(&all, ".h"));
    assert!(!h_default.contains("PANDA_NPARAMS") && h_all.contains("PANDA_NPARAMS"));
    assert!(!h_default.contains("PANDA_FRAMES") && h_all.contains("PANDA_FRAMES"));
    for h in [h_default, h_all] {
        assert!(
            h.contains("#define PANDA_DOF 7")
                && h.contains("panda_joint_names")
                && h.contains("gravity [0.0, 0.0, -9.81]")
        );
    }
    assert!(h_default.contains(" * Functions: dynamics (armgen generate --functions)."), "{h_default}");
    assert!(h_all.contains(" * Functions: dynamics, fused, regressor, task, derivatives"));
    assert!(file(&default, ".rs").contains("/// Functions: dynamics (armgen generate --functions)."));
    assert!(file(&all, ".c").len() > 4 * file(&default, ".c").len(), "the default unit is a fraction of `all`");
}

#[test]
fn single_functions_and_kinds_of_frame_function() {
    let o = gen(Some(&["gravity", "mass_matrix"]));
    assert_eq!(names(&o), ["mass_matrix", "gravity"]);
    assert!(file(&o, ".h").contains(" * Functions: dynamics (mass_matrix, gravity)"));
    // Not the runtime's Dynamics trait (it needs all five), but the two functions.
    let rs = file(&o, ".rs");
    assert!(!rs.contains("Dynamics<DOF> for") && rs.contains("pub fn gravity(") && rs.contains("pub fn mass_matrix("));
    syn::parse_file(rs).unwrap_or_else(|e| panic!("the Rust does not parse: {e}"));
    strict_c(&o, "two");

    let j = gen(Some(&["jacobian"]));
    assert!(!j.unit.frames.is_empty());
    assert_eq!(j.unit.functions.len(), j.unit.frames.len());
    assert!(j.unit.functions.iter().all(|f| f.name.ends_with("_jacobian")));
    strict_c(&j, "jacobian");
    strict_c(&gen(None), "default");
    strict_c(&gen(Some(&["regressor", "derivatives"])), "regressor-derivatives");

    // --frames implies the task group.
    let mut config = Config::new(panda());
    config.frames(&["panda_link7"]);
    let f = config.generate().unwrap();
    assert_eq!(f.unit.frames, ["panda_link7"]);
    assert!(names(&f).contains(&"panda_link7_pose".to_string()) && names(&f).contains(&"gravity".to_string()));
}

#[test]
fn unknown_names_and_bad_combinations_are_errors_that_list_the_valid_ones() {
    let cfg = || {
        let mut config = Config::new(panda());
        config.langs(&[Lang::C, Lang::Rust]);
        config
    };
    let mut config = cfg();
    config.functions(&["gravity", "jacobians"]);
    let e = config.generate().unwrap_err().to_string();
    assert!(e.contains("--functions") && e.contains("\"jacobians\"") && e.contains("jacobian,"), "{e}");
    assert!(e.contains("dynamics, fused, regressor, task, derivatives, all"), "{e}");
    let mut config = cfg();
    config.functions::<&str>(&[]);
    assert!(config.generate().unwrap_err().to_string().contains("no function is selected"));
    // Text that reaches the message is escaped (no control characters).
    let mut config = cfg();
    config.functions(&["x\u{1b}[2J"]);
    let e = config.generate().unwrap_err().to_string();
    assert!(!e.contains('\u{1b}'), "{e:?}");
    // The derivatives are not generated with run-time parameters: asked for, an error; in `all`,
    // left out with a warning.
    let mut config = cfg();
    config.functions(&["derivatives"]).runtime_params(true);
    assert!(config.generate().unwrap_err().to_string().contains("run-time parameters"));
    let mut config = cfg();
    config.functions(&["all"]).runtime_params(true);
    let out = config.generate().unwrap();
    assert!(!names(&out).iter().any(|n| n.ends_with("_derivatives")));
    assert!(out.warnings.iter().any(|w| w.contains("derivatives")));
    // Run-time parameters with the default group: θ in front, the parameter tables kept.
    let mut config = cfg();
    config.runtime_params(true);
    let out = config.generate().unwrap();
    assert!(out.unit.functions.iter().all(|f| f.inputs[0].name == "theta"));
    assert!(out.params.is_some() && file(&out, ".h").contains("PANDA_NBASE"));
    assert_eq!(Selection::default(), Selection::of_groups(&[Group::Dynamics]));
}
