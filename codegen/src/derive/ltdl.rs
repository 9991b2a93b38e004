//! Featherstone's sparse LᵀDL solve of M x = b ([`ltdl_solve`]).

use crate::ir::Scalar;
use crate::model::Model;

/// Solves M x = b by Featherstone's LᵀDL factorisation, which follows the tree: entries M_ij
/// with neither joint an ancestor of the other are structurally zero and stay zero (no fill-in).
/// One reciprocal per joint; no other division.
pub fn ltdl_solve<S: Scalar>(model: &Model, m: &[Vec<S>], b: &[S]) -> Vec<S> {
    let n = model.dof();
    let mut h: Vec<Vec<S>> = m.to_vec();
    let mut inv_d = vec![b[0].zero(); n];
    for k in (0..n).rev() {
        let inv = h[k][k].lit(1.0) / h[k][k];
        inv_d[k] = inv;
        let mut i = model.parent(k);
        while let Some(ii) = i {
            let a = h[k][ii] * inv;
            let mut j = Some(ii);
            while let Some(jj) = j {
                let upd = a * h[k][jj];
                h[ii][jj] -= upd;
                j = model.parent(jj);
            }
            h[k][ii] = a;
            i = model.parent(ii);
        }
    }
    // M = Lᵀ D L with L_ki = h[k][i] for ancestors i of k (unit diagonal).
    let mut x = b.to_vec();
    for k in (0..n).rev() {
        let mut j = model.parent(k);
        while let Some(jj) = j {
            let upd = h[k][jj] * x[k];
            x[jj] -= upd;
            j = model.parent(jj);
        }
    }
    for k in 0..n {
        x[k] *= inv_d[k];
    }
    for k in 0..n {
        let mut j = model.parent(k);
        while let Some(jj) = j {
            let upd = h[k][jj] * x[jj];
            x[k] -= upd;
            j = model.parent(jj);
        }
    }
    x
}
