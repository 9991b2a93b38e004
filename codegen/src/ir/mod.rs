//! The one intermediate representation: a hash-consed expression DAG over `f64`.
//!
//! # Invariants
//! * Nodes live in an arena ([`Graph`]) and are named by [`Id`]s; **children always have smaller
//!   ids than their parents**, so the arena order is a topological order (checked by
//!   `debug_assert!` on insertion).
//! * Every node is unique: inserting a node equal to an existing one returns the existing id
//!   (hash-consing), so equal subexpressions are shared by construction — common-subexpression
//!   elimination is free.
//! * Nodes are folded on construction: constant arithmetic is evaluated, `x·0 = 0`, `x·1 = x`,
//!   `x·(−1) = −x`, `x ± 0 = x`, `−(−x) = x`, `x − x = 0`, negations are pulled outwards, nested
//!   constant factors are merged and commutative operands are ordered, so that equal values built
//!   in different ways tend to meet in one node. `0` and `1` are exact: a structural zero never
//!   reaches a back end as an operation.
//! * Constants are stored by bit pattern with `-0.0` normalised to `0.0`; nothing in the graph is
//!   NaN or infinite (constant folding that would produce one is a bug and panics in debug).
//!
//! Passes ([`diff`], [`schedule`]) read and extend the graph; [`eval`] interprets it numerically.

pub mod diff;
pub mod eval;
pub mod schedule;
pub mod sym;

use std::cell::RefCell;
use std::collections::HashMap;

pub use sym::{Scalar, Sym};

/// Handle of a node in a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id(u32);

impl Id {
    /// Position of the node in the arena.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// One operation of the DAG.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A constant, as the bits of an `f64` (never `-0.0`, never NaN).
    Const(u64),
    /// Element `index` of input array `arg` of the function being traced.
    Input {
        /// Which input array (e.g. 0 = q, 1 = q̇).
        arg: u16,
        /// Element of that array.
        index: u16,
    },
    /// `a + b`
    Add(Id, Id),
    /// `a − b`
    Sub(Id, Id),
    /// `a · b`
    Mul(Id, Id),
    /// `a / b`
    Div(Id, Id),
    /// `−a`
    Neg(Id),
    /// `sin a`
    Sin(Id),
    /// `cos a`
    Cos(Id),
    /// `√a`
    Sqrt(Id),
    /// `tanh a` (the smooth Coulomb friction of the drive train)
    Tanh(Id),
    /// `min(a, b)` (branch-free saturation; not differentiable)
    Min(Id, Id),
    /// `max(a, b)` (branch-free saturation; not differentiable)
    Max(Id, Id),
}

impl Node {
    /// The operands of this node.
    pub fn children(&self) -> impl Iterator<Item = Id> {
        let (a, b) = match *self {
            Node::Const(_) | Node::Input { .. } => (None, None),
            Node::Add(a, b)
            | Node::Sub(a, b)
            | Node::Mul(a, b)
            | Node::Div(a, b)
            | Node::Min(a, b)
            | Node::Max(a, b) => (Some(a), Some(b)),
            Node::Neg(a) | Node::Sin(a) | Node::Cos(a) | Node::Sqrt(a) | Node::Tanh(a) => (Some(a), None),
        };
        a.into_iter().chain(b)
    }
}

#[derive(Default)]
struct Arena {
    nodes: Vec<Node>,
    lookup: HashMap<Node, Id>,
}

/// The arena of hash-consed nodes. Interior mutability lets many [`Sym`] handles share it.
#[derive(Default)]
pub struct Graph {
    inner: RefCell<Arena>,
}

fn norm(v: f64) -> u64 {
    debug_assert!(v.is_finite(), "non-finite constant {v} in the expression graph");
    if v == 0.0 {
        0
    } else {
        v.to_bits()
    }
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.inner.borrow().nodes.len()
    }

    /// True when the graph has no node.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The node behind `id`.
    pub fn node(&self, id: Id) -> Node {
        self.inner.borrow().nodes[id.index()]
    }

    /// The constant value of `id`, if it is a constant.
    pub fn as_const(&self, id: Id) -> Option<f64> {
        match self.node(id) {
            Node::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    /// Wraps an id as a symbolic scalar bound to this graph.
    pub fn sym(&self, id: Id) -> Sym<'_> {
        Sym::new(self, id)
    }

    fn intern(&self, node: Node) -> Id {
        let mut arena = self.inner.borrow_mut();
        if let Some(&id) = arena.lookup.get(&node) {
            return id;
        }
        let id = Id(u32::try_from(arena.nodes.len()).expect("expression graph exceeds 2^32 nodes"));
        debug_assert!(node.children().all(|c| c < id), "children must precede parents");
        arena.nodes.push(node);
        arena.lookup.insert(node, id);
        id
    }

    /// The constant `v`.
    pub fn constant(&self, v: f64) -> Id {
        self.intern(Node::Const(norm(v)))
    }

    /// Input element `index` of argument `arg`.
    pub fn input(&self, arg: u16, index: u16) -> Id {
        self.intern(Node::Input { arg, index })
    }

    fn is(&self, id: Id, v: f64) -> bool {
        self.as_const(id) == Some(v)
    }

    fn neg_of(&self, id: Id) -> Option<Id> {
        match self.node(id) {
            Node::Neg(x) => Some(x),
            _ => None,
        }
    }

    /// `a + b`, folded.
    pub fn add(&self, a: Id, b: Id) -> Id {
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            return self.constant(x + y);
        }
        if self.is(a, 0.0) {
            return b;
        }
        if self.is(b, 0.0) {
            return a;
        }
        // Keep literals nonnegative: x + (−c) = x − c.
        for (c, x) in [(a, b), (b, a)] {
            if let Some(v) = self.as_const(c) {
                if v < 0.0 {
                    return self.sub(x, self.constant(-v));
                }
            }
        }
        // (x + c1) + c2 = x + (c1 + c2); c1·x + c2·x = (c1 + c2)·x.
        for (l, r) in [(a, b), (b, a)] {
            if let (Node::Add(p, x), Some(c2)) = (self.node(l), self.as_const(r)) {
                if let Some(c1) = self.as_const(p) {
                    return self.add(x, self.constant(c1 + c2));
                }
            }
        }
        if let (Node::Mul(c1, x), Node::Mul(c2, y)) = (self.node(a), self.node(b)) {
            if let (Some(k1), Some(k2), true) = (self.as_const(c1), self.as_const(c2), x == y) {
                return self.mul(self.constant(k1 + k2), x);
            }
        }
        match (self.neg_of(a), self.neg_of(b)) {
            (Some(x), Some(y)) => {
                let s = self.add(x, y);
                return self.neg(s);
            }
            (Some(x), None) => return self.sub(b, x),
            (None, Some(y)) => return self.sub(a, y),
            (None, None) => {}
        }
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        self.intern(Node::Add(a, b))
    }

    /// `a − b`, folded.
    pub fn sub(&self, a: Id, b: Id) -> Id {
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            return self.constant(x - y);
        }
        if a == b {
            return self.constant(0.0);
        }
        if self.is(b, 0.0) {
            return a;
        }
        if self.is(a, 0.0) {
            return self.neg(b);
        }
        if let Some(y) = self.neg_of(b) {
            return self.add(a, y);
        }
        if let Some(x) = self.neg_of(a) {
            let s = self.add(x, b);
            return self.neg(s);
        }
        // Keep literals nonnegative: x − (−c) = x + c, (−c) − x = −(c + x).
        if let Some(v) = self.as_const(b) {
            if v < 0.0 {
                return self.add(a, self.constant(-v));
            }
        }
        if let Some(v) = self.as_const(a) {
            if v < 0.0 {
                let s = self.add(self.constant(-v), b);
                return self.neg(s);
            }
        }
        self.intern(Node::Sub(a, b))
    }

    /// `a · b`, folded.
    pub fn mul(&self, a: Id, b: Id) -> Id {
        let (a, b) = match (self.as_const(a), self.as_const(b)) {
            (Some(x), Some(y)) => return self.constant(x * y),
            (None, Some(_)) => (b, a),
            _ => (a, b),
        };
        // From here, if any operand is constant it is `a`.
        if let Some(x) = self.as_const(a) {
            if x == 0.0 {
                return a;
            }
            if x == 1.0 {
                return b;
            }
            if x == -1.0 {
                return self.neg(b);
            }
            if x < 0.0 {
                let p = self.mul(self.constant(-x), b);
                return self.neg(p);
            }
            if let Node::Mul(c, y) = self.node(b) {
                if let Some(cv) = self.as_const(c) {
                    return self.mul(self.constant(x * cv), y);
                }
            }
        }
        match (self.neg_of(a), self.neg_of(b)) {
            (Some(x), Some(y)) => return self.mul(x, y),
            (Some(x), None) => {
                let p = self.mul(x, b);
                return self.neg(p);
            }
            (None, Some(y)) => {
                let p = self.mul(a, y);
                return self.neg(p);
            }
            (None, None) => {}
        }
        let (a, b) = if self.as_const(a).is_some() || a <= b { (a, b) } else { (b, a) };
        self.intern(Node::Mul(a, b))
    }

    /// `a / b`, folded; division by a constant becomes multiplication by its reciprocal.
    pub fn div(&self, a: Id, b: Id) -> Id {
        if let Some(y) = self.as_const(b) {
            assert!(y != 0.0, "division by the constant zero");
            return self.mul(a, self.constant(1.0 / y));
        }
        if self.is(a, 0.0) {
            return a;
        }
        if a == b {
            return self.constant(1.0);
        }
        if let Some(y) = self.neg_of(b) {
            let q = self.div(a, y);
            return self.neg(q);
        }
        if let Some(x) = self.neg_of(a) {
            let q = self.div(x, b);
            return self.neg(q);
        }
        if let Some(v) = self.as_const(a) {
            if v < 0.0 {
                let q = self.div(self.constant(-v), b);
                return self.neg(q);
            }
        }
        self.intern(Node::Div(a, b))
    }

    /// `−a`, folded.
    pub fn neg(&self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(bits) => self.constant(-f64::from_bits(bits)),
            Node::Neg(x) => x,
            Node::Sub(x, y) => self.sub(y, x),
            _ => self.intern(Node::Neg(a)),
        }
    }

    /// `sin a`, folded.
    pub fn sin(&self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(bits) => self.constant(f64::from_bits(bits).sin()),
            Node::Neg(x) => {
                let s = self.sin(x);
                self.neg(s)
            }
            _ => self.intern(Node::Sin(a)),
        }
    }

    /// `cos a`, folded.
    pub fn cos(&self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(bits) => self.constant(f64::from_bits(bits).cos()),
            Node::Neg(x) => self.cos(x),
            _ => self.intern(Node::Cos(a)),
        }
    }

    /// `min(a, b)`, folded for constants and equal operands.
    pub fn min(&self, a: Id, b: Id) -> Id {
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            return self.constant(x.min(y));
        }
        if a == b {
            return a;
        }
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        self.intern(Node::Min(a, b))
    }

    /// `max(a, b)`, folded for constants and equal operands.
    pub fn max(&self, a: Id, b: Id) -> Id {
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            return self.constant(x.max(y));
        }
        if a == b {
            return a;
        }
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        self.intern(Node::Max(a, b))
    }

    /// `√a`, folded.
    pub fn sqrt(&self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(bits) => self.constant(f64::from_bits(bits).sqrt()),
            _ => self.intern(Node::Sqrt(a)),
        }
    }

    /// `tanh a`, folded (odd: `tanh(−x) = −tanh x`, so negations are pulled outwards).
    pub fn tanh(&self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(bits) => self.constant(f64::from_bits(bits).tanh()),
            Node::Neg(x) => {
                let t = self.tanh(x);
                self.neg(t)
            }
            _ => self.intern(Node::Tanh(a)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_consing_shares_equal_nodes() {
        let g = Graph::new();
        let x = g.input(0, 0);
        let y = g.input(0, 1);
        let a = g.mul(x, y);
        let b = g.mul(y, x);
        assert_eq!(a, b);
        let s1 = g.add(a, x);
        let s2 = g.add(x, b);
        assert_eq!(s1, s2);
    }

    #[test]
    fn structural_zeros_and_ones_fold() {
        let g = Graph::new();
        let x = g.input(0, 0);
        let zero = g.constant(0.0);
        let one = g.constant(1.0);
        assert_eq!(g.mul(x, zero), zero);
        assert_eq!(g.mul(one, x), x);
        assert_eq!(g.add(x, zero), x);
        assert_eq!(g.sub(x, x), zero);
        let nx = g.neg(x);
        assert_eq!(g.neg(nx), x);
        assert_eq!(g.mul(g.constant(-1.0), x), nx);
        assert_eq!(g.constant(-0.0), zero);
        let two_x = g.mul(g.constant(2.0), x);
        let six_x = g.mul(g.constant(3.0), two_x);
        assert_eq!(g.node(six_x), Node::Mul(g.constant(6.0), x));
        assert_eq!(g.as_const(g.mul(g.constant(2.0), g.constant(4.0))), Some(8.0));
    }

    #[test]
    fn negations_are_pulled_outwards() {
        let g = Graph::new();
        let x = g.input(0, 0);
        let y = g.input(0, 1);
        let nx = g.neg(x);
        let ny = g.neg(y);
        assert_eq!(g.mul(nx, ny), g.mul(x, y));
        assert_eq!(g.add(x, ny), g.sub(x, y));
        assert_eq!(g.sub(x, ny), g.add(x, y));
        assert_eq!(g.neg(g.sub(x, y)), g.sub(y, x));
    }
}
