//! Back ends of the controllers: print a [`crate::control::ControlUnit`] — kernels through the
//! dynamics printers (`back::c::function_ctx`, `back::rust::function`) and each `step` from
//! its [`crate::control::plan::StepPlan`]. Nothing here knows a control law: every law-specific
//! line comes from the plan's fields, bindings, commits and flags. Both print in the unit's
//! [`crate::control::ControlUnit::precision`]: the same kernels and plans in f64 or f32 (C:
//! `float` with `f`-suffixed literals and `*f` math calls, nothing promoted to double, the
//! finiteness guards on the float bit pattern; Rust: `f32` arrays and `Controller<N, f32>`).

pub mod c;
pub mod rust;

use crate::control::ControlUnit;
use crate::error::Result;

/// [`super::check_dims`] on every function of `unit`: its arrays are of the DOF, of their own
/// length, or (with run-time parameters) θ of the dynamics unit's NBASE.
pub(crate) fn check_dims(unit: &ControlUnit, backend: &'static str) -> Result<()> {
    let sizes: Vec<super::Size> = unit
        .theta
        .iter()
        .map(|t| super::Size {
            name: crate::derive::functions::size::NBASE.into(),
            value: t.len(),
            doc: "number of base parameters".into(),
        })
        .collect();
    let functions = unit
        .safe
        .iter()
        .chain(unit.laws.iter().flat_map(|l| std::iter::once(&l.kernel).chain(&l.split)))
        .chain(&unit.momentum);
    for f in functions {
        super::check_dims(f, unit.joints.len(), &sizes, backend)?;
    }
    Ok(())
}
