//! The controller specification: a TOML file (serde, unknown keys are errors), parsed into
//! [`Spec`] with every shape and sign checked. The keys every law shares are read here; each
//! law's tables are read by the law ([`super::law`], through [`super::registry::LAWS`]), and
//! checks that need the robot's dynamics (the HOFA design, the observer's stability, defaults
//! scaled by M(q)) run in its design ([`super::design`]).
//!
//! Which laws are generated: those named in `laws`, or without that key HOFA and computed
//! torque (designed from defaults) plus every law whose table the spec has.
//!
//! ```toml
//! dt = 0.001                    # sample period (s), required, in (0, 1]
//! # source = "the seed paper"   # optional: where the numbers come from (printed with margins)
//! # laws = ["hofa", "pd"]       # optional: exactly these laws (ids as in `simulate --laws`)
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
//!
//! [pd_feedforward]              # optional: emits PD + G(q) + M(q) q̈_ref
//! kp = [400.0, 400.0]
//! kd = [40.0, 40.0]             # optional kp_ramp, kd_ramp as PD's
//! ```

use super::common::{fmt_num, toml_error, Ctx, SpecText, MAX_DELAY, MAX_DT};
pub use super::common::{Ramp, SafeTorque, TorqueLimits};
use super::law::LawSpec;
use super::registry::{Kind, LAWS};
use crate::error::{Error, Result};
use crate::model::Model;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The keys of the spec every law shares (besides the laws' own tables).
const COMMON_KEYS: [&str; 8] =
    ["dt", "laws", "torque_limits", "safe_torque", "input_matrix", "margins", "momentum_observer", "source"];

/// The shared keys as written (the laws' tables are read by the laws).
#[derive(Deserialize)]
struct Raw {
    dt: f64,
    laws: Option<Vec<String>>,
    torque_limits: Option<toml::Value>,
    safe_torque: Option<String>,
    input_matrix: Option<toml::Value>,
    margins: Option<RawMargins>,
    momentum_observer: Option<RawMomentum>,
    source: Option<String>,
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
    pub input_matrix: Option<nalgebra::DMatrix<f64>>,
    /// The spec of every law to generate, in registry order.
    pub laws: Vec<Arc<dyn LawSpec>>,
    /// `[margins]` (required robustness; default none).
    pub margins: MarginSpec,
    /// `[momentum_observer] gain`: K_o per joint (1/s), when the unit is requested.
    pub momentum_observer: Option<Vec<f64>>,
    /// `source`: where the spec's numbers come from (printed with a margin verdict).
    pub source: Option<String>,
}

/// The raw shared keys, and the spec's top-level keys with their byte offsets; or a TOML error
/// with its position and a `fix:` line (malformed TOML, a missing key, a value of the wrong type,
/// a top-level key that neither the spec nor any law has).
fn parse_raw(text: &str, path: &Path) -> Result<(Raw, BTreeMap<String, usize>)> {
    let at = |e: &toml::de::Error| e.span().map(|s| crate::error::Location::of_offset(text, s.start));
    if let Err(e) = toml::from_str::<toml::Table>(text) {
        let problem = format!("not well-formed: {}", e.message());
        return Err(
            Error::robot(path, "TOML", problem, "correct the TOML syntax at this position (toml.io)").at(at(&e))
        );
    }
    let keys: BTreeMap<toml::Spanned<String>, serde::de::IgnoredAny> =
        toml::from_str(text).map_err(|e| toml_error(&e, text, path))?;
    let keys: BTreeMap<String, usize> = keys.into_keys().map(|k| (k.get_ref().clone(), k.span().start)).collect();
    let tables: Vec<&str> = LAWS.iter().flat_map(|l| l.sections().iter().copied()).collect();
    if let Some((k, &at)) =
        keys.iter().find(|(k, _)| !COMMON_KEYS.contains(&k.as_str()) && !tables.contains(&k.as_str()))
    {
        let expected: Vec<String> = COMMON_KEYS.iter().chain(&tables).map(|k| format!("`{k}`")).collect();
        return Err(Error::robot(
            path,
            "controller spec",
            format!("unknown field `{k}`, expected one of {}", expected.join(", ")),
            "remove the key or correct its spelling (the spec format is documented in \
             urdf/sagittarius.control.toml and the armgen::control::spec docs)",
        )
        .at(Some(crate::error::Location::of_offset(text, at))));
    }
    let raw = toml::from_str(text).map_err(|e| toml_error(&e, text, path))?;
    Ok((raw, keys))
}

impl Spec {
    /// The built-in default: dt = 1 ms, the laws designed by default, everything else derived
    /// from the robot in [`super::design`].
    pub fn default_spec() -> Spec {
        let path = Path::new("(default controller)");
        let text = SpecText { text: "", cx: Ctx { path } };
        Spec {
            path: None,
            dt: 1e-3,
            torque_limits: TorqueLimits::Robot,
            safe_torque: SafeTorque::Gravity,
            input_matrix: None,
            laws: LAWS.iter().filter(|l| l.by_default()).filter_map(|l| l.parse(&text, 0).ok()).collect(),
            margins: MarginSpec::default(),
            momentum_observer: None,
            source: None,
        }
    }

    /// Reads and parses the spec at `path` for `model`.
    pub fn load(path: &Path, model: &Model) -> Result<Spec> {
        let text = crate::front::read_input(path, "controller spec")?;
        Spec::parse(&text, path, model)
    }

    /// The spec of law type `T`, if the spec has that law.
    pub fn law<T: 'static>(&self) -> Option<&T> {
        self.laws.iter().find_map(|s| s.as_any().downcast_ref::<T>())
    }

    /// True when the spec generates law `kind`.
    pub fn has(&self, kind: Kind) -> bool {
        self.laws.iter().any(|s| Kind::from_law(s.law()) == kind)
    }

    /// The spec with law `kind`'s gains scaled by the bandwidth factor α
    /// ([`LawSpec::scaled`]), and how; `None` when the spec lacks the law or its gains do not
    /// scale.
    pub fn scaled(&self, kind: Kind, alpha: f64) -> Option<(Spec, &'static str)> {
        let i = self.laws.iter().position(|s| Kind::from_law(s.law()) == kind)?;
        let (law, how) = self.laws[i].scaled(alpha)?;
        let mut s = self.clone();
        s.laws[i] = law;
        Some((s, how))
    }

    /// Parses spec text (`path` is used in messages).
    pub fn parse(text: &str, path: &Path, model: &Model) -> Result<Spec> {
        let (raw, keys) = parse_raw(text, path)?;
        let cx = Ctx { path };
        let n = model.dof();
        if !(raw.dt.is_finite() && raw.dt > 0.0 && raw.dt <= MAX_DT) {
            return Err(cx.err(
                "dt",
                format!("dt = {} is not a sample period in (0, {MAX_DT}] s", fmt_num(raw.dt)),
                "give dt in s, e.g. 0.001",
            ));
        }
        let source = match raw.source {
            None => None,
            Some(s) => {
                let t = s.trim();
                if t.is_empty() || t.chars().count() > 300 || t.chars().any(char::is_control) {
                    return Err(cx.err(
                        "source",
                        "is empty, longer than 300 characters or spans lines",
                        "give one line saying where the spec's numbers come from, e.g. \"the seed paper, section 4\"",
                    ));
                }
                Some(t.to_string())
            }
        };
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
        let laws = select_laws(&cx, raw.laws.as_deref(), &keys)?;
        let text = SpecText { text, cx: Ctx { path } };
        let laws = laws.iter().map(|k| k.law().parse(&text, n)).collect::<Result<Vec<_>>>()?;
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
                if k as usize > MAX_DELAY {
                    return Err(cx.err(
                        "margins.delay_samples",
                        format!("{k} samples is more than the {} the margin search covers", MAX_DELAY),
                        format!("give at most {}", MAX_DELAY),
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
            laws,
            margins,
            momentum_observer,
            source,
        })
    }
}

/// The laws a spec generates: those of `listed`, or without it the laws designed by default
/// plus every law one of whose tables is among `keys`. A table of a law that `listed` leaves out
/// is an error (it would be ignored).
fn select_laws(cx: &Ctx<'_>, listed: Option<&[String]>, keys: &BTreeMap<String, usize>) -> Result<Vec<Kind>> {
    let has_table = |k: Kind| k.law().sections().iter().any(|t| keys.contains_key(*t));
    let Some(listed) = listed else {
        return Ok(Kind::all().filter(|&k| k.law().by_default() || has_table(k)).collect());
    };
    let mut kinds = Vec::new();
    for name in listed {
        let k = Kind::of(name).ok_or_else(|| {
            cx.err("laws", format!("unknown law \"{name}\""), format!("name laws among: {}", Kind::names()))
        })?;
        kinds.push(k);
    }
    if kinds.is_empty() {
        return Err(cx.err("laws", "the list is empty", format!("name at least one law among: {}", Kind::names())));
    }
    if let Some(k) = Kind::all().find(|&k| has_table(k) && !kinds.contains(&k)) {
        let table = k.law().sections().iter().find(|t| keys.contains_key(**t)).copied().unwrap_or(k.spec_key());
        return Err(cx.err(
            "laws",
            format!("the spec has a [{table}] table, but `laws` does not list \"{}\"", k.id()),
            format!("add \"{}\" to laws, or remove the [{table}] table", k.id()),
        ));
    }
    kinds.sort();
    kinds.dedup();
    Ok(kinds)
}
