//! Validation of what was emitted: the scheduled functions of an [`Output`] (interpreted exactly
//! as printed, [`Function::run`]) against the independent numeric reference and against physical
//! identities, on random states.
//!
//! [`Function::run`] interprets the straight-line program the back ends print, operation for
//! operation (only `sin`/`cos` come from another library), so this validates derivation, passes
//! and scheduling of the very unit that was printed (no second generation). Every comparison
//! goes through [`armgen_runtime::compare::MaxError`], where a NaN fails. The `armgen` command
//! line (crate `armgen-cli`) adds rows for the emitted C, compiled and run on the same
//! [`Sample`]s.

pub mod control;

use crate::error::{Error, Result};
use crate::generate::Output;
use crate::ir::schedule::Function;
use crate::params::{KEEP_TOL, LIMIT_SAMPLED, RANK_TOL};
use armgen_runtime::compare::{max_abs_of, min_of, nan_max, MaxError};
use armgen_runtime::reference::Model as Reference;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use std::fmt;

/// Functions with rows of their own in [`check`] beyond [`REFERENCE_ROWS`].
pub const PARAMETER_ROWS: [&str; 3] = ["regressor", "base_regressor", "friction"];

/// Tolerance for direct comparisons with the reference (relative to the quantity's scale).
pub const TOL_DIRECT: f64 = 1e-10;
/// Tolerance for identities checked by finite differences, beyond the finite differences' own
/// error (estimated on every state from two step sizes, see [`check`]).
pub const TOL_FINITE_DIFF: f64 = 1e-6;

/// One line of the report.
#[derive(Clone, Debug)]
pub struct Row {
    /// What was checked.
    pub name: String,
    /// Maximum absolute error.
    pub max_abs: f64,
    /// Maximum error relative to the quantity's scale.
    pub max_rel: f64,
    /// The tolerance on `max_rel`.
    pub tol: f64,
}

impl Row {
    /// The row of an accumulated error.
    pub fn new(name: &str, error: &MaxError, tol: f64) -> Row {
        Row { name: name.into(), max_abs: error.abs, max_rel: error.rel, tol }
    }

    /// A row that records a failure that has no numbers (compile error, crash).
    pub fn failed(name: &str) -> Row {
        Row { name: name.into(), max_abs: f64::INFINITY, max_rel: f64::INFINITY, tol: 0.0 }
    }

    /// True when the error is within the tolerance (false on NaN).
    pub fn passed(&self) -> bool {
        self.max_rel <= self.tol
    }
}

/// The result of [`check`].
#[derive(Clone, Debug)]
pub struct Report {
    /// Robot name.
    pub robot: String,
    /// DOF.
    pub dof: usize,
    /// Random states used.
    pub states: usize,
    /// The checks.
    pub rows: Vec<Row>,
    /// Remarks printed under the table (how the C was compiled, or why it was skipped).
    pub notes: Vec<String>,
}

impl Report {
    /// True when there is at least one row and every row is within its tolerance.
    pub fn passed(&self) -> bool {
        !self.rows.is_empty() && self.rows.iter().all(Row::passed)
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{} ({} DOF), {} random states", self.robot, self.dof, self.states)?;
        writeln!(f, "  {:52} {:>10} {:>10} {:>8}  result", "check", "max abs", "max rel", "tol")?;
        for r in &self.rows {
            let ok = if r.passed() { "ok" } else { "FAIL" };
            writeln!(f, "  {:52} {:>10.2e} {:>10.2e} {:>8.0e}  {ok}", r.name, r.max_abs, r.max_rel, r.tol)?;
        }
        for n in &self.notes {
            for (k, line) in n.lines().enumerate() {
                writeln!(f, "  {} {line}", if k == 0 { "note:" } else { "     " })?;
            }
        }
        Ok(())
    }
}

/// One random state with the reference's values on it (also what the C harness is run on).
#[derive(Clone, Debug)]
pub struct Sample {
    /// q.
    pub q: Vec<f64>,
    /// q̇.
    pub qd: Vec<f64>,
    /// q̈.
    pub qdd: Vec<f64>,
    /// Reference inverse dynamics, also the torque the forward dynamics are evaluated at.
    pub tau: Vec<f64>,
    /// Reference M (row-major).
    pub m: Vec<f64>,
    /// Reference C (row-major).
    pub c: Vec<f64>,
    /// Reference G.
    pub g: Vec<f64>,
    /// Reference forward dynamics at `tau`.
    pub fd: Vec<f64>,
    /// Reference nonlinear effects: bias torque C q̇ + G plus the drive train's friction.
    pub h: Vec<f64>,
    /// The description's base parameters (the `theta` input of run-time-parameter functions).
    pub theta: Vec<f64>,
}

impl Sample {
    /// The input arrays of `f` on this sample, matched by parameter name (`q`, `qd`, `qdd`,
    /// `tau`: the reference torque, as in the forward-dynamics rows); `None` if a parameter has
    /// another name or size.
    pub fn inputs_for<'a>(&'a self, f: &Function) -> Option<Vec<&'a [f64]>> {
        f.inputs
            .iter()
            .map(|p| {
                let a: &[f64] = match p.name.as_str() {
                    "q" => &self.q,
                    "qd" => &self.qd,
                    "qdd" => &self.qdd,
                    "tau" => &self.tau,
                    "theta" => &self.theta,
                    _ => return None,
                };
                (a.len() == p.shape.len()).then_some(a)
            })
            .collect()
    }

    /// The reference value of output `name` of a function with these inputs: `m`, `c`, `g`
    /// (M, C, G), `tau` (inverse dynamics at q̈), `qdd` (forward dynamics at τ).
    pub fn reference_output(&self, name: &str) -> Option<&[f64]> {
        match name {
            "m" => Some(&self.m),
            "c" => Some(&self.c),
            "g" => Some(&self.g),
            "tau" => Some(&self.tau),
            "qdd" => Some(&self.fd),
            "h" => Some(&self.h),
            _ => None,
        }
    }

    /// The reference value of the standard function `name`, if it is one.
    pub fn reference_of(&self, name: &str) -> Option<&[f64]> {
        match name {
            "mass_matrix" => Some(&self.m),
            "coriolis_matrix" => Some(&self.c),
            "gravity" => Some(&self.g),
            "inverse_dynamics" => Some(&self.tau),
            "forward_dynamics" => Some(&self.fd),
            "nonlinear_effects" => Some(&self.h),
            _ => None,
        }
    }
}

/// The standard functions and the row label of each against the reference.
pub const REFERENCE_ROWS: [(&str, &str); 6] = [
    ("mass_matrix", "mass_matrix vs reference CRBA"),
    ("coriolis_matrix", "coriolis_matrix vs reference Christoffel"),
    ("gravity", "gravity vs reference"),
    ("inverse_dynamics", "inverse_dynamics vs reference RNEA"),
    ("forward_dynamics", "forward_dynamics vs reference ABA"),
    ("nonlinear_effects", "nonlinear_effects vs reference bias + friction"),
];

/// The options error for a state count of zero (a check on no state proves nothing).
pub(crate) fn no_states() -> Error {
    Error::Option {
        option: "--states".into(),
        problem: "0 random states: a check on no state proves nothing".into(),
        fix: "give at least 1 state (the default is 1000)".into(),
    }
}

/// Central difference of `f` at `x` along `dir` with step `h`, and its error estimate: the
/// difference to the same derivative with step 2h (|D(h) − D(2h)| bounds the truncation error
/// of D(h) by about a third of itself, and shows the rounding error of both, which grows as 1/h
/// and with the size of the summed terms, e.g. over many fixed links).
fn central(f: &dyn Fn(f64) -> Vec<f64>, h: f64) -> (Vec<f64>, Vec<f64>) {
    let d = |s: f64| -> Vec<f64> { f(s).iter().zip(f(-s)).map(|(p, n)| (p - n) / (2.0 * s)).collect() };
    let (d1, d2) = (d(h), d(2.0 * h));
    let err = d1.iter().zip(&d2).map(|(a, b)| (a - b).abs()).collect();
    (d1, err)
}

/// Tolerance of the base regressor against the reference: [`TOL_DIRECT`], or a hundred times the error
/// the regrouping itself accepted on its own states ([`crate::params::Parameters::regroup_error`])
/// when that is larger, capped at 100 [`KEEP_TOL`]: neglected near-dependences explain errors of
/// about [`RANK_TOL`] per regrouped column, combinations dropped for conditioning (an unclear rank
/// gap, which generation warns about) up to about [`KEEP_TOL`], and a regrouping that is worse
/// than the cap fails.
fn base_tolerance(regroup_error: f64) -> f64 {
    TOL_DIRECT.max((100.0 * regroup_error).min(100.0 * KEEP_TOL))
}

/// Adds the error of `got` against a finite-difference `fd` with error estimate `fd_err` to
/// `acc`: what exceeds four times the estimate (NaN stays NaN and fails).
fn add_beyond(acc: &mut MaxError, got: &[f64], fd: &[f64], fd_err: &[f64], scale: f64) {
    for ((g, w), e) in got.iter().zip(fd).zip(fd_err) {
        let excess = (g - w).abs() - 4.0 * e;
        acc.add_error(if excess.is_nan() { f64::NAN } else { excess.max(0.0) }, scale);
    }
}

/// How far the snapped model (what was generated and checked) is from the file as written:
/// M, G and inverse dynamics of the two references on the same states.
fn as_written_note(
    snapped: &Reference,
    record: &crate::desc::SnapRecord,
    exact: &crate::desc::Description,
    samples: &[Sample],
) -> Result<String> {
    let written = Reference::new(&exact.to_reference())
        .map_err(|e| Error::robot(&exact.source, "kinematic tree", e.to_string(), "see the reference's message"))?;
    let (mut m, mut g, mut id) = (MaxError::new(), MaxError::new(), MaxError::new());
    let row_major = |a: &DMatrix<f64>| a.transpose().as_slice().to_vec();
    for s in samples {
        let (q, qd, qdd) =
            (DVector::from_vec(s.q.clone()), DVector::from_vec(s.qd.clone()), DVector::from_vec(s.qdd.clone()));
        m.add(&row_major(&snapped.mass_matrix(&q)), &row_major(&written.mass_matrix(&q)));
        g.add(snapped.gravity_torque(&q).as_slice(), written.gravity_torque(&q).as_slice());
        id.add(snapped.inverse_dynamics(&q, &qd, &qdd).as_slice(), written.inverse_dynamics(&q, &qd, &qdd).as_slice());
    }
    Ok(format!(
        "snapped {} angles and {} axis components (largest change {:.1e}): the snapped model differs from the \
         file as written by M {:.1e}, G {:.1e}, ID {:.1e} (relative, max over the states); --exact takes the \
         file as written",
        record.angles, record.axis_components, record.largest, m.rel, g.rel, id.rel
    ))
}

/// Runs every check of the emitted unit of `out` on `states` random states (deterministic
/// seed) and returns the report with the states it used (with the reference's values, for the C
/// harness).
pub fn check(out: &Output, states: usize) -> Result<(Report, Vec<Sample>)> {
    if states == 0 {
        return Err(no_states());
    }
    let desc = &out.robot.desc;
    let model = &out.robot.model;
    let reference: Reference = out.robot.reference()?;
    let n = model.dof();
    let names = model.joint_names();
    if reference.joint_names() != names {
        return Err(Error::robot(
            &desc.source,
            "joint order",
            format!("generator order {:?} differs from the reference's {:?}", names, reference.joint_names()),
            "this is a bug in armgen; please report it",
        ));
    }
    // Only the emitted functions are checked: each row needs the functions it compares, and a
    // unit without one of them simply has no such row (the reference values are always
    // computed, they are what the C harness is compared with too).
    let get = |name: &str| out.unit.functions.iter().find(|f| f.name == name);
    let (fm, fc, fg, fid, ffd, fnle) = (
        get("mass_matrix"),
        get("coriolis_matrix"),
        get("gravity"),
        get("inverse_dynamics"),
        get("forward_dynamics"),
        get("nonlinear_effects"),
    );
    let (fy, fyb, ffr) = (get("regressor"), get("base_regressor"), get("friction"));
    // Every other emitted function (e.g. the fused mass_coriolis_gravity) is compared output by
    // output with the reference; one the check cannot feed or compare is named in a note.
    let task_names = task_function_names(out);
    let standard = |f: &&Function| {
        REFERENCE_ROWS.iter().any(|(n, _)| *n == f.name)
            || PARAMETER_ROWS.contains(&f.name.as_str())
            || task_names.contains(&f.name)
    };
    let params = out.params.as_ref();
    if (fy.is_some() || fyb.is_some()) && params.is_none() {
        return Err(Error::Backend {
            backend: "check",
            message: "a regressor was emitted without its parameters".into(),
        });
    }
    let mut param_acc = [MaxError::new(); 3];

    let others: Vec<&Function> = out.unit.functions.iter().filter(|f| !standard(f)).collect();
    let mut other_acc = vec![MaxError::new(); others.len()];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed);
    // One accumulator per REFERENCE_ROWS entry, then the identities.
    let r = REFERENCE_ROWS.len();
    let mut acc: Vec<MaxError> = vec![MaxError::new(); r + 6];
    let mut min_eig_ratio = f64::INFINITY;
    let mut samples = Vec::with_capacity(states);
    let theta = params.map(|p| p.base_values.clone()).unwrap_or_default();
    for _ in 0..states {
        let q: Vec<f64> = model
            .bodies
            .iter()
            .map(|b| match (b.limits.lower, b.limits.upper) {
                (Some(lo), Some(hi)) if lo < hi && lo >= -LIMIT_SAMPLED && hi <= LIMIT_SAMPLED => {
                    rng.random_range(lo..hi)
                }
                _ => rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
            })
            .collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        let qdd: Vec<f64> = (0..n).map(|_| rng.random_range(-5.0..5.0)).collect();
        let (vq, vqd, vqdd) =
            (DVector::from_vec(q.clone()), DVector::from_vec(qd.clone()), DVector::from_vec(qdd.clone()));
        let rm = reference.mass_matrix(&vq);
        let rc = reference.coriolis_matrix(&vq, &vqd);
        let rg = reference.gravity_torque(&vq);
        let rtau = reference.inverse_dynamics(&vq, &vqd, &vqdd);
        let rfd = reference.forward_dynamics(&vq, &vqd, &rtau);
        let rh = reference.bias_torque(&vq, &vqd) + reference.friction_torque(&vqd);
        let row_major = |a: &DMatrix<f64>| a.transpose().as_slice().to_vec();
        let m = fm.map(|f| out.call(f, &[&q]).swap_remove(0));
        let c = fc.map(|f| out.call(f, &[&q, &qd]).swap_remove(0));
        let g = fg.map(|f| out.call(f, &[&q]).swap_remove(0));
        let tau = fid.map(|f| out.call(f, &[&q, &qd, &qdd]).swap_remove(0));
        let fd = ffd.map(|f| out.call(f, &[&q, &qd, rtau.as_slice()]).swap_remove(0));
        let tau_f = match ffr {
            Some(f) => out.call(f, &[&qd]).swap_remove(0),
            None => reference.friction_torque(&vqd).as_slice().to_vec(),
        };
        if let Some(m) = &m {
            acc[0].add(m, &row_major(&rm));
        }
        if let Some(c) = &c {
            acc[1].add(c, &row_major(&rc));
        }
        if let Some(g) = &g {
            acc[2].add(g, rg.as_slice());
        }
        if let Some(tau) = &tau {
            acc[3].add(tau, rtau.as_slice());
        }
        if let Some(fd) = &fd {
            acc[4].add(fd, rfd.as_slice());
        }
        if let Some(f) = fnle {
            acc[5].add(&out.call(f, &[&q, &qd])[0], rh.as_slice());
        }
        // Identities on the generated functions.
        if let Some(m) = &m {
            let mm = DMatrix::from_row_slice(n, n, m);
            acc[r].add(m, &row_major(&mm.transpose()));
            let eig = mm.clone().symmetric_eigenvalues();
            let (lo, hi) = (min_of(eig.iter()), max_abs_of(eig.iter()));
            // NaN-safe: a NaN ratio makes the row fail below.
            min_eig_ratio = if (lo / hi).is_nan() { f64::NAN } else { min_eig_ratio.min(lo / hi) };
        }
        if let (Some(m), Some(c), Some(g), Some(tau)) = (&m, &c, &g, &tau) {
            let (mm, cc) = (DMatrix::from_row_slice(n, n, m), DMatrix::from_row_slice(n, n, c));
            let mut sum = &mm * &vqdd + &cc * &vqd;
            for i in 0..n {
                sum[i] += g[i] + tau_f[i];
            }
            acc[r + 1].add(sum.as_slice(), tau);
        }
        if let (Some(tau), Some(fd)) = (&tau, &fd) {
            let fd_on_generated = reference.forward_dynamics(&vq, &vqd, &DVector::from_vec(tau.clone()));
            acc[r + 2].add(fd, fd_on_generated.as_slice());
        }
        let h = 1e-6;
        if let (Some(fm), Some(c)) = (fm, &c) {
            // Ṁ − 2C skew-symmetric, Ṁ by central differences along q̇: (Ṁ − 2C) + (Ṁ − 2C)ᵀ = 0,
            // i.e. Ṁ = C + Cᵀ, compared with the finite-difference Ṁ beyond its own error.
            let m_along = |s: f64| -> Vec<f64> {
                let qs: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + s * b).collect();
                out.call(fm, &[&qs])[0].clone()
            };
            let (mdot, mdot_err) = central(&m_along, h);
            let cc = DMatrix::from_row_slice(n, n, c);
            let c_ct = row_major(&(&cc + cc.transpose()));
            let scale = nan_max(armgen_runtime::compare::max_abs(&mdot), armgen_runtime::compare::max_abs(&c_ct));
            add_beyond(&mut acc[r + 3], &c_ct, &mdot, &mdot_err, scale);
        }
        if let Some(g) = &g {
            // G = ∇V, V from the reference's potential energy, central differences.
            let mut grad = vec![0.0; n];
            let mut grad_err = vec![0.0; n];
            for k in 0..n {
                let v_along = |s: f64| -> Vec<f64> {
                    let mut qs = vq.clone();
                    qs[k] += s;
                    vec![reference.potential_energy(&qs)]
                };
                let (d, e) = central(&v_along, h);
                grad[k] = d[0];
                grad_err[k] = e[0];
            }
            add_beyond(&mut acc[r + 4], g, &grad, &grad_err, armgen_runtime::compare::max_abs(&grad));
        }
        if let (Some(ffd), Some(tau)) = (ffd, &tau) {
            // ID(q, q̇, q̈) vs FD round trip on the generated pair.
            acc[r + 5].add(&out.call(ffd, &[&q, &qd, tau])[0], &qdd);
        }
        // τ = Y π and τ = Y_b θ against the reference's inverse dynamics; the friction against
        // the description's drive train.
        let times = |y: &[f64], x: &[f64]| -> Vec<f64> {
            (0..n).map(|i| (0..x.len()).map(|j| y[i * x.len() + j] * x[j]).sum()).collect()
        };
        if let (Some(f), Some(p)) = (fy, params) {
            param_acc[0].add(&times(&out.call(f, &[&q, &qd, &qdd])[0], &p.standard), rtau.as_slice());
        }
        if let (Some(f), Some(p)) = (fyb, params) {
            param_acc[1].add(&times(&out.call(f, &[&q, &qd, &qdd])[0], &p.base_values), rtau.as_slice());
        }
        if ffr.is_some() {
            param_acc[2].add(&tau_f, reference.friction_torque(&vqd).as_slice());
        }
        let sample = Sample {
            m: row_major(&rm),
            c: row_major(&rc),
            g: rg.as_slice().to_vec(),
            fd: rfd.as_slice().to_vec(),
            h: rh.as_slice().to_vec(),
            tau: rtau.as_slice().to_vec(),
            theta: theta.clone(),
            q,
            qd,
            qdd,
        };
        for (f, acc) in others.iter().zip(&mut other_acc) {
            if let Some(inputs) = sample.inputs_for(f) {
                for (p, got) in f.outputs.iter().zip(f.run(&inputs)) {
                    match sample.reference_output(&p.name) {
                        Some(want) => acc.add(&got, want),
                        None => acc.add_error(f64::NAN, 1.0),
                    }
                }
            }
        }
        samples.push(sample);
    }
    let has = |f: Option<&Function>| f.is_some();
    let mut rows: Vec<Row> = REFERENCE_ROWS
        .iter()
        .zip(&acc)
        .filter(|((name, _), _)| has(get(name)))
        .map(|((_, label), e)| Row::new(label, e, TOL_DIRECT))
        .collect();
    let identities = [
        ("M symmetric", has(fm), TOL_DIRECT),
        ("ID = M qdd + C qd + G + tau_f", has(fm) && has(fc) && has(fg) && has(fid), TOL_DIRECT),
        ("FD vs reference ABA on generated tau", has(fid) && has(ffd), TOL_DIRECT),
        ("Mdot = C + C^T (finite differences)", has(fm) && has(fc), TOL_FINITE_DIFF),
        ("G = grad V (finite differences)", has(fg), TOL_FINITE_DIFF),
        ("FD(q, qd, ID(q, qd, qdd)) = qdd", has(fid) && has(ffd), TOL_DIRECT),
    ];
    for (k, (label, emitted, tol)) in identities.into_iter().enumerate() {
        if emitted {
            rows.push(Row::new(label, &acc[r + k], tol));
        }
    }
    let regroup_error = params.map_or(0.0, |p| p.regroup_error);
    for (k, (label, emitted, tol)) in [
        ("regressor: Y pi vs reference RNEA", has(fy), TOL_DIRECT),
        ("base_regressor: Yb theta vs reference RNEA", has(fyb), base_tolerance(regroup_error)),
        ("friction vs reference", has(ffr), TOL_DIRECT),
    ]
    .into_iter()
    .enumerate()
    {
        if emitted {
            rows.push(Row::new(label, &param_acc[k], tol));
        }
    }
    let mut notes = Vec::new();
    if let Some(params) = params.filter(|p| has(fyb) && base_tolerance(p.regroup_error) > TOL_DIRECT) {
        notes.push(format!(
            "base parameters: {} dependent columns of the regressor are regrouped, some of them dependent only to a \
             relative {RANK_TOL:e} (e.g. angles taken as written, a few 1e-6 rad from a right angle) or dropped so that \
             the base regressor stays well conditioned (an unclear rank gap, see the warning); on the states the rank \
             was found on, Yb theta differs from Y pi by {:.2e}, so its row's tolerance is {:.0e}",
            params.count() - params.base_count(),
            params.regroup_error,
            base_tolerance(params.regroup_error)
        ));
    }
    if let Some(exact) = &out.robot.as_written {
        notes.push(as_written_note(&reference, &desc.snapped, exact, &samples)?);
    }
    for (f, e) in others.iter().zip(&other_acc) {
        let comparable = samples[0].inputs_for(f).is_some()
            && f.outputs.iter().all(|p| samples[0].reference_output(&p.name).is_some());
        if comparable {
            rows.push(Row::new(&format!("{} vs reference", f.name), e, TOL_DIRECT));
        } else {
            notes.push(format!("{}: not compared with the reference (no reference for its inputs or outputs)", f.name));
        }
    }
    rows.extend(task_rows(out, &reference, &samples)?);
    if fm.is_some() {
        let pd_failed = min_eig_ratio.is_nan() || min_eig_ratio <= 0.0;
        rows.push(Row {
            name: format!("M positive definite (min eig/max eig {min_eig_ratio:.1e})"),
            max_abs: if pd_failed { 1.0 } else { 0.0 },
            max_rel: if pd_failed { 1.0 } else { 0.0 },
            tol: 0.0,
        });
    }
    let report = Report { robot: desc.name.clone(), dof: n, states, rows, notes };
    Ok((report, samples))
}

/// Names of the functions of `out` in the `task` and `derivatives` groups
/// ([`crate::functions::group_of`]): per frame, pose, Jacobian and J̇ q̇; the derivatives of ID and FD.
pub fn task_function_names(out: &Output) -> Vec<String> {
    use crate::functions::{group_of, Group};
    out.unit
        .functions
        .iter()
        .filter(|f| matches!(group_of(&f.name), Some(Group::Task | Group::Derivatives)))
        .map(|f| f.name.clone())
        .collect()
}

/// Rows of the task-space functions, on the states of [`check`]: poses and Jacobians against
/// the reference's own forward walk and velocity recursion ([`armgen_runtime::reference::kinematics`]),
/// `J q̈ + J̇ q̇` against the reference's classical frame acceleration, the derivatives of ID and FD
/// against central differences of the reference (beyond the differences' own error, estimated
/// from two steps as in [`central`]), and two identities on the generated functions:
/// `M ∂q̈/∂q = −∂τ/∂q` at q̈ = FD and `M⁻¹ M = 1`. Functions absent from the unit give no row.
fn task_rows(out: &Output, reference: &Reference, samples: &[Sample]) -> Result<Vec<Row>> {
    use armgen_runtime::reference::kinematics::{fd_derivatives, id_derivatives, Frames};
    let n = out.robot.model.dof();
    let frames = Frames::new(&out.robot.desc.to_reference()).map_err(|e| {
        Error::robot(&out.robot.desc.source, "kinematic tree", e.to_string(), "see the reference's message")
    })?;
    let ids = crate::derive::task::frame_identifiers(&out.unit.frames);
    let get = |name: &str| out.unit.functions.iter().find(|f| f.name == name);
    let row_major = |a: &DMatrix<f64>| a.transpose().as_slice().to_vec();
    let (mut pose, mut jac, mut vel, mut acc) = (MaxError::new(), MaxError::new(), MaxError::new(), MaxError::new());
    let (mut did, mut dfd, mut ident, mut inv) = (MaxError::new(), MaxError::new(), MaxError::new(), MaxError::new());
    let fid = get("inverse_dynamics_derivatives");
    let ffd = get("forward_dynamics_derivatives");
    let fm = get("mass_matrix");
    let h = 1e-6;
    for s in samples {
        let (q, qd, qdd) =
            (DVector::from_vec(s.q.clone()), DVector::from_vec(s.qd.clone()), DVector::from_vec(s.qdd.clone()));
        let states = frames.states(&q, &qd, &qdd);
        let names = frames.link_names();
        for (link, id) in out.unit.frames.iter().zip(&ids) {
            let Some(k) = names.iter().position(|l| l == link) else { continue };
            let st = &states[k];
            if let Some(f) = get(&format!("{id}_pose")) {
                let got = &f.run(&[&s.q])[0];
                let mut want = Vec::with_capacity(16);
                for r in 0..3 {
                    want.extend([st.rot[(r, 0)], st.rot[(r, 1)], st.rot[(r, 2)], st.pos[r]]);
                }
                want.extend([0.0, 0.0, 0.0, 1.0]);
                pose.add(got, &want);
            }
            let Some(fj) = get(&format!("{id}_jacobian")) else { continue };
            let j = &fj.run(&[&s.q])[0];
            let rj = frames.jacobian(&q, link).expect("a frame of the walk");
            jac.add(j, &row_major(&rj));
            let jm = DMatrix::from_row_slice(6, n, j);
            let want_v: Vec<f64> = st.v.iter().chain(st.w.iter()).copied().collect();
            vel.add((&jm * &qd).as_slice(), &want_v);
            if let Some(fa) = get(&format!("{id}_jdot_qd")) {
                let jdot_qd = DVector::from_vec(fa.run(&[&s.q, &s.qd])[0].clone());
                let want_a: Vec<f64> = st.a.iter().chain(st.wd.iter()).copied().collect();
                acc.add((&jm * &qdd + jdot_qd).as_slice(), &want_a);
            }
        }
        if let Some(f) = fid {
            let got = f.run(&[&s.q, &s.qd, &s.qdd]);
            let (a1, b1) = id_derivatives(reference, &q, &qd, &qdd, h);
            let (a2, b2) = id_derivatives(reference, &q, &qd, &qdd, 2.0 * h);
            for (g, (d1, d2)) in got.iter().zip([(a1, a2), (b1, b2)]) {
                let (d1, d2) = (row_major(&d1), row_major(&d2));
                let err: Vec<f64> = d1.iter().zip(&d2).map(|(a, b)| (a - b).abs()).collect();
                add_beyond(&mut did, g, &d1, &err, armgen_runtime::compare::max_abs(&d1));
            }
        }
        if let Some(f) = ffd {
            let tau = DVector::from_vec(s.tau.clone());
            let got = f.run(&[&s.q, &s.qd, &s.tau]);
            let (a1, b1, c1) = fd_derivatives(reference, &q, &qd, &tau, h);
            let (a2, b2, c2) = fd_derivatives(reference, &q, &qd, &tau, 2.0 * h);
            for (g, (d1, d2)) in got.iter().zip([(a1, a2), (b1, b2), (c1, c2)]) {
                let (d1, d2) = (row_major(&d1), row_major(&d2));
                let err: Vec<f64> = d1.iter().zip(&d2).map(|(a, b)| (a - b).abs()).collect();
                add_beyond(&mut dfd, g, &d1, &err, armgen_runtime::compare::max_abs(&d1));
            }
            if let (Some(fid), Some(fm)) = (fid, fm) {
                // M ∂q̈/∂x = −∂τ/∂x at q̈ = FD(q, q̇, τ), all generated.
                let m = DMatrix::from_row_slice(n, n, &fm.run(&[&s.q])[0]);
                let dtau = fid.run(&[&s.q, &s.qd, &s.fd]);
                for (k, dq) in got.iter().take(2).enumerate() {
                    let lhs = &m * DMatrix::from_row_slice(n, n, dq);
                    let want: Vec<f64> = dtau[k].iter().map(|x| -x).collect();
                    ident.add(&row_major(&lhs), &want);
                }
                let prod = DMatrix::from_row_slice(n, n, &got[2]) * &m;
                inv.add(&row_major(&prod), &row_major(&DMatrix::identity(n, n)));
            }
        }
    }
    let mut rows = Vec::new();
    if !out.unit.frames.is_empty() {
        rows.extend([
            Row::new("frame poses vs reference forward walk", &pose, TOL_DIRECT),
            Row::new("frame Jacobians vs reference velocity recursion", &jac, TOL_DIRECT),
            Row::new("J qd = reference frame velocity", &vel, TOL_DIRECT),
            Row::new("J qdd + Jdot qd = reference frame acceleration", &acc, TOL_DIRECT),
        ]);
    }
    if fid.is_some() {
        rows.push(Row::new("inverse_dynamics_derivatives vs central differences", &did, TOL_FINITE_DIFF));
    }
    if ffd.is_some() {
        rows.push(Row::new("forward_dynamics_derivatives vs central differences", &dfd, TOL_FINITE_DIFF));
        if fid.is_some() && fm.is_some() {
            rows.push(Row::new("M dqdd/dx = -dtau/dx at qdd = FD", &ident, TOL_DIRECT));
            rows.push(Row::new("minv M = I", &inv, TOL_DIRECT));
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planar2() -> Output {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../urdf/planar2.urdf");
        crate::Config::new(root).generate().unwrap()
    }

    #[test]
    fn passes_on_a_bundled_robot_and_refuses_zero_states() {
        let out = planar2();
        let (report, samples) = check(&out, 20).unwrap();
        assert!(report.passed(), "{report}");
        assert_eq!(samples.len(), 20);
        assert!(check(&out, 0).is_err());
    }

    /// A generated function that returns NaN (or a wrong value) fails every comparison path of
    /// the check: reference rows, identities and the finite-difference rows.
    #[test]
    fn a_nan_returning_function_fails() {
        use crate::ir::schedule::Operand;
        for name in
            ["mass_matrix", "coriolis_matrix", "gravity", "inverse_dynamics", "forward_dynamics", "nonlinear_effects"]
        {
            let mut out = planar2();
            let f = out.unit.functions.iter_mut().find(|f| f.name == name).unwrap();
            // Overwrite the first stored value with NaN.
            let store = f.stores.first_mut().unwrap();
            store.value = Operand::Const(f64::NAN);
            let (report, _) = check(&out, 5).unwrap();
            assert!(!report.passed(), "{name} returning NaN passed:\n{report}");
            let failed: Vec<&str> = report.rows.iter().filter(|r| !r.passed()).map(|r| r.name.as_str()).collect();
            assert!(!failed.is_empty());
        }
    }
}
