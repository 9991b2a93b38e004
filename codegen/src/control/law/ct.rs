//! Computed torque without observer: u = B⁻¹ [M(q) (q̈_ref + Ā_ct [e; ė]) + C(q, q̇) q̇ + G(q)], one
//! recursive Newton–Euler pass with acceleration q̈_ref + Ā_ct x. Ā_ct = −[Kp Kd] from the
//! `[computed_torque]` table (`kp`, `kd`: n × n or diagonal lists), or HOFA's Ā without one
//! (HOFA minus the observer). Optional gain ramps `kp_ramp`, `kd_ramp` (as PD's) scale the Kp
//! and Kd blocks; no other state.

use super::hofa::{design::feedback, HofaSpec};
use super::{ControlLaw, DesignCx, KernelCx, LawDesign, LawSpec};
use crate::control::common::{closed_loop, complex_eigs, fmt_c, lt, ramp_design, spectral_radius, zoh_matrix};
use crate::control::common::{Ramp, RampDesign, RawRamp, SpecText};
use crate::error::Result;
use crate::ir::Sym;
use armgen_runtime::compare::max_abs_of;
use armgen_runtime::reference::control as rc;
use nalgebra::{DMatrix, DVector};
use serde::Deserialize;
use std::any::Any;
use std::borrow::Cow;
use std::sync::Arc;

/// The computed-torque law.
pub struct Ct;

impl ControlLaw for Ct {
    fn id(&self) -> &'static str {
        "ct"
    }

    fn type_name(&self) -> &'static str {
        "Ct"
    }

    fn label(&self) -> &'static str {
        "computed torque"
    }

    fn aliases(&self) -> &'static [&'static str] {
        &["computed-torque", "computed_torque"]
    }

    fn sections(&self) -> &'static [&'static str] {
        &["computed_torque"]
    }

    fn by_default(&self) -> bool {
        true
    }

    fn parse(&self, spec: &SpecText<'_>, n: usize) -> Result<Arc<dyn LawSpec>> {
        let cx = &spec.cx;
        let gains = match spec.section::<RawCt>("computed_torque")? {
            None => None,
            Some(ct) => Some(CtGains {
                kp: cx.matrix("computed_torque.kp", &ct.kp, n, n, true)?.0,
                kd: cx.matrix("computed_torque.kd", &ct.kd, n, n, true)?.0,
                kp_ramp: cx.ramp("computed_torque.kp_ramp", ct.kp_ramp)?,
                kd_ramp: cx.ramp("computed_torque.kd_ramp", ct.kd_ramp)?,
            }),
        };
        Ok(Arc::new(CtSpec { gains }))
    }
}

/// The `[computed_torque]` table as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCt {
    kp: toml::Value,
    kd: toml::Value,
    kp_ramp: Option<RawRamp>,
    kd_ramp: Option<RawRamp>,
}

/// The computed-torque spec: the `[computed_torque]` table, or HOFA's Ā without one.
#[derive(Clone, Debug)]
pub struct CtSpec {
    /// The table's gains (`None`: HOFA's Ā).
    pub gains: Option<CtGains>,
}

/// The `[computed_torque]` table.
#[derive(Clone, Debug)]
pub struct CtGains {
    /// Kp (n × n).
    pub kp: DMatrix<f64>,
    /// Kd (n × n).
    pub kd: DMatrix<f64>,
    /// Ramp of Kp.
    pub kp_ramp: Option<Ramp>,
    /// Ramp of Kd.
    pub kd_ramp: Option<Ramp>,
}

impl LawSpec for CtSpec {
    fn law(&self) -> &'static dyn ControlLaw {
        &Ct
    }

    /// HOFA's Ā without a table (designed from the spec's `[hofa]` table, its notes left to
    /// HOFA); else −[Kp Kd], checked Hurwitz and stable when sampled at dt.
    fn design(&self, d: &mut DesignCx<'_>) -> Result<Arc<dyn LawDesign>> {
        let dt = d.base.dt;
        let cx = d.cx;
        let Some(CtGains { kp, kd, kp_ramp, kd_ramp }) = &self.gains else {
            let hofa = d.spec::<HofaSpec>().cloned().unwrap_or_default();
            let abar = feedback(&hofa.feedback, d.model.dof(), dt, cx, &mut Vec::new())?.abar;
            return Ok(Arc::new(CtDesign { abar, from_hofa: true, kp_ramp: None, kd_ramp: None }));
        };
        let n = kp.nrows();
        let mut a = DMatrix::zeros(n, 2 * n);
        a.view_mut((0, 0), (n, n)).copy_from(&(-kp));
        a.view_mut((0, n), (n, n)).copy_from(&(-kd));
        let eig = complex_eigs(&closed_loop(&a));
        if let Some(bad) = eig.iter().find(|l| !lt(l.re, 0.0)) {
            return Err(cx.err(
                "computed_torque.kp",
                format!(
                    "the error dynamics ë = −Kp e − Kd ė have the eigenvalue {} (not in the open left half plane)",
                    fmt_c(*bad)
                ),
                "give positive definite Kp and Kd (e.g. Kp = ω², Kd = 2ω per joint)",
            ));
        }
        let rho = spectral_radius(&zoh_matrix(&a, dt));
        if !lt(rho, 1.0) {
            return Err(cx.err(
                "computed_torque.kd",
                format!("the sampled loop at dt = {dt} s is unstable (spectral radius {rho:.6})"),
                "lower the gains or the sample period dt",
            ));
        }
        Ok(Arc::new(CtDesign {
            abar: a,
            from_hofa: false,
            kp_ramp: ramp_design(kp_ramp, dt),
            kd_ramp: ramp_design(kd_ramp, dt),
        }))
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The computed-torque design.
#[derive(Clone, Debug)]
pub struct CtDesign {
    /// Ā_ct = −[Kp Kd] (n × 2n).
    pub abar: DMatrix<f64>,
    /// True when the gains are HOFA's Ā (no `[computed_torque]` table).
    pub from_hofa: bool,
    /// Ramp of the Kp block.
    pub kp_ramp: Option<RampDesign>,
    /// Ramp of the Kd block.
    pub kd_ramp: Option<RampDesign>,
}

impl LawDesign for CtDesign {
    fn law(&self) -> &'static dyn ControlLaw {
        &Ct
    }

    fn doc(&self) -> String {
        let ramps = super::ramp_doc(&[("Kp", self.kp_ramp), ("Kd", self.kd_ramp)]);
        format!(
            "Computed torque without observer: u = B⁻¹ [M(q) (q̈_ref − Kp{} e − Kd{} ė) + C(q, q̇) q̇ + G(q)]{}{ramps}.",
            if self.kp_ramp.is_some() { "(t)" } else { "" },
            if self.kd_ramp.is_some() { "(t)" } else { "" },
            if self.from_hofa { ", with [−Kp −Kd] = the HOFA design's Ā (HOFA minus the observer)" } else { "" }
        )
    }

    fn ramp_slots(&self) -> Vec<(&'static str, Option<RampDesign>)> {
        vec![("kp", self.kp_ramp), ("kd", self.kd_ramp)]
    }

    fn derived_numbers(&self) -> Vec<(String, String, f64)> {
        let (a, n) = (&self.abar, self.abar.nrows());
        let largest = |cols: std::ops::Range<usize>| {
            max_abs_of(cols.flat_map(|j| a.column(j).iter().copied().collect::<Vec<_>>()))
        };
        vec![
            (
                "computed_torque.kp".into(),
                "the largest Kp entry times its largest ramp factor".into(),
                largest(0..n) * super::max_factor(&self.kp_ramp),
            ),
            (
                "computed_torque.kd".into(),
                "the largest Kd entry times its largest ramp factor".into(),
                largest(n..2 * n) * super::max_factor(&self.kd_ramp),
            ),
        ]
    }

    fn constants(&self, _dt: f64) -> Vec<(&'static str, &'static str, Cow<'_, DMatrix<f64>>)> {
        vec![("computed_torque.kp", "the computed-torque gains", Cow::Borrowed(&self.abar))]
    }

    fn torque<'g>(&self, k: &mut KernelCx<'_, 'g>) -> Vec<Sym<'g>> {
        let t = &k.t;
        let (abar, n) = (&self.abar, t.n);
        let fb = if self.kp_ramp.is_none() && self.kd_ramp.is_none() {
            t.cmul(abar, &k.x)
        } else {
            // Ā_ct x = −Kp e − Kd ė with each block scaled by its ramp factor.
            let f = k.gain_factors();
            let fp = t.cmul(&abar.columns(0, n).into_owned(), &k.x[..n]);
            let fd = t.cmul(&abar.columns(n, n).into_owned(), &k.x[n..]);
            (0..n).map(|i| f[0] * fp[i] + f[1] * fd[i]).collect()
        };
        let acc: Vec<Sym> = (0..t.n).map(|i| k.qdd_ref[i] + fb[i]).collect();
        t.inverse_dynamics(&k.jt, &k.qd, &acc, true)
    }

    fn reference(&self) -> Arc<dyn rc::Law> {
        Arc::new(Reference {
            abar: self.abar.clone(),
            kp_ramp: super::reference_ramp(&self.kp_ramp),
            kd_ramp: super::reference_ramp(&self.kd_ramp),
        })
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The reference implementation: u = M(q) (q̈_ref + Ā [e; ė]) + C(q, q̇) q̇ + G(q) with dense M and
/// the Christoffel C, the Kp and Kd blocks of Ā scaled by their ramps.
#[derive(Clone, Debug)]
pub struct Reference {
    /// Ā = −[Kp Kd] (n × 2n).
    pub abar: DMatrix<f64>,
    /// Ramp of the Kp block (columns 0..n of Ā).
    pub kp_ramp: Option<rc::Ramp>,
    /// Ramp of the Kd block (columns n..2n of Ā).
    pub kd_ramp: Option<rc::Ramp>,
}

impl rc::Law for Reference {
    fn ramps(&self) -> Vec<rc::Ramp> {
        [self.kp_ramp, self.kd_ramp].into_iter().flatten().collect()
    }

    fn torque(&self, x: &rc::LawInputs<'_>) -> (DVector<f64>, Option<rc::ObserverUpdate>) {
        let n = x.q.len();
        let f = x.factors(&[self.kp_ramp, self.kd_ramp]);
        let fb = self.abar.columns(0, n) * &x.e * f[0] + self.abar.columns(n, n) * &x.ed * f[1];
        let acc = x.qdd_ref + fb;
        (&x.mass * acc + &x.cor * x.qd + &x.g_f, None)
    }
}
