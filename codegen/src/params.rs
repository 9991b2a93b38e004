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
//! independent column. The kept columns are then tested together: while the stacked base
//! regressor's σ_min / σ_max is below [`KEEP_TOL`], its weakest combination is regrouped too (the
//! rank rule and its gap test: [`base_parameters`]). Visiting bodies from the root out regroups
//! a body's parameters into its ancestors' (Khalil–Gautier's rules), and drive-train parameters
//! into the link inertias they duplicate (the armature of a joint whose axis no ancestor moves
//! adds to that link's I_zz).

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
    /// What the rank decision could not settle cleanly (printed as warnings by `generate`).
    pub warnings: Vec<String>,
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

/// Limits beyond this (in rad or m) are not sampled: the states then take q in ±π. The base
/// parameters do not depend on where the states are (the regressor is analytic in q: a
/// dependence that holds on an open set of states holds on all).
pub const LIMIT_SAMPLED: f64 = 1e3;

/// The gravity (largest component, m/s²) beyond which the sampled speeds and accelerations grow
/// with it.
const GRAVITY_SCALE: f64 = 10.0;

/// Random states for the numerical rank: q within the joint limits (or a full turn when a joint
/// has none, or limits beyond ±[`LIMIT_SAMPLED`]), q̇ and q̈ in ±2 and ±5 (units of the joint),
/// seeded. Under a gravity stronger than [`GRAVITY_SCALE`], q̈ grows with it and q̇ with its
/// square root, so that the inertial, Coriolis and gravity columns stay of one size.
fn states(model: &Model, count: usize) -> Vec<[Vec<f64>; 3]> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0xba5e);
    let n = model.dof();
    // The largest component: a sum of squares overflows for a huge gravity.
    let g = armgen_runtime::compare::max_abs_of(model.gravity.iter());
    let f = if g > GRAVITY_SCALE { g / GRAVITY_SCALE } else { 1.0 };
    let (sv, sa) = (f.sqrt(), f);
    (0..count)
        .map(|_| {
            let q = model
                .bodies
                .iter()
                .map(|b| match (b.limits.lower, b.limits.upper) {
                    (Some(lo), Some(hi)) if lo < hi && lo >= -LIMIT_SAMPLED && hi <= LIMIT_SAMPLED => {
                        rng.random_range(lo..hi)
                    }
                    _ => rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
                })
                .collect();
            let qd = (0..n).map(|_| rng.random_range(-2.0..2.0) * sv).collect();
            let qdd = (0..n).map(|_| rng.random_range(-5.0..5.0) * sa).collect();
            [q, qd, qdd]
        })
        .collect()
}

/// The kept base columns' singular values relative to the largest, σ_min / σ_max, below which a
/// combination is dropped: the stacked base regressor stays this well conditioned.
pub const KEEP_TOL: f64 = 1e-7;

/// Singular values of the stacked regressor (relative to the largest) below this are round-off:
/// dropping them is a clear decision. A dropped one between this and [`KEEP_TOL`] makes the gap
/// unclear, and the generator says so.
pub const NULL_TOL: f64 = 1e-12;

/// Singular values (decreasing) and right singular vectors (as rows, same order) of `m`.
fn sorted_svd(m: &DMatrix<f64>) -> (Vec<f64>, Vec<nalgebra::DVector<f64>>) {
    let svd = m.clone().svd(false, true);
    let v_t = svd.v_t.expect("V requested");
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    // Non-finite values cannot reach this: the matrix is checked finite first.
    order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let sv = order.iter().map(|&k| svd.singular_values[k]).collect();
    let vs = order.iter().map(|&k| v_t.row(k).transpose()).collect();
    (sv, vs)
}

/// Names of the parameters a singular vector involves (components of at least a tenth of its
/// largest), the largest first, at most six.
fn involved(v: &nalgebra::DVector<f64>, cols: &[usize], names: &[String]) -> String {
    let big = armgen_runtime::compare::max_abs_of(v.iter());
    let mut parts: Vec<(f64, usize)> =
        v.iter().zip(cols).filter(|(x, _)| x.abs() >= 0.1 * big).map(|(x, &c)| (x.abs(), c)).collect();
    parts.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut text: Vec<String> = parts.iter().take(6).map(|&(_, c)| names[c].clone()).collect();
    if parts.len() > 6 {
        text.push(format!("and {} more", parts.len() - 6));
    }
    text.join(", ")
}

/// `sv` relative to `top`, as a list.
fn relative_list(sv: &[f64], top: f64) -> String {
    sv.iter().map(|s| format!("{:.1e}", s / top)).collect::<Vec<_>>().join(", ")
}

/// Finds the base parameters from `regressor` (the traced Y(q, q̇, q̈), output row-major
/// DOF × NPARAMS), evaluated as scheduled on random states. `source` is the robot file (named in
/// the error when the regressor is not finite on those states: gravity, lengths or limits too
/// large for f64).
///
/// The rank rule, in two steps on Y stacked over the states (SI units):
/// 1. the columns are visited in the order of π; one whose residual after the earlier kept
///    columns is below [`RANK_TOL`] of its own norm is dependent;
/// 2. the kept columns' singular values are tested: while the smallest is below [`KEEP_TOL`] of
///    the largest, its combination is dropped (the last parameter in π order that takes part in
///    it is regrouped into the others). A dropped combination above [`NULL_TOL`] of the largest
///    singular value of the whole stacked Y is a gap that is not clear: [`Parameters::warnings`]
///    says so, with the singular values around the cut and the parameters involved.
pub fn base_parameters(model: &Model, regressor: &Function, source: &std::path::Path) -> crate::Result<Parameters> {
    let n = model.dof();
    let np = (BODY_PARAMS + DRIVE_PARAMS) * n;
    let standard = standard_vector(model);
    let names = parameter_names(model);
    if n == 0 {
        return Ok(Parameters {
            names,
            standard,
            base: Vec::new(),
            map: Vec::new(),
            base_values: Vec::new(),
            regroup_error: 0.0,
            warnings: Vec::new(),
        });
    }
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
    if w.iter().any(|x| !x.is_finite()) {
        let g = model.gravity;
        return Err(crate::Error::robot(
            source,
            "gravity, joint origins and limits",
            format!(
                "the joint torque regressor overflows (is not finite) on the random states the base parameters are \
                 found on (gravity [{:e}, {:e}, {:e}] m/s^2): the robot's sizes are beyond what f64 dynamics can hold",
                g[0], g[1], g[2]
            ),
            "give the gravity (--gravity, m/s^2), the joint origins (m) and the limits (rad or m) physical sizes",
        ));
    }
    // Entries of this size would overflow the sums of squares below: an exact power-of-two
    // scaling (which changes no decision) brings them near 1.
    let amax = armgen_runtime::compare::max_abs_of(w.iter());
    if amax > 1e100 {
        w *= 2f64.powi(-(amax.log2().ceil() as i32));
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
    // The kept columns must be well conditioned together, not only one by one: drop the
    // combination of the smallest singular value while it is below KEEP_TOL.
    let mut warnings = Vec::new();
    let (full_sv, full_v) = sorted_svd(&w);
    let top = full_sv.first().copied().unwrap_or(0.0);
    loop {
        if base.is_empty() {
            break;
        }
        let wb = DMatrix::from_fn(w.nrows(), base.len(), |r, c| w[(r, base[c])]);
        let (sv, vs) = sorted_svd(&wb);
        let last = sv.len() - 1;
        if sv[last] >= KEEP_TOL * sv[0] {
            break;
        }
        let v = &vs[last];
        let big = armgen_runtime::compare::max_abs_of(v.iter());
        let drop = (0..base.len()).rev().find(|&c| v[c].abs() >= 0.1 * big).unwrap_or(last);
        base.remove(drop);
    }
    // The gap test on the whole stacked Y: the first dropped singular value must be round-off.
    let nb = base.len();
    if let Some(&next) = full_sv.get(nb) {
        if next > NULL_TOL * top {
            let cols: Vec<usize> = (0..np).collect();
            let around = &full_sv[nb.saturating_sub(2)..(nb + 3).min(full_sv.len())];
            let dropped: Vec<String> = (nb..full_sv.len())
                .take_while(|&k| full_sv[k] > NULL_TOL * top)
                .take(4)
                .map(|k| format!("{:.1e}: {}", full_sv[k] / top, involved(&full_v[k], &cols, &names)))
                .collect();
            warnings.push(format!(
                "base parameters: the rank gap is not clear: the stacked regressor's singular values around the \
                 cut at {nb} are {} (relative to the largest); kept {nb} base parameters, so that the stacked base \
                 regressor keeps sigma_min/sigma_max >= {KEEP_TOL:e}; the combinations dropped (regrouped, not \
                 identifiable beyond that) involve {}",
                relative_list(around, top),
                dropped.join("; ")
            ));
        }
    }
    // K: the independent columns' own coefficient is 1; a dependent column's coefficients come
    // from least squares on the independent ones.
    let wb = DMatrix::from_fn(w.nrows(), nb, |r, c| w[(r, base[c])]);
    let mut map = vec![0.0; nb * np];
    for (b, &j) in base.iter().enumerate() {
        map[b * np + j] = 1.0;
    }
    if nb > 0 {
        let svd = wb.clone().svd(true, true);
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
    let base_values: Vec<f64> = (0..nb).map(|b| (0..np).map(|j| map[b * np + j] * standard[j]).sum()).collect();
    let full = &w * nalgebra::DVector::from_column_slice(&standard);
    let grouped = &wb * nalgebra::DVector::from_column_slice(&base_values);
    let mut regroup = armgen_runtime::compare::MaxError::new();
    for s in 0..count {
        let rows = s * n..(s + 1) * n;
        regroup.add(&grouped.as_slice()[rows.clone()], &full.as_slice()[rows]);
    }
    let regroup_error = regroup.rel;
    Ok(Parameters { names, standard, base, map, base_values, regroup_error, warnings })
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
