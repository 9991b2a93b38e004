//! The step plan: what a controller's `step` does around its straight-line kernel, as data.
//!
//! A generated controller is a traced kernel (a pure [`Function`](crate::ir::schedule::Function) of the measurements, the
//! reference and the controller state) plus this plan. The back ends print the plan the way they
//! print functions — they decide nothing about a law:
//!
//! 1. hold the last finite q (`q_hold`, for the safe torque);
//! 2. if every measured signal is finite, call the kernel with each input taken from its
//!    [`Source`] and each output sent to its [`Sink`];
//! 3. if every kernel output is finite: the command is the output, saturation is where
//!    [`Sink::Command`] and [`Sink::Raw`] differ, every [`Sink::Commit`] is copied into its state
//!    field and the [`StepPlan::on_commit`] flags are set; otherwise the status gets
//!    `NONFINITE_RESULT` (`NONFINITE_INPUT` if step 2 failed);
//! 4. on failure, the safe torque (the unit's safe kernel at `q_hold`, or zero) is the command,
//!    its applied joint torque goes to [`StepPlan::safe_applied`] and the
//!    [`StepPlan::on_reject`] flags are set;
//! 5. expose [`StepPlan::estimate`], advance every gain ramp by its rate, count the step.
//!
//! Every kernel parameter is bound here by its position in the kernel's own parameter list, which
//! the kernel builder ([`super::law::KernelCx`]) produced together with the binding: there is no
//! second, hand-written parameter order to keep in step.
//!
//! # Observers
//! An observer (the generalized-momentum observer, [`super::momentum`]) has a plan too, an
//! [`ObserverPlan`]: the same fields, bindings, commits and flags, with its kernel inputs taken
//! from [`ObserverSource`]s (its `step` takes the [`Measured`] signals, no reference, and
//! commands nothing). Its `step`:
//!
//! 1. writes the exposed [`StepPlan::estimate`] field to the `step`'s output of that name (so a
//!    rejected sample returns the last estimate);
//! 2. if every measured signal is finite, calls the kernel (inputs from their sources, outputs to
//!    their [`Sink::Commit`] locals), else rejects the sample;
//! 3. if every kernel output is finite, copies each commit into its field, sets the
//!    [`StepPlan::on_commit`] flags, writes the estimate's new value to the output and accepts the
//!    sample (returns true / 1); otherwise rejects it.
//!
//! A rejected sample holds the state: only the [`StepPlan::on_reject`] flags are set. An
//! observer's plan has no ramps and no safe torque, and every output is a [`Sink::Commit`].

use crate::ir::schedule::{Dim, Param, Shape};

/// A measured or reference signal (length DOF), an argument of every controller's `step`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    /// Measured joint positions q.
    Q,
    /// Measured joint velocities q̇.
    Qd,
    /// Reference positions.
    QRef,
    /// Reference velocities.
    QdRef,
    /// Reference accelerations.
    QddRef,
}

impl Signal {
    /// Every signal, in `step`'s argument order.
    pub const ALL: [Signal; 5] = [Signal::Q, Signal::Qd, Signal::QRef, Signal::QdRef, Signal::QddRef];

    /// Parameter name (the same in the kernel and in `step`).
    pub fn name(self) -> &'static str {
        match self {
            Signal::Q => "q",
            Signal::Qd => "qd",
            Signal::QRef => "q_ref",
            Signal::QdRef => "qd_ref",
            Signal::QddRef => "qdd_ref",
        }
    }

    /// Parameter documentation.
    pub fn doc(self) -> &'static str {
        match self {
            Signal::Q => "measured joint positions (rad or m)",
            Signal::Qd => "measured joint velocities (rad/s or m/s)",
            Signal::QRef => "reference joint positions",
            Signal::QdRef => "reference joint velocities",
            Signal::QddRef => "reference joint accelerations (rad/s² or m/s²)",
        }
    }

    /// The kernel parameter of this signal for `n` joints.
    pub fn param(self, n: usize) -> Param {
        Param { name: self.name().into(), shape: Shape::Vector(n), dims: vec![Dim::Dof], doc: self.doc().into() }
    }
}

/// What a state field holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldType {
    /// DOF reals, initialised to 0.
    Joints,
    /// A flag, initialised to false; passed to a kernel as one real, 1.0 or 0.0.
    Flag,
}

/// A law-specific field of the controller state (the fields every controller has — `q_hold`,
/// `has_q_hold`, `saturated`, the gain ramps, `step`, `status` — are not listed).
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// Field name (C and Rust).
    pub name: &'static str,
    /// Its type.
    pub ty: FieldType,
    /// Documentation, for every back end (Unicode; lines separated by `\n`, which the Rust
    /// output keeps and a C comment joins into one line).
    pub doc: &'static str,
}

/// A measured signal (length DOF), an argument of an observer's `step` ([`ObserverPlan`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measured {
    /// Measured joint positions q.
    Q,
    /// Measured joint velocities q̇.
    Qd,
    /// The joint torque applied over the last sample.
    Tau,
}

impl Measured {
    /// Parameter name (the same in the kernel and in `step`).
    pub fn name(self) -> &'static str {
        match self {
            Measured::Q => "q",
            Measured::Qd => "qd",
            Measured::Tau => "tau",
        }
    }

    /// Parameter documentation.
    pub fn doc(self) -> &'static str {
        match self {
            Measured::Q => "measured joint positions",
            Measured::Qd => "measured joint velocities",
            Measured::Tau => "joint torque applied over the last sample (N m)",
        }
    }

    /// The kernel parameter of this signal for `n` joints.
    pub fn param(self, n: usize) -> Param {
        Param { name: self.name().into(), shape: Shape::Vector(n), dims: vec![Dim::Dof], doc: self.doc().into() }
    }
}

/// Handle of a [`Field`] in [`StepPlan::fields`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FieldId(pub usize);

/// Where a kernel input comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// A `step` argument.
    Signal(Signal),
    /// The gain ramps' ρ^t (the state's `ramp` array).
    Ramps,
    /// The base parameters θ (the state's `theta` array, run-time parameters only).
    Params,
    /// A state field (a flag as 1.0 / 0.0).
    Field(FieldId),
}

/// Where an observer kernel's input comes from ([`ObserverPlan`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObserverSource {
    /// A `step` argument.
    Measured(Measured),
    /// The base parameters θ (the state's `theta` array, run-time parameters only).
    Params,
    /// A state field (a flag as 1.0 / 0.0).
    Field(FieldId),
}

/// Where a kernel output goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sink {
    /// The command `tau` (clipped).
    Command,
    /// The command before clipping (saturation is where it differs from [`Sink::Command`]).
    Raw,
    /// Copied into a state field when the step is accepted; held in the local `local` until then.
    Commit {
        /// The field.
        field: FieldId,
        /// Name of the step's local that holds the value.
        local: &'static str,
    },
}

/// A gain ramp of the state: its name and ρ^dt.
#[derive(Clone, Debug, PartialEq)]
pub struct RampSlot {
    /// Name of the ramped gain.
    pub name: String,
    /// ρ^dt: the state's ρ^t is multiplied by it after every step.
    pub rate: f64,
}

/// Everything `step` does besides calling the kernel (see the module documentation). `S` is
/// where a kernel input comes from: [`Source`] for a controller, [`ObserverSource`] for an
/// observer ([`ObserverPlan`]).
#[derive(Clone, Debug, PartialEq)]
pub struct StepPlan<S = Source> {
    /// Law-specific state fields, in declaration order.
    pub fields: Vec<Field>,
    /// Gain ramps, in state order (the state's `ramp` array).
    pub ramps: Vec<RampSlot>,
    /// `inputs[i]` feeds the kernel's input parameter i.
    pub inputs: Vec<S>,
    /// `outputs[i]` receives the kernel's output parameter i.
    pub outputs: Vec<Sink>,
    /// Flags set after an accepted step.
    pub on_commit: Vec<(FieldId, bool)>,
    /// Flags set after a rejected step.
    pub on_reject: Vec<(FieldId, bool)>,
    /// The field that receives the safe torque's applied joint torque on a rejected step
    /// (`None`: discarded).
    pub safe_applied: Option<FieldId>,
    /// A field exposed as the disturbance estimate (a controller `step`'s `d_hat` output, an
    /// observer `step`'s output named as the field).
    pub estimate: Option<FieldId>,
}

/// An observer's step plan (module documentation, "Observers").
pub type ObserverPlan = StepPlan<ObserverSource>;

impl<S> StepPlan<S> {
    /// The field behind `id`.
    pub fn field(&self, id: FieldId) -> &Field {
        &self.fields[id.0]
    }

    /// The fields of type [`FieldType::Joints`], in declaration order.
    pub fn joint_fields(&self) -> impl Iterator<Item = (FieldId, &Field)> {
        self.fields.iter().enumerate().filter(|(_, f)| f.ty == FieldType::Joints).map(|(i, f)| (FieldId(i), f))
    }

    /// The flags, in declaration order.
    pub fn flags(&self) -> impl Iterator<Item = (FieldId, &Field)> {
        self.fields.iter().enumerate().filter(|(_, f)| f.ty == FieldType::Flag).map(|(i, f)| (FieldId(i), f))
    }

    /// The output committed to `field`, with the local that holds it.
    pub fn commit_of(&self, field: FieldId) -> Option<(usize, &'static str)> {
        self.outputs.iter().enumerate().find_map(|(i, s)| match *s {
            Sink::Commit { field: f, local } if f == field => Some((i, local)),
            _ => None,
        })
    }

    /// Index of the kernel output bound to `sink`.
    pub fn output(&self, sink: Sink) -> Option<usize> {
        self.outputs.iter().position(|s| *s == sink)
    }
}
