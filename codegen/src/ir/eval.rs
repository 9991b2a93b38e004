//! A numeric interpreter of the IR: evaluates nodes for given input arrays. Used by tests and by
//! `armgen check` to validate the expressions independently of any back end.

use super::{Graph, Id, Node};

/// Evaluates nodes of a graph on fixed inputs, memoising every value it computes.
pub struct Evaluator<'a> {
    graph: &'a Graph,
    inputs: &'a [Vec<f64>],
    memo: Vec<Option<f64>>,
}

impl<'a> Evaluator<'a> {
    /// An evaluator where input `arg` element `i` is `inputs[arg][i]`.
    pub fn new(graph: &'a Graph, inputs: &'a [Vec<f64>]) -> Self {
        Evaluator { graph, inputs, memo: vec![None; graph.len()] }
    }

    /// The value of `id`. Panics if an input it needs was not given.
    pub fn value(&mut self, id: Id) -> f64 {
        if let Some(v) = self.memo.get(id.index()).copied().flatten() {
            return v;
        }
        if self.memo.len() < self.graph.len() {
            self.memo.resize(self.graph.len(), None);
        }
        // Children precede parents: evaluate every node up to `id` that is not memoised yet,
        // iteratively (no recursion depth issues on deep graphs).
        let mut stack = vec![id];
        while let Some(&top) = stack.last() {
            if self.memo[top.index()].is_some() {
                stack.pop();
                continue;
            }
            let node = self.graph.node(top);
            let pending: Vec<Id> = node.children().filter(|c| self.memo[c.index()].is_none()).collect();
            if !pending.is_empty() {
                stack.extend(pending);
                continue;
            }
            let v = |x: Id| self.memo[x.index()].unwrap_or(f64::NAN);
            let val = match node {
                Node::Const(bits) => f64::from_bits(bits),
                Node::Input { arg, index } => self.inputs[arg as usize][index as usize],
                Node::Add(a, b) => v(a) + v(b),
                Node::Sub(a, b) => v(a) - v(b),
                Node::Mul(a, b) => v(a) * v(b),
                Node::Div(a, b) => v(a) / v(b),
                Node::Neg(a) => -v(a),
                Node::Sin(a) => v(a).sin(),
                Node::Cos(a) => v(a).cos(),
                Node::Sqrt(a) => v(a).sqrt(),
                Node::Tanh(a) => v(a).tanh(),
                Node::Min(a, b) => v(a).min(v(b)),
                Node::Max(a, b) => v(a).max(v(b)),
            };
            self.memo[top.index()] = Some(val);
            stack.pop();
        }
        self.memo[id.index()].unwrap_or(f64::NAN)
    }
}
