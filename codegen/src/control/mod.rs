//! Controller generation: the fully-actuated (HOFA) feedback with a nonlinear disturbance
//! observer (the seed paper's controller), and computed-torque, PD and backstepping baselines,
//! all emitted as allocation-free straight-line code that needs no matrix inversion at run time.
//!
//! # Shape
//! A one-way stack, each layer importing only those below it:
//!
//! 1. [`common`] (spec errors, tables, ramps, the law-independent [`common::Base`], numerics),
//!    [`eig`], [`plan`] (the [`plan::StepPlan`] data), [`trace`] (tracing helpers, the safe torque);
//! 2. [`law`]: the traits every law implements and one module per law (`hofa/` with its
//!    feedback `design` and `observer`, `ct`, `pd`, `backstepping`, `pd_feedforward`), each owning
//!    its spec tables, its design, its traced torque and its reference implementation;
//!    [`law::trace`] turns a design into a straight-line *kernel* ([`crate::ir::schedule::Function`])
//!    plus its step plan: the state fields, where every kernel input comes from and every output
//!    goes (bound by handle, not by position), what an accepted step commits, what a rejected one
//!    does (safe torque, flags), the gain ramps and the exposed estimate;
//! 3. [`registry`]: [`registry::LAWS`], the one list of laws, and the [`Kind`] handle;
//! 4. [`spec`] (TOML → [`spec::Spec`]: the shared keys, and each asked-for law's tables read by
//!    the law) and [`momentum`] (the external-torque observer);
//! 5. [`analysis`] ([`analysis::finite`]: every constant finite, tracing each kernel once;
//!    [`analysis::margins`]: robustness of the sampled loop);
//! 6. [`design`] (base, the asked-for laws, the analyses → [`design::Design`]);
//! 7. [`unit`](mod@unit) ([`ControlUnit`]: laws, safe-torque kernel, summary) and [`run`] (a plan
//!    interpreted in f64).
//!
//! `back::plan::c` and `back::plan::rust` print kernels with the dynamics printers and steps
//! from the plans, and decide nothing about a law. Adding a law is its module under [`law`] and
//! its line in [`registry::LAWS`]. The kernels are traced once, in exact arithmetic on the IR;
//! [`ControlUnit::precision`] only chooses the scalar the back ends print (f32 for
//! single-precision FPUs: tests/f32.rs bounds its error against f64). General algorithms the
//! laws use (dense LDLᵀ, C(q, q̇) v) are in [`crate::derive::linear`].
//!
//! # The HOFA law and the paper's [K0 K1]
//! Plant M(q) q̈ + C(q, q̇) q̇ + G(q) = B u + d, error x = [e; ė], e = q − q_ref. The paper picks
//! F (2n × 2n, eigenvalues in the open left half plane) and Z (n × 2n) with V = [Z; Z F]
//! nonsingular, and sets [K0 K1] = W V⁻¹ with W = B⁻¹ (M Z F² + D Z F), D = C. Because
//! V V⁻¹ = I gives Z F V⁻¹ = [0 I], the velocity term is D Z F V⁻¹ x = C ė and the feedback is
//!
//! u_f = M(q) Z F² V⁻¹ x + C(q, q̇) ė = M(q) Ā x + C(q, q̇) ė,  Ā = Z F² V⁻¹ (n × 2n, constant).
//!
//! With u = B⁻¹ (u_c + u_f), u_c = M q̈_ref + C q̇_ref + G − d̂, the generated law is exactly
//!
//! u = B⁻¹ [M(q) (q̈_ref + Ā x) + C(q, q̇) q̇ + G(q) − d̂],
//!
//! and with d̂ = d the error obeys ë = Ā x, i.e. ẋ = A_c x with A_c = `[[0, I], [Ā]]`; A_c V = V F,
//! so A_c has exactly the eigenvalues of F. Ā is computed once, in f64, when the code is
//! generated ([`law::hofa::design`]), so the step contains no inverse and no eigenvalue assignment. Neither
//! M nor C is formed for the law itself: in the computed-torque law M a + C q̇ + G is **one**
//! recursive Newton–Euler pass with acceleration a = q̈_ref + Ā x; the HOFA step, whose observer
//! needs M and C q̇ + G anyway, reuses them (M a + (C q̇ + G), n² multiply-adds, cheaper than a
//! second pass).
//!
//! **Measured state.** M, C, G are evaluated at the measured q, q̇. The seed's scripts evaluated
//! them at the tracking error e instead (their eq. (12) writes the error dynamics with
//! M(θ_e)); that is only right for a model that does not depend on q, and is not what a
//! controller on a real arm can do.
//!
//! # The observer and its discretisation
//! d̂ = z + p, p = Y q̇, Y = c m_p, ż = L (C q̇ + G − u − p − z), L = Y M⁻¹. Then
//! d/dt d̂ = L (d − d̂): the estimate error e_d = d̂ − d obeys ė_d = −L e_d − ḋ. With m_p and M
//! symmetric positive definite, L is similar to Y^½ M⁻¹ Y^½ and has real positive eigenvalues;
//! for the time-varying M(q), V = ξᵀ M ξ with ξ = Y⁻¹ e_d gives V̇ = −ξᵀ (2Y − Ṁ) ξ (constant d),
//! so the condition checked at generation time is 2 c m_p − Ṁ(q, q̇) ≻ 0 over the velocity box
//! (the paper's "M̃ = 2 m_p − dM/dt > 0").
//!
//! Each step (sample k, measurements q_k, q̇_k) first completes the observer over the last
//! sample by **backward Euler**, with the torque u_{k−1} that was held over it:
//!
//! (M(q_k) + dt Y) w = C q̇_k + G(q_k) − u_{k−1} − Y q̇_k − z_{k−1},  z_k = z_{k−1} + dt Y w,
//!
//! (one factorisation of the symmetric positive definite M + dt Y: the sparse LᵀDL of the tree
//! when Y does not couple branches, else a dense LDLᵀ), then d̂_k = z_k + Y q̇_k and u_k. In the
//! sampled loop this makes the estimate error contract as e_d ← (I + dt L)⁻¹ e_d per sample: stable
//! for any dt. (The eig(L) of the seed's gains on sagittarius reach 3.4e3 1/s, dt · λ = 3.4: an
//! explicit Euler step diverges; so does the "implicit in z, explicit in p" step that uses p_{k−1}
//! and u_k, whose error contracts as I − dt L.) The first step after init or after a rejected
//! step restarts the observer at d̂ = d_hold (zero after init, the last estimate otherwise):
//! z = d_hold − Y q̇, no update.
//!
//! # Saturation and the safe torque
//! The command is clipped per joint with branch-free min/max inside the traced step, so the
//! observer is fed the torque actually applied (B u_clipped). On any non-finite input (or a
//! non-finite result) the step outputs the **safe torque**: gravity compensation B⁻¹ G(q_hold)
//! at the last finite measured q, clipped (zero before any finite q, or with
//! `safe_torque = "zero"`), leaves the observer state untouched and restarts it at the next good
//! step from the held estimate. Gravity compensation is the default because it holds an arm
//! where it was (a zero command lets it fall); it is the least surprising torque a controller that
//! has lost its inputs can apply.

pub mod analysis;
pub mod common;
pub mod design;
pub mod eig;
pub mod law;
pub mod momentum;
pub mod plan;
pub mod registry;
pub mod run;
pub mod spec;
pub mod trace;
pub mod unit;

pub use analysis::margins;
pub use registry::Kind;
pub use unit::{wrap, ControlUnit, Law};
