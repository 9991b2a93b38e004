//! The seed experiment (paper section 4, EXPERIMENT.md), through the runtime's Controller trait.

use super::*;

pub(crate) struct Run {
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
pub(crate) fn seed_run<C: armgen_runtime::control::Controller<6>>(name: &'static str) -> Run {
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
