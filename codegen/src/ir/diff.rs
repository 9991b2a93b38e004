//! Forward-mode symbolic differentiation on the DAG.
//!
//! [`jvp`] computes directional derivatives of a set of roots: every input element is given a
//! tangent (or none, meaning zero), and each reachable node gets the derivative node that the
//! chain rule gives. Results are new hash-consed nodes in the same graph, so derivatives share
//! subexpressions with the values (`d sin q = cos q · dq` reuses the existing `cos q`), and
//! structural zeros in the tangents prune whole subgraphs.

use super::{Graph, Id, Node};

/// Directional derivative of each of `roots`, with `tangent(arg, index)` the derivative of input
/// element (`arg`, `index`) (`None` = 0). Returns one id per root (the constant 0 where the root
/// does not depend on any seeded input).
pub fn jvp(graph: &Graph, roots: &[Id], tangent: impl Fn(u16, u16) -> Option<Id>) -> Vec<Id> {
    let Some(max) = roots.iter().copied().max() else {
        return Vec::new();
    };
    // The nodes reachable from the roots, found by a depth-first walk (cost proportional to
    // what is reachable, not to the whole graph, which matters when one graph holds many
    // functions and this runs once per direction), then sorted: children precede parents.
    let n = max.index() + 1;
    let mut seen = vec![false; n];
    let mut order = Vec::new();
    let mut stack: Vec<Id> = roots.to_vec();
    while let Some(x) = stack.pop() {
        if seen[x.index()] {
            continue;
        }
        seen[x.index()] = true;
        order.push(x);
        stack.extend(graph.node(x).children().filter(|c| !seen[c.index()]));
    }
    order.sort_unstable();
    let mut d: Vec<Option<Id>> = vec![None; n];
    for id in order {
        let i = id.index();
        let get = |x: Id, d: &[Option<Id>]| d[x.index()];
        d[i] = match graph.node(id) {
            Node::Const(_) => None,
            Node::Input { arg, index } => tangent(arg, index),
            Node::Add(a, b) => match (get(a, &d), get(b, &d)) {
                (None, None) => None,
                (Some(x), None) | (None, Some(x)) => Some(x),
                (Some(x), Some(y)) => Some(graph.add(x, y)),
            },
            Node::Sub(a, b) => match (get(a, &d), get(b, &d)) {
                (None, None) => None,
                (Some(x), None) => Some(x),
                (None, Some(y)) => Some(graph.neg(y)),
                (Some(x), Some(y)) => Some(graph.sub(x, y)),
            },
            Node::Mul(a, b) => {
                let l = get(a, &d).map(|da| graph.mul(da, b));
                let r = get(b, &d).map(|db| graph.mul(a, db));
                match (l, r) {
                    (None, None) => None,
                    (Some(x), None) | (None, Some(x)) => Some(x),
                    (Some(x), Some(y)) => Some(graph.add(x, y)),
                }
            }
            Node::Div(a, b) => {
                // d(a/b) = (da − (a/b) db) / b
                let num = match (get(a, &d), get(b, &d)) {
                    (None, None) => None,
                    (Some(da), None) => Some(da),
                    (da, Some(db)) => {
                        let t = graph.mul(id, db);
                        Some(match da {
                            Some(da) => graph.sub(da, t),
                            None => graph.neg(t),
                        })
                    }
                };
                num.map(|x| graph.div(x, b))
            }
            Node::Neg(a) => get(a, &d).map(|x| graph.neg(x)),
            Node::Sin(a) => get(a, &d).map(|x| graph.mul(graph.cos(a), x)),
            Node::Cos(a) => get(a, &d).map(|x| {
                let s = graph.mul(graph.sin(a), x);
                graph.neg(s)
            }),
            Node::Min(a, b) | Node::Max(a, b) => {
                assert!(
                    get(a, &d).is_none() && get(b, &d).is_none(),
                    "min/max (saturation) are not differentiable; differentiate before saturating"
                );
                None
            }
            // d tanh a = (1 − tanh² a) da
            Node::Tanh(a) => get(a, &d).map(|x| {
                let one = graph.constant(1.0);
                let slope = graph.sub(one, graph.mul(id, id));
                graph.mul(slope, x)
            }),
            Node::Sqrt(a) => get(a, &d).map(|x| {
                let two_root = graph.mul(graph.constant(2.0), id);
                graph.div(x, two_root)
            }),
        };
        // A derivative that folded to the constant zero is a structural zero.
        if let Some(x) = d[i] {
            if graph.as_const(x) == Some(0.0) {
                d[i] = None;
            }
        }
    }
    roots.iter().map(|r| d[r.index()].unwrap_or_else(|| graph.constant(0.0))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::eval::Evaluator;

    #[test]
    fn derivative_matches_finite_difference() {
        let g = Graph::new();
        let x = g.input(0, 0);
        let y = g.input(0, 1);
        // f = sin(x)·y / (1 + x²) − sqrt(y)·cos(x)
        let num = g.mul(g.sin(x), y);
        let den = g.add(g.constant(1.0), g.mul(x, x));
        let f = g.sub(g.div(num, den), g.mul(g.sqrt(y), g.cos(x)));
        let dfdx = jvp(&g, &[f], |a, i| (a == 0 && i == 0).then(|| g.constant(1.0)))[0];
        let at = |xv: f64, yv: f64, node: Id| {
            let inputs = [vec![xv, yv]];
            Evaluator::new(&g, &inputs).value(node)
        };
        let (x0, y0, h) = (0.7, 1.3, 1e-6);
        let fd = (at(x0 + h, y0, f) - at(x0 - h, y0, f)) / (2.0 * h);
        assert!((at(x0, y0, dfdx) - fd).abs() < 1e-8);
    }

    #[test]
    fn unseeded_inputs_give_structural_zero() {
        let g = Graph::new();
        let x = g.input(0, 0);
        let y = g.input(1, 0);
        let f = g.mul(g.sin(x), y);
        let d = jvp(&g, &[f], |a, _| (a == 1).then(|| g.constant(0.0)))[0];
        assert_eq!(g.as_const(d), Some(0.0));
    }
}
