//! Two general algorithms the controllers trace, written over [`Scalar`] like the rest of
//! [`crate::derive`]:
//!
//! * [`ldlt_solve`] — dense LDLᵀ solve of a symmetric positive definite system (n divisions, no
//!   square root, no inverse), for systems whose coupling does not follow the tree (where the
//!   tree-sparse [`super::ltdl_solve`] does not apply);
//! * [`coriolis_times`] — C(q, q̇) v for the Christoffel C by polarisation: two O(n) Newton–Euler
//!   passes instead of the O(n²) matrix.

use super::{rnea, JointTrig};
use crate::ir::Scalar;
use crate::model::Model;

/// Solves A x = b for symmetric positive definite `a` (rows) by a dense LDLᵀ factorisation
/// traced over the scalar: n divisions, no square root, no inverse. `b` must not be empty.
pub fn ldlt_solve<S: Scalar>(a: &[Vec<S>], b: &[S]) -> Vec<S> {
    let n = b.len();
    let mut l = vec![vec![b[0].zero(); n]; n];
    let mut inv_d = vec![b[0].zero(); n];
    let mut d = vec![b[0].zero(); n];
    for j in 0..n {
        let mut dj = a[j][j];
        for k in 0..j {
            dj -= l[j][k] * l[j][k] * d[k];
        }
        d[j] = dj;
        inv_d[j] = dj.lit(1.0) / dj;
        for i in j + 1..n {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k] * d[k];
            }
            l[i][j] = s * inv_d[j];
        }
    }
    // L y = b, D w = y, Lᵀ x = w.
    let mut x = b.to_vec();
    for i in 0..n {
        for k in 0..i {
            let t = l[i][k] * x[k];
            x[i] -= t;
        }
    }
    for i in 0..n {
        x[i] *= inv_d[i];
    }
    for i in (0..n).rev() {
        for k in i + 1..n {
            let t = l[k][i] * x[k];
            x[i] -= t;
        }
    }
    x
}

/// C(q, q̇) v (length n) by polarisation: C(q, x) y is bilinear and symmetric in (x, y) for the
/// Christoffel C, and h(x) = C(q, x) x is one Newton–Euler pass without gravity and
/// acceleration, so C(q, q̇) v = ¼ (h(q̇ + v) − h(q̇ − v)). `jt` is [`super::joint_trig`] of q;
/// `qd` and `v` have length n ≥ 1.
pub fn coriolis_times<S: Scalar>(model: &Model, jt: &[JointTrig<S>], qd: &[S], v: &[S]) -> Vec<S> {
    let plus: Vec<S> = qd.iter().zip(v).map(|(&a, &b)| a + b).collect();
    let minus: Vec<S> = qd.iter().zip(v).map(|(&a, &b)| a - b).collect();
    let zero = vec![qd[0].zero(); qd.len()];
    let hp = rnea(model, jt, &plus, &zero, false);
    let hm = rnea(model, jt, &minus, &zero, false);
    let quarter = qd[0].lit(0.25);
    hp.iter().zip(&hm).map(|(&a, &b)| quarter * (a - b)).collect()
}

/// [`coriolis_times`] on the parameters `params`.
pub fn coriolis_times_with<S: Scalar>(
    model: &Model,
    params: &super::Params<S>,
    jt: &[JointTrig<S>],
    qd: &[S],
    v: &[S],
) -> Vec<S> {
    let plus: Vec<S> = qd.iter().zip(v).map(|(&a, &b)| a + b).collect();
    let minus: Vec<S> = qd.iter().zip(v).map(|(&a, &b)| a - b).collect();
    let zero = vec![qd[0].zero(); qd.len()];
    let hp = super::rnea_with(model, params, jt, &plus, &zero, false);
    let hm = super::rnea_with(model, params, jt, &minus, &zero, false);
    let quarter = qd[0].lit(0.25);
    hp.iter().zip(&hm).map(|(&a, &b)| quarter * (a - b)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;
    use rand::{Rng, SeedableRng};

    #[test]
    fn dense_ldlt_solves_spd_systems() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for n in [1, 2, 5, 9] {
            let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            let spd = &a * a.transpose() + DMatrix::identity(n, n) * 0.1;
            let b: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let rows: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| spd[(i, j)]).collect()).collect();
            let x = ldlt_solve(&rows, &b);
            let want = spd.clone().lu().solve(&nalgebra::DVector::from_vec(b)).unwrap();
            let err = armgen_runtime::compare::max_abs_of(x.iter().zip(want.iter()).map(|(a, b)| a - b));
            assert!(err <= 1e-10 * want.amax().max(1.0), "n = {n}: {err:e}");
        }
    }

    #[test]
    fn coriolis_times_matches_the_matrix() {
        // C(q, q̇) v against the Coriolis matrix of the numeric reference.
        let desc =
            crate::front::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../urdf/sagittarius.toml")))
                .unwrap();
        let model = Model::from_description(&desc).unwrap();
        let reference = armgen_runtime::reference::Model::new(&desc.to_reference()).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = model.dof();
        for _ in 0..20 {
            let v = |rng: &mut rand_chacha::ChaCha8Rng| -> Vec<f64> {
                (0..n).map(|_| rng.random_range(-2.0..2.0)).collect()
            };
            let (q, qd, w) = (v(&mut rng), v(&mut rng), v(&mut rng));
            let jt = crate::derive::joint_trig(&model, &q);
            let got = coriolis_times(&model, &jt, &qd, &w);
            let c =
                reference.coriolis_matrix(&nalgebra::DVector::from_vec(q), &nalgebra::DVector::from_vec(qd.clone()));
            let want = c * nalgebra::DVector::from_vec(w);
            let err = armgen_runtime::compare::max_abs_of(got.iter().zip(want.iter()).map(|(a, b)| a - b));
            assert!(err <= 1e-10 * want.amax().max(1.0), "{err:e}");
        }
    }
}
