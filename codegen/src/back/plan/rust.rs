//! Rust back end of the controllers: `<name>_control.rs`, one `pub mod <name>_control { … }`
//! item (so it can be `include!`d) with a submodule per law. Kernels are printed by the
//! dynamics printer (`back::rust::function`); each step is quoted here from its [`StepPlan`].
//! `no_std`, allocation-free, no panicking path (every index is a constant or an iterator over a
//! fixed-size array).

use crate::back::rust::{function, RustOptions};
use crate::back::{float_literal, Precision};
use crate::control::plan::{FieldId, FieldType, ObserverPlan, ObserverSource, Sink, Source, StepPlan};
use crate::control::{ControlUnit, Law};
use crate::error::{Error, Result};
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

fn lit(v: f64, precision: Precision) -> TokenStream {
    let text = float_literal(v, precision);
    let text = if text.contains('.') || text.contains('e') { text } else { format!("{text}.0") };
    text.parse().unwrap_or_else(|_| quote!(0.0))
}

fn docs(text: &str) -> TokenStream {
    let lines: Vec<String> = text
        .lines()
        .flat_map(|l| if l.is_empty() { vec![String::new()] } else { crate::control::wrap(l, 96) })
        .map(|l| {
            // Comment-safe (no invisible or reordering character, whatever a name held), then
            // rustdoc-safe (no link or HTML brackets).
            let escaped: String = crate::back::names::comment_text(&l)
                .chars()
                .flat_map(|c| if "[]<>".contains(c) { vec!['\\', c] } else { vec![c] })
                .collect();
            format!(" {escaped}")
        })
        .collect();
    quote!(#(#[doc = #lines])*)
}

/// Doc attributes, one per line of `text`.
fn doc_lines(text: &str) -> TokenStream {
    let lines = text.lines().map(|l| format!(" {l}"));
    quote!(#(#[doc = #lines])*)
}

/// The Rust name of the kernel output bound to `sink` (a step local).
fn local(sink: Sink) -> proc_macro2::Ident {
    match sink {
        Sink::Command => format_ident!("cmd"),
        Sink::Raw => format_ident!("raw"),
        Sink::Commit { local, .. } => format_ident!("{local}"),
    }
}

/// The kernel call and the commit of an accepted step, as the block's tokens (its value: ok).
fn call_and_commit(plan: &StepPlan) -> TokenStream {
    let mut prelude = Vec::new();
    let mut args = Vec::new();
    for source in &plan.inputs {
        args.push(match *source {
            Source::Signal(s) => {
                let id = format_ident!("{}", s.name());
                quote!(#id)
            }
            Source::Ramps => quote!(&state.ramp),
            Source::Params => quote!(&state.theta),
            Source::Field(id) => {
                let f = plan.field(id);
                let name = format_ident!("{}", f.name);
                match f.ty {
                    FieldType::Joints => quote!(&state.#name),
                    FieldType::Flag => {
                        prelude.push(quote!(let #name = [if state.#name { 1.0 } else { 0.0 }];));
                        quote!(&#name)
                    }
                }
            }
        });
    }
    let mut decls = Vec::new();
    for sink in &plan.outputs {
        let l = local(*sink);
        if let Sink::Commit { .. } = sink {
            decls.push(quote!(let mut #l = [0.0; DOF];));
        }
        args.push(quote!(&mut #l));
    }
    let checks = plan.outputs.iter().map(|s| {
        let l = local(*s);
        quote!(all_finite(&#l))
    });
    let flag = |&(id, v): &(FieldId, bool)| {
        let name = format_ident!("{}", plan.field(id).name);
        quote!(state.#name = #v;)
    };
    let commits: Vec<TokenStream> = plan
        .joint_fields()
        .filter_map(|(id, f)| {
            plan.commit_of(id).map(|(_, l)| {
                let (name, l) = (format_ident!("{}", f.name), format_ident!("{l}"));
                quote!(state.#name = #l;)
            })
        })
        .chain(plan.on_commit.iter().map(flag))
        .collect();
    if commits.is_empty() {
        quote! {
            kernel(#(#args),*);
            #(#checks)&&*
        }
    } else {
        quote! {
            #(#decls)*
            #(#prelude)*
            kernel(#(#args),*);
            if #(#checks)&&* {
                #(#commits)*
                true
            } else {
                false
            }
        }
    }
}

/// The Rust scalar type of `precision`.
fn real(precision: Precision) -> TokenStream {
    match precision {
        Precision::F64 => quote!(f64),
        Precision::F32 => quote!(f32),
    }
}

fn law_module(law: &Law, runtime: &TokenStream, precision: Precision, theta: bool) -> TokenStream {
    let plan = &law.step;
    let real = real(precision);
    // `Controller<DOF>` is `Controller<DOF, f64>`: the f64 output keeps its spelling.
    let trait_args = match precision {
        Precision::F64 => quote!(DOF),
        Precision::F32 => quote!(DOF, f32),
    };
    let id = format_ident!("{}", law.kind.id());
    let ty = format_ident!("{}", law.kind.type_name());
    let name_str = law.kind.id();
    let nr = plan.ramps.len();
    let kernel = function(&law.kernel, precision, runtime);
    let split = law.split.as_ref().map(|f| {
        let tokens = function(f, precision, runtime);
        quote!(#[allow(clippy::too_many_arguments)] #tokens)
    });
    let law_doc = docs(&law.doc);
    let ramp_names = plan.ramps.iter().map(|r| r.name.as_str()).collect::<Vec<_>>().join(", ");
    let (obs_fields, field_inits) = state_fields(plan, &real);
    let obs_init = quote!(#(#field_inits,)*);
    let (ramp_field, ramp_init, ramp_const, ramp_advance) = if nr > 0 {
        let k = Literal::usize_unsuffixed(nr);
        let rates = plan.ramps.iter().map(|r| lit(r.rate, precision));
        let doc = format!(" ρ^t of the gain ramps ({ramp_names}), t = step · dt.");
        let cdoc = format!(" ρ^dt of each gain ramp ({ramp_names}): `ramp` is multiplied by it after every step.");
        (
            quote! { #[doc = #doc] pub ramp: [#real; #k], },
            quote! { ramp: [1.0; #k], },
            quote! {
                #[doc = #cdoc]
                #[allow(clippy::excessive_precision)]
                pub const RAMP_RATE: [#real; #k] = [#(#rates),*];
            },
            quote! {
                for (r, k) in state.ramp.iter_mut().zip(RAMP_RATE) {
                    *r *= k;
                }
            },
        )
    } else {
        (quote!(), quote!(), quote!(), quote!())
    };
    let tp = ThetaParts::new(theta, &real, "controller");
    let (theta_field, theta_init, theta_fns, theta_arg, theta_use) =
        (&tp.field, &tp.init, &tp.fns, &tp.arg, quote!(, THETA0, NBASE));
    let reset = if theta {
        quote! {
            /// Puts `state` back to time zero, keeping its base parameters θ.
            pub fn reset(state: &mut State) {
                *state = State { theta: state.theta, ..State::new() };
            }
        }
    } else {
        quote! {
            /// Puts `state` back to time zero.
            pub fn reset(state: &mut State) {
                *state = State::new();
            }
        }
    };
    let theta_use = if theta { theta_use } else { quote!() };
    let estimate_field = plan.estimate.map(|f| format_ident!("{}", plan.field(f).name));
    let (d_hat_param, d_hat_doc, d_hat_out) = match &estimate_field {
        Some(f) => (
            quote!(, d_hat: &mut [#real; DOF]),
            quote!(#[doc = " * `d_hat` (out): the disturbance estimate d̂ used by this step (N m)"]),
            quote!(*d_hat = state.#f;),
        ),
        None => (quote!(), quote!(), quote!()),
    };
    let call = call_and_commit(plan);
    let reject_flags = plan.on_reject.iter().map(|&(id, v)| {
        let name = format_ident!("{}", plan.field(id).name);
        quote!(state.#name = #v;)
    });
    let fallback = match plan.safe_applied {
        Some(f) => {
            let f = format_ident!("{}", plan.field(f).name);
            quote! {
                status |= super::safe(#theta_arg &state.q_hold, state.has_q_hold, tau, &mut state.#f, &mut state.saturated);
                #(#reject_flags)*
            }
        }
        None => quote! {
            let mut unused = [0.0; DOF];
            status |= super::safe(#theta_arg &state.q_hold, state.has_q_hold, tau, &mut unused, &mut state.saturated);
            #(#reject_flags)*
        },
    };
    let estimate = match &estimate_field {
        Some(f) => quote! {
            fn disturbance_estimate(state: &State) -> [#real; DOF] {
                state.#f
            }
        },
        None => quote!(),
    };
    let step_call_args = if estimate_field.is_some() { quote!(, &mut [0.0; DOF]) } else { quote!() };
    let mod_doc = format!(" The {name_str} controller (see the module `{name_str}`'s functions).");
    let step_doc = format!(
        " One sample of the {name_str} controller: call once per [`DT`](super::DT) and apply `tau` until the \
         next call (zero-order hold)."
    );
    quote! {
        #law_doc
        pub mod #id {
            use super::{all_finite, Status, DOF #theta_use};
            #ramp_const
            /// The controller's state; start from [`init`] (or [`State::new`]).
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct State {
                #obs_fields
                #ramp_field
                #theta_field
                /// Last finite measured q (the safe torque is computed there).
                pub q_hold: [#real; DOF],
                /// True once `q_hold` holds a finite measurement.
                pub has_q_hold: bool,
                /// Joints whose command was clipped in the last step.
                pub saturated: [bool; DOF],
                /// Steps since init (rejected ones included; wraps after 2⁶⁴).
                pub step: u64,
                /// Status of the last step.
                pub status: Status,
            }
            impl State {
                /// Time zero: observer stopped (d̂ = 0), gain ramps at t = 0, step 0.
                pub const fn new() -> State {
                    State {
                        #obs_init
                        #ramp_init
                        #theta_init
                        q_hold: [0.0; DOF],
                        has_q_hold: false,
                        saturated: [false; DOF],
                        step: 0,
                        status: Status::OK,
                    }
                }
            }
            impl Default for State {
                fn default() -> State {
                    State::new()
                }
            }
            /// A fresh state ([`State::new`]).
            pub const fn init() -> State {
                State::new()
            }
            #reset
            #theta_fns
            #[doc = #step_doc]
            #[doc = ""]
            #[doc = " * `q`, `qd`: measured joint positions and velocities (rad, rad/s or m, m/s)"]
            #[doc = " * `q_ref`, `qd_ref`, `qdd_ref`: reference position, velocity, acceleration"]
            #[doc = " * `tau` (out): command, clipped to the torque limits (the safe torque on a non-finite input)"]
            #d_hat_doc
            #[doc = ""]
            #[doc = " On a non-finite input or result: `tau` is the safe torque, the observer is not updated, and"]
            #[doc = " the status says so."]
            #[allow(clippy::too_many_arguments)]
            pub fn step(
                state: &mut State,
                q: &[#real; DOF],
                qd: &[#real; DOF],
                q_ref: &[#real; DOF],
                qd_ref: &[#real; DOF],
                qdd_ref: &[#real; DOF],
                tau: &mut [#real; DOF]
                #d_hat_param
            ) -> Status {
                let mut status = Status::OK;
                if all_finite(q) {
                    state.q_hold = *q;
                    state.has_q_hold = true;
                }
                let ok = if all_finite(q) && all_finite(qd) && all_finite(q_ref) && all_finite(qd_ref) && all_finite(qdd_ref) {
                    let mut cmd = [0.0; DOF];
                    let mut raw = [0.0; DOF];
                    let ok = { #call };
                    if ok {
                        *tau = cmd;
                        for ((s, c), r) in state.saturated.iter_mut().zip(&cmd).zip(&raw) {
                            *s = c != r;
                        }
                        if state.saturated.iter().any(|&s| s) {
                            status |= Status::SATURATED;
                        }
                    } else {
                        status |= Status::NONFINITE_RESULT;
                    }
                    ok
                } else {
                    status |= Status::NONFINITE_INPUT;
                    false
                };
                if !ok {
                    #fallback
                }
                #d_hat_out
                #ramp_advance
                state.step = state.step.wrapping_add(1);
                state.status = status;
                status
            }
            #[allow(clippy::too_many_arguments)]
            #kernel
            #split
            #[doc = #mod_doc]
            #[derive(Clone, Copy, Debug, Default)]
            pub struct #ty;
            impl #runtime::control::Controller<#trait_args> for #ty {
                type State = State;
                const NAME: &'static str = #name_str;
                const DT: f64 = super::DT;
                fn init() -> State {
                    State::new()
                }
                fn step(
                    state: &mut State,
                    q: &[#real; DOF],
                    qd: &[#real; DOF],
                    q_ref: &[#real; DOF],
                    qd_ref: &[#real; DOF],
                    qdd_ref: &[#real; DOF],
                    tau: &mut [#real; DOF],
                ) -> Status {
                    step(state, q, qd, q_ref, qd_ref, qdd_ref, tau #step_call_args)
                }
                #estimate
            }
        }
    }
}

/// The θ parts of a state with run-time parameters (all empty without): the field, its initial
/// value, `set_params` and the argument that passes θ to `safe`.
struct ThetaParts {
    field: TokenStream,
    init: TokenStream,
    fns: TokenStream,
    arg: TokenStream,
}

impl ThetaParts {
    fn new(theta: bool, real: &TokenStream, what: &str) -> ThetaParts {
        if !theta {
            return ThetaParts { field: quote!(), init: quote!(), fns: quote!(), arg: quote!() };
        }
        let doc = format!(
            " Sets the base parameters θ the next steps use (the order and units of the dynamics \
             module's `BASE_PARAMS`); call it between two steps. The rest of the {what}'s state is kept. \
             Returns false, and changes nothing, if an entry is NaN or infinite."
        );
        ThetaParts {
            field: quote! {
                /// Base parameters θ of the model (the dynamics module's `BASE_PARAMS` order); see
                /// [`set_params`].
                pub theta: [#real; NBASE],
            },
            init: quote!(theta: THETA0,),
            fns: quote! {
                #[doc = #doc]
                pub fn set_params(state: &mut State, theta: &[#real; NBASE]) -> bool {
                    if !theta.iter().all(|v| v.is_finite()) {
                        return false;
                    }
                    state.theta = *theta;
                    true
                }
            },
            arg: quote!(&state.theta,),
        }
    }
}

/// The state fields of a plan: declarations and initial values.
fn state_fields<S>(plan: &StepPlan<S>, real: &TokenStream) -> (TokenStream, Vec<TokenStream>) {
    let decls = plan.fields.iter().map(|f| {
        let name = format_ident!("{}", f.name);
        let doc = doc_lines(f.doc);
        let ty = match f.ty {
            FieldType::Joints => quote!([#real; DOF]),
            FieldType::Flag => quote!(bool),
        };
        quote!(#doc pub #name: #ty,)
    });
    let inits = plan.fields.iter().map(|f| {
        let name = format_ident!("{}", f.name);
        match f.ty {
            FieldType::Joints => quote!(#name: [0.0; DOF]),
            FieldType::Flag => quote!(#name: false),
        }
    });
    (quote!(#(#decls)*), inits.collect())
}

/// An observer's module (the momentum observer's, `id`): state, `init`, `step` around the
/// traced kernel, printed from its plan (module docs of [`crate::control::plan`], "Observers").
fn observer_module(
    id: &str,
    kernel: &crate::ir::schedule::Function,
    plan: &ObserverPlan,
    runtime: &TokenStream,
    precision: Precision,
    theta: bool,
) -> Result<TokenStream> {
    let err = |message: &str| Error::Backend { backend: "Rust (control)", message: format!("{id}: {message}") };
    let real = real(precision);
    let tp = ThetaParts::new(theta, &real, "observer");
    let (theta_field, theta_init, theta_fns) = (&tp.field, &tp.init, &tp.fns);
    let theta_use = if theta { quote!(, THETA0, NBASE) } else { quote!() };
    let kernel = function(kernel, precision, runtime);
    let module = format_ident!("{id}");
    let (fields, inits) = state_fields(plan, &real);
    let estimate = plan.estimate.ok_or_else(|| err("an observer plan exposes no estimate"))?;
    let estimate = format_ident!("{}", plan.field(estimate).name);
    let mut params = Vec::new();
    let mut measured = Vec::new();
    let mut prelude = Vec::new();
    let mut args = Vec::new();
    for source in &plan.inputs {
        args.push(match *source {
            ObserverSource::Measured(m) => {
                let name = format_ident!("{}", m.name());
                params.push(quote!(#name: &[#real; DOF]));
                measured.push(quote!(all_finite(#name)));
                quote!(#name)
            }
            ObserverSource::Params => quote!(&state.theta),
            ObserverSource::Field(id) => {
                let f = plan.field(id);
                let name = format_ident!("{}", f.name);
                match f.ty {
                    FieldType::Joints => quote!(&state.#name),
                    FieldType::Flag => {
                        prelude.push(quote!(let #name = [if state.#name { 1.0 } else { 0.0 }];));
                        quote!(&#name)
                    }
                }
            }
        });
    }
    let mut locals = Vec::new();
    let mut commits = Vec::new();
    let mut estimate_local = None;
    for sink in &plan.outputs {
        let Sink::Commit { field, local } = *sink else {
            return Err(err("an observer's outputs are all commits"));
        };
        let (f, l) = (format_ident!("{}", plan.field(field).name), format_ident!("{local}"));
        if plan.estimate == Some(field) {
            estimate_local = Some(l.clone());
        }
        commits.push(quote!(state.#f = #l;));
        args.push(quote!(&mut #l));
        locals.push(l);
    }
    let estimate_local = estimate_local.ok_or_else(|| err("the estimate is not committed"))?;
    let zeros = locals.iter().map(|_| quote!([0.0; DOF]));
    let checks = locals.iter().map(|l| quote!(all_finite(&#l)));
    let flag = |&(id, v): &(FieldId, bool)| {
        let name = format_ident!("{}", plan.field(id).name);
        quote!(state.#name = #v;)
    };
    let commit_flags = plan.on_commit.iter().map(flag);
    let reject: Vec<TokenStream> = plan.on_reject.iter().map(flag).collect();
    Ok(quote! {
        #[doc = " The generalized-momentum observer: r estimates the external joint torques, with the"]
        #[doc = " first-order lag 1/K_o (see the file header for K_o)."]
        pub mod #module {
            use super::{all_finite, DOF #theta_use};
            #[doc = " The observer's state."]
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct State {
                #fields
                #theta_field
            }
            impl State {
                #[doc = " The initial state (the first step primes the observer; its r is zero)."]
                pub const fn new() -> State {
                    State { #(#inits,)* #theta_init }
                }
            }
            #theta_fns
            impl Default for State {
                fn default() -> State {
                    State::new()
                }
            }
            #[doc = " The initial state."]
            pub const fn init() -> State {
                State::new()
            }
            #[doc = " One sample: call once per [`DT`](super::DT) with the measured `q`, `qd` and the joint"]
            #[doc = " torque `tau` applied over the last sample; writes the estimate `r` (N m). On a"]
            #[doc = " non-finite input or result the state is kept, `r` is the last estimate and the"]
            #[doc = " return value is false."]
            pub fn step(state: &mut State, #(#params,)* #estimate: &mut [#real; DOF]) -> bool {
                *#estimate = state.#estimate;
                if !(#(#measured)&&*) {
                    #(#reject)*
                    return false;
                }
                #(#prelude)*
                let (#(mut #locals),*) = (#(#zeros),*);
                kernel(#(#args),*);
                if !(#(#checks)&&*) {
                    #(#reject)*
                    return false;
                }
                #(#commits)*
                #(#commit_flags)*
                *#estimate = #estimate_local;
                true
            }
            #[allow(clippy::too_many_arguments)]
            #kernel
        }
    })
}

/// Prints `<name>_control.rs`.
pub fn emit(unit: &ControlUnit, options: &RustOptions) -> Result<Vec<(String, String)>> {
    let runtime: TokenStream = options
        .runtime_path
        .as_deref()
        .unwrap_or("::armgen_runtime")
        .parse()
        .map_err(|e| Error::Backend { backend: "Rust (control)", message: format!("bad runtime path: {e}") })?;
    super::check_dims(unit, "Rust (control)")?;
    let dof = unit.joints.len();
    let module = format_ident!("{}_control", unit.name);
    let dof_lit = Literal::usize_unsuffixed(dof);
    let dt = lit(unit.dt, Precision::F64);
    let precision = unit.precision;
    let real = real(precision);
    let theta = unit.theta.is_some();
    let laws = unit.laws.iter().map(|l| law_module(l, &runtime, precision, theta));
    let momentum = match &unit.momentum {
        Some(k) => {
            let plan = crate::control::momentum::plan(dof, unit.theta.as_ref().map(|t| t.len()));
            Some(observer_module(crate::control::momentum::ID, k, &plan, &runtime, precision, unit.theta.is_some())?)
        }
        None => None,
    };
    let safe_fn = unit.safe.as_ref().map(|f| function(f, precision, &runtime));
    let (safe_theta_param, safe_theta_arg, safe_theta_unused) = if theta {
        (quote!(theta: &[#real; NBASE],), quote!(theta,), quote!(let _ = theta;))
    } else {
        (quote!(), quote!(), quote!())
    };
    let safe_body = if unit.safe.is_some() {
        quote! {
            let mut raw = [0.0; DOF];
            if has_q_hold {
                safe_torque(q_hold, #safe_theta_arg tau, &mut raw, u_applied);
            } else {
                *tau = [0.0; DOF];
                *u_applied = [0.0; DOF];
            }
        }
    } else {
        quote! {
            #safe_theta_unused
            let _ = (q_hold, has_q_hold);
            let raw = [0.0; DOF];
            *tau = [0.0; DOF];
            *u_applied = [0.0; DOF];
        }
    };
    let theta_consts = match &unit.theta {
        Some(t) => {
            let nb = Literal::usize_unsuffixed(t.len());
            let values = t.iter().map(|&v| lit(v, precision));
            quote! {
                /// Number of base parameters θ (the dynamics module's `NBASE`).
                pub const NBASE: usize = #nb;
                /// The robot file's base parameters (the dynamics module's `BASE_PARAMS`): every
                /// state's θ after `init`; `set_params` replaces it.
                #[allow(clippy::excessive_precision)]
                pub const THETA0: [#real; NBASE] = [#(#values),*];
            }
        }
        None => quote!(),
    };
    let mut header = vec![unit.title.clone(), String::new()];
    header.push(format!("Joint order: {}.", unit.joints.join(", ")));
    header.push(
        "Units: SI. One submodule per control law, each with `State`, `init`, `reset`, `step` and a type \
         implementing `armgen_runtime::control::Controller`."
            .into(),
    );
    if theta {
        header.push(String::new());
        header.push(
            "Run-time parameters: every model-based kernel (the laws, the safe torque, the HOFA split, the \
             momentum observer) evaluates M, C, G and the drive friction at the base parameters θ in its \
             state (`theta`, the order and units of the dynamics module's `BASE_PARAMS`). `init` puts the \
             robot file's base parameters there ([`THETA0`]); `set_params` replaces them between two steps \
             (an estimate from identification, say) and keeps the rest of the state. No constant of the step \
             depends on θ, so `set_params` only copies it. The gains and the observer gain below were \
             designed and checked at the robot file's parameters; θ must describe a physically consistent \
             robot (M(q) positive definite), which `set_params` cannot check."
                .into(),
        );
    }
    header.push(String::new());
    header.push("Design (computed and checked at generation time):".into());
    header.extend(unit.summary.iter().map(|s| {
        if s.starts_with("  ") {
            format!("  - {}", s.trim())
        } else {
            format!("* {s}")
        }
    }));
    let header = docs(&header.join("\n"));
    let tokens = quote! {
        #header
        pub mod #module {
            pub use #runtime::control::Status;
            /// Number of actuated joints.
            pub const DOF: usize = #dof_lit;
            /// The sample period the controllers were designed for (s).
            pub const DT: f64 = #dt;
            #theta_consts
            fn all_finite(x: &[#real; DOF]) -> bool {
                x.iter().all(|v| v.is_finite())
            }
            #safe_fn
            /// The safe command and the joint torque it applies; marks clipped joints.
            fn safe(
                #safe_theta_param
                q_hold: &[#real; DOF],
                has_q_hold: bool,
                tau: &mut [#real; DOF],
                u_applied: &mut [#real; DOF],
                saturated: &mut [bool; DOF],
            ) -> Status {
                #safe_body
                for ((s, c), r) in saturated.iter_mut().zip(tau.iter()).zip(&raw) {
                    *s = c != r;
                }
                if saturated.iter().any(|&s| s) {
                    Status::SATURATED
                } else {
                    Status::OK
                }
            }
            #(#laws)*
            #momentum
        }
    };
    let file: syn::File = syn::parse2(tokens).map_err(|e| Error::Backend {
        backend: "Rust (control)",
        message: format!("generated tokens do not parse: {e}"),
    })?;
    let text = format!(
        "// {}\n// Do not edit: regenerate with armgen instead.\n\n{}",
        unit.banner,
        prettyplease::unparse(&file)
    );
    Ok(vec![(format!("{}_control.rs", unit.name), text)])
}
