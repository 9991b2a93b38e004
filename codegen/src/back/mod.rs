//! Back ends: print scheduled [`Function`]s as C or Rust. They never see a robot file: they get
//! a [`Unit`] (names, joint list, functions) and their own options.

pub mod c;
pub mod names;
pub mod plan;
pub mod rust;

use crate::error::{Error, Result};
use crate::ir::schedule::{Dim, Function, OpCount};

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

/// Checks that every array dimension of `f` agrees with its [`Dim`]: a [`Dim::Dof`] is `dof` long,
/// a [`Dim::Size`] is one of `sizes` with its value. The back ends print the name a `Dim` gives,
/// so a disagreement would declare an array of the wrong length: an internal error, never
/// printed.
pub(crate) fn check_dims(f: &Function, dof: usize, sizes: &[Size], backend: &'static str) -> Result<()> {
    for p in f.inputs.iter().chain(&f.outputs) {
        for (n, dim) in p.sized_dims() {
            let ok = match dim {
                Dim::Dof => n == dof,
                Dim::Size(name) => sizes.iter().any(|z| z.name == *name && z.value == n),
                Dim::Fixed => true,
            };
            if !ok {
                return Err(Error::Backend {
                    backend,
                    message: format!(
                        "{}: a dimension of parameter {} is {n} long but marked {dim:?} (DOF {dof}, sizes {:?})",
                        f.name,
                        p.name,
                        sizes.iter().map(|z| (&z.name, z.value)).collect::<Vec<_>>()
                    ),
                });
            }
        }
        if p.dims.len() != p.sized_dims().len() {
            return Err(Error::Backend { backend, message: format!("{}: parameter {} lacks a Dim", f.name, p.name) });
        }
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::{check_dims, Size};
    use crate::ir::schedule::{Dim, Function, Param, Shape};
    use crate::ir::Graph;

    /// `y = x + x` with `x` of `len` elements, its dimension marked `dim` on both sides.
    fn doubled(len: usize, dim: Dim) -> Function {
        let g = Graph::new();
        let p = |name: &str| Param {
            name: name.into(),
            shape: Shape::Vector(len),
            dims: vec![dim.clone()],
            doc: String::new(),
        };
        let y = (0..len as u16).map(|i| g.add(g.input(0, i), g.input(0, i))).collect();
        Function::build(&g, "doubled", "", vec![(0, p("x"))], vec![(p("y"), y)])
    }

    #[test]
    fn a_dimension_that_disagrees_with_its_meaning_is_an_internal_error() {
        let sizes = [Size { name: "NBASE".into(), value: 6, doc: String::new() }];
        assert!(check_dims(&doubled(6, Dim::Size("NBASE".into())), 2, &sizes, "C").is_ok());
        assert!(check_dims(&doubled(2, Dim::Dof), 2, &sizes, "C").is_ok());
        assert!(check_dims(&doubled(6, Dim::Fixed), 2, &sizes, "C").is_ok());
        for (f, what) in [
            (doubled(5, Dim::Size("NBASE".into())), "a size of another value"),
            (doubled(6, Dim::Size("NPARAMS".into())), "a size the unit does not define"),
            (doubled(6, Dim::Dof), "the DOF of another robot"),
        ] {
            let e = check_dims(&f, 2, &sizes, "C").expect_err(what).to_string();
            assert!(e.contains("parameter x") && e.contains("internal error"), "{what}: {e}");
        }
    }
}
