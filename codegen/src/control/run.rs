//! Running a generated controller without compiling it: [`Stepper`] executes one law's
//! [`StepPlan`](super::plan::StepPlan) exactly as the back ends print it (module docs of [`super::plan`], steps 1–5),
//! with the traced kernel and safe-torque kernel interpreted as scheduled
//! ([`Function::run`](crate::ir::schedule::Function::run)). `armgen simulate` uses it to close
//! the loop around the controllers of *any* robot and spec, generated at run time; a test checks
//! it against the committed generated Rust of the bundled arm.
//!
//! Cost: the interpreter evaluates every scheduled operation once per step through a `match`
//! (no compilation, no allocation beyond the kernel's temporaries), so a step costs a small
//! multiple of the compiled step; `armgen simulate` prints the time it took.

use super::plan::{FieldType, Sink, Source};
use super::{ControlUnit, Law};
use armgen_runtime::control::Status;

/// One controller's state and step, interpreted from its plan.
#[derive(Clone, Debug)]
pub struct Stepper<'u> {
    unit: &'u ControlUnit,
    law: &'u Law,
    /// Law-specific fields in plan order (a flag is one entry, 1.0 or 0.0).
    fields: Vec<Vec<f64>>,
    ramp: Vec<f64>,
    /// The base parameters θ (run-time parameters; empty otherwise).
    theta: Vec<f64>,
    q_hold: Vec<f64>,
    has_q_hold: bool,
    /// Joints clipped by the last step.
    pub saturated: Vec<bool>,
    /// Steps taken since init.
    pub step: u64,
    /// Status of the last step.
    pub status: Status,
}

fn finite(x: &[f64]) -> bool {
    x.iter().all(|v| v.is_finite())
}

impl<'u> Stepper<'u> {
    /// The initial state of `law` (one of `unit.laws`), as the generated `init`.
    pub fn new(unit: &'u ControlUnit, law: &'u Law) -> Stepper<'u> {
        let n = unit.joints.len();
        let fields = law
            .step
            .fields
            .iter()
            .map(|f| match f.ty {
                FieldType::Joints => vec![0.0; n],
                FieldType::Flag => vec![0.0],
            })
            .collect();
        Stepper {
            unit,
            law,
            fields,
            ramp: vec![1.0; law.step.ramps.len()],
            theta: unit.theta.clone().unwrap_or_default(),
            q_hold: vec![0.0; n],
            has_q_hold: false,
            saturated: vec![false; n],
            step: 0,
            status: Status::OK,
        }
    }

    /// As the generated `set_params`: the base parameters θ of the next steps (a unit generated
    /// with run-time parameters; false, and nothing changes, for another length or a non-finite
    /// entry).
    pub fn set_params(&mut self, theta: &[f64]) -> bool {
        if self.unit.theta.is_none() || theta.len() != self.theta.len() || !finite(theta) {
            return false;
        }
        self.theta = theta.to_vec();
        true
    }

    /// The law.
    pub fn law(&self) -> &'u Law {
        self.law
    }

    /// The exposed disturbance estimate (`None` for laws without an observer).
    pub fn estimate(&self) -> Option<&[f64]> {
        self.law.step.estimate.map(|f| self.fields[f.0].as_slice())
    }

    /// One sample, as the generated `step`: returns the command (held until the next call) and
    /// the status.
    pub fn step(
        &mut self,
        q: &[f64],
        qd: &[f64],
        q_ref: &[f64],
        qd_ref: &[f64],
        qdd_ref: &[f64],
    ) -> (Vec<f64>, Status) {
        let n = self.unit.joints.len();
        let plan = &self.law.step;
        let mut status = Status::OK;
        if finite(q) {
            self.q_hold = q.to_vec();
            self.has_q_hold = true;
        }
        let mut tau = vec![0.0; n];
        let ok = if [q, qd, q_ref, qd_ref, qdd_ref].iter().all(|x| finite(x)) {
            let signals = |s: super::plan::Signal| -> &[f64] {
                match s {
                    super::plan::Signal::Q => q,
                    super::plan::Signal::Qd => qd,
                    super::plan::Signal::QRef => q_ref,
                    super::plan::Signal::QdRef => qd_ref,
                    super::plan::Signal::QddRef => qdd_ref,
                }
            };
            let inputs: Vec<&[f64]> = plan
                .inputs
                .iter()
                .map(|src| match *src {
                    Source::Signal(s) => signals(s),
                    Source::Ramps => self.ramp.as_slice(),
                    Source::Params => self.theta.as_slice(),
                    Source::Field(f) => self.fields[f.0].as_slice(),
                })
                .collect();
            let out = self.law.kernel.run(&inputs);
            if out.iter().all(|o| finite(o)) {
                let cmd = plan.output(Sink::Command).map(|i| out[i].clone()).unwrap_or_else(|| vec![0.0; n]);
                let raw = plan.output(Sink::Raw).map(|i| out[i].clone()).unwrap_or_else(|| cmd.clone());
                for (sink, value) in plan.outputs.iter().zip(&out) {
                    if let Sink::Commit { field, .. } = *sink {
                        self.fields[field.0] = value.clone();
                    }
                }
                for &(f, v) in &plan.on_commit {
                    self.fields[f.0] = vec![if v { 1.0 } else { 0.0 }];
                }
                for i in 0..n {
                    self.saturated[i] = cmd[i] != raw[i];
                }
                if self.saturated.iter().any(|&s| s) {
                    status |= Status::SATURATED;
                }
                tau = cmd;
                true
            } else {
                status |= Status::NONFINITE_RESULT;
                false
            }
        } else {
            status |= Status::NONFINITE_INPUT;
            false
        };
        if !ok {
            let (cmd, raw, applied) = match (&self.unit.safe, self.has_q_hold) {
                (Some(safe), true) => {
                    let mut o = if self.unit.theta.is_some() {
                        safe.run(&[&self.q_hold, &self.theta])
                    } else {
                        safe.run(&[&self.q_hold])
                    };
                    let applied = o.pop().unwrap_or_default();
                    let raw = o.pop().unwrap_or_default();
                    let cmd = o.pop().unwrap_or_default();
                    (cmd, raw, applied)
                }
                _ => (vec![0.0; n], vec![0.0; n], vec![0.0; n]),
            };
            for i in 0..n {
                self.saturated[i] = cmd[i] != raw[i];
            }
            if self.saturated.iter().any(|&s| s) {
                status |= Status::SATURATED;
            }
            if let Some(f) = plan.safe_applied {
                self.fields[f.0] = applied;
            }
            for &(f, v) in &plan.on_reject {
                self.fields[f.0] = vec![if v { 1.0 } else { 0.0 }];
            }
            tau = cmd;
        }
        for (r, slot) in self.ramp.iter_mut().zip(&plan.ramps) {
            *r *= slot.rate;
        }
        self.step = self.step.wrapping_add(1);
        self.status = status;
        (tau, status)
    }

    /// The HOFA split (u_c, u_f) at these signals and estimate, if the law has one.
    pub fn split(&self, signals: [&[f64]; 5], d_hat: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        let f = self.law.split.as_ref()?;
        let [a, b, c, d, e] = signals;
        let mut out = if self.unit.theta.is_some() {
            f.run(&[a, b, c, d, e, d_hat, &self.theta])
        } else {
            f.run(&[a, b, c, d, e, d_hat])
        };
        let u_f = out.pop()?;
        let u_c = out.pop()?;
        Some((u_c, u_f))
    }
}
