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
}

impl ControlUnit {
    /// The unit of every designed law of `design` for `model` (their kernels were traced by the
    /// design); printed in f64 unless [`ControlUnit::precision`] is changed.
    pub fn new(model: &Model, design: &Design, name: &str, banner: String) -> ControlUnit {
        let laws = design
            .laws
            .iter()
            .map(|l| Law {
                kind: l.kind,
                doc: l.design.doc(),
                kernel: l.traced.kernel.clone(),
                step: l.traced.plan.clone(),
                split: l.extras.first().cloned(),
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
            safe: trace::safe_torque(model, &design.base),
            laws,
            summary,
            momentum: design.momentum_gain.as_ref().and_then(|k| momentum::kernel(model, k, design.dt).ok()),
            precision: crate::back::Precision::F64,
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
