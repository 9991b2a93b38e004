//! The seed's backstepping baseline: z1 = e, α = −c1 z1, z2 = ė − α, α̇ = −c1 (z2 − c1 z1),
//! u = B⁻¹ [−c2 z2 − c0 z1 + M(q) (q̈_ref + α̇) + C(q, q̇) (q̇_ref + α) + G(q)], with optional gain
//! ramps on c0, c1, c2. No state besides the ramps. Spec table `[backstepping]`: `c0`, `c1`,
//! `c2` (diagonal, > 0) and optional `c0_ramp`, `c1_ramp`, `c2_ramp`.

use super::{ControlLaw, DesignCx, KernelCx, LawDesign, LawSpec};
use crate::control::common::{ramp_design, Ramp, RampDesign, RawRamp, SpecText};
use crate::error::Result;
use crate::ir::Sym;
use armgen_runtime::reference::control as rc;
use nalgebra::DVector;
use serde::Deserialize;
use std::any::Any;
use std::sync::Arc;

/// The backstepping law.
pub struct Backstepping;

impl ControlLaw for Backstepping {
    fn id(&self) -> &'static str {
        "backstepping"
    }

    fn type_name(&self) -> &'static str {
        "Backstepping"
    }

    fn label(&self) -> &'static str {
        "backstepping"
    }

    fn aliases(&self) -> &'static [&'static str] {
        &["bs"]
    }

    fn sections(&self) -> &'static [&'static str] {
        &["backstepping"]
    }

    fn parse(&self, spec: &SpecText<'_>, n: usize) -> Result<Arc<dyn LawSpec>> {
        let cx = &spec.cx;
        let Some(b) = spec.section::<RawBackstepping>("backstepping")? else {
            return Err(cx.err(
                "backstepping",
                "the law is listed in `laws` but the spec has no [backstepping] table",
                "add [backstepping] c0, c1, c2",
            ));
        };
        Ok(Arc::new(BacksteppingSpec {
            c0: cx.gains("backstepping.c0", &b.c0, n, true)?,
            c1: cx.gains("backstepping.c1", &b.c1, n, true)?,
            c2: cx.gains("backstepping.c2", &b.c2, n, true)?,
            c0_ramp: cx.ramp("backstepping.c0_ramp", b.c0_ramp)?,
            c1_ramp: cx.ramp("backstepping.c1_ramp", b.c1_ramp)?,
            c2_ramp: cx.ramp("backstepping.c2_ramp", b.c2_ramp)?,
        }))
    }
}

/// The `[backstepping]` table as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBackstepping {
    c0: toml::Value,
    c1: toml::Value,
    c2: toml::Value,
    c0_ramp: Option<RawRamp>,
    c1_ramp: Option<RawRamp>,
    c2_ramp: Option<RawRamp>,
}

/// The `[backstepping]` table.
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

impl LawSpec for BacksteppingSpec {
    fn law(&self) -> &'static dyn ControlLaw {
        &Backstepping
    }

    fn design(&self, d: &mut DesignCx<'_>) -> Result<Arc<dyn LawDesign>> {
        let dt = d.base.dt;
        Ok(Arc::new(BacksteppingDesign {
            c0: self.c0.clone(),
            c1: self.c1.clone(),
            c2: self.c2.clone(),
            c0_ramp: ramp_design(&self.c0_ramp, dt),
            c1_ramp: ramp_design(&self.c1_ramp, dt),
            c2_ramp: ramp_design(&self.c2_ramp, dt),
        }))
    }

    /// c0 × α², c1 × α, c2 × α: z1 decays at c1, z2 at c2/M, and c0 couples the two as a
    /// squared rate.
    fn scaled(&self, alpha: f64) -> Option<(Arc<dyn LawSpec>, &'static str)> {
        let mut s = self.clone();
        s.c0.iter_mut().for_each(|k| *k *= alpha * alpha);
        s.c1.iter_mut().for_each(|k| *k *= alpha);
        s.c2.iter_mut().for_each(|k| *k *= alpha);
        Some((Arc::new(s), "c0 × α², c1 × α, c2 × α"))
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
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

impl LawDesign for BacksteppingDesign {
    fn law(&self) -> &'static dyn ControlLaw {
        &Backstepping
    }

    fn doc(&self) -> String {
        format!(
            "Backstepping (the seed's law): z1 = e, α = −c1 z1, z2 = ė − α, α̇ = −c1 (z2 − c1 z1), \
             u = B⁻¹ [−c2 z2 − c0 z1 + M(q) (q̈_ref + α̇) + C(q, q̇) (q̇_ref + α) + G(q)], c0 = {:?}, c1 = {:?}, \
             c2 = {:?}{}.",
            self.c0,
            self.c1,
            self.c2,
            super::ramp_doc(&self.ramp_slots())
        )
    }

    fn ramp_slots(&self) -> Vec<(&'static str, Option<RampDesign>)> {
        vec![("c0", self.c0_ramp), ("c1", self.c1_ramp), ("c2", self.c2_ramp)]
    }

    fn derived_numbers(&self) -> Vec<(String, String, f64)> {
        let mut v = super::ramped("backstepping.c0", &self.c0, &self.c0_ramp, 1);
        v.extend(super::ramped("backstepping.c1", &self.c1, &self.c1_ramp, 2)); // α̇ has c1²
        v.extend(super::ramped("backstepping.c2", &self.c2, &self.c2_ramp, 1));
        v
    }

    fn torque<'g>(&self, k: &mut KernelCx<'_, 'g>) -> Vec<Sym<'g>> {
        let f = k.gain_factors();
        let (t, n, x) = (&k.t, k.t.n, &k.x);
        let c0: Vec<Sym> = self.c0.iter().map(|&c| t.lit(c) * f[0]).collect();
        let c1: Vec<Sym> = self.c1.iter().map(|&c| t.lit(c) * f[1]).collect();
        let c2: Vec<Sym> = self.c2.iter().map(|&c| t.lit(c) * f[2]).collect();
        let z1 = &x[..n];
        let alpha: Vec<Sym> = (0..n).map(|i| -(c1[i] * z1[i])).collect();
        let z2: Vec<Sym> = (0..n).map(|i| x[n + i] - alpha[i]).collect();
        let alpha_d: Vec<Sym> = (0..n).map(|i| -(c1[i] * (z2[i] - c1[i] * z1[i]))).collect();
        // M (q̈_ref + α̇) + G in one pass at zero velocity; C(q, q̇)(q̇_ref + α) by polarisation.
        let acc: Vec<Sym> = (0..n).map(|i| k.qdd_ref[i] + alpha_d[i]).collect();
        // M (with the armature) times the acceleration, G, and the drive train's friction.
        let ma = t.mass_times(&k.jt, &acc);
        let grav = t.rnea(&k.jt, &t.zeros(), &t.zeros(), true);
        let fr = t.friction(&k.qd);
        let mg: Vec<Sym> = (0..n).map(|i| ma[i] + grav[i] + fr[i]).collect();
        let v: Vec<Sym> = (0..n).map(|i| k.qd_ref[i] + alpha[i]).collect();
        let cv = t.coriolis_times(&k.jt, &k.qd, &v);
        (0..n).map(|i| -(c2[i] * z2[i]) - c0[i] * z1[i] + mg[i] + cv[i]).collect()
    }

    fn reference(&self) -> Arc<dyn rc::Law> {
        let v = |x: &[f64]| DVector::from_vec(x.to_vec());
        Arc::new(Reference {
            c0: v(&self.c0),
            c1: v(&self.c1),
            c2: v(&self.c2),
            c0_ramp: super::reference_ramp(&self.c0_ramp),
            c1_ramp: super::reference_ramp(&self.c1_ramp),
            c2_ramp: super::reference_ramp(&self.c2_ramp),
        })
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The reference implementation: z1 = e, α = −c1 z1, z2 = ė − α, α̇ = −c1 (z2 − c1 z1),
/// u = −c2 z2 − c0 z1 + M (q̈_ref + α̇) + C(q, q̇) (q̇_ref + α) + G (+ friction), with dense M
/// and the Christoffel C of the reference dynamics.
#[derive(Clone, Debug)]
pub struct Reference {
    /// c0 (diagonal).
    pub c0: DVector<f64>,
    /// c1 (diagonal).
    pub c1: DVector<f64>,
    /// c2 (diagonal).
    pub c2: DVector<f64>,
    /// Ramp of c0.
    pub c0_ramp: Option<rc::Ramp>,
    /// Ramp of c1.
    pub c1_ramp: Option<rc::Ramp>,
    /// Ramp of c2.
    pub c2_ramp: Option<rc::Ramp>,
}

impl rc::Law for Reference {
    fn ramps(&self) -> Vec<rc::Ramp> {
        [self.c0_ramp, self.c1_ramp, self.c2_ramp].into_iter().flatten().collect()
    }

    fn torque(&self, x: &rc::LawInputs<'_>) -> (DVector<f64>, Option<rc::ObserverUpdate>) {
        let f = x.factors(&[self.c0_ramp, self.c1_ramp, self.c2_ramp]);
        let (c0, c1, c2) = (&self.c0 * f[0], &self.c1 * f[1], &self.c2 * f[2]);
        let z1 = x.e.clone();
        let alpha = -c1.component_mul(&z1);
        let z2 = &x.ed - &alpha;
        let alpha_d = -c1.component_mul(&(&z2 - c1.component_mul(&z1)));
        let tau = -c2.component_mul(&z2) - c0.component_mul(&z1)
            + &x.mass * (x.qdd_ref + alpha_d)
            + &x.cor * (x.qd_ref + alpha)
            + &x.g_f;
        (tau, None)
    }
}
