//! Independent numeric reference for rigid-body dynamics of kinematic trees.
//!
//! [`Model::new`] compiles a raw URDF-like [`Tree`] into a body list in depth-first order; the
//! algorithms then work on Featherstone spatial vectors ([`spatial`]):
//!
//! * [`Model::inverse_dynamics`] — recursive Newton–Euler (RNEA);
//! * [`Model::mass_matrix`] — composite-rigid-body algorithm (CRBA);
//! * [`Model::forward_dynamics`] — articulated-body algorithm (ABA), no matrix inverse;
//! * [`Model::mass_matrix_derivatives`] — exact ∂M/∂q_k from world-frame motion subspaces and
//!   composite inertias; [`Model::coriolis_matrix`] — Christoffel symbols of the first kind built
//!   from them;
//! * [`Model::kinetic_energy`], [`Model::potential_energy`], [`Model::link_pose`];
//! * the drive train of every joint ([`Drive`]: armature on M's diagonal, friction
//!   [`Model::friction_torque`] in inverse and forward dynamics; C, G and the bias torque stay
//!   rigid-body);
//! * [`Model::regressor`] — τ = Y(q, q̇, q̈) π, linear in the standard parameters
//!   [`Model::standard_parameters`] (Pinocchio's order and frame); [`Model::with_parameters`]
//!   builds the model of other parameters ([`regressor`]).
//!
//! Fixed joints are kept as zero-degree-of-freedom joints in every recursion (no merging), so
//! chains of fixed joints, fixed joints in the middle of the tree and massless links need no
//! special treatment. Units: rad, m, kg, s; torques in N m, forces in N.
//!
//! Joint order of every vector and matrix: the actuated (revolute or prismatic) joints in
//! depth-first pre-order of the link tree from the root, the child joints of each link visited in
//! their document order in [`Tree::joints`]; fixed joints are traversed like any other joint but
//! take no slot. See [`Model::joint_names`].

pub mod control;
pub mod kinematics;
pub mod model;
mod multibody;
pub mod regressor;
pub mod spatial;

pub use model::{Drive, Joint, JointKind, Link, Tree};
pub use multibody::Model;

use std::fmt;

/// Why a [`Tree`] could not be compiled into a [`Model`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReferenceError {
    /// The tree has no links.
    NoLinks,
    /// A joint names a link index that does not exist.
    UnknownLink {
        /// Name of the offending joint.
        joint: String,
        /// The out-of-range link index.
        index: usize,
    },
    /// A link is the child of more than one joint.
    MultipleParents {
        /// Name of the link.
        link: String,
    },
    /// Every link is some joint's child, so there is no root (the joints form a cycle).
    NoRoot,
    /// More than one link is no joint's child.
    MultipleRoots {
        /// Names of all parentless links.
        links: Vec<String>,
    },
    /// A link is not reachable from the root: it lies on a cycle of joints (this includes a joint
    /// whose parent and child are the same link).
    Cycle {
        /// Name of a link on the cycle.
        link: String,
    },
    /// A revolute or prismatic joint has a zero or non-finite axis.
    InvalidAxis {
        /// Name of the joint.
        joint: String,
    },
    /// A link has a negative or non-finite mass.
    InvalidMass {
        /// Name of the link.
        link: String,
    },
}

impl fmt::Display for ReferenceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReferenceError::NoLinks => write!(f, "the tree has no links"),
            ReferenceError::UnknownLink { joint, index } => {
                write!(f, "joint `{joint}` refers to unknown link index {index}")
            }
            ReferenceError::MultipleParents { link } => {
                write!(f, "link `{link}` is the child of more than one joint")
            }
            ReferenceError::NoRoot => {
                write!(f, "no root link: every link is a joint's child (cycle)")
            }
            ReferenceError::MultipleRoots { links } => {
                write!(f, "more than one root link: {}", links.join(", "))
            }
            ReferenceError::Cycle { link } => {
                write!(f, "link `{link}` is not reachable from the root (cycle)")
            }
            ReferenceError::InvalidAxis { joint } => {
                write!(f, "joint `{joint}` has a zero or non-finite axis")
            }
            ReferenceError::InvalidMass { link } => {
                write!(f, "link `{link}` has a negative or non-finite mass")
            }
        }
    }
}

impl std::error::Error for ReferenceError {}
