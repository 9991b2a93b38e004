//! The fully-actuated (HOFA) feedback with the nonlinear disturbance observer (the seed paper's
//! controller; derivation and discretisation in [`crate::control`]): the feedback design and the
//! `[hofa]` table in [`design`], the observer's design and the `[observer]` table in
//! [`observer`].
//!
//! State: the observer's z, the latest estimate d̂, the joint torque applied over the last
//! sample, and whether the observer runs (`primed`).

pub mod design;
pub mod observer;

use super::{ControlLaw, DesignCx, KernelCx, LawDesign, LawSpec};
use crate::control::common::{Base, SpecText};
use crate::control::plan::{Field, FieldType, Signal};
use crate::control::trace::Tracer;
use crate::derive::{joint_trig, ldlt_solve, ltdl_solve};
use crate::error::Result;
use crate::ir::schedule::{Dim, Function, Param, Shape};
use crate::ir::{Graph, Scalar, Sym};
use crate::model::Model;
use armgen_runtime::reference::control as rc;
use design::{FeedbackDesign, FeedbackSpec};
use nalgebra::{DMatrix, DVector};
use observer::{ObserverDesign, ObserverSpec};
use std::any::Any;
use std::borrow::Cow;
use std::sync::Arc;

/// The HOFA law.
pub struct Hofa;

impl ControlLaw for Hofa {
    fn id(&self) -> &'static str {
        "hofa"
    }

    fn type_name(&self) -> &'static str {
        "Hofa"
    }

    fn label(&self) -> &'static str {
        "HOFA+NDO"
    }

    fn aliases(&self) -> &'static [&'static str] {
        &["hofa+ndo"]
    }

    fn sections(&self) -> &'static [&'static str] {
        &["hofa", "observer"]
    }

    fn by_default(&self) -> bool {
        true
    }

    fn parse(&self, spec: &SpecText<'_>, n: usize) -> Result<Arc<dyn LawSpec>> {
        let feedback = design::parse(&spec.cx, spec.section("hofa")?, n)?;
        let observer = observer::parse(&spec.cx, spec.section("observer")?, n)?;
        Ok(Arc::new(HofaSpec { feedback, observer }))
    }
}

/// The `[hofa]` and `[observer]` tables.
#[derive(Clone, Debug, Default)]
pub struct HofaSpec {
    /// `[hofa]`: the feedback.
    pub feedback: FeedbackSpec,
    /// `[observer]`.
    pub observer: ObserverSpec,
}

impl LawSpec for HofaSpec {
    fn law(&self) -> &'static dyn ControlLaw {
        &Hofa
    }

    fn design(&self, d: &mut DesignCx<'_>) -> Result<Arc<dyn LawDesign>> {
        let (n, dt) = (d.model.dof(), d.base.dt);
        let feedback = design::feedback(&self.feedback, n, dt, d.cx, d.notes)?;
        let observer =
            observer::design(&self.observer, d.model, d.reference, d.robot, dt, d.default_spec, d.cx, d.notes)?;
        Ok(Arc::new(HofaDesign { feedback, observer }))
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The HOFA design: the feedback Ā and the observer.
#[derive(Clone, Debug)]
pub struct HofaDesign {
    /// The feedback ë = Ā [e; ė].
    pub feedback: FeedbackDesign,
    /// The disturbance observer.
    pub observer: ObserverDesign,
}

impl LawDesign for HofaDesign {
    fn law(&self) -> &'static dyn ControlLaw {
        &Hofa
    }

    fn doc(&self) -> String {
        format!(
            "Fully-actuated (HOFA) tracking with a nonlinear disturbance observer: \
             u = B⁻¹ [M(q) (q̈_ref + Ā [e; ė]) + C(q, q̇) q̇ + G(q) − d̂], e = q − q_ref, with \
             Ā = Z F² V⁻¹ computed at generation time (closed-loop error eigenvalues: F's). This is the \
             paper's [K0 K1] = W V⁻¹, W = M Z F² + C Z F, since Z F V⁻¹ = [0 I]. Observer \
             d̂ = z + c m_p q̇, ż = c m_p M⁻¹ (C q̇ + G − u − c m_p q̇ − z) (c = {}, m_p diagonal {:?}), stepped by \
             backward Euler with the torque applied over the last sample.",
            self.observer.c,
            self.observer.mp.diagonal().as_slice()
        )
    }

    fn constants(&self, dt: f64) -> Vec<(&'static str, &'static str, Cow<'_, DMatrix<f64>>)> {
        vec![
            ("hofa.eigenvalues", "Ā = Z F² V⁻¹", Cow::Borrowed(&self.feedback.abar)),
            ("observer.mp", "the observer gain c m_p", Cow::Borrowed(&self.observer.y)),
            ("dt", "dt c m_p", Cow::Owned(&self.observer.y * dt)),
        ]
    }

    fn torque<'g>(&self, k: &mut KernelCx<'_, 'g>) -> Vec<Sym<'g>> {
        let z_f =
            k.field(Field { name: "z", ty: FieldType::Joints, doc: "Observer state z = d̂ − c m_p q̇ (N m)." });
        let d_hat_f =
            k.field(Field { name: "d_hat", ty: FieldType::Joints, doc: "Latest disturbance estimate d̂ (N m)." });
        let u_prev_f = k.field(Field {
            name: "u_prev",
            ty: FieldType::Joints,
            doc: "Joint torque B u applied since the previous step: the observer's input (N m).",
        });
        let primed_f = k.field(Field {
            name: "primed",
            ty: FieldType::Flag,
            doc: "True while the observer runs; false after init and after a rejected step\n(it then restarts from `d_hat`).",
        });
        let z = k.read(z_f, "z", "observer state z = d̂ − c m_p q̇ (N m)");
        let u_prev = k.read(u_prev_f, "u_prev", "joint torque B u applied since the previous step (N m)");
        let d_hold = k.read(d_hat_f, "d_hold", "disturbance estimate to (re)start the observer from (N m)");
        let primed = k.read(primed_f, "primed", "1.0 when the observer runs, 0.0 to start it from d_hold")[0];
        let (t, n) = (&k.t, k.t.n);
        let model = t.model;
        let (jt, qd, x, qddr) = (&k.jt, &k.qd, &k.x, &k.qdd_ref);
        let obs = &self.observer;
        let dt = t.base.dt;
        // With the drive train: M with the armature, and C q̇ + G + τ_f(q̇).
        let mass = t.mass_matrix(jt);
        let nle = t.inverse_dynamics(jt, qd, &t.zeros(), true);
        let p = t.cmul(&obs.y, qd);
        let one = t.lit(1.0);
        // z_base = z when running, d_hold − p when (re)starting (so that d̂ = d_hold).
        let z_base: Vec<Sym> = (0..n).map(|i| primed * z[i] + (one - primed) * (d_hold[i] - p[i])).collect();
        // Backward Euler of ż = L (C q̇ + G − u − p − z), L = Y M⁻¹, at this sample:
        // (M + dt Y) w = C q̇ + G − u_prev − p − z_base, z_next = z_base + dt Y w.
        let rhs: Vec<Sym> = (0..n).map(|i| nle[i] - u_prev[i] - p[i] - z_base[i]).collect();
        let dty = &obs.y * dt;
        let a: Vec<Vec<Sym>> = (0..n)
            .map(|i| {
                (0..n).map(|j| if dty[(i, j)] != 0.0 { mass[i][j] + t.lit(dty[(i, j)]) } else { mass[i][j] }).collect()
            })
            .collect();
        let w = if obs.tree_sparse { ltdl_solve(model, &a, &rhs) } else { ldlt_solve(&a, &rhs) };
        let step = t.cmul(&dty, &w);
        let z_next: Vec<Sym> = (0..n).map(|i| z_base[i] + primed * step[i]).collect();
        let d_hat: Vec<Sym> = (0..n).map(|i| z_next[i] + p[i]).collect();
        // u = M (q̈_ref + Ā x) + C q̇ + G − d̂. The observer already formed M (CRBA) and
        // C q̇ + G (one Newton–Euler pass), so M a + (C q̇ + G) costs n² multiply-adds less the
        // tree's structural zeros — cheaper than a second Newton–Euler pass with acceleration a.
        // The computed-torque law, which needs neither, uses the single pass.
        let fb = t.cmul(&self.feedback.abar, x);
        let acc: Vec<Sym> = (0..n).map(|i| qddr[i] + fb[i]).collect();
        let id: Vec<Sym> = (0..n)
            .map(|i| {
                let mut s = nle[i];
                for (mij, &aj) in mass[i].iter().zip(&acc) {
                    if !mij.is_zero() {
                        s += *mij * aj;
                    }
                }
                s
            })
            .collect();
        let tau: Vec<Sym> = (0..n).map(|i| id[i] - d_hat[i]).collect();
        k.commit("d_hat", "disturbance estimate d̂ (N m)", &d_hat, d_hat_f, "dh");
        k.commit("z_next", "observer state after this step", &z_next, z_f, "zn");
        k.commit_applied_torque(u_prev_f, "ua");
        k.on_commit(primed_f, true);
        k.on_reject(primed_f, false);
        k.expose_estimate(d_hat_f);
        tau
    }

    fn extras(&self, model: &Model, base: &Base, runtime: Option<&[usize]>) -> Vec<Function> {
        vec![split(model, base, &self.feedback.abar, runtime)]
    }

    fn reference(&self) -> Arc<dyn rc::Law> {
        Arc::new(Reference { abar: self.feedback.abar.clone(), y: self.observer.y.clone() })
    }

    fn summary(&self) -> Vec<String> {
        let abar = &self.feedback.abar;
        let n = abar.nrows();
        let mut lines = vec!["hofa: closed-loop error dynamics ë = Ā [e; ė], Ā = Z F² V⁻¹:".to_string()];
        for i in 0..n {
            let mut terms = String::new();
            for (j, v) in (0..2 * n).map(|j| (j, abar[(i, j)])).filter(|(_, v)| *v != 0.0) {
                let var = if j < n { format!("e{j}") } else { format!("ė{}", j - n) };
                let sign = if v < 0.0 { "-" } else { "+" };
                if terms.is_empty() {
                    terms = format!("{}{} {var}", if v < 0.0 { "-" } else { "" }, v.abs());
                } else {
                    terms.push_str(&format!(" {sign} {} {var}", v.abs()));
                }
            }
            lines.push(format!("  ë{i} = {}", if terms.is_empty() { "0".into() } else { terms }));
        }
        lines
    }

    fn velocity_bound(&self) -> Option<&[f64]> {
        Some(&self.observer.max_velocity)
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The reference implementation: u = M(q) (q̈_ref + Ā [e; ė]) + C(q, q̇) q̇ + G(q) − d̂ with dense
/// M, the Christoffel C and an LU solve of the observer's backward-Euler step
/// (M + dt Y) w = C q̇ + G − u_prev − Y q̇ − z, z ← z + dt Y w, d̂ = z + Y q̇.
#[derive(Clone, Debug)]
pub struct Reference {
    /// Ā = Z F² V⁻¹ (n × 2n).
    pub abar: DMatrix<f64>,
    /// Observer gain Y = c m_p (n × n, symmetric positive definite).
    pub y: DMatrix<f64>,
}

impl rc::Law for Reference {
    fn observer_gain(&self) -> Option<&DMatrix<f64>> {
        Some(&self.y)
    }

    fn torque(&self, x: &rc::LawInputs<'_>) -> (DVector<f64>, Option<rc::ObserverUpdate>) {
        let (y, n, st) = (&self.y, x.q.len(), x.state);
        let p = y * x.qd;
        let nle = &x.cor * x.qd + &x.g_f;
        let z = if st.primed {
            let rhs = &nle - &st.u_prev - &p - &st.z;
            let a = &x.mass + y * x.dt;
            let w = a.lu().solve(&rhs).unwrap_or_else(|| DVector::from_element(n, f64::NAN));
            &st.z + y * w * x.dt
        } else {
            &st.d_hat - &p
        };
        let d_hat = &z + &p;
        let acc = x.qdd_ref + &self.abar * &x.x;
        let tau = &x.mass * acc + &x.cor * x.qd + &x.g_f - &d_hat;
        (tau, Some((z, d_hat)))
    }
}

/// The paper's split u = u_c + u_f of the HOFA law on the reference dynamics (joint torques,
/// before B⁻¹ and clipping): u_f = M Ā [e; ė] + C(q, q̇) ė (feedback, the paper's [K0 K1] x) and
/// u_c = M q̈_ref + C(q, q̇) q̇_ref + G − d̂ (feed-forward and compensation).
#[allow(clippy::too_many_arguments)]
pub fn reference_split(
    m: &armgen_runtime::reference::Model,
    abar: &DMatrix<f64>,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    q_ref: &DVector<f64>,
    qd_ref: &DVector<f64>,
    qdd_ref: &DVector<f64>,
    d_hat: &DVector<f64>,
) -> (DVector<f64>, DVector<f64>) {
    let e = q - q_ref;
    let ed = qd - qd_ref;
    let x = DVector::from_iterator(2 * m.dof(), e.iter().chain(ed.iter()).copied());
    let mass = m.mass_matrix(q);
    let cor = m.coriolis_matrix(q, qd);
    let u_f = &mass * (abar * x) + &cor * &ed;
    let u_c = &mass * qdd_ref + &cor * qd_ref + m.gravity_torque(q) + m.friction_torque(qd) - d_hat;
    (u_c, u_f)
}

/// The HOFA law split as the paper's u = u_c + u_f (joint torques, before B⁻¹ and clipping), for
/// logging and plots; not used by the step. With `runtime` (the base parameter columns) the
/// model's parameters are the last input, `theta`.
pub fn split(model: &Model, base: &Base, abar: &DMatrix<f64>, runtime: Option<&[usize]>) -> Function {
    let g = Graph::new();
    let n = model.dof();
    let mut t = Tracer::new(model, base, &g);
    let mut inputs: Vec<(u16, Param)> = Vec::new();
    let mut sig: Vec<Vec<Sym>> = Vec::new();
    for (arg, s) in Signal::ALL.iter().enumerate() {
        sig.push(t.input(arg as u16, n));
        inputs.push((arg as u16, s.param(n)));
    }
    let d_arg = Signal::ALL.len() as u16;
    let d_hat = t.input(d_arg, n);
    inputs.push((
        d_arg,
        Param {
            name: "d_hat".into(),
            shape: Shape::Vector(n),
            dims: vec![Dim::Dof],
            doc: "disturbance estimate d̂ (N m)".into(),
        },
    ));
    if let Some(columns) = runtime {
        let theta = t.input(d_arg + 1, columns.len());
        t.set_theta(columns, &theta);
        inputs.push((d_arg + 1, crate::derive::functions::theta_param(columns.len())));
    }
    let (q, qd, qr, qdr, qddr) = (&sig[0], &sig[1], &sig[2], &sig[3], &sig[4]);
    let jt = joint_trig(model, q);
    let x = t.error_state(q, qd, qr, qdr);
    let ced = t.coriolis_times(&jt, qd, &x[n..]);
    let fb = t.cmul(abar, &x);
    let m_fb = t.mass_times(&jt, &fb);
    let u_f: Vec<Sym> = (0..n).map(|i| m_fb[i] + ced[i]).collect();
    let id = t.inverse_dynamics(&jt, qd, qddr, true);
    let u_c: Vec<Sym> = (0..n).map(|i| id[i] - ced[i] - d_hat[i]).collect();
    let vec = |name: &str, doc: &str| Param {
        name: name.into(),
        shape: Shape::Vector(n),
        dims: vec![Dim::Dof],
        doc: doc.into(),
    };
    let ids = |v: &[Sym<'_>]| v.iter().map(|s| s.id()).collect();
    Function::build(
        &g,
        "split",
        "The HOFA law as the paper's u = u_c + u_f, for logging: u_f = M(q) Ā [e; ė] + C(q, q̇) ė = [K0 K1] x, \
         u_c = M(q) q̈_ref + C(q, q̇) q̇_ref + G(q) − d̂; u_c + u_f is the law's joint torque before B⁻¹ and clipping.",
        inputs,
        vec![
            (vec("u_c", "u_c = M q̈_ref + C(q, q̇) q̇_ref + G − d̂ (feed-forward and compensation, N m)"), ids(&u_c)),
            (vec("u_f", "u_f = M Ā [e; ė] + C(q, q̇) ė (state feedback, N m)"), ids(&u_f)),
        ],
    )
}
