//! C99 back end: one header and one source per robot, printed through tera templates
//! (`templates/c/`). Decisions (names, order, sharing) were made on the IR; this only prints.

use super::{float_literal, ops_comment, Precision, Unit};
use crate::error::{Error, Result};
use crate::ir::schedule::{Dim, Function, Op, Operand, Param, Split, SplitLimits};
use serde::Serialize;

const HEADER: &str = include_str!("../../../templates/c/robot.h.tera");
const SOURCE: &str = include_str!("../../../templates/c/robot.c.tera");
/// The sine-cosine helpers, included by the dynamics source and rendered alone for the
/// controllers' ([`crate::back::plan::c`]).
pub(crate) const SINCOS: &str = include_str!("../../../templates/c/sincos.c.tera");

/// Options of the C back end.
#[derive(Clone, Debug, Default)]
pub struct COptions {
    /// Floating-point precision.
    pub precision: Precision,
}

#[derive(Serialize)]
struct ParamCtx {
    name: String,
    doc: String,
}

#[derive(Serialize)]
pub(crate) struct FnCtx {
    pub(crate) name: String,
    pub(crate) doc: String,
    pub(crate) signature: String,
    params: Vec<ParamCtx>,
    pub(crate) unused: Vec<String>,
    pub(crate) body: Vec<String>,
    pub(crate) stores: Vec<String>,
    pub(crate) ops: String,
    temps: usize,
    /// The helper functions of a split function ([`Function::split`]), printed before it; empty
    /// when the function is printed whole.
    parts: Vec<PartCtx>,
    /// Whether the printed body calls `<prefix>_sincos_n` (a run of sines and cosines was
    /// batched): the source must then define it.
    #[serde(skip)]
    pub(crate) calls_sincos_n: bool,
}

/// One part of a split function: a `static` helper that runs a range of the statements.
#[derive(Serialize)]
struct PartCtx {
    name: String,
    signature: String,
    unused: Vec<String>,
    body: Vec<String>,
}

/// The name of the carry array of a split function (no clash: temporaries are `t…`, `s…`,
/// `c…`, `sa…`, `ca…`; parameters are the function's own).
const CARRY: &str = "w";

struct Printer<'a> {
    f: &'a Function,
    real: &'static str,
    precision: Precision,
    /// When printing one part of a split function: the split and the part's first statement;
    /// temporaries defined before it are read from the carry array.
    part: Option<(&'a Split, usize)>,
    /// Whether runs of sines and cosines go through one `<prefix>_sincos_n` call (the dynamics
    /// source defines it; the controller source, which reuses this printer, does not).
    batch_trig: bool,
}

impl Printer<'_> {
    fn operand(&self, o: Operand) -> String {
        match o {
            Operand::Temp(k) => match self.part {
                Some((split, start)) if k < start => {
                    format!("{CARRY}[{}]", split.carry[k].expect("a value read in a later part is carried"))
                }
                _ => self.f.temps[k].clone(),
            },
            Operand::Input { arg, index } => format!("{}[{}]", self.f.inputs[arg].name, index),
            Operand::Const(v) => {
                let lit = float_literal(v.abs(), self.precision);
                let lit = match self.precision {
                    Precision::F64 => lit,
                    Precision::F32 => format!("{lit}f"),
                };
                if v < 0.0 {
                    format!("(-{lit})")
                } else {
                    lit
                }
            }
        }
    }
    fn call(&self, func: &str) -> String {
        match self.precision {
            Precision::F64 => func.to_string(),
            Precision::F32 => format!("{func}f"),
        }
    }
    fn op(&self, op: Op) -> String {
        let o = |x| self.operand(x);
        match op {
            Op::Add(a, b) => format!("{} + {}", o(a), o(b)),
            Op::Sub(a, b) => format!("{} - {}", o(a), o(b)),
            Op::Mul(a, b) => format!("{} * {}", o(a), o(b)),
            Op::Div(a, b) => format!("{} / {}", o(a), o(b)),
            Op::Neg(a) => format!("-{}", o(a)),
            Op::Sin(a) => format!("{}({})", self.call("sin"), o(a)),
            Op::SinCos(_) | Op::CosPaired(_) => unreachable!("printed by the statement printer"),
            Op::Cos(a) => format!("{}({})", self.call("cos"), o(a)),
            Op::Sqrt(a) => format!("{}({})", self.call("sqrt"), o(a)),
            Op::Tanh(a) => format!("{}({})", self.call("tanh"), o(a)),
            Op::Min(a, b) => format!("{}({}, {})", self.call("fmin"), o(a), o(b)),
            Op::Max(a, b) => format!("{}({}, {})", self.call("fmax"), o(a), o(b)),
        }
    }
}

/// The C length of array `p`, from its [`Dim`]s: `<NAME>_DOF` for the robot's size,
/// `<NAME>_<size>` for a named size of the unit, the number otherwise (`pose[16]`,
/// `jac[6 * <NAME>_DOF]`).
fn array_len(p: &Param, upper: &str) -> String {
    let dims = p.sized_dims();
    if dims.iter().all(|(_, d)| **d == Dim::Fixed) {
        return p.shape.len().to_string();
    }
    let side = |&(n, d): &(usize, &Dim)| match d {
        Dim::Dof => format!("{upper}_DOF"),
        Dim::Size(name) => format!("{upper}_{name}"),
        Dim::Fixed => n.to_string(),
    };
    dims.iter().map(side).collect::<Vec<_>>().join(" * ")
}

/// The C parameter list of `f` (lengths by [`array_len`]).
fn signature(f: &Function, real: &str, upper: &str) -> String {
    let ins = f.inputs.iter().map(|p| format!("const {real} {}[{}]", p.name, array_len(p, upper)));
    let outs = f.outputs.iter().map(|p| format!("{real} {}[{}]", p.name, array_len(p, upper)));
    ins.chain(outs).collect::<Vec<_>>().join(", ")
}

/// Marks the inputs read by statements `range` and by the stores `stores`.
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

/// The statements `range` of `f` with their stores (`after`, as [`Function::stores_after`];
/// `leading`: the stores printed before the first statement), and, in a part of a split
/// function, the writes of the values later parts read. Also says whether a run of sines and
/// cosines was batched into a `<prefix>_sincos_n` call.
fn statements(pr: &Printer<'_>, range: std::ops::Range<usize>, leading: &[usize], prefix: &str) -> (Vec<String>, bool) {
    let f = pr.f;
    let store = |i: usize| {
        let s = &f.stores[i];
        format!("{}[{}] = {};", f.outputs[s.param].name, s.index, pr.operand(s.value))
    };
    let after = f.stores_after();
    let carry_out = |t: usize| -> Option<String> {
        let (split, _) = pr.part?;
        let slot = split.carry[t]?;
        Some(format!("{CARRY}[{slot}] = {};", f.temps[t]))
    };
    let mut body: Vec<String> = leading.iter().map(|&i| store(i)).collect();
    // Runs of sines and cosines go through one `sincos_n` call (vectorizable; f64, whole
    // functions only: a split part would need carry writes inside the run).
    let batch = pr.batch_trig && pr.precision == Precision::F64 && pr.part.is_none();
    let mut groups = 0usize;
    let mut skip_to = range.start;
    for k in range.clone() {
        if k < skip_to {
            continue;
        }
        if batch && matches!(f.body[k].op, Op::SinCos(_)) {
            let (members, end) = sincos_run(f, k, range.end);
            if members.len() >= 2 {
                let g = groups;
                groups += 1;
                let n = members.len();
                let mut deferred = Vec::new();
                for j in k..end {
                    match f.body[j].op {
                        Op::SinCos(_) | Op::CosPaired(_) => deferred.extend(after[j + 1].iter().map(|&i| store(i))),
                        op => {
                            body.push(format!("const {} {} = {};", pr.real, f.temps[f.body[j].temp], pr.op(op)));
                            body.extend(after[j + 1].iter().map(|&i| store(i)));
                        }
                    }
                }
                let args: Vec<String> = members
                    .iter()
                    .map(|&m| match f.body[m].op {
                        Op::SinCos(a) => pr.operand(a),
                        _ => unreachable!("members are SinCos statements"),
                    })
                    .collect();
                body.push(format!("double trig_x{g}[{n}] = {{{}}};", args.join(", ")));
                body.push(format!("double trig_s{g}[{n}], trig_c{g}[{n}];"));
                body.push(format!("{prefix}_sincos_n(trig_x{g}, trig_s{g}, trig_c{g}, {n});"));
                for (i, &m) in members.iter().enumerate() {
                    let t = f.body[m].temp;
                    body.push(format!(
                        "const double {} = trig_s{g}[{i}], {} = trig_c{g}[{i}];",
                        f.temps[t],
                        f.temps[t + 1]
                    ));
                }
                body.extend(deferred);
                skip_to = end;
                continue;
            }
        }
        let s = &f.body[k];
        match s.op {
            Op::SinCos(a) => {
                let (sn, cn) = (&f.temps[s.temp], &f.temps[s.temp + 1]);
                let a = pr.operand(a);
                body.push(match pr.precision {
                    Precision::F64 => format!("double {sn}, {cn};\n    {prefix}_sincos({a}, &{sn}, &{cn});"),
                    Precision::F32 => format!("float {sn}, {cn};\n    {prefix}_sincosf({a}, &{sn}, &{cn});"),
                });
            }
            Op::CosPaired(_) => {}
            op => body.push(format!("const {} {} = {};", pr.real, f.temps[s.temp], pr.op(op))),
        }
        if let Op::SinCos(_) = s.op {
            // The cosine's carry write follows its definition, the `sincos` call.
            body.extend(carry_out(s.temp));
            body.extend(carry_out(s.temp + 1));
        } else if !matches!(s.op, Op::CosPaired(_)) {
            body.extend(carry_out(s.temp));
        }
        body.extend(after[k + 1].iter().map(|&i| store(i)));
    }
    (body, groups > 0)
}

/// The run of sine-cosine pairs starting at the `SinCos` statement `start`: the `SinCos`
/// statements of the run and the end of its statement range. The run goes on over statements
/// that read none of its sines and cosines (e.g. the next angle `q + offset`), so that all of
/// them can be computed together after the last one.
fn sincos_run(f: &Function, start: usize, end: usize) -> (Vec<usize>, usize) {
    let mut members = Vec::new();
    let mut produced: Vec<usize> = Vec::new();
    let mut last = start;
    let mut j = start;
    while j < end {
        let s = &f.body[j];
        match s.op {
            Op::SinCos(_) => {
                members.push(j);
                produced.extend([s.temp, s.temp + 1]);
                last = j + 1;
            }
            Op::CosPaired(_) => last = j + 1,
            op => {
                let reads =
                    op.operands().into_iter().flatten().any(|o| matches!(o, Operand::Temp(t) if produced.contains(&t)));
                if reads {
                    break;
                }
            }
        }
        j += 1;
    }
    // The run ends after its last sine-cosine pair: what follows is printed as usual.
    (members, last)
}

pub(crate) fn function_ctx(f: &Function, prefix: &str, upper: &str, precision: Precision) -> FnCtx {
    function_ctx_with(f, prefix, upper, precision, SplitLimits::default(), false)
}

fn function_ctx_with(
    f: &Function,
    prefix: &str,
    upper: &str,
    precision: Precision,
    limits: SplitLimits,
    batch_trig: bool,
) -> FnCtx {
    // `batch_trig`: the source defines `<prefix>_sincos_n` (the dynamics source; the
    // controller's does not).
    let real = match precision {
        Precision::F64 => "double",
        Precision::F32 => "float",
    };
    let split = f.split_with(limits);
    let pr = Printer { f, real, precision, part: None, batch_trig };
    let after = f.stores_after();
    let all_stores: Vec<usize> = (0..f.stores.len()).collect();
    let names_of = |used: &[bool]| -> Vec<String> {
        f.inputs.iter().zip(used).filter(|(_, u)| !**u).map(|(p, _)| p.name.clone()).collect()
    };
    let sig = signature(f, real, upper);
    let (unused, (body, calls_sincos_n), parts) = match &split {
        None => {
            let used = used_inputs(f, 0..f.body.len(), &all_stores);
            (names_of(&used), statements(&pr, 0..f.body.len(), &after[0], prefix), Vec::new())
        }
        Some(split) => {
            let stores = split.stores_of_parts(f);
            let args: Vec<&str> = f.inputs.iter().chain(&f.outputs).map(|p| p.name.as_str()).collect();
            let mut calls = vec![format!("{real} {CARRY}[{}];", split.carry_len.max(1))];
            let mut parts = Vec::new();
            for (k, range) in split.parts.iter().enumerate() {
                let name = format!("{prefix}_{}_part{k}", f.name);
                let ppr = Printer { f, real, precision, part: Some((split, range.start)), batch_trig: false };
                let leading: &[usize] = if k == 0 { &after[0] } else { &[] };
                let used = used_inputs(f, range.clone(), &stores[k]);
                let mut unused = names_of(&used);
                let written: Vec<bool> =
                    (0..f.outputs.len()).map(|o| stores[k].iter().any(|&i| f.stores[i].param == o)).collect();
                unused.extend(f.outputs.iter().zip(&written).filter(|(_, w)| !**w).map(|(p, _)| p.name.clone()));
                let reads_carry =
                    f.body[range.clone()].iter().any(|s| {
                        s.op.operands().into_iter().flatten().any(|o| matches!(o, Operand::Temp(t) if t < range.start))
                    }) || stores[k].iter().any(|&i| matches!(f.stores[i].value, Operand::Temp(t) if t < range.start));
                let writes_carry = range.clone().any(|t| split.carry[t].is_some());
                if !reads_carry && !writes_carry {
                    unused.push(CARRY.to_string());
                }
                parts.push(PartCtx {
                    signature: format!("{sig}, {real} *restrict {CARRY}"),
                    unused,
                    // (Parts never batch: `ppr.batch_trig` is false.)
                    body: statements(&ppr, range.clone(), leading, prefix).0,
                    name: name.clone(),
                });
                calls.push(format!("{name}({}, {CARRY});", args.join(", ")));
            }
            (Vec::new(), (calls, false), parts)
        }
    };
    FnCtx {
        name: f.name.clone(),
        doc: f.doc.clone(),
        signature: sig,
        params: f
            .inputs
            .iter()
            .map(|p| ParamCtx { name: p.name.clone(), doc: format!("[in] {}", p.doc) })
            .chain(f.outputs.iter().map(|p| ParamCtx { name: p.name.clone(), doc: format!("[out] {}", p.doc) }))
            .collect(),
        unused,
        body,
        stores: Vec::new(),
        ops: ops_comment(&f.op_count()),
        temps: f.temps.len(),
        parts,
        calls_sincos_n,
    }
}

#[derive(serde::Serialize)]
struct SizeCtx {
    name: String,
    value: usize,
    doc: String,
}

#[derive(serde::Serialize)]
struct TableCtx {
    name: String,
    doc: Vec<String>,
    len: String,
    lines: Vec<String>,
}

/// Whether any of `functions` computes a sine-cosine pair (then the source defines the scalar
/// `sincos` helper of its precision).
pub(crate) fn uses_sincos<'f>(functions: impl IntoIterator<Item = &'f Function>) -> bool {
    functions.into_iter().any(|f| f.body.iter().any(|s| matches!(s.op, Op::SinCos(_))))
}

/// The flags of `templates/c/sincos.c.tera` but the batched kernel's (`uses_sincos_n`):
/// the scalar helper of `precision` when `sincos`; `double_helper_at` ends the f32 comment's
/// "the same steps as the double helper …".
pub(crate) fn sincos_flags(ctx: &mut tera::Context, sincos: bool, precision: Precision, double_helper_at: &str) {
    ctx.insert("uses_sincos", &(sincos && precision == Precision::F64));
    ctx.insert("uses_sincos_f32", &(sincos && precision == Precision::F32));
    ctx.insert("double_helper_at", double_helper_at);
}

fn real_type(p: Precision) -> &'static str {
    match p {
        Precision::F64 => "double",
        Precision::F32 => "float",
    }
}

/// A table entry as a C literal of the precision (`f` suffix for float).
fn c_literal(v: f64, p: Precision) -> String {
    if v.is_infinite() {
        // <math.h>'s infinity (C99), for a limit the robot file does not give.
        let inf = if p == Precision::F64 { "HUGE_VAL" } else { "HUGE_VALF" };
        return format!("{}{inf}", if v < 0.0 { "-" } else { "" });
    }
    let lit = float_literal(v, p);
    match p {
        Precision::F64 => lit,
        Precision::F32 => format!("{lit}f"),
    }
}

/// Prints `<name>.h` and `<name>.c`; returns `(file name, contents)` pairs.
pub fn emit(unit: &Unit, options: &COptions) -> Result<Vec<(String, String)>> {
    emit_with(unit, options, SplitLimits::default())
}

/// [`emit`], splitting large functions by `limits` instead of the default (e.g.
/// [`SplitLimits::NEVER`] prints every function whole, for comparing compile times).
pub fn emit_with(unit: &Unit, options: &COptions, limits: SplitLimits) -> Result<Vec<(String, String)>> {
    let upper = unit.name.to_ascii_uppercase();
    let mut tera = tera::Tera::default();
    let backend_err = |e: tera::Error| Error::Backend { backend: "C", message: format!("{e:?}") };
    tera.add_raw_template("sincos.c", SINCOS).map_err(backend_err)?;
    tera.add_raw_template("robot.h", HEADER).map_err(backend_err)?;
    tera.add_raw_template("robot.c", SOURCE).map_err(backend_err)?;
    tera.autoescape_on(vec![]);
    let mut ctx = tera::Context::new();
    ctx.insert("banner", &unit.banner);
    ctx.insert("title", &unit.title);
    ctx.insert("contents", &unit.contents);
    ctx.insert("name", &unit.name);
    ctx.insert("NAME", &upper);
    ctx.insert("dof", &unit.joints.len());
    ctx.insert("joints", &unit.joints.iter().map(|j| super::names::c_string(j)).collect::<Vec<_>>());
    ctx.insert("joint_list", &super::names::comment_text(&unit.joints.join(", ")));
    let sizes: Vec<SizeCtx> = unit
        .sizes
        .iter()
        .map(|z| SizeCtx { name: z.name.clone(), value: z.value, doc: super::names::comment_text(&z.doc) })
        .collect();
    ctx.insert("sizes", &sizes);
    let tables: Vec<TableCtx> = unit
        .tables
        .iter()
        .map(|t| TableCtx {
            name: t.name.clone(),
            doc: t.doc.iter().map(|l| super::names::comment_text(l)).collect(),
            len: t.dims.iter().map(|d| format!("{upper}_{d}")).collect::<Vec<_>>().join(" * "),
            lines: super::wrap_list(&t.values.iter().map(|&v| c_literal(v, options.precision)).collect::<Vec<_>>(), 96),
        })
        .collect();
    ctx.insert("tables", &tables);
    ctx.insert("real", real_type(options.precision));
    ctx.insert("frame_count", &unit.frames.len());
    ctx.insert("frames", &unit.frames.iter().map(|j| super::names::c_string(j)).collect::<Vec<_>>());
    for f in &unit.functions {
        super::check_dims(f, unit.joints.len(), &unit.sizes, "C")?;
    }
    let fns: Vec<FnCtx> = unit
        .functions
        .iter()
        .map(|f| function_ctx_with(f, &unit.name, &upper, options.precision, limits, true))
        .collect();
    ctx.insert("uses_sincos_n", &fns.iter().any(|f| f.calls_sincos_n));
    sincos_flags(&mut ctx, uses_sincos(&unit.functions), options.precision, "above");
    ctx.insert("splits", &fns.iter().any(|f| !f.parts.is_empty()));
    ctx.insert("functions", &fns);
    let h = tera.render("robot.h", &ctx).map_err(backend_err)?;
    let c = tera.render("robot.c", &ctx).map_err(backend_err)?;
    Ok(vec![(format!("{}.h", unit.name), h), (format!("{}.c", unit.name), c)])
}
