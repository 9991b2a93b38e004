//! Task-space kinematics and the derivatives of the dynamics, traced into [`Function`]s.
//!
//! Per frame (a link of the description, see [`crate::model::LinkPlacement`]), with `<F>` the
//! link name made an identifier ([`frame_identifiers`]):
//! * `<F>_pose(q, pose)`: the link frame in the root link frame, row-major 4 × 4 homogeneous;
//! * `<F>_jacobian(q, jac)`: 6 × DOF, rows 0–2 the linear velocity of the frame origin, rows 3–5
//!   the angular velocity, both in root-frame axes (Pinocchio's `LOCAL_WORLD_ALIGNED`);
//! * `<F>_jdot_qd(q, qd, acc)`: J̇ q̇, the classical linear acceleration of the origin and the
//!   angular acceleration at q̈ = 0, root-frame axes. Since `J q̇ = (ṗ, ω)` in root axes,
//!   `d/dt (J q̇) = J q̈ + J̇ q̇` is the classical acceleration `(p̈, ω̇)` (centripetal terms such as
//!   ω × v included), and J̇ q̇ is that acceleration at q̈ = 0: an outward recursion along the
//!   frame's chain ([`kinematics::jdot_qd`]), cheaper than forward-mode differentiation of the
//!   traced `J q̇` along q̇.
//!
//! And for the whole robot:
//! * `inverse_dynamics_derivatives(q, qd, qdd, dtau_dq, dtau_dqd)`: ∂τ/∂q and ∂τ/∂q̇ of the traced
//!   recursive Newton–Euler, one forward-mode column per joint;
//! * `forward_dynamics_derivatives(q, qd, tau, dqdd_dq, dqdd_dqd, minv)`: with q̈ = FD(q, q̇, τ),
//!   differentiating `ID(q, q̇, FD) = τ` gives `∂q̈/∂x = −M⁻¹ ∂τ/∂x` at q̈ = FD, and ∂q̈/∂τ = M⁻¹.
//!   ∂τ/∂x is traced with q̈ as a free input which is then replaced by the traced forward
//!   dynamics ([`substitute`]); each column of M⁻¹ and of `−M⁻¹ ∂τ/∂x` is one sparse LᵀDL solve
//!   ([`super::ltdl_solve`]; the factorisation is one set of nodes, shared by every solve
//!   through hash-consing). No general inverse.

use super::functions::{arg, param};
use super::kinematics::{self, body_poses, jacobian, link_pose};
use super::{inverse_dynamics, joint_trig, ltdl_solve, mass_matrix};
use crate::back::names;
use crate::error::{Error, Result};
use crate::ir::diff::jvp;
use crate::ir::schedule::{Dim, Function, Param, Shape};
use crate::ir::{Graph, Id, Node, Sym};
use crate::model::Model;

/// Graph argument of the free q̈ that [`substitute`] replaces by the forward dynamics.
const QDD_FREE: u16 = 4;

/// The frames of [`task_functions`]: the requested link names in order (duplicates dropped), or
/// every leaf link of the tree that a joint moves (the end effectors; a leaf welded to the fixed
/// root has a constant pose) when `requested` is `None`. An unknown name is an error that lists
/// the links.
pub fn select_frames(model: &Model, requested: Option<&[String]>) -> Result<Vec<String>> {
    let Some(requested) = requested else {
        return Ok(model.links.iter().filter(|l| l.leaf && l.body.is_some()).map(|l| l.name.clone()).collect());
    };
    let mut out: Vec<String> = Vec::new();
    for name in requested {
        if model.link(name).is_none() {
            let all: Vec<String> = model.links.iter().map(|l| format!("\"{}\"", l.name)).collect();
            return Err(Error::Option {
                option: "--frames".into(),
                problem: format!("robot \"{}\" has no link \"{name}\"", model.name),
                fix: format!("name links of the robot: {}", all.join(", ")),
            });
        }
        if !out.contains(name) {
            out.push(name.clone());
        }
    }
    Ok(out)
}

/// Identifier of each frame's functions: [`names::snake`] of the link name, with `_2`, `_3`, …
/// appended where two links give the same identifier.
pub fn frame_identifiers(frames: &[String]) -> Vec<String> {
    let mut used: Vec<String> = Vec::new();
    for f in frames {
        let base = names::snake(f);
        let mut id = base.clone();
        let mut k = 2;
        while used.contains(&id) {
            id = format!("{base}_{k}");
            k += 1;
        }
        used.push(id);
    }
    used
}

fn inputs<'g>(g: &'g Graph, a: u16, n: usize) -> Vec<Sym<'g>> {
    (0..n).map(|i| g.sym(g.input(a, i as u16))).collect()
}

fn ids(v: &[Sym<'_>]) -> Vec<Id> {
    v.iter().map(|s| s.id()).collect()
}

fn out_param(name: &str, shape: Shape, dims: Vec<Dim>, doc: &str) -> Param {
    Param { name: name.into(), shape, dims, doc: doc.into() }
}

/// The roots with every `Input { arg, index }` for which `map` gives a node replaced by it, and
/// everything that depends on one rebuilt (hash-consed and folded again).
pub fn substitute(g: &Graph, roots: &[Id], map: impl Fn(u16, u16) -> Option<Id>) -> Vec<Id> {
    let Some(max) = roots.iter().copied().max() else {
        return Vec::new();
    };
    let n = max.index() + 1;
    let mut seen = vec![false; n];
    let mut order = Vec::new();
    let mut stack: Vec<Id> = roots.to_vec();
    while let Some(x) = stack.pop() {
        if seen[x.index()] {
            continue;
        }
        seen[x.index()] = true;
        order.push(x);
        stack.extend(g.node(x).children().filter(|c| !seen[c.index()]));
    }
    order.sort_unstable();
    let mut new: Vec<Option<Id>> = vec![None; n];
    for id in order {
        let s = |x: Id, new: &[Option<Id>]| new[x.index()].unwrap_or(x);
        let node = g.node(id);
        let changed = node.children().any(|c| new[c.index()].is_some());
        let r = match node {
            Node::Input { arg, index } => map(arg, index),
            _ if !changed => None,
            Node::Const(_) => None,
            Node::Add(a, b) => Some(g.add(s(a, &new), s(b, &new))),
            Node::Sub(a, b) => Some(g.sub(s(a, &new), s(b, &new))),
            Node::Mul(a, b) => Some(g.mul(s(a, &new), s(b, &new))),
            Node::Div(a, b) => Some(g.div(s(a, &new), s(b, &new))),
            Node::Min(a, b) => Some(g.min(s(a, &new), s(b, &new))),
            Node::Max(a, b) => Some(g.max(s(a, &new), s(b, &new))),
            Node::Neg(a) => Some(g.neg(s(a, &new))),
            Node::Sin(a) => Some(g.sin(s(a, &new))),
            Node::Cos(a) => Some(g.cos(s(a, &new))),
            Node::Sqrt(a) => Some(g.sqrt(s(a, &new))),
            Node::Tanh(a) => Some(g.tanh(s(a, &new))),
        };
        new[id.index()] = r;
    }
    roots.iter().map(|r| new[r.index()].unwrap_or(*r)).collect()
}

/// Columns `∂roots/∂x_j` (x = graph argument `a`), as a row-major `roots × n` matrix.
fn jacobian_of(g: &Graph, roots: &[Id], a: u16, n: usize) -> Vec<Id> {
    let cols: Vec<Vec<Id>> =
        (0..n).map(|j| jvp(g, roots, |aa, i| (aa == a && i as usize == j).then(|| g.constant(1.0)))).collect();
    (0..roots.len()).flat_map(|i| cols.iter().map(move |c| c[i]).collect::<Vec<_>>()).collect()
}

/// Traces and schedules the per-frame functions of `frames` (link names, see
/// [`select_frames`]) and, with `derivatives`, the two derivative functions.
pub fn task_functions(model: &Model, frames: &[String], derivatives: bool) -> Vec<Function> {
    let n = model.dof();
    let g = Graph::new();
    let q = inputs(&g, arg::Q, n);
    let qd = inputs(&g, arg::QD, n);
    let jt = joint_trig(model, &q);
    let bodies = body_poses(model, &jt);
    let zero = g.sym(g.constant(0.0));
    let one = g.sym(g.constant(1.0));
    let pq = || (arg::Q, param("q", n));
    let pqd = || (arg::QD, param("qd", n));
    let mut out = Vec::new();
    for (link, ident) in frames.iter().zip(frame_identifiers(frames)) {
        let placement = model.link(link).expect("frames are links of the model (select_frames)");
        let label = names::comment_text(link);
        let pose = link_pose(&q[0], &bodies, placement);
        let mut h = Vec::with_capacity(16);
        for r in 0..3 {
            h.extend(ids(&pose.rot[r]));
            h.push(pose.pos[r].id());
        }
        h.extend([zero.id(), zero.id(), zero.id(), one.id()]);
        out.push(Function::build(
            &g,
            &format!("{ident}_pose"),
            &format!("Pose of link \"{label}\" in the root link frame: row-major 4 x 4 homogeneous transform [R p; 0 1], R's columns the link axes, p the origin (m)."),
            vec![pq()],
            vec![(out_param("pose", Shape::Matrix(4, 4), vec![Dim::Fixed, Dim::Fixed], "link pose, row-major 4 x 4 (rotation, translation in m)"), h)],
        ));
        let jac = jacobian(model, &bodies, placement, &pose);
        let jac_flat: Vec<Id> = jac.iter().flat_map(|row| ids(row)).collect();
        out.push(Function::build(
            &g,
            &format!("{ident}_jacobian"),
            &format!("Geometric Jacobian of link \"{label}\", row-major 6 x DOF: rows 0-2 the linear velocity of the link origin (m/s), rows 3-5 the angular velocity (rad/s), root-frame axes (Pinocchio's LOCAL_WORLD_ALIGNED)."),
            vec![pq()],
            vec![(out_param("jac", Shape::Matrix(6, n), vec![Dim::Fixed, Dim::Dof], "Jacobian, row-major 6 x DOF (linear rows, then angular)"), jac_flat)],
        ));
        let jdot_qd = ids(&kinematics::jdot_qd(model, &bodies, placement, &pose, &qd));
        out.push(Function::build(
            &g,
            &format!("{ident}_jdot_qd"),
            &format!("Jdot qd of link \"{label}\": the classical acceleration of the link origin (m/s^2, rows 0-2) and the angular acceleration (rad/s^2, rows 3-5) at qdd = 0, root-frame axes, so that the frame's acceleration is J qdd + Jdot qd."),
            vec![pq(), pqd()],
            vec![(out_param("acc", Shape::Vector(6), vec![Dim::Fixed], "Jdot qd: linear (m/s^2) then angular (rad/s^2), root-frame axes"), jdot_qd)],
        ));
    }

    if !derivatives {
        return out;
    }

    // Inverse dynamics derivatives.
    let qdd = inputs(&g, arg::QDD, n);
    let tau = inputs(&g, arg::TAU, n);
    let id = ids(&inverse_dynamics(model, &jt, &qd, &qdd, true));
    let dtau_dq = jacobian_of(&g, &id, arg::Q, n);
    let dtau_dqd = jacobian_of(&g, &id, arg::QD, n);
    let mat = |name: &str, doc: &str| out_param(name, Shape::Matrix(n, n), vec![Dim::Dof, Dim::Dof], doc);
    out.push(Function::build(
        &g,
        "inverse_dynamics_derivatives",
        "Partial derivatives of the inverse dynamics tau(q, qd, qdd): row-major, entry (i, j) = d tau_i / d x_j (d tau / d qdd is the mass matrix).",
        vec![pq(), pqd(), (arg::QDD, param("qdd", n))],
        vec![
            (mat("dtau_dq", "d tau / d q, row-major DOF x DOF (N m/rad, N/m, ...)"), dtau_dq),
            (mat("dtau_dqd", "d tau / d qd, row-major DOF x DOF (N m s/rad, N s/m, ...)"), dtau_dqd),
        ],
    ));

    // Forward dynamics derivatives: −M⁻¹ ∂τ/∂x at q̈ = FD, and M⁻¹.
    let m = mass_matrix(model, &jt);
    let zeros = vec![zero; n];
    let bias = inverse_dynamics(model, &jt, &qd, &zeros, true); // C q̇ + G + τ_f
    let rhs: Vec<Sym> = tau.iter().zip(&bias).map(|(&t, &b)| t - b).collect();
    let fd = ids(&ltdl_solve(model, &m, &rhs));
    let free = inputs(&g, QDD_FREE, n);
    let id_free = ids(&inverse_dynamics(model, &jt, &qd, &free, true));
    let at_fd = |d: Vec<Id>| substitute(&g, &d, |a, i| (a == QDD_FREE).then(|| fd[i as usize]));
    let d_q = at_fd(jacobian_of(&g, &id_free, arg::Q, n));
    let d_qd = at_fd(jacobian_of(&g, &id_free, arg::QD, n));
    // Column j of −M⁻¹ D for a row-major D.
    let solve_cols = |d: &[Id]| -> Vec<Id> {
        let cols: Vec<Vec<Id>> = (0..n)
            .map(|j| {
                let b: Vec<Sym> = (0..n).map(|i| -g.sym(d[i * n + j])).collect();
                ids(&ltdl_solve(model, &m, &b))
            })
            .collect();
        (0..n).flat_map(|i| cols.iter().map(move |c| c[i]).collect::<Vec<_>>()).collect()
    };
    let dqdd_dq = solve_cols(&d_q);
    let dqdd_dqd = solve_cols(&d_qd);
    let minv_cols: Vec<Vec<Id>> = (0..n)
        .map(|j| {
            let e: Vec<Sym> = (0..n).map(|i| if i == j { one } else { zero }).collect();
            ids(&ltdl_solve(model, &m, &e))
        })
        .collect();
    let minv: Vec<Id> = (0..n).flat_map(|i| minv_cols.iter().map(move |c| c[i]).collect::<Vec<_>>()).collect();
    out.push(Function::build(
        &g,
        "forward_dynamics_derivatives",
        "Partial derivatives of the forward dynamics qdd(q, qd, tau): row-major, entry (i, j) = d qdd_i / d x_j, from -M^-1 d tau / d x at qdd = FD; d qdd / d tau = M^-1 (sparse LtDL solves, no general inverse).",
        vec![pq(), pqd(), (arg::TAU, param("tau", n))],
        vec![
            (mat("dqdd_dq", "d qdd / d q, row-major DOF x DOF"), dqdd_dq),
            (mat("dqdd_dqd", "d qdd / d qd, row-major DOF x DOF"), dqdd_dqd),
            (mat("minv", "d qdd / d tau = M(q)^-1, row-major DOF x DOF, symmetric"), minv),
        ],
    ));
    out
}
