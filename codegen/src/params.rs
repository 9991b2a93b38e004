//! The dynamic parameters of a model: the standard parameter vector π, its base parameters
//! θ = K π, and the regrouping K found numerically from the traced regressor.
//!
//! # Conventions
//! π has [`BODY_PARAMS`] values per moving body, in joint order, then [`DRIVE_PARAMS`] per joint:
//! * body k: `[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]` of the body (its
//!   joint's child link with every link welded to it by fixed joints), about the origin of the
//!   child link frame, in that frame's axes — the order and frame of Pinocchio's
//!   `Inertia::toDynamicParameters` and `computeJointTorqueRegressor`;
//! * joint k: `[I_a, f_v, f_c, f_o]` (armature, viscous, Coulomb, offset).
//!
//! τ = Y(q, q̇, q̈) π. Not every column of Y is independent of the others (a parameter that no
//! motion excites, or one that always acts together with another): the base parameters are the
//! independent combinations. They are found as Gautier's numerical method does: Y is stacked
//! over random states and its columns are visited in the order of π; a column that is (to a
//! relative 1e-9) a linear combination of the earlier independent ones is dependent, and its
//! parameter is regrouped into those: θ_b = π_{k_b} + Σ_d K_bd π_d, where k_b is the b-th
//! independent column. Visiting bodies from the root out regroups a body's parameters into its
//! ancestors' (Khalil–Gautier's rules), and drive-train parameters into the link inertias they
//! duplicate (the armature of a joint whose axis no ancestor moves adds to that link's I_zz).

use crate::ir::schedule::Function;
use crate::model::{Model, BODY_PARAMS, DRIVE_PARAMS};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};

/// Names of the per-body parameters, in the order of π.
pub const BODY_PARAM_NAMES: [&str; BODY_PARAMS] = ["m", "mcx", "mcy", "mcz", "ixx", "ixy", "iyy", "ixz", "iyz", "izz"];
/// Names of the per-joint drive parameters, in the order of π.
pub const DRIVE_PARAM_NAMES: [&str; DRIVE_PARAMS] = ["armature", "viscous", "coulomb", "offset"];

/// Columns whose residual after removing the earlier independent columns is below this, relative
/// to the column's own norm, are dependent.
pub const RANK_TOL: f64 = 1e-9;

/// Regrouping coefficients this small (relative to the largest of their row) are exact zeros.
const COEFF_SNAP: f64 = 1e-11;

/// The parameters of a model.
#[derive(Clone, Debug)]
pub struct Parameters {
    /// Name of every standard parameter: `<joint>.<parameter>`, e.g. `joint2.izz`.
    pub names: Vec<String>,
    /// The description's standard parameters π.
    pub standard: Vec<f64>,
    /// For each base parameter, the index in π of the standard parameter it is based on.
    pub base: Vec<usize>,
    /// K, row-major `base.len() × standard.len()`: θ = K π for any π.
    pub map: Vec<f64>,
    /// The description's base parameters θ = K π.
    pub base_values: Vec<f64>,
    /// How far the regrouped model is from the full one on the random states the rank was found
    /// on: the largest |Y π − Y_b θ| of a state relative to that state's largest |Y π|. Rounding
    /// (about 1e-15) when every dependent column is exactly dependent; up to about [`RANK_TOL`]
    /// per regrouped column when some are only nearly so (angles of 1.5708 taken as written
    /// leave combinations that differ from exact dependence by terms of 1e-6 rad), which the
    /// regrouping neglects on purpose: such a combination could not be identified anyway.
    pub regroup_error: f64,
}

/// The standard parameter vector of the model's description (before the model's own regrouping).
pub fn standard_vector(model: &Model) -> Vec<f64> {
    let mut pi: Vec<f64> = model.bodies.iter().flat_map(|b| b.standard).collect();
    for b in &model.bodies {
        let d = &b.drive;
        pi.extend([d.armature, d.viscous, d.coulomb, d.offset]);
    }
    pi
}

/// `<joint>.<parameter>` for every entry of π.
pub fn parameter_names(model: &Model) -> Vec<String> {
    let mut names: Vec<String> =
        model.bodies.iter().flat_map(|b| BODY_PARAM_NAMES.iter().map(move |p| format!("{}.{p}", b.joint))).collect();
    for b in &model.bodies {
        names.extend(DRIVE_PARAM_NAMES.iter().map(|p| format!("{}.{p}", b.joint)));
    }
    names
}

/// Random states for the numerical rank: q within the joint limits (or a full turn), q̇ and q̈ in
/// ±2 and ±5 (units of the joint), seeded.
fn states(model: &Model, count: usize) -> Vec<[Vec<f64>; 3]> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0xba5e);
    let n = model.dof();
    (0..count)
        .map(|_| {
            let q = model
                .bodies
                .iter()
                .map(|b| match (b.limits.lower, b.limits.upper) {
                    (Some(lo), Some(hi)) if lo < hi => rng.random_range(lo..hi),
                    _ => rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
                })
                .collect();
            let qd = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
            let qdd = (0..n).map(|_| rng.random_range(-5.0..5.0)).collect();
            [q, qd, qdd]
        })
        .collect()
}

/// Finds the base parameters from `regressor` (the traced Y(q, q̇, q̈), output row-major
/// DOF × NPARAMS), evaluated as scheduled on random states.
pub fn base_parameters(model: &Model, regressor: &Function) -> Parameters {
    let n = model.dof();
    let np = (BODY_PARAMS + DRIVE_PARAMS) * n;
    // Enough rows for every column several times over.
    let count = (3 * np).div_ceil(n).max(30);
    let mut w = DMatrix::<f64>::zeros(count * n, np);
    for (s, [q, qd, qdd]) in states(model, count).iter().enumerate() {
        let y = &regressor.run(&[q, qd, qdd])[0];
        for i in 0..n {
            for j in 0..np {
                w[(s * n + i, j)] = y[i * np + j];
            }
        }
    }
    let norms: Vec<f64> = (0..np).map(|j| w.column(j).norm()).collect();
    let largest = armgen_runtime::compare::max_abs_of(norms.iter());
    // Gram–Schmidt in the order of π (twice, for orthogonality to working precision).
    let mut basis: Vec<nalgebra::DVector<f64>> = Vec::new();
    let mut base = Vec::new();
    for (j, &norm) in norms.iter().enumerate() {
        if norm <= 1e-13 * largest {
            continue;
        }
        let mut v = w.column(j).into_owned();
        for _ in 0..2 {
            for e in &basis {
                let d = e.dot(&v);
                v.axpy(-d, e, 1.0);
            }
        }
        let r = v.norm();
        if r > RANK_TOL * norm {
            basis.push(v / r);
            base.push(j);
        }
    }
    // K: the independent columns' own coefficient is 1; a dependent column's coefficients come
    // from least squares on the independent ones.
    let nb = base.len();
    let wb = DMatrix::from_fn(w.nrows(), nb, |r, c| w[(r, base[c])]);
    let svd = wb.clone().svd(true, true);
    let mut map = vec![0.0; nb * np];
    for (b, &j) in base.iter().enumerate() {
        map[b * np + j] = 1.0;
    }
    for j in (0..np).filter(|j| !base.contains(j)) {
        if norms[j] <= 1e-13 * largest {
            continue; // a parameter nothing depends on
        }
        let beta = svd.solve(&w.column(j).into_owned(), 1e-14).expect("SVD with U and V");
        for b in 0..nb {
            if base[b] < j {
                map[b * np + j] = beta[b];
            }
        }
    }
    for b in 0..nb {
        let row = &mut map[b * np..(b + 1) * np];
        let big = armgen_runtime::compare::max_abs_of(row.iter());
        for x in row.iter_mut() {
            if x.abs() <= COEFF_SNAP * big {
                *x = 0.0;
            } else if (x.abs() - 1.0).abs() <= COEFF_SNAP {
                *x = x.signum();
            }
        }
    }
    let standard = standard_vector(model);
    let base_values: Vec<f64> = (0..nb).map(|b| (0..np).map(|j| map[b * np + j] * standard[j]).sum()).collect();
    let full = &w * nalgebra::DVector::from_column_slice(&standard);
    let grouped = &wb * nalgebra::DVector::from_column_slice(&base_values);
    let mut regroup = armgen_runtime::compare::MaxError::new();
    for s in 0..count {
        let rows = s * n..(s + 1) * n;
        regroup.add(&grouped.as_slice()[rows.clone()], &full.as_slice()[rows]);
    }
    let regroup_error = regroup.rel;
    Parameters { names: parameter_names(model), standard, base, map, base_values, regroup_error }
}

impl Parameters {
    /// Number of standard parameters.
    pub fn count(&self) -> usize {
        self.standard.len()
    }

    /// Number of base parameters.
    pub fn base_count(&self) -> usize {
        self.base.len()
    }

    /// False when some base parameter combines a joint's constant friction offset with rigid-body
    /// parameters (a prismatic joint moving along gravity: the offset and the weight it lifts
    /// act alike on every state). The dynamics are then identifiable, but the split of the total
    /// into gravity G and friction τ_f is not: the run-time-parameter variants' `gravity` and
    /// `friction` are then exact only as the sum G + τ_f(q̇ = 0).
    pub fn gravity_separable(&self) -> bool {
        let np = self.count();
        let n = np / (BODY_PARAMS + DRIVE_PARAMS);
        let is_offset = |j: usize| j >= BODY_PARAMS * n && (j - BODY_PARAMS * n) % DRIVE_PARAMS == 3;
        (0..self.base_count()).all(|b| {
            let row = &self.map[b * np..(b + 1) * np];
            let offset = (0..np).any(|j| row[j] != 0.0 && is_offset(j));
            let rigid = (0..BODY_PARAMS * n).any(|j| row[j] != 0.0);
            !(offset && rigid)
        })
    }

    /// θ = K π for another standard vector (e.g. of a perturbed or identified robot).
    pub fn base_of(&self, pi: &[f64]) -> Vec<f64> {
        let np = self.count();
        assert_eq!(pi.len(), np, "standard parameter vector length");
        (0..self.base_count()).map(|b| (0..np).map(|j| self.map[b * np + j] * pi[j]).sum()).collect()
    }

    /// The regrouping, one readable line per base parameter:
    /// `theta[3] = joint2.izz + 0.0225 * joint3.m + joint3.iyy`.
    pub fn describe(&self) -> Vec<String> {
        let np = self.count();
        (0..self.base_count())
            .map(|b| {
                let mut terms = Vec::new();
                for j in 0..np {
                    let k = self.map[b * np + j];
                    if k == 0.0 {
                        continue;
                    }
                    let name = &self.names[j];
                    terms.push(if k == 1.0 {
                        format!("+ {name}")
                    } else if k == -1.0 {
                        format!("- {name}")
                    } else if k < 0.0 {
                        format!("- {:.6e} * {name}", -k)
                    } else {
                        format!("+ {k:.6e} * {name}")
                    });
                }
                let text = terms.join(" ");
                let text = text.strip_prefix("+ ").unwrap_or(&text).to_string();
                format!("theta[{b}] = {text}")
            })
            .collect()
    }

    /// The parameters as JSON: the standard vector with names, and every base parameter with its
    /// value and the standard parameters it combines.
    pub fn to_json(&self, robot: &str) -> String {
        let np = self.count();
        let standard: Vec<serde_json::Value> = self
            .names
            .iter()
            .zip(&self.standard)
            .enumerate()
            .map(|(i, (n, v))| serde_json::json!({"index": i, "name": n, "value": v}))
            .collect();
        let base: Vec<serde_json::Value> = (0..self.base_count())
            .map(|b| {
                let terms: Vec<serde_json::Value> = (0..np)
                    .filter(|&j| self.map[b * np + j] != 0.0)
                    .map(|j| serde_json::json!({"parameter": self.names[j], "index": j, "coefficient": self.map[b * np + j]}))
                    .collect();
                serde_json::json!({
                    "index": b,
                    "based_on": self.names[self.base[b]],
                    "value": self.base_values[b],
                    "combination": terms,
                })
            })
            .collect();
        let doc = serde_json::json!({
            "robot": robot,
            "nparams": np,
            "nbase": self.base_count(),
            "conventions": "standard parameters per moving body in joint order: [m, m*cx, m*cy, m*cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] about the child link frame origin, link axes (Pinocchio's toDynamicParameters); then per joint [armature, viscous, coulomb, offset]. theta = K pi.",
            "standard": standard,
            "base": base,
        });
        // Names from the robot file may hold any character: everything outside printable ASCII is
        // written as a \u escape (valid JSON, and no bidi or invisible character in the file).
        let text = serde_json::to_string_pretty(&doc).expect("JSON of numbers and strings");
        let mut out = String::with_capacity(text.len() + 1);
        for c in text.chars() {
            if c == '\n' || (' '..='~').contains(&c) {
                out.push(c);
            } else {
                let mut units = [0u16; 2];
                for u in c.encode_utf16(&mut units) {
                    out.push_str(&format!("\\u{:04x}", u));
                }
            }
        }
        out.push('\n');
        out
    }
}
