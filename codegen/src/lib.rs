//! # armgen
//!
//! Robot description (URDF or DH table) → symbolic dynamics (a hash-consed expression DAG) →
//! flat, allocation-free Rust and C.
//!
//! The folders follow the pipeline: [`front`] (parsers) → [`desc`] (the description they share)
//! → [`model`] (the derivation model) → [`derive`](mod@derive) (algorithms traced into the [`ir`]) →
//! [`ir::schedule`] (straight-line functions) → [`back`] (printers). [`Config`] drives it.
//!
//! This is the crate a `build.rs` compiles; the tools (the `armgen` command line with its C
//! harness, `stats`, `simulate` and `bundle`) live in the `armgen-cli` crate.
#![warn(missing_docs)]

pub mod back;
pub mod build_script;
pub mod check;
pub mod control;
pub mod derive;
pub mod desc;
pub mod error;
pub mod front;
pub mod generate;
pub mod ir;
pub mod model;
pub mod params;

pub use error::{Error, Result};
pub use generate::{Checked, Config, Lang, Output};
