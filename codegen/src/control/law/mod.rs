//! The control laws, one module each, behind three traits:
//!
//! * [`ControlLaw`], the law itself (a unit struct in the registry, [`super::registry`]): its
//!   names, the spec tables it owns, and how it reads them;
//! * [`LawSpec`], its parsed and shape-checked spec tables: designing it, and scaling its gains
//!   (`armgen simulate`'s comparison at equal peak torque);
//! * [`LawDesign`], its design (every constant computed and checked at generation time): its
//!   documentation, gain ramps, the traced torque, the extra functions printed next to the step,
//!   and its reference implementation (`armgen_runtime::reference::control::Law`, written from
//!   the formula on the reference dynamics, independently of the traced code).
//!
//! The kernel builder [`KernelCx`] turns a design into a kernel [`Function`] and its
//! [`StepPlan`] in one go, so the kernel's parameter list and the plan's bindings cannot
//! disagree.
//!
//! Adding a law: a module here implementing the three traits, and its line in
//! [`super::registry::LAWS`]. Nothing else names it.

pub mod backstepping;
pub mod ct;
pub mod hofa;
pub mod pd;
pub mod pd_feedforward;

use super::common::{Base, Ctx, RampDesign, SpecText};
use super::plan::{Field, FieldId, FieldType, RampSlot, Signal, Sink, Source, StepPlan};
use super::trace::Tracer;
use crate::derive::{joint_trig, JointTrig};
use crate::error::Result;
use crate::ir::schedule::{Dim, Function, Param, Shape};
use crate::ir::{Graph, Id, Sym};
use crate::model::Model;
use armgen_runtime::reference::control as rc;
use armgen_runtime::reference::Model as Reference;
use nalgebra::DMatrix;
use std::any::Any;
use std::borrow::Cow;
use std::path::Path;
use std::sync::Arc;

/// One control law: a unit struct listed in [`super::registry::LAWS`].
pub trait ControlLaw: Sync {
    /// Identifier used in generated names (`<name>_<id>_step`, module `<id>`) and on the command
    /// line (`simulate --laws`).
    fn id(&self) -> &'static str;
    /// Rust type name of the generated controller.
    fn type_name(&self) -> &'static str;
    /// A label for tables and plot legends.
    fn label(&self) -> &'static str;
    /// Other spellings accepted on the command line (lower case).
    fn aliases(&self) -> &'static [&'static str] {
        &[]
    }
    /// The spec tables the law owns; the first is its own (named in error messages).
    fn sections(&self) -> &'static [&'static str];
    /// True when the law is designed from defaults without any of its tables (HOFA and
    /// computed torque); otherwise only a spec with its table (or listing it in `laws`) gets it.
    fn by_default(&self) -> bool {
        false
    }
    /// Reads and checks the law's tables of `spec` for `n` joints.
    fn parse(&self, spec: &SpecText<'_>, n: usize) -> Result<Arc<dyn LawSpec>>;
}

/// What a law's design may read: the robot, its reference dynamics, the law-independent part of
/// the design, and the other laws' specs.
pub struct DesignCx<'a> {
    /// Spec errors.
    pub cx: &'a Ctx<'a>,
    /// The robot.
    pub model: &'a Model,
    /// Its numeric reference.
    pub reference: &'a Reference,
    /// The robot file (for messages about the robot itself).
    pub robot: &'a Path,
    /// dt, B, limits, safe torque.
    pub base: &'a Base,
    /// Every law's spec, in registry order.
    pub specs: &'a [Arc<dyn LawSpec>],
    /// True for the built-in default spec (no file).
    pub default_spec: bool,
    /// What was checked and chosen, one line each (the generated file's header).
    pub notes: &'a mut Vec<String>,
}

impl DesignCx<'_> {
    /// The spec of law type `T` among [`DesignCx::specs`].
    pub fn spec<T: 'static>(&self) -> Option<&T> {
        self.specs.iter().find_map(|s| s.as_any().downcast_ref::<T>())
    }
}

/// A law's parsed spec tables.
pub trait LawSpec: std::fmt::Debug + Send + Sync {
    /// The law.
    fn law(&self) -> &'static dyn ControlLaw;
    /// Designs the law (every generation-time check; errors name the spec key).
    fn design(&self, d: &mut DesignCx<'_>) -> Result<Arc<dyn LawDesign>>;
    /// The spec with the gains scaled by the bandwidth factor α, so that every closed-loop rate
    /// is multiplied by α with the damping kept, and how (e.g. "Kp × α², Kd × α"); `None` for a
    /// law whose gains are not scaled that way.
    fn scaled(&self, _alpha: f64) -> Option<(Arc<dyn LawSpec>, &'static str)> {
        None
    }
    /// For downcasting to the law's own type.
    fn as_any(&self) -> &dyn Any;
}

/// A law's design: everything constant about it, computed and checked.
pub trait LawDesign: std::fmt::Debug + Send + Sync {
    /// The law.
    fn law(&self) -> &'static dyn ControlLaw;
    /// One-paragraph description of the law with its constants (generated documentation).
    fn doc(&self) -> String;
    /// The law's gain-ramp slots in state order (`None`: that gain has no ramp). The kernel gets
    /// one factor per slot, [`KernelCx::gain_factors`].
    fn ramp_slots(&self) -> Vec<(&'static str, Option<RampDesign>)> {
        Vec::new()
    }
    /// Numbers the law derives from its gains at run time, at their largest (e.g. a gain times
    /// its ramp's largest factor), as (spec key, what, value): the design refuses non-finite ones.
    fn derived_numbers(&self) -> Vec<(String, String, f64)> {
        Vec::new()
    }
    /// Constant matrices the law embeds, as (spec key, what, matrix): the design refuses
    /// non-finite entries.
    fn constants(&self, _dt: f64) -> Vec<(&'static str, &'static str, Cow<'_, DMatrix<f64>>)> {
        Vec::new()
    }
    /// Traces the law's joint torque (before B⁻¹ and clipping) into `k`, declaring the state it
    /// reads and commits.
    fn torque<'g>(&self, k: &mut KernelCx<'_, 'g>) -> Vec<Sym<'g>>;
    /// Extra functions printed next to the step (e.g. the HOFA split), not used by it.
    /// With `runtime` (the base parameter columns) they take θ as their last input.
    fn extras(&self, _model: &Model, _base: &Base, _runtime: Option<&[usize]>) -> Vec<Function> {
        Vec::new()
    }
    /// The reference implementation of the designed law.
    fn reference(&self) -> Arc<dyn rc::Law>;
    /// Lines for the generated file's design summary.
    fn summary(&self) -> Vec<String> {
        Vec::new()
    }
    /// The joint-speed bound the design assumed (the observer's), used for the margins'
    /// operating points.
    fn velocity_bound(&self) -> Option<&[f64]> {
        None
    }
    /// For downcasting to the law's own type.
    fn as_any(&self) -> &dyn Any;
}

/// The ramps that exist, with their names, in state order.
pub fn ramps(law: &dyn LawDesign) -> Vec<(&'static str, RampDesign)> {
    law.ramp_slots().into_iter().filter_map(|(n, r)| r.map(|r| (n, r))).collect()
}

/// The largest factor a + b (1 − ρ^t) of a ramp over t ≥ 0 (1 without a ramp).
pub fn max_factor(r: &Option<RampDesign>) -> f64 {
    r.map_or(1.0, |r| r.ramp.a.max(r.ramp.a + r.ramp.b))
}

/// `gains[i] · max_factor(ramp)` for every joint, as [`LawDesign::derived_numbers`] entries.
pub fn ramped(key: &str, gains: &[f64], ramp: &Option<RampDesign>, power: i32) -> Vec<(String, String, f64)> {
    let f = max_factor(ramp);
    gains
        .iter()
        .enumerate()
        .map(|(i, &g)| {
            let what = if power == 1 {
                format!("entry {i} times its largest ramp factor")
            } else {
                format!("entry {i} times its largest ramp factor, to the power {power}")
            };
            (key.to_string(), what, (g * f).powi(power))
        })
        .collect()
}

/// "; ramps K(t) = K (a + b (1 − ρ^t)), …" for the ramps that exist (empty without any).
pub fn ramp_doc(r: &[(&str, Option<RampDesign>)]) -> String {
    let parts: Vec<String> = r
        .iter()
        .filter_map(|(n, r)| r.map(|r| format!("{n}(t) = {n} ({} + {} (1 − {}^t))", r.ramp.a, r.ramp.b, r.ramp.rho)))
        .collect();
    if parts.is_empty() {
        String::new()
    } else {
        format!("; ramps {}", parts.join(", "))
    }
}

/// The reference implementation's form of a ramp.
pub fn reference_ramp(r: &Option<RampDesign>) -> Option<rc::Ramp> {
    r.map(|r| rc::Ramp { a: r.ramp.a, b: r.ramp.b, rate: r.rate })
}

/// Builds one law's kernel and step plan: the measured signals, q's trigonometry, the error
/// state x = [e; ė] and the ramp inputs are ready before the law traces; state the law reads or
/// commits is declared through [`KernelCx::field`], [`KernelCx::read`] and [`KernelCx::commit`].
pub struct KernelCx<'a, 'g> {
    /// Tracing helpers (graph, model, the law-independent design).
    pub t: Tracer<'a, 'g>,
    /// Measured q.
    pub q: Vec<Sym<'g>>,
    /// Measured q̇.
    pub qd: Vec<Sym<'g>>,
    /// Reference q.
    pub q_ref: Vec<Sym<'g>>,
    /// Reference q̇.
    pub qd_ref: Vec<Sym<'g>>,
    /// Reference q̈.
    pub qdd_ref: Vec<Sym<'g>>,
    /// sin/cos of q.
    pub jt: Vec<JointTrig<Sym<'g>>>,
    /// x = [e; ė], e = q − q_ref.
    pub x: Vec<Sym<'g>>,
    slots: Vec<Option<RampDesign>>,
    ramp: Vec<Sym<'g>>,
    next_arg: u16,
    inputs: Vec<(u16, Param, Source)>,
    outputs: Vec<(Param, Vec<Id>, Sink)>,
    fields: Vec<Field>,
    applied: Option<(FieldId, &'static str)>,
    on_commit: Vec<(FieldId, bool)>,
    on_reject: Vec<(FieldId, bool)>,
    estimate: Option<FieldId>,
}

impl<'a, 'g> KernelCx<'a, 'g> {
    fn new(t: Tracer<'a, 'g>, slots: Vec<Option<RampDesign>>, runtime: Option<&[usize]>) -> KernelCx<'a, 'g> {
        let n = t.n;
        let mut k = KernelCx {
            t,
            q: Vec::new(),
            qd: Vec::new(),
            q_ref: Vec::new(),
            qd_ref: Vec::new(),
            qdd_ref: Vec::new(),
            jt: Vec::new(),
            x: Vec::new(),
            slots,
            ramp: Vec::new(),
            next_arg: 0,
            inputs: Vec::new(),
            outputs: Vec::new(),
            fields: Vec::new(),
            applied: None,
            on_commit: Vec::new(),
            on_reject: Vec::new(),
            estimate: None,
        };
        let mut signals: Vec<Vec<Sym<'g>>> =
            Signal::ALL.iter().map(|&s| k.input(s.param(n), Source::Signal(s))).collect();
        k.qdd_ref = signals.pop().unwrap_or_default();
        k.qd_ref = signals.pop().unwrap_or_default();
        k.q_ref = signals.pop().unwrap_or_default();
        k.qd = signals.pop().unwrap_or_default();
        k.q = signals.pop().unwrap_or_default();
        k.jt = joint_trig(k.t.model, &k.q);
        k.x = k.t.error_state(&k.q, &k.qd, &k.q_ref, &k.qd_ref);
        let count = k.slots.iter().flatten().count();
        if count > 0 {
            let p = Param {
                name: "ramp".into(),
                shape: Shape::Vector(count),
                dims: vec![Dim::Fixed],
                doc: "ρ^t of each gain ramp (t = step · dt)".into(),
            };
            k.ramp = k.input(p, Source::Ramps);
        }
        if let Some(columns) = runtime {
            let theta = k.input(crate::derive::functions::theta_param(columns.len()), Source::Params);
            k.t.set_theta(columns, &theta);
        }
        k
    }

    fn input(&mut self, p: Param, source: Source) -> Vec<Sym<'g>> {
        let arg = self.next_arg;
        self.next_arg += 1;
        let len = match p.shape {
            Shape::Vector(n) => n,
            Shape::Matrix(r, c) => r * c,
        };
        let v = self.t.input(arg, len);
        self.inputs.push((arg, p, source));
        v
    }

    /// The ramp factor a + b (1 − ρ^t) of every slot of [`LawDesign::ramp_slots`] (1 where the
    /// gain has no ramp).
    pub fn gain_factors(&self) -> Vec<Sym<'g>> {
        let mut k = 0;
        self.slots
            .iter()
            .map(|s| match s {
                Some(ramp) => {
                    k += 1;
                    self.t.factor(ramp, self.ramp[k - 1])
                }
                None => self.t.lit(1.0),
            })
            .collect()
    }

    /// Declares a state field.
    pub fn field(&mut self, field: Field) -> FieldId {
        self.fields.push(field);
        FieldId(self.fields.len() - 1)
    }

    /// A kernel input read from state field `field` (a flag reads as one real, 1.0 or 0.0).
    pub fn read(&mut self, field: FieldId, name: &str, doc: &str) -> Vec<Sym<'g>> {
        let (len, dim) = match self.fields[field.0].ty {
            FieldType::Joints => (self.t.n, Dim::Dof),
            FieldType::Flag => (1, Dim::Fixed),
        };
        self.input(
            Param { name: name.into(), shape: Shape::Vector(len), dims: vec![dim], doc: doc.into() },
            Source::Field(field),
        )
    }

    /// A kernel output committed to `field` when the step is accepted (`local`: the step's
    /// local that holds it meanwhile).
    pub fn commit(&mut self, name: &str, doc: &str, values: &[Sym<'g>], field: FieldId, local: &'static str) {
        let dim = match self.fields[field.0].ty {
            FieldType::Joints => Dim::Dof,
            FieldType::Flag => Dim::Fixed,
        };
        let p = Param { name: name.into(), shape: Shape::Vector(values.len()), dims: vec![dim], doc: doc.into() };
        self.outputs.push((p, values.iter().map(|s| s.id()).collect(), Sink::Commit { field, local }));
    }

    /// Commits the joint torque B u of the clipped command to `field` (also where the safe
    /// torque's goes on a rejected step).
    pub fn commit_applied_torque(&mut self, field: FieldId, local: &'static str) {
        self.applied = Some((field, local));
    }

    /// Sets flag `field` to `value` after an accepted step.
    pub fn on_commit(&mut self, field: FieldId, value: bool) {
        self.on_commit.push((field, value));
    }

    /// Sets flag `field` to `value` after a rejected step.
    pub fn on_reject(&mut self, field: FieldId, value: bool) {
        self.on_reject.push((field, value));
    }

    /// Exposes `field` as the step's disturbance estimate.
    pub fn expose_estimate(&mut self, field: FieldId) {
        self.estimate = Some(field);
    }
}

/// A traced law: the kernel and its step plan.
#[derive(Clone, Debug)]
pub struct Traced {
    /// The kernel.
    pub kernel: Function,
    /// The step plan around it.
    pub plan: StepPlan,
}

/// The documentation of a law's kernel.
pub fn kernel_doc(law: &dyn LawDesign) -> String {
    format!(
        "The traced step of the {} controller, without the state bookkeeping of `step`: a pure function of \
         the measurements, the reference and the controller state. {}",
        law.law().id(),
        law.doc()
    )
}

/// Traces `law` for `model`; with `runtime` (the base parameter columns) the model's parameters
/// are the kernel input `theta` ([`Source::Params`]) instead of constants.
pub fn trace(law: &dyn LawDesign, model: &Model, base: &Base, runtime: Option<&[usize]>) -> Traced {
    let g = Graph::new();
    let t = Tracer::new(model, base, &g);
    let slots: Vec<Option<RampDesign>> = law.ramp_slots().into_iter().map(|(_, r)| r).collect();
    let mut k = KernelCx::new(t, slots, runtime);
    let tau = law.torque(&mut k);
    let n = k.t.n;
    let (cmd, raw, applied) = k.t.actuate(&tau);
    let vec = |name: &str, doc: &str| Param {
        name: name.into(),
        shape: Shape::Vector(n),
        dims: vec![Dim::Dof],
        doc: doc.into(),
    };
    let ids = |v: &[Sym<'_>]| v.iter().map(|s| s.id()).collect::<Vec<Id>>();
    let mut outputs = vec![
        (vec("tau", "command u, clipped to the torque limits"), ids(&cmd), Sink::Command),
        (vec("tau_raw", "command before clipping"), ids(&raw), Sink::Raw),
    ];
    outputs.append(&mut k.outputs);
    if let Some((field, local)) = k.applied {
        outputs.push((
            vec("u_applied", "joint torque B u of the clipped command (the observer's next input)"),
            ids(&applied),
            Sink::Commit { field, local },
        ));
    }
    let plan = StepPlan {
        fields: k.fields,
        ramps: ramps(law).into_iter().map(|(n, r)| RampSlot { name: n.to_string(), rate: r.rate }).collect(),
        inputs: k.inputs.iter().map(|(_, _, s)| *s).collect(),
        outputs: outputs.iter().map(|(_, _, s)| *s).collect(),
        on_commit: k.on_commit,
        on_reject: k.on_reject,
        safe_applied: k.applied.map(|(f, _)| f),
        estimate: k.estimate,
    };
    let kernel = Function::build(
        &g,
        "kernel",
        &kernel_doc(law),
        k.inputs.into_iter().map(|(a, p, _)| (a, p)).collect(),
        outputs.into_iter().map(|(p, v, _)| (p, v)).collect(),
    );
    Traced { kernel, plan }
}
