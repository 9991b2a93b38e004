//! `armgen simulate`: the closed loop of the generated controllers against independent facts —
//! the error dynamics the eigenvalues of F prescribe (closed form), the observer's effect, and
//! energy conservation of the plant integrator.

use armgen_cli::simulate::{run, Law, Metrics, Plant, Scenario, Setup, DOF};
use nalgebra::DVector;
use std::path::Path;

/// The bundled arm with its seed spec, controllers generated at run time (no torque limits).
/// The law with id `id`.
fn law(id: &str) -> Law {
    Law::of(id).unwrap()
}

fn setup() -> Setup {
    Setup::bundled(false).expect("bundled robot and spec design")
}

fn tree() -> armgen_runtime::reference::Tree {
    setup().tree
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
    sc.no_disturbance();
    sc.duration = 2.0;
    let trace = run(&setup(), &sc, law("hofa"), &mut |_| {}).unwrap();
    let (_, qd_ref0, _) = sc.reference(0.0);
    let e_max0 = armgen_runtime::compare::max_abs(&trace.samples[0].e);
    for i in 0..DOF {
        let (a, b) = (P[i], P[i + 6]);
        let e0 = trace.samples[0].e[i];
        let v0 = sc.qd0[i] - qd_ref0[i];
        // Whole trajectory against the closed form, within 1% of the largest initial error (the
        // residual is the 1 ms zero-order hold, measured ≈ 0.4%; see `deviation_is_discretisation`).
        let worst =
            armgen_runtime::compare::max_abs_of(trace.samples.iter().map(|s| s.e[i] - analytic(a, b, e0, v0, s.t)));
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
    let t = setup();
    let deviation = |dt: f64| {
        let mut sc = Scenario::seed();
        sc.no_disturbance();
        sc.duration = 1.0;
        sc.dt = dt;
        let trace = run(&t, &sc, law("ct"), &mut |_| {}).unwrap();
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
    let t = setup();
    let hofa = Metrics::of(&run(&t, &sc, law("hofa"), &mut |_| {}).unwrap());
    let ct = Metrics::of(&run(&t, &sc, law("ct"), &mut |_| {}).unwrap());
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
        q: vec![0.0; DOF],
        qd: vec![0.0; DOF],
        q_ref: vec![0.0; DOF],
        e: vec![e; DOF],
        d: vec![0.0; DOF],
        d_hat: vec![0.0; DOF],
        u_c: None,
        u_f: None,
        u: vec![0.0; DOF],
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
    use armgen_runtime::reference::control::{Common, Controller, SafeTorque};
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
    let ctl = Controller::new(&model, common, std::sync::Arc::new(armgen::control::law::hofa::Reference { abar, y }));
    let mut state = ctl.init();
    let mut plant = Plant::new(&t, 1.0, None).unwrap();
    plant.q = DVector::from_column_slice(&sc.q0);
    plant.qd = DVector::from_column_slice(&sc.qd0);
    let (mut sum, mut n) = (0.0, 0);
    let h = sc.dt / sc.substeps as f64;
    for k in 0..=sc.steps() {
        let tk = k as f64 * sc.dt;
        let (qr, qdr, qddr) = sc.reference(tk);
        let v = |a: Vec<f64>| DVector::from_vec(a);
        let out = ctl.step(&mut state, &plant.q, &plant.qd, &v(qr.clone()), &v(qdr), &v(qddr));
        if tk >= 2.0 - 1e-9 {
            sum += (0..DOF).map(|i| (plant.q[i] - qr[i]).powi(2)).sum::<f64>();
            n += 1;
        }
        for j in 0..sc.substeps {
            plant.rk4(tk + j as f64 * h, h, &out.tau, &|t| DVector::from_vec(sc.disturbance(t)));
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
    let generated = Metrics::of(&run(&setup(), &Scenario::seed(), law("hofa"), &mut |_| {}).unwrap()).rms_e_2s;
    let fast = reference_hofa_rms_2s(&P, 10.0);
    let pd = Metrics::of(&run(&setup(), &Scenario::seed(), law("pd"), &mut |_| {}).unwrap()).rms_e_2s;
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

/// The interpreted controllers `simulate` generates at run time are the committed generated Rust
/// of the bundled arm (same spec), step for step: along the seed run of each law, the committed
/// `step` fed the same measurements and references gives the same torque to 1e-9 relative (the
/// two differ only in sin/cos: libm in the generated code, std in the interpreter).
#[test]
fn interpreted_controllers_are_the_generated_code() {
    use armgen::control::run::Stepper;
    use armgen_generated::sagittarius_control as sc;
    use armgen_runtime::control::Controller;
    let setup = setup();
    let mut scen = Scenario::seed();
    scen.duration = 1.0;
    // The generated crate holds the seed spec's four laws.
    for law in ["hofa", "ct", "pd", "backstepping"].map(law) {
        let trace = run(&setup, &scen, law, &mut |_| {}).unwrap();
        let mut ours = Stepper::new(&setup.unit, setup.law(law).unwrap());
        let (mut hofa, mut ct, mut pd, mut bs) =
            (sc::hofa::init(), sc::ct::init(), sc::pd::init(), sc::backstepping::init());
        let mut worst: f64 = 0.0;
        for s in &trace.samples {
            let a = |v: &[f64]| -> [f64; DOF] { v.try_into().unwrap() };
            let (qr, qdr, qddr) = scen.reference(s.t);
            let mut qd = [0.0; DOF];
            // The sample keeps q; recover q̇ from a second, independent source: the reference run's
            // next sample is not needed — any q̇ exercises the law, so use q̇_ref + 0.1 e.
            for i in 0..DOF {
                qd[i] = qdr[i] + 0.1 * s.e[i];
            }
            let (tau, _) = ours.step(&s.q, &qd, &qr, &qdr, &qddr);
            let mut want = [0.0; DOF];
            let _ = match law.id() {
                "hofa" => {
                    sc::hofa::step(&mut hofa, &a(&s.q), &qd, &a(&qr), &a(&qdr), &a(&qddr), &mut want, &mut [0.0; DOF])
                }
                "ct" => sc::ct::Ct::step(&mut ct, &a(&s.q), &qd, &a(&qr), &a(&qdr), &a(&qddr), &mut want),
                "pd" => sc::pd::Pd::step(&mut pd, &a(&s.q), &qd, &a(&qr), &a(&qdr), &a(&qddr), &mut want),
                _ => sc::backstepping::Backstepping::step(
                    &mut bs,
                    &a(&s.q),
                    &qd,
                    &a(&qr),
                    &a(&qdr),
                    &a(&qddr),
                    &mut want,
                ),
            };
            for i in 0..DOF {
                let err = (tau[i] - want[i]).abs() / want[i].abs().max(1.0);
                worst = armgen_runtime::compare::nan_max(worst, err);
            }
        }
        eprintln!("{}: interpreter vs committed generated step, worst relative difference {worst:.2e}", law.label());
        assert!(worst < 1e-9, "{}: interpreter vs generated {worst:.3e}", law.label());
    }
}

/// Anti-windup (issue 17, part 3). The plant input saturates at the robot file's efforts. A HOFA
/// controller generated *without* the limits (its observer believes its own unclipped command
/// was applied) winds up: d̂ absorbs the torque the actuator never gave and the command runs
/// away. Generated *with* the limits (what `simulate --torque-limits` does), the observer is fed
/// the applied torque and d̂ stays of the order of the true disturbance and the model torques.
#[test]
fn observer_knows_the_saturation() {
    let lim_setup = Setup::bundled(true).unwrap();
    let limits = lim_setup.design.limits.clone();
    assert!(limits.iter().all(|l| l.is_finite()), "{limits:?}");
    let mut sc = Scenario::seed();
    sc.duration = 2.0;
    sc.torque_limits = Some(limits.clone());
    let peak_d_hat = |t: &armgen_cli::simulate::Trace| {
        armgen_runtime::compare::max_abs_of(t.samples.iter().flat_map(|s| s.d_hat.iter()))
    };
    let old = run(&setup(), &sc, law("hofa"), &mut |_| {}).unwrap();
    let new = run(&lim_setup, &sc, law("hofa"), &mut |_| {}).unwrap();
    let (mo, mn) = (Metrics::of(&old), Metrics::of(&new));
    eprintln!(
        "saturated seed run, 2 s: unaware observer peak |u| {:.3e} N m, peak |d̂| {:.3e}; aware peak |u| {:.3e}, peak |d̂| {:.3e}; saturated steps {}",
        mo.peak_u,
        peak_d_hat(&old),
        mn.peak_u,
        peak_d_hat(&new),
        new.saturated_steps
    );
    assert!(mo.peak_u > 1e4, "the unaware design should wind up: peak |u| {:.3e}", mo.peak_u);
    assert!(new.saturated_steps > 100, "the aware run must actually saturate: {} steps", new.saturated_steps);
    let lmax = armgen_runtime::compare::nan_max(0.0, armgen_runtime::compare::max_of(limits.iter()));
    assert!(mn.peak_u <= lmax * (1.0 + 1e-12), "aware command {:.3e} above the largest limit {lmax}", mn.peak_u);
    // Bounded estimate: below the seed disturbance's peak (40 N m) plus the largest model torque
    // the arm can demand at these states (gravity + inertia, well below 100 N m here).
    assert!(peak_d_hat(&new) < 200.0, "aware observer estimate {:.3e}", peak_d_hat(&new));
    assert!(peak_d_hat(&old) > 10.0 * peak_d_hat(&new), "old {:.3e} new {:.3e}", peak_d_hat(&old), peak_d_hat(&new));
}

fn armgen(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_armgen"))
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .args(args)
        .output()
        .unwrap()
}

fn json(dir: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("simulate.json")).unwrap();
    serde_json::from_str::<serde_json::Value>(&text).unwrap().as_array().unwrap().clone()
}

/// A plant 10× lighter than the model: every seed controller diverges (HOFA within 10 ms), the run
/// does not abort, every row says when, and simulate.json says `diverged` with the time.
#[test]
fn divergence_is_a_row_not_an_abort() {
    let dir = tempfile::tempdir().unwrap();
    let o = armgen(&["simulate", "--mass-scale", "0.1", "--duration", "1", "--out", dir.path().to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}{}", out, String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("| HOFA+NDO | diverged at t = "), "{out}");
    let rows = json(dir.path());
    assert_eq!(rows.len(), 4);
    let hofa = rows.iter().find(|r| r["controller"] == "hofa").unwrap();
    assert_eq!(hofa["diverged"], true);
    let t = hofa["diverged_at_s"].as_f64().unwrap();
    assert!(t > 0.0 && t < 0.01, "HOFA diverged at {t}");
    // --mismatch is the documented alias of --mass-scale.
    let o2 = armgen(&[
        "simulate",
        "--mismatch",
        "0.1",
        "--laws",
        "hofa",
        "--duration",
        "0.1",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o2.status.success());
    assert_eq!(json(dir.path())[0]["diverged_at_s"].as_f64(), Some(t));
}

/// simulate.json carries the fields the issue lists, finite, for a run that converges; they
/// agree with the Markdown table.
#[test]
fn json_has_the_listed_fields() {
    let dir = tempfile::tempdir().unwrap();
    let o = armgen(&["simulate", "--laws", "hofa,pd", "--duration", "1.5", "--out", dir.path().to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = json(dir.path());
    assert_eq!(rows.iter().map(|r| r["controller"].as_str().unwrap()).collect::<Vec<_>>(), ["hofa", "pd"]);
    for r in &rows {
        for k in ["rms_error", "rms_error_after_1s", "max_error_after_1s", "peak_torque"] {
            let v = r[k].as_f64().unwrap_or(f64::NAN);
            assert!(v.is_finite() && v > 0.0, "{k} = {v}");
        }
        assert!(r.get("settling_s").is_some());
        assert_eq!(r["diverged"], false);
    }
    let md = std::fs::read_to_string(dir.path().join("simulate.md")).unwrap();
    let rms = rows[0]["rms_error"].as_f64().unwrap();
    assert!(md.contains(&format!("| HOFA+NDO | {rms:.3e} |")), "{md}");
    // The seed run moves faster than the observer's checked range (the robot file's limit, pi rad/s):
    // the peak velocities are in the JSON and the note names the joints that exceed it.
    let peak: Vec<f64> =
        rows[0]["peak_velocity_per_joint"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap_or(f64::NAN)).collect();
    assert_eq!(peak.len(), DOF);
    assert!(peak.iter().all(|v| v.is_finite()) && peak.iter().any(|v| *v > 3.0), "{peak:?}");
    assert!(md.contains("Observer velocity range") && md.contains("joint 2: "), "{md}");
    assert!(md.contains("Margins along the reference") && md.contains("hofa margins"), "{md}");
}

/// Any arm: planar2 (URDF). With no spec given, the spec beside the robot file
/// (urdf/planar2.control.toml) is used. With a spec of our own (no limits, PD with gravity
/// compensation), generated at run time: without disturbance the exact-model HOFA and
/// computed-torque loops converge (RMS error after 1 s far below the initial 0.2 rad offset),
/// on the generic reference (a sinusoid per joint).
#[test]
fn simulate_any_robot() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let o = armgen(&["simulate", "--robot", "urdf/planar2.urdf", "--duration", "0.5", "--out", out]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("planar2.control.toml"), "{err}");
    assert_eq!(json(dir.path()).len(), 4);
    let spec = dir.path().join("mine.control.toml");
    std::fs::write(&spec, "dt = 0.001\ntorque_limits = false\n[pd]\nkp = [400.0, 400.0]\nkd = [40.0, 40.0]\ngravity_compensation = true\n").unwrap();
    let o = armgen(&[
        "simulate",
        "--robot",
        "urdf/planar2.urdf",
        "--controller",
        spec.to_str().unwrap(),
        "--no-disturbance",
        "--duration",
        "3",
        "--out",
        out,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = json(dir.path());
    assert_eq!(rows.iter().map(|r| r["controller"].as_str().unwrap()).collect::<Vec<_>>(), ["hofa", "ct", "pd"]);
    for r in &rows {
        let e = r["rms_error_after_1s"].as_f64().unwrap_or(f64::NAN);
        eprintln!("planar2 {}: RMS ‖e‖ after 1 s {e:.3e}", r["controller"]);
        assert_eq!(r["diverged"], false);
        let bound = if r["controller"] == "pd" { 0.1 } else { 1e-3 };
        assert!(e < bound, "{}: {e}", r["controller"]);
    }
    // A spec that does not exist, and a law the spec does not design: clear errors.
    let bad = armgen(&["simulate", "--robot", "urdf/planar2.urdf", "--controller", "nonexistent.toml", "--out", out]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("nonexistent.toml"));
    let bad = armgen(&[
        "simulate",
        "--robot",
        "urdf/planar2.urdf",
        "--controller",
        spec.to_str().unwrap(),
        "--laws",
        "backstepping",
        "--out",
        out,
    ]);
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(1), "{msg}");
    assert!(msg.contains("designs no backstepping") && msg.contains("fix:"), "{msg}");
}

/// Actuation delay: K samples of delay shift the applied torque; with the exact model and no
/// disturbance, computed torque still converges at one sample, and the first command reaches the
/// plant K samples late (so the first K samples are unforced: the error grows by gravity alone).
#[test]
fn delay_shifts_the_actuation() {
    let setup = setup();
    let mut sc = Scenario::seed();
    sc.no_disturbance();
    sc.duration = 2.0;
    let base = run(&setup, &sc, law("ct"), &mut |_| {}).unwrap();
    sc.delay = 1;
    let late = run(&setup, &sc, law("ct"), &mut |_| {}).unwrap();
    let (mb, ml) = (Metrics::of(&base), Metrics::of(&late));
    eprintln!(
        "computed torque, no disturbance: RMS ‖e‖ t≥1 s {:.3e} (no delay) {:.3e} (1 sample)",
        mb.rms_e_1s, ml.rms_e_1s
    );
    assert!(ml.diverged.is_none() && ml.rms_e_1s < 0.05, "{ml:?}");
    assert!(late.samples[1].q != base.samples[1].q, "a delay must change the run");
    // Unforced over the first sample: the plant at t = dt equals a plant given zero torque.
    let mut plant = Plant::new(&setup.tree, 1.0, None).unwrap();
    plant.q = DVector::from_column_slice(&sc.q0);
    plant.qd = DVector::from_column_slice(&sc.qd0);
    let h = sc.dt / sc.substeps as f64;
    for j in 0..sc.substeps {
        plant.rk4(j as f64 * h, h, &DVector::zeros(DOF), &|_| DVector::zeros(DOF));
    }
    for i in 0..DOF {
        assert!((late.samples[1].q[i] - plant.q[i]).abs() < 1e-15, "joint {i}");
    }
}

/// The margins armgen computes (linearised sampled loop) against the nonlinear simulation: at
/// states along the seed run (the start, at rest, where the lightest-plant instability sets in),
/// HOFA+NDO's lower inertia-scale bound predicts the seed run: 10% inside it the run survives,
/// 10% outside it diverges. The generation-time margin (random configurations within the
/// limits) is at least as conservative.
#[test]
fn margins_predict_the_simulation() {
    let setup = setup();
    let sc = Scenario::seed();
    let reference = setup.robot.reference().unwrap();
    let at = vec![(DVector::from_column_slice(&sc.q0), DVector::from_column_slice(&sc.qd0))];
    let m = setup.design.margins_at(&reference, law("hofa"), &at).unwrap();
    let (lo, _) = m.inertia_scale.unwrap();
    let general = setup.design.margins.iter().find(|m| m.kind == law("hofa")).unwrap();
    eprintln!(
        "HOFA lower inertia scale: {lo:.4} at q(0) of the seed run, {:?} at the generation-time states",
        general.inertia_scale
    );
    assert!(general.inertia_scale.unwrap().0 >= lo * 0.999);
    let mut sc = sc;
    sc.duration = 1.0;
    for (scale, diverges) in [(lo * 1.1, false), (lo * 0.9, true)] {
        sc.mass_scale = scale;
        let t = run(&setup, &sc, law("hofa"), &mut |_| {}).unwrap();
        eprintln!("mass scale {scale:.4}: diverged {:?}", t.diverged);
        assert_eq!(t.diverged.is_some(), diverges, "mass scale {scale:.4} (bound {lo:.4}): diverged {:?}", t.diverged);
    }
}

/// `simulate --scenarios`: six scenarios × the chosen controllers, in scenarios.md and
/// scenarios.json; PD with the seed gains diverges at plant mass ×0.5 (issue 17), HOFA+NDO does not.
#[test]
fn scenario_table() {
    let dir = tempfile::tempdir().unwrap();
    let o = armgen(&[
        "simulate",
        "--scenarios",
        "--laws",
        "hofa,pd",
        "--duration",
        "1.5",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(dir.path().join("scenarios.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 6);
    let half = rows.iter().find(|r| r["scenario"] == "plant mass ×0.5").unwrap();
    let res = half["results"].as_array().unwrap();
    assert_eq!(res[0]["controller"], "hofa");
    assert_eq!(res[0]["diverged"], false);
    assert_eq!(res[1]["diverged"], true);
    assert!(out.contains("| plant mass ×0.5 | PD | diverged at t = "), "{out}");
    assert!(std::fs::read_to_string(dir.path().join("scenarios.md"))
        .unwrap()
        .contains("| one sample delay | HOFA+NDO |"));
}

/// The tuned spec (urdf/sagittarius.tuned.control.toml: F = (−7, −35) per joint, c = 10) wins
/// the seed experiment honestly: HOFA+NDO's RMS ‖e‖ after 1 s is below PD's and backstepping's
/// (measured over 5 s: 1.49e-2 vs 3.22e-2 and 7.06e-2), and it survives half the plant mass and
/// one sample of delay, where both baselines diverge.
#[test]
fn tuned_spec_beats_the_baselines() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let (robot, _) = armgen_cli::simulate::cli::bundled().unwrap();
    let spec =
        armgen::control::spec::Spec::load(&root.join("urdf/sagittarius.tuned.control.toml"), &robot.model).unwrap();
    let tuned = Setup::new(robot, spec, false).unwrap();
    let mut sc = Scenario::seed();
    sc.duration = 3.0;
    let m = |setup: &Setup, sc: &Scenario, law| Metrics::of(&run(setup, sc, law, &mut |_| {}).unwrap());
    let hofa = m(&tuned, &sc, law("hofa"));
    let pd = m(&tuned, &sc, law("pd"));
    let bs = m(&tuned, &sc, law("backstepping"));
    eprintln!("tuned, 3 s: HOFA {:.3e}, PD {:.3e}, backstepping {:.3e}", hofa.rms_e_1s, pd.rms_e_1s, bs.rms_e_1s);
    assert!(hofa.rms_e_1s < 0.6 * pd.rms_e_1s && hofa.rms_e_1s < 0.3 * bs.rms_e_1s);
    for (what, f) in [
        ("mass ×0.5", &(|s: &mut Scenario| s.mass_scale = 0.5) as &dyn Fn(&mut Scenario)),
        ("delay 1", &|s| s.delay = 1),
    ] {
        let mut v = sc.clone();
        v.duration = 1.5;
        f(&mut v);
        assert!(m(&tuned, &v, law("hofa")).diverged.is_none(), "{what}: tuned HOFA diverged");
        assert!(m(&tuned, &v, law("pd")).diverged.is_some(), "{what}: seed PD should diverge");
    }
}

/// `--velocity-limit`: the reference the controller sees starts at q(0) and approaches q_ref at no
/// more than the robot file's speeds, so the large initial error of the seed run no longer
/// commands HOFA's full initial torque spike.
#[test]
fn velocity_limited_reference_lowers_the_initial_spike() {
    let setup = setup();
    let mut sc = Scenario::seed();
    sc.duration = 1.0;
    let plain = Metrics::of(&run(&setup, &sc, law("hofa"), &mut |_| {}).unwrap());
    let vmax: Vec<f64> = setup.robot.model.bodies.iter().map(|b| b.limits.velocity.unwrap()).collect();
    sc.velocity_limit = Some(vmax.clone());
    let trace = run(&setup, &sc, law("hofa"), &mut |_| {}).unwrap();
    let limited = Metrics::of(&trace);
    eprintln!(
        "HOFA peak |u| over 1 s: {:.1} N m plain, {:.1} N m velocity-limited reference",
        plain.peak_u, limited.peak_u
    );
    // Measured 45 N m against 79 N m: what remains is gravity and the seed disturbance.
    assert!(limited.peak_u < 0.7 * plain.peak_u);
    // The filtered reference moves by at most vmax dt per sample (the seed reference's own
    // speed, at most 0.9 rad/s, is below every vmax).
    for w in trace.samples.windows(2) {
        for (i, v) in vmax.iter().enumerate() {
            let step = (w[1].q_ref[i] - w[0].q_ref[i]).abs();
            assert!(step <= v * sc.dt * (1.0 + 1e-9), "joint {i} at t = {}: {step}", w[1].t);
        }
    }
}

/// The momentum observer's kernel against the reference dynamics: after the priming sample at
/// (q_0, q̇_0), one more sample gives r_1 = K (p_1 − p_0 − dt (τ_0 + C(q_1, q̇_1)ᵀ q̇_1 − G(q_1))),
/// with M, C, G the reference's dense matrices (the kernel uses p = M q̇ by an O(n) pass,
/// Ṁ q̇ − C q̇ for Cᵀ q̇, Newton–Euler for G).
#[test]
fn momentum_observer_kernel_matches_the_reference() {
    use armgen::control::momentum::Observer;
    let setup = setup();
    let reference = setup.robot.reference().unwrap();
    let (k, dt) = (vec![30.0; DOF], 1e-3);
    let mut obs = Observer::new(&setup.robot.model, &k, dt).unwrap();
    let q0 = [0.3, -1.1, 0.7, 2.0, -0.4, 1.2];
    let qd0 = [0.5, -0.2, 0.9, -1.5, 2.0, 0.3];
    let q1 = [0.31, -1.12, 0.72, 1.98, -0.38, 1.21];
    let qd1 = [0.4, -0.1, 1.0, -1.2, 1.8, 0.5];
    let tau0 = [1.0, -2.0, 0.5, 0.3, -0.1, 0.05];
    assert_eq!(obs.step(&q0, &qd0, &[0.0; DOF]), &[0.0; DOF]);
    let r = obs.step(&q1, &qd1, &tau0).to_vec();
    let v = |a: &[f64]| DVector::from_column_slice(a);
    let p = |q: &[f64], qd: &[f64]| reference.mass_matrix(&v(q)) * v(qd);
    let beta = reference.coriolis_matrix(&v(&q1), &v(&qd1)).transpose() * v(&qd1) - reference.gravity_torque(&v(&q1));
    let want = (p(&q1, &qd1) - p(&q0, &qd0) - (v(&tau0) + beta) * dt) * k[0];
    let err = (DVector::from_vec(r) - &want).amax();
    eprintln!("momentum observer vs reference: max |Δr| = {err:.2e} N m (|r| ~ {:.2e})", want.amax());
    assert!(err < 1e-9 * want.amax().max(1.0), "{err:e}");
    assert!(armgen::control::momentum::check_gain(&[600.0; DOF], dt, DOF).is_err());
}

/// Collision detection: the seed arm tracks the seed reference under HOFA+NDO (no disturbance);
/// from t = 0.5 s a contact pushes on joint 2 with 5 N m. The momentum observer (K_o = 50 1/s,
/// fed the measured q, q̇ and the applied torque only) estimates it with the first-order lag
/// r_2 = 5 (1 − e^{−K_o (t − 0.5)}) to within 3% of the contact torque, the other joints stay
/// below 2% of it, and a threshold of 1 N m fires within ln(5/4) / K_o + 2 dt ≈ 6.5 ms of the
/// contact (the lag's time to 1 N m, plus the sample that first sees it).
#[test]
fn momentum_observer_detects_a_contact() {
    use armgen::control::momentum::Observer;
    let setup = setup();
    let (k_o, t_contact, tau_c, threshold) = (50.0, 0.5, 5.0, 1.0);
    let mut sc = Scenario::seed();
    sc.no_disturbance();
    let mut plant = Plant::new(&setup.tree, 1.0, None).unwrap();
    plant.q = DVector::from_column_slice(&sc.q0);
    plant.qd = DVector::from_column_slice(&sc.qd0);
    let mut ctl = armgen::control::run::Stepper::new(&setup.unit, setup.law(law("hofa")).unwrap());
    let mut obs = Observer::new(&setup.robot.model, &[k_o; DOF], sc.dt).unwrap();
    let h = sc.dt / sc.substeps as f64;
    let mut applied = vec![0.0; DOF];
    let (mut worst_lag, mut worst_other, mut fired) = (0.0f64, 0.0f64, None);
    for step in 0..1000 {
        let t = step as f64 * sc.dt;
        let q: Vec<f64> = plant.q.iter().copied().collect();
        let qd: Vec<f64> = plant.qd.iter().copied().collect();
        let r = obs.step(&q, &qd, &applied).to_vec();
        let (qr, qdr, qddr) = sc.reference(t);
        let (u, _) = ctl.step(&q, &qd, &qr, &qdr, &qddr);
        if t > t_contact {
            worst_lag = worst_lag.max((r[1] - tau_c * (1.0 - (-k_o * (t - t_contact)).exp())).abs());
            for (_, ri) in r.iter().enumerate().filter(|(i, _)| *i != 1) {
                worst_other = worst_other.max(ri.abs());
            }
            if fired.is_none() && r.iter().any(|x| x.abs() > threshold) {
                fired = Some(t - t_contact);
            }
        } else if t > 0.2 {
            // Past the tracking loop's start-up (its large torques are not external, but the
            // rectangle rule's error on them is of the order of the threshold).
            assert!(r.iter().all(|x| x.abs() < threshold), "false alarm at t = {t}: {r:?}");
        }
        let ext = DVector::from_fn(DOF, |i, _| if i == 1 && t >= t_contact { tau_c } else { 0.0 });
        let u_vec = DVector::from_vec(u.clone());
        for j in 0..sc.substeps {
            plant.rk4(t + j as f64 * h, h, &u_vec, &|_| ext.clone());
        }
        applied = u;
    }
    let fired = fired.expect("the detector must fire");
    let bound = (tau_c / (tau_c - threshold)).ln() / k_o + 2.0 * sc.dt;
    eprintln!(
        "contact {tau_c} N m on joint 2: max |r_2 − lag| = {worst_lag:.3e} N m, max |r_other| = {worst_other:.3e} N m, \
         detected after {:.1} ms (bound {:.1} ms)",
        fired * 1e3,
        bound * 1e3
    );
    assert!(worst_lag < 0.03 * tau_c, "lag error {worst_lag}");
    assert!(worst_other < 0.02 * tau_c, "other joints {worst_other}");
    assert!(fired <= bound, "detected after {fired} s, bound {bound} s");
}

/// Design from specifications: `[hofa] settling_time` and `damping` choose the eigenvalues
/// (slow −ln 50 / t_s, fast × (ζ + √(ζ²−1)) / (ζ − √(ζ²−1))), `[observer] bandwidth` chooses c.
/// On planar2 with a set-point, the computed-torque loop (the same feedback, exact model) settles
/// each joint at the closed form's 2% time of e0 (λf e^{λs t} − λs e^{λf t}) / (λf − λs) (≈ 0.52 s
/// for t_s = 0.5 s, ζ = 1.5), and the observer's slowest mode over the design states is the
/// bandwidth asked for.
#[test]
fn design_from_settling_time_and_bandwidth() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let robot = armgen::Config::new(root.join("urdf/planar2.urdf")).load().unwrap();
    let text =
        "dt = 0.001\ntorque_limits = false\n[hofa]\nsettling_time = 0.5\ndamping = 1.5\n[observer]\nbandwidth = 80.0\n";
    let spec = armgen::control::spec::Spec::parse(text, Path::new("t.control.toml"), &robot.model).unwrap();
    let setup = Setup::new(robot, spec, false).unwrap();
    let d = &setup.design;
    assert!(d.notes.iter().any(|n| n.contains("chosen from settling_time")), "{:?}", d.notes);
    assert!(d.notes.iter().any(|n| n.contains("chosen for bandwidth 80")), "{:?}", d.notes);
    let lmin = d.law::<armgen::control::law::hofa::HofaDesign>().unwrap().observer.l_range.0;
    assert!((lmin - 80.0).abs() < 1e-6 * 80.0, "slowest observer mode {lmin}");
    let mut sc = Scenario::for_robot(&setup.robot, d.dt);
    sc.setpoint = true;
    sc.no_disturbance();
    sc.duration = 2.0;
    let m = Metrics::of(&run(&setup, &sc, law("ct"), &mut |_| {}).unwrap());
    let (zeta, ts) = (1.5f64, 0.5f64);
    let ratio = (zeta + (zeta * zeta - 1.0).sqrt()) / (zeta - (zeta * zeta - 1.0).sqrt());
    let want = (50.0 * ratio / (ratio - 1.0)).ln() / (50.0f64.ln() / ts);
    for (i, s) in m.settling.iter().enumerate() {
        let s = s.expect("settles");
        eprintln!("joint {}: settling {s:.3} s, closed form {want:.3} s", i + 1);
        assert!((s - want).abs() < 0.03, "joint {}: {s} vs {want}", i + 1);
    }
    let bad = armgen::control::spec::Spec::parse(
        "dt = 0.001\n[hofa]\nsettling_time = 0.5\ndamping = 0.7\n",
        Path::new("t.control.toml"),
        &setup.robot.model,
    )
    .unwrap_err()
    .to_string();
    assert!(bad.contains("hofa.damping") && bad.contains("2×2 block"), "{bad}");
}

/// The tuned spec's controllers.
fn tuned_setup() -> (Setup, armgen::control::spec::Spec) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let (robot, _) = armgen_cli::simulate::cli::bundled().unwrap();
    let spec =
        armgen::control::spec::Spec::load(&root.join("urdf/sagittarius.tuned.control.toml"), &robot.model).unwrap();
    (Setup::new(robot, spec.clone(), false).unwrap(), spec)
}

/// `--equal-peak-torque`: the chosen PD and backstepping gains, run again here from the returned
/// spec, reach HOFA+NDO's peak torque within the tolerance; the gains are the spec's scaled by
/// α² and α; and at that equal peak HOFA+NDO still has the smallest RMS error after 1 s.
#[test]
fn equal_peak_torque_gains() {
    use armgen_cli::simulate::{equal_peak, PEAK_TOLERANCE};
    let (setup, spec) = tuned_setup();
    let mut sc = Scenario::seed();
    sc.duration = 2.0;
    let laws = [law("hofa"), law("pd"), law("backstepping")];
    let (scaled, chosen) = equal_peak(&setup, &spec, false, &sc, law("hofa"), &laws).unwrap();
    assert_eq!(chosen.len(), 2);
    let again = setup.redesign(&scaled, false).unwrap();
    let m = |law| Metrics::of(&run(&again, &sc, law, &mut |_| {}).unwrap());
    let hofa = m(law("hofa"));
    for c in &chosen {
        eprintln!("{}", c.note());
        assert!((c.alpha - 1.0).abs() > 1e-3, "{}: the seed gains already matched?", c.law.label());
        let got = m(c.law);
        let rel = (got.peak_u / hofa.peak_u - 1.0).abs();
        assert!(rel < PEAK_TOLERANCE, "{}: peak {} vs HOFA {} ({rel:e})", c.law.label(), got.peak_u, hofa.peak_u);
        assert!(
            hofa.rms_e_1s < got.rms_e_1s,
            "{}: {:.3e} beats HOFA {:.3e}",
            c.law.label(),
            got.rms_e_1s,
            hofa.rms_e_1s
        );
    }
    use armgen::control::law::pd::PdSpec;
    let (pd0, pd1) = (spec.law::<PdSpec>().unwrap(), scaled.law::<PdSpec>().unwrap());
    let a = chosen.iter().find(|c| c.law == law("pd")).unwrap().alpha;
    for i in 0..DOF {
        assert!((pd1.kp[i] - pd0.kp[i] * a * a).abs() <= 1e-12 * pd0.kp[i].abs());
        assert!((pd1.kd[i] - pd0.kd[i] * a).abs() <= 1e-12 * pd0.kd[i].abs());
    }
}

/// Margins along the reference (the loop linearised at instants of the seed run's reference,
/// with its velocity and acceleration) against the nonlinear simulation of the tuned HOFA+NDO:
/// 5% inside the lower inertia-scale bound the run survives 5 s, 10% outside it diverges.
#[test]
fn margins_along_the_reference_predict_the_simulation() {
    let (setup, _) = tuned_setup();
    let mut sc = Scenario::seed();
    let m = armgen_cli::simulate::margins_along(&setup, &sc, law("hofa"), 8).unwrap().unwrap();
    assert_eq!(m.points, 8);
    let (lo, hi) = m.inertia_scale.unwrap();
    eprintln!("{}", m.note());
    assert!(lo > 0.1 && lo < 1.0 && hi > 1.0, "{lo} {hi}");
    for (scale, diverges) in [(lo * 1.05, false), (lo * 0.9, true)] {
        sc.mass_scale = scale;
        let t = run(&setup, &sc, law("hofa"), &mut |_| {}).unwrap();
        eprintln!("mass scale {scale:.4}: diverged {:?}", t.diverged);
        assert_eq!(t.diverged.is_some(), diverges, "mass scale {scale:.4} (bound {lo:.4}): diverged {:?}", t.diverged);
    }
}
