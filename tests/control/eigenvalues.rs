//! The closed loop's eigenvalues.

use super::*;

pub(crate) fn rk4(
    t: f64,
    h: f64,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    f: &PlantRhs<'_>,
) -> (DVector<f64>, DVector<f64>) {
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

pub(crate) fn arr6(v: &DVector<f64>) -> [f64; 6] {
    v.as_slice().try_into().unwrap()
}

/// Matches `got` to `want` greedily; the largest |got − want| / |want|.
pub(crate) fn eig_match(want: &[Complex<f64>], got: &[Complex<f64>]) -> f64 {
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
pub(crate) fn gravity_jacobian(model: &armgen_runtime::reference::Model, q: &DVector<f64>) -> DMatrix<f64> {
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
