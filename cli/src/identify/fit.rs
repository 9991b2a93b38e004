//! The fit of `armgen identify`.
//!
//! 1. **Two-step weighted least squares** on the base parameters θ (rigid body and drive train
//!    together: the base parameters of the code generator's regrouping K, which include the drive
//!    columns): ordinary least squares on `Y_b θ = τ` stacked over all samples, then per joint j
//!    the residual variance `σ_j² = ‖ρ_j‖² / (N − n_b / n)`, then least squares again with the rows
//!    of joint j divided by σ_j (Gautier's weighting). The covariance of θ̂ is
//!    `s² (Wᵀ W)⁻¹` with W the weighted stacked regressor and `s²` its residual variance per
//!    degree of freedom; the standard errors are its diagonal's square roots, the relative
//!    standard deviation `100 σ_θ / |θ̂|` %.
//! 2. **A physically consistent standard parameter set** π: per body the pseudo-inertia
//!    `J = [[½ tr(I) 1 − I, h], [hᵀ, m]]` (I about the link-frame origin, h = m c) is written as
//!    `J = U Uᵀ` with U upper triangular and an exponentiated diagonal (the log-Cholesky
//!    parametrisation of Rucker & Wensing, 2022), so every body has m > 0 and J ≻ 0 (which holds
//!    the triangle inequalities of the principal moments); armature, viscous and Coulomb
//!    friction are squares, the offset is free. The cost is the weighted least-squares misfit of
//!    K π against θ̂ in units of its covariance, `(Kπ − θ̂)ᵀ C⁻¹ (Kπ − θ̂)`, plus a small
//!    regularisation `λ Σ ((π_i − π0_i) / s_i)²` toward the description's values π0 (scales s_i
//!    per body from its mass, size and inertia), which fixes the directions the data cannot see;
//!    minimised by Levenberg–Marquardt with a forward-difference Jacobian.

use nalgebra::{DMatrix, DVector, Matrix4};

/// Weight of the regularisation toward the description (per parameter, in units of its scale,
/// against a misfit in units of standard errors).
pub const REGULARISATION: f64 = 1e-3;

/// Result of the weighted least squares.
#[derive(Clone, Debug)]
pub struct Wls {
    /// θ̂.
    pub theta: DVector<f64>,
    /// Standard errors of θ̂.
    pub std_error: DVector<f64>,
    /// Covariance of θ̂.
    pub covariance: DMatrix<f64>,
    /// The weighted normal matrix Wᵀ W divided by s² (the inverse covariance).
    pub information: DMatrix<f64>,
    /// Per joint σ_j of the first step.
    pub sigma: Vec<f64>,
    /// s² of the second step.
    pub s2: f64,
    /// Condition number of the stacked (unweighted, unscaled) base regressor.
    pub cond: f64,
    /// The same with its columns scaled to unit norm.
    pub cond_scaled: f64,
}

/// Why a fit failed.
#[derive(Debug)]
pub struct NotExcited {
    /// The base parameters most involved in the unexcited direction.
    pub names: Vec<String>,
    /// Condition number of the scaled normal matrix.
    pub cond: f64,
}

/// Solves the scaled normal equations `A θ = b` (A symmetric PSD); returns θ and A⁻¹, or the
/// indices of the weakest direction.
fn solve(a: &DMatrix<f64>, b: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>, f64), (Vec<usize>, f64)> {
    let nb = a.nrows();
    let d: DVector<f64> = DVector::from_fn(nb, |i, _| if a[(i, i)] > 0.0 { 1.0 / a[(i, i)].sqrt() } else { 0.0 });
    let scaled = DMatrix::from_fn(nb, nb, |i, j| a[(i, j)] * d[i] * d[j]);
    let eig = scaled.clone().symmetric_eigen();
    let (mut mn, mut mx, mut at) = (f64::MAX, 0.0f64, 0);
    for (i, &v) in eig.eigenvalues.iter().enumerate() {
        if v < mn {
            (mn, at) = (v, i);
        }
        mx = mx.max(v);
    }
    let cond = if mn > 0.0 { mx / mn } else { f64::INFINITY };
    if !(cond < 1e14) {
        let v = eig.eigenvectors.column(at);
        let mut idx: Vec<usize> = (0..nb).collect();
        idx.sort_by(|&i, &j| v[j].abs().partial_cmp(&v[i].abs()).unwrap_or(std::cmp::Ordering::Equal));
        idx.retain(|&i| v[i].abs() > 0.2);
        return Err((idx, cond));
    }
    let inv_s = &eig.eigenvectors * DMatrix::from_diagonal(&eig.eigenvalues.map(|v| 1.0 / v)) * eig.eigenvectors.transpose();
    let inv = DMatrix::from_fn(nb, nb, |i, j| inv_s[(i, j)] * d[i] * d[j]);
    let theta = &inv * b;
    Ok((theta, inv, cond))
}

/// Two-step weighted least squares on the base regressors `yb` (one dof × nb matrix per sample)
/// and torques `tau`.
pub fn wls(yb: &[DMatrix<f64>], tau: &[Vec<f64>], names: &[String]) -> Result<Wls, NotExcited> {
    let n = tau[0].len();
    let nb = yb[0].ncols();
    let ns = yb.len();
    // Per-joint normal matrices.
    let mut g = vec![DMatrix::<f64>::zeros(nb, nb); n];
    let mut c = vec![DVector::<f64>::zeros(nb); n];
    for (y, t) in yb.iter().zip(tau) {
        for j in 0..n {
            let row = y.row(j);
            g[j] += row.transpose() * row;
            c[j] += row.transpose() * t[j];
        }
    }
    let total: DMatrix<f64> = g.iter().fold(DMatrix::zeros(nb, nb), |acc, x| acc + x);
    let fail = |(idx, cond): (Vec<usize>, f64)| NotExcited { names: idx.iter().map(|&i| names[i].clone()).collect(), cond };
    let (theta1, _, _) = solve(&total, &c.iter().fold(DVector::zeros(nb), |acc, x| acc + x)).map_err(fail)?;
    let residual = |theta: &DVector<f64>| {
        let mut r = vec![0.0; n];
        for (y, t) in yb.iter().zip(tau) {
            let p = y * theta;
            for j in 0..n {
                r[j] += (t[j] - p[j]).powi(2);
            }
        }
        r
    };
    let dof_per_joint = (ns as f64 - nb as f64 / n as f64).max(1.0);
    let r1 = residual(&theta1);
    let scale: f64 = tau.iter().flat_map(|t| t.iter()).map(|v| v * v).sum::<f64>() / (ns * n) as f64;
    let floor = 1e-12 * scale.sqrt().max(1e-300);
    let sigma: Vec<f64> = r1.iter().map(|r| (r / dof_per_joint).sqrt().max(floor)).collect();
    let mut a = DMatrix::<f64>::zeros(nb, nb);
    let mut b = DVector::<f64>::zeros(nb);
    for j in 0..n {
        let w = 1.0 / (sigma[j] * sigma[j]);
        a += &g[j] * w;
        b += &c[j] * w;
    }
    let (theta, inv, cond_scaled) = solve(&a, &b).map_err(fail)?;
    let r2 = residual(&theta);
    let s2 = r2.iter().zip(&sigma).map(|(r, s)| r / (s * s)).sum::<f64>() / ((ns * n) as f64 - nb as f64).max(1.0);
    let covariance = &inv * s2;
    let std_error = DVector::from_fn(nb, |i, _| covariance[(i, i)].max(0.0).sqrt());
    let information = &a / s2;
    let ev = total.symmetric_eigenvalues();
    let (mn, mx) = ev.iter().fold((f64::MAX, 0.0f64), |(p, q), &v| (p.min(v), q.max(v)));
    let cond = if mn > 0.0 { (mx / mn).sqrt() } else { f64::INFINITY };
    Ok(Wls { theta, std_error, covariance, information, sigma, s2, cond, cond_scaled: cond_scaled.sqrt() })
}

/// The 4 × 4 pseudo-inertia of the 10 body parameters `[m, hx, hy, hz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`.
pub fn pseudo_inertia(p: &[f64]) -> Matrix4<f64> {
    let i = nalgebra::Matrix3::new(p[4], p[5], p[7], p[5], p[6], p[8], p[7], p[8], p[9]);
    let s = nalgebra::Matrix3::identity() * (0.5 * i.trace()) - i;
    let mut j = Matrix4::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&s);
    for k in 0..3 {
        j[(k, 3)] = p[1 + k];
        j[(3, k)] = p[1 + k];
    }
    j[(3, 3)] = p[0];
    j
}

/// The 10 body parameters of a pseudo-inertia.
pub fn body_parameters(j: &Matrix4<f64>) -> [f64; 10] {
    let s = j.fixed_view::<3, 3>(0, 0).into_owned();
    let i = nalgebra::Matrix3::identity() * s.trace() - s;
    [j[(3, 3)], j[(0, 3)], j[(1, 3)], j[(2, 3)], i[(0, 0)], i[(0, 1)], i[(1, 1)], i[(0, 2)], i[(1, 2)], i[(2, 2)]]
}

/// U (upper triangular, exponentiated diagonal) of 10 log-Cholesky values.
fn upper(z: &[f64]) -> Matrix4<f64> {
    Matrix4::new(
        z[0].exp(),
        z[1],
        z[2],
        z[3],
        0.0,
        z[4].exp(),
        z[5],
        z[6],
        0.0,
        0.0,
        z[7].exp(),
        z[8],
        0.0,
        0.0,
        0.0,
        z[9].exp(),
    )
}

/// The log-Cholesky values of a positive-definite pseudo-inertia (J = U Uᵀ), or `None` when J is
/// not positive definite.
pub fn log_cholesky(j: &Matrix4<f64>) -> Option<[f64; 10]> {
    // Reverse the order: P J P = L Lᵀ, U = P L P is upper triangular with J = U Uᵀ.
    let p = Matrix4::new(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
    let l = (p * j * p).cholesky()?.l();
    let u = p * l * p;
    let d = |k: usize| u[(k, k)].ln();
    Some([d(0), u[(0, 1)], u[(0, 2)], u[(0, 3)], d(1), u[(1, 2)], u[(1, 3)], d(2), u[(2, 3)], d(3)])
}

/// The consistent fit's problem.
pub struct Consistent<'a> {
    /// K, nb × np.
    pub k: &'a DMatrix<f64>,
    /// θ̂.
    pub theta: &'a DVector<f64>,
    /// Cholesky factor Lᵀ of the information matrix (C⁻¹ = L Lᵀ).
    pub lt: DMatrix<f64>,
    /// The description's π0.
    pub pi0: &'a DVector<f64>,
    /// Scales s_i.
    pub scale: DVector<f64>,
    /// Number of moving bodies.
    pub n: usize,
}

/// Regularisation scales of every standard parameter (see the module documentation).
pub fn scales(pi0: &DVector<f64>, n: usize) -> DVector<f64> {
    let mut s = DVector::zeros(pi0.len());
    let mmax = (0..n).map(|k| pi0[10 * k]).fold(0.0f64, f64::max).max(1e-3);
    for k in 0..n {
        let p = pi0.rows(10 * k, 10);
        let m = p[0].abs().max(1e-2 * mmax);
        let c = if p[0] > 0.0 { (p[1].powi(2) + p[2].powi(2) + p[3].powi(2)).sqrt() / p[0] } else { 0.0 };
        let l = c.max(0.05);
        let i = ((p[4] + p[6] + p[9]) / 3.0).abs().max(m * l * l);
        for (q, v) in [m, m * l, m * l, m * l, i, i, i, i, i, i].iter().enumerate() {
            s[10 * k + q] = *v;
        }
        let d = 10 * n + 4 * k;
        for (q, floor) in [i, 0.1, 0.1, 0.1].iter().enumerate() {
            s[d + q] = pi0[d + q].abs().max(*floor);
        }
    }
    s
}

impl Consistent<'_> {
    /// π of the optimisation vector z (10 log-Cholesky values per body, then per joint
    /// √armature, √viscous, √coulomb, offset).
    pub fn pi(&self, z: &[f64]) -> DVector<f64> {
        let n = self.n;
        let mut pi = DVector::zeros(14 * n);
        for k in 0..n {
            let u = upper(&z[10 * k..10 * k + 10]);
            let p = body_parameters(&(u * u.transpose()));
            pi.rows_mut(10 * k, 10).copy_from_slice(&p);
        }
        for k in 0..n {
            let (zi, pi_at) = (10 * n + 4 * k, 10 * n + 4 * k);
            pi[pi_at] = z[zi] * z[zi];
            pi[pi_at + 1] = z[zi + 1] * z[zi + 1];
            pi[pi_at + 2] = z[zi + 2] * z[zi + 2];
            pi[pi_at + 3] = z[zi + 3];
        }
        pi
    }

    /// Starting point: the description's values (bodies whose pseudo-inertia is not positive
    /// definite, e.g. massless ones, get a small positive one).
    pub fn start(&self) -> Vec<f64> {
        let n = self.n;
        let mut z = vec![0.0; 14 * n];
        for k in 0..n {
            let p: Vec<f64> = self.pi0.rows(10 * k, 10).iter().copied().collect();
            let s = self.scale[10 * k + 4];
            let j = pseudo_inertia(&p);
            let lc = log_cholesky(&j).or_else(|| log_cholesky(&(j + Matrix4::identity() * (1e-3 * s).max(1e-9))));
            let lc = lc.unwrap_or_else(|| {
                let m = self.scale[10 * k];
                log_cholesky(&Matrix4::from_diagonal(&nalgebra::Vector4::new(s, s, s, m))).unwrap_or([0.0; 10])
            });
            z[10 * k..10 * k + 10].copy_from_slice(&lc);
        }
        for k in 0..n {
            let at = 10 * n + 4 * k;
            for q in 0..3 {
                // Away from 0, where the square's derivative vanishes.
                z[at + q] = self.pi0[at + q].max(0.25 * self.scale[at + q]).sqrt();
            }
            z[at + 3] = self.pi0[at + 3];
        }
        z
    }

    /// The residual vector: misfit in standard-error units, then the regularisation.
    pub fn residual(&self, z: &[f64]) -> DVector<f64> {
        let pi = self.pi(z);
        let fit = &self.lt * (self.k * &pi - self.theta);
        let np = pi.len();
        let lam = REGULARISATION.sqrt();
        let mut r = DVector::zeros(fit.len() + np);
        r.rows_mut(0, fit.len()).copy_from(&fit);
        for i in 0..np {
            r[fit.len() + i] = lam * (pi[i] - self.pi0[i]) / self.scale[i];
        }
        r
    }

    /// The misfit part of the cost at π: (Kπ − θ̂)ᵀ C⁻¹ (Kπ − θ̂).
    pub fn misfit(&self, pi: &DVector<f64>) -> f64 {
        (&self.lt * (self.k * pi - self.theta)).norm_squared()
    }

    /// Levenberg–Marquardt from [`Consistent::start`]; returns z and the iterations used.
    pub fn solve(&self, iterations: usize, mut progress: impl FnMut(usize, f64)) -> (Vec<f64>, usize) {
        let mut z = self.start();
        let mut r = self.residual(&z);
        let mut cost = r.norm_squared();
        let mut mu = 1e-3;
        let m = z.len();
        let mut it = 0;
        while it < iterations {
            it += 1;
            let mut jac = DMatrix::zeros(r.len(), m);
            for i in 0..m {
                let h = 1e-7 * z[i].abs().max(1.0);
                let mut zp = z.clone();
                zp[i] += h;
                let rp = self.residual(&zp);
                jac.set_column(i, &((rp - &r) / h));
            }
            let jtj = jac.transpose() * &jac;
            let g = jac.transpose() * &r;
            let mut accepted = false;
            for _ in 0..30 {
                let mut a = jtj.clone();
                for i in 0..m {
                    a[(i, i)] += mu * jtj[(i, i)].max(1e-12);
                }
                let Some(ch) = a.cholesky() else {
                    mu *= 10.0;
                    continue;
                };
                let step = ch.solve(&(-&g));
                let zn: Vec<f64> = z.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
                let rn = self.residual(&zn);
                let cn = rn.norm_squared();
                if cn.is_finite() && cn < cost {
                    let gain = (cost - cn) / cost.max(1e-300);
                    (z, r, cost) = (zn, rn, cn);
                    mu = (mu / 3.0).max(1e-12);
                    accepted = true;
                    if gain < 1e-12 {
                        return (z, it);
                    }
                    break;
                }
                mu *= 4.0;
            }
            progress(it, cost);
            if !accepted {
                break;
            }
        }
        (z, it)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pseudo_inertia_round_trips_and_log_cholesky_reproduces_it() {
        // A box-like body: m = 2, c = (0.1, -0.05, 0.2), principal moments 0.02, 0.03, 0.04.
        let (m, c) = (2.0, nalgebra::Vector3::new(0.1, -0.05, 0.2));
        let ic = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(0.02, 0.03, 0.04));
        let io = ic + (nalgebra::Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
        let p = [m, m * c.x, m * c.y, m * c.z, io[(0, 0)], io[(0, 1)], io[(1, 1)], io[(0, 2)], io[(1, 2)], io[(2, 2)]];
        let j = pseudo_inertia(&p);
        let back = body_parameters(&j);
        for (a, b) in p.iter().zip(back) {
            assert!((a - b).abs() < 1e-15);
        }
        let z = log_cholesky(&j).expect("positive definite");
        let u = upper(&z);
        assert!((u * u.transpose() - j).norm() < 1e-14);
        // A body violating the triangle inequality (Ixx > Iyy + Izz at the CoM) is not PD.
        let bad = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.1, 0.0, 0.0, 0.1];
        assert!(log_cholesky(&pseudo_inertia(&bad)).is_none());
    }
}
