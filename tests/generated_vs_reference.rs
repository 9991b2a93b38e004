//! Generated Rust and generated C (compiled by build.rs, called over FFI) against the independent
//! numeric reference, on 1000 random states per bundled robot, to 1e-10 relative to each
//! quantity's scale.

use armgen_tests::*;
use nalgebra::{DMatrix, DVector};

const STATES: usize = 1000;
const TOL: f64 = 1e-10;

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

fn check_robot(e: &Entry) {
    let reference = reference(e);
    let (rust, c) = implementations(&e.name);
    for imp in [&rust, &c] {
        assert_eq!(imp.joint_names, reference.joint_names(), "{}: joint order", e.name);
    }
    let mut states = States::new(e, 42);
    let mut worst = [[0.0f64; 6]; 2];
    for _ in 0..STATES {
        let (q, qd, qdd) = states.sample();
        let (vq, vqd, vqdd) =
            (DVector::from_vec(q.clone()), DVector::from_vec(qd.clone()), DVector::from_vec(qdd.clone()));
        let want_m = row_major(&reference.mass_matrix(&vq));
        let want_c = row_major(&reference.coriolis_matrix(&vq, &vqd));
        let want_g = reference.gravity_torque(&vq).as_slice().to_vec();
        let want_tau = reference.inverse_dynamics(&vq, &vqd, &vqdd);
        let want_fd = reference.forward_dynamics(&vq, &vqd, &want_tau).as_slice().to_vec();
        for (k, imp) in [&rust, &c].into_iter().enumerate() {
            let (fm, fc, fg) = (imp.mass_coriolis_gravity)(&q, &qd);
            let fused =
                rel_err(&fm, &want_m, 1e-12).max(rel_err(&fc, &want_c, 1e-12)).max(rel_err(&fg, &want_g, 1e-12));
            let errs = [
                rel_err(&(imp.mass_matrix)(&q), &want_m, 1e-12),
                rel_err(&(imp.coriolis_matrix)(&q, &qd), &want_c, 1e-12),
                rel_err(&(imp.gravity)(&q), &want_g, 1e-12),
                rel_err(&(imp.inverse_dynamics)(&q, &qd, &qdd), want_tau.as_slice(), 1e-12),
                rel_err(&(imp.forward_dynamics)(&q, &qd, want_tau.as_slice()), &want_fd, 1e-12),
                fused,
            ];
            for (w, e) in worst[k].iter_mut().zip(errs) {
                *w = w.max(e);
            }
        }
    }
    let names =
        ["mass_matrix", "coriolis_matrix", "gravity", "inverse_dynamics", "forward_dynamics", "mass_coriolis_gravity"];
    for (k, lang) in ["Rust", "C"].iter().enumerate() {
        for (f, w) in names.iter().zip(worst[k]) {
            println!("{:18} {lang:4} {f:18} max rel err {w:.2e}", e.name);
            assert!(w < TOL, "{}: generated {lang} {f} differs from the reference by {w:.3e} (relative)", e.name);
        }
    }
}

#[test]
fn every_bundled_robot_matches_the_reference() {
    let robots = bundled();
    assert!(robots.len() >= 6);
    for e in &robots {
        check_robot(e);
    }
}

#[test]
fn c_and_rust_agree_bitwise_closely() {
    // Both back ends print the same schedule; with the same operation order they should agree to
    // the last bits (differences only from libm's sin/cos implementations).
    for e in &bundled() {
        let (rust, c) = implementations(&e.name);
        let mut states = States::new(e, 7);
        for _ in 0..200 {
            let (q, qd, qdd) = states.sample();
            let a = (rust.inverse_dynamics)(&q, &qd, &qdd);
            let b = (c.inverse_dynamics)(&q, &qd, &qdd);
            assert!(rel_err(&a, &b, 1e-12) < 1e-13, "{}: Rust and C inverse dynamics differ", e.name);
        }
    }
}
