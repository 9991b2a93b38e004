//! Real robot files taken as written (`--exact`: every `1.5708` kept, not snapped to π/2) pass
//! the whole check, the base regressor included. Those angles leave parameter combinations that
//! are dependent only to about 1e-9 (terms of 1e-6 rad), which the regrouping neglects: the base
//! regressor's row then allows what the regrouping accepted on its own states, and no more.

use armgen::check::{check, TOL_DIRECT};
use armgen::params::RANK_TOL;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

const BASE_ROW: &str = "base_regressor: Yb theta vs reference RNEA";

fn checked(file: &str, exact: bool) -> (armgen::check::Report, f64) {
    let mut config = armgen::Config::new(root().join(file));
    config.exact(exact).functions(&["all"]);
    let out = config.generate().unwrap_or_else(|e| panic!("{file}: {e}"));
    let (report, _) = check(&out, 60).unwrap_or_else(|e| panic!("{file}: {e}"));
    (report, out.params.as_ref().expect("the regressor group").regroup_error)
}

#[test]
fn rounded_right_angles_as_written_pass_every_row() {
    for file in ["bench/urdf/xarm7.urdf", "bench/urdf/so100.urdf"] {
        let (report, regroup) = checked(file, true);
        for row in &report.rows {
            assert!(row.passed(), "{file} --exact: {} = {:e} > {:e}", row.name, row.max_rel, row.tol);
        }
        let base = report.rows.iter().find(|r| r.name == BASE_ROW).expect("base regressor row");
        // The near-dependences are really there, and really small.
        assert!(regroup > 1e-13 && regroup < RANK_TOL, "{file}: regrouping error {regroup:e}");
        assert!(base.tol > TOL_DIRECT && base.tol <= 100.0 * RANK_TOL, "{file}: tolerance {:e}", base.tol);
        // What the check measured on its own states is of the size the regrouping accepted.
        assert!(base.max_rel > 1e-13 && base.max_rel < 20.0 * regroup, "{file}: {:e} vs {regroup:e}", base.max_rel);
        assert!(report.notes.iter().any(|n| n.starts_with("base parameters:")), "{file}: {:?}", report.notes);

        // Snapped (the default), every dependence is exact and the tolerance is the usual one.
        let (report, regroup) = checked(file, false);
        let base = report.rows.iter().find(|r| r.name == BASE_ROW).expect("base regressor row");
        assert!(regroup < 1e-13, "{file}: regrouping error {regroup:e}");
        assert_eq!(base.tol, TOL_DIRECT, "{file}");
        assert!(base.passed(), "{file}: {:e}", base.max_rel);
    }
}
