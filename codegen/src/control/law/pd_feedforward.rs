//! PD with gravity compensation and feed-forward of the reference acceleration, the controller
//! most arm users start with: u = B⁻¹ [M(q) q̈_ref + G(q) − Kp(t) e − Kd(t) ė], with optional gain
//! ramps K(t) = K (a + b (1 − ρ^t)) as PD's. No state besides the ramps. M includes the drive
//! train's armature; neither the Coriolis term nor friction is compensated (that is computed
//! torque). Spec table `[pd_feedforward]`:
//!
//! ```toml
//! [pd_feedforward]
//! kp = [400.0, 400.0]           # Kp (diagonal, >= 0)
//! kd = [40.0, 40.0]             # Kd (diagonal, >= 0)
//! kp_ramp = { a = 0.1, b = 0.9, rho = 0.01 }  # optional, also kd_ramp
//! ```
//!
//! M(q) q̈_ref + G(q) is traced as one product of the tree's mass matrix (never formed) with
//! q̈_ref plus a gravity pass; its reference is the dense M(q) q̈_ref + G(q) of the numeric
//! reference.

use super::{ControlLaw, DesignCx, KernelCx, LawDesign, LawSpec};
use crate::control::common::{ramp_design, Ramp, RampDesign, RawRamp, SpecText};
use crate::derive::{mass_times, rnea};
use crate::error::Result;
use crate::ir::Sym;
use armgen_runtime::reference::control as rc;
use nalgebra::DVector;
use serde::Deserialize;
use std::any::Any;
use std::sync::Arc;

/// The spec table of the law.
const TABLE: &str = "pd_feedforward";

/// The law.
pub struct PdFeedforward;

impl ControlLaw for PdFeedforward {
    fn id(&self) -> &'static str {
        "pd_ff"
    }

    fn type_name(&self) -> &'static str {
        "PdFf"
    }

    fn label(&self) -> &'static str {
        "PD+G+FF"
    }

    fn aliases(&self) -> &'static [&'static str] {
        &["pd-ff", "pd_feedforward"]
    }

    fn sections(&self) -> &'static [&'static str] {
        &[TABLE]
    }

    fn parse(&self, spec: &SpecText<'_>, n: usize) -> Result<Arc<dyn LawSpec>> {
        let cx = &spec.cx;
        let Some(p) = spec.section::<Raw>(TABLE)? else {
            return Err(cx.err(
                TABLE,
                "the law is listed in `laws` but the spec has no [pd_feedforward] table",
                "add [pd_feedforward] kp, kd",
            ));
        };
        Ok(Arc::new(PdFfSpec {
            kp: cx.gains("pd_feedforward.kp", &p.kp, n, false)?,
            kd: cx.gains("pd_feedforward.kd", &p.kd, n, false)?,
            kp_ramp: cx.ramp("pd_feedforward.kp_ramp", p.kp_ramp)?,
            kd_ramp: cx.ramp("pd_feedforward.kd_ramp", p.kd_ramp)?,
        }))
    }
}

/// The table as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    kp: toml::Value,
    kd: toml::Value,
    kp_ramp: Option<RawRamp>,
    kd_ramp: Option<RawRamp>,
}

/// The `[pd_feedforward]` table.
#[derive(Clone, Debug)]
pub struct PdFfSpec {
    /// Kp (diagonal).
    pub kp: Vec<f64>,
    /// Kd (diagonal).
    pub kd: Vec<f64>,
    /// Ramp of Kp.
    pub kp_ramp: Option<Ramp>,
    /// Ramp of Kd.
    pub kd_ramp: Option<Ramp>,
}

impl LawSpec for PdFfSpec {
    fn law(&self) -> &'static dyn ControlLaw {
        &PdFeedforward
    }

    fn design(&self, d: &mut DesignCx<'_>) -> Result<Arc<dyn LawDesign>> {
        let dt = d.base.dt;
        Ok(Arc::new(PdFfDesign {
            kp: self.kp.clone(),
            kd: self.kd.clone(),
            kp_ramp: ramp_design(&self.kp_ramp, dt),
            kd_ramp: ramp_design(&self.kd_ramp, dt),
        }))
    }

    /// Kp × α², Kd × α, as PD's.
    fn scaled(&self, alpha: f64) -> Option<(Arc<dyn LawSpec>, &'static str)> {
        let mut s = self.clone();
        s.kp.iter_mut().for_each(|k| *k *= alpha * alpha);
        s.kd.iter_mut().for_each(|k| *k *= alpha);
        Some((Arc::new(s), "Kp × α², Kd × α"))
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The design.
#[derive(Clone, Debug)]
pub struct PdFfDesign {
    /// Kp.
    pub kp: Vec<f64>,
    /// Kd.
    pub kd: Vec<f64>,
    /// Ramp of Kp.
    pub kp_ramp: Option<RampDesign>,
    /// Ramp of Kd.
    pub kd_ramp: Option<RampDesign>,
}

impl LawDesign for PdFfDesign {
    fn law(&self) -> &'static dyn ControlLaw {
        &PdFeedforward
    }

    fn doc(&self) -> String {
        format!(
            "PD with gravity compensation and acceleration feed-forward: u = B⁻¹ [M(q) q̈_ref + G(q) − Kp(t) e − \
             Kd(t) ė], Kp = {:?}, Kd = {:?}{}.",
            self.kp,
            self.kd,
            super::ramp_doc(&[("Kp", self.kp_ramp), ("Kd", self.kd_ramp)])
        )
    }

    fn ramp_slots(&self) -> Vec<(&'static str, Option<RampDesign>)> {
        vec![("kp", self.kp_ramp), ("kd", self.kd_ramp)]
    }

    fn derived_numbers(&self) -> Vec<(String, String, f64)> {
        let mut v = super::ramped("pd_feedforward.kp", &self.kp, &self.kp_ramp, 1);
        v.extend(super::ramped("pd_feedforward.kd", &self.kd, &self.kd_ramp, 1));
        v
    }

    fn torque<'g>(&self, k: &mut KernelCx<'_, 'g>) -> Vec<Sym<'g>> {
        let f = k.gain_factors();
        let (t, n, x) = (&k.t, k.t.n, &k.x);
        let ma = mass_times(t.model, &k.jt, &k.qdd_ref);
        let grav = rnea(t.model, &k.jt, &t.zeros(), &t.zeros(), true);
        (0..n)
            .map(|i| ma[i] + grav[i] - t.lit(self.kp[i]) * x[i] * f[0] - t.lit(self.kd[i]) * x[n + i] * f[1])
            .collect()
    }

    fn reference(&self) -> Arc<dyn rc::Law> {
        let v = |x: &[f64]| DVector::from_vec(x.to_vec());
        Arc::new(Reference {
            kp: v(&self.kp),
            kd: v(&self.kd),
            kp_ramp: super::reference_ramp(&self.kp_ramp),
            kd_ramp: super::reference_ramp(&self.kd_ramp),
        })
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The reference implementation: u = M(q) q̈_ref + G(q) − Kp(t) e − Kd(t) ė with the dense M of
/// the reference dynamics.
#[derive(Clone, Debug)]
pub struct Reference {
    /// Position gains (diagonal).
    pub kp: DVector<f64>,
    /// Velocity gains (diagonal).
    pub kd: DVector<f64>,
    /// Ramp of Kp.
    pub kp_ramp: Option<rc::Ramp>,
    /// Ramp of Kd.
    pub kd_ramp: Option<rc::Ramp>,
}

impl rc::Law for Reference {
    fn ramps(&self) -> Vec<rc::Ramp> {
        [self.kp_ramp, self.kd_ramp].into_iter().flatten().collect()
    }

    fn torque(&self, x: &rc::LawInputs<'_>) -> (DVector<f64>, Option<rc::ObserverUpdate>) {
        let f = x.factors(&[self.kp_ramp, self.kd_ramp]);
        let tau = &x.mass * x.qdd_ref + &x.g - self.kp.component_mul(&x.e) * f[0] - self.kd.component_mul(&x.ed) * f[1];
        (tau, None)
    }
}
