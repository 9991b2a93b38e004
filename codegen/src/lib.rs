//! # armgen
//!
//! Robot description (a URDF, a DH table or an MJCF file) → symbolic dynamics (a hash-consed
//! expression DAG) → flat, allocation-free Rust and C.
//!
//! The folders follow the pipeline: [`front`] (parsers) → [`desc`] (the description they share)
//! → [`model`] (the derivation model) → [`derive`](mod@derive) (algorithms traced into the [`ir`]) →
//! [`ir::schedule`] (straight-line functions) → [`back`] (printers). [`Config`] drives it.
//!
//! This is the crate a `build.rs` compiles (with [`bundle`], several robots from one manifest);
//! the tools (the `armgen` command line with its C harness, `stats`, `simulate`, `excite` and
//! `identify`) live in the `armgen-cli` crate. [`functions`] names the function groups a unit
//! can hold; only those asked for are traced.
#![warn(missing_docs)]

pub mod back;
pub mod build_script;
pub mod bundle;
pub mod check;
pub mod control;
pub mod derive;
pub mod desc;
pub mod error;
pub mod files;
pub mod front;
pub mod functions;
pub mod generate;
pub mod ir;
pub mod model;
pub mod options;
pub mod params;

pub use error::{Error, Result};
pub use generate::{Checked, Config, Lang, Output};
