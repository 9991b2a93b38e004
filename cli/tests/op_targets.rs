//! The operation-count targets of the performance issue, as regression tests: counts are
//! deterministic (no timing), so a change that makes the emitted code bigger fails here.
//!
//! * inverse dynamics ≤ Featherstone's RNEA count (Table 10.1) for every robot — bundled ones and
//!   random chains and trees with generic (non-aligned) joint axes and full random inertias —
//!   and ≤ 40% of it for the DH arm (sagittarius);
//! * mass matrix ≤ the CRBA count for every robot;
//! * the HOFA + observer step ≤ 3× the inverse dynamics;
//! * a URDF whose π/2 is rounded (`1.5708`) costs what the exact file costs.
//!
//! "Operations" are all emitted operations, sin/cos and negations included, against
//! Featherstone's multiplications + additions.

use armgen::derive::functions::dynamics_functions;
use armgen::ir::schedule::Function;
use armgen::model::Model;
use armgen_cli::random::{random_robot, RandomRobot};
use armgen_cli::stats::Featherstone;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

fn ops(fs: &[Function], name: &str) -> i64 {
    fs.iter().find(|f| f.name == name).unwrap_or_else(|| panic!("{name} missing")).op_count().total() as i64
}

/// (ID ops, M ops, RNEA count, CRBA count).
fn counts(model: &Model) -> (i64, i64, i64, i64) {
    let fs = dynamics_functions(model);
    let f = Featherstone::new(model.dof());
    (ops(&fs, "inverse_dynamics"), ops(&fs, "mass_matrix"), f.rnea.total, f.crba.total)
}

fn assert_within(what: &str, model: &Model) -> (i64, i64) {
    let (id, m, rnea, crba) = counts(model);
    assert!(id <= rnea, "{what}: inverse dynamics {id} ops > RNEA {rnea} (n = {})", model.dof());
    assert!(m <= crba, "{what}: mass matrix {m} ops > CRBA {crba} (n = {})", model.dof());
    (id, rnea)
}

#[test]
fn bundled_robots_beat_the_generic_algorithms() {
    for file in [
        "urdf/sagittarius.toml",
        "urdf/sagittarius.urdf",
        "urdf/panda.urdf",
        "urdf/ur5.urdf",
        "urdf/quadruped_a1.urdf",
        "urdf/features.urdf",
        "urdf/planar2.urdf",
    ] {
        let desc = armgen::front::load(&root().join(file)).unwrap();
        let model = Model::from_description(&desc).unwrap();
        let (id, rnea) = assert_within(file, &model);
        if file.starts_with("urdf/sagittarius") {
            assert!(id as f64 <= 0.4 * rnea as f64, "{file}: inverse dynamics {id} ops > 40% of RNEA {rnea}");
        }
    }
}

#[test]
fn generic_random_chains_and_trees_beat_the_generic_algorithms() {
    for dof in [2, 3, 4, 6, 7, 9, 12, 20] {
        for seed in 0..4 {
            let chain = RandomRobot { dof, ..RandomRobot::default() };
            let model = Model::from_description(&random_robot(seed * 97 + dof as u64, chain)).unwrap();
            assert_within(&format!("chain dof {dof} seed {seed}"), &model);
            let tree = RandomRobot { dof, branching: 0.3, ..RandomRobot::default() };
            let model = Model::from_description(&random_robot(1000 + seed * 97 + dof as u64, tree)).unwrap();
            assert_within(&format!("tree dof {dof} seed {seed}"), &model);
        }
    }
}

#[test]
fn hofa_step_costs_at_most_three_inverse_dynamics() {
    let mut gen = armgen::Config::new(root().join("urdf/sagittarius.toml"));
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    gen.controller(root().join("urdf/sagittarius.control.toml"));
    let out = gen.generate().unwrap();
    let id = ops(&out.unit.functions, "inverse_dynamics");
    let control = out.control.expect("the controller was generated");
    let law = control
        .laws
        .iter()
        .find(|l| l.kind == armgen::control::Kind::of("hofa").unwrap())
        .expect("the HOFA law was generated");
    let hofa = law.kernel.op_count().total() as i64;
    assert!(hofa <= 3 * id, "HOFA + observer step {hofa} ops > 3 × inverse dynamics {id}");
}

#[test]
fn rounded_right_angles_cost_what_exact_ones_cost() {
    let exact_text = std::fs::read_to_string(root().join("urdf/panda.urdf")).unwrap();
    assert!(exact_text.contains("1.5707963267948966"), "the fixture has exact right angles");
    let dir = tempfile::tempdir().unwrap();
    let mut totals = Vec::new();
    for (label, text) in [
        ("exact", exact_text.clone()),
        ("9 digits", exact_text.replace("1.5707963267948966", "1.570796327")),
        ("5 digits", exact_text.replace("1.5707963267948966", "1.5708")),
    ] {
        let path = dir.path().join(format!("panda_{}.urdf", totals.len()));
        std::fs::write(&path, text).unwrap();
        let model = Model::from_description(&armgen::front::load(&path).unwrap()).unwrap();
        let fs = dynamics_functions(&model);
        let t: Vec<i64> = fs.iter().map(|f| f.op_count().total() as i64).collect();
        totals.push((label, t));
    }
    for (label, t) in &totals[1..] {
        assert_eq!(t, &totals[0].1, "{label} π/2 changes the operation counts");
    }
}
