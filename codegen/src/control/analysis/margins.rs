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
use crate::control::common::{sample_positions, short, Base, Ctx};
use crate::control::law::LawDesign;
use crate::control::registry::Kind;
use crate::control::spec::MarginSpec;
use crate::model::Model;
use armgen_runtime::reference::control::Controller;
use armgen_runtime::reference::Model as Reference;
use nalgebra::{Complex, DMatrix, DVector};
use std::sync::Arc;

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
    /// The operating point with the largest nominal spectral radius, and its escaping mode.
    pub worst: Option<Worst>,
    /// Where the loop escapes just beyond the lower and the upper inertia-scale bound (`None`:
    /// no bound within [`SCALE_RANGE`], or the nominal loop is unstable).
    pub escapes: [Option<Escape>; 2],
    /// What makes an unstable nominal loop stable (`None`: the loop is stable, or no redesign
    /// was available to search with).
    pub remedy: Option<Remedy>,
}

/// The operating point and joint whose mode escapes first beyond an inertia-scale bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Escape {
    /// The inertia scale analysed (just beyond the bound).
    pub scale: f64,
    /// The operating point (0-based).
    pub index: usize,
    /// The joint (0-based) dominating the escaping eigenvector.
    pub joint: usize,
}

/// The worst operating point of the nominal loop (s = 1, no delay).
#[derive(Clone, Debug, PartialEq)]
pub struct Worst {
    /// Its index among the operating points (0-based).
    pub index: usize,
    /// Joint positions q*.
    pub q: Vec<f64>,
    /// Joint velocities q̇*.
    pub qd: Vec<f64>,
    /// The spectral radius there.
    pub radius: f64,
    /// The eigenvalue of largest modulus there.
    pub eigenvalue: Complex<f64>,
    /// The joint (0-based) that dominates that eigenvalue's eigenvector (its position and
    /// dt × velocity components).
    pub joint: usize,
    /// That joint's share of the eigenvector's squared norm over the joints, in [0, 1].
    pub share: f64,
}

/// What the same analysis finds stabilising, by halving then bisecting (each candidate is a
/// full redesign of the law from its spec, analysed at the same operating points).
#[derive(Clone, Debug, PartialEq)]
pub struct Remedy {
    /// The largest bandwidth factor α ≤ 1 found stable, the gains scaled as `gain_how` says
    /// (`None`: the law's gains do not scale, or none down to [`MIN_FACTOR`] is stable).
    pub gain_scale: Option<f64>,
    /// How the gains scale with α (e.g. "Kp × α², Kd × α").
    pub gain_how: &'static str,
    /// The longest sample period ≤ the spec's dt found stable (`None`: none down to dt ×
    /// [`MIN_FACTOR`]).
    pub dt: Option<f64>,
    /// Where the spec says its numbers come from (its `source` key).
    pub source: Option<String>,
}

/// Smallest factor (of the gains' bandwidth, or of dt) the remedy search tries.
pub const MIN_FACTOR: f64 = 1.0 / 1024.0;

/// A redesign of one law from its spec with the gains' bandwidth × α and sample period dt: the
/// law-independent part with that dt and the law's design (`None`: the law does not scale, or
/// the redesign fails).
pub type Redesign<'a> = dyn Fn(f64, f64) -> Option<(Base, Arc<dyn LawDesign>)> + 'a;

impl Margins {
    /// One line for the design notes.
    pub fn note(&self) -> String {
        let id = self.kind.id();
        let mut line = match (self.inertia_scale, self.delay_samples) {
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
        };
        if let Some(w) = &self.worst {
            line.push_str(&format!(
                "; worst of the {} operating points: #{} q = {} rad, {} (radius {:.6}, eigenvalue {}, \
                 mode dominated by joint {} with {:.0}% of it)",
                self.points,
                w.index + 1,
                short(&w.q),
                if w.qd.iter().all(|&v| v == 0.0) {
                    "at rest".to_string()
                } else {
                    format!("q̇ = {} rad/s", short(&w.qd))
                },
                w.radius,
                fmt_eig(w.eigenvalue),
                w.joint + 1,
                100.0 * w.share
            ));
        }
        for e in self.escapes.iter().flatten() {
            line.push_str(&format!(
                "; at inertia scale {:.4} point #{} escapes through joint {}",
                e.scale,
                e.index + 1,
                e.joint + 1
            ));
        }
        if let Some(r) = &self.remedy {
            let gains = r.gain_scale.map(|a| format!("gains scaled by α = {a:.4} or less ({})", r.gain_how));
            let dt = r.dt.map(|dt| format!("dt = {} s or shorter", fmt_g(dt)));
            let fixes: Vec<String> = gains.into_iter().chain(dt).collect();
            if fixes.is_empty() {
                line.push_str(&format!(
                    "; no gain scale or sample period down to 1/{} of the spec's makes this loop stable",
                    1.0 / MIN_FACTOR
                ));
            } else {
                line.push_str(&format!("; the same analysis is stable with {}", fixes.join(", or with ")));
            }
            if let Some(src) = &r.source {
                line.push_str(&format!("; the spec's numbers come from: {src}"));
            }
        }
        line
    }
}

fn fmt_eig(z: Complex<f64>) -> String {
    if z.im == 0.0 {
        format!("{:.4}", z.re)
    } else {
        format!("{:.4}{:+.4}i", z.re, z.im)
    }
}

/// A positive number with 4 significant digits, without a long tail of zeros.
fn fmt_g(x: f64) -> String {
    let s = format!("{x:.4e}");
    match s.parse::<f64>() {
        Ok(v) if (1e-4..1e6).contains(&v.abs()) => format!("{v}"),
        _ => s,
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
    crate::control::eig::eigenvalues(&transition(p, dt, s, delay))
        .iter()
        .map(|z| z.norm())
        .fold(0.0, armgen_runtime::compare::nan_max)
}

/// The transition matrix of the closed loop at `p` for inertia scale `s` and `delay` samples:
/// state [δq; δq̇; δc; torque buffers].
fn transition(p: &Point, dt: f64, s: f64, delay: usize) -> DMatrix<f64> {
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
    t
}

/// The worst operating point of `points` (nominal loop): its radius, its eigenvalue of largest
/// modulus, and the joint dominating that eigenvalue's eigenvector (inverse iteration on the
/// transition matrix, shifted just off the eigenvalue).
fn worst(points: &[Point], at: &[(DVector<f64>, DVector<f64>, DVector<f64>)], dt: f64) -> Option<Worst> {
    let radii: Vec<f64> = points.iter().map(|p| radius(p, dt, 1.0, 0)).collect();
    // The first NaN radius, else the largest (NaN counts as worst).
    let index = radii.iter().position(|r| r.is_nan()).or_else(|| {
        radii
            .iter()
            .enumerate()
            .fold(None, |best: Option<(usize, f64)>, (i, &r)| match best {
                Some((_, b)) if b >= r => best,
                _ => Some((i, r)),
            })
            .map(|(i, _)| i)
    })?;
    let t = transition(&points[index], dt, 1.0, 0);
    let eig = crate::control::eig::eigenvalues(&t);
    let lambda =
        eig.iter()
            .copied()
            .fold(Complex::new(f64::NAN, 0.0), |a, z| if a.re.is_nan() || z.norm() > a.norm() { z } else { a });
    let n = at[index].0.len();
    let (joint, share) = dominant_joint(&t, lambda, n, dt);
    Some(Worst {
        index,
        q: at[index].0.iter().copied().collect(),
        qd: at[index].1.iter().copied().collect(),
        radius: radii[index],
        eigenvalue: lambda,
        joint,
        share,
    })
}

/// Where the loop at inertia scale `s` (just beyond a bound) is least stable, when unstable.
fn escape(points: &[Point], dt: f64, s: f64) -> Option<Escape> {
    let (index, t, lambda) = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let t = transition(p, dt, s, 0);
            let eig = crate::control::eig::eigenvalues(&t);
            let lambda =
                eig.iter().copied().fold(Complex::new(0.0, 0.0), |a, z| if z.norm() > a.norm() { z } else { a });
            (i, t, lambda)
        })
        .fold(None, |best: Option<(usize, DMatrix<f64>, Complex<f64>)>, c| match best {
            Some(b) if b.2.norm() >= c.2.norm() => Some(b),
            _ => Some(c),
        })?;
    let r = lambda.norm();
    if r.is_nan() || r < 1.0 {
        return None;
    }
    let (joint, _) = dominant_joint(&t, lambda, points[index].minv_b.nrows(), dt);
    Some(Escape { scale: s, index, joint })
}

/// The joint whose position and dt × velocity components carry the largest share of the
/// eigenvector of `t` for `lambda` (NaN share when the eigenvector cannot be computed).
fn dominant_joint(t: &DMatrix<f64>, lambda: Complex<f64>, n: usize, dt: f64) -> (usize, f64) {
    if !(lambda.re.is_finite() && lambda.im.is_finite()) {
        return (0, f64::NAN);
    }
    let dim = t.nrows();
    let eps = 1e-9 * lambda.norm().max(1.0);
    let shift = lambda + Complex::new(eps, eps);
    let a = t.map(|x| Complex::new(x, 0.0)) - DMatrix::<Complex<f64>>::identity(dim, dim) * shift;
    let lu = a.lu();
    let mut x = DVector::from_fn(dim, |i, _| Complex::new(1.0 + 0.1 * i as f64, 0.0));
    for _ in 0..6 {
        let Some(y) = lu.solve(&x) else { return (0, f64::NAN) };
        let norm = y.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return (0, f64::NAN);
        }
        x = y.unscale(norm);
    }
    let w: Vec<f64> = (0..n).map(|i| x[i].norm_sqr() + dt * dt * x[n + i].norm_sqr()).collect();
    let total: f64 = w.iter().sum();
    let (joint, top) = w.iter().enumerate().fold((0, f64::NEG_INFINITY), |b, (i, &v)| if v > b.1 { (i, v) } else { b });
    (joint, top / total)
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

/// What the margins may redesign to search for a remedy ([`Remedy`]).
pub struct Search<'a> {
    /// The law redesigned with its gains' bandwidth × α and sample period dt.
    pub redesign: &'a Redesign<'a>,
    /// How the law's gains scale with α (`None`: they do not).
    pub gain_how: Option<&'static str>,
    /// The spec's `source`.
    pub source: Option<String>,
}

/// The margins of law `law` (designed on `base`) on `reference` (the numeric reference of
/// `model`), at the default operating points for the joint-speed bound `vmax`.
pub fn compute(
    base: &Base,
    law: &dyn LawDesign,
    model: &Model,
    reference: &Reference,
    vmax: &[f64],
    search: Option<&Search<'_>>,
) -> Option<Margins> {
    compute_at(base, law, reference, &operating_points(model, vmax), search)
}

/// The margins at the operating points (q*, q̇*) given (e.g. states along a simulated run).
pub fn compute_at(
    base: &Base,
    law: &dyn LawDesign,
    reference: &Reference,
    at: &[(DVector<f64>, DVector<f64>)],
    search: Option<&Search<'_>>,
) -> Option<Margins> {
    let along: Vec<_> = at.iter().map(|(q, qd)| (q.clone(), qd.clone(), DVector::zeros(q.len()))).collect();
    compute_along(base, law, reference, &along, search)
}

/// The operating points, linearised.
fn linearise_all(
    base: &Base,
    law: &dyn LawDesign,
    reference: &Reference,
    at: &[(DVector<f64>, DVector<f64>, DVector<f64>)],
) -> Vec<Point> {
    let mut common = base.reference_common();
    common.limits = vec![f64::INFINITY; base.dof];
    let ctl = Controller::new(reference, common, law.reference());
    at.iter().map(|(q, qd, qdd)| linearise(&ctl, reference, q, qd, qdd)).collect()
}

/// The largest x in [[`MIN_FACTOR`], 1) for which `ok(x)` holds, found by halving from 1 to
/// the first x that passes, then bisecting in log x between it and the last that failed.
fn largest_ok(ok: impl Fn(f64) -> bool) -> Option<f64> {
    let mut x = 0.5;
    while !ok(x) {
        x /= 2.0;
        if x < MIN_FACTOR {
            return None;
        }
    }
    let (mut good, mut bad) = (x, 2.0 * x);
    for _ in 0..10 {
        let mid = (good * bad).sqrt();
        if ok(mid) {
            good = mid;
        } else {
            bad = mid;
        }
    }
    Some(good)
}

/// The remedy of an unstable nominal loop: the largest gain scale and the longest dt, each
/// alone, that the same analysis (same operating points) finds stable.
fn remedy(
    search: &Search<'_>,
    reference: &Reference,
    at: &[(DVector<f64>, DVector<f64>, DVector<f64>)],
    dt: f64,
) -> Remedy {
    let stable_with = |alpha: f64, dt: f64| {
        (search.redesign)(alpha, dt)
            .is_some_and(|(b, l)| linearise_all(&b, &*l, reference, at).iter().all(|p| radius(p, b.dt, 1.0, 0) < 1.0))
    };
    let gain_scale = search.gain_how.and_then(|_| largest_ok(|a| stable_with(a, dt)));
    let dt = largest_ok(|f| stable_with(1.0, dt * f)).map(|f| dt * f);
    Remedy { gain_scale, gain_how: search.gain_how.unwrap_or(""), dt, source: search.source.clone() }
}

/// The margins along a reference trajectory: at each sample (q_ref, q̇_ref, q̈_ref) the loop is
/// linearised with the reference frozen there, the plant at the torque τ* = M q̈_ref + C q̇_ref + G
/// that makes it a trajectory, and the observer at its fixed point (d̂ = 0, u_prev = τ*). Still a
/// frozen-time analysis: the loop's time variation along the trajectory is not covered. With
/// `search`, an unstable nominal loop also gets its [`Remedy`].
pub fn compute_along(
    base: &Base,
    law: &dyn LawDesign,
    reference: &Reference,
    at: &[(DVector<f64>, DVector<f64>, DVector<f64>)],
    search: Option<&Search<'_>>,
) -> Option<Margins> {
    let kind = Kind::from_law(law.law());
    let points = linearise_all(base, law, reference, at);
    let nominal_radius = points.iter().map(|p| radius(p, base.dt, 1.0, 0)).fold(0.0, armgen_runtime::compare::nan_max);
    let worst = worst(&points, at, base.dt);
    if nominal_radius.partial_cmp(&1.0) != Some(std::cmp::Ordering::Less) {
        let remedy = search.map(|s| remedy(s, reference, at, base.dt));
        return Some(Margins {
            kind,
            nominal_radius,
            inertia_scale: None,
            delay_samples: None,
            points: points.len(),
            worst,
            escapes: [None, None],
            remedy,
        });
    }
    let lo = boundary(&points, base.dt, 0.5);
    let hi = boundary(&points, base.dt, 2.0);
    // Just beyond each bound (the bisection resolves it to a factor of 2^(1/4096)).
    let escapes = [
        (lo > 1.0 / SCALE_RANGE).then(|| escape(&points, base.dt, lo * 0.999)).flatten(),
        (hi < SCALE_RANGE).then(|| escape(&points, base.dt, hi * 1.001)).flatten(),
    ];
    let mut k = 0;
    while k < MAX_DELAY && stable(&points, base.dt, 1.0, k + 1) {
        k += 1;
    }
    Some(Margins {
        kind,
        nominal_radius,
        inertia_scale: Some((lo, hi)),
        delay_samples: Some(k),
        points: points.len(),
        worst,
        escapes,
        remedy: None,
    })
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
