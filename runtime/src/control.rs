//! The interface of generated controllers: a [`Status`] bit set and the [`Controller`] trait, so
//! a control loop can be generic over the robot *and* the control law.
//!
//! `armgen` generates, per robot, a module `<name>_control` with one submodule per control law
//! (`hofa` — the fully-actuated feedback with the nonlinear disturbance observer, `ct` —
//! computed torque, and optionally `pd` and `backstepping`). Each submodule has a `State`, the
//! free functions `init`, `reset`, `step`, and a unit type (`Hofa`, `Ct`, `Pd`, `Backstepping`)
//! implementing [`Controller`].
//!
//! ```
//! use armgen_runtime::control::{Controller, Status};
//!
//! /// One sample of a tracking loop, for any robot and any generated controller.
//! fn sample<C: Controller<N>, const N: usize>(
//!     state: &mut C::State,
//!     q: &[f64; N],
//!     qd: &[f64; N],
//!     reference: (&[f64; N], &[f64; N], &[f64; N]),
//! ) -> [f64; N] {
//!     let mut tau = [0.0; N];
//!     let status = C::step(state, q, qd, reference.0, reference.1, reference.2, &mut tau);
//!     if status.nonfinite() {
//!         // tau holds the documented safe torque; log and carry on (or stop the robot).
//!     }
//!     tau
//! }
//!
//! // A minimal controller, to show the trait; generated ones are implemented the same way.
//! struct Damping;
//! impl Controller<1> for Damping {
//!     type State = ();
//!     const NAME: &'static str = "damping";
//!     const DT: f64 = 1e-3;
//!     fn init() {}
//!     fn step(_: &mut (), _: &[f64; 1], qd: &[f64; 1], _: &[f64; 1], _: &[f64; 1], _: &[f64; 1], tau: &mut [f64; 1]) -> Status {
//!         tau[0] = -2.0 * qd[0];
//!         Status::OK
//!     }
//! }
//! let tau = sample::<Damping, 1>(&mut (), &[0.0], &[0.5], (&[0.0], &[0.0], &[0.0]));
//! assert_eq!(tau, [-1.0]);
//! ```

/// What happened in one controller step: a set of bits, [`Status::OK`] when empty.
///
/// The bit values are part of the generated C API too (`<NAME>_STATUS_*`), and equal these.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(transparent)]
#[must_use = "a controller step reports non-finite inputs and saturation through its status"]
pub struct Status(pub u32);

impl Status {
    /// Nothing to report: the torque is the control law's, within the limits.
    pub const OK: Status = Status(0);
    /// At least one joint's command was clipped to its torque limit (the state records which).
    pub const SATURATED: Status = Status(1);
    /// An input (q, q̇ or the reference) was NaN or infinite: the output is the safe torque and
    /// the controller state (observer) was not updated.
    pub const NONFINITE_INPUT: Status = Status(2);
    /// The inputs were finite but the law produced a non-finite value (overflow): handled like
    /// [`Status::NONFINITE_INPUT`].
    pub const NONFINITE_RESULT: Status = Status(4);

    /// True when no bit is set.
    pub const fn is_ok(self) -> bool {
        self.0 == 0
    }
    /// True when every bit of `other` is set in `self`.
    pub const fn contains(self, other: Status) -> bool {
        self.0 & other.0 == other.0
    }
    /// True when a torque was clipped.
    pub const fn saturated(self) -> bool {
        self.contains(Status::SATURATED)
    }
    /// True when the step fell back to the safe torque (non-finite input or result).
    pub const fn nonfinite(self) -> bool {
        self.0 & (Status::NONFINITE_INPUT.0 | Status::NONFINITE_RESULT.0) != 0
    }
    /// The union of two statuses.
    pub const fn union(self, other: Status) -> Status {
        Status(self.0 | other.0)
    }
}

impl core::ops::BitOr for Status {
    type Output = Status;
    fn bitor(self, rhs: Status) -> Status {
        self.union(rhs)
    }
}

impl core::ops::BitOrAssign for Status {
    fn bitor_assign(&mut self, rhs: Status) {
        *self = self.union(rhs);
    }
}

/// The scalar of a generated controller's arrays: `f64` (the default) or `f32` (controllers
/// generated with `--precision f32`, for single-precision FPUs such as the Cortex-M4F's).
pub trait Scalar: Copy + PartialEq + core::fmt::Debug + private::Sealed {
    /// Zero.
    const ZERO: Self;
}

impl Scalar for f64 {
    const ZERO: f64 = 0.0;
}

impl Scalar for f32 {
    const ZERO: f32 = 0.0;
}

mod private {
    pub trait Sealed {}
    impl Sealed for f64 {}
    impl Sealed for f32 {}
}

/// A generated joint-space tracking controller of a robot with `N` actuated joints, stepped once
/// per sample period [`Controller::DT`], on arrays of `T` (`f64` unless the controller was
/// generated in single precision: `Controller<N, f32>`).
///
/// Arrays are in the robot's joint order ([`crate::Dynamics::JOINT_NAMES`]), SI units. The
/// returned torque is the actuator command: with the default input matrix B = I it is the joint
/// torque (N m, or N for prismatic joints), clipped to the torque limits the controller was
/// generated with. The step is allocation-free, branch-light and never panics.
pub trait Controller<const N: usize, T: Scalar = f64> {
    /// Everything the controller remembers between samples (observer state, gain ramps, …).
    type State: Clone;
    /// Short name of the control law (`"hofa"`, `"ct"`, `"pd"`, `"backstepping"`).
    const NAME: &'static str;
    /// The sample period the controller was designed for (s).
    const DT: f64;
    /// A fresh state: time zero of every gain ramp, observer not started.
    fn init() -> Self::State;
    /// Puts `state` back to [`Controller::init`].
    fn reset(state: &mut Self::State) {
        *state = Self::init();
    }
    /// One sample: measured `q`, `qd`; reference position, velocity and acceleration; writes
    /// the command into `tau`. Call it once per [`Controller::DT`] and apply `tau` until the next
    /// call (zero-order hold): the disturbance observer assumes exactly that.
    fn step(
        state: &mut Self::State,
        q: &[T; N],
        qd: &[T; N],
        q_ref: &[T; N],
        qd_ref: &[T; N],
        qdd_ref: &[T; N],
        tau: &mut [T; N],
    ) -> Status;
    /// The latest disturbance estimate d̂ (N m); zero for laws without an observer.
    fn disturbance_estimate(_state: &Self::State) -> [T; N] {
        [T::ZERO; N]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_bits() {
        let s = Status::SATURATED | Status::NONFINITE_INPUT;
        assert!(s.saturated() && s.nonfinite() && !s.is_ok());
        assert!(s.contains(Status::SATURATED));
        assert!(!s.contains(Status::NONFINITE_RESULT));
        assert!(Status::OK.is_ok() && !Status::OK.nonfinite());
        assert!(Status::NONFINITE_RESULT.nonfinite());
        let mut t = Status::OK;
        t |= Status::NONFINITE_RESULT;
        assert_eq!(t.0, 4);
    }
}
