//! The margins' report confirmed by the nonlinear sampled loop: `generate`'s worst operating
//! point of the seed spec's PD, held as a set-point with the sampled law (the reference
//! implementation, zero-order-hold torque) on the reference plant (RK4 at dt / 4, integrated
//! independently of the linearisation), diverges; with the gain scale or the dt the report
//! names as stabilising (taken a little inside the boundary), the same hold converges; and a
//! little outside it, it does not settle (it runs away or keeps oscillating at the sample rate).

use super::*;
use armgen::control::common::Base;
use armgen::control::law::LawDesign;
use armgen_runtime::reference::control::Controller;
use armgen_runtime::reference::Model as Reference;
use std::sync::Arc;

/// How a held set-point ended.
#[derive(Debug, PartialEq)]
enum Hold {
    /// |q − q*| passed 1 rad (or went non-finite) at this time (s).
    Diverged(f64),
    /// Still bounded after the run: the largest |q̇| over its last tenth and |q − q*| at its end.
    Bounded { late_speed: f64, offset: f64 },
}

/// Holds q* as the set-point (q_ref = q*, q̇_ref = q̈_ref = 0) for `seconds`, from q* at rest,
/// the gain ramps at their final value, no saturation.
fn hold(reference: &Reference, base: &Base, law: &dyn LawDesign, q_star: &DVector<f64>, seconds: f64) -> Hold {
    let n = q_star.len();
    let mut common = base.reference_common();
    common.limits = vec![f64::INFINITY; n];
    let dt = common.dt;
    let ctl = Controller::new(reference, common, law.reference());
    let mut st = ctl.init();
    st.ramp = vec![0.0; st.ramp.len()];
    let zero = DVector::zeros(n);
    let (mut q, mut qd) = (q_star.clone(), DVector::zeros(n));
    let steps = (seconds / dt).round() as usize;
    let mut late_speed = 0.0f64;
    let sub = 4;
    let h = dt / sub as f64;
    for k in 0..steps {
        let tau = ctl.step(&mut st, &q, &qd, q_star, &zero, &zero).tau;
        let acc = |q: &DVector<f64>, qd: &DVector<f64>| reference.forward_dynamics(q, qd, &tau);
        for _ in 0..sub {
            let (k1q, k1v) = (qd.clone(), acc(&q, &qd));
            let (k2q, k2v) = (&qd + &k1v * (h / 2.0), acc(&(&q + &k1q * (h / 2.0)), &(&qd + &k1v * (h / 2.0))));
            let (k3q, k3v) = (&qd + &k2v * (h / 2.0), acc(&(&q + &k2q * (h / 2.0)), &(&qd + &k2v * (h / 2.0))));
            let (k4q, k4v) = (&qd + &k3v * h, acc(&(&q + &k3q * h), &(&qd + &k3v * h)));
            q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (h / 6.0);
            qd += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
        }
        let offset = max_abs_of((&q - q_star).iter());
        // max_abs_of is NaN for a NaN entry: a non-finite state is a divergence.
        if offset.is_nan() || offset > 1.0 {
            return Hold::Diverged((k + 1) as f64 * dt);
        }
        if k >= steps - steps / 10 {
            late_speed = nan_max(late_speed, max_abs_of(qd.iter()));
        }
    }
    Hold::Bounded { late_speed, offset: max_abs_of((&q - q_star).iter()) }
}

/// Settled: bounded near q* (PD without gravity compensation holds it with a steady error) and
/// at rest over the run's last tenth.
fn converged(h: &Hold) -> bool {
    matches!(h, Hold::Bounded { late_speed, offset } if *late_speed < 1e-3 && *offset < 0.5)
}

/// Unstable: ran away, or still oscillating fast at the end (the growing sampled mode, an
/// eigenvalue near −1, is bounded by the nonlinearity into a cycle at the sample rate).
fn unstable(h: &Hold) -> bool {
    match h {
        Hold::Diverged(_) => true,
        Hold::Bounded { late_speed, .. } => *late_speed > 1.0,
    }
}

#[test]
fn seed_pd_worst_point_diverges_and_the_reported_remedies_converge() {
    let e = entry("sagittarius");
    let design = design_for(&e, None).unwrap();
    let reference = reference(&e);
    let pd = kind("pd");
    let m = design.margins.iter().find(|m| m.kind == pd).expect("the seed spec designs PD");
    let note = m.note();
    println!("{note}");
    assert!(m.inertia_scale.is_none(), "the seed PD is reported unstable at the nominal model: {note}");
    let w = m.worst.as_ref().expect("the report names its worst operating point");
    assert!(w.radius > 1.0 && w.radius == m.nominal_radius, "{note}");
    assert!(note.contains("worst of the") && note.contains("mode dominated by joint"), "{note}");
    assert!(note.contains("the spec's numbers come from: the seed paper"), "{note}");
    let r = m.remedy.as_ref().expect("an unstable loop gets a remedy");
    let (alpha, dt) = (r.gain_scale.expect("PD's gains scale"), r.dt.expect("a shorter dt helps"));
    assert!(alpha < 1.0 && dt < design.dt, "{r:?}");
    // The set-point test needs the operating point at rest (the report's even points are).
    assert!(w.qd.iter().all(|&v| v == 0.0), "the worst point moves: q̇ = {:?}", w.qd);
    let q_star = DVector::from_vec(w.q.clone());
    let law = design.get(pd).unwrap().design.clone();

    let t0 = std::time::Instant::now();
    let nominal = hold(&reference, &design.base, &*law, &q_star, 0.5);
    println!("seed PD held at the worst point: {nominal:?}");
    assert!(unstable(&nominal), "the report says unstable, the hold: {nominal:?}");

    // Each case: the redesign's nominal radius at the worst point (the analysis) and its hold.
    let at = [(q_star.clone(), DVector::zeros(q_star.len()), DVector::zeros(q_star.len()))];
    let run = |alpha: f64, dt: f64, seconds: f64| {
        let (base, law): (Base, Arc<dyn LawDesign>) = design.redesigned(&reference, pd, alpha, dt).unwrap();
        let radius =
            armgen::control::margins::compute_along(&base, &*law, &reference, &at, None).unwrap().nominal_radius;
        (radius, hold(&reference, &base, &*law, &q_star, seconds))
    };
    for (what, a, h) in [("α", 0.9 * alpha, design.dt), ("dt", 1.0, 0.9 * dt)] {
        let (radius, held) = run(a, h, 2.0);
        println!("0.9 × the reported {what} (α = {a:.4}, dt = {h:.4e} s): radius {radius:.6}, {held:?}");
        assert!(radius < 1.0 && converged(&held), "{what}: radius {radius}, {held:?}");
    }
    for (what, a, h) in [("α", 1.1 * alpha, design.dt), ("dt", 1.0, 1.1 * dt)] {
        let (radius, held) = run(a, h, 0.5);
        println!("1.1 × the reported {what} (α = {a:.4}, dt = {h:.4e} s): radius {radius:.6}, {held:?}");
        assert!(radius > 1.0 && unstable(&held), "{what}: radius {radius}, {held:?}");
    }
    println!("five holds in {:.2} s", t0.elapsed().as_secs_f64());
}
