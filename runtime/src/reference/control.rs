//! Reference implementations of the control laws `armgen` generates, on the numeric reference
//! dynamics — written from the textbook formulas, independently of the generated code:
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

/// A control law and its gains (all in joint order; e = q − q_ref, ė = q̇ − q̇_ref).
#[derive(Clone, Debug)]
pub enum Law {
    /// Fully-actuated (HOFA) feedback with the nonlinear disturbance observer:
    /// u = M(q) (q̈_ref + Ā [e; ė]) + C(q, q̇) q̇ + G(q) − d̂.
    Hofa {
        /// Ā = Z F² V⁻¹ (n × 2n).
        abar: DMatrix<f64>,
        /// Observer gain Y = c m_p (n × n, symmetric positive definite).
        y: DMatrix<f64>,
    },
    /// Computed torque without observer: u = M(q) (q̈_ref + Ā [e; ė]) + C(q, q̇) q̇ + G(q).
    ComputedTorque {
        /// Ā = −[Kp Kd] (n × 2n).
        abar: DMatrix<f64>,
        /// Ramp of the Kp block (columns 0..n of Ā).
        kp_ramp: Option<Ramp>,
        /// Ramp of the Kd block (columns n..2n of Ā).
        kd_ramp: Option<Ramp>,
    },
    /// u = −Kp(t) e − Kd(t) ė (+ G(q)).
    Pd {
        /// Position gains (diagonal).
        kp: DVector<f64>,
        /// Velocity gains (diagonal).
        kd: DVector<f64>,
        /// Ramp of Kp.
        kp_ramp: Option<Ramp>,
        /// Ramp of Kd.
        kd_ramp: Option<Ramp>,
        /// Add G(q).
        gravity_compensation: bool,
    },
    /// The seed's backstepping law: z1 = e, α = −c1 z1, z2 = ė − α, α̇ = −c1 (z2 − c1 z1),
    /// u = −c2 z2 − c0 z1 + M (q̈_ref + α̇) + C(q, q̇) (q̇_ref + α) + G.
    Backstepping {
        /// c0 (diagonal).
        c0: DVector<f64>,
        /// c1 (diagonal).
        c1: DVector<f64>,
        /// c2 (diagonal).
        c2: DVector<f64>,
        /// Ramp of c0.
        c0_ramp: Option<Ramp>,
        /// Ramp of c1.
        c1_ramp: Option<Ramp>,
        /// Ramp of c2.
        c2_ramp: Option<Ramp>,
    },
}

impl Law {
    /// The ramps that exist, in state order (Kp, Kd for PD and computed torque; c0, c1, c2 for
    /// backstepping).
    pub fn ramps(&self) -> Vec<Ramp> {
        match self {
            Law::Pd { kp_ramp, kd_ramp, .. } | Law::ComputedTorque { kp_ramp, kd_ramp, .. } => {
                [kp_ramp, kd_ramp].into_iter().flatten().copied().collect()
            }
            Law::Backstepping { c0_ramp, c1_ramp, c2_ramp, .. } => {
                [c0_ramp, c1_ramp, c2_ramp].into_iter().flatten().copied().collect()
            }
            _ => Vec::new(),
        }
    }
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
    pub law: Law,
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
    pub fn new(model: &'a Model, common: Common, law: Law) -> Self {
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
        let mass = m.mass_matrix(q);
        let cor = m.coriolis_matrix(q, qd);
        let g = m.gravity_torque(q);
        // The model-based laws compensate the drive train's friction with gravity (PD: gravity only).
        let g_f = &g + m.friction_torque(qd);
        match &self.law {
            Law::Hofa { abar, y } => {
                let p = y * qd;
                let nle = &cor * qd + &g_f;
                let dt = self.common.dt;
                let z = if state.primed {
                    let z0 = &state.z;
                    let rhs = &nle - &state.u_prev - &p - z0;
                    let a = &mass + y * dt;
                    let w = a.lu().solve(&rhs).unwrap_or_else(|| DVector::from_element(n, f64::NAN));
                    z0 + y * w * dt
                } else {
                    &state.d_hat - &p
                };
                let d_hat = &z + &p;
                let acc = qdd_ref + abar * &x;
                let tau = &mass * acc + &cor * qd + &g_f - &d_hat;
                (tau, Some((z, d_hat)))
            }
            Law::ComputedTorque { abar, kp_ramp, kd_ramp } => {
                let f = factors(&[*kp_ramp, *kd_ramp], &state.ramp);
                let fb = abar.columns(0, n) * &e * f[0] + abar.columns(n, n) * &ed * f[1];
                let acc = qdd_ref + fb;
                (&mass * acc + &cor * qd + &g_f, None)
            }
            Law::Pd { kp, kd, kp_ramp, kd_ramp, gravity_compensation } => {
                let f = factors(&[*kp_ramp, *kd_ramp], &state.ramp);
                let mut tau = -(kp.component_mul(&e) * f[0]) - kd.component_mul(&ed) * f[1];
                if *gravity_compensation {
                    tau += &g;
                }
                (tau, None)
            }
            Law::Backstepping { c0, c1, c2, c0_ramp, c1_ramp, c2_ramp } => {
                let f = factors(&[*c0_ramp, *c1_ramp, *c2_ramp], &state.ramp);
                let (c0, c1, c2) = (c0 * f[0], c1 * f[1], c2 * f[2]);
                let z1 = e.clone();
                let alpha = -c1.component_mul(&z1);
                let z2 = &ed - &alpha;
                let alpha_d = -c1.component_mul(&(&z2 - c1.component_mul(&z1)));
                let tau = -c2.component_mul(&z2) - c0.component_mul(&z1)
                    + &mass * (qdd_ref + alpha_d)
                    + &cor * (qd_ref + alpha)
                    + &g_f;
                (tau, None)
            }
        }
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
        let d_hat = match self.law {
            Law::Hofa { .. } => state.d_hat.clone(),
            _ => DVector::zeros(n),
        };
        Output { tau, d_hat, status }
    }

    /// The paper's split u = u_c + u_f of the HOFA law (joint torques, before B⁻¹ and clipping):
    /// u_f = M Ā [e; ė] + C(q, q̇) ė (feedback, the paper's [K0 K1] x) and
    /// u_c = M q̈_ref + C(q, q̇) q̇_ref + G − d̂ (feed-forward and compensation).
    #[allow(clippy::too_many_arguments)]
    pub fn hofa_split(
        &self,
        abar: &DMatrix<f64>,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        q_ref: &DVector<f64>,
        qd_ref: &DVector<f64>,
        qdd_ref: &DVector<f64>,
        d_hat: &DVector<f64>,
    ) -> (DVector<f64>, DVector<f64>) {
        let m = self.model;
        let e = q - q_ref;
        let ed = qd - qd_ref;
        let x = DVector::from_iterator(2 * m.dof(), e.iter().chain(ed.iter()).copied());
        let mass = m.mass_matrix(q);
        let cor = m.coriolis_matrix(q, qd);
        let u_f = &mass * (abar * x) + &cor * &ed;
        let u_c = &mass * qdd_ref + &cor * qd_ref + m.gravity_torque(q) + m.friction_torque(qd) - d_hat;
        (u_c, u_f)
    }
}
