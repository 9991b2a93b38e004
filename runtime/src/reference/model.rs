//! The reference's own description of a robot: the raw kinematic tree exactly as a URDF states it
//! (links with inertials in their link frames, joints with origins and axes, fixed joints kept).
//!
//! The code generator fills this from its front-end description with a plain field copy; everything
//! else (ordering, merging of fixed joints, spatial algebra) the reference does on its own, so that
//! agreement with the symbolic path means something.

use nalgebra::{Matrix3, Vector3};

/// Type of a joint of the reference tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about `axis` by q (revolute and continuous joints).
    Revolute,
    /// Translation along `axis` by q.
    Prismatic,
    /// No degree of freedom.
    Fixed,
}

/// A rigid link. Its frame is the child frame of the joint that carries it.
#[derive(Clone, Debug)]
pub struct Link {
    /// Link name.
    pub name: String,
    /// Mass in kg (0 for a massless link).
    pub mass: f64,
    /// Centre of mass in the link frame (m).
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, in link-frame axes (kg m²), symmetric.
    pub inertia: Matrix3<f64>,
}

/// A joint connecting `parent` link to `child` link.
#[derive(Clone, Debug)]
pub struct Joint {
    /// Joint name.
    pub name: String,
    /// Joint type.
    pub kind: JointKind,
    /// Index into [`Tree::links`] of the parent link.
    pub parent: usize,
    /// Index into [`Tree::links`] of the child link.
    pub child: usize,
    /// Rotation of the joint frame relative to the parent link frame: its columns are the joint
    /// frame's axes in parent coordinates (URDF `origin rpy`, R = Rz(yaw) Ry(pitch) Rx(roll)).
    pub rotation: Matrix3<f64>,
    /// Origin of the joint frame in parent link coordinates (URDF `origin xyz`).
    pub translation: Vector3<f64>,
    /// Unit joint axis in joint-frame coordinates (ignored for fixed joints).
    pub axis: Vector3<f64>,
    /// Drive train of the joint (ignored for fixed joints).
    pub drive: Drive,
}

/// A joint's drive train: friction torque `viscous · q̇ + coulomb · tanh(q̇ / velocity_scale) +
/// offset`, and `armature` (reflected rotor inertia) on the joint's diagonal entry of M.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drive {
    /// Reflected rotor inertia (kg m² or kg).
    pub armature: f64,
    /// Viscous friction (N m s/rad or N s/m).
    pub viscous: f64,
    /// Coulomb friction (N m or N).
    pub coulomb: f64,
    /// Constant offset (N m or N).
    pub offset: f64,
    /// Velocity scale of the Coulomb tanh (rad/s or m/s), > 0.
    pub velocity_scale: f64,
}

impl Default for Drive {
    fn default() -> Self {
        Drive { armature: 0.0, viscous: 0.0, coulomb: 0.0, offset: 0.0, velocity_scale: 0.01 }
    }
}

/// A kinematic tree: links, joints in document order, and gravity in the root link's frame.
#[derive(Clone, Debug)]
pub struct Tree {
    /// Robot name.
    pub name: String,
    /// Links in document order.
    pub links: Vec<Link>,
    /// Joints in document order.
    pub joints: Vec<Joint>,
    /// Gravitational acceleration in root-link coordinates (m/s²), e.g. (0, 0, -9.81).
    pub gravity: Vector3<f64>,
}
