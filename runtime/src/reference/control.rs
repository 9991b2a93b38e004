//! The reference controller: the state machine of the control laws `armgen` generates, on the
//! numeric reference dynamics, and the [`Law`] trait each law's reference implementation (in its
//! module of `armgen::control::law`) implements — written from the textbook formulas,
//! independently of the generated code:
//!
//! * M(q), the Christoffel C(q, q̇) and G(q) are the reference's matrices ([`Model::mass_matrix`],
//!   [`Model::coriolis_matrix`], [`Model::gravity_torque`]); the generated code instead uses one
//!   recursive Newton–Euler pass for M a + C q̇ + G and a polarisation identity for C(q, q̇) v;
//! * the observer's linear system (M + dt c m_p) w = r is solved by a dense LU factorisation; the
//!   generated code uses a sparse LᵀDL (diagonal m_p) or a dense LDLᵀ (full m_p);
//! * the input matrix B is inverted here by LU; the generated code embeds B⁻¹ computed at
//!   generation time.
//!
//! The state machine around the laws (observer start-up, safe torque on non-finite input, gain
//! ramps, saturation) is the documented behaviour of the generated controllers, restated here.
//! See `armgen::control` for the derivations.

use super::Model;
use crate::control::Status;
use nalgebra::{DMatrix, DVector};
use std::sync::Arc;

/// What a controller outputs when it cannot evaluate its law.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SafeTorque {
    /// Zero command.
    Zero,
    /// Gravity compensation G(q) at the last finite measured q (zero before the first one),
    /// clipped like every command.
    Gravity,
}

/// A gain ramp K(t) = K (a + b (1 − ρ^t)); the state carries r = ρ^t, multiplied by `rate`
/// = ρ^dt after every step (t = step · dt).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ramp {
    /// Factor at t = 0.
    pub a: f64,
    /// Added as t → ∞.
    pub b: f64,
    /// ρ^dt.
    pub rate: f64,
}

impl Ramp {
    /// The factor a + b (1 − r).
    pub fn factor(&self, r: f64) -> f64 {
        self.a + self.b * (1.0 - r)
    }
}

/// Settings shared by every law.
#[derive(Clone, Debug)]
pub struct Common {
    /// Sample period (s).
    pub dt: f64,
    /// Input matrix B of the plant M q̈ + C q̇ + G = B u + d (identity for torque commands).
    pub input_matrix: DMatrix<f64>,
    /// Per-joint limits on the command |u_i| (`f64::INFINITY`: none).
    pub limits: Vec<f64>,
    /// Fallback output.
    pub safe: SafeTorque,
}

/// What a law's torque is computed from: the measurements, the reference, the state, and the
/// reference dynamics at the measured state (M, C, G and the drive train's friction), so that
/// every law is written from the same dense matrices.
pub struct LawInputs<'a> {
    /// The reference dynamics.
    pub model: &'a Model,
    /// Sample period (s).
    pub dt: f64,
    /// The controller state before the step (read only).
    pub state: &'a State,
    /// Measured q.
    pub q: &'a DVector<f64>,
    /// Measured q̇.
    pub qd: &'a DVector<f64>,
    /// Reference q.
    pub q_ref: &'a DVector<f64>,
    /// Reference q̇.
    pub qd_ref: &'a DVector<f64>,
    /// Reference q̈.
    pub qdd_ref: &'a DVector<f64>,
    /// e = q − q_ref.
    pub e: DVector<f64>,
    /// ė = q̇ − q̇_ref.
    pub ed: DVector<f64>,
    /// x = [e; ė].
    pub x: DVector<f64>,
    /// M(q) (with the drive train's armature).
    pub mass: DMatrix<f64>,
    /// The Christoffel C(q, q̇).
    pub cor: DMatrix<f64>,
    /// G(q).
    pub g: DVector<f64>,
    /// G(q) + τ_f(q̇): the model-based laws compensate the drive train's friction with gravity.
    pub g_f: DVector<f64>,
}

impl LawInputs<'_> {
    /// The factor a + b (1 − ρ^t) of each ramp slot (1 for an absent ramp); present ramps take
    /// the state's ramp entries in order.
    pub fn factors(&self, slots: &[Option<Ramp>]) -> Vec<f64> {
        factors(slots, &self.state.ramp)
    }
}

/// A control law's reference implementation: its torque from the textbook formula on the
/// reference dynamics. Each law of `armgen` implements it next to its generated form (in its
/// module of `armgen::control::law`), written from the formula, not from the traced code.
pub trait Law: core::fmt::Debug + Send + Sync {
    /// The ramps that exist, in state order.
    fn ramps(&self) -> Vec<Ramp> {
        Vec::new()
    }
    /// The observer gain Y = c m_p of a law with the disturbance observer (its state is z,
    /// d̂ and u_prev; `None`: a law without observer, whose estimate output is zero).
    fn observer_gain(&self) -> Option<&DMatrix<f64>> {
        None
    }
    /// The desired joint torque (before B⁻¹ and clipping) and, for a law with observer, the
    /// updated observer state z and estimate d̂. Pure.
    fn torque(&self, x: &LawInputs<'_>) -> (DVector<f64>, Option<ObserverUpdate>);
}

/// The state a controller carries between samples.
#[derive(Clone, Debug)]
pub struct State {
    /// Observer state z = d̂ − c m_p q̇.
    pub z: DVector<f64>,
    /// Latest disturbance estimate d̂ (held while the observer is not running).
    pub d_hat: DVector<f64>,
    /// Joint torque B u applied since the last step (the observer's input).
    pub u_prev: DVector<f64>,
    /// Last finite measured q.
    pub q_hold: Option<DVector<f64>>,
    /// ρ_j^t of every ramp ([`Law::ramps`] order).
    pub ramp: Vec<f64>,
    /// Joints whose command was clipped in the last step.
    pub saturated: Vec<bool>,
    /// Steps taken since init.
    pub step: u64,
    /// Observer running (false after init and after a rejected step).
    pub primed: bool,
    /// Status of the last step.
    pub status: Status,
}

/// One step's output.
#[derive(Clone, Debug)]
pub struct Output {
    /// The command u.
    pub tau: DVector<f64>,
    /// The disturbance estimate used (zero for laws without observer).
    pub d_hat: DVector<f64>,
    /// The status.
    pub status: Status,
}

/// The observer's new state z and estimate d̂ after one step.
pub type ObserverUpdate = (DVector<f64>, DVector<f64>);

/// A controller for one reference model.
#[derive(Clone, Debug)]
pub struct Controller<'a> {
    model: &'a Model,
    /// Shared settings.
    pub common: Common,
    /// The law.
    pub law: Arc<dyn Law>,
}

/// The factor of each ramp slot (1 for an absent ramp); present ramps take state entries in order.
fn factors(slots: &[Option<Ramp>], r: &[f64]) -> Vec<f64> {
    let mut k = 0;
    slots
        .iter()
        .map(|s| match s {
            Some(ramp) => {
                k += 1;
                ramp.factor(r[k - 1])
            }
            None => 1.0,
        })
        .collect()
}

fn all_finite(v: &[&DVector<f64>]) -> bool {
    v.iter().all(|x| x.iter().all(|e| e.is_finite()))
}

impl<'a> Controller<'a> {
    /// A controller of `model`.
    pub fn new(model: &'a Model, common: Common, law: Arc<dyn Law>) -> Self {
        Controller { model, common, law }
    }

    /// The initial state.
    pub fn init(&self) -> State {
        let n = self.model.dof();
        State {
            z: DVector::zeros(n),
            d_hat: DVector::zeros(n),
            u_prev: DVector::zeros(n),
            q_hold: None,
            ramp: vec![1.0; self.law.ramps().len()],
            saturated: vec![false; n],
            step: 0,
            primed: false,
            status: Status::OK,
        }
    }

    fn clip(&self, v: &DVector<f64>) -> (DVector<f64>, Vec<bool>) {
        let lim = &self.common.limits;
        let out = DVector::from_fn(v.len(), |i, _| v[i].max(-lim[i]).min(lim[i]));
        let sat = (0..v.len()).map(|i| out[i] != v[i]).collect();
        (out, sat)
    }

    fn b_inv(&self, tau: &DVector<f64>) -> DVector<f64> {
        self.common.input_matrix.clone().lu().solve(tau).unwrap_or_else(|| DVector::from_element(tau.len(), f64::NAN))
    }

    /// The clipped command B⁻¹ τ of a desired joint torque τ.
    pub fn command(&self, tau: &DVector<f64>) -> DVector<f64> {
        self.clip(&self.b_inv(tau)).0
    }

    /// The desired joint torque of the law (before B⁻¹ and clipping) and, for HOFA, the updated
    /// observer state z and estimate d̂. Pure: `state` is read only.
    #[allow(clippy::too_many_arguments)]
    pub fn law_torque(
        &self,
        state: &State,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        q_ref: &DVector<f64>,
        qd_ref: &DVector<f64>,
        qdd_ref: &DVector<f64>,
    ) -> (DVector<f64>, Option<ObserverUpdate>) {
        let m = self.model;
        let n = m.dof();
        let e = q - q_ref;
        let ed = qd - qd_ref;
        let x = DVector::from_iterator(2 * n, e.iter().chain(ed.iter()).copied());
        let g = m.gravity_torque(q);
        let g_f = &g + m.friction_torque(qd);
        let inputs = LawInputs {
            model: m,
            dt: self.common.dt,
            state,
            q,
            qd,
            q_ref,
            qd_ref,
            qdd_ref,
            e,
            ed,
            x,
            mass: m.mass_matrix(q),
            cor: m.coriolis_matrix(q, qd),
            g,
            g_f,
        };
        self.law.torque(&inputs)
    }

    /// One step, updating `state` exactly like the generated `<name>_<law>_step`.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &self,
        state: &mut State,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        q_ref: &DVector<f64>,
        qd_ref: &DVector<f64>,
        qdd_ref: &DVector<f64>,
    ) -> Output {
        let n = self.model.dof();
        let b = &self.common.input_matrix;
        let mut status = Status::OK;
        if all_finite(&[q]) {
            state.q_hold = Some(q.clone());
        }
        let mut out = None;
        if all_finite(&[q, qd, q_ref, qd_ref, qdd_ref]) {
            let (tau_des, obs) = self.law_torque(state, q, qd, q_ref, qd_ref, qdd_ref);
            let raw = self.b_inv(&tau_des);
            let (tau, sat) = self.clip(&raw);
            let finite = all_finite(&[&tau, &raw]) && obs.as_ref().is_none_or(|(z, d)| all_finite(&[z, d]));
            if finite {
                if sat.iter().any(|&s| s) {
                    status |= Status::SATURATED;
                }
                state.saturated = sat;
                state.u_prev = b * &tau;
                if let Some((z, d)) = obs {
                    state.z = z;
                    state.d_hat = d;
                    state.primed = true;
                }
                out = Some(tau);
            } else {
                status |= Status::NONFINITE_RESULT;
            }
        } else {
            status |= Status::NONFINITE_INPUT;
        }
        let tau = match out {
            Some(t) => t,
            None => {
                let raw = match (self.common.safe, &state.q_hold) {
                    (SafeTorque::Gravity, Some(qh)) => self.b_inv(&self.model.gravity_torque(qh)),
                    _ => DVector::zeros(n),
                };
                let (tau, sat) = self.clip(&raw);
                if sat.iter().any(|&s| s) {
                    status |= Status::SATURATED;
                }
                state.saturated = sat;
                state.u_prev = b * &tau;
                state.primed = false;
                tau
            }
        };
        for (r, ramp) in state.ramp.iter_mut().zip(self.law.ramps()) {
            *r *= ramp.rate;
        }
        state.step += 1;
        state.status = status;
        let d_hat = if self.law.observer_gain().is_some() { state.d_hat.clone() } else { DVector::zeros(n) };
        Output { tau, d_hat, status }
    }
}
