//! `armgen check --controller`: the traced controller kernels (interpreted exactly as scheduled,
//! [`Function::run`](crate::ir::schedule::Function::run)) against the reference implementation of the same laws
//! (`armgen_runtime::reference::control`, dense matrices from the numeric reference) on random
//! states, references, observer states and ramp phases.
//!
//! With run-time parameters (`generate --runtime-params`) every kernel takes the base parameters
//! θ; they are checked at the robot file's θ and at a perturbed θ ([`perturbed_parameters`]: every
//! body's parameters scaled, its rotational inertia and its drive train's separately, so the
//! robot stays physically consistent), each against the reference law built on the reference
//! model of the same standard parameters (`with_parameters`), together with the safe torque
//! (gravity compensation) and the momentum observer's first sample.

use super::{Report, Row, TOL_DIRECT};
use crate::control::plan::{Signal, Sink, Source};
use crate::control::Law;
use crate::error::{Error, Result};
use crate::generate::Output;
use armgen_runtime::compare::MaxError;
use armgen_runtime::reference::control::{Controller, State};
use armgen_runtime::reference::Model as Reference;
use nalgebra::DVector;
use rand::{Rng, SeedableRng};

/// One random controller input: measurements, reference and state.
pub struct Sample {
    /// q.
    pub q: Vec<f64>,
    /// q̇.
    pub qd: Vec<f64>,
    /// q_ref.
    pub q_ref: Vec<f64>,
    /// q̇_ref.
    pub qd_ref: Vec<f64>,
    /// q̈_ref.
    pub qdd_ref: Vec<f64>,
    /// Observer state z.
    pub z: Vec<f64>,
    /// Applied torque of the last sample.
    pub u_prev: Vec<f64>,
    /// Held estimate.
    pub d_hold: Vec<f64>,
    /// Observer running.
    pub primed: bool,
    /// Ramp phases ρ^t.
    pub ramp: Vec<f64>,
}

/// Reproducible random [`Sample`]s: q within the joint limits (±π where none), everything else
/// of the order of a tracking controller's operating range.
pub struct Samples {
    rng: rand_chacha::ChaCha8Rng,
    qs: Vec<DVector<f64>>,
    next: usize,
    ramps: usize,
}

impl Samples {
    /// Samples for `gen`'s robot with `ramps` ramp entries.
    pub fn new(model: &crate::model::Model, seed: u64, count: usize, ramps: usize) -> Samples {
        Samples {
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed),
            qs: crate::control::common::sample_positions(model, count, seed ^ 0x9e37),
            next: 0,
            ramps,
        }
    }

    /// The next sample.
    pub fn sample(&mut self) -> Sample {
        let q = self.qs[self.next % self.qs.len()].as_slice().to_vec();
        self.next += 1;
        let n = q.len();
        let mut v = |lo: f64, hi: f64| -> Vec<f64> { (0..n).map(|_| self.rng.random_range(lo..hi)).collect() };
        let qd = v(-2.0, 2.0);
        let dq = v(-0.5, 0.5);
        let q_ref = q.iter().zip(&dq).map(|(a, b)| a + b).collect();
        let qd_ref = v(-2.0, 2.0);
        let qdd_ref = v(-5.0, 5.0);
        let z = v(-5.0, 5.0);
        let u_prev = v(-5.0, 5.0);
        let d_hold = v(-2.0, 2.0);
        let primed = self.rng.random_bool(0.8);
        let ramp = (0..self.ramps).map(|_| self.rng.random_range(0.0..1.0)).collect();
        Sample { q, qd, q_ref, qd_ref, qdd_ref, z, u_prev, d_hold, primed, ramp }
    }
}

/// The kernel outputs [`run_kernel`] returns.
pub struct KernelOut {
    /// The clipped command.
    pub tau: Vec<f64>,
    /// The command before clipping.
    pub tau_raw: Vec<f64>,
    /// The disturbance estimate committed by the step (empty without observer).
    pub d_hat: Vec<f64>,
    /// The observer state committed by the step (empty without observer).
    pub z_next: Vec<f64>,
}

/// Runs `law`'s kernel on `s`, each input taken where the law's step plan takes it from (θ:
/// `theta`, for a unit with run-time parameters). Errors on a state field this checker does not
/// know how to sample.
pub fn run_kernel(law: &Law, s: &Sample, theta: &[f64]) -> Result<KernelOut> {
    let plan = &law.step;
    let primed = [if s.primed { 1.0 } else { 0.0 }];
    let mut inputs: Vec<&[f64]> = Vec::new();
    for source in &plan.inputs {
        inputs.push(match *source {
            Source::Signal(Signal::Q) => &s.q,
            Source::Signal(Signal::Qd) => &s.qd,
            Source::Signal(Signal::QRef) => &s.q_ref,
            Source::Signal(Signal::QdRef) => &s.qd_ref,
            Source::Signal(Signal::QddRef) => &s.qdd_ref,
            Source::Ramps => &s.ramp,
            Source::Params => theta,
            Source::Field(f) => match plan.field(f).name {
                "z" => &s.z,
                "u_prev" => &s.u_prev,
                "d_hat" => &s.d_hold,
                "primed" => &primed,
                other => return Err(unknown_field(law, other)),
            },
        });
    }
    let out = law.kernel.run(&inputs);
    let mut k = KernelOut { tau: Vec::new(), tau_raw: Vec::new(), d_hat: Vec::new(), z_next: Vec::new() };
    for (sink, value) in plan.outputs.iter().zip(out) {
        match *sink {
            Sink::Command => k.tau = value,
            Sink::Raw => k.tau_raw = value,
            Sink::Commit { field, .. } => match plan.field(field).name {
                "d_hat" => k.d_hat = value,
                "z" => k.z_next = value,
                "u_prev" => {}
                other => return Err(unknown_field(law, other)),
            },
        }
    }
    Ok(k)
}

fn unknown_field(law: &Law, field: &str) -> Error {
    Error::Backend {
        backend: "check (controller)",
        message: format!(
            "the {} controller keeps a state field `{field}` that `check` does not sample: teach \
             check::control::run_kernel and the reference state about it",
            law.kind.id()
        ),
    }
}

/// The reference state equivalent to a sample.
pub fn reference_state(ctl: &Controller<'_>, s: &Sample) -> State {
    let mut st = ctl.init();
    let v = |x: &[f64]| DVector::from_vec(x.to_vec());
    st.z = v(&s.z);
    st.u_prev = v(&s.u_prev);
    st.d_hat = v(&s.d_hold);
    st.primed = s.primed;
    st.ramp = s.ramp.clone();
    st
}

/// Standard parameters π near the robot file's `pi` (the reference's order: per joint
/// [m, h, I] then the drive trains [armature, viscous, Coulomb, offset]), physically consistent:
/// each body's ten parameters scaled by s ∈ [0.8, 1.25] (mass, centre of mass kept), its rotational
/// inertia about the joint frame further by t ∈ [1, 1.3] (I_c grows by (t − 1) I_O, positive
/// semidefinite), each drive parameter by its own factor in [0.8, 1.25]. Reproducible (`seed`).
pub fn perturbed_parameters(pi: &[f64], dof: usize, seed: u64) -> Vec<f64> {
    use crate::model::{BODY_PARAMS, DRIVE_PARAMS};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = pi.to_vec();
    for k in 0..dof {
        let s = rng.random_range(0.8..1.25);
        let t = rng.random_range(1.0..1.3);
        for (i, p) in out[BODY_PARAMS * k..BODY_PARAMS * (k + 1)].iter_mut().enumerate() {
            *p *= if i >= 4 { s * t } else { s };
        }
    }
    for p in &mut out[BODY_PARAMS * dof..(BODY_PARAMS + DRIVE_PARAMS) * dof] {
        *p *= rng.random_range(0.8..1.25);
    }
    out
}

/// The parameter sets a check runs: (label suffix, θ, reference model). Without run-time
/// parameters one, the robot file's (θ empty); with them also the perturbed one.
fn parameter_sets(out: &Output, reference: Reference) -> Result<Vec<(&'static str, Vec<f64>, Reference)>> {
    let (Some(theta0), Some(params)) = (out.control.as_ref().and_then(|u| u.theta.clone()), &out.params) else {
        return Ok(vec![("", Vec::new(), reference)]);
    };
    let pi0: Vec<f64> = reference.standard_parameters().iter().copied().collect();
    // The reference's standard parameters must be the ones θ is regrouped from (same order).
    let back = params.base_of(&pi0);
    let scale = armgen_runtime::compare::max_abs_of(theta0.iter().copied()).max(1.0);
    let gap = armgen_runtime::compare::max_abs_of(back.iter().zip(&theta0).map(|(a, b)| a - b));
    if !crate::control::common::le(gap, 1e-9 * scale) {
        return Err(Error::Backend {
            backend: "check (controller)",
            message: format!(
                "the reference's standard parameters regroup to base parameters {gap:.3e} away from the generated \
                 θ: the parameter orders disagree"
            ),
        });
    }
    let pi = perturbed_parameters(&pi0, reference.dof(), 0x7e7a);
    let theta = params.base_of(&pi);
    let perturbed = reference.with_parameters(&DVector::from_vec(pi));
    Ok(vec![(" (robot file's θ)", theta0, reference), (" (perturbed θ)", theta, perturbed)])
}

/// Checks every controller kernel that `out` emitted (it must have a controller) on `states`
/// samples; with run-time parameters at the robot file's θ and at a perturbed one.
pub fn check(out: &Output, states: usize) -> Result<Report> {
    let no_controller = || Error::Option {
        option: "--controller".into(),
        problem: "no controller was requested".into(),
        fix: "give --controller FILE (or let armgen use the default)".into(),
    };
    let (design, unit) = match (&out.design, &out.control) {
        (Some(d), Some(u)) => (d, u),
        _ => return Err(no_controller()),
    };
    if states == 0 {
        return Err(crate::check::no_states());
    }
    let desc = &out.robot.desc;
    let model = &out.robot.model;
    let mut rows = Vec::new();
    for (tag, theta, reference) in parameter_sets(out, out.robot.reference()?)? {
        for law in &unit.laws {
            let ctl = Controller::new(
                &reference,
                design.reference_common(),
                design.reference_law(law.kind).ok_or_else(|| Error::Backend {
                    backend: "check (controller)",
                    message: format!("the {} controller has no reference implementation", law.kind.id()),
                })?,
            );
            let mut samples =
                Samples::new(model, 0xc0de + law.kind.index() as u64, states.max(1), law.step.ramps.len());
            let (mut tau_acc, mut obs_acc) = (MaxError::new(), MaxError::new());
            for _ in 0..states {
                let s = samples.sample();
                let KernelOut { tau, d_hat, z_next, .. } = run_kernel(law, &s, &theta)?;
                let st = reference_state(&ctl, &s);
                let v = |x: &[f64]| DVector::from_vec(x.to_vec());
                let (want, obs) = ctl.law_torque(&st, &v(&s.q), &v(&s.qd), &v(&s.q_ref), &v(&s.qd_ref), &v(&s.qdd_ref));
                let want = ctl.command(&want);
                tau_acc.add(&tau, want.as_slice());
                if let Some((z, d)) = obs {
                    for (got, want) in [(&d_hat, &d), (&z_next, &z)] {
                        obs_acc.add(got, want.as_slice());
                    }
                }
            }
            rows.push(Row::new(&format!("{} command vs reference law{tag}", law.kind.id()), &tau_acc, TOL_DIRECT));
            if law.step.estimate.is_some() {
                rows.push(Row::new(
                    &format!("{} observer (d_hat, z) vs reference{tag}", law.kind.id()),
                    &obs_acc,
                    TOL_DIRECT,
                ));
            }
        }
        if theta.is_empty() {
            continue;
        }
        // The kernels that only exist around the laws, at this θ.
        let mut samples = Samples::new(model, 0x5afe, states.max(1), 0);
        if let Some(safe) = &unit.safe {
            let ctl = Controller::new(&reference, design.reference_common(), design.laws[0].design.reference());
            let mut acc = MaxError::new();
            for _ in 0..states {
                let s = samples.sample();
                let got = safe.run(&[&s.q, &theta]);
                let want = ctl.command(&reference.gravity_torque(&DVector::from_vec(s.q.clone())));
                acc.add(&got[0], want.as_slice());
            }
            rows.push(Row::new(&format!("safe torque B⁻¹ G(q) vs reference{tag}"), &acc, TOL_DIRECT));
        }
        if let Some(k) = &unit.momentum {
            // A primed sample from a zero integral and p_0 = 0: r = K_o (p − dt (τ + Cᵀ q̇ − G − τ_f + r_prev)),
            // Cᵀ q̇ − G from the reference's Ṁ q̇ − C q̇ − G.
            let gains = design.momentum_gain.clone().unwrap_or_default();
            let mut acc = MaxError::new();
            for _ in 0..states {
                let s = samples.sample();
                let v = |x: &[f64]| DVector::from_vec(x.to_vec());
                let (q, qd, tau, r_prev) = (v(&s.q), v(&s.qd), v(&s.u_prev), v(&s.z));
                let zero = vec![0.0; q.len()];
                let got = k.run(&[&s.q, &s.qd, &s.u_prev, &zero, &s.z, &zero, &[1.0], &theta]);
                let mass = reference.mass_matrix(&q);
                let mdot = reference
                    .mass_matrix_derivatives(&q)
                    .iter()
                    .zip(qd.iter())
                    .fold(nalgebra::DMatrix::zeros(q.len(), q.len()), |acc, (d, &v)| acc + d * v);
                let beta = &mdot * &qd - reference.coriolis_matrix(&q, &qd) * &qd - reference.gravity_torque(&q);
                let p = &mass * &qd;
                let integral = (&tau - reference.friction_torque(&qd) + beta + &r_prev) * design.dt;
                let want: Vec<f64> = (0..q.len()).map(|i| gains[i] * (p[i] - integral[i])).collect();
                acc.add(&got[0], &want);
            }
            rows.push(Row::new(&format!("momentum observer r vs reference{tag}"), &acc, TOL_DIRECT));
        }
    }
    Ok(Report {
        robot: format!("{} controllers", desc.name),
        dof: model.dof(),
        states,
        rows,
        notes: design.notes.clone(),
    })
}
