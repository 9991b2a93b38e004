//! Back ends of the controllers: print a [`crate::control::ControlUnit`] — kernels through the
//! dynamics printers (`back::c::function_ctx`, `back::rust::function`) and each `step` from
//! its [`crate::control::plan::StepPlan`]. Nothing here knows a control law: every law-specific
//! line comes from the plan's fields, bindings, commits and flags. Both print in the unit's
//! [`crate::control::ControlUnit::precision`]: the same kernels and plans in f64 or f32 (C:
//! `float` with `f`-suffixed literals and `*f` math calls, nothing promoted to double, the
//! finiteness guards on the float bit pattern; Rust: `f32` arrays and `Controller<N, f32>`).

pub mod c;
pub mod rust;
