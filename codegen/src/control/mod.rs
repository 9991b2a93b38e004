//! Controller generation: the fully-actuated (HOFA) feedback with a nonlinear disturbance
//! observer (the seed paper's controller), and computed-torque, PD and backstepping baselines,
//! all emitted as allocation-free straight-line code that needs no matrix inversion at run time.
//!
//! # Shape
//! [`spec`] (TOML → [`spec::Spec`], shapes and signs) → [`design`] (f64: Ā, checks, defaults) →
//! one [`law::ControlLaw`] per law, each in its own file under [`law`] (hofa, ct, pd,
//! backstepping) → [`law::trace`] turns a law into a straight-line *kernel* ([`Function`]) plus a
//! [`plan::StepPlan`]: the state fields, where every kernel input comes from and every output goes
//! (bound by handle, not by position), what an accepted step commits, what a rejected one does
//! (safe torque, flags), the gain ramps and the exposed estimate → [`ControlUnit`] (laws, safe-torque
//! kernel, summary) → `back::plan::c` and `back::plan::rust`, which print kernels with the dynamics
//! printers and steps from the plans, and decide nothing about a law. [`Kind`] names the laws;
//! adding one is a law file, a [`Kind`] variant and its reference twin. The kernels are traced
//! once, in exact arithmetic on the IR; [`ControlUnit::precision`] only chooses the scalar the
//! back ends print (f32 for single-precision FPUs: tests/f32.rs bounds its error against f64). General algorithms the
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
//! generated ([`design`]), so the step contains no inverse and no eigenvalue assignment. Neither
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

pub mod design;
pub mod eig;
pub mod law;
pub mod margins;
pub mod momentum;
pub mod plan;
pub mod run;
pub mod spec;
pub mod trace;
pub mod verify;

use crate::ir::schedule::Function;
use crate::model::Model;
use design::Design;
use law::ControlLaw;

/// The generated control laws: handles of the [`law::ControlLaw`] implementations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Kind {
    /// Fully-actuated feedback with the nonlinear disturbance observer ([`law::hofa`]).
    Hofa,
    /// Computed torque, no observer ([`law::ct`]).
    Ct,
    /// PD baseline ([`law::pd`]).
    Pd,
    /// Backstepping baseline ([`law::backstepping`]).
    Backstepping,
}

impl Kind {
    /// Every kind, in output order.
    pub const ALL: [Kind; 4] = [Kind::Hofa, Kind::Ct, Kind::Pd, Kind::Backstepping];

    /// The law.
    pub fn law(self) -> &'static dyn ControlLaw {
        match self {
            Kind::Hofa => &law::hofa::Hofa,
            Kind::Ct => &law::ct::Ct,
            Kind::Pd => &law::pd::Pd,
            Kind::Backstepping => &law::backstepping::Backstepping,
        }
    }

    /// Identifier used in generated names (`<name>_<id>_step`, module `<id>`).
    pub fn id(self) -> &'static str {
        self.law().id()
    }

    /// Rust type name of the controller.
    pub fn type_name(self) -> &'static str {
        self.law().type_name()
    }

    /// True when the design contains this law.
    pub fn designed(self, design: &Design) -> bool {
        self.law().designed(design)
    }

    /// One-paragraph description of the law with its constants (generated documentation).
    pub fn law_doc(self, design: &Design) -> String {
        self.law().doc(design)
    }

    /// The reference implementation's law (`None` if not designed).
    pub fn reference(self, design: &Design) -> Option<armgen_runtime::reference::control::Law> {
        self.law().reference(design)
    }
}

fn kernel_doc(law: &dyn ControlLaw, design: &Design) -> String {
    format!(
        "The traced step of the {} controller, without the state bookkeeping of `step`: a pure function of \
         the measurements, the reference and the controller state. {}",
        law.id(),
        law.doc(design)
    )
}

/// One generated controller: its kernel, the plan of its step, and extra functions.
#[derive(Clone, Debug)]
pub struct Law {
    /// Which law.
    pub kind: Kind,
    /// Its documentation.
    pub doc: String,
    /// The traced kernel.
    pub kernel: Function,
    /// What `step` does around the kernel.
    pub step: plan::StepPlan,
    /// The HOFA split u = u_c + u_f (HOFA only).
    pub split: Option<Function>,
}

/// Everything the controller back ends print for one robot.
#[derive(Clone, Debug)]
pub struct ControlUnit {
    /// Identifier prefix of the robot (the dynamics unit's name).
    pub name: String,
    /// Title line.
    pub title: String,
    /// The `@generated` banner.
    pub banner: String,
    /// Joint names in order.
    pub joints: Vec<String>,
    /// Sample period (s).
    pub dt: f64,
    /// Safe-torque kernel (`None`: zero).
    pub safe: Option<Function>,
    /// The laws.
    pub laws: Vec<Law>,
    /// Design summary lines for the file header.
    pub summary: Vec<String>,
    /// The momentum observer's kernel ([`momentum`]), when the spec asks for it.
    pub momentum: Option<Function>,
    /// The scalar the back ends print (the kernels are the same IR in either precision).
    pub precision: crate::back::Precision,
}

impl ControlUnit {
    /// Traces every designed law of `design` for `model`; printed in f64 unless
    /// [`ControlUnit::precision`] is changed.
    pub fn new(model: &Model, design: &Design, name: &str, banner: String) -> ControlUnit {
        let laws = Kind::ALL
            .iter()
            .filter(|k| k.designed(design))
            .filter_map(|&kind| {
                let l = kind.law();
                let traced = law::trace(l, model, design, &kernel_doc(l, design))?;
                Some(Law {
                    kind,
                    doc: l.doc(design),
                    kernel: traced.kernel,
                    step: traced.plan,
                    split: l.extras(model, design).into_iter().next(),
                })
            })
            .collect();
        let mut summary = vec![format!(
            "sample period dt = {} s; safe torque: {}",
            design.dt,
            match design.safe_torque {
                spec::SafeTorque::Gravity => "gravity compensation at the last finite q",
                spec::SafeTorque::Zero => "zero",
            }
        )];
        summary.extend(design.notes.iter().cloned());
        summary.push("hofa: closed-loop error dynamics ë = Ā [e; ė], Ā = Z F² V⁻¹:".into());
        let n = model.dof();
        for (i, row) in rows(&design.hofa.abar).iter().enumerate() {
            let mut terms = String::new();
            for (j, &v) in row.iter().enumerate().filter(|(_, v)| **v != 0.0) {
                let var = if j < n { format!("e{j}") } else { format!("ė{}", j - n) };
                let sign = if v < 0.0 { "-" } else { "+" };
                if terms.is_empty() {
                    terms = format!("{}{} {var}", if v < 0.0 { "-" } else { "" }, v.abs());
                } else {
                    terms.push_str(&format!(" {sign} {} {var}", v.abs()));
                }
            }
            summary.push(format!("  ë{i} = {}", if terms.is_empty() { "0".into() } else { terms }));
        }
        ControlUnit {
            name: name.to_string(),
            title: crate::back::names::comment_text(&format!(
                "Tracking controllers of \"{}\" ({} DOF).",
                model.name,
                model.dof()
            )),
            banner,
            joints: model.joint_names(),
            dt: design.dt,
            safe: trace::safe_torque(model, design),
            laws,
            summary,
            momentum: design.momentum_gain.as_ref().and_then(|k| momentum::kernel(model, k, design.dt).ok()),
            precision: crate::back::Precision::F64,
        }
    }
}

/// Greedy word wrap of `text` at `width` characters (words longer than `width` stay whole);
/// leading spaces of `text` indent every line.
pub fn wrap(text: &str, width: usize) -> Vec<String> {
    let indent: String = text.chars().take_while(|c| *c == ' ').collect();
    let mut lines = Vec::new();
    let mut line = indent.clone();
    for word in text.split_whitespace() {
        if line.trim().is_empty() {
            line.push_str(word);
        } else if line.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::replace(&mut line, format!("{indent}  {word}")));
        } else {
            line.push(' ');
            line.push_str(word);
        }
    }
    if !line.trim().is_empty() {
        lines.push(line);
    }
    lines
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect()).collect()
}
