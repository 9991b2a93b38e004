//! C99 back end of the controllers: `<name>_control.h` and `<name>_control.c`, printed through
//! tera templates (`templates/c/control.*.tera`). The kernels' bodies are printed by the same
//! printer as the dynamics (`back::c::function_ctx`); each step's law-specific lines (locals,
//! kernel call, commits, rejection) are printed here from its [`StepPlan`].

use crate::back::c::{function_ctx, sincos_flags, uses_sincos, FnCtx, SINCOS};
use crate::back::names::{comment_line, comment_text};
use crate::back::{float_literal, Precision};
use crate::control::plan::{FieldId, FieldType, ObserverPlan, ObserverSource, Sink, Source, StepPlan};
use crate::control::{ControlUnit, Law};
use crate::error::{Error, Result};
use crate::ir::schedule::Function;
use serde::Serialize;

const HEADER: &str = include_str!("../../../../templates/c/control.h.tera");
const SOURCE: &str = include_str!("../../../../templates/c/control.c.tera");
#[derive(Serialize)]
struct RampCtx {
    name: String,
    rate: String,
}

#[derive(Serialize)]
struct FieldCtx {
    name: String,
    doc: String,
}

#[derive(Serialize)]
struct LawCtx {
    id: String,
    doc: String,
    joint_fields: Vec<FieldCtx>,
    flags: Vec<FieldCtx>,
    estimate: Option<String>,
    ramps: Vec<RampCtx>,
    ramp_names: String,
    kernel: FnCtx,
    split: Option<FnCtx>,
    locals: Vec<String>,
    flag_inputs: Vec<String>,
    call: String,
    ok: String,
    commits: Vec<String>,
    commit_flags: Vec<String>,
    reject: Vec<String>,
}

/// The observer's state, `init` and `step` ([`ObserverPlan`]; module docs of
/// [`crate::control::plan`], "Observers").
#[derive(Serialize)]
struct ObserverCtx {
    id: String,
    kernel: FnCtx,
    joint_fields: Vec<FieldCtx>,
    flags: Vec<FieldCtx>,
    /// The step's first parameter after `state`, and the others (the prototype breaks between).
    params_head: String,
    params_tail: String,
    /// The exposed field, and the step's output of the same name.
    estimate: String,
    locals: Vec<String>,
    inputs_finite: String,
    flag_inputs: Vec<String>,
    call: String,
    ok: String,
    commits: Vec<String>,
    commit_flags: Vec<String>,
    reject: Vec<String>,
}

/// The C spelling of the scalar of `precision`.
fn real(precision: Precision) -> &'static str {
    match precision {
        Precision::F64 => "double",
        Precision::F32 => "float",
    }
}

/// `v` as a C literal of the scalar (`f` suffix in f32, so that no expression is promoted to
/// double).
fn literal(v: f64, precision: Precision) -> String {
    let text = float_literal(v, precision);
    match precision {
        Precision::F64 => text,
        Precision::F32 => format!("{text}f"),
    }
}

/// The C name of the kernel output bound to `sink` (a step local).
fn local(sink: Sink) -> &'static str {
    match sink {
        Sink::Command => "cmd",
        Sink::Raw => "raw",
        Sink::Commit { local, .. } => local,
    }
}

/// The law-specific lines of a step.
struct StepLines {
    locals: Vec<String>,
    flag_inputs: Vec<String>,
    call: String,
    ok: String,
    commits: Vec<String>,
    commit_flags: Vec<String>,
    reject: Vec<String>,
}

fn step_lines(plan: &StepPlan, kernel: &str, name: &str, upper: &str, precision: Precision, theta: bool) -> StepLines {
    let real = real(precision);
    let (one, zero) = (literal(1.0, precision), literal(0.0, precision));
    let mut locals: Vec<String> = plan.outputs.iter().map(|s| format!("{real} {}[{upper}_DOF];", local(*s))).collect();
    let mut flag_inputs = Vec::new();
    let mut args = Vec::new();
    for source in &plan.inputs {
        args.push(match *source {
            Source::Signal(s) => s.name().to_string(),
            Source::Ramps => "state->ramp".into(),
            Source::Params => "state->theta".into(),
            Source::Field(id) => {
                let f = plan.field(id);
                match f.ty {
                    FieldType::Joints => format!("state->{}", f.name),
                    FieldType::Flag => {
                        locals.push(format!("{real} {}[1];", f.name));
                        flag_inputs.push(format!("{0}[0] = state->{0} ? {one} : {zero};", f.name));
                        f.name.to_string()
                    }
                }
            }
        });
    }
    args.extend(plan.outputs.iter().map(|s| local(*s).to_string()));
    let checks: Vec<String> =
        plan.outputs.iter().map(|s| format!("{name}_all_finite({}, {upper}_DOF)", local(*s))).collect();
    let ok = conjunction(&checks);
    let commits = plan
        .joint_fields()
        .filter_map(|(id, f)| plan.commit_of(id).map(|(_, l)| format!("state->{}[i] = {l}[i];", f.name)))
        .collect();
    let flag = |&(id, v): &(crate::control::plan::FieldId, bool)| {
        format!("state->{} = {};", plan.field(id).name, if v { 1 } else { 0 })
    };
    let mut reject = Vec::new();
    let applied = match plan.safe_applied {
        Some(id) => format!("state->{}", plan.field(id).name),
        None => {
            reject.push(format!("{real} unused[{upper}_DOF];"));
            "unused".into()
        }
    };
    let theta_arg = if theta { "state->theta, " } else { "" };
    reject.push(format!(
        "status |= {name}_safe({theta_arg}state->q_hold, state->has_q_hold, tau, {applied}, state->saturated);"
    ));
    reject.extend(plan.on_reject.iter().map(flag));
    StepLines {
        locals,
        flag_inputs,
        call: format!("{kernel}({});", args.join(", ")),
        ok: format!("ok = {ok};"),
        commits,
        commit_flags: plan.on_commit.iter().map(flag).collect(),
        reject,
    }
}

/// `a && b` over `checks`, two a line (continuation lines indented as a step's condition).
fn conjunction(checks: &[String]) -> String {
    checks.chunks(2).map(|c| c.join(" && ")).collect::<Vec<_>>().join("\n            && ")
}

/// The lines of an observer's `step` and the parts of its prototype.
#[allow(clippy::too_many_arguments)]
fn observer_ctx(
    plan: &ObserverPlan,
    kernel: FnCtx,
    id: &str,
    name: &str,
    upper: &str,
    precision: Precision,
) -> Result<ObserverCtx> {
    let err = |message: &str| Error::Backend { backend: "C (control)", message: format!("{id}: {message}") };
    let real = real(precision);
    let (one, zero) = (literal(1.0, precision), literal(0.0, precision));
    let estimate = plan.estimate.ok_or_else(|| err("an observer plan exposes no estimate"))?;
    let estimate = plan.field(estimate).name;
    let mut locals = Vec::new();
    let mut flag_inputs = Vec::new();
    let mut args = Vec::new();
    let mut params = Vec::new();
    let mut measured = Vec::new();
    for source in &plan.inputs {
        args.push(match *source {
            ObserverSource::Measured(m) => {
                params.push(format!("const {real} {}[{upper}_DOF]", m.name()));
                measured.push(format!("{name}_all_finite({}, {upper}_DOF)", m.name()));
                m.name().to_string()
            }
            ObserverSource::Params => "state->theta".into(),
            ObserverSource::Field(id) => {
                let f = plan.field(id);
                match f.ty {
                    FieldType::Joints => format!("state->{}", f.name),
                    FieldType::Flag => {
                        locals.push(format!("{real} {}[1];", f.name));
                        flag_inputs.push(format!("{0}[0] = state->{0} ? {one} : {zero};", f.name));
                        f.name.to_string()
                    }
                }
            }
        });
    }
    params.push(format!("{real} {estimate}[{upper}_DOF]"));
    let mut outputs = Vec::new();
    let mut commits = Vec::new();
    let mut estimate_local = None;
    for sink in &plan.outputs {
        let Sink::Commit { field, local } = *sink else {
            return Err(err("an observer's outputs are all commits"));
        };
        outputs.push(local);
        commits.push(format!("state->{}[i] = {local}[i];", plan.field(field).name));
        if plan.estimate == Some(field) {
            estimate_local = Some(local);
        }
    }
    let estimate_local = estimate_local.ok_or_else(|| err("the estimate is not committed"))?;
    commits.push(format!("{estimate}[i] = {estimate_local}[i];"));
    locals.push(format!(
        "{real} {};",
        outputs.iter().map(|l| format!("{l}[{upper}_DOF]")).collect::<Vec<_>>().join(", ")
    ));
    args.extend(outputs.iter().map(|l| l.to_string()));
    let checks: Vec<String> = outputs.iter().map(|l| format!("{name}_all_finite({l}, {upper}_DOF)")).collect();
    let flag = |&(id, v): &(FieldId, bool)| format!("state->{} = {};", plan.field(id).name, if v { 1 } else { 0 });
    let (params_head, params_tail) = match params.split_first() {
        Some((head, tail)) => (head.clone(), tail.join(", ")),
        None => (String::new(), String::new()),
    };
    Ok(ObserverCtx {
        id: id.to_string(),
        kernel,
        joint_fields: field_ctxs(plan, FieldType::Joints),
        flags: field_ctxs(plan, FieldType::Flag),
        params_head,
        params_tail,
        estimate: estimate.to_string(),
        locals,
        inputs_finite: conjunction(&measured),
        flag_inputs,
        call: format!("{name}_{id}_kernel({});", args.join(", ")),
        ok: conjunction(&checks),
        commits,
        commit_flags: plan.on_commit.iter().map(flag).collect(),
        reject: plan.on_reject.iter().map(flag).collect(),
    })
}

/// The fields of type `ty` of a plan, for the state's declaration and `init`.
fn field_ctxs<S>(plan: &StepPlan<S>, ty: FieldType) -> Vec<FieldCtx> {
    plan.fields
        .iter()
        .filter(|f| f.ty == ty)
        .map(|f| FieldCtx { name: f.name.to_string(), doc: comment_line(f.doc) })
        .collect()
}

/// The kernel's template context; its signature's lengths come from the parameters'
/// dimensions (`back::c::array_len`).
fn fn_ctx(f: &Function, prefix: &str, upper: &str, precision: Precision) -> FnCtx {
    function_ctx(f, prefix, upper, precision)
}

fn law_ctx(law: &Law, name: &str, prefix: &str, upper: &str, precision: Precision, theta: bool) -> LawCtx {
    let plan = &law.step;
    let id = law.kind.id();
    let lines = step_lines(plan, &format!("{name}_{id}_kernel"), name, upper, precision, theta);
    LawCtx {
        id: id.to_string(),
        doc: crate::control::wrap(&comment_text(&law.doc), 96).join("\n * "),
        joint_fields: field_ctxs(plan, FieldType::Joints),
        flags: field_ctxs(plan, FieldType::Flag),
        estimate: plan.estimate.map(|f| plan.field(f).name.to_string()),
        ramps: plan.ramps.iter().map(|r| RampCtx { name: r.name.clone(), rate: literal(r.rate, precision) }).collect(),
        ramp_names: plan.ramps.iter().map(|r| r.name.as_str()).collect::<Vec<_>>().join(", "),
        kernel: fn_ctx(&law.kernel, prefix, upper, precision),
        split: law.split.as_ref().map(|f| {
            let mut c = fn_ctx(f, prefix, upper, precision);
            c.doc = crate::control::wrap(&c.doc, 96).join("\n * ");
            c
        }),
        locals: lines.locals,
        flag_inputs: lines.flag_inputs,
        call: lines.call,
        ok: lines.ok,
        commits: lines.commits,
        commit_flags: lines.commit_flags,
        reject: lines.reject,
    }
}

/// Prints `<name>_control.h` and `<name>_control.c`.
pub fn emit(unit: &ControlUnit) -> Result<Vec<(String, String)>> {
    let upper = unit.name.to_ascii_uppercase();
    let dof = unit.joints.len();
    let mut tera = tera::Tera::default();
    let backend_err = |e: tera::Error| Error::Backend { backend: "C (control)", message: format!("{e:?}") };
    super::check_dims(unit, "C (control)")?;
    tera.add_raw_template("control.h", HEADER).map_err(backend_err)?;
    tera.add_raw_template("control.c", SOURCE).map_err(backend_err)?;
    let precision = unit.precision;
    // The sine-cosine helpers of the dynamics source (one definition), under the prefix
    // `<name>_control`: the kernels call the scalar one of the precision, never the batched.
    tera.add_raw_template("sincos", SINCOS).map_err(backend_err)?;
    tera.autoescape_on(vec![]);
    let mut ctx = tera::Context::new();
    ctx.insert("banner", &unit.banner);
    ctx.insert("title", &unit.title);
    ctx.insert("name", &unit.name);
    ctx.insert("NAME", &upper);
    ctx.insert("dt", &literal(unit.dt, precision));
    ctx.insert("real", real(precision));
    ctx.insert("zero", &literal(0.0, precision));
    ctx.insert("one", &literal(1.0, precision));
    let (bits, exponent) = match precision {
        Precision::F64 => ("uint64_t", "UINT64_C(0x7ff0000000000000)"),
        Precision::F32 => ("uint32_t", "UINT32_C(0x7f800000)"),
    };
    ctx.insert("bits", bits);
    ctx.insert("exponent", exponent);
    ctx.insert("joint_list", &comment_text(&unit.joints.join(", ")));
    let summary: Vec<String> = unit.summary.iter().flat_map(|s| crate::control::wrap(&comment_text(s), 96)).collect();
    ctx.insert("summary", &summary);
    let prefix = format!("{}_control", unit.name);
    ctx.insert("safe", &unit.safe.as_ref().map(|f| fn_ctx(f, &prefix, &upper, precision)));
    let theta = unit.theta.is_some();
    let laws: Vec<LawCtx> =
        unit.laws.iter().map(|l| law_ctx(l, &unit.name, &prefix, &upper, precision, theta)).collect();
    // With run-time parameters: the robot file's base parameters, what init puts in theta.
    let theta0: Option<Vec<String>> = unit.theta.as_ref().map(|t| {
        let lits: Vec<String> = t.iter().map(|&v| literal(v, precision)).collect();
        lits.chunks(4).map(|c| c.join(", ")).collect()
    });
    ctx.insert("theta", &theta0);
    ctx.insert("laws", &laws);
    let momentum = match &unit.momentum {
        Some(f) => {
            let mut c = fn_ctx(f, &prefix, &upper, precision);
            c.doc = crate::control::wrap(&comment_text(&c.doc), 96).join("\n * ");
            let plan = crate::control::momentum::plan(dof, unit.theta.as_ref().map(|t| t.len()));
            Some(observer_ctx(&plan, c, crate::control::momentum::ID, &unit.name, &upper, precision)?)
        }
        None => None,
    };
    ctx.insert("momentum", &momentum);
    let h = tera.render("control.h", &ctx).map_err(backend_err)?;
    let functions = unit
        .safe
        .iter()
        .chain(unit.laws.iter().flat_map(|l| std::iter::once(&l.kernel).chain(&l.split)))
        .chain(&unit.momentum);
    let sincos = if uses_sincos(functions) {
        let mut sc = tera::Context::new();
        sc.insert("name", &prefix);
        sc.insert("uses_sincos_n", &false);
        sincos_flags(&mut sc, true, precision, "of the dynamics source");
        tera.render("sincos", &sc).map_err(backend_err)?
    } else {
        String::new()
    };
    ctx.insert("sincos", &sincos);
    let c = tera.render("control.c", &ctx).map_err(backend_err)?;
    Ok(vec![(format!("{}_control.h", unit.name), h), (format!("{}_control.c", unit.name), c)])
}
