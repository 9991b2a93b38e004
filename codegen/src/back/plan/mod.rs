//! Back ends of the controllers: print a [`crate::control::ControlUnit`] — kernels through the
//! dynamics printers (`back::c::function_ctx`, `back::rust::function`) and each `step` from
//! its [`crate::control::plan::StepPlan`]. Nothing here knows a control law: every law-specific
//! line comes from the plan's fields, bindings, commits and flags.

pub mod c;
pub mod rust;
