//! Recursive dynamics algorithms written once over [`Scalar`](crate::ir::Scalar), traced with [`crate::ir::Sym`]
//! to build the IR (and runnable on `f64` for quick checks).
//!
//! All quantities are 3-vectors in body coordinates (body frames as defined in
//! [`crate::model`]): ω angular velocity, a linear acceleration of the body origin, f/n force and
//! moment about the body origin. Every joint is a rotation about or a translation along its body
//! z axis, so joint transforms are `rot · Rz(q)` with `rot` constant.
//!
//! * [`rnea`] — recursive Newton–Euler inverse dynamics, O(n).
//! * [`crba`] — composite-rigid-body mass matrix, O(n·depth).
//! * [`momentum`] — generalized momentum p = M(q) q̇ in O(n), used to build the
//!   Christoffel-consistent Coriolis matrix by differentiation (see [`functions`]).
//! * [`ltdl_solve`] — Featherstone's sparse LᵀDL factorisation and solve of M x = b, which
//!   exploits branch-induced sparsity: no fill-in, one division per joint.
//! * [`linear`] — the dense LDLᵀ solve and C(q, q̇) v by polarisation (used by the controllers).

pub mod functions;
pub mod kinematics;
pub mod linear;
pub mod task;

pub use linear::{coriolis_times, coriolis_times_with, ldlt_solve};

mod body_params;
mod coriolis;
mod crba;
mod ltdl;
mod momentum;
mod rnea;
mod spatial;

pub use body_params::{BodyParams, Params};
pub use coriolis::{coriolis_matrix_with, InertiaRate};
pub use crba::{crba, crba_parts, crba_parts_with, mass_matrix, mass_matrix_with, CrbaParts};
pub use ltdl::ltdl_solve;
pub use momentum::{
    momentum, momentum_jacobian, momentum_jacobian_with, momentum_parts, momentum_parts_with, MomentumParts,
};
pub use rnea::{
    drive_torque, friction, friction_with, inverse_dynamics, inverse_dynamics_with, mass_times, mass_times_with, rnea,
    rnea_with,
};
pub use spatial::{joint_trig, Force, JointTrig, V3};

// The vector helpers the kinematics share with the dynamics.
use spatial::{add, cmul, cross, lit3, origin};
