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
            let f = out.unit.functions.iter().find(|f| f.name == *name).unwrap_or_else(|| panic!("{file}: no {name}"));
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
