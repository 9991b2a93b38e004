//! # armgen-cli
//!
//! The `armgen` command line and the tools behind it, kept out of the `armgen` library that
//! build scripts compile: [`check_c`] (the emitted C compiled and run against the reference),
//! [`stats`] (code size against Featherstone's counts), [`bundle`] (the committed `generated/`
//! crate), [`random`] (random robots for property tests and the scaling study) and, with the
//! default feature `simulate`, [`simulate`] (closed-loop runs of the generated controllers); [`excite`]
//! (excitation trajectories) and [`identify`] (parameter identification from logged data).
#![warn(missing_docs)]

pub use armgen::bundle;
pub mod check_c;
pub mod excite;
pub mod identify;
pub mod random;
#[cfg(feature = "simulate")]
pub mod simulate;
pub mod stats;
