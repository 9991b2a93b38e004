//! The controller unit the back ends print: every designed law's kernel and step plan, the
//! safe-torque kernel, the momentum observer and the design summary.

use super::common::SafeTorque;
use super::design::Design;
use super::registry::Kind;
use super::{momentum, plan, trace};
use crate::ir::schedule::Function;
use crate::model::Model;

/// One generated controller: its kernel, the plan of its step, and extra functions.
#[derive(Clone, Debug)]
pub struct Law {
    /// Which law.
    pub kind: Kind,
    /// Its documentation.
    pub doc: String,
    /// The traced kernel.
    pub kernel: Function,
    /// What `step` does around the kernel.
    pub step: plan::StepPlan,
    /// The HOFA split u = u_c + u_f (HOFA only).
    pub split: Option<Function>,
}

/// Everything the controller back ends print for one robot.
#[derive(Clone, Debug)]
pub struct ControlUnit {
    /// Identifier prefix of the robot (the dynamics unit's name).
    pub name: String,
    /// Title line.
    pub title: String,
    /// The `@generated` banner.
    pub banner: String,
    /// Joint names in order.
    pub joints: Vec<String>,
    /// Sample period (s).
    pub dt: f64,
    /// Safe-torque kernel (`None`: zero).
    pub safe: Option<Function>,
    /// The laws.
    pub laws: Vec<Law>,
    /// Design summary lines for the file header.
    pub summary: Vec<String>,
    /// The momentum observer's kernel ([`momentum`]), when the spec asks for it.
    pub momentum: Option<Function>,
    /// The scalar the back ends print (the kernels are the same IR in either precision).
    pub precision: crate::back::Precision,
    /// With run-time parameters ([`ControlUnit::with_params`]): the robot file's base parameters
    /// θ, what `init` puts in the state's `theta` (every kernel reads θ from there; `set_params`
    /// replaces it). `None`: the model's parameters are folded into the kernels.
    pub theta: Option<Vec<f64>>,
}

impl ControlUnit {
    /// The unit of every designed law of `design` for `model` (their kernels were traced by the
    /// design); printed in f64 unless [`ControlUnit::precision`] is changed.
    pub fn new(model: &Model, design: &Design, name: &str, banner: String) -> ControlUnit {
        ControlUnit::with_params(model, design, name, banner, None)
    }

    /// [`ControlUnit::new`], with `params` the kernels (laws, HOFA split, safe torque, momentum
    /// observer) traced on the base parameters θ as an input (the state's `theta`, in the order
    /// of `params.base`), started at the robot file's `params.base_values`. The design's
    /// constants (gains, observer gain, the checks and margins) stay those of the robot file's
    /// parameters: they are design choices made once, at generation time.
    pub fn with_params(
        model: &Model,
        design: &Design,
        name: &str,
        banner: String,
        params: Option<&crate::params::Parameters>,
    ) -> ControlUnit {
        let runtime = params.map(|p| p.base.as_slice());
        let laws = design
            .laws
            .iter()
            .map(|l| match runtime {
                None => Law {
                    kind: l.kind,
                    doc: l.design.doc(),
                    kernel: l.traced.kernel.clone(),
                    step: l.traced.plan.clone(),
                    split: l.extras.first().cloned(),
                },
                Some(columns) => {
                    let traced = super::law::trace(&*l.design, model, &design.base, Some(columns));
                    Law {
                        kind: l.kind,
                        doc: l.design.doc(),
                        kernel: traced.kernel,
                        step: traced.plan,
                        split: l.design.extras(model, &design.base, Some(columns)).into_iter().next(),
                    }
                }
            })
            .collect();
        let mut summary = vec![format!(
            "sample period dt = {} s; safe torque: {}",
            design.dt,
            match design.safe_torque {
                SafeTorque::Gravity => "gravity compensation at the last finite q",
                SafeTorque::Zero => "zero",
            }
        )];
        summary.extend(design.notes.iter().cloned());
        for l in &design.laws {
            summary.extend(l.design.summary());
        }
        ControlUnit {
            name: name.to_string(),
            title: crate::back::names::comment_text(&format!(
                "Tracking controllers of \"{}\" ({} DOF).",
                model.name,
                model.dof()
            )),
            banner,
            joints: model.joint_names(),
            dt: design.dt,
            safe: trace::safe_torque(model, &design.base, runtime),
            laws,
            summary,
            momentum: design.momentum_gain.as_ref().and_then(|k| momentum::kernel(model, k, design.dt, runtime).ok()),
            precision: crate::back::Precision::F64,
            theta: params.map(|p| p.base_values.clone()),
        }
    }
}

/// Greedy word wrap of `text` at `width` characters (words longer than `width` stay whole);
/// leading spaces of `text` indent every line.
pub fn wrap(text: &str, width: usize) -> Vec<String> {
    let indent: String = text.chars().take_while(|c| *c == ' ').collect();
    let mut lines = Vec::new();
    let mut line = indent.clone();
    for word in text.split_whitespace() {
        if line.trim().is_empty() {
            line.push_str(word);
        } else if line.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::replace(&mut line, format!("{indent}  {word}")));
        } else {
            line.push(' ');
            line.push_str(word);
        }
    }
    if !line.trim().is_empty() {
        lines.push(line);
    }
    lines
}
