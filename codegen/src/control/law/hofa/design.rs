//! The HOFA feedback design, in f64: V = [Z; Z F] (checked nonsingular, condition number
//! bounded), Ā = Z F² V⁻¹, the check that the closed-loop error matrix A_c = `[[0, I], [Ā]]` is
//! similar to F (A_c V = V F) and has F's eigenvalues, and the check that the *sampled* loop
//! (zero-order hold at dt) of the ideal error dynamics ë = Ā x is stable. Also the `[hofa]`
//! table, and the eigenvalues chosen from settling times.

use crate::control::common::{closed_loop, complex_eigs, condition, fmt_c, lt, match_error, radius, zoh_matrix, Ctx};
use crate::error::Result;
use nalgebra::{Complex, DMatrix, DVector};
use serde::Deserialize;

/// Default HOFA eigenvalues per joint (rad/s): −ω and −2ω (distinct, so V = [Z; Z F] is
/// invertible with the default Z = [2I I]; a repeated pair per joint would make it singular).
pub const DEFAULT_BANDWIDTH: f64 = 10.0;
/// Default bound on V's condition number.
pub const DEFAULT_MAX_CONDITION: f64 = 1e8;
/// Relative tolerance of the eigenvalue check of Ā.
pub const EIGEN_TOL: f64 = 1e-9;
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawHofa {
    pub(super) eigenvalues: Option<Vec<f64>>,
    #[serde(rename = "F")]
    pub(super) f: Option<toml::Value>,
    #[serde(rename = "Z")]
    pub(super) z: Option<toml::Value>,
    pub(super) max_condition: Option<f64>,
    pub(super) settling_time: Option<toml::Value>,
    pub(super) damping: Option<f64>,
}

/// The `[hofa]` table: the feedback ë = Ā [e; ė].
#[derive(Clone, Debug, Default)]
pub struct FeedbackSpec {
    /// F (2n × 2n), from `eigenvalues` (diagonal) or `F`.
    pub f: Option<DMatrix<f64>>,
    /// True when F came from `eigenvalues`.
    pub from_eigenvalues: bool,
    /// Z (n × 2n).
    pub z: Option<DMatrix<f64>>,
    /// Largest accepted condition number of V.
    pub max_condition: Option<f64>,
    /// What the design from `settling_time` / `damping` chose, for the notes.
    pub chosen: Option<String>,
}

/// The HOFA feedback design.
#[derive(Clone, Debug)]
pub struct FeedbackDesign {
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

/// Reads the `[hofa]` table (`raw`, `None` without one) for `n` joints.
pub(super) fn parse(cx: &Ctx<'_>, raw: Option<RawHofa>, n: usize) -> Result<FeedbackSpec> {
    let mut hofa = FeedbackSpec::default();
    if let Some(h) = raw {
        match (&h.eigenvalues, &h.f) {
            (Some(_), Some(_)) => {
                return Err(cx.err(
                    "hofa.F",
                    "both hofa.eigenvalues and hofa.F are given",
                    "give either the 2n eigenvalues (F diagonal) or the full F",
                ))
            }
            (Some(ev), None) => {
                let ev = cx.vector("hofa.eigenvalues", ev, 2 * n, "2 × DOF =")?;
                hofa.f = Some(DMatrix::from_diagonal(&nalgebra::DVector::from_vec(ev)));
                hofa.from_eigenvalues = true;
            }
            (None, Some(f)) => hofa.f = Some(cx.matrix("hofa.F", f, 2 * n, 2 * n, false)?.0),
            (None, None) => {}
        }
        if let Some(ts) = &h.settling_time {
            if h.eigenvalues.is_some() || h.f.is_some() {
                return Err(cx.err(
                    "hofa.settling_time",
                    "settling_time is given together with hofa.eigenvalues or hofa.F",
                    "give either the settling times (armgen chooses the eigenvalues) or the eigenvalues",
                ));
            }
            let list = match ts {
                toml::Value::Array(_) => cx.list("hofa.settling_time", ts)?,
                other => vec![cx.number("hofa.settling_time", other)?; n],
            };
            let list = cx.vector("hofa.settling_time", &list, n, "DOF")?;
            if let Some((i, t)) = list.iter().enumerate().find(|(_, &t)| t <= 0.0) {
                return Err(cx.err("hofa.settling_time", format!("entry {i} is {t}"), "give settling times > 0 in s"));
            }
            let zeta = h.damping.unwrap_or(1.0);
            if !(zeta.is_finite() && zeta >= 1.0) {
                return Err(cx.err(
                    "hofa.damping",
                    format!("damping {zeta} is below 1 (or not finite): complex poles need a full F"),
                    "give damping >= 1 (1: critically damped), or write the complex pair as a 2×2 block of hofa.F",
                ));
            }
            let (ev, chosen) = settling_design(&list, cx.bounded("hofa.damping", zeta)?);
            hofa.f = Some(DMatrix::from_diagonal(&nalgebra::DVector::from_vec(ev)));
            hofa.from_eigenvalues = true;
            hofa.chosen = Some(chosen);
        } else if h.damping.is_some() {
            return Err(cx.err("hofa.damping", "damping without settling_time", "give hofa.settling_time too"));
        }
        if let Some(z) = &h.z {
            hofa.z = Some(cx.matrix("hofa.Z", z, n, 2 * n, false)?.0);
        }
        if let Some(c) = h.max_condition {
            if !(c.is_finite() && c >= 1.0) {
                return Err(cx.err(
                    "hofa.max_condition",
                    format!("{c} is not a condition number (>= 1)"),
                    "give a number >= 1, e.g. 1e8",
                ));
            }
            hofa.max_condition = Some(c);
        }
    }
    Ok(hofa)
}

/// Designs the feedback of `h` at sample period `dt` for `n` joints, adding what it checked and
/// chose to `notes`.
pub fn feedback(h: &FeedbackSpec, n: usize, dt: f64, cx: &Ctx<'_>, notes: &mut Vec<String>) -> Result<FeedbackDesign> {
    Checker { cx, n, notes }.feedback(h, dt)
}

struct Checker<'a, 'b> {
    cx: &'a Ctx<'b>,
    n: usize,
    notes: &'a mut Vec<String>,
}

impl Checker<'_, '_> {
    fn feedback(&mut self, h: &FeedbackSpec, dt: f64) -> Result<FeedbackDesign> {
        let n = self.n;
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
            let fastest = armgen_runtime::compare::max_of(eigenvalues.iter().map(|l| l.norm()));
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
        Ok(FeedbackDesign { f, z, eigenvalues, v_condition: cond, abar, eigen_error, zoh_radius, zoh_distortion })
    }
}

pub(super) fn summary(ev: &[Complex<f64>]) -> String {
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

/// Eigenvalues for per-joint 2% settling times `ts` and damping `zeta` ≥ 1: joint i's slow
/// eigenvalue is −ln(50) / ts_i (the slow mode has decayed to 2% at ts_i) and its fast one
/// the slow one × (ζ + √(ζ² − 1)) / (ζ − √(ζ² − 1)), so that e'' + 2ζω ė + ω² e = 0 with
/// ω² their product. Returns F's 2n diagonal entries (slow ones first, the layout of
/// `hofa.eigenvalues`) and a note saying what was chosen.
pub fn settling_design(ts: &[f64], zeta: f64) -> (Vec<f64>, String) {
    let n = ts.len();
    let root = (zeta * zeta - 1.0).sqrt();
    let ratio = (zeta + root) / (zeta - root);
    let mut ev = vec![0.0; 2 * n];
    for (i, t) in ts.iter().enumerate() {
        let slow = -(50.0f64).ln() / t;
        ev[i] = slow;
        ev[i + n] = slow * ratio;
    }
    let note = format!(
        "hofa: eigenvalues chosen from settling_time {ts:?} s and damping {zeta}: slow −ln(50)/t_s, fast × {ratio:.4} \
         (ζ = {zeta}) → {:?}",
        ev.iter().map(|x| (x * 1e4).round() / 1e4).collect::<Vec<_>>()
    );
    (ev, note)
}
