//! Computed torque without observer: u = B⁻¹ [M(q) (q̈_ref + Ā_ct [e; ė]) + C(q, q̇) q̇ + G(q)], one
//! recursive Newton–Euler pass with acceleration q̈_ref + Ā_ct x. Ā_ct = −[Kp Kd] from the
//! `[computed_torque]` section, or HOFA's Ā without one (HOFA minus the observer). No state.

use super::{ControlLaw, KernelCx};
use crate::control::design::Design;
use crate::derive::rnea;
use crate::ir::Sym;
use armgen_runtime::reference::control as rc;

/// The computed-torque law.
pub struct Ct;

impl ControlLaw for Ct {
    fn id(&self) -> &'static str {
        "ct"
    }

    fn type_name(&self) -> &'static str {
        "Ct"
    }

    fn spec_key(&self) -> &'static str {
        "computed_torque"
    }

    fn designed(&self, _design: &Design) -> bool {
        true
    }

    fn doc(&self, design: &Design) -> String {
        format!(
            "Computed torque without observer: u = B⁻¹ [M(q) (q̈_ref − Kp e − Kd ė) + C(q, q̇) q̇ + G(q)]{}.",
            if design.ct_from_hofa { ", with [−Kp −Kd] = the HOFA design's Ā (HOFA minus the observer)" } else { "" }
        )
    }

    fn torque<'g>(&self, k: &mut KernelCx<'_, 'g>) -> Option<Vec<Sym<'g>>> {
        let t = &k.t;
        let fb = t.cmul(&t.design.ct_abar, &k.x);
        let acc: Vec<Sym> = (0..t.n).map(|i| k.qdd_ref[i] + fb[i]).collect();
        Some(rnea(t.model, &k.jt, &k.qd, &acc, true))
    }

    fn reference(&self, design: &Design) -> Option<rc::Law> {
        Some(rc::Law::ComputedTorque { abar: design.ct_abar.clone() })
    }
}
