//! The nonlinear disturbance observer's design, in f64: c > 0, m_p symmetric positive definite;
//! M(q) positive definite at sampled states (the paper's constraint 3, |M| ≠ 0); eig(L),
//! L = c m_p M⁻¹, real and positive at those states; and the Lyapunov condition
//! 2 c m_p − Ṁ(q, q̇) ≻ 0 over the velocity box (see [`crate::control`]). Also the `[observer]`
//! table.

use crate::control::common::{complex_eigs, fmt_c, le, lt, sample_positions, short, Ctx, DEFAULT_SPEED};
use crate::error::{Error, Result};
use crate::model::Model;
use armgen_runtime::compare::{max_abs_of, max_of, min_of};
use armgen_runtime::reference::Model as Reference;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use serde::Deserialize;
use std::path::Path;

/// Default observer bandwidth μ (1/s): m_p = μ diag M(0), c = 1, so L ≈ μ I near q = 0.
pub const DEFAULT_OBSERVER_BANDWIDTH: f64 = 100.0;
/// Random joint positions sampled by the observer checks.
pub const OBSERVER_STATES: usize = 128;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawObserver {
    pub(super) c: Option<f64>,
    pub(super) mp: Option<toml::Value>,
    pub(super) max_velocity: Option<toml::Value>,
    pub(super) bandwidth: Option<f64>,
}

/// The `[observer]` table.
#[derive(Clone, Debug, Default)]
pub struct ObserverSpec {
    /// c.
    pub c: Option<f64>,
    /// m_p (n × n).
    pub mp: Option<DMatrix<f64>>,
    /// Velocity bound per joint for the stability check.
    pub max_velocity: Option<Vec<f64>>,
    /// Required slowest observer mode (1/s): sets c ([`super::design`]).
    pub bandwidth: Option<f64>,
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

/// Reads the `[observer]` table (`raw`, `None` without one) for `n` joints.
pub(super) fn parse(cx: &Ctx<'_>, raw: Option<RawObserver>, n: usize) -> Result<ObserverSpec> {
    let mut observer = ObserverSpec::default();
    if let Some(o) = raw {
        if let Some(c) = o.c {
            if !(c.is_finite() && c > 0.0) {
                return Err(cx.err(
                    "observer.c",
                    format!("c = {c} is not positive: the estimate error ė_d = −c m_p M⁻¹ e_d would not decay"),
                    "give c > 0 (e.g. 1.0) and put the per-joint gains in observer.mp",
                ));
            }
            observer.c = Some(cx.bounded("observer.c", c)?);
        }
        if let Some(mp) = &o.mp {
            observer.mp = Some(cx.matrix("observer.mp", mp, n, n, true)?.0);
        }
        if let Some(v) = &o.max_velocity {
            let list = match v {
                toml::Value::Array(_) => cx.list("observer.max_velocity", v)?,
                other => vec![cx.number("observer.max_velocity", other)?; n],
            };
            let list = cx.vector("observer.max_velocity", &list, n, "DOF")?;
            if let Some((i, x)) = list.iter().enumerate().find(|(_, &x)| x < 0.0) {
                return Err(cx.err("observer.max_velocity", format!("entry {i} is {x}"), "give speeds >= 0"));
            }
            observer.max_velocity = Some(list);
        }
        if let Some(b) = o.bandwidth {
            if observer.c.is_some() {
                return Err(cx.err(
                    "observer.bandwidth",
                    "both observer.c and observer.bandwidth are given",
                    "give either c or the bandwidth (armgen then chooses c)",
                ));
            }
            if !(b.is_finite() && b > 0.0) {
                return Err(cx.err("observer.bandwidth", format!("{b} is not a rate > 0"), "give it in 1/s, e.g. 50"));
            }
            observer.bandwidth = Some(cx.bounded("observer.bandwidth", b)?);
        }
    }
    Ok(observer)
}

/// Designs the observer of `o` for `model` (`reference`: its numeric reference, `robot`: its file
/// for messages about the robot itself) at sample period `dt`, adding what it checked and chose
/// to `notes`. `default_spec`: the built-in default spec, whose missing speed bounds are assumed.
#[allow(clippy::too_many_arguments)]
pub fn design(
    o: &ObserverSpec,
    model: &Model,
    reference: &Reference,
    robot: &Path,
    dt: f64,
    default_spec: bool,
    cx: &Ctx<'_>,
    notes: &mut Vec<String>,
) -> Result<ObserverDesign> {
    Checker { cx, model, reference, robot, dt, default_spec, notes }.observer(o)
}

struct Checker<'a, 'b> {
    cx: &'a Ctx<'b>,
    model: &'a Model,
    reference: &'a Reference,
    robot: &'a Path,
    dt: f64,
    default_spec: bool,
    notes: &'a mut Vec<String>,
}

impl Checker<'_, '_> {
    fn observer(&mut self, o: &ObserverSpec) -> Result<ObserverDesign> {
        let n = self.model.dof();
        let states = sample_positions(self.model, OBSERVER_STATES, 0x0b5e);
        let masses: Vec<DMatrix<f64>> = states.iter().map(|q| self.reference.mass_matrix(q)).collect();
        // Constraint 3: M(q) nonsingular (positive definite) at every sampled state.
        for (q, m) in states.iter().zip(&masses) {
            let eig = m.clone().symmetric_eigenvalues();
            let (lo, hi) = (min_of(eig.iter()), max_abs_of(eig.iter()));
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
            let slowest = min_of(
                masses
                    .iter()
                    .filter_map(|m| m.clone().try_inverse())
                    .flat_map(|minv| crate::control::eig::eigenvalues(&(&mp * minv)).into_iter().map(|z| z.re)),
            );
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
        let lo = min_of(eig.iter());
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
                        _ if self.default_spec => {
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
            l_range.1 * self.dt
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
        let top = max_of(two_y.clone().symmetric_eigenvalues().iter());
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
                let lmin = min_of(s.symmetric_eigenvalues().iter());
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
