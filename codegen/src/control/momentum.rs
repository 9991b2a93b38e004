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
//! that first measures the contact's effect, and the sample that sees r cross h). tests/control.rs
//! (`momentum_observer_in_c_estimates_a_contact`) checks this for the C observer in f64 and f32,
//! with a drive train.
//!
//! A spec's `[momentum_observer] gain = …` (1/s, a number or one per joint) adds the unit to the
//! generated controllers: C `<name>_momentum_observer_state`, `<name>_momentum_observer_init`,
//! `<name>_momentum_observer_step`, Rust `<name>_control::momentum_observer::{State, init, step}`,
//! in the precision of the output (`--precision f32` too); [`Observer`] runs the same kernel
//! through the interpreter.

use crate::derive::{friction, joint_trig, momentum, momentum_jacobian, rnea};
use crate::error::{Error, Result};
use crate::ir::schedule::{Function, Param, Shape};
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

/// The observer kernel for `model` with gains `gain` (1/s, one per joint) at period `dt`.
/// Inputs: q, q̇, τ (torque held over the last sample), I, r (previous), p_0, primed (one
/// real). Outputs: r, I', p_0'.
pub fn kernel(model: &Model, gain: &[f64], dt: f64) -> Result<Function> {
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
    let p: Vec<Sym> = momentum(model, &jt, &qd)
        .into_iter()
        .zip(&model.bodies)
        .zip(&qd)
        .map(|((p, b), &v)| p + v * lit(b.drive.armature))
        .collect();
    let tau_f = friction(model, &qd);
    let dp = momentum_jacobian(model, &jt, &qd);
    let cqd = rnea(model, &jt, &qd, &zeros, false);
    let grav = rnea(model, &jt, &zeros, &zeros, true);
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
    let vec = |name: &str, doc: &str| Param { name: name.into(), shape: Shape::Vector(n), doc: doc.into() };
    let ids = |v: &[Sym<'_>]| v.iter().map(|s| s.id()).collect();
    Ok(Function::build(
        &g,
        "kernel",
        "One sample of the generalized-momentum observer: r = K_o (p − p_0 − ∫(τ − τ_f + Cᵀ q̇ − G + r)), \
         the estimated external joint torques (τ_f: the drive train's friction, if any).",
        vec![
            (0, vec("q", "measured joint positions")),
            (1, vec("qd", "measured joint velocities")),
            (2, vec("tau", "joint torque applied over the last sample (N m)")),
            (3, vec("integral", "the integral I of the last sample")),
            (4, vec("r_prev", "the estimate of the last sample (N m)")),
            (5, vec("p0", "the momentum at the first sample")),
            (
                6,
                Param {
                    name: "primed".into(),
                    shape: Shape::Vector(1),
                    doc: "1 after the first sample, else 0".into(),
                },
            ),
        ],
        vec![
            (vec("r", "estimated external joint torques (N m)"), ids(&r)),
            (vec("integral_next", "the integral I after this sample"), ids(&int_next)),
            (vec("p0_next", "p_0 after this sample"), ids(&p0_next)),
        ],
    ))
}

/// The observer stepped through the interpreted kernel.
#[derive(Clone, Debug)]
pub struct Observer {
    kernel: Function,
    integral: Vec<f64>,
    r: Vec<f64>,
    p0: Vec<f64>,
    primed: bool,
}

impl Observer {
    /// A fresh observer (the first step primes it).
    pub fn new(model: &Model, gain: &[f64], dt: f64) -> Result<Observer> {
        let n = model.dof();
        Ok(Observer {
            kernel: kernel(model, gain, dt)?,
            integral: vec![0.0; n],
            r: vec![0.0; n],
            p0: vec![0.0; n],
            primed: false,
        })
    }

    /// One sample: measurements and the torque applied over the last sample; returns r.
    pub fn step(&mut self, q: &[f64], qd: &[f64], tau: &[f64]) -> &[f64] {
        let flag = [if self.primed { 1.0 } else { 0.0 }];
        let mut out = self.kernel.run(&[q, qd, tau, &self.integral, &self.r, &self.p0, &flag]);
        self.p0 = out.pop().unwrap_or_default();
        self.integral = out.pop().unwrap_or_default();
        self.r = out.pop().unwrap_or_default();
        self.primed = true;
        &self.r
    }
}
