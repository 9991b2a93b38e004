//! Tracing helpers shared by the laws ([`super::law`]) and the safe-torque kernel. The laws are
//! traced over [`Sym`] into the IR: M, C, G are inlined (never called), so equal subexpressions
//! of the law, the observer and the dynamics meet in one node by hash-consing, and every
//! constant of the design is folded in.

use super::common::{Base, RampDesign, SafeTorque};
use super::plan::Signal;
use crate::derive::{
    coriolis_times, coriolis_times_with, friction, friction_with, inverse_dynamics, inverse_dynamics_with, joint_trig,
    mass_matrix, mass_matrix_with, mass_times, mass_times_with, rnea, rnea_with, JointTrig, Params,
};
use crate::ir::schedule::{Dim, Function, Param, Shape};
use crate::ir::{Graph, Sym};
use crate::model::Model;
use nalgebra::DMatrix;

/// The graph, the model and the design a kernel is traced with.
pub struct Tracer<'a, 'g> {
    /// The robot.
    pub model: &'a Model,
    /// The law-independent design (B, B⁻¹, limits).
    pub base: &'a Base,
    /// The expression graph.
    pub g: &'g Graph,
    /// DOF.
    pub n: usize,
    /// With run-time parameters, the model's parameters as functions of the input θ
    /// ([`crate::derive::functions::params_of_theta`]); `None`: the model's own, folded in.
    pub params: Option<Params<Sym<'g>>>,
}

impl<'a, 'g> Tracer<'a, 'g> {
    /// A tracer on the model's own (folded) parameters.
    pub fn new(model: &'a Model, base: &'a Base, g: &'g Graph) -> Tracer<'a, 'g> {
        Tracer { model, base, g, n: model.dof(), params: None }
    }
    /// From now on, the model's parameters are those of the base parameters `theta` (the base
    /// parameter columns `columns`), a kernel input.
    pub fn set_theta(&mut self, columns: &[usize], theta: &[Sym<'g>]) {
        self.params = Some(crate::derive::functions::params_of_theta(self.g, self.model, columns, theta));
    }
    /// Recursive Newton–Euler of the rigid bodies ([`rnea`]) on the traced parameters.
    pub fn rnea(&self, jt: &[JointTrig<Sym<'g>>], qd: &[Sym<'g>], qdd: &[Sym<'g>], gravity: bool) -> Vec<Sym<'g>> {
        match &self.params {
            None => rnea(self.model, jt, qd, qdd, gravity),
            Some(p) => rnea_with(self.model, p, jt, qd, qdd, gravity),
        }
    }
    /// Inverse dynamics with the drive train ([`inverse_dynamics`]) on the traced parameters.
    pub fn inverse_dynamics(
        &self,
        jt: &[JointTrig<Sym<'g>>],
        qd: &[Sym<'g>],
        qdd: &[Sym<'g>],
        gravity: bool,
    ) -> Vec<Sym<'g>> {
        match &self.params {
            None => inverse_dynamics(self.model, jt, qd, qdd, gravity),
            Some(p) => inverse_dynamics_with(self.model, p, jt, qd, qdd, gravity),
        }
    }
    /// M(q) with the armature ([`mass_matrix`]) on the traced parameters.
    pub fn mass_matrix(&self, jt: &[JointTrig<Sym<'g>>]) -> Vec<Vec<Sym<'g>>> {
        match &self.params {
            None => mass_matrix(self.model, jt),
            Some(p) => mass_matrix_with(self.model, p, jt),
        }
    }
    /// M(q) v with the armature ([`mass_times`]) on the traced parameters.
    pub fn mass_times(&self, jt: &[JointTrig<Sym<'g>>], v: &[Sym<'g>]) -> Vec<Sym<'g>> {
        match &self.params {
            None => mass_times(self.model, jt, v),
            Some(p) => mass_times_with(self.model, p, jt, v),
        }
    }
    /// The drive train's friction ([`friction`]) on the traced parameters.
    pub fn friction(&self, qd: &[Sym<'g>]) -> Vec<Sym<'g>> {
        match &self.params {
            None => friction(self.model, qd),
            Some(p) => friction_with(self.model, p, qd),
        }
    }
    /// C(q, q̇) v ([`coriolis_times`]) on the traced parameters.
    pub fn coriolis_times(&self, jt: &[JointTrig<Sym<'g>>], qd: &[Sym<'g>], v: &[Sym<'g>]) -> Vec<Sym<'g>> {
        match &self.params {
            None => coriolis_times(self.model, jt, qd, v),
            Some(p) => coriolis_times_with(self.model, p, jt, qd, v),
        }
    }
    /// The `len` elements of graph argument `arg`.
    pub fn input(&self, arg: u16, len: usize) -> Vec<Sym<'g>> {
        (0..len).map(|i| self.g.sym(self.g.input(arg, i as u16))).collect()
    }
    /// A constant.
    pub fn lit(&self, v: f64) -> Sym<'g> {
        self.g.sym(self.g.constant(v))
    }
    /// n zeros.
    pub fn zeros(&self) -> Vec<Sym<'g>> {
        vec![self.lit(0.0); self.n]
    }
    /// Constant matrix times symbolic vector, skipping structural zeros.
    pub fn cmul(&self, m: &DMatrix<f64>, x: &[Sym<'g>]) -> Vec<Sym<'g>> {
        (0..m.nrows())
            .map(|i| {
                let mut acc = self.lit(0.0);
                for (j, &xj) in x.iter().enumerate() {
                    let c = m[(i, j)];
                    if c != 0.0 {
                        acc += self.lit(c) * xj;
                    }
                }
                acc
            })
            .collect()
    }
    /// x = [q − q_ref; q̇ − q̇_ref].
    pub fn error_state(&self, q: &[Sym<'g>], qd: &[Sym<'g>], qr: &[Sym<'g>], qdr: &[Sym<'g>]) -> Vec<Sym<'g>> {
        let e = q.iter().zip(qr).map(|(&a, &b)| a - b);
        let ed = qd.iter().zip(qdr).map(|(&a, &b)| a - b);
        e.chain(ed).collect()
    }
    /// u = B⁻¹ τ, clipped: (clipped u, raw u, applied joint torque B u_clipped).
    pub fn actuate(&self, tau: &[Sym<'g>]) -> (Vec<Sym<'g>>, Vec<Sym<'g>>, Vec<Sym<'g>>) {
        let raw = match &self.base.input_matrix_inv {
            Some(binv) => self.cmul(binv, tau),
            None => tau.to_vec(),
        };
        let cmd: Vec<Sym<'g>> = raw
            .iter()
            .zip(&self.base.limits)
            .map(|(&u, &l)| if l.is_finite() { u.max(self.lit(-l)).min(self.lit(l)) } else { u })
            .collect();
        let applied = match &self.base.input_matrix {
            Some(b) => self.cmul(b, &cmd),
            None => cmd.clone(),
        };
        (cmd, raw, applied)
    }
    /// Ramp factor a + b (1 − r) of a state entry r.
    pub fn factor(&self, ramp: &RampDesign, r: Sym<'g>) -> Sym<'g> {
        self.lit(ramp.ramp.a) + self.lit(ramp.ramp.b) * (self.lit(1.0) - r)
    }
}

/// The safe-torque kernel: B⁻¹ G(q), clipped (`None` for the zero policy). With run-time
/// parameters (`runtime`: the base parameter columns) G is that of the input `theta` (its second
/// parameter).
pub fn safe_torque(model: &Model, base: &Base, runtime: Option<&[usize]>) -> Option<Function> {
    if base.safe_torque == SafeTorque::Zero {
        return None;
    }
    let g = Graph::new();
    let n = model.dof();
    let mut t = Tracer::new(model, base, &g);
    let q = t.input(0, n);
    let mut theta_param = None;
    if let Some(columns) = runtime {
        let theta = t.input(1, columns.len());
        t.set_theta(columns, &theta);
        theta_param = Some((1, crate::derive::functions::theta_param(columns.len())));
    }
    let jt = joint_trig(model, &q);
    let grav = t.rnea(&jt, &t.zeros(), &t.zeros(), true);
    let (cmd, raw, applied) = t.actuate(&grav);
    let vec = |name: &str, doc: &str| Param {
        name: name.into(),
        shape: Shape::Vector(n),
        dims: vec![Dim::Dof],
        doc: doc.into(),
    };
    let ids = |v: &[Sym<'_>]| v.iter().map(|s| s.id()).collect();
    Some(Function::build(
        &g,
        "safe_torque",
        "The safe command: gravity compensation B⁻¹ G(q) at the last finite measured q, clipped.",
        std::iter::once((0, vec(Signal::Q.name(), "last finite measured joint positions")))
            .chain(theta_param)
            .collect(),
        vec![
            (vec("tau", "command u, clipped to the torque limits"), ids(&cmd)),
            (vec("tau_raw", "command before clipping"), ids(&raw)),
            (vec("u_applied", "joint torque B u of the clipped command (the observer's next input)"), ids(&applied)),
        ],
    ))
}
