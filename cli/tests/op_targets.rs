//! The operation-count targets of the performance issue, as regression tests: counts are
//! deterministic (no timing), so a change that makes the emitted code bigger fails here.
//!
//! * inverse dynamics ≤ Featherstone's RNEA count (Table 10.1) for every robot — bundled ones and
//!   random chains and trees with generic (non-aligned) joint axes and full random inertias —
//!   and ≤ 40% of it for the DH arm (sagittarius);
//! * mass matrix ≤ the CRBA count for every robot;
//! * the HOFA + observer step ≤ 3× the inverse dynamics;
//! * a URDF whose π/2 is rounded (`1.5708`) costs what the exact file costs;
//! * per robot, ceilings of every dynamics function's count (module `ceilings`).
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

mod ceilings {
    //! Operation-count ceilings of the dynamics functions, per robot: the counts `armgen stats`
    //! reports, rounded up a little, so that a change that makes the generated code larger fails
    //! here (lower the ceilings when a change makes it smaller). The bundled robots as bundled
    //! (angles near right angles snapped), and the arms of the peer benchmark (bench/peers.sh) as
    //! written (`--exact`) and snapped.

    use armgen::Config;

    const FUNCTIONS: [&str; 7] = [
        "inverse_dynamics",
        "mass_matrix",
        "coriolis_matrix",
        "gravity",
        "forward_dynamics",
        "nonlinear_effects",
        "mass_coriolis_gravity",
    ];

    /// Robot file (from the workspace root), `--exact`, and the ceiling of each of [`FUNCTIONS`].
    const CEILINGS: [(&str, bool, [usize; 7]); 11] = [
        ("urdf/ur5.urdf", false, [300, 175, 700, 25, 550, 270, 760]),
        ("urdf/panda.urdf", false, [645, 410, 1610, 115, 1250, 625, 1765]),
        ("urdf/planar2.urdf", false, [30, 6, 12, 13, 36, 20, 27]),
        ("urdf/sagittarius.toml", false, [310, 205, 780, 53, 610, 285, 870]),
        ("urdf/quadruped_a1.urdf", false, [745, 210, 735, 130, 975, 670, 915]),
        ("urdf/features.urdf", false, [725, 445, 1310, 192, 1170, 645, 1670]),
        ("bench/urdf/so100.urdf", true, [565, 300, 1230, 112, 965, 525, 1395]),
        ("bench/urdf/xarm7.urdf", true, [840, 780, 2690, 175, 1815, 815, 2930]),
        ("bench/urdf/panda9.urdf", true, [730, 565, 2155, 192, 1630, 710, 2405]),
        // Snapped (panda9's right angles are written exactly: nothing to snap).
        ("bench/urdf/so100.urdf", false, [555, 298, 1230, 83, 955, 510, 1365]),
        ("bench/urdf/xarm7.urdf", false, [620, 382, 1560, 107, 1200, 598, 1700]),
    ];

    fn counts(file: &str, exact: bool) -> Vec<(String, usize)> {
        let path = format!("{}/../{file}", env!("CARGO_MANIFEST_DIR"));
        let out = Config::new(&path)
            .exact(exact)
            .functions(&["dynamics", "fused"])
            .generate()
            .unwrap_or_else(|e| panic!("{file}: {e}"));
        FUNCTIONS
            .iter()
            .map(|name| {
                let f =
                    out.unit.functions.iter().find(|f| f.name == *name).unwrap_or_else(|| panic!("{file}: no {name}"));
                (name.to_string(), f.op_count().total())
            })
            .collect()
    }

    #[test]
    fn operation_counts_stay_under_their_ceilings() {
        let mut report = Vec::new();
        let mut over = Vec::new();
        for (file, exact, ceilings) in CEILINGS {
            let got = counts(file, exact);
            for ((name, n), ceiling) in got.iter().zip(ceilings) {
                report.push(format!("{file} (exact {exact}) {name}: {n} (ceiling {ceiling})"));
                if *n > ceiling {
                    over.push(format!("{file} (exact {exact}) {name}: {n} operations, ceiling {ceiling}"));
                }
            }
        }
        println!("{}", report.join("\n"));
        assert!(over.is_empty(), "operation counts above their ceilings:\n{}", over.join("\n"));
    }

    /// The nonlinear effects (Newton–Euler with q̈ = 0 traced directly) cost less than the inverse
    /// dynamics on every robot.
    #[test]
    fn nonlinear_effects_cost_less_than_inverse_dynamics() {
        for (file, exact, _) in CEILINGS {
            let got = counts(file, exact);
            let of = |name: &str| got.iter().find(|(n, _)| n == name).map(|(_, c)| *c).unwrap();
            let (nle, id) = (of("nonlinear_effects"), of("inverse_dynamics"));
            assert!(nle < id, "{file}: nonlinear_effects {nle} operations, inverse_dynamics {id}");
        }
    }
}
