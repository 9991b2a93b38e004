//! The PD baseline: u = B⁻¹ [−Kp(t) e − Kd(t) ė (+ G(q))], with optional gain ramps
//! K(t) = K (a + b (1 − ρ^t)). No state besides the ramps. Spec table `[pd]`:
//!
//! ```toml
//! [pd]
//! kp = [50.0, 50.0]             # Kp (diagonal, >= 0)
//! kd = [5.0, 5.0]               # Kd (diagonal, >= 0)
//! kp_ramp = { a = 0.1, b = 0.9, rho = 0.01 }  # optional, also kd_ramp
//! gravity_compensation = false  # add G(q)
//! ```

use super::{ControlLaw, DesignCx, KernelCx, LawDesign, LawSpec};
use crate::control::common::{ramp_design, Ramp, RampDesign, RawRamp, SpecText};
use crate::error::Result;
use crate::ir::Sym;
use armgen_runtime::reference::control as rc;
use nalgebra::DVector;
use serde::Deserialize;
use std::any::Any;
use std::sync::Arc;

/// The PD law.
pub struct Pd;

impl ControlLaw for Pd {
    fn id(&self) -> &'static str {
        "pd"
    }

    fn type_name(&self) -> &'static str {
        "Pd"
    }

    fn label(&self) -> &'static str {
        "PD"
    }

    fn sections(&self) -> &'static [&'static str] {
        &["pd"]
    }

    fn parse(&self, spec: &SpecText<'_>, n: usize) -> Result<Arc<dyn LawSpec>> {
        let cx = &spec.cx;
        let Some(p) = spec.section::<RawPd>("pd")? else {
            return Err(cx.err("pd", "the law is listed in `laws` but the spec has no [pd] table", "add [pd] kp, kd"));
        };
        Ok(Arc::new(PdSpec {
            kp: cx.gains("pd.kp", &p.kp, n, false)?,
            kd: cx.gains("pd.kd", &p.kd, n, false)?,
            kp_ramp: cx.ramp("pd.kp_ramp", p.kp_ramp)?,
            kd_ramp: cx.ramp("pd.kd_ramp", p.kd_ramp)?,
            gravity_compensation: p.gravity_compensation.unwrap_or(false),
        }))
    }
}

/// The `[pd]` table as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPd {
    kp: toml::Value,
    kd: toml::Value,
    kp_ramp: Option<RawRamp>,
    kd_ramp: Option<RawRamp>,
    gravity_compensation: Option<bool>,
}

/// The `[pd]` table.
#[derive(Clone, Debug)]
pub struct PdSpec {
    /// Kp (diagonal).
    pub kp: Vec<f64>,
    /// Kd (diagonal).
    pub kd: Vec<f64>,
    /// Ramp of Kp.
    pub kp_ramp: Option<Ramp>,
    /// Ramp of Kd.
    pub kd_ramp: Option<Ramp>,
    /// Add G(q).
    pub gravity_compensation: bool,
}

impl LawSpec for PdSpec {
    fn law(&self) -> &'static dyn ControlLaw {
        &Pd
    }

    fn design(&self, d: &mut DesignCx<'_>) -> Result<Arc<dyn LawDesign>> {
        let dt = d.base.dt;
        Ok(Arc::new(PdDesign {
            kp: self.kp.clone(),
            kd: self.kd.clone(),
            kp_ramp: ramp_design(&self.kp_ramp, dt),
            kd_ramp: ramp_design(&self.kd_ramp, dt),
            gravity_compensation: self.gravity_compensation,
        }))
    }

    /// Kp × α², Kd × α: on a double integrator s² + kd s + kp → α² (σ² + kd σ + kp) with s = α σ.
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

/// The PD design.
#[derive(Clone, Debug)]
pub struct PdDesign {
    /// Kp.
    pub kp: Vec<f64>,
    /// Kd.
    pub kd: Vec<f64>,
    /// Ramp of Kp.
    pub kp_ramp: Option<RampDesign>,
    /// Ramp of Kd.
    pub kd_ramp: Option<RampDesign>,
    /// Adds G(q).
    pub gravity_compensation: bool,
}

impl LawDesign for PdDesign {
    fn law(&self) -> &'static dyn ControlLaw {
        &Pd
    }

    fn doc(&self) -> String {
        format!(
            "PD: u = B⁻¹ [−Kp(t) e − Kd(t) ė{}], Kp = {:?}, Kd = {:?}{}.",
            if self.gravity_compensation { " + G(q)" } else { "" },
            self.kp,
            self.kd,
            super::ramp_doc(&[("Kp", self.kp_ramp), ("Kd", self.kd_ramp)])
        )
    }

    fn ramp_slots(&self) -> Vec<(&'static str, Option<RampDesign>)> {
        vec![("kp", self.kp_ramp), ("kd", self.kd_ramp)]
    }

    fn derived_numbers(&self) -> Vec<(String, String, f64)> {
        let mut v = super::ramped("pd.kp", &self.kp, &self.kp_ramp, 1);
        v.extend(super::ramped("pd.kd", &self.kd, &self.kd_ramp, 1));
        v
    }

    fn torque<'g>(&self, k: &mut KernelCx<'_, 'g>) -> Vec<Sym<'g>> {
        let f = k.gain_factors();
        let (t, n, x) = (&k.t, k.t.n, &k.x);
        let grav = if self.gravity_compensation { Some(t.rnea(&k.jt, &t.zeros(), &t.zeros(), true)) } else { None };
        (0..n)
            .map(|i| {
                let u = -(t.lit(self.kp[i]) * x[i] * f[0]) - t.lit(self.kd[i]) * x[n + i] * f[1];
                match &grav {
                    Some(gr) => u + gr[i],
                    None => u,
                }
            })
            .collect()
    }

    fn reference(&self) -> Arc<dyn rc::Law> {
        let v = |x: &[f64]| DVector::from_vec(x.to_vec());
        Arc::new(Reference {
            kp: v(&self.kp),
            kd: v(&self.kd),
            kp_ramp: super::reference_ramp(&self.kp_ramp),
            kd_ramp: super::reference_ramp(&self.kd_ramp),
            gravity_compensation: self.gravity_compensation,
        })
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The reference implementation: u = −Kp(t) e − Kd(t) ė (+ G(q)) on the reference dynamics.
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
    /// Add G(q).
    pub gravity_compensation: bool,
}

impl rc::Law for Reference {
    fn ramps(&self) -> Vec<rc::Ramp> {
        [self.kp_ramp, self.kd_ramp].into_iter().flatten().collect()
    }

    fn torque(&self, x: &rc::LawInputs<'_>) -> (DVector<f64>, Option<rc::ObserverUpdate>) {
        let f = x.factors(&[self.kp_ramp, self.kd_ramp]);
        let mut tau = -(self.kp.component_mul(&x.e) * f[0]) - self.kd.component_mul(&x.ed) * f[1];
        if self.gravity_compensation {
            tau += &x.g;
        }
        (tau, None)
    }
}
