//! The PD baseline: u = B⁻¹ [−Kp(t) e − Kd(t) ė (+ G(q))], with optional gain ramps
//! K(t) = K (a + b (1 − ρ^t)). No state besides the ramps.

use super::{ControlLaw, KernelCx};
use crate::control::design::ramp_design;
use crate::control::design::{Design, RampDesign};
use crate::control::spec::{Ctx, Ramp, RawRamp};
use crate::derive::rnea;
use crate::error::Result;
use crate::ir::Sym;
use armgen_runtime::reference::control as rc;
use nalgebra::DVector;
use serde::Deserialize;

/// The PD law.
pub struct Pd;

impl ControlLaw for Pd {
    fn id(&self) -> &'static str {
        "pd"
    }

    fn type_name(&self) -> &'static str {
        "Pd"
    }

    fn spec_key(&self) -> &'static str {
        "pd"
    }

    fn designed(&self, design: &Design) -> bool {
        design.pd.is_some()
    }

    fn doc(&self, design: &Design) -> String {
        let Some(p) = &design.pd else { return String::new() };
        format!(
            "PD: u = B⁻¹ [−Kp(t) e − Kd(t) ė{}], Kp = {:?}, Kd = {:?}{}.",
            if p.gravity_compensation { " + G(q)" } else { "" },
            p.kp,
            p.kd,
            super::ramp_doc(&[("Kp", p.kp_ramp), ("Kd", p.kd_ramp)])
        )
    }

    fn ramp_slots(&self, design: &Design) -> Vec<(&'static str, Option<RampDesign>)> {
        design.pd.as_ref().map_or(Vec::new(), |p| vec![("kp", p.kp_ramp), ("kd", p.kd_ramp)])
    }

    fn derived_numbers(&self, design: &Design) -> Vec<(String, String, f64)> {
        let Some(p) = &design.pd else { return Vec::new() };
        let mut v = super::ramped("pd.kp", &p.kp, &p.kp_ramp, 1);
        v.extend(super::ramped("pd.kd", &p.kd, &p.kd_ramp, 1));
        v
    }

    fn torque<'g>(&self, k: &mut KernelCx<'_, 'g>) -> Option<Vec<Sym<'g>>> {
        let pd = k.t.design.pd.as_ref()?;
        let f = k.gain_factors();
        let (t, n, x) = (&k.t, k.t.n, &k.x);
        let grav =
            if pd.gravity_compensation { Some(rnea(t.model, &k.jt, &t.zeros(), &t.zeros(), true)) } else { None };
        Some(
            (0..n)
                .map(|i| {
                    let u = -(t.lit(pd.kp[i]) * x[i] * f[0]) - t.lit(pd.kd[i]) * x[n + i] * f[1];
                    match &grav {
                        Some(gr) => u + gr[i],
                        None => u,
                    }
                })
                .collect(),
        )
    }

    fn reference(&self, design: &Design) -> Option<rc::Law> {
        let p = design.pd.as_ref()?;
        let v = |x: &[f64]| DVector::from_vec(x.to_vec());
        Some(rc::Law::Pd {
            kp: v(&p.kp),
            kd: v(&p.kd),
            kp_ramp: super::reference_ramp(&p.kp_ramp),
            kd_ramp: super::reference_ramp(&p.kd_ramp),
            gravity_compensation: p.gravity_compensation,
        })
    }
}

/// The `[pd]` section as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPd {
    kp: toml::Value,
    kd: toml::Value,
    kp_ramp: Option<RawRamp>,
    kd_ramp: Option<RawRamp>,
    gravity_compensation: Option<bool>,
}

/// The `[pd]` section.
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

/// Checks the `[pd]` section for `n` joints.
pub(crate) fn parse(cx: &Ctx<'_>, p: RawPd, n: usize) -> Result<PdSpec> {
    Ok(PdSpec {
        kp: cx.gains("pd.kp", &p.kp, n, false)?,
        kd: cx.gains("pd.kd", &p.kd, n, false)?,
        kp_ramp: cx.ramp("pd.kp_ramp", p.kp_ramp)?,
        kd_ramp: cx.ramp("pd.kd_ramp", p.kd_ramp)?,
        gravity_compensation: p.gravity_compensation.unwrap_or(false),
    })
}

/// The design at sample period `dt`.
pub(crate) fn design(p: &PdSpec, dt: f64) -> PdDesign {
    PdDesign {
        kp: p.kp.clone(),
        kd: p.kd.clone(),
        kp_ramp: ramp_design(&p.kp_ramp, dt),
        kd_ramp: ramp_design(&p.kd_ramp, dt),
        gravity_compensation: p.gravity_compensation,
    }
}
