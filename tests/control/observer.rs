//! The disturbance observer.

use super::*;

pub(crate) type ObsStep<'a> = Box<dyn FnMut(&DVector<f64>, &DVector<f64>) -> (DVector<f64>, DVector<f64>) + 'a>;

/// The generated sagittarius HOFA step for the static reference `q_star`.
pub(crate) fn generated_hofa(q_star: &DVector<f64>) -> ObsStep<'static> {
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
pub(crate) fn kernel_hofa(model: &armgen::model::Model, design: &Design, q_star: &DVector<f64>) -> ObsStep<'static> {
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
pub(crate) fn run_observer(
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
pub(crate) fn observer_modes(m: &DMatrix<f64>, y: &DMatrix<f64>) -> (Vec<f64>, DMatrix<f64>) {
    // L = Y M⁻¹ = Y^½ (Y^½ M⁻¹ Y^½) Y^-½: eigenvectors from the symmetric middle factor.
    let y_half = y.map(f64::sqrt); // Y is diagonal here
    let sym = &y_half * m.clone().try_inverse().unwrap() * &y_half;
    let eig = nalgebra::SymmetricEigen::new((&sym + sym.transpose()) * 0.5);
    (eig.eigenvalues.as_slice().to_vec(), &y_half * eig.eigenvectors)
}

/// Per-mode contraction factor of e_d = d − d̂ after a disturbance step, against
/// (1 + dt μ_i)⁻¹; returns the worst relative deviation.
pub(crate) fn modal_factors(
    tag: &str,
    dh: &[DVector<f64>],
    dist: &DVector<f64>,
    mu: &[f64],
    v: &DMatrix<f64>,
    dt: f64,
) -> f64 {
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
