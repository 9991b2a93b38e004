//! The generated controllers: generated Rust, generated C (over FFI) and the reference
//! implementation of the same laws agree; the closed loop has the designed eigenvalues; the
//! observer converges at the rate the theory predicts; every design check rejects a bad spec with
//! a clear message. Numbers are printed (`cargo test -p armgen-tests --test control -- --nocapture`).

use armgen::control::common::complex_eigs;
use armgen::control::design::Design;
use armgen::control::Kind;
use armgen_runtime::compare::{max_abs_of, max_of, min_of, nan_max};
use armgen_tests::control::{committed, reference as reference_impl, Impl, Inputs, Plain};
use armgen_tests::*;
use nalgebra::{Complex, DMatrix, DVector};
use rand::{Rng, SeedableRng};

/// Right-hand side of the plant ODE: (t, q, q̇) → q̈.
type PlantRhs<'a> = dyn Fn(f64, &DVector<f64>, &DVector<f64>) -> DVector<f64> + 'a;

fn entry(name: &str) -> Entry {
    bundled().into_iter().find(|e| e.name == name).expect("bundled robot")
}

/// The controller spec a bundled robot's controllers were generated from.
fn spec_path(name: &str) -> std::path::PathBuf {
    root().join(format!("urdf/{name}.control.toml"))
}

fn design_for(e: &Entry, spec_text: Option<&str>) -> armgen::Result<Design> {
    let mut gen = armgen::Config::from_description(description(e));
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    match spec_text {
        None => gen.controller(spec_path(&e.name)),
        Some(t) => {
            let dir = tempdir();
            let p = dir.join("spec.control.toml");
            std::fs::write(&p, t).unwrap();
            gen.controller(&p)
        }
    };
    Ok(gen.controller_design()?.expect("a controller was configured"))
}

fn tempdir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!(
        "armgen-control-test-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn kind(id: &str) -> Kind {
    Kind::of(id).unwrap()
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    rel_err(a, b, 1e-9)
}

// ---------------------------------------------------------------------------------------------
// Generated Rust, generated C and the reference agree.
// ---------------------------------------------------------------------------------------------

struct Rand {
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

fn compare(tag: &str, a: &Plain, b: &Plain, tol: f64, observer: bool) -> f64 {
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

// ---------------------------------------------------------------------------------------------
// Closed loop: eigenvalues.
// ---------------------------------------------------------------------------------------------

/// One RK4 step of q̈ = f(t, q, q̇).
fn rk4(t: f64, h: f64, q: &DVector<f64>, qd: &DVector<f64>, f: &PlantRhs<'_>) -> (DVector<f64>, DVector<f64>) {
    let k1v = qd.clone();
    let k1a = f(t, q, qd);
    let k2v = qd + &k1a * (h / 2.0);
    let k2a = f(t + h / 2.0, &(q + &k1v * (h / 2.0)), &k2v);
    let k3v = qd + &k2a * (h / 2.0);
    let k3a = f(t + h / 2.0, &(q + &k2v * (h / 2.0)), &k3v);
    let k4v = qd + &k3a * h;
    let k4a = f(t + h, &(q + &k3v * h), &k4v);
    let q1 = q + (&k1v + &k2v * 2.0 + &k3v * 2.0 + &k4v) * (h / 6.0);
    let qd1 = qd + (&k1a + &k2a * 2.0 + &k3a * 2.0 + &k4a) * (h / 6.0);
    (q1, qd1)
}

fn arr6(v: &DVector<f64>) -> [f64; 6] {
    v.as_slice().try_into().unwrap()
}

/// Matches `got` to `want` greedily; the largest |got − want| / |want|.
fn eig_match(want: &[Complex<f64>], got: &[Complex<f64>]) -> f64 {
    let mut used = vec![false; got.len()];
    let mut worst = 0.0f64;
    for w in want {
        let (j, d) = got
            .iter()
            .enumerate()
            .filter(|(j, _)| !used[*j])
            .map(|(j, g)| (j, (g - w).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        used[j] = true;
        let r = d / w.norm();
        worst = if r.is_nan() { f64::INFINITY } else { worst.max(r) };
    }
    worst
}

/// The HOFA law applied continuously (evaluated at every RK4 stage, observer at d̂ = 0: a fresh
/// state per evaluation) on the reference plant with an exact model and d = 0. The error
/// dynamics are then exactly ë = Ā [e; ė] whatever the reference does, so the flow map over T of
/// the error, Φ_T (finite differences of the simulated closed loop around the moving reference),
/// is exp(A_c T) and ln(eig Φ_T) / T = diag(F).
#[test]
fn continuous_closed_loop_has_the_eigenvalues_of_f() {
    use armgen_generated::sagittarius_control::hofa;
    let e = entry("sagittarius");
    let model = reference(&e);
    let design = design_for(&e, None).unwrap();
    let tau = |t: f64, q: &DVector<f64>, qd: &DVector<f64>| -> DVector<f64> {
        let [r, rd, rdd] = armgen_tests::seed::reference(t);
        let mut s = hofa::init();
        let (mut u, mut d) = ([0.0; 6], [0.0; 6]);
        let st = hofa::step(&mut s, &arr6(q), &arr6(qd), &r, &rd, &rdd, &mut u, &mut d);
        assert!(st.is_ok());
        DVector::from_vec(u.to_vec())
    };
    let plant = |t: f64, q: &DVector<f64>, qd: &DVector<f64>| model.forward_dynamics(q, qd, &tau(t, q, qd));
    let (big_t, h, delta): (f64, f64, f64) = (0.1, 2e-4, 1e-4);
    let flow = |t0: f64, x0: &DVector<f64>| -> DVector<f64> {
        let [r, rd, _] = armgen_tests::seed::reference(t0);
        let mut q = DVector::from_vec(r.to_vec()) + x0.rows(0, 6);
        let mut qd = DVector::from_vec(rd.to_vec()) + x0.rows(6, 6);
        let steps = (big_t / h).round() as usize;
        for k in 0..steps {
            (q, qd) = rk4(t0 + k as f64 * h, h, &q, &qd, &plant);
        }
        let [r, rd, _] = armgen_tests::seed::reference(t0 + big_t);
        let mut x = DVector::zeros(12);
        x.rows_mut(0, 6).copy_from(&(q - DVector::from_vec(r.to_vec())));
        x.rows_mut(6, 6).copy_from(&(qd - DVector::from_vec(rd.to_vec())));
        x
    };
    let want = &armgen_tests::hofa(&design).feedback.eigenvalues;
    for t0 in [0.0, 1.7, 3.9] {
        let mut phi = DMatrix::zeros(12, 12);
        for j in 0..12 {
            let mut xp = DVector::zeros(12);
            xp[j] = delta;
            let col = (flow(t0, &xp) - flow(t0, &(-xp))) / (2.0 * delta);
            phi.set_column(j, &col);
        }
        let lambda: Vec<Complex<f64>> = complex_eigs(&phi).iter().map(|s| s.ln() / big_t).collect();
        let err = eig_match(want, &lambda);
        let mut shown: Vec<f64> = lambda.iter().map(|l| l.re).collect();
        shown.sort_by(f64::total_cmp);
        println!("t0 = {t0}: ln(eig Φ_T)/T = {shown:.6?}; max rel deviation from diag(F) {err:.2e}");
        assert!(err < 1e-6, "closed-loop eigenvalues deviate from F by {err:.3e} (relative)");
    }
}

/// The same with a full F (complex pair −4 ± 3i) on the planar arm, through the traced kernel
/// (interpreted as scheduled) with saturation and the input matrix turned off.
#[test]
fn continuous_closed_loop_with_complex_eigenvalues() {
    let e = entry("planar2");
    let text = std::fs::read_to_string(spec_path("planar2")).unwrap();
    let text: String = text
        .lines()
        .filter(|l| !l.starts_with("input_matrix") && !l.starts_with("torque_limits"))
        .collect::<Vec<_>>()
        .join("\n");
    let text = format!("torque_limits = false\n{text}");
    let design = design_for(&e, Some(&text)).unwrap();
    let kernel = &design.get(Kind::of("hofa").unwrap()).unwrap().traced.kernel.clone();
    let reference = reference(&e);
    let qs = [0.3, -0.7];
    let tau = |q: &DVector<f64>, qd: &DVector<f64>| -> DVector<f64> {
        let zero = [0.0, 0.0];
        let out = kernel.run(&[q.as_slice(), qd.as_slice(), &qs, &zero, &zero, &zero, &zero, &zero, &[0.0]]);
        DVector::from_vec(out[0].clone())
    };
    let plant = |_: f64, q: &DVector<f64>, qd: &DVector<f64>| reference.forward_dynamics(q, qd, &tau(q, qd));
    let (big_t, h, delta): (f64, f64, f64) = (0.05, 1e-4, 1e-4);
    let flow = |x0: &DVector<f64>| -> DVector<f64> {
        let mut q = DVector::from_vec(qs.to_vec()) + x0.rows(0, 2);
        let mut qd = x0.rows(2, 2).into_owned();
        for k in 0..(big_t / h).round() as usize {
            (q, qd) = rk4(k as f64 * h, h, &q, &qd, &plant);
        }
        let mut x = DVector::zeros(4);
        x.rows_mut(0, 2).copy_from(&(q - DVector::from_vec(qs.to_vec())));
        x.rows_mut(2, 2).copy_from(&qd);
        x
    };
    let mut phi = DMatrix::zeros(4, 4);
    for j in 0..4 {
        let mut xp = DVector::zeros(4);
        xp[j] = delta;
        phi.set_column(j, &((flow(&xp) - flow(&(-xp))) / (2.0 * delta)));
    }
    let lambda: Vec<Complex<f64>> = complex_eigs(&phi).iter().map(|s| s.ln() / big_t).collect();
    let err = eig_match(&armgen_tests::hofa(&design).feedback.eigenvalues, &lambda);
    println!("planar2, full F: ln(eig Φ_T)/T = {lambda:.6?}; max rel deviation {err:.2e}");
    assert!(err < 1e-6);
}

/// ∂G/∂q of the reference by central differences.
fn gravity_jacobian(model: &armgen_runtime::reference::Model, q: &DVector<f64>) -> DMatrix<f64> {
    let n = q.len();
    let h = 1e-6;
    let mut k = DMatrix::zeros(n, n);
    for j in 0..n {
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[j] += h;
        qm[j] -= h;
        k.set_column(j, &((model.gravity_torque(&qp) - model.gravity_torque(&qm)) / (2.0 * h)));
    }
    k
}

/// The real sampled loop at 1 kHz: the generated HOFA step (with its observer) computes τ_k from
/// the measurement, τ_k is held over the sample (zero-order hold) while the reference plant is
/// integrated by RK4 (10 substeps). Its one-sample map of the state (q, q̇, z, u_prev) is
/// finite-differenced around an equilibrium (static reference) and compared with the linear
/// model of the same loop written from the design (Ā, c m_p, dt) and the linearised plant
/// (M(q*), ∂G/∂q, exact zero-order-hold discretisation). The eigenvalues of that map are what a
/// sampled controller can be asked for: the feedback's are the ZOH images of diag(F) (within
/// O(λ dt) of exp(λ dt)), the observer's are (1 + dt μ)⁻¹, μ ∈ eig(c m_p M⁻¹), to first order,
/// and the held torque adds n eigenvalues at 0 (it is a state of the loop only through the
/// observer's input).
#[test]
fn sampled_closed_loop_matches_its_linear_model() {
    use armgen_generated::sagittarius_control::hofa;
    let e = entry("sagittarius");
    let model = reference(&e);
    let design = design_for(&e, None).unwrap();
    let n = 6;
    let dt = design.dt;
    let q_star = DVector::from_vec(vec![0.3, -0.8, 0.6, 0.4, -1.1, 0.5]);
    let qs = arr6(&q_star);
    let map = |s: &DVector<f64>| -> DVector<f64> {
        let (q, qd) = (s.rows(0, n).into_owned(), s.rows(n, n).into_owned());
        let mut st = hofa::init();
        st.z = arr6(&s.rows(2 * n, n).into_owned());
        st.u_prev = arr6(&s.rows(3 * n, n).into_owned());
        st.primed = true;
        let (mut tau, mut d) = ([0.0; 6], [0.0; 6]);
        let status = hofa::step(&mut st, &arr6(&q), &arr6(&qd), &qs, &[0.0; 6], &[0.0; 6], &mut tau, &mut d);
        assert!(status.is_ok());
        let tau = DVector::from_vec(tau.to_vec());
        let plant = |_: f64, q: &DVector<f64>, qd: &DVector<f64>| model.forward_dynamics(q, qd, &tau);
        let (mut q1, mut qd1) = (q, qd);
        for k in 0..10 {
            (q1, qd1) = rk4(k as f64 * dt / 10.0, dt / 10.0, &q1, &qd1, &plant);
        }
        let mut out = DVector::zeros(4 * n);
        out.rows_mut(0, n).copy_from(&q1);
        out.rows_mut(n, n).copy_from(&qd1);
        out.rows_mut(2 * n, n).copy_from(&DVector::from_vec(st.z.to_vec()));
        out.rows_mut(3 * n, n).copy_from(&DVector::from_vec(st.u_prev.to_vec()));
        out
    };
    // The equilibrium and the finite-difference Jacobian.
    let g_star = model.gravity_torque(&q_star);
    let mut s_star = DVector::zeros(4 * n);
    s_star.rows_mut(0, n).copy_from(&q_star);
    s_star.rows_mut(3 * n, n).copy_from(&g_star);
    let fixed = (map(&s_star) - &s_star).amax();
    assert!(fixed < 1e-12, "not an equilibrium: {fixed:e}");
    let mut jac = DMatrix::zeros(4 * n, 4 * n);
    for j in 0..4 * n {
        let h = 1e-5;
        let (mut sp, mut sm) = (s_star.clone(), s_star.clone());
        sp[j] += h;
        sm[j] -= h;
        jac.set_column(j, &((map(&sp) - map(&sm)) / (2.0 * h)));
    }
    // The linear model.
    let m = model.mass_matrix(&q_star);
    let minv = m.clone().try_inverse().unwrap();
    let kg = gravity_jacobian(&model, &q_star);
    let y = &armgen_tests::hofa(&design).observer.y;
    let abar = &armgen_tests::hofa(&design).feedback.abar;
    let mut aug = DMatrix::zeros(3 * n, 3 * n);
    aug.view_mut((0, n), (n, n)).copy_from(&DMatrix::identity(n, n));
    aug.view_mut((n, 0), (n, n)).copy_from(&(-&minv * &kg));
    aug.view_mut((n, 2 * n), (n, n)).copy_from(&minv);
    let ex = (aug * dt).exp();
    let phi_p = ex.view((0, 0), (2 * n, 2 * n)).into_owned();
    let gam_p = ex.view((0, 2 * n), (2 * n, n)).into_owned();
    let s = (&m + y * dt).try_inverse().unwrap();
    let eye = DMatrix::<f64>::identity(n, n);
    // Rows: δz = Z_q δq + Z_v δq̇ + Z_z δz_prev + Z_u δu_prev, δu = U_q δq + … .
    let dys = y * &s * dt;
    let (z_q, z_v, z_z, z_u) = (&dys * &kg, -(&dys * y), &eye - &dys, -dys.clone());
    let a0 = abar.view((0, 0), (n, n)).into_owned();
    let a1 = abar.view((0, n), (n, n)).into_owned();
    let u_q = &m * &a0 + &kg - &z_q;
    let u_v = &m * &a1 - &z_v - y;
    let (u_z, u_u) = (-&z_z, -&z_u);
    let mut pred = DMatrix::zeros(4 * n, 4 * n);
    let mut xu = DMatrix::zeros(n, 4 * n);
    xu.view_mut((0, 0), (n, n)).copy_from(&u_q);
    xu.view_mut((0, n), (n, n)).copy_from(&u_v);
    xu.view_mut((0, 2 * n), (n, n)).copy_from(&u_z);
    xu.view_mut((0, 3 * n), (n, n)).copy_from(&u_u);
    let mut top = DMatrix::zeros(2 * n, 4 * n);
    top.view_mut((0, 0), (2 * n, 2 * n)).copy_from(&phi_p);
    let top = top + &gam_p * &xu;
    pred.view_mut((0, 0), (2 * n, 4 * n)).copy_from(&top);
    pred.view_mut((2 * n, 0), (n, n)).copy_from(&z_q);
    pred.view_mut((2 * n, n), (n, n)).copy_from(&z_v);
    pred.view_mut((2 * n, 2 * n), (n, n)).copy_from(&z_z);
    pred.view_mut((2 * n, 3 * n), (n, n)).copy_from(&z_u);
    pred.view_mut((3 * n, 0), (n, 4 * n)).copy_from(&xu);
    // Compare entry by entry, each block relative to its own scale.
    let mut worst = 0.0f64;
    for (r0, c0) in (0..4).flat_map(|a| (0..4).map(move |b| (a * n, b * n))) {
        let (got, want) = (jac.view((r0, c0), (n, n)), pred.view((r0, c0), (n, n)));
        let scale = want.amax().max(jac.amax() * 1e-9);
        let e = (got - want).amax() / scale;
        if e > 1e-7 {
            println!("  block ({}, {}): rel {e:.2e} (scale {scale:.2e})", r0 / n, c0 / n);
        }
        worst = worst.max(e);
    }
    println!("sampled loop: max block-relative |J − J_model| = {worst:.2e}");
    assert!(worst < 1e-6, "the sampled loop differs from its linear model by {worst:.3e}");
    // Its eigenvalues, against the sample-free ideals.
    let sig = complex_eigs(&jac);
    let sig_pred = complex_eigs(&pred);
    let err = max_abs_of(sig.iter().zip(&sig_pred).map(|(a, b)| (a - b).norm()));
    let l = y * &minv;
    let mu = complex_eigs(&l);
    let want_fb: Vec<Complex<f64>> =
        armgen_tests::hofa(&design).feedback.eigenvalues.iter().map(|l| (l * dt).exp()).collect();
    let want_obs: Vec<Complex<f64>> = mu.iter().map(|m| 1.0 / (1.0 + m * dt)).collect();
    let mut sorted: Vec<Complex<f64>> = sig.clone();
    sorted.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    println!("  eig(J) by modulus: {:.6?}", sorted.iter().map(|z| z.norm()).collect::<Vec<_>>());
    println!("  exp(λ dt), λ ∈ diag F: {:.6?}", want_fb.iter().map(|z| z.re).collect::<Vec<_>>());
    println!("  1/(1 + dt μ), μ ∈ eig(c m_p M⁻¹): {:.6?}", want_obs.iter().map(|z| z.re).collect::<Vec<_>>());
    println!("  eig(J) vs eig(J_model): max |Δσ| {err:.2e}");
    assert!(err < 1e-6);
    // Each ideal eigenvalue has an eigenvalue of the sampled loop within the sampling distortion:
    // ZOH distorts the feedback poles by O((λ dt)²) relative to exp(λ dt); the observer's poles
    // shift by the coupling with the plant, O(dt μ · dt |Ā|).
    let near = |w: &Complex<f64>| min_of(sig.iter().map(|s| (s - w).norm()));
    let fb = max_abs_of(want_fb.iter().map(near));
    let ob = max_abs_of(want_obs.iter().map(|w| near(w) / w.norm()));
    let zero = sig.iter().filter(|s| s.norm() < 1e-6).count();
    println!("  nearest distance: feedback {fb:.2e} (abs), observer {ob:.2e} (rel); {zero} eigenvalues at 0");
    assert!(fb < 2e-3 && ob < 0.05 && zero == n, "sampled eigenvalues far from the ideals");
}

// ---------------------------------------------------------------------------------------------
// The disturbance observer.
// ---------------------------------------------------------------------------------------------

/// A controller step as the observer tests use it: (q, q̇) ↦ (τ, d̂) for the static reference q*.
type ObsStep<'a> = Box<dyn FnMut(&DVector<f64>, &DVector<f64>) -> (DVector<f64>, DVector<f64>) + 'a>;

/// The generated sagittarius HOFA step for the static reference `q_star`.
fn generated_hofa(q_star: &DVector<f64>) -> ObsStep<'static> {
    use armgen_generated::sagittarius_control::hofa;
    let qs = arr6(q_star);
    let mut st = hofa::init();
    Box::new(move |q, qd| {
        let (mut tau, mut dh) = ([0.0; 6], [0.0; 6]);
        let status = hofa::step(&mut st, &arr6(q), &arr6(qd), &qs, &[0.0; 6], &[0.0; 6], &mut tau, &mut dh);
        assert!(status.is_ok());
        (DVector::from_vec(tau.to_vec()), DVector::from_vec(dh.to_vec()))
    })
}

/// The traced HOFA kernel (interpreted) of `design` for `model`, with the step's bookkeeping
/// (start at d̂ = 0, then z and the applied torque carried over).
fn kernel_hofa(model: &armgen::model::Model, design: &Design, q_star: &DVector<f64>) -> ObsStep<'static> {
    let kernel = design.get(Kind::of("hofa").unwrap()).unwrap().traced.kernel.clone();
    let n = model.dof();
    let qs = q_star.as_slice().to_vec();
    let (mut z, mut u_prev, mut primed) = (vec![0.0; n], vec![0.0; n], 0.0);
    Box::new(move |q, qd| {
        let zero = vec![0.0; n];
        let out = kernel.run(&[q.as_slice(), qd.as_slice(), &qs, &zero, &zero, &z, &u_prev, &zero, &[primed]]);
        // outputs: tau, tau_raw, d_hat, z_next, u_applied
        z = out[3].clone();
        u_prev = out[4].clone();
        primed = 1.0;
        (DVector::from_vec(out[0].clone()), DVector::from_vec(out[2].clone()))
    })
}

/// Runs a controller step at dt on the plant `model` with the disturbance `d(t)` (RK4, 10
/// substeps per sample, zero-order hold), static reference `q_star`, starting at rest there;
/// returns d̂_k for k = 0..steps.
fn run_observer(
    step: &mut ObsStep,
    model: &armgen_runtime::reference::Model,
    dt: f64,
    q_star: &DVector<f64>,
    d: &dyn Fn(f64) -> DVector<f64>,
    steps: usize,
) -> Vec<DVector<f64>> {
    let (mut q, mut qd) = (q_star.clone(), DVector::zeros(q_star.len()));
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let t0 = k as f64 * dt;
        let (tau, dh) = step(&q, &qd);
        out.push(dh);
        let plant = |t: f64, q: &DVector<f64>, qd: &DVector<f64>| model.forward_dynamics(q, qd, &(&tau + d(t)));
        for j in 0..10 {
            (q, qd) = rk4(t0 + j as f64 * dt / 10.0, dt / 10.0, &q, &qd, &plant);
        }
    }
    out
}

/// L = c m_p M(q*)⁻¹ = V Λ V⁻¹ (real, positive: L is similar to a symmetric positive definite
/// matrix).
fn observer_modes(m: &DMatrix<f64>, y: &DMatrix<f64>) -> (Vec<f64>, DMatrix<f64>) {
    // L = Y M⁻¹ = Y^½ (Y^½ M⁻¹ Y^½) Y^-½: eigenvectors from the symmetric middle factor.
    let y_half = y.map(f64::sqrt); // Y is diagonal here
    let sym = &y_half * m.clone().try_inverse().unwrap() * &y_half;
    let eig = nalgebra::SymmetricEigen::new((&sym + sym.transpose()) * 0.5);
    (eig.eigenvalues.as_slice().to_vec(), &y_half * eig.eigenvectors)
}

/// Per-mode contraction factor of e_d = d − d̂ after a disturbance step, against
/// (1 + dt μ_i)⁻¹; returns the worst relative deviation.
fn modal_factors(tag: &str, dh: &[DVector<f64>], dist: &DVector<f64>, mu: &[f64], v: &DMatrix<f64>, dt: f64) -> f64 {
    let vinv = v.clone().try_inverse().unwrap();
    let modal: Vec<DVector<f64>> = dh.iter().map(|d| &vinv * (dist - d)).collect();
    let mut worst = 0.0f64;
    for (i, &m) in mu.iter().enumerate() {
        let want = 1.0 / (1.0 + dt * m);
        // Fit while the mode has decayed by at most 1e-3: beyond, the slower modes' leakage
        // (L changes as the arm moves by O(|d|)) dominates a fast mode's coordinate.
        let k_end = ((1e-3f64).ln() / want.ln()).floor().clamp(1.0, 200.0) as usize;
        let ratio = modal[k_end][i] / modal[0][i];
        let got = if ratio > 0.0 { ratio.powf(1.0 / k_end as f64) } else { f64::NAN };
        let rel = (got - want).abs() / want;
        println!(
            "{tag} mode {i}: μ = {m:9.3} 1/s: per-sample factor {got:.6} (predicted {want:.6}, rel {rel:.1e}); \
             continuous rate {:.3} 1/s (ln(1 + dt μ)/dt = {:.3}) over {k_end} samples",
            -got.ln() / dt,
            (1.0 + dt * m).ln() / dt
        );
        worst = if rel.is_nan() { f64::INFINITY } else { worst.max(rel) };
    }
    worst
}

/// A constant disturbance appears at t = 0; the estimate error e_d = d − d̂ must contract by the
/// backward-Euler factor (1 + dt μ_i)⁻¹ per sample in each eigen-direction of L = c m_p M⁻¹
/// (continuous rate ln(1 + dt μ_i)/dt → μ_i as dt μ_i → 0).
///
/// The first-order theory is exact when the bias torque does not change within a sample; with
/// gravity the observer's n = C q̇ + G, taken at the sample's end, differs from the sample mean
/// by ≈ ∂G/∂q q̇ dt/2, which couples e_d to the motion it causes: a relative effect of order
/// k dt² |M⁻¹ ∂G/∂q| over k samples (≈ 1–3 % over the slow modes' 200-sample fits). So the rates
/// are measured on a gravity-free copy of the arm (traced kernel, the seed's observer gains) to
/// 1e-3, and on the generated controller with gravity to that coupling's size (3 %).
#[test]
fn observer_tracks_a_constant_disturbance_at_the_predicted_rates() {
    let q_star = DVector::from_vec(vec![0.3, -0.8, 0.6, 0.4, -1.1, 0.5]);
    let e = entry("sagittarius");
    let design = design_for(&e, None).unwrap();
    let dt = design.dt;
    // Excite every mode of L equally (d = V 1), at most 0.03 N m: the arm then moves by O(1e-4)
    // rad, and the change of L it causes (a nonlinear effect, linear in |d|: 2.8e-3 deviation of
    // the fastest mode at 0.3 N m, 2.8e-4 at 0.03 N m) stays below the tolerance.
    let (_, v0) = observer_modes(&reference(&e).mass_matrix(&q_star), &armgen_tests::hofa(&design).observer.y);
    let dist = &v0 * DVector::from_element(6, 1.0);
    let dist = &dist * (0.03 / dist.amax());
    let dd = dist.clone();
    // Gravity-free copy: the same arm and observer gains.
    let mut desc = description(&e);
    desc.gravity = nalgebra::Vector3::zeros();
    let model0 = armgen::model::Model::from_description(&desc).unwrap();
    let ref0 = armgen_runtime::reference::Model::new(&desc.to_reference()).unwrap();
    let mut gen0 = armgen::Config::from_description(desc);
    gen0.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    gen0.controller(spec_path("sagittarius"));
    let design0 = gen0.controller_design().unwrap().unwrap().clone();
    let mut step0 = kernel_hofa(&model0, &design0, &q_star);
    let dh0 = run_observer(&mut step0, &ref0, dt, &q_star, &|_| dd.clone(), 400);
    let (mu, v) = observer_modes(&ref0.mass_matrix(&q_star), &armgen_tests::hofa(&design0).observer.y);
    let worst0 = modal_factors("no gravity:", &dh0, &dist, &mu, &v, dt);
    // The generated controller on the arm with gravity.
    let model = reference(&e);
    let mut step = generated_hofa(&q_star);
    let dh = run_observer(&mut step, &model, dt, &q_star, &|_| dd.clone(), 400);
    let (mu, v) = observer_modes(&model.mass_matrix(&q_star), &armgen_tests::hofa(&design).observer.y);
    let worst = modal_factors("gravity:   ", &dh, &dist, &mu, &v, dt);
    println!("worst relative deviation: {worst0:.2e} without gravity, {worst:.2e} with gravity");
    assert!(worst0 < 1e-3, "observer decay deviates from (1 + dt μ)⁻¹ by {worst0:.3e}");
    assert!(worst < 0.03, "with gravity the coupling should stay at a few percent, got {worst:.3e}");
    // What is left after 0.4 s rides on the slowest feedback mode (e^(−5 · 0.4) ≈ 0.14) through
    // that same coupling (without gravity only the second-order Coriolis and M(q) effects remain).
    let last = (&dist - dh.last().unwrap()).amax() / dist.amax();
    let last0 = (&dist - dh0.last().unwrap()).amax() / dist.amax();
    println!("|d − d̂| / |d| after 0.4 s: {last0:.2e} without gravity, {last:.2e} with gravity");
    assert!(last0 < 1e-8 && last < 1e-4);
}

/// d(t) = A sin(ω t): the estimate follows the discrete observer the theory predicts,
/// d̂_k = P d̂_{k−1} + (I − P) d̄_{k−1}, P = (I + dt L)⁻¹, d̄ the mean of d over the sample the
/// measurement integrates; and the steady-state error amplitude per mode is the continuous
/// ė_d = −L e_d − ḋ one, ω / |jω + μ| (to O(dt μ)).
#[test]
fn observer_tracks_a_sinusoidal_disturbance_as_predicted() {
    let q_star = DVector::from_vec(vec![0.3, -0.8, 0.6, 0.4, -1.1, 0.5]);
    let amp = DVector::from_vec(vec![0.2, 0.4, 0.1, 0.02, 0.005, 0.001]); // the seed's, / 100
    let w = 6.0;
    let dt = armgen_generated::sagittarius_control::DT;
    let a2 = amp.clone();
    let d = move |t: f64| &a2 * (w * t).sin();
    let steps = 3000;
    let e = entry("sagittarius");
    let model = reference(&e);
    let dh = run_observer(&mut generated_hofa(&q_star), &model, dt, &q_star, &d, steps);
    let design = design_for(&e, None).unwrap();
    let m = model.mass_matrix(&q_star);
    let l = &armgen_tests::hofa(&design).observer.y * m.clone().try_inverse().unwrap();
    let p = (DMatrix::identity(6, 6) + &l * dt).try_inverse().unwrap();
    let eye = DMatrix::<f64>::identity(6, 6);
    let mut pred = DVector::zeros(6);
    let mut worst = 0.0f64;
    for (k, got) in dh.iter().enumerate().skip(1) {
        let (t0, t1) = ((k - 1) as f64 * dt, k as f64 * dt);
        let mean = &amp * (((w * t0).cos() - (w * t1).cos()) / (w * dt));
        pred = &p * &pred + (&eye - &p) * mean;
        worst = worst.max((got - &pred).amax() / amp.amax());
    }
    println!("sinusoid: max |d̂ − d̂_predicted| / max A = {worst:.2e} over {} s", steps as f64 * dt);
    assert!(worst < 5e-3, "the estimate deviates from the predicted discrete observer by {worst:.3e}");
    // Steady-state error amplitude per mode over the last period, against ω / |jω + μ|.
    let (mu, v) = observer_modes(&m, &armgen_tests::hofa(&design).observer.y);
    let vinv = v.try_inverse().unwrap();
    let period = (2.0 * std::f64::consts::PI / w / dt) as usize;
    let amp_modal = &vinv * &amp;
    for (i, &mi) in mu.iter().enumerate() {
        let peak = max_abs_of((steps - period..steps).map(|k| (&vinv * (d(k as f64 * dt) - &dh[k]))[i]));
        let theory = w / (w * w + mi * mi).sqrt() * amp_modal[i].abs();
        println!("mode {i}: μ = {mi:9.3}: error amplitude {peak:.4e}, continuous theory ω/|jω+μ|·|A| = {theory:.4e}");
        // The continuous theory holds for dt μ ≪ 1; the fast modes are dominated by the half-sample
        // delay of the measurement (error ≈ ω A dt / 2), which the discrete prediction above covers.
        if mi * dt < 0.2 {
            assert!((peak - theory).abs() <= 0.1 * theory, "mode {i}: {peak:e} vs {theory:e}");
        }
    }
}

/// Why the observer is stepped as it is: the discretisation "backward Euler in z, explicit in
/// p" (z_{k+1} from p_k = Y q̇_k and the torque u_k of the same step, the form one writes first)
/// has the closed-loop estimate error e_d ← (I − dt L) e_d, which diverges when dt μ > 2 — the
/// seed's gains reach dt μ ≈ 3 on sagittarius. Simulated here with the reference dynamics.
#[test]
fn explicit_in_p_discretisation_diverges_at_the_seed_gains() {
    let e = entry("sagittarius");
    let model = reference(&e);
    let design = design_for(&e, None).unwrap();
    let (y, abar, dt) =
        (&armgen_tests::hofa(&design).observer.y, &armgen_tests::hofa(&design).feedback.abar, design.dt);
    let q_star = DVector::from_vec(vec![0.3, -0.8, 0.6, 0.4, -1.1, 0.5]);
    let dist = DVector::from_vec(vec![0.2, 0.3, 0.1, 0.02, 0.005, 0.001]);
    let mu_max = nan_max(
        0.0,
        max_of(complex_eigs(&(y * model.mass_matrix(&q_star).try_inverse().unwrap())).iter().map(|z| z.re)),
    );
    println!("dt · max eig(L) at q* = {:.3}", dt * mu_max);
    let (mut q, mut qd, mut z) = (q_star.clone(), DVector::zeros(6), DVector::zeros(6));
    let mut err = Vec::new();
    for k in 0..60 {
        let mass = model.mass_matrix(&q);
        let nle = model.bias_torque(&q, &qd);
        let p = y * &qd;
        let d_hat = &z + &p;
        let mut x = DVector::zeros(12);
        x.rows_mut(0, 6).copy_from(&(&q - &q_star));
        x.rows_mut(6, 6).copy_from(&qd);
        let u = &mass * (abar * x) + &nle - &d_hat;
        // z_{k+1} = z_k + dt L (n − u − p − z_{k+1}) with p_k and u_k.
        let w = (&mass + y * dt).lu().solve(&(&nle - &u - &p - &z)).unwrap();
        z += y * w * dt;
        err.push((&dist - &d_hat).amax());
        let plant = |_: f64, q: &DVector<f64>, qd: &DVector<f64>| model.forward_dynamics(q, qd, &(&u + &dist));
        for j in 0..10 {
            (q, qd) = rk4(k as f64 * dt + j as f64 * dt / 10.0, dt / 10.0, &q, &qd, &plant);
        }
        if !err.last().unwrap().is_finite() || err.last().unwrap() > &1e3 {
            break;
        }
    }
    let shown: Vec<String> = err.iter().step_by(5).map(|x| format!("{x:.2e}")).collect();
    println!("explicit-in-p observer: |d − d̂| every 5th sample [{}]", shown.join(", "));
    assert!(dt * mu_max > 2.0);
    assert!(err.last().unwrap() > &(100.0 * err[0]), "expected divergence");
    // The generated step on the same problem converges (see the constant-disturbance test).
    let dd = dist.clone();
    let dh = run_observer(&mut generated_hofa(&q_star), &model, dt, &q_star, &move |_| dd.clone(), 60);
    let gen_err = (&dist - dh.last().unwrap()).amax();
    println!("generated observer after 60 samples: |d − d̂| = {gen_err:.2e}");
    assert!(gen_err < 0.5 * dist.amax());
}

// ---------------------------------------------------------------------------------------------
// Every design check rejects a bad spec with a message naming the file, the key, the value and a
// fix.
// ---------------------------------------------------------------------------------------------

fn seed_spec() -> String {
    std::fs::read_to_string(spec_path("sagittarius")).unwrap()
}

/// Replaces the line starting with `key` (or appends `line` to `section` when absent).
fn with_line(text: &str, key: &str, line: &str) -> String {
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
fn spec_error_for(robot_file: &std::path::Path, text: &str) -> String {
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

fn spec_error(text: &str) -> String {
    spec_error_for(&root().join("urdf/sagittarius.toml"), text)
}

fn expect(msg: &str, parts: &[&str]) {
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

// ---------------------------------------------------------------------------------------------
// The seed experiment (paper section 4, EXPERIMENT.md), through the runtime's Controller trait.
// ---------------------------------------------------------------------------------------------

struct Run {
    name: &'static str,
    rms: [f64; 6],
    /// max |e| over t ∈ [1, 5] s.
    max_late: f64,
    /// Time after which ‖e‖∞ stays below 5 % of its initial value (None: never).
    settle: Option<f64>,
    /// RMS of d − d̂ over t ∈ [1, 5] s per joint (observer only).
    obs_rms: Option<[f64; 6]>,
    diverged: Option<f64>,
}

/// 5 s at 1 kHz from q(0) = [0.2, −2, −1.5, 2.5, 3, −1], q̇(0) = 0, the seed's reference and
/// disturbance; plant = the generated forward dynamics, RK4 with 4 substeps per sample,
/// zero-order hold.
fn seed_run<C: armgen_runtime::control::Controller<6>>(name: &'static str) -> Run {
    let dt = C::DT;
    let mut st = C::init();
    let mut q = [0.2, -2.0, -1.5, 2.5, 3.0, -1.0];
    let mut qd = [0.0; 6];
    let steps = (5.0 / dt).round() as usize;
    let (mut sq, mut obs_sq, mut max_late, mut last_big) = ([0.0; 6], [0.0; 6], 0.0f64, 0.0f64);
    let [r0, _, _] = armgen_tests::seed::reference(0.0);
    let band = 0.05 * max_abs_of((0..6).map(|i| q[i] - r0[i]));
    let mut diverged = None;
    for k in 0..steps {
        let t = k as f64 * dt;
        let [r, rd, rdd] = armgen_tests::seed::reference(t);
        let mut tau = [0.0; 6];
        let status = C::step(&mut st, &q, &qd, &r, &rd, &rdd, &mut tau);
        if !status.is_ok() || !q.iter().chain(&qd).all(|x| x.is_finite() && x.abs() < 1e6) {
            diverged = Some(t);
            break;
        }
        let e: Vec<f64> = (0..6).map(|i| q[i] - r[i]).collect();
        let einf = max_abs_of(e.iter());
        if einf >= band {
            last_big = t;
        }
        for i in 0..6 {
            sq[i] += e[i] * e[i];
        }
        if t >= 1.0 {
            max_late = max_late.max(einf);
            let dh = C::disturbance_estimate(&st);
            // d̂_k estimates the disturbance of the last sample; compare with its midpoint value.
            let d = armgen_tests::seed::disturbance(t - dt / 2.0);
            for i in 0..6 {
                obs_sq[i] += (d[i] - dh[i]).powi(2);
            }
        }
        // Plant: M q̈ + C q̇ + G = τ + d(t), τ held over the sample.
        armgen_tests::seed::plant_sample(t, dt, &tau, &mut q, &mut qd);
    }
    let n = steps as f64;
    let late = (4.0 / dt).round();
    Run {
        name,
        rms: std::array::from_fn(|i| (sq[i] / n).sqrt()),
        max_late,
        settle: if diverged.is_none() && last_big < 5.0 - dt { Some(last_big + dt) } else { None },
        obs_rms: (C::NAME == "hofa").then(|| std::array::from_fn(|i| (obs_sq[i] / late).sqrt())),
        diverged,
    }
}

/// Runs the seed experiment with every committed controller and prints the comparison the paper
/// makes. Asserted: what the design guarantees (HOFA tracks; its observer removes most of the
/// disturbance, so it beats computed torque with the same feedback and no observer). The paper's
/// claims about PD and backstepping are printed, not assumed.
#[test]
fn seed_experiment() {
    use armgen_generated::sagittarius_control as ctl;
    let runs = [
        seed_run::<ctl::hofa::Hofa>("HOFA + NDO"),
        seed_run::<ctl::ct::Ct>("computed torque (HOFA gains, no observer)"),
        seed_run::<ctl::pd::Pd>("PD (seed gains and ramps)"),
        seed_run::<ctl::backstepping::Backstepping>("backstepping (seed gains and ramps)"),
    ];
    println!("seed experiment, 5 s at 1 kHz, sagittarius, d(t) = [20, 40, 10] sin 6t, [2, 0.5, 0.1] cos 6t N m");
    for r in &runs {
        let rms: Vec<String> = r.rms.iter().map(|x| format!("{x:.2e}")).collect();
        println!(
            "  {:44} RMS e [{}] rad; max |e| over [1, 5] s {:.3e}; settles (5 % band) at {}{}",
            r.name,
            rms.join(", "),
            r.max_late,
            r.settle.map_or("never".to_string(), |t| format!("{t:.3} s")),
            r.diverged.map_or(String::new(), |t| format!("; DIVERGED at t = {t:.3} s")),
        );
        if let Some(o) = r.obs_rms {
            let amp = [20.0, 40.0, 10.0, 2.0, 0.5, 0.1];
            let rel: Vec<String> = o.iter().zip(amp).map(|(e, a)| format!("{:.2e}", e / (a / 2f64.sqrt()))).collect();
            println!("  {:44} observer RMS(d − d̂) / RMS(d) over [1, 5] s: [{}]", "", rel.join(", "));
        }
    }
    let (hofa, ct) = (&runs[0], &runs[1]);
    assert!(hofa.diverged.is_none() && hofa.settle.is_some() && hofa.max_late < 0.1, "HOFA must track");
    assert!(hofa.max_late < 0.1 * ct.max_late, "the observer must remove most of the disturbance's effect");
    let o = hofa.obs_rms.unwrap();
    for (i, (e, a)) in o.iter().zip([20.0, 40.0, 10.0, 2.0, 0.5, 0.1]).enumerate() {
        assert!(e / (a / 2f64.sqrt()) < 0.5, "joint {i}: the observer misses the disturbance");
    }
}

// ---------------------------------------------------------------------------------------------
// Hardening of the printed C: fast-math builds, robots whose safe torque ignores q.
// ---------------------------------------------------------------------------------------------

/// The strict flags the generated C is compiled with everywhere.
const STRICT: [&str; 9] = [
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Wconversion",
    "-Wdouble-promotion",
    "-Wshadow",
    "-Wcast-qual",
    "-Werror",
];

fn run_cmd(cmd: &mut std::process::Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{cmd:?} failed:\n{text}");
    text
}

fn have(compiler: &str) -> bool {
    std::process::Command::new(compiler).arg("--version").output().is_ok_and(|o| o.status.success())
}

/// A C harness (compiled without fast-math) that steps every sagittarius controller once with
/// finite inputs, then with a NaN in q, in q̇ and in the reference, and checks the status bit and
/// that tau is the safe torque: gravity compensation at the last finite q (the committed spec has
/// no torque limits), from the generated `sagittarius_gravity`.
const FAST_MATH_HARNESS: &str = r#"
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "sagittarius_control.h"

static int check(const char *law, const char *what, uint32_t st, const double tau[6], const double g[6])
{
    int i, bad = 0;
    if (!(st & SAGITTARIUS_STATUS_NONFINITE_INPUT)) {
        printf("%s, %s: status %u lacks NONFINITE_INPUT\n", law, what, (unsigned)st);
        bad = 1;
    }
    for (i = 0; i < 6; ++i) {
        double d = tau[i] - g[i];
        if (!(d <= 1e-9 * (1.0 + fabs(g[i])) && -d <= 1e-9 * (1.0 + fabs(g[i])))) {
            printf("%s, %s: tau[%d] = %g, safe torque %g\n", law, what, i, tau[i], g[i]);
            bad = 1;
        }
    }
    return bad;
}

#define WITH_D_HAT , dh
#define RUN(law, extra)                                                                      \
    do {                                                                                     \
        sagittarius_##law##_state s;                                                         \
        uint32_t st;                                                                         \
        int k;                                                                               \
        sagittarius_##law##_init(&s);                                                        \
        st = sagittarius_##law##_step(&s, q, qd, q_ref, qd, zero, tau extra);                \
        if (st & 6u) {                                                                       \
            printf(#law ": finite step rejected (%u)\n", (unsigned)st);                      \
            bad = 1;                                                                         \
        }                                                                                    \
        for (k = 0; k < 3; ++k) {                                                            \
            double bq[6], bqd[6], bref[6];                                                   \
            memcpy(bq, q, sizeof bq);                                                        \
            memcpy(bqd, qd, sizeof bqd);                                                     \
            memcpy(bref, q_ref, sizeof bref);                                                \
            if (k == 0) bq[1] = NAN;                                                         \
            if (k == 1) bqd[4] = INFINITY;                                                   \
            if (k == 2) bref[0] = NAN;                                                       \
            st = sagittarius_##law##_step(&s, bq, bqd, bref, qd, zero, tau extra);           \
            bad |= check(#law, k == 0 ? "NaN q" : k == 1 ? "inf qd" : "NaN q_ref", st, tau, g); \
        }                                                                                    \
    } while (0)

int main(void)
{
    const double q[6] = {0.3, -0.7, 1.1, 0.2, -0.4, 0.9};
    const double qd[6] = {0.1, 0.2, -0.3, 0.4, -0.5, 0.6};
    const double q_ref[6] = {0.2, -0.6, 1.0, 0.1, -0.3, 0.8};
    const double zero[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    double g[6], tau[6], dh[6];
    int bad = 0;
    sagittarius_gravity(q, g);
    RUN(hofa, WITH_D_HAT);
    RUN(ct, );
    RUN(pd, );
    RUN(backstepping, );
    printf(bad ? "FAILED\n" : "guards hold\n");
    return bad;
}
"#;

/// Built with `gcc -O2 -ffast-math` and `clang -Ofast`, the generated controllers still reject a
/// NaN or infinite input and output the safe torque: the finiteness guards test bit patterns,
/// which fast-math cannot assume away (it may fold `isfinite` to 1).
#[test]
fn fast_math_builds_keep_the_finiteness_guards() {
    let gen = root().join("generated/c");
    let dir = tempdir().join("fast_math");
    std::fs::create_dir_all(&dir).unwrap();
    let harness = dir.join("harness.c");
    std::fs::write(&harness, FAST_MATH_HARNESS).unwrap();
    let mut ran = 0;
    for (cc, flags) in [("gcc", &["-O2", "-ffast-math"][..]), ("clang", &["-Ofast"][..])] {
        if !have(cc) {
            assert!(cc != "gcc", "gcc is needed for this test");
            println!("{cc} not installed: skipped");
            continue;
        }
        let mut objs = Vec::new();
        for src in ["sagittarius.c", "sagittarius_control.c"] {
            let obj = dir.join(format!("{cc}_{src}.o"));
            run_cmd(
                std::process::Command::new(cc)
                    .args(STRICT)
                    .args(flags)
                    .arg("-c")
                    .arg(gen.join(src))
                    .arg("-o")
                    .arg(&obj),
            );
            objs.push(obj);
        }
        let exe = dir.join(format!("{cc}_harness"));
        run_cmd(
            std::process::Command::new(cc)
                .args(["-std=c99", "-O0", "-I"])
                .arg(&gen)
                .arg(&harness)
                .args(&objs)
                .arg("-o")
                .arg(&exe)
                .arg("-lm"),
        );
        let out = run_cmd(&mut std::process::Command::new(&exe));
        println!("{cc} {}: {}", flags.join(" "), out.trim());
        assert!(out.contains("guards hold"), "{out}");
        ran += 1;
    }
    assert!(ran >= 1);
}

/// An all-prismatic robot's gravity does not depend on q, so its safe-torque kernel ignores q:
/// the default controller must still compile under the strict flags (gcc and clang) and its Rust
/// must mark the parameter unused.
#[test]
fn all_prismatic_default_controller_compiles_strict() {
    const URDF: &str = r#"<?xml version="1.0"?>
<robot name="gantry">
  <link name="base"/>
  <link name="carriage">
    <inertial><origin xyz="0 0 0"/><mass value="2.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="slide">
    <inertial><origin xyz="0.1 0 0"/><mass value="1.0"/><inertia ixx="0.005" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="x" type="prismatic">
    <parent link="base"/><child link="carriage"/><origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="100" velocity="1"/>
  </joint>
  <joint name="z" type="prismatic">
    <parent link="carriage"/><child link="slide"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="100" velocity="1"/>
  </joint>
</robot>
"#;
    let dir = tempdir().join("prismatic");
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("gantry.urdf");
    std::fs::write(&urdf, URDF).unwrap();
    let mut gen = armgen::Config::new(&urdf);
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    gen.default_controller();
    let out = gen.generate().unwrap();
    out.write(&dir).unwrap();
    let c = out.files.iter().find(|f| f.name == "gantry_control.c").expect("controller C");
    assert!(c.contents.contains("(void)q;"), "the safe torque ignores q and should say so");
    let rs = out.files.iter().find(|f| f.name == "gantry_control.rs").expect("controller Rust");
    assert!(rs.contents.contains("fn safe_torque(\n        _q: &[f64; DOF]"), "{}", &rs.contents[..2000]);
    for cc in ["gcc", "clang"] {
        if !have(cc) {
            assert!(cc != "gcc", "gcc is needed for this test");
            continue;
        }
        for src in ["gantry.c", "gantry_control.c"] {
            run_cmd(
                std::process::Command::new(cc)
                    .args(STRICT)
                    .arg("-c")
                    .arg(dir.join(src))
                    .arg("-o")
                    .arg(dir.join(format!("{cc}_{src}.o"))),
            );
        }
    }
}

/// An f32 generation with a controller spec produces the f32 dynamics and the f32 controllers
/// (no warning), printed from the same kernels as the f64 ones; their numbers are checked in
/// tests/f32.rs (`f32_controllers_stay_within_the_running_error_bound_of_f64`).
#[test]
fn f32_generation_emits_f32_controllers() {
    let e = entry("sagittarius");
    let mut gen = armgen::Config::from_description(description(&e));
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    gen.controller(spec_path("sagittarius"));
    let f64_out = gen.generate().unwrap();
    gen.precision(armgen::back::Precision::F32);
    let out = gen.generate().unwrap();
    let (a, b) = (out.control.as_ref().unwrap(), f64_out.control.as_ref().unwrap());
    assert_eq!(a.precision, armgen::back::Precision::F32);
    for (x, y) in a.laws.iter().zip(&b.laws) {
        assert_eq!(x.kernel.body.len(), y.kernel.body.len(), "{}: the same kernel in both precisions", x.kind.id());
        assert_eq!(x.step, y.step);
    }
    let file = |name: &str| out.files.iter().find(|f| f.name == name).unwrap_or_else(|| panic!("no {name}"));
    assert!(file("sagittarius_control.h").contents.contains("float q_hold[SAGITTARIUS_DOF];"));
    assert!(file("sagittarius_control.c").contents.contains("const uint32_t exponent = UINT32_C(0x7f800000);"));
    assert!(file("sagittarius_control.rs").contents.contains("Controller<DOF, f32> for Hofa"));
    assert!(out.warnings.iter().all(|w| !w.contains("controller")), "{:?}", out.warnings);
}

/// Every derived number is checked finite and every check fails closed on NaN: a huge dt (whose
/// sampled loop has NaN eigenvalues), gains whose ramped products overflow, and malformed TOML
/// all give an error naming the file, the key and a fix.
#[test]
fn check_derived_numbers_finite_and_toml_errors() {
    // dt = 1e100: the sampled loop's spectral radius is NaN; `NaN >= 1` is false, so the check
    // must ask for the good case.
    let t = with_line(&seed_spec(), "dt =", "dt = 1e100");
    expect(&spec_error(&t), &["bad.control.toml", "key `dt`", "spectral radius NaN"]);
    // Kp times its largest ramp factor overflows.
    let t = with_line(&seed_spec(), "kp =", "kp = [1e200, 1600.0, 400.0, 100.0, 40.0, 20.0]");
    let t = with_line(&t, "kp_ramp", "kp_ramp = { a = 0.0, b = 1e200, rho = 0.2 }");
    expect(&spec_error(&t), &["key `pd.kp`", "entry 0", "inf"]);
    // Backstepping's α̇ has c1²: 1e200² overflows.
    let t = with_line(&seed_spec(), "c1 =", "c1 = [1e200, 300.0, 3.0, 0.03, 15.0, 0.3]");
    expect(&spec_error(&t), &["key `backstepping.c1`", "entry 0", "inf"]);
    // a + b of a ramp overflows by itself.
    let t = with_line(&seed_spec(), "kd_ramp", "kd_ramp = { a = 1e308, b = 1e308, rho = 0.2 }");
    expect(&spec_error(&t), &["key `pd.kd_ramp`", "finite"]);
    // TOML syntax errors and schema errors name the position and carry a fix.
    expect(&spec_error("dt = 0.001\n[hofa\n"), &["bad.control.toml:2:", "not well-formed", "TOML syntax"]);
    expect(&spec_error("dt = \"fast\"\n"), &["bad.control.toml:1:", "invalid type"]);
    expect(&spec_error("torque_limits = false\n"), &["bad.control.toml", "missing field `dt`"]);
}

/// Gain ramps on computed torque (`[computed_torque] kp_ramp, kd_ramp`, added in law/ct.rs
/// only): the kernel matches the reference at random ramp phases, the generated C compiles under
/// the strict flags, the Rust carries the ramp rates, and at t = 0 the command is exactly that
/// of the gains scaled by the ramps' start factors a.
#[test]
fn computed_torque_gain_ramps() {
    let e = entry("sagittarius");
    let gains = "kp = [100.0, 100.0, 100.0, 100.0, 100.0, 100.0]\nkd = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]";
    let ramped = format!(
        "{}\n[computed_torque]\n{gains}\nkp_ramp = {{ a = 0.1, b = 0.9, rho = 0.2 }}\nkd_ramp = {{ a = 0.5, b = 0.5, rho = 0.5 }}\n",
        seed_spec()
    );
    let scaled = format!(
        "{}\n[computed_torque]\nkp = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0]\nkd = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0]\n",
        seed_spec()
    );
    let dir = tempdir().join("ct_ramp");
    std::fs::create_dir_all(&dir).unwrap();
    let gen_for = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let mut gen = armgen::Config::from_description(description(&e));
        gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
        gen.controller(&p);
        gen
    };
    let gen = gen_for("ramped.control.toml", &ramped);
    let report = armgen::check::control::check(&gen.generate().unwrap(), 300).unwrap();
    for row in &report.rows {
        println!("ct ramps {:44} max rel {:.2e}", row.name, row.max_rel);
    }
    assert!(report.passed(), "{report}");
    let out = gen.generate().unwrap();
    let cu = out.control.as_ref().unwrap();
    let ct = cu.laws.iter().find(|l| l.kind == Kind::of("ct").unwrap()).unwrap();
    assert_eq!(ct.step.ramps.iter().map(|r| r.name.as_str()).collect::<Vec<_>>(), ["kp", "kd"]);
    assert!(ct.doc.contains("Kp(t)") && ct.doc.contains("ramps Kp(t)"), "{}", ct.doc);
    // t = 0 (ρ^t = 1): factors a = 0.1 and 0.5, i.e. Kp = 10, Kd = 10.
    let reference_gen = gen_for("scaled.control.toml", &scaled);
    let plain = reference_gen.generate().unwrap();
    let ct0 = plain.control.as_ref().unwrap().laws.iter().find(|l| l.kind == Kind::of("ct").unwrap()).unwrap();
    let model = armgen::model::Model::from_description(&description(&e)).unwrap();
    let mut samples = armgen::check::control::Samples::new(&model, 5, 20, 2);
    for _ in 0..20 {
        let mut s = samples.sample();
        s.ramp = vec![1.0, 1.0];
        let a = armgen::check::control::run_kernel(ct, &s).unwrap().tau;
        s.ramp = Vec::new();
        let b = armgen::check::control::run_kernel(ct0, &s).unwrap().tau;
        assert!(rel(&a, &b) <= 1e-12, "{a:?} vs {b:?}");
    }
    // The printed controllers: the C compiles strictly, the Rust has the rates.
    out.write(&dir).unwrap();
    let rs = out.files.iter().find(|f| f.name == "sagittarius_control.rs").unwrap();
    let ct_mod = &rs.contents[rs.contents.find("pub mod ct {").unwrap()..];
    assert!(ct_mod[..ct_mod.find("pub mod pd {").unwrap()].contains("RAMP_RATE"));
    run_cmd(
        std::process::Command::new("gcc")
            .args(STRICT)
            .arg("-c")
            .arg(dir.join("sagittarius_control.c"))
            .arg("-o")
            .arg(dir.join("ct.o")),
    );
}

/// Runs `harness` (compiled from [`MOMENTUM_HARNESS`]) on a samples file; returns r per sample.
fn momentum_c_run(exe: &std::path::Path, samples: &std::path::Path) -> Vec<Vec<f64>> {
    run_cmd(std::process::Command::new(exe).arg(samples))
        .lines()
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// The generated Rust `<name>_control::momentum_observer` of `config`, compiled with rustc
/// against the runtime, stepped over the samples file of [`MOMENTUM_HARNESS`]; returns r.
fn momentum_rust_run(
    config: &armgen::Config,
    name: &str,
    real: &str,
    dir: &std::path::Path,
    samples: &std::path::Path,
) -> Vec<Vec<f64>> {
    let mut config = config.clone();
    config.langs(&[armgen::Lang::Rust]);
    config.generate().unwrap().write(dir).unwrap();
    let ty = if real == "float" { "f32" } else { "f64" };
    let main = dir.join(format!("{name}_main.rs"));
    std::fs::write(
        &main,
        format!(
            "#![deny(warnings)]\n#![allow(dead_code)]\ninclude!({:?});\nfn main() {{\n    use {name}_control::momentum_observer as mo;\n    \
             let text = std::fs::read_to_string(std::env::args().nth(1).unwrap()).unwrap();\n    let mut w = text.split_whitespace();\n    \
             let steps: usize = w.next().unwrap().parse().unwrap();\n    let mut s = mo::init();\n    for _ in 0..steps {{\n        \
             let x: [[{ty}; 6]; 3] = core::array::from_fn(|_| core::array::from_fn(|_| w.next().unwrap().parse::<f64>().unwrap() as {ty}));\n        \
             let mut r = [0.0; 6];\n        assert!(mo::step(&mut s, &x[0], &x[1], &x[2], &mut r));\n        \
             println!(\"{{}}\", r.iter().map(|v| format!(\"{{:e}}\", *v as f64)).collect::<Vec<_>>().join(\" \"));\n    }}\n}}\n",
            dir.join(format!("{name}_control.rs"))
        ),
    )
    .unwrap();
    let (rlib, deps) = runtime_rlib();
    let bin = dir.join(format!("{name}_rust"));
    run_cmd(
        std::process::Command::new("rustc")
            .args(["--edition", "2021", "-O"])
            .arg("-L")
            .arg(format!("dependency={}", deps.display()))
            .arg("--extern")
            .arg(format!("armgen_runtime={}", rlib.display()))
            .arg("-o")
            .arg(&bin)
            .arg(&main),
    );
    run_cmd(std::process::Command::new(&bin).arg(samples))
        .lines()
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// Steps `<NAME>_momentum_observer` (`-DNAME=…`, `-DREAL=double|float`) over a samples file: the
/// sample count, then per sample q, q̇ and the torque applied over the last sample (6 each,
/// decimal, read as double and rounded to REAL); prints r per sample (`%.17g`).
const MOMENTUM_HARNESS: &str = r#"
#include <stdio.h>
#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define FN(f) CAT(NAME, CAT(_momentum_observer_, f))
int main(int argc, char **argv)
{
    CAT(NAME, _momentum_observer_state) s;
    FILE *f;
    int steps, k, i;
    if (argc != 2 || !(f = fopen(argv[1], "r")) || fscanf(f, "%d", &steps) != 1) {
        return 2;
    }
    FN(init)(&s);
    for (k = 0; k < steps; ++k) {
        REAL x[18], r[6];
        for (i = 0; i < 18; ++i) {
            double v;
            if (fscanf(f, "%lf", &v) != 1) {
                return 2;
            }
            x[i] = (REAL)v;
        }
        if (!FN(step)(&s, x, x + 6, x + 12, r)) {
            return 3;
        }
        for (i = 0; i < 6; ++i) {
            printf(i ? " %.17g" : "%.17g", (double)r[i]);
        }
        printf("\n");
    }
    return 0;
}
"#;

/// The momentum observer printed in C, f64 and f32, on the seed arm **with a drive train**
/// (armature, viscous and Coulomb friction from a drive file), compiled with gcc and clang under
/// the strict flags (f32: plus `-Wfloat-conversion`). The plant (the numeric reference with the
/// same drive train, RK4, zero-order hold) follows the seed reference under PD + gravity +
/// friction compensation; from t = 0.5 s a contact pushes on joint 2 with 5 N m. Fed only the
/// measured q, q̇ and the applied torque, the C observer (K_o = 50 1/s):
/// * f64: equals the interpreted kernel (`armgen::control::momentum::Observer`) to 1e-9;
/// * f64 and f32: follows the first-order lag r_2 = 5 (1 − e^{−K_o (t − 0.5)}) within 3 % of the
///   contact torque, the other joints stay below 2 % of it, no estimate crosses the 1 N m
///   threshold between 0.2 s and the contact, and the threshold detector fires within the
///   documented ln(τ_c / (τ_c − h)) / K_o + 2 dt of the contact (`control::momentum`).
#[test]
fn momentum_observer_in_c_estimates_a_contact() {
    use nalgebra::DVector;
    const K_O: f64 = 50.0;
    const DT: f64 = 1e-3;
    const STEPS: usize = 1000;
    const T_CONTACT: f64 = 0.5;
    const TAU_C: f64 = 5.0;
    const THRESHOLD: f64 = 1.0;
    const JOINT: usize = 1;
    let dir = tempdir().join("momentum_c");
    std::fs::create_dir_all(&dir).unwrap();
    let robot_file = root().join("urdf/sagittarius.toml");
    let joints = armgen::Config::new(&robot_file).load().unwrap().model.joint_names();
    let drive = dir.join("arm.drive.toml");
    let mut text = String::new();
    for j in &joints {
        text += &format!("[joint.{j}]\narmature = 0.005\nviscous = 0.1\ncoulomb = 0.2\nvelocity_scale = 0.05\n");
    }
    std::fs::write(&drive, text).unwrap();
    let spec = dir.join("mo.control.toml");
    std::fs::write(&spec, format!("dt = {DT}\ntorque_limits = false\n[momentum_observer]\ngain = {K_O}\n")).unwrap();
    let config = |name: &str, p: armgen::back::Precision| {
        let mut c = armgen::Config::new(&robot_file);
        c.drive(&drive).controller(&spec).langs(&[armgen::Lang::C]).name(name).precision(p);
        c
    };
    // The plant: the reference with the drive train.
    let robot = config("mo", armgen::back::Precision::F64).load().unwrap();
    let reference = armgen_runtime::reference::Model::new(&robot.desc.to_reference()).unwrap();
    let v = |a: &[f64]| DVector::from_column_slice(a);
    assert!(reference.friction_torque(&v(&[0.3; 6])).amax() > 0.1, "the drive train has friction");
    let mut q = v(&armgen_tests::seed::reference(0.0)[0]);
    let mut qd = v(&armgen_tests::seed::reference(0.0)[1]);
    let mut applied = vec![0.0; 6];
    let mut lines = vec![STEPS.to_string()];
    let mut samples = Vec::new();
    for k in 0..STEPS {
        let t = k as f64 * DT;
        samples.push((q.as_slice().to_vec(), qd.as_slice().to_vec(), applied.clone()));
        let x: Vec<String> = q.iter().chain(qd.iter()).chain(&applied).map(|x| format!("{x:e}")).collect();
        lines.push(x.join(" "));
        let [r, rd, _] = armgen_tests::seed::reference(t);
        // (Gains low enough for the sampled loop of the light wrist joints.)
        let tau =
            reference.gravity_torque(&q) + reference.friction_torque(&qd) + (v(&r) - &q) * 50.0 + (v(&rd) - &qd) * 2.0;
        let ext = DVector::from_fn(6, |i, _| if i == JOINT && t >= T_CONTACT { TAU_C } else { 0.0 });
        let u = &tau + &ext;
        let h = DT / 4.0;
        for _ in 0..4 {
            let f = |q: &DVector<f64>, qd: &DVector<f64>| reference.forward_dynamics(q, qd, &u);
            let (k1q, k1v) = (qd.clone(), f(&q, &qd));
            let (k2q, k2v) = (&qd + &k1v * (h / 2.0), f(&(&q + &k1q * (h / 2.0)), &(&qd + &k1v * (h / 2.0))));
            let (k3q, k3v) = (&qd + &k2v * (h / 2.0), f(&(&q + &k2q * (h / 2.0)), &(&qd + &k2v * (h / 2.0))));
            let (k4q, k4v) = (&qd + &k3v * h, f(&(&q + &k3q * h), &(&qd + &k3v * h)));
            q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (h / 6.0);
            qd += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
        }
        applied = tau.as_slice().to_vec();
    }
    let samples_file = dir.join("samples.txt");
    std::fs::write(&samples_file, lines.join("\n") + "\n").unwrap();
    let harness = dir.join("harness.c");
    std::fs::write(&harness, MOMENTUM_HARNESS).unwrap();
    // The interpreted kernel on the same samples.
    let mut obs = armgen::control::momentum::Observer::new(&robot.model, &[K_O; 6], DT).unwrap();
    let interp: Vec<Vec<f64>> = samples.iter().map(|(q, qd, tau)| obs.step(q, qd, tau).to_vec()).collect();
    let bound = (TAU_C / (TAU_C - THRESHOLD)).ln() / K_O + 2.0 * DT;
    for (p, name, real) in
        [(armgen::back::Precision::F64, "mo", "double"), (armgen::back::Precision::F32, "mo_f32", "float")]
    {
        let out = config(name, p).generate().unwrap();
        assert!(out.control.as_ref().is_some_and(|c| c.momentum.is_some()), "{name}: no momentum observer");
        out.write(&dir).unwrap();
        let src = format!("{name}_control.c");
        for cc in ["gcc", "clang"] {
            if !have(cc) {
                assert!(cc != "gcc", "gcc is needed for this test");
                continue;
            }
            run_cmd(
                std::process::Command::new(cc)
                    .current_dir(&dir)
                    .args(STRICT)
                    .args(["-Wfloat-conversion", "-O2", "-c", &src, "-o"])
                    .arg(format!("{cc}_{name}.o")),
            );
        }
        let exe = dir.join(format!("{name}_harness"));
        run_cmd(
            std::process::Command::new("gcc")
                .current_dir(&dir)
                .args(["-std=c99", "-O2", "-I."])
                .arg(format!("-DNAME={name}"))
                .arg(format!("-DREAL={real}"))
                .args(["-include", &format!("{name}_control.h")])
                .arg(&harness)
                .arg(format!("gcc_{name}.o"))
                .arg("-o")
                .arg(&exe)
                .arg("-lm"),
        );
        let r = momentum_c_run(&exe, &samples_file);
        assert_eq!(r.len(), STEPS);
        // The generated Rust of the same precision gives the same estimates.
        let rust = momentum_rust_run(&config(name, p), name, real, &dir, &samples_file);
        let c_vs_rust = r
            .iter()
            .zip(&rust)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs() / y.abs().max(1.0)))
            .fold(0.0, nan_max);
        assert_eq!(rust.len(), STEPS);
        // (Both print the same program; libm's tanh/tanhf and the runtime's may differ in an ulp.)
        let tol = if real == "float" { 1e-5 } else { 1e-12 };
        assert!(c_vs_rust < tol, "{name}: C and Rust momentum observers differ by {c_vs_rust:e}");
        let vs_interp = r
            .iter()
            .zip(&interp)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs() / y.abs().max(1.0)))
            .fold(0.0, nan_max);
        let (mut worst_lag, mut worst_other, mut fired) = (0.0f64, 0.0f64, None);
        for (k, rk) in r.iter().enumerate() {
            let t = k as f64 * DT;
            if t > T_CONTACT {
                let lag = TAU_C * (1.0 - (-K_O * (t - T_CONTACT)).exp());
                worst_lag = armgen_runtime::compare::nan_max(worst_lag, (rk[JOINT] - lag).abs());
                for (_, x) in rk.iter().enumerate().filter(|(i, _)| *i != JOINT) {
                    worst_other = armgen_runtime::compare::nan_max(worst_other, x.abs());
                }
                if fired.is_none() && rk.iter().any(|x| x.abs() > THRESHOLD) {
                    fired = Some(t - T_CONTACT);
                }
            } else if t > 0.2 {
                assert!(rk.iter().all(|x| x.abs() < THRESHOLD), "{name}: false alarm at t = {t}: {rk:?}");
            }
        }
        let fired = fired.expect("the detector must fire");
        println!(
            "momentum observer C {real} (drive train, K_o = {K_O}): vs interpreted kernel {vs_interp:.1e}, vs Rust {c_vs_rust:.0e}; contact {TAU_C} N m on \
             joint 2: max |r_2 − lag| {worst_lag:.3e} N m, max |r_other| {worst_other:.3e} N m, detected after {:.1} ms \
             (bound {:.1} ms)",
            fired * 1e3,
            bound * 1e3
        );
        if p == armgen::back::Precision::F64 {
            assert!(vs_interp < 1e-9, "{name}: C vs interpreted kernel {vs_interp:e}");
        }
        assert!(worst_lag < 0.03 * TAU_C, "{name}: lag error {worst_lag}");
        assert!(worst_other < 0.02 * TAU_C, "{name}: other joints {worst_other}");
        assert!(fired <= bound, "{name}: detected after {fired} s, bound {bound} s");
    }
}
