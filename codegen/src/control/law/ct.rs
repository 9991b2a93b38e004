//! Computed torque without observer: u = B⁻¹ [M(q) (q̈_ref + Ā_ct [e; ė]) + C(q, q̇) q̇ + G(q)], one
//! recursive Newton–Euler pass with acceleration q̈_ref + Ā_ct x. Ā_ct = −[Kp Kd] from the
//! `[computed_torque]` section, or HOFA's Ā without one (HOFA minus the observer). Optional gain
//! ramps `kp_ramp`, `kd_ramp` (as PD's) scale the Kp and Kd blocks; no other state.

use super::{ControlLaw, KernelCx};
use crate::control::design::{closed_loop, complex_eigs, fmt_c, lt, spectral_radius, zoh_matrix};
use crate::control::design::{ramp_design, Design, RampDesign};
use crate::control::spec::{Ctx, Ramp, RawRamp};
use crate::derive::inverse_dynamics;
use crate::error::Result;
use crate::ir::Sym;
use armgen_runtime::reference::control as rc;
use nalgebra::DMatrix;
use serde::Deserialize;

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
        let ct = &design.ct;
        let ramps = super::ramp_doc(&[("Kp", ct.kp_ramp), ("Kd", ct.kd_ramp)]);
        format!(
            "Computed torque without observer: u = B⁻¹ [M(q) (q̈_ref − Kp{} e − Kd{} ė) + C(q, q̇) q̇ + G(q)]{}{ramps}.",
            if ct.kp_ramp.is_some() { "(t)" } else { "" },
            if ct.kd_ramp.is_some() { "(t)" } else { "" },
            if ct.from_hofa { ", with [−Kp −Kd] = the HOFA design's Ā (HOFA minus the observer)" } else { "" }
        )
    }

    fn ramp_slots(&self, design: &Design) -> Vec<(&'static str, Option<RampDesign>)> {
        vec![("kp", design.ct.kp_ramp), ("kd", design.ct.kd_ramp)]
    }

    fn derived_numbers(&self, design: &Design) -> Vec<(String, String, f64)> {
        let (a, n) = (&design.ct.abar, design.dof);
        let largest = |cols: std::ops::Range<usize>| {
            cols.flat_map(|j| a.column(j).iter().map(|x| x.abs()).collect::<Vec<_>>()).fold(0.0, f64::max)
        };
        vec![
            (
                "computed_torque.kp".into(),
                "the largest Kp entry times its largest ramp factor".into(),
                largest(0..n) * super::max_factor(&design.ct.kp_ramp),
            ),
            (
                "computed_torque.kd".into(),
                "the largest Kd entry times its largest ramp factor".into(),
                largest(n..2 * n) * super::max_factor(&design.ct.kd_ramp),
            ),
        ]
    }

    fn torque<'g>(&self, k: &mut KernelCx<'_, 'g>) -> Option<Vec<Sym<'g>>> {
        let t = &k.t;
        let (abar, n) = (&t.design.ct.abar, t.n);
        let fb = if t.design.ct.kp_ramp.is_none() && t.design.ct.kd_ramp.is_none() {
            t.cmul(abar, &k.x)
        } else {
            // Ā_ct x = −Kp e − Kd ė with each block scaled by its ramp factor.
            let f = k.gain_factors();
            let fp = t.cmul(&abar.columns(0, n).into_owned(), &k.x[..n]);
            let fd = t.cmul(&abar.columns(n, n).into_owned(), &k.x[n..]);
            (0..n).map(|i| f[0] * fp[i] + f[1] * fd[i]).collect()
        };
        let acc: Vec<Sym> = (0..t.n).map(|i| k.qdd_ref[i] + fb[i]).collect();
        Some(inverse_dynamics(t.model, &k.jt, &k.qd, &acc, true))
    }

    fn reference(&self, design: &Design) -> Option<rc::Law> {
        Some(rc::Law::ComputedTorque {
            abar: design.ct.abar.clone(),
            kp_ramp: super::reference_ramp(&design.ct.kp_ramp),
            kd_ramp: super::reference_ramp(&design.ct.kd_ramp),
        })
    }
}

/// The `[computed_torque]` section as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCt {
    kp: toml::Value,
    kd: toml::Value,
    kp_ramp: Option<RawRamp>,
    kd_ramp: Option<RawRamp>,
}

/// The `[computed_torque]` section.
#[derive(Clone, Debug)]
pub struct CtSpec {
    /// Kp (n × n).
    pub kp: DMatrix<f64>,
    /// Kd (n × n).
    pub kd: DMatrix<f64>,
    /// Ramp of Kp.
    pub kp_ramp: Option<Ramp>,
    /// Ramp of Kd.
    pub kd_ramp: Option<Ramp>,
}

/// The computed-torque design.
#[derive(Clone, Debug)]
pub struct CtDesign {
    /// Ā_ct = −[Kp Kd] (n × 2n).
    pub abar: DMatrix<f64>,
    /// True when the gains are HOFA's Ā (no `[computed_torque]` section).
    pub from_hofa: bool,
    /// Ramp of the Kp block.
    pub kp_ramp: Option<RampDesign>,
    /// Ramp of the Kd block.
    pub kd_ramp: Option<RampDesign>,
}

/// Checks the `[computed_torque]` section for `n` joints.
pub(crate) fn parse(cx: &Ctx<'_>, ct: RawCt, n: usize) -> Result<CtSpec> {
    Ok(CtSpec {
        kp: cx.matrix("computed_torque.kp", &ct.kp, n, n, true)?.0,
        kd: cx.matrix("computed_torque.kd", &ct.kd, n, n, true)?.0,
        kp_ramp: cx.ramp("computed_torque.kp_ramp", ct.kp_ramp)?,
        kd_ramp: cx.ramp("computed_torque.kd_ramp", ct.kd_ramp)?,
    })
}

/// The design: HOFA's Ā without a section; else −[Kp Kd], checked Hurwitz and stable when
/// sampled at `dt`.
pub(crate) fn design(spec: Option<&CtSpec>, hofa_abar: &DMatrix<f64>, dt: f64, cx: &Ctx<'_>) -> Result<CtDesign> {
    let Some(CtSpec { kp, kd, kp_ramp, kd_ramp }) = spec else {
        return Ok(CtDesign { abar: hofa_abar.clone(), from_hofa: true, kp_ramp: None, kd_ramp: None });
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
    Ok(CtDesign { abar: a, from_hofa: false, kp_ramp: ramp_design(kp_ramp, dt), kd_ramp: ramp_design(kd_ramp, dt) })
}
