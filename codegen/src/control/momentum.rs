//! The generalized-momentum observer (De Luca et al.): an estimate r of the external joint
//! torques without q̈,
//!
//! r(t) = K_o (p(t) − p(0) − ∫₀ᵗ (τ + C(q, q̇)ᵀ q̇ − G(q) + r) ds),  p = M(q) q̇,
//!
//! so that ṙ = K_o (τ_ext − r): each r_i follows its external torque with the first-order lag
//! 1 / K_o,i. From M q̈ + C q̇ + G = τ + τ_ext and Ṁ = C + Cᵀ (Christoffel C),
//! ṗ = τ + τ_ext + Cᵀ q̇ − G, which the integral cancels up to τ_ext.
//!
//! # The traced kernel
//! Cᵀ q̇ = Ṁ q̇ − C q̇, with Ṁ q̇ = (∂p/∂q) q̇ from [`crate::derive::momentum_jacobian`] and
//! C q̇ one Newton–Euler pass without gravity; G a Newton–Euler pass at rest; p the O(n) momentum
//! pass. Per sample k (rectangle rule, the torque τ_{k−1} held over the last sample, β = Cᵀ q̇ − G
//! at the new measurement):
//!
//! I_k = I_{k−1} + dt (τ_{k−1} + β(q_k, q̇_k) + r_{k−1}),  r_k = K_o (p_k − p_0 − I_k).
//!
//! The first sample (flag `primed` = 0) sets p_0 = p and I = 0 (r = 0); the kernel is branch
//! free: I' = primed (I + dt (…)), p_0' = primed p_0 + (1 − primed) p. The discrete estimate obeys
//! r_k = (1 − K_o dt) r_{k−1} + K_o dt τ_ext for a constant τ_ext: stable for K_o dt < 2 and the
//! documented lag for K_o dt ≪ 1 ([`check_gain`]).
//!
//! **Drive train.** With armature I_a and friction τ_f(q̇) (a drive file, URDF `<dynamics>`, MJCF
//! joint attributes), the plant is (M + I_a) q̈ + C q̇ + G + τ_f = τ + τ_ext: the kernel's momentum
//! is p = (M + I_a) q̇ and it integrates τ − τ_f(q̇_k) instead of τ (I_a is constant, so Ṁ and
//! Cᵀ q̇ are the rigid body's), so the friction is not reported as an external torque.
//!
//! **Detection time.** For a contact torque τ_c switched on at t_c, r follows
//! τ_c (1 − e^{−K_o (t − t_c)}); a threshold h < |τ_c| on |r| is crossed after
//! ln(τ_c / (τ_c − h)) / K_o, and a detector sampling r fires within that plus 2 dt (the sample
//! that first measures the contact's effect, and the sample that sees r cross h). tests/control/hardening.rs
//! (`momentum_observer_in_c_estimates_a_contact`) checks this for the C observer in f64 and f32,
//! with a drive train.
//!
//! A spec's `[momentum_observer] gain = …` (1/s, a number or one per joint) adds the unit to the
//! generated controllers: C `<name>_momentum_observer_state`, `<name>_momentum_observer_init`,
//! `<name>_momentum_observer_step`, Rust `<name>_control::momentum_observer::{State, init, step}`,
//! in the precision of the output (`--precision f32` too); [`Observer`] runs the same kernel
//! through the interpreter.
//!
//! # The step
//! What the generated `step` does around the kernel is the observer's [`ObserverPlan`]
//! ([`plan`]: the state fields, where each kernel input comes from, which field each output is
//! committed to, the flag set on an accepted sample, the exposed estimate r); the back ends print
//! it as they print a controller's [`crate::control::plan::StepPlan`], and [`Observer`] executes
//! it. The kernel's parameters and the plan's bindings come from one list (`bindings`).

use super::plan::{Field, FieldId, FieldType, Measured, ObserverPlan, ObserverSource, Sink};
use crate::derive::{
    friction, friction_with, joint_trig, momentum, momentum_jacobian, momentum_jacobian_with, momentum_parts_with,
    rnea, rnea_with,
};
use crate::error::{Error, Result};
use crate::ir::schedule::{Dim, Function, Param, Shape};
use crate::ir::{Graph, Sym};
use crate::model::Model;

/// Refuses gains whose discrete observer is unstable or far from its continuous lag: every
/// K_o,i must be positive and K_o,i dt ≤ 0.5.
pub fn check_gain(gain: &[f64], dt: f64, n: usize) -> Result<()> {
    let err = |problem: String| Error::Option {
        option: "momentum observer gain".into(),
        problem,
        fix: format!("give {n} gains K_o > 0 (1/s) with K_o dt <= 0.5, e.g. 50 at dt = 1 ms"),
    };
    if gain.len() != n {
        return Err(err(format!("{} gains for {n} joints", gain.len())));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(err(format!("dt = {dt} is not a sample period")));
    }
    if let Some((i, k)) = gain.iter().enumerate().find(|(_, &k)| !(k.is_finite() && k > 0.0 && k * dt <= 0.5)) {
        return Err(err(format!("gain {i} is {k} 1/s (K_o dt = {})", k * dt)));
    }
    Ok(())
}

/// The observer's name in the generated code (`<name>_momentum_observer_step`,
/// `<name>_control::momentum_observer`).
pub const ID: &str = "momentum_observer";

/// The observer's state fields, in declaration order.
const INTEGRAL: FieldId = FieldId(0);
const R: FieldId = FieldId(1);
const P0: FieldId = FieldId(2);
const PRIMED: FieldId = FieldId(3);

fn fields() -> Vec<Field> {
    vec![
        Field {
            name: "integral",
            ty: FieldType::Joints,
            doc: "The integral of τ − τ_f + Cᵀ q̇ − G + r since the first sample (N m s).",
        },
        Field { name: "r", ty: FieldType::Joints, doc: "The latest estimate r (N m)." },
        Field {
            name: "p0",
            ty: FieldType::Joints,
            doc: "The generalized momentum (M + armature) q̇ at the first sample.",
        },
        Field { name: "primed", ty: FieldType::Flag, doc: "True after the first accepted sample." },
    ]
}

/// The kernel's parameters for `n` joints, each with its binding in the plan: the inputs (q, q̇,
/// τ held over the last sample, I, r of the last sample, p_0, primed as one real) and the
/// outputs (r, I', p_0'); with run-time parameters (`nbase` of them) the last input is θ.
#[allow(clippy::type_complexity)]
fn bindings(n: usize, nbase: Option<usize>) -> (Vec<(Param, ObserverSource)>, Vec<(Param, Sink)>) {
    let vec = |name: &str, doc: &str| Param {
        name: name.into(),
        shape: Shape::Vector(n),
        dims: vec![Dim::Dof],
        doc: doc.into(),
    };
    let measured = |m: Measured| (m.param(n), ObserverSource::Measured(m));
    let mut inputs = vec![
        measured(Measured::Q),
        measured(Measured::Qd),
        measured(Measured::Tau),
        (vec("integral", "the integral I of the last sample"), ObserverSource::Field(INTEGRAL)),
        (vec("r_prev", "the estimate of the last sample (N m)"), ObserverSource::Field(R)),
        (vec("p0", "the momentum at the first sample"), ObserverSource::Field(P0)),
        (
            Param {
                name: "primed".into(),
                shape: Shape::Vector(1),
                dims: vec![Dim::Fixed],
                doc: "1 after the first sample, else 0".into(),
            },
            ObserverSource::Field(PRIMED),
        ),
    ];
    if let Some(nb) = nbase {
        inputs.push((crate::derive::functions::theta_param(nb), ObserverSource::Params));
    }
    let outputs = vec![
        (vec("r", "estimated external joint torques (N m)"), Sink::Commit { field: R, local: "r_new" }),
        (vec("integral_next", "the integral I after this sample"), Sink::Commit { field: INTEGRAL, local: "integral" }),
        (vec("p0_next", "p_0 after this sample"), Sink::Commit { field: P0, local: "p0" }),
    ];
    (inputs, outputs)
}

/// The observer's step plan (module documentation, "The step"): its kernel ([`kernel`]) is
/// bound by position; `nbase`: the number of run-time base parameters (`None`: folded).
pub fn plan(n: usize, nbase: Option<usize>) -> ObserverPlan {
    let (inputs, outputs) = bindings(n, nbase);
    ObserverPlan {
        fields: fields(),
        ramps: Vec::new(),
        inputs: inputs.into_iter().map(|(_, s)| s).collect(),
        outputs: outputs.into_iter().map(|(_, s)| s).collect(),
        on_commit: vec![(PRIMED, true)],
        // A rejected sample holds the state (the next accepted one integrates over both).
        on_reject: Vec::new(),
        safe_applied: None,
        estimate: Some(R),
    }
}

/// The observer kernel for `model` with gains `gain` (1/s, one per joint) at period `dt`, with
/// the parameters of `bindings`: inputs q, q̇, τ (torque held over the last sample), I,
/// r (previous), p_0, primed (one real) and, with `runtime` (the base parameter columns), θ;
/// outputs r, I', p_0'.
pub fn kernel(model: &Model, gain: &[f64], dt: f64, runtime: Option<&[usize]>) -> Result<Function> {
    let n = model.dof();
    check_gain(gain, dt, n)?;
    let g = Graph::new();
    let input = |arg: u16, len: usize| -> Vec<Sym<'_>> { (0..len).map(|i| g.sym(g.input(arg, i as u16))).collect() };
    let lit = |v: f64| g.sym(g.constant(v));
    let (q, qd, tau, int, r_prev, p0) = (input(0, n), input(1, n), input(2, n), input(3, n), input(4, n), input(5, n));
    let primed = input(6, 1)[0];
    let jt = joint_trig(model, &q);
    let zeros = vec![lit(0.0); n];
    // p = M q̇ with the drive train's armature; the friction τ_f(q̇) is taken off the applied
    // torque (so a drive file's friction is not reported as an external torque).
    let params = runtime.map(|columns| {
        let theta = input(7, columns.len());
        crate::derive::functions::params_of_theta(&g, model, columns, &theta)
    });
    let (p, tau_f, dp, cqd, grav) = match &params {
        None => (
            momentum(model, &jt, &qd)
                .into_iter()
                .zip(&model.bodies)
                .zip(&qd)
                .map(|((p, b), &v)| p + v * lit(b.drive.armature))
                .collect::<Vec<Sym>>(),
            friction(model, &qd),
            momentum_jacobian(model, &jt, &qd),
            rnea(model, &jt, &qd, &zeros, false),
            rnea(model, &jt, &zeros, &zeros, true),
        ),
        Some(pr) => (
            momentum_parts_with(model, pr, &jt, &qd)
                .p
                .into_iter()
                .zip(&pr.0)
                .zip(&qd)
                .map(|((p, b), &v)| p + v * b.drive[0])
                .collect(),
            friction_with(model, pr, &qd),
            momentum_jacobian_with(model, pr, &jt, &qd),
            rnea_with(model, pr, &jt, &qd, &zeros, false),
            rnea_with(model, pr, &jt, &zeros, &zeros, true),
        ),
    };
    let (mut r, mut int_next, mut p0_next) = (Vec::new(), Vec::new(), Vec::new());
    let one_minus = lit(1.0) - primed;
    for i in 0..n {
        let mut mdot_qd = lit(0.0);
        for (j, &v) in qd.iter().enumerate() {
            mdot_qd += dp[i][j] * v;
        }
        let beta = mdot_qd - cqd[i] - grav[i];
        let ii = primed * (int[i] + lit(dt) * (tau[i] - tau_f[i] + beta + r_prev[i]));
        let pp = primed * p0[i] + one_minus * p[i];
        r.push(lit(gain[i]) * (p[i] - pp - ii));
        int_next.push(ii);
        p0_next.push(pp);
    }
    let ids = |v: &[Sym<'_>]| v.iter().map(|s| s.id()).collect::<Vec<_>>();
    let (inputs, outputs) = bindings(n, runtime.map(|c| c.len()));
    let values = [ids(&r), ids(&int_next), ids(&p0_next)];
    Ok(Function::build(
        &g,
        "kernel",
        "One sample of the generalized-momentum observer: r = K_o (p − p_0 − ∫(τ − τ_f + Cᵀ q̇ − G + r)), \
         the estimated external joint torques (τ_f: the drive train's friction, if any).",
        inputs.into_iter().enumerate().map(|(i, (p, _))| (i as u16, p)).collect(),
        outputs.into_iter().zip(values).map(|((p, _), v)| (p, v)).collect(),
    ))
}

/// The observer stepped through the interpreted kernel, as its [`plan`] says (the generated
/// `step`'s bookkeeping, executed).
#[derive(Clone, Debug)]
pub struct Observer {
    kernel: Function,
    plan: ObserverPlan,
    /// The state fields in plan order (a flag is one entry, 1.0 or 0.0).
    fields: Vec<Vec<f64>>,
}

impl Observer {
    /// A fresh observer (the first step primes it).
    pub fn new(model: &Model, gain: &[f64], dt: f64) -> Result<Observer> {
        let n = model.dof();
        let plan = plan(n, None);
        let fields = plan
            .fields
            .iter()
            .map(|f| match f.ty {
                FieldType::Joints => vec![0.0; n],
                FieldType::Flag => vec![0.0],
            })
            .collect();
        Ok(Observer { kernel: kernel(model, gain, dt, None)?, plan, fields })
    }

    /// The exposed estimate r.
    fn estimate(&self) -> &[f64] {
        self.plan.estimate.map(|f| self.fields[f.0].as_slice()).unwrap_or_default()
    }

    /// One sample: measurements and the torque applied over the last sample; returns r (the
    /// last estimate when a measurement or the result is not finite: the state is held).
    pub fn step(&mut self, q: &[f64], qd: &[f64], tau: &[f64]) -> &[f64] {
        let finite = |x: &[f64]| x.iter().all(|v| v.is_finite());
        if !(finite(q) && finite(qd) && finite(tau)) {
            return self.estimate();
        }
        let inputs: Vec<&[f64]> = self
            .plan
            .inputs
            .iter()
            .map(|s| match *s {
                ObserverSource::Measured(Measured::Q) => q,
                ObserverSource::Measured(Measured::Qd) => qd,
                ObserverSource::Measured(Measured::Tau) => tau,
                ObserverSource::Field(f) => self.fields[f.0].as_slice(),
                // Observer::new traces the folded kernel: it has no θ input.
                ObserverSource::Params => &[],
            })
            .collect();
        let out = self.kernel.run(&inputs);
        if out.iter().all(|o| finite(o)) {
            for (sink, value) in self.plan.outputs.iter().zip(out) {
                if let Sink::Commit { field, .. } = *sink {
                    self.fields[field.0] = value;
                }
            }
            for &(f, v) in &self.plan.on_commit {
                self.fields[f.0] = vec![if v { 1.0 } else { 0.0 }];
            }
        } else {
            for &(f, v) in &self.plan.on_reject {
                self.fields[f.0] = vec![if v { 1.0 } else { 0.0 }];
            }
        }
        self.estimate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plan binds every kernel parameter: inputs and outputs by position, each field read
    /// as the kernel's parameter of the field's length, every commit read back next sample.
    #[test]
    fn plan_binds_the_kernel() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let robot = crate::Config::new(root.join("urdf/sagittarius.toml")).load().unwrap();
        let model = robot.model;
        let n = model.dof();
        let k = kernel(&model, &vec![50.0; n], 0.001, None).expect("kernel");
        let p = plan(n, None);
        assert_eq!(k.inputs.len(), p.inputs.len());
        assert_eq!(k.outputs.len(), p.outputs.len());
        for (param, src) in k.inputs.iter().zip(&p.inputs) {
            let Shape::Vector(len) = param.shape else { panic!("{}: not a vector", param.name) };
            match *src {
                ObserverSource::Measured(m) => assert_eq!((param.name.as_str(), len), (m.name(), n)),
                ObserverSource::Params => panic!("a folded kernel with a θ input"),
                ObserverSource::Field(f) => {
                    assert_eq!(len, if p.field(f).ty == FieldType::Flag { 1 } else { n }, "{}", param.name);
                }
            }
        }
        for s in &p.outputs {
            let Sink::Commit { field, .. } = *s else { panic!("an observer output that is not a commit: {s:?}") };
            assert!(p.inputs.contains(&ObserverSource::Field(field)), "{field:?} committed, never read");
        }
        assert!(p.estimate.is_some() && p.ramps.is_empty() && p.safe_applied.is_none());
    }
}
