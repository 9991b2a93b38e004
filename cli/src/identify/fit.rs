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
//!    `J = [[½ tr(I) 1 − I, h], [hᵀ, m]]` (I about the link-frame origin, h = m c) must be
//!    positive definite (Wensing, Kim & Slotine, 2017: this is m > 0 with the triangle
//!    inequalities of the principal moments and the centre of mass inside the body's inertia
//!    ellipsoid), armature, viscous and Coulomb friction nonnegative. The cost is the weighted
//!    least-squares misfit of K π against θ̂ in units of its covariance,
//!    `(Kπ − θ̂)ᵀ C⁻¹ (Kπ − θ̂)`, plus a small regularisation `λ Σ ((π_i − π0_i) / s_i)²` toward
//!    the description's values π0 (scales s_i per body from its mass, size and inertia), which
//!    fixes the directions the data cannot see. The cost is quadratic and the constraints are
//!    linear matrix inequalities, so the problem is a convex semidefinite program; it is solved
//!    by a primal interior-point method: Newton steps on `t · cost − Σ log det J_k − Σ log π_d`
//!    with a backtracking line search that keeps every J_k positive definite, t multiplied by 10
//!    until the barrier's gap (7 per joint / t) is below 1e-6 of a squared standard error.
//!    (A log-Cholesky parametrisation, Rucker & Wensing 2022, with Levenberg–Marquardt was tried
//!    first: it crawled for hundreds of iterations near thin-rod links, whose J is nearly
//!    singular; the barrier method converges in a few dozen Newton steps.)

use armgen_runtime::compare::{max_of, min_of, nan_max};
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
/// θ, A⁻¹ and the scaled condition number; or the weakest direction's parameters and the
/// condition number.
type Solved = Result<(DVector<f64>, DMatrix<f64>, f64), (Vec<usize>, f64)>;

fn solve(a: &DMatrix<f64>, b: &DVector<f64>) -> Solved {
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
    if cond.partial_cmp(&1e14) != Some(std::cmp::Ordering::Less) {
        let v = eig.eigenvectors.column(at);
        let mut idx: Vec<usize> = (0..nb).collect();
        idx.sort_by(|&i, &j| v[j].abs().partial_cmp(&v[i].abs()).unwrap_or(std::cmp::Ordering::Equal));
        idx.retain(|&i| v[i].abs() > 0.2);
        return Err((idx, cond));
    }
    let inv_s =
        &eig.eigenvectors * DMatrix::from_diagonal(&eig.eigenvalues.map(|v| 1.0 / v)) * eig.eigenvectors.transpose();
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
    let fail =
        |(idx, cond): (Vec<usize>, f64)| NotExcited { names: idx.iter().map(|&i| names[i].clone()).collect(), cond };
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
    // NaN-propagating: a NaN eigenvalue makes `mn > 0` false and the condition number infinite.
    let (mn, mx) = (min_of(ev.iter()), nan_max(0.0, max_of(ev.iter())));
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

/// True when the pseudo-inertia of the 10 body parameters is positive definite.
pub fn consistent_body(p: &[f64]) -> bool {
    pseudo_inertia(p).cholesky().is_some()
}

/// The consistent fit's problem.
pub struct Consistent<'a> {
    /// K, nb × np.
    pub k: &'a DMatrix<f64>,
    /// θ̂.
    pub theta: &'a DVector<f64>,
    /// The information matrix C⁻¹ (inverse covariance of θ̂).
    pub information: &'a DMatrix<f64>,
    /// The description's π0.
    pub pi0: &'a DVector<f64>,
    /// Scales s_i.
    pub scale: DVector<f64>,
    /// Number of moving bodies.
    pub n: usize,
    /// Weight of the misfit in the cost: 1, or less where the misfit's curvature (its largest
    /// diagonal entry) would exceed the regularisation's (its smallest) by more than
    /// [`MAX_CURVATURE_RATIO`]. Beyond that, f64 Newton steps lose the directions the data cannot
    /// see (noise-free data, without the cap, left the consistent set 1% off). The misfit reported
    /// ([`Consistent::misfit`]) stays unweighted.
    pub fit_weight: f64,
}

/// The largest ratio of the misfit's curvature to the regularisation's that the solver is given.
pub const MAX_CURVATURE_RATIO: f64 = 1e16;

impl<'a> Consistent<'a> {
    /// The problem of fitting `theta` (information `information`) with K = `k`, toward `pi0`.
    pub fn new(
        k: &'a DMatrix<f64>,
        theta: &'a DVector<f64>,
        information: &'a DMatrix<f64>,
        pi0: &'a DVector<f64>,
        n: usize,
    ) -> Self {
        let scale = scales(pi0, n);
        let ka = information * k;
        let hmax = nan_max(0.0, max_of((0..k.ncols()).map(|i| k.column(i).dot(&ka.column(i)))));
        let rmin = min_of(scale.iter().map(|s| REGULARISATION / (s * s)));
        let ratio = hmax / rmin;
        let fit_weight = if ratio > MAX_CURVATURE_RATIO { MAX_CURVATURE_RATIO / ratio } else { 1.0 };
        Consistent { k, theta, information, pi0, scale, n, fit_weight }
    }
}

/// Regularisation scales of every standard parameter (see the module documentation).
pub fn scales(pi0: &DVector<f64>, n: usize) -> DVector<f64> {
    let mut s = DVector::zeros(pi0.len());
    let mmax = nan_max(1e-3, max_of((0..n).map(|k| pi0[10 * k])));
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
    /// The misfit part of the cost at π: (Kπ − θ̂)ᵀ C⁻¹ (Kπ − θ̂).
    pub fn misfit(&self, pi: &DVector<f64>) -> f64 {
        let r = self.k * pi - self.theta;
        r.dot(&(self.information * &r))
    }

    /// Misfit (times [`Consistent::fit_weight`]) plus regularisation.
    pub fn cost(&self, pi: &DVector<f64>) -> f64 {
        let reg: f64 = (0..pi.len()).map(|i| ((pi[i] - self.pi0[i]) / self.scale[i]).powi(2)).sum();
        self.fit_weight * self.misfit(pi) + REGULARISATION * reg
    }

    /// Indices in π of the parameters that must be positive (armature, viscous, Coulomb).
    fn positive(&self) -> Vec<usize> {
        let n = self.n;
        (0..n).flat_map(|k| (0..3).map(move |q| 10 * n + 4 * k + q)).collect()
    }

    /// The barrier `−Σ log det J_k − Σ log π_d`, `None` outside the feasible set.
    fn barrier(&self, pi: &DVector<f64>) -> Option<f64> {
        let mut b = 0.0;
        for k in 0..self.n {
            let p: Vec<f64> = pi.rows(10 * k, 10).iter().copied().collect();
            let ch = pseudo_inertia(&p).cholesky()?;
            b -= 2.0 * ch.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
        }
        for i in self.positive() {
            if pi[i].partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                return None;
            }
            b -= pi[i].ln();
        }
        b.is_finite().then_some(b)
    }

    /// A strictly feasible start: the description's values, bodies whose pseudo-inertia is not
    /// positive definite (massless ones) given a small one, drive values below a quarter of
    /// their scale raised to it.
    pub fn start(&self) -> DVector<f64> {
        let n = self.n;
        let mut pi = self.pi0.clone();
        for k in 0..n {
            let p: Vec<f64> = pi.rows(10 * k, 10).iter().copied().collect();
            if !consistent_body(&p) {
                let (m, s) = (self.scale[10 * k], self.scale[10 * k + 4]);
                let mut j = pseudo_inertia(&p) + Matrix4::identity() * (1e-3 * s).max(1e-12);
                if j.cholesky().is_none() {
                    j = Matrix4::from_diagonal(&nalgebra::Vector4::new(s, s, s, m));
                }
                pi.rows_mut(10 * k, 10).copy_from_slice(&body_parameters(&j));
            }
        }
        for i in self.positive() {
            pi[i] = pi[i].max(0.25 * self.scale[i]);
        }
        pi
    }

    /// The interior-point solution; returns π and the Newton steps taken. `progress` gets
    /// (step, cost) after every outer iteration.
    pub fn solve(&self, max_steps: usize, mut progress: impl FnMut(usize, f64)) -> (DVector<f64>, usize) {
        let n = self.n;
        let np = 14 * n;
        let mut pi = self.start();
        // ∂J/∂π_i of every body parameter (J is linear in π).
        let e: Vec<Matrix4<f64>> = (0..10)
            .map(|i| {
                let mut u = [0.0; 10];
                u[i] = 1.0;
                pseudo_inertia(&u)
            })
            .collect();
        let kak = self.k.transpose() * self.information * self.k * self.fit_weight;
        let d2 = self.scale.map(|s| 1.0 / (s * s));
        let hf = (&kak + DMatrix::from_diagonal(&d2) * REGULARISATION) * 2.0;
        let positive = self.positive();
        let barrier_dims = (4 * n + positive.len()) as f64;
        let mut t = 1.0 / self.cost(&pi).max(1.0) * barrier_dims;
        let mut steps = 0;
        while steps < max_steps {
            // Newton on F = t f + barrier.
            loop {
                if steps >= max_steps {
                    break;
                }
                steps += 1;
                let r = self.k * &pi - self.theta;
                let gf = (self.k.transpose() * (self.information * &r) * self.fit_weight
                    + (&pi - self.pi0).component_mul(&d2) * REGULARISATION)
                    * 2.0;
                let mut g = gf * t;
                let mut h = &hf * t;
                for k in 0..n {
                    let p: Vec<f64> = pi.rows(10 * k, 10).iter().copied().collect();
                    let Some(jinv) = pseudo_inertia(&p).try_inverse() else { break };
                    let a: Vec<Matrix4<f64>> = e.iter().map(|ei| jinv * ei).collect();
                    for i in 0..10 {
                        g[10 * k + i] -= a[i].trace();
                        for j in 0..10 {
                            h[(10 * k + i, 10 * k + j)] += (a[i] * a[j]).trace();
                        }
                    }
                }
                for &i in &positive {
                    g[i] -= 1.0 / pi[i];
                    h[(i, i)] += 1.0 / (pi[i] * pi[i]);
                }
                // Jacobi-scaled Cholesky solve.
                let sc = DVector::from_fn(np, |i, _| 1.0 / h[(i, i)].max(1e-300).sqrt());
                let hs = DMatrix::from_fn(np, np, |i, j| h[(i, j)] * sc[i] * sc[j]);
                let gs = g.component_mul(&sc);
                let Some(ch) = hs.cholesky() else { break };
                let dx = -ch.solve(&gs).component_mul(&sc);
                let dec = -g.dot(&dx);
                if dec.partial_cmp(&1e-10) != Some(std::cmp::Ordering::Greater) {
                    break;
                }
                let f0 = t * self.cost(&pi) + self.barrier(&pi).unwrap_or(f64::INFINITY);
                let mut alpha = 1.0;
                let mut moved = false;
                for _ in 0..60 {
                    let cand = &pi + &dx * alpha;
                    if let Some(b) = self.barrier(&cand) {
                        if t * self.cost(&cand) + b <= f0 - 0.25 * alpha * dec {
                            pi = cand;
                            moved = true;
                            break;
                        }
                    }
                    alpha *= 0.5;
                }
                if !moved || dec < 1e-9 {
                    break;
                }
            }
            progress(steps, self.cost(&pi));
            if barrier_dims / t < 1e-6 {
                break;
            }
            t *= 10.0;
        }
        (pi, steps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pseudo_inertia_round_trips_and_tells_consistent_bodies() {
        // A box-like body: m = 2, c = (0.1, -0.05, 0.2), principal moments 0.02, 0.03, 0.04.
        let (m, c) = (2.0, nalgebra::Vector3::new(0.1, -0.05, 0.2));
        let ic = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(0.02, 0.03, 0.04));
        let io: nalgebra::Matrix3<f64> =
            ic + (nalgebra::Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
        let p = [m, m * c.x, m * c.y, m * c.z, io[(0, 0)], io[(0, 1)], io[(1, 1)], io[(0, 2)], io[(1, 2)], io[(2, 2)]];
        let j = pseudo_inertia(&p);
        let back = body_parameters(&j);
        for (a, b) in p.iter().zip(back) {
            assert!((a - b).abs() < 1e-15);
        }
        assert!(consistent_body(&p));
        // A body violating the triangle inequality (Ixx > Iyy + Izz at the CoM) is not.
        let bad = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.1, 0.0, 0.0, 0.1];
        assert!(!consistent_body(&bad));
    }
}
