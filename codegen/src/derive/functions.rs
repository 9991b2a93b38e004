//! Traces the algorithms of [`crate::derive`] into the dynamics functions of the generated API
//! (M, C, G, inverse and forward dynamics, and M, C, G fused), and schedules them.
//!
//! The Coriolis matrix is the Christoffel one,
//! `C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k`, computed without Christoffel
//! symbols as `C = ½ (Ṁ + N − Nᵀ)` with `Ṁ = Σ_k ∂M/∂q_k q̇_k` (one directional derivative of
//! the traced CRBA) and `N = ∂(M q̇)/∂q` (in closed form, [`super::momentum_jacobian`]). Then
//! `C q̇ = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q` and `Ṁ − 2C = Nᵀ − N` is skew-symmetric by construction.

use super::{crba, joint_trig, ltdl_solve, momentum_jacobian, rnea};
use crate::ir::diff::jvp;
use crate::ir::schedule::{Function, Param, Shape};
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
}

/// An input/output parameter of the standard API.
pub fn param(name: &str, n: usize) -> Param {
    let (shape, doc) = match name {
        "q" => (Shape::Vector(n), "joint positions (rad for revolute, m for prismatic joints)"),
        "qd" => (Shape::Vector(n), "joint velocities (rad/s or m/s)"),
        "qdd" => (Shape::Vector(n), "joint accelerations (rad/s² or m/s²)"),
        "tau" => (Shape::Vector(n), "joint torques/forces (N m or N)"),
        "m" => (Shape::Matrix(n, n), "mass matrix M(q) (kg m², kg m or kg), symmetric"),
        "c" => (Shape::Matrix(n, n), "Coriolis matrix C(q, q̇), Christoffel-consistent"),
        "g" => (Shape::Vector(n), "gravity torques G(q) (N m or N)"),
        _ => (Shape::Vector(n), ""),
    };
    Param { name: name.to_string(), shape, doc: doc.to_string() }
}

fn inputs<'g>(g: &'g Graph, arg: u16, n: usize) -> Vec<Sym<'g>> {
    (0..n).map(|i| g.sym(g.input(arg, i as u16))).collect()
}

fn ids(v: &[Sym<'_>]) -> Vec<Id> {
    v.iter().map(|s| s.id()).collect()
}

/// Traces and schedules mass matrix, Coriolis matrix, gravity, their fused form, inverse and
/// forward dynamics.
pub fn dynamics_functions(model: &Model) -> Vec<Function> {
    let n = model.dof();
    let g = Graph::new();
    let q = inputs(&g, arg::Q, n);
    let qd = inputs(&g, arg::QD, n);
    let qdd = inputs(&g, arg::QDD, n);
    let tau = inputs(&g, arg::TAU, n);
    let zero = vec![g.sym(g.constant(0.0)); n];
    let jt = joint_trig(model, &q);

    let m = crba(model, &jt);
    let m_flat: Vec<Id> = m.iter().flat_map(|row| ids(row)).collect();

    let grav = rnea(model, &jt, &zero, &zero, true);
    let id = rnea(model, &jt, &qd, &qdd, true);

    // Christoffel-consistent Coriolis matrix C = ½ (Ṁ + N − Nᵀ).
    let mdot = jvp(&g, &m_flat, |a, i| (a == arg::Q).then(|| g.input(arg::QD, i)));
    let nm = momentum_jacobian(model, &jt, &qd);
    let half = g.constant(0.5);
    let mut c_flat = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let skew = g.sub(nm[i][j].id(), nm[j][i].id()); // N_ij − N_ji
            c_flat.push(g.mul(half, g.add(mdot[i * n + j], skew)));
        }
    }

    let bias = rnea(model, &jt, &qd, &zero, true);
    let rhs: Vec<Sym> = tau.iter().zip(&bias).map(|(&t, &b)| t - b).collect();
    let fd = ltdl_solve(model, &m, &rhs);

    let pq = || (arg::Q, param("q", n));
    let pqd = || (arg::QD, param("qd", n));
    vec![
        Function::build(
            &g,
            "mass_matrix",
            "Joint-space mass matrix M(q), full and symmetric (composite-rigid-body algorithm).",
            vec![pq()],
            vec![(param("m", n), m_flat.clone())],
        ),
        Function::build(
            &g,
            "coriolis_matrix",
            "Christoffel-consistent Coriolis matrix C(q, q̇): C q̇ is the Coriolis and centrifugal torque and Ṁ − 2C is skew-symmetric.",
            vec![pq(), pqd()],
            vec![(param("c", n), c_flat.clone())],
        ),
        Function::build(
            &g,
            "gravity",
            "Gravity torque G(q) = ∂V/∂q (Newton–Euler with zero velocity and acceleration).",
            vec![pq()],
            vec![(param("g", n), ids(&grav))],
        ),
        Function::build(
            &g,
            "mass_coriolis_gravity",
            "M(q), C(q, q̇) and G(q) in one pass, for model-based controllers: the three share sines, cosines, rotations and composite inertias, so this costs much less than the three functions called in turn.",
            vec![pq(), pqd()],
            vec![(param("m", n), m_flat.clone()), (param("c", n), c_flat.clone()), (param("g", n), ids(&grav))],
        ),
        Function::build(
            &g,
            "inverse_dynamics",
            "Inverse dynamics τ = M(q) q̈ + C(q, q̇) q̇ + G(q) (recursive Newton–Euler).",
            vec![pq(), pqd(), (arg::QDD, param("qdd", n))],
            vec![(param("tau", n), ids(&id))],
        ),
        Function::build(
            &g,
            "forward_dynamics",
            "Forward dynamics q̈ = M(q)⁻¹ (τ − C(q, q̇) q̇ − G(q)), by a sparse LᵀDL solve (no inverse).",
            vec![pq(), pqd(), (arg::TAU, param("tau", n))],
            vec![(param("qdd", n), ids(&fd))],
        ),
    ]
}
