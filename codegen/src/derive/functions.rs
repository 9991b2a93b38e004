//! Traces the algorithms of [`crate::derive`] into the dynamics functions of the generated API
//! (M, C, G, inverse and forward dynamics, the nonlinear effects C q̇ + G + τ_f, and M, C, G
//! fused), and schedules them.
//!
//! The Coriolis matrix is the Christoffel one,
//! `C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k = ½ (Ṁ + N − Nᵀ)_ij` with
//! `N = ∂(M q̇)/∂q`, so that `Ṁ − 2C = Nᵀ − N` is skew-symmetric by construction. It is built
//! three ways and the one with the fewest operations is kept: in closed form with the composite
//! inertia's rate taken in the world or in body coordinates ([`super::coriolis_matrix_with`];
//! two force transforms per pair, cheapest on serial arms), or with Ṁ as one directional
//! derivative of the traced CRBA and N in closed form ([`super::momentum_jacobian`]; cheapest
//! on trees of short branches).

use super::{
    coriolis_matrix_with, drive_torque, joint_trig, ltdl_solve, mass_matrix_with, momentum_jacobian_with, rnea_with,
    InertiaRate, JointTrig, Params,
};
use crate::ir::diff::jvp;
use crate::ir::schedule::{Dim, Function, Param, Shape};
use crate::ir::{Graph, Id, Sym};
use crate::model::Model;

/// Graph argument numbers of the traced inputs.
pub mod arg {
    /// Joint positions q.
    pub const Q: u16 = 0;
    /// Joint velocities q̇.
    pub const QD: u16 = 1;
    /// Joint accelerations q̈.
    pub const QDD: u16 = 2;
    /// Joint torques τ.
    pub const TAU: u16 = 3;
    /// Standard parameters π (the regressor's trace).
    pub const PI: u16 = 4;
    /// Base parameters θ (run-time-parameter variants).
    pub const THETA: u16 = 5;
}

/// Names of the unit sizes the regressor group defines (`#define <NAME>_NPARAMS`, …), the
/// dimensions [`Dim::Size`] of its parameters.
pub mod size {
    /// Number of standard parameters π.
    pub const NPARAMS: &str = "NPARAMS";
    /// Number of base parameters θ.
    pub const NBASE: &str = "NBASE";
}

/// An input/output parameter of the standard API: a vector or square matrix of the `n` joints.
pub fn param(name: &str, n: usize) -> Param {
    let (shape, doc) = match name {
        "q" => (Shape::Vector(n), "joint positions (rad for revolute, m for prismatic joints)"),
        "qd" => (Shape::Vector(n), "joint velocities (rad/s or m/s)"),
        "qdd" => (Shape::Vector(n), "joint accelerations (rad/s² or m/s²)"),
        "tau" => (Shape::Vector(n), "joint torques/forces (N m or N)"),
        "m" => (Shape::Matrix(n, n), "mass matrix M(q) (kg m², kg m or kg), symmetric"),
        "c" => (Shape::Matrix(n, n), "Coriolis matrix C(q, q̇), Christoffel-consistent"),
        "g" => (Shape::Vector(n), "gravity torques G(q) (N m or N)"),
        "tau_f" => (Shape::Vector(n), "drive-train friction torques (N m or N)"),
        "h" => (Shape::Vector(n), "nonlinear effects C(q, q̇) q̇ + G(q) + τ_f(q̇) (N m or N)"),
        _ => (Shape::Vector(n), ""),
    };
    let dims = match shape {
        Shape::Vector(_) => vec![Dim::Dof],
        Shape::Matrix(..) => vec![Dim::Dof, Dim::Dof],
    };
    Param { name: name.to_string(), shape, dims, doc: doc.to_string() }
}

fn inputs<'g>(g: &'g Graph, arg: u16, n: usize) -> Vec<Sym<'g>> {
    (0..n).map(|i| g.sym(g.input(arg, i as u16))).collect()
}

fn ids(v: &[Sym<'_>]) -> Vec<Id> {
    v.iter().map(|s| s.id()).collect()
}

/// The Coriolis matrix of [`coriolis_matrix_with`], flattened row-major.
fn coriolis_closed(
    model: &Model,
    params: &Params<Sym<'_>>,
    jt: &[JointTrig<Sym<'_>>],
    qd: &[Sym<'_>],
    form: InertiaRate,
) -> Vec<Id> {
    coriolis_matrix_with(model, params, jt, qd, form).iter().flat_map(|row| ids(row)).collect()
}

/// The Coriolis matrix as `C = ½ (Ṁ + N − Nᵀ)`, with Ṁ one directional derivative (along q̇) of
/// the traced mass matrix `m_flat` and N in closed form ([`momentum_jacobian_with`]); only the
/// upper triangle is formed so, below the diagonal `C_ji = Ṁ_ij − C_ij` (from `C + Cᵀ = Ṁ`).
/// Cheapest on short branches, where few transforms are differentiated.
fn coriolis_by_mdot<'g>(
    g: &'g Graph,
    params: &Params<Sym<'g>>,
    model: &Model,
    jt: &[JointTrig<Sym<'g>>],
    qd: &[Sym<'g>],
    m_flat: &[Id],
) -> Vec<Id> {
    let n = model.dof();
    let mdot = jvp(g, m_flat, |a, i| (a == arg::Q).then(|| g.input(arg::QD, i)));
    let nm = momentum_jacobian_with(model, params, jt, qd);
    let half = g.constant(0.5);
    let mut c = vec![g.constant(0.0); n * n];
    for i in 0..n {
        for j in i..n {
            let skew = g.sub(nm[i][j].id(), nm[j][i].id()); // N_ij − N_ji
            let cij = g.mul(half, g.add(mdot[i * n + j], skew));
            c[i * n + j] = cij;
            if j > i {
                c[j * n + i] = g.sub(mdot[i * n + j], cij);
            }
        }
    }
    c
}

/// Traces and schedules mass matrix, Coriolis matrix, gravity, their fused form, inverse and
/// forward dynamics, and the drive train's friction, with the model's parameters folded in.
pub fn dynamics_functions(model: &Model) -> Vec<Function> {
    dynamics_functions_of(model, None, &|_| true)
}

/// The functions of [`dynamics_functions`] whose name `want` accepts, in the same order; with
/// `runtime` (the base parameter columns) they take the base parameters θ as a run-time input
/// (`theta`, the first argument of every function): the standard parameters are θ_b at the
/// standard parameter each base parameter is based on and zero elsewhere, which is exact because
/// the dynamics depend on π only through θ = K π. The Coriolis graph (three constructions of C,
/// the costliest trace of the group) is traced only when C or the fused M, C, G is wanted.
pub fn dynamics_functions_selected(
    model: &Model,
    runtime: Option<&[usize]>,
    want: &dyn Fn(&str) -> bool,
) -> Vec<Function> {
    dynamics_functions_of(model, runtime, want)
}

/// The `theta` input parameter.
pub fn theta_param(nbase: usize) -> Param {
    Param {
        name: "theta".into(),
        shape: Shape::Vector(nbase),
        dims: vec![Dim::Size(size::NBASE.into())],
        doc: "base parameters, in the order and units of the base_params table".into(),
    }
}

/// The parameters of base parameters `theta` (graph symbols, the base parameter columns `base`):
/// θ_b at the standard parameter each base parameter is based on, zero elsewhere — exact for
/// everything that depends on π only through θ = K π (the dynamics, the controllers' laws).
pub fn params_of_theta<'g>(g: &'g Graph, model: &Model, base: &[usize], theta: &[Sym<'g>]) -> Params<Sym<'g>> {
    use crate::model::{BODY_PARAMS, DRIVE_PARAMS};
    let zero = g.sym(g.constant(0.0));
    let mut pi = vec![zero; (BODY_PARAMS + DRIVE_PARAMS) * model.dof()];
    for (b, &j) in base.iter().enumerate() {
        pi[j] = theta[b];
    }
    Params::from_standard(model, &pi)
}

/// The parameters the dynamics are traced with in `g`: the model's own as constants, or with
/// run-time parameters `runtime` (base parameter columns) the inputs θ.
fn traced_params<'g>(g: &'g Graph, model: &Model, runtime: Option<&[usize]>) -> Params<Sym<'g>> {
    use crate::model::{BODY_PARAMS, DRIVE_PARAMS};
    let zero = g.sym(g.constant(0.0));
    match runtime {
        None => Params::folded(model, &zero),
        Some(base) => {
            let theta = inputs(g, arg::THETA, base.len());
            let mut pi = vec![zero; (BODY_PARAMS + DRIVE_PARAMS) * model.dof()];
            for (b, &j) in base.iter().enumerate() {
                pi[j] = theta[b];
            }
            Params::from_standard(model, &pi)
        }
    }
}

/// The Coriolis matrix, the mass matrix and gravity (row-major ids) traced in a graph of their
/// own, for the Coriolis matrix and the fused M, C, G. Every function is scheduled in the order
/// of its graph, so each construction of C gets a graph in which it is traced first (for the
/// closed forms: each pair's values together), and the other functions' graph keeps its own
/// order (Newton–Euler, CRBA).
///
/// Three constructions of the same matrix are traced; the one with the fewest operations is kept.
fn coriolis_graph(model: &Model, runtime: Option<&[usize]>) -> (Graph, Vec<Id>, Vec<Id>, Vec<Id>) {
    let n = model.dof();
    let trace = |form: Option<InertiaRate>| {
        let g = Graph::new();
        let (c, m, grav) = {
            let q = inputs(&g, arg::Q, n);
            let qd = inputs(&g, arg::QD, n);
            let zero = vec![g.sym(g.constant(0.0)); n];
            let jt = joint_trig(model, &q);
            let params = traced_params(&g, model, runtime);
            let closed = form.map(|form| coriolis_closed(model, &params, &jt, &qd, form));
            let m: Vec<Id> = mass_matrix_with(model, &params, &jt).iter().flat_map(|row| ids(row)).collect();
            let grav = ids(&rnea_with(model, &params, &jt, &zero, &zero, true));
            let c = closed.unwrap_or_else(|| coriolis_by_mdot(&g, &params, model, &jt, &qd, &m));
            (c, m, grav)
        };
        let mut inputs = vec![(arg::Q, param("q", n)), (arg::QD, param("qd", n))];
        if let Some(base) = runtime {
            inputs.insert(0, (arg::THETA, theta_param(base.len())));
        }
        let cost = Function::build(&g, "c", "", inputs, vec![(param("c", n), c.clone())]).op_count().total();
        (cost, (g, c, m, grav))
    };
    [None, Some(InertiaRate::World), Some(InertiaRate::Body)]
        .map(trace)
        .into_iter()
        .min_by_key(|(cost, _)| *cost)
        .map(|(_, traced)| traced)
        .expect("three constructions")
}

fn dynamics_functions_of(model: &Model, runtime: Option<&[usize]>, want: &dyn Fn(&str) -> bool) -> Vec<Function> {
    let n = model.dof();
    let g = Graph::new();
    let q = inputs(&g, arg::Q, n);
    let qd = inputs(&g, arg::QD, n);
    let qdd = inputs(&g, arg::QDD, n);
    let tau = inputs(&g, arg::TAU, n);
    let zero = vec![g.sym(g.constant(0.0)); n];
    let jt = joint_trig(model, &q);
    let params = traced_params(&g, model, runtime);
    let m = mass_matrix_with(model, &params, &jt);
    let m_flat: Vec<Id> = m.iter().flat_map(|row| ids(row)).collect();

    let grav = rnea_with(model, &params, &jt, &zero, &zero, true);
    let drive = drive_torque(model, &params, &qd, &qdd);
    let friction = drive_torque(model, &params, &qd, &zero);
    let id: Vec<Sym> =
        rnea_with(model, &params, &jt, &qd, &qdd, true).iter().zip(&drive).map(|(&r, &d)| r + d).collect();

    let coriolis = (want("coriolis_matrix") || want("mass_coriolis_gravity")).then(|| coriolis_graph(model, runtime));

    // Newton–Euler traced with q̈ as structural zeros (not ID with a zero input): every product
    // with q̈ folds away, so this costs less than ID.
    let bias = rnea_with(model, &params, &jt, &qd, &zero, true);
    let nle: Vec<Sym> = bias.iter().zip(&friction).map(|(&b, &f)| b + f).collect();
    let rhs: Vec<Sym> = tau.iter().zip(&bias).zip(&friction).map(|((&t, &b), &f)| t - b - f).collect();
    let fd = ltdl_solve(model, &m, &rhs);

    let pq = || (arg::Q, param("q", n));
    let pqd = || (arg::QD, param("qd", n));
    // With run-time parameters, θ is every function's first argument.
    let with_theta = |mut v: Vec<(u16, Param)>| {
        if let Some(base) = runtime {
            v.insert(0, (arg::THETA, theta_param(base.len())));
        }
        v
    };
    let mut fns = Vec::new();
    if want("mass_matrix") {
        fns.push(Function::build(
                &g,
                "mass_matrix",
                "Joint-space mass matrix M(q), full and symmetric (composite-rigid-body algorithm), with the drive train's armature on the diagonal.",
                with_theta(vec![pq()]),
                vec![(param("m", n), m_flat.clone())],
            ));
    }
    if let (true, Some((gc, c_flat, _, _))) = (want("coriolis_matrix"), &coriolis) {
        fns.push(Function::build(
                gc,
                "coriolis_matrix",
                "Christoffel-consistent Coriolis matrix C(q, q̇): C q̇ is the Coriolis and centrifugal torque and Ṁ − 2C is skew-symmetric.",
                with_theta(vec![pq(), pqd()]),
                vec![(param("c", n), c_flat.clone())],
            ));
    }
    if want("gravity") {
        fns.push(Function::build(
            &g,
            "gravity",
            "Gravity torque G(q) = ∂V/∂q (Newton–Euler with zero velocity and acceleration).",
            with_theta(vec![pq()]),
            vec![(param("g", n), ids(&grav))],
        ));
    }
    if let (true, Some((gc, c_flat, mc_flat, grav_c))) = (want("mass_coriolis_gravity"), &coriolis) {
        fns.push(Function::build(
                gc,
                "mass_coriolis_gravity",
                "M(q), C(q, q̇) and G(q) in one pass, for model-based controllers: the three share sines, cosines, rotations and composite inertias, so this costs much less than the three functions called in turn.",
                with_theta(vec![pq(), pqd()]),
                vec![(param("m", n), mc_flat.clone()), (param("c", n), c_flat.clone()), (param("g", n), grav_c.clone())],
            ));
    }
    if want("inverse_dynamics") {
        fns.push(Function::build(
                &g,
                "inverse_dynamics",
                "Inverse dynamics τ = M(q) q̈ + C(q, q̇) q̇ + G(q) + τ_f(q̇) (recursive Newton–Euler; τ_f the drive train's friction).",
                with_theta(vec![pq(), pqd(), (arg::QDD, param("qdd", n))]),
                vec![(param("tau", n), ids(&id))],
            ));
    }
    if want("nonlinear_effects") {
        fns.push(Function::build(
                &g,
                "nonlinear_effects",
                "Nonlinear effects h = C(q, q̇) q̇ + G(q) + τ_f(q̇): the inverse dynamics at q̈ = 0, with the drive train's friction as inverse_dynamics has it (Pinocchio's nonLinearEffects plus τ_f), by Newton–Euler with q̈ = 0 traced directly.",
                with_theta(vec![pq(), pqd()]),
                vec![(param("h", n), ids(&nle))],
            ));
    }
    if want("forward_dynamics") {
        fns.push(Function::build(
            &g,
            "forward_dynamics",
            "Forward dynamics q̈ = M(q)⁻¹ (τ − C(q, q̇) q̇ − G(q) − τ_f(q̇)), by a sparse LᵀDL solve (no inverse).",
            with_theta(vec![pq(), pqd(), (arg::TAU, param("tau", n))]),
            vec![(param("qdd", n), ids(&fd))],
        ));
    }
    if want("friction") {
        fns.push(Function::build(
            &g,
            "friction",
            "Drive-train friction τ_f = f_v q̇ + f_c tanh(q̇ / v_c) + f_o per joint (zero without a drive train).",
            with_theta(vec![pqd()]),
            vec![(param("tau_f", n), ids(&friction))],
        ));
    }
    fns
}

/// The regressor Y(q, q̇, q̈) with τ = Y π (row-major DOF × NPARAMS), traced with π as symbols
/// and differentiated along each parameter (τ is linear in π, so the result holds no π).
pub fn regressor_function(model: &Model) -> Function {
    use crate::model::{BODY_PARAMS, DRIVE_PARAMS};
    let all: Vec<usize> = (0..(BODY_PARAMS + DRIVE_PARAMS) * model.dof()).collect();
    regressor_columns(
        model,
        &all,
        "regressor",
        "Joint torque regressor Y(q, q̇, q̈): τ = Y π for the standard parameters π (order of the params table), row-major DOF × NPARAMS.",
        ("y", "the regressor, row-major DOF × NPARAMS"),
        size::NPARAMS,
    )
}

/// The base regressor Y_b (row-major DOF × NBASE, full column rank): the columns `base` of
/// [`regressor_function`], so that τ = Y_b θ.
pub fn base_regressor_function(model: &Model, base: &[usize]) -> Function {
    regressor_columns(
        model,
        base,
        "base_regressor",
        "Base regressor Y_b(q, q̇, q̈): τ = Y_b θ for the base parameters θ (order of the base_params table), row-major DOF × NBASE, full column rank.",
        ("yb", "the base regressor, row-major DOF × NBASE"),
        size::NBASE,
    )
}

/// The columns `cols` of the regressor as one function: τ(π) traced with π as symbols, one
/// forward-mode derivative per column; `count`: the unit size that counts the columns.
fn regressor_columns(model: &Model, cols: &[usize], name: &str, doc: &str, out: (&str, &str), count: &str) -> Function {
    use crate::model::{BODY_PARAMS, DRIVE_PARAMS};
    let n = model.dof();
    let np = (BODY_PARAMS + DRIVE_PARAMS) * n;
    let g = Graph::new();
    let q = inputs(&g, arg::Q, n);
    let qd = inputs(&g, arg::QD, n);
    let qdd = inputs(&g, arg::QDD, n);
    let pi = inputs(&g, arg::PI, np);
    let jt = joint_trig(model, &q);
    let params = Params::from_standard(model, &pi);
    let drive = drive_torque(model, &params, &qd, &qdd);
    let tau: Vec<Id> =
        rnea_with(model, &params, &jt, &qd, &qdd, true).iter().zip(&drive).map(|(&r, &d)| (r + d).id()).collect();
    let one = g.constant(1.0);
    let columns: Vec<Vec<Id>> =
        cols.iter().map(|&j| jvp(&g, &tau, |a, i| (a == arg::PI && i as usize == j).then_some(one))).collect();
    let y: Vec<Id> = (0..n).flat_map(|i| columns.iter().map(move |c| c[i])).collect();
    Function::build(
        &g,
        name,
        doc,
        vec![(arg::Q, param("q", n)), (arg::QD, param("qd", n)), (arg::QDD, param("qdd", n))],
        vec![(
            Param {
                name: out.0.into(),
                shape: Shape::Matrix(n, cols.len()),
                dims: vec![Dim::Dof, Dim::Size(count.into())],
                doc: out.1.into(),
            },
            y,
        )],
    )
}
