//! Robustness margins of every designed controller, computed at generation time: the range of
//! plant/model inertia scale s (plant masses and inertias = s × the model's, i.e. M, C, G all
//! × s) for which the linearised sampled closed loop is stable, and the delay margin in samples.
//!
//! # The linearised sampled loop
//! At each of a few operating points (q*, q̇*) — configurations within the joint limits, at
//! rest and moving at half the observer's velocity bound — with the reference frozen there
//! (q_ref = q*, q̇_ref = q̇*, q̈_ref = 0):
//!
//! * the controller is the **reference implementation** of the law
//!   (`armgen_runtime::reference::control`, checked against the generated kernels by
//!   `armgen check --controller`), differentiated by central differences in q, q̇ and its state
//!   (the observer's z and the applied torque u_prev), gain ramps at their final value, without
//!   saturation; at the operating point the observer is at its fixed point (d̂ = 0, u_prev = u*);
//! * the plant q̈ = M⁻¹ (B u / s − C q̇ − G) of the reference dynamics, differentiated the same
//!   way at the torque that makes the frozen reference a trajectory (τ* = C q̇ + G), is discretised exactly for the zero-order hold (Φ, Γ from the matrix exponential of
//!   `[[A, B], [0, 0]] dt`);
//! * a delay of K samples is a chain of K torque buffers between controller and plant.
//!
//! The loop is stable at s when the spectral radius of its transition matrix is below 1 at every
//! operating point. From s = 1 the scale is stepped down and up by factors of 2 to the first
//! unstable value (or to [`SCALE_RANGE`]), then bisected in log s. The delay margin is the
//! largest K ≤ [`MAX_DELAY`] with every K' ≤ K stable at s = 1. This is a frozen-time
//! linearisation: it does not prove stability along a fast trajectory or under saturation, and
//! `armgen simulate --mass-scale S --delay K` checks the nonlinear loop.

pub use crate::control::common::MAX_DELAY;
use crate::control::common::{sample_positions, Base, Ctx};
use crate::control::law::LawDesign;
use crate::control::registry::Kind;
use crate::control::spec::MarginSpec;
use crate::model::Model;
use armgen_runtime::reference::control::Controller;
use armgen_runtime::reference::Model as Reference;
use nalgebra::{DMatrix, DVector};

/// Inertia scales are searched within [1 / SCALE_RANGE, SCALE_RANGE].
pub const SCALE_RANGE: f64 = 1000.0;
/// Operating points per controller.
pub const POINTS: usize = 6;

/// The margins of one controller.
#[derive(Clone, Debug, PartialEq)]
pub struct Margins {
    /// The law.
    pub kind: Kind,
    /// Spectral radius of the nominal loop (s = 1, no delay), worst operating point.
    pub nominal_radius: f64,
    /// Stable inertia-scale range (lo, hi); `None` when the nominal loop is not stable. A bound
    /// equal to [`SCALE_RANGE`] (or its inverse) means "at least".
    pub inertia_scale: Option<(f64, f64)>,
    /// Delay margin in samples (`None`: unstable without delay).
    pub delay_samples: Option<usize>,
    /// The number of operating points the loop was linearised at.
    pub points: usize,
}

impl Margins {
    /// One line for the design notes.
    pub fn note(&self) -> String {
        let id = self.kind.id();
        match (self.inertia_scale, self.delay_samples) {
            (Some((lo, hi)), Some(k)) => format!(
                "{id} margins (linearised sampled loop at {} operating points): stable for plant/model inertia \
                 scale {} to {}, delay margin {} samples; nominal spectral radius {:.6}",
                self.points,
                fmt_bound(lo, false),
                fmt_bound(hi, true),
                if k >= MAX_DELAY { format!(">= {MAX_DELAY}") } else { k.to_string() },
                self.nominal_radius
            ),
            _ => format!(
                "{id} margins: the linearised sampled loop is NOT stable at the nominal model (spectral radius {:.6})",
                self.nominal_radius
            ),
        }
    }
}

fn fmt_bound(x: f64, upper: bool) -> String {
    if upper && x >= SCALE_RANGE {
        format!(">= {SCALE_RANGE}")
    } else if !upper && x <= 1.0 / SCALE_RANGE {
        format!("<= {}", 1.0 / SCALE_RANGE)
    } else {
        format!("{x:.4}")
    }
}

/// The linear pieces at one operating point.
struct Point {
    /// Controller: u = Kp [δq; δq̇] + Kc δc, c' = Cp [δq; δq̇] + Cc δc.
    kp: DMatrix<f64>,
    kc: DMatrix<f64>,
    cp: DMatrix<f64>,
    cc: DMatrix<f64>,
    /// Plant: ∂q̈/∂[q; q̇] of the bias part −M⁻¹(C q̇ + G) and of the torque part M⁻¹ τ*.
    a_bias: DMatrix<f64>,
    a_tau: DMatrix<f64>,
    /// M⁻¹ B.
    minv_b: DMatrix<f64>,
}

fn jacobian(f: &dyn Fn(&DVector<f64>) -> DVector<f64>, x: &DVector<f64>) -> DMatrix<f64> {
    let y0 = f(x);
    let mut j = DMatrix::zeros(y0.len(), x.len());
    for k in 0..x.len() {
        let h = 1e-6 * x[k].abs().max(1.0);
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[k] += h;
        xm[k] -= h;
        let d = (f(&xp) - f(&xm)) / (2.0 * h);
        j.set_column(k, &d);
    }
    j
}

/// The operating points: positions within the limits; even ones at rest, odd ones moving at
/// half the velocity bound with alternating signs.
fn operating_points(model: &Model, vmax: &[f64]) -> Vec<(DVector<f64>, DVector<f64>)> {
    let n = model.dof();
    sample_positions(model, POINTS, 0x6d61_7267)
        .into_iter()
        .enumerate()
        .map(|(j, q)| {
            let qd = DVector::from_fn(n, |i, _| {
                if j % 2 == 0 {
                    0.0
                } else {
                    0.5 * vmax[i] * if (i + j) % 4 < 2 { 1.0 } else { -1.0 }
                }
            });
            (q, qd)
        })
        .collect()
}

fn linearise(
    ctl: &Controller<'_>,
    reference: &Reference,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    qdd: &DVector<f64>,
) -> Point {
    let n = q.len();
    let observer = ctl.law.observer_gain().cloned();
    let hofa = observer.is_some();
    let nc = if hofa { 2 * n } else { 0 };
    let b = ctl.common.input_matrix.clone();
    let nle = reference.coriolis_matrix(q, qd) * qd + reference.gravity_torque(q);
    // The torque that makes the frozen reference a trajectory of the plant: τ* = M q̈* + C q̇* + G.
    let tau0 = reference.mass_matrix(q) * qdd + &nle;
    let y = observer.unwrap_or_else(|| DMatrix::zeros(n, n));
    // The observer's fixed point: u_prev = the law's torque, z = −Y q̇ (d̂ = 0).
    let c0: DVector<f64> = if hofa {
        DVector::from_iterator(nc, (-(&y * qd)).iter().copied().chain(tau0.iter().copied()))
    } else {
        DVector::zeros(0)
    };
    let mut base = ctl.init();
    base.primed = true;
    base.ramp = vec![0.0; base.ramp.len()];
    let eval = |w: &DVector<f64>| -> DVector<f64> {
        let (qq, qqd) = (w.rows(0, n).into_owned(), w.rows(n, n).into_owned());
        let mut st = base.clone();
        if hofa {
            st.z = w.rows(2 * n, n).into_owned();
            st.u_prev = w.rows(3 * n, n).into_owned();
        }
        let (tau, obs) = ctl.law_torque(&st, &qq, &qqd, q, qd, qdd);
        let u = ctl.command(&tau);
        let mut out: Vec<f64> = u.iter().copied().collect();
        if let Some((z, _)) = obs {
            out.extend(z.iter());
            out.extend((&b * &u).iter());
        }
        DVector::from_vec(out)
    };
    let w0 = DVector::from_iterator(2 * n + nc, q.iter().chain(qd.iter()).chain(c0.iter()).copied());
    let j = jacobian(&eval, &w0);
    // The plant is linearised where the frozen reference is a trajectory of it: τ* = M q̈_ref +
    // C q̇ + G (q̈ = q̈_ref). That is the law's own torque for the model-based laws; a law without
    // the model (PD) reaches it through a small steady error, which the controller's Jacobian
    // does not depend on.
    let x0 = DVector::from_iterator(2 * n, q.iter().chain(qd.iter()).copied());
    let fd = |x: &DVector<f64>, tau: &DVector<f64>| {
        reference.forward_dynamics(&x.rows(0, n).into_owned(), &x.rows(n, n).into_owned(), tau)
    };
    let zero = DVector::zeros(n);
    let a_bias = jacobian(&|x| fd(x, &zero), &x0);
    let a_full = jacobian(&|x| fd(x, &tau0), &x0);
    let minv_b = reference.mass_matrix(q).lu().solve(&b).unwrap_or_else(|| DMatrix::from_element(n, n, f64::NAN));
    Point {
        kp: j.view((0, 0), (n, 2 * n)).into_owned(),
        kc: j.view((0, 2 * n), (n, nc)).into_owned(),
        cp: j.view((n, 0), (nc, 2 * n)).into_owned(),
        cc: j.view((n, 2 * n), (nc, nc)).into_owned(),
        a_tau: &a_full - &a_bias,
        a_bias,
        minv_b,
    }
}

/// Spectral radius of the closed loop at `p` for inertia scale `s` and `delay` samples.
fn radius(p: &Point, dt: f64, s: f64, delay: usize) -> f64 {
    let n = p.minv_b.nrows();
    let nc = p.cc.nrows();
    // Continuous plant, then the exact zero-order-hold discretisation.
    let mut blk = DMatrix::zeros(3 * n, 3 * n);
    for i in 0..n {
        blk[(i, n + i)] = 1.0;
    }
    let a = &p.a_bias + &p.a_tau / s;
    blk.view_mut((n, 0), (n, 2 * n)).copy_from(&a);
    blk.view_mut((n, 2 * n), (n, n)).copy_from(&(&p.minv_b / s));
    let e = (blk * dt).exp();
    let phi = e.view((0, 0), (2 * n, 2 * n)).into_owned();
    let gam = e.view((0, 2 * n), (2 * n, n)).into_owned();
    let dim = 2 * n + nc + delay * n;
    let mut t = DMatrix::zeros(dim, dim);
    let (pc, bc) = (2 * n, 2 * n + nc);
    // Controller state update.
    t.view_mut((pc, 0), (nc, 2 * n)).copy_from(&p.cp);
    t.view_mut((pc, pc), (nc, nc)).copy_from(&p.cc);
    if delay == 0 {
        t.view_mut((0, 0), (2 * n, 2 * n)).copy_from(&(&phi + &gam * &p.kp));
        t.view_mut((0, pc), (2 * n, nc)).copy_from(&(&gam * &p.kc));
    } else {
        t.view_mut((0, 0), (2 * n, 2 * n)).copy_from(&phi);
        // The oldest buffer (index 0) is applied.
        t.view_mut((0, bc), (2 * n, n)).copy_from(&gam);
        for k in 0..delay - 1 {
            for i in 0..n {
                t[(bc + k * n + i, bc + (k + 1) * n + i)] = 1.0;
            }
        }
        let last = bc + (delay - 1) * n;
        t.view_mut((last, 0), (n, 2 * n)).copy_from(&p.kp);
        t.view_mut((last, pc), (n, nc)).copy_from(&p.kc);
    }
    crate::control::eig::eigenvalues(&t).iter().map(|z| z.norm()).fold(0.0, armgen_runtime::compare::nan_max)
}

fn stable(points: &[Point], dt: f64, s: f64, delay: usize) -> bool {
    points.iter().all(|p| radius(p, dt, s, delay) < 1.0)
}

/// The boundary of stability from s = 1 toward `factor` (> 1: up, < 1: down).
fn boundary(points: &[Point], dt: f64, factor: f64) -> f64 {
    let (mut good, mut s) = (1.0f64, factor);
    loop {
        let out_of_range = if factor > 1.0 { s > SCALE_RANGE } else { s < 1.0 / SCALE_RANGE };
        if out_of_range {
            return if factor > 1.0 { SCALE_RANGE } else { 1.0 / SCALE_RANGE };
        }
        if !stable(points, dt, s, 0) {
            break;
        }
        good = s;
        s *= factor;
    }
    let mut bad = s;
    for _ in 0..12 {
        let mid = (good * bad).sqrt();
        if stable(points, dt, mid, 0) {
            good = mid;
        } else {
            bad = mid;
        }
    }
    good
}

/// The margins of law `law` (designed on `base`) on `reference` (the numeric reference of
/// `model`), at the default operating points for the joint-speed bound `vmax`.
pub fn compute(
    base: &Base,
    law: &dyn LawDesign,
    model: &Model,
    reference: &Reference,
    vmax: &[f64],
) -> Option<Margins> {
    compute_at(base, law, reference, &operating_points(model, vmax))
}

/// The margins at the operating points (q*, q̇*) given (e.g. states along a simulated run).
pub fn compute_at(
    base: &Base,
    law: &dyn LawDesign,
    reference: &Reference,
    at: &[(DVector<f64>, DVector<f64>)],
) -> Option<Margins> {
    let along: Vec<_> = at.iter().map(|(q, qd)| (q.clone(), qd.clone(), DVector::zeros(q.len()))).collect();
    compute_along(base, law, reference, &along)
}

/// The margins along a reference trajectory: at each sample (q_ref, q̇_ref, q̈_ref) the loop is
/// linearised with the reference frozen there, the plant at the torque τ* = M q̈_ref + C q̇_ref + G
/// that makes it a trajectory, and the observer at its fixed point (d̂ = 0, u_prev = τ*). Still a
/// frozen-time analysis: the loop's time variation along the trajectory is not covered.
pub fn compute_along(
    base: &Base,
    law: &dyn LawDesign,
    reference: &Reference,
    at: &[(DVector<f64>, DVector<f64>, DVector<f64>)],
) -> Option<Margins> {
    let kind = Kind::from_law(law.law());
    let mut common = base.reference_common();
    common.limits = vec![f64::INFINITY; base.dof];
    let ctl = Controller::new(reference, common, law.reference());
    let points: Vec<Point> = at.iter().map(|(q, qd, qdd)| linearise(&ctl, reference, q, qd, qdd)).collect();
    let nominal_radius = points.iter().map(|p| radius(p, base.dt, 1.0, 0)).fold(0.0, armgen_runtime::compare::nan_max);
    if nominal_radius.partial_cmp(&1.0) != Some(std::cmp::Ordering::Less) {
        return Some(Margins { kind, nominal_radius, inertia_scale: None, delay_samples: None, points: points.len() });
    }
    let lo = boundary(&points, base.dt, 0.5);
    let hi = boundary(&points, base.dt, 2.0);
    let mut k = 0;
    while k < MAX_DELAY && stable(&points, base.dt, 1.0, k + 1) {
        k += 1;
    }
    Some(Margins { kind, nominal_radius, inertia_scale: Some((lo, hi)), delay_samples: Some(k), points: points.len() })
}

/// Fails with an error naming the controller and the spec key when a margin the spec requires
/// is not met.
pub(crate) fn require(margins: &[Margins], want: &MarginSpec, cx: &Ctx<'_>) -> crate::error::Result<()> {
    for m in margins {
        let id = m.kind.id();
        if let Some((lo, hi)) = want.inertia_scale {
            let ok = m.inertia_scale.is_some_and(|(a, b)| a <= lo && b >= hi);
            if !ok {
                let got = m.inertia_scale.map_or("none (unstable at the nominal model)".to_string(), |(a, b)| {
                    format!("{} to {}", fmt_bound(a, false), fmt_bound(b, true))
                });
                return Err(cx.err(
                    "margins.inertia_scale",
                    format!(
                        "the {id} controller's linearised sampled loop is stable for plant/model inertia scales {got}, \
                         not over the required [{lo}, {hi}]"
                    ),
                    "soften the design (slower eigenvalues or a lower observer gain c for a lighter plant, faster ones \
                     for a heavier plant), or relax [margins] inertia_scale; `armgen simulate --mass-scale S` shows the \
                     nonlinear loop",
                ));
            }
        }
        if let Some(k) = want.delay_samples {
            if m.delay_samples.is_none_or(|d| d < k) {
                return Err(cx.err(
                    "margins.delay_samples",
                    format!(
                        "the {id} controller tolerates {} samples of actuation delay, {k} are required",
                        m.delay_samples.map_or("no".to_string(), |d| d.to_string())
                    ),
                    "lower the gains (the fastest closed-loop eigenvalue times dt sets the delay margin), or relax \
                     [margins] delay_samples",
                ));
            }
        }
    }
    Ok(())
}
