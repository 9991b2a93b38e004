//! Scheduling: turns the outputs of a traced function into a straight-line program.
//!
//! [`Function::build`] keeps only the nodes reachable from the outputs (dead-code removal),
//! orders them topologically (arena order, which is the deterministic order the algorithm created
//! them in), and gives every non-leaf node one SSA temporary. Constants and input elements are
//! leaves: back ends print them inline. Names of temporaries are decided here (`s3`/`c3` for
//! `sin`/`cos` of input element 3 of the first argument, `t0`, `t1`, … otherwise), so every back
//! end prints the same program.

use super::{Graph, Id, Node};
use serde::Serialize;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Shape of an array parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// A vector of `n` elements.
    Vector(usize),
    /// A `rows × cols` matrix (row-major in C, `[[_; cols]; rows]` in Rust).
    Matrix(usize, usize),
}

impl Shape {
    /// Number of elements.
    pub fn len(&self) -> usize {
        match *self {
            Shape::Vector(n) => n,
            Shape::Matrix(r, c) => r * c,
        }
    }
    /// True when the shape holds no element.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// What one dimension of a [`Param`] counts. Back ends print a dimension's size from this, never
/// by comparing its value with the unit's sizes: a 6-row Jacobian stays `6` on a robot whose
/// number of base parameters is 6.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Dim {
    /// The robot's degrees of freedom (`<NAME>_DOF` in C, `DOF` in Rust).
    Dof,
    /// A named size of the unit (one of `Unit::sizes`, e.g. `NBASE`): `<NAME>_<size>` in C, the
    /// constant `<size>` in Rust.
    Size(String),
    /// A number of its own, printed as the number: the 6 rows of a twist, the 4 × 4 of a pose, a
    /// controller's own counts.
    Fixed,
}

/// An input or output array of a generated function.
#[derive(Clone, Debug)]
pub struct Param {
    /// Identifier (already legal in every back end).
    pub name: String,
    /// Array shape.
    pub shape: Shape,
    /// The meaning of each dimension of `shape`: one for a vector, rows then columns for a matrix.
    pub dims: Vec<Dim>,
    /// One-line description with units.
    pub doc: String,
}

impl Param {
    /// The dimensions of `shape` with their meanings: `(size, meaning)` for each, one for a vector,
    /// rows then columns for a matrix.
    pub fn sized_dims(&self) -> Vec<(usize, &Dim)> {
        let sizes = match self.shape {
            Shape::Vector(n) => vec![n],
            Shape::Matrix(r, c) => vec![r, c],
        };
        sizes.into_iter().zip(&self.dims).collect()
    }
}

/// An operand of a statement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Operand {
    /// A temporary, by index into [`Function::temps`].
    Temp(usize),
    /// Flat element `index` of input parameter `arg`.
    Input {
        /// Index into [`Function::inputs`].
        arg: usize,
        /// Flat (row-major) element index.
        index: usize,
    },
    /// A literal.
    Const(f64),
}

/// The operation a statement performs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Op {
    /// `a + b`
    Add(Operand, Operand),
    /// `a − b`
    Sub(Operand, Operand),
    /// `a · b`
    Mul(Operand, Operand),
    /// `a / b`
    Div(Operand, Operand),
    /// `−a`
    Neg(Operand),
    /// `sin a`
    Sin(Operand),
    /// `cos a`
    Cos(Operand),
    /// `√a`
    Sqrt(Operand),
    /// `tanh a`
    Tanh(Operand),
    /// `sin a`, computed together with `cos a` into the next temporary (whose statement is the
    /// [`Op::CosPaired`] right after this one): one `sincos` call.
    SinCos(Operand),
    /// `cos a`, already computed by the [`Op::SinCos`] statement just before; back ends print
    /// nothing for it.
    CosPaired(Operand),
    /// `min(a, b)`
    Min(Operand, Operand),
    /// `max(a, b)`
    Max(Operand, Operand),
}

impl Op {
    /// The operands.
    pub fn operands(&self) -> [Option<Operand>; 2] {
        match *self {
            Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) | Op::Min(a, b) | Op::Max(a, b) => {
                [Some(a), Some(b)]
            }
            Op::Neg(a) | Op::Sin(a) | Op::Cos(a) | Op::Sqrt(a) | Op::Tanh(a) | Op::SinCos(a) | Op::CosPaired(a) => {
                [Some(a), None]
            }
        }
    }
}

/// `temps[temp] = op`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stmt {
    /// The temporary defined.
    pub temp: usize,
    /// Its value.
    pub op: Op,
}

/// `outputs[param][index] = value`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Store {
    /// Index into [`Function::outputs`].
    pub param: usize,
    /// Flat (row-major) element index.
    pub index: usize,
    /// The value stored.
    pub value: Operand,
}

/// Operation counts of a scheduled function.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct OpCount {
    /// Additions and subtractions.
    pub add: usize,
    /// Multiplications.
    pub mul: usize,
    /// Divisions.
    pub div: usize,
    /// Negations.
    pub neg: usize,
    /// Sines and cosines.
    pub trig: usize,
    /// Square roots.
    pub sqrt: usize,
    /// `tanh` calls (smooth Coulomb friction).
    pub tanh: usize,
    /// Minima and maxima (saturation).
    pub minmax: usize,
}

impl OpCount {
    /// All arithmetic operations (add + mul + div + neg + trig + sqrt).
    pub fn total(&self) -> usize {
        self.add + self.mul + self.div + self.neg + self.trig + self.sqrt + self.tanh + self.minmax
    }
}

/// A straight-line generated function: inputs, temporaries in order, and stores to outputs.
#[derive(Clone, Debug)]
pub struct Function {
    /// Function name without the robot prefix, e.g. `mass_matrix`.
    pub name: String,
    /// Documentation (first line: summary).
    pub doc: String,
    /// Input arrays.
    pub inputs: Vec<Param>,
    /// Output arrays.
    pub outputs: Vec<Param>,
    /// Names of the temporaries, indexed by [`Operand::Temp`].
    pub temps: Vec<String>,
    /// Statements in execution order; statement k defines temporary k.
    pub body: Vec<Stmt>,
    /// Stores, in output order. Every output element is stored exactly once.
    pub stores: Vec<Store>,
}

impl Function {
    /// Schedules `outputs` (one `Id` per element of each output parameter, row-major) of `graph`.
    /// `inputs` pairs each parameter with the graph argument number its `Input` nodes carry;
    /// `Input { arg, index }` becomes flat element `index` of that parameter.
    pub fn build(
        graph: &Graph,
        name: &str,
        doc: &str,
        inputs: Vec<(u16, Param)>,
        outputs: Vec<(Param, Vec<Id>)>,
    ) -> Function {
        for p in inputs.iter().map(|(_, p)| p).chain(outputs.iter().map(|(p, _)| p)) {
            let rank = match p.shape {
                Shape::Vector(_) => 1,
                Shape::Matrix(..) => 2,
            };
            assert_eq!(p.dims.len(), rank, "function {name}: parameter {} needs one Dim per dimension", p.name);
        }
        let arg_ids: Vec<u16> = inputs.iter().map(|(a, _)| *a).collect();
        let inputs: Vec<Param> = inputs.into_iter().map(|(_, p)| p).collect();
        let roots: Vec<Id> = outputs.iter().flat_map(|(_, ids)| ids.iter().copied()).collect();
        let n = roots.iter().map(|r| r.index() + 1).max().unwrap_or(0);
        let mut live = vec![false; n];
        for r in &roots {
            live[r.index()] = true;
        }
        for i in (0..n).rev() {
            if live[i] {
                for c in graph.node(Id(i as u32)).children() {
                    live[c.index()] = true;
                }
            }
        }
        let mut operand: Vec<Option<Operand>> = vec![None; n];
        let mut temps = Vec::new();
        let mut body = Vec::new();
        let mut counter = 0usize;
        let mut trig_counter = 0usize;
        for i in 0..n {
            if !live[i] {
                continue;
            }
            let node = graph.node(Id(i as u32));
            let op_of = |x: Id| operand[x.index()].expect("child scheduled before parent");
            let op = match node {
                Node::Const(bits) => {
                    operand[i] = Some(Operand::Const(f64::from_bits(bits)));
                    continue;
                }
                Node::Input { arg, index } => {
                    let pos = arg_ids
                        .iter()
                        .position(|&a| a == arg)
                        .unwrap_or_else(|| panic!("function {name} reads graph argument {arg}, which is not an input"));
                    operand[i] = Some(Operand::Input { arg: pos, index: index as usize });
                    continue;
                }
                Node::Add(a, b) => Op::Add(op_of(a), op_of(b)),
                Node::Sub(a, b) => Op::Sub(op_of(a), op_of(b)),
                Node::Mul(a, b) => Op::Mul(op_of(a), op_of(b)),
                Node::Div(a, b) => Op::Div(op_of(a), op_of(b)),
                Node::Neg(a) => Op::Neg(op_of(a)),
                Node::Sin(a) => {
                    let paired = i + 1 < n && live[i + 1] && graph.node(Id(i as u32 + 1)) == Node::Cos(a);
                    if paired {
                        Op::SinCos(op_of(a))
                    } else {
                        Op::Sin(op_of(a))
                    }
                }
                Node::Cos(a) => {
                    let paired = matches!(body.last(), Some(Stmt { op: Op::SinCos(x), .. }) if *x == op_of(a))
                        && i > 0
                        && graph.node(Id(i as u32 - 1)) == Node::Sin(a);
                    if paired {
                        Op::CosPaired(op_of(a))
                    } else {
                        Op::Cos(op_of(a))
                    }
                }
                Node::Sqrt(a) => Op::Sqrt(op_of(a)),
                Node::Tanh(a) => Op::Tanh(op_of(a)),
                Node::Min(a, b) => Op::Min(op_of(a), op_of(b)),
                Node::Max(a, b) => Op::Max(op_of(a), op_of(b)),
            };
            let temp_name = match op {
                Op::Sin(Operand::Input { arg: 0, index }) | Op::SinCos(Operand::Input { arg: 0, index })
                    if inputs[0].name == "q" =>
                {
                    format!("s{index}")
                }
                Op::Cos(Operand::Input { arg: 0, index }) | Op::CosPaired(Operand::Input { arg: 0, index })
                    if inputs[0].name == "q" =>
                {
                    format!("c{index}")
                }
                // sin/cos of other angles (q + offset, …): named after the SSA number of the
                // angle's sine, `sa3`/`ca3`, never clashing with the `t…` temporaries.
                Op::Sin(_) | Op::SinCos(_) => {
                    trig_counter += 1;
                    format!("sa{}", trig_counter - 1)
                }
                Op::Cos(_) | Op::CosPaired(_) => {
                    let k = if matches!(op, Op::CosPaired(_)) {
                        trig_counter - 1
                    } else {
                        trig_counter += 1;
                        trig_counter - 1
                    };
                    format!("ca{k}")
                }
                _ => {
                    counter += 1;
                    format!("t{}", counter - 1)
                }
            };
            let temp = temps.len();
            temps.push(temp_name);
            body.push(Stmt { temp, op });
            operand[i] = Some(Operand::Temp(temp));
        }
        let mut stores = Vec::new();
        let mut params = Vec::new();
        for (p, (param, ids)) in outputs.into_iter().enumerate() {
            assert_eq!(param.shape.len(), ids.len(), "output {} has the wrong size", param.name);
            for (index, id) in ids.iter().enumerate() {
                let value = operand[id.index()].expect("output scheduled");
                stores.push(Store { param: p, index, value });
            }
            params.push(param);
        }
        Function { name: name.to_string(), doc: doc.to_string(), inputs, outputs: params, temps, body, stores }
    }

    /// Operation counts of the body.
    pub fn op_count(&self) -> OpCount {
        let mut c = OpCount::default();
        for s in &self.body {
            match s.op {
                Op::Add(..) | Op::Sub(..) => c.add += 1,
                Op::Mul(..) => c.mul += 1,
                Op::Div(..) => c.div += 1,
                Op::Neg(..) => c.neg += 1,
                Op::Sin(..) | Op::Cos(..) | Op::SinCos(..) | Op::CosPaired(..) => c.trig += 1,
                Op::Sqrt(..) => c.sqrt += 1,
                Op::Tanh(..) => c.tanh += 1,
                Op::Min(..) | Op::Max(..) => c.minmax += 1,
            }
        }
        c
    }

    /// Evaluates the scheduled program directly (used to check scheduling against the graph).
    pub fn run(&self, inputs: &[&[f64]]) -> Vec<Vec<f64>> {
        let mut t = vec![0.0; self.temps.len()];
        let val = |o: Operand, t: &[f64]| match o {
            Operand::Temp(k) => t[k],
            Operand::Input { arg, index } => inputs[arg][index],
            Operand::Const(v) => v,
        };
        for s in &self.body {
            t[s.temp] = match s.op {
                Op::Add(a, b) => val(a, &t) + val(b, &t),
                Op::Sub(a, b) => val(a, &t) - val(b, &t),
                Op::Mul(a, b) => val(a, &t) * val(b, &t),
                Op::Div(a, b) => val(a, &t) / val(b, &t),
                Op::Neg(a) => -val(a, &t),
                Op::Sin(a) | Op::SinCos(a) => val(a, &t).sin(),
                Op::Cos(a) | Op::CosPaired(a) => val(a, &t).cos(),
                Op::Sqrt(a) => val(a, &t).sqrt(),
                Op::Tanh(a) => val(a, &t).tanh(),
                Op::Min(a, b) => val(a, &t).min(val(b, &t)),
                Op::Max(a, b) => val(a, &t).max(val(b, &t)),
            };
        }
        let mut out: Vec<Vec<f64>> = self.outputs.iter().map(|p| vec![0.0; p.shape.len()]).collect();
        for s in &self.stores {
            out[s.param][s.index] = val(s.value, &t);
        }
        out
    }
}

/// Storage assignment of a function's temporaries (see [`Function::allocate_slots`]).
#[derive(Clone, Debug)]
pub struct Slots {
    /// Slot of each temporary.
    pub slot: Vec<usize>,
    /// Name of each slot.
    pub names: Vec<String>,
    /// True for slots that are assigned more than once (need `mut` in Rust).
    pub reassigned: Vec<bool>,
}

impl Function {
    /// For each statement position, the stores to emit right after it: entry 0 holds stores of
    /// constants and inputs (emitted before the first statement), entry k+1 the stores of the
    /// value statement k defines. Emitting stores as soon as their value exists keeps live
    /// ranges short.
    pub fn stores_after(&self) -> Vec<Vec<usize>> {
        let mut at = vec![Vec::new(); self.body.len() + 1];
        for (i, s) in self.stores.iter().enumerate() {
            match s.value {
                Operand::Temp(t) => at[t + 1].push(i),
                _ => at[0].push(i),
            }
        }
        at
    }

    /// Register-allocates the temporaries into reusable slots by liveness (linear scan over the
    /// straight-line body, stores emitted as in [`Function::stores_after`]). A slot freed by the
    /// last use of its value is reused by the next definition, so the number of slots is the
    /// maximum number of simultaneously live values, not the number of temporaries. `sin`/`cos`
    /// temporaries keep their own slots and names.
    pub fn allocate_slots(&self) -> Slots {
        self.allocate_slots_in(0..self.body.len())
    }

    /// [`Function::allocate_slots`] for the statements `range` alone, as one part of a split
    /// function ([`Function::split`]): temporaries defined before the range are read from the
    /// carry array, not from slots, and those outside the range get slot `usize::MAX`.
    pub fn allocate_slots_in(&self, range: std::ops::Range<usize>) -> Slots {
        let n = self.temps.len();
        let (lo, hi) = (range.start, range.end);
        // Statement k defines temp k (body order); last use = last statement reading it.
        let mut last = vec![0usize; n];
        let operands = |op: &Op| op.operands();
        for k in lo..hi {
            let s = &self.body[k];
            last[s.temp] = last[s.temp].max(k);
            for o in operands(&s.op).into_iter().flatten() {
                if let Operand::Temp(t) = o {
                    if t >= lo {
                        last[t] = last[t].max(k);
                    }
                }
            }
        }
        let mut slot = vec![usize::MAX; n];
        let mut names: Vec<String> = Vec::new();
        let mut reassigned: Vec<bool> = Vec::new();
        // Free slots as a min-heap: the lowest is reused first (deterministic, compact).
        let mut free: BinaryHeap<Reverse<usize>> = BinaryHeap::new();
        let mut dying: Vec<Vec<usize>> = vec![Vec::new(); self.body.len()];
        for t in lo..hi {
            dying[last[t]].push(t);
        }
        // Results of `sincos` get their own slots: they are bound together by one `let (s, c)`.
        let is_pair: Vec<bool> = self.body.iter().map(|s| matches!(s.op, Op::SinCos(_) | Op::CosPaired(_))).collect();
        let special = |t: usize| is_pair[t] || matches!(self.body[t].op, Op::Sin(_) | Op::Cos(_));
        for (k, s) in self.body.iter().enumerate().take(hi).skip(lo) {
            // Operands whose last use is this statement free their slots first, so the result may
            // reuse one (`t3 = t3 * t5;`).
            for &t in &dying[k] {
                if t != s.temp && slot[t] != usize::MAX && !special(t) {
                    free.push(Reverse(slot[t]));
                }
            }
            let name = &self.temps[s.temp];
            let id = if special(s.temp) {
                names.push(name.clone());
                reassigned.push(false);
                names.len() - 1
            } else if let Some(Reverse(f)) = free.pop() {
                reassigned[f] = true;
                f
            } else {
                names.push(String::new());
                reassigned.push(false);
                names.len() - 1
            };
            slot[s.temp] = id;
            if last[s.temp] == k && !special(s.temp) {
                // Used only by stores right after its definition.
                free.push(Reverse(id));
            }
        }
        for (counter, nm) in names.iter_mut().filter(|n| n.is_empty()).enumerate() {
            *nm = format!("t{counter}");
        }
        Slots { slot, names, reassigned }
    }
}

/// Functions with more statements than this are printed in parts ([`Function::split`]). Every
/// bundled robot's functions are below it (the largest has about 2000), so they stay one
/// function each.
pub const SPLIT_ABOVE: usize = 4000;

/// Target number of statements of one part of a split function. gcc's register allocation grows
/// faster than linearly with the size of a function (on a 29-DOF tree, `-ftime-report` puts over
/// half of `gcc -O2`'s time in IRA and LRA), so parts of bounded size make compile time about
/// linear in code size. Chosen with the scaling study's `--part`: on a 16-DOF chain and a 29-DOF
/// tree, parts of 1000 compiled a little faster than parts of 2000 and ran a few percent fewer
/// instructions (fewer spills outweigh the values carried through memory).
pub const PART_STATEMENTS: usize = 1000;

/// A function's body cut into consecutive parts, each printed as its own (non-inlined) helper
/// function; the values that cross a cut go through a scratch array, the *carry* array, that the
/// function passes to every part.
///
/// Invariants: `parts` cover `0..body.len()` in order without gaps; no cut falls between an
/// [`Op::SinCos`] and its [`Op::CosPaired`]; `carry[t]` is `Some(slot)` exactly for the
/// temporaries read by a statement of a later part than the one defining them, and two
/// temporaries share a slot only if the first one's last reading part comes before the part
/// that defines the second one.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Split {
    /// Statement ranges of the parts (statement k defines temporary k).
    pub parts: Vec<std::ops::Range<usize>>,
    /// Carry-array slot of each temporary that crosses a cut.
    pub carry: Vec<Option<usize>>,
    /// Length of the carry array.
    pub carry_len: usize,
}

impl Split {
    /// The part that contains statement `k`.
    pub fn part_of(&self, k: usize) -> usize {
        self.parts.partition_point(|r| r.end <= k)
    }

    /// For each part, the indices of the stores printed in it: a store goes with the statement
    /// that computes its value ([`Function::stores_after`]); stores of constants and inputs go
    /// in the first part.
    pub fn stores_of_parts(&self, f: &Function) -> Vec<Vec<usize>> {
        let mut out = vec![Vec::new(); self.parts.len()];
        for (i, s) in f.stores.iter().enumerate() {
            let p = match s.value {
                Operand::Temp(t) => self.part_of(t),
                _ => 0,
            };
            out[p].push(i);
        }
        out
    }
}

/// When and how finely [`Function::split_with`] cuts a function.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SplitLimits {
    /// Functions with more statements than this are split.
    pub above: usize,
    /// Target number of statements per part.
    pub part: usize,
}

impl SplitLimits {
    /// Never split (every function printed whole, as before splitting existed).
    pub const NEVER: SplitLimits = SplitLimits { above: usize::MAX, part: PART_STATEMENTS };
}

impl Default for SplitLimits {
    /// [`SPLIT_ABOVE`] and [`PART_STATEMENTS`].
    fn default() -> Self {
        SplitLimits { above: SPLIT_ABOVE, part: PART_STATEMENTS }
    }
}

impl Function {
    /// The parts this function is printed in with the default [`SplitLimits`], or `None` when it
    /// is printed as one function. See [`Function::split_with`].
    pub fn split(&self) -> Option<Split> {
        self.split_with(SplitLimits::default())
    }

    /// Cuts a body of more than `limits.above` statements into parts of about `limits.part`
    /// statements. Each cut is placed, within half a part of its target, where the fewest values
    /// are live across it (defined before, read after), so that little crosses through the carry
    /// array.
    pub fn split_with(&self, limits: SplitLimits) -> Option<Split> {
        let n = self.body.len();
        let part = limits.part.max(2);
        if n <= limits.above {
            return None;
        }
        // last[t]: the last statement reading temporary t (t itself if none does).
        let mut last: Vec<usize> = (0..n).collect();
        for (k, s) in self.body.iter().enumerate() {
            for o in s.op.operands().into_iter().flatten() {
                if let Operand::Temp(t) = o {
                    last[t] = last[t].max(k);
                }
            }
        }
        // live[b]: number of temporaries live across the boundary before statement b.
        let mut diff = vec![0i64; n + 2];
        for (t, &l) in last.iter().enumerate() {
            if l > t {
                diff[t + 1] += 1;
                diff[l + 1] -= 1;
            }
        }
        let mut live = vec![0i64; n + 1];
        let mut acc = 0;
        for b in 0..=n {
            acc += diff[b];
            live[b] = acc;
        }
        let can_cut = |b: usize| b > 0 && b < n && !matches!(self.body[b].op, Op::CosPaired(_));
        let mut cuts = vec![0usize];
        loop {
            let start = *cuts.last().unwrap();
            if n - start <= part + part / 2 {
                break;
            }
            let target = start + part;
            let lo = start + part / 2;
            let hi = (start + part + part / 2).min(n - part / 2);
            let best = (lo..=hi)
                .filter(|&b| can_cut(b))
                .min_by_key(|&b| (live[b], b.abs_diff(target)))
                .unwrap_or(target.min(n - 1));
            let best = if can_cut(best) { best } else { best + 1 };
            if best <= start || best >= n {
                break;
            }
            cuts.push(best);
        }
        cuts.push(n);
        let parts: Vec<std::ops::Range<usize>> = cuts.windows(2).map(|w| w[0]..w[1]).collect();
        let part_of = |k: usize| parts.partition_point(|r| r.end <= k);
        // Carried temporaries: [defining part, last reading part], slots reused greedily.
        let mut carry = vec![None; n];
        let mut intervals: Vec<(usize, usize, usize)> = Vec::new(); // (def part, last part, temp)
        for (t, &l) in last.iter().enumerate() {
            let (a, b) = (part_of(t), part_of(l));
            if b > a {
                intervals.push((a, b, t));
            }
        }
        let mut free: BinaryHeap<Reverse<usize>> = BinaryHeap::new();
        let mut busy: BinaryHeap<Reverse<(usize, usize)>> = BinaryHeap::new(); // (last part, slot)
        let mut carry_len = 0;
        for &(a, b, t) in &intervals {
            while let Some(&Reverse((end, slot))) = busy.peek() {
                if end < a {
                    busy.pop();
                    free.push(Reverse(slot));
                } else {
                    break;
                }
            }
            let slot = match free.pop() {
                Some(Reverse(s)) => s,
                None => {
                    carry_len += 1;
                    carry_len - 1
                }
            };
            carry[t] = Some(slot);
            busy.push(Reverse((b, slot)));
        }
        Some(Split { parts, carry, carry_len })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs `f` part by part as the back ends print it: each part sees only its own
    /// temporaries, the inputs and the carry array; a value from an earlier part is read from
    /// its carry slot, and a slot reused too early gives a wrong value.
    fn run_split(f: &Function, split: &Split, inputs: &[&[f64]]) -> Vec<Vec<f64>> {
        let mut carry = vec![f64::NAN; split.carry_len];
        let mut out: Vec<Vec<f64>> = f.outputs.iter().map(|p| vec![f64::NAN; p.shape.len()]).collect();
        let stores = split.stores_of_parts(f);
        for (k, range) in split.parts.iter().enumerate() {
            let mut local = vec![f64::NAN; f.temps.len()];
            let val = |o: Operand, local: &[f64], carry: &[f64]| match o {
                Operand::Temp(t) if t >= range.start => local[t],
                Operand::Temp(t) => carry[split.carry[t].expect("read across a cut, so carried")],
                Operand::Input { arg, index } => inputs[arg][index],
                Operand::Const(v) => v,
            };
            for t in range.clone() {
                let s = &f.body[t];
                let [a, b] = s.op.operands();
                let x = val(a.unwrap(), &local, &carry);
                let y = b.map_or(0.0, |b| val(b, &local, &carry));
                local[t] = match s.op {
                    Op::Add(..) => x + y,
                    Op::Sub(..) => x - y,
                    Op::Mul(..) => x * y,
                    Op::Div(..) => x / y,
                    Op::Neg(_) => -x,
                    Op::Sin(_) | Op::SinCos(_) => x.sin(),
                    Op::Cos(_) | Op::CosPaired(_) => x.cos(),
                    Op::Sqrt(_) => x.sqrt(),
                    Op::Tanh(_) => x.tanh(),
                    Op::Min(..) => x.min(y),
                    Op::Max(..) => x.max(y),
                };
                if let Some(slot) = split.carry[t] {
                    carry[slot] = local[t];
                }
            }
            for &i in &stores[k] {
                let s = &f.stores[i];
                out[s.param][s.index] = val(s.value, &local, &carry);
            }
        }
        out
    }

    #[test]
    fn split_parts_compute_the_same_as_the_whole() {
        let robot = concat!(env!("CARGO_MANIFEST_DIR"), "/../urdf/quadruped_a1.urdf");
        // No frame functions: some are shorter than the limits below and would not split.
        let out = crate::Config::new(robot).frames(&[] as &[&str]).generate().unwrap();
        let limits = SplitLimits { above: 100, part: 150 };
        let mut checked = 0;
        // The rigid-body functions (the regressors of a 12-DOF robot are split by default).
        let rigid = [
            "mass_matrix",
            "coriolis_matrix",
            "gravity",
            "mass_coriolis_gravity",
            "inverse_dynamics",
            "forward_dynamics",
        ];
        for f in out.unit.functions.iter().filter(|f| rigid.contains(&f.name.as_str())) {
            // The default limits keep these whole.
            assert_eq!(f.split(), None, "{}", f.name);
            let split = f.split_with(limits).unwrap();
            let n = f.body.len();
            assert_eq!(split.parts.first().unwrap().start, 0);
            assert_eq!(split.parts.last().unwrap().end, n);
            for w in split.parts.windows(2) {
                assert_eq!(w[0].end, w[1].start);
                assert!(!matches!(f.body[w[1].start].op, Op::CosPaired(_)), "{}: a cut inside a sincos", f.name);
            }
            assert!(split.parts.iter().all(|r| r.len() >= 75 && r.len() <= 225 + 75), "{}: {:?}", f.name, split.parts);
            let inputs: Vec<Vec<f64>> = f
                .inputs
                .iter()
                .enumerate()
                .map(|(a, p)| (0..p.shape.len()).map(|i| 0.3 + 0.17 * i as f64 - 0.4 * a as f64).collect())
                .collect();
            let refs: Vec<&[f64]> = inputs.iter().map(|v| v.as_slice()).collect();
            let whole = f.run(&refs);
            let parts = run_split(f, &split, &refs);
            for (a, b) in whole.iter().flatten().zip(parts.iter().flatten()) {
                // Bit for bit (the same operations in the same order); NaN fails.
                assert!(a.to_bits() == b.to_bits() && a.is_finite(), "{}: {a} vs {b}", f.name);
            }
            // Fewer carry slots than carried values when lifetimes do not overlap.
            let carried = split.carry.iter().filter(|c| c.is_some()).count();
            assert!(split.carry_len <= carried && (carried == 0 || split.carry_len > 0));
            checked += 1;
        }
        assert!(checked >= 5);
    }

    #[test]
    fn small_functions_are_not_split() {
        let out =
            crate::Config::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../urdf/sagittarius.toml")).generate().unwrap();
        // Every function but the friction, which is empty without a drive train.
        for f in out.unit.functions.iter().filter(|f| f.name != "friction") {
            assert!(f.split_with(SplitLimits::NEVER).is_none());
            assert!(f.body.len() > 10 && f.split_with(SplitLimits { above: 10, part: 4 }).unwrap().parts.len() > 1);
        }
    }
}
