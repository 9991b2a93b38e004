//! The controller specification: a TOML file (serde, unknown keys are errors), parsed into
//! [`Spec`] with every shape and sign checked here. Checks that need the robot's dynamics (the
//! HOFA design, the observer's stability, defaults scaled by M(q)) are in [`super::design`]. The
//! sections of the baseline laws are parsed and designed in their law files ([`super::law`]).
//!
//! ```toml
//! dt = 0.001                    # sample period (s), required
//! torque_limits = true          # true: the robot file's <limit effort> (default);
//!                               # false: no saturation; or a list of n limits (inf = none)
//! safe_torque = "gravity"       # output on non-finite input: "gravity" (default) or "zero"
//! input_matrix = [1.0, 1.0]     # optional B of M q̈ + C q̇ + G = B u + d: diagonal list or
//!                               # n×n rows (default I; with B ≠ I give torque_limits explicitly)
//!
//! [hofa]                        # optional; default: eigenvalues −10, −20 rad/s per joint
//! eigenvalues = [-5, -5, -30, -30]  # the 2n eigenvalues: F = diag(eigenvalues) …
//! # F = [[...], ...]            # … or a full real 2n×2n F (e.g. complex pairs as 2×2 blocks)
//! Z = [[2, 0, 1, 0], [0, 2, 0, 1]]  # n×2n, default [2I I]
//! max_condition = 1e8           # refuse V = [Z; Z F] with a larger 2-norm condition number
//! # settling_time = 0.6         # instead of eigenvalues/F: 2% settling time (s), scalar or per
//! # damping = 1.2               # joint, and damping >= 1 (default 1): see [`settling_design`]
//!
//! [observer]                    # optional; default: c = 1, m_p = 100 s⁻¹ · diag M(0)
//! c = 1.0                       # > 0
//! mp = [25.0, 20.0]             # diagonal list, or n×n rows (symmetric positive definite)
//! max_velocity = 3.14           # |q̇| bound for the stability check, scalar or list
//!                               # (default: the robot file's <limit velocity>)
//! # bandwidth = 50.0            # instead of c: the slowest observer mode (1/s) over the
//!                               # sampled states, c = bandwidth / min eig(m_p M⁻¹)
//!
//! [computed_torque]             # optional; default Kp, Kd = −Ā, i.e. HOFA without observer
//! kp = [100.0, 100.0]           # diagonal list or n×n rows
//! kd = [20.0, 20.0]
//! kp_ramp = { a = 0.1, b = 0.9, rho = 0.2 }     # optional ramps, as PD's
//!
//! [pd]                          # optional: emits the PD baseline
//! kp = [10000.0, 1600.0]
//! kd = [20.0, 60.0]
//! kp_ramp = { a = 0.01, b = 0.99, rho = 0.2 }   # K(t) = K (a + b (1 − ρ^t)), optional
//! kd_ramp = { a = 0.01, b = 0.99, rho = 0.2 }
//! gravity_compensation = false  # add G(q) (default false, as the seed's PD)
//!
//! [momentum_observer]           # optional: the external-torque (collision) observer
//! gain = 50.0                   # K_o (1/s), scalar or per joint, K_o dt <= 0.5
//!
//! [margins]                     # optional: robustness every controller must have, else an error
//! inertia_scale = [0.5, 2.0]    # plant/model inertia scales the linearised sampled loop must be
//!                               # stable over (plant masses and inertias × s)
//! delay_samples = 1             # samples of actuation delay it must tolerate
//!
//! [backstepping]                # optional: emits the backstepping baseline
//! c0 = [1e4, 4e3]
//! c1 = [1200.0, 300.0]
//! c2 = [0.3, 0.003]
//! c0_ramp = { a = 0.001, b = 0.999, rho = 0.9 } # optional, also c1_ramp, c2_ramp
//! ```

use super::law::{backstepping, ct, pd};
use crate::error::{Error, Result};
use crate::model::Model;

pub use backstepping::BacksteppingSpec;
use nalgebra::DMatrix;
pub use pd::PdSpec;
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    dt: f64,
    torque_limits: Option<toml::Value>,
    safe_torque: Option<String>,
    input_matrix: Option<toml::Value>,
    hofa: Option<RawHofa>,
    observer: Option<RawObserver>,
    computed_torque: Option<ct::RawCt>,
    pd: Option<pd::RawPd>,
    backstepping: Option<backstepping::RawBackstepping>,
    margins: Option<RawMargins>,
    momentum_observer: Option<RawMomentum>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMomentum {
    gain: toml::Value,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMargins {
    inertia_scale: Option<[f64; 2]>,
    delay_samples: Option<u32>,
}

/// The `[margins]` section: robustness every generated controller must have (checked at
/// generation time, [`super::margins`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MarginSpec {
    /// Plant/model inertia scales [lo, hi] the linearised sampled loop must be stable over.
    pub inertia_scale: Option<(f64, f64)>,
    /// Samples of actuation delay the loop must tolerate.
    pub delay_samples: Option<usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHofa {
    eigenvalues: Option<Vec<f64>>,
    #[serde(rename = "F")]
    f: Option<toml::Value>,
    #[serde(rename = "Z")]
    z: Option<toml::Value>,
    max_condition: Option<f64>,
    settling_time: Option<toml::Value>,
    damping: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObserver {
    c: Option<f64>,
    mp: Option<toml::Value>,
    max_velocity: Option<toml::Value>,
    bandwidth: Option<f64>,
}

/// A ramp as written: `{ a = .., b = .., rho = .. }`.
#[derive(Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRamp {
    a: f64,
    b: f64,
    rho: f64,
}

/// Where the torque limits come from.
#[derive(Clone, Debug, PartialEq)]
pub enum TorqueLimits {
    /// The robot file's `<limit effort>` of every joint.
    Robot,
    /// No saturation.
    Off,
    /// One limit per joint (`f64::INFINITY`: none).
    Given(Vec<f64>),
}

/// The command when the law cannot be evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SafeTorque {
    /// Zero.
    Zero,
    /// Gravity compensation at the last finite measured q.
    Gravity,
}

/// A gain ramp K(t) = K (a + b (1 − ρ^t)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ramp {
    /// Factor at t = 0.
    pub a: f64,
    /// Added as t → ∞.
    pub b: f64,
    /// ρ per second, in (0, 1].
    pub rho: f64,
}

/// The `[hofa]` section.
#[derive(Clone, Debug, Default)]
pub struct HofaSpec {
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

/// The `[observer]` section.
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

/// A parsed, shape-checked controller specification.
#[derive(Clone, Debug)]
pub struct Spec {
    /// The file it came from (`None`: the built-in default).
    pub path: Option<PathBuf>,
    /// Sample period (s).
    pub dt: f64,
    /// Torque limits.
    pub torque_limits: TorqueLimits,
    /// Safe torque policy.
    pub safe_torque: SafeTorque,
    /// Input matrix B (`None`: identity).
    pub input_matrix: Option<DMatrix<f64>>,
    /// `[hofa]`.
    pub hofa: HofaSpec,
    /// `[observer]`.
    pub observer: ObserverSpec,
    /// `[computed_torque]`, if given.
    pub computed_torque: Option<ct::CtSpec>,
    /// `[pd]`.
    pub pd: Option<pd::PdSpec>,
    /// `[backstepping]`.
    pub backstepping: Option<backstepping::BacksteppingSpec>,
    /// `[margins]` (required robustness; default none).
    pub margins: MarginSpec,
    /// `[momentum_observer] gain`: K_o per joint (1/s), when the unit is requested.
    pub momentum_observer: Option<Vec<f64>>,
}

/// Builds spec errors that name the file and the key.
pub(crate) struct Ctx<'a> {
    pub path: &'a Path,
}

impl Ctx<'_> {
    pub(crate) fn err(&self, key: &str, problem: impl Into<String>, fix: impl Into<String>) -> Error {
        Error::robot(self.path, format!("key `{key}`"), problem, fix)
    }

    fn number(&self, key: &str, v: &toml::Value) -> Result<f64> {
        let x = match v {
            toml::Value::Float(f) => *f,
            toml::Value::Integer(i) => *i as f64,
            other => {
                return Err(self.err(key, format!("{other} is not a number"), "write a number, e.g. 1.0"));
            }
        };
        if x.is_nan() {
            return Err(self.err(key, "the value is NaN", "write a finite number"));
        }
        Ok(x)
    }

    fn list(&self, key: &str, v: &toml::Value) -> Result<Vec<f64>> {
        match v {
            toml::Value::Array(a) => a.iter().map(|x| self.number(key, x)).collect(),
            other => Err(self.err(key, format!("{other} is not a list of numbers"), "write a list, e.g. [1.0, 2.0]")),
        }
    }

    /// A list of `n` finite numbers.
    pub(crate) fn vector(&self, key: &str, v: &[f64], n: usize, what: &str) -> Result<Vec<f64>> {
        if v.len() != n {
            return Err(self.err(
                key,
                format!("has {} entries, but the robot has {what} {n}", v.len()),
                format!("give exactly {n} numbers"),
            ));
        }
        if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(self.err(key, format!("entry {i} is {x}"), "give finite numbers"));
        }
        Ok(v.to_vec())
    }

    /// A `rows × cols` matrix written as rows, or (when `diagonal` and square) as the list of its
    /// diagonal. Returns the matrix and whether it was given as a diagonal.
    pub(crate) fn matrix(
        &self,
        key: &str,
        v: &toml::Value,
        rows: usize,
        cols: usize,
        diagonal: bool,
    ) -> Result<(DMatrix<f64>, bool)> {
        let shape = if diagonal && rows == cols {
            format!("a list of the {rows} diagonal entries or {rows} rows of {cols} numbers")
        } else {
            format!("{rows} rows of {cols} numbers, e.g. [[1.0, 0.0], [0.0, 1.0]]")
        };
        let toml::Value::Array(items) = v else {
            return Err(self.err(key, format!("{v} is not a matrix"), format!("write {shape}")));
        };
        let nested = items.iter().any(|x| matches!(x, toml::Value::Array(_)));
        let m = if !nested {
            let d = self.list(key, v)?;
            if !(diagonal && rows == cols) {
                return Err(self.err(key, "is a flat list, but a full matrix is needed", format!("write {shape}")));
            }
            let d = self.vector(key, &d, rows, "DOF")?;
            return Ok((DMatrix::from_diagonal(&nalgebra::DVector::from_vec(d)), true));
        } else {
            if items.len() != rows {
                return Err(self.err(
                    key,
                    format!("has {} rows, {rows} are needed", items.len()),
                    format!("write {shape}"),
                ));
            }
            let mut m = DMatrix::zeros(rows, cols);
            for (i, row) in items.iter().enumerate() {
                let r = self.list(key, row)?;
                if r.len() != cols {
                    return Err(self.err(
                        key,
                        format!("row {i} has {} entries, {cols} are needed", r.len()),
                        format!("write {shape}"),
                    ));
                }
                for (j, x) in r.iter().enumerate() {
                    if !x.is_finite() {
                        return Err(self.err(key, format!("entry [{i}][{j}] is {x}"), "give finite numbers"));
                    }
                    m[(i, j)] = *x;
                }
            }
            m
        };
        Ok((m, false))
    }

    /// A diagonal gain list of `n` nonnegative (or, when `positive`, positive) numbers.
    pub(crate) fn gains(&self, key: &str, v: &toml::Value, n: usize, positive: bool) -> Result<Vec<f64>> {
        let g = self.list(key, v)?;
        let g = self.vector(key, &g, n, "DOF")?;
        if let Some((i, x)) = g.iter().enumerate().find(|(_, &x)| if positive { x <= 0.0 } else { x < 0.0 }) {
            let need = if positive { "> 0" } else { ">= 0" };
            return Err(self.err(
                key,
                format!("entry {i} (joint {i}) is {x}; every gain must be {need} for the closed loop to be stable"),
                format!("give gains {need}"),
            ));
        }
        Ok(g)
    }

    pub(crate) fn ramp(&self, key: &str, r: Option<RawRamp>) -> Result<Option<Ramp>> {
        let Some(r) = r else { return Ok(None) };
        if ![r.a, r.b, r.rho, r.a + r.b].iter().all(|x| x.is_finite()) {
            return Err(self.err(key, "a, b, rho and a + b must be finite", "give finite numbers of moderate size"));
        }
        if !(r.rho > 0.0 && r.rho <= 1.0) {
            return Err(self.err(
                key,
                format!("rho = {} is outside (0, 1]: ρ^t would not converge", r.rho),
                "give 0 < rho <= 1 (the ramp K (a + b (1 − ρ^t)) reaches K (a + b) as t grows)",
            ));
        }
        if r.a < 0.0 || r.a + r.b < 0.0 {
            return Err(self.err(
                key,
                format!(
                    "the factor a + b (1 − ρ^t) runs from a = {} to a + b = {}: a gain would turn negative",
                    r.a,
                    r.a + r.b
                ),
                "give a >= 0 and a + b >= 0",
            ));
        }
        Ok(Some(Ramp { a: r.a, b: r.b, rho: r.rho }))
    }
}

/// The raw spec, or a TOML error with its position and a `fix:` line: malformed TOML, an unknown
/// or missing key, or a value of the wrong type.
fn parse_raw(text: &str, path: &Path) -> Result<Raw> {
    let at = |e: &toml::de::Error| e.span().map(|s| crate::error::Location::of_offset(text, s.start));
    if let Err(e) = toml::from_str::<toml::Table>(text) {
        let problem = format!("not well-formed: {}", e.message());
        return Err(
            Error::robot(path, "TOML", problem, "correct the TOML syntax at this position (toml.io)").at(at(&e))
        );
    }
    toml::from_str(text).map_err(|e| {
        let msg = e.message().trim().to_string();
        let fix = if msg.starts_with("unknown field") {
            "remove the key or correct its spelling (the spec format is documented in \
             urdf/sagittarius.control.toml and the armgen::control::spec docs)"
        } else if msg.starts_with("missing field") {
            "add the key (e.g. dt = 0.001 for the sample period in s)"
        } else {
            "write the value with the type the key needs (a number, a list of numbers, a boolean or a string)"
        };
        Error::robot(path, "controller spec", msg, fix).at(at(&e))
    })
}

impl Spec {
    /// The built-in default: dt = 1 ms, everything else derived from the robot in
    /// [`super::design`].
    pub fn default_spec() -> Spec {
        Spec {
            path: None,
            dt: 1e-3,
            torque_limits: TorqueLimits::Robot,
            safe_torque: SafeTorque::Gravity,
            input_matrix: None,
            hofa: HofaSpec::default(),
            observer: ObserverSpec::default(),
            computed_torque: None,
            pd: None,
            backstepping: None,
            margins: MarginSpec::default(),
            momentum_observer: None,
        }
    }

    /// Reads and parses the spec at `path` for `model`.
    pub fn load(path: &Path, model: &Model) -> Result<Spec> {
        let text = crate::front::read_input(path, "controller spec")?;
        Spec::parse(&text, path, model)
    }

    /// Parses spec text (`path` is used in messages).
    pub fn parse(text: &str, path: &Path, model: &Model) -> Result<Spec> {
        let raw = parse_raw(text, path)?;
        let cx = Ctx { path };
        let n = model.dof();
        if !(raw.dt.is_finite() && raw.dt > 0.0) {
            return Err(cx.err(
                "dt",
                format!("dt = {} is not a positive sample period", raw.dt),
                "give dt in s, e.g. 0.001",
            ));
        }
        let torque_limits = match &raw.torque_limits {
            None | Some(toml::Value::Boolean(true)) => TorqueLimits::Robot,
            Some(toml::Value::Boolean(false)) => TorqueLimits::Off,
            Some(v @ toml::Value::Array(_)) => {
                let l = cx.list("torque_limits", v)?;
                if l.len() != n {
                    return Err(cx.err(
                        "torque_limits",
                        format!("has {} entries, but the robot has DOF {n}", l.len()),
                        format!("give {n} limits (inf for none), true for the robot file's efforts, or false"),
                    ));
                }
                if let Some((i, x)) = l.iter().enumerate().find(|(_, &x)| x.is_nan() || x <= 0.0) {
                    return Err(cx.err(
                        "torque_limits",
                        format!("limit {i} (joint \"{}\") is {x}", model.bodies[i].joint),
                        "give positive limits (inf for none)",
                    ));
                }
                TorqueLimits::Given(l)
            }
            Some(other) => {
                return Err(cx.err(
                    "torque_limits",
                    format!("{other} is neither a boolean nor a list"),
                    "write true (the robot file's efforts), false (no saturation) or a list of limits",
                ))
            }
        };
        let safe_torque = match raw.safe_torque.as_deref() {
            None | Some("gravity") => SafeTorque::Gravity,
            Some("zero") => SafeTorque::Zero,
            Some(other) => {
                return Err(cx.err(
                    "safe_torque",
                    format!("unknown policy \"{other}\""),
                    "write \"gravity\" or \"zero\"",
                ))
            }
        };
        let input_matrix = match &raw.input_matrix {
            None => None,
            Some(v) => Some(cx.matrix("input_matrix", v, n, n, true)?.0),
        };
        let mut hofa = HofaSpec::default();
        if let Some(h) = raw.hofa {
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
                    return Err(cx.err(
                        "hofa.settling_time",
                        format!("entry {i} is {t}"),
                        "give settling times > 0 in s",
                    ));
                }
                let zeta = h.damping.unwrap_or(1.0);
                if !(zeta.is_finite() && zeta >= 1.0) {
                    return Err(cx.err(
                        "hofa.damping",
                        format!("damping {zeta} is below 1 (or not finite): complex poles need a full F"),
                        "give damping >= 1 (1: critically damped), or write the complex pair as a 2×2 block of hofa.F",
                    ));
                }
                let (ev, chosen) = settling_design(&list, zeta);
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
        let mut observer = ObserverSpec::default();
        if let Some(o) = raw.observer {
            if let Some(c) = o.c {
                if !(c.is_finite() && c > 0.0) {
                    return Err(cx.err(
                        "observer.c",
                        format!("c = {c} is not positive: the estimate error ė_d = −c m_p M⁻¹ e_d would not decay"),
                        "give c > 0 (e.g. 1.0) and put the per-joint gains in observer.mp",
                    ));
                }
                observer.c = Some(c);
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
                    return Err(cx.err(
                        "observer.bandwidth",
                        format!("{b} is not a rate > 0"),
                        "give it in 1/s, e.g. 50",
                    ));
                }
                observer.bandwidth = Some(b);
            }
        }
        let computed_torque = raw.computed_torque.map(|r| ct::parse(&cx, r, n)).transpose()?;
        let pd = raw.pd.map(|r| pd::parse(&cx, r, n)).transpose()?;
        let backstepping = raw.backstepping.map(|r| backstepping::parse(&cx, r, n)).transpose()?;
        let mut margins = MarginSpec::default();
        if let Some(m) = raw.margins {
            if let Some([lo, hi]) = m.inertia_scale {
                if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= 1.0 && hi >= 1.0) {
                    return Err(cx.err(
                        "margins.inertia_scale",
                        format!("[{lo}, {hi}] is not a range of positive plant/model inertia scales around 1"),
                        "give [lo, hi] with 0 < lo <= 1 <= hi, e.g. [0.5, 2.0]",
                    ));
                }
                margins.inertia_scale = Some((lo, hi));
            }
            if let Some(k) = m.delay_samples {
                if k as usize > super::margins::MAX_DELAY {
                    return Err(cx.err(
                        "margins.delay_samples",
                        format!("{k} samples is more than the {} the margin search covers", super::margins::MAX_DELAY),
                        format!("give at most {}", super::margins::MAX_DELAY),
                    ));
                }
                margins.delay_samples = Some(k as usize);
            }
        }
        let momentum_observer = match raw.momentum_observer {
            None => None,
            Some(m) => {
                let list = match &m.gain {
                    toml::Value::Array(_) => cx.list("momentum_observer.gain", &m.gain)?,
                    other => vec![cx.number("momentum_observer.gain", other)?; n],
                };
                let list = cx.vector("momentum_observer.gain", &list, n, "DOF")?;
                if let Err(e) = super::momentum::check_gain(&list, raw.dt, n) {
                    let problem = match e {
                        Error::Option { problem, .. } => problem,
                        other => other.to_string(),
                    };
                    return Err(cx.err(
                        "momentum_observer.gain",
                        problem,
                        "give gains K_o > 0 (1/s) with K_o dt <= 0.5 (the estimate lags the external torque by 1/K_o)",
                    ));
                }
                Some(list)
            }
        };
        Ok(Spec {
            path: Some(path.to_path_buf()),
            dt: raw.dt,
            torque_limits,
            safe_torque,
            input_matrix,
            hofa,
            observer,
            computed_torque,
            pd,
            backstepping,
            margins,
            momentum_observer,
        })
    }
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
