//! The seed's backstepping baseline: z1 = e, α = −c1 z1, z2 = ė − α, α̇ = −c1 (z2 − c1 z1),
//! u = B⁻¹ [−c2 z2 − c0 z1 + M(q) (q̈_ref + α̇) + C(q, q̇) (q̇_ref + α) + G(q)], with optional gain
//! ramps on c0, c1, c2. No state besides the ramps.

use super::{ControlLaw, KernelCx};
use crate::control::design::ramp_design;
use crate::control::design::{Design, RampDesign};
use crate::control::spec::{Ctx, Ramp, RawRamp};
use crate::derive::{coriolis_times, friction, mass_times, rnea};
use crate::error::Result;
use crate::ir::Sym;
use armgen_runtime::reference::control as rc;
use nalgebra::DVector;
use serde::Deserialize;

/// The backstepping law.
pub struct Backstepping;

impl ControlLaw for Backstepping {
    fn id(&self) -> &'static str {
        "backstepping"
    }

    fn type_name(&self) -> &'static str {
        "Backstepping"
    }

    fn spec_key(&self) -> &'static str {
        "backstepping"
    }

    fn designed(&self, design: &Design) -> bool {
        design.backstepping.is_some()
    }

    fn doc(&self, design: &Design) -> String {
        let Some(b) = &design.backstepping else { return String::new() };
        format!(
            "Backstepping (the seed's law): z1 = e, α = −c1 z1, z2 = ė − α, α̇ = −c1 (z2 − c1 z1), \
             u = B⁻¹ [−c2 z2 − c0 z1 + M(q) (q̈_ref + α̇) + C(q, q̇) (q̇_ref + α) + G(q)], c0 = {:?}, c1 = {:?}, \
             c2 = {:?}{}.",
            b.c0,
            b.c1,
            b.c2,
            super::ramp_doc(&self.ramp_slots(design))
        )
    }

    fn ramp_slots(&self, design: &Design) -> Vec<(&'static str, Option<RampDesign>)> {
        design
            .backstepping
            .as_ref()
            .map_or(Vec::new(), |b| vec![("c0", b.c0_ramp), ("c1", b.c1_ramp), ("c2", b.c2_ramp)])
    }

    fn derived_numbers(&self, design: &Design) -> Vec<(String, String, f64)> {
        let Some(b) = &design.backstepping else { return Vec::new() };
        let mut v = super::ramped("backstepping.c0", &b.c0, &b.c0_ramp, 1);
        v.extend(super::ramped("backstepping.c1", &b.c1, &b.c1_ramp, 2)); // α̇ has c1²
        v.extend(super::ramped("backstepping.c2", &b.c2, &b.c2_ramp, 1));
        v
    }

    fn torque<'g>(&self, k: &mut KernelCx<'_, 'g>) -> Option<Vec<Sym<'g>>> {
        let b = k.t.design.backstepping.as_ref()?;
        let f = k.gain_factors();
        let (t, n, x) = (&k.t, k.t.n, &k.x);
        let c0: Vec<Sym> = b.c0.iter().map(|&c| t.lit(c) * f[0]).collect();
        let c1: Vec<Sym> = b.c1.iter().map(|&c| t.lit(c) * f[1]).collect();
        let c2: Vec<Sym> = b.c2.iter().map(|&c| t.lit(c) * f[2]).collect();
        let z1 = &x[..n];
        let alpha: Vec<Sym> = (0..n).map(|i| -(c1[i] * z1[i])).collect();
        let z2: Vec<Sym> = (0..n).map(|i| x[n + i] - alpha[i]).collect();
        let alpha_d: Vec<Sym> = (0..n).map(|i| -(c1[i] * (z2[i] - c1[i] * z1[i]))).collect();
        // M (q̈_ref + α̇) + G in one pass at zero velocity; C(q, q̇)(q̇_ref + α) by polarisation.
        let acc: Vec<Sym> = (0..n).map(|i| k.qdd_ref[i] + alpha_d[i]).collect();
        // M (with the armature) times the acceleration, G, and the drive train's friction.
        let ma = mass_times(t.model, &k.jt, &acc);
        let grav = rnea(t.model, &k.jt, &t.zeros(), &t.zeros(), true);
        let fr = friction(t.model, &k.qd);
        let mg: Vec<Sym> = (0..n).map(|i| ma[i] + grav[i] + fr[i]).collect();
        let v: Vec<Sym> = (0..n).map(|i| k.qd_ref[i] + alpha[i]).collect();
        let cv = coriolis_times(t.model, &k.jt, &k.qd, &v);
        Some((0..n).map(|i| -(c2[i] * z2[i]) - c0[i] * z1[i] + mg[i] + cv[i]).collect())
    }

    fn reference(&self, design: &Design) -> Option<rc::Law> {
        let b = design.backstepping.as_ref()?;
        let v = |x: &[f64]| DVector::from_vec(x.to_vec());
        Some(rc::Law::Backstepping {
            c0: v(&b.c0),
            c1: v(&b.c1),
            c2: v(&b.c2),
            c0_ramp: super::reference_ramp(&b.c0_ramp),
            c1_ramp: super::reference_ramp(&b.c1_ramp),
            c2_ramp: super::reference_ramp(&b.c2_ramp),
        })
    }
}

/// The `[backstepping]` section as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawBackstepping {
    c0: toml::Value,
    c1: toml::Value,
    c2: toml::Value,
    c0_ramp: Option<RawRamp>,
    c1_ramp: Option<RawRamp>,
    c2_ramp: Option<RawRamp>,
}

/// The `[backstepping]` section.
#[derive(Clone, Debug)]
pub struct BacksteppingSpec {
    /// c0 (diagonal).
    pub c0: Vec<f64>,
    /// c1 (diagonal).
    pub c1: Vec<f64>,
    /// c2 (diagonal).
    pub c2: Vec<f64>,
    /// Ramp of c0.
    pub c0_ramp: Option<Ramp>,
    /// Ramp of c1.
    pub c1_ramp: Option<Ramp>,
    /// Ramp of c2.
    pub c2_ramp: Option<Ramp>,
}

/// The backstepping design.
#[derive(Clone, Debug)]
pub struct BacksteppingDesign {
    /// c0.
    pub c0: Vec<f64>,
    /// c1.
    pub c1: Vec<f64>,
    /// c2.
    pub c2: Vec<f64>,
    /// Ramp of c0.
    pub c0_ramp: Option<RampDesign>,
    /// Ramp of c1.
    pub c1_ramp: Option<RampDesign>,
    /// Ramp of c2.
    pub c2_ramp: Option<RampDesign>,
}

/// Checks the `[backstepping]` section for `n` joints.
pub(crate) fn parse(cx: &Ctx<'_>, b: RawBackstepping, n: usize) -> Result<BacksteppingSpec> {
    Ok(BacksteppingSpec {
        c0: cx.gains("backstepping.c0", &b.c0, n, true)?,
        c1: cx.gains("backstepping.c1", &b.c1, n, true)?,
        c2: cx.gains("backstepping.c2", &b.c2, n, true)?,
        c0_ramp: cx.ramp("backstepping.c0_ramp", b.c0_ramp)?,
        c1_ramp: cx.ramp("backstepping.c1_ramp", b.c1_ramp)?,
        c2_ramp: cx.ramp("backstepping.c2_ramp", b.c2_ramp)?,
    })
}

/// The design at sample period `dt`.
pub(crate) fn design(b: &BacksteppingSpec, dt: f64) -> BacksteppingDesign {
    BacksteppingDesign {
        c0: b.c0.clone(),
        c1: b.c1.clone(),
        c2: b.c2.clone(),
        c0_ramp: ramp_design(&b.c0_ramp, dt),
        c1_ramp: ramp_design(&b.c1_ramp, dt),
        c2_ramp: ramp_design(&b.c2_ramp, dt),
    }
}
