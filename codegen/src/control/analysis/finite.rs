//! Every number derived from the spec is finite: each law's constant matrices, its ramp rates and
//! the numbers it derives from its gains at run time, B⁻¹, and every constant of the traced
//! kernels (products of gains, ramp factors and dt are folded there, and an overflow would print
//! `inf`, which is not a C or Rust literal). Fails closed on NaN. The kernels traced for the check
//! are returned, so that nothing traces them again.

use crate::control::common::{non_finite_constant, Base, Ctx};
use crate::control::law::{ramps, trace, LawDesign, Traced};
use crate::control::trace::safe_torque;
use crate::error::Result;
use crate::ir::schedule::Function;
use crate::model::Model;
use std::sync::Arc;

const FIX_GAINS: &str = "give gains, ramps and dt of moderate size (every product of them must stay finite in f64)";

/// A law's traced kernel and step plan, and its extra functions.
pub type Checked = (Traced, Vec<Function>);

/// Checks `laws` (designed on `base` for `model`) and returns their traced kernels and extra
/// functions, in order.
pub fn check(base: &Base, laws: &[Arc<dyn LawDesign>], model: &Model, cx: &Ctx<'_>) -> Result<Vec<Checked>> {
    let bad = |m: &nalgebra::DMatrix<f64>| m.iter().copied().find(|x| !x.is_finite());
    if let Some(x) = base.input_matrix_inv.as_ref().and_then(bad) {
        return Err(cx.err("input_matrix", format!("B⁻¹ has the entry {x}"), FIX_GAINS));
    }
    let mut traced = Vec::with_capacity(laws.len());
    for law in laws {
        let key = law.law().sections()[0];
        for (key, what, m) in law.constants(base.dt) {
            if let Some(x) = bad(&m) {
                return Err(cx.err(key, format!("{what} has the entry {x}"), FIX_GAINS));
            }
        }
        if let Some((name, r)) = ramps(&**law).into_iter().find(|(_, r)| !r.rate.is_finite()) {
            return Err(cx.err(
                &format!("{key}.{name}_ramp"),
                format!("the per-step ramp factor ρ^dt is {}", r.rate),
                FIX_GAINS,
            ));
        }
        if let Some((key, what, x)) = law.derived_numbers().into_iter().find(|(_, _, x)| !x.is_finite()) {
            return Err(cx.err(&key, format!("{what} is {x}"), FIX_GAINS));
        }
        let t = trace(&**law, model, base, None);
        let extras = law.extras(model, base, None);
        for f in std::iter::once(&t.kernel).chain(&extras) {
            if let Some(x) = non_finite_constant(f) {
                return Err(cx.err(
                    key,
                    format!(
                        "the traced {} law contains the constant {x}: a product of its gains, ramp factors, \
                         limits or dt overflows f64",
                        law.law().id()
                    ),
                    FIX_GAINS,
                ));
            }
        }
        traced.push((t, extras));
    }
    if let Some(x) = safe_torque(model, base, None).as_ref().and_then(non_finite_constant) {
        return Err(cx.err("input_matrix", format!("the safe-torque kernel contains the constant {x}"), FIX_GAINS));
    }
    Ok(traced)
}
