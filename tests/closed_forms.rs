//! Generated code against closed forms written by hand from textbooks and the seed, and the two
//! sagittarius descriptions (modified DH and hand-written URDF) against each other.

use armgen_tests::*;

fn entry(name: &str) -> Entry {
    bundled().into_iter().find(|e| e.name == name).unwrap()
}

/// EXPERIMENT.md's closed-form gravity vector of the seed arm (exact coefficients).
fn seed_gravity(q: &[f64]) -> [f64; 6] {
    let c = f64::cos;
    let (a, b, k, d) = (47187.0 / 5000.0, 3087.0 / 20000.0, 2352.0 / 3125.0, 93541.0 / 25000.0);
    let (q2, q3, q4, q5) = (q[1], q[2], q[3], q[4]);
    [
        0.0,
        a * c(q2) - b * c(q3 - q2 + q4 + q5) - k * c(q3 - q2 + q4) - d * c(q3 - q2 + 0.2191) - b * c(q2 - q3 - q4 + q5),
        k * c(q3 - q2 + q4) + b * c(q3 - q2 + q4 + q5) + d * c(q3 - q2 + 0.2191) + b * c(q2 - q3 - q4 + q5),
        k * c(q3 - q2 + q4) + b * c(q3 - q2 + q4 + q5) + b * c(q2 - q3 - q4 + q5),
        b * c(q3 - q2 + q4 + q5) - b * c(q2 - q3 - q4 + q5),
        0.0,
    ]
}

#[test]
fn sagittarius_gravity_equals_the_seed_closed_form() {
    for name in ["sagittarius", "sagittarius_urdf"] {
        let e = entry(name);
        let (rust, c) = implementations(name);
        let mut states = States::new(&e, 1);
        for _ in 0..1000 {
            let (q, _, _) = states.sample();
            let want = seed_gravity(&q);
            for imp in [&rust, &c] {
                let got = (imp.gravity)(&q);
                assert!(rel_err(&got, &want, 1.0) < 1e-12, "{name}: G {got:?} vs seed {want:?}");
            }
        }
    }
}

#[test]
fn planar_arm_equals_the_textbook_closed_form() {
    // Spong, Hutchinson, Vidyasagar: planar elbow manipulator; parameters in urdf/planar2.urdf.
    let (m1, m2, l1, lc1, lc2, i1, i2, g) = (2.0, 1.5, 1.0, 0.5, 0.4, 0.2, 0.1, 9.81);
    let e = entry("planar2");
    let (rust, c) = implementations("planar2");
    let mut states = States::new(&e, 2);
    for _ in 0..1000 {
        let (q, qd, _) = states.sample();
        let (c1, c2, s2, c12) = (q[0].cos(), q[1].cos(), q[1].sin(), (q[0] + q[1]).cos());
        let m11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i1 + i2;
        let m12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
        let m22 = m2 * lc2 * lc2 + i2;
        let h = -m2 * l1 * lc2 * s2;
        let want_m = [m11, m12, m12, m22];
        let want_c = [h * qd[1], h * (qd[0] + qd[1]), -h * qd[0], 0.0];
        let want_g = [(m1 * lc1 + m2 * l1) * g * c1 + m2 * lc2 * g * c12, m2 * lc2 * g * c12];
        for imp in [&rust, &c] {
            assert!(rel_err(&(imp.mass_matrix)(&q), &want_m, 1e-12) < 1e-13);
            assert!(rel_err(&(imp.coriolis_matrix)(&q, &qd), &want_c, 1e-12) < 1e-13);
            assert!(rel_err(&(imp.gravity)(&q), &want_g, 1e-12) < 1e-13);
        }
    }
}

#[test]
fn sagittarius_dh_and_urdf_agree() {
    let (dh, _) = implementations("sagittarius");
    let (urdf, _) = implementations("sagittarius_urdf");
    let e = entry("sagittarius");
    let mut states = States::new(&e, 3);
    for _ in 0..1000 {
        let (q, qd, qdd) = states.sample();
        assert!(rel_err(&(dh.mass_matrix)(&q), &(urdf.mass_matrix)(&q), 1e-12) < 1e-12);
        assert!(rel_err(&(dh.coriolis_matrix)(&q, &qd), &(urdf.coriolis_matrix)(&q, &qd), 1e-12) < 1e-12);
        assert!(rel_err(&(dh.gravity)(&q), &(urdf.gravity)(&q), 1e-12) < 1e-12);
        assert!(rel_err(&(dh.inverse_dynamics)(&q, &qd, &qdd), &(urdf.inverse_dynamics)(&q, &qd, &qdd), 1e-12) < 1e-12);
        let tau = (dh.inverse_dynamics)(&q, &qd, &qdd);
        assert!(rel_err(&(dh.forward_dynamics)(&q, &qd, &tau), &(urdf.forward_dynamics)(&q, &qd, &tau), 1.0) < 1e-11);
    }
}

#[test]
fn planar_arm_standard_dh_equals_urdf() {
    // planar2.toml is the same arm as a standard-DH table; compare through the IR evaluator.
    let dh = armgen::Config::new(root().join("urdf/planar2.toml")).generate().unwrap();
    let (urdf, _) = implementations("planar2");
    let e = entry("planar2");
    let mut states = States::new(&e, 4);
    let get = |n: &str| dh.unit.functions.iter().find(|f| f.name == n).unwrap().clone();
    let (fm, fg) = (get("mass_matrix"), get("gravity"));
    for _ in 0..200 {
        let (q, _, _) = states.sample();
        assert!(rel_err(&fm.run(&[&q])[0], &(urdf.mass_matrix)(&q), 1e-12) < 1e-12);
        assert!(rel_err(&fg.run(&[&q])[0], &(urdf.gravity)(&q), 1e-12) < 1e-12);
    }
}
