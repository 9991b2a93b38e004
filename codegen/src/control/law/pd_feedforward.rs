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
        let ma = t.mass_times(&k.jt, &k.qdd_ref);
        let grav = t.rnea(&k.jt, &t.zeros(), &t.zeros(), true);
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

#[cfg(test)]
mod tests {
    //! The law against independent references: the generated kernel against the reference
    //! implementation (`check --controller`), the command at zero error against the numeric
    //! reference's inverse dynamics, the emitted C under the strict flags, and the closed loop:
    //! on the exact model the feed-forward removes the tracking error PD with the same gains
    //! keeps.
    use crate::control::run::Stepper;
    use crate::control::Kind;
    use nalgebra::DVector;
    use std::path::{Path, PathBuf};

    const SPEC: &str = "dt = 0.001\ntorque_limits = false\nlaws = [\"pd\", \"pd_ff\"]\n\
        [pd]\nkp = [400.0, 400.0]\nkd = [40.0, 40.0]\ngravity_compensation = true\n\
        [pd_feedforward]\nkp = [400.0, 400.0]\nkd = [40.0, 40.0]\nkd_ramp = { a = 0.5, b = 0.5, rho = 0.1 }\n";

    fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    fn generate(dir: &Path) -> crate::generate::Output {
        let spec = dir.join("pd_ff.control.toml");
        std::fs::write(&spec, SPEC).unwrap();
        let mut gen = crate::Config::new(root().join("urdf/planar2.urdf"));
        gen.controller(&spec).langs(&[crate::Lang::C, crate::Lang::Rust]);
        gen.generate().unwrap()
    }

    fn reference_of(out: &crate::generate::Output) -> armgen_runtime::reference::Model {
        out.robot.reference().unwrap()
    }

    #[test]
    fn kernel_matches_reference_and_inverse_dynamics() {
        let dir = tempfile::tempdir().unwrap();
        let out = generate(dir.path());
        let design = out.design.as_ref().unwrap();
        let kinds: Vec<&str> = design.laws.iter().map(|l| l.kind.id()).collect();
        assert_eq!(kinds, ["pd", "pd_ff"], "`laws` designs exactly the listed laws");
        // The traced kernel against the reference implementation, ramps and states random.
        let report = crate::check::control::check(&out, 300).unwrap();
        let row = report.rows.iter().find(|r| r.name.starts_with("pd_ff ")).expect("a pd_ff row");
        assert!(report.passed(), "{report}");
        assert!(row.max_rel.is_finite(), "{report}");
        // At zero tracking error the command is M(q) q̈_ref + G(q): the numeric reference's
        // inverse dynamics at zero velocity (its own recursion, not the traced one).
        let unit = out.control.as_ref().unwrap();
        let law = unit.laws.iter().find(|l| l.kind == Kind::of("pd_ff").unwrap()).unwrap();
        let reference = reference_of(&out);
        for (q, qdd) in [([0.3, -0.7], [1.0, -2.0]), ([-1.2, 2.0], [-3.0, 0.5])] {
            let mut s = Stepper::new(unit, law);
            let (tau, _) = s.step(&q, &[0.0; 2], &q, &[0.0; 2], &qdd);
            let (qv, zero, a) = (DVector::from_row_slice(&q), DVector::zeros(2), DVector::from_row_slice(&qdd));
            let want = reference.inverse_dynamics(&qv, &zero, &a);
            for i in 0..2 {
                let err = (tau[i] - want[i]).abs() / want[i].abs().max(1.0);
                assert!(err < 1e-12, "joint {i}: {} vs {} (q = {q:?}, q̈ = {qdd:?})", tau[i], want[i]);
            }
        }
    }

    #[test]
    fn c_compiles_strictly() {
        let dir = tempfile::tempdir().unwrap();
        let out = generate(dir.path());
        out.write(dir.path()).unwrap();
        let c = dir.path().join("planar2_control.c");
        assert!(std::fs::read_to_string(&c).unwrap().contains("planar2_pd_ff_step("));
        let status = std::process::Command::new("cc")
            .args(["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-c", "-o"])
            .arg(dir.path().join("control.o"))
            .arg("-I")
            .arg(dir.path())
            .arg(&c)
            .status()
            .expect("run cc");
        assert!(status.success(), "the generated controller C does not compile under the strict flags");
    }

    /// On the exact model, tracking q_ref = 0.5 sin(2πt) from rest at q_ref(0): PD + G leaves an
    /// error of the order of M q̈_ref / Kp, the feed-forward leaves the Coriolis term only.
    #[test]
    fn feedforward_tracks_better_than_pd() {
        let dir = tempfile::tempdir().unwrap();
        let out = generate(dir.path());
        let unit = out.control.as_ref().unwrap();
        let reference = reference_of(&out);
        let rms = |id: &str| {
            let law = unit.laws.iter().find(|l| l.kind == Kind::of(id).unwrap()).unwrap();
            let mut s = Stepper::new(unit, law);
            let w = 2.0 * std::f64::consts::PI;
            let (mut q, mut qd) = (DVector::zeros(2), DVector::from_element(2, 0.5 * w));
            let (dt, sub) = (1e-3, 10);
            let mut sum = 0.0;
            for k in 0..2000 {
                let t = k as f64 * dt;
                let r = [0.5 * (w * t).sin(); 2];
                let rd = [0.5 * w * (w * t).cos(); 2];
                let rdd = [-0.5 * w * w * (w * t).sin(); 2];
                let (tau, _) = s.step(q.as_slice(), qd.as_slice(), &r, &rd, &rdd);
                let tau = DVector::from_vec(tau);
                for _ in 0..sub {
                    let qdd = reference.forward_dynamics(&q, &qd, &tau);
                    qd += qdd * (dt / sub as f64);
                    q += &qd * (dt / sub as f64);
                }
                sum += (q[0] - r[0]).powi(2) + (q[1] - r[1]).powi(2);
            }
            (sum / 2000.0).sqrt()
        };
        let (pd, ff) = (rms("pd"), rms("pd_ff"));
        println!("rms tracking error: PD + G {pd:.3e} rad, PD + G + FF {ff:.3e} rad");
        assert!(ff.is_finite() && pd.is_finite(), "{pd} {ff}");
        assert!(ff < 0.5 * pd, "the feed-forward should at least halve the error: PD {pd:.3e}, FF {ff:.3e}");
    }
}
