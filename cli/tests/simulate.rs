//! `armgen simulate`: the closed loop of the generated controllers against independent facts —
//! the error dynamics the eigenvalues of F prescribe (closed form), the observer's effect, and
//! energy conservation of the plant integrator.

use armgen_cli::simulate::{run, Law, Metrics, Plant, Scenario, DOF};
use armgen_runtime::reference::Tree;
use nalgebra::DVector;
use std::path::Path;

fn tree() -> Tree {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf/sagittarius.toml");
    armgen::front::load(&path).expect("bundled robot loads").to_reference()
}

/// F's eigenvalues per joint (urdf/sagittarius.control.toml): joint i has P_i and P_{i+6}.
const P: [f64; 12] = [-5.0, -5.0, -5.0, -5.0, -5.0, -5.0, -30.0, -30.0, -30.0, -15.0, -35.0, -35.0];

/// The solution of e'' = (a + b) e' − a b e with e(0) = e0, e'(0) = v0 (a ≠ b, real).
fn analytic(a: f64, b: f64, e0: f64, v0: f64, t: f64) -> f64 {
    // e = A e^{a t} + B e^{b t}, A + B = e0, a A + b B = v0.
    let big_a = (v0 - b * e0) / (a - b);
    let big_b = e0 - big_a;
    big_a * (a * t).exp() + big_b * (b * t).exp()
}

/// Exact model, no disturbance: HOFA's tracking error follows e_i'' = −(p_i p_{i+6}) e_i +
/// (p_i + p_{i+6}) e_i' (feedback linearisation at 1 kHz with zero-order hold), and decays at
/// the rate of the slowest eigenvalue, from initial errors of up to 2.5 rad.
#[test]
fn hofa_error_decays_at_the_rate_of_f() {
    let mut sc = Scenario::seed();
    sc.disturbance = false;
    sc.duration = 2.0;
    let trace = run(&tree(), &sc, Law::Hofa, &mut |_| {}).unwrap();
    let (_, qd_ref0, _) = sc.reference(0.0);
    let e_max0 = armgen_runtime::compare::max_abs(&trace.samples[0].e);
    for i in 0..DOF {
        let (a, b) = (P[i], P[i + 6]);
        let e0 = trace.samples[0].e[i];
        let v0 = sc.qd0[i] - qd_ref0[i];
        // Whole trajectory against the closed form, within 1% of the largest initial error (the
        // residual is the 1 ms zero-order hold, measured ≈ 0.4%; see `deviation_is_discretisation`).
        let worst = trace
            .samples
            .iter()
            .map(|s| (s.e[i] - analytic(a, b, e0, v0, s.t)).abs())
            .fold(0.0, armgen_runtime::compare::nan_max);
        assert!(
            worst < 0.01 * e_max0,
            "joint {}: max |e − e_analytic| = {worst:.3e} vs max |e(0)| = {e_max0:.3}",
            i + 1
        );
        // Least-squares slope of ln|e_i| over [0.6, 1.2] s, where the fast mode has decayed by
        // ≥ e^{-6} relative to the slow one: must be the slowest eigenvalue.
        let pts: Vec<(f64, f64)> =
            trace.samples.iter().filter(|s| s.t >= 0.6 && s.t <= 1.2).map(|s| (s.t, s.e[i].abs().ln())).collect();
        let n = pts.len() as f64;
        let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
        let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
            / pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum::<f64>();
        let slowest = a.max(b);
        assert!(
            ((slope - slowest) / slowest).abs() < 0.02,
            "joint {}: fitted decay rate {slope:.3} 1/s, slowest eigenvalue of F {slowest}",
            i + 1
        );
    }
}

/// The gap between the sampled loop and the continuous closed form is the sampling: computed
/// torque (the same feedback, no observer, gains independent of dt) at half the sample time has
/// about half the deviation (first-order hold error).
#[test]
fn deviation_is_discretisation() {
    let t = tree();
    let deviation = |dt: f64| {
        let mut sc = Scenario::seed();
        sc.disturbance = false;
        sc.duration = 1.0;
        sc.dt = dt;
        let trace = run(&t, &sc, Law::Ct, &mut |_| {}).unwrap();
        let (_, qd_ref0, _) = sc.reference(0.0);
        let mut worst: f64 = 0.0;
        for i in 0..DOF {
            let (e0, v0) = (trace.samples[0].e[i], sc.qd0[i] - qd_ref0[i]);
            for s in &trace.samples {
                worst = worst.max((s.e[i] - analytic(P[i], P[i + 6], e0, v0, s.t)).abs());
            }
        }
        worst
    };
    let (coarse, fine) = (deviation(1e-3), deviation(5e-4));
    eprintln!("deviation {coarse:.3e} at 1 ms, {fine:.3e} at 0.5 ms");
    assert!((1.6..2.4).contains(&(coarse / fine)), "deviation {coarse:.3e} at 1 ms, {fine:.3e} at 0.5 ms");
}

/// The seed disturbance: with its observer HOFA's steady tracking error (RMS of ‖e‖ over
/// t ≥ 2 s) is at least 10× smaller than the same feedback without observer (computed torque).
#[test]
fn observer_reduces_steady_error_tenfold() {
    let sc = Scenario::seed();
    let t = tree();
    let hofa = Metrics::of(&run(&t, &sc, Law::Hofa, &mut |_| {}).unwrap());
    let ct = Metrics::of(&run(&t, &sc, Law::Ct, &mut |_| {}).unwrap());
    assert!(
        hofa.rms_e_2s * 10.0 < ct.rms_e_2s,
        "HOFA+NDO RMS ‖e‖ after 2 s {:.3e} vs computed torque {:.3e}",
        hofa.rms_e_2s,
        ct.rms_e_2s
    );
    // And the estimate tracks the disturbance: RMS error after 1 s under 10% of the RMS of ‖d‖
    // (≈ 32 N m).
    assert!(hofa.rms_obs_1s.unwrap() < 3.2, "RMS ‖d − d̂‖ = {:?}", hofa.rms_obs_1s);
}

/// Unforced plant without gravity: kinetic energy is conserved by the RK4 integrator at the
/// simulation's step (0.1 ms) to a relative 1e-8 over 2 s, from a fast tumbling state.
#[test]
fn unforced_plant_conserves_energy() {
    let mut plant = Plant::new(&tree(), 1.0, Some([0.0, 0.0, 0.0])).unwrap();
    plant.q = DVector::from_row_slice(&[0.2, -2.0, -1.5, 2.5, 3.0, -1.0]);
    plant.qd = DVector::from_row_slice(&[1.0, -0.8, 1.5, 2.0, -2.5, 3.0]);
    let e0 = plant.energy();
    let zero = DVector::zeros(DOF);
    let h = 1e-4;
    let mut worst: f64 = 0.0;
    for k in 0..20_000 {
        plant.rk4(k as f64 * h, h, &zero, &|_| DVector::zeros(DOF));
        worst = worst.max(((plant.energy() - e0) / e0).abs());
    }
    eprintln!("relative kinetic-energy drift over 2 s, no gravity: {worst:.3e}");
    assert!(e0 > 0.1, "the test state must move: E = {e0}");
    assert!(worst < 1e-8, "relative energy drift {worst:.3e}");
    // With gravity and no input the total energy is conserved too (a different code path).
    let mut plant = Plant::new(&tree(), 1.0, None).unwrap();
    plant.q = DVector::from_row_slice(&[0.2, -2.0, -1.5, 2.5, 3.0, -1.0]);
    let e0 = plant.energy();
    let mut worst: f64 = 0.0;
    for k in 0..10_000 {
        plant.rk4(k as f64 * h, h, &zero, &|_| DVector::zeros(DOF));
        worst = worst.max((plant.energy() - e0).abs());
    }
    eprintln!("energy drift over 1 s with gravity: {worst:.3e} J (E0 = {e0:.3} J)");
    assert!(worst < 1e-8 * (1.0 + e0.abs()), "energy drift with gravity {worst:.3e} J (E0 = {e0})");
}

/// Settling time is the first sample after the last excursion out of the 2% band.
#[test]
fn settling_time_definition() {
    use armgen_cli::simulate::{settling_time, Sample};
    let mk = |t: f64, e: f64| Sample {
        t,
        q: [0.0; DOF],
        q_ref: [0.0; DOF],
        e: [e; DOF],
        d: [0.0; DOF],
        d_hat: [0.0; DOF],
        u_c: None,
        u_f: None,
        u: [0.0; DOF],
    };
    let s = vec![mk(0.0, 1.0), mk(0.1, 0.5), mk(0.2, 0.01), mk(0.3, -0.03), mk(0.4, 0.019), mk(0.5, 0.0)];
    assert_eq!(settling_time(&s, 0), Some(0.4));
    let s = vec![mk(0.0, 1.0), mk(0.1, 0.5)];
    assert_eq!(settling_time(&s, 0), None);
}

/// RMS of ‖e‖ over t ≥ 2 s of the seed scenario under the *reference implementation* of HOFA+NDO
/// (runtime/src/reference/control.rs) with eigenvalues `p` and observer gain `c`, same loop as
/// `armgen simulate` (1 ms ZOH, RK4 at 0.1 ms).
fn reference_hofa_rms_2s(p: &[f64; 12], c: f64) -> f64 {
    use armgen_runtime::reference::control::{Common, Controller, Law as RLaw, SafeTorque};
    use nalgebra::DMatrix;
    let sc = Scenario::seed();
    let t = tree();
    let model = armgen_runtime::reference::Model::new(&t).unwrap();
    let mut abar = DMatrix::zeros(DOF, 2 * DOF);
    for i in 0..DOF {
        abar[(i, i)] = -p[i] * p[i + 6];
        abar[(i, i + DOF)] = p[i] + p[i + 6];
    }
    let mp = [25.0, 20.0, 15.0, 5.0, 1.0, 0.1];
    let y = DMatrix::from_diagonal(&DVector::from_iterator(DOF, mp.iter().map(|m| c * m)));
    let common = Common {
        dt: sc.dt,
        input_matrix: DMatrix::identity(DOF, DOF),
        limits: vec![f64::INFINITY; DOF],
        safe: SafeTorque::Gravity,
    };
    let ctl = Controller::new(&model, common, RLaw::Hofa { abar, y });
    let mut state = ctl.init();
    let mut plant = Plant::new(&t, 1.0, None).unwrap();
    plant.q = DVector::from_row_slice(&sc.q0);
    plant.qd = DVector::from_row_slice(&sc.qd0);
    let (mut sum, mut n) = (0.0, 0);
    let h = sc.dt / sc.substeps as f64;
    for k in 0..=sc.steps() {
        let tk = k as f64 * sc.dt;
        let (qr, qdr, qddr) = sc.reference(tk);
        let v = |a: [f64; DOF]| DVector::from_row_slice(&a);
        let out = ctl.step(&mut state, &plant.q, &plant.qd, &v(qr), &v(qdr), &v(qddr));
        if tk >= 2.0 - 1e-9 {
            sum += (0..DOF).map(|i| (plant.q[i] - qr[i]).powi(2)).sum::<f64>();
            n += 1;
        }
        for j in 0..sc.substeps {
            plant.rk4(tk + j as f64 * h, h, &out.tau, &|t| DVector::from_row_slice(&sc.disturbance(t)));
        }
    }
    (sum / n as f64).sqrt()
}

/// Why HOFA+NDO trails PD in the seed experiment: the observer's bandwidth (L = c m_p M⁻¹), not
/// the structure. The reference implementation with the seed's gains reproduces the generated
/// controller's steady error to 1%; a 10× observer gain (the estimate error of a first-order
/// observer against d' is ≈ |d'| / λ(L)) cuts it by more than 2× (measured 2.4×), below PD's.
/// What remains is the soft feedback (e'' stiffness p_i p_{i+6} = 150 s⁻²): doubling F too cuts it
/// further.
#[test]
fn steady_error_is_set_by_observer_bandwidth() {
    let seed = reference_hofa_rms_2s(&P, 1.0);
    let generated = Metrics::of(&run(&tree(), &Scenario::seed(), Law::Hofa, &mut |_| {}).unwrap()).rms_e_2s;
    let fast = reference_hofa_rms_2s(&P, 10.0);
    let pd = Metrics::of(&run(&tree(), &Scenario::seed(), Law::Pd, &mut |_| {}).unwrap()).rms_e_2s;
    eprintln!(
        "RMS ‖e‖ t ≥ 2 s: generated {generated:.3e}, reference c=1 {seed:.3e}, reference c=10 {fast:.3e}, PD {pd:.3e}"
    );
    assert!(((seed - generated) / generated).abs() < 0.01, "reference {seed:.3e} vs generated {generated:.3e}");
    assert!(fast < seed / 2.0 && fast < pd, "c = 10: {fast:.3e}, c = 1: {seed:.3e}, PD {pd:.3e}");
    let stiff = reference_hofa_rms_2s(&P.map(|p| 2.0 * p), 10.0);
    eprintln!("RMS ‖e‖ t ≥ 2 s, reference c=10 and 2 F: {stiff:.3e}");
    assert!(stiff < fast / 2.0, "2 F, c = 10: {stiff:.3e} vs F, c = 10: {fast:.3e}");
}

/// `armgen simulate --dt` other than the controllers' design period says, in the table and on
/// stderr, that it is a sample-period mismatch (the generated observer and ramps assume 1 ms).
#[test]
fn other_dt_is_reported_as_a_sample_period_mismatch() {
    let dir = tempfile::tempdir().unwrap();
    let run = |dt: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_armgen"))
            .args(["simulate", "--controller", "hofa", "--duration", "0.05", "--dt", dt, "--out"])
            .arg(dir.path())
            .output()
            .unwrap()
    };
    let other = run("0.0005");
    assert!(other.status.success(), "{}", String::from_utf8_lossy(&other.stderr));
    assert!(String::from_utf8_lossy(&other.stderr).contains("Sample-period mismatch"));
    let md = std::fs::read_to_string(dir.path().join("simulate.md")).unwrap();
    assert!(md.contains("Sample-period mismatch") && md.contains("every 0.0005 s"), "{md}");
    let same = run("0.001");
    assert!(same.status.success());
    assert!(!String::from_utf8_lossy(&same.stderr).contains("mismatch"));
    let md = std::fs::read_to_string(dir.path().join("simulate.md")).unwrap();
    assert!(!md.contains("Sample-period mismatch"), "{md}");
}
