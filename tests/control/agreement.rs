//! Generated Rust, generated C and the reference agree.

use super::*;

pub(crate) struct Rand {
    rng: rand_chacha::ChaCha8Rng,
    states: States,
}

impl Rand {
    fn vec(&mut self, n: usize, a: f64) -> Vec<f64> {
        (0..n).map(|_| self.rng.random_range(-a..a)).collect()
    }
    fn plain(&mut self, n: usize, ramps: usize) -> Plain {
        let (q, _, _) = self.states.sample();
        Plain {
            z: self.vec(n, 5.0),
            d_hat: self.vec(n, 2.0),
            u_prev: self.vec(n, 5.0),
            primed: self.rng.random_bool(0.7),
            ramp: (0..ramps).map(|_| self.rng.random_range(0.0..1.0)).collect(),
            q_hold: q,
            has_q_hold: self.rng.random_bool(0.8),
            saturated: vec![false; n],
            step: self.rng.random_range(0..10_000),
            status: 0,
        }
    }
    /// (q, q̇, q_ref, q̇_ref, q̈_ref), sometimes with a NaN or infinity somewhere.
    fn inputs(&mut self) -> [Vec<f64>; 5] {
        let (q, qd, qdd) = self.states.sample();
        let n = q.len();
        let dq = self.vec(n, 0.3);
        let q_ref: Vec<f64> = q.iter().zip(&dq).map(|(a, b)| a + b).collect();
        let qd_ref = self.vec(n, 1.0);
        let mut x = [q, qd, q_ref, qd_ref, qdd];
        if self.rng.random_bool(0.12) {
            let which = self.rng.random_range(0..5);
            let i = self.rng.random_range(0..n);
            x[which][i] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][self.rng.random_range(0..3)];
        }
        x
    }
}

pub(crate) fn compare(tag: &str, a: &Plain, b: &Plain, tol: f64, observer: bool) -> f64 {
    if observer {
        assert_eq!(a.primed, b.primed, "{tag}: primed");
    }
    assert_eq!(a.has_q_hold, b.has_q_hold, "{tag}: has_q_hold");
    assert_eq!(a.step, b.step, "{tag}: step");
    assert_eq!(a.status, b.status, "{tag}: status");
    assert_eq!(a.saturated, b.saturated, "{tag}: saturated");
    let mut worst = 0.0f64;
    let mut fields = vec![("ramp", &a.ramp, &b.ramp), ("q_hold", &a.q_hold, &b.q_hold)];
    if observer {
        fields.extend([("z", &a.z, &b.z), ("d_hat", &a.d_hat, &b.d_hat), ("u_prev", &a.u_prev, &b.u_prev)]);
    }
    for (name, x, y) in fields {
        let e = rel(x, y);
        assert!(e <= tol, "{tag}: state {name} differs by {e:.3e}: {x:?} vs {y:?}");
        worst = worst.max(e);
    }
    worst
}

#[test]
fn generated_rust_c_and_reference_agree_over_step_sequences() {
    const SEQUENCES: usize = 150;
    const STEPS: usize = 6;
    const TOL: f64 = 1e-10;
    for robot in ["sagittarius", "planar2"] {
        let e = entry(robot);
        let design = design_for(&e, None).unwrap();
        for (law, rust, c) in committed(robot) {
            let k = kind(law);
            let refi: Impl = reference_impl(reference(&e), design.reference_common(), design.reference_law(k).unwrap());
            let n = design.dof;
            let ramps = armgen::control::law::ramps(&*design.get(k).unwrap().design).len();
            // init agrees.
            let (ir, ic, iref) = ((rust.init)(), (c.init)(), (refi.init)());
            let obs = k == Kind::of("hofa").unwrap();
            compare(&format!("{robot} {law} init Rust vs C"), &ir, &ic, 0.0, obs);
            compare(&format!("{robot} {law} init Rust vs reference"), &ir, &iref, 0.0, obs);
            let mut r = Rand { rng: rand_chacha::ChaCha8Rng::seed_from_u64(17), states: States::new(&e, 99) };
            let (mut worst_tau, mut worst_state, mut worst_c) = (0.0f64, 0.0f64, 0.0f64);
            let (mut saturated, mut rejected) = (0, 0);
            for seq in 0..SEQUENCES {
                let start = if seq == 0 { ir.clone() } else { r.plain(n, ramps) };
                let (mut sr, mut sc, mut sref) = (start.clone(), start.clone(), start);
                for step in 0..STEPS {
                    let [q, qd, q_ref, qd_ref, qdd_ref] = r.inputs();
                    let i = Inputs { q: &q, qd: &qd, q_ref: &q_ref, qd_ref: &qd_ref, qdd_ref: &qdd_ref };
                    let (tr, dr, str_) = (rust.step)(&mut sr, &i);
                    let (tc, dc, stc) = (c.step)(&mut sc, &i);
                    let (tf, df, stf) = (refi.step)(&mut sref, &i);
                    let tag = format!("{robot} {law} sequence {seq} step {step}");
                    assert_eq!(str_, stf, "{tag}: status Rust {str_} vs reference {stf}");
                    assert_eq!(stc, stf, "{tag}: status C {stc} vs reference {stf}");
                    let et = rel(&tr, &tf).max(rel(&tc, &tf)).max(rel(&dr, &df)).max(rel(&dc, &df));
                    assert!(et <= TOL, "{tag}: tau/d_hat differ by {et:.3e}: Rust {tr:?} C {tc:?} reference {tf:?}");
                    worst_tau = worst_tau.max(et);
                    worst_state = worst_state.max(compare(&format!("{tag} Rust"), &sr, &sref, TOL, obs));
                    worst_state = worst_state.max(compare(&format!("{tag} C"), &sc, &sref, TOL, obs));
                    let rc = compare(&format!("{tag} Rust vs C"), &sr, &sc, 1e-13, obs);
                    worst_c = worst_c.max(rel(&tr, &tc)).max(rc);
                    saturated += (stf & 1) as usize;
                    rejected += (stf & 6 != 0) as usize;
                }
            }
            println!(
                "{robot:12} {law:13} {} steps: max rel err tau/d_hat {worst_tau:.2e}, state {worst_state:.2e}; \
                 Rust vs C {worst_c:.2e}; {saturated} saturated, {rejected} non-finite",
                SEQUENCES * STEPS
            );
            assert!(rejected > 0, "{robot} {law}: the test should exercise the non-finite path");
            if robot == "planar2" {
                assert!(saturated > 0, "{robot} {law}: the test should exercise saturation");
            }
        }
    }
}

#[test]
fn status_bits_match_the_runtime() {
    use armgen_runtime::control::Status;
    let h = std::fs::read_to_string(root().join("generated/c/sagittarius_control.h")).unwrap();
    for (name, s) in [
        ("OK", Status::OK),
        ("SATURATED", Status::SATURATED),
        ("NONFINITE_INPUT", Status::NONFINITE_INPUT),
        ("NONFINITE_RESULT", Status::NONFINITE_RESULT),
    ] {
        let line = format!("#define SAGITTARIUS_STATUS_{name} {}u", s.0);
        assert!(h.contains(&line), "generated header lacks `{line}`");
    }
}

/// The split u = u_c + u_f (C) adds up to the law and matches the reference split.
#[test]
fn hofa_split_matches_reference() {
    let e = entry("sagittarius");
    let design = design_for(&e, None).unwrap();
    let model = reference(&e);
    let ctl = armgen_runtime::reference::control::Controller::new(
        &model,
        design.reference_common(),
        design.reference_law(Kind::of("hofa").unwrap()).unwrap(),
    );
    let mut r = Rand { rng: rand_chacha::ChaCha8Rng::seed_from_u64(5), states: States::new(&e, 5) };
    let mut worst = 0.0f64;
    for _ in 0..300 {
        let (q, qd, qdd) = r.states.sample();
        let q_ref: Vec<f64> = q.iter().map(|x| x + 0.1).collect();
        let qd_ref = r.vec(6, 1.0);
        let d = r.vec(6, 3.0);
        let (mut uc, mut uf) = ([0.0; 6], [0.0; 6]);
        unsafe {
            armgen_tests::control::sagittarius_hofa_split(
                q.as_ptr(),
                qd.as_ptr(),
                q_ref.as_ptr(),
                qd_ref.as_ptr(),
                qdd.as_ptr(),
                d.as_ptr(),
                uc.as_mut_ptr(),
                uf.as_mut_ptr(),
            )
        };
        let v = |x: &[f64]| DVector::from_vec(x.to_vec());
        let abar = &armgen_tests::hofa(&design).feedback.abar;
        let (wc, wf) = armgen::control::law::hofa::reference_split(
            &model,
            abar,
            &v(&q),
            &v(&qd),
            &v(&q_ref),
            &v(&qd_ref),
            &v(&qdd),
            &v(&d),
        );
        worst = worst.max(rel(&uc, wc.as_slice())).max(rel(&uf, wf.as_slice()));
        // u_c + u_f = the law's torque (primed observer state giving d̂ = d: z = d − Y q̇, w = 0).
        let mut st = ctl.init();
        st.primed = false;
        st.d_hat = v(&d);
        let (tau, _) = ctl.law_torque(&st, &v(&q), &v(&qd), &v(&q_ref), &v(&qd_ref), &v(&qdd));
        let sum: Vec<f64> = uc.iter().zip(&uf).map(|(a, b)| a + b).collect();
        worst = worst.max(rel(&sum, tau.as_slice()));
    }
    println!("hofa split vs reference: max rel err {worst:.2e}");
    assert!(worst < 1e-10);
}

/// The traced kernels of every bundled robot, with a default spec and with a full m_p that couples
/// joints of different branches (dense LDLᵀ instead of the tree's LᵀDL), against the reference
/// laws (interpreted exactly as scheduled; the printers are covered by the committed controllers).
#[test]
fn traced_laws_of_every_robot_match_the_reference() {
    for e in bundled() {
        let mut gen = armgen::Config::from_description(description(&e));
        gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
        gen.default_controller();
        let report = armgen::check::control::check(&gen.generate().unwrap(), 100).unwrap();
        for row in &report.rows {
            println!("{:18} default spec  {:44} max rel {:.2e}", e.name, row.name, row.max_rel);
        }
        assert!(report.passed(), "{}: {report}", e.name);
    }
    // features_demo is a two-branch tree: a full m_p couples the branches.
    let e = entry("features_demo");
    let n = 7;
    let mut rows = Vec::new();
    for i in 0..n {
        let row: Vec<String> = (0..n).map(|j| if i == j { "20.0".into() } else { "1.0".to_string() }).collect();
        rows.push(format!("[{}]", row.join(", ")));
    }
    let spec = format!("dt = 0.001\ntorque_limits = true\n[observer]\nmp = [{}]\n", rows.join(", "));
    let dir = tempdir();
    let p = dir.join("full_mp.control.toml");
    std::fs::write(&p, spec).unwrap();
    let mut gen = armgen::Config::from_description(description(&e));
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    gen.controller(&p);
    assert!(
        !armgen_tests::hofa(&gen.controller_design().unwrap().unwrap()).observer.tree_sparse,
        "the full m_p must need the dense solve"
    );
    let report = armgen::check::control::check(&gen.generate().unwrap(), 200).unwrap();
    for row in &report.rows {
        println!("{:18} full m_p      {:44} max rel {:.2e}", e.name, row.name, row.max_rel);
    }
    assert!(report.passed(), "{report}");
}
