//! The fully-actuated (HOFA) feedback with the nonlinear disturbance observer (the seed paper's
//! controller; derivation and discretisation in [`crate::control`]).
//!
//! State: the observer's z, the latest estimate d̂, the joint torque applied over the last
//! sample, and whether the observer runs (`primed`).

use super::{ControlLaw, KernelCx};
use crate::control::design::Design;
use crate::control::plan::{Field, FieldType, Signal};
use crate::control::trace::Tracer;
use crate::derive::{coriolis_times, inverse_dynamics, joint_trig, ldlt_solve, ltdl_solve, mass_matrix, mass_times};
use crate::ir::schedule::{Function, Param, Shape};
use crate::ir::{Graph, Scalar, Sym};
use crate::model::Model;
use armgen_runtime::reference::control as rc;

/// The HOFA law.
pub struct Hofa;

impl ControlLaw for Hofa {
    fn id(&self) -> &'static str {
        "hofa"
    }

    fn type_name(&self) -> &'static str {
        "Hofa"
    }

    fn spec_key(&self) -> &'static str {
        "hofa"
    }

    fn designed(&self, _design: &Design) -> bool {
        true
    }

    fn doc(&self, design: &Design) -> String {
        format!(
            "Fully-actuated (HOFA) tracking with a nonlinear disturbance observer: \
             u = B⁻¹ [M(q) (q̈_ref + Ā [e; ė]) + C(q, q̇) q̇ + G(q) − d̂], e = q − q_ref, with \
             Ā = Z F² V⁻¹ computed at generation time (closed-loop error eigenvalues: F's). This is the \
             paper's [K0 K1] = W V⁻¹, W = M Z F² + C Z F, since Z F V⁻¹ = [0 I]. Observer \
             d̂ = z + c m_p q̇, ż = c m_p M⁻¹ (C q̇ + G − u − c m_p q̇ − z) (c = {}, m_p diagonal {:?}), stepped by \
             backward Euler with the torque applied over the last sample.",
            design.observer.c,
            design.observer.mp.diagonal().as_slice()
        )
    }

    fn torque<'g>(&self, k: &mut KernelCx<'_, 'g>) -> Option<Vec<Sym<'g>>> {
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
        let (model, design) = (t.model, t.design);
        let (jt, qd, x, qddr) = (&k.jt, &k.qd, &k.x, &k.qdd_ref);
        let obs = &design.observer;
        let dt = design.dt;
        // With the drive train: M with the armature, and C q̇ + G + τ_f(q̇).
        let mass = mass_matrix(model, jt);
        let nle = inverse_dynamics(model, jt, qd, &t.zeros(), true);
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
        let fb = t.cmul(&design.hofa.abar, x);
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
        Some(tau)
    }

    fn extras(&self, model: &Model, design: &Design) -> Vec<Function> {
        vec![split(model, design)]
    }

    fn reference(&self, design: &Design) -> Option<rc::Law> {
        Some(rc::Law::Hofa { abar: design.hofa.abar.clone(), y: design.observer.y.clone() })
    }
}

/// The HOFA law split as the paper's u = u_c + u_f (joint torques, before B⁻¹ and clipping), for
/// logging and plots; not used by the step.
pub fn split(model: &Model, design: &Design) -> Function {
    let g = Graph::new();
    let n = model.dof();
    let t = Tracer { model, design, g: &g, n };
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
        Param { name: "d_hat".into(), shape: Shape::Vector(n), doc: "disturbance estimate d̂ (N m)".into() },
    ));
    let (q, qd, qr, qdr, qddr) = (&sig[0], &sig[1], &sig[2], &sig[3], &sig[4]);
    let jt = joint_trig(model, q);
    let x = t.error_state(q, qd, qr, qdr);
    let ced = coriolis_times(model, &jt, qd, &x[n..]);
    let fb = t.cmul(&design.hofa.abar, &x);
    let m_fb = mass_times(model, &jt, &fb);
    let u_f: Vec<Sym> = (0..n).map(|i| m_fb[i] + ced[i]).collect();
    let id = inverse_dynamics(model, &jt, qd, qddr, true);
    let u_c: Vec<Sym> = (0..n).map(|i| id[i] - ced[i] - d_hat[i]).collect();
    let vec = |name: &str, doc: &str| Param { name: name.into(), shape: Shape::Vector(n), doc: doc.into() };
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
