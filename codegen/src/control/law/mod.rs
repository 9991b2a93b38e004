//! The control laws, one file each, behind [`ControlLaw`]. A law says which state it keeps, how
//! its torque is traced, and how it maps onto the reference implementation; the kernel builder
//! [`KernelCx`] turns that into a kernel [`Function`] and its [`StepPlan`] in one go, so the
//! kernel's parameter list and the plan's bindings cannot disagree.
//!
//! Adding a law: a file here implementing [`ControlLaw`], a [`super::Kind`] variant naming it,
//! and its twin in `armgen_runtime::reference::control` (the independent check).

pub mod backstepping;
pub mod ct;
pub mod hofa;
pub mod pd;

use super::design::{Design, RampDesign};
use super::plan::{Field, FieldId, FieldType, RampSlot, Signal, Sink, Source, StepPlan};
use super::trace::Tracer;
use crate::derive::{joint_trig, JointTrig};
use crate::ir::schedule::{Function, Param, Shape};
use crate::ir::{Graph, Id, Sym};
use crate::model::Model;
use armgen_runtime::reference::control as rc;

/// One control law.
pub trait ControlLaw: Sync {
    /// Identifier used in generated names (`<name>_<id>_step`, module `<id>`).
    fn id(&self) -> &'static str;
    /// Rust type name of the generated controller.
    fn type_name(&self) -> &'static str;
    /// The spec section (TOML table) of the law's gains, named in error messages.
    fn spec_key(&self) -> &'static str;
    /// True when `design` contains this law.
    fn designed(&self, design: &Design) -> bool;
    /// One-paragraph description of the law with its constants (generated documentation).
    fn doc(&self, design: &Design) -> String;
    /// The law's gain-ramp slots in state order (`None`: that gain has no ramp). The kernel gets
    /// one factor per slot, [`KernelCx::gain_factors`].
    fn ramp_slots(&self, _design: &Design) -> Vec<(&'static str, Option<RampDesign>)> {
        Vec::new()
    }
    /// Numbers the law derives from its gains at run time, at their largest (e.g. a gain times
    /// its ramp's largest factor), as (spec key, what, value): the design refuses non-finite ones.
    fn derived_numbers(&self, _design: &Design) -> Vec<(String, String, f64)> {
        Vec::new()
    }
    /// Traces the law's joint torque (before B⁻¹ and clipping) into `k`, declaring the state it
    /// reads and commits. `None` when the design has no such law.
    fn torque<'g>(&self, k: &mut KernelCx<'_, 'g>) -> Option<Vec<Sym<'g>>>;
    /// Extra functions printed next to the step (e.g. the HOFA split), not used by it.
    fn extras(&self, _model: &Model, _design: &Design) -> Vec<Function> {
        Vec::new()
    }
    /// The reference implementation's law (`None` if not designed).
    fn reference(&self, design: &Design) -> Option<rc::Law>;
}

/// The ramps that exist, with their names, in state order.
pub fn ramps(law: &dyn ControlLaw, design: &Design) -> Vec<(&'static str, RampDesign)> {
    law.ramp_slots(design).into_iter().filter_map(|(n, r)| r.map(|r| (n, r))).collect()
}

/// The largest factor a + b (1 − ρ^t) of a ramp over t ≥ 0 (1 without a ramp).
pub fn max_factor(r: &Option<RampDesign>) -> f64 {
    r.map_or(1.0, |r| r.ramp.a.max(r.ramp.a + r.ramp.b))
}

/// `gains[i] · max_factor(ramp)` for every joint, as [`ControlLaw::derived_numbers`] entries.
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
    /// Tracing helpers (graph, model, design).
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
    fn new(t: Tracer<'a, 'g>, slots: Vec<Option<RampDesign>>) -> KernelCx<'a, 'g> {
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
                doc: "ρ^t of each gain ramp (t = step · dt)".into(),
            };
            k.ramp = k.input(p, Source::Ramps);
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

    /// The ramp factor a + b (1 − ρ^t) of every slot of [`ControlLaw::ramp_slots`] (1 where the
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
        let len = match self.fields[field.0].ty {
            FieldType::Joints => self.t.n,
            FieldType::Flag => 1,
        };
        self.input(Param { name: name.into(), shape: Shape::Vector(len), doc: doc.into() }, Source::Field(field))
    }

    /// A kernel output committed to `field` when the step is accepted (`local`: the step's
    /// local that holds it meanwhile).
    pub fn commit(&mut self, name: &str, doc: &str, values: &[Sym<'g>], field: FieldId, local: &'static str) {
        let p = Param { name: name.into(), shape: Shape::Vector(values.len()), doc: doc.into() };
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
pub struct Traced {
    /// The kernel.
    pub kernel: Function,
    /// The step plan around it.
    pub plan: StepPlan,
}

/// Traces `law` for `model` (`None` if the design has no such law).
pub fn trace(law: &dyn ControlLaw, model: &Model, design: &Design, doc: &str) -> Option<Traced> {
    let g = Graph::new();
    let t = Tracer { model, design, g: &g, n: model.dof() };
    let slots: Vec<Option<RampDesign>> = law.ramp_slots(design).into_iter().map(|(_, r)| r).collect();
    let mut k = KernelCx::new(t, slots);
    let tau = law.torque(&mut k)?;
    let n = k.t.n;
    let (cmd, raw, applied) = k.t.actuate(&tau);
    let vec = |name: &str, doc: &str| Param { name: name.into(), shape: Shape::Vector(n), doc: doc.into() };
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
        ramps: ramps(law, design).into_iter().map(|(n, r)| RampSlot { name: n.to_string(), rate: r.rate }).collect(),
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
        doc,
        k.inputs.into_iter().map(|(a, p, _)| (a, p)).collect(),
        outputs.into_iter().map(|(p, v, _)| (p, v)).collect(),
    );
    Some(Traced { kernel, plan })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::plan::FieldType;
    use crate::control::Kind;

    /// Every kernel parameter has exactly one binding, signals keep their names, state reads
    /// have the field's length, and the seed spec's laws declare what their step needs.
    #[test]
    fn plans_bind_every_kernel_parameter() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let mut gen = crate::Config::new(root.join("urdf/sagittarius.toml"));
        gen.controller(root.join("urdf/sagittarius.control.toml"));
        let robot = gen.load().unwrap();
        let design = &gen.design(&robot).unwrap().unwrap();
        let model = robot.model;
        let n = model.dof();
        for kind in Kind::ALL {
            let t = trace(kind.law(), &model, design, "").expect("the seed spec designs every law");
            let (k, p) = (&t.kernel, &t.plan);
            assert_eq!(k.inputs.len(), p.inputs.len(), "{kind:?}");
            assert_eq!(k.outputs.len(), p.outputs.len(), "{kind:?}");
            for (param, source) in k.inputs.iter().zip(&p.inputs) {
                let len = match param.shape {
                    Shape::Vector(l) => l,
                    Shape::Matrix(..) => panic!("{kind:?}: matrix input {}", param.name),
                };
                match *source {
                    Source::Signal(s) => assert_eq!((param.name.as_str(), len), (s.name(), n)),
                    Source::Ramps => assert_eq!(len, p.ramps.len()),
                    Source::Field(f) => {
                        let want = if p.field(f).ty == FieldType::Flag { 1 } else { n };
                        assert_eq!(len, want, "{kind:?} {}", param.name);
                    }
                }
            }
            assert_eq!(p.output(Sink::Command), Some(0));
            assert_eq!(p.output(Sink::Raw), Some(1));
            let observer = kind == Kind::Hofa;
            assert_eq!(p.estimate.is_some(), observer, "{kind:?}");
            assert_eq!(p.safe_applied.is_some(), observer, "{kind:?}");
            // Every committed field is read back by the next step (else the commit is dead).
            for s in &p.outputs {
                if let Sink::Commit { field, .. } = *s {
                    assert!(
                        p.inputs.contains(&Source::Field(field)),
                        "{kind:?}: {} is never read",
                        p.field(field).name
                    );
                }
            }
            let ramps = match kind {
                Kind::Pd => 2,           // kp_ramp, kd_ramp
                Kind::Backstepping => 2, // c0_ramp, c1_ramp (c2 has none)
                _ => 0,
            };
            assert_eq!(p.ramps.len(), ramps, "{kind:?}");
        }
    }
}
