//! [`Sym`], a symbolic scalar that records every operation into a [`Graph`], and the
//! [`Scalar`] trait that the dynamics algorithms are written against, so the same algorithm runs
//! on `f64` (for quick checks) and on `Sym` (to trace it into the IR).

use super::{Graph, Id};
use std::fmt;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// The scalar interface of the traced algorithms.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// The constant `v`, in the same context (graph) as `self`.
    fn lit(&self, v: f64) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Hyperbolic tangent.
    fn tanh(self) -> Self;
    /// True when the value is known to be exactly zero (a structural zero).
    fn is_zero(&self) -> bool;
    /// The constant zero in `self`'s context.
    fn zero(&self) -> Self {
        self.lit(0.0)
    }
}

impl Scalar for f64 {
    fn lit(&self, v: f64) -> Self {
        v
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
    fn is_zero(&self) -> bool {
        *self == 0.0
    }
}

/// A symbolic scalar: a node of a [`Graph`]. Arithmetic on it inserts folded, hash-consed nodes.
#[derive(Clone, Copy)]
pub struct Sym<'g> {
    graph: &'g Graph,
    id: Id,
}

impl<'g> Sym<'g> {
    /// Wraps `id` of `graph`.
    pub fn new(graph: &'g Graph, id: Id) -> Self {
        Sym { graph, id }
    }
    /// The node id.
    pub fn id(self) -> Id {
        self.id
    }
    /// The graph this scalar lives in.
    pub fn graph(self) -> &'g Graph {
        self.graph
    }
    fn wrap(self, id: Id) -> Self {
        Sym { graph: self.graph, id }
    }
}

impl fmt::Debug for Sym<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Sym({:?} = {:?})", self.id, self.graph.node(self.id))
    }
}

macro_rules! binop {
    ($tr:ident, $m:ident, $atr:ident, $am:ident, $g:ident) => {
        impl<'g> $tr for Sym<'g> {
            type Output = Sym<'g>;
            fn $m(self, rhs: Sym<'g>) -> Sym<'g> {
                debug_assert!(std::ptr::eq(self.graph, rhs.graph), "mixing graphs");
                self.wrap(self.graph.$g(self.id, rhs.id))
            }
        }
        impl<'g> $atr for Sym<'g> {
            fn $am(&mut self, rhs: Sym<'g>) {
                *self = $tr::$m(*self, rhs);
            }
        }
    };
}
binop!(Add, add, AddAssign, add_assign, add);
binop!(Sub, sub, SubAssign, sub_assign, sub);
binop!(Mul, mul, MulAssign, mul_assign, mul);

impl<'g> Div for Sym<'g> {
    type Output = Sym<'g>;
    fn div(self, rhs: Sym<'g>) -> Sym<'g> {
        self.wrap(self.graph.div(self.id, rhs.id))
    }
}

impl<'g> Neg for Sym<'g> {
    type Output = Sym<'g>;
    fn neg(self) -> Sym<'g> {
        self.wrap(self.graph.neg(self.id))
    }
}

impl<'g> Sym<'g> {
    /// `min(self, other)`.
    pub fn min(self, other: Sym<'g>) -> Sym<'g> {
        self.wrap(self.graph.min(self.id, other.id))
    }
    /// `max(self, other)`.
    pub fn max(self, other: Sym<'g>) -> Sym<'g> {
        self.wrap(self.graph.max(self.id, other.id))
    }
}

impl Scalar for Sym<'_> {
    fn lit(&self, v: f64) -> Self {
        self.wrap(self.graph.constant(v))
    }
    fn sin(self) -> Self {
        self.wrap(self.graph.sin(self.id))
    }
    fn cos(self) -> Self {
        self.wrap(self.graph.cos(self.id))
    }
    fn sqrt(self) -> Self {
        self.wrap(self.graph.sqrt(self.id))
    }
    fn tanh(self) -> Self {
        self.wrap(self.graph.tanh(self.id))
    }
    fn is_zero(&self) -> bool {
        self.graph.as_const(self.id) == Some(0.0)
    }
}
