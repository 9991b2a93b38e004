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
    /// The line saying which functions the unit holds (its function groups, plain text).
    pub contents: String,
    /// Joint names in order.
    pub joints: Vec<String>,
    /// Link names of the task-space frames, in the order of their functions.
    pub frames: Vec<String>,
    /// The functions.
    pub functions: Vec<Function>,
    /// Named sizes besides the DOF (`#define <NAME>_<size>` in C, `pub const <size>: usize` in
    /// Rust), e.g. the parameter counts.
    pub sizes: Vec<Size>,
    /// Constant tables (`const <real> <name>_<table>[…]` in C, `pub const <TABLE>` in Rust).
    pub tables: Vec<Table>,
}

/// A named size of a unit.
#[derive(Clone, Debug)]
pub struct Size {
    /// Upper-case name, e.g. `NPARAMS` (legal in C and Rust).
    pub name: String,
    /// Value.
    pub value: usize,
    /// One-line description (plain text; escaped by the back ends).
    pub doc: String,
}

/// A constant table of a unit.
#[derive(Clone, Debug)]
pub struct Table {
    /// Lower-case name, e.g. `base_params` (legal in C and Rust).
    pub name: String,
    /// Description lines (plain text; escaped by the back ends).
    pub doc: Vec<String>,
    /// Length as a product of size names, e.g. `["NBASE", "NPARAMS"]`.
    pub dims: Vec<String>,
    /// The values.
    pub values: Vec<f64>,
}

/// `items` as lines of at most about `width` characters, each item followed by a comma (table
/// initializers: thousands of entries stay a few hundred lines).
pub fn wrap_list(items: &[String], width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for it in items {
        if !line.is_empty() && line.len() + it.len() + 2 > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(it);
        line.push(',');
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// One-line operation summary used in comments.
pub fn ops_comment(c: &OpCount) -> String {
    let tanh = if c.tanh > 0 { format!(", {} tanh", c.tanh) } else { String::new() };
    format!("{} add/sub, {} mul, {} div, {} neg, {} sin/cos, {} sqrt{tanh}", c.add, c.mul, c.div, c.neg, c.trig, c.sqrt)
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
