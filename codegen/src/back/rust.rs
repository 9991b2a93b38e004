//! Rust back end: one module per robot, built with `quote` and formatted with `prettyplease`.
//!
//! The file is a single `pub mod <name> { … }` item, so it can be `include!`d from `OUT_DIR` by a
//! build script or from a committed crate alike. Functions work on fixed-size arrays, are
//! `no_std`, allocation-free and have no panicking paths (every index is a constant within the
//! array's type-checked length).

use super::{float_literal, names, ops_comment, Precision, Unit};
use crate::error::{Error, Result};
use crate::ir::schedule::{Dim, Function, Op, Operand, Param, Shape, Slots, Split};
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote, ToTokens};

/// Options of the Rust back end.
#[derive(Clone, Debug, Default)]
pub struct RustOptions {
    /// Floating-point precision.
    pub precision: Precision,
    /// Path of the runtime crate in the generated code (default `armgen_runtime`).
    pub runtime_path: Option<String>,
}

struct Ctx<'a> {
    f: &'a Function,
    precision: Precision,
    math: String,
    slots: Slots,
    /// Slots live in one scratch array `t` (very large functions; see [`SCRATCH_ARRAY_ABOVE`]).
    array: bool,
    /// When printing one part of a split function: the split and the part's first statement;
    /// temporaries defined before it are read from the carry array `w`.
    part: Option<(&'a Split, usize)>,
}

/// Above this many slots the temporaries live in one array instead of named locals: every `let`
/// opens a lexical scope and LLVM's debug-info writer recurses once per nested scope, which
/// overflows rustc's stack beyond a few thousand `let`s in one function when compiling with `-g`.
const SCRATCH_ARRAY_ABOVE: usize = 1000;

impl Ctx<'_> {
    /// The literal `0.0` of `precision`.
    fn zero(precision: Precision) -> String {
        let text = float_literal(0.0, precision);
        if text.contains('.') || text.contains('e') {
            text
        } else {
            format!("{text}.0")
        }
    }
    fn lit(&self, v: f64) -> String {
        let text = float_literal(v.abs(), self.precision);
        let text = if text.contains('.') || text.contains('e') { text } else { format!("{text}.0") };
        if v < 0.0 {
            format!("(-{text})")
        } else {
            text
        }
    }
    fn slot_ref(&self, slot: usize) -> String {
        if self.array {
            format!("t[{slot}]")
        } else {
            self.slots.names[slot].clone()
        }
    }
    fn input(&self, arg: usize, index: usize) -> String {
        let p = &self.f.inputs[arg];
        match p.shape {
            Shape::Vector(_) => format!("{}[{index}]", p.name),
            Shape::Matrix(_, c) => format!("{}[{}][{}]", p.name, index / c, index % c),
        }
    }
    fn operand(&self, o: Operand) -> String {
        match o {
            Operand::Temp(k) => match self.part {
                Some((split, start)) if k < start => {
                    format!("w[{}]", split.carry[k].expect("a value read in a later part is carried"))
                }
                _ => self.slot_ref(self.slots.slot[k]),
            },
            Operand::Input { arg, index } => self.input(arg, index),
            Operand::Const(v) => self.lit(v),
        }
    }
    /// A method receiver: literals typed (`0.5_f64.min(x)`).
    fn receiver(&self, o: Operand) -> String {
        match o {
            // Typed: rustc rejects `(87.0).min(x)` as a method call on an ambiguous float.
            Operand::Const(v) => {
                let ty = match self.precision {
                    Precision::F64 => "f64",
                    Precision::F32 => "f32",
                };
                let text = self.lit(v.abs());
                if v < 0.0 {
                    format!("(-{text}_{ty})")
                } else {
                    format!("{text}_{ty}")
                }
            }
            _ => self.operand(o),
        }
    }
    /// A method-call argument: a negative literal needs no parentheses there (`unused_parens`).
    fn argument(&self, o: Operand) -> String {
        match o {
            Operand::Const(v) if v < 0.0 => format!("-{}", self.lit(-v)),
            _ => self.operand(o),
        }
    }
    fn op(&self, op: Op) -> String {
        let o = |x| self.operand(x);
        let m = &self.math;
        let (sin, cos, sqrt) = match self.precision {
            Precision::F64 => ("sin", "cos", "sqrt"),
            Precision::F32 => ("sinf", "cosf", "sqrtf"),
        };
        let tanh = match self.precision {
            Precision::F64 => "tanh",
            Precision::F32 => "tanhf",
        };
        match op {
            Op::Add(a, b) => format!("{} + {}", o(a), o(b)),
            Op::Sub(a, b) => format!("{} - {}", o(a), o(b)),
            Op::Mul(a, b) => format!("{} * {}", o(a), o(b)),
            Op::Div(a, b) => format!("{} / {}", o(a), o(b)),
            Op::Neg(a) => format!("-{}", o(a)),
            Op::Sin(a) => format!("{m}::{sin}({})", o(a)),
            Op::Cos(a) => format!("{m}::{cos}({})", o(a)),
            Op::Sqrt(a) => format!("{m}::{sqrt}({})", o(a)),
            Op::Tanh(a) => format!("{m}::{tanh}({})", o(a)),
            Op::SinCos(_) | Op::CosPaired(_) => unreachable!("printed by the statement printer"),
            Op::Min(a, b) => format!("{}.min({})", self.receiver(a), self.argument(b)),
            Op::Max(a, b) => format!("{}.max({})", self.receiver(a), self.argument(b)),
        }
    }
}

/// `t = t ∘ x` printed as `t ∘= x` (clippy's `assign_op_pattern`), when the target slot is an
/// operand (either one for `+` and `·`).
fn compound(ctx: &Ctx<'_>, op: Op, slot: usize) -> Option<String> {
    let is_slot = |o: Operand| matches!(o, Operand::Temp(t) if ctx.slots.slot[t] == slot);
    let (other, tok) = match op {
        Op::Add(a, b) if is_slot(a) => (b, "+="),
        Op::Add(a, b) if is_slot(b) => (a, "+="),
        Op::Mul(a, b) if is_slot(a) => (b, "*="),
        Op::Mul(a, b) if is_slot(b) => (a, "*="),
        Op::Sub(a, b) if is_slot(a) && !is_slot(b) => (b, "-="),
        Op::Div(a, b) if is_slot(a) && !is_slot(b) => (b, "/="),
        _ => return None,
    };
    Some(format!("{} {tok} {};", ctx.slot_ref(slot), ctx.operand(other)))
}

/// The array type of `p`, from its [`Dim`]s: `DOF` for the robot's size, the unit's size constant
/// (`NBASE`, …) for a named size, the number otherwise (`[[real; DOF]; 6]`, `[real; 6]`).
fn param_type(p: &Param, real: &TokenStream) -> TokenStream {
    let len = |(n, d): (usize, &Dim)| match d {
        Dim::Dof => quote!(DOF),
        Dim::Size(name) => format_ident!("{}", name).into_token_stream(),
        Dim::Fixed => Literal::usize_unsuffixed(n).into_token_stream(),
    };
    // Rows outermost: `[[real; cols]; rows]`.
    p.sized_dims().into_iter().rev().map(len).fold(real.clone(), |inner, n| quote!([#inner; #n]))
}

/// The inputs read by statements `range` and by the stores `stores`.
fn used_inputs(f: &Function, range: std::ops::Range<usize>, stores: &[usize]) -> Vec<bool> {
    let mut used = vec![false; f.inputs.len()];
    let mut mark = |o: Operand| {
        if let Operand::Input { arg, .. } = o {
            used[arg] = true;
        }
    };
    for s in &f.body[range] {
        s.op.operands().into_iter().flatten().for_each(&mut mark);
    }
    for &i in stores {
        mark(f.stores[i].value);
    }
    used
}

/// The statements `range` of `ctx.f` as text, with their stores (`leading`: those printed
/// before the first statement) and, in a part of a split function, the writes of the values
/// later parts read (`w[slot] = …;`).
fn statement_lines(ctx: &Ctx<'_>, range: std::ops::Range<usize>, leading: &[usize]) -> Vec<String> {
    let f = ctx.f;
    let store = |i: usize| {
        let s = &f.stores[i];
        let p = &f.outputs[s.param];
        let target = match p.shape {
            Shape::Vector(_) => format!("{}[{}]", p.name, s.index),
            Shape::Matrix(_, c) => format!("{}[{}][{}]", p.name, s.index / c, s.index % c),
        };
        // A negative constant stored directly (e.g. a Jacobian entry of -1) needs no parentheses
        // (rustc's unused_parens lint); in an expression it does.
        let value = match s.value {
            Operand::Const(v) if v < 0.0 => format!("-{}", ctx.lit(-v)),
            o => ctx.operand(o),
        };
        format!("{target} = {value};")
    };
    let carry_out = |t: usize| -> Option<String> {
        let (split, _) = ctx.part?;
        let slot = split.carry[t]?;
        Some(format!("w[{slot}] = {};", ctx.slot_ref(ctx.slots.slot[t])))
    };
    let after = f.stores_after();
    let mut lines: Vec<String> = Vec::new();
    if ctx.array {
        lines.push(format!("let mut t = [{}; {}];", ctx.lit(0.0), ctx.slots.names.len()));
    }
    lines.extend(leading.iter().map(|&i| store(i)));
    let mut declared = vec![false; ctx.slots.names.len()];
    for k in range {
        let s = &f.body[k];
        if let Op::SinCos(a) = s.op {
            let (sn, cn) = (ctx.slot_ref(ctx.slots.slot[s.temp]), ctx.slot_ref(ctx.slots.slot[s.temp + 1]));
            let call = match ctx.precision {
                Precision::F64 => format!("{}::sincos({})", ctx.math, ctx.operand(a)),
                Precision::F32 => format!("{}::sincosf({})", ctx.math, ctx.operand(a)),
            };
            lines.push(if ctx.array {
                format!("({sn}, {cn}) = {call};")
            } else {
                format!("let ({sn}, {cn}) = {call};")
            });
            lines.extend(carry_out(s.temp));
            lines.extend(carry_out(s.temp + 1));
            lines.extend(after[k + 1].iter().map(|&i| store(i)));
            continue;
        }
        if let Op::CosPaired(_) = s.op {
            lines.extend(after[k + 1].iter().map(|&i| store(i)));
            continue;
        }
        let slot = ctx.slots.slot[s.temp];
        let e = ctx.op(s.op);
        let target = ctx.slot_ref(slot);
        lines.push(if ctx.array || declared[slot] {
            compound(ctx, s.op, slot).unwrap_or_else(|| format!("{target} = {e};"))
        } else if ctx.slots.reassigned[slot] {
            format!("let mut {target} = {e};")
        } else {
            format!("let {target} = {e};")
        });
        declared[slot] = true;
        lines.extend(carry_out(s.temp));
        lines.extend(after[k + 1].iter().map(|&i| store(i)));
    }
    lines
}

/// A function item whose body is the single marker statement `armgen_body!(marker);`, and the
/// body's statements as text (prettyplease's formatting of them; see [`splice_bodies`]).
pub(crate) fn function_parts(
    f: &Function,
    precision: Precision,
    runtime: &str,
    marker: usize,
) -> (TokenStream, Vec<String>) {
    let mut bodies = Vec::new();
    let tokens = function_items(f, precision, runtime, marker, &mut bodies, false);
    (tokens, bodies.into_iter().next().unwrap_or_default())
}

/// The item(s) of `f`: its `pub fn`, and, when `split` and [`Function::split`] cuts it, one
/// private `#[inline(never)]` function per part before it. Each body is a marker statement
/// `armgen_body!(k);` whose lines are pushed to `bodies` (k = `marker` + their index there).
fn function_items(
    f: &Function,
    precision: Precision,
    runtime: &str,
    marker: usize,
    bodies: &mut Vec<Vec<String>>,
    split: bool,
) -> TokenStream {
    let real = match precision {
        Precision::F64 => quote!(f64),
        Precision::F32 => quote!(f32),
    };
    let math = format!("{runtime}::math");
    let name = format_ident!("{}", f.name);
    let all_stores: Vec<usize> = (0..f.stores.len()).collect();
    let params_of = |used: &[bool], written: &[bool]| -> Vec<TokenStream> {
        f.inputs
            .iter()
            .zip(used)
            .map(|(p, &u)| {
                let id = if u { format_ident!("{}", p.name) } else { format_ident!("_{}", p.name) };
                let ty = param_type(p, &real);
                quote!(#id: &#ty)
            })
            .chain(f.outputs.iter().zip(written).map(|(p, &w)| {
                let id = if w { format_ident!("{}", p.name) } else { format_ident!("_{}", p.name) };
                let ty = param_type(p, &real);
                quote!(#id: &mut #ty)
            }))
            .collect()
    };
    let mut doc_lines: Vec<String> = vec![format!(" {}", f.doc), String::new()];
    for p in &f.inputs {
        doc_lines.push(format!(" * `{}`: {}", p.name, p.doc));
    }
    for p in &f.outputs {
        doc_lines.push(format!(" * `{}` (out): {}", p.name, p.doc));
    }
    doc_lines.push(String::new());
    doc_lines.push(format!(" Operations: {}.", ops_comment(&f.op_count())));
    let docs = doc_lines.iter().map(|d| quote!(#[doc = #d]));
    let after = f.stores_after();
    let split = if split { f.split() } else { None };
    let Some(split) = split else {
        let slots = f.allocate_slots();
        let array = slots.names.len() > SCRATCH_ARRAY_ABOVE;
        let ctx = Ctx { f, precision, math, slots, array, part: None };
        let used = used_inputs(f, 0..f.body.len(), &all_stores);
        let params = params_of(&used, &vec![true; f.outputs.len()]);
        bodies.push(statement_lines(&ctx, 0..f.body.len(), &after[0]));
        let marker_lit = Literal::usize_unsuffixed(marker + bodies.len() - 1);
        return quote! {
            #(#docs)*
            #[allow(clippy::approx_constant, clippy::excessive_precision)]
            pub fn #name(#(#params),*) {
                armgen_body!(#marker_lit);
            }
        };
    };
    let stores = split.stores_of_parts(f);
    let k_len = Literal::usize_unsuffixed(split.carry_len.max(1));
    let mut items = Vec::new();
    let mutable = if split.carry_len > 0 { "mut " } else { "" };
    let mut calls = vec![format!("let {mutable}w = [{}; {}];", Ctx::zero(precision), split.carry_len.max(1))];
    let args: Vec<&str> = f.inputs.iter().chain(&f.outputs).map(|p| p.name.as_str()).collect();
    for (k, range) in split.parts.iter().enumerate() {
        let slots = f.allocate_slots_in(range.clone());
        let array = slots.names.len() > SCRATCH_ARRAY_ABOVE;
        let ctx = Ctx { f, precision, math: math.clone(), slots, array, part: Some((&split, range.start)) };
        let leading: &[usize] = if k == 0 { &after[0] } else { &[] };
        let used = used_inputs(f, range.clone(), &stores[k]);
        let written: Vec<bool> =
            (0..f.outputs.len()).map(|o| stores[k].iter().any(|&i| f.stores[i].param == o)).collect();
        let reads_carry = f.body[range.clone()]
            .iter()
            .any(|s| s.op.operands().into_iter().flatten().any(|o| matches!(o, Operand::Temp(t) if t < range.start)))
            || stores[k].iter().any(|&i| matches!(f.stores[i].value, Operand::Temp(t) if t < range.start));
        let writes_carry = range.clone().any(|t| split.carry[t].is_some());
        let w = if reads_carry || writes_carry { format_ident!("w") } else { format_ident!("_w") };
        let w_ty = if writes_carry { quote!(&mut [#real; #k_len]) } else { quote!(&[#real; #k_len]) };
        let params = params_of(&used, &written);
        bodies.push(statement_lines(&ctx, range.clone(), leading));
        let marker_lit = Literal::usize_unsuffixed(marker + bodies.len() - 1);
        let part_name = format_ident!("{}_part{}", f.name, k);
        let doc = format!(" Part {k} of {} of [`{}`].", split.parts.len(), f.name);
        items.push(quote! {
            #[doc = #doc]
            #[inline(never)]
            #[allow(clippy::approx_constant, clippy::excessive_precision, clippy::too_many_arguments)]
            fn #part_name(#(#params),*, #w: #w_ty) {
                armgen_body!(#marker_lit);
            }
        });
        let w_arg = if writes_carry { "&mut w" } else { "&w" };
        calls.push(format!("{part_name}({}, {w_arg});", args.join(", ")));
    }
    bodies.push(calls);
    let marker_lit = Literal::usize_unsuffixed(marker + bodies.len() - 1);
    let params = params_of(&vec![true; f.inputs.len()], &vec![true; f.outputs.len()]);
    quote! {
        #(#items)*
        #(#docs)*
        pub fn #name(#(#params),*) {
            armgen_body!(#marker_lit);
        }
    }
}

/// Prints `f` as a complete `pub fn` token tree (statements parsed back into tokens): for small
/// functions composed into other items, e.g. controller kernels. Array types as
/// [`param_type`].
#[allow(dead_code)] // used by the controller back end (back/control_rust.rs)
pub(crate) fn function(f: &Function, precision: Precision, runtime: &TokenStream) -> TokenStream {
    let (tokens, lines) = function_parts(f, precision, &runtime.to_string().replace(' ', ""), 0);
    let body: TokenStream = lines.join("\n").parse().unwrap_or_else(|e| panic!("generated statements do not lex: {e}"));
    let text = tokens.to_string().replacen("armgen_body ! (0) ;", &body.to_string(), 1);
    text.parse().unwrap_or_else(|e| panic!("generated function does not lex: {e}"))
}

/// Replaces each `armgen_body!(k);` line of prettyplease's output by body `k`'s statements at
/// the marker's indentation. Printing straight-line statements directly instead of through
/// syn and prettyplease keeps generation linear and fast (a 40-DOF chain: 10 MB of Rust in well
/// under a second instead of ~8 s); `tests::fast_path_equals_prettyplease` checks that the
/// result is byte-identical to formatting everything with prettyplease.
fn splice_bodies(formatted: &str, bodies: &[Vec<String>]) -> String {
    let mut out = String::with_capacity(formatted.len() + bodies.iter().flatten().map(|l| l.len() + 12).sum::<usize>());
    for line in formatted.lines() {
        let trimmed = line.trim_start();
        if let Some(k) = trimmed.strip_prefix("armgen_body!(").and_then(|r| r.strip_suffix(");")) {
            if let Ok(k) = k.parse::<usize>() {
                let indent = &line[..line.len() - trimmed.len()];
                for l in &bodies[k] {
                    out.push_str(indent);
                    out.push_str(l);
                    out.push('\n');
                }
                continue;
            }
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// Replaces every `= armgen_table!(k);` line end by the array of table `k`, a few values per line.
fn splice_tables(formatted: &str, tables: &[Vec<String>]) -> String {
    let mut out = String::with_capacity(formatted.len());
    for line in formatted.lines() {
        let spliced = line.trim_end().strip_suffix(");").and_then(|head| {
            let (before, k) = head.rsplit_once("= armgen_table!(")?;
            let k: usize = k.parse().ok()?;
            Some((before, k))
        });
        match spliced {
            Some((before, k)) if k < tables.len() => {
                let indent = &line[..line.len() - line.trim_start().len()];
                out.push_str(before);
                out.push_str("= [\n");
                for l in &tables[k] {
                    out.push_str(indent);
                    out.push_str("    ");
                    out.push_str(l);
                    out.push('\n');
                }
                out.push_str(indent);
                out.push_str("];\n");
            }
            _ => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    out
}

/// Prints `<name>.rs`; returns `(file name, contents)`.
pub fn emit(unit: &Unit, options: &RustOptions) -> Result<Vec<(String, String)>> {
    emit_with(unit, options, false)
}

/// [`emit`], with `all_through_prettyplease` parsing every statement into the token tree and
/// formatting the whole file with prettyplease (slow; the reference the fast path is tested
/// against).
fn emit_with(unit: &Unit, options: &RustOptions, all_through_prettyplease: bool) -> Result<Vec<(String, String)>> {
    let runtime_text = options.runtime_path.as_deref().unwrap_or("::armgen_runtime");
    let runtime: TokenStream = runtime_text
        .parse()
        .map_err(|e| Error::Backend { backend: "Rust", message: format!("bad runtime path: {e}") })?;
    let module = format_ident!("{}", unit.name);
    let ty = format_ident!("{}", names::camel(&unit.name));
    let dof = Literal::usize_unsuffixed(unit.joints.len());
    // Printable-ASCII literals (names::rust_string): no bidi control or other invisible
    // character reaches the source, whatever the robot file holds.
    let joints: Vec<Literal> = unit
        .joints
        .iter()
        .map(|j| super::names::rust_string(j).parse().expect("rust_string is a string literal"))
        .collect();
    let frame_consts = if unit.frames.is_empty() {
        quote!()
    } else {
        let count = Literal::usize_unsuffixed(unit.frames.len());
        let frames: Vec<Literal> = unit
            .frames
            .iter()
            .map(|j| super::names::rust_string(j).parse().expect("rust_string is a string literal"))
            .collect();
        quote! {
            /// Number of task-space frames (links with pose, Jacobian and Jdot qd functions).
            pub const FRAMES: usize = #count;
            /// Link names of the task-space frames, in the order of their functions.
            pub const FRAME_NAMES: [&str; FRAMES] = [#(#frames),*];
        }
    };
    for f in &unit.functions {
        super::check_dims(f, unit.joints.len(), &unit.sizes, "Rust")?;
    }
    let mut bodies: Vec<Vec<String>> = Vec::new();
    let fns: Vec<TokenStream> = unit
        .functions
        .iter()
        .map(|f| function_items(f, options.precision, runtime_text, 0, &mut bodies, true))
        .collect();
    let has = |n: &str| unit.functions.iter().any(|f| f.name == n);
    let fused = if has("mass_coriolis_gravity") {
        quote! {
            fn mass_coriolis_gravity(
                q: &[f64; DOF], qd: &[f64; DOF], m: &mut [[f64; DOF]; DOF], c: &mut [[f64; DOF]; DOF], g: &mut [f64; DOF],
            ) { mass_coriolis_gravity(q, qd, m, c, g) }
        }
    } else {
        quote!()
    };
    // The `Dynamics` trait has no θ: the run-time-parameter functions do not implement it.
    let takes_theta = unit.functions.iter().any(|f| f.inputs.first().is_some_and(|p| p.name == "theta"));
    let dynamics_impl = if options.precision == Precision::F64
        && !takes_theta
        && ["mass_matrix", "coriolis_matrix", "gravity", "inverse_dynamics", "forward_dynamics"].iter().all(|n| has(n))
    {
        quote! {
            impl #runtime::Dynamics<DOF> for #ty {
                const JOINT_NAMES: [&'static str; DOF] = JOINT_NAMES;
                fn mass_matrix(q: &[f64; DOF], m: &mut [[f64; DOF]; DOF]) { mass_matrix(q, m) }
                fn coriolis_matrix(q: &[f64; DOF], qd: &[f64; DOF], c: &mut [[f64; DOF]; DOF]) { coriolis_matrix(q, qd, c) }
                fn gravity(q: &[f64; DOF], g: &mut [f64; DOF]) { gravity(q, g) }
                fn inverse_dynamics(q: &[f64; DOF], qd: &[f64; DOF], qdd: &[f64; DOF], tau: &mut [f64; DOF]) { inverse_dynamics(q, qd, qdd, tau) }
                fn forward_dynamics(q: &[f64; DOF], qd: &[f64; DOF], tau: &[f64; DOF], qdd: &mut [f64; DOF]) { forward_dynamics(q, qd, tau, qdd) }
                #fused
            }
        }
    } else {
        quote!()
    };
    let real = match options.precision {
        Precision::F64 => quote!(f64),
        Precision::F32 => quote!(f32),
    };
    let sizes: Vec<TokenStream> = unit
        .sizes
        .iter()
        .map(|z| {
            let id = format_ident!("{}", z.name);
            let v = Literal::usize_unsuffixed(z.value);
            let doc = format!(" {}", names::comment_text(&z.doc));
            quote! { #[doc = #doc] pub const #id: usize = #v; }
        })
        .collect();
    let mut tables: Vec<TokenStream> = Vec::new();
    for t in &unit.tables {
        let id = format_ident!("{}", t.name.to_ascii_uppercase());
        let dims: TokenStream = t
            .dims
            .join(" * ")
            .parse()
            .map_err(|e| Error::Backend { backend: "Rust", message: format!("bad table size: {e}") })?;
        // The values are spliced in after formatting ([`splice_tables`]), a few per line.
        let k = Literal::usize_unsuffixed(tables.len());
        // As plain text: `theta[0]` and `[m, m*cx, …]` are not intra-doc links.
        let docs: Vec<String> = std::iter::once(" ```text".to_string())
            .chain(t.doc.iter().map(|l| format!(" {}", names::comment_text(l))))
            .chain(std::iter::once(" ```".to_string()))
            .collect();
        tables.push(quote! {
            #(#[doc = #docs])*
            // The robot file's values as written (a limit of ±3.14159… is not meant as π).
            #[allow(clippy::approx_constant, clippy::excessive_precision)]
            pub static #id: [#real; #dims] = armgen_table!(#k);
        });
    }
    let mod_doc = format!(" {}", unit.title);
    let mod_doc2 = format!(" Joint order: {}.", super::names::comment_text(&unit.joints.join(", ")));
    let contents = format!(" {}", unit.contents);
    let tokens = quote! {
        #[doc = #mod_doc]
        #[doc = ""]
        #[doc = #mod_doc2]
        #[doc = ""]
        #[doc = #contents]
        #[doc = " Units: SI. Matrices are `[row][column]`."]
        pub mod #module {
            /// Number of actuated joints.
            pub const DOF: usize = #dof;
            /// Joint names, in the order of every array.
            pub const JOINT_NAMES: [&str; DOF] = [#(#joints),*];
            #(#sizes)*
            #(#tables)*
            #frame_consts
            /// This robot, as a type implementing the runtime's traits.
            #[derive(Clone, Copy, Debug, Default)]
            pub struct #ty;
            #dynamics_impl
            #(#fns)*
        }
    };
    let bad =
        |e: syn::Error| Error::Backend { backend: "Rust", message: format!("generated code does not parse: {e}") };
    let body = if all_through_prettyplease {
        let mut text = tokens.to_string();
        for (k, lines) in bodies.iter().enumerate() {
            text = text.replacen(&format!("armgen_body ! ({k}) ;"), &lines.join("\n"), 1);
        }
        prettyplease::unparse(&syn::parse_str::<syn::File>(&text).map_err(bad)?)
    } else {
        let file: syn::File = syn::parse2(tokens).map_err(bad)?;
        splice_bodies(&prettyplease::unparse(&file), &bodies)
    };
    let table_lines: Vec<Vec<String>> = unit
        .tables
        .iter()
        .map(|t| {
            super::wrap_list(&t.values.iter().map(|&v| table_literal(v, options.precision)).collect::<Vec<_>>(), 88)
        })
        .collect();
    let body = splice_tables(&body, &table_lines);
    let text = format!("// {}\n// Do not edit: regenerate with armgen instead.\n\n{body}", unit.banner);
    Ok(vec![(format!("{}.rs", unit.name), text)])
}

/// A table entry: [`float_literal`], with `±f64::INFINITY` (or `f32`) for an infinite value (a
/// limit the robot file does not give).
fn table_literal(v: f64, precision: Precision) -> String {
    if v.is_infinite() {
        let ty = if precision == Precision::F64 { "f64" } else { "f32" };
        format!("{}{ty}::INFINITY", if v < 0.0 { "-" } else { "" })
    } else {
        float_literal(v, precision)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::Config;

    #[test]
    fn function_tokens_form_one_item() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let out = Config::new(root.join("urdf/planar2.urdf")).generate().unwrap();
        let runtime: TokenStream = "::armgen_runtime".parse().unwrap();
        for f in &out.unit.functions {
            let item: syn::ItemFn = syn::parse2(function(f, Precision::F64, &runtime)).unwrap();
            assert_eq!(item.sig.ident, f.name);
            assert!(!item.block.stmts.is_empty());
        }
    }

    #[test]
    fn fast_path_equals_prettyplease() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        for file in ["urdf/sagittarius.toml", "urdf/planar2.urdf", "urdf/quadruped_a1.urdf", "urdf/features.urdf"] {
            let out = Config::new(root.join(file)).generate().unwrap();
            for precision in [Precision::F64, Precision::F32] {
                let opt = RustOptions { precision, runtime_path: None };
                let fast = emit_with(&out.unit, &opt, false).unwrap();
                let slow = emit_with(&out.unit, &opt, true).unwrap();
                assert_eq!(fast, slow, "{file}: spliced statements differ from prettyplease's formatting");
            }
        }
    }
}
