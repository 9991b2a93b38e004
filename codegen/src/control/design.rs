//! The generation-time design, in f64 (nalgebra): everything constant about the controller is
//! computed and checked here, once, so the run-time step needs no inverse and no eigenvalue
//! assignment.
//!
//! * HOFA: V = [Z; Z F] (checked nonsingular, condition number bounded), Ā = Z F² V⁻¹, and the
//!   check that the closed-loop error matrix A_c = `[[0, I], [Ā]]` is similar to F (A_c V = V F)
//!   and has F's eigenvalues; then the check that the *sampled* loop (zero-order hold at dt) of
//!   the ideal error dynamics ë = Ā x is stable.
//! * Input matrix B (the paper's constraint 2, |B| ≠ 0): nonsingular and conditioned; B⁻¹.
//! * Observer: c > 0, m_p symmetric positive definite; M(q) positive definite at sampled states
//!   (constraint 3, |M| ≠ 0); eig(L), L = c m_p M⁻¹, real and positive at those states; and the
//!   Lyapunov condition 2 c m_p − Ṁ(q, q̇) ≻ 0 over the velocity box (see [`super`]).
//! * Torque limits, gain ramps (ρ^dt), computed-torque gains.
//!
//! Every failure is an [`Error::Robot`] naming the spec file and key, the offending value and a
//! fix. Nothing is written on failure: the design runs before any output is generated.

use super::law::{backstepping, ct, pd};
use super::spec::{Ctx, Ramp, SafeTorque, Spec, TorqueLimits};

use crate::error::{Error, Result};
use crate::model::{Model, Motion};
use armgen_runtime::reference::Model as Reference;
pub use backstepping::BacksteppingDesign;
pub use ct::CtDesign;
use nalgebra::{Complex, DMatrix, DVector};
pub use pd::PdDesign;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

/// Default HOFA eigenvalues per joint (rad/s): −ω and −2ω (distinct, so V = [Z; Z F] is
/// invertible with the default Z = [2I I]; a repeated pair per joint would make it singular).
pub const DEFAULT_BANDWIDTH: f64 = 10.0;
/// Default observer bandwidth μ (1/s): m_p = μ diag M(0), c = 1, so L ≈ μ I near q = 0.
pub const DEFAULT_OBSERVER_BANDWIDTH: f64 = 100.0;
/// Default bound on V's condition number.
pub const DEFAULT_MAX_CONDITION: f64 = 1e8;
/// Relative tolerance of the eigenvalue check of Ā.
pub const EIGEN_TOL: f64 = 1e-9;
/// Joint speed assumed by the default observer check where the robot file gives none
/// (rad/s for revolute, m/s for prismatic joints).
pub const DEFAULT_SPEED: f64 = std::f64::consts::TAU;
/// Random joint positions sampled by the observer checks.
pub const OBSERVER_STATES: usize = 128;

/// The ramp of a spec with its per-step factor ρ^dt.
pub fn ramp_design(r: &Option<Ramp>, dt: f64) -> Option<RampDesign> {
    r.map(|ramp| RampDesign { ramp, rate: ramp.rho.powf(dt) })
}

/// A gain ramp with its per-step factor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RampDesign {
    /// The ramp.
    pub ramp: Ramp,
    /// ρ^dt: the state's ρ^t is multiplied by it after every step.
    pub rate: f64,
}

/// The HOFA feedback design.
#[derive(Clone, Debug)]
pub struct HofaDesign {
    /// F (2n × 2n).
    pub f: DMatrix<f64>,
    /// Z (n × 2n).
    pub z: DMatrix<f64>,
    /// Eigenvalues of F (sorted by real part, then imaginary part).
    pub eigenvalues: Vec<Complex<f64>>,
    /// 2-norm condition number of V = [Z; Z F].
    pub v_condition: f64,
    /// Ā = Z F² V⁻¹ (n × 2n): the closed-loop error dynamics are ë = Ā [e; ė].
    pub abar: DMatrix<f64>,
    /// Largest relative distance between an eigenvalue of `[[0, I], [Ā]]` and its match in F.
    pub eigen_error: f64,
    /// Spectral radius of the sampled (zero-order hold) ideal error dynamics at dt.
    pub zoh_radius: f64,
    /// Largest relative distance between ln(σ)/dt of the sampled loop's eigenvalues σ and the
    /// eigenvalues of F (the distortion the sample-and-hold adds).
    pub zoh_distortion: f64,
}

/// The observer design.
#[derive(Clone, Debug)]
pub struct ObserverDesign {
    /// c.
    pub c: f64,
    /// m_p.
    pub mp: DMatrix<f64>,
    /// Y = c m_p.
    pub y: DMatrix<f64>,
    /// True when Y only couples joints on a common root path, so M + dt Y keeps the tree
    /// sparsity of M and the sparse LᵀDL applies (always true for a diagonal m_p).
    pub tree_sparse: bool,
    /// Smallest and largest eigenvalue of L = c m_p M⁻¹ over the sampled states (1/s).
    pub l_range: (f64, f64),
    /// Velocity bound per joint used by the Lyapunov check.
    pub max_velocity: Vec<f64>,
    /// min over the samples of λ_min(2 c m_p − Ṁ) / λ_max(2 c m_p).
    pub lyapunov_margin: f64,
}

/// Everything the controller trace needs, computed and checked.
#[derive(Clone, Debug)]
pub struct Design {
    /// The spec file (`None`: the built-in default).
    pub spec: Option<PathBuf>,
    /// DOF.
    pub dof: usize,
    /// Sample period (s).
    pub dt: f64,
    /// B (`None`: identity).
    pub input_matrix: Option<DMatrix<f64>>,
    /// B⁻¹ (`None`: identity).
    pub input_matrix_inv: Option<DMatrix<f64>>,
    /// Command limit per joint (`f64::INFINITY`: none).
    pub limits: Vec<f64>,
    /// Safe torque policy.
    pub safe_torque: SafeTorque,
    /// HOFA feedback.
    pub hofa: HofaDesign,
    /// Observer.
    pub observer: ObserverDesign,
    /// Computed torque.
    pub ct: CtDesign,
    /// PD baseline.
    pub pd: Option<PdDesign>,
    /// Backstepping baseline.
    pub backstepping: Option<BacksteppingDesign>,
    /// What was checked and measured, and which defaults were used (one line each).
    pub notes: Vec<String>,
    /// Robustness margins of every designed controller ([`super::margins`]).
    pub margins: Vec<super::margins::Margins>,
    /// Gains K_o of the momentum observer (`None`: not generated).
    pub momentum_gain: Option<Vec<f64>>,
}

/// Eigenvalues of a real square matrix, sorted by real part, then imaginary part (NaN if the
/// QR iteration fails); see [`super::eig`].
pub fn complex_eigs(m: &DMatrix<f64>) -> Vec<Complex<f64>> {
    super::eig::eigenvalues(m)
}

pub(crate) fn fmt_c(z: Complex<f64>) -> String {
    if z.im == 0.0 {
        format!("{}", z.re)
    } else {
        format!("{}{:+}i", z.re, z.im)
    }
}

/// Greedy matching of `got` to `want`: the largest |got − want| / max(|want|, 1).
fn match_error(want: &[Complex<f64>], got: &[Complex<f64>]) -> (f64, usize) {
    let mut used = vec![false; got.len()];
    let mut worst = (0.0f64, 0usize);
    for (i, w) in want.iter().enumerate() {
        let mut best = (f64::INFINITY, usize::MAX);
        for (j, g) in got.iter().enumerate() {
            if !used[j] {
                let d = (g - w).norm();
                if d < best.0 {
                    best = (d, j);
                }
            }
        }
        if best.1 == usize::MAX {
            return (f64::INFINITY, i);
        }
        used[best.1] = true;
        let rel = best.0 / w.norm().max(1.0);
        if rel > worst.0 {
            worst = (rel, i);
        }
    }
    worst
}

fn condition(m: &DMatrix<f64>) -> f64 {
    let s = m.clone().singular_values();
    let (lo, hi) = (nan_min(s.iter().copied()), nan_max(s.iter().copied()));
    if lo == 0.0 {
        f64::INFINITY
    } else {
        hi / lo
    }
}

/// The zero-order-hold discretisation of ë = Ā x_k held over one sample:
/// Φ = [[I + Ā₀ dt²/2, dt I + Ā₁ dt²/2], [Ā₀ dt, I + Ā₁ dt]].
pub fn zoh_matrix(abar: &DMatrix<f64>, dt: f64) -> DMatrix<f64> {
    let n = abar.nrows();
    let mut phi = DMatrix::identity(2 * n, 2 * n);
    for i in 0..n {
        phi[(i, n + i)] += dt;
        for j in 0..2 * n {
            phi[(i, j)] += abar[(i, j)] * dt * dt / 2.0;
            phi[(n + i, j)] += abar[(i, j)] * dt;
        }
    }
    phi
}

/// The closed-loop error matrix `[[0, I], [Ā]]` (2n × 2n).
pub fn closed_loop(abar: &DMatrix<f64>) -> DMatrix<f64> {
    let n = abar.nrows();
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
        for j in 0..2 * n {
            a[(n + i, j)] = abar[(i, j)];
        }
    }
    a
}

/// Random joint positions within the limits (±π where none), deterministic.
pub fn sample_positions(model: &Model, count: usize, seed: u64) -> Vec<DVector<f64>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            DVector::from_iterator(
                model.dof(),
                model.bodies.iter().map(|b| match (b.limits.lower, b.limits.upper) {
                    (Some(lo), Some(hi)) if lo < hi => rng.random_range(lo..hi),
                    _ => match b.motion {
                        Motion::Revolute => rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
                        Motion::Prismatic => rng.random_range(-0.5..0.5),
                    },
                }),
            )
        })
        .collect()
}

/// True when every nonzero Y_ij couples joints on a common root path.
fn tree_sparse(model: &Model, y: &DMatrix<f64>) -> bool {
    let ancestor = |a: usize, mut b: usize| loop {
        if a == b {
            return true;
        }
        match model.parent(b) {
            Some(p) => b = p,
            None => return false,
        }
    };
    let n = model.dof();
    (0..n).all(|i| (0..n).all(|j| y[(i, j)] == 0.0 || ancestor(i, j) || ancestor(j, i)))
}

/// B and B⁻¹ (`None`: identity).
type InputMatrix = (Option<DMatrix<f64>>, Option<DMatrix<f64>>);

/// `a < b`, false when either is NaN (the checks below refuse NaN by asking for the good case).
pub(crate) fn lt(a: f64, b: f64) -> bool {
    a < b
}

/// The smallest value (+∞ for none), NaN if any is NaN (`f64::min` would drop it).
fn nan_min(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(f64::INFINITY, |m, x| if m.is_nan() || x.is_nan() { f64::NAN } else { m.min(x) })
}

/// The largest value (0 for none), NaN if any is NaN.
fn nan_max(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0, |m, x| if m.is_nan() || x.is_nan() { f64::NAN } else { m.max(x) })
}

/// `a <= b`, false when either is NaN.
pub(crate) fn le(a: f64, b: f64) -> bool {
    a <= b
}

struct Checker<'a> {
    cx: Ctx<'a>,
    model: &'a Model,
    reference: &'a Reference,
    robot: &'a Path,
    notes: Vec<String>,
}

/// Runs the design for `spec` on `model` (`reference`: the numeric reference of the same robot;
/// `robot`: its file, for messages about the robot itself).
pub fn design(spec: &Spec, model: &Model, reference: &Reference, robot: &Path) -> Result<Design> {
    let default_path = PathBuf::from("(default controller)");
    let path = spec.path.clone().unwrap_or(default_path);
    let mut ck = Checker { cx: Ctx { path: &path }, model, reference, robot, notes: Vec::new() };
    if spec.path.is_none() {
        ck.notes.push(format!(
            "no controller spec: using the default (dt = {} s; see docs/controllers.md, \"Controller spec\")",
            spec.dt
        ));
    }
    let n = model.dof();
    let dt = spec.dt;
    let (input_matrix, input_matrix_inv) = ck.input_matrix(spec)?;
    let limits = ck.limits(spec, input_matrix.is_some())?;
    let hofa = ck.hofa(spec)?;
    let observer = ck.observer(spec)?;
    let ct = ct::design(spec.computed_torque.as_ref(), &hofa.abar, dt, &ck.cx)?;
    let pd = spec.pd.as_ref().map(|p| pd::design(p, dt));
    let backstepping = spec.backstepping.as_ref().map(|b| backstepping::design(b, dt));
    let design = Design {
        spec: spec.path.clone(),
        dof: n,
        dt,
        input_matrix,
        input_matrix_inv,
        limits,
        safe_torque: spec.safe_torque,
        hofa,
        observer,
        ct,
        pd,
        backstepping,
        notes: ck.notes,
        margins: Vec::new(),
        momentum_gain: spec.momentum_observer.clone(),
    };
    check_finite(&design, model, &ck.cx)?;
    let mut design = design;
    design.margins = super::margins::all(&design, model, reference);
    for m in &design.margins {
        design.notes.push(m.note());
    }
    super::margins::require(&design, &spec.margins, &ck.cx)?;
    if let Some(k) = &design.momentum_gain {
        design.notes.push(format!(
            "momentum observer: K_o = {k:?} 1/s: r follows an external torque with the lag 1/K_o (K_o dt <= {:.3})",
            k.iter().copied().fold(0.0, f64::max) * dt
        ));
    }
    Ok(design)
}

/// Every number derived from the spec is finite: Ā, Y, dt Y, B⁻¹, the ramp rates, and every
/// constant of the traced kernels (products of gains, ramp factors and dt are folded there, and
/// an overflow would print `inf`, which is not a C or Rust literal). Fails closed on NaN.
fn check_finite(design: &Design, model: &Model, cx: &Ctx<'_>) -> Result<()> {
    let bad = |m: &DMatrix<f64>| m.iter().copied().find(|x| !x.is_finite());
    let fix_gains = "give gains, ramps and dt of moderate size (every product of them must stay finite in f64)";
    let matrices: [(&str, &str, Option<&DMatrix<f64>>); 4] = [
        ("hofa.eigenvalues", "Ā = Z F² V⁻¹", Some(&design.hofa.abar)),
        ("observer.mp", "the observer gain c m_p", Some(&design.observer.y)),
        ("computed_torque.kp", "the computed-torque gains", Some(&design.ct.abar)),
        ("input_matrix", "B⁻¹", design.input_matrix_inv.as_ref()),
    ];
    for (key, what, m) in matrices {
        if let Some(x) = m.and_then(bad) {
            return Err(cx.err(key, format!("{what} has the entry {x}"), fix_gains));
        }
    }
    if let Some(x) = bad(&(&design.observer.y * design.dt)) {
        return Err(cx.err("dt", format!("dt c m_p has the entry {x}"), "give dt in s, e.g. 0.001"));
    }
    for kind in super::Kind::ALL.iter().filter(|k| k.designed(design)) {
        let law = kind.law();
        if let Some((name, r)) = super::law::ramps(law, design).into_iter().find(|(_, r)| !r.rate.is_finite()) {
            return Err(cx.err(
                &format!("{}.{name}_ramp", law.spec_key()),
                format!("the per-step ramp factor ρ^dt is {}", r.rate),
                fix_gains,
            ));
        }
        if let Some((key, what, x)) = law.derived_numbers(design).into_iter().find(|(_, _, x)| !x.is_finite()) {
            return Err(cx.err(&key, format!("{what} is {x}"), fix_gains));
        }
        let mut kernels: Vec<_> = super::law::trace(law, model, design, "").into_iter().map(|t| t.kernel).collect();
        kernels.extend(law.extras(model, design));
        for f in &kernels {
            if let Some(x) = non_finite_constant(f) {
                return Err(cx.err(
                    law.spec_key(),
                    format!(
                        "the traced {} law contains the constant {x}: a product of its gains, ramp factors, \
                         limits or dt overflows f64",
                        law.id()
                    ),
                    fix_gains,
                ));
            }
        }
    }
    if let Some(x) = super::trace::safe_torque(model, design).as_ref().and_then(non_finite_constant) {
        return Err(cx.err("input_matrix", format!("the safe-torque kernel contains the constant {x}"), fix_gains));
    }
    Ok(())
}

/// The first non-finite literal of `f`.
fn non_finite_constant(f: &crate::ir::schedule::Function) -> Option<f64> {
    use crate::ir::schedule::Operand;
    let ops = f.body.iter().flat_map(|s| s.op.operands().into_iter().flatten()).chain(f.stores.iter().map(|s| s.value));
    ops.filter_map(|o| match o {
        Operand::Const(v) => Some(v),
        _ => None,
    })
    .find(|v| !v.is_finite())
}

/// Largest |λ|; NaN when any eigenvalue is NaN (`f64::max` would drop it), so that a check
/// written `!(radius < 1.0)` fails closed.
pub(crate) fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    radius(&complex_eigs(m))
}

fn radius(eig: &[Complex<f64>]) -> f64 {
    eig.iter().fold(0.0f64, |r, z| if r.is_nan() || z.norm().is_nan() { f64::NAN } else { r.max(z.norm()) })
}

impl Checker<'_> {
    fn input_matrix(&mut self, spec: &Spec) -> Result<InputMatrix> {
        let Some(b) = &spec.input_matrix else { return Ok((None, None)) };
        let n = self.model.dof();
        if *b == DMatrix::identity(n, n) {
            return Ok((None, None));
        }
        let cond = condition(b);
        if !lt(cond, 1e12) {
            return Err(self.cx.err(
                "input_matrix",
                format!(
                    "B is singular or nearly so (condition number {cond:.3e}): the fully-actuated design needs \
                     |B| ≠ 0 (the paper's constraint 2)"
                ),
                "give an invertible input matrix (every joint driven by its own independent actuator input)",
            ));
        }
        let inv = b
            .clone()
            .try_inverse()
            .ok_or_else(|| self.cx.err("input_matrix", "B could not be inverted", "give an invertible input matrix"))?;
        self.notes.push(format!("input matrix B: condition number {cond:.3e}; B⁻¹ embedded as constants"));
        Ok((Some(b.clone()), Some(inv)))
    }

    fn limits(&mut self, spec: &Spec, has_b: bool) -> Result<Vec<f64>> {
        let n = self.model.dof();
        match &spec.torque_limits {
            TorqueLimits::Off => {
                self.notes.push("torque limits: off (torque_limits = false), no saturation".into());
                Ok(vec![f64::INFINITY; n])
            }
            TorqueLimits::Given(l) => {
                self.notes.push(format!("torque limits (spec): {l:?}"));
                Ok(l.clone())
            }
            TorqueLimits::Robot => {
                if has_b {
                    return Err(self.cx.err(
                        "torque_limits",
                        "with an input_matrix the limits apply to the actuator command u, not to the joint \
                         torques the robot file's <limit effort> gives",
                        "give torque_limits = [...] in actuator units, or torque_limits = false",
                    ));
                }
                let mut out = Vec::with_capacity(n);
                for b in &self.model.bodies {
                    match b.limits.effort {
                        Some(e) if e > 0.0 && e.is_finite() => out.push(e),
                        other => {
                            if spec.path.is_none() {
                                self.notes.push(format!(
                                    "torque limits: joint \"{}\" has no positive <limit effort>, so the default \
                                     controller does not saturate",
                                    b.joint
                                ));
                                return Ok(vec![f64::INFINITY; n]);
                            }
                            return Err(self.cx.err(
                                "torque_limits",
                                format!(
                                    "torque_limits defaults to the robot file's efforts, but joint \"{}\" has {}",
                                    b.joint,
                                    match other {
                                        Some(e) => format!("effort {e}"),
                                        None => "no <limit effort>".into(),
                                    }
                                ),
                                "give torque_limits = [...] (inf for none), or torque_limits = false",
                            ));
                        }
                    }
                }
                self.notes.push(format!("torque limits (robot file <limit effort>): {out:?}"));
                Ok(out)
            }
        }
    }

    fn hofa(&mut self, spec: &Spec) -> Result<HofaDesign> {
        let n = self.model.dof();
        let dt = spec.dt;
        let h = &spec.hofa;
        let f_key = if h.f.is_some() && !h.from_eigenvalues { "hofa.F" } else { "hofa.eigenvalues" };
        if let Some(chosen) = &h.chosen {
            self.notes.push(chosen.clone());
        }
        let f = match &h.f {
            Some(f) => f.clone(),
            None => {
                self.notes.push(format!(
                    "hofa: default eigenvalues −{w} and −{} rad/s for every joint",
                    2.0 * DEFAULT_BANDWIDTH,
                    w = DEFAULT_BANDWIDTH
                ));
                let d: Vec<f64> =
                    (0..2 * n).map(|i| if i < n { -DEFAULT_BANDWIDTH } else { -2.0 * DEFAULT_BANDWIDTH }).collect();
                DMatrix::from_diagonal(&DVector::from_vec(d))
            }
        };
        let z = match &h.z {
            Some(z) => z.clone(),
            None => {
                let mut z = DMatrix::zeros(n, 2 * n);
                for i in 0..n {
                    z[(i, i)] = 2.0;
                    z[(i, n + i)] = 1.0;
                }
                z
            }
        };
        let diagonal = (0..2 * n).all(|i| (0..2 * n).all(|j| i == j || f[(i, j)] == 0.0));
        let eigenvalues = if diagonal {
            let mut v: Vec<Complex<f64>> = (0..2 * n).map(|i| Complex::new(f[(i, i)], 0.0)).collect();
            v.sort_by(|a, b| a.re.total_cmp(&b.re));
            v
        } else {
            complex_eigs(&f)
        };
        // 1. Every eigenvalue in the open left half plane.
        if let Some((i, l)) = eigenvalues.iter().enumerate().find(|(_, l)| !lt(l.re, 0.0)) {
            let which =
                if diagonal { format!("eigenvalue {}", fmt_c(*l)) } else { format!("eigenvalue #{i} {}", fmt_c(*l)) };
            return Err(self.cx.err(
                f_key,
                format!("{which} of F is not in the open left half plane: the error e would not converge"),
                "give eigenvalues with negative real part, e.g. -5.0",
            ));
        }
        // 2. V = [Z; Z F] nonsingular and conditioned.
        let zf = &z * &f;
        let mut v = DMatrix::zeros(2 * n, 2 * n);
        v.view_mut((0, 0), (n, 2 * n)).copy_from(&z);
        v.view_mut((n, 0), (n, 2 * n)).copy_from(&zf);
        let cond = condition(&v);
        let max_cond = h.max_condition.unwrap_or(DEFAULT_MAX_CONDITION);
        if !lt(cond, max_cond * (1.0 + f64::EPSILON)) {
            let hint = if diagonal {
                let pairs: Vec<String> = (0..n)
                    .filter(|&i| f[(i, i)] == f[(n + i, n + i)])
                    .map(|i| format!("joint {i}: F[{i}] = F[{}] = {}", n + i, f[(i, i)]))
                    .collect();
                if pairs.is_empty() {
                    String::new()
                } else {
                    format!(
                        " ({}: with a block-diagonal Z the two eigenvalues of a joint must differ)",
                        pairs.join(", ")
                    )
                }
            } else {
                String::new()
            };
            return Err(self.cx.err(
                "hofa.Z",
                format!(
                    "V = [Z; Z F] is {} (2-norm condition number {cond:.3e}, limit {max_cond:.1e}){hint}",
                    if cond.is_finite() { "ill-conditioned" } else { "singular" }
                ),
                "choose Z and F so that [Z; Z F] is well conditioned, e.g. distinct eigenvalues per joint with \
                 Z = [2I I], or raise hofa.max_condition",
            ));
        }
        // 3. Ā = Z F² V⁻¹, i.e. Vᵀ Āᵀ = (Z F²)ᵀ.
        let zf2 = &zf * &f;
        let abar_t = v.transpose().lu().solve(&zf2.transpose()).ok_or_else(|| {
            self.cx.err("hofa.Z", "V = [Z; Z F] is singular", "choose Z so that [Z; Z F] is invertible")
        })?;
        // `+ 0.0` turns the −0.0 entries of structural zeros into +0.0 (they are printed).
        let abar = abar_t.transpose().map(|x| x + 0.0);
        // 4. A_c = `[[0, I], [Ā]]` is similar to F (A_c V = V F) and has F's eigenvalues.
        let ac = closed_loop(&abar);
        let residual = (&ac * &v - &v * &f).norm() / (ac.norm() * v.norm()).max(f64::MIN_POSITIVE);
        let got = complex_eigs(&ac);
        let (eigen_error, worst) = match_error(&eigenvalues, &got);
        // Eigenvalues of a defective (non-diagonalisable) F move by ε^(1/m) under rounding; only a
        // full F can be defective, and its similarity residual is then the meaningful test.
        let tol = if diagonal { EIGEN_TOL } else { EIGEN_TOL.max(1e-6) };
        if !(residual <= EIGEN_TOL && eigen_error <= tol) {
            return Err(self.cx.err(
                f_key,
                format!(
                    "Ā = Z F² V⁻¹ does not reproduce the eigenvalues of F: eigenvalue {} came out {:.3e} away \
                     (relative; tolerance {tol:.0e}), similarity residual |A_c V − V F| = {residual:.3e}",
                    fmt_c(eigenvalues[worst]),
                    eigen_error
                ),
                "the design is numerically unreliable: choose a better-conditioned Z and F",
            ));
        }
        // 5. The sampled loop: ë = Ā x_k held over each sample.
        let phi = zoh_matrix(&abar, dt);
        let sig = complex_eigs(&phi);
        let zoh_radius = radius(&sig);
        if !lt(zoh_radius, 1.0) {
            let fastest = eigenvalues.iter().fold(0.0f64, |m, l| m.max(l.norm()));
            return Err(self.cx.err(
                "dt",
                format!(
                    "sampled at dt = {dt} s with a zero-order hold, the HOFA error dynamics are unstable \
                     (spectral radius {zoh_radius:.6}); the fastest eigenvalue has |λ| dt = {:.3}",
                    fastest * dt
                ),
                "lower dt or choose slower eigenvalues (|λ| dt well below 1)",
            ));
        }
        let cont: Vec<Complex<f64>> = sig.iter().map(|s| s.ln() / dt).collect();
        let (zoh_distortion, _) = match_error(&eigenvalues, &cont);
        self.notes.push(format!(
            "hofa: eigenvalues of F {}; V = [Z; Z F] condition number {cond:.3e} (limit {max_cond:.1e}); \
             eig([[0, I], [Ā]]) match to {eigen_error:.1e} (relative), |A_c V − V F| = {residual:.1e}",
            summary(&eigenvalues),
        ));
        self.notes.push(format!(
            "hofa: sampled at dt = {dt} s: spectral radius {zoh_radius:.6}, ln(σ)/dt within {:.2}% of F's eigenvalues",
            100.0 * zoh_distortion
        ));
        Ok(HofaDesign { f, z, eigenvalues, v_condition: cond, abar, eigen_error, zoh_radius, zoh_distortion })
    }

    fn observer(&mut self, spec: &Spec) -> Result<ObserverDesign> {
        let n = self.model.dof();
        let o = &spec.observer;
        let states = sample_positions(self.model, OBSERVER_STATES, 0x0b5e);
        let masses: Vec<DMatrix<f64>> = states.iter().map(|q| self.reference.mass_matrix(q)).collect();
        // Constraint 3: M(q) nonsingular (positive definite) at every sampled state.
        for (q, m) in states.iter().zip(&masses) {
            let eig = m.clone().symmetric_eigenvalues();
            let (lo, hi) = (nan_min(eig.iter().copied()), nan_max(eig.iter().map(|x| x.abs())));
            if !lt(1e-12 * hi, lo) {
                let k = (0..n).min_by(|&a, &b| m[(a, a)].total_cmp(&m[(b, b)])).unwrap_or(0);
                return Err(Error::robot(
                    self.robot,
                    "mass matrix",
                    format!(
                        "M(q) is singular at q = {} (smallest eigenvalue {lo:.3e}, largest {hi:.3e}): the \
                         fully-actuated design needs |M| ≠ 0 (constraint 3); joint \"{}\" seems to move no mass",
                        short(q.as_slice()),
                        self.model.bodies[k].joint
                    ),
                    "give every link moved by a joint a mass and an inertia",
                ));
            }
        }
        let mut c = o.c.unwrap_or(1.0);
        let mut mp = match &o.mp {
            Some(m) => m.clone(),
            None => {
                let m0 = self.reference.mass_matrix(&DVector::zeros(n));
                DMatrix::from_diagonal(&(m0.diagonal() * DEFAULT_OBSERVER_BANDWIDTH))
            }
        };
        if let Some(b) = o.bandwidth {
            // The slowest mode of L = c m_p M⁻¹ over the sampled states is c × min eig(m_p M⁻¹).
            let slowest = masses
                .iter()
                .filter_map(|m| m.clone().try_inverse())
                .flat_map(|minv| super::eig::eigenvalues(&(&mp * minv)).into_iter().map(|z| z.re))
                .fold(f64::INFINITY, f64::min);
            if !(slowest.is_finite() && slowest > 0.0) {
                return Err(self.cx.err(
                    "observer.bandwidth",
                    format!("the slowest mode of m_p M⁻¹ is {slowest}: no c reaches the bandwidth"),
                    "give observer.c instead",
                ));
            }
            c = b / slowest;
            self.notes.push(format!(
                "observer: c = {c:.6} chosen for bandwidth {b} 1/s (slowest mode of m_p M⁻¹ over {} states: {slowest:.6} 1/s)",
                states.len()
            ));
        }
        // m_p symmetric positive definite.
        let asym = (&mp - mp.transpose()).abs().max();
        if !le(asym, 1e-12 * mp.abs().max()) {
            return Err(self.cx.err(
                "observer.mp",
                format!("m_p is not symmetric (largest |m_p − m_pᵀ| entry {asym:.3e})"),
                "give a symmetric m_p (or a diagonal list)",
            ));
        }
        let eig = mp.clone().symmetric_eigenvalues();
        let lo = nan_min(eig.iter().copied());
        if !lt(0.0, lo) {
            return Err(self.cx.err(
                "observer.mp",
                format!(
                    "m_p is not positive definite (smallest eigenvalue {lo:.6e}): L = c m_p M⁻¹ would have an \
                     eigenvalue with nonpositive real part and the estimate would not converge"
                ),
                "give positive diagonal entries (or a symmetric positive definite matrix)",
            ));
        }
        // The velocity box of the Lyapunov check.
        let max_velocity = match &o.max_velocity {
            Some(v) => v.clone(),
            None => {
                let mut v = Vec::with_capacity(n);
                for b in &self.model.bodies {
                    match b.limits.velocity {
                        Some(s) if s.is_finite() && s >= 0.0 => v.push(s),
                        _ if spec.path.is_none() => {
                            self.notes.push(format!(
                                "observer: joint \"{}\" has no <limit velocity>; the check assumes {DEFAULT_SPEED:.3}",
                                b.joint
                            ));
                            v.push(DEFAULT_SPEED)
                        }
                        _ => {
                            return Err(self.cx.err(
                                "observer.max_velocity",
                                format!(
                                    "the observer's stability check needs a speed bound, and joint \"{}\" has no \
                                     <limit velocity>",
                                    b.joint
                                ),
                                "give observer.max_velocity (a number or one per joint, rad/s or m/s)",
                            ))
                        }
                    }
                }
                v
            }
        };
        let mut scale = 1.0;
        let default_mp = o.mp.is_none() && o.c.is_none();
        let (margin, worst) = loop {
            let y = &mp * c;
            let (margin, worst) = self.lyapunov(&y, &states, &max_velocity);
            if margin > 0.0 || !default_mp || scale >= 1024.0 {
                break (margin, worst);
            }
            // The default gains are ours to choose: raise the bandwidth until the check passes.
            mp *= 2.0;
            scale *= 2.0;
        };
        if default_mp {
            self.notes.push(format!(
                "observer: default c = 1, m_p = {:.0} s⁻¹ · diag M(0) = {:?}",
                DEFAULT_OBSERVER_BANDWIDTH * scale,
                mp.diagonal().as_slice().iter().map(|x| format!("{x:.4e}")).collect::<Vec<_>>()
            ));
        }
        let y = &mp * c;
        if !lt(0.0, margin) {
            let (q, qd, lmin) = worst;
            return Err(self.cx.err(
                "observer.mp",
                format!(
                    "the observer's stability condition 2 c m_p − Ṁ(q, q̇) ≻ 0 fails at q = {}, q̇ = {} \
                     (smallest eigenvalue {lmin:.4e}); with V = e_dᵀ (c m_p)⁻¹ M (c m_p)⁻¹ e_d, V̇ = −ξᵀ (2 c m_p − Ṁ) ξ \
                     must be negative for every |q̇_i| <= max_velocity_i",
                    short(q.as_slice()),
                    short(qd.as_slice())
                ),
                "raise c or m_p, or lower observer.max_velocity to the speeds the robot really reaches",
            ));
        }
        // eig(L) real and positive at the sampled states (implied by m_p, M SPD; checked anyway).
        let mut l_range = (f64::INFINITY, 0.0f64);
        for (q, m) in states.iter().zip(&masses) {
            let minv = m.clone().try_inverse().unwrap_or_else(|| DMatrix::from_element(n, n, f64::NAN));
            let l = &y * minv;
            for z in complex_eigs(&l) {
                if !lt(0.0, z.re) || !le(z.im.abs(), 1e-6 * z.norm()) {
                    return Err(self.cx.err(
                        "observer.mp",
                        format!(
                            "L = c m_p M⁻¹ has the eigenvalue {} at q = {}: the estimate error ė_d = −L e_d − ḋ \
                             would not decay",
                            fmt_c(z),
                            short(q.as_slice())
                        ),
                        "give a symmetric positive definite m_p and c > 0",
                    ));
                }
                l_range = (l_range.0.min(z.re), l_range.1.max(z.re));
            }
        }
        let tree = tree_sparse(self.model, &y);
        self.notes.push(format!(
            "observer: eig(L), L = c m_p M⁻¹, in [{:.4}, {:.4}] 1/s over {} states (dt · max = {:.3}; explicit Euler \
             needs < 2, the generated backward-Euler step is stable for any dt)",
            l_range.0,
            l_range.1,
            states.len(),
            l_range.1 * spec.dt
        ));
        self.notes.push(format!(
            "observer: 2 c m_p − Ṁ(q, q̇) ≻ 0 for |q̇| <= {max_velocity:?}: min λ_min / λ_max(2 c m_p) = {margin:.3e}; \
             (M + dt c m_p) w = r solved by {}",
            if tree { "the sparse LᵀDL of the tree" } else { "a dense LDLᵀ" }
        ));
        Ok(ObserverDesign { c, mp, y, tree_sparse: tree, l_range, max_velocity, lyapunov_margin: margin })
    }

    /// min over states and velocity-box vertices of λ_min(2Y − Ṁ) / λ_max(2Y), and the worst point.
    /// λ_min of a matrix affine in q̇ is concave in q̇, so over the box its minimum is at a vertex;
    /// Ṁ(−q̇) = −Ṁ(q̇) halves the vertices. Up to 8 joints every vertex is checked, beyond that 256
    /// random vertices per state.
    fn lyapunov(
        &self,
        y: &DMatrix<f64>,
        states: &[DVector<f64>],
        vmax: &[f64],
    ) -> (f64, (DVector<f64>, DVector<f64>, f64)) {
        let n = self.model.dof();
        let two_y = y * 2.0;
        let two_y = (&two_y + two_y.transpose()) * 0.5;
        let top = nan_max(two_y.clone().symmetric_eigenvalues().iter().copied());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x1a9u64);
        let mut worst = (f64::INFINITY, (DVector::zeros(n), DVector::zeros(n), 0.0));
        for q in states {
            let dm = self.reference.mass_matrix_derivatives(q);
            let vertices: Vec<u64> =
                if n <= 8 { (0..1u64 << (n - 1)).collect() } else { (0..256).map(|_| rng.random::<u64>()).collect() };
            for bits in vertices {
                let qd = DVector::from_fn(n, |k, _| if (bits >> k) & 1 == 1 { vmax[k] } else { -vmax[k] });
                let mut mdot = DMatrix::zeros(n, n);
                for k in 0..n {
                    mdot += &dm[k] * qd[k];
                }
                let s = &two_y - (&mdot + mdot.transpose()) * 0.5;
                let lmin = nan_min(s.symmetric_eigenvalues().iter().copied());
                let rel = lmin / top;
                // A NaN margin is kept (and fails the check): `rel < worst` alone would skip it.
                if !worst.0.is_nan() && !le(worst.0, rel) {
                    worst = (rel, (q.clone(), qd, lmin));
                }
            }
        }
        worst
    }
}

/// A vector with 4 decimals, for messages.
fn short(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(", "))
}

fn summary(ev: &[Complex<f64>]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < ev.len() {
        let mut k = i + 1;
        while k < ev.len() && ev[k] == ev[i] {
            k += 1;
        }
        out.push(if k - i > 1 { format!("{} (×{})", fmt_c(ev[i]), k - i) } else { fmt_c(ev[i]) });
        i = k;
    }
    out.join(", ")
}

impl Design {
    /// The reference implementation's settings of this design.
    pub fn reference_common(&self) -> armgen_runtime::reference::control::Common {
        use armgen_runtime::reference::control as rc;
        rc::Common {
            dt: self.dt,
            input_matrix: self.input_matrix.clone().unwrap_or_else(|| DMatrix::identity(self.dof, self.dof)),
            limits: self.limits.clone(),
            safe: match self.safe_torque {
                SafeTorque::Zero => rc::SafeTorque::Zero,
                SafeTorque::Gravity => rc::SafeTorque::Gravity,
            },
        }
    }

    /// The reference implementation's law of controller `kind` (`None` if not designed); see
    /// [`super::law::ControlLaw::reference`].
    pub fn reference_law(&self, kind: super::Kind) -> Option<armgen_runtime::reference::control::Law> {
        kind.reference(self)
    }
}
