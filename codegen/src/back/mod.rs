//! Back ends: print scheduled [`Function`]s as C or Rust. They never see a robot file: they get
//! a [`Unit`] (names, joint list, functions) and their own options.

pub mod c;
pub mod names;
pub mod plan;
pub mod rust;

use crate::ir::schedule::{Function, OpCount};

/// Floating-point precision of the emitted code.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Precision {
    /// `double` / `f64`.
    #[default]
    F64,
    /// `float` / `f32`.
    F32,
}

/// Everything a back end prints: a robot's scheduled functions and their context.
#[derive(Clone, Debug)]
pub struct Unit {
    /// Identifier prefix / module name (legal in C and Rust, see [`names::snake`]).
    pub name: String,
    /// Human-readable title line (robot name and DOF).
    pub title: String,
    /// The `@generated` banner: generator, version and input file.
    pub banner: String,
    /// Joint names in order.
    pub joints: Vec<String>,
    /// Link names of the task-space frames, in the order of their functions.
    pub frames: Vec<String>,
    /// The functions.
    pub functions: Vec<Function>,
}

/// One-line operation summary used in comments.
pub fn ops_comment(c: &OpCount) -> String {
    format!("{} add/sub, {} mul, {} div, {} neg, {} sin/cos, {} sqrt", c.add, c.mul, c.div, c.neg, c.trig, c.sqrt)
}

/// Shortest decimal that round-trips to `v` in the target precision, legal in C and Rust.
pub fn float_literal(v: f64, precision: Precision) -> String {
    let s = match precision {
        Precision::F64 => format!("{v:?}"),
        Precision::F32 => format!("{:?}", v as f32),
    };
    // `{:?}` prints e.g. `1e-5` and `1.0`; both are valid in C and Rust.
    s
}
